"""The VOF on axisymmetric (r, z) meshes: revolved volumes, r-weighted face fluxes.

A cell's volume is 2 pi int_K r dA and a facet's flux 2 pi int_f r u.n ds
(fedem.vof.faces, fluxes), so alpha is a fraction of the revolved volume and
the water volume is in m^3. Checked here: the measures are the revolved ones
(Pappus, exact); fluxes of a divergence-free axisymmetric velocity, from a
Stokes stream function, from quadrature or from a P2 Function, are
divergence-free cell by cell to round-off and ConservativeFluxes makes any
fluxes so; the r-weighted level cut and THINC condition hold; still water
stays at rest (level on facets, and through cells with the interfacial
gravity); a sphere of water on the axis translates with its volume conserved
to round-off, bounded, its centroid moving with the flow; a water column on
the axis collapses outward, bounded and conservative.
"""

import numpy as np
import pytest
from dolfinx import fem

from fedem import _dolfinx as dfx
from fedem import fluid, mesh, vof
from fedem.vof import measures
from fedem.vof.conservative import ConservativeFluxes
from fedem.vof.potential import (
    InterfacePotential,
    fraction_below,
    revolved_fraction_below,
    revolved_level_heights,
)
from fedem.vof.sharpening import Reconstruction
from fedem.vof.two_phase import TwoPhase

G = 9.81
RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def cylinder():
    """A closed cylinder r < 0.5, 0 < z < 0.8 (m) meshed in its (r, z) half-section."""
    dom = mesh.tank((0.5, 0.8), 0.05, axisymmetric=True)
    return dom, vof.faces.build(dom)


def test_revolved_measures(cylinder):
    dom, f = cylinder
    R, H = 0.5, 0.8
    assert f.axisymmetric
    assert f.volume.sum() == pytest.approx(np.pi * R**2 * H, rel=1e-13)
    assert f.area[f.boundary].sum() == pytest.approx(2 * np.pi * R * (R + H), rel=1e-13)
    axis = f.boundary[f.tag[f.boundary] == dom.facet_id("left")]
    assert len(axis) > 0 and np.all(f.area[axis] == 0.0)
    # the section's measures stay planar
    assert f.planar_volume.sum() == pytest.approx(R * H, rel=1e-13)
    plain = vof.faces.build(dom.mesh)  # a bare mesh is planar
    assert not plain.axisymmetric and np.array_equal(plain.volume, f.planar_volume)


def test_fluxes_of_a_divergence_free_field(cylinder):
    """u = (r z, -z^2): (1/r) d(r^2 z)/dr - 2 z = 0, Stokes psi = r^2 z^2 / 2. The
    stream-function fluxes, the facet quadrature of u and the facet quadrature of its
    P2 interpolant (r u.n is cubic: the 2-point rule is exact) agree to round-off and
    every cell's fluxes sum to zero."""
    dom, f = cylinder
    F = vof.fluxes.stream_function(f, lambda r, z: 0.5 * r**2 * z**2, lambda t: 1.0)(0.0)
    Fq = vof.fluxes.velocity(f, lambda x, t: np.stack([x[0] * x[1], -x[1] ** 2]))(0.0)
    u = fem.Function(dfx.function_space(dom.mesh, "Lagrange", 2, (2,)))
    u.interpolate(lambda x: np.stack([x[0] * x[1], -x[1] ** 2]))
    Fu = vof.fluxes.from_function(f, u)
    scale = np.abs(F).max()
    assert np.abs(Fq - F).max() < 1e-13 * scale and np.abs(Fu - F).max() < 1e-13 * scale
    for flux in (F, Fq, Fu):
        assert vof.fluxes.divergence_defect(f, flux)["relative"] < 1e-13
    axis = f.boundary[f.tag[f.boundary] == dom.facet_id("left")]
    assert np.all(F[axis] == 0.0) and np.all(Fu[axis] == 0.0)
    # the planar flux of the same field is not divergence-free cell by cell
    planar = vof.fluxes.from_function(vof.faces.build(dom.mesh), u)
    assert vof.fluxes.divergence_defect(f, planar * 2 * np.pi)["relative"] > 1e-2


