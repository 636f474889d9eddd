"""Clumps: rigid unions of overlapping spheres, in structure-of-arrays form.

A :class:`Template` is one clump shape in its principal body frame (centre
of mass at the origin, inertia tensor diagonal). Its mass properties come
from the *union* of its spheres, overlaps counted once:

* collinear spheres (one sphere, two spheres, chains) exactly: the union is
  axisymmetric and each cross-section is the largest of the concentric
  discs, so volume and moments are integrals of piecewise polynomials,
  done by 3-point Gauss-Legendre (exact to degree 5) between break points;
* any other union by ray quadrature with an ownership rule: a point belongs
  to the lowest-index sphere containing it. From the centre of every sphere
  rays (Gauss-Legendre in cos(theta) x uniform in phi) are cut into the
  intervals not covered by lower spheres, and the radial integrals of
  r^2, r^3, r^4 over those intervals are exact. The angular integrand is
  continuous (the covered interval shrinks to zero at tangency), so the
  error falls quickly with the ray count (~1e-5 relative by default).

2-D planar mode: a "sphere" is a disc, a cylinder of unit depth (1 m), so
its mass is rho*pi*R^2*1 kg and its inertia about z is m R^2/2. Discs use
the same ray quadrature in the plane.

A :class:`ClumpSet` holds every sphere (body-frame offset, radius, clump id)
and every clump (position, quaternion, velocity, angular velocity, mass,
principal inertia, material) as flat arrays for the numba kernels.
Units SI: m, kg, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit
from .quaternion import quat_from_matrix, quat_matrix, quat_mul

#: Gauss-Legendre rule exact for the polynomials of the collinear path.
_GL3_X, _GL3_W = np.polynomial.legendre.leggauss(3)


# --------------------------------------------------------------------------- kernels
@njit
def _ray_owned_moments(c, R, dirs, w, p0):
    """Moments of the part of ball `i` owned by it, for every ball i.

    Owned part of ball i: points within R[i] of c[i] and in no ball j < i.
    For each ray direction d (weight w, sum w = solid angle 4 pi in 3-D or
    2 pi in 2-D) the covered intervals of [0, R_i] are merged and, over the
    uncovered ones, m0 += w int r^p0 dr, m1 += w d int r^(p0+1) dr,
    m2 += w d d^T int r^(p0+2) dr (p0 = 2 in 3-D, 1 in 2-D: the Jacobian).

    c (ns, 3) m, R (ns,) m, dirs (nd, 3) unit, w (nd,) -> m0 (ns,) m^3,
    m1 (ns, 3) m^4, m2 (ns, 3, 3) m^5 (3-D units; 2-D one power less),
    all relative to the ball's own centre.
    """
    ns = c.shape[0]
    nd = dirs.shape[0]
    m0 = np.zeros(ns)
    m1 = np.zeros((ns, 3))
    m2 = np.zeros((ns, 3, 3))
    a_lo = np.empty(ns)
    a_hi = np.empty(ns)
    for i in range(ns):
        near = np.empty(ns, dtype=np.int64)
        nn = 0
        for j in range(i):
            dx = c[i] - c[j]
            if math.sqrt(dx[0] ** 2 + dx[1] ** 2 + dx[2] ** 2) < R[i] + R[j]:
                near[nn] = j
                nn += 1
        for k in range(nd):
            d = dirs[k]
            ni = 0
            for jj in range(nn):
                j = near[jj]
                dx0 = c[i, 0] - c[j, 0]
                dx1 = c[i, 1] - c[j, 1]
                dx2 = c[i, 2] - c[j, 2]
                b = d[0] * dx0 + d[1] * dx1 + d[2] * dx2
                cc = dx0 * dx0 + dx1 * dx1 + dx2 * dx2 - R[j] * R[j]
                disc = b * b - cc
                if disc <= 0.0:
                    continue
                s = math.sqrt(disc)
                lo = max(-b - s, 0.0)
                hi = min(-b + s, R[i])
                if hi <= lo:
                    continue
                # insertion into the list sorted by lo
                p = ni
                while p > 0 and a_lo[p - 1] > lo:
                    a_lo[p] = a_lo[p - 1]
                    a_hi[p] = a_hi[p - 1]
                    p -= 1
                a_lo[p] = lo
                a_hi[p] = hi
                ni += 1
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            t = 0.0  # start of the current uncovered stretch
            for p in range(ni + 1):
                if p < ni:
                    lo = a_lo[p]
                    hi = a_hi[p]
                else:
                    lo = R[i]
                    hi = R[i]
                if lo > t:
                    s0 += (lo ** (p0 + 1) - t ** (p0 + 1)) / (p0 + 1)
                    s1 += (lo ** (p0 + 2) - t ** (p0 + 2)) / (p0 + 2)
                    s2 += (lo ** (p0 + 3) - t ** (p0 + 3)) / (p0 + 3)
                if hi > t:
                    t = hi
            m0[i] += w[k] * s0
            for a in range(3):
                m1[i, a] += w[k] * s1 * d[a]
                for b2 in range(3):
                    m2[i, a, b2] += w[k] * s2 * d[a] * d[b2]
    return m0, m1, m2


# --------------------------------------------------------------------------- mass properties
def _ray_directions(n: int, dim: int):
    """Quadrature directions and weights on the unit sphere (3-D) or circle (2-D).

    3-D: n Gauss-Legendre nodes in cos(theta) x 2n uniform phi, turned by a
    fixed generic rotation so no template's symmetry axis lies on the poles.
    """
    if dim == 2:
        phi = (np.arange(n) + 0.5) * (2 * np.pi / n)
        d = np.stack([np.cos(phi), np.sin(phi), np.zeros(n)], axis=1)
        return d, np.full(n, 2 * np.pi / n)
    mu, wmu = np.polynomial.legendre.leggauss(n)
    nphi = 2 * n
    phi = (np.arange(nphi) + 0.5) * (2 * np.pi / nphi)
    st = np.sqrt(1 - mu ** 2)
    d = np.stack([np.outer(st, np.cos(phi)), np.outer(st, np.sin(phi)),
                  np.outer(mu, np.ones(nphi))], axis=-1).reshape(-1, 3)
    w = np.outer(wmu, np.full(nphi, 2 * np.pi / nphi)).ravel()
    q = np.array([0.9, 0.3, -0.2, 0.25])
    return d @ quat_matrix(q / np.linalg.norm(q)).T, w


def _collinear_axis(c, R):
    """Unit axis through all centres, or None if they are not collinear."""
    if len(c) == 1:
        return np.array([1.0, 0.0, 0.0])
    d = c - c[0]
    far = int(np.argmax(np.linalg.norm(d, axis=1)))
    L = np.linalg.norm(d[far])
    if L <= 1e-14 * R.max():
        return np.array([1.0, 0.0, 0.0])
    a = d[far] / L
    off = np.linalg.norm(d - np.outer(d @ a, a), axis=1)
    return a if off.max() <= 1e-12 * R.max() else None


def _collinear_moments(c, R, a):
    """Exact volume, centroid and second-moment tensor of collinear balls.

    The union is axisymmetric about `a`; at axial coordinate z its section is
    the largest disc, radius^2 = max_k (R_k^2 - (z - z_k)^2), piecewise
    quadratic in z with break points at z_k +- R_k and where two sections are
    equal (a linear condition). Returns V (m^3), com (3,), S (3, 3) =
    int (x - com)(x - com)^T dV (m^5).
    """
    z = (c - c[0]) @ a
    bp = list(z - R) + list(z + R)
    for i in range(len(z)):
        for j in range(i + 1, len(z)):
            if z[j] != z[i]:
                bp.append((R[i] ** 2 - R[j] ** 2 + z[j] ** 2 - z[i] ** 2) / (2 * (z[j] - z[i])))
    bp = np.unique(np.clip(bp, (z - R).min(), (z + R).max()))
    V = M1 = M2 = J = 0.0
    for lo, hi in zip(bp[:-1], bp[1:], strict=True):
        rho2 = R ** 2 - (0.5 * (lo + hi) - z) ** 2
        k = int(np.argmax(rho2))
        if rho2[k] <= 0:
            continue
        zz = 0.5 * (lo + hi) + 0.5 * (hi - lo) * _GL3_X
        ww = 0.5 * (hi - lo) * _GL3_W
        A = np.pi * (R[k] ** 2 - (zz - z[k]) ** 2)
        V += ww @ A
        M1 += ww @ (zz * A)
        M2 += ww @ (zz * zz * A)
        J += ww @ (A * A / (2 * np.pi))  # int (x^2 + y^2) over the disc = pi rho^4 / 2
    zc = M1 / V
    s_ax = M2 - zc * zc * V  # int (z - zc)^2 dV
    s_tr = 0.5 * J  # int x^2 dV = int y^2 dV
    S = s_tr * (np.eye(3) - np.outer(a, a)) + s_ax * np.outer(a, a)
    return V, c[0] + zc * a, S


def union_moments(centers, radii, *, dim: int = 3, n_rays: int | None = None,
                  method: str = "auto"):
    """Volume, centroid and second moments of a union of balls (3-D) or discs (2-D).

    centers (n, 3) m, radii (n,) m. Returns (V, com, S): V in m^3 (2-D: area
    x 1 m depth), com (3,) m, S (3, 3) = int (x - com)(x - com)^T dV in m^5
    (2-D: in-plane block, plus the depth term S_zz = V/12 of the unit slab).
    method: "exact" (collinear 3-D only), "rays", or "auto" (exact when it
    applies). n_rays: Gauss nodes in cos(theta) (3-D, default 128) or rays
    per disc (2-D, default 8192).
    """
    c = np.atleast_2d(np.asarray(centers, dtype=float))
    R = np.asarray(radii, dtype=float).reshape(-1)
    if c.shape != (len(R), 3) or np.any(R <= 0):
        raise ValueError("centers must be (n, 3) and radii (n,) positive")
    if dim == 2 and np.any(c[:, 2] != 0):
        raise ValueError("2-D discs need centers with z = 0")
    axis = _collinear_axis(c, R) if dim == 3 and method in ("auto", "exact") else None
    if method == "exact" and axis is None:
        raise ValueError("exact mass properties need collinear spheres (3-D)")
    if axis is not None:
        return _collinear_moments(c, R, axis)
    n = n_rays or (128 if dim == 3 else 8192)
    dirs, w = _ray_directions(n, dim)
    m0, m1, m2 = _ray_owned_moments(c, R, dirs, w, 2 if dim == 3 else 1)
    V = m0.sum()
    first = (c * m0[:, None] + m1).sum(axis=0)
    com = first / V
    dc = c - com
    S = (np.einsum("i,ia,ib->ab", m0, dc, dc) + np.einsum("ia,ib->ab", dc, m1)
         + np.einsum("ia,ib->ab", m1, dc) + m2.sum(axis=0))
    if dim == 2:
        S[2, :] = S[:, 2] = 0.0
        S[2, 2] = V / 12.0
    return V, com, S


def inertia_from_moments(S) -> np.ndarray:
    """Inertia tensor per unit density, I = tr(S) 1 - S, from second moments S (3, 3)."""
    return np.trace(S) * np.eye(3) - S


def principal_axes(I, *, dim: int = 3):
    """Principal moments (3,) and axes (3, 3) (columns, right-handed) of a tensor I.

    An already diagonal tensor keeps the identity frame (no reordering), so
    symmetric templates keep their natural axes; in 2-D only the in-plane
    block is diagonalised and z stays the third axis.
    """
    I = 0.5 * (I + I.T)
    off = np.abs(I - np.diag(np.diag(I))).max()
    if off <= 1e-12 * np.trace(I):
        return np.diag(I).copy(), np.eye(3)
    if dim == 2:
        lam, vec = np.linalg.eigh(I[:2, :2])
        P = np.eye(3)
        P[:2, :2] = vec
        if np.linalg.det(P) < 0:
            P[:, 1] *= -1
        return np.array([lam[0], lam[1], I[2, 2]]), P
    lam, P = np.linalg.eigh(I)
    if np.linalg.det(P) < 0:
        P[:, 2] *= -1
    return lam, P


# --------------------------------------------------------------------------- templates
@dataclass(frozen=True, kw_only=True)
class Template:
    """One clump shape, in its principal body frame.

    offsets (k, 3) m sphere centres relative to the centre of mass, body
    frame; radii (k,) m; volume m^3 (2-D: area x unit depth); inertia (3,)
    principal moments per unit density, m^5 (I = rho * inertia, kg m^2);
    frame (3, 3) rotation whose columns are the principal axes in the frame
    the spheres were given in (input = frame @ offset + com); dim 2 or 3.
    """

    offsets: np.ndarray
    radii: np.ndarray
    volume: float
    inertia: np.ndarray
    frame: np.ndarray
    dim: int = 3

    @property
    def n_spheres(self) -> int:
        return len(self.radii)

    @property
    def r_bound(self) -> float:
        """Radius of the ball about the centre of mass that holds every sphere, m."""
        return float((np.linalg.norm(self.offsets, axis=1) + self.radii).max())


def from_spheres(centers, radii, *, dim: int = 3, n_rays: int | None = None) -> Template:
    """The template of the rigid union of the given spheres (discs in 2-D).

    centers (k, 3) m, radii (k,) m, in any frame; mass properties of the
    union (overlaps once), then moved to the centre of mass and rotated to
    principal axes.
    """
    c = np.atleast_2d(np.asarray(centers, dtype=float))
    R = np.asarray(radii, dtype=float).reshape(-1)
    if len(R) == 1:  # closed form; an isotropic sphere takes the exact rotation
        r = R[0]
        V = 4 / 3 * np.pi * r ** 3 if dim == 3 else np.pi * r ** 2
        lam = np.full(3, 0.4 * r * r * V) if dim == 3 else V * np.array(
            [0.25 * r * r + 1 / 12, 0.25 * r * r + 1 / 12, 0.5 * r * r])
        return Template(offsets=np.zeros((1, 3)), radii=R.copy(), volume=float(V),
                        inertia=lam, frame=np.eye(3), dim=dim)
    V, com, S = union_moments(c, R, dim=dim, n_rays=n_rays)
    lam, P = principal_axes(inertia_from_moments(S), dim=dim)
    off = (c - com) @ P
    if dim == 2:
        off[:, 2] = 0.0
    return Template(offsets=off, radii=R.copy(), volume=float(V), inertia=lam, frame=P, dim=dim)


def sphere(R: float, *, dim: int = 3) -> Template:
    """A single sphere (3-D) or disc of unit depth (2-D) of radius R (m)."""
    return from_spheres(np.zeros((1, 3)), [R], dim=dim)


def two_sphere(R: float, separation: float, *, dim: int = 3) -> Template:
    """Two equal spheres (discs) of radius R, centres `separation` apart along x (m)."""
    c = np.array([[-0.5 * separation, 0, 0], [0.5 * separation, 0, 0]])
    return from_spheres(c, [R, R], dim=dim)


def rock(R: float, elongation: float = 1.5, n_spheres: int = 8, seed: int = 0, *,
         dim: int = 3) -> Template:
    """A random rock-like clump of `n_spheres` overlapping spheres (discs in 2-D).

    The spheres fill an ellipsoid (ellipse) of semi-axes a = elongation R
    along x and R across (m). A spine of the fewest spheres that bridges
    the long axis comes first: end spheres of radius 0.6 R touching the
    tips, inner ones with 0.9 x the local half-width, neighbours overlapping
    by at least 20 % of the smaller radius. The other spheres are centred at
    uniform random points of the inner 70 % of the ellipsoid with the radius
    that keeps them inside it (times a random 0.8-1, at least 0.3 R), kept
    only if they overlap a sphere already placed, so the union is connected.
    Deterministic for a given seed.
    """
    if elongation < 1 or n_spheres < 1:
        raise ValueError("rock needs elongation >= 1 and n_spheres >= 1")
    if n_spheres == 1:
        return sphere(R, dim=dim)
    rng = np.random.default_rng(seed)
    a = elongation * R
    x_end = a - 0.6 * R
    for k in range(2, n_spheres + 1):
        xs = np.linspace(-x_end, x_end, k)
        rs = 0.9 * R * np.sqrt(1 - (xs / a) ** 2)
        rs[0] = rs[-1] = 0.6 * R
        if np.all(rs[:-1] + rs[1:] - np.diff(xs) >= 0.2 * np.minimum(rs[:-1], rs[1:])):
            break
    else:
        raise ValueError(f"{n_spheres} spheres cannot make a connected rock of "
                         f"elongation {elongation}; use more spheres")
    centers = [np.array([x, 0.0, 0.0]) for x in xs]
    radii = list(rs)
    semi = np.array([a, R, R if dim == 3 else 0.0])
    while len(radii) < n_spheres:
        u = rng.uniform(-1, 1, 3)
        s = np.linalg.norm(u[:dim])
        if s > 0.7:
            continue
        p = u * semi
        r = max((1 - s) * R * rng.uniform(0.8, 1.0), 0.3 * R)
        d = np.linalg.norm(np.array(centers) - p, axis=1)
        if np.any(d < 0.8 * (r + np.array(radii))):
            centers.append(p)
            radii.append(r)
    return from_spheres(np.array(centers), np.array(radii), dim=dim)


# --------------------------------------------------------------------------- clump set
class ClumpSet:
    """Spheres and clumps as flat arrays (the DEM state), SI units.

    Spheres: ``offset`` (ns, 3) m body-frame centre relative to the clump's
    centre of mass, ``radius`` (ns,) m, ``clump`` (ns,) owning clump;
    spheres of one clump are contiguous, ``first`` (nc + 1,) indexes them.
    Clumps: ``x`` (nc, 3) m centre of mass, ``q`` (nc, 4) quaternion
    (w, x, y, z) body (principal) frame -> world, ``v`` (nc, 3) m/s,
    ``omega`` (nc, 3) rad/s angular velocity in the world frame, ``mass``
    (nc,) kg, ``inertia`` (nc, 3) kg m^2 principal moments, ``density``
    (nc,) kg/m^3, ``volume`` (nc,) m^3, ``material`` (nc,) index into the
    material table, ``template`` (nc,) index into ``templates``.
    ``dim`` = 2 is the planar mode: z = 0, v_z = 0, omega = (0, 0, w_z).
    """

    def __init__(self, *, dim, templates, template, x, q, v, omega, density, material):
        self.dim = dim
        self.templates = list(templates)
        self.template = np.asarray(template, dtype=np.int64)
        nc = len(self.template)
        self.x = np.array(x, dtype=float).reshape(nc, 3)
        self.q = np.array(q, dtype=float).reshape(nc, 4)
        self.v = np.array(v, dtype=float).reshape(nc, 3)
        self.omega = np.array(omega, dtype=float).reshape(nc, 3)
        self.density = np.broadcast_to(np.asarray(density, dtype=float), (nc,)).copy()
        self.material = np.broadcast_to(np.asarray(material, dtype=np.int64), (nc,)).copy()
        vol = np.array([t.volume for t in self.templates])
        inert = np.array([t.inertia for t in self.templates]).reshape(-1, 3)
        self.volume = vol[self.template]
        self.mass = self.density * self.volume
        self.inertia = self.density[:, None] * inert[self.template]
        counts = np.array([t.n_spheres for t in self.templates])[self.template]
        self.first = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.clump = np.repeat(np.arange(nc, dtype=np.int64), counts)
        if nc:
            self.offset = np.concatenate([self.templates[k].offsets for k in self.template])
            self.radius = np.concatenate([self.templates[k].radii for k in self.template])
        else:
            self.offset = np.zeros((0, 3))
            self.radius = np.zeros(0)
        self.validate()

    @classmethod
    def from_templates(cls, templates, positions, *, kind=None, orientation=None,
                       velocity=None, omega=None, density, material=0) -> ClumpSet:
        """Place clumps: `positions` (nc, 3) m of the centres of mass.

        templates: one Template or a list; kind (nc,) picks one per clump
        (default 0); orientation (nc, 4) quaternions turning each template's
        input frame into the world (default identity); velocity (nc, 3) m/s,
        omega (nc, 3) rad/s world; density kg/m^3 and material (scalars or
        (nc,)).
        """
        templates = [templates] if isinstance(templates, Template) else list(templates)
        dims = {t.dim for t in templates}
        if len(dims) != 1:
            raise ValueError("templates mix 2-D and 3-D")
        dim = dims.pop()
        x = np.atleast_2d(np.asarray(positions, dtype=float))
        nc = len(x)
        kind = np.zeros(nc, dtype=np.int64) if kind is None else np.asarray(kind, np.int64)
        if np.any((kind < 0) | (kind >= len(templates))):
            raise ValueError("kind indexes a template that does not exist")
        qf = np.array([quat_from_matrix(t.frame) for t in templates])
        q = np.empty((nc, 4))
        ori = None if orientation is None else np.asarray(orientation, dtype=float).reshape(nc, 4)
        for i in range(nc):
            qi = qf[kind[i]] if ori is None else quat_mul(ori[i] / np.linalg.norm(ori[i]),
                                                           qf[kind[i]])
            q[i] = qi
        v = np.zeros((nc, 3)) if velocity is None else velocity
        w = np.zeros((nc, 3)) if omega is None else omega
        return cls(dim=dim, templates=templates, template=kind, x=x, q=q, v=v, omega=w,
                   density=density, material=material)

    def validate(self):
        """Raise ValueError on a state the kernels cannot take (2-D: off-plane motion)."""
        if np.any(self.density <= 0):
            raise ValueError("density must be positive")
        if self.dim == 2:
            bad = (np.any(self.x[:, 2] != 0) or np.any(self.v[:, 2] != 0)
                   or np.any(self.omega[:, :2] != 0) or np.any(self.q[:, 1:3] != 0))
            if bad:
                raise ValueError("2-D clumps need z = 0, v_z = 0, omega = (0, 0, w) and "
                                 "orientations about z only")

    @property
    def n_clumps(self) -> int:
        return len(self.mass)

    @property
    def n_spheres(self) -> int:
        return len(self.radius)

    def rotation(self) -> np.ndarray:
        """Rotation matrices (nc, 3, 3), body -> world."""
        return np.array([quat_matrix(q) for q in self.q]).reshape(-1, 3, 3)

    def sphere_positions(self) -> np.ndarray:
        """World centres of all spheres (ns, 3), m."""
        R = self.rotation()
        return self.x[self.clump] + np.einsum("sab,sb->sa", R[self.clump], self.offset)

    def angular_momentum(self) -> np.ndarray:
        """Spin angular momentum of each clump about its centre, world frame (nc, 3), kg m^2/s."""
        R = self.rotation()
        wb = np.einsum("cba,cb->ca", R, self.omega)
        return np.einsum("cab,cb->ca", R, self.inertia * wb)

    def kinetic_energy(self) -> tuple[float, float]:
        """(translational, rotational) kinetic energy, J."""
        R = self.rotation()
        wb = np.einsum("cba,cb->ca", R, self.omega)
        return (0.5 * float(np.sum(self.mass * np.sum(self.v ** 2, axis=1))),
                0.5 * float(np.sum(self.inertia * wb ** 2)))

    def copy(self) -> ClumpSet:
        return ClumpSet(dim=self.dim, templates=self.templates, template=self.template,
                        x=self.x, q=self.q, v=self.v, omega=self.omega,
                        density=self.density, material=self.material)
