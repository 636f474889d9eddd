"""Floating-sphere benchmark: heave of a half-submerged sphere released 0.1 R high.

The case of demos/floating_sphere.py (after Pathak & Raessi 2016; water/air,
axisymmetric): JSON ``error`` = |draft / draft_ref - 1|, the equilibrium
draft (fitted z_eq and the far-field level of the conserved water volume)
against Archimedes' 0.9992 R, target 1 %; also the damped period ``T_d`` (s),
the logarithmic decrements of the first three oscillations, the water volume
drift and how much water moved into the sphere (fractions of the total).
Levels are cells per diameter: quick 8, c12 12, full 16, c18 18, c24 24;
``--sweep`` runs 8, 12 and 18 cells/d (ratio 1.5) and adds the observed
order, extrapolated value and GCI (Roache) of T_d to the finest row.

``python -m benchmarks.floating_sphere [--level L | --sweep] [--np N]``
appends to benchmarks/results/floating_sphere.csv.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import floating_sphere as case  # noqa: E402

from benchmarks._common import RESULTS, report  # noqa: E402
from benchmarks._common import parse as _parse  # noqa: E402
from benchmarks.grid_convergence import roache  # noqa: E402

LEVELS = case.LEVELS
SWEEP = ("c18", "c12", "quick")  # 18, 12, 8 cells/d (fine first): ratio 1.5


def parse(argv=None):
    def options(ap):
        ap.add_argument("--sweep", action="store_true",
                        help=f"run {SWEEP}, grid convergence of T_d")
        ap.add_argument("--dim", type=int, choices=(2, 3), default=2,
                        help="2: axisymmetric; 3: quarter tank with mirror symmetry")
    return _parse("floating_sphere", LEVELS, argv, options=options)


def one(level: str, dim: int = 2) -> dict:
    lv = LEVELS[level]
    r = case.run(lv["cells"], log_every=0 if dim == 2 else 25, dim=dim)
    if MPI.COMM_WORLD.rank == 0:
        case.plot(r, case.png_path(RESULTS, lv['cells'], dim))
    return {
        "case": "floating_sphere" if dim == 2 else "floating_sphere_3d", "level": level, "dim": dim,
        "resolution": f"{lv['cells']} cells/d",
        "cells": r["cells"], "dofs": r["dofs"], "steps": r["steps"],
        "wall_s": round(r["wall_s"], 2), "setup_s": round(r["setup_s"], 2),
        "error": r["error"], "draft_R": r["draft"] / case.R, "draft_ref_R": r["draft_ref"] / case.R,
        "T_d": r["T_d"], "T_fit": r["T_fit"], "decrements": r["decrements"],
        "decrement_fit": r["decrement_fit"], "z_eq": r["z_eq"], "level_far": r["level_far"],
        "water_drift": r["water_drift"], "water_inside_change": r["water_inside_change"],
        "alpha_min": r["alpha_min"], "alpha_max": r["alpha_max"],
        "projection_share": r["projection_share"],
        "reference": "Archimedes (draft 0.9992 R); T_d and decrements reported",
        "ok": bool(r["error"] <= lv["tol"]),
    }


def main(argv=None) -> dict:
    a = parse(argv)
    if a.dim == 3 and a.sweep:
        raise SystemExit("--sweep is axisymmetric only")
    if not a.sweep:
        return report("floating_sphere", one(a.level, a.dim))
    rows = [one(level) for level in SWEEP]
    gci = roache(*(r["T_d"] for r in rows), r=1.5)
    for r in rows[1:]:
        report("floating_sphere", r)
    return report("floating_sphere", {**rows[0], "T_d_convergence": gci})


if __name__ == "__main__":
    main()
