# %% [markdown]
"""Granular column collapse: run-out against aspect ratio, planar DEM.

What is shown: a column of dry grains, L0 wide and H0 high against a wall,
is released on a rough floor and spreads to a deposit of run-out L_inf.
Experiments in quasi-2-D channels (Lube et al. 2005, Phys. Rev. E 72,
041301; Lajeunesse et al. 2005, Phys. Fluids 17, 103302) find

    (L_inf - L0) / L0 = lambda1 a      for a = H0 / L0 below a0 ~ 2-3,
                      = lambda2 a^2/3  above,

with lambda1 = 1.2 (sand, rice, sugar) to 1.8 (glass beads) and lambda2 =
1.9 to 2.3; the mu(I) continuum of Lagree, Staron & Popinet (2011, J.
Fluid Mech. 686, 378) gives lambda1 = 2.2 (reference file:
demos/reference/granular_column_collapse_runout.csv, secondary quotes of
LSP 2011, Eq. 3.1). The sources disagree, so the file's lambda1 values
are used as a band, [1.2, 2.2], not as a point.

The scene: fedem's 2-D planar DEM (discs of unit depth), radii uniform in
[0.8, 1.2] R, Hertz-Mindlin with e = 0.5, mu = 0.5 (grains and floor) and
a rolling resistance mu_r = 0.1: round discs roll far more freely than
sand or beads, whose angularity and sliding contacts in a channel the
rolling torque stands for (the usual practice of 2-D DEM; its value is a
model choice stated here, not fitted to the answer). The column is first
poured and settled behind a gate at x = L0; the gate is then removed at
once (a lift faster than the collapse, as in the experiments). H0 is the
settled column's height (twice its centroid height) and L_inf the end of
the deposit: the farthest grain reached from the wall without a gap wider
than one grain diameter along the floor.

Run: ``python demos/column_collapse.py --level quick|full``. Quick runs
a = 1 and 2 with L0 = 16 grain diameters (270 and 530 discs, a few
seconds); full runs a = 0.5 ... 6 with L0 = 30 diameters. The error is
|lambda1 / 1.7 - 1|, lambda1 the least-squares slope of (L_inf - L0)/L0
against a over the columns with a <= 2.2 and 1.7 the middle of the band:
the demo asserts error <= 0.3, i.e. lambda1 inside [1.2, 2.2] (full also
reports lambda2 from the columns with a >= 2.8, against [1.9, 2.3]).
Measured: lambda1 = 1.96 at quick, in the upper half of the band, above
the experiments and near the continuum: round discs stay more mobile than
real grains even with the rolling torque. A single collapse is chaotic
(run-outs move by ~10 % with the packing), so the band is the fair test.
Full level (measured, not tuned): lambda1 = 2.25 (a = 0.54, 1.05, 2.07:
run-out / a = 1.76, 2.17, 2.30), just above the band, and the run-out
stays linear up to a = 4 (run-out / a = 2.34 at a = 3.07, 2.38 at 4.07,
2.12 at 6.1), so the a^2/3 fit gives lambda2 = 3.76 against 1.9-2.3. What
the reference file says exactly: the band's top, 2.2, is the mu(I)
continuum of LSP 2011, not an experiment; the experiments give 1.2 (sand)
and 1.8 (glass beads), the file's envelope at a = 2 is a run-out of
2.4-3.6 (fedem: 4.76), the transition a0 is 1.8-3.0, and the same
continuum has 3.9 a^0.7 above it, where fedem lies too (3.8). So these
round discs collapse like the continuum, about 25-30 % further than the
quasi-2-D experiments in both regimes. Candidate causes, none adopted:
the friction of the channel's side walls, which a 2-D DEM lacks; grains
rounder than sand; the front counting lone rolling discs within one
diameter of the deposit. Raising mu_r or the floor roughness until the
band is met would be fitting the answer. The file itself rates its
coefficients as secondary and partly inconsistent.
"stopped" also requires the deposit to end at least L0 short of the far
wall of the box (floor length L0 (3 + 6 a)). It ends with a PNG of the
deposits and of run-out against a with the reference bands.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from pathlib import Path

import numba
import numpy as np

from fedem import dem

REFERENCE = Path(__file__).parent / "reference" / "granular_column_collapse_runout.csv"
R = 1e-3  # mean grain radius, m
# E: the disc's unit-depth mass loads a sphere-law contact, so E is 3/(4 R)
# (per metre of depth) = 750 times a 3-D sphere's for the same overlaps:
# here those of 5 MPa spheres, below 1 % of R under the tallest column
RHO, E, NU, E_REST, MU, MU_R = 2500.0, 5e6 * 0.75 / R, 0.3, 0.5, 0.5, 0.1
G = 9.81
LEVELS = {
    "quick": dict(L0=16, aspects=(1.0, 2.0), tol=0.3),
    "full": dict(L0=30, aspects=(0.5, 1.0, 2.0, 3.0, 4.0, 6.0), tol=0.3),
}
REST = 1e-4  # mean kinetic energy per grain at rest, in m g R


# %% reference
def reference() -> dict:
    """{(dataset, coefficient): value} of the reference CSV (strings)."""
    with open(REFERENCE) as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        return {(r["dataset"], r["coefficient"]): r["value"] for r in rows}


def bands(ref: dict) -> dict:
    """Bands [min, max]: lambda1 over every planar source of the file
    (Lube 2005, Lajeunesse 2005, LSP 2011 continuum), lambda2 (a^2/3 law)
    over the two experiments."""
    lube, laj = "Lube2005_planar(sand;rice;sugar)", "Lajeunesse2005_planar(glass beads)"
    l1 = [float(ref[(k, "lambda1")]) for k in (lube, laj, "LSP2011_muI_continuum(Gerris)")]
    l2 = [float(ref[(k, "lambda2(a^2/3)")]) for k in (lube, laj)]
    return {"lambda1": [min(l1), max(l1)], "lambda2": [min(l2), max(l2)]}


# %% the scene
def material() -> dem.Material:
    return dem.Material(E=E, nu=NU, e=E_REST, mu=MU, mu_r=MU_R)


def walls(L0: float, height: float, length: float, gate: bool):
    """Left wall x = 0, floor y = 0 up to an end wall at x = length (no grain
    leaves the box), and the gate x = L0 (segments)."""
    V = [[0.0, height, 0.0], [0.0, 0.0, 0.0], [length, 0.0, 0.0], [length, height, 0.0]]
    F = [[0, 1], [1, 2], [2, 3]]
    if gate:
        V += [[L0, 0.0, 0.0], [L0, height, 0.0]]
        F += [[4, 5]]
    return np.array(V), np.array(F)


def column(L0: float, aspect: float, seed: int = 0) -> dem.ClumpSet:
    """Discs on a loose lattice filling [0, L0] up to about twice the target
    height (they compact as they settle). Radii uniform in [0.8, 1.2] R."""
    rng = np.random.default_rng(seed)
    n = int(round(0.83 * L0 * aspect * L0 / (math.pi * R * R * 1.0133)))  # 2-D packing ~0.83
    pitch = 2.0 * 1.2 * R * 1.02
    k = int(L0 // pitch)
    xs = (np.arange(k) + 0.5) * L0 / k
    rows = -(-n // k)
    X = np.array([[x + (0.25 * pitch if j % 2 else 0.0), 1.2 * R + j * pitch, 0.0]
                  for j in range(rows) for x in xs])[:n]
    X[:, 0] = np.minimum(X[:, 0], L0 - 1.25 * R)
    radii = rng.uniform(0.8, 1.2, n) * R
    templates = [dem.sphere(r, dim=2) for r in radii]
    return dem.ClumpSet.from_templates(templates, X, kind=np.arange(n), density=RHO)


def kinetic_per_grain(c) -> float:
    """Mean kinetic energy per grain in units of m g R."""
    kt, kr = c.kinetic_energy()
    return (kt + kr) / c.n_clumps / (np.mean(c.mass) * G * R)


def run_until_rest(d: dem.DEM, t_min: float, t_max: float, chunk: int = 500) -> bool:
    """Step until the grains are at rest (after t_min), or t_max; whether they stopped."""
    t0 = d.t
    while d.t - t0 < t_max:
        d.step(chunk)
        if d.t - t0 >= t_min and kinetic_per_grain(d.clumps) < REST:
            return True
    return False


# %% the run
def front(x, r, gap: float) -> float:
    """End of the deposit: from the wall, the farthest grain edge reached
    without a gap wider than `gap` along x."""
    order = np.argsort(x - r)
    reach = 0.0
    for i in order:
        if x[i] - r[i] > reach + gap:
            break
        reach = max(reach, x[i] + r[i])
    return reach


def collapse(L0_d: int, aspect: float) -> dict:
    """One column of width L0_d grain diameters: settle behind the gate,
    release, run to rest. Returns its measured a, run-out and final state."""
    L0 = L0_d * 2 * R
    c = column(L0, aspect)
    top = (c.x[:, 1] + c.radius).max() + 2 * R
    floor = L0 * (3.0 + 6.0 * aspect)  # far beyond the run-out: the end wall must stay unreached
    t0 = time.perf_counter()
    d = dem.DEM(c, material(), walls=walls(L0, top, floor, gate=True))
    settled = run_until_rest(d, 0.05, 1.0)
    steps = d.n_steps
    H0 = 2 * float(np.sum(c.volume * c.x[:, 1]) / np.sum(c.volume))
    c.v[:] = 0.0
    c.omega[:] = 0.0
    d = dem.DEM(c, material(), walls=walls(L0, top, floor, gate=False))
    stopped = run_until_rest(d, 4 * math.sqrt(H0 / G), 3.0)
    L_inf = front(c.x[:, 0], c.radius, 2 * R)
    # a deposit that reached the end wall would be measured short: refuse it
    stopped = bool(stopped and L_inf < floor - L0)
    return {"L0": L0, "H0": H0, "a": H0 / L0, "aspect_target": aspect, "L_inf": L_inf,
            "runout": (L_inf - L0) / L0, "grains": c.n_clumps, "steps": steps + d.n_steps,
            "settled": settled, "stopped": stopped, "wall_s": time.perf_counter() - t0,
            "x": c.x[:, :2].copy(), "r": c.radius.copy(), "dt": d.dt,
            "checksum": d.checksum()}


def fit_through_origin(a, y) -> float:
    """Least-squares slope of y = lambda a."""
    a, y = np.asarray(a), np.asarray(y)
    return float(a @ y / (a @ a))


def evaluate(runs: list, ref: dict) -> dict:
    """lambda1 (a <= 2.2), lambda2 (a >= 2.8, if any) and the error of lambda1."""
    b = bands(ref)
    lo = [r for r in runs if r["a"] <= 2.2]
    hi = [r for r in runs if r["a"] >= 2.8]
    lam1 = fit_through_origin([r["a"] for r in lo], [r["runout"] for r in lo])
    mid = 0.5 * sum(b["lambda1"])
    out = {"lambda1": lam1, "lambda1_band": b["lambda1"], "error": abs(lam1 / mid - 1),
           "lambda1_mid": mid}
    if hi:
        lam2 = fit_through_origin([r["a"] ** (2 / 3) for r in hi], [r["runout"] for r in hi])
        out.update(lambda2=lam2, lambda2_band=b["lambda2"])
    return out


def plot(runs: list, ev: dict, path: Path) -> None:
    """Final deposits (top) and run-out against a with the reference band (bottom)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    fig, axes = plt.subplots(len(runs) + 1, 1, figsize=(9, 2.2 * len(runs) + 3.2))
    for ax, r in zip(axes[:-1], runs, strict=True):
        L0 = r["L0"]
        ax.add_collection(EllipseCollection(2 * r["r"] / L0, 2 * r["r"] / L0, 0.0, units="xy",
                                            offsets=r["x"] / L0, transOffset=ax.transData,
                                            facecolors="tan", edgecolors="k", linewidths=0.2))
        ax.axvline(1.0, color="grey", ls=":", lw=1)
        ax.axvline(r["L_inf"] / L0, color="r", lw=1)
        ax.set_xlim(0, max(rr["L_inf"] for rr in runs) / L0 * 1.05)
        ax.set_ylim(0, 1.1 * r["H0"] / L0)
        ax.set_aspect("equal")
        ax.set_title(f"a = {r['a']:.2f}: (L - L0)/L0 = {r['runout']:.2f}", fontsize=9)
        ax.set_ylabel("y / L0")
    ax = axes[-1]
    a = np.linspace(0, max(r["a"] for r in runs) * 1.1, 50)
    lo, hi = ev["lambda1_band"]
    ax.fill_between(a, lo * a, hi * a, color="C0", alpha=0.2,
                    label=f"reference band, lambda1 a, lambda1 in [{lo}, {hi}]")
    l2lo, l2hi = bands(reference())["lambda2"]
    ax.fill_between(a, l2lo * a ** (2 / 3), l2hi * a ** (2 / 3), color="C1", alpha=0.2,
                    label=f"experiments, lambda2 a^2/3, lambda2 in [{l2lo}, {l2hi}]")
    ax.plot([r["a"] for r in runs], [r["runout"] for r in runs], "ko", label="fedem DEM (2-D)")
    ax.plot(a, ev["lambda1"] * a, "k--", lw=1, label=f"fit lambda1 = {ev['lambda1']:.2f}")
    ax.set_xlabel("a = H0 / L0")
    ax.set_ylabel("(L_inf - L0) / L0")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(level: str) -> tuple[list, dict]:
    p = LEVELS[level]
    runs = [collapse(p["L0"], a) for a in p["aspects"]]
    return runs, evaluate(runs, reference())


