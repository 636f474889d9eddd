"""Two-sphere clump drop benchmark: a light clump falling into water, 3-D.

The case of demos/clump_drop.py (the seed's table 3.3: two spheres d = 0.25 m,
500 kg/m^3, centres 0.4 m above the still level; a 1 m x 1 m tank 1 m deep,
the half on one side of the vertical plane through both centres with mirror
symmetry). JSON ``error`` = the largest relative change of the water volume
in the tank over the run, target 1e-3 (the seed reports < 1 %), with the share
of it in the clump's cells (``water_in_clump_max``: V alpha beta summed, the
cut cells' water spread evenly; ``_excess_max``: only what the cells' outside
parts cannot hold). Also: the trajectory (centre z at a few times), the lowest
centre z (against the energy bound ``z_bound``), its time and the depth under
the still level, the floating height at rest ``z_float`` (Archimedes), the
vertical velocity at the end, the tilt of the clump's axis (largest and at the
end), the free-fall error before entry, cells, dofs, steps and wall time.
Levels: quick (4 cells/d, to 0.36 s) and full (5 cells/d, to 1.4 s).

``python -m benchmarks.clump_drop [--level quick|full] [--np N]`` appends to
benchmarks/results/clump_drop.csv and draws clump_drop_<level>.png and the
frames clump_drop_<level>_NN.png there.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import clump_drop as case  # noqa: E402

from benchmarks._common import RESULTS, report  # noqa: E402
from benchmarks._common import parse as _parse  # noqa: E402

LEVELS = case.LEVELS
TIMES = (0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6)  # s, where the trajectory is reported


def parse(argv=None):
    def options(ap):
        ap.add_argument("--no-frames", action="store_true", help="skip the PNG sequence")
    return _parse("clump_drop", LEVELS, argv, options=options)


def one(level: str, frames: bool = True) -> dict:
    lv = LEVELS[level]
    r = case.run(level, frames_dir=RESULTS if frames else None)
    if MPI.COMM_WORLD.rank == 0:
        case.plot(r, RESULTS / f"clump_drop_{level}.png")
    times = [t for t in TIMES if t <= lv["t_end"] + 1e-12]
    return {
        "case": "clump_drop", "level": level, "resolution": f"{lv['cells']} cells/d",
        "cells": r["cells"], "dofs": r["dofs"], "steps": r["steps"],
        "wall_s": round(r["wall_s"], 2), "setup_s": round(r["setup_s"], 2),
        "error": r["error"], "water_in_clump_max": r["water_in_clump_max"],
        "water_in_clump_excess_max": r["water_in_clump_excess_max"],
        "times": list(times), "z": case.trajectory(r, times),
        "z_min": r["z_min"], "z_bound": r["z_bound"], "z_float": r["z_float"],
        "t_z_min": r["t_z_min"],
        "depth_max": r["depth_max"],
        "w_min": r["w_min"], "w_end": r["w_end"], "z_end": r["z_end"], "x_drift": r["x_drift"],
        "tilt_max_deg": r["tilt_max_deg"], "tilt_end_deg": r["tilt_end_deg"],
        "free_fall_error": r["free_fall_error"],
        "alpha_min": r["alpha_min"], "alpha_max": r["alpha_max"], "frames": len(r["frames"]),
        # t, x, z, w, tilt of every step (the 2-rank test compares against it)
        "track": [[round(float(v), 10) for v in row[:5]] for row in r["track"]],
        "reference": "water volume conserved (seed: < 1 %); free fall before entry",
        "ok": bool(r["error"] < lv["tol"]),
    }


def main(argv=None) -> dict:
    a = parse(argv)
    return report("clump_drop", one(a.level, frames=not a.no_frames))


if __name__ == "__main__":
    main()
