"""Neighbour search: a sorted cell grid with a Verlet skin.

Spheres are binned on a uniform grid of cell size h = 2 r_max + skin over
their bounding box (counting sort, so the order is deterministic); a pair
(i < j) of spheres of *different* clumps is listed when its gap is below
the skin, and a face is a wall candidate of a sphere when it lies within
r + skin of the centre (faces are binned on the same grid by their bounding
box grown by r_max + skin). The lists stay valid until some sphere has
moved more than skin/2 since they were built (two spheres closing the gap
from both sides; walls are static), which the integrator checks every step
(Verlet 1967; Allen & Tildesley 2017, ch. 5).

The pair list is sorted by (i, j): tangential springs are carried across a
rebuild by merging the old and new sorted keys.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, pnjit, prange
from .walls import closest_on_face_s


@njit
def cell_grid(pos, h, max_cells):
    """Bin points on a grid of cell size >= h over their bounding box.

    pos (n, 3) m; h m; max_cells caps the cell count (cells grow if needed).
    Returns (origin (3,) m, h m, dims (3,) int, cell (n,) cell of each point,
    order (n,) points sorted by cell, start (ncell + 1,) CSR into order).
    """
    n = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = pos[:, a].min() if n else 0.0
        hi[a] = pos[:, a].max() if n else 0.0
    dims = np.ones(3, dtype=np.int64)
    while True:
        total = 1
        for a in range(3):
            dims[a] = int((hi[a] - lo[a]) / h) + 1
            total *= dims[a]
        if total <= max_cells:
            break
        h *= 1.25
    cell = np.empty(n, dtype=np.int64)
    count = np.zeros(total + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        for a in range(3):
            k = min(int((pos[i, a] - lo[a]) / h), dims[a] - 1)
            c = c * dims[a] + k
        cell[i] = c
        count[c + 1] += 1
    for c in range(total):
        count[c + 1] += count[c]
    start = count.copy()
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return lo, h, dims, cell, order, start


@njit
def _cell_xyz(c, dims):
    """Integer coordinates (k0, k1, k2) of cell c on a grid of dims (3,)."""
    k2 = c % dims[2]
    k1 = (c // dims[2]) % dims[1]
    k0 = c // (dims[1] * dims[2])
    return k0, k1, k2


@njit
def _partners(i, pos, rad, clump, skin, dims, cell, order, start, sp, out, m):
    """Partners j > i of sphere i (other clumps, gap < skin) from the 27
    cells around it; written to out[m:] if out is long enough (out past the
    returned count is scratch). Returns the new m (the count either way).
    sp (ns, 4): x, y, z, r in cell order (the rows of three cells along the
    last axis are contiguous)."""
    k0, k1, k2 = _cell_xyz(cell[i], dims)
    p0 = pos[i, 0]
    p1 = pos[i, 1]
    p2 = pos[i, 2]
    ri = rad[i]
    ci = clump[i]
    c_lo = max(k2 - 1, 0)
    c_hi = min(k2 + 1, dims[2] - 1)
    for a in range(max(k0 - 1, 0), min(k0 + 2, dims[0])):
        for b in range(max(k1 - 1, 0), min(k1 + 2, dims[1])):
            row = (a * dims[1] + b) * dims[2]
            for ss in range(start[row + c_lo], start[row + c_hi + 1]):
                # branch-free: about half the candidates fail j > i at random,
                # which a branch would mispredict
                s = np.uint64(ss)  # unsigned: no negative-index wrap on every access
                j = order[s]
                d0 = p0 - sp[s, 0]
                d1 = p1 - sp[s, 1]
                d2 = p2 - sp[s, 2]
                cut = ri + sp[s, 3] + skin
                ok = (j > i) & (d0 * d0 + d1 * d1 + d2 * d2 < cut * cut) & (
                    clump[np.uint64(j)] != ci)
                if m < out.shape[0]:
                    out[m] = j  # kept only if ok: m then moves past it
                m += ok
    return m


#: partner slots per sphere of the one-pass pair search (more take a second pass)
_SLOTS = 24


@pnjit
def _grid_pairs(pos, rad, clump, skin, dims, cell, order, start):
    """Pairs (i < j, other clumps, gap < skin) of spheres binned by cell_grid,
    sorted by (i, j): each sphere writes its own partners (threaded)."""
    ns = pos.shape[0]
    sp = np.empty((ns, 4))
    for s in prange(ns):
        j = order[s]
        sp[s, 0] = pos[j, 0]
        sp[s, 1] = pos[j, 1]
        sp[s, 2] = pos[j, 2]
        sp[s, 3] = rad[j]
    buf = np.empty((ns, _SLOTS), dtype=np.int64)
    count = np.zeros(ns, dtype=np.int64)
    for i in prange(ns):
        count[i] = _partners(i, pos, rad, clump, skin, dims, cell, order, start, sp, buf[i], 0)
    first = np.zeros(ns + 1, dtype=np.int64)
    for i in range(ns):
        first[i + 1] = first[i] + count[i]
    pi = np.empty(first[ns], dtype=np.int64)
    pj = np.empty(first[ns], dtype=np.int64)
    for i in prange(ns):
        seg = pj[first[i]:first[i + 1]]
        if count[i] > _SLOTS:
            _partners(i, pos, rad, clump, skin, dims, cell, order, start, sp, seg, 0)
        else:
            for m in range(count[i]):
                seg[m] = buf[i, m]
        for m in range(1, seg.shape[0]):  # insertion sort: a few partners each
            v = seg[m]
            n = m
            while n > 0 and seg[n - 1] > v:
                seg[n] = seg[n - 1]
                n -= 1
            seg[n] = v
        for m in range(first[i], first[i + 1]):
            pi[m] = i
    return pi, pj


@njit
def build_pairs(pos, rad, clump, skin):
    """Sphere pairs (i < j, different clumps) with gap < skin.

    pos (ns, 3) m centres, rad (ns,) m, clump (ns,), skin m. Returns
    (pair_i, pair_j) (np,) int64, sorted by (i, j).
    """
    ns = pos.shape[0]
    if ns < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lo, h, dims, cell, order, start = cell_grid(pos, 2.0 * rad.max() + skin, 8 * ns + 1000)
    return _grid_pairs(pos, rad, clump, skin, dims, cell, order, start)


@njit
def rebuild(pos, rad, clump, skin, vert, faces):
    """Both lists on one grid: (pair_i, pair_j) of :func:`build_pairs` and
    (start, face) of :func:`build_wall_candidates`."""
    ns = pos.shape[0]
    if ns == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z.copy(), np.zeros(1, dtype=np.int64), z.copy()
    lo, h, dims, cell, order, start = cell_grid(pos, 2.0 * rad.max() + skin, 8 * ns + 1000)
    if ns < 2:
        pi = np.zeros(0, dtype=np.int64)
        pj = np.zeros(0, dtype=np.int64)
    else:
        pi, pj = _grid_pairs(pos, rad, clump, skin, dims, cell, order, start)
    wc_start, wc_face = _grid_wall_candidates(pos, rad, skin, vert, faces, lo, h, dims, cell)
    return pi, pj, wc_start, wc_face


@njit
def clump_pairs(pair_i, pair_j, s_clump, n_clumps):
    """The pairs of each clump, for a gather of pair forces without shared writes.

    Returns (start (nc + 1,), entry) CSR: for clump c, entry k >= 0 means c
    is the clump of sphere pair_i[k] (it feels +F_k), entry -(k + 1) that it
    is the clump of pair_j[k] (it feels -F_k); ascending in k, the order in
    which a serial loop over the pairs would add them.
    """
    npair = pair_i.shape[0]
    start = np.zeros(n_clumps + 1, dtype=np.int64)
    for k in range(npair):
        start[s_clump[pair_i[k]] + 1] += 1
        start[s_clump[pair_j[k]] + 1] += 1
    for c in range(n_clumps):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    entry = np.empty(2 * npair, dtype=np.int64)
    for k in range(npair):
        ci = s_clump[pair_i[k]]
        cj = s_clump[pair_j[k]]
        entry[fill[ci]] = k
        fill[ci] += 1
        entry[fill[cj]] = -(k + 1)
        fill[cj] += 1
    return start, entry


@njit
def carry_history(old_i, old_j, old_shear, old_touch, new_i, new_j):
    """Tangential springs of a new pair list from the old one.

    Both lists sorted by (i, j); a pair present in both keeps its spring
    (np_old, 3) m and touching flag, a new pair starts at zero.
    Returns (shear (np_new, 3), touching (np_new,) int8).
    """
    nn = new_i.shape[0]
    shear = np.zeros((nn, 3))
    touch = np.zeros(nn, dtype=np.int8)
    o = 0
    no = old_i.shape[0]
    for k in range(nn):
        while o < no and (old_i[o] < new_i[k] or (old_i[o] == new_i[k] and old_j[o] < new_j[k])):
            o += 1
        if o < no and old_i[o] == new_i[k] and old_j[o] == new_j[k]:
            shear[k, 0] = old_shear[o, 0]  # element by element: a row slice costs a view
            shear[k, 1] = old_shear[o, 1]
            shear[k, 2] = old_shear[o, 2]
            touch[k] = old_touch[o]
    return shear, touch


@njit
def build_wall_candidates(pos, rad, skin, vert, faces):
    """Faces within r + skin of each sphere centre.

    pos (ns, 3) m, rad (ns,) m, skin m, vert (nv, 3) m, faces (nf, k).
    Faces are binned on the sphere grid by their bounding box grown by
    r_max + skin. Returns (start (ns + 1,), face) CSR, faces ascending.
    """
    ns = pos.shape[0]
    if ns == 0 or faces.shape[0] == 0:
        return np.zeros(ns + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lo, h, dims, cell, _, _ = cell_grid(pos, 2.0 * rad.max() + skin, 8 * ns + 1000)
    return _grid_wall_candidates(pos, rad, skin, vert, faces, lo, h, dims, cell)


@pnjit
def _grid_wall_candidates(pos, rad, skin, vert, faces, lo, h, dims, cell):
    """:func:`build_wall_candidates` on the grid (lo, h, dims, cell) of cell_grid."""
    ns = pos.shape[0]
    nf = faces.shape[0]
    start = np.zeros(ns + 1, dtype=np.int64)
    if ns == 0 or nf == 0:
        return start, np.zeros(0, dtype=np.int64)
    grow = rad.max() + skin
    ncell = dims[0] * dims[1] * dims[2]
    box = np.empty((nf, 6), dtype=np.int64)  # cell ranges of each face
    fcount = np.zeros(ncell + 1, dtype=np.int64)
    for f in range(nf):
        empty = False
        for a in range(3):
            fmin = vert[faces[f, 0], a]
            fmax = fmin
            for m in range(1, faces.shape[1]):
                fmin = min(fmin, vert[faces[f, m], a])
                fmax = max(fmax, vert[faces[f, m], a])
            c_lo = (fmin - grow - lo[a]) / h
            c_hi = (fmax + grow - lo[a]) / h
            if c_hi < 0.0 or c_lo >= dims[a]:
                empty = True
                break
            box[f, 2 * a] = int(max(c_lo, 0.0))
            box[f, 2 * a + 1] = int(min(c_hi, dims[a] - 1.0))
        if empty:
            box[f, 0] = 1
            box[f, 1] = 0
            continue
        for a in range(box[f, 0], box[f, 1] + 1):
            for b in range(box[f, 2], box[f, 3] + 1):
                for c in range(box[f, 4], box[f, 5] + 1):
                    fcount[(a * dims[1] + b) * dims[2] + c + 1] += 1
    for c in range(ncell):
        fcount[c + 1] += fcount[c]
    cface = np.empty(fcount[ncell], dtype=np.int64)
    fill = fcount[:-1].copy()
    for f in range(nf):
        for a in range(box[f, 0], box[f, 1] + 1):
            for b in range(box[f, 2], box[f, 3] + 1):
                for c in range(box[f, 4], box[f, 5] + 1):
                    cc = (a * dims[1] + b) * dims[2] + c
                    cface[fill[cc]] = f
                    fill[cc] += 1
    count = np.zeros(ns, dtype=np.int64)
    none = np.zeros(0, dtype=np.int64)
    for i in prange(ns):
        count[i] = _near_faces(i, pos, rad, skin, vert, faces, cell, fcount, cface, none)
    for i in range(ns):
        start[i + 1] = start[i] + count[i]
    out = np.empty(start[ns], dtype=np.int64)
    for i in prange(ns):
        _near_faces(i, pos, rad, skin, vert, faces, cell, fcount, cface,
                    out[start[i]:start[i + 1]])
    return start, out


@njit
def _near_faces(i, pos, rad, skin, vert, faces, cell, fcount, cface, out):
    """Faces of sphere i's cell within r_i + skin of its centre, ascending;
    written to out if it is long enough. Returns their count."""
    m = 0
    c = cell[i]
    for s in range(fcount[c], fcount[c + 1]):
        f = cface[s]
        q0, q1, q2, _, _, _ = closest_on_face_s(pos[i, 0], pos[i, 1], pos[i, 2], vert, faces, f)
        d2 = (pos[i, 0] - q0) ** 2 + (pos[i, 1] - q1) ** 2 + (pos[i, 2] - q2) ** 2
        if d2 < (rad[i] + skin) ** 2:
            if m < out.shape[0]:
                out[m] = f
            m += 1
    return m


@njit
def max_displacement2(pos, pos0):
    """max_i |pos_i - pos0_i|^2 over (n, 3) arrays, m^2."""
    d = 0.0
    for i in range(pos.shape[0]):
        e = (pos[i, 0] - pos0[i, 0]) ** 2 + (pos[i, 1] - pos0[i, 1]) ** 2 \
            + (pos[i, 2] - pos0[i, 2]) ** 2
        d = max(d, e)
    return d
