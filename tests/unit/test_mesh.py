"""gmsh builders: named tags, wall arrays that close the boundary, size fields
that refine where asked, clear errors for bad names and files."""

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from fedem import mesh


def area(dom, name=None):
    """Boundary measure (length in 2-D, area in 3-D) from the wall arrays."""
    w = dom.walls
    f = w.faces if name is None else w.faces[w.tag == dom.facet_names[name]]
    x = w.vertices[f]
    if f.shape[1] == 2:
        return float(np.linalg.norm(x[:, 1] - x[:, 0], axis=1).sum())
    return float(0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]),
                                      axis=1).sum())


def volume(dom):
    v = fem.assemble_scalar(fem.form(1.0 * ufl.dx(domain=dom.mesh)))
    return MPI.COMM_WORLD.allreduce(v, op=MPI.SUM)


def test_tank_2d_and_3d_tags_and_walls():
    d2 = mesh.tank((1.0, 0.5), 0.05)
    assert set(d2.facet_names) == {"left", "right", "bottom", "top"}
    assert d2.cell_names == {"fluid": 1}
    assert area(d2) == pytest.approx(3.0, rel=1e-12)
    assert area(d2, "top") == pytest.approx(1.0, rel=1e-12)
    assert volume(d2) == pytest.approx(0.5, rel=1e-12)
    d3 = mesh.tank((1.0, 0.4, 0.5), 0.1)
    assert set(d3.facet_names) == {"left", "right", "front", "back", "bottom", "top"}
    assert area(d3) == pytest.approx(2 * (0.4 + 0.5 + 0.2), rel=1e-12)
    assert area(d3, "bottom") == pytest.approx(0.4, rel=1e-12)
    assert mesh.stats(d3)["q_min"] > 0.2


@pytest.mark.parametrize("quarter", [False, True])
def test_cylinder_tags_and_measures(quarter):
    """Radius 0.1, height 0.3, h = 0.02: the symmetry planes are exact rectangles, the
    flat ends and the volume polygonal (chords of the circle: error ~ (h/r)^2 / 6)."""
    r, H = 0.1, 0.3
    d = mesh.cylinder(r, H, 0.02, quarter=quarter)
    part = 0.25 if quarter else 1.0
    assert set(d.facet_names) == ({"wall", "bottom", "top"} | ({"left", "front"} if quarter
                                                                else set()))
    assert volume(d) == pytest.approx(part * math.pi * r**2 * H, rel=0.01)
    assert area(d, "top") == pytest.approx(part * math.pi * r**2, rel=0.01)
    assert area(d, "wall") == pytest.approx(part * 2 * math.pi * r * H, rel=0.01)
    if quarter:
        assert area(d, "left") == pytest.approx(r * H, rel=1e-12)
        x = d.mesh.geometry.x
        assert x[:, 0].min() == pytest.approx(0.0, abs=1e-12) and x[:, 1].min() > -1e-12


