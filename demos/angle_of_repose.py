# %% [markdown]
"""Angle of repose: a pile of spheres against LIGGGHTS, and a pile of rocks.

What is shown: a column of grains settled inside a vertical cylinder of
diameter D0 (a 24-sided prism of wall triangles) on a rough floor (a grid
of pyramids, see :func:`floor`) is released by lifting the cylinder slowly,
at LIFT = 0.05 m/s against sqrt(g d) = 0.14 m/s (the "lifted cylinder"
test of DEM material calibration), and the grains flow out into a conical
pile. Its angle of repose is measured from the final surface profile.

There is no experiment in ../shared/reference for this, so the reference
is the peer: the same release of spheres (the same settled particles, the
same floor and cylinder STL and lift, LIGGGHTS ``move/mesh``, the same
Hertz-Mindlin law with tangential history, e = 0.5, mu = 0.5, and the same
constant-directional rolling torque, LIGGGHTS ``rolling_friction cdt``
with mu_r = 0.1) is run in LIGGGHTS 3.8.0 (benchmarks/peers/liggghts.py)
for as many steps of the same dt as fedem needed to come to rest. The
demo's error is |theta_fedem / theta_LIGGGHTS - 1| on that sphere pile.

Then the same test with rock-like clumps (fedem.dem.rock: 5 overlapping
spheres, elongation 1.5, random orientations, mu = 0.5, no rolling
torque: their shape resists rolling). Angular grains pile steeper than
spheres of the same friction; measured angles of repose of dry angular
gravel and crushed rock lie around 35-45 degrees, of rounded gravel and
glass beads around 22-30 degrees (the ranges collected in Al-Hashemi &
Al-Amoudi 2018, Powder Technol. 330, 397). The rock pile is checked to be
steeper than the sphere pile and reported against that range, not fitted
to it.

The angle: the centroid (x, y) of the grains is the pile's axis; the
surface height h(r) in rings of width one grain diameter is the highest
sphere top in the ring (every azimuth: all flanks at once); the angle is
atan(-slope) of the least-squares line through the rings whose height is
between 20 % and 80 % of the pile height H = max h (the top and the foot
are rounded off). The four quadrants (x > 0, y > 0, x < 0, y < 0 flanks)
are fitted alike and their spread is reported as the angle's scatter.

Run: ``python demos/angle_of_repose.py --level quick|full``: quick has
800 spheres (D0 = 10 d) and 200 rocks (~15 s per pile and code), full
6000 spheres (D0 = 16 d) and 1500 rocks (~5-7 min per pile and code on a
loaded 2-core machine). The demo asserts the error is below its tolerance
(quick 0.15, full 0.10: a pile is one sample of a chaotic collapse, and
the quick piles are only 5-6 grains high, so their fits carry 1-2 degrees
of standard error) and, at full, that the rocks pile steeper. It writes a
PNG of the three final piles and their profiles.

Measured (fedem vs LIGGGHTS, spheres; then fedem rocks):
quick 15.2 vs 15.9 deg (error 0.043), rocks 17.4 +- 4 deg;
full 21.2 +- 0.5 vs 20.6 +- 0.5 deg (error 0.028), rocks 27.1 +- 1.2 deg.
The rock pile is steeper than the sphere pile but below the 35-45 degrees
of angular crushed rock: these rocks are smooth unions of 5 spheres
(lobed, not faceted), with mu = 0.5 and no rolling torque, closer to
rounded gravel; the figure is reported, not tuned.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

from fedem import dem

sys.path.insert(0, str(Path(__file__).resolve().parent))

from column_collapse import run_until_rest  # noqa: E402  (same rest test: REST m g R per grain)

R = 1e-3  # sphere radius, m
RHO, E, NU, E_REST, MU, MU_R = 2500.0, 5e6, 0.3, 0.5, 0.5, 0.1
G = 9.81
LEVELS = {
    "quick": dict(D0=10, spheres=800, rocks=200, tol=0.15),
    "full": dict(D0=16, spheres=6000, rocks=1500, tol=0.10),
}
FIT = (0.2, 0.8)  # the fitted part of the flank, fractions of the pile height
LITERATURE_ROCK = (35.0, 45.0)  # deg, angular gravel / crushed rock (Al-Hashemi 2018)
N_SIDES = 24  # faces of the polygonal cylinder
ROUGH = 3 * R  # pitch of the floor's pyramids, m (their height 0.3 ROUGH)
LIFT = 0.05  # m/s, the cylinder's lift: slow against sqrt(g d) = 0.14 m/s


# %% the scene
def sphere_material() -> dem.Material:
    return dem.Material(E=E, nu=NU, e=E_REST, mu=MU, mu_r=MU_R)


def rock_material() -> dem.Material:
    return dem.Material(E=E, nu=NU, e=E_REST, mu=MU)


def floor(half: float):
    """Rough floor of half-width `half` m centred on the axis, with a fence:
    (V, F). A flat floor lets the bottom layer roll and slide away and the
    pile spreads to a monolayer (measured: 2 degrees in both codes), so the
    floor is a grid of pyramids, base ROUGH x ROUGH and height 0.3 ROUGH (the
    role of the glued grains of experiments), on which a bottom grain sits
    in a dimple. A fence 3 R high on the edge keeps a stray grain from
    falling off (the pile ends far inside it)."""
    n = int(round(2 * half / ROUGH))
    g = np.linspace(-half, half, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    V = [np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])]
    c = 0.5 * (g[:-1] + g[1:])
    CX, CY = np.meshgrid(c, c, indexing="ij")
    V.append(np.column_stack([CX.ravel(), CY.ravel(), np.full(CX.size, 0.3 * ROUGH)]))
    F = []
    corner = lambda i, j: i * (n + 1) + j  # noqa: E731
    top = (n + 1) ** 2
    for i in range(n):
        for j in range(n):
            a, b, cc, d = corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)
            t = top + i * n + j
            F += [[a, b, t], [b, cc, t], [cc, d, t], [d, a, t]]
    V = np.concatenate(V)
    ring = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
    b0 = len(V)
    V = np.concatenate([V, ring, ring + [0, 0, 3 * R]])
    for k in range(4):
        m = (k + 1) % 4
        F += [[b0 + k, b0 + m, b0 + 4 + m], [b0 + k, b0 + 4 + m, b0 + 4 + k]]
    return V, np.array(F)


def cylinder(D0: float, height: float, half: float):
    """The floor plus a vertical N_SIDES-gon prism of inner diameter D0 m
    (its faces touch the circle of diameter D0) up to `height` m."""
    V, F = floor(half)
    nv = len(V)
    rc = 0.5 * D0 / math.cos(math.pi / N_SIDES)  # corner radius
    t = 2 * math.pi * (np.arange(N_SIDES) + 0.5) / N_SIDES
    ring = np.column_stack([rc * np.cos(t), rc * np.sin(t), np.zeros(N_SIDES)])
    V = np.concatenate([V, ring, ring + [0, 0, height]])
    b, top = nv, nv + N_SIDES
    F = list(F)
    for k in range(N_SIDES):
        m = (k + 1) % N_SIDES
        F += [[b + k, b + m, top + m], [b + k, top + m, top + k]]
    return V, np.array(F)


def lattice(n: int, D0: float, pitch: float, z0: float, seed: int = 1):
    """n points on square layers of `pitch` m inside the circle of diameter
    D0 - pitch, from z0 up, jittered by +-0.05 R across (no overlaps)."""
    k = int(D0 // pitch) + 1
    g = (np.arange(k) - 0.5 * (k - 1)) * pitch
    X, Y = np.meshgrid(g, g)
    inside = X ** 2 + Y ** 2 <= (0.5 * (D0 - pitch)) ** 2
    layer = np.column_stack([X[inside], Y[inside]])
    layers = -(-n // len(layer))
    P = np.array([[x, y, z0 + pitch * m] for m in range(layers) for x, y in layer])[:n]
    P[:, :2] += np.random.default_rng(seed).uniform(-0.05 * R, 0.05 * R, (n, 2))
    return P


def grains(kind: str, n: int, D0: float) -> tuple[dem.ClumpSet, dem.Material]:
    """n spheres of radius R, or n rocks, on a lattice inside the cylinder."""
    z0 = 0.3 * ROUGH  # above the floor's pyramids
    if kind == "spheres":
        X = lattice(n, D0, 2.2 * R, z0 + 1.1 * R)
        return dem.ClumpSet.from_templates(dem.sphere(R), X, density=RHO), sphere_material()
    t = dem.rock(R, elongation=1.5, n_spheres=5, seed=3)
    pitch = 2 * t.r_bound + 0.2 * R
    q = np.random.default_rng(2).normal(size=(n, 4))
    X = lattice(n, D0, pitch, z0 + 0.5 * pitch)
    return (dem.ClumpSet.from_templates(t, X, orientation=q, density=RHO), rock_material())


# %% the angle
def profile(p, r, bin_w: float, sector=None):
    """Surface of a pile: sphere centres p (n, 3) m, radii (n,) m on the floor
    z = 0. Returns (ring centres (m,) m, highest sphere top per ring (m,) m)
    about the centroid (x, y) of the spheres, in rings of width bin_w m;
    sector (0-3) keeps one quadrant of azimuth."""
    on = p[:, 2] > 0  # a LIGGGHTS grain that rolled off the floor falls
    p, r = p[on], r[on]
    d = p[:, :2] - p[:, :2].mean(axis=0)
    if sector is not None:
        phi = np.mod(np.arctan2(d[:, 1], d[:, 0]) + math.pi / 4, 2 * math.pi)
        keep = (phi // (math.pi / 2)).astype(int) == sector
        d, p, r = d[keep], p[keep], r[keep]
    rho = np.hypot(d[:, 0], d[:, 1])
    k = (rho // bin_w).astype(int)
    h = np.full(k.max() + 1, -np.inf)
    np.maximum.at(h, k, p[:, 2] + r)
    ok = np.isfinite(h)
    return ((np.arange(len(h)) + 0.5) * bin_w)[ok], h[ok]


def repose_angle(p, r, bin_w: float, sector=None) -> dict:
    """Angle of repose (deg) of the line fitted to the profile where
    FIT[0] H <= h <= FIT[1] H, with its standard error (deg) and the fit."""
    rc, h = profile(p, r, bin_w, sector)
    H = h.max()
    out = rc > rc[np.argmax(h)]
    foot = rc[out & (h < FIT[0] * H)]  # the flank ends where the foot begins
    sel = out & (h >= FIT[0] * H) & (h <= FIT[1] * H) & (rc < (foot.min() if len(foot)
                                                               else np.inf))
    A = np.column_stack([rc[sel], np.ones(sel.sum())])
    coef, res, *_ = np.linalg.lstsq(A, h[sel], rcond=None)
    m = sel.sum()
    s2 = float(res[0]) / (m - 2) if m > 2 and len(res) else 0.0
    se = math.sqrt(s2 / np.sum((rc[sel] - rc[sel].mean()) ** 2)) if m > 2 else math.inf
    slope = -coef[0]
    return {"angle": math.degrees(math.atan(slope)), "se": math.degrees(se / (1 + slope ** 2)),
            "H": H, "rings": int(m), "fit": coef.tolist(), "profile": (rc, h)}


def measure(p, r) -> dict:
    """The pile's angle (all azimuths) and its four flanks' spread."""
    out = repose_angle(p, r, 2 * R)
    quads = [repose_angle(p, r, 2 * R, s)["angle"] for s in range(4)]
    out.update(flanks=quads, flank_spread=float(np.std(quads)))
    return out


# %% the runs
def settle_and_release(kind: str, n: int, D0: float) -> dict:
    """Settle n grains in the cylinder, lift it at LIFT m/s until it clears
    the column, run to rest; the final pile."""
    c, mat = grains(kind, n, D0)
    half = 2.0 * D0  # the floor: wider than the pile (whose foot is at ~1.5 D0)
    top = (c.sphere_positions()[:, 2] + c.radius).max() + 2 * R
    t0 = time.perf_counter()
    V, F = cylinder(D0, top, half)
    d = dem.DEM(c, mat, walls=(V, F))
    settled = run_until_rest(d, 0.05, 1.0, chunk=1000)
    settled_x = c.x.copy()
    settle_steps = d.n_steps
    c.v[:] = 0.0
    c.omega[:] = 0.0
    H0 = float((c.sphere_positions()[:, 2] + c.radius).max())
    n_floor = len(floor(half)[1])
    dt = d.dt
    n_lift = int(math.ceil((H0 + 2 * R) / LIFT / dt))  # the cylinder's foot clears the top
    lift = dem.WallMotion(faces=np.arange(n_floor, len(F)),
                          velocity=lambda t: (0.0, 0.0, LIFT if t < n_lift * dt else 0.0))
    d = dem.DEM(c, mat, walls=(V, F), wall_motion=lift, dt=dt)
    d.step(n_lift)
    stopped = run_until_rest(d, 2 * math.sqrt(H0 / G), 3.0, chunk=1000)
    p = c.sphere_positions()
    return {"kind": kind, "grains": c.n_clumps, "spheres": c.n_spheres, "D0": D0, "H0": H0,
            "settled": settled, "stopped": stopped, "settle_steps": settle_steps,
            "lift_steps": n_lift, "steps": d.n_steps, "dt": dt, "skin": d.skin,
            "half": half, "top": top, "wall_s": time.perf_counter() - t0,
            "settled_x": settled_x, "p": p, "r": c.radius.copy(), **measure(p, c.radius)}


LIGGGHTS_IN = """\
# fedem demos/angle_of_repose.py: fedem's settled column, the cylinder lifted
{header}{material}pair_style gran {model}
pair_coeff * *
timestep {dt!r}
thermo_modify lost ignore norm no
fix gravi all gravity {g!r} vector 0.0 0.0 -1.0
fix floor all mesh/surface file floor.stl type 1
fix cyl all mesh/surface file cyl.stl type 1
fix walls all wall/gran {model} mesh n_meshes 2 meshes floor cyl
fix lift all move/mesh mesh cyl linear 0.0 0.0 {lift!r}
fix integr all nve/sphere
thermo {n_lift}
run {n_lift}
unfix lift
run {n_rest}
write_dump all custom final.dump id x y z vx vy vz
"""


def liggghts_release(run: dict) -> dict:
    """The sphere run's release in LIGGGHTS: the same settled spheres at rest,
    floor, cylinder, lift, material and dt, for the steps fedem took."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks.peers import liggghts

    x, half = run["settled_x"], run["half"]
    V, F = cylinder(run["D0"], run["top"], half)
    n_floor = len(floor(half)[1])
    mat, keys = liggghts.model(E, NU, E_REST, MU, MU_R)
    n_lift = run["lift_steps"]
    script = LIGGGHTS_IN.format(header=liggghts.HEADER.format(skin=run["skin"]), material=mat,
                                model=keys, dt=run["dt"], g=G, lift=LIFT, n_lift=n_lift,
                                n_rest=run["steps"] - n_lift)
    pad = 4 * R
    zhi = run["top"] + LIFT * n_lift * run["dt"] + pad  # the lifted cylinder stays inside
    t0 = time.perf_counter()
    out = liggghts.run(script, {
        "floor.stl": lambda p: liggghts.write_stl(p, V, F[:n_floor], "floor"),
        "cyl.stl": lambda p: liggghts.write_stl(p, V, F[n_floor:], "cylinder"),
        "data.in": lambda p: liggghts.write_data(p, x, np.full(len(x), R), RHO,
                                                 [-half - pad, -half - pad, -pad],
                                                 [half + pad, half + pad, zhi])})
    p = out["dump"][:, 1:4]  # grains that left the box are gone (counted in atoms_end)
    r = np.full(len(p), R)
    return {"kind": "LIGGGHTS spheres", "grains": len(x), "steps": out["steps"],
            "loop_s": out["loop_s"], "wall_s": time.perf_counter() - t0,
            "atoms_end": out["atoms"], "p": p, "r": r, **measure(p, r)}


