"""Flows whose exact solution lies in the P2/P1 space: the solver must reproduce
them to solver tolerance (plane Poiseuille, Couette, Hagen-Poiseuille in r-z)."""

import numpy as np
import pytest
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fedem import fluid, mesh
from tests.conftest import TIGHT, box_markers


def structured(L, n, axisymmetric=False):
    msh = dmesh.create_rectangle(MPI.COMM_WORLD, [np.zeros(2), np.array(L)], n,
                                 dmesh.CellType.triangle,
                                 diagonal=dmesh.DiagonalType.crossed)
    return mesh.from_dolfinx(msh, box_markers(L), axisymmetric=axisymmetric)


def max_error(V, f, u):
    e = fem.Function(V)
    e.interpolate(f)
    loc = np.abs(e.x.array - u.x.array).max(initial=0.0)
    return MPI.COMM_WORLD.allreduce(loc, op=MPI.MAX)


def run_steady(dom, conds, u_exact, p_exact, mu, steps=30, dt=0.05, from_rest=False):
    s = fluid.IPCS(dom, conds, rho=1.0, mu=mu, time_stepping=fluid.TimeStepping(dt=dt),
                   petsc=TIGHT)
    if not from_rest:
        s.set_initial(u_exact, p_exact)
    for _ in range(steps):
        s.step()
    return s, max_error(s.V, u_exact, s.u), max_error(s.Q, p_exact, s.p)


@pytest.mark.parametrize("gmsh_mesh", [False, True])
def test_plane_poiseuille_is_exact(gmsh_mesh):
    L, H, U, mu = 2.0, 1.0, 1.0, 0.1
    dom = mesh.tank((L, H), 0.15) if gmsh_mesh else structured((L, H), (8, 4))

    def u_exact(x):
        return np.vstack([4 * U * x[1] * (H - x[1]) / H**2, 0 * x[0]])

    def p_exact(x):
        return 8 * mu * U / H**2 * (L - x[0])

    conds = [fluid.VelocityInlet(tag="left", value=lambda x, t: u_exact(x)),
             fluid.NoSlip(tag="bottom"), fluid.NoSlip(tag="top"), fluid.Outlet(tag="right")]
    s, eu, ep = run_steady(dom, conds, u_exact, p_exact, mu)
    assert eu < 1e-9 * U
    assert ep < 1e-8 * p_exact(np.zeros((3, 1)))[0]
    # started from rest it converges to the same solution
    s, eu, ep = run_steady(dom, conds, u_exact, p_exact, mu, steps=150, dt=0.1, from_rest=True)
    assert eu < 1e-6 * U


def test_couette_is_exact():
    L, H, U, mu = 1.0, 0.5, 0.3, 0.05
    dom = structured((L, H), (6, 3))

    def u_exact(x):
        return np.vstack([U * x[1] / H, 0 * x[0]])

    conds = [fluid.VelocityInlet(tag="left", value=lambda x, t: u_exact(x)),
             fluid.VelocityInlet(tag="top", value=(U, 0.0)), fluid.NoSlip(tag="bottom"),
             fluid.Outlet(tag="right")]
    _, eu, ep = run_steady(dom, conds, u_exact, lambda x: 0 * x[0], mu)
    assert eu < 1e-10
    assert ep < 1e-10


def test_hagen_poiseuille_axisymmetric_is_exact():
    """u_z = U (1 - r^2/R^2), p = 4 mu U / R^2 (L - z) in the r-z half plane."""
    R, L, U, mu = 0.5, 2.0, 1.0, 0.1
    dom = structured((R, L), (4, 12), axisymmetric=True)

    def u_exact(x):
        return np.vstack([0 * x[0], U * (1 - x[0] ** 2 / R**2)])

    def p_exact(x):
        return 4 * mu * U / R**2 * (L - x[1])

    conds = [fluid.FreeSlip(tag="left"),  # the axis r = 0
             fluid.NoSlip(tag="right"),
             fluid.VelocityInlet(tag="bottom", value=lambda x, t: u_exact(x)),
             fluid.Outlet(tag="top")]
    s, eu, ep = run_steady(dom, conds, u_exact, p_exact, mu)
    assert eu < 1e-9
    assert ep < 1e-8 * p_exact(np.zeros((3, 1)))[0]
    # the flux through the pipe is pi R^2 U / 2, per radian R^2 U / 4
    assert s.flux("top") == pytest.approx(R**2 * U / 4, rel=1e-9)


