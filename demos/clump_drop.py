"""A two-sphere clump dropped into water, 3-D: trajectory, tilt, water volume.

The seed's table 3.3: a rigid clump of two spheres, d = 0.25 m, density
500 kg/m^3, centres (0.5, 0.5, 1.4) and (0.2, 0.4, 1.4) m, released from rest
with the still water level 0.4 m below the centres (water 1000 kg/m^3,
mu = 1e-3 Pa s, under air 1.2 kg/m^3). The seed gives no tank; we take the
1 m x 1 m one its centres fit in, water depth 1.0 m, 0.7 m of air above
(open top), and turn and shift the clump about the vertical (by
atan(0.1 / 0.3) = 18.4 deg) so that its axis runs along x through the tank's
centre: centres (0.5 -+ 0.158, 0.5, 1.4) m, still level z = 1.0 m. The
vertical plane through both centres is then the tank's mid-plane y = 0.5 m,
and the set-up is mirror symmetric about it; so is the motion (both spheres
fall, enter and pitch in that plane), and the half tank y >= 0.5 with free
slip on the cut (the coupling's ``mirror=(1,)``, fedem.coupling.forces,
completing forces, torques, enclosed mass and water volumes by their images)
is exact for it. The mesh holds the half [0, 1] x [0, 0.5] x [0, 1.7] m with
the mid-plane moved to y = 0. The plane x = 0.5 m between the spheres is a
second symmetry plane of this set-up; we do not cut along it, so the clump's
pitch (which it would force to zero) is free and its staying near zero is a
check of the unstructured, unsymmetric mesh. The end walls are 0.22 m from
the spheres and the side walls 0.375 m: the entry's waves (c ~ 1 m/s) are
back within a few tenths of a second, so the bob after the plunge is this
tank's, not open water's.

What is shown (no measured trajectory ships with the seed; the checks are
conservation and the physics a light body must show):
- the water volume stays within 0.1 % (the seed reports < 1 %):
  error = max over the run of |V_w(t) / V_w(0) - 1|, V_w the water in the
  whole tank (the VOF is conservative, so this is round-off); the water the
  fictitious domain lets into the clump's cells is reported beside it, two
  ways (:func:`water_split`), as a fraction of V_w: it is what resolution
  buys, not a conservation error;
- the clump falls freely in air (z(t) against z0 - g t^2 / 2 until its
  lowest point meets the water, t = 0.237 s), then is braked and buoyed:
  its centre's lowest point, the time of it and the rise after, the lowest
  point above the energy bound of :func:`deepest_centre`;
- after the plunge it rises towards its floating height (Archimedes,
  :func:`floating_centre`, 1.008 m: half submerged, the level raised by the
  displaced volume);
- the tilt of the clump's axis against the horizontal stays small;
- a PNG sequence of the alpha = 0.5 surface and the clump (the half mirrored
  back into the whole tank) and a plot of z(t) and the tilt.

Model: fedem.vof.TwoPhase (VOF with THINC, monolithic P2/P1 with the
energy-stable inertia, gravity as an interfacial force) with the implicit
penalty of fedem.coupling and the DEM clump moved by the hydrodynamic force
and torque with virtual mass 1 (fedem.coupling.resolved), as the 3-D floating
sphere (demos/floating_sphere.py), but solved by FGMRES on the block preconditioner
of fedem.fluid.coupled (linear="block") instead of an LU. The mesh
conforms to the still level and has h = d / cells in the box the clump sweeps
(its path from the release down to 0.3 m under the level), 3 h elsewhere, and
at full level 2 h in a band of +-R around the level out to the walls.
Levels: quick (4 cells/d, to t = 0.36 s: the entry and the braking, the test
suite's) and full (5 cells/d, to t = 1.4 s: the plunge, the rise and the
first bob; run by hand).
Run: python demos/clump_drop.py --level quick|full; writes
benchmarks/results/clump_drop_<level>.png and clump_drop_<level>_NN.png frames.
"""

