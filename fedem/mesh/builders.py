"""gmsh builders of the standard domains: tank, cylinder, flume with a ramp, DFG channel.

Each returns a :class:`~fedem.mesh.domain.Domain` whose boundary tags carry
names. Lengths in metres; `h` is the background element size and `refine`
a list of :mod:`fedem.mesh.refinement` specs.
"""

from __future__ import annotations

import math

import gmsh
from mpi4py import MPI

from . import refinement
from .load import from_model, gmsh_session


def _tag_by_position(dim_b: int, rules: dict, default: str | None = None) -> dict:
    """Group boundary entities by a predicate on their centre of mass.

    rules: name -> predicate(x, y, z) -> bool (first match wins)."""
    groups: dict = {n: [] for n in rules}
    if default:
        groups.setdefault(default, [])
    # the exterior boundary only: fragments (e.g. a tank's level) add interior entities
    outer = gmsh.model.getBoundary(gmsh.model.getEntities(dim_b + 1), combined=True,
                                   oriented=False)
    for _, tag in sorted(outer):
        x, y, z = gmsh.model.occ.getCenterOfMass(dim_b, tag)
        for name, pred in rules.items():
            if pred(x, y, z):
                groups[name].append(tag)
                break
        else:
            if default is None:
                raise RuntimeError(f"boundary entity {tag} at ({x:.3g},{y:.3g},{z:.3g}) untagged")
            groups[default].append(tag)
    return {n: t for n, t in groups.items() if t}


def _finish(gdim: int, groups: dict, cell_name: str, h: float, refine, order_names) -> None:
    gmsh.model.occ.synchronize()
    for i, name in enumerate(order_names, start=1):
        if name in groups:
            gmsh.model.addPhysicalGroup(gdim - 1, groups[name], i)
            gmsh.model.setPhysicalName(gdim - 1, i, name)
    vols = [t for _, t in gmsh.model.getEntities(gdim)]
    gmsh.model.addPhysicalGroup(gdim, vols, 1)
    gmsh.model.setPhysicalName(gdim, 1, cell_name)
    refinement.apply(list(refine or ()), h)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: good triangles
    gmsh.model.mesh.generate(gdim)
    gmsh.model.mesh.optimize("")  # default tetrahedral optimiser (no Netgen in Debian gmsh)


def tank(size, h: float, refine=(), comm=MPI.COMM_WORLD, axisymmetric: bool = False,
         level: float | None = None):
    """Rectangular tank [0, L] x [0, H] (2-D) or [0, L] x [0, W] x [0, H] (3-D).

    Boundary tags: left, right, bottom, top (+ front, back in 3-D; in 3-D
    front is y = 0). With axisymmetric=True (2-D only) x is r and "left" is
    the axis. Cells: "fluid". level (m, 0 < level < H): the mesh conforms to
    the horizontal line (plane) at that height, e.g. a still-water level, so
    a flat free surface there lies on cell facets (alpha exactly 0 or 1).
    """
    gdim = len(size)
    if gdim not in (2, 3):
        raise ValueError(f"tank size must have 2 or 3 lengths, got {size!r}")
    if axisymmetric and gdim != 2:
        raise ValueError("an axisymmetric tank is 2-D (r, z)")
    eps = 1e-9 * max(size)
    with gmsh_session(comm) as root:
        if root:
            if gdim == 2:
                L, H = size
                gmsh.model.occ.addRectangle(0, 0, 0, L, H)
                rules = {"left": lambda x, y, z: abs(x) < eps,
                         "right": lambda x, y, z: abs(x - L) < eps,
                         "bottom": lambda x, y, z: abs(y) < eps,
                         "top": lambda x, y, z: abs(y - H) < eps}
            else:
                L, W, H = size
                gmsh.model.occ.addBox(0, 0, 0, L, W, H)
                rules = {"left": lambda x, y, z: abs(x) < eps,
                         "right": lambda x, y, z: abs(x - L) < eps,
                         "front": lambda x, y, z: abs(y) < eps,
                         "back": lambda x, y, z: abs(y - W) < eps,
                         "bottom": lambda x, y, z: abs(z) < eps,
                         "top": lambda x, y, z: abs(z - H) < eps}
            if level is not None:
                if not 0.0 < level < size[-1]:
                    raise ValueError(f"tank level must lie in (0, {size[-1]}), got {level!r}")
                cut = (gmsh.model.occ.addRectangle(0, 0, 0, size[0], level) if gdim == 2
                       else gmsh.model.occ.addBox(0, 0, 0, size[0], size[1], level))
                gmsh.model.occ.fragment([(gdim, 1)], [(gdim, cut)])
            gmsh.model.occ.synchronize()
            groups = _tag_by_position(gdim - 1, rules)
            _finish(gdim, groups, "fluid", h, refine, list(rules))
        return from_model(comm, gdim, f"tank{tuple(size)}", axisymmetric)