# %% main
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", choices=list(LEVELS), default="quick")
    ap.add_argument("--png", default=None, help="where to write the PNG (default "
                    "$FEDEM_RESULTS_DIR or benchmarks/results/column_collapse_LEVEL.png)")
    ap.add_argument("--threads", type=int, default=1,
                    help="numba threads (any count gives the same bits; threads that must "
                         "wait for a busy core slow the small kernels down)")
    a = ap.parse_args(argv)
    numba.set_num_threads(min(a.threads, numba.config.NUMBA_NUM_THREADS))
    from mpi4py import MPI  # the DEM is replicated: every rank runs, rank 0 reports

    runs, ev = run(a.level)
    # the replicated DEM: every rank must hold the same final states, bit for bit
    sums = MPI.COMM_WORLD.allgather([r["checksum"] for r in runs])
    identical = all(s == sums[0] for s in sums)
    if MPI.COMM_WORLD.rank == 0:
        print(f"{MPI.COMM_WORLD.size} rank(s), final states identical on every rank: "
              f"{identical}; checksums {[c[:16] for c in sums[0]]}")
        for r in runs:
            print(f"a = {r['a']:.3f} (target {r['aspect_target']}): (L - L0)/L0 = "
                  f"{r['runout']:.3f}, {r['grains']} grains, {r['steps']} steps, "
                  f"{r['wall_s']:.1f} s, settled {r['settled']}, stopped {r['stopped']}")
        out = Path(os.environ.get("FEDEM_RESULTS_DIR",
                                  Path(__file__).resolve().parents[1] / "benchmarks" / "results"))
        out.mkdir(parents=True, exist_ok=True)
        png = Path(a.png or out / f"column_collapse_{a.level}.png")
        plot(runs, ev, png)
        extra = f", lambda2 = {ev['lambda2']:.3f} (band {ev['lambda2_band']})" \
            if "lambda2" in ev else ""
        print(f"lambda1 = {ev['lambda1']:.3f} (reference band {ev['lambda1_band']}){extra}; "
              f"error |lambda1/{ev['lambda1_mid']:.2f} - 1| = {ev['error']:.3f} "
              f"(tolerance {LEVELS[a.level]['tol']}); plot {png}")
    assert identical, sums
    assert all(r["settled"] and r["stopped"] for r in runs), "a column did not come to rest"
    assert ev["error"] <= LEVELS[a.level]["tol"], ev
    return ev


if __name__ == "__main__":
    main()
