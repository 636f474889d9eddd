"""Boundary conditions with exact answers: free slip (axis-aligned and Nitsche on a
tilted channel), open top (hydrostatic pressure, outflow, total pressure on inflow),
adaptive dt from the CFL target, and a clear stop when the flow blows up."""

import math

import gmsh
import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

from fedem import fluid, mesh
from fedem.mesh.builders import _finish, _tag_by_position
from fedem.mesh.load import from_model, gmsh_session
from tests.conftest import TIGHT

RHO, MU, G = 1000.0, 1e-3, 9.81


def max_err(V, f, u):
    e = fem.Function(V)
    e.interpolate(f)
    return MPI.COMM_WORLD.allreduce(np.abs(e.x.array - u.x.array).max(initial=0), op=MPI.MAX)


def run(dom, conds, steps=20, dt=0.01, gravity=None, u0=None, p0=None, rho=RHO, **kw):
    s = fluid.IPCS(dom, conds, rho=rho, mu=MU, gravity=gravity, petsc=TIGHT,
                   time_stepping=fluid.TimeStepping(dt=dt), **kw)
    s.set_initial(u0, p0)
    for _ in range(steps):
        s.step()
    return s


def test_free_slip_axis_aligned_gives_plug_flow():
    U = 0.2
    dom = mesh.tank((1.0, 0.3), 0.06)
    conds = [fluid.VelocityInlet(tag="left", value=(U, 0.0)), fluid.Outlet(tag="right"),
             fluid.FreeSlip(tag="bottom"), fluid.FreeSlip(tag="top")]
    s = run(dom, conds, steps=10, u0=lambda x: np.vstack([U + 0 * x[0], 0 * x[0]]))
    assert max_err(s.V, lambda x: np.vstack([U + 0 * x[0], 0 * x[0]]), s.u) < 1e-10
    # p = 0 up to the solvers: the predictor's rtol (1e-12) leaves div u* ~ 1e-12 U / h,
    # which the pressure step turns into rho a0 / dt L^2 div u* ~ 5e-7 Pa at most
    # (measured 3e-9 Pa on DOLFINx 0.5, 1.8e-8 on 0.9; the dynamic pressure is 40 Pa)
    assert max_err(s.Q, lambda x: 0 * x[0], s.p) < 1e-7


def tilted_channel(angle_deg, L=1.0, W=0.3, h=0.06):
    """A rectangle rotated by angle: walls not aligned with the axes."""
    a = math.radians(angle_deg)
    t, nrm = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    with gmsh_session() as root:
        if root:
            gmsh.model.occ.addRectangle(0, 0, 0, L, W)
            gmsh.model.occ.rotate([(2, 1)], 0, 0, 0, 0, 0, 1, a)
            gmsh.model.occ.synchronize()

            def s(x, y):
                return np.dot([x, y], t)

            def n(x, y):
                return np.dot([x, y], nrm)

            rules = {"inlet": lambda x, y, z: abs(s(x, y)) < 1e-6,
                     "outlet": lambda x, y, z: abs(s(x, y) - L) < 1e-6,
                     "wall_a": lambda x, y, z: abs(n(x, y)) < 1e-6,
                     "wall_b": lambda x, y, z: abs(n(x, y) - W) < 1e-6}
            _finish(2, _tag_by_position(1, rules), "fluid", h, (), list(rules))
        return from_model(MPI.COMM_WORLD, 2, "tilted"), t


def test_free_slip_nitsche_on_tilted_walls():
    U = 0.2
    dom, t = tilted_channel(25.0)
    conds = [fluid.VelocityInlet(tag="inlet", value=tuple(U * t)), fluid.Outlet(tag="outlet"),
             fluid.FreeSlip(tag="wall_a"), fluid.FreeSlip(tag="wall_b")]
    exact = U * t
    s = run(dom, conds, steps=10,
            u0=lambda x: np.vstack([exact[0] + 0 * x[0], exact[1] + 0 * x[0]]))
    err = max_err(s.V, lambda x: np.vstack([exact[0] + 0 * x[0], exact[1] + 0 * x[0]]), s.u)
    assert err < 1e-8 * U


