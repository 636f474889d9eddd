"""Towed sphere: how smoothly the force follows a body across the cells.

A sphere of d = 1 mm is towed down the axis of a water-filled cylinder
(axisymmetric, radius 10 d) at U = 0.01 m/s (Re = 10) with the penalty
forcing of fedem.coupling, dt = h / (8 U) (8 steps per cell crossed),
over 8 d. Reported: the relative peak-to-peak oscillation of the drag
over the last 2 d of travel about a fitted line (how much the force jitters as the
projected body crosses cells: the figure the issue asks for, "over one
cell of travel" is inside this window), the mean drag against the
Clift-Grace-Weber drag curve (C_D(10) = 4.26, unbounded; the Di Felice wall
factor at d/D = 0.05 raises the drag by ~12 %), the projected volume's
swing and the projection share of the step's wall time.

Levels: quick 8 cells per diameter, full 8 and 16. ``error`` = the largest
relative oscillation (target none in the issue: reported);
``ok``: below 1 % (the projection's volume swing is 3e-5, so a larger
jitter would come from the forcing, not from beta).
``python -m benchmarks.towed_sphere [--level quick|full] [--np N]``.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import falling_sphere as case  # noqa: E402

from benchmarks._common import parse, report  # noqa: E402
from fedem import dem, fluid, mesh  # noqa: E402
from fedem.coupling import HydroForces, Penalty, Projection  # noqa: E402
from fedem.fluid.ipcs import IPCS, TimeStepping  # noqa: E402

D = 1e-3  # m
U = 0.01  # m/s
RHO, MU = 1000.0, 1e-3
TRAVEL = 8.0  # diameters
WINDOW = 2.0  # diameters at the end over which the oscillation is measured
LEVELS = {"quick": (8,), "full": (8, 16)}


def tow(cells: int, comm=MPI.COMM_WORLD) -> dict:
    h = D / cells
    r_tank, height = 10 * D, 14 * D
    z0 = 11 * D
    domain = mesh.tank((r_tank, height), h=6 * h, axisymmetric=True, comm=comm,
                       refine=[mesh.InBox(lo=(0.0, 0.0), hi=(1.5 * D, height), h=h,
                                          grow=3 * D)])
    conditions = [fluid.FreeSlip(tag="left")] + [fluid.NoSlip(tag=t)
                                                 for t in ("right", "bottom", "top")]
    clumps = dem.ClumpSet.from_templates(dem.sphere(0.5 * D), [[0.0, 0.0, z0]],
                                         density=RHO, velocity=[[0.0, 0.0, -U]])
    proj = Projection(domain, clumps)
    pen = Penalty(proj, kappa=case.KAPPA, weight=case.WEIGHT)
    dt = h / (8 * U)
    f = IPCS(domain, conditions, rho=RHO, mu=MU, penalty=pen,
             time_stepping=TimeStepping(dt=dt))
    forces = HydroForces(pen, f)
    n = int(round(TRAVEL * D / (U * dt)))
    drag, vol = [], []
    tic = time.perf_counter()
    for _ in range(n):
        clumps.x[0, 2] -= U * dt
        proj.update()
        pen.update()
        f.step()
        drag.append(forces.compute()[0][0, 2])
        vol.append(proj.volume())
    wall = time.perf_counter() - tic
    last = int(round(WINDOW * D / (U * dt)))
    tail = np.array(drag[-last:])
    vt = np.array(vol[-last:])
    mean = float(tail.mean())
    # the drag still creeps towards its steady value: take the jitter about a line
    k = np.arange(len(tail))
    jitter = tail - np.polyval(np.polyfit(k, tail, 1), k)
    re = RHO * U * D / MU
    cd = case.drag_cgw(re)
    f_ref = 0.5 * RHO * U**2 * math.pi * D**2 / 4 * cd
    cells_global = domain.mesh.topology.index_map(2).size_global
    return {"cells_per_d": cells, "cells": cells_global, "steps": n, "wall_s": wall,
            "drag_mean": mean, "drag_ref_unbounded": f_ref,
            "oscillation": float((jitter.max() - jitter.min()) / abs(mean)),
            "trend": float((tail[-1] - tail[0]) / abs(mean)),
            "volume_swing": float((vt.max() - vt.min()) / vt.mean()),
            "projection_s": proj.timings.get("total_s", 0.0) * n}


def main(argv=None) -> dict:
    a = parse("towed_sphere", LEVELS, argv)
    rows = [tow(n) for n in LEVELS[a.level]]
    if MPI.COMM_WORLD.rank == 0:
        for r in rows:
            print(f"{r['cells_per_d']} cells/d, {r['cells']} cells: drag {r['drag_mean']:.4g} N "
                  f"(drag curve, unbounded {r['drag_ref_unbounded']:.4g} N), oscillation "
                  f"{r['oscillation']:.2e} (trend {r['trend']:.1e}), volume swing "
                  f"{r['volume_swing']:.1e}, {r['wall_s']:.1f} s")
    worst = max(r["oscillation"] for r in rows)
    return report("towed_sphere", {
        "case": "towed_sphere", "level": a.level,
        "resolution": "/".join(f"{r['cells_per_d']}" for r in rows) + " cells/d",
        "dofs": 0, "steps": sum(r["steps"] for r in rows),
        "wall_s": round(sum(r["wall_s"] for r in rows), 2), "error": worst, "rows": rows,
        "reference": "relative peak-to-peak drag over the last 2 d of travel",
        "ok": worst < 0.01,
    })


if __name__ == "__main__":
    main()
