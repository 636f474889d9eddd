"""Dam break: the collapse of a water column (Martin & Moyce 1952), 2-D, water/air.

A column of width a and height 2a (n^2 = 2, a = 2.25 in = 0.05715 m) stands
against the back wall of a closed 5a x 3a tank and is released at t = 0.
Shown: the surge front Z = x/a against T = n t sqrt(g/a) = t sqrt(2g/a)
(the n^2 = 2 scaling of the reference's header), compared with the
experiment's table values (demos/reference/martin_moyce_1952_n2_2_surge_front.csv,
MM52_table_mean_via_bbfe_mlflow, a = 2.25 in). Error = RMS of the relative front
error over the reference points with T in [0.5, 3], without a time shift.
Simulations lead this experiment early on (the gate took time to lift); Lethe
(examples/multiphysics/dam-break) shifts its simulated T by +0.175 before
comparing. That figure is reported alongside as `error_gate_shifted`, never
as the error.

Model: fedem.vof.two_phase (DG0 VOF with THINC, conservative face fluxes, the
monolithic Taylor-Hood solver with grad-div). Walls are free-slip: the
experiment's boundary layer (Re = a sqrt(g a)/nu ~ 4e4) is far thinner than a
cell, and a no-slip floor at a/h = 12 acts as an unresolved wall friction.
Run: python demos/dam_break.py --level quick|full

Case "obstacle" (--case obstacle --level quarter|half|quick|2x|4x): OpenFOAM's damBreak
tutorial (interFoam/laminar/damBreak, interIsoFoam/damBreak; v1912): a tank
0.584 m x 0.584 m, a water column 0.1461 m wide x 0.292 m high at the left wall
(n^2 = 2 again, a = 0.1461 m), an obstacle x in [0.292, 0.316] m, 0.048 m high,
on the floor (blockMeshDict: scale 0.146, x = 2 .. 2.16438, y = 0 .. 0.32876).
Run to the tutorial's t = 1 s on fedem.mesh.sites.dam_break_tank at about the
tutorial's 2268 cells (quick), at 2x and 4x refinement of the element size, and
at a half and a quarter of it (the cheap end of the speed-accuracy chart; the
quarter level has two cells across the column). Scheme: the consistent inertia
(fedem.vof.mass_flux: momentum moved by the VOF's mass flux, energy-stable and
without the energy form's brake on newly wetted cells) at fluid CFL 4 (dt_max
0.05 s), the VOF sub-cycled under its own CFL 1 (the tutorial: maxCo 10,
maxAlphaCo 0.5; our SSP-RK3 keeps alpha bounded up to 1, and 0.5 gave the same
front to 3 digits at the quarter level for 1.5x the wall time); the fluid's
linear systems by MUMPS at every level (faster than the block solve at CFL 4).
Reported: cells, steps, wall time, volume drift, alpha bounds and the front
x(t) (front(), the whole-domain leading edge) until it reaches the obstacle;
the arrival time is when the front comes within h/2 of the obstacle face. The
front before the obstacle is compared with Martin & Moyce (a = 0.1461 m).
Conditions: the tutorial's no-slip walls (obstacle faces included; 0/U: fixedValue
0), fluid.OpenTop at the top (its open atmosphere). Free-slip walls (walls=
"freeslip", the levels' choice while they ran BDF2) gave front errors of 8.3, 7.6,
14.2, 16.5, 17.5 % from quarter to 4x, against 9.3, 5.8, 11.7, 14.5, 15.9 % with
no-slip (interIsoFoam: 12.5, 16.0, 19.3, 16.3, 15.7 %). The energy-stable inertia
at CFL 1 (the levels' scheme before this one) gave front errors of 3.4-5.9 %, lower than the
consistent inertia's 8-17 %, because its brake on newly wetted cells slows a
front that leads the experiment (the gate); the consistent fronts converge to
interIsoFoam's (16.5 against 16.3 % at 2x; README). Tried first, quick level,
CFL 0.4: the tutorial's no-slip walls with the default BDF2 inertia diverge at
t = 0.160 s (open or closed top), just after the front reaches the obstacle (t
= 0.133 s); free slip + BDF2 at t = 0.152 s; the energy-stable inertia lasts
longest. Without backflow stabilisation on the open top it stopped at t = 0.37
s: air flowing in at the top gained kinetic energy through the convection's
boundary term and grew by a fixed factor per step however small dt. With
fedem.fluid.coupled's backflow term (on by default) the quick level runs to t =
1 s (1472 steps at CFL 0.4; water leaves only as splashes over the top, the
volume balance closes to 1e-13); BDF2 + free slip still stops, at t = 0.105 s
with gravity_form="interface".
`stable` and `message` say where a run stopped.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fedem import diagnostics, fluid, mesh
from fedem.mesh import sites
from fedem.vof import measures
from fedem.vof.two_phase import TwoPhase

A = 0.05715  # m, the column width (2.25 in)
G = 9.81
L_TANK, H_TANK = 5.0 * A, 3.0 * A
REF = Path(__file__).parent / "reference" / "martin_moyce_1952_n2_2_surge_front.csv"
LEVELS = {
    "quick": {"cells_per_a": 12, "cfl": 0.4, "tol": 0.10},
    "full": {"cells_per_a": 24, "cfl": 0.4, "tol": 0.05},
}
T_WINDOW = (0.5, 3.0)
GATE_SHIFT = 0.175  # Lethe's time correction of the simulated T (see the docstring)
T_SCALE = np.sqrt(2.0 * G / A)  # T = t * T_SCALE


def reference() -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of the Martin & Moyce table means for a = 2.25 in, n^2 = 2."""
    rows = [r for r in csv.DictReader(line for line in open(REF) if not line.startswith("#"))
            if r["source"] == "MM52_table_mean_via_bbfe_mlflow" and r["a_in"] == "2.25"]
    return (np.array([float(r["T"]) for r in rows]), np.array([float(r["Z"]) for r in rows]))


