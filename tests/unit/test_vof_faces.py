"""VOF face topology and face fluxes: geometry identities, exact divergence-free
stream-function fluxes, quadrature fluxes and their measured defect."""

import numpy as np
import pytest
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fedem import _dolfinx as dfx
from fedem import mesh, vof
from tests.conftest import box_markers


def square(n, diagonal="right"):
    msh = dmesh.create_unit_square(MPI.COMM_WORLD, n, n, dmesh.CellType.triangle,
                                   diagonal=getattr(dmesh.DiagonalType, diagonal))
    return mesh.from_dolfinx(msh, box_markers((1.0, 1.0)))


@pytest.fixture(scope="module", params=["crossed", "tank"])
def dom(request):
    return square(8, "crossed") if request.param == "crossed" else mesh.tank((1.0, 1.0), 0.125)


def test_faces_geometry(dom):
    f = vof.faces.build(dom)
    no = f.n_owned
    assert f.volume[:no].sum() == pytest.approx(1.0, rel=1e-13)
    assert np.allclose(np.linalg.norm(f.normal, axis=1), 1.0, atol=1e-14)
    mid = f.points.mean(axis=1)
    c0, c1 = f.cells[:, 0], f.cells[:, 1]
    assert np.all(np.einsum("ij,ij->i", mid - f.centroid[c0], f.normal) > 0)
    ii = f.interior
    assert np.all(np.einsum("ij,ij->i", f.centroid[c1[ii]] - mid[ii], f.normal[ii]) > 0)
    assert np.all(c1[: f.n_interior] >= 0) and np.all(c1[f.n_interior:] < 0)
    # every owned cell is closed: sum of outward n |f| over its facets is zero
    for k in range(f.gdim):
        closure = f.net_outflow(f.normal[:, k] * f.area)[:no]
        assert np.abs(closure).max() < 1e-14
    # boundary: outward normals, the whole perimeter, every facet tagged by name
    b = f.boundary
    assert f.area[b].sum() == pytest.approx(4.0, rel=1e-13)
    assert np.all(np.abs(np.einsum("ij,ij->i", mid[b] - 0.5, f.normal[b])) > 0.49)
    assert set(np.unique(f.tag[b])) <= set(dom.facet_names.values())


def test_stream_function_fluxes_are_divergence_free(dom):
    f = vof.faces.build(dom)
    flux = vof.fluxes.stream_function(f, lambda x, y, t: np.sin(3 * x + 1 + t) * np.cos(2 * y))
    for t in (0.0, 0.7):
        F = flux(t)
        d = vof.fluxes.divergence_defect(f, F)
        rate = (f.outflow_rate(F)[: f.n_owned]).max()
        assert d["max_rate"] <= 1e-13 * rate and d["relative"] < 1e-14


def test_separable_stream_function_matches():
    f = vof.faces.build(square(6))
    full = vof.fluxes.stream_function(f, lambda x, y, t: x * y * np.cos(t))
    sep = vof.fluxes.stream_function(f, lambda x, y: x * y, np.cos)
    assert np.allclose(full(0.3), sep(0.3), atol=1e-16)


def test_velocity_fluxes_exact_for_linear_fields():
    f = vof.faces.build(square(6, "crossed"))
    psi = vof.fluxes.stream_function(f, lambda x, y, t: -np.pi * ((x - 0.5) ** 2 + (y - 0.5) ** 2))
    u = vof.fluxes.velocity(f, lambda x, t: np.vstack([-2 * np.pi * (x[1] - 0.5),
                                                       2 * np.pi * (x[0] - 0.5)]), points=1)
    assert np.abs(u(0.0) - psi(0.0)).max() < 1e-14


def vortex_u(x, t):
    return np.vstack([-np.sin(np.pi * x[0]) ** 2 * np.sin(2 * np.pi * x[1]),
                      np.sin(2 * np.pi * x[0]) * np.sin(np.pi * x[1]) ** 2])


def test_quadrature_flux_defect_is_measured_and_converges():
    """Midpoint-rule fluxes of the vortex are not divergence-free cell by cell:
    the defect (O(h^3) per facet over V = O(h^2): order 1 in max_rate) is measured
    and falls with h; the 3-point rule leaves far less."""
    rates = []
    for n in (8, 16, 32):
        f = vof.faces.build(square(n))
        rates.append(vof.fluxes.divergence_defect(f, vof.fluxes.velocity(f, vortex_u, 1)(0.0))
                     ["max_rate"])
        three = vof.fluxes.divergence_defect(f, vof.fluxes.velocity(f, vortex_u, 3)(0.0))
        assert three["max_rate"] < 1e-3 * rates[-1]
    order = np.polyfit(np.log([1 / 8, 1 / 16, 1 / 32]), np.log(rates), 1)[0]
    assert rates[-1] > 1e-3 and order > 0.8


def test_from_function_matches_analytic():
    dom = square(6, "crossed")
    f = vof.faces.build(dom)
    V = dfx.function_space(dom.mesh, "Lagrange", 2, (2,))
    u = fem.Function(V)
    u.interpolate(lambda x: np.vstack([-2 * np.pi * (x[1] - 0.5), 2 * np.pi * (x[0] - 0.5)]))
    psi = vof.fluxes.stream_function(f, lambda x, y, t: -np.pi * ((x - 0.5) ** 2 + (y - 0.5) ** 2))
    assert np.abs(vof.fluxes.from_function(f, u) - psi(0.0)).max() < 1e-13


def test_p1_average_and_gradient():
    dom = square(10, "crossed")
    f = vof.faces.build(dom)
    p1 = vof.P1Average(dom.mesh, f)
    assert np.allclose(p1.values(np.full(f.n_cells, 0.3)), 0.3, atol=1e-15)
    # exact gradient of a linear P1 field
    X = dom.mesh.geometry.x
    lin = fem.Function(p1.V1)
    lin.interpolate(lambda x: 2.0 * x[0] - 3.0 * x[1])
    g = p1.gradient(lin.x.array)
    assert np.allclose(g, [2.0, -3.0], atol=1e-12)
    assert X.shape[0] > 0
    # interface length of a sharp disc
    R = 0.3
    a = vof.measures.cell_fractions(f, lambda x, y: np.hypot(x - 0.5, y - 0.5) <= R)
    assert p1.interface_length(a) == pytest.approx(2 * np.pi * R, rel=0.1)


def test_cell_fractions_of_a_half_plane():
    f = vof.faces.build(square(8, "crossed"))  # y = 0.5 is a mesh line: exact fractions
    a = vof.measures.cell_fractions(f, lambda x, y: y <= 0.5)
    assert np.dot(f.volume[: f.n_owned], a[: f.n_owned]) == pytest.approx(0.5, abs=1e-12)
    # a slanted line: area 0.65 to sampling accuracy, a one-cell band
    a = vof.measures.cell_fractions(f, lambda x, y: y <= 0.5 + 0.3 * x)
    assert np.dot(f.volume[: f.n_owned], a[: f.n_owned]) == pytest.approx(0.65, abs=2e-3)
    area, count, h = vof.measures.band(f, a)
    assert count > 0 and h == pytest.approx(1 / 8 / np.sqrt(2), rel=1e-12)
    assert vof.measures.thickness(f, a, np.hypot(1.0, 0.3)) < 1.5