def test_conservative_fluxes_are_divergence_free_in_the_revolved_sense(cylinder):
    dom, f = cylinder
    # a closed flow (psi = 0 on the boundary) plus 5 % noise on the interior facets
    F = vof.fluxes.stream_function(
        f, lambda r, z: (r * (0.5 - r) * z * (0.8 - z)) ** 2, lambda t: 1.0)(0.0)
    noisy = F.copy()
    ni = f.n_interior
    noisy[:ni] += 0.05 * np.abs(F).max() * RNG.standard_normal(ni)
    cf = ConservativeFluxes(dom, f)
    G_ = cf(noisy)
    print("conservative fluxes (axisymmetric):", cf.last)
    assert vof.fluxes.divergence_defect(f, noisy)["relative"] > 1e-2
    assert cf.last["residual"] < 1e-10
    assert np.all(G_[f.boundary] == 0.0)
    assert np.abs(cf(F) - F).max() < 1e-9 * np.abs(F).max()  # left alone


def test_revolved_level_cut():
    """revolved_fraction_below against 64^2-point sampling weighted by r, its inverse,
    and the r-weighted cell_fractions of a level against level_fractions."""
    v = RNG.uniform(0.0, 1.0, (300, 3, 2))
    n = RNG.standard_normal((300, 2))
    n /= np.linalg.norm(n, axis=1)[:, None]
    s = np.einsum("mkd,md->mk", v, n)
    alpha = RNG.uniform(0.0, 1.0, 300)
    lv = revolved_level_heights(v, s, alpha)
    np.testing.assert_allclose(revolved_fraction_below(v, s, lv), alpha, atol=1e-12)
    b = measures._subtriangle_centroids(64)
    p = np.einsum("qk,ckd->cqd", b, v)
    below = np.einsum("cqd,cd->cq", p, n) < lv[:, None]
    sampled = (below * p[..., 0]).sum(axis=1) / p[..., 0].sum(axis=1)
    assert np.abs(sampled - alpha).max() < 0.01  # the sampling's own error (1/64 per side)
    # the planar fraction is a different one: r-weighting is not a detail
    assert np.abs(fraction_below(s, lv) - alpha).max() > 0.05


def test_level_fractions_and_potential(cylinder):
    """level_fractions holds the revolved water volume of a level exactly, and the
    interface potential of that level surface is constant (the r-weighted cut gives back
    its exact height; with the planar cut it is not)."""
    D = 0.213
    dom = mesh.tank((0.3, 0.4), 0.03, axisymmetric=True)
    f = vof.faces.build(dom)
    a = measures.level_fractions(f, D)
    assert np.dot(f.volume, a) == pytest.approx(np.pi * 0.3**2 * D, rel=1e-13)
    sampled = measures.cell_fractions(f, lambda r, z: z < D, n=32)
    assert np.abs(sampled - a).max() < 0.02
    pot = InterfacePotential(dom, f, (0.0, -G))
    pot.update(a)
    assert pot.data_cells > 10
    np.testing.assert_allclose(pot.phi.x.array, -G * D, rtol=1e-9)


def test_thinc_condition_is_r_weighted(cylinder):
    """The THINC cell-average condition with weights w_q r_q is met (the 6 fixed Newton
    steps of axisymmetric faces: residual ~1e-16 here, 1e-3 after 4 in axis cells)."""
    dom, f = cylinder
    rec = Reconstruction(vof.THINC(), f, vof.P1Average(dom.mesh, f))
    cells = np.arange(f.n_cells)
    n = RNG.standard_normal((f.n_cells, 2))
    n /= np.linalg.norm(n, axis=1)[:, None]
    a = RNG.uniform(0.01, 0.99, f.n_cells)
    d = rec.solve_d(cells, n, a)
    assert np.abs(rec.residual(cells, n, a, d)).max() < 1e-6
    # the planar condition differs: the weights matter in cells near the axis
    assert np.abs(rec.residual(cells, n, a, d) - _planar_residual(rec, cells, n, a, d)).max() \
        > 1e-3


