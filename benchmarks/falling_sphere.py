"""Falling-sphere benchmark: resolved terminal velocity against the drag curve.

The case of demos/falling_sphere.py (the seed's table 3.1, axisymmetric):
JSON ``error`` = |v_sim / v_ref - 1|, v_ref the Clift-Grace-Weber terminal
velocity times Di Felice's (1996) wall factor. Levels are cells per
diameter: quick 8 (target 5 %), c12 12, full 16 (target 2 %), c24 24;
``fedem bench falling_sphere --sweep`` runs them all and charts error
against wall time. ``--case stokes`` runs the Re ~ 0.5 check instead;
``--dim 3`` the 3-D quarter cylinder (mirror symmetry) instead of r-z.

``python -m benchmarks.falling_sphere [--level L] [--case seed|stokes] [--dim 2|3] [--np N]``
appends to benchmarks/results/falling_sphere.csv and draws the track's PNG. A run longer
than a session: ``--checkpoint DIR --max-wall S`` stops it after S seconds with a
checkpoint, and the same command continues it (bit for bit; wall_s sums the segments).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import falling_sphere as case  # noqa: E402

from benchmarks._common import parse as _parse  # noqa: E402
from benchmarks._common import report  # noqa: E402

LEVELS = case.LEVELS


def parse(argv=None):
    def options(ap):
        ap.add_argument("--case", choices=list(case.CASES), default="seed")
        ap.add_argument("--dim", type=int, choices=(2, 3), default=2,
                        help="2: axisymmetric; 3: the quarter cylinder")
        ap.add_argument("--checkpoint", default=None, metavar="DIR",
                        help="checkpoint the run there and continue the one it holds")
        ap.add_argument("--max-wall", type=float, default=None, metavar="S",
                        help="stop after S wall seconds with a checkpoint (needs "
                             "--checkpoint); the same command continues")

    def check(ap, a):
        if a.max_wall is not None and a.checkpoint is None:
            ap.error("--max-wall stops the run with a checkpoint: give --checkpoint DIR")

    return _parse("falling_sphere", LEVELS, argv, options=options, check=check)


def main(argv=None) -> dict:
    a = parse(argv)
    lv = LEVELS[a.level]
    try:
        r = case.run(a.case, lv["cells"], log_every=0, dim=a.dim, checkpoint_dir=a.checkpoint,
                     max_wall=a.max_wall)
    except ValueError as e:  # a checkpoint of another run, a bad --max-wall
        raise SystemExit(str(e)) from None
    if not r["complete"]:  # one segment of a run spread over several sessions
        if case.MPI.COMM_WORLD.rank == 0:
            print(f"falling_sphere: stopped at t = {r['t']:.4f} s (step {r['steps']}) with a "
                  f"checkpoint in {a.checkpoint}; the same command continues", flush=True)
        return r
    name = "falling_sphere" if a.case == "seed" else f"falling_sphere_{a.case}"
    d3 = "_3d" if a.dim == 3 else ""
    if case.MPI.COMM_WORLD.rank == 0:
        from benchmarks import _common

        _common.RESULTS.mkdir(parents=True, exist_ok=True)
        case.plot(r, _common.RESULTS / f"falling_sphere_{a.case}{d3}_{lv['cells']:g}.png")
    return report(name, {
        "case": f"falling_sphere_{a.case}{d3}", "level": a.level, "dim": a.dim,
        "resolution": f"{lv['cells']} cells/d", "cells": r["cells"], "dofs": r["dofs"],
        "steps": r["steps"], "wall_s": round(r["wall_s"], 2), "setup_s": round(r["setup_s"], 2),
        "error": r["error"], "v_sim": r["v_sim"], "v_ref": r["v_ref"],
        "v_unbounded": r["v_unbounded"], "wall_factor": r["wall_factor"], "Re": r["re_sim"],
        "t_end": r["t_end"], "projection_share": r["projection_share"],
        "stage_s": {k: round(v, 3) for k, v in r["stage_s"].items()},
        "reference": "Clift, Grace & Weber (1978) drag curve x Di Felice (1996) wall factor",
        "ok": bool(r["error"] <= lv["tol"]),
    })


if __name__ == "__main__":
    main()
