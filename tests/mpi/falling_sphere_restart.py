"""The falling sphere (4 cells per diameter) run 10 steps whole and as 4 + 6 steps
through its checkpoint, on any number of ranks; prints one JSON line: whether every
rank's fields and the DEM state agree bit for bit, and the last track row."""

import json
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "demos"))

import falling_sphere as case  # noqa: E402

from fedem.io import checkpoint  # noqa: E402

root = Path(sys.argv[1])
case.run(cells=4, log_every=0, checkpoint_dir=root / "whole", max_steps=10)
case.run(cells=4, log_every=0, checkpoint_dir=root / "parts", max_steps=4)
case.run(cells=4, log_every=0, checkpoint_dir=root / "parts", max_steps=6)
a, b = checkpoint.read(root / "whole"), checkpoint.read(root / "parts")
same = sorted(a.fields) == sorted(b.fields) and all(
    np.array_equal(a.fields[k], b.fields[k]) for k in a.fields)
same = MPI.COMM_WORLD.allreduce(same, op=MPI.LAND) and sorted(a.dem) == sorted(b.dem) and all(
    np.array_equal(a.dem[k], b.dem[k]) for k in a.dem)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"ranks": MPI.COMM_WORLD.size, "same": bool(same), "step": b.step,
                      "track": a.dem["track"][-1].tolist()}))