# %%
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fedem import dem, fluid, mesh
from fedem.coupling import Penalty, Projection, ResolvedCoupling
from fedem.fluid.ipcs import TimeStepping
from fedem.vof import measures
from fedem.vof.two_phase import Phases, TwoPhase

G = 9.81
D = 0.25  # m, sphere diameter
R = 0.5 * D
RHO_S = 500.0  # kg/m^3
PHASES = Phases()  # water 1000, air 1.2 kg/m^3
SEED_CENTRES = np.array([[0.5, 0.5, 1.4], [0.2, 0.4, 1.4]])  # m, the seed's table 3.3
SEPARATION = float(np.linalg.norm(SEED_CENTRES[0] - SEED_CENTRES[1]))  # 0.316 m
TANK = (1.0, 1.0)  # m, plan of the whole tank (the half: y in [0, 0.5] on the mesh)
DEPTH, AIR = 1.0, 0.7  # m: still water depth (the level 0.4 m below the centres), air
Z0 = 1.4  # m, release height of the centres
X0 = 0.5 * TANK[0]  # m, the clump's centre of mass on the mesh's mid-plane y = 0
PLUNGE = 0.3  # m under the level: the bottom of the fine box the clump sweeps
# the linear solve: FGMRES on the Schur block preconditioner (fedem.fluid.coupled,
# linear="block"), 38 iterations a step on average at quick level, the trajectory of a
# fresh MUMPS LU every step to 3e-9 in a fifth of its time; the floating sphere's GMRES
# on an earlier step's LU (demos/floating_sphere.py, Q3D_PETSC) took 200-500 iterations
# a step here while the clump falls at 2 m/s through the air
CFL = 1.0
LEVELS = {  # cells: per diameter (h = d / cells) in the swept box; far: the size elsewhere
    # and band: around the level (0: none), in h; end time (s); frames of the PNG sequence
    "quick": {"cells": 4, "far": 3.0, "band": 0.0, "t_end": 0.36, "frames": 3, "tol": 1e-3,
              "linear": "block"},
    "full": {"cells": 5, "far": 3.0, "band": 2.0, "t_end": 1.4, "frames": 12, "tol": 1e-3,
             "linear": "block"},
}
T_CONTACT = math.sqrt(2.0 * (Z0 - DEPTH - R) / G)  # s, free fall until the water: 0.237
RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


# %% [markdown]
# ## The scene: the half tank, the clump and the coupled flow

# %%
def clump_dem():
    """The DEM clump: two spheres of radius R, SEPARATION apart along x, centre of
    mass (X0, 0, Z0) on the mirror plane y = 0, at rest."""
    clumps = dem.ClumpSet.from_templates(dem.two_sphere(R, SEPARATION), [[X0, 0.0, Z0]],
                                         density=RHO_S)
    return clumps, dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                           gravity=(0.0, 0.0, -G))


def build(cells: float, far: float = 3.0, band: float = 0.0, comm=MPI.COMM_WORLD,
          linear: str = "lu"):
    """Mesh, DEM clump, projection, penalty, two-phase flow and the coupled stepper
    on the half tank [0, 1] x [0, 0.5] x [0, DEPTH + AIR] m (module docstring).
    Mesh: h = D / cells in the box the clump sweeps, band h in +-R around the
    still level (band 0: none), far h elsewhere. linear: the coupled solve, "lu"
    or "block" (fedem.fluid.coupled)."""
    h = D / cells
    L, W = TANK[0], 0.5 * TANK[1]
    half = 0.5 * SEPARATION + R + 0.5 * h  # the clump's reach along x, and a margin
    refine = [mesh.InBox(lo=(X0 - half, 0.0, DEPTH - PLUNGE),
                         hi=(X0 + half, R + 0.5 * h, Z0 + R), h=h, grow=R)]
    if band:
        refine.append(mesh.InBox(lo=(0.0, 0.0, DEPTH - R), hi=(L, W, DEPTH + R),
                                 h=band * h, grow=R))
    domain = mesh.tank((L, W, DEPTH + AIR), h=far * h, level=DEPTH, comm=comm, refine=refine)
    conditions = [fluid.FreeSlip(tag=t) for t in ("left", "front", "right", "back", "bottom")]
    conditions.append(fluid.OpenTop(tag="top"))
    clumps, solver = clump_dem()
    projection = Projection(domain, clumps)
    penalty = Penalty(projection)
    flow = TwoPhase(domain, conditions, gravity=(0.0, 0.0, -G), phases=PHASES,
                    penalty=penalty, inertia="energy", gravity_form="interface",
                    time_stepping=TimeStepping(cfl=CFL), linear=linear)
    flow.set_initial(measures.level_fractions(flow.vof.faces, DEPTH))
    return domain, ResolvedCoupling(solver, projection, penalty, flow,
                                    rho_fluid=PHASES.rho_water, mirror=(1,))