def cylinder(radius: float, height: float, h: float, refine=(), comm=MPI.COMM_WORLD,
             quarter: bool = False):
    """Upright 3-D cylinder r <= radius, 0 <= z <= height, axis x = y = 0; with quarter,
    the sector x >= 0, y >= 0 only (a domain with two symmetry planes through the
    axis: fedem.coupling's ``mirror=(0, 1)``).

    Boundary tags: wall (the curved side), bottom, top (+ left: x = 0 and front:
    y = 0 of the quarter, as in tank). Cells: "fluid".
    """
    if not (radius > 0.0 and height > 0.0):
        raise ValueError(f"cylinder radius and height must be > 0, got {radius!r}, {height!r}")
    eps = 1e-9 * max(radius, height)
    with gmsh_session(comm) as root:
        if root:
            gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, height, radius,
                                       angle=0.5 * math.pi if quarter else 2.0 * math.pi)
            gmsh.model.occ.synchronize()
            rules = {"left": lambda x, y, z: quarter and abs(x) < eps,
                     "front": lambda x, y, z: quarter and abs(y) < eps,
                     "bottom": lambda x, y, z: abs(z) < eps,
                     "top": lambda x, y, z: abs(z - height) < eps}
            groups = _tag_by_position(2, rules, default="wall")
            _finish(3, groups, "fluid", h, refine, ["wall", *rules])
        return from_model(comm, 3, f"cylinder({radius}, {height}{', quarter' if quarter else ''})",
                          False)


