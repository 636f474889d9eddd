"""The monolithic Taylor-Hood solver (fedem.fluid.coupled) on exact states: water
under air (density ratio 1000, interface on cell facets) at rest, in a tank with
an open top and in a closed one (pinned pressure), stays at rest to round-off
and carries the piecewise-linear hydrostatic pressure exactly."""

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fedem import _dolfinx as dfx
from fedem import fluid, mesh
from fedem.fluid.coupled import CoupledNS

H, D, G = 0.6, 0.3, 9.81


def p_exact(x):
    return np.where(x[1] < D, 1.2 * G * (H - D) + 1000.0 * G * (D - x[1]), 1.2 * G * (H - x[1]))


@pytest.mark.parametrize("top", ["open", "closed"])
def test_two_layer_rest_state_is_exact(top):
    dom = mesh.tank((1.0, H), 0.08, level=D)
    V0 = dfx.function_space(dom.mesh, "DG", 0)
    rho, mu = fem.Function(V0), fem.Function(V0)
    rho.interpolate(lambda x: np.where(x[1] < D, 1000.0, 1.2))
    mu.interpolate(lambda x: np.where(x[1] < D, 1e-3, 1.8e-5))
    conds = [fluid.NoSlip(tag=t) for t in ("left", "right", "bottom")]
    conds.append(fluid.OpenTop(tag="top") if top == "open" else fluid.NoSlip(tag="top"))
    s = CoupledNS(dom, conds, rho=rho, mu=mu, gravity=(0.0, -G),
                  time_stepping=fluid.TimeStepping(dt=0.01))
    for _ in range(5):
        s.step()
    assert np.abs(s.u.x.array).max() < 1e-11
    pe = fem.Function(s.Q)
    pe.interpolate(p_exact)
    assert np.abs(s.p.x.array - pe.x.array).max() < 1e-9 * 1000 * G * D
    # the same state from the projection-based hydrostatic initialisation
    s.hydrostatic_pressure()
    assert np.abs(s.p.x.array - pe.x.array).max() < 1e-9 * 1000 * G * D


def test_unsupported_conditions_are_named():
    dom = mesh.dfg_channel(0.1, 0.05)
    with pytest.raises(NotImplementedError, match="free slip on 'cylinder' needs an axis"):
        CoupledNS(dom, [fluid.FreeSlip(tag="cylinder")])


@pytest.mark.parametrize("start", ["exact", "rest"])
def test_velocity_inlets_give_plane_poiseuille_exactly(start):
    """Velocity inlets on the monolithic solver (one phase): the parabola prescribed at
    both ends of a channel (a closed domain, the pressure pinned) is plane Poiseuille
    flow, which P2/P1 holds exactly, its pressure up to the constant: kept from the
    exact state, and reached from rest when the inlets' value ramps up in time (it is
    set at t^n+1 each step). (With a do-nothing outlet the solver's symmetric traction
    mu (grad u + grad u^T) n is not Poiseuille's.)"""
    L, Hc, U, mu = 2.0, 1.0, 1.0, 0.1

    def u_exact(x):
        return np.vstack([4 * U * x[1] * (Hc - x[1]) / Hc**2, 0 * x[0]])

    def p_exact(x):
        return 8 * mu * U / Hc**2 * (L - x[0])

    ramp = (lambda t: 1.0) if start == "exact" else (lambda t: min(t / 0.5, 1.0))
    conds = [fluid.VelocityInlet(tag=t, value=lambda x, t: ramp(t) * u_exact(x))
             for t in ("left", "right")] + [fluid.NoSlip(tag=t) for t in ("bottom", "top")]
    dom = mesh.tank((L, Hc), 0.15)
    s = CoupledNS(dom, conds, rho=1.0, mu=mu, time_stepping=fluid.TimeStepping(dt=0.05))
    if start == "exact":
        s.set_initial(u_exact, p_exact)
    ue, pe = fem.Function(s.V), fem.Function(s.Q)
    ue.interpolate(u_exact)
    pe.interpolate(p_exact)
    s.step()
    at_inlet = np.repeat(np.abs(s.V.tabulate_dof_coordinates()[:, 0]) < 1e-12, 2)
    np.testing.assert_allclose(s.u.x.array[at_inlet], ramp(0.05) * ue.x.array[at_inlet],
                               rtol=0, atol=1e-14)  # the value of t^1 = dt
    for _ in range(29 if start == "exact" else 149):
        s.step()
    tol = 1e-9 if start == "exact" else 1e-6
    assert np.abs(s.u.x.array - ue.x.array).max() < tol * U
    assert np.ptp(s.p.x.array - pe.x.array) < 10 * tol * p_exact(np.zeros((3, 1)))[0]


