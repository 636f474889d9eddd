"""Solid fraction beta (DG0) of every fluid cell from the clumps' spheres, and u_s.

beta_c = |cell c inside a body| / |cell c| (a volume fraction; in the
axisymmetric mode both measures are r-weighted, int r dA, since the cell
volume per radian is int r dA). A clump is the union of its spheres, so
its indicator is the sign of the union's signed distance

    phi(x) = min_s (|x - c_s| - R_s),   inside where phi < 0,

and a point inside two spheres of one clump counts once. Different clumps
add, capped at beta = 1 (they only touch).

Method (cut-cell volume by adaptive subdivision with a linear level set on
the leaves, as in the cut-cell literature, e.g. Min & Gibou 2007): each
candidate cell is split uniformly in reference coordinates (triangles into
4, tetrahedra into 8 of equal volume, the octahedron cut along its
shortest diagonal, Bey 1995). phi is 1-Lipschitz, so a sub-simplex whose
centroid value satisfies |phi_c| >= rho (rho: largest centroid-vertex
distance) lies wholly inside or outside and is not split further. At the
leaves (depth `depth`) the volume where the linear interpolant of phi is
negative is taken exactly (closed form on tetrahedra, polygon clipping on
triangles, which also gives the r-moment). The linear interpolant of the
convex distance overestimates phi, so that error is one-signed, of order
(leaf size)^2 / R per unit surface; the default rule removes it by
Richardson extrapolation from the leaves at depth-1 and depth, beta =
(4 beta_depth - beta_(depth-1)) / 3 per cell (clipped to [0, 1]), at the
cost of one more level-set cut per subdivided node. Cells wholly inside
get exactly 1, cells the search does not reach stay exactly 0.

Measured (benchmarks.projection, full level; sphere, two-sphere clump, disc,
axisymmetric ball at 8-24 cells per diameter, five positions across a cell):
largest |V/V_exact - 1| 5e-5 for extrapolated depth 2 (the default), 2e-4
for depth 1, against 2e-3 (depth 2) and 9e-3 (depth 1) for the plain linear
rule and 7e-3 (depth 2) / 1.6e-3 (depth 3) for leaves counted by their
centroid (point sampling, noisy as a body moves); one update of the default costs ~5 us per cut
tetrahedron (25 ms for 5600 cut cells), the same as the plain linear rule
at equal depth. Per-cell L1 errors fall like (leaf size)^3.3 for the
extrapolated rule and (leaf size)^2 for the linear one.

Search: a uniform bin grid over the owned cells' bounding boxes is built
once; an update visits only the cells in the bins a sphere's box covers.
Parallel: each rank projects onto its owned cells (the DEM state is
replicated) and ghosts are filled by a forward scatter.

Frames: 3-D and 2-D planar meshes share the DEM's world frame (2-D: discs
in the x-y plane). Axisymmetric meshes have x[0] = r, x[1] = z; the DEM is
3-D with the symmetry axis the world z axis (the DEM's default gravity
points along it) and every sphere centre must lie on it; the meridian
point (r, z) is the world point (r, 0, z). Units SI.
"""

from __future__ import annotations

import math
import time

import numpy as np
from dolfinx import fem

from .. import _dolfinx as dfx
from .. import diagnostics
from .._jit import njit

#: default subdivision depth of cut cells (a tetrahedron becomes up to 8^depth leaves);
#: chosen from the error/cost table of benchmarks.projection (module docstring)
DEPTH = 2

# Sub-simplex vertex slots: the cell's vertices 0..nv-1, then edge midpoints.
# Triangle: 3 = m01, 4 = m02, 5 = m12.
_TRI_EDGES = np.array([[0, 1], [0, 2], [1, 2]], dtype=np.int64)
_TRI_CHILD = np.array([[0, 3, 4], [3, 1, 5], [4, 5, 2], [3, 5, 4]], dtype=np.int64)
# Tetrahedron: 4 = m01, 5 = m02, 6 = m03, 7 = m12, 8 = m13, 9 = m23. Four corner
# children, then the octahedron split around one of its three diagonals
# (m01-m23, m02-m13, m03-m12) into four tetrahedra, for each choice.
_TET_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]], dtype=np.int64)
_TET_DIAG = np.array([[4, 9], [5, 8], [6, 7]], dtype=np.int64)
_TET_RING = np.array([[5, 6, 8, 7], [4, 6, 9, 7], [4, 5, 9, 8]], dtype=np.int64)
_TET_CORNER = np.array([[0, 4, 5, 6], [4, 1, 7, 8], [5, 7, 2, 9], [6, 8, 9, 3]], dtype=np.int64)