def front(tp: TwoPhase) -> float:
    """Leading edge x (m) of the water: the furthest alpha = 1/2 crossing between
    neighbouring cell centroids (linear in between), over all ranks."""
    f = tp.vof.faces
    a = tp.vof.cell_values()
    ni = f.n_interior
    c0, c1 = f.cells[:ni, 0], f.cells[:ni, 1]
    a0, a1 = a[c0], a[c1]
    cross = (a0 - 0.5) * (a1 - 0.5) <= 0.0
    cross &= a0 != a1
    s = (0.5 - a0[cross]) / (a1[cross] - a0[cross])
    x = f.centroid[c0[cross], 0] + s * (f.centroid[c1[cross], 0] - f.centroid[c0[cross], 0])
    wet = f.centroid[: f.n_owned][a[: f.n_owned] >= 0.5, 0]
    local = max(x.max(initial=0.0), wet.max(initial=0.0))
    return float(diagnostics.global_max(MPI.COMM_WORLD, [local])[0])


# OpenFOAM damBreak (setFieldsDict box, blockMeshDict obstacle), m
OBS_COLUMN = (0.1461, 0.292)
OBS_X0 = sites.DAM_BREAK_TANK["obstacle"][0]
OBS_T_END = 1.0
OBS_H0 = 0.0195  # element size of the quick level: ~2300 triangles, as the tutorial's 2268
# Fluid CFL 4 (the consistent inertia is energy-stable, the implicit solve has no
# CFL limit); the VOF sub-cycles under its own CFL (OBSTACLE_SCHEME). Measured at
# CFL 2 (dt_max 0.02 s): front errors 4.1, 9.0, 13.9 % (quarter, half, quick)
# against 8.3, 7.6, 14.2 % at CFL 4, for twice the steps.
OBS_STEPPING = {"cfl": 4.0, "dt_max": 0.05}  # dt_max in s
OBSTACLE_LEVELS = {  # refine: the OpenFOAM peer's mesh, x its 2268 cells
    name: {"h": OBS_H0 / r, "refine": r, **OBS_STEPPING}
    for name, r in (("quarter", 0.25), ("half", 0.5), ("quick", 1), ("2x", 2), ("4x", 4))
}
WALLS = {"noslip": fluid.NoSlip, "freeslip": fluid.FreeSlip}  # walls= of run, run_obstacle
OBSTACLE_WALLS = "noslip"  # as the tutorial's 0/U
OBSTACLE_TOP = "open"
# linear="lu" (MUMPS) at every level: at CFL 4 the block solve's Krylov iterations grow
# with dt, and the LU was 1.24x faster at 2x (56.8 against 70.4 s) and 1.31x at 4x
# (542 against 712 s, 153k unknowns, 0.8 GB), the front the same to 1e-5
OBSTACLE_SCHEME: dict = {"inertia": "consistent", "vof_cfl": 1.0, "linear": "lu"}
OBS_TAGS = ("left", "right", "bottom", "obstacle_left", "obstacle_top", "obstacle_right")