def _planar_residual(rec, cells, n, a, d):
    s = rec._projections(cells, n)
    return (0.5 * (1.0 + np.tanh(rec.params.beta * (s + d[:, None])))) @ rec.qw - a


def _still_tank(dom, alpha, steps=50, **kw):
    conds = [fluid.FreeSlip(tag="left")] + [fluid.NoSlip(tag=t) for t in ("right", "bottom",
                                                                          "top")]
    tp = TwoPhase(dom, conds, gravity=(0.0, -G),
                  time_stepping=fluid.TimeStepping(cfl=0.5, dt_max=0.01), **kw)
    tp.set_initial(alpha(tp.vof.faces))
    for _ in range(steps):
        tp.step()
    return tp


def test_still_water_level_on_facets():
    D = 0.2
    tp = _still_tank(mesh.tank((0.3, 0.4), 0.04, level=D, axisymmetric=True),
                     lambda f: measures.cell_fractions(f, lambda r, z: z < D))
    s = tp.vof.stats()
    print("axisymmetric still water, level on facets: t", tp.t, "max speed", tp.max_speed(),
          "m/s, drift", s["drift"])
    assert s["volume0"] == pytest.approx(np.pi * 0.3**2 * D, rel=1e-13)
    assert tp.max_speed() < 1e-8  # measured 4e-12 m/s after 50 steps (0.36 s)
    assert abs(s["drift"]) < 1e-10


def test_still_water_level_through_cells():
    """The level cuts cells (their revolved fractions from level_fractions); gravity as
    the interfacial force. Measured 5e-12 m/s after 50 steps."""
    tp = _still_tank(mesh.tank((0.3, 0.4), 0.03, axisymmetric=True),
                     lambda f: measures.level_fractions(f, 0.213), gravity_form="interface")
    s = tp.vof.stats()
    print("axisymmetric still water, level through cells: max speed", tp.max_speed(),
          "drift", s["drift"])
    assert tp.max_speed() < 1e-8
    assert abs(s["drift"]) < 1e-10


def _revolved_centroid_z(f):
    """z of each cell's revolved centroid, int r z dA / int r dA (exact for triangles)."""
    r, z = f.vertices[..., 0], f.vertices[..., 1]
    return (np.einsum("ck,ck->c", r, z) + r.sum(axis=1) * z.sum(axis=1)) / (4 * r.sum(axis=1))