def water_split(cp) -> tuple[float, float, float]:
    """Water volume (m^3, the whole tank: completed by the mirror image) in all cells,
    and the clump's share of it two ways: sum V_K alpha_K beta_K (the water of a cut
    cell spread evenly over it, an upper estimate at the clump's surface) and
    sum V_K max(0, alpha_K + beta_K - 1) (only what the cell's part outside the clump
    cannot hold: water that must be inside). Collective."""
    vof = cp.flow.vof
    no = vof.faces.n_owned
    a = vof.cell_values()[:no]
    vol = vof.faces.volume[:no]
    beta = cp.projection.beta.x.array[cp.projection.dof[:no]]
    s = np.array([vol @ a, vol @ (a * beta), vol @ np.maximum(0.0, a + beta - 1.0)])
    s = 2.0 * cp.fluid.comm.allreduce(s, op=MPI.SUM)  # the mirror image
    return float(s[0]), float(s[1]), float(s[2])


def cap_volume(h: float) -> float:
    """Volume (m^3) of one sphere below a plane h above its bottom (0 <= h <= 2R)."""
    h = min(max(h, 0.0), 2.0 * R)
    return math.pi * h * h * (3.0 * R - h) / 3.0


def deepest_centre() -> float:
    """The lowest centre height (m) the clump can reach: where the work of the
    hydrostatic buoyancy on its submerged volume below the flat still level,
    rho_w g int V_sub dz, has taken all the weight's work since the release,
    rho_s V g (Z0 - z). The real level rises, drag, waves and the water's own
    kinetic energy take more: the clump turns higher up."""
    from scipy.integrate import quad
    from scipy.optimize import brentq

    V = 2.0 * 4.0 / 3.0 * math.pi * R**3

    def v_sub(z):
        return 2.0 * cap_volume(DEPTH - (z - R))

    def balance(z):
        return (PHASES.rho_water * quad(v_sub, z, Z0, points=[DEPTH - R, DEPTH + R])[0]
                - RHO_S * V * (Z0 - z))

    return brentq(balance, 0.0, DEPTH)


def floating_centre() -> float:
    """Centre height (m) of the clump floating at rest (Archimedes): its submerged
    volume V (rho_s - rho_a) / (rho_w - rho_a), the level raised by that volume
    over the tank's plan area."""
    from scipy.optimize import brentq

    V = 2.0 * 4.0 / 3.0 * math.pi * R**3
    v_sub = V * (RHO_S - PHASES.rho_air) / (PHASES.rho_water - PHASES.rho_air)
    draft = brentq(lambda h: 2.0 * cap_volume(h) - v_sub, 0.0, 2.0 * R)
    return DEPTH + v_sub / (TANK[0] * TANK[1]) - draft + R


def tilt(clumps) -> float:
    """Angle (rad) of the clump's axis (sphere 0 to sphere 1) above the horizontal."""
    a = clumps.sphere_positions()[1] - clumps.sphere_positions()[0]
    return math.asin(max(-1.0, min(1.0, a[2] / np.linalg.norm(a))))


# %% [markdown]
# ## The run: release, record, render