def run_obstacle(level: str, progress: bool = True, walls: str = OBSTACLE_WALLS,
                 top: str = OBSTACLE_TOP, t_end: float = OBS_T_END,
                 scheme: dict | None = None, cfl: float | None = None) -> dict:
    """OpenFOAM's damBreak with fedem to t_end (s). walls: "noslip" or "freeslip";
    top: "open" (fluid.OpenTop) or "closed" (free slip); scheme: TwoPhase keywords
    (default OBSTACLE_SCHEME); cfl overrides the level's. A run that diverges stops
    there: `stable` False and `message` says why (the arrays hold what was reached).
    Volume: drift (V - V0)/V0 at the end and when the front reaches the obstacle
    (drift_arrival), balance = drift with the open top's in/outflow accounted."""
    from fedem.fluid.ipcs import SolverDivergedError

    p = OBSTACLE_LEVELS[level]
    dom = sites.dam_break_tank(p["h"], column=OBS_COLUMN)
    wall = WALLS[walls]
    conds = [wall(tag=t) for t in OBS_TAGS]
    conds.append(fluid.OpenTop(tag="top") if top == "open" else fluid.FreeSlip(tag="top"))
    tp = TwoPhase(dom, conds, gravity=(0.0, -G),
                  time_stepping=fluid.TimeStepping(cfl=cfl or p["cfl"], dt_max=p["dt_max"]),
                  **(OBSTACLE_SCHEME if scheme is None else scheme))
    f = tp.vof.faces
    a, b = OBS_COLUMN
    tp.set_initial(measures.cell_fractions(f, lambda x, y: (x < a) & (y < b)))
    t, x, msg = [0.0], [front(tp)], ""
    drift_arrival = None
    tic = time.perf_counter()
    try:
        while tp.t < t_end - 1e-9:
            s = tp.step()
            t.append(tp.t)
            x.append(front(tp))
            if drift_arrival is None and x[-1] >= OBS_X0 - 0.5 * p["h"]:
                drift_arrival = tp.vof.stats()["drift"]
            if progress and MPI.COMM_WORLD.rank == 0 and s.step % 50 == 0:
                print(f"step {s.step:5d}  t {tp.t:.4f}  dt {s.dt:.2e}  CFL {s.cfl:.2f}  "
                      f"x_front {x[-1]:.4f}", flush=True)
    except SolverDivergedError as e:
        msg = str(e).splitlines()[0]
    st = tp.vof.stats()
    res = {"t": np.array(t), "x": np.array(x), "wall_s": time.perf_counter() - tic,
           "steps": tp.fluid.step_count, "cells": dom.cell_count(),
           "dofs": tp.fluid.n_dofs,
           "volume_drift": st["drift"], "outflow": st["outflow"], "balance": st["balance"],
           "drift_arrival": drift_arrival,
           "alpha_min": st["alpha_min"], "alpha_max": st["alpha_max"], "h": p["h"],
           "walls": walls, "top": top, "t_reached": tp.t, "message": msg,
           "stable": not msg and tp.t >= t_end - 1e-9}
    res.update(arrival(res["t"], res["x"], p["h"]))
    return res


def arrival(t: np.ndarray, x: np.ndarray, h: float) -> dict:
    """The front's arrival at the obstacle: the first time x reaches OBS_X0 - h/2
    (linear in t), the same in T = t sqrt(2g/a) for a = the column width, and
    Martin & Moyce's T at that Z."""
    a = OBS_COLUMN[0]
    x_arr = OBS_X0 - 0.5 * h
    hit = np.nonzero(x >= x_arr - 1e-6)[0]  # a cell centre at x_arr counts
    if len(hit) == 0 or hit[0] == 0:
        t_arr = float("nan")
    else:
        i = hit[0]
        t_arr = float(t[i - 1] + (x_arr - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1]))
    Tr, Zr = reference()
    scale = np.sqrt(2.0 * G / a)
    return {"t_arrival": t_arr, "T_arrival": t_arr * scale, "x_arrival": x_arr,
            "T_arrival_ref": float(np.interp(x_arr / a, Zr, Tr))}


