"""The gravity potential of the free surface: gravity as an interfacial force.

With p = P + rho_a g.x + (rho - rho_a)(g.x - phi), where phi is any continuous
field equal to the gravity potential g.x on the interface, the momentum
balance of a sharp interface is unchanged,

    -grad p + rho g = -grad P + (rho - rho_a) grad phi - (g.x - phi) grad rho,

because grad rho lives on the interface, where g.x - phi = 0. Dropping that
last term leaves the body force (rho - rho_a) grad phi and a reduced pressure
P that is continuous (and uniform in still water). This is the "reduced
gravity" of Basilisk (Popinet, reduced.h) and of the ghost-fluid treatment of
gravity (Kang, Fedkiw & Liu 2000): gravity acts through the jump
[rho] g.x_interface instead of through the DG0 density in the volume.

Why: a DG0 density of a level surface that cuts cells (not on facets) is not a
function of height alone, so rho g is not the gradient of any continuous
pressure and the P2/P1 pair cannot balance it; still water then accelerates
at ~g in the interface cells and blows up (h = 0.04, t ~ 0.13 s). With the
interfacial form the balance needs only phi = const on a level surface, which
this module delivers exactly.

phi (P1) is the smoothest field fitting the interface data,

    min  int |grad phi|^2 dx + sum_K gamma / h_K^2 int_K (phi - phi_K(x))^2 dx,

over data cells K, with phi_K(x) = c_K + g_t,K . x the local interface
potential extended along the interface (constant along its normal n, g_t the
tangential gravity g - (g.n) n: the closest-point extension, so a water body's
int grad phi = the surface integral of g.x n keeps its weight). Cells with
eps < alpha < 1 - eps use the PLIC cut of their fraction along n = -grad abar
(abar the P1 vertex average of alpha); within SNAP[0] of the vertical the
normal is snapped to it, so a level surface gets, in every cut cell, the
height at which a level cut leaves the fractions alpha, 1 - alpha (exact) and
g_t = 0. Cells of a sharp facet interface (alpha >= 1 - eps against <= eps)
use those facets. A level surface thus gives phi = g.x_level exactly. Without
any data cell phi = g.x (the body force rho g).

gamma is scaled in mixed cells by the confidence min(1, alpha (1 - alpha) /
(0.1 x 0.9)): a cell with alpha ~ 1e-5 (water the advection smeared into the
air) has an unreliable normal and cut, and at full weight it entered and left
the data as it crossed eps, so phi jumped from step to step. In a standing
wave (tank 0.8 x 0.4 m, amplitude 5 mm, h = 12.5 mm) that drove the interface
layer at 2.5 m/s^2 from the first steps (0.06 m/s at t = 0.021 s against
0.004 m/s in the bulk and in linear theory); confidence-weighted, 0.011 m/s,
the same as with phi frozen at its initial fit.

Axisymmetric meshes: alpha is a fraction of the revolved volume, so the PLIC
cut that leaves it is the r-weighted one (:func:`revolved_level_heights`;
a level surface gets its exact height again). The fit itself stays the planar
one (unweighted dx): phi only has to be smooth and equal the data, and on a
level surface its minimiser phi = const is the same for any weight.

Limits (measured, fedem.vof.two_phase): in the a/h = 8 dam break the thin
residual water (alpha ~ 1e-3-1e-2) left where the column stood drives the air
next to it unstable at T ~ 1.2, which rho g in the volume does not; hence
TwoPhase keeps rho g as the default and this as gravity_form="interface".
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import _dolfinx as dfx
from ..linear import make_ksp
from .faces import Faces, P1Average

EPS = 1e-6  # alpha within EPS of 0 or 1 counts as pure
GAMMA = 10.0  # fitting weight gamma of the data cells (the Laplacian has weight 1)
# mixed cells count with the confidence min(1, alpha (1 - alpha) / (A_FULL (1 - A_FULL)))
A_FULL = 0.1
SNAP = (10.0, 25.0)  # degrees: interface normals this close to the vertical count as level
PETSC_DEFAULT = {"ksp_type": "cg", "ksp_rtol": 1e-12, "ksp_atol": 1e-30, "pc_type": "hypre",
                 "pc_hypre_type": "boomeramg", "ksp_norm_type": "unpreconditioned",
                 "ksp_max_it": 500, "ksp_initial_guess_nonzero": True}


def level_heights(s: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Water level (m) per simplex: the height l at which the part of the cell
    below l is the fraction alpha of its volume.

    s (n, d+1): vertex heights (m) along -g; alpha (n,) in [0, 1]. Triangles in
    closed form; tetrahedra by bisection on the exact (piecewise cubic) volume."""
    s = np.sort(s, axis=1)
    a = np.clip(alpha, 0.0, 1.0)
    if s.shape[1] == 3:
        s0, s1, s2 = s.T
        span = np.maximum(s2 - s0, 1e-300)
        a1 = (s1 - s0) / span  # fraction below the middle vertex
        low = s0 + np.sqrt(a * span * (s1 - s0))
        high = s2 - np.sqrt((1.0 - a) * span * (s2 - s1))
        return np.where(a <= a1, low, high)
    # tetrahedra: distinct heights (a 1e-7 relative tilt) for the divided differences
    span = np.maximum(s[:, 3] - s[:, 0], 1e-300)
    s = s + 1e-7 * span[:, None] * np.arange(4.0)[None, :]
    lo, hi = s[:, 0].copy(), s[:, 3].copy()
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = _tet_fraction(s, mid) < a
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def fraction_below(s: np.ndarray, level) -> np.ndarray:
    """Exact volume fraction (n,) of simplices with vertex heights s (n, d+1) (m)
    below the height `level` (m, scalar or (n,)): the inverse of level_heights."""
    s = np.sort(s, axis=1)
    lv = np.broadcast_to(np.asarray(level, dtype=float), (len(s),))
    if s.shape[1] == 3:
        s0, s1, s2 = s.T
        span = np.maximum(s2 - s0, 1e-300)
        with np.errstate(invalid="ignore", divide="ignore"):  # flat cells: masked below
            low = (np.clip(lv, s0, s1) - s0) ** 2 / np.maximum(span * (s1 - s0), 1e-300)
            high = 1.0 - (s2 - np.clip(lv, s1, s2)) ** 2 / np.maximum(span * (s2 - s1), 1e-300)
        out = np.where(lv <= s1, low, high)
        return np.where(lv <= s0, 0.0, np.where(lv >= s2, 1.0, out))
    span = np.maximum(s[:, 3] - s[:, 0], 1e-300)
    st = s + 1e-7 * span[:, None] * np.arange(4.0)[None, :]
    # flat cells (all four heights equal: phi = g.x where no cell holds interface
    # data) divide 0 by 0 there; they are masked below, as for triangles
    with np.errstate(invalid="ignore", divide="ignore"):
        out = _tet_fraction(st, np.clip(lv, st[:, 0], st[:, 3]))
    return np.where(lv <= s[:, 0], 0.0, np.where(lv >= s[:, 3], 1.0, out))


