"""Clumps filled into a closed triangulated surface (a rock scan, an STL, a gmsh surface).

The surface is plain arrays, vertices (nv, 3) m and triangles (nf, 3),
closed and consistently oriented (flipped if it encloses a negative
volume), or a file meshio reads (.stl, .msh, .obj, ...).

Packing (:func:`fill`), a simple medial-ball filling:

1. a cubic lattice of pitch h = (largest extent of the bounding box) / n,
   centred on the box, so a body symmetric about its box centre keeps its
   symmetry;
2. a lattice point is inside when its generalized winding number (the
   solid angle the surface subtends there over 4 pi; Jacobson, Kavan &
   Sorkine-Hornung 2013, ACM TOG 32, 33) exceeds 1/2; solid angles of the
   triangles by Van Oosterom & Strackee (1983, IEEE TBME 30, 125);
3. each inside point carries the largest ball that stays inside, of radius
   its distance to the surface (capped at r_max if given); points closer
   to the surface than r_min (default h/2) are dropped, and so is a ball
   contained in another one.

The union lies inside the surface and covers every inside point farther
than about 2 (sqrt(3)/2) h from it (a lattice point lies within sqrt(3) h /
2 of any point, and its ball reaches that far), so the volume deficit is
below area x sqrt(3) h and falls like h; in practice it is a small part of
that bound (tests/unit/test_dem_surface.py measures it). The clump's mass
properties are those of the union, as for every template.

:func:`surface_moments` gives the exact volume, centroid and second
moments of the polyhedron the surface bounds (divergence theorem over the
signed tetrahedra of the triangles with the origin), the reference the
packing is measured against.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import pnjit, prange
from .clumps import Template, from_spheres
from .walls import closest_on_triangle_s


def surface_moments(vertices, faces):
    """Volume m^3, centroid (3,) m and second moments S (3, 3) m^5 =
    int (x - com)(x - com)^T dV of the solid a closed, outward-oriented
    triangle surface bounds (exact for the polyhedron)."""
    V = np.asarray(vertices, dtype=float)
    F = np.asarray(faces, dtype=np.int64)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 x signed tetra volume
    vol = vol6.sum() / 6.0
    com = (vol6[:, None] * (a + b + c)).sum(axis=0) / (24.0 * vol)
    # int x x^T over a tetra (0, a, b, c) = vol6/120 (sum of pairs + sum of squares)
    s = a + b + c
    M = (np.einsum("i,ij,ik->jk", vol6, s, s)
         + np.einsum("i,ij,ik->jk", vol6, a, a) + np.einsum("i,ij,ik->jk", vol6, b, b)
         + np.einsum("i,ij,ik->jk", vol6, c, c)) / 120.0
    S = M - vol * np.outer(com, com)
    return float(vol), com, S


@pnjit
def winding_and_distance(points, vert, faces):
    """Generalized winding number (n,) and distance to the surface (n,) m of
    every point (n, 3) m, against triangles vert (nv, 3), faces (nf, 3)
    (threaded over points)."""
    n = points.shape[0]
    wind = np.zeros(n)
    dist = np.zeros(n)
    for i in prange(n):
        p0 = points[i, 0]
        p1 = points[i, 1]
        p2 = points[i, 2]
        w = 0.0
        d2 = math.inf
        for f in range(faces.shape[0]):
            a = faces[f, 0]
            b = faces[f, 1]
            c = faces[f, 2]
            a0 = vert[a, 0] - p0
            a1 = vert[a, 1] - p1
            a2 = vert[a, 2] - p2
            b0 = vert[b, 0] - p0
            b1 = vert[b, 1] - p1
            b2 = vert[b, 2] - p2
            c0 = vert[c, 0] - p0
            c1 = vert[c, 1] - p1
            c2 = vert[c, 2] - p2
            la = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            lb = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
            lc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            det = (a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0)
                   + a2 * (b0 * c1 - b1 * c0))
            den = (la * lb * lc + (a0 * b0 + a1 * b1 + a2 * b2) * lc
                   + (b0 * c0 + b1 * c1 + b2 * c2) * la + (c0 * a0 + c1 * a1 + c2 * a2) * lb)
            w += 2.0 * math.atan2(det, den)
            q0, q1, q2, _, _, _ = closest_on_triangle_s(
                p0, p1, p2, vert[a, 0], vert[a, 1], vert[a, 2], vert[b, 0], vert[b, 1],
                vert[b, 2], vert[c, 0], vert[c, 1], vert[c, 2])
            d2 = min(d2, (p0 - q0) ** 2 + (p1 - q1) ** 2 + (p2 - q2) ** 2)
        wind[i] = w / (4.0 * math.pi)
        dist[i] = math.sqrt(d2)
    return wind, dist


def read_surface(path):
    """(vertices (nv, 3) m, triangles (nf, 3)) of a surface file meshio reads
    (.stl, .msh, .obj, .ply, ...), duplicate vertices merged (STL stores
    each triangle's corners apart)."""
    try:
        import meshio
    except ImportError as exc:  # optional dependency: say so
        raise ImportError("reading surface files needs meshio (Debian python3-meshio)") from exc
    m = meshio.read(path)
    tri = [c.data for c in m.cells if c.type == "triangle"]
    if not tri:
        raise ValueError(f"{path}: no triangles")
    F = np.concatenate(tri).astype(np.int64)
    P = np.asarray(m.points, dtype=float)[:, :3]
    scale = np.ptp(P, axis=0).max()
    key = np.round(P / (1e-9 * scale)).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return P[first], inv.reshape(-1)[F]


def closed_surface(surface):
    """(vertices, faces) of arrays or a path, outward-oriented; ValueError if
    the surface is open (some edge not shared by exactly two triangles)."""
    if isinstance(surface, (str, bytes)) or hasattr(surface, "__fspath__"):
        V, F = read_surface(surface)
    else:
        V, F = surface
    V = np.ascontiguousarray(V, dtype=float)
    F = np.ascontiguousarray(F, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise ValueError("a closed surface needs vertices (nv, 3) and triangles (nf, 3)")
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    if np.any(count != 2):
        raise ValueError(f"the surface is not closed: {int(np.sum(count != 2))} edges are "
                         "not shared by exactly two triangles")
    if surface_moments(V, F)[0] < 0:
        F = F[:, ::-1].copy()
    return V, F


def fill_spheres(surface, n: int = 10, *, r_min: float | None = None,
                 r_max: float | None = None):
    """Sphere centres (k, 3) m and radii (k,) m of the packing of the module
    docstring: n lattice points across the largest extent of the surface
    (arrays or a path); r_min m (default h/2) and r_max m (default none)."""
    V, F = closed_surface(surface)
    lo, hi = V.min(axis=0), V.max(axis=0)
    h = float((hi - lo).max()) / n
    mid = 0.5 * (lo + hi)
    axes = []
    for a in range(3):
        k = int(np.floor(0.5 * (hi[a] - lo[a]) / h))
        axes.append(mid[a] + h * np.arange(-k, k + 1))
    P = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    wind, dist = winding_and_distance(P, V, F)
    r = dist if r_max is None else np.minimum(dist, r_max)
    keep = (wind > 0.5) & (r >= (0.5 * h if r_min is None else r_min))
    P, r = P[keep], r[keep]
    if len(r) == 0:
        raise ValueError(f"no lattice point of pitch {h:.3g} m fits inside the surface: "
                         "raise n")
    order = np.argsort(-r, kind="stable")  # big balls first: they absorb small ones
    P, r = P[order], r[order]
    out = []
    for i in range(len(r)):
        if out:
            j = np.array(out)
            if np.any(np.linalg.norm(P[j] - P[i], axis=1) + r[i] <= r[j] * (1 + 1e-12)):
                continue
        out.append(i)
    return P[out], r[out]


def from_surface(surface, n: int = 10, *, r_min: float | None = None,
                 r_max: float | None = None, n_rays: int | None = 48) -> Template:
    """The clump template of the packing of a closed surface (arrays or a
    file; see the module docstring): n lattice points across its largest
    extent, r_min, r_max m as in :func:`fill_spheres`. Mass properties of
    the union by ray quadrature with n_rays Gauss nodes (48: ~1e-4 relative,
    well below the packing's own error). Offsets are in the principal frame
    about the union's centre of mass; ``frame`` maps them back (input
    coordinates = frame @ offset + com)."""
    c, r = fill_spheres(surface, n, r_min=r_min, r_max=r_max)
    return from_spheres(c, r, n_rays=n_rays)
