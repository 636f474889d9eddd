"""VOF advection: conservation to round-off, boundedness by construction, the
open-boundary volume balance, conservative counted clipping, sub-cycling under
the VOF CFL, the THINC cell-average solve."""

import numpy as np
import pytest
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fedem import mesh, vof
from fedem.mesh import MeshTagError
from fedem.vof import stage
from tests.conftest import box_markers


def square(n, diagonal="right"):
    msh = dmesh.create_unit_square(MPI.COMM_WORLD, n, n, dmesh.CellType.triangle,
                                   diagonal=getattr(dmesh.DiagonalType, diagonal))
    return mesh.from_dolfinx(msh, box_markers((1.0, 1.0)))


def disc(cx, cy, R):
    return lambda x, y: np.hypot(x - cx, y - cy) <= R


def vortex_psi(x, y):  # psi = 0 on the walls of the unit square: a closed box
    return -np.sin(np.pi * x) ** 2 * np.sin(np.pi * y) ** 2 / np.pi


def test_closed_box_volume_drift_below_1e10_over_1000_steps():
    adv = vof.Advection(square(32))
    f = adv.faces
    adv.set_initial(vof.measures.cell_fractions(f, disc(0.5, 0.75, 0.15)))
    flux = vof.fluxes.stream_function(f, vortex_psi, lambda t: np.cos(np.pi * t / 8.0))
    dt = 0.5 * 0.5 / (32 * 2.83)  # about one sub-step per step
    for _ in range(1000):
        adv.advance(flux, dt)
    s = adv.stats()
    print(s)
    assert s["steps"] == 1000 and s["substeps"] < 1300
    assert abs(s["drift"]) < 1e-10 and abs(s["balance"]) < 1e-10
    assert s["inflow"] == 0.0 and abs(s["outflow"]) < 1e-30
    assert s["alpha_min"] >= -1e-12 and s["alpha_max"] <= 1.0 + 1e-12
    assert s["clipped"] == 0.0 and s["cfl_max"] <= 0.5 + 1e-12


def test_uniform_water_stays_exactly_bounded():
    """alpha = 1 everywhere under divergence-free fluxes: stays 1 to round-off."""
    adv = vof.Advection(mesh.tank((1.0, 1.0), 0.1))
    adv.set_initial(np.ones(adv.faces.n_cells))
    flux = vof.fluxes.stream_function(adv.faces, vortex_psi, lambda t: 1.0)(0.0)
    for _ in range(20):
        adv.advance(flux, 0.05)
    a = adv.cell_values()[: adv.faces.n_owned]
    assert np.abs(a - 1.0).max() < 1e-13


def test_open_boundary_balance_closes_to_round_off():
    """Water flows in on the left (alpha_b = 1) while a disc leaves on the right:
    V(t) = V(0) + inflow - outflow, and inflow = U H t exactly."""
    dom = square(24)
    adv = vof.Advection(dom, inflow={"left": 1.0})
    f = adv.faces
    adv.set_initial(vof.measures.cell_fractions(f, disc(0.8, 0.5, 0.15)))
    flux = vof.fluxes.stream_function(f, lambda x, y: 1.0 * y, lambda t: 1.0)(0.0)  # u = (1, 0)
    T = 0.4
    for _ in range(10):
        adv.advance(flux, T / 10)
    s = adv.stats()
    print(s)
    assert s["inflow"] == pytest.approx(1.0 * 1.0 * T, rel=1e-12)
    assert s["outflow"] > 0.5 * np.pi * 0.15 ** 2  # most of the disc has left
    assert abs(s["balance"]) < 1e-12
    assert s["alpha_min"] >= -1e-12 and s["alpha_max"] <= 1.0 + 1e-12


def test_inflow_by_unknown_name_is_an_error():
    with pytest.raises(MeshTagError, match="inlet"):
        vof.Advection(square(4), inflow={"inlet": 1.0})


