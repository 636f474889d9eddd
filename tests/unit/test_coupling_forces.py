"""Penalty forcing and hydrodynamic forces (fedem.coupling.forcing, .forces, .resolved).

References: Archimedes (a body held still in still water feels rho_w g V
upwards, V the exact volume; tolerance the issue's 1 %), rest (a neutrally
buoyant free sphere stays put: the net force is the projection's volume
error times rho g, so its drift over the run is bounded by that
acceleration; tolerance 1e-4 m/s after 0.2 s, ~10x the bound), and the
rigid velocity field inside the body (the penalty drives the fluid in a
fully covered cell to v + omega x r exactly, up to the relaxation).
"""

import math

import numpy as np
import pytest

from fedem import dem, fluid
from fedem.coupling import HydroForces, Penalty, Projection, ResolvedCoupling
from fedem.fluid.ipcs import IPCS, TimeStepping
from fedem.mesh import NearPoints, tank

G = 9.81
RHO = 1000.0
R = 0.1  # m


def domain(gdim, axisymmetric=False, n=8, centre=None):
    """A 1 m tank; cells of size 2R/n within 2R of the body centre."""
    size = (0.5 if axisymmetric else 1.0, 1.0) if gdim == 2 else (1.0, 1.0, 1.0)
    c = centre or ((0.0, 0.5) if axisymmetric else (0.5,) * gdim)
    h = 2 * R / n
    return tank(size, 0.15 if gdim == 2 else 0.25, axisymmetric=axisymmetric,
                refine=[NearPoints(points=(c,), h=h, radius=R + 3 * h, grow=0.2)])


def walls(gdim, axisymmetric):
    tags = ["left", "right", "bottom", "top"] + ([] if gdim == 2 else ["front", "back"])
    return [fluid.FreeSlip(tag="left") if axisymmetric else fluid.NoSlip(tag="left")] + \
        [fluid.NoSlip(tag=t) for t in tags[1:]]


def body(gdim, axisymmetric, density=RHO, v=None, omega=None):
    dim = 2 if gdim == 2 and not axisymmetric else 3
    c = [0.0, 0.0, 0.5] if axisymmetric else ([0.5, 0.5, 0.0] if dim == 2 else [0.5] * 3)
    return dem.ClumpSet.from_templates(dem.sphere(R, dim=dim), [c], density=density,
                                       velocity=v, omega=omega)


def exact_volume(gdim, axisymmetric):
    return math.pi * R**2 if gdim == 2 and not axisymmetric else 4 / 3 * math.pi * R**3


def gravity(gdim):
    return (0.0, -G) if gdim == 2 else (0.0, 0.0, -G)


@pytest.mark.parametrize("gdim, axisymmetric", [(2, False), (2, True), (3, False)],
                         ids=["planar", "axisymmetric", "3d"])
def test_body_held_still_feels_its_buoyancy(gdim, axisymmetric):
    """Archimedes: F = rho g V_exact within 1 %, for 5 steps of a fluid at rest
    with the hydrostatic pressure; the penalty keeps the fluid at rest."""
    dom = domain(gdim, axisymmetric, n=8 if gdim == 2 else 6)
    clumps = body(gdim, axisymmetric)
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    f = IPCS(dom, walls(gdim, axisymmetric), rho=RHO, mu=1e-3, gravity=gravity(gdim),
             penalty=pen, time_stepping=TimeStepping(dt=0.01))
    f.hydrostatic_pressure()
    forces = HydroForces(pen, f)
    for _ in range(5):
        f.step()
        F, T = forces.compute()
    up = RHO * G * exact_volume(gdim, axisymmetric)
    vertical = 2 if gdim == 3 or axisymmetric else 1
    print(f"buoyancy {F[0, vertical]:.6g} N vs rho g V {up:.6g} N, "
          f"rel {F[0, vertical] / up - 1:.2e}; torque/(F R) {np.abs(T).max() / (up * R):.1e}; "
          f"|u|max {np.abs(f.u.x.array).max():.2e}")
    assert F[0, vertical] == pytest.approx(up, rel=0.01)
    others = np.delete(F[0], vertical)
    assert np.all(np.abs(others) < 1e-6 * up)
    # the projected body's centre of buoyancy sits off its centre by the projection
    # error (volume error ~5e-5 at 8 cells per diameter): a torque of that order
    assert np.all(np.abs(T) < 1e-3 * up * R)
    assert np.abs(f.u.x.array).max() < 1e-8


