"""The hot loops of one forward-Euler VOF stage, compiled (numba) over plain arrays.

:class:`fedem.vof.advection.Advection` orchestrates a stage (the P1 average
of alpha and the ghost scatters stay there, in Python); these kernels do
the per-cell and per-facet arithmetic the docstrings of
:mod:`fedem.vof.advection` and :mod:`fedem.vof.sharpening` describe:

1. :func:`thinc_face_values` - upwind face values, replaced on facets whose
   upwind cell is an interface cell by the facet average of its THINC
   profile (normal from the P1 average's gradient, d_c by clipped Newton);
2. :func:`outflow_scales` - the per-cell scales of the outgoing sharpened
   face values that keep water and air leaving a cell within what it holds;
3. :func:`divergence_update` - the scaled face values, facet fluxes and the
   updated alpha.

Between 2 and 3 the scales of ghost cells are replaced by their owners'
(one scatter each) in parallel runs. The arithmetic is that of the numpy
code it replaced (same formulas, same fixed Newton count), so results
agree with it to round-off; looping instead of calling numpy per stage
removes the call overhead that made the VOF half of a step on small meshes.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit


@njit
def d_uniform(smin, smax, a, beta):  # pragma: no cover - compiled
    """Closed-form d of 1-D THINC (Xiao et al. 2005) for one cell of uniform
    cross-section spanning [smin, smax] along n (cell lengths): the Newton start
    (exact for boxes aligned with n). From (1/L) int_smin^smax H ds = a, L = smax - smin:
    d = -smax + [ln(expm1(2 beta L a)) - ln(-expm1(-2 beta L (1 - a)))] / (2 beta)."""
    L2b = 2.0 * beta * (smax - smin)
    x, y = L2b * a, L2b * (1.0 - a)
    lx = x + math.log(-math.expm1(-x))  # ln(expm1(x)) without overflow
    return -smax + (lx - math.log(-math.expm1(-y))) / (2.0 * beta)


@njit
def _cell_d(c, n, a, rv, bary, cell_w, beta, iterations, sv, s):  # pragma: no cover
    # d_c of the cell-average condition for unit normal n (gdim,): the 1-D start,
    # then `iterations` Newton steps clipped to one cell length (sharpening.solve_d)
    gdim, nv, nq = rv.shape[2], bary.shape[1], bary.shape[0]
    lo, hi = np.inf, -np.inf
    for j in range(nv):
        x = 0.0
        for k in range(gdim):
            x += rv[c, j, k] * n[k]
        sv[j] = x
        lo = min(lo, x)
        hi = max(hi, x)
    for q in range(nq):
        x = 0.0
        for j in range(nv):
            x += bary[q, j] * sv[j]
        s[q] = beta * x
    w = cell_w[c if cell_w.shape[0] > 1 else 0]
    D = beta * d_uniform(lo, hi, a, beta)  # work with D = beta d
    for _ in range(iterations):
        G, z2 = 0.5 - a, 0.0
        for q in range(nq):
            z = math.tanh(s[q] + D)
            G += 0.5 * w[q] * z
            z2 += 0.5 * w[q] * z * z
        step = G / max(0.5 - z2, 1e-300)  # dG/dD = sum_q w_q (1 - z_q^2) / 2
        D -= min(max(step, -beta), beta)
    return D / beta


@njit
def solve_d(cells, normal, a, rv, bary, cell_w, beta, iterations, out):  # pragma: no cover
    """d (m,) of the cell-average condition of cells (m,) with unit normals (m, gdim)
    and alpha a (m,); geometry as in :func:`thinc_face_values`."""
    sv, s = np.empty(bary.shape[1]), np.empty(bary.shape[0])
    for i in range(len(cells)):
        out[i] = _cell_d(cells[i], normal[i], a[i], rv, bary, cell_w, beta, iterations, sv, s)


@njit
def thinc_face_values(a, abar, FI, c0, c1, eps, beta, iterations, p1_dofs, grad_basis,
                      rv, bary, cell_w, h, rp, facet_w, af, rec, normal, d):  # pragma: no cover
    """Face values af (ni,) of the interior facets for cell values a (nc,).

    FI (ni,) facet fluxes (from c0 to c1 when > 0); abar the P1 average (dofs);
    p1_dofs (nc, nv), grad_basis (nc, nv, gdim): the P1 gradient per cell;
    rv (nc, nv, gdim) vertices and rp (ni, 2, nqf, gdim) facet Gauss points
    seen from cells c0 / c1, both relative to the cell centroid in cell lengths
    h (nc,); bary (nq, nv) the cell rule's points; cell_w (1 or nc, nq) and
    facet_w (1 or ni, nqf) its weights (one shared row, or one per cell/facet
    on axisymmetric meshes). Writes rec (nc,) = 1 on the reconstructed cells
    and their unit normal (nc, gdim) and d (nc,). Returns how many cells.
    """
    ni, nc = len(FI), len(a)
    gdim, nv = rv.shape[2], bary.shape[1]
    for c in range(nc):
        rec[c] = 0
    # interface cells that some facet's flux leaves
    for i in range(ni):
        u = c1[i] if FI[i] < 0.0 else c0[i]
        af[i] = a[u]
        if abs(a[u] - 0.5) < 0.5 - eps:
            rec[u] = 2  # wanted; 1 once its profile is solved
    count = 0
    sv, s = np.empty(nv), np.empty(bary.shape[0])
    g = np.empty(gdim)
    for c in range(nc):
        if rec[c] != 2:
            continue
        rec[c] = 0
        g[:] = 0.0
        for j in range(nv):
            v = abar[p1_dofs[c, j]]
            for k in range(gdim):
                g[k] += v * grad_basis[c, j, k]
        gn2 = 0.0
        for k in range(gdim):
            gn2 += g[k] * g[k]
        gn = math.sqrt(gn2)
        if not gn * h[c] > 1e-8:  # flat P1 average (isolated blob): the upwind value stays
            continue
        for k in range(gdim):
            normal[c, k] = g[k] / gn
        d[c] = _cell_d(c, normal[c], a[c], rv, bary, cell_w, beta, iterations, sv, s)
        rec[c] = 1
        count += 1
    nqf = rp.shape[2]
    for i in range(ni):
        back = FI[i] < 0.0
        u = c1[i] if back else c0[i]
        if rec[u] != 1:
            continue
        side = 1 if back else 0
        w = facet_w[i if facet_w.shape[0] > 1 else 0]
        val = 0.0
        for q in range(nqf):
            x = d[u]
            for k in range(gdim):
                x += rp[i, side, q, k] * normal[u, k]
            val += w[q] * 0.5 * (1.0 + math.tanh(beta * x))
        af[i] = val
    return count


@njit
def outflow_scales(a, F, c0, c1, cb, af, rec, volume, dt, n_owned, sw, sa):  # pragma: no cover
    """Scales sw, sa (nc,) of the outgoing face values of reconstructed cells (rec == 1)
    such that dt sum_out |F| a_f <= V a (water) and dt sum_out |F| (1 - a_f) <= V (1 - a)
    (air); outflow boundary facets count with the cell value. 1 elsewhere. Returns
    the number of owned cells with a scale below 1."""
    ni, nc = len(c0), len(a)
    W = np.zeros(nc)
    A = np.zeros(nc)
    for i in range(ni):
        u = c1[i] if F[i] < 0.0 else c0[i]
        if rec[u] == 1:
            q = abs(F[i])
            W[u] += q * af[i]
            A[u] += q * (1.0 - af[i])
    for j in range(len(cb)):
        c, fb = cb[j], F[ni + j]
        if rec[c] == 1 and fb > 0.0:
            W[c] += fb * a[c]
            A[c] += fb * (1.0 - a[c])
    limited = 0
    for c in range(nc):
        sw[c] = sa[c] = 1.0
        if rec[c] != 1:
            continue
        water, air = volume[c] * max(a[c], 0.0), volume[c] * max(1.0 - a[c], 0.0)
        wo, ao = dt * W[c], dt * A[c]
        if wo > water:
            sw[c] = water / wo
        if ao > air:
            sa[c] = air / ao
        if (sw[c] < 1.0 or sa[c] < 1.0) and c < n_owned:
            limited += 1
    return limited


@njit
def divergence_update(a, F, dt, c0, c1, cb, af, rec, sw, sa, ab, inv_V, n_owned,
                      out, flux):  # pragma: no cover
    """out = a - dt div(F a_f) / V with the face values af scaled by sw, sa on the
    facets of reconstructed upwind cells; boundary facets carry the cell value
    (outflow) or ab (inflow). Writes the facet water fluxes flux (nf,) (m^3/s;
    interior facets, then boundary ones, as F) and returns (inflow, outflow) water
    rates through this rank's owned boundary cells."""
    ni, nc = len(c0), len(a)
    net = np.zeros(nc)
    for i in range(ni):
        u = c1[i] if F[i] < 0.0 else c0[i]
        v = af[i]
        if rec[u] == 1:
            if sw[u] < 1.0:
                v *= sw[u]
            if sa[u] < 1.0:
                v = 1.0 - (1.0 - v) * sa[u]
        x = F[i] * v
        flux[i] = x
        net[c0[i]] += x
        net[c1[i]] -= x
    inflow, outflow = 0.0, 0.0
    for j in range(len(cb)):
        c, Fb = cb[j], F[ni + j]
        x = Fb * (a[c] if Fb > 0.0 else ab[j])
        flux[ni + j] = x
        net[c] += x
        if c < n_owned:
            if x < 0.0:
                inflow -= x
            elif x > 0.0:
                outflow += x
    for c in range(nc):
        out[c] = a[c] - (dt * net[c]) * inv_V[c]
    return inflow, outflow