def test_backflow_term_makes_open_boundaries_energy_stable():
    """Energy theorem of the energy-stable inertia with backflow beta = 1/2: with
    p_bc = 0 on the open boundaries and no body force, the kinetic energy
    int rho |u|^2 / 2 cannot grow, whatever flows in (here the shear flow
    u = (0, -0.3 - sin 2 pi x), entering through the open top and the outlet).
    Without the term (beta = 0) the same flow blows up within 20 steps."""
    from fedem.fluid.ipcs import SolverDivergedError

    dom = mesh.tank((1.0, 1.0), 0.1)
    V0 = dfx.function_space(dom.mesh, "DG", 0)
    rho = fem.Function(V0)
    rho.x.array[:] = 1000.0
    conds = [fluid.FreeSlip(tag="left"), fluid.FreeSlip(tag="right"),
             fluid.OpenTop(tag="top"), fluid.Outlet(tag="bottom")]

    def solver(beta):
        s = CoupledNS(dom, conds, rho=rho, mu=1e-6, rho_n=rho, backflow=beta,
                      time_stepping=fluid.TimeStepping(dt=0.02))
        s.set_initial(lambda x: np.stack([0.0 * x[0], -0.3 - np.sin(2 * np.pi * x[0])]))
        return s

    with pytest.raises(SolverDivergedError, match="flow unstable"):
        s = solver(0.0)
        for _ in range(20):
            s.step()
    s = solver(0.5)
    ke = dfx.form(0.5 * rho * ufl.dot(s.u, s.u) * ufl.dx)
    E = [fem.assemble_scalar(ke)]
    for _ in range(20):
        s.step()
        E.append(fem.assemble_scalar(ke))
    E = np.array(E)
    print("kinetic energy", E[0], "->", E[-1])
    assert np.all(np.diff(E) <= 1e-12 * E[0])


def collapsing_column(h: float, steps: int, **solver):
    """A 2-D water column (0.05 x 0.1 m in a closed 0.2 x 0.12 m tank, cells of h)
    collapsing under air for `steps` steps of 2 ms, TwoPhase(**solver)."""
    from fedem.vof.measures import cell_fractions
    from fedem.vof.two_phase import TwoPhase

    dom = mesh.tank((0.2, 0.12), h)
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom", "top")]
    s = TwoPhase(dom, conds, gravity=(0.0, -G), time_stepping=fluid.TimeStepping(dt=2e-3),
                 **solver)
    s.set_initial(cell_fractions(s.vof.faces, lambda x, y: (x < 0.05) & (y < 0.1)))
    for _ in range(steps):
        s.step()
    return s


def test_kept_lu_solves_the_same_steps_as_a_new_one():
    """reuse_lu: GMRES on an earlier step's LU gives the direct solve's velocities with
    fewer factorisations than steps. Each solve is within GMRES's 1e-10 of the error;
    15 steps of a collapsing water column at density ratio 1000 (the VOF feeding back
    on the density) amplify that to 1.6e-8 of the speed: 1e-7 is the bound."""
    direct, kept = (collapsing_column(0.01, 15, reuse_lu=reuse) for reuse in (0, 20))
    speed = np.abs(direct.fluid.u.x.array).max()
    assert speed > 0.1  # the column is collapsing: the matrix changes every step
    assert np.abs(kept.fluid.u.x.array - direct.fluid.u.x.array).max() < 1e-7 * speed
    assert direct.fluid.lu_count == 15 and kept.fluid.lu_count < 15


def test_air_cfl_lets_fast_air_take_a_longer_step_than_water():
    """air_cfl: the CFL target of cells of air alone. Still water under air blowing at
    8 m/s: the step is cfl h / u of the air's fastest cell with the one target, air_cfl /
    cfl times longer with the two (below the start-up gravity-wave limit, 3.6e-3 s
    here); water moving as fast keeps the water's target."""
    from fedem.vof.measures import level_fractions
    from fedem.vof.two_phase import TwoPhase

    dom = mesh.tank((0.2, 0.12), 0.01, level=0.05)
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom", "top")]
    ts = fluid.TimeStepping(cfl=0.5, dt_max=1.0)
    dts = {}
    for air_cfl in (None, 2.5):
        for moving in ("air", "both"):
            s = TwoPhase(dom, conds, gravity=(0.0, -G), time_stepping=ts, air_cfl=air_cfl)
            s.set_initial(level_fractions(s.vof.faces, 0.05), hydrostatic=False,
                          u0=lambda x, m=moving: np.stack(
                              [np.where((x[1] > 0.07) | (m == "both"), 8.0, 0.0), 0 * x[1]]))
            dts[air_cfl, moving] = s.next_dt()
    assert dts[2.5, "air"] == pytest.approx(5.0 * dts[None, "air"], rel=1e-12)
    assert dts[None, "air"] == pytest.approx(0.5 * 0.01 / 8.0, rel=0.5)  # h ~ 0.01
    assert dts[2.5, "both"] == pytest.approx(dts[None, "both"], rel=1e-12)