def run(level: str, peer: bool = True) -> dict:
    p = LEVELS[level]
    D0 = p["D0"] * 2 * R
    out = {"spheres": settle_and_release("spheres", p["spheres"], D0),
           "rocks": settle_and_release("rocks", p["rocks"], D0)}
    if peer:
        out["liggghts"] = liggghts_release(out["spheres"])
    return out


def evaluate(runs: dict) -> dict:
    """The error of fedem's sphere pile against LIGGGHTS's, and the rock pile."""
    s, lg, rk = runs["spheres"], runs.get("liggghts"), runs["rocks"]
    ev = {"theta_spheres": s["angle"], "theta_rocks": rk["angle"],
          "se_spheres": s["se"], "se_rocks": rk["se"],
          "flank_spread_spheres": s["flank_spread"], "flank_spread_rocks": rk["flank_spread"],
          "rocks_steeper": bool(rk["angle"] > s["angle"]),
          "literature_rock_deg": list(LITERATURE_ROCK),
          "rocks_in_literature_range": bool(LITERATURE_ROCK[0] <= rk["angle"]
                                            <= LITERATURE_ROCK[1])}
    if lg is not None:
        ev.update(theta_liggghts=lg["angle"], se_liggghts=lg["se"],
                  flank_spread_liggghts=lg["flank_spread"],
                  error=abs(s["angle"] / lg["angle"] - 1))
    return ev


