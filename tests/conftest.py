"""Shared test helpers: tight solver options, structured domains, 2-rank runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# Solver tolerances far below the discretisation errors the tests measure. The
# pressure's 1e-11: on a pure-Neumann pressure, CG on BoomerAMG reaches round-off near
# 1e-13 of the first residual and may then report a spurious indefinite
# preconditioner (seen on the Taylor-Green vortex at dt = 0.025, step 14)
TIGHT = {k: {"ksp_rtol": 1e-12, "ksp_atol": 1e-15} for k in ("momentum", "correction")}
TIGHT["pressure"] = {"ksp_rtol": 1e-11, "ksp_atol": 1e-15}


def box_markers(lengths):
    """Facet markers of the box [0, L]^d by side name (tank naming)."""
    L = lengths
    m = {"left": lambda x: np.isclose(x[0], 0.0), "right": lambda x: np.isclose(x[0], L[0])}
    if len(L) == 2:
        m["bottom"] = lambda x: np.isclose(x[1], 0.0)
        m["top"] = lambda x: np.isclose(x[1], L[1])
    else:
        m["front"] = lambda x: np.isclose(x[1], 0.0)
        m["back"] = lambda x: np.isclose(x[1], L[1])
        m["bottom"] = lambda x: np.isclose(x[2], 0.0)
        m["top"] = lambda x: np.isclose(x[2], L[2])
    return m


def mpirun(script, args=(), n: int = 2, timeout: int = 1200) -> subprocess.CompletedProcess:
    """Run `python script args` on n ranks from the repository root; fail with its output."""
    # unbound: OpenMPI pins up to 2 ranks to cores, and with the suite's other worker
    # (make test: pytest -n 2) on one of them a pinned rank could not move to a free one
    cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none", "-n",
           str(n), sys.executable, str(script), *map(str, args)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                         cwd=ROOT, stdin=subprocess.DEVNULL)
    if res.returncode != 0:
        pytest.fail(f"mpirun failed ({res.returncode}):\n"
                    f"{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


def run_mpi(script, args=(), n: int = 2, timeout: int = 1200) -> dict:
    """mpirun a script that prints one JSON line last on rank 0; return it."""
    return json.loads(mpirun(script, args, n, timeout).stdout.strip().splitlines()[-1])