@pytest.mark.parametrize("top", ["open", "closed"])
def test_block_preconditioner_solves_the_direct_solves_steps_in_3d(top):
    """linear="block": FGMRES on the Schur block preconditioner gives MUMPS's velocities
    for a water column collapsing under air in 3-D (density ratio 1000; an open top, or
    closed with the pinned pressure), in few iterations and without falling back on the
    LU. Each solve is to 1e-8 of |b| (the residual, dominated by gravity and the
    pressure, leaves ~1e-6 of the speed in the velocity); after 8 steps of the VOF
    feeding back on the density 2e-6 of the speed was measured: 1e-5 is the bound."""
    from fedem.vof.two_phase import TwoPhase

    dom = mesh.tank((0.2, 0.1, 0.12), 0.025)
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "front", "back", "bottom")]
    conds.append(fluid.OpenTop(tag="top") if top == "open" else fluid.FreeSlip(tag="top"))
    runs = []
    for linear in ("lu", "block"):
        s = TwoPhase(dom, conds, gravity=(0.0, 0.0, -G), linear=linear,
                     time_stepping=fluid.TimeStepping(dt=4e-3))
        c = s.vof.faces.centroid  # a column of whole cells (fractions are 2-D only)
        s.set_initial(((c[:, 0] < 0.06) & (c[:, 2] < 0.1)).astype(float))
        its = []
        for _ in range(8):
            s.step()
            its.append(s.fluid.krylov_its)
        runs.append((s, its))
    (direct, _), (block, its) = runs
    speed = np.abs(direct.fluid.u.x.array).max()
    assert speed > 0.05  # the column is collapsing: the matrix changes every step
    assert np.abs(block.fluid.u.x.array - direct.fluid.u.x.array).max() < 1e-5 * speed
    assert block.fluid.lu_count == 0 and 0 < max(its) <= 60


def test_auto_linear_solve_is_the_lu_for_small_2d_systems_and_the_block_one_otherwise():
    """linear="auto" (the default): an LU below AUTO_BLOCK_MIN unknowns in 2-D, the block
    solve from there and in 3-D, an LU whenever reuse_lu keeps one. The threshold
    counts the global unknowns (the same choice on every rank)."""
    from fedem.fluid.coupled import AUTO_BLOCK_MIN

    def pick(dom, **kw):
        conds = [fluid.FreeSlip(tag=t) for t in dom.facet_names]
        s = CoupledNS(dom, conds, rho=1000.0, mu=1e-3, **kw)
        return s.A.getSize()[0], s.linear

    small, big = mesh.tank((1.0, 1.0), 0.05), mesh.tank((1.0, 1.0), 0.02)
    n_small, lin_small = pick(small)
    n_big, lin_big = pick(big)
    assert n_small < AUTO_BLOCK_MIN <= n_big
    assert (lin_small, lin_big) == ("lu", "block")
    assert pick(big, reuse_lu=10)[1] == "lu"
    assert pick(mesh.tank((0.2, 0.1, 0.1), 0.05))[1] == "block"


def test_block_solve_that_fails_is_done_again_by_the_lu():
    """linear="block" held to 2 iterations (petsc override, both tries) cannot converge:
    every step is then solved by the LU it falls back on, and gives the direct solve's
    answer."""
    direct = collapsing_column(0.02, 3, linear="lu")
    fallback = collapsing_column(0.02, 3, linear="block", petsc={"ksp_max_it": 2})
    assert fallback.fluid.lu_count == 3 and fallback.fluid.robust_count == 3
    assert fallback.fluid.krylov_its == 4
    speed = np.abs(direct.fluid.u.x.array).max()
    assert np.abs(fallback.fluid.u.x.array - direct.fluid.u.x.array).max() < 1e-12 * speed


def test_block_solve_that_fails_above_the_lu_size_stops_the_step(monkeypatch):
    """Above LU_FALLBACK_MAX unknowns (an LU of the 3-D landslide site took minutes and
    5 GB a rank) a failed block solve stops the step with a message naming it."""
    from fedem.fluid import coupled
    from fedem.fluid.ipcs import SolverDivergedError

    monkeypatch.setattr(coupled, "LU_FALLBACK_MAX", 100)
    with pytest.raises(SolverDivergedError, match=r"4 FGMRES iterations in two tries"):
        collapsing_column(0.02, 1, linear="block", petsc={"ksp_max_it": 2})


def test_block_solve_that_stalls_is_done_again_with_ilu1_blocks(monkeypatch):
    """A first try held to 2 iterations fails; the second (ASM, ILU(1) blocks, 500
    iterations) solves every step: no LU, the direct solve's velocities."""
    from fedem.fluid import coupled

    monkeypatch.setitem(coupled.BLOCK_OPTIONS, "ksp_max_it", 2)
    direct = collapsing_column(0.02, 3, linear="lu")
    robust = collapsing_column(0.02, 3, linear="block")
    assert robust.fluid.robust_count == 3 and robust.fluid.lu_count == 0
    speed = np.abs(direct.fluid.u.x.array).max()
    assert np.abs(robust.fluid.u.x.array - direct.fluid.u.x.array).max() < 1e-5 * speed
