"""Unit quaternions q = (w, x, y, z) for clump orientation (body -> world).

Conventions: ``rotate(q, v)`` maps a body-frame vector to the world frame,
``v_world = R(q) v_body``; products compose as ``R(a * b) = R(a) R(b)``.
Kernels are scalar-sized (one quaternion), plain ``njit`` functions that
the hot loops call (numba IR inlining was dropped: it tripled the compile
time); the ``*_s`` forms take and return plain floats, so those loops
allocate nothing.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit


@njit
def quat_mul(a, b):
    """Hamilton product a * b of two quaternions (4,) -> (4,)."""
    r = np.empty(4)
    r[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    r[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    r[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    r[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    return r


@njit
def quat_matrix(q):
    """Rotation matrix R (3, 3) of a unit quaternion q (4,): v_world = R v_body."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


@njit
def quat_mul_s(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a * b of two quaternions as scalars -> 4 floats."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit
def quat_rows(w, x, y, z):
    """Rotation matrix of a unit quaternion as 9 floats, row by row
    (R00, R01, R02, R10, ..., R22): v_world = R v_body."""
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


#: below this |a| the series of cos_sin are exact to round-off (next term ~ a^10/10!)
_SERIES_MAX = 1e-2


@njit
def cos_sin(a):
    """(cos a, sin a) for an angle a (rad). The turns of one DEM step are
    tiny (|a| ~ omega dt << 1): there the Taylor series to a^8 are exact to
    round-off (the first neglected term is below 1e-26) and cost a few
    multiplications instead of two libm calls."""
    if abs(a) >= _SERIES_MAX:
        return math.cos(a), math.sin(a)
    a2 = a * a
    c = 1.0 - a2 * (1.0 / 2.0 - a2 * (1.0 / 24.0 - a2 * (1.0 / 720.0 - a2 * (1.0 / 40320.0))))
    s = a * (1.0 - a2 * (1.0 / 6.0 - a2 * (1.0 / 120.0 - a2 * (1.0 / 5040.0
                                                            - a2 * (1.0 / 362880.0)))))
    return c, s


@njit
def quat_normalize_s(q0, q1, q2, q3):
    """q / |q| of a quaternion as scalars -> 4 floats."""
    s = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return q0 * s, q1 * s, q2 * s, q3 * s


@njit
def quat_normalize(q):
    """q / |q| in place; returns q."""
    s = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for k in range(4):
        q[k] *= s
    return q


def quat_from_matrix(R) -> np.ndarray:
    """Unit quaternion (w >= 0) of a proper rotation matrix R (3, 3) (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def quat_axis_angle(axis, angle: float) -> np.ndarray:
    """Quaternion of a rotation by `angle` (rad) about `axis` (3,)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(0.5 * angle)], math.sin(0.5 * angle) * a])
