"""The one place that knows how DOLFINx 0.5 (Debian 12) and 0.9 (Debian 13) differ.

Everything else in fedem calls these helpers and never branches on the
DOLFINx version. Detection is by feature (does the attribute exist), not by
parsing version strings; ../shared/DOLFINX.md lists the differences.
"""

from __future__ import annotations

import logging
import os

import numpy as np
from dolfinx import fem, geometry, la, plot
from dolfinx import io as dio
from dolfinx import mesh as dmesh
from dolfinx.fem import petsc as fem_petsc  # noqa: F401  (re-exported for callers)
from dolfinx.io import gmshio
from petsc4py import PETSc

NEW_API = hasattr(fem, "functionspace")  # 0.9 and later

# PETSc >= 3.20 (Debian 13) computes the multiple dot products and updates of GMRES
# with BLAS gemv, whose rounding depends on where the vectors lie in memory: the
# same solve gave answers 1e-18 apart from one run to the next in one process, and
# restarts were not bit for bit. The plain loops are deterministic. (Read when a
# vector is created, so set before any is; read once here so that a run creating no
# vector does not end with PETSc's "options you set that were not used" on stdout.)
if PETSc.Sys.getVersion() >= (3, 20, 0):
    for _name in ("vec_mdot_use_gemv", "vec_maxpy_use_gemv"):
        PETSc.Options()[_name] = 0
        PETSc.Options().getBool(_name)

# FFCx's JIT leaves the root logger at INFO, which prints every C compile line.
if logging.getLogger().level <= logging.INFO:
    logging.getLogger().setLevel(logging.WARNING)

# FFCx compilation: rank 0 compiles, the others wait; the default 10 s is too
# short for P2 Navier-Stokes forms (see PLATFORM.md).
JIT_OPTIONS = {"timeout": int(os.environ.get("FEDEM_JIT_TIMEOUT", "600"))}
_FORM_OPTIONS: dict = {}

SCATTER_ADD = la.InsertMode.add if hasattr(la, "InsertMode") else la.ScatterMode.add


# --- function spaces ---------------------------------------------------------
def function_space(msh, family: str, degree: int, shape: tuple | None = None):
    """Scalar (shape None) or vector/tensor (shape=(gdim,)) Lagrange/DG space."""
    if NEW_API:
        el = (family, degree) if shape is None else (family, degree, tuple(shape))
        return fem.functionspace(msh, el)
    if shape is None:
        return fem.FunctionSpace(msh, (family, degree))
    return fem.VectorFunctionSpace(msh, (family, degree), dim=shape[0])


def petsc_vec(u: fem.Function):
    """The PETSc vector that wraps a Function's local array."""
    return u.x.petsc_vec if hasattr(u.x, "petsc_vec") else u.vector


def cell_dofs(V) -> np.ndarray:
    """(num_cells_local_incl_ghosts, dofs_per_cell) block-dof indices of V."""
    dm = V.dofmap.list
    if isinstance(dm, np.ndarray):
        return dm
    return dm.array.reshape(-1, V.dofmap.dof_layout.num_dofs)


def geometry_dofmap(msh) -> np.ndarray:
    """(num_cells, nodes_per_cell) indices into msh.geometry.x."""
    dm = msh.geometry.dofmap
    if isinstance(dm, np.ndarray):
        return dm
    return dm.array.reshape(-1, dm.links(0).size)


def cpp_mesh(msh):
    return msh._cpp_object if hasattr(msh, "_cpp_object") else msh._mesh


def incident_entities(msh, entities, d0: int, d1: int) -> np.ndarray:
    if NEW_API:
        return dmesh.compute_incident_entities(msh.topology, entities, d0, d1)
    return dmesh.compute_incident_entities(msh, entities, d0, d1)


# --- forms -------------------------------------------------------------------
def form(expr):
    """Compile a UFL form once, with fedem's JIT options."""
    if NEW_API:
        return fem.form(expr, jit_options=JIT_OPTIONS, form_compiler_options=_FORM_OPTIONS)
    return fem.form(expr, jit_params=JIT_OPTIONS, form_compiler_params=_FORM_OPTIONS)


def expression(expr, points):
    if NEW_API:
        return fem.Expression(expr, points, jit_options=JIT_OPTIONS)
    return fem.Expression(expr, points, jit_params=JIT_OPTIONS)


# --- gmsh --------------------------------------------------------------------
def model_to_mesh(model, comm, rank: int, gdim: int):
    """(mesh, cell_tags, facet_tags) from the gmsh model on `rank`.

    On 0.9 the mesh is created with ghosted shared facets so interior-facet
    (DG upwind) forms work in parallel.
    """
    if NEW_API:
        partitioner = dmesh.create_cell_partitioner(dmesh.GhostMode.shared_facet)
        out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim, partitioner=partitioner)
    else:
        out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    msh, ct, ft = out[0], out[1], out[2]
    return msh, ct, ft


