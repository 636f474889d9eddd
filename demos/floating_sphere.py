"""A sphere floating in water, released above its equilibrium: heave z(t).

The seed's bouncing sphere, after Pathak & Raessi (2016, J. Comput. Phys.;
a fully Eulerian VOF fictitious-domain solver): a sphere of radius
R = 0.252 m and density 500 kg/m^3 (half submerged at rest) with its centre
released 0.1 R above the still water level, in water (1000 kg/m^3,
mu = 1e-3 Pa s) under air (1.2 kg/m^3), 2-D axisymmetric (r, z): the sphere
on the axis of a cylindrical tank of radius 2 m and depth 1 m, so the waves
it radiates (group speed ~0.8 m/s at the ~1.1 s heave period) come back
only after ~4.5 s, past the three periods analysed.

Reference: the equilibrium draft. Archimedes with the air's buoyancy gives
the submerged volume V (rho_s - rho_a)/(rho_w - rho_a), a draft of 0.9992 R.
The draft is read from the damped-cosine fit of z(t) (z_eq) and the level L
that the conserved water volume outside the sphere fills around it;
error = |draft / draft_ref - 1| against the issue's 1 %. The damped period
and the logarithmic decrements of the first three oscillations are reported
(no tabulated reference is shipped; their grid convergence is the check:
benchmarks/floating_sphere.py --sweep).

Model: fedem.vof.TwoPhase (VOF with THINC, monolithic P2/P1 with the
energy-stable variable-density inertia, gravity as an interfacial force)
with the implicit penalty of fedem.coupling, the projection, and the DEM
sphere moved by the hydrodynamic force with virtual mass 1
(fedem.coupling.resolved). Inside the sphere gravity acts on the water of
the outside level continued through it, not on the sphere's own fictitious
water (fedem.vof.two_phase says why). With the BDF2 inertia a body moving
the surface blows the flow up (t = 0.36 s in a planar version of this case).
The mesh is graded: h = 2R / N within 1.5 R of the sphere, 2 h in a band of
+-0.5 R around the still level out to the wall, 4 h elsewhere.
3-D (``--dim 3``, quick level): a quarter tank [0, L] x [0, L] x [0, 1.5] m
with the sphere's centre on the edge x = y = 0 and free slip on the planes
x = 0, y = 0 (symmetry), the far walls and the bottom, open top; the mesh
conforms to the still level and is graded as in 2-D (h within 1.5 R of the
sphere, 2 h in the +-0.5 R band around the level, 4 h elsewhere). The
coupling completes the quarter's forces, enclosed mass and water volumes
by their mirror images (``mirror=(0, 1)``, fedem.coupling.forces) and the DEM
moves the whole sphere. L = 1.8 m: the heave radiates waves of
omega = 2 pi / 1.1 s, k = omega^2 / g = 3.3 /m (k depth = 3.3, deep water
within 0.3 %), group speed c_g = g / (2 omega) = 0.86 m/s; leaving the
waterline at r = R they are back from the nearest far wall (the mirror images
make it a 2 L square tank) after 2 (L - R) / c_g = 3.6 s, past the crests of
the three oscillations analysed (t ~ 0, 1.15, 2.3, 3.45 s). The longer, faster
components of the release transient come back earlier (a 2 s wave, c_g = 1.6 m/s,
after 2 s), weakened by the 1/sqrt(r) spreading of 3-D waves. Measured (quick,
317 steps, 26 min on one loaded core): crests 0.100, 0.074, 0.033, 0.032 R, so
decrements 0.31, 0.82, 0.04: the first is clean, the drop to the crest at
2.3 s and the flat one after it look disturbed, likely by those early returns
(a wider tank would tell; not run). One step's LU costs ~20 s on one core
(42.5k dofs), so an earlier step's LU preconditions GMRES (Q3D_PETSC), and
dt follows the CFL target Q3D_CFL = 1 (0.011 s) rather than 0.5.
Run: python demos/floating_sphere.py --level quick|full [--cells N] [--dim 3];
draws z(t) to benchmarks/results/floating_sphere_N.png (3-D: _3d_N).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from scipy.optimize import brentq, curve_fit

from fedem import dem, fluid, mesh
from fedem.coupling import Penalty, Projection, ResolvedCoupling
from fedem.fluid.ipcs import TimeStepping
from fedem.vof import measures
from fedem.vof.two_phase import Phases, TwoPhase

G = 9.81
R = 0.252  # m
RHO_S = 500.0  # kg/m^3
PHASES = Phases()  # water 1000, air 1.2 kg/m^3
R_TANK, DEPTH, AIR = 2.0, 1.0, 0.5  # m: tank radius, water depth, air above
RELEASE = 0.1  # centre released this many R above the still level
T_END = 3.6  # s: three periods and a half
# 3-D quarter tank half-width (m): see build_3d and the module docstring
L_3D = 1.8
Q3D_BAND = 1.8  # m from the axis: the 2 h band around the still level
Q3D_GROW = 2.0  # R: grading from h to 4 h around the sphere's box
# 3-D: MUMPS's LU of a 42k-dof P2/P1 system costs ~20 s on one core, so the LU of an
# earlier step preconditions GMRES (same answer to rtol 1e-10; measured force 301.5215187
# against LU's 301.5215185 N) and is refreshed when GMRES needs more than Q3D_MAX_ITS
# (the count grows ~+6 a step at dt = 0.011 s; with a refresh at 40 it jumped from 28
# to over 200 at t = 0.35 s, hence 20 and room up to 1000)
Q3D_PETSC = {"ksp_type": "gmres", "ksp_rtol": 1e-10, "ksp_atol": 0.0, "ksp_max_it": 1000,
             "ksp_gmres_restart": 200}
Q3D_MAX_ITS = 20
# 3-D: fluid CFL target (TwoPhase's dt = cfl h_min / sqrt(g H) here): 1.0 gives dt =
# 0.011 s (97 steps a period), twice the axisymmetric case's 0.5, to fit the one-core budget
Q3D_CFL = 1.0
LEVELS = {  # cells per diameter at the sphere; tol: the 1 % of R on the draft
    "quick": {"cells": 8, "tol": 0.01},
    "c12": {"cells": 12, "tol": 0.01},
    "full": {"cells": 16, "tol": 0.01},
    "c18": {"cells": 18, "tol": 0.01},
    "c24": {"cells": 24, "tol": 0.01},
}
GRAVITY_FORM = "interface"
RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def cap_volume(h: float) -> float:
    """Volume (m^3) of the sphere below a plane h above its bottom (0 <= h <= 2R)."""
    h = min(max(h, 0.0), 2.0 * R)
    return math.pi * h * h * (3.0 * R - h) / 3.0


def draft_reference() -> float:
    """Equilibrium draft (m): the submerged volume that carries the sphere's weight
    less the air's buoyancy on the rest, V (rho_s - rho_a) / (rho_w - rho_a)."""
    v = 4.0 / 3.0 * math.pi * R**3
    frac = (RHO_S - PHASES.rho_air) / (PHASES.rho_water - PHASES.rho_air)
    return brentq(lambda h: cap_volume(h) - frac * v, 0.0, 2.0 * R)