def warm_up() -> None:
    """Call every kernel once on a two-triangle problem with the argument types of
    real ones: compiles them (cold cache) or loads them, before a time loop needs them."""
    a = np.array([0.3, 0.7])
    c0, c1, cb = np.array([0]), np.array([1]), np.array([0, 0, 1, 1])
    F = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    rv = np.array([[[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]]] * 2) / 3.0
    bary, w = np.full((1, 3), 1.0 / 3.0), np.ones((1, 1))
    rec, normal, d = np.zeros(2, dtype=np.int8), np.zeros((2, 2)), np.zeros(2)
    af, sw, sa, out = np.empty(1), np.empty(2), np.empty(2), np.empty(2)
    thinc_face_values(a, np.array([0.2, 0.5, 0.8]), F[:1], c0, c1, 1e-4, 2.5, 4,
                      np.array([[0, 1, 2], [0, 1, 2]]), rv.copy(), rv, bary, w, np.ones(2),
                      np.zeros((1, 2, 1, 2)), w, af, rec, normal, d)
    solve_d(np.array([0]), normal, a, rv, bary, w, 2.5, 4, out)
    outflow_scales(a, F, c0, c1, cb, af, rec, np.ones(2), 0.1, 2, sw, sa)
    divergence_update(a, F, 0.1, c0, c1, cb, af, rec, sw, sa, np.zeros(4), np.ones(2), 2,
                      out, np.empty(5))