def test_unknown_tag_is_named():
    dom = structured((1.0, 1.0), (2, 2))
    with pytest.raises(mesh.MeshTagError, match="'inflow'.*known boundary tags"):
        fluid.IPCS(dom, [fluid.NoSlip(tag="inflow")])


@pytest.mark.parametrize("pressure", ["variable", "constant"])
def test_two_layer_hydrostatic_with_density_field(pressure):
    """Water under air (rho a DG0 field, ratio 1000, interface on cell faces): the
    piecewise-linear hydrostatic pressure is a discrete steady state of both
    pressure steps (k = 1/rho, and k = 1/rho_min), and for k = 1/rho it is what
    hydrostatic_pressure() computes from the density alone."""
    from fedem import _dolfinx as dfx

    H, g = 1.0, 9.81
    dom = structured((0.5, H), (4, 8))
    V0 = dfx.function_space(dom.mesh, "DG", 0)
    rho = fem.Function(V0)
    rho.interpolate(lambda x: np.where(x[1] < 0.5, 1000.0, 1.0))
    mu = fem.Function(V0)
    mu.interpolate(lambda x: np.where(x[1] < 0.5, 1e-3, 1.8e-5))

    def p_exact(x):
        return np.where(x[1] < 0.5, 1.0 * g * 0.5 + 1000.0 * g * (0.5 - x[1]),
                        1.0 * g * (H - x[1]))

    conds = [fluid.NoSlip(tag=t) for t in ("left", "right", "bottom")]
    conds.append(fluid.OpenTop(tag="top"))
    s = fluid.IPCS(dom, conds, rho=rho, mu=mu, gravity=(0.0, -g),
                   rho_min=1.0 if pressure == "constant" else None, pressure=pressure,
                   time_stepping=fluid.TimeStepping(dt=0.01), petsc=TIGHT)
    if pressure == "variable":
        s.hydrostatic_pressure()
        assert max_error(s.Q, p_exact, s.p) < 1e-9 * 1000 * g * 0.5
    else:
        s.set_initial(None, p_exact)
    for _ in range(10):
        s.step()
    assert max_error(s.V, lambda x: 0 * x[:2], s.u) < 1e-10
    assert max_error(s.Q, p_exact, s.p) < 1e-9 * 1000 * g * 0.5
    with pytest.raises(ValueError, match="rho_min"):
        fluid.IPCS(dom, conds, rho=rho, mu=mu, pressure="constant")


def plug_flow(convection, steps, comm=MPI.COMM_WORLD):
    """Water (rho 1000, mu 1e-3) let in at 1 m/s through a 0.4 x 0.1 m channel with
    free-slip walls and a do-nothing outlet, h = 2 cm (cell Reynolds number 2e4), from
    rest, dt 5 ms; the plug u = (1, 0) lies in P2. Returns the max deviation from it
    (m/s) every 10 steps, or stops at the flow's CFL watch."""
    dom = mesh.tank((0.4, 0.1), 0.02, comm=comm)
    conds = [fluid.VelocityInlet(tag="left", value=(1.0, 0.0)), fluid.Outlet(tag="right"),
             fluid.FreeSlip(tag="bottom"), fluid.FreeSlip(tag="top")]
    s = fluid.IPCS(dom, conds, rho=1000.0, mu=1e-3, convection=convection, petsc=TIGHT,
                   time_stepping=fluid.TimeStepping(dt=5e-3))
    dev = []
    for k in range(steps):
        s.step()
        if k % 10 == 9:
            loc = np.abs(s.u.x.array.reshape(-1, 2) - [1.0, 0.0]).max(initial=0.0)
            dev.append(comm.allreduce(loc, op=MPI.MAX))
    return np.array(dev)


def test_plug_inflow_at_high_cell_reynolds_number_needs_the_advective_form():
    """The skew form's Temam term (rho/2) div(u_e) U forces the mean flow with IPCS's
    divergence error: the deviation grows to metres per second and the CFL watch
    stops the run before t = 0.75 s. Without it the start-up transient (0.2 m/s)
    decays towards the exact plug (measured 0.098 at 0.25 s, 0.022 at 0.75 s)."""
    dev = plug_flow("advective", 150)
    assert dev[4] < 0.15 and dev[-1] < 0.05 and dev[-1] < 0.4 * dev[4]
    with pytest.raises(fluid.SolverDivergedError, match="flow unstable"):
        plug_flow("skew", 150)


def test_unknown_convection_form_is_refused():
    with pytest.raises(ValueError, match="convection must be one of"):
        plug_flow("upwind", 1)