# %% the picture
def plot(runs: dict, ev: dict, path: Path) -> None:
    """Each final pile cut through its axis (|y - y_c| < 2 R, side view) and
    the surface profiles with their fitted flanks."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    names = [k for k in ("spheres", "liggghts", "rocks") if k in runs]
    fig, axes = plt.subplots(len(names) + 1, 1, figsize=(9, 2.0 * len(names) + 3.4))
    reach = max(runs[k]["profile"][0].max() for k in names) * 1.05 / R
    for ax, k in zip(axes[:-1], names, strict=True):
        p, r = runs[k]["p"], runs[k]["r"]
        on = p[:, 2] > 0
        p, r = p[on], r[on]
        c = p[:, :2].mean(axis=0)
        cut = np.abs(p[:, 1] - c[1]) < 2 * R
        ax.add_collection(EllipseCollection(2 * r[cut] / R, 2 * r[cut] / R, 0.0, units="xy",
                                            offsets=np.column_stack([p[cut, 0] - c[0],
                                                                     p[cut, 2]]) / R,
                                            transOffset=ax.transData, facecolors="tan",
                                            edgecolors="k", linewidths=0.2))
        ax.set_xlim(-reach, reach)
        ax.set_ylim(0, 1.15 * runs[k]["H"] / R)
        ax.set_aspect("equal")
        label = {"spheres": "fedem, spheres", "liggghts": "LIGGGHTS, spheres",
                 "rocks": "fedem, rock clumps"}[k]
        ax.set_title(f"{label}: {runs[k]['grains']} grains, angle of repose "
                     f"{runs[k]['angle']:.1f} deg", fontsize=9)
        ax.set_ylabel("z / R")
    ax = axes[-1]
    for i, k in enumerate(names):
        rc, h = runs[k]["profile"]
        a, b = runs[k]["fit"]
        ax.plot(rc / R, h / R, "o", ms=3, color=f"C{i}", label=f"{k} profile")
        H = runs[k]["H"]
        zz = np.array([FIT[0] * H, FIT[1] * H])
        ax.plot((zz - b) / a / R, zz / R, "-", color=f"C{i}",
                label=f"{k}: {runs[k]['angle']:.1f} +- {runs[k]['se']:.1f} deg")
    ax.set_xlabel("distance from the pile axis / R")
    ax.set_ylabel("surface height / R")
    ax.set_title(f"fitted between {FIT[0]:.0%} and {FIT[1]:.0%} of each pile's height; "
                 f"rock range in the literature {LITERATURE_ROCK[0]:.0f}-"
                 f"{LITERATURE_ROCK[1]:.0f} deg", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# %% main
def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", choices=list(LEVELS), default="quick")
    ap.add_argument("--png", default=None, help="where to write the PNG (default "
                    "$FEDEM_RESULTS_DIR or benchmarks/results/angle_of_repose_LEVEL.png)")
    a = ap.parse_args(argv)
    numba.set_num_threads(1)
    runs = run(a.level)
    ev = evaluate(runs)
    for k, r in runs.items():
        print(f"{k}: {r['grains']} grains, {r['steps']} steps, {r['wall_s']:.1f} s, angle "
              f"{r['angle']:.2f} +- {r['se']:.2f} deg (flanks {np.round(r['flanks'], 1)})")
    out = Path(os.environ.get("FEDEM_RESULTS_DIR",
                              Path(__file__).resolve().parents[1] / "benchmarks" / "results"))
    out.mkdir(parents=True, exist_ok=True)
    png = Path(a.png or out / f"angle_of_repose_{a.level}.png")
    plot(runs, ev, png)
    print(f"rocks: {ev['theta_rocks']:.1f} deg (angular gravel and crushed rock "
          f"{LITERATURE_ROCK[0]:.0f}-{LITERATURE_ROCK[1]:.0f} deg in the literature), "
          f"steeper than spheres: {ev['rocks_steeper']}; plot {png}")
    print(f"spheres: fedem {ev['theta_spheres']:.2f} deg, LIGGGHTS {ev['theta_liggghts']:.2f} "
          f"deg; error |theta/theta_LIGGGHTS - 1| = {ev['error']:.3f} "
          f"(tolerance {LEVELS[a.level]['tol']})")
    assert all(runs[k]["settled"] and runs[k]["stopped"] for k in ("spheres", "rocks")), \
        "a pile did not come to rest"
    if a.level == "full":  # quick piles are too small to tell the two apart (se 2-4 deg)
        assert ev["rocks_steeper"], ev
    assert ev["error"] <= LEVELS[a.level]["tol"], ev
    return ev


if __name__ == "__main__":
    main()