def sphere_dem(level: float):
    """The DEM sphere (clumps, solver), its centre RELEASE R above `level` (m) on the
    world z axis: the body of both the axisymmetric and the 3-D case."""
    clumps = dem.ClumpSet.from_templates(dem.sphere(R), [[0.0, 0.0, level + RELEASE * R]],
                                         density=RHO_S)
    return clumps, dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                           gravity=(0.0, 0.0, -G))


def png_path(directory: Path, cells: float, dim: int = 2) -> Path:
    """Where the z(t) plot of a run goes: floating_sphere_N.png (3-D: _3d_N)."""
    return Path(directory) / f"floating_sphere_{'3d_' if dim == 3 else ''}{cells:g}.png"


def build(cells: float, comm=MPI.COMM_WORLD, gravity_form: str = GRAVITY_FORM,
          dim: int = 2):
    """Mesh, DEM sphere, projection, penalty, two-phase flow and the coupled stepper
    (dim 2: axisymmetric; dim 3: the quarter tank of :func:`build_3d`)."""
    if dim == 3:
        return build_3d(cells, comm, gravity_form)
    h = 2.0 * R / cells
    level = DEPTH
    domain = mesh.tank((R_TANK, DEPTH + AIR), h=4.0 * h, level=level, axisymmetric=True,
                       comm=comm, refine=[
                           mesh.InBox(lo=(0.0, level - 1.5 * R), hi=(1.5 * R, level + 1.5 * R),
                                      h=h, grow=2.0 * R),
                           mesh.InBox(lo=(0.0, level - 0.5 * R), hi=(R_TANK, level + 0.5 * R),
                                      h=2.0 * h, grow=R)])
    conditions = [fluid.FreeSlip(tag="left"), fluid.FreeSlip(tag="right"),
                  fluid.FreeSlip(tag="bottom"), fluid.OpenTop(tag="top")]
    clumps, solver = sphere_dem(level)
    projection = Projection(domain, clumps)
    penalty = Penalty(projection)
    flow = TwoPhase(domain, conditions, gravity=(0.0, -G), phases=PHASES, penalty=penalty,
                    inertia="energy", gravity_form=gravity_form)
    flow.set_initial(measures.cell_fractions(flow.vof.faces, lambda r, z: z < level))
    return domain, ResolvedCoupling(solver, projection, penalty, flow,
                                    rho_fluid=PHASES.rho_water)


