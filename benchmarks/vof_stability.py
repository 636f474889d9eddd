"""Stability map of the two-phase coupling: where the method is known to fail.

The Martin & Moyce dam break to the end of its error window, T = t sqrt(2g/a)
= 3 (the front then runs as a thin tongue towards the far wall), swept over
CFL (0.1 - 2) x density ratio (1 - 1000: water 1000 kg/m^3 over air 1000/ratio)
at a/h = 8 with the default scheme; over CFL x resolution (a/h = 8, 12, 24) x
the grad-div constant c (0.1, the default, and 0.3) at ratio 1000, and the same
for the consistent inertia (c = 0.1); over the THINC strength beta (none, 1.5,
2.5, 4) and the alternative fluid schemes at ratio 1000, CFL 0.5, a/h = 8.
A run is stable when it reaches T = 3 with finite fields, alpha within
[-1e-3, 1 + 1e-3] and, for density ratios above 1, the front ahead of
Z = 1.5 (the collapse happened; at ratio 1 nothing drives it); otherwise the
table keeps the message it stopped with and the T it reached. Output: CSV
rows, the runs as JSON, a PNG map, and the JSON line of the benchmark
convention (error = fraction of unstable runs of the default scheme at CFL
<= 0.4, the dam-break benchmark's CFL, which must be 0).

What the map shows: the BDF2 form leaves a facet term [rho] (u.n) |u|^2/2 at
density jumps that only the grad-div term c rho h^2/dt (div u, div v) holds
(fedem.fluid.coupled). Its coefficient is c rho h |u| / CFL, so it weakens
both at larger CFL and on finer meshes. Measured at density ratio 1000: the
default (c = 0.1) holds to T = 3 up to CFL 0.5 at a/h = 8 and 12 and up to 0.4
at a/h = 24 (the next CFL of the sweep fails: 1, 1, 0.5); c = 0.3 holds up to
CFL 2, 1 and 0.5, for about a quarter more solve time. Density ratios up to
100 hold at every CFL up to 2 (a/h = 8). Outside, the velocity grows by a
fixed factor a step whatever dt (dt falls to dt_min) and the run stops with a
message naming step, time and CFL. The consistent inertia (fedem.vof.mass_flux:
energy-stable, its convection carried by the VOF's mass flux) holds at every
CFL up to 2 on every mesh (15 of 15 runs; 61 steps at a/h = 24, CFL 2), with
no-slip walls and without grad-div too, at about the BDF2 step's cost; its
front at T = 3 is 4.09-4.25 against BDF2's 3.83-4.03 (it does not brake).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import dam_break as case  # noqa: E402

from benchmarks._common import RESULTS, parse, report  # noqa: E402
from fedem import fluid, mesh  # noqa: E402
from fedem.fluid.ipcs import SolverDivergedError  # noqa: E402
from fedem.vof import THINC, measures  # noqa: E402
from fedem.vof.two_phase import Phases, TwoPhase  # noqa: E402

A, G = case.A, case.G
SCHEMES = {  # name: (TwoPhase keywords, wall condition)
    "coupled bdf2 grad-div 0.1, slip (default)": ({}, fluid.FreeSlip),
    "coupled bdf2 no grad-div, slip": ({"grad_div": 0.0}, fluid.FreeSlip),
    "coupled bdf2 grad-div 0.1, no-slip": ({}, fluid.NoSlip),
    "coupled energy grad-div 0.1, no-slip": ({"inertia": "energy"}, fluid.NoSlip),
    # momentum convected by the VOF's own mass flux (fedem.vof.mass_flux)
    "coupled consistent grad-div 0.1, slip": ({"inertia": "consistent"}, fluid.FreeSlip),
    "coupled consistent grad-div 0.1, no-slip": ({"inertia": "consistent"}, fluid.NoSlip),
    "coupled consistent no grad-div, slip": ({"inertia": "consistent", "grad_div": 0.0},
                                             fluid.FreeSlip),
    # gravity on the interface (fedem.vof.potential): exact still water, less robust here
    "coupled bdf2, interface gravity, slip": ({"gravity_form": "interface"}, fluid.FreeSlip),
    "ipcs variable pressure, slip": ({"solver": "ipcs", "pressure": "variable"},
                                     fluid.FreeSlip),
}
DEFAULT = next(iter(SCHEMES))
CONSISTENT = "coupled consistent grad-div 0.1, slip"
CFLS = (0.1, 0.25, 0.4, 0.5, 1.0, 2.0)
GRAD_DIV = (0.1, 0.3)  # the default c, and a stronger one
# a run: (scheme, density ratio, CFL, THINC beta, cells per a, grad-div c)
LEVELS = {
    "quick": {"runs": [(DEFAULT, 1000, c, 2.5, 8, 0.1) for c in (0.4, 1.0)]},
    "full": {"runs": list(dict.fromkeys(
        [(DEFAULT, r, c, 2.5, 8, 0.1) for r in (1, 10, 100, 1000) for c in CFLS]
        + [(DEFAULT, 1000, c, 2.5, n, g) for g in GRAD_DIV for n in (8, 12, 24)
           for c in CFLS[1:]]
        + [(CONSISTENT, 1000, c, 2.5, n, 0.1) for n in (8, 12, 24) for c in CFLS[1:]]
        + [(DEFAULT, 1000, 0.5, b, 8, 0.1) for b in (None, 1.5, 2.5, 4.0)]
        + [(s, 1000, 0.5, 2.5, 8, 0.1) for s in SCHEMES]))},
}
T_END = 3.0


def one(scheme: str, ratio: float, cfl: float, beta: float | None, cells_per_a: int = 8,
        grad_div: float = 0.1) -> dict:
    """One dam break to T_END: stable or not, and where it stopped."""
    kw, wall = SCHEMES[scheme]
    kw = {"grad_div": grad_div, **kw}  # a scheme's own constant stays (the ipcs one has none)
    dom = mesh.tank((case.L_TANK, case.H_TANK), A / cells_per_a)
    conds = [wall(tag=t) for t in ("left", "right", "bottom", "top")]
    tp = TwoPhase(dom, conds, gravity=(0.0, -G), phases=Phases(rho_air=1000.0 / ratio),
                  sharpening=None if beta is None else THINC(beta=beta),
                  time_stepping=fluid.TimeStepping(cfl=cfl, dt_max=0.05), **kw)
    tp.set_initial(measures.cell_fractions(tp.vof.faces, lambda x, y: (x < A) & (y < 2 * A)))
    tic, msg = time.perf_counter(), ""
    try:
        while tp.t * case.T_SCALE < T_END:
            tp.step()
    except SolverDivergedError as e:
        msg = str(e)
    Z = case.front(tp) / A
    st = tp.vof.stats()
    bounded = st["alpha_min"] >= -1e-3 and st["alpha_max"] <= 1 + 1e-3
    ok = not msg and bool(np.isfinite(Z)) and (Z > 1.5 or ratio == 1) and bounded
    return {"scheme": scheme, "ratio": ratio, "cfl": cfl, "beta": beta,
            "cells_per_a": cells_per_a, "grad_div": kw["grad_div"], "stable": ok,
            "alpha_min": st["alpha_min"], "alpha_max": st["alpha_max"],
            "T_reached": round(tp.t * case.T_SCALE, 3), "Z": round(Z, 3),
            "steps": tp.fluid.step_count, "wall_s": round(time.perf_counter() - tic, 2),
            "message": msg.splitlines()[0] if msg else "", "drift": st["drift"]}


def _is_main(r) -> bool:
    """A run of the default scheme and THINC strength at a/h = 8, c = 0.1."""
    return (r["scheme"] == DEFAULT and r["beta"] == 2.5 and r["cells_per_a"] == 8
            and r["grad_div"] == 0.1)


def plot(rows, path: Path) -> None:
    """Left: the default scheme over density ratio x CFL (a/h = 8); middle: over
    resolution and grad-div c x CFL (ratio 1000); right: the variants (THINC
    strength, fluid schemes) at ratio 1000, CFL 0.5, a/h = 8."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def cell(ax, x, y, r):
        ax.add_patch(plt.Rectangle((x, y), 1, 1, color="#4caf50" if r["stable"] else "#e53935",
                                   ec="white"))
        ax.text(x + 0.5, y + 0.5, "ok" if r["stable"] else f"T {r['T_reached']:.2f}",
                ha="center", va="center", fontsize=7)

    def grid(ax, cells, xs, ys, ylabels, title):
        for x, y, r in cells:
            cell(ax, xs.index(x), ys.index(y), r)
        ax.set_xlim(0, len(xs))
        ax.set_ylim(0, max(len(ys), 1))
        ax.set_xticks(np.arange(len(xs)) + 0.5, [f"{c:g}" for c in xs])
        ax.set_yticks(np.arange(len(ys)) + 0.5, ylabels, fontsize=8)
        ax.set_xlabel("CFL target")
        ax.set_title(title, fontsize=9)

    main_rows = [r for r in rows if _is_main(r)]
    ratios = sorted({r["ratio"] for r in main_rows})
    cfls = sorted({r["cfl"] for r in main_rows})
    res_rows = [r for r in rows if r["scheme"] in (DEFAULT, CONSISTENT) and r["beta"] == 2.5
                and r["ratio"] == 1000 and r["cfl"] != 0.1]
    short = {DEFAULT: "bdf2", CONSISTENT: "consistent"}
    res_keys = sorted({(short[r["scheme"]], r["grad_div"], r["cells_per_a"])
                       for r in res_rows})
    res_cfls = sorted({r["cfl"] for r in res_rows})
    variants = [r for r in rows if not (r["scheme"] == DEFAULT and r["beta"] == 2.5)
                and r["cells_per_a"] == 8 and r["cfl"] == 0.5 and r["ratio"] == 1000]
    fig, (a1, a2, a3) = plt.subplots(
        1, 3, figsize=(15, 3.9),
        gridspec_kw={"width_ratios": (max(len(cfls), 1), max(len(res_cfls), 1), 2.2)})
    grid(a1, [(r["cfl"], r["ratio"], r) for r in main_rows], cfls, ratios,
         [f"{x:g}" for x in ratios], "default (BDF2, grad-div c = 0.1, THINC 2.5), a/h = 8")
    a1.set_ylabel("density ratio")
    grid(a2, [(r["cfl"], (short[r["scheme"]], r["grad_div"], r["cells_per_a"]), r)
              for r in res_rows], res_cfls,
         res_keys, [f"{s} a/h {n}, c {g:g}" for s, g, n in res_keys],
         "ratio 1000: inertia, resolution and grad-div c")
    labels = [r["scheme"] if r["beta"] == 2.5 else f"default, THINC beta {r['beta']}"
              for r in variants]
    for i, r in enumerate(variants):
        cell(a3, 0, i, r)
    a3.set_xlim(0, 1)
    a3.set_ylim(0, max(len(variants), 1))
    a3.set_xticks([])
    a3.set_yticks(np.arange(len(variants)) + 0.5, labels, fontsize=7)
    a3.yaxis.tick_right()
    a3.set_title("ratio 1000, CFL 0.5, a/h = 8", fontsize=9)
    fig.suptitle(f"dam break to T = {T_END:g}: stable (green) or the T where it stopped",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> dict:
    a = parse("vof_stability", LEVELS, argv)
    p = LEVELS[a.level]
    tic = time.perf_counter()
    rows = [one(*run) for run in p["runs"]]
    png = RESULTS / f"vof_stability_{a.level}.png"
    if MPI.COMM_WORLD.rank == 0:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / f"vof_stability_{a.level}.json").write_text(json.dumps(rows, indent=1))
        plot(rows, png)
        for r in rows:
            print(r, flush=True)
    default = [r for r in rows if r["scheme"] == DEFAULT and r["beta"] == 2.5
               and r["grad_div"] == 0.1 and r["cfl"] <= 0.4]
    err = sum(not r["stable"] for r in default) / len(default)
    res = sorted({r["cells_per_a"] for r in rows})
    return report("vof_stability", {
        "case": "vof_stability", "level": a.level,
        "resolution": "a/h=" + ",".join(str(n) for n in res),
        "dofs": 0, "steps": sum(r["steps"] for r in rows),
        "wall_s": round(time.perf_counter() - tic, 2), "error": err,
        "reference": "stability of the default scheme at CFL <= 0.4 (all runs must be stable)",
        "ok": err == 0.0, "plot": str(png), "runs": rows})


if __name__ == "__main__":
    main()