def test_neutrally_buoyant_sphere_stays_at_rest():
    """rho_p = rho_f, released at rest in still water (axisymmetric): the sphere
    does not drift (bound in the module docstring)."""
    dom = domain(2, True)
    clumps = body(2, True, density=RHO)
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    f = IPCS(dom, walls(2, True), rho=RHO, mu=1e-3, gravity=(0.0, -G), penalty=pen,
             time_stepping=TimeStepping(dt=0.01))
    f.hydrostatic_pressure()
    solver = dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                     gravity=(0.0, 0.0, -G))
    cp = ResolvedCoupling(solver, proj, pen, f)
    while cp.t < 0.2 - 1e-12:
        cp.step()
    bound = abs(proj.volume() / exact_volume(2, True) - 1.0) * G * cp.t
    print(f"drift speed {abs(clumps.v[0, 2]):.2e} m/s after {cp.t:.2f} s "
          f"(volume-error bound {bound:.1e} m/s)")
    assert abs(clumps.v[0, 2]) < 1e-4
    assert abs(clumps.x[0, 2] - 0.5) < 1e-5


def test_penalty_drives_fluid_to_rigid_motion():
    """A disc held at v = (0.1, 0) m/s, omega = 2 rad/s in a viscous fluid: after
    a few steps the predictor velocity the penalty acts on (IPCS u*) moves
    rigidly with it in fully covered cells, and the force per unit depth
    opposes the motion. (The end-of-step u differs from it by the pressure
    correction, which is not forced.)"""
    dom = domain(2, False, n=12)
    clumps = body(2, False, v=[[0.1, 0.0, 0.0]], omega=[[0.0, 0.0, 2.0]])
    proj = Projection(dom, clumps)
    pen = Penalty(proj, kappa=0.1)
    f = IPCS(dom, walls(2, False), rho=RHO, mu=1.0, penalty=pen,
             time_stepping=TimeStepping(dt=0.01))
    forces = HydroForces(pen, f)
    for _ in range(10):
        f.step()
        F, T = forces.compute()
    x = f.V.tabulate_dof_coordinates()[:, :2]
    u = f.u_penalised.x.array.reshape(-1, 2)
    r = x - 0.5
    inside = np.hypot(r[:, 0], r[:, 1]) < 0.6 * R
    rigid = np.stack([0.1 - 2.0 * r[:, 1], 2.0 * r[:, 0]], axis=1)
    err = np.abs(u[inside] - rigid[inside]).max()
    print(f"largest deviation from the rigid motion inside: {err:.2e} m/s; F {F[0]}, T {T[0]}")
    assert err < 1e-4 * 0.1  # covered cells: chi / tau ~ 1e3 / (0.1 dt) against rho a0 / dt
    assert F[0, 0] < 0.0 and T[0, 2] < 0.0