LEAF_RULES = {"centroid": 0, "linear": 1, "extrapolated": 2}
#: default leaf rule
LEAF = "extrapolated"


# --------------------------------------------------------------------------- kernels
@njit
def _phi(px, py, pz, sc, sr, idx, m):
    """Signed distance of the union of spheres idx[:m]: min_s |p - c_s| - R_s (m)."""
    f = 1e300
    for a in range(m):
        s = idx[a]
        dx = px - sc[s, 0]
        dy = py - sc[s, 1]
        dz = pz - sc[s, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz) - sr[s]
        if d < f:
            f = d
    return f


@njit
def tet_fraction(f0, f1, f2, f3):
    """Volume fraction of a tetrahedron where the linear function with vertex
    values f0..f3 is negative (dimensionless, exact; zero counts as outside)."""
    a0, a1, a2, a3 = f0, f1, f2, f3  # sorting network: a0 <= a1 <= a2 <= a3
    if a0 > a1:
        a0, a1 = a1, a0
    if a2 > a3:
        a2, a3 = a3, a2
    if a0 > a2:
        a0, a2 = a2, a0
    if a1 > a3:
        a1, a3 = a3, a1
    if a1 > a2:
        a1, a2 = a2, a1
    k = (a0 < 0.0) + (a1 < 0.0) + (a2 < 0.0) + (a3 < 0.0)
    if k == 0:
        return 0.0
    if k == 4:
        return 1.0
    if k == 1:  # a corner tetrahedron cut off around the one negative vertex
        return a0 ** 3 / ((a0 - a1) * (a0 - a2) * (a0 - a3))
    if k == 3:
        return 1.0 - a3 ** 3 / ((a3 - a0) * (a3 - a1) * (a3 - a2))
    # two and two: the positive part, divided difference of t_+^3 written without
    # the (q - p) cancellation
    p, q, c, d = a2, a3, -a0, -a1
    num = p * p * q * q + p * q * (p + q) * (c + d) + c * d * (p * p + p * q + q * q)
    return 1.0 - num / ((p + c) * (p + d) * (q + c) * (q + d))


@njit
def tri_moments(x0, y0, x1, y1, x2, y2, f0, f1, f2):
    """(area fraction, int x dA / A) of the part of a triangle where the linear
    function with vertex values f0..f2 is negative (exact, polygon clipping).
    The second entry is the x-moment over the whole triangle's area A (m), the
    r-weight of the axisymmetric mode; zero values count as outside."""
    xs = (x0, x1, x2)
    ys = (y0, y1, y2)
    fs = (f0, f1, f2)
    px = np.empty(4)
    py = np.empty(4)
    n = 0
    for i in range(3):
        j = (i + 1) % 3
        if fs[i] < 0.0:
            px[n] = xs[i]
            py[n] = ys[i]
            n += 1
        if (fs[i] < 0.0) != (fs[j] < 0.0):
            t = fs[i] / (fs[i] - fs[j])
            px[n] = xs[i] + t * (xs[j] - xs[i])
            py[n] = ys[i] + t * (ys[j] - ys[i])
            n += 1
    full = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)  # twice the signed area
    a2 = 0.0
    m6 = 0.0
    for i in range(n):
        j = (i + 1) % n
        cr = px[i] * py[j] - px[j] * py[i]
        a2 += cr
        m6 += (px[i] + px[j]) * cr
    return a2 / full, m6 / (3.0 * full)