def obstacle_front(res: dict) -> dict:
    """Z = x/a at Martin & Moyce's reference T before the obstacle (Z_ref < the
    arrival Z) and in T >= 0.5, a = the column width; relative errors."""
    a = OBS_COLUMN[0]
    Tr, Zr = reference()
    keep = (Tr >= T_WINDOW[0]) & (Zr < res["x_arrival"] / a)
    Z = np.interp(Tr[keep], res["t"] * np.sqrt(2.0 * G / a), res["x"] / a)
    return {"T": Tr[keep], "Z_ref": Zr[keep], "Z": Z, "rel": (Z - Zr[keep]) / Zr[keep]}


def run(level: str, progress: bool = True, snapshots=(0.5, 1.5, 2.5), inertia: str = "bdf2",
        walls: str = "freeslip", cfl: float | None = None) -> dict:
    """Martin & Moyce at a level of LEVELS: T, Z = x/a of the front, the water at the
    snapshot T, cells, steps, wall time (s), volume drift, alpha bounds. inertia: the
    TwoPhase inertia ("bdf2", the default; "energy"; "consistent"); walls: "freeslip"
    (default) or "noslip" on the floor and the side walls (the lid stays free-slip);
    cfl overrides the level's fluid CFL."""
    p = LEVELS[level]
    h = A / p["cells_per_a"]
    dom = mesh.tank((L_TANK, H_TANK), h)
    wall = WALLS[walls]
    conds = [wall(tag=t) for t in ("left", "right", "bottom")] + [fluid.FreeSlip(tag="top")]
    tp = TwoPhase(dom, conds, gravity=(0.0, -G), inertia=inertia,
                  time_stepping=fluid.TimeStepping(cfl=cfl or p["cfl"], dt_max=1e-3))
    f = tp.vof.faces
    tp.set_initial(measures.cell_fractions(f, lambda x, y: (x < A) & (y < 2 * A)))
    T, Z, shots = [0.0], [front(tp) / A], {}
    todo = sorted(snapshots)
    tic = time.perf_counter()
    while tp.t * T_SCALE < T_WINDOW[1] + 0.05:
        s = tp.step()
        T.append(tp.t * T_SCALE)
        Z.append(front(tp) / A)
        if todo and T[-1] >= todo[0]:
            shots[todo.pop(0)] = tp.vof.cell_values()[: f.n_owned].copy()
        if progress and MPI.COMM_WORLD.rank == 0 and s.step % 25 == 0:
            print(f"step {s.step:5d}  T {T[-1]:.3f}  dt {s.dt:.2e}  CFL {s.cfl:.2f}  "
                  f"Z {Z[-1]:.3f}", flush=True)
    st = tp.vof.stats()
    return {"T": np.array(T), "Z": np.array(Z), "wall_s": time.perf_counter() - tic,
            "steps": tp.fluid.step_count, "cells": dom.cell_count(),
            "dofs": tp.fluid.n_dofs,
            "volume_drift": st["drift"], "alpha_min": st["alpha_min"],
            "alpha_max": st["alpha_max"], "h": h, "shots": shots, "faces": f}


def errors(res: dict, ref=None) -> dict:
    """Relative front errors at the reference points with T in T_WINDOW, their RMS,
    and the RMS with the simulated T shifted by GATE_SHIFT (Lethe's correction)."""
    Tr, Zr = reference() if ref is None else ref
    keep = (Tr >= T_WINDOW[0]) & (Tr <= T_WINDOW[1])
    Zs = np.interp(Tr[keep], res["T"], res["Z"])
    rel = (Zs - Zr[keep]) / Zr[keep]
    shifted = np.interp(Tr[keep], res["T"] + GATE_SHIFT, res["Z"])
    rel_s = (shifted - Zr[keep]) / Zr[keep]
    return {"T": Tr[keep], "Z_ref": Zr[keep], "Z": Zs, "rel": rel,
            "rms": float(np.sqrt(np.mean(rel**2))),
            "rms_gate_shifted": float(np.sqrt(np.mean(rel_s**2)))}