def build_3d(cells: float, comm=MPI.COMM_WORLD, gravity_form: str = GRAVITY_FORM,
             half_width: float | None = None):
    """The 3-D case on a quarter tank [0, L] x [0, L] x [0, DEPTH + AIR], the sphere's
    centre on the edge x = y = 0: free slip on the symmetry planes x = 0 and y = 0
    (and the far walls and bottom), open top; the coupling completes the quarter's
    forces, enclosed mass and water volumes by their mirror images (``mirror``,
    fedem.coupling.forces), the DEM moves the whole sphere. L = half_width or
    L_3D. Mesh: h = 2R / cells within 1.5 R of the sphere, 2 h in the +-0.5 R band
    around the still level out to Q3D_BAND from the axis, 4 h elsewhere."""
    h = 2.0 * R / cells
    level = DEPTH
    L = half_width or L_3D
    band = min(Q3D_BAND, L)
    domain = mesh.tank((L, L, DEPTH + AIR), h=4.0 * h, level=level, comm=comm, refine=[
        mesh.InBox(lo=(0.0, 0.0, level - 1.5 * R), hi=(1.5 * R, 1.5 * R, level + 1.5 * R),
                   h=h, grow=Q3D_GROW * R),
        mesh.InBox(lo=(0.0, 0.0, level - 0.5 * R), hi=(band, band, level + 0.5 * R),
                   h=2.0 * h, grow=R)])
    conditions = [fluid.FreeSlip(tag=t) for t in ("left", "front", "right", "back", "bottom")]
    conditions.append(fluid.OpenTop(tag="top"))
    clumps, solver = sphere_dem(level)
    projection = Projection(domain, clumps)
    penalty = Penalty(projection)
    flow = TwoPhase(domain, conditions, gravity=(0.0, 0.0, -G), phases=PHASES,
                    penalty=penalty, inertia="energy", gravity_form=gravity_form,
                    petsc=Q3D_PETSC, time_stepping=TimeStepping(cfl=Q3D_CFL))
    flow.set_initial(measures.level_fractions(flow.vof.faces, level))
    return domain, ResolvedCoupling(solver, projection, penalty, flow,
                                    rho_fluid=PHASES.rho_water, mirror=(0, 1))


