"""A sphere settling in water, resolved: terminal velocity against the drag curve.

Case "seed" (the seed's table 3.1): a sphere of d = 1.67 mm and rho_p = 1200
kg/m^3 is released from rest with its centre 3.5 cm above the bottom of a
closed cylinder of water (rho = 1000 kg/m^3, nu = 1e-6 m^2/s), 2-D
axisymmetric (r, z), container radius 12.5 d (d/D = 0.04), top 6 d above the
release point. It reaches Re ~ 100. Case "stokes": the same sphere in a
fluid of mu = 0.0319 Pa s, Re ~ 0.5.

Reference: the terminal velocity of the standard drag curve (Clift, Grace &
Weber 1978; demos/reference/sphere_drag_correlations.csv; Schiller-Naumann
differs by 0.5 % here), v = sqrt(4 g d (rho_p/rho_f - 1) / (3 C_D(Re))),
times the wall factor of Di Felice (1996, Int. J. Multiphase Flow 22:527)
for a sphere on the axis of a cylinder, ((1 - l)/(1 - 0.33 l))^a with l =
d/D and a = (3.3 + 0.085 Re)/(1 + 0.1 Re) (0.971 at Re 108; at Re 0.5 it
equals Haberman & Sayre's 1958 creeping-flow factor, 0.916, to 0.1 %).
Error = |v_sim / v_ref - 1|, v_sim the mean settling speed over the last
10 % of the simulated time. The run ends when the sphere comes within 3 d of
the bottom (seed) or at t_end (stokes: ~ 25 relaxation times).

Model: fedem.fluid.IPCS (P2/P1, BDF2) with the implicit penalty of
fedem.coupling.forcing (kappa = 1), the projection of fedem.coupling, and
the DEM sphere moved by the hydrodynamic force of fedem.coupling.forces
(penalty reaction + enclosed-fluid inertia + buoyancy), one coupled step
at a time (fedem.coupling.resolved). The mesh is graded: h = d / N within
1.5 d of the axis, 6 h outside.
3-D (--dim 3): the quarter of the cylinder x, y >= 0 with free slip on its two
symmetry planes, the coupling completing the quarter's force by its mirror
images; fine cells only within 0.65 d of the axis; the momentum solved
component by component (IPCS viscous="laplace"). Measured on 2 ranks at 8
cells per d (36 053 tets, 348 steps, 426 s): 0.05956 m/s, -5.1 % (axisymmetric
at 8: -4.3 %); at 12 (115 329 tets, 630 steps, 1 971 s): 0.06163 m/s, -1.8 %
(axisymmetric at 12: -1.3 %); at 16 (264 087 tets, 883 steps, 11 232 s in four
sittings on shared cores, ~10 s a step alone): 0.06257 m/s, -0.34 %. The strain
form gave 0.05952 and 0.06160 m/s at 8 and 12.
Run: python demos/falling_sphere.py --level quick|full [--case seed|stokes] [--cells N]
[--dim 2|3]; it draws v(t) and z(t) to benchmarks/results/falling_sphere_CASE[_3d]_N.png.
A 3-D run longer than a session: python -m benchmarks.falling_sphere --dim 3 --level c12
--checkpoint DIR --max-wall S stops after S s with a checkpoint (run(checkpoint_dir=));
the same command continues it bit for bit.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from scipy.optimize import brentq

from fedem import dem, fluid, mesh
from fedem.coupling import Penalty, Projection, ResolvedCoupling
from fedem.fluid.ipcs import IPCS, TimeStepping
from fedem.io import checkpoint
from fedem.simulation import (
    coupling_state,
    dem_state,
    fluid_state,
    set_coupling_state,
    set_dem_state,
    set_fluid_state,
)

G = 9.81
D = 1.67e-3  # m
CASES = {
    "seed": {"rho_p": 1200.0, "rho_f": 1000.0, "mu": 1e-3, "z0": 0.035, "t_end": 1.0,
             "height": 0.035 + 6 * D, "cfl": 0.5},
    "stokes": {"rho_p": 1200.0, "rho_f": 1000.0, "mu": 0.0319, "z0": 0.035, "t_end": 0.6,
               "height": 0.035 + 6 * D, "cfl": 0.5},
}
LEVELS = {  # cells per diameter near the axis; tol: the 5 % quick, 2 % full
    "quick": {"cells": 8, "tol": 0.05},
    "c12": {"cells": 12, "tol": 0.05},
    "full": {"cells": 16, "tol": 0.02},
    "c24": {"cells": 24, "tol": 0.02},
}
KAPPA, WEIGHT, VIRTUAL_MASS = 1.0, "blend", 1.0
R_TANK = 12.5 * D  # container radius, m
# 3-D: the fine cells reach 0.65 d from the axis (0.15 d, about one cell at 8 per d,
# beyond the sphere): a box of 1.5 d as in 2-D would be 3x the cells (87k tets at 8)
R3D_FINE = 0.65 * D
WALL_DISTANCE = 3.0  # the run ends this many d above the bottom
RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def drag_cgw(re: float) -> float:
    """Clift, Grace & Weber (1978) standard drag curve C_D(Re), 0.01 < Re <= 1500."""
    w = math.log10(re)
    if re <= 20.0:
        return 24.0 / re * (1.0 + 0.1315 * re ** (0.82 - 0.05 * w))
    if re <= 260.0:
        return 24.0 / re * (1.0 + 0.1935 * re ** 0.6305)
    return 10.0 ** (1.6435 - 1.1242 * w + 0.1558 * w * w)


def wall_factor(re: float, ratio: float) -> float:
    """Di Felice (1996): settling speed in a cylinder / unbounded, ratio = d/D."""
    a = (3.3 + 0.085 * re) / (1.0 + 0.1 * re)
    return ((1.0 - ratio) / (1.0 - 0.33 * ratio)) ** a


def reference(case: str = "seed", **override) -> dict:
    """Terminal speed (m/s) of the drag curve, unbounded and with the wall factor
    (sinking or rising); `override` replaces entries of CASES[case]."""
    c = {**CASES[case], **override}
    nu = c["mu"] / c["rho_f"]

    def residual(v):
        return v - math.sqrt(4.0 * G * D * abs(c["rho_p"] / c["rho_f"] - 1.0)
                             / (3.0 * drag_cgw(v * D / nu)))

    v_inf = brentq(residual, 1e-9, 10.0)
    re = v_inf * D / nu
    k = wall_factor(re, D / (2.0 * R_TANK))
    return {"v_unbounded": v_inf, "Re": re, "wall_factor": k, "v_ref": v_inf * k}


def build(case: str, cells: float, comm=MPI.COMM_WORLD, kappa: float = KAPPA,
          virtual_mass: float = VIRTUAL_MASS, dim: int = 2, **override):
    """Mesh, DEM sphere, projection, penalty, IPCS and the coupled stepper;
    `override` replaces entries of CASES[case] (rho_p, z0, ...). dim 2: axisymmetric;
    3: the quarter of the cylinder x, y >= 0 (mesh.cylinder), free slip on its two
    symmetry planes through the axis and the coupling's mirror=(0, 1) completing the
    quarter's force; h = d / cells within R3D_FINE of the axis, growing to 12 h over
    2 d (6 h as in 2-D would be 2x the tets, most of them far from the sphere)."""
    c = {**CASES[case], **override}
    h = D / cells
    height = c["height"]
    if dim == 3:
        domain = mesh.cylinder(R_TANK, height, 12.0 * h, quarter=True, comm=comm, refine=[
            mesh.InBox(lo=(0.0, 0.0, 2.0 * D), hi=(R3D_FINE, R3D_FINE, c["z0"] + 1.5 * D),
                       h=h, grow=2.0 * D)])
        conditions = [fluid.FreeSlip(tag="left"), fluid.FreeSlip(tag="front")] + [
            fluid.NoSlip(tag=t) for t in ("wall", "bottom", "top")]
        g, mirror = (0.0, 0.0, -G), (0, 1)
    else:
        domain = mesh.tank((R_TANK, height), h=6.0 * h, axisymmetric=True, comm=comm,
                           refine=[mesh.InBox(lo=(0.0, 0.0), hi=(1.5 * D, height), h=h,
                                              grow=4.0 * D)])
        conditions = [fluid.FreeSlip(tag="left"), fluid.NoSlip(tag="right"),
                      fluid.NoSlip(tag="bottom"), fluid.NoSlip(tag="top")]
        g, mirror = (0.0, -G), ()
    clumps = dem.ClumpSet.from_templates(dem.sphere(0.5 * D), [[0.0, 0.0, c["z0"]]],
                                         density=c["rho_p"])
    solver = dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                     gravity=(0.0, 0.0, -G))
    projection = Projection(domain, clumps)
    penalty = Penalty(projection, kappa=kappa, weight=WEIGHT)
    # 3-D: the momentum component by component (mu grad u : grad v, consistent for
    # the constant mu): a step in 0.62 of the strain form's time (fedem.fluid.ipcs)
    flow = IPCS(domain, conditions, rho=c["rho_f"], mu=c["mu"], gravity=g,
                penalty=penalty, time_stepping=TimeStepping(cfl=c["cfl"], dt_max=0.02),
                viscous="laplace" if dim == 3 else "strain")
    flow.hydrostatic_pressure()
    return domain, ResolvedCoupling(solver, projection, penalty, flow, mirror=mirror,
                                    virtual_mass=virtual_mass, rho_fluid=c["rho_f"])


def save(root, cp, track, wall_s: float, run_id: dict) -> None:
    """Checkpoint a run (fedem.io.checkpoint, atomic; collective): the fluid, the DEM,
    the coupling, the track so far and the wall time (s) spent on it."""
    fields = fluid_state({"fluid": cp.fluid}, cp.fluid)
    state = dem_state(cp.dem) | coupling_state(cp)
    state["track"] = np.array(track)
    checkpoint.write(root, t=cp.t, step=cp.step_count, fields=fields, dem=state,
                     info={"run": run_id, "wall_s": wall_s,
                           "stage_s": dict(cp.wall_s)}, comm=cp.fluid.comm)


def resume(root, cp, run_id: dict) -> tuple[list, float]:
    """Continue a run from its checkpoint in `root` (collective): returns the track so
    far and the wall time (s) spent on it. The run must be the same (case, cells per
    d, dim, kappa, virtual mass) on the same number of ranks (ValueError otherwise)."""
    ck = checkpoint.read(root, cp.fluid.comm)
    if ck.info["run"] != run_id:
        raise ValueError(f"falling_sphere: the checkpoint in {root} is of another run "
                         f"({ck.info['run']}, this one {run_id}); use another checkpoint "
                         "directory")
    set_fluid_state({"fluid": cp.fluid}, cp.fluid, ck.fields)
    set_dem_state(cp.dem, ck.dem)
    set_coupling_state(cp, ck.dem)
    cp.wall_s.update(ck.info["stage_s"])
    return [tuple(r) for r in ck.dem["track"]], float(ck.info["wall_s"])


def run(case: str = "seed", cells: float = 8, *, log_every: int = 50, comm=MPI.COMM_WORLD,
        kappa: float = KAPPA, virtual_mass: float = VIRTUAL_MASS, dim: int = 2,
        checkpoint_dir=None, checkpoint_every: int = 25, max_wall: float | None = None,
        max_steps: int | None = None):
    """Release the sphere and track it; returns a dict of the results (SI).
    dim 2: axisymmetric; 3: the quarter cylinder (build). checkpoint_dir: write the
    whole state there every `checkpoint_every` steps and at the end, and first continue
    from the checkpoint it holds (bit for bit; wall_s then sums the segments; a finished
    run's checkpoint gives its results again). max_wall (s of stepping, after the set-up;
    checked after each step, so a segment makes at least one step and may overrun by
    one step and a checkpoint) or max_steps (steps of this segment): stop early with a
    checkpoint and return {"complete": False, "t": ..., "steps": ...}: the same call
    continues the run."""
    c = CASES[case]
    if checkpoint_dir is None and (max_wall is not None or max_steps is not None):
        raise ValueError("falling_sphere: max_wall / max_steps stop a run with a checkpoint: "
                         "give checkpoint_dir too")
    if not checkpoint_every >= 1 or (max_wall is not None and not max_wall > 0):
        raise ValueError(f"falling_sphere: checkpoint_every must be >= 1 and max_wall > 0 s, "
                         f"got {checkpoint_every!r} and {max_wall!r}")
    tic = time.perf_counter()
    domain, cp = build(case, cells, comm, kappa, virtual_mass, dim)
    setup_s = time.perf_counter() - tic
    clumps = cp.dem.clumps
    track, spent = [(0.0, c["z0"], 0.0)], 0.0
    run_id = {"case": case, "cells": float(cells), "dim": dim, "kappa": float(kappa),
              "virtual_mass": float(virtual_mass)}
    if checkpoint_dir is not None and comm.bcast(  # rank 0's view, as checkpoint.read's
            checkpoint.latest(checkpoint_dir) is not None if comm.rank == 0 else None, root=0):
        track, spent = resume(checkpoint_dir, cp, run_id)
        if comm.rank == 0:
            print(f"  continued from t = {cp.t:.4f} s (step {cp.step_count})", flush=True)
    tic = time.perf_counter()
    done = 0
    while cp.t < c["t_end"] - 1e-12 and clumps.x[0, 2] > WALL_DISTANCE * D:
        late = max_wall is not None and done > 0 and time.perf_counter() - tic > max_wall
        if (max_steps is not None and done >= max_steps) or comm.bcast(late, root=0):
            save(checkpoint_dir, cp, track, spent + time.perf_counter() - tic, run_id)
            return {"complete": False, "t": cp.t, "steps": cp.step_count}
        s = cp.step()
        done += 1
        track.append((s.t, clumps.x[0, 2], clumps.v[0, 2]))
        if log_every and s.step % log_every == 0 and comm.rank == 0:
            print(f"  step {s.step:5d}  t {s.t:.4f} s  dt {s.dt:.2e} s  CFL {s.cfl:.2f}  "
                  f"z {clumps.x[0, 2] * 1e3:.2f} mm  v {clumps.v[0, 2]:.5f} m/s", flush=True)
        if checkpoint_dir is not None and s.step % checkpoint_every == 0:
            save(checkpoint_dir, cp, track, spent + time.perf_counter() - tic, run_id)
    wall_s = spent + time.perf_counter() - tic
    if checkpoint_dir is not None and done > 0:  # the end: a repeated call only reports
        save(checkpoint_dir, cp, track, wall_s, run_id)
    track = np.array(track)
    t, v = track[:, 0], -track[:, 2]
    tail = t >= 0.9 * t[-1]
    v_sim = float(np.mean(v[tail]))
    ref = reference(case)
    fl = cp.fluid
    cells_global = domain.mesh.topology.index_map(dim).size_global
    dofs = fl.n_dofs
    return {"complete": True, "case": case, "dim": dim, "cells_per_d": cells,
            "cells": cells_global, "dofs": dofs,
            "steps": cp.step_count, "wall_s": wall_s, "setup_s": setup_s,
            "v_sim": v_sim, **ref, "error": abs(v_sim / ref["v_ref"] - 1.0),
            "re_sim": v_sim * D * c["rho_f"] / c["mu"], "t_end": float(t[-1]),
            "projection_share": cp.wall_s["projection"] / max(sum(cp.wall_s.values()), 1e-300),
            "stage_s": dict(cp.wall_s), "track": track}


def plot(r: dict, path) -> None:
    """v(t) and z(t) of a run against the reference terminal velocity (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, z, v = r["track"].T
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    a1.plot(t, -v * 1e3, label=f"fedem, {r['cells_per_d']:g} cells/d")
    a1.axhline(r["v_ref"] * 1e3, color="k", ls="--",
               label="drag curve x wall factor")
    a1.set(xlabel="t (s)", ylabel="settling speed (mm/s)",
           ylim=(0.0, 1.1e3 * max(r["v_ref"], float(np.max(-v)))))
    a1.legend(loc="lower right")
    a2.plot(t, z * 1e3)
    a2.set(xlabel="t (s)", ylabel="z of the centre (mm)")
    where = "3-D quarter cylinder" if r.get("dim") == 3 else "axisymmetric"
    fig.suptitle(f"falling sphere ({r['case']}, {where}): error {r['error']:.1%}, "
                 f"Re {r['re_sim']:.3g}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", choices=list(LEVELS), default="quick")
    ap.add_argument("--case", choices=list(CASES), default="seed")
    ap.add_argument("--cells", type=float, default=None, help="cells per diameter")
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2,
                    help="2: axisymmetric; 3: the quarter cylinder")
    ap.add_argument("--kappa", type=float, default=KAPPA, help="penalty relaxation factor")
    ap.add_argument("--virtual-mass", type=float, default=VIRTUAL_MASS,
                    help="C_V of the light-body stabilisation")
    a = ap.parse_args(argv)
    cells = a.cells or LEVELS[a.level]["cells"]
    r = run(a.case, cells, kappa=a.kappa, virtual_mass=a.virtual_mass, dim=a.dim)
    if MPI.COMM_WORLD.rank == 0:
        print(f"falling sphere ({a.case}, {'3-D quarter' if a.dim == 3 else 'axisymmetric'}), "
              f"{cells:g} cells per diameter, {r['cells']} cells, "
              f"{r['steps']} steps, {r['wall_s']:.1f} s")
        print(f"terminal velocity {r['v_sim']:.5f} m/s (Re {r['re_sim']:.1f}); drag curve "
              f"{r['v_unbounded']:.5f} m/s x wall factor {r['wall_factor']:.4f} = "
              f"{r['v_ref']:.5f} m/s")
        png = RESULTS / f"falling_sphere_{a.case}{'_3d' if a.dim == 3 else ''}_{cells:g}.png"
        png.parent.mkdir(parents=True, exist_ok=True)
        plot(r, png)
        print(f"plot: {png}")
        print(f"error {r['error']:.4f} (relative terminal velocity)")


if __name__ == "__main__":
    main()