def plot(res: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    Tr, Zr = reference()
    shots = res["shots"]
    fig = plt.figure(figsize=(10, 6.5))
    grid = fig.add_gridspec(2, max(len(shots), 1), height_ratios=(1.4, 1.0))
    ax = fig.add_subplot(grid[0, :])
    axes = [ax] + [fig.add_subplot(grid[1, i]) for i in range(len(shots))]
    ax.plot(res["T"], res["Z"], "-", label=f"fedem, a/h = {A / res['h']:.0f}")
    ax.plot(Tr, Zr, "o", label="Martin & Moyce 1952 (n^2 = 2, a = 2.25 in)")
    ax.set_xlim(0, 3.2)
    ax.set_ylim(1, 4.2)
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("Z = x/a")
    ax.legend(loc="upper left")
    f = res["faces"]
    v = f.vertices[: f.n_owned].reshape(-1, 2) / A
    tri = mtri.Triangulation(v[:, 0], v[:, 1], np.arange(len(v)).reshape(-1, 3))
    for axi, (Ts, al) in zip(axes[1:], sorted(shots.items()), strict=True):
        axi.tripcolor(tri, facecolors=al, cmap="Blues", vmin=0, vmax=1)
        axi.set_aspect("equal")
        axi.set_title(f"alpha at T = {Ts}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main_obstacle(level: str) -> dict:
    res = run_obstacle(level)
    mm = obstacle_front(res)
    if MPI.COMM_WORLD.rank == 0:
        for T, zr, z, r in zip(mm["T"], mm["Z_ref"], mm["Z"], mm["rel"], strict=True):
            print(f"T {T:.2f}  Z_ref {zr:.2f}  Z {z:.3f}  ({100 * r:+.1f} %)")
        print(f"cells {res['cells']}, steps {res['steps']}, wall {res['wall_s']:.0f} s, "
              f"volume drift {res['volume_drift']:.1e}, walls {res['walls']}, top {res['top']}")
        print(f"front at the obstacle (x = {res['x_arrival']:.4f} m) at t = "
              f"{res['t_arrival']:.4f} s, T = {res['T_arrival']:.3f} "
              f"(Martin & Moyce {res['T_arrival_ref']:.3f})")
        print(f"reached t = {res['t_reached']:.3f} s of {OBS_T_END} s"
              + (f": {res['message']}" if res["message"] else ""))
        rms = float(np.sqrt(np.mean(mm["rel"] ** 2)))
        print(f"error (RMS relative front error before the obstacle): {100 * rms:.2f} %")
    return {"res": res, "front": mm}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=("martin_moyce", "obstacle"), default="martin_moyce")
    ap.add_argument("--level", default="quick",
                    help="quick|full; obstacle: quarter|half|quick|2x|4x")
    ap.add_argument("--png", default=None)
    a = ap.parse_args(argv)
    if a.case == "obstacle":
        return main_obstacle(a.level)
    if a.level not in LEVELS:
        ap.error(f"--level must be one of {list(LEVELS)}")
    res = run(a.level)
    err = errors(res)
    if MPI.COMM_WORLD.rank == 0:
        png = Path(a.png or f"dam_break_{a.level}.png")
        plot(res, png)
        for T, zr, z, r in zip(err["T"], err["Z_ref"], err["Z"], err["rel"], strict=True):
            print(f"T {T:.2f}  Z_ref {zr:.2f}  Z {z:.3f}  ({100 * r:+.1f} %)")
        print(f"cells {res['cells']}, steps {res['steps']}, wall {res['wall_s']:.0f} s, "
              f"volume drift {res['volume_drift']:.1e}; picture {png}")
        print(f"(with Lethe's gate shift T + {GATE_SHIFT}: "
              f"{100 * err['rms_gate_shifted']:.2f} %)")
        print(f"error (RMS relative front error, T in [0.5, 3]): {100 * err['rms']:.2f} %")
    return {"res": res, "err": err}


if __name__ == "__main__":
    main()
