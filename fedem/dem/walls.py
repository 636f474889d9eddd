"""Sphere-wall contacts against triangles (3-D) or segments (2-D).

Walls are plain arrays: vertices (nv, 3) m and faces (nf, 3) (triangles) or
(nf, 2) (segments) vertex indices, as fedem.mesh's ``Walls`` provides; any
boundary gmsh can mesh is a DEM wall. Walls are two-sided (the normal points
from the closest wall point to the sphere centre), infinitely massive, with
the contact law of :mod:`fedem.dem.contact` (R* = r, m* = clump mass).

Walls may move: a :class:`WallMotion` gives a set of faces a prescribed
rigid motion, the velocity v(t) of a reference point c(t) and an angular
velocity omega(t) about it. The wall material's velocity at a contact
point p, v + omega x (p - c), enters the relative velocity of the contact
(normal damping, tangential spring, rolling resistance). A step of dt
moves the faces with the mid-step velocities (the midpoint rule, exact for
constant velocities): c += dt v(t + dt/2), the orientation turns by the
exact rotation of dt omega(t + dt/2), and the vertices are placed from
their reference positions, so no drift builds up in the shape.

Every candidate face gives the point of the face closest to the sphere
centre (Ericson 2005, Real-Time Collision Detection, 5.1.5) and the
*feature* it lies on, from its barycentric coordinates snapped with a
relative tolerance: the face interior, an edge (a pair of global vertex
ids) or a vertex. Contacts are then counted once per feature of the
surface, not once per triangle (no double counting across shared edges):

1. faces reporting the same edge or vertex give one contact, at the
   deepest of their closest points (the closest point of the surface; it
   differs from the others only within the snapping tolerance);
2. an edge contact is dropped if the sphere has a face-interior contact on
   a face containing that edge, and a vertex contact if it has a face or
   edge contact containing that vertex (the interior point is closer:
   the edge point is a second sample of the same face).

So a sphere resting exactly over a shared edge or vertex of a triangulated
floor feels one contact, and a sphere in a concave corner one per wall.
The tangential spring of a wall contact lives in per-sphere slots; it
follows the contact from feature to feature (face -> edge -> next face when
rolling across a triangulation) by matching the feature key first and the
contact normal (within ~8 degrees) second.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._jit import njit, pnjit, prange
from .contact import contact_force
from .quaternion import quat_mul_s, quat_normalize_s, quat_rows

#: wall-contact slots per sphere (a sphere in a triangulated corner uses 3)
MAX_WALL_CONTACTS = 8
#: barycentric tolerance below which a closest point is on an edge/vertex
FEATURE_TOL = 1e-9
#: cos of the largest normal turn over which a contact keeps its spring
_SAME_CONTACT_COS = 0.99

FACE, EDGE, VERTEX = 0, 1, 2


@njit
def closest_on_triangle_s(p0, p1, p2, a0, a1, a2, b0, b1, b2, c0, c1, c2):
    """Closest point of triangle (a, b, c) to p, all scalars (Ericson 5.1.5):
    returns (q0, q1, q2, l0, l1, l2), the point and its barycentric
    coordinates (l >= 0, sum 1, q = l0 a + l1 b + l2 c)."""
    ab0 = b0 - a0
    ab1 = b1 - a1
    ab2 = b2 - a2
    ac0 = c0 - a0
    ac1 = c1 - a1
    ac2 = c2 - a2
    ap0 = p0 - a0
    ap1 = p1 - a1
    ap2 = p2 - a2
    d1 = ab0 * ap0 + ab1 * ap1 + ab2 * ap2
    d2 = ac0 * ap0 + ac1 * ap1 + ac2 * ap2
    if d1 <= 0.0 and d2 <= 0.0:
        return a0, a1, a2, 1.0, 0.0, 0.0
    bp0 = p0 - b0
    bp1 = p1 - b1
    bp2 = p2 - b2
    d3 = ab0 * bp0 + ab1 * bp1 + ab2 * bp2
    d4 = ac0 * bp0 + ac1 * bp1 + ac2 * bp2
    if d3 >= 0.0 and d4 <= d3:
        return b0, b1, b2, 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return a0 + t * ab0, a1 + t * ab1, a2 + t * ab2, 1.0 - t, t, 0.0
    cp0 = p0 - c0
    cp1 = p1 - c1
    cp2 = p2 - c2
    d5 = ab0 * cp0 + ab1 * cp1 + ab2 * cp2
    d6 = ac0 * cp0 + ac1 * cp1 + ac2 * cp2
    if d6 >= 0.0 and d5 <= d6:
        return c0, c1, c2, 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return a0 + t * ac0, a1 + t * ac1, a2 + t * ac2, 1.0 - t, 0.0, t
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return (b0 + t * (c0 - b0), b1 + t * (c1 - b1), b2 + t * (c2 - b2), 0.0, 1.0 - t, t)
    den = 1.0 / (va + vb + vc)
    s = vb * den
    t = vc * den
    return (a0 + s * ab0 + t * ac0, a1 + s * ab1 + t * ac1, a2 + s * ab2 + t * ac2,
            1.0 - s - t, s, t)


@njit
def closest_on_segment_s(p0, p1, p2, a0, a1, a2, b0, b1, b2):
    """Closest point of segment (a, b) to p, all scalars: returns
    (q0, q1, q2, l0, l1) with q = l0 a + l1 b, l >= 0, sum 1."""
    ab0 = b0 - a0
    ab1 = b1 - a1
    ab2 = b2 - a2
    den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
    t = 0.0 if den == 0.0 else ((p0 - a0) * ab0 + (p1 - a1) * ab1 + (p2 - a2) * ab2) / den
    t = min(max(t, 0.0), 1.0)
    return a0 + t * ab0, a1 + t * ab1, a2 + t * ab2, 1.0 - t, t


@njit
def closest_on_face_s(p0, p1, p2, vert, faces, f):
    """Closest point of face f of (vert (nv, 3), faces (nf, k)) to p, scalars:
    (q0, q1, q2, l0, l1, l2) (l2 = 0 for a segment)."""
    if faces.shape[1] == 3:
        a = faces[f, 0]
        b = faces[f, 1]
        c = faces[f, 2]
        return closest_on_triangle_s(p0, p1, p2, vert[a, 0], vert[a, 1], vert[a, 2],
                                     vert[b, 0], vert[b, 1], vert[b, 2],
                                     vert[c, 0], vert[c, 1], vert[c, 2])
    a = faces[f, 0]
    b = faces[f, 1]
    q0, q1, q2, l0, l1 = closest_on_segment_s(p0, p1, p2, vert[a, 0], vert[a, 1], vert[a, 2],
                                              vert[b, 0], vert[b, 1], vert[b, 2])
    return q0, q1, q2, l0, l1, 0.0


@njit
def closest_on_triangle(p, a, b, c):
    """Closest point of triangle (a, b, c) to p, all (3,) m (Ericson 5.1.5).

    Returns (q (3,), l (3,)): the point and its barycentric coordinates
    (l >= 0, sum 1, q = l0 a + l1 b + l2 c).
    """
    r = closest_on_triangle_s(p[0], p[1], p[2], a[0], a[1], a[2], b[0], b[1], b[2],
                              c[0], c[1], c[2])
    return np.array([r[0], r[1], r[2]]), np.array([r[3], r[4], r[5]])


@njit
def closest_on_segment(p, a, b):
    """Closest point of segment (a, b) to p, all (3,) m.

    Returns (q (3,), l (2,)) with q = l0 a + l1 b, l >= 0, sum 1.
    """
    r = closest_on_segment_s(p[0], p[1], p[2], a[0], a[1], a[2], b[0], b[1], b[2])
    return np.array([r[0], r[1], r[2]]), np.array([r[3], r[4]])


@njit
def closest_on_face(p, vert, face):
    """Closest point of face `face` (k,) vertex ids (k = 3 triangle, 2
    segment) of vert (nv, 3) to p (3,). Returns (q (3,), l (k,))."""
    if face.shape[0] == 3:
        return closest_on_triangle(p, vert[face[0]], vert[face[1]], vert[face[2]])
    return closest_on_segment(p, vert[face[0]], vert[face[1]])


@njit
def feature_key_s(f, face, l0, l1, l2, tol):
    """:func:`feature_key` with the barycentrics as scalars (l2 unused for a segment)."""
    k = face.shape[0]
    on0 = l0 > tol
    on1 = l1 > tol
    on2 = k == 3 and l2 > tol
    n_on = int(on0) + int(on1) + int(on2)
    if n_on == k:
        return FACE, f, -1
    if n_on == 1:
        best = 0
        if l1 > l0:
            best = 1
        if k == 3 and l2 > (l1 if best == 1 else l0):
            best = 2
        return VERTEX, face[best], -1
    a = -1
    b = -1
    for m in range(k):
        if (on0, on1, on2)[m]:
            if a < 0:
                a = face[m]
            else:
                b = face[m]
    return EDGE, min(a, b), max(a, b)


@njit
def feature_key(f, face, l, tol):
    """Feature (kind, id_a, id_b) of a closest point with barycentrics l.

    kind FACE: (0, f, -1) the interior of face f (or of segment f in 2-D);
    EDGE: (1, a, b) the edge between global vertices a < b (3-D only);
    VERTEX: (2, v, -1). Coordinates below tol count as zero.
    """
    return feature_key_s(f, face, l[0], l[1], l[2] if face.shape[0] == 3 else 0.0, tol)


@njit
def _face_has(face, a):
    """Whether vertex id a is a corner of face (k,)."""
    for m in range(face.shape[0]):
        if face[m] == a:
            return True
    return False


@njit
def face_plane_s(vert, faces, f):
    """Unit normal and offset (n0, n1, n2, d) of face f: n . x = d on its
    plane (3-D: the triangle's plane; 2-D: the segment's line, n in the x-y
    plane); zeros for a degenerate face."""
    a = faces[f, 0]
    b = faces[f, 1]
    e0 = vert[b, 0] - vert[a, 0]
    e1 = vert[b, 1] - vert[a, 1]
    e2 = vert[b, 2] - vert[a, 2]
    if faces.shape[1] == 3:
        c = faces[f, 2]
        g0 = vert[c, 0] - vert[a, 0]
        g1 = vert[c, 1] - vert[a, 1]
        g2 = vert[c, 2] - vert[a, 2]
        n0 = e1 * g2 - e2 * g1
        n1 = e2 * g0 - e0 * g2
        n2 = e0 * g1 - e1 * g0
    else:
        n0 = -e1
        n1 = e0
        n2 = 0.0
    ln = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if ln == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    return (n0 / ln, n1 / ln, n2 / ln,
            (n0 * vert[a, 0] + n1 * vert[a, 1] + n2 * vert[a, 2]) / ln)


@njit
def face_planes(vert, faces):
    """:func:`face_plane_s` of every face (nf, 4). The distance to the plane
    is a lower bound of the distance to the face: a cheap test that a sphere
    misses it."""
    nf = faces.shape[0]
    out = np.zeros((nf, 4))
    for f in range(nf):
        out[f, 0], out[f, 1], out[f, 2], out[f, 3] = face_plane_s(vert, faces, f)
    return out


#: relative margin of the plane test, far above its round-off
_PLANE_MARGIN = 1e-8


@njit
def wall_contacts(p0, p1, p2, r, vert, faces, plane, cand, lo, hi, tol, key, q, delta, src,
                  keep):
    """Distinct wall contacts of one sphere (centre p m, radius r m).

    cand[lo:hi] candidate face ids, ascending; plane (nf, 4) of
    :func:`face_planes` skips faces whose plane is out of reach. Scratch/out arrays of some
    length L: key (L, 3) int, q (L, 3) closest points m, delta (L,) overlaps
    m, src (L,) the first face reporting each contact, keep (L,) bool.
    Returns m, the number of contacts written to the first rows after the
    feature rules of the module docstring (one contact per surface
    feature), or -1 if more than L distinct features touch.
    """
    L = key.shape[0]
    m = 0
    reach = r * (1.0 + _PLANE_MARGIN)
    for kk in range(lo, hi):
        f = cand[kk]
        if abs(plane[f, 0] * p0 + plane[f, 1] * p1 + plane[f, 2] * p2 - plane[f, 3]) > reach:
            continue
        qq0, qq1, qq2, l0, l1, l2 = closest_on_face_s(p0, p1, p2, vert, faces, f)
        d = math.sqrt((p0 - qq0) ** 2 + (p1 - qq1) ** 2 + (p2 - qq2) ** 2)
        if d >= r or d == 0.0:
            continue
        kind, a, b = feature_key_s(f, faces[f], l0, l1, l2, tol)
        dup = -1
        for o in range(m):
            if key[o, 0] == kind and key[o, 1] == a and key[o, 2] == b:
                dup = o
                break
        if dup >= 0:  # same feature from another face: keep the closest point,
            # compared through the (tiny) offset between the two points, since
            # the distances themselves agree to round-off
            dq0 = qq0 - q[dup, 0]
            dq1 = qq1 - q[dup, 1]
            dq2 = qq2 - q[dup, 2]
            gain = 0.0
            gain += (2.0 * (p0 - q[dup, 0]) - dq0) * dq0
            gain += (2.0 * (p1 - q[dup, 1]) - dq1) * dq1
            gain += (2.0 * (p2 - q[dup, 2]) - dq2) * dq2
            if gain > 0.0:
                q[dup, 0] = qq0
                q[dup, 1] = qq1
                q[dup, 2] = qq2
                delta[dup] = r - d
            continue
        if m == L:
            return -1
        key[m, 0] = kind
        key[m, 1] = a
        key[m, 2] = b
        q[m, 0] = qq0
        q[m, 1] = qq1
        q[m, 2] = qq2
        delta[m] = r - d
        src[m] = f
        m += 1
    for o in range(m):
        keep[o] = True
        kind = key[o, 0]
        if kind == FACE:
            continue
        for s in range(m):
            if key[s, 0] == FACE:
                fs = faces[key[s, 1]]
                if _face_has(fs, key[o, 1]) and (kind == VERTEX or _face_has(fs, key[o, 2])):
                    keep[o] = False
            elif key[s, 0] == EDGE and kind == VERTEX:
                if key[s, 1] == key[o, 1] or key[s, 2] == key[o, 1]:
                    keep[o] = False
    n = 0
    for o in range(m):
        if keep[o]:
            for a2 in range(3):
                key[n, a2] = key[o, a2]
                q[n, a2] = q[o, a2]
            delta[n] = delta[o]
            src[n] = src[o]
            n += 1
    return n


@njit
def _may_touch(p0, p1, p2, r, plane, cand, lo, hi):
    """Whether a candidate face cand[lo:hi] of a sphere (centre p m, radius r
    m) passes the plane test of :func:`wall_contacts`: most spheres near a
    wall do not touch it, and the call with its dozen arrays costs more."""
    reach = r * (1.0 + _PLANE_MARGIN)
    for kk in range(lo, hi):
        f = cand[kk]
        if abs(plane[f, 0] * p0 + plane[f, 1] * p1 + plane[f, 2] * p2 - plane[f, 3]) <= reach:
            return True
    return False


#: spheres per work chunk of the threaded wall loop, at least (scratch is per chunk)
_CHUNK = 1024


@pnjit
def wall_forces(s_pos, s_rad, s_clump, x, v, omega, mass, c_mat, vert, faces, plane, f_mat,
                f_grp, g_kin, wc_start, wc_face, w_count, w_key, w_n, w_shear,
                E_star, G_star, beta, mu, mu_r, dt, w_f, w_t, w_en):
    """Sphere-wall contacts of every sphere against its candidate faces,
    each sphere on its own (threaded, no shared writes).

    s_pos (ns, 3) m, s_rad (ns,) m, s_clump (ns,); clump x, v, omega (nc, 3),
    mass (nc,) kg, c_mat (nc,); vert (nv, 3) m, faces (nf, k), plane (nf, 4)
    of :func:`face_planes`, f_mat (nf,); f_grp (nf,) motion group of each
    face (-1 at rest), g_kin (G, 9) per group: velocity m/s, angular
    velocity rad/s, current reference point m;
    wc_start (ns + 1,), wc_face: candidate faces of each sphere (CSR);
    contact slots per sphere (in/out): w_count (ns,), w_key (ns, S, 3),
    w_n (ns, S, 3) normals, w_shear (ns, S, 3) m springs; pair tables
    (nm, nm); dt s. Out per slot: w_f (ns, S, 3) N force and w_t (ns, S, 3)
    N m its moment about the clump centre, w_en (ns, S) J elastic energy.
    Walls are infinitely massive: m* is the clump mass, R* the sphere
    radius; an edge or vertex contact takes the material (and motion) of the
    lowest-numbered face reporting it (faces of one feature share a motion:
    moving groups have vertices of their own).
    Returns (contacts, new contacts, overflow flag).
    """
    ns = s_pos.shape[0]
    S = w_key.shape[1]
    L = 4 * S
    n_contact = 0
    n_new = 0
    overflow = 0
    size = max(_CHUNK, (ns + 15) // 16)
    for chunk in prange((ns + size - 1) // size):
        key = np.empty((L, 3), dtype=np.int64)
        q = np.empty((L, 3))
        delta = np.empty(L)
        face = np.empty(L, dtype=np.int64)
        keep = np.empty(L, dtype=np.bool_)
        used = np.empty(S, dtype=np.bool_)
        src = np.empty(S, dtype=np.int64)
        new_key = np.empty((S, 3), dtype=np.int64)
        new_n = np.empty((S, 3))
        new_shear = np.empty((S, 3))
        for ii in range(chunk * size, min((chunk + 1) * size, ns)):
            i = np.uint64(ii)  # unsigned: no negative-index wrap on every access
            lo = wc_start[i]
            hi = wc_start[i + 1]
            if hi == lo:
                w_count[i] = 0
                continue
            p0 = s_pos[i, 0]
            p1 = s_pos[i, 1]
            p2 = s_pos[i, 2]
            r = s_rad[i]
            if w_count[i] == 0 and not _may_touch(p0, p1, p2, r, plane, wc_face, lo, hi):
                continue  # the plane test of wall_contacts, without calling it
            m = wall_contacts(p0, p1, p2, r, vert, faces, plane, wc_face, lo, hi, FEATURE_TOL,
                              key, q, delta, face, keep)
            if m < 0 or m > S:
                overflow += 1
                m = S if m > S else 0
            c = np.uint64(s_clump[i])
            old = w_count[i]
            for o in range(old):
                used[o] = False
            for k in range(m):  # same feature as before
                src[k] = -1
                for o in range(old):
                    if (not used[o] and w_key[i, o, 0] == key[k, 0]
                            and w_key[i, o, 1] == key[k, 1] and w_key[i, o, 2] == key[k, 2]):
                        src[k] = o
                        used[o] = True
                        break
            for k in range(m):
                d = math.sqrt((p0 - q[k, 0]) ** 2 + (p1 - q[k, 1]) ** 2 + (p2 - q[k, 2]) ** 2)
                n0 = (p0 - q[k, 0]) / d
                n1 = (p1 - q[k, 1]) / d
                n2 = (p2 - q[k, 2]) / d
                if src[k] < 0:  # a contact that moved onto a neighbouring feature
                    best = -1
                    best_cos = _SAME_CONTACT_COS
                    for o in range(old):
                        if not used[o]:
                            cs = n0 * w_n[i, o, 0] + n1 * w_n[i, o, 1] + n2 * w_n[i, o, 2]
                            if cs > best_cos:
                                best_cos = cs
                                best = o
                    if best >= 0:
                        src[k] = best
                        used[best] = True
                if src[k] >= 0:
                    for a in range(3):
                        new_shear[k, a] = w_shear[i, src[k], a]
                else:
                    new_shear[k, 0] = new_shear[k, 1] = new_shear[k, 2] = 0.0
                    n_new += 1
                new_n[k, 0] = n0
                new_n[k, 1] = n1
                new_n[k, 2] = n2
                for a in range(3):
                    new_key[k, a] = key[k, a]
                mi = np.uint64(c_mat[c])
                mw = np.uint64(f_mat[face[k]])
                cp0 = q[k, 0] - 0.5 * delta[k] * n0
                cp1 = q[k, 1] - 0.5 * delta[k] * n1
                cp2 = q[k, 2] - 0.5 * delta[k] * n2
                u0 = u1 = u2 = o0 = o1 = o2 = 0.0
                g = f_grp[face[k]]
                if g >= 0:  # wall material velocity v + omega x (p - c)
                    o0 = g_kin[g, 3]
                    o1 = g_kin[g, 4]
                    o2 = g_kin[g, 5]
                    rg0 = cp0 - g_kin[g, 6]
                    rg1 = cp1 - g_kin[g, 7]
                    rg2 = cp2 - g_kin[g, 8]
                    u0 = g_kin[g, 0] + o1 * rg2 - o2 * rg1
                    u1 = g_kin[g, 1] + o2 * rg0 - o0 * rg2
                    u2 = g_kin[g, 2] + o0 * rg1 - o1 * rg0
                f0, f1, f2, t0, t1, t2, s0, s1, s2, en, _, _, _ = contact_force(
                    (cp0, cp1, cp2), (n0, n1, n2), delta[k], (u0, u1, u2),
                    (new_shear[k, 0], new_shear[k, 1], new_shear[k, 2]), r, mass[c],
                    E_star[mi, mw], G_star[mi, mw], beta[mi, mw], mu[mi, mw], dt,
                    (x[c, 0], x[c, 1], x[c, 2]), (v[c, 0], v[c, 1], v[c, 2]),
                    (omega[c, 0], omega[c, 1], omega[c, 2]), mu_r[mi, mw], (o0, o1, o2))
                new_shear[k, 0] = s0
                new_shear[k, 1] = s1
                new_shear[k, 2] = s2
                w_f[i, k, 0] = f0
                w_f[i, k, 1] = f1
                w_f[i, k, 2] = f2
                w_t[i, k, 0] = t0
                w_t[i, k, 1] = t1
                w_t[i, k, 2] = t2
                w_en[i, k] = en
            for k in range(m):
                for a in range(3):
                    w_key[i, k, a] = new_key[k, a]
                    w_n[i, k, a] = new_n[k, a]
                    w_shear[i, k, a] = new_shear[k, a]
            w_count[i] = m
            n_contact += m
    return n_contact, n_new, min(overflow, 1)


def as_arrays(walls, dim: int):
    """(vertices (nv, 3) float, faces (nf, dim) int64) from a (vertices, faces)
    pair or any object with .vertices and .faces; a clear error if they do
    not fit the dimension."""
    if walls is None:
        return np.zeros((0, 3)), np.zeros((0, dim), dtype=np.int64)
    if hasattr(walls, "vertices") and hasattr(walls, "faces"):
        vert, faces = walls.vertices, walls.faces
    else:
        vert, faces = walls
    vert = np.ascontiguousarray(vert, dtype=float)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    if vert.ndim != 2 or vert.shape[1] not in (2, 3):
        raise ValueError(f"wall vertices must be (nv, 3), got {vert.shape}")
    if vert.shape[1] == 2:
        vert = np.column_stack([vert, np.zeros(len(vert))])
    if faces.ndim != 2 or faces.shape[1] != dim:
        raise ValueError(f"{dim}-D walls need faces of {dim} vertices "
                         f"({'triangles' if dim == 3 else 'segments'}), got {faces.shape}")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vert)):
        raise ValueError("wall faces index vertices that do not exist")
    if dim == 2 and np.any(vert[:, 2] != 0):
        raise ValueError("2-D walls need vertices with z = 0")
    return vert, faces


# --------------------------------------------------------------------------- moving walls
@dataclass(frozen=True, kw_only=True)
class WallMotion:
    """A prescribed rigid motion of some wall faces.

    faces: indices of the faces that move together. velocity: t (s) ->
    (3,) m/s of the reference point; omega: t -> (3,) rad/s about it
    (None: zero). centre (3,) m: the reference point at t = 0 (the axis of
    a rotation passes through it). The motion is sampled at mid-steps.
    """

    faces: np.ndarray
    velocity: Callable | None = None
    omega: Callable | None = None
    centre: tuple = (0.0, 0.0, 0.0)

    def kinematics(self, t: float):
        """(velocity (3,) m/s, angular velocity (3,) rad/s) at time t (s)."""
        v = np.zeros(3) if self.velocity is None else np.asarray(self.velocity(t), float)
        w = np.zeros(3) if self.omega is None else np.asarray(self.omega(t), float)
        return v.reshape(3), w.reshape(3)


def split_moving(vert, faces, motions):
    """Give every moving group vertices of its own.

    vert (nv, 3), faces (nf, k), motions: list of WallMotion. Returns
    (vert (nv', 3), faces (nf, k), f_grp (nf,) group per face, -1 at rest,
    v_grp (nv',) group per vertex, -1 at rest): a moving group's faces are
    renumbered onto copies of their vertices, so no edge or vertex feature
    is shared between a moving and another body.
    """
    nf = len(faces)
    f_grp = np.full(nf, -1, dtype=np.int64)
    vert = np.array(vert, dtype=float)
    faces = np.array(faces, dtype=np.int64)
    v_grp = np.full(len(vert), -1, dtype=np.int64)
    for g, m in enumerate(motions):
        ids = np.unique(np.asarray(m.faces, dtype=np.int64).reshape(-1))
        if len(ids) == 0 or ids.min() < 0 or ids.max() >= nf:
            raise ValueError(f"WallMotion {g}: faces must index the {nf} wall faces")
        if np.any(f_grp[ids] >= 0):
            raise ValueError(f"WallMotion {g}: a face already moves with another group")
        f_grp[ids] = g
        used, inv = np.unique(faces[ids], return_inverse=True)
        faces[ids] = len(vert) + inv.reshape(len(ids), -1)
        vert = np.concatenate([vert, vert[used]])
        v_grp = np.concatenate([v_grp, np.full(len(used), g, dtype=np.int64)])
    return vert, faces, f_grp, v_grp


@njit
def motion_table(d0, q0, vel, omg, dt):
    """Poses after each of n steps of the midpoint rule.

    d0 (G, 3) m displacement and q0 (G, 4) orientation of every group now;
    vel, omg (n, G, 3) the mid-step velocities m/s, rad/s. Returns
    (d (n, G, 3), q (n, G, 4)): d += dt v, q <- exp(dt omega / 2) q.
    """
    n = vel.shape[0]
    G = d0.shape[0]
    d = np.empty((n, G, 3))
    q = np.empty((n, G, 4))
    for g in range(G):
        a0, a1, a2 = d0[g, 0], d0[g, 1], d0[g, 2]
        b0, b1, b2, b3 = q0[g, 0], q0[g, 1], q0[g, 2], q0[g, 3]
        for k in range(n):
            a0 += dt * vel[k, g, 0]
            a1 += dt * vel[k, g, 1]
            a2 += dt * vel[k, g, 2]
            w0 = omg[k, g, 0]
            w1 = omg[k, g, 1]
            w2 = omg[k, g, 2]
            wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            if wn > 0.0:
                s = math.sin(0.5 * wn * dt) / wn
                b0, b1, b2, b3 = quat_mul_s(math.cos(0.5 * wn * dt), s * w0, s * w1, s * w2,
                                            b0, b1, b2, b3)
                b0, b1, b2, b3 = quat_normalize_s(b0, b1, b2, b3)
            d[k, g, 0] = a0
            d[k, g, 1] = a1
            d[k, g, 2] = a2
            q[k, g, 0] = b0
            q[k, g, 1] = b1
            q[k, g, 2] = b2
            q[k, g, 3] = b3
    return d, q


@njit
def place_walls(d, q, centre0, vert_ref, v_grp, vert, faces, m_faces, plane, vert0):
    """Put the moving vertices at the pose (d (G, 3) m, q (G, 4)) of their
    group: vert = c0 + d + R(q) (vert_ref - c0), centre0 (G, 3) m; re-plane
    the moving faces m_faces (plane (nf, 4) of :func:`face_planes`).
    Returns the largest squared displacement of a vertex since vert0, m^2
    (a rigid motion is affine: no point of a face moves further)."""
    d2 = 0.0
    for i in range(vert.shape[0]):
        g = v_grp[i]
        if g < 0:
            continue
        R00, R01, R02, R10, R11, R12, R20, R21, R22 = quat_rows(q[g, 0], q[g, 1], q[g, 2],
                                                                q[g, 3])
        r0 = vert_ref[i, 0] - centre0[g, 0]
        r1 = vert_ref[i, 1] - centre0[g, 1]
        r2 = vert_ref[i, 2] - centre0[g, 2]
        vert[i, 0] = centre0[g, 0] + d[g, 0] + R00 * r0 + R01 * r1 + R02 * r2
        vert[i, 1] = centre0[g, 1] + d[g, 1] + R10 * r0 + R11 * r1 + R12 * r2
        vert[i, 2] = centre0[g, 2] + d[g, 2] + R20 * r0 + R21 * r1 + R22 * r2
        e = 0.0
        for a in range(3):
            e += (vert[i, a] - vert0[i, a]) ** 2
        d2 = max(d2, e)
    for k in range(m_faces.shape[0]):
        f = m_faces[k]
        plane[f, 0], plane[f, 1], plane[f, 2], plane[f, 3] = face_plane_s(vert, faces, f)
    return d2
