"""Stability map of the two-phase coupling: where the method is known to fail.

A short Martin & Moyce dam break (a/h = 8, to T = t sqrt(2g/a) = 2), swept over
CFL (0.1 - 2) x density ratio (1 - 1000: water 1000 kg/m^3 over air 1000/ratio)
with the default scheme, over the THINC strength beta (none, 1.5, 2.5, 4) at
ratio 1000, and over the alternative fluid schemes at ratio 1000, CFL 0.4.
A run is stable when it reaches T = 2 with finite fields, alpha within
[-1e-3, 1 + 1e-3] and, for density ratios above 1, the front ahead of
Z = 1.5 (the collapse happened; at ratio 1 nothing drives it); otherwise the
table keeps the message it stopped with and the T it reached. Output: CSV
rows, the runs as JSON, a PNG map, and the JSON
line of the benchmark convention (error = fraction of unstable runs of the
default scheme, which must be 0).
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
    # gravity on the interface (fedem.vof.potential): exact still water, less robust here
    "coupled bdf2, interface gravity, slip": ({"gravity_form": "interface"}, fluid.FreeSlip),
    "ipcs variable pressure, slip": ({"solver": "ipcs", "pressure": "variable"},
                                     fluid.FreeSlip),
}
DEFAULT = next(iter(SCHEMES))
LEVELS = {
    "quick": {"runs": [(DEFAULT, 1000, c, 2.5) for c in (0.4, 1.0)]},
    "full": {"runs": list(dict.fromkeys(
        [(DEFAULT, r, c, 2.5) for r in (1, 10, 100, 1000) for c in (0.1, 0.25, 0.5, 1.0, 2.0)]
        + [(DEFAULT, 1000, 0.5, b) for b in (None, 1.5, 2.5, 4.0)]
        + [(s, 1000, 0.5, 2.5) for s in SCHEMES]))},
}
T_END, CELLS_PER_A = 2.0, 8


def one(scheme: str, ratio: float, cfl: float, beta: float | None) -> dict:
    kw, wall = SCHEMES[scheme]
    dom = mesh.tank((case.L_TANK, case.H_TANK), A / CELLS_PER_A)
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
    return {"scheme": scheme, "ratio": ratio, "cfl": cfl, "beta": beta, "stable": ok,
            "alpha_min": st["alpha_min"], "alpha_max": st["alpha_max"],
            "T_reached": round(tp.t * case.T_SCALE, 3), "Z": round(Z, 3),
            "steps": tp.fluid.step_count, "wall_s": round(time.perf_counter() - tic, 2),
            "message": msg.splitlines()[0] if msg else "", "drift": st["drift"]}


def plot(rows, path: Path) -> None:
    """Left: the default scheme over density ratio x CFL; right: the variants
    (THINC strength, fluid schemes) at ratio 1000, CFL 0.5."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def cell(ax, x, y, r):
        ax.add_patch(plt.Rectangle((x, y), 1, 1, color="#4caf50" if r["stable"] else "#e53935",
                                   ec="white"))
        ax.text(x + 0.5, y + 0.5, "ok" if r["stable"] else f"T {r['T_reached']:.2f}",
                ha="center", va="center", fontsize=8)

    main_rows = [r for r in rows if r["scheme"] == DEFAULT and r["beta"] == 2.5]
    ratios = sorted({r["ratio"] for r in main_rows})
    cfls = sorted({r["cfl"] for r in main_rows})
    variants = [r for r in rows if not (r["scheme"] == DEFAULT and r["beta"] == 2.5)]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6),
                                 gridspec_kw={"width_ratios": (max(len(cfls), 1), 2.2)})
    for r in main_rows:
        cell(a1, cfls.index(r["cfl"]), ratios.index(r["ratio"]), r)
    a1.set_xlim(0, len(cfls))
    a1.set_ylim(0, len(ratios))
    a1.set_xticks(np.arange(len(cfls)) + 0.5, [f"{c:g}" for c in cfls])
    a1.set_yticks(np.arange(len(ratios)) + 0.5, [f"{r:g}" for r in ratios])
    a1.set_xlabel("CFL target")
    a1.set_ylabel("density ratio")
    a1.set_title("default: coupled BDF2, grad-div 0.1, THINC 2.5", fontsize=9)
    labels = [r["scheme"] if r["beta"] == 2.5 else f"default, THINC beta {r['beta']}"
              for r in variants]
    for i, r in enumerate(variants):
        cell(a2, 0, i, r)
    a2.set_xlim(0, 1)
    a2.set_ylim(0, max(len(variants), 1))
    a2.set_xticks([])
    a2.set_yticks(np.arange(len(variants)) + 0.5, labels, fontsize=7)
    a2.yaxis.tick_right()
    a2.set_title("ratio 1000, CFL 0.5", fontsize=9)
    fig.suptitle(f"dam break a/h = {CELLS_PER_A} to T = {T_END}: stable (green) or the T "
                 "where it stopped", fontsize=9)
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
    default = [r for r in rows if r["scheme"] == DEFAULT and r["beta"] == 2.5 and r["cfl"] <= 1.0]
    err = sum(not r["stable"] for r in default) / len(default)
    return report("vof_stability", {
        "case": "vof_stability", "level": a.level, "resolution": f"a/h={CELLS_PER_A}",
        "dofs": 0, "steps": sum(r["steps"] for r in rows),
        "wall_s": round(time.perf_counter() - tic, 2), "error": err,
        "reference": "stability of the default scheme at CFL <= 1 (all runs must be stable)",
        "ok": err == 0.0, "plot": str(png), "runs": rows})


if __name__ == "__main__":
    main()
