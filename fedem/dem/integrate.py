"""Time integration of rigid clumps: velocity Verlet with a splitting rotor.

One step of size dt (kick-drift-kick):

    v     += dt/2 F/m,          L     += dt/2 T          (F = contacts + m g + F_ext)
    x     += dt v,              q, L_b <- free rotor over dt
    F, T  <- contacts at the new positions (velocities at the half step)
    v     += dt/2 F/m,          L     += dt/2 T

The free rotor is the symmetric splitting of the rigid-body kinetic energy
T = sum_k L_k^2 / (2 I_k) into its three principal parts (Dullweber,
Leimkuhler & McLachlan 1997, J. Chem. Phys. 107, 5840; the NO_SQUISH
scheme of Miller et al. 2002): rotations about the body axes 1, 2, 3, 2, 1
for dt/2, dt/2, dt, dt/2, dt/2. Each is an exact rotation, so the world
angular momentum is conserved to round-off and the energy error stays
bounded at O(dt^2) (symplectic, time-reversible). Isotropic bodies (spheres)
take the exact rotation about omega instead. The state carries omega in the
world frame; L_b = I R^T omega is formed when needed.

Each stage is one threaded loop whose items write disjoint outputs (clumps
for the kicks and the drift, pairs and spheres for the contact forces,
clumps again for the gather of the contact forces, which adds them in the
fixed order of a serial loop over pairs and then wall contacts), so the
state is bit-identical for any number of threads.

2-D planar mode: F_z = 0, T_x = T_y = 0, so v_z = 0 and omega = (0, 0, w)
for all time (with z a principal axis the rotor is then a rotation about z).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, pnjit, prange
from .contact import pair_forces
from .quaternion import cos_sin, quat_mul_s, quat_normalize_s, quat_rows
from .walls import place_walls, wall_forces


@njit
def _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I_k, k, h):
    """Exact free rotation about body axis k for time h: phi = h L_k / I_k;
    L_b turns by -phi about e_k, q <- q * (cos phi/2, sin phi/2 e_k).
    Returns the new (q0, q1, q2, q3, L0, L1, L2)."""
    Lk = L0 if k == 0 else (L1 if k == 1 else L2)
    phi = h * Lk / I_k
    ch, sh = cos_sin(0.5 * phi)
    c = 1.0 - 2.0 * sh * sh  # cos, sin of phi from those of phi/2
    s = 2.0 * sh * ch
    if k == 0:
        L1, L2 = c * L1 + s * L2, -s * L1 + c * L2
        r = quat_mul_s(q0, q1, q2, q3, ch, sh, 0.0, 0.0)
    elif k == 1:
        L2, L0 = c * L2 + s * L0, -s * L2 + c * L0
        r = quat_mul_s(q0, q1, q2, q3, ch, 0.0, sh, 0.0)
    else:
        L0, L1 = c * L0 + s * L1, -s * L0 + c * L1
        r = quat_mul_s(q0, q1, q2, q3, ch, 0.0, 0.0, sh)
    return r[0], r[1], r[2], r[3], L0, L1, L2


@pnjit
def clump_stage(v, omega, x, q, mass, inertia, force, torque, f_ext, t_ext, gravity, h, dt,
                planar, first, s_off, s_pos, s_pos0, disp2, do_kick, do_drift, do_place):
    """One threaded pass over the clumps, each doing in turn (those asked for):

    kick over h s: v += h (F + F_ext + m g)/m, omega += h R I^-1 R^T (T + T_ext)
    (h = dt/2 opening a step; dt when it also closes the previous one, whose
    forces are the same); drift over dt s: x += dt v, orientation and omega
    by the free rotor; place: world sphere centres s_pos = x_c + R(q_c)
    offset. Returns the largest squared sphere displacement since s_pos0
    (the last rebuild), m^2, if placing (disp2 (nc,) scratch), else 0.

    v, omega (nc, 3) m/s, rad/s world, x (nc, 3) m, q (nc, 4) (in/out);
    mass (nc,) kg; inertia (nc, 3) kg m^2 principal; force, f_ext (nc, 3) N;
    torque, t_ext (nc, 3) N m; gravity (3,) m/s^2; planar: drop F_z, T_x,
    T_y; first (nc + 1,) sphere ranges, s_off (ns, 3) m body offsets, s_pos,
    s_pos0 (ns, 3) m. One kernel with the per-clump work written out in its
    loop: numba's IR-level inlining of per-clump functions (their call
    overhead rivals their work) took minutes to compile, this takes seconds.
    """
    for cc in prange(x.shape[0]):
        c = np.uint64(cc)  # unsigned: no negative-index wrap on every access
        if do_kick:
            for a in range(3):
                v[c, a] += h * ((force[c, a] + f_ext[c, a]) / mass[c] + gravity[a])
            t0 = torque[c, 0] + t_ext[c, 0]
            t1 = torque[c, 1] + t_ext[c, 1]
            t2 = torque[c, 2] + t_ext[c, 2]
            I0 = inertia[c, 0]
            if planar:
                v[c, 2] = 0.0
                omega[c, 2] += h * t2 / inertia[c, 2]
            elif I0 == inertia[c, 1] and I0 == inertia[c, 2]:  # isotropic: R I^-1 R^T = 1/I
                omega[c, 0] += h * t0 / I0
                omega[c, 1] += h * t1 / I0
                omega[c, 2] += h * t2 / I0
            else:
                R00, R01, R02, R10, R11, R12, R20, R21, R22 = quat_rows(q[c, 0], q[c, 1],
                                                                        q[c, 2], q[c, 3])
                b0 = (R00 * t0 + R10 * t1 + R20 * t2) / inertia[c, 0]
                b1 = (R01 * t0 + R11 * t1 + R21 * t2) / inertia[c, 1]
                b2 = (R02 * t0 + R12 * t1 + R22 * t2) / inertia[c, 2]
                omega[c, 0] += h * (R00 * b0 + R01 * b1 + R02 * b2)
                omega[c, 1] += h * (R10 * b0 + R11 * b1 + R12 * b2)
                omega[c, 2] += h * (R20 * b0 + R21 * b1 + R22 * b2)
        if do_drift:
            for a in range(3):
                x[c, a] += dt * v[c, a]
            I0 = inertia[c, 0]
            I1 = inertia[c, 1]
            I2 = inertia[c, 2]
            w0 = omega[c, 0]
            w1 = omega[c, 1]
            w2 = omega[c, 2]
            q0 = q[c, 0]
            q1 = q[c, 1]
            q2 = q[c, 2]
            q3 = q[c, 3]
            if I0 == I1 and I1 == I2:  # isotropic: exact rotation about omega
                wn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                if wn > 0.0:
                    ch, sh = cos_sin(0.5 * wn * dt)
                    sw = sh / wn
                    r = quat_mul_s(ch, sw * w0, sw * w1, sw * w2, q0, q1, q2, q3)
                    q[c, 0], q[c, 1], q[c, 2], q[c, 3] = quat_normalize_s(r[0], r[1], r[2],
                                                                          r[3])
            else:
                R00, R01, R02, R10, R11, R12, R20, R21, R22 = quat_rows(q0, q1, q2, q3)
                L0 = I0 * (R00 * w0 + R10 * w1 + R20 * w2)
                L1 = I1 * (R01 * w0 + R11 * w1 + R21 * w2)
                L2 = I2 * (R02 * w0 + R12 * w1 + R22 * w2)
                # the symmetric splitting 1, 2, 3, 2, 1 (module docstring)
                q0, q1, q2, q3, L0, L1, L2 = _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I0,
                                                               0, 0.5 * dt)
                q0, q1, q2, q3, L0, L1, L2 = _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I1,
                                                               1, 0.5 * dt)
                q0, q1, q2, q3, L0, L1, L2 = _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I2,
                                                               2, dt)
                q0, q1, q2, q3, L0, L1, L2 = _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I1,
                                                               1, 0.5 * dt)
                q0, q1, q2, q3, L0, L1, L2 = _rotate_body_axis(q0, q1, q2, q3, L0, L1, L2, I0,
                                                               0, 0.5 * dt)
                q0, q1, q2, q3 = quat_normalize_s(q0, q1, q2, q3)
                q[c, 0] = q0
                q[c, 1] = q1
                q[c, 2] = q2
                q[c, 3] = q3
                R00, R01, R02, R10, R11, R12, R20, R21, R22 = quat_rows(q0, q1, q2, q3)
                omega[c, 0] = R00 * L0 / I0 + R01 * L1 / I1 + R02 * L2 / I2
                omega[c, 1] = R10 * L0 / I0 + R11 * L1 / I1 + R12 * L2 / I2
                omega[c, 2] = R20 * L0 / I0 + R21 * L1 / I1 + R22 * L2 / I2
        if do_place:
            if first[c + 1] - first[c] == 1 and s_off[first[c], 0] == 0.0 \
                    and s_off[first[c], 1] == 0.0 and s_off[first[c], 2] == 0.0:
                s = np.uint64(first[c])  # a sphere at its centre of mass: x + R 0 = x exactly
                e = 0.0
                for a in range(3):
                    s_pos[s, a] = x[c, a]
                    e += (x[c, a] - s_pos0[s, a]) ** 2
                disp2[c] = e
            else:
                R00, R01, R02, R10, R11, R12, R20, R21, R22 = quat_rows(q[c, 0], q[c, 1],
                                                                        q[c, 2], q[c, 3])
                dm = 0.0
                for ss in range(first[c], first[c + 1]):
                    s = np.uint64(ss)
                    o0 = s_off[s, 0]
                    o1 = s_off[s, 1]
                    o2 = s_off[s, 2]
                    p0 = x[c, 0] + R00 * o0 + R01 * o1 + R02 * o2
                    p1 = x[c, 1] + R10 * o0 + R11 * o1 + R12 * o2
                    p2 = x[c, 2] + R20 * o0 + R21 * o1 + R22 * o2
                    s_pos[s, 0] = p0
                    s_pos[s, 1] = p1
                    s_pos[s, 2] = p2
                    e = 0.0
                    e += (p0 - s_pos0[s, 0]) ** 2
                    e += (p1 - s_pos0[s, 1]) ** 2
                    e += (p2 - s_pos0[s, 2]) ** 2
                    dm = max(dm, e)
                disp2[c] = dm
    d2 = 0.0
    if do_place:
        for c in range(x.shape[0]):
            d2 = max(d2, disp2[c])
    return d2


@pnjit
def gather(first, cp_start, cp_entry, p_touch, p_out, w_count, w_f, w_t, force, torque):
    """Contact force and torque of every clump (nc, 3), N and N m (overwritten),
    from the per-pair and per-wall-slot results, added in the order of a
    serial loop over pairs, then over spheres and their wall slots."""
    for cc in prange(force.shape[0]):
        c = np.uint64(cc)  # unsigned: no negative-index wrap on every access
        f0 = f1 = f2 = 0.0
        t0 = t1 = t2 = 0.0
        for e in range(cp_start[c], cp_start[c + 1]):
            ke = cp_entry[e]
            if ke >= 0:
                k = np.uint64(ke)
                if p_touch[k]:
                    f0 += p_out[k, 0]
                    f1 += p_out[k, 1]
                    f2 += p_out[k, 2]
                    t0 += p_out[k, 3]
                    t1 += p_out[k, 4]
                    t2 += p_out[k, 5]
            else:
                k = np.uint64(-ke - 1)
                if p_touch[k]:
                    f0 -= p_out[k, 0]
                    f1 -= p_out[k, 1]
                    f2 -= p_out[k, 2]
                    t0 -= p_out[k, 6]
                    t1 -= p_out[k, 7]
                    t2 -= p_out[k, 8]
        for ss in range(first[c], first[c + 1]):
            s = np.uint64(ss)
            for m in range(w_count[s]):
                f0 += w_f[s, m, 0]
                f1 += w_f[s, m, 1]
                f2 += w_f[s, m, 2]
                t0 += w_t[s, m, 0]
                t1 += w_t[s, m, 1]
                t2 += w_t[s, m, 2]
        force[c, 0] = f0
        force[c, 1] = f1
        force[c, 2] = f2
        torque[c, 0] = t0
        torque[c, 1] = t1
        torque[c, 2] = t2


@njit
def pair_scatter(pair_i, pair_j, touching, s_clump, p_out, force, torque):
    """Force, torque (nc, 3) N, N m overwritten with the sums of the rows of
    :func:`pair_forces` over the touching pairs, added to both clumps of a
    pair as they come, in pair order: the serial counterpart of the threaded
    gather, which adds the same numbers in the same order."""
    force[:] = 0.0
    torque[:] = 0.0
    for k in range(np.uint64(len(pair_i))):  # unsigned indices
        if not touching[k]:
            continue
        ci = np.uint64(s_clump[pair_i[k]])
        cj = np.uint64(s_clump[pair_j[k]])
        for a in range(3):
            force[ci, a] += p_out[k, a]
            torque[ci, a] += p_out[k, 3 + a]
            force[cj, a] -= p_out[k, a]
            torque[cj, a] -= p_out[k, 6 + a]


@njit
def wall_scatter(s_clump, w_count, w_f, w_t, force, torque):
    """Add the wall-slot forces and moments to their clumps, sphere by sphere
    and slot by slot (the gather's order): force, torque (nc, 3) N, N m."""
    for s in range(w_count.shape[0]):
        if w_count[s] == 0:
            continue
        c = np.uint64(s_clump[s])
        for m in range(w_count[s]):
            force[c, 0] += w_f[s, m, 0]
            force[c, 1] += w_f[s, m, 1]
            force[c, 2] += w_f[s, m, 2]
            torque[c, 0] += w_t[s, m, 0]
            torque[c, 1] += w_t[s, m, 1]
            torque[c, 2] += w_t[s, m, 2]


@njit
def contact_forces(x, v, omega, mass, c_mat, first, s_pos, s_rad, s_clump,
                   pair_i, pair_j, p_shear, p_touch, p_out, cp_start, cp_entry,
                   vert, faces, plane, f_mat, f_grp, g_kin, wc_start, wc_face, w_count, w_key,
                   w_n, w_shear, w_f, w_t, w_en, E_star, G_star, beta, mu, mu_r, dt, force,
                   torque, stats, serial):
    """Contact force and torque of every clump (nc, 3), N and N m (overwritten).

    Every pair and every sphere's wall contacts are evaluated on their own
    (:func:`~fedem.dem.contact.pair_forces`, wall_forces); with serial (the
    caller runs on one numba thread) the results are then added to their
    clumps as they come (pair_scatter, wall_scatter), on more threads each
    clump gathers its share (:func:`gather`). Both add the same numbers in
    the same order, so the bits do not depend on the thread count. dt (s)
    advances the tangential springs (0 re-evaluates without doing so).
    stats (8,) out: [0] sphere-sphere contacts, [1] wall contacts, [3] +=
    contacts that started, [4] wall-slot overflow.
    """
    n_p, new_p = pair_forces(pair_i, pair_j, p_shear, p_touch, s_pos, s_rad, s_clump, x, v,
                             omega, mass, c_mat, E_star, G_star, beta, mu, mu_r, dt, p_out)
    n_w, new_w, over = wall_forces(s_pos, s_rad, s_clump, x, v, omega, mass, c_mat, vert,
                                   faces, plane, f_mat, f_grp, g_kin, wc_start, wc_face,
                                   w_count, w_key, w_n, w_shear, E_star, G_star, beta, mu, mu_r,
                                   dt, w_f, w_t, w_en)
    if serial:
        pair_scatter(pair_i, pair_j, p_touch, s_clump, p_out, force, torque)
        wall_scatter(s_clump, w_count, w_f, w_t, force, torque)
    else:
        gather(first, cp_start, cp_entry, p_touch, p_out, w_count, w_f, w_t, force, torque)
    stats[0] = n_p
    stats[1] = n_w
    stats[3] += new_p + new_w
    stats[4] = over


@njit
def elastic_energy(p_touch, p_out, w_count, w_en):
    """Elastic normal energy of all contacts, J (pairs in order, then walls)."""
    e_p = 0.0
    for k in range(p_touch.shape[0]):
        if p_touch[k]:
            e_p += p_out[k, 9]
    e_w = 0.0
    for s in range(w_count.shape[0]):
        for m in range(w_count[s]):
            e_w += w_en[s, m]
    return e_p + e_w


@njit
def advance(n_steps, resume, dt, gravity, planar, half_skin,
            x, q, v, omega, mass, inertia, c_mat, first, f_ext, t_ext, force, torque,
            s_off, s_rad, s_clump, s_pos, s_pos0, disp2,
            pair_i, pair_j, p_shear, p_touch, p_out, cp_start, cp_entry,
            vert, faces, plane, f_mat, wc_start, wc_face, w_count, w_key, w_n, w_shear,
            w_f, w_t, w_en, E_star, G_star, beta, mu, mu_r, stats, serial,
            f_grp, g_kin, m_d, m_q, m_kin, centre0, vert_ref, v_grp, m_faces, vert0):
    """Up to n_steps velocity-Verlet steps of dt (s) with the current lists.

    The closing half-kick of a step is merged into the opening one of the
    next (v += dt a instead of twice dt/2 a: the same to round-off); the
    velocities are synchronised again when the call returns at the end of a
    step. Stops in the middle of a step when a sphere or a moving wall vertex has
    moved more than half_skin (m) since the last rebuild (the caller
    rebuilds and calls again with resume=True, which finishes that step
    first), or when the wall slots overflow. Returns the number of
    completed steps. force/torque must hold the contact forces of the
    current state; serial: one numba thread (see :func:`contact_forces`).
    Moving walls (G = centre0.shape[0] groups, none if 0): step k takes the
    poses m_d[k] (G, 3) m, m_q[k] (G, 4) and the kinematics m_kin[k] (G, 9)
    (velocity, angular velocity, reference point) into g_kin, and places
    the vertices (:func:`~fedem.dem.walls.place_walls`; vert_ref, v_grp,
    m_faces, vert0 the positions at the last rebuild).
    """
    h2 = half_skin * half_skin
    moving = centre0.shape[0] > 0
    # np.bool_: plain booleans; the constants True and False would be numba literals,
    # and each combination of literals another compile of clump_stage
    yes, no = np.bool_(True), np.bool_(False)
    for k in range(n_steps):
        if not (resume and k == 0):
            # the closing half-kick of step k-1 and the opening one of step k
            # take the same forces: one pass over the clumps does both
            h = 0.5 * dt if k == 0 else dt
            d2 = clump_stage(v, omega, x, q, mass, inertia, force, torque, f_ext, t_ext,
                             gravity, h, dt, planar, first, s_off, s_pos, s_pos0, disp2, yes, yes,
                             yes)
            if moving:
                g_kin[:, :] = m_kin[k]
                d2 = max(d2, place_walls(m_d[k], m_q[k], centre0, vert_ref, v_grp, vert, faces,
                                         m_faces, plane, vert0))
            if d2 > h2:
                return k
        contact_forces(x, v, omega, mass, c_mat, first, s_pos, s_rad, s_clump, pair_i, pair_j,
                       p_shear, p_touch, p_out, cp_start, cp_entry, vert, faces,
                       plane, f_mat, f_grp, g_kin, wc_start, wc_face, w_count, w_key, w_n,
                       w_shear, w_f, w_t, w_en, E_star, G_star, beta, mu, mu_r, dt, force,
                       torque, stats, serial)
        if stats[4] != 0 or k == n_steps - 1:
            clump_stage(v, omega, x, q, mass, inertia, force, torque, f_ext, t_ext, gravity,
                        0.5 * dt, dt, planar, first, s_off, s_pos, s_pos0, disp2, yes, no, no)
            return k + 1
    return n_steps