def test_limiter_keeps_bounds_at_cfl_one_with_steep_thinc():
    """A very steep reconstruction at CFL 1 would overshoot; the outflow limiter
    keeps alpha in [0, 1] (and is seen to act)."""
    adv = vof.Advection(square(24, "crossed"), sharpening=vof.THINC(beta=10.0), cfl=1.0)
    f = adv.faces
    adv.set_initial(vof.measures.cell_fractions(f, disc(0.5, 0.75, 0.15)))
    flux = vof.fluxes.stream_function(
        f, lambda x, y: -np.pi * ((x - 0.5) ** 2 + (y - 0.5) ** 2), lambda t: 1.0)(0.0)
    for _ in range(8):
        adv.advance(flux, 1.0 / 16)
    s = adv.stats()
    print(s)
    assert s["limited"] > 0
    assert s["alpha_min"] >= -1e-12 and s["alpha_max"] <= 1.0 + 1e-12
    assert abs(s["balance"]) < 1e-12


def test_clipping_is_conservative_and_counted():
    """Midpoint-rule fluxes of the vortex have a cell divergence defect: without
    clipping alpha leaves [0, 1] (measured); with clip=True it stays inside, the
    water volume balance still closes and the clipped volume is reported."""
    runs = {}
    for clip in (False, True):
        adv = vof.Advection(square(16), clip=clip)
        f = adv.faces
        adv.set_initial(vof.measures.cell_fractions(f, disc(0.5, 0.6, 0.25)))
        u = vof.fluxes.velocity(f, lambda x, t: np.vstack([
            -np.sin(np.pi * x[0]) ** 2 * np.sin(2 * np.pi * x[1]),
            np.sin(2 * np.pi * x[0]) * np.sin(np.pi * x[1]) ** 2]), points=1)
        assert vof.fluxes.divergence_defect(f, u(0.0))["max_rate"] > 1e-2
        for _ in range(10):
            adv.advance(u, 0.05)
        runs[clip] = adv.stats()
    free, clipped = runs[False], runs[True]
    print(free, clipped)
    assert free["alpha_max"] > 1.0 + 1e-6 and free["clipped"] == 0.0
    assert clipped["alpha_min"] >= 0.0 and clipped["alpha_max"] <= 1.0 + 1e-15
    assert clipped["clipped"] > 0.0 and clipped["clip_events"] > 0
    assert abs(clipped["balance"]) < 1e-12


def test_substeps_follow_the_vof_cfl():
    adv = vof.Advection(square(20), cfl=0.4)
    f = adv.faces
    adv.set_initial(vof.measures.cell_fractions(f, disc(0.5, 0.5, 0.2)))
    F = vof.fluxes.stream_function(f, lambda x, y: 0.5 * y - 0.2 * x, lambda t: 1.0)(0.0)
    rate = f.outflow_rate(F)[: f.n_owned].max()
    info = adv.advance(F, 0.3)
    n = info["substeps"]
    assert info["cfl"] == pytest.approx(0.3 * rate / n, rel=1e-14)
    assert info["cfl"] <= 0.4 * (1 + 1e-12) and 0.3 * rate / (n - 1) > 0.4  # the fewest


def test_sharpening_keeps_the_interface_thin():
    """Translation of a disc: THINC stays within 3 cells and is far more accurate
    than plain first-order upwind (which smears over many cells)."""
    out = {}
    for name, sharp in (("thinc", vof.THINC()), ("upwind", None)):
        adv = vof.Advection(square(32), sharpening=sharp)
        f = adv.faces
        adv.set_initial(vof.measures.cell_fractions(f, disc(0.3, 0.3, 0.15)))
        F = vof.fluxes.stream_function(f, lambda x, y: y - x, lambda t: 1.0)(0.0)  # u = (1, 1)
        for _ in range(4):
            adv.advance(F, 0.1)
        a = adv.cell_values()
        exact = vof.measures.cell_fractions(f, disc(0.7, 0.7, 0.15))
        out[name] = (vof.measures.l1_error(f, a, exact),
                     vof.measures.thickness(f, a, 2 * np.pi * 0.15), adv.stats())
    print(out)
    (e_t, th_t, s_t), (e_u, th_u, _) = out["thinc"], out["upwind"]
    assert th_t <= 3.0 and th_u > 4.0
    assert e_t < 0.5 * e_u and e_t / (np.pi * 0.15 ** 2) < 0.15
    assert s_t["alpha_min"] >= -1e-12 and s_t["alpha_max"] <= 1 + 1e-12


