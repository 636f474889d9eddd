"""Coupling stability map: a sphere released in water, light to heavy.

The sphere of demos/falling_sphere.py (d = 1.67 mm, axisymmetric, 6 cells
per diameter) starts at rest in the middle of the water column with
density ratio rho_p/rho_f in {0.1, 0.3, 0.5, 0.8, 1.2, 2, 3}, and runs for
0.15 s (or until it comes within 3 d of the bottom or the top): it rises or
sinks at its terminal speed (Re up to ~150). A run is stable if it gets
there without fedem.coupling.CouplingUnstableError (a body acceleration
that flips sign and grows, step after step) or a fluid blow-up; the message
of a stopped run is recorded.

Swept (full): the density ratio x kappa {0.1, 1} x fluid CFL {0.25, 0.5, 1}
without the light-body remedy (virtual_mass 0), and the density ratio x
virtual_mass {0.5, 1} at kappa 1, CFL 0.5. The PNG map
(results/coupling_stability_full.png) shows which runs held.
quick (in the test suite): density ratio 0.3 with and without virtual mass.
JSON ``error`` = the fraction of runs of the default settings (kappa 1, CFL 0.5,
virtual_mass 1) that stopped, so 0 when the remedy holds over the whole range.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import falling_sphere as case  # noqa: E402

from benchmarks._common import RESULTS, parse, report  # noqa: E402
from fedem.fluid.ipcs import SolverDivergedError  # noqa: E402

RATIOS = (0.1, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0)
DEFAULT = {"kappa": 1.0, "cfl": 0.5, "virtual_mass": 1.0}
T_END = 0.15  # s
CELLS = 6
Z0 = 0.02  # m, mid-height of the water column


def sweep(level: str) -> list[dict]:
    if level == "quick":
        return [{"ratio": 0.3, **DEFAULT}, {"ratio": 0.3, **DEFAULT, "virtual_mass": 0.0}]
    runs = [{"ratio": r, "kappa": k, "cfl": c, "virtual_mass": 0.0}
            for r in RATIOS for k in (0.1, 1.0) for c in (0.25, 0.5, 1.0)]
    runs += [{"ratio": r, "kappa": 1.0, "cfl": 0.5, "virtual_mass": m}
             for r in RATIOS for m in (0.5, 1.0)]
    return runs


def one(run: dict) -> dict:
    """One release; returns the run with stable, message, t, steps, v_max."""
    domain, cp = case.build("seed", CELLS, kappa=run["kappa"],
                            virtual_mass=run["virtual_mass"], rho_p=1000.0 * run["ratio"],
                            z0=Z0, cfl=run["cfl"])
    c = cp.dem.clumps
    top = domain.mesh.comm.allreduce(domain.mesh.geometry.x[:, 1].max(), op=MPI.MAX)
    margin = case.WALL_DISTANCE * case.D
    msg, vmax = "", 0.0
    tic = time.perf_counter()
    try:
        while cp.t < T_END and margin < c.x[0, 2] < top - margin:
            cp.step()
            vmax = max(vmax, abs(float(c.v[0, 2])))
    except SolverDivergedError as e:
        msg = str(e)
    return {**run, "stable": not msg, "message": msg, "t": cp.t, "steps": cp.step_count,
            "v_max": vmax, "wall_s": time.perf_counter() - tic}


def chart(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = sorted({(r["virtual_mass"], r["kappa"], r["cfl"]) for r in rows})
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(labels) + 1.5))
    for j, lab in enumerate(labels):
        for r in rows:
            if (r["virtual_mass"], r["kappa"], r["cfl"]) == lab:
                ax.plot(RATIOS.index(r["ratio"]), j, "o" if r["stable"] else "x",
                        color="tab:green" if r["stable"] else "tab:red", ms=9)
    ax.set_xticks(range(len(RATIOS)), [f"{r:g}" for r in RATIOS])
    ax.set_yticks(range(len(labels)), [f"C_V {m:g}, kappa {k:g}, CFL {c:g}"
                                       for m, k, c in labels])
    ax.set_xlabel("density ratio rho_p / rho_f")
    ax.set_title("sphere released in water: o stable, x stopped")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> dict:
    a = parse("coupling_stability", ("quick", "full"), argv)
    tic = time.perf_counter()
    rows = [one(r) for r in sweep(a.level)]
    wall = time.perf_counter() - tic
    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        for r in rows:
            print(f"ratio {r['ratio']:4g}  kappa {r['kappa']:4g}  CFL {r['cfl']:4g}  "
                  f"C_V {r['virtual_mass']:3g}: {'stable' if r['stable'] else 'STOPPED'}"
                  f"  t {r['t']:.3f} s, {r['steps']} steps, v_max {r['v_max']:.4f} m/s"
                  + (f"  -- {r['message']}" if r["message"] else ""))
        if a.level == "full":
            RESULTS.mkdir(parents=True, exist_ok=True)
            chart(rows, RESULTS / "coupling_stability_full.png")
    default = [r for r in rows if all(r[k] == v for k, v in DEFAULT.items())]
    failed = sum(not r["stable"] for r in default)
    return report("coupling_stability", {
        "case": "coupling_stability", "level": a.level, "resolution": f"{CELLS} cells/d",
        "dofs": 0, "steps": sum(r["steps"] for r in rows), "wall_s": round(wall, 2),
        "error": failed / max(len(default), 1),
        "runs": [{k: r[k] for k in ("ratio", "kappa", "cfl", "virtual_mass", "stable", "t",
                                    "steps", "v_max", "message")} for r in rows],
        "reference": "stability: no CouplingUnstableError or blow-up to t = 0.15 s",
        "ok": failed == 0,
    })


if __name__ == "__main__":
    main()
