"""Landslide benchmark: the impulse wave of a granular slide against Heller & Hager.

The run of demos/landslide.py (quick: scene demos/scenes/landslide.toml, the 2-D
planar variant; full: demos/scenes/landslide_3d.toml, the 3-D variant on the
gmsh reservoir site): JSON ``error`` = |a_M,sim / a_M,HH - 1|, the largest wave
amplitude at the near-field gauges against Heller & Hager's (2010)
a_M/h = 4/9 P^(4/5) of the slide's impulse product at impact; also the slide's
V_s, thickness s, mass, bulk density, F, S, M, P, the parameters outside the
relations' validity ranges, cells, steps and wall time. Target 30 %, our
choice: the relation is an empirical fit through scattered laboratory data
(the shipped reference gives no band, so this is not the paper's), and the
grains of both variants are sub-cell (see the demo). The 2-D relation is for a
slide as wide as its channel: the 3-D variant's site is 1 m wide and its slide
spans it. The full level runs to its end (74 437 tets, 459 steps, 6 761 s wall on 2
ranks, README): a_M 8.21 cm against 10.47 cm, error 21.6 %, every parameter inside
the relations' ranges (P 0.32).

``python -m benchmarks.landslide [--level quick|full] [--np N]`` appends to
benchmarks/results/landslide.csv and draws benchmarks/results/landslide[_3d]_gauges.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import landslide as case  # noqa: E402

from benchmarks._common import parse as _parse  # noqa: E402
from benchmarks._common import report  # noqa: E402

LEVELS = {"quick": {"tol": 0.30, "scene": case.SCENE},
          "full": {"tol": 0.30, "scene": case.SCENE_3D}}


def main(argv=None) -> dict:
    a = parse(argv)
    r = case.main(["--out", str(case.ROOT / "out" / f"landslide_bench_{a.level}"),
                   "--scene", str(LEVELS[a.level]["scene"])])
    keys = ("t_impact", "V_s", "s", "width", "mass", "rho_bulk", "F", "S", "M", "D", "P",
            "a_M", "x_M", "a_sim", "cells", "h", "alpha")
    return report("landslide", {
        "case": "landslide", "level": a.level, "resolution": r["resolution"],
        "dofs": r["dofs"], "steps": r["steps"], "wall_s": round(r["wall_s"], 1),
        "cpu_s": round(r["cpu_s"], 1), "ranks": case.MPI.COMM_WORLD.size,
        "error": r["error"], "reference": "Heller & Hager (2010) a_M/h = 4/9 P^(4/5)",
        "ok": bool(r["error"] <= LEVELS[a.level]["tol"]),
        "outside_validity": sorted(r["outside"]), **{k: r[k] for k in keys}})


def parse(argv=None):
    return _parse("landslide", LEVELS, argv)


if __name__ == "__main__":
    main()