def test_thinc_cell_average_solve():
    dom = mesh.tank((1.0, 1.0), 0.1)
    adv = vof.Advection(dom)
    rec = adv._rec
    rng = np.random.default_rng(1)
    cells = np.arange(adv.faces.n_owned)
    th = rng.uniform(0.0, 2 * np.pi, len(cells))
    n = np.column_stack([np.cos(th), np.sin(th)])
    for lo, hi in ((1e-4, 1e-3), (1e-3, 0.999), (0.999, 1 - 1e-4)):
        a = rng.uniform(lo, hi, len(cells))
        d = rec.solve_d(cells, n, a)
        assert np.abs(rec.residual(cells, n, a, d)).max() < 2e-6
        d = rec.solve_d(cells, n, a, iterations=40)
        assert np.abs(rec.residual(cells, n, a, d)).max() < 1e-13


def test_thinc_1d_closed_form():
    B, smin, smax = 2.0, np.array([-0.4]), np.array([0.7])
    k = 400000  # midpoint rule
    s = smin[0] + (np.arange(k) + 0.5) * (smax[0] - smin[0]) / k
    for a in (1e-5, 0.2, 0.5, 0.93):
        d = stage.d_uniform(smin[0], smax[0], a, B)
        H = 0.5 * (1 + np.tanh(B * (s + d)))
        assert H.mean() == pytest.approx(a, rel=1e-8)


def test_thinc_parameters_validated():
    with pytest.raises(ValueError, match="beta"):
        vof.THINC(beta=0.0)
    with pytest.raises(ValueError, match="cfl"):
        vof.Advection(square(4), cfl=1.5)


def test_stage_limiter_empties_a_cell_exactly():
    """Two cells of volume 1, one facet carrying F = 1 from cell 0 to cell 1 for dt = 1
    (CFL 1), cell 0 reconstructed with a sharpened face value 0.9 > its alpha 0.3:
    the limiter scales the face value to 0.3 (sw = 1/3), so cell 0 empties to
    exactly 0, cell 1 gains 0.3 and the volume is kept. A second case where the
    face value 0.1 would take out more air than cell 0 holds (alpha 0.8): the
    scaled face value is 1 - 0.2 = 0.8 (sa = 2/9)."""
    c0, c1, cb = np.array([0]), np.array([1]), np.zeros(0, dtype=np.int64)
    F, V = np.array([1.0]), np.ones(2)
    rec = np.array([1, 0], dtype=np.int8)
    for a0, face, sw_exp, sa_exp, moved in ((0.3, 0.9, 1 / 3, 1.0, 0.3),
                                            (0.8, 0.1, 1.0, 2 / 9, 0.8)):
        a, af = np.array([a0, 0.0]), np.array([face])
        sw, sa = np.empty(2), np.empty(2)
        assert stage.outflow_scales(a, F, c0, c1, cb, af, rec, V, 1.0, 2, sw, sa) == 1
        assert sw[0] == pytest.approx(sw_exp, rel=1e-15) and sa[0] == pytest.approx(sa_exp)
        out, flux = np.empty(2), np.empty(1)
        stage.divergence_update(a, F, 1.0, c0, c1, cb, af, rec, sw, sa, np.zeros(0), 1.0 / V,
                                2, out, flux)
        assert flux[0] == pytest.approx(moved, rel=1e-15)
        assert out == pytest.approx([a0 - moved, moved], abs=1e-16)
        assert out.sum() == pytest.approx(a.sum(), rel=1e-15)
    # an unreconstructed upwind cell keeps its face value: no scaling
    rec[:] = 0
    assert stage.outflow_scales(np.array([0.3, 0.0]), F, c0, c1, cb, np.array([0.3]), rec, V,
                                1.0, 2, sw, sa) == 0
    assert (sw == 1.0).all() and (sa == 1.0).all()
