"""Contact law: Hertz-Mindlin no-slip with viscous damping, as in LIGGGHTS.

For an overlap delta > 0 between bodies of effective radius R*, mass m*,
Young's modulus E* and shear modulus G* (``model hertz`` +
``tangential history`` of LIGGGHTS 3.x; Di Renzo & Di Maio 2004, Tsuji et
al. 1992 for the damping):

    S_n = 2 E* sqrt(R* delta),  S_t = 8 G* sqrt(R* delta)
    k_n = 4/3 E* sqrt(R* delta),  k_t = S_t
    beta = ln e / sqrt(ln^2 e + pi^2)
    gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*),  gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*)
    F_n = k_n delta - gamma_n v_n                         (along n, on body i)
    xi <- xi turned into the tangent plane (length kept) + v_t dt
    F_t = -k_t xi - gamma_t v_t,  or, if k_t |xi| > mu |F_n|,
    F_t = -mu |F_n| xi/|xi| and xi = -F_t/k_t  (sliding, no tangential damping)

n points from body j to body i, v_n = (v_i - v_j).n (< 0 approaching) and
v_t the tangential part of the contact-point velocity of i relative to j.
F_n is not clipped at zero: with this damping the restitution of a Hertz
contact is then exactly e at every impact speed (the damping ~ delta^(1/4)
makes the problem scale-free), which a clipped force would not give.

In 2-D planar scenes discs carry the mass of a unit-depth cylinder but
touch with this same (sphere) law, as 2-D LIGGGHTS runs do.

Rolling resistance (optional, LIGGGHTS ``rolling_friction cdt``, the
constant directional torque of Zhou et al. 1999, Physica A 269, 536; Ai et
al. 2011, Powder Technol. 206, 269, model A): a pure torque on body i

    T_r = -mu_r |F_n| R* w_r / |w_r|,   w_r = w_rel - (w_rel.n) n,  w_rel = w_i - w_j,

and -T_r on body j; R* is the contact's effective radius (the sphere
radius on a wall). Only the rolling part of the relative spin is resisted:
LIGGGHTS takes the direction of the whole w_rel and then drops the normal
part of the torque, which is the same for pure rolling and smaller when
the bodies also twist about n. Like every CDT model it does not hold a
body at rest exactly: near w_r = 0 the torque flips sign from step to step,
leaving a jitter of the spin of order mu_r |F_n| R* dt / I.

Mixing rules (LIGGGHTS for the moduli; min for e, mu and mu_r, overridable
per pair): 1/E* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2,
1/G* = 2 (2 - nu_1)(1 + nu_1)/E_1 + 2 (2 - nu_2)(1 + nu_2)/E_2,
e = min(e_1, e_2), mu = min(mu_1, mu_2), mu_r = min(mu_r_1, mu_r_2).
E = inf is a rigid body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._jit import njit, pnjit, prange

SQRT_5_6 = math.sqrt(5.0 / 6.0)
#: relative margin on |d|^2 > (r_i + r_j)^2 that skips the square root, far above round-off
_APART_MARGIN = 1e-9


@dataclass(frozen=True, kw_only=True)
class Material:
    """Contact material: E Young's modulus (Pa, inf = rigid), nu Poisson's
    ratio, e normal restitution coefficient (0, 1], mu Coulomb friction >= 0,
    mu_r rolling resistance coefficient >= 0 (dimensionless; 0 = none)."""

    E: float
    nu: float
    e: float
    mu: float
    mu_r: float = 0.0

    def __post_init__(self):
        if not self.E > 0:
            raise ValueError(f"Material: E must be > 0 Pa, got {self.E}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"Material: nu must be in (-1, 0.5), got {self.nu}")
        if not 0.0 < self.e <= 1.0:
            raise ValueError(f"Material: e must be in (0, 1], got {self.e}")
        if not self.mu >= 0:
            raise ValueError(f"Material: mu must be >= 0, got {self.mu}")
        if not self.mu_r >= 0:
            raise ValueError(f"Material: mu_r must be >= 0, got {self.mu_r}")

    @property
    def G(self) -> float:
        """Shear modulus E / (2 (1 + nu)), Pa."""
        return self.E / (2.0 * (1.0 + self.nu))


def damping_ratio(e):
    """beta = ln e / sqrt(ln^2 e + pi^2) (<= 0; 0 for e = 1)."""
    le = np.log(np.asarray(e, dtype=float))
    return le / np.sqrt(le ** 2 + np.pi ** 2)


@dataclass(frozen=True)
class PairTable:
    """Mixed properties of every material pair, (nm, nm) arrays.

    E_star Pa, G_star Pa, beta (damping from e), mu (friction), e, mu_r
    (rolling resistance).
    """

    E_star: np.ndarray
    G_star: np.ndarray
    beta: np.ndarray
    mu: np.ndarray
    e: np.ndarray
    mu_r: np.ndarray


def mix(materials, *, restitution: dict | None = None, friction: dict | None = None,
        rolling: dict | None = None) -> PairTable:
    """Pair table of a material list; `restitution` / `friction` / `rolling`
    (mu_r) map (i, j) -> value to override the min rule for a pair
    (symmetric). Two rigid materials give E* = inf: only walls may be rigid
    (walls never touch walls)."""
    m = list(materials)
    E = np.array([x.E for x in m])
    nu = np.array([x.nu for x in m])
    with np.errstate(divide="ignore"):
        cE = (1 - nu ** 2) / E
        cG = 2 * (2 - nu) * (1 + nu) / E
        E_star = 1.0 / (cE[:, None] + cE[None, :])
        G_star = 1.0 / (cG[:, None] + cG[None, :])
    e = np.minimum.outer([x.e for x in m], [x.e for x in m])
    mu = np.minimum.outer([x.mu for x in m], [x.mu for x in m])
    mu_r = np.minimum.outer([x.mu_r for x in m], [x.mu_r for x in m])
    for table, over, name in ((e, restitution, "restitution"), (mu, friction, "friction"),
                              (mu_r, rolling, "rolling")):
        for (i, j), val in (over or {}).items():
            if not (0 <= i < len(m) and 0 <= j < len(m)):
                raise ValueError(f"{name} override names material pair {(i, j)}, "
                                 f"but there are {len(m)} materials")
            table[i, j] = table[j, i] = val
    if np.any(e <= 0) or np.any(e > 1) or np.any(mu < 0) or np.any(mu_r < 0):
        raise ValueError("pair restitution must be in (0, 1], friction and rolling >= 0")
    return PairTable(E_star, G_star, damping_ratio(e), mu, e, mu_r)


@njit
def hertz_mindlin_s(delta, vn, vt0, vt1, vt2, n0, n1, n2, s0, s1, s2, R_star, m_star, E_star,
                    G_star, beta, mu, dt):
    """Hertz-Mindlin force of one contact, all scalars (the kernel of
    :func:`hertz_mindlin`): returns (fn, ft0, ft1, ft2, s0, s1, s2, energy),
    the spring (s0, s1, s2) m updated."""
    sq = math.sqrt(R_star * delta)
    kn = 4.0 / 3.0 * E_star * sq
    kt = 8.0 * G_star * sq
    gn = -2.0 * SQRT_5_6 * beta * math.sqrt(2.0 * E_star * sq * m_star)
    gt = -2.0 * SQRT_5_6 * beta * math.sqrt(kt * m_star)
    fn = kn * delta - gn * vn
    # turn the spring into the current tangent plane, keeping its length
    old = math.sqrt(s0 ** 2 + s1 ** 2 + s2 ** 2)
    if old > 0.0:
        sn = s0 * n0 + s1 * n1 + s2 * n2
        s0 -= sn * n0
        s1 -= sn * n1
        s2 -= sn * n2
        new = math.sqrt(s0 ** 2 + s1 ** 2 + s2 ** 2)
        if new > 0.0:
            s0 *= old / new
            s1 *= old / new
            s2 *= old / new
    s0 += vt0 * dt
    s1 += vt1 * dt
    s2 += vt2 * dt
    smag = math.sqrt(s0 ** 2 + s1 ** 2 + s2 ** 2)
    f_spring = kt * smag
    f_limit = mu * abs(fn)
    if f_spring > f_limit:
        if smag > 0.0:
            r = f_limit / f_spring
            ft0 = -kt * s0 * r
            ft1 = -kt * s1 * r
            ft2 = -kt * s2 * r
            s0 = -ft0 / kt
            s1 = -ft1 / kt
            s2 = -ft2 / kt
        else:
            ft0 = ft1 = ft2 = 0.0
    else:
        ft0 = -kt * s0 - gt * vt0
        ft1 = -kt * s1 - gt * vt1
        ft2 = -kt * s2 - gt * vt2
    energy = 0.4 * kn * delta * delta
    return fn, ft0, ft1, ft2, s0, s1, s2, energy


@njit
def hertz_mindlin(delta, vn, vt, n, shear, R_star, m_star, E_star, G_star, beta, mu, dt):
    """Hertz-Mindlin force of one contact; updates the tangential spring.

    delta overlap m (> 0), vn normal relative velocity m/s (< 0 approaching),
    vt (3,) tangential relative velocity m/s, n (3,) unit normal (j -> i),
    shear (3,) m tangential spring xi (in/out), R_star m, m_star kg, E_star,
    G_star Pa, beta (-), mu (-), dt s. Returns (fn, ft0, ft1, ft2, energy):
    the normal force on i along n (N), the tangential force on i (N), and the
    elastic normal energy 8/15 E* sqrt(R*) delta^(5/2) (J).
    """
    fn, ft0, ft1, ft2, s0, s1, s2, energy = hertz_mindlin_s(
        delta, vn, vt[0], vt[1], vt[2], n[0], n[1], n[2], shear[0], shear[1], shear[2],
        R_star, m_star, E_star, G_star, beta, mu, dt)
    shear[0] = s0
    shear[1] = s1
    shear[2] = s2
    return fn, ft0, ft1, ft2, energy


@njit
def contact_force(p, n, delta, w, s, R_star, m_star, E_star, G_star, beta, mu, dt, x, v, c,
                  mu_r, o):
    """Force and torque of one contact on a clump c, over scalars and 3-tuples
    of scalars (no arrays: a call that passes arrays costs more than this
    arithmetic). Not inlined: inlining it and hertz_mindlin_s tripled the DEM's
    compile time (95 -> 294 CPU s on a fresh cache) and ran no faster (N = 10000
    spheres, 1 thread: 17.9 M sphere-steps/s called, 15.4-17.2 M inlined).

    x m, v m/s and c rad/s are the centre, velocity and angular velocity of
    clump c. The contact point p m is the middle of the overlap, n the unit normal
    towards c; the velocity of c's material there, v_c + omega_c x (p - x_c),
    is taken relative to w m/s, the other body's material velocity at p; s m
    is the tangential spring. mu_r is the rolling resistance and o rad/s the
    other body's angular velocity.
    Returns (f (3) N on c, its torque about x_c, (p - x_c) x f + T_r (3)
    N m, the updated spring (3) m, the elastic energy J, the rolling torque
    T_r (3) N m on c, the other body feeling -T_r), as 13 floats.
    """
    n0, n1, n2 = n
    c0, c1, c2 = c
    r0 = p[0] - x[0]
    r1 = p[1] - x[1]
    r2 = p[2] - x[2]
    u0 = v[0] + c1 * r2 - c2 * r1 - w[0]
    u1 = v[1] + c2 * r0 - c0 * r2 - w[1]
    u2 = v[2] + c0 * r1 - c1 * r0 - w[2]
    vn = u0 * n0 + u1 * n1 + u2 * n2
    fn, ft0, ft1, ft2, s0, s1, s2, en = hertz_mindlin_s(
        delta, vn, u0 - vn * n0, u1 - vn * n1, u2 - vn * n2, n0, n1, n2, s[0], s[1], s[2],
        R_star, m_star, E_star, G_star, beta, mu, dt)
    f0 = fn * n0 + ft0
    f1 = fn * n1 + ft1
    f2 = fn * n2 + ft2
    tr0 = tr1 = tr2 = 0.0
    if mu_r > 0.0:
        a0 = c0 - o[0]
        a1 = c1 - o[1]
        a2 = c2 - o[2]
        an = a0 * n0 + a1 * n1 + a2 * n2
        a0 -= an * n0
        a1 -= an * n1
        a2 -= an * n2
        am = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if am > 0.0:
            k = -mu_r * abs(fn) * R_star / am
            tr0 = k * a0
            tr1 = k * a1
            tr2 = k * a2
    return (f0, f1, f2, r1 * f2 - r2 * f1 + tr0, r2 * f0 - r0 * f2 + tr1,
            r0 * f1 - r1 * f0 + tr2, s0, s1, s2, en, tr0, tr1, tr2)


@pnjit
def pair_forces(pair_i, pair_j, shear, touching, s_pos, s_rad, s_clump, x, v, omega, mass,
                c_mat, E_star, G_star, beta, mu, mu_r, dt, p_out):
    """Sphere-sphere contacts of a pair list (spheres of different clumps),
    each pair on its own (threaded, no shared writes).

    pair_i, pair_j (np,) sphere indices; shear (np, 3) m springs and
    touching (np,) int8 flags (in/out: reset when a pair separates);
    s_pos (ns, 3) m world sphere centres, s_rad (ns,) m, s_clump (ns,);
    clump x, v, omega (nc, 3), mass (nc,) kg, c_mat (nc,) material ids;
    E_star, G_star, beta, mu, mu_r (nm, nm) pair tables; dt s. Out, per touching
    pair k, the row p_out[k] (10,): [0:3] N the force on clump i, [3:6] and
    [6:9] N m its moments about the centres of clumps i and j plus the rolling
    torque on i (clump j feels -[0:3] and -[6:9]), [9] J the elastic energy
    (rows of separated pairs are left as they were: the gather skips them). Returns (contacts, new
    contacts). m* and R* are the reduced clump masses and sphere radii; the
    contact point is the middle of the overlap, p = x_j + (r_j - delta/2) n.
    The per-pair work is written out in the loop: with some 20 arrays, a call
    per pair costs as much as the pair, and numba's IR inlining of such a
    function took minutes to compile.
    """
    n_contact = 0
    n_new = 0
    for kk in prange(len(pair_i)):
        k = np.uint64(kk)  # unsigned: no negative-index wrap on every access
        i = np.uint64(pair_i[k])
        j = np.uint64(pair_j[k])
        d0 = s_pos[i, 0] - s_pos[j, 0]
        d1 = s_pos[i, 1] - s_pos[j, 1]
        d2 = s_pos[i, 2] - s_pos[j, 2]
        dd = d0 * d0 + d1 * d1 + d2 * d2
        rr = s_rad[i] + s_rad[j]
        # apart by far more than round-off: no sqrt (and a spring is zero
        # whenever its pair is not touching, so nothing to reset)
        apart = dd > rr * rr * (1.0 + _APART_MARGIN)
        dist = 0.0
        delta = 0.0
        if not apart:
            dist = math.sqrt(dd)
            delta = rr - dist
            apart = delta <= 0.0 or dist == 0.0
        if apart:
            if touching[k] != 0:
                shear[k, 0] = 0.0
                shear[k, 1] = 0.0
                shear[k, 2] = 0.0
                touching[k] = 0
            continue
        n_contact += 1
        if touching[k] == 0:
            n_new += 1
            touching[k] = 1
        inv = 1.0 / dist
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        a = s_rad[j] - 0.5 * delta
        ci = np.uint64(s_clump[i])
        cj = np.uint64(s_clump[j])
        p0 = s_pos[j, 0] + a * n0
        p1 = s_pos[j, 1] + a * n1
        p2 = s_pos[j, 2] + a * n2
        rj0 = p0 - x[cj, 0]
        rj1 = p1 - x[cj, 1]
        rj2 = p2 - x[cj, 2]
        w0 = v[cj, 0] + omega[cj, 1] * rj2 - omega[cj, 2] * rj1
        w1 = v[cj, 1] + omega[cj, 2] * rj0 - omega[cj, 0] * rj2
        w2 = v[cj, 2] + omega[cj, 0] * rj1 - omega[cj, 1] * rj0
        mi = np.uint64(c_mat[ci])
        mj = np.uint64(c_mat[cj])
        R_star = s_rad[i] * s_rad[j] / (s_rad[i] + s_rad[j])
        m_star = mass[ci] * mass[cj] / (mass[ci] + mass[cj])
        f0, f1, f2, t0, t1, t2, s0, s1, s2, en, tr0, tr1, tr2 = contact_force(
            (p0, p1, p2), (n0, n1, n2), delta, (w0, w1, w2), (shear[k, 0], shear[k, 1],
                                                              shear[k, 2]),
            R_star, m_star, E_star[mi, mj], G_star[mi, mj], beta[mi, mj], mu[mi, mj], dt,
            (x[ci, 0], x[ci, 1], x[ci, 2]), (v[ci, 0], v[ci, 1], v[ci, 2]),
            (omega[ci, 0], omega[ci, 1], omega[ci, 2]), mu_r[mi, mj],
            (omega[cj, 0], omega[cj, 1], omega[cj, 2]))
        shear[k, 0] = s0
        shear[k, 1] = s1
        shear[k, 2] = s2
        p_out[k, 0] = f0
        p_out[k, 1] = f1
        p_out[k, 2] = f2
        p_out[k, 3] = t0
        p_out[k, 4] = t1
        p_out[k, 5] = t2
        # clump j feels minus this moment: -(r_j x f) - T_r
        p_out[k, 6] = rj1 * f2 - rj2 * f1 + tr0
        p_out[k, 7] = rj2 * f0 - rj0 * f2 + tr1
        p_out[k, 8] = rj0 * f1 - rj1 * f0 + tr2
        p_out[k, 9] = en
    return n_contact, n_new