def test_open_top_hydrostatic():
    """Still water under an open top: u stays 0 and p = rho g (H - y) (P1 exact)."""
    H = 0.5
    dom = mesh.tank((1.0, H), 0.08)
    conds = [fluid.NoSlip(tag=t) for t in ("left", "right", "bottom")]
    conds.append(fluid.OpenTop(tag="top", p=0.0))
    def p_exact(x):
        return RHO * G * (H - x[1])

    s = run(dom, conds, steps=5, gravity=(0.0, -G), p0=p_exact)  # stays exact
    assert max_err(s.Q, p_exact, s.p) < 1e-9 * RHO * G * H
    assert max_err(s.V, lambda x: 0 * x[:2], s.u) < 1e-10
    s = run(dom, conds, steps=40, gravity=(0.0, -G))  # found from p = 0
    # the start-up transient (u ~ 1e-3 m/s after 0.4 s) decays; p is then hydrostatic
    assert max_err(s.Q, p_exact, s.p) < 1e-6 * RHO * G * H
    assert max_err(s.V, lambda x: 0 * x[:2], s.u) < 5e-3


@pytest.mark.parametrize("direction", [+1, -1])
def test_open_top_outflow_and_total_pressure_inflow(direction):
    """Uniform vertical flow through the open top: leaving, p_top = p_amb; entering,
    the total pressure is ambient, p_top = p_amb - rho U^2 / 2."""
    H, U = 0.5, 0.1 * direction
    dom = mesh.tank((0.4, H), 0.08)
    conds = [fluid.VelocityInlet(tag="bottom", value=(0.0, U)), fluid.OpenTop(tag="top"),
             fluid.FreeSlip(tag="left"), fluid.FreeSlip(tag="right")]
    p_top = 0.0 if direction > 0 else -0.5 * RHO * U**2
    s = run(dom, conds, steps=10, gravity=(0.0, -G),
            u0=lambda x: np.vstack([0 * x[0], U + 0 * x[0]]),
            p0=lambda x: p_top + RHO * G * (H - x[1]))
    assert max_err(s.V, lambda x: np.vstack([0 * x[0], U + 0 * x[0]]), s.u) < 1e-9
    assert max_err(s.Q, lambda x: p_top + RHO * G * (H - x[1]), s.p) < 1e-8 * RHO * G * H
    assert s.flux("top") == pytest.approx(0.4 * U, rel=1e-9)


def test_adaptive_dt_follows_cfl_target():
    U = 0.5
    dom = mesh.tank((1.0, 0.3), 0.06)
    conds = [fluid.VelocityInlet(tag="left", value=(U, 0.0)), fluid.Outlet(tag="right"),
             fluid.FreeSlip(tag="bottom"), fluid.FreeSlip(tag="top")]
    ts = fluid.TimeStepping(cfl=0.4, dt_min=1e-6, dt_max=0.5, growth=1.2)
    s = fluid.IPCS(dom, conds, rho=1.0, mu=MU, time_stepping=ts, petsc=TIGHT)
    s.set_initial(lambda x: np.vstack([U + 0 * x[0], 0 * x[0]]))
    dts = [s.step().dt for _ in range(30)]
    target = 0.4 * min(s.h_cell[np.isfinite(s.h_cell)]) / U
    target = MPI.COMM_WORLD.allreduce(target, op=MPI.MIN)
    assert dts[-1] == pytest.approx(target, rel=1e-6)
    assert s.cfl(dts[-1]) == pytest.approx(0.4, rel=1e-6)
    assert all(b <= 1.2 * a * (1 + 1e-12) for a, b in zip(dts, dts[1:], strict=False))


def test_blow_up_stops_with_step_time_and_cfl():
    U = 1.0
    dom = mesh.tank((1.0, 0.3), 0.06)
    conds = [fluid.VelocityInlet(tag="left", value=(U, 0.0)), fluid.Outlet(tag="right"),
             fluid.NoSlip(tag="bottom"), fluid.NoSlip(tag="top")]
    s = fluid.IPCS(dom, conds, rho=1.0, mu=MU, petsc=TIGHT,
                   time_stepping=fluid.TimeStepping(dt=0.5, cfl_abort=3.0))
    with pytest.raises(fluid.SolverDivergedError, match=r"step 1, t = 0.5 s.*max CFL"):
        s.step()
    s.u.x.array[:] = np.nan
    with pytest.raises(fluid.SolverDivergedError, match="step"):
        s.step(0.01)
