"""Grid convergence (Roache 1994/1998) of the falling sphere and the clump drop.

Three meshes with a constant refinement ratio r = 1.5 of the cells per
diameter where the body moves. From the fine (f1), medium (f2) and coarse
(f3) values of a figure:

    p = ln((f3 - f2) / (f2 - f1)) / ln r          observed order
    f_ext = f1 + (f1 - f2) / (r^p - 1)            Richardson extrapolation
    GCI_fine = 1.25 |(f2 - f1) / f1| / (r^p - 1)  grid convergence index

(Roache, Verification and Validation in Computational Science and
Engineering, 1998; the factor of safety 1.25 for three grids). p is only
meaningful when the three values converge monotonically ((f3-f2)/(f2-f1) > 1,
so p > 0); otherwise the row says so and GCI is not given.

Cases (``--case``):
- falling_sphere (issue case a, demos/falling_sphere.py, axisymmetric): the
  terminal velocity; quick: the Re ~ 0.5 case on 6 / 9 / 13.5 cells/d, full:
  the seed case on 8 / 12 / 18. JSON ``error`` = the extrapolated velocity's
  relative difference from the drag-curve reference, i.e. how far the
  converged method is from the literature.
- clump_drop (case c, demos/clump_drop.py, 3-D half tank, the block
  preconditioner): the depth of the clump's centre under the still level at
  its lowest point (the plunge), to t = 0.65 s (the lowest point comes at
  ~0.53 s); quick: 2.67 / 4 / 6 cells/d in the box it sweeps (3 h elsewhere),
  full: 4 / 6 / 9. No measured trajectory exists, so JSON ``error`` = the GCI
  of the fine grid (the discretisation uncertainty). Beside it, the same
  analysis of the time of the lowest point and of the water the clump's cells
  hold beyond what their outside parts can (a fictitious-domain effect that
  should vanish under refinement). Measured at quick level (397 s): depth
  0.108 / 0.127 / 0.177 m from coarse to fine, the differences growing: not
  yet in the asymptotic range (the coarse bodies are braked harder), no GCI;
  the water held in the clump's cells falls from 3.1e-3 to 2.5e-3 and 1.7e-3
  of the tank's. Full (1 296 s): 0.127 / 0.177 / 0.206 m, monotone, order
  1.35, extrapolated 0.246 m, GCI 24 %; the held water 2.5e-3 / 1.7e-3 /
  1.1e-3, extrapolated to 0 (-7e-4, within its GCI).

``python -m benchmarks.grid_convergence [--case falling_sphere|clump_drop]
[--level quick|full] [--np N]`` appends to benchmarks/results/grid_convergence.csv.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from benchmarks._common import parse, report

RATIO = 1.5
LEVELS = {  # the coarse grid's cells per diameter; the case's own settings
    "falling_sphere": {"quick": {"case": "stokes", "cells": 6.0},
                       "full": {"case": "seed", "cells": 8.0}},
    "clump_drop": {"quick": {"cells": 8.0 / 3.0, "t_end": 0.65},
                   "full": {"cells": 4.0, "t_end": 0.65}},
}
SAFETY = 1.25
GCI_TARGET = 0.05  # the row's ok: monotone convergence and a fine-grid GCI under 5 %


def roache(f1: float, f2: float, f3: float, r: float = RATIO) -> dict:
    """Observed order, extrapolated value and GCI of the finest grid from three
    solutions on grids refined by r (f1 finest)."""
    q = (f3 - f2) / (f2 - f1) if f2 != f1 else math.inf
    if not (q > 0 and math.isfinite(q)):
        return {"monotone": False, "order": None, "extrapolated": None, "gci": None}
    p = math.log(q) / math.log(r)
    if p <= 0.0:  # the differences grow under refinement: not in the asymptotic range
        return {"monotone": False, "order": p, "extrapolated": None, "gci": None}
    den = r**p - 1.0
    return {"monotone": True, "order": p, "extrapolated": f1 + (f1 - f2) / den,
            "gci": SAFETY * abs((f2 - f1) / f1) / den}


def _demo(name: str):
    """The case's demo module (imported on use: it loads DOLFINx)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))
    import importlib

    return importlib.import_module(name)


def falling_sphere(level: str, cells: list[float]) -> dict:
    lv = LEVELS["falling_sphere"][level]
    case = _demo("falling_sphere")
    runs = [case.run(lv["case"], n, log_every=0) for n in cells]
    f1, f2, f3 = (r["v_sim"] for r in runs)
    g = roache(f1, f2, f3)
    ref = runs[0]["v_ref"]
    err = abs(g["extrapolated"] / ref - 1.0) if g["monotone"] else abs(f1 / ref - 1.0)
    return {
        "case": f"falling_sphere_{lv['case']}", "dofs": runs[0]["dofs"],
        "steps": sum(r["steps"] for r in runs),
        "wall_s": round(sum(r["wall_s"] for r in runs), 2), "error": err,
        "v": [f1, f2, f3], "v_ref": ref, "errors": [r["error"] for r in runs], **g,
        "reference": "Roache GCI; drag curve (Clift et al.) x Di Felice wall factor",
        "ok": bool(g["monotone"] and g["gci"] is not None and g["gci"] < GCI_TARGET),
    }


def clump_drop(level: str, cells: list[float]) -> dict:
    lv = LEVELS["clump_drop"][level]
    case = _demo("clump_drop")
    runs = [case.run("quick", cells=n, t_end=lv["t_end"], log_every=0, frames_dir=None)
            for n in cells]
    late = [r["t_z_min"] for r in runs if r["t_z_min"] > lv["t_end"] - 0.05]
    if late:
        raise RuntimeError(f"grid_convergence: the clump had not turned by t_end = "
                           f"{lv['t_end']} s (lowest point at {late[0]:.3f} s)")
    depth = [r["depth_max"] for r in runs]
    g = roache(*depth)
    figures = {k: [r[k] for r in runs] for k in ("t_z_min", "water_in_clump_excess_max",
                                                  "water_in_clump_max", "error")}
    return {
        "case": "clump_drop_depth", "dofs": runs[0]["dofs"],
        "cells": [r["cells"] for r in runs], "steps": sum(r["steps"] for r in runs),
        "wall_s": round(sum(r["wall_s"] for r in runs), 2),
        "error": g["gci"] if g["monotone"] else None,
        "depth_max": depth, **g,
        "t_z_min": figures["t_z_min"], "t_z_min_roache": roache(*figures["t_z_min"]),
        "water_in_clump_excess": figures["water_in_clump_excess_max"],
        "water_in_clump_excess_roache": roache(*figures["water_in_clump_excess_max"]),
        "water_in_clump": figures["water_in_clump_max"],
        "water_change": figures["error"],
        "reference": "Roache GCI of the plunge depth (no measured trajectory)",
        "ok": bool(g["monotone"] and g["gci"] is not None and g["gci"] < GCI_TARGET),
    }


def main(argv=None) -> dict:
    def options(ap):
        ap.add_argument("--case", choices=list(LEVELS), default="falling_sphere")

    a = parse("grid_convergence", ("quick", "full"), argv, options=options)
    coarse = LEVELS[a.case][a.level]["cells"]
    cells = [coarse * RATIO**k for k in (2, 1, 0)]  # fine, medium, coarse
    row = {"falling_sphere": falling_sphere, "clump_drop": clump_drop}[a.case](a.level, cells)
    return report("grid_convergence", {
        "level": a.level, "resolution": "/".join(f"{n:.3g}" for n in cells) + " cells/d",
        **row})


if __name__ == "__main__":
    main()