@njit
def _leaf_linear(P, nv, axisym, w, wr, sc, sr, idx, m):
    """(share of the cell measure where the linear interpolant of phi on the
    sub-simplex P[:nv] is negative, number of negative vertices); w, wr: the
    sub-simplex's share of the cell volume and of its r-weighted measure."""
    f0 = _phi(P[0, 0], P[0, 1], P[0, 2], sc, sr, idx, m)
    f1 = _phi(P[1, 0], P[1, 1], P[1, 2], sc, sr, idx, m)
    f2 = _phi(P[2, 0], P[2, 1], P[2, 2], sc, sr, idx, m)
    f3 = _phi(P[3, 0], P[3, 1], P[3, 2], sc, sr, idx, m) if nv == 4 else 1.0
    neg = (f0 < 0.0) + (f1 < 0.0) + (f2 < 0.0) + (nv == 4 and f3 < 0.0)
    if neg == nv:
        return wr, neg
    if neg == 0:
        return 0.0, neg
    if nv == 4:
        return w * tet_fraction(f0, f1, f2, f3), neg
    af, mr = tri_moments(P[0, 0], P[0, 1], P[1, 0], P[1, 1], P[2, 0], P[2, 1], f0, f1, f2)
    return w * (mr if axisym else af), neg


@njit
def _lex_greater(a0, a1, a2, b0, b1, b2):
    """(a0, a1, a2) > (b0, b1, b2) lexicographically."""
    if a0 != b0:
        return a0 > b0
    if a1 != b1:
        return a1 > b1
    return a2 > b2


@njit
def _cell_fraction(V, nv, axisym, depth, rule, sc, sr, idx, m, stack, lev, P, Q, order):
    """Fraction of one simplex inside the union of spheres idx[:m] (see the module).

    V (nv, 3) vertices, m; nv 3 (triangle) or 4 (tetrahedron); axisym: weight by
    x[0] = r; depth: subdivision levels; rule: leaf rule (1 linear level set,
    0 centroid point, 2 linear extrapolated from depths depth - 1 and depth).
    stack (cap, 4, 3), lev (cap,), P (4, 3), Q (10, 3), order (4,) int: work
    arrays. Returns the measure fraction in [0, 1]: exactly 1 (0) when every
    leaf lies inside (outside).
    """
    # canonical vertex order (lexicographic), so the sub-simplices and hence the
    # bits of the result do not depend on how the mesh numbers a cell's vertices
    for i in range(nv):
        order[i] = i
    for i in range(1, nv):
        j = i
        while j > 0:
            a, b = order[j - 1], order[j]
            if _lex_greater(V[a, 0], V[a, 1], V[a, 2], V[b, 0], V[b, 1], V[b, 2]):
                order[j - 1], order[j] = b, a
                j -= 1
            else:
                break
    for i in range(nv):
        for d in range(3):
            stack[0, i, d] = V[order[i], d]
    lev[0] = 0
    top = 1
    inv_nchild = 0.25 if nv == 3 else 0.125
    full = 1.0
    if axisym:
        full = 0.0
        for i in range(nv):
            full += V[i, 0] / nv
    total = 0.0
    coarse = 0.0  # the same at depth - 1, for the extrapolation
    all_in = True
    all_out = True
    while top > 0:
        top -= 1
        L = lev[top]
        for i in range(nv):
            for d in range(3):
                P[i, d] = stack[top, i, d]
        cx = cy = cz = 0.0
        for i in range(nv):
            cx += P[i, 0] / nv
            cy += P[i, 1] / nv
            cz += P[i, 2] / nv
        rho2 = 0.0
        for i in range(nv):
            r2 = (P[i, 0] - cx) ** 2 + (P[i, 1] - cy) ** 2 + (P[i, 2] - cz) ** 2
            rho2 = max(rho2, r2)
        rho = math.sqrt(rho2)
        w = inv_nchild ** L  # this node's share of the cell volume
        wr = w * cx if axisym else w  # ... of its r-weighted measure
        fc = _phi(cx, cy, cz, sc, sr, idx, m)
        if fc >= rho:
            all_in = False
            continue
        if fc <= -rho:
            all_out = False
            total += wr
            if L < depth:  # at depth the parent's coarse leaf holds it already
                coarse += wr
            continue
        if L == depth:
            if rule == 0:
                if fc < 0.0:
                    all_out = False
                    total += wr
                else:
                    all_in = False
                continue
            val, neg = _leaf_linear(P, nv, axisym, w, wr, sc, sr, idx, m)
            if neg > 0:
                all_out = False
            if neg < nv:
                all_in = False
            total += val
            continue
        if rule == 2 and L == depth - 1:
            coarse += _leaf_linear(P, nv, axisym, w, wr, sc, sr, idx, m)[0]
        # split into children at level L + 1
        for i in range(nv):
            for d in range(3):
                Q[i, d] = P[i, d]
        if nv == 3:
            for e in range(3):
                for d in range(3):
                    Q[3 + e, d] = 0.5 * (P[_TRI_EDGES[e, 0], d] + P[_TRI_EDGES[e, 1], d])
            for ch in range(4):
                for i in range(3):
                    for d in range(3):
                        stack[top, i, d] = Q[_TRI_CHILD[ch, i], d]
                lev[top] = L + 1
                top += 1
        else:
            for e in range(6):
                for d in range(3):
                    Q[4 + e, d] = 0.5 * (P[_TET_EDGES[e, 0], d] + P[_TET_EDGES[e, 1], d])
            best = 0
            best_l2 = 1e300
            for k in range(3):
                a, b = _TET_DIAG[k, 0], _TET_DIAG[k, 1]
                l2 = (Q[a, 0] - Q[b, 0]) ** 2 + (Q[a, 1] - Q[b, 1]) ** 2 + (Q[a, 2] - Q[b, 2]) ** 2
                if l2 < best_l2:
                    best_l2 = l2
                    best = k
            for ch in range(8):
                for i in range(4):
                    if ch < 4:
                        s = _TET_CORNER[ch, i]
                    elif i == 0:
                        s = _TET_DIAG[best, 0]
                    elif i == 1:
                        s = _TET_DIAG[best, 1]
                    else:
                        s = _TET_RING[best, (ch - 4 + i - 2) % 4]
                    for d in range(3):
                        stack[top, i, d] = Q[s, d]
                lev[top] = L + 1
                top += 1
    if all_in:
        return 1.0
    if all_out:
        return 0.0
    if rule == 2 and depth > 0:  # the leaf error is ~ (leaf size)^2: Richardson
        total = (4.0 * total - coarse) / 3.0
    return min(max(total / full, 0.0), 1.0)


