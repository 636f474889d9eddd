"""Mirror symmetry in the coupling (HydroForces / ResolvedCoupling ``mirror``).

A quarter tank cut along the planes x = 0 and y = 0 through a sphere's centre
holds a quarter of the sphere; with mirror=(0, 1) the forces, torques and the
enclosed mass are the whole sphere's. References: Archimedes (rho g V_exact,
the issue's 1 %) and the full tank's own buoyancy on the same cell size
(agreement to the projection error); the forces the planes cancel (F_x, F_y
and every torque component) are exactly zero. A floating sphere held at its
Archimedes draft in a quarter water/air tank feels its weight (1 %).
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


def held_buoyancy(quarter: bool, mirror=(0, 1)):
    """Force, torque and enclosed mass on a sphere held still in still water (IPCS,
    5 steps) in the unit tank or in its quarter [0, 0.5]^2 x [0, 1]."""
    c = (0.0, 0.0, 0.5) if quarter else (0.5, 0.5, 0.5)
    h = 2 * R / 6
    dom = tank((0.5, 0.5, 1.0) if quarter else (1.0, 1.0, 1.0), 0.25,
               refine=[NearPoints(points=(c,), h=h, radius=R + 3 * h, grow=0.2)])
    sym = ("left", "front") if quarter else ()
    conds = [fluid.FreeSlip(tag=t) if t in sym else fluid.NoSlip(tag=t)
             for t in ("left", "right", "front", "back", "bottom", "top")]
    clumps = dem.ClumpSet.from_templates(dem.sphere(R), [list(c)], density=RHO)
    pen = Penalty(Projection(dom, clumps))
    f = IPCS(dom, conds, rho=RHO, mu=1e-3, gravity=(0.0, 0.0, -G), penalty=pen,
             time_stepping=TimeStepping(dt=0.01))
    f.hydrostatic_pressure()
    forces = HydroForces(pen, f, mirror=mirror if quarter else ())
    for _ in range(5):
        f.step()
        F, T = forces.compute()
    return F[0].copy(), T[0].copy(), float(forces.enclosed_mass[0])


def test_quarter_tank_feels_the_whole_buoyancy():
    up = RHO * G * 4 / 3 * math.pi * R**3
    Fq, Tq, mq = held_buoyancy(True)
    Ff, _, mf = held_buoyancy(False)
    print(f"quarter {Fq[2]:.6g} N, full {Ff[2]:.6g} N, rho g V {up:.6g} N; "
          f"enclosed mass {mq:.5g} / {mf:.5g} kg")
    assert Fq[2] == pytest.approx(up, rel=0.01)
    assert Fq[2] == pytest.approx(Ff[2], rel=0.005)  # both within the projection error
    assert mq == pytest.approx(mf, rel=0.005)
    assert Fq[0] == 0.0 and Fq[1] == 0.0  # cancelled by the images, exactly
    assert np.all(Tq == 0.0)
    # without the mirror the quarter mesh holds a quarter of the vertical force
    F1, _, _ = held_buoyancy(True, mirror=())
    assert F1[2] == pytest.approx(up / 4, rel=0.01)


def test_mirror_needs_the_centre_on_the_plane():
    dom = tank((0.5, 0.5, 1.0), 0.25)
    clumps = dem.ClumpSet.from_templates(dem.sphere(R), [[0.1, 0.0, 0.5]], density=RHO)
    pen = Penalty(Projection(dom, clumps))
    f = IPCS(dom, [fluid.NoSlip(tag="bottom")], rho=RHO, mu=1e-3, gravity=(0.0, 0.0, -G),
             penalty=pen, time_stepping=TimeStepping(dt=0.01))
    with pytest.raises(ValueError, match="mirror"):
        HydroForces(pen, f, mirror=(0, 1))
    HydroForces(pen, f, mirror=(1,))  # y = 0 passes through it
    with pytest.raises(ValueError, match="distinct"):
        HydroForces(pen, f, mirror=(1, 1))


def test_floating_sphere_held_at_its_draft_in_a_quarter_tank():
    """Water/air, the sphere (500 kg/m^3) held with its centre at the Archimedes
    equilibrium (draft 0.9992 R) on the edge x = y = 0 of a quarter tank whose mesh
    conforms to the level: the coupling's force carries its weight within 1 %, and
    the mirrored water volumes are the whole tank's."""
    from scipy.optimize import brentq

    from fedem.vof import measures
    from fedem.vof.two_phase import TwoPhase

    rb, level, half = 0.2, 0.4, 0.4
    rho_s = 500.0
    v = 4 / 3 * math.pi * rb**3

    def cap(d):
        return math.pi * d * d * (3 * rb - d) / 3

    rho_a = 1.2
    draft = brentq(lambda d: cap(d) - v * (rho_s - rho_a) / (RHO - rho_a), 0.0, 2 * rb)
    zc = level + rb - draft
    h = 2 * rb / 6
    dom = tank((half, half, 0.8), 4 * h, level=level,
               refine=[NearPoints(points=((0.0, 0.0, zc),), h=h, radius=rb + 2 * h,
                                  grow=0.1)])
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "front", "right", "back", "bottom")]
    conds.append(fluid.OpenTop(tag="top"))
    clumps = dem.ClumpSet.from_templates(dem.sphere(rb), [[0.0, 0.0, zc]], density=rho_s)
    solver = dem.DEM(clumps, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3),
                     gravity=(0.0, 0.0, -G))
    proj = Projection(dom, clumps)
    pen = Penalty(proj)
    flow = TwoPhase(dom, conds, gravity=(0.0, 0.0, -G), penalty=pen, inertia="energy",
                    gravity_form="interface")
    flow.set_initial(measures.level_fractions(flow.vof.faces, level))
    cp = ResolvedCoupling(solver, proj, pen, flow, mirror=(0, 1))
    for _ in range(3):  # held: the fluid steps, the body does not
        flow.step()
        cp.forces.compute()
    F = cp.forces.force[0]
    weight = rho_s * v * G
    inside, outside = cp.water_volumes()
    print(f"F_z {F[2]:.6g} N, weight {weight:.6g} N, rel {F[2] / weight - 1:.2e}; "
          f"water {inside:.5g} + {outside:.5g} m^3")
    assert F[2] == pytest.approx(weight, rel=0.01)
    assert F[0] == 0.0 and F[1] == 0.0
    assert inside + outside == pytest.approx((2 * half) ** 2 * level, rel=1e-6)
    assert inside == pytest.approx(cap(draft), rel=0.02)