def flume(*, length: float, height: float, ramp_angle: float, ramp_length: float,
          h: float, width: float | None = None, water_depth: float | None = None,
          h_surface: float | None = None, refine=(), comm=MPI.COMM_WORLD):
    """A flume whose left end is a ramp (the slide plane) into the basin.

    The ramp runs from the toe (ramp_length cos a, 0) up to (0, ramp_length sin a),
    a = ramp_angle in degrees; the bed is y = 0 (z = 0 in 3-D) up to x = length;
    height is the top of the domain. width=None gives the 2-D (x, y) section,
    otherwise it is extruded over [0, width] in y (3-D, z up). With water_depth
    and h_surface, cells of size h_surface fill a band of half-width 3 h_surface
    around the still-water level; with water_depth the mesh conforms to that level
    (a flat free surface on facets, as tank(level=)).
    Tags: ramp, bottom, right, top, left (the wall above the ramp top)
    (+ front, back in 3-D). Cells: "fluid".
    """
    a = math.radians(ramp_angle)
    x_toe, y_top = ramp_length * math.cos(a), ramp_length * math.sin(a)
    if not 0 < ramp_angle < 90:
        raise ValueError(f"ramp_angle must lie in (0, 90) degrees, got {ramp_angle}")
    if x_toe >= length or y_top > height:
        raise ValueError("the ramp must fit inside the flume: ramp_length*cos(a) < length "
                         "and ramp_length*sin(a) <= height")
    gdim = 2 if width is None else 3
    up = gdim - 1
    refine = list(refine)
    if water_depth is not None and h_surface is not None:
        refine.append(refinement.Band(axis=up, level=water_depth, half_width=3 * h_surface,
                                      h=h_surface, grow=6 * h_surface))
    eps = 1e-7 * length
    with gmsh_session(comm) as root:
        if root:
            occ = gmsh.model.occ
            pts2 = [(0.0, y_top), (x_toe, 0.0), (length, 0.0), (length, height), (0.0, height)]
            if y_top >= height - eps:
                pts2.pop()  # ramp reaches the top: no left wall above it
            p = [occ.addPoint(x, y, 0.0) for x, y in pts2]
            lines = [occ.addLine(p[i], p[(i + 1) % len(p)]) for i in range(len(p))]
            section = [(2, occ.addPlaneSurface([occ.addCurveLoop(lines)]))]
            if water_depth is not None and 0.0 < water_depth < height:
                # the mesh conforms to the still-water level, as tank(level=) does, so a
                # flat surface lies on facets (through cells, rho g is not a gradient of
                # the P1 pressure and still water moved at 0.5 m/s within 0.05 s)
                xw = max(0.0, (y_top - water_depth) / math.tan(a))
                cut = occ.addLine(occ.addPoint(xw, water_depth, 0.0),
                                  occ.addPoint(length, water_depth, 0.0))
                out, _ = occ.fragment(section, [(1, cut)])
                section = [e for e in out if e[0] == 2]
            if gdim == 3:
                occ.rotate(section, 0, 0, 0, 1, 0, 0, math.pi / 2)  # (x, y) -> (x, z)
                occ.extrude(section, 0, width, 0)
                # rotation put the section in y = 0 facing -y; extrude towards +y

            occ.synchronize()

            def on_ramp(x, y, z):
                v = z if gdim == 3 else y
                return x < x_toe - eps and abs(v - (y_top - x * math.tan(a))) < 1e-6 * length

            rules = {"ramp": on_ramp,
                     "bottom": (lambda x, y, z: abs(z if gdim == 3 else y) < eps),
                     "right": (lambda x, y, z: abs(x - length) < eps),
                     "top": (lambda x, y, z: abs((z if gdim == 3 else y) - height) < eps),
                     "left": (lambda x, y, z: abs(x) < eps)}
            if gdim == 3:
                rules["front"] = lambda x, y, z: abs(y) < eps
                rules["back"] = lambda x, y, z: abs(y - width) < eps
            groups = _tag_by_position(gdim - 1, rules)
            _finish(gdim, groups, "fluid", h, refine, list(rules))
        return from_model(comm, gdim, "flume")


# DFG 2D benchmark geometry (Schafer & Turek 1996)
DFG_LENGTH, DFG_HEIGHT, DFG_CENTRE, DFG_RADIUS = 2.2, 0.41, (0.2, 0.2), 0.05


def dfg_channel(h: float, h_cylinder: float, comm=MPI.COMM_WORLD, refine=()):
    """The DFG channel [0, 2.2] x [0, 0.41] minus the cylinder r = 0.05 at (0.2, 0.2).

    h_cylinder is the element size on the cylinder, growing to h over 0.25 m
    (the wake gets h/2 up to x = 1.0 through a box field).
    Tags: inlet, outlet, walls, cylinder. Cells: "fluid".
    """
    L, H, (cx, cy), r = DFG_LENGTH, DFG_HEIGHT, DFG_CENTRE, DFG_RADIUS
    eps = 1e-7
    with gmsh_session(comm) as root:
        if root:
            occ = gmsh.model.occ
            rect = occ.addRectangle(0, 0, 0, L, H)
            disk = occ.addDisk(cx, cy, 0, r, r)
            occ.cut([(2, rect)], [(2, disk)])
            occ.synchronize()
            rules = {"inlet": lambda x, y, z: abs(x) < eps,
                     "outlet": lambda x, y, z: abs(x - L) < eps,
                     "walls": lambda x, y, z: abs(y) < eps or abs(y - H) < eps,
                     "cylinder": lambda x, y, z: math.hypot(x - cx, y - cy) < 2 * r}
            groups = _tag_by_position(1, rules)
            specs = [refinement.NearCurves(curves=tuple(groups["cylinder"]), h=h_cylinder,
                                           radius=0.0, grow=0.25),
                     refinement.InBox(lo=(0.1, 0.1), hi=(1.0, 0.31), h=max(h / 2, h_cylinder),
                                      grow=0.05)] + list(refine)
            _finish(2, groups, "fluid", h, specs, list(rules))
        return from_model(comm, 2, "dfg_channel")