def test_sphere_translates_along_the_axis():
    """A sphere of water (radius a = 0.2 m) on the axis in a uniform axial velocity
    W = 1 m/s (Stokes psi = -W r^2/2), 35 steps of 0.02 s (210 sub-steps), h = 0.025 m.

    Tolerances: the volume is conserved to round-off (nothing reaches the outflow);
    the initial fractions sample each cell on 16^2 points, which resolves the sphere's
    volume to (h/a)^2/64 = 2.4e-4 (measured 4e-5); a sharp profile translated by upwind
    fluxes keeps its centroid to a small fraction of a cell (bound h/10; measured
    0.007 h), and its shape within a shell of a quarter cell (E1 / (4 pi a^2 h) < 0.25;
    measured 0.16)."""
    h, a, z0, W, T, n = 0.025, 0.2, 0.3, 1.0, 0.7, 35
    adv = vof.Advection(mesh.tank((0.5, 1.8), h, axisymmetric=True))
    f = adv.faces
    psi = vof.fluxes.stream_function(f, lambda r, z: -0.5 * W * r**2, lambda t: 1.0)
    adv.set_initial(measures.cell_fractions(f, lambda r, z: r**2 + (z - z0) ** 2 < a**2, n=16))
    zc = _revolved_centroid_z(f)

    def centroid():
        al = adv.cell_values()
        return np.dot(f.volume * al, zc) / np.dot(f.volume, al)

    zc0 = centroid()
    for _ in range(n):
        adv.advance(psi, T / n)
    s = adv.stats()
    exact = 4.0 / 3.0 * np.pi * a**3
    moved = measures.cell_fractions(f, lambda r, z: r**2 + (z - z0 - W * T) ** 2 < a**2)
    e1 = measures.l1_error(f, adv.cell_values(), moved) / (4 * np.pi * a**2 * h)
    print(f"sphere: {s['substeps']} sub-steps, drift {s['drift']:.2e}, balance "
          f"{s['balance']:.2e}, V/V_exact - 1 = {s['volume'] / exact - 1:.2e}, centroid "
          f"error {(centroid() - z0 - W * T) / h:.4f} h, E1/(A h) {e1:.3f}, alpha in "
          f"[{s['alpha_min']:.2e}, {s['alpha_max']:.6f}], {s['wall_s']:.2f} s")
    assert s["substeps"] >= 200
    assert abs(s["drift"]) < 1e-12 and abs(s["balance"]) < 1e-12
    assert abs(s["volume"] / exact - 1.0) < (h / a) ** 2 / 64
    assert abs(zc0 - z0) < 0.01 * h
    assert abs(centroid() - (z0 + W * T)) < 0.1 * h
    assert e1 < 0.25
    assert s["alpha_min"] >= -1e-3 and s["alpha_max"] <= 1.0 + 1e-3


def _front(tp):
    """Largest r of an alpha = 1/2 crossing between neighbouring cell centroids (m)."""
    f, a = tp.vof.faces, tp.vof.cell_values()
    ni = f.n_interior
    c0, c1 = f.cells[:ni, 0], f.cells[:ni, 1]
    a0, a1 = a[c0], a[c1]
    cross = ((a0 - 0.5) * (a1 - 0.5) <= 0.0) & (a0 != a1)
    s = (0.5 - a0[cross]) / (a1[cross] - a0[cross])
    r = f.centroid[c0[cross], 0] + s * (f.centroid[c1[cross], 0] - f.centroid[c0[cross], 0])
    return float(r.max(initial=0.0))


def test_column_collapses_outward():
    """A water column r < a, z < 2a (a = 0.1 m) on the axis, free-slip walls, h = a/6,
    CFL-adaptive steps to t = 0.15 s. Measured: 44 steps, the front from 1.01 a to 2.0 a,
    drift 3e-15, alpha in [0, 1 + 4e-13]."""
    a = 0.1
    dom = mesh.tank((5 * a, 2.5 * a), a / 6, axisymmetric=True)
    tp = TwoPhase(dom, [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom", "top")],
                  gravity=(0.0, -G))
    tp.set_initial(measures.cell_fractions(tp.vof.faces, lambda r, z: (r < a) & (z < 2 * a)))
    V0 = tp.vof.volume()
    assert V0 == pytest.approx(2 * np.pi * a**3, rel=1e-2)  # the sampled column
    fronts = [_front(tp)]
    while tp.t < 0.15 - 1e-9:
        tp.step()
        fronts.append(_front(tp))
    s = tp.vof.stats()
    print(f"column collapse: {len(fronts) - 1} steps, front/a {fronts[0] / a:.3f} -> "
          f"{fronts[-1] / a:.3f}, drift {s['drift']:.1e}, alpha in [{s['alpha_min']:.1e}, "
          f"{s['alpha_max'] - 1:.1e} + 1], max speed {tp.max_speed():.2f} m/s")
    assert abs(s["drift"]) < 1e-10
    assert s["alpha_min"] >= -1e-3 and s["alpha_max"] <= 1.0 + 1e-3
    assert np.all(np.diff(fronts) >= 0.0)
    assert fronts[-1] > 1.5 * a and fronts[0] < 1.05 * a
