"""Wave gauges: the free-surface elevation on vertical lines, from the water fraction.

A gauge at the horizontal position h ((x) in 2-D, (x, y) in 3-D) reads

    eta(h) = z_bed(h) + integral of alpha(h, z) dz over the column,

z_bed the lowest point of the column inside the domain: the height the water
in the column would have if it lay in one layer (the usual definition of a
depth-integrated wave gauge). With a DG0 alpha the integral is the sum over
the cells the vertical line crosses of alpha_c times the length of the line
inside the cell, so a still level on cell facets reads exactly and any level
to within a fraction of a cell.

Parallel: each rank sums over its owned cells only and the sums (and the
column bottom, a minimum) are reduced through fedem.diagnostics, so every
rank gets the same value, which does not depend on the partition beyond
round-off. Plain numpy: the caller passes the owned cells' vertices and the
alpha values of those cells.
"""

from __future__ import annotations

import numpy as np

from .. import diagnostics

#: the vertical line is moved by this fraction of the domain size off its given
#: position, in a direction no mesh lines up with: a line exactly along a facet
#: would otherwise be counted in both cells that share it
NUDGE = 1e-9
_NUDGE_DIR = np.array([0.6180339887, 0.3819660113])


def column_cells(vertices: np.ndarray, point) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The simplices a vertical line crosses: (cell indices, z of entry (m), length (m)).

    vertices (n, gdim + 1, gdim) m: simplices (triangles in 2-D, tetrahedra in
    3-D), the last coordinate vertical; point (gdim - 1,) m: the line's
    horizontal position. On the line p(z) = (point, z) the barycentric
    coordinates are affine in z, lambda_i = a_i + b_i z, and the line is inside
    where every lambda_i >= 0.
    """
    V = np.asarray(vertices, dtype=float)
    n, k, d = V.shape
    p = np.asarray(point, dtype=float).reshape(d - 1)
    lo, hi = V[:, :, : d - 1].min(axis=1), V[:, :, : d - 1].max(axis=1)
    cand = np.flatnonzero(np.all((lo <= p) & (p <= hi), axis=1))
    if len(cand) == 0:
        return cand, np.zeros(0), np.zeros(0)
    v0 = V[cand, 0]
    T = np.swapaxes(V[cand, 1:] - v0[:, None, :], 1, 2)  # (m, d, d): columns v_i - v0
    Tinv = np.linalg.inv(T)
    c = np.concatenate([np.broadcast_to(p, (len(cand), d - 1)) - v0[:, : d - 1],
                        -v0[:, d - 1:]], axis=1)
    a = np.einsum("mij,mj->mi", Tinv, c)
    b = Tinv[:, :, d - 1]
    a = np.concatenate([1.0 - a.sum(axis=1, keepdims=True), a], axis=1)  # lambda_0 too
    b = np.concatenate([-b.sum(axis=1, keepdims=True), b], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = -a / b
    z_lo = np.where(b > 0, z, -np.inf).max(axis=1)
    z_hi = np.where(b < 0, z, np.inf).min(axis=1)
    ok = np.all((b != 0) | (a >= 0), axis=1) & (z_hi > z_lo)
    return cand[ok], z_lo[ok], (z_hi - z_lo)[ok]


class WaveGauges:
    """Elevation eta (m) at fixed horizontal points, read from a DG0 alpha.

    vertices (n_owned, gdim + 1, gdim) m: this rank's owned cells; points
    (npts, gdim - 1) m; names (npts,) column names; comm: the mesh's
    communicator; size (m): the domain size, for the nudge of the lines.
    """

    def __init__(self, vertices, points, names, comm, size: float = 1.0):
        pts = np.asarray(points, dtype=float).reshape(len(names), -1)
        shift = NUDGE * size * _NUDGE_DIR[: pts.shape[1]]
        self.names = list(names)
        self.comm = comm
        self.columns = [column_cells(vertices, p + shift) for p in pts]
        bottoms = [z.min(initial=np.inf) for _, z, _ in self.columns]
        self.z_bed = diagnostics.global_min(comm, bottoms)
        missing = [nm for nm, zb in zip(self.names, self.z_bed, strict=True) if not np.isfinite(zb)]
        if missing:
            raise ValueError(f"wave gauge {missing[0]!r}: its vertical line misses the mesh")

    def read(self, alpha_cells: np.ndarray) -> np.ndarray:
        """eta (npts,) m of the owned cells' alpha values (n_owned,), on every rank."""
        depth = [float(np.dot(alpha_cells[c], L)) for c, _, L in self.columns]
        return self.z_bed + diagnostics.global_sum(self.comm, depth)


def gauge_points(gauges, gdim: int) -> tuple[np.ndarray, list[str]]:
    """Horizontal points (npts, gdim - 1) m and column names of scene Gauges: a gauge
    with one point is named as given, others name_0, name_1, ... (points or the n
    points of the line start..end)."""
    pts, names = [], []
    for g in gauges:
        p = (np.asarray(g.points, dtype=float) if g.points else
             np.linspace(np.asarray(g.start, float), np.asarray(g.end, float), g.n))
        p = p.reshape(-1, gdim - 1)
        pts.append(p)
        names += [g.name] if len(p) == 1 else [f"{g.name}_{i}" for i in range(len(p))]
    return (np.concatenate(pts) if pts else np.zeros((0, gdim - 1))), names