def test_cells_shared_by_several_clumps_are_held_linearly():
    """Sub-cell grains packed a few to a cell (the landslide's quick variant) have
    no rigid motion in common: a cell they share is held with the linear weight
    chi = beta, a cell of one clump with the blend beta / (1 - beta + 1e-3). With the
    blend, a shared cell at beta ~ 1 was held 1000 times harder towards a mean
    motion its neighbours' targets contradict, and the reaction of that mismatch
    blew the grains up (demos/landslide.py, t = 0.51 s)."""
    dom = tank((1.0, 1.0), 0.1)  # 0.1 m cells against discs of radius 0.02 m
    clumps = dem.ClumpSet.from_templates(
        dem.sphere(0.02, dim=2), [[0.50, 0.50, 0.0], [0.53, 0.51, 0.0], [0.2, 0.2, 0.0]],
        density=2650.0, velocity=[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    n = np.bincount(proj.pair_cell, minlength=proj.n_owned)
    beta = proj.beta.x.array[proj.dof]  # per owned cell
    chi = pen.chi.x.array[proj.dof]
    shared, single = n > 1, n == 1
    assert shared.any() and single.any()
    assert np.array_equal(chi[shared], beta[shared])
    assert np.allclose(chi[single], beta[single] / (1.0 - beta[single] + 1e-3), rtol=1e-14)
    assert np.all(chi[n == 0] == 0.0)


def test_disc_resting_on_the_floor_carries_its_submerged_weight():
    """A disc (rho 2500) at rest on the tank floor in still water, virtual mass on:
    the floor pushes back with its weight minus its buoyancy, (rho_p - rho_w) g V
    (within 2 %: the projected volume and what is left of the settling into the
    contact after 0.2 s, a stiff contact so that it is short; measured 0.2 %);
    a contact acting on the body mass alone would carry m / (m + m_v) = 71 % of it."""
    dom = tank((1.0, 0.6), 0.1, refine=[NearPoints(points=((0.5, R),), h=2 * R / 8,
                                                   radius=2 * R, grow=0.2)])
    clumps = dem.ClumpSet.from_templates(dem.sphere(R, dim=2), [[0.5, R, 0.0]],
                                         density=2500.0)
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    f = IPCS(dom, walls(2, False), rho=RHO, mu=1e-3, gravity=(0.0, -G), penalty=pen,
             time_stepping=TimeStepping(dt=0.005))
    f.hydrostatic_pressure()
    solver = dem.DEM(clumps, dem.Material(E=1e9, nu=0.3, e=0.5, mu=0.3), walls=dom.walls,
                     gravity=(0.0, -G, 0.0))
    cp = ResolvedCoupling(solver, proj, pen, f, virtual_mass=1.0)
    for _ in range(40):
        cp.step()
    submerged = (2500.0 - RHO) * G * math.pi * R**2
    print(f"floor force {solver.contact_force[0, 1]:.5g} N/m, submerged weight "
          f"{submerged:.5g} N/m, disc speed {abs(clumps.v[0, 1]):.1e} m/s")
    assert solver.contact_force[0, 1] == pytest.approx(submerged, rel=0.02)


@pytest.mark.parametrize("gravity_form", ["volume", "interface"])
def test_floating_body_feels_the_outside_level_not_its_dragged_water(gravity_form):
    """A half-floating sphere (axisymmetric, water/air) held 0.1 R below the still
    level, its fictitious water dragged down with it (as a sinking body leaves it:
    the interior level 0.1 R below the outside one): the force is Archimedes' of the
    outside level to the projection's volume error, and the water stays at rest.
    Gravity inside bodies acts on the outside level's water continued through them
    (fedem.vof.two_phase); with the interior's own water the column held 0.86 of
    the restoring force and drove a 0.2 m/s current."""
    from fedem.vof import measures
    from fedem.vof.two_phase import TwoPhase

    rb, level = 0.2, 0.5
    zc = level - 0.1 * rb
    h = 2 * rb / 8
    dom = tank((0.8, 0.8), 4 * h, level=level, axisymmetric=True,
               refine=[NearPoints(points=((0.0, zc),), h=h, radius=rb + 3 * h, grow=0.2)])
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom")] + \
        [fluid.OpenTop(tag="top")]
    clumps = dem.ClumpSet.from_templates(dem.sphere(rb), [[0.0, 0.0, zc]], density=500.0)
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    flow = TwoPhase(dom, conds, gravity=(0.0, -G), penalty=pen, inertia="energy",
                    gravity_form=gravity_form)
    flow.set_initial(measures.cell_fractions(flow.vof.faces, lambda r, z: np.where(
        r**2 + (z - zc) ** 2 < rb**2, z < zc, z < level)))
    forces = HydroForces(pen, flow.fluid)
    for _ in range(10):
        flow.step()
        forces.compute()
    depth = level - zc + rb  # submerged height of the sphere
    sub = math.pi * depth**2 * (3 * rb - depth) / 3
    v = 4 / 3 * math.pi * rb**3
    archimedes = G * (RHO * sub + flow.phases.rho_air * (v - sub))
    restoring = G * RHO * (sub - v / 2)  # what the 0.1 R displacement adds
    err = abs(forces.force[0, 2] - archimedes)
    print(gravity_form, forces.force[0, 2], archimedes, restoring, flow.max_speed())
    assert err < 0.01 * restoring
    assert flow.max_speed() < 1e-8


def test_body_travel_per_step_is_measured_in_its_own_cells():
    """The bound on a body's travel in a step is half the shortest edge of the cells it
    covers, not of the finest cell anywhere: a disc moving at 1 m/s through 3 cm cells
    of a tank refined to ~3 mm far from it steps 0.5 h / v (its first step, from the
    speed and the held force with gravity: |v| dt + |a| dt^2/2 = 0.5 h)."""
    dom = tank((1.0, 1.0), 0.03, refine=[NearPoints(points=((0.1, 0.1),), h=0.003,
                                                     radius=0.02, grow=0.05)])
    clumps = body(2, False, density=2 * RHO, v=[[1.0, 0.0, 0.0]])
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    f = IPCS(dom, walls(2, False), rho=RHO, mu=1e-3, gravity=(0.0, -G), penalty=pen,
             time_stepping=TimeStepping(cfl=0.5, dt_max=1.0))
    solver = dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                     gravity=(0.0, -G, 0.0))
    cp = ResolvedCoupling(solver, proj, pen, f)
    h = cp.clump_cell_size()[0]
    covered = proj.pair_cell[proj.pair_clump == 0]
    assert h == pytest.approx(f.h_cell[covered].min(), rel=1e-12)
    assert h > 5 * f.h_min  # the fine cells are far away
    s = 0.5 * h
    a = np.linalg.norm(cp.forces.force[0] / cp.mass[0] + solver.gravity)
    assert cp.next_dt() == pytest.approx(2 * s / (1.0 + math.sqrt(1.0 + 2 * a * s)), rel=1e-12)