# %%
def frame(cp, path: Path, t: float) -> Path | None:
    """The alpha = 0.5 surface and the clump at time t, the half tank mirrored back
    into the whole one (PNG; collective, rank 0 writes)."""
    from fedem import viz

    grid = viz.to_grid(cp.flow.vof.alpha)
    if grid is None:
        return None
    whole = grid.merge(grid.reflect((0.0, 1.0, 0.0), point=(0.0, 0.0, 0.0)))
    x = cp.dem.clumps.sphere_positions()
    return viz.render_fields(whole, path, scalar="alpha", clim=(0, 1), window_size=(800, 600),
                             bodies=(x, cp.dem.clumps.radius), title=f"t = {t:.2f} s",
                             camera=[(2.4, -2.6, 2.1), (0.5, 0.0, 0.8), (0.0, 0.0, 1.0)])


def run(level: str = "quick", *, t_end: float | None = None, cells: float | None = None,
        log_every: int = 10, frames_dir: Path | None = RESULTS, comm=MPI.COMM_WORLD,
        linear: str | None = None) -> dict:
    """Drop the clump and record its centre, velocity and tilt and the water volume
    until t_end (s; default the level's) on the level's mesh, or with `cells` per
    diameter in the swept box (the level's far and band sizes, in h); frames_dir:
    where the PNG sequence goes (None, or no off-screen rendering here: none, said
    once); linear: the coupled solve (default the level's). Returns a dict (SI)."""
    lv = dict(LEVELS[level])
    lv["t_end"] = t_end or lv["t_end"]
    lv["cells"] = cells or lv["cells"]
    lv["linear"] = linear or lv["linear"]
    if frames_dir is not None:
        from fedem import viz

        problem = viz.offscreen_problem()
        if problem:
            if comm.rank == 0:
                print(f"clump_drop: no PNG sequence: {problem}", flush=True)
            frames_dir = None
    tic = time.perf_counter()
    domain, cp = build(lv["cells"], lv["far"], lv["band"], comm, lv["linear"])
    setup_s = time.perf_counter() - tic
    clumps = cp.dem.clumps
    w0 = water_split(cp)
    track = [(0.0, clumps.x[0, 0], clumps.x[0, 2], clumps.v[0, 2], 0.0, *w0)]
    shots = np.linspace(0.0, lv["t_end"], lv["frames"]) if frames_dir else np.array([])
    pngs, k, its = [], 0, []  # its: linear="block": Krylov iterations of each step
    tic = time.perf_counter()
    while True:
        if k < len(shots) and cp.t >= shots[k] - 1e-9:
            png = frame(cp, Path(frames_dir) / f"clump_drop_{level}_{k:02d}.png", cp.t)
            pngs.append(png)
            k += 1
        if cp.t >= lv["t_end"] - 1e-12:
            break
        s = cp.step()
        its.append(cp.fluid.krylov_its)
        w = water_split(cp)
        track.append((s.t, clumps.x[0, 0], clumps.x[0, 2], clumps.v[0, 2], tilt(clumps), *w))
        if log_every and s.step % log_every == 0 and comm.rank == 0:
            print(f"  step {s.step:4d}  t {s.t:.3f} s  dt {s.dt:.2e} s  CFL {s.cfl:.2f}  "
                  f"z {clumps.x[0, 2]:.4f} m  w {clumps.v[0, 2]:+.3f} m/s  "
                  f"tilt {math.degrees(tilt(clumps)):+.3f} deg  "
                  f"dV {w[0] / w0[0] - 1.0:+.1e}  in {w[1] / w0[0]:.1e} {w[2] / w0[0]:.1e}  "
                  f"{time.perf_counter() - tic:.0f} s",
                  flush=True)
    wall_s = time.perf_counter() - tic
    track = np.array(track)
    t, z, w = track[:, 0], track[:, 2], track[:, 3]
    i = int(np.argmin(z))
    fall = t <= T_CONTACT
    z_free = Z0 - 0.5 * G * t[fall] ** 2
    return {
        "level": level, "cells_per_d": lv["cells"], "t_end": lv["t_end"],
        "linear": lv["linear"],
        "cells": domain.mesh.topology.index_map(3).size_global, "dofs": cp.fluid.n_dofs,
        "steps": cp.step_count, "wall_s": wall_s, "setup_s": setup_s, "track": track,
        "error": float(np.abs(track[:, 5] / w0[0] - 1.0).max()),
        "water_in_clump_max": float(track[:, 6].max() / w0[0]),
        "water_in_clump_excess_max": float(track[:, 7].max() / w0[0]),
        "free_fall_error": float(np.abs(z[fall] - z_free).max()),
        "z_min": float(z[i]), "z_bound": deepest_centre(), "z_float": floating_centre(),
        "t_z_min": float(t[i]),
        "depth_max": float(DEPTH - z[i]),
        "w_min": float(w.min()), "w_end": float(w[-1]), "z_end": float(z[-1]),
        "x_drift": float(np.abs(track[:, 1] - X0).max()),
        "tilt_max_deg": float(np.degrees(np.abs(track[:, 4]).max())),
        "tilt_end_deg": float(np.degrees(track[-1, 4])),
        "alpha_min": cp.flow.vof.counters.alpha_min, "alpha_max": cp.flow.vof.counters.alpha_max,
        "frames": [str(p) for p in pngs if p is not None],
        "krylov_its_max": max(its, default=0), "krylov_its_mean": float(np.mean(its or [0])),
        "lu_count": cp.fluid.lu_count,
    }