def damped_fit(t: np.ndarray, z: np.ndarray) -> dict:
    """Least-squares z = z_eq + A exp(-lam t) cos(w t + phi) (SI) and, from the
    extrema of z - z_eq (the release at rest, t = 0, the first crest), the damped
    period T_d (twice the mean spacing of the extrema) and the logarithmic
    decrements ln(a_k / a_k+1) of successive crests."""
    def model(t, z_eq, a, lam, w, phi):
        return z_eq + a * np.exp(-lam * t) * np.cos(w * t + phi)

    p0 = (z[-len(z) // 4:].mean(), z[0] - z[-1], 0.5, 2.0 * math.pi, 0.0)
    p, _ = curve_fit(model, t, z, p0=p0, maxfev=20000)
    z_eq, _, lam, w, _ = p
    d = z - z_eq
    k = np.flatnonzero((d[1:-1] - d[:-2]) * (d[2:] - d[1:-1]) < 0.0) + 1  # extrema
    k = k[np.abs(d[k]) > 0.05 * np.abs(d).max()]  # not the ripples of the first step
    k = np.concatenate([[0], k])  # released from rest: t = 0 is the first crest
    peaks = [i for i in k if d[i] > 0.0]
    periods = np.diff(t[k]) * 2.0
    dec = [math.log(d[a] / d[b]) for a, b in zip(peaks, peaks[1:], strict=False)]
    return {"z_eq": float(z_eq), "T_fit": 2.0 * math.pi / abs(w), "decay_rate": float(lam),
            "T_d": float(periods.mean()) if len(periods) else float("nan"),
            "extrema_t": t[k].tolist(), "decrements": dec[:3],
            "decrement_fit": float(lam * 2.0 * math.pi / abs(w))}


def level_far(cp: ResolvedCoupling, z_c: float, dim: int = 2) -> float:
    """Still-water level (m) that the water outside the sphere would fill, flat, around
    the sphere at height z_c: A L - V_sub(L) = V_outside, A the tank's plan area
    (pi R_tank^2; 3-D: (2 L_3D)^2, the quarter tank completed by its mirror images
    as the coupling's water volumes are)."""
    _, outside = cp.water_volumes()
    area = math.pi * R_TANK**2 if dim == 2 else (2.0 * L_3D) ** 2
    return brentq(lambda L: area * L - cap_volume(L - z_c + R) - outside, 0.0, DEPTH + AIR)


def _refresh_lu(cp: ResolvedCoupling) -> None:
    """3-D: keep the LU preconditioner of an earlier step while GMRES converges within
    Q3D_MAX_ITS iterations, refactor on the next step otherwise."""
    ksp = cp.fluid.ksp
    ksp.getPC().setReusePreconditioner(ksp.getIterationNumber() <= Q3D_MAX_ITS)


def run(cells: float = 8, *, t_end: float = T_END, log_every: int = 50,
        comm=MPI.COMM_WORLD, gravity_form: str = GRAVITY_FORM, dim: int = 2) -> dict:
    """Release the sphere and record its heave; returns a dict of results (SI).
    dim 2: axisymmetric; 3: the quarter tank (build_3d)."""
    tic = time.perf_counter()
    domain, cp = build(cells, comm, gravity_form, dim)
    setup_s = time.perf_counter() - tic
    clumps, flow = cp.dem.clumps, cp.flow
    v_in0, v_out0 = cp.water_volumes()
    track = [(0.0, clumps.x[0, 2], 0.0)]
    tic = time.perf_counter()
    while cp.t < t_end - 1e-12:
        s = cp.step()
        if dim == 3:
            _refresh_lu(cp)
        track.append((s.t, clumps.x[0, 2], clumps.v[0, 2]))
        if log_every and s.step % log_every == 0 and comm.rank == 0:
            print(f"  step {s.step:5d}  t {s.t:.3f} s  dt {s.dt:.2e} s  CFL {s.cfl:.2f}  "
                  f"(z - L0)/R {(clumps.x[0, 2] - DEPTH) / R:+.4f}  v {clumps.v[0, 2]:+.4f} m/s",
                  flush=True)
    wall_s = time.perf_counter() - tic
    track = np.array(track)
    fit = damped_fit(track[:, 0], track[:, 1])
    v_in, v_out = cp.water_volumes()
    L = level_far(cp, fit["z_eq"], dim)
    draft = L - (fit["z_eq"] - R)
    ref = draft_reference()
    cells_total = domain.mesh.topology.index_map(domain.mesh.topology.dim).size_global
    dofs = cp.fluid.n_dofs
    w = cp.wall_s
    return {
        "dim": dim, "cells_per_d": cells, "cells": cells_total, "dofs": dofs,
        "steps": cp.step_count,
        "wall_s": wall_s, "setup_s": setup_s, "track": track, **fit,
        "level_far": L, "draft": draft, "draft_ref": ref, "error": abs(draft / ref - 1.0),
        "water_inside": v_in, "water_outside": v_out,
        "water_drift": (v_in + v_out) / (v_in0 + v_out0) - 1.0,
        "water_inside_change": (v_in - v_in0) / (v_in0 + v_out0),
        "alpha_min": flow.vof.counters.alpha_min, "alpha_max": flow.vof.counters.alpha_max,
        "projection_share": w["projection"] / max(sum(w.values()), 1e-300),
    }


def plot(r: dict, path: Path) -> Path:
    """z(t) against the fitted damped cosine and the reference equilibrium (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, z = r["track"][:, 0], r["track"][:, 1]
    fig, ax = plt.subplots(figsize=(8, 4))
    case = "3-D quarter tank" if r.get("dim", 2) == 3 else "axisymmetric"
    ax.plot(t, (z - DEPTH) / R, label=f"fedem, {case}, {r['cells_per_d']:g} cells/d")
    z_ref = r["level_far"] + R - r["draft_ref"]
    ax.axhline((z_ref - DEPTH) / R, color="k", ls="--", lw=0.8,
               label="equilibrium (Archimedes, draft 0.9992 R)")
    ax.axhline((r["z_eq"] - DEPTH) / R, color="C1", ls=":", lw=1.0,
               label=f"fitted z_eq (draft error {100 * r['error']:.2f} %)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("(z_c - still level) / R")
    ax.set_title(f"floating sphere: T_d = {r['T_d']:.3f} s, decrements "
                 + ", ".join(f"{d:.2f}" for d in r["decrements"]))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--level", choices=list(LEVELS), default="quick")
    ap.add_argument("--cells", type=float, default=None, help="cells per diameter")
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2,
                    help="2: axisymmetric; 3: quarter tank with mirror symmetry")
    a = ap.parse_args(argv)
    cells = a.cells or LEVELS[a.level]["cells"]
    r = run(cells, dim=a.dim)
    if MPI.COMM_WORLD.rank == 0:
        png = plot(r, png_path(RESULTS, cells, a.dim))
        print(f"{r['cells']} cells, {r['steps']} steps, {r['wall_s']:.1f} s wall; "
              f"T_d {r['T_d']:.4f} s, decrements {', '.join(f'{d:.3f}' for d in r['decrements'])}; "
              f"water drift {r['water_drift']:.1e}, into the sphere {r['water_inside_change']:.1e}")
        print(f"draft {r['draft'] / R:.4f} R against {r['draft_ref'] / R:.4f} R: "
              f"error {100 * r['error']:.2f} % (target {100 * LEVELS[a.level]['tol']:.0f} %); "
              f"{png}")
    return r


if __name__ == "__main__":
    main()