def revolved_fraction_below(v: np.ndarray, s: np.ndarray, level) -> np.ndarray:
    """Exact fraction (n,) of the revolved volume int_K r dA of triangles below a level.

    v (n, 3, 2): vertices (r, z) (m); s (n, 3): their heights along the cut's
    direction (m); level (m, scalar or (n,)). The part below the level is the
    corner triangle at the lowest vertex (or all but the one at the highest),
    whose int r dA is its area times its vertices' mean r (Pappus)."""
    order = np.argsort(s, axis=1)
    s = np.take_along_axis(s, order, axis=1)
    r = np.take_along_axis(v[:, :, 0], order, axis=1)
    lv = np.clip(np.broadcast_to(np.asarray(level, dtype=float), (len(s),)), s[:, 0], s[:, 2])
    s0, s1, s2 = s.T
    r0, r1, r2 = r.T
    rsum = np.maximum(r0 + r1 + r2, 1e-300)
    # corner at the lowest vertex: edge fractions t1 (to vertex 1), t2 (to vertex 2);
    # clipped to [0, 1], which they are in the branch that uses them
    t1 = np.minimum((lv - s0) / np.maximum(s1 - s0, 1e-300), 1.0)
    t2 = np.minimum((lv - s0) / np.maximum(s2 - s0, 1e-300), 1.0)
    low = t1 * t2 * (3.0 * r0 + t1 * (r1 - r0) + t2 * (r2 - r0)) / rsum
    # corner at the highest vertex
    u1 = np.minimum((s2 - lv) / np.maximum(s2 - s1, 1e-300), 1.0)
    u0 = np.minimum((s2 - lv) / np.maximum(s2 - s0, 1e-300), 1.0)
    high = 1.0 - u1 * u0 * (3.0 * r2 + u1 * (r1 - r2) + u0 * (r0 - r2)) / rsum
    return np.clip(np.where(lv <= s1, low, high), 0.0, 1.0)