def trajectory(r: dict, times) -> list:
    """The centre's height (m) at the given times (s), linearly between steps."""
    t, z = r["track"][:, 0], r["track"][:, 2]
    return [round(float(np.interp(s, t, z)), 5) for s in times if s <= t[-1] + 1e-12]


# %% [markdown]
# ## The comparison: free fall, braking and buoyancy, tilt, water volume

# %%
def plot(r: dict, path: Path) -> Path:
    """z(t) of the centre against free fall and the still level, and the tilt (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = r["track"]
    t = tr[:, 0]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained",
                                 gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(t, tr[:, 2], label=f"fedem, half tank, {r['cells_per_d']:g} cells/d")
    tf = np.linspace(0.0, min(t[-1], T_CONTACT + 0.1), 50)
    ax.plot(tf, Z0 - 0.5 * G * tf**2, "k--", lw=0.8, label="free fall, z0 - g t^2 / 2")
    ax.axhline(DEPTH, color="C0", ls=":", lw=0.8, label="still water level")
    ax.axhline(DEPTH + R, color="C2", ls=":", lw=0.8, label="spheres touch the water")
    ax.axhline(r["z_float"], color="C1", ls="--", lw=0.8,
               label="floating at rest (Archimedes)")
    ax.axhline(r["z_bound"], color="k", ls="-.", lw=0.8,
               label="deepest centre the hydrostatic energy allows")
    ax.axvline(T_CONTACT, color="grey", lw=0.5)
    ax.set_ylabel("centre z (m)")
    ax.set_title(f"two-sphere clump drop: lowest z {r['z_min']:.3f} m at {r['t_z_min']:.2f} s; "
                 f"water volume change {r['error']:.1e}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    bx.plot(t, np.degrees(tr[:, 4]), color="C3")
    bx.set_ylabel("tilt (deg)")
    bx.set_xlabel("t (s)")
    bx.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", choices=list(LEVELS), default="quick")
    a = ap.parse_args(argv)
    r = run(a.level)
    if MPI.COMM_WORLD.rank == 0:
        png = plot(r, RESULTS / f"clump_drop_{a.level}.png")
        print(f"{r['cells']} cells, {r['dofs']} dofs, {r['steps']} steps, "
              f"{r['wall_s']:.1f} s wall; free fall within {r['free_fall_error']:.1e} m; "
              f"lowest centre {r['z_min']:.4f} m at {r['t_z_min']:.3f} s "
              f"({r['depth_max']:.3f} m under the level), w at the end {r['w_end']:+.3f} m/s; "
              f"tilt at most {r['tilt_max_deg']:.2f} deg; {png}")
        tol = LEVELS[a.level]["tol"]
        print(f"water volume change {r['error']:.2e} (target {tol:g})")
        assert r["error"] < tol
    return r


if __name__ == "__main__":
    main()