def test_walls_are_closed_manifold_3d():
    """Every wall edge is shared by exactly two triangles: no gaps, no duplicates."""
    w = mesh.tank((1.0, 0.4, 0.5), 0.1).walls
    e = np.sort(np.concatenate([w.faces[:, [0, 1]], w.faces[:, [1, 2]], w.faces[:, [2, 0]]]),
                axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    assert np.all(counts == 2)
    assert w.select("bottom", "left").faces.shape[0] < w.faces.shape[0]


def test_flume_ramp_geometry():
    a, Lr = 30.0, 1.0
    d = mesh.flume(length=2.0, height=0.6, ramp_angle=a, ramp_length=Lr, h=0.05,
                   water_depth=0.3, h_surface=0.01)
    assert area(d, "ramp") == pytest.approx(Lr, rel=1e-12)
    top = Lr * math.sin(math.radians(a))
    assert area(d, "left") == pytest.approx(0.6 - top, rel=1e-12)
    area_exact = 2.0 * 0.6 - 0.5 * Lr**2 * math.sin(math.radians(a)) * math.cos(math.radians(a))
    assert volume(d) == pytest.approx(area_exact, rel=1e-12)
    d3 = mesh.flume(length=2.0, height=0.6, ramp_angle=a, ramp_length=Lr, h=0.12, width=0.3)
    assert area(d3, "ramp") == pytest.approx(Lr * 0.3, rel=1e-12)
    assert volume(d3) == pytest.approx(area_exact * 0.3, rel=1e-12)


def test_band_refinement_near_still_water_level():
    """Right-wall segments inside the band are of the band's size, outside of h."""
    d = mesh.flume(length=2.0, height=0.6, ramp_angle=30, ramp_length=1.0, h=0.05,
                   water_depth=0.3, h_surface=0.01)
    w = d.walls
    f = w.faces[w.tag == d.facet_names["right"]]
    x = w.vertices[f]
    length = np.linalg.norm(x[:, 1] - x[:, 0], axis=1)
    y = x[:, :, 1].mean(axis=1)
    assert length[np.abs(y - 0.3) < 0.02].max() < 1.5 * 0.01
    assert length[np.abs(y - 0.3) > 0.15].min() > 0.5 * 0.05


def cell_sizes(dom):
    """(centroids (n, 3), longest edge (n,)) of the local cells."""
    from fedem import _dolfinx as dfx

    msh = dom.mesh
    nloc = msh.topology.index_map(msh.topology.dim).size_local
    x = msh.geometry.x[dfx.geometry_dofmap(msh)[:nloc]]
    edges = [np.linalg.norm(x[:, i] - x[:, j], axis=1) for i in range(3) for j in range(i)]
    return x.mean(axis=1), np.max(edges, axis=0)


def test_point_and_box_refinement():
    pts = mesh.tank((1.0, 1.0), 0.1, refine=[mesh.NearPoints(points=[(0.5, 0.5)], h=0.01,
                                                             radius=0.05, grow=0.2)])
    c, h = cell_sizes(pts)
    r = np.linalg.norm(c[:, :2] - 0.5, axis=1)
    assert h[r < 0.04].max() < 1.5 * 0.01
    assert h[r > 0.3].min() > 0.5 * 0.1
    box = mesh.tank((1.0, 1.0), 0.1, refine=[mesh.InBox(lo=(0.0, 0.0), hi=(0.5, 0.5), h=0.02)])
    c, h = cell_sizes(box)
    inside = (c[:, 0] < 0.45) & (c[:, 1] < 0.45)
    assert h[inside].max() < 1.5 * 0.02
    assert h[(c[:, 0] > 0.6) & (c[:, 1] > 0.6)].min() > 0.5 * 0.1


def test_dfg_channel_tags_and_cylinder():
    d = mesh.dfg_channel(0.04, 0.008)
    assert set(d.facet_names) == {"inlet", "outlet", "walls", "cylinder"}
    assert area(d, "cylinder") == pytest.approx(math.pi * 0.1, rel=2e-3)  # polygon
    assert volume(d) == pytest.approx(2.2 * 0.41 - math.pi * 0.05**2, rel=1e-3)


def test_errors_name_the_problem(tmp_path):
    d = mesh.tank((1.0, 0.5), 0.1)
    with pytest.raises(mesh.MeshTagError, match="'inlet'.*known boundary tags"):
        d.facets("inlet")
    with pytest.raises(mesh.MeshTagError, match="wall tag 'bank'"):
        d.walls.select("bank")
    with pytest.raises(FileNotFoundError, match="nope.geo"):
        mesh.load(tmp_path / "nope.geo")
    with pytest.raises(ValueError, match="ramp_angle"):
        mesh.flume(length=2.0, height=0.6, ramp_angle=95, ramp_length=1.0, h=0.1)
    bad = tmp_path / "unnamed.geo"
    bad.write_text("Point(1)={0,0,0};Point(2)={1,0,0};Point(3)={0,1,0};"
                   "Line(1)={1,2};Line(2)={2,3};Line(3)={3,1};Curve Loop(1)={1,2,3};"
                   "Plane Surface(1)={1};Physical Curve(\"wall\")={1,2,3};")
    with pytest.raises(ValueError, match="no physical group of dimension"):
        mesh.load(bad, gdim=2)


def test_msh_round_trip(tmp_path):
    """A .msh written by gmsh loads with the same names and cells."""
    import gmsh

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("sq")
    gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
    gmsh.model.occ.synchronize()
    gmsh.model.addPhysicalGroup(1, [t for _, t in gmsh.model.getEntities(1)], 7)
    gmsh.model.setPhysicalName(1, 7, "wall")
    gmsh.model.addPhysicalGroup(2, [1], 3)
    gmsh.model.setPhysicalName(2, 3, "fluid")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.2)
    gmsh.model.mesh.generate(2)
    n_cells = len(gmsh.model.mesh.getElements(2)[1][0])
    path = tmp_path / "sq.msh"
    gmsh.write(str(path))
    gmsh.finalize()
    d = mesh.load(path)
    assert d.facet_names == {"wall": 7}
    assert d.cell_count() == n_cells
    assert area(d) == pytest.approx(4.0, rel=1e-12)