def revolved_level_heights(v: np.ndarray, s: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """The level (m) at which the part of each triangle below it is the fraction alpha
    of its revolved volume: the inverse of :func:`revolved_fraction_below` (same
    arguments), by bisection (monotone; 60 halvings of the height span)."""
    a = np.clip(alpha, 0.0, 1.0)
    lo, hi = s.min(axis=1), s.max(axis=1)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = revolved_fraction_below(v, s, mid) < a
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _tet_fraction(s: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Volume fraction of tetrahedra (sorted distinct vertex heights s (n, 4)) below
    `level`: sum_i (l - s_i)_+^3 / prod_{j != i} (s_j - s_i), from the side with
    fewer vertices past the level (the divided differences stay well conditioned)."""
    out = np.empty(len(level))
    lower = level <= 0.5 * (s[:, 1] + s[:, 2])
    for sel, sign in ((lower, 1.0), (~lower, -1.0)):
        ss, ll = s[sel], level[sel]
        acc = np.zeros(len(ll))
        for i in range(4):
            d = np.maximum(sign * (ll - ss[:, i]), 0.0) ** 3
            den = np.ones(len(ll))
            for j in range(4):
                if j != i:
                    den *= sign * (ss[:, j] - ss[:, i])
            acc += d / den
        out[sel] = acc if sign > 0 else 1.0 - acc
    return np.clip(out, 0.0, 1.0)


class InterfacePotential:
    """phi (P1, m^2/s^2): the gravity potential of the interface, extended smoothly
    (see the module docstring). ``update(alpha)`` refits it to DG0 values alpha
    (the local cells of ``faces``, owned first). gravity (gdim,) m/s^2."""

    _count = 0

    def __init__(self, domain, faces: Faces, gravity, petsc: dict | None = None):
        msh = domain.mesh
        self.faces = faces
        self.comm = msh.comm
        g = np.asarray(gravity, dtype=float)
        self.g = g
        self._up = -g / np.linalg.norm(g)
        self._avg = P1Average(msh, faces)
        self._h = faces.planar_volume ** (1.0 / faces.gdim)  # a length also when revolved
        V1 = dfx.function_space(msh, "Lagrange", 1)
        V0 = dfx.function_space(msh, "DG", 0)
        self.phi = fem.Function(V1, name="phi")
        self._w = fem.Function(V0)  # gamma / h^2 on data cells, else 0
        self._target = fem.Function(V0)  # c of the target c + g_t.x
        self._g_t = fem.Function(dfx.function_space(msh, "DG", 0, (faces.gdim,)))
        x = ufl.SpatialCoordinate(msh)
        self._gx = fem.Function(V1)
        self._gx.interpolate(lambda x: np.einsum("i,ij->j", g, x[: len(g)]))
        p, q = ufl.TrialFunction(V1), ufl.TestFunction(V1)
        dx = ufl.dx(domain=msh)
        self._a = dfx.form((ufl.inner(ufl.grad(p), ufl.grad(q)) + self._w * p * q) * dx)
        self._L = dfx.form(self._w * (self._target + ufl.dot(self._g_t, x)) * q * dx)
        self.A = dfx.fem_petsc.create_matrix(self._a)
        self.b = dfx.fem_petsc.create_vector(self._L)
        InterfacePotential._count += 1
        self.ksp = make_ksp(self.comm, self.A, f"fedem_phi{InterfacePotential._count}_",
                            {**PETSC_DEFAULT, **(petsc or {})})
        self.phi.x.array[:] = self._gx.x.array
        self.data_cells = 0
        self._p1 = None  # (cell P1 dofs, dof coordinates), built by water_fraction

    def _cell_targets(self, a: np.ndarray, cells: np.ndarray):
        """The local interface potential of the mixed `cells` as a linear field
        c + g_t.x (c (m,) m^2/s^2, g_t (m, gdim) m/s^2): g.x at the centre of the plane
        cut with the cell's fraction (PLIC) along the normal n = -grad abar (abar the
        P1 vertex average), extended along the plane with the tangential gravity
        g_t = g - (g.n) n (constant along the normal: the closest-point extension, so
        a droplet keeps its weight). Within SNAP[0] of the vertical the normal is
        snapped to it (a level surface: g_t = 0 and its exact level), blended
        linearly up to SNAP[1]."""
        v = self.faces.vertices[cells]
        am = a[cells]
        grad = self._avg.gradient(self._avg.values(a), cells)
        n = -grad
        norm = np.linalg.norm(n, axis=1)
        flat = norm <= 1e-12 / self._h[cells]
        n = np.where(flat[:, None], self._up[None, :], n / np.maximum(norm, 1e-300)[:, None])
        cos = n @ self._up
        theta = np.degrees(np.arccos(np.clip(np.abs(cos), 0.0, 1.0)))
        w = np.clip((SNAP[1] - theta) / (SNAP[1] - SNAP[0]), 0.0, 1.0)
        snapped = np.where(cos[:, None] >= 0.0, self._up[None, :], -self._up[None, :])
        rev = self.faces.axisymmetric
        x_n = self._cut_centre(v, n, am, rev)
        x_s = self._cut_centre(v, snapped, am, rev)
        phi_c = w * (x_s @ self.g) + (1.0 - w) * (x_n @ self.g)
        g_t = (1.0 - w)[:, None] * (self.g[None, :] - (n @ self.g)[:, None] * n)
        return phi_c - np.einsum("md,md->m", g_t, x_n), g_t

    @staticmethod
    def _cut_centre(v: np.ndarray, n: np.ndarray, a: np.ndarray,
                    revolved: bool = False) -> np.ndarray:
        """Mean of the edge crossings (m) of the plane n.x = l that leaves the fraction a
        of each simplex v (m, d+1, gdim) on the side n.x < l (of its revolved volume
        if `revolved`)."""
        s = np.einsum("mkd,md->mk", v, n)
        level = revolved_level_heights(v, s, a) if revolved else level_heights(s, a)
        acc = np.zeros((len(v), v.shape[2]))
        cnt = np.zeros(len(v))
        k = v.shape[1]
        for i in range(k):
            for j in range(i + 1, k):
                di, dj = s[:, i] - level, s[:, j] - level
                cross = di * dj < 0.0
                t = np.where(cross, di / np.where(cross, di - dj, 1.0), 0.0)
                acc += cross[:, None] * (v[:, i] + t[:, None] * (v[:, j] - v[:, i]))
                cnt += cross
        centre = v.mean(axis=1)
        return np.where(cnt[:, None] > 0, acc / np.maximum(cnt, 1)[:, None], centre)

    def water_fraction(self, cells: np.ndarray) -> np.ndarray:
        """Fraction (m,) of each local cell in `cells` on the water side of the fitted
        interface, where g.x > phi (below it), exact for the P1 phi (revolved on
        axisymmetric meshes): the water a cell would hold if the free surface outside
        continued through it (fedem.vof.two_phase fills bodies with it)."""
        if self._p1 is None:
            V1 = self.phi.function_space
            self._p1 = (dfx.cell_dofs(V1)[: self.faces.n_cells].astype(np.int64),
                        V1.tabulate_dof_coordinates()[:, : self.faces.gdim])
        dofs, X = self._p1
        d = dofs[cells]
        s = self.phi.x.array[d] - self._gx.x.array[d]  # < 0 on the water side
        if self.faces.axisymmetric:
            return revolved_fraction_below(X[d], s, 0.0)
        return fraction_below(s, 0.0)

    def update(self, alpha: np.ndarray, weight: np.ndarray | None = None) -> None:
        """Refit phi to the cell values alpha (nc,); `weight` (nc,) in [0, 1] scales
        each cell's data (fedem.vof.two_phase: 0 inside bodies, whose fictitious
        water moves with them). Collective."""
        f = self.faces
        no, ni = f.n_owned, f.n_interior
        a = alpha
        mixed = (a > EPS) & (a < 1.0 - EPS)
        nc, gd = len(a), f.gdim
        c, g_t = np.zeros(nc), np.zeros((nc, gd))
        c[mixed], g_t[mixed] = self._cell_targets(a, np.flatnonzero(mixed))
        c0, c1 = f.cells[:ni, 0], f.cells[:ni, 1]
        a0, a1 = a[c0], a[c1]
        sharp = ((a0 >= 1.0 - EPS) & (a1 <= EPS)) | ((a1 >= 1.0 - EPS) & (a0 <= EPS))
        cnt = np.bincount(c0[sharp], minlength=nc) + np.bincount(c1[sharp], minlength=nc)
        facet_data = (cnt > 0) & ~mixed
        nf = f.normal[:ni][sharp]
        xf = f.points[:ni][sharp].mean(axis=1)
        gtf = self.g[None, :] - (nf @ self.g)[:, None] * nf  # along the facet
        cf = xf @ self.g - np.einsum("md,md->m", gtf, xf)
        k = np.maximum(cnt[facet_data], 1)

        def mean_over(vals):
            tot = (np.bincount(c0[sharp], vals, minlength=nc)
                   + np.bincount(c1[sharp], vals, minlength=nc))
            return tot[facet_data] / k

        c[facet_data] = mean_over(cf)
        for d in range(gd):
            g_t[facet_data, d] = mean_over(gtf[:, d])
        data = mixed | facet_data
        n_data = self.comm.allreduce(int(np.count_nonzero(data[:no])), op=MPI.SUM)
        self.data_cells = n_data
        if n_data == 0:  # no interface: phi = g.x, the body force rho g
            self.phi.x.array[:] = self._gx.x.array
            return
        # a nearly empty or full cell's cut (and normal) is unreliable, and with full
        # weight phi jumps as cells cross EPS: weight its data by how mixed it is
        conf = np.where(mixed, np.minimum(1.0, a * (1.0 - a) / (A_FULL * (1.0 - A_FULL))), 1.0)
        if weight is not None:
            conf = conf * weight
        w = np.where(data, GAMMA / self._h**2 * conf, 0.0)
        if self.comm.allreduce(float(w[:no].sum()), op=MPI.SUM) == 0.0:
            self.phi.x.array[:] = self._gx.x.array  # all data weighted out (inside bodies)
            return
        self._w.x.array[f.dof[:no]] = w[:no]
        self._target.x.array[f.dof[:no]] = c[:no]
        G = self._g_t.x.array.reshape(-1, gd)
        G[f.dof[:no]] = g_t[:no]
        for fn in (self._w, self._target, self._g_t):
            fn.x.scatter_forward()
        A = self.A
        A.zeroEntries()
        dfx.fem_petsc.assemble_matrix(A, self._a, [])
        A.assemble()
        b = self.b
        with b.localForm() as loc:
            loc.set(0)
        dfx.fem_petsc.assemble_vector(b, self._L)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        self.ksp.solve(b, dfx.petsc_vec(self.phi))
        if self.ksp.getConvergedReason() < 0:
            raise RuntimeError(f"interface potential: the solve failed "
                               f"(PETSc reason {self.ksp.getConvergedReason()})")
        self.phi.x.scatter_forward()
