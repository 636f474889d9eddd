"""The plug inflow of tests/unit/test_ipcs_exact.py in the advective form, 60 steps,
printing its deviation history as JSON; run under mpirun by
tests/mpi/test_parallel_agreement.py."""

import json
import sys
from pathlib import Path

from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from tests.unit.test_ipcs_exact import plug_flow  # noqa: E402

dev = plug_flow("advective", 60)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"ranks": MPI.COMM_WORLD.size, "dev": list(map(float, dev))}))