@njit
def _build_bins(bmin, bmax, lo, inv_h, shape):
    """CSR lists of the cells whose bounding box [bmin, bmax] (n, 3) m meets each
    bin of the uniform grid with origin lo (3,) m, 1/size inv_h (1/m) and
    shape (3,): (start (nbins + 1,), cells)."""
    n = bmin.shape[0]
    nb = shape[0] * shape[1] * shape[2]
    count = np.zeros(nb + 1, dtype=np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for b in range(nb):
                count[b + 1] += count[b]
            cells = np.empty(count[nb], dtype=np.int64)
            fill = count[:nb].copy()
        for c in range(n):
            i0 = np.empty(3, dtype=np.int64)
            i1 = np.empty(3, dtype=np.int64)
            for d in range(3):
                i0[d] = min(max(int((bmin[c, d] - lo[d]) * inv_h), 0), shape[d] - 1)
                i1[d] = min(max(int((bmax[c, d] - lo[d]) * inv_h), 0), shape[d] - 1)
            for i in range(i0[0], i1[0] + 1):
                for j in range(i0[1], i1[1] + 1):
                    for k in range(i0[2], i1[2] + 1):
                        b = (i * shape[1] + j) * shape[2] + k
                        if pass_ == 0:
                            count[b + 1] += 1
                        else:
                            cells[fill[b]] = c
                            fill[b] += 1
    return count, cells


@njit
def _find_pairs(sc, sr, first, lo, inv_h, shape, start, cells, centroid, rho, stamp, tick):
    """Candidate (cell, clump) pairs: cells whose bounding ball (centroid, rho)
    meets a sphere (sc (ns, 3), sr (ns,), m) of the clump; first (nc + 1,) the
    clumps' sphere ranges. stamp (ncells,) int64 and the counter tick mark the
    cells already taken for the current clump. Returns (cell, clump, tick)."""
    cap = 1024
    pc = np.empty(cap, dtype=np.int64)
    pk = np.empty(cap, dtype=np.int64)
    n = 0
    for k in range(first.shape[0] - 1):
        tick += 1
        for s in range(first[k], first[k + 1]):
            i0 = np.empty(3, dtype=np.int64)
            i1 = np.empty(3, dtype=np.int64)
            empty = False
            for d in range(3):
                a = int(math.floor((sc[s, d] - sr[s] - lo[d]) * inv_h))
                b = int(math.floor((sc[s, d] + sr[s] - lo[d]) * inv_h))
                if b < 0 or a >= shape[d]:
                    empty = True
                i0[d] = max(a, 0)
                i1[d] = min(b, shape[d] - 1)
            if empty:
                continue
            for i in range(i0[0], i1[0] + 1):
                for j in range(i0[1], i1[1] + 1):
                    for kk in range(i0[2], i1[2] + 1):
                        bn = (i * shape[1] + j) * shape[2] + kk
                        for p in range(start[bn], start[bn + 1]):
                            c = cells[p]
                            if stamp[c] == tick:
                                continue
                            dx = sc[s, 0] - centroid[c, 0]
                            dy = sc[s, 1] - centroid[c, 1]
                            dz = sc[s, 2] - centroid[c, 2]
                            if math.sqrt(dx * dx + dy * dy + dz * dz) >= sr[s] + rho[c]:
                                continue
                            stamp[c] = tick
                            if n == cap:
                                cap *= 2
                                pc2 = np.empty(cap, dtype=np.int64)
                                pk2 = np.empty(cap, dtype=np.int64)
                                pc2[:n] = pc[:n]
                                pk2[:n] = pk[:n]
                                pc, pk = pc2, pk2
                            pc[n] = c
                            pk[n] = k
                            n += 1
    return pc[:n], pk[:n], tick


@njit
def _fractions(pc, pk, verts, centroid, rho, sc, sr, first, axisym, depth, rule):
    """beta of every candidate pair (pc, pk) (cell, clump): the fraction of the
    cell (verts (ncells, nv, 3), m) inside the clump's union of spheres.

    Serial on purpose: MPI already gives each rank its share of the cells, and
    numba threads on top of one rank per core only oversubscribe (measured
    slower with 2 threads than 1 on 2 busy cores)."""
    n = pc.shape[0]
    nv = verts.shape[1]
    out = np.zeros(n)
    cap = 8 * depth + 2
    stack = np.empty((cap, 4, 3))
    lev = np.empty(cap, dtype=np.int64)
    P = np.empty((4, 3))
    Q = np.empty((10, 3))
    order = np.empty(4, dtype=np.int64)
    idx = np.empty(max(first[1:] - first[:-1]) if first.shape[0] > 1 else 1, dtype=np.int64)
    for p in range(n):
        c, k = pc[p], pk[p]
        m = 0
        for s in range(first[k], first[k + 1]):  # only the spheres that can reach this cell
            dx = sc[s, 0] - centroid[c, 0]
            dy = sc[s, 1] - centroid[c, 1]
            dz = sc[s, 2] - centroid[c, 2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) < sr[s] + rho[c]:
                idx[m] = s
                m += 1
        if m:
            out[p] = _cell_fraction(verts[c], nv, axisym, depth, rule, sc, sr, idx, m,
                                    stack, lev, P, Q, order)
    return out


def rigid_velocity(x, v, omega, ids, points) -> np.ndarray:
    """Rigid-body velocity u_s = v + omega x (p - x_c) of clump ids[i] at points[i].

    x (nc, 3) m centres of mass, v (nc, 3) m/s, omega (nc, 3) rad/s (world);
    ids (n,) clump indices (-1: no body, velocity 0); points (n, 3) m.
    Returns (n, 3) m/s.
    """
    ids = np.asarray(ids, dtype=np.int64)
    p = np.asarray(points, dtype=float).reshape(len(ids), 3)
    k = np.maximum(ids, 0)
    u = v[k] + np.cross(omega[k], p - x[k])
    u[ids < 0] = 0.0
    return u


# --------------------------------------------------------------------------- driver
class Projection:
    """beta (DG0) and the occupying clump of every owned cell, from a ClumpSet.

    domain: a :class:`~fedem.mesh.Domain` or a DOLFINx simplex mesh (2-D or
    3-D, gdim = tdim); clumps: the (live) :class:`~fedem.dem.ClumpSet`, dim 2
    on planar meshes, 3 otherwise. axisymmetric: default domain.axisymmetric.
    depth: subdivision levels of cut cells; leaf: "extrapolated" (default,
    Richardson from depth - 1 and depth), "linear" (exact volume of the
    linear level set on each leaf) or "centroid" (leaf counted by its
    centroid, for comparison). The constructor builds the search grid and projects once.

    After :meth:`update`: ``beta`` the DG0 Function (ghosts up to date);
    ``clump_id`` (n_owned,) the clump with the largest share of each owned
    cell, -1 where none; ``pair_cell``, ``pair_clump``, ``pair_beta``: every
    owned cell a clump reaches with that clump's own fraction (before the cap
    at 1), for per-clump sums; ``measure`` (n_owned,) the cell volume (m^3;
    2-D m^2 per metre of depth; axisymmetric int r dA, m^3 per radian).
    """

    def __init__(self, domain, clumps, *, depth: int = DEPTH, leaf: str = LEAF,
                 axisymmetric: bool | None = None):
        msh = getattr(domain, "mesh", domain)
        self.mesh = msh
        self.comm = msh.comm
        tdim, gdim = msh.topology.dim, msh.geometry.dim
        if tdim not in (2, 3) or gdim != tdim:
            raise ValueError(f"projection: need a 2-D or 3-D simplex mesh, got tdim={tdim}, "
                             f"gdim={gdim}")
        self.axisymmetric = bool(getattr(domain, "axisymmetric", False)
                                 if axisymmetric is None else axisymmetric)
        if self.axisymmetric and tdim != 2:
            raise ValueError("projection: the axisymmetric mode needs a 2-D (r, z) mesh")
        want = 3 if (tdim == 3 or self.axisymmetric) else 2
        if clumps.dim != want:
            mode = "axisymmetric" if self.axisymmetric else f"{tdim}-D"
            raise ValueError(f"projection: a {mode} mesh needs dim={want} clumps, got "
                             f"dim={clumps.dim}")
        if leaf not in LEAF_RULES:
            raise ValueError(f"leaf must be one of {sorted(LEAF_RULES)}, got {leaf!r}")
        if not 0 <= depth <= 8:
            raise ValueError(f"depth must lie in [0, 8], got {depth}")
        self.clumps = clumps
        self.gdim = gdim
        self.depth = int(depth)
        self.leaf = leaf
        imap = msh.topology.index_map(tdim)
        self.n_owned = no = imap.size_local
        self.V = dfx.function_space(msh, "DG", 0)
        self.beta = fem.Function(self.V, name="beta")
        self.dof = dfx.cell_dofs(self.V)[:no, 0].astype(np.int64)
        x = np.ascontiguousarray(msh.geometry.x, dtype=np.float64)
        self.verts = np.ascontiguousarray(x[dfx.geometry_dofmap(msh)[:no, : tdim + 1]])
        e = self.verts[:, 1:, :gdim] - self.verts[:, :1, :gdim]
        vol = (0.5 * np.abs(e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]) if tdim == 2
               else np.abs(np.einsum("ij,ij->i", e[:, 0], np.cross(e[:, 1], e[:, 2]))) / 6.0)
        self.centroid = self.verts.mean(axis=1)
        self.measure = vol * self.centroid[:, 0] if self.axisymmetric else vol
        self.rho = np.sqrt(((self.verts - self.centroid[:, None]) ** 2).sum(axis=2).max(axis=1))
        self._grid(self.verts.min(axis=1), self.verts.max(axis=1))
        self._stamp = np.full(no, -1, dtype=np.int64)
        self._tick = -1
        self._touched = np.zeros(0, dtype=np.int64)
        self.timings = {}
        self.update()

    def _grid(self, bmin, bmax):
        """Uniform bins of the median cell extent over the owned cells (built once)."""
        no = len(bmin)
        lo = bmin.min(axis=0) if no else np.zeros(3)
        hi = bmax.max(axis=0) if no else np.ones(3)
        h = float(np.median((bmax - bmin)[:, : self.gdim].max(axis=1))) if no else 1.0
        span = np.maximum(hi - lo, 0.0)
        h = max(h, 1e-12 * max(span.max(), 1.0))
        # at most ~4 bins per cell, whatever the grading of the mesh
        while np.prod(np.floor(span / h) + 1) > 4 * no + 64:
            h *= 1.25
        self._lo = lo
        self._inv_h = 1.0 / h
        self._shape = (np.floor(span / h) + 1).astype(np.int64)
        self._shape[self.gdim:] = 1
        self._start, self._cells = _build_bins(bmin, bmax, lo, self._inv_h, self._shape)

    def sphere_centres(self) -> np.ndarray:
        """World sphere centres (ns, 3) m in mesh coordinates (axisymmetric: (0, z, 0);
        raises ValueError for a sphere off the axis there)."""
        c = self.clumps
        sc = np.ascontiguousarray(c.sphere_positions(), dtype=np.float64)
        if self.axisymmetric:
            off = np.hypot(sc[:, 0], sc[:, 1])
            if np.any(off > 1e-9 * np.maximum(c.radius, 1e-300)):
                raise ValueError("axisymmetric projection: every sphere centre must lie on the "
                                 f"axis x = y = 0 (largest offset {off.max():.3g} m)")
            sc = np.stack([np.zeros(len(sc)), sc[:, 2], np.zeros(len(sc))], axis=1)
        return sc

    def update(self) -> None:
        """Project the clumps' current state onto beta, clump_id and the pairs.

        Visits only the cells near spheres; cost ~ (cells reached) x (leaves
        per cut cell). Collective (forward scatter of beta)."""
        t0 = time.perf_counter()
        c = self.clumps
        sc = self.sphere_centres()
        sr = np.ascontiguousarray(c.radius, dtype=np.float64)
        first = np.ascontiguousarray(c.first, dtype=np.int64)
        pc, pk, self._tick = _find_pairs(sc, sr, first, self._lo, self._inv_h, self._shape,
                                         self._start, self._cells, self.centroid, self.rho,
                                         self._stamp, self._tick)
        t1 = time.perf_counter()
        frac = _fractions(pc, pk, self.verts, self.centroid, self.rho, sc, sr, first,
                          self.axisymmetric, self.depth, LEAF_RULES[self.leaf])
        t2 = time.perf_counter()
        keep = frac > 0.0
        self.pair_cell, self.pair_clump, self.pair_beta = pc[keep], pk[keep], frac[keep]
        self.n_candidates = len(pc)
        self.n_cut = int(np.count_nonzero(keep & (frac < 1.0)))
        # dominant clump of a cell: the largest share, lowest clump index on ties
        order = np.lexsort((self.pair_clump, -self.pair_beta, self.pair_cell))
        cells, first_of = np.unique(self.pair_cell[order], return_index=True)
        total = np.bincount(self.pair_cell, self.pair_beta, minlength=self.n_owned)[cells]
        self.clump_id = np.full(self.n_owned, -1, dtype=np.int64)
        self.clump_id[cells] = self.pair_clump[order[first_of]]
        a = self.beta.x.array
        a[self.dof[self._touched]] = 0.0
        a[self.dof[cells]] = np.minimum(total, 1.0)  # different clumps only touch: cap
        self._touched = cells
        self.beta.x.scatter_forward()
        self.timings = {"search_s": t1 - t0, "integrate_s": t2 - t1,
                        "total_s": time.perf_counter() - t0}

    def volume(self) -> float:
        """Projected solid volume sum_c beta_c |c| over all ranks, m^3 (2-D planar:
        m^2 x 1 m depth; axisymmetric: the full revolution, 2 pi int r beta dA).
        Collective."""
        loc = np.dot(self.measure, self.beta.x.array[self.dof])
        s = float(diagnostics.global_sum(self.comm, [loc])[0])
        return 2.0 * math.pi * s if self.axisymmetric else s

    def clump_volumes(self) -> np.ndarray:
        """Projected volume of each clump (nc,) m^3 (units as :meth:`volume`), each
        clump's own share before the cap. Collective."""
        v = np.bincount(self.pair_clump, self.pair_beta * self.measure[self.pair_cell],
                        minlength=self.clumps.n_clumps)
        v = diagnostics.global_sum(self.comm, v)
        return 2.0 * math.pi * v if self.axisymmetric else v

    def u_s(self, points, cells) -> np.ndarray:
        """Rigid velocity (n, gdim) m/s of the clump occupying each owned cell
        cells[i] at points[i] (n, gdim) m in mesh coordinates; 0 where no clump.
        Axisymmetric: (u_r, u_z) of the world point (r, 0, z)."""
        c = self.clumps
        p = np.asarray(points, dtype=float).reshape(-1, self.gdim)
        ids = self.clump_id[np.asarray(cells, dtype=np.int64)]
        if self.axisymmetric:
            w = np.stack([p[:, 0], np.zeros(len(p)), p[:, 1]], axis=1)
            return rigid_velocity(c.x, c.v, c.omega, ids, w)[:, [0, 2]]
        w = np.zeros((len(p), 3))
        w[:, : self.gdim] = p
        return rigid_velocity(c.x, c.v, c.omega, ids, w)[:, : self.gdim]
