"""The clump drop's quick level until t_end (argv[1], s) under mpirun: prints one JSON
line (rank 0) with cells, dofs and the track t, x, z, w, tilt of every step; run by
tests/validation/test_clump_drop.py against the serial quick row."""

import json
import sys
from pathlib import Path

from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "demos"))

import clump_drop  # noqa: E402

r = clump_drop.run("quick", t_end=float(sys.argv[1]), log_every=0, frames_dir=None)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"ranks": MPI.COMM_WORLD.size, "cells": r["cells"], "dofs": r["dofs"],
                      "error": r["error"], "track": r["track"][:, :5].tolist()}))