# --- point search --------------------------------------------------------------
def bb_tree(msh, dim: int | None = None):
    dim = msh.topology.dim if dim is None else dim
    if hasattr(geometry, "bb_tree"):
        return geometry.bb_tree(msh, dim)
    return geometry.BoundingBoxTree(msh, dim)


def colliding_cells(msh, tree, points: np.ndarray) -> np.ndarray:
    """For each point (N, 3) the index of one local cell that contains it, or -1."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if hasattr(geometry, "compute_collisions_points"):
        cand = geometry.compute_collisions_points(tree, points)
    else:
        cand = geometry.compute_collisions(tree, points)
    hits = geometry.compute_colliding_cells(msh, cand, points)
    out = np.full(len(points), -1, dtype=np.int32)
    for i in range(len(points)):
        c = hits.links(i)
        if len(c):
            out[i] = c[0]
    return out


# --- plotting and output -------------------------------------------------------
def vtk_mesh(obj):
    """(topology, cell_types, x) for a pyvista UnstructuredGrid of a mesh or P1/P2 space."""
    fn = plot.vtk_mesh if hasattr(plot, "vtk_mesh") else plot.create_vtk_mesh
    return fn(obj)


def write_meshtags(xdmf: dio.XDMFFile, msh, tags) -> None:
    try:
        xdmf.write_meshtags(tags, msh.geometry)
    except TypeError:
        xdmf.write_meshtags(tags)


def field_writer(comm, path: str, msh, functions):
    """A writer for time series of (P1 or DG) fields: VTX where ADIOS2 exists, else XDMF.

    Returns an object with write(t) and close().
    """
    if hasattr(dio, "VTXWriter"):
        w = dio.VTXWriter(comm, str(path).replace(".xdmf", ".bp"), functions)
        return w
    return _XDMFSeries(comm, path, msh, functions)


class _XDMFSeries:
    def __init__(self, comm, path, msh, functions):
        self.file = dio.XDMFFile(comm, str(path), "w")
        self.file.write_mesh(msh)
        self.functions = list(functions)

    def write(self, t: float) -> None:
        for f in self.functions:
            self.file.write_function(f, t)

    def close(self) -> None:
        self.file.close()


__all__ = [
    "NEW_API", "SCATTER_ADD", "function_space", "petsc_vec", "cell_dofs", "geometry_dofmap",
    "cpp_mesh", "incident_entities", "form", "expression", "model_to_mesh", "bb_tree",
    "colliding_cells", "vtk_mesh", "write_meshtags", "field_writer", "fem_petsc",
    "interpolate", "entities_to_geometry", "interpolation_points", "taylor_hood_space",
]


def interpolate(u: fem.Function, f, cells=None) -> None:
    """u.interpolate(f) restricted to `cells` (keyword renamed cells -> cells0 in 0.9)."""
    if cells is None:
        u.interpolate(f)
    elif NEW_API:
        u.interpolate(f, cells0=cells)
    else:
        u.interpolate(f, cells=cells)


def entities_to_geometry(msh, dim: int, entities) -> np.ndarray:
    """(n, nodes) geometry-node indices of mesh entities of dimension dim."""
    entities = np.asarray(entities, dtype=np.int32)
    if hasattr(dmesh, "entities_to_geometry"):
        return np.asarray(dmesh.entities_to_geometry(msh, dim, entities, False))
    from dolfinx import cpp

    return np.asarray(cpp.mesh.entities_to_geometry(msh._mesh, dim, entities, False))


def interpolation_points(V) -> np.ndarray:
    """Reference interpolation points of V's element (a method in 0.5, a property later)."""
    pts = V.element.interpolation_points
    return pts() if callable(pts) else pts


def taylor_hood_space(msh, degree: int = 2):
    """The mixed space [P_degree]^gdim x P_(degree-1) of a monolithic (u, p) solve."""
    gdim = msh.geometry.dim
    if NEW_API:
        import basix.ufl

        cell = msh.basix_cell()
        el = basix.ufl.mixed_element([basix.ufl.element("Lagrange", cell, degree, shape=(gdim,)),
                                      basix.ufl.element("Lagrange", cell, degree - 1)])
        return fem.functionspace(msh, el)
    import ufl

    cell = msh.ufl_cell()
    el = ufl.MixedElement([ufl.VectorElement("Lagrange", cell, degree),
                           ufl.FiniteElement("Lagrange", cell, degree - 1)])
    return fem.FunctionSpace(msh, el)
