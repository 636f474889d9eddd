"""Hydrodynamic force and torque on each clump, from the penalty reaction.

The fluid inside a body is fictitious but obeys the same momentum equation
as the rest, with the penalty density f_s of :mod:`fedem.coupling.forcing`.
Integrating it over the body (beta-weighted) gives the surface traction of
the real fluid on the body (Uhlmann 2005; with the enclosed-fluid inertia
taken from the field itself as Kempe & Froehlich 2012 do, which keeps
bodies down to rho_p/rho_f ~ 0.3 stable where the rigid-body estimate
fails near 1.2):

    F = -int rho beta (u_s - u)/(kappa dt) dV + d/dt int rho beta u dV - (int rho beta dV) g
    T = -int r x f_s dV + d/dt int r x rho beta u dV - (int rho beta r dV) x g,
    r = x - x_c.

The last terms remove the weight of the fictitious fluid that the solver
carries inside the body: what remains is buoyancy, drag, lift and added
mass; the DEM adds the body's own weight. A body at rest in still water
feels -rho_w V g, its buoyancy (tested to the projection's volume error).
Each owned cell's integrals go to the clumps in it by their shares of its
beta (moments shifted to each clump's centre; a cell of one clump counts
whole for it, see fedem.coupling.forcing); the sums are reduced over MPI
ranks, so every rank holds the same forces for its replicated DEM.

The time derivative is the fluid's own BDF formula over the enclosed
momenta P^k = int rho beta^k u^k of the last steps,
(a0 P^n+1 + a1 P^n + a2 P^n-1)/dt, and u^n+1 is the end-of-step velocity
while f_s acted on the predictor u* (IPCS): summed, the predictor and the
correction are the discrete momentum balance with p^n+1, so F is the
discrete surface force, without the one-step mismatch a first difference
leaves against BDF2 (a body lagging by (a0 - 1) rho V dv/dt, an explicit
added mass that made a viscous-dominated sphere oscillate and blow up).
With the energy-stable inertia of fedem.fluid.coupled (two-phase flow,
``rho_n``) the formula is that scheme's BDF1,
(int beta^n+1 (rho^n+1 + rho^n)/2 u^n+1 - P^n)/dt.

Axisymmetric meshes: the integrals run over the revolution (2 pi int r dA)
and only the axial force is non-zero; planar meshes: per metre of depth,
as the disc's mass. Units SI: N and N m, world frame, torque about the
centre of mass.

Symmetry (``mirror``): a mesh that holds only a half or a quarter of a
mirror-symmetric flow (symmetry planes through the bodies' centres, free
slip on them) carries only that share of each body, so the sums above are
a half or a quarter. With ``mirror`` = the world axes normal to those
planes, every integral is completed by its mirror images before use: a
reflection across the plane normal to e_k flips the k-th component of a
vector (forces, momenta, first moments) and all but the k-th of a
pseudovector (torques, angular momenta), and masses double; so per plane
F_k = 0 and the others double, and with two planes all torques vanish. The
body is the whole body in the DEM (its full mass and inertia): this keeps
contacts, gravity, the virtual mass (the completed enclosed mass) and the
stability watch as in a full domain, where carrying a quarter body in the
DEM would have to scale each of them. The forces the planes cancel are
exactly zero, so a body released on them stays there. Measured
(tests/unit/test_coupling_symmetry.py, 6 cells per diameter): a sphere held in
still water feels 41.0934 N in the quarter tank, 41.0918 N in the full one,
rho g V = 41.0920 N; a floating one held at its draft in a quarter water/air
tank its weight to -6e-5.
"""

from __future__ import annotations

import math

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from .. import _dolfinx as dfx
from .. import diagnostics


class HydroForces:
    """Per-clump hydrodynamic force and torque from a Penalty and a fluid solver.

    penalty: the :class:`~fedem.coupling.forcing.Penalty` given to the fluid;
    fluid: IPCS or CoupledNS (reads rho, u, u_penalised, dt_c, the BDF
    coefficients a, g, wr).
    The constructor stores the enclosed momentum of the initial state and sets
    the force to the initial buoyancy (a body at rest in fluid at rest; the
    penalty and inertia parts need a step to be measured); call
    :meth:`compute` once after every fluid step. After it: ``force``,
    ``torque`` (nc, 3) and the parts ``penalty_force``, ``inertia_force``,
    ``buoyancy`` (nc, 3), N; ``enclosed_mass`` (nc,) int rho beta, kg (per metre
    planar), the mass of the fluid the solver carries inside each body.
    mirror: world axes (0 = x, 1 = y, 2 = z) normal to the symmetry planes
    the mesh is cut along (module docstring); every clump's centre must lie on
    them, i.e. on that boundary of the mesh. Not with axisymmetric meshes
    (they already revolve).
    """

    def __init__(self, penalty, fluid, mirror=()):
        self.penalty, self.fluid = penalty, fluid
        proj = penalty.projection
        self.projection = proj
        msh = proj.mesh
        self.comm = msh.comm
        self.gdim = g = msh.geometry.dim
        self.axisymmetric = penalty.axisymmetric
        self.nc = proj.clumps.n_clumps
        self.mirror = self._check_mirror(tuple(int(k) for k in mirror), msh, proj.clumps)
        rho, beta = fluid.rho, penalty.beta
        f = penalty.density(fluid.u_penalised, rho, fluid.dt_c, fluid.mu)
        q = rho * beta * fluid.u  # momentum density of the enclosed fluid
        # the weight the solver put on the enclosed fluid (two-phase: the water of the
        # outside level continued through the body, fedem.vof.two_phase)
        m = getattr(fluid, "rho_gravity", rho) * beta
        x = ufl.SpatialCoordinate(msh)
        r = x - penalty.centre
        comps = [f[i] for i in range(g)] + [q[i] for i in range(g)] + [m]
        if self.axisymmetric:
            self._n_rot = 0
        elif g == 2:
            self._n_rot = 1
            comps += [r[0] * f[1] - r[1] * f[0], r[0] * q[1] - r[1] * q[0],
                      m * r[0], m * r[1]]
        else:
            self._n_rot = 3
            rf, rm = ufl.cross(r, f), ufl.cross(r, q)
            comps += [rf[i] for i in range(3)] + [rm[i] for i in range(3)] + \
                     [m * r[i] for i in range(3)]
        # the energy-stable inertia of CoupledNS (rho_n given) is BDF1 in
        # [(rho^n+1 + rho^n)/2 u - rho^n u^n]/dt: its enclosed momentum at the new level
        self.energy = getattr(fluid, "rho_n", None) is not None
        if self.energy:
            q_half = 0.5 * (rho + fluid.rho_n) * beta * fluid.u
            comps += [q_half[i] for i in range(g)]
            if self._n_rot == 1:
                comps += [r[0] * q_half[1] - r[1] * q_half[0]]
            elif self._n_rot == 3:
                rh = ufl.cross(r, q_half)
                comps += [rh[i] for i in range(3)]
        comps += [rho * beta]  # the enclosed fluid's mass (its inertia; the virtual mass)
        self.n_comp = len(comps)
        W = dfx.function_space(msh, "DG", 0, (self.n_comp,))
        w = ufl.TestFunction(W)
        self._form = dfx.form(ufl.inner(ufl.as_vector(comps), w) * fluid.wr * ufl.dx)
        self._vec = fem.Function(W)
        self._block = dfx.cell_dofs(W)[:proj.n_owned, 0]
        self.penalty_force = np.zeros((self.nc, 3))
        self.inertia_force = np.zeros((self.nc, 3))
        _, mom, ang, _, first, mass = self._integrals()
        self._history = [(mom, ang), (mom, ang)]  # (P, L) at steps n and n-1
        self.buoyancy, g_torque = self._weight(first, mass)
        self.force = self.buoyancy.copy()
        self.torque = -g_torque

    def _check_mirror(self, mirror, msh, clumps) -> tuple:
        """The mirror axes, checked: distinct, in the mesh's dimensions, not
        axisymmetric, and each clump centre on the mesh's boundary plane normal to
        each (the symmetry plane through the body). Collective."""
        if not mirror:
            return ()
        if self.axisymmetric:
            raise ValueError("mirror: an axisymmetric mesh already holds the whole body")
        if len(set(mirror)) != len(mirror) or not all(0 <= k < self.gdim for k in mirror):
            raise ValueError(f"mirror axes must be distinct in 0..{self.gdim - 1}, "
                             f"got {mirror!r}")
        x = msh.geometry.x[:, :self.gdim]
        # buffer reductions (fedem.diagnostics): the pickled allreduce of arrays with MIN
        # raised on one rank and left the other waiting
        lo = diagnostics.global_min(self.comm, x.min(axis=0) if len(x)
                                    else np.full(self.gdim, np.inf))
        hi = diagnostics.global_max(self.comm, x.max(axis=0) if len(x)
                                    else np.full(self.gdim, -np.inf))
        tol = 1e-9 * float(np.max(hi - lo))
        for k in mirror:
            c = clumps.x[:, k]
            if not (np.all(np.abs(c - lo[k]) <= tol) or np.all(np.abs(c - hi[k]) <= tol)):
                raise ValueError(f"mirror: clump centres must lie on the mesh's boundary "
                                 f"plane x[{k}] = {lo[k]:g} or {hi[k]:g} (the symmetry "
                                 f"plane), got x[{k}] = {c.tolist()}")
        return mirror

    def _mirrored(self, a: np.ndarray, kind: str = "vector") -> np.ndarray:
        """a (nc, ...) completed by its images across the mirror planes: "vector"
        (nc, k <= 3, mesh axes = world axes), "pseudo" (nc, 3) or "scalar" (nc,)."""
        for k in self.mirror:
            if kind == "scalar":
                a = 2.0 * a
                continue
            image = a.copy()
            image[:, k] = -image[:, k]
            a = a + (-image if kind == "pseudo" else image)
        return a

    def _sums(self) -> np.ndarray:
        """(nc, n_comp) per-clump integrals over the owned cells of all ranks."""
        v = self._vec
        v.x.array[:] = 0.0
        dfx.fem_petsc.assemble_vector(dfx.petsc_vec(v), self._form)
        cells = v.x.array.reshape(-1, self.n_comp)[self._block]
        # each cell's integrals go to its clumps by their shares of its beta, the
        # moments shifted from the cell's centre c to each clump's: r_k = r + (c - x_k)
        pen, proj = self.penalty, self.projection
        pc, pk, w = proj.pair_cell, proj.pair_clump, pen.pair_weight
        part = w[:, None] * cells[pc]
        if self._n_rot:
            g, nr = self.gdim, self._n_rot
            d = (pen.centre.x.array.reshape(-1, g)[pen._block][pc]
                 - pen.world_to_mesh(proj.clumps.x[pk]))
            k = 2 * g + 1

            def moment(vec):
                if nr == 1:
                    return d[:, 0] * vec[:, 1] - d[:, 1] * vec[:, 0]
                return np.cross(d, vec)

            shift = np.zeros_like(part)
            f, q, m = part[:, :g], part[:, g:2 * g], part[:, 2 * g]
            shift[:, k:k + nr] = moment(f).reshape(-1, nr)
            shift[:, k + nr:k + 2 * nr] = moment(q).reshape(-1, nr)
            shift[:, k + 2 * nr:k + 2 * nr + g] = d * m[:, None]
            if self.energy:
                j = k + 2 * nr + g
                shift[:, j + g:j + g + nr] = moment(part[:, j:j + g]).reshape(-1, nr)
            part += shift
        out = np.zeros((self.nc, self.n_comp))
        np.add.at(out, pk, part)
        out = self.comm.allreduce(out, op=MPI.SUM)
        return 2.0 * math.pi * out if self.axisymmetric else out

    def _world(self, a: np.ndarray, rotational: bool = False) -> np.ndarray:
        """Mesh-frame components (nc, k) as world vectors (nc, 3)."""
        out = np.zeros((self.nc, 3))
        if self.axisymmetric:
            if not rotational:
                out[:, 2] = a[:, 1]
        elif self.gdim == 2:
            if rotational:
                out[:, 2] = a[:, 0]
            else:
                out[:, :2] = a
        else:
            out[:] = a
        return out

    def _integrals(self):
        """World-frame (int f_s, int rho beta u, int r x rho beta u, int r x f_s,
        int rho beta r (mesh frame), int rho beta) per clump."""
        s = self._sums()
        g, nr = self.gdim, self._n_rot
        pen = self._world(s[:, :g])
        mom = self._world(s[:, g:2 * g])
        mass = s[:, 2 * g]
        k = 2 * g + 1
        t_pen = self._world(s[:, k:k + nr], True)
        ang = self._world(s[:, k + nr:k + 2 * nr], True)
        nf = g if nr else 0  # first moments int rho beta r (for the weight's torque)
        first = s[:, k + 2 * nr:k + 2 * nr + nf]
        if self.energy:
            k += 2 * nr + nf
            self._half = (self._world(s[:, k:k + g]),
                          self._world(s[:, k + g:k + g + nr], True))
        self.enclosed_mass = s[:, -1].copy()
        if self.mirror:
            v, ps = (lambda a: self._mirrored(a)), (lambda a: self._mirrored(a, "pseudo"))
            pen, mom, first = v(pen), v(mom), v(first)
            ang, t_pen = ps(ang), ps(t_pen)
            mass = self._mirrored(mass, "scalar")
            self.enclosed_mass = self._mirrored(self.enclosed_mass, "scalar")
            if self.energy:
                self._half = (v(self._half[0]), ps(self._half[1]))
        return pen, mom, ang, t_pen, first, mass

    def _weight(self, first, mass):
        """Buoyancy (nc, 3) N and the torque (nc, 3) N m of the enclosed fluid's weight."""
        g_mesh = np.asarray(self.fluid.g.value, dtype=float)
        buoyancy = -mass[:, None] * self._world(g_mesh[None, :])[0][None, :]
        g_torque = np.zeros((self.nc, 3))
        if self._n_rot == 1:
            g_torque[:, 2] = first[:, 0] * g_mesh[1] - first[:, 1] * g_mesh[0]
        elif self._n_rot == 3:
            g_torque = np.cross(first, g_mesh[None, :])
        return buoyancy, g_torque

    def compute(self) -> tuple[np.ndarray, np.ndarray]:
        """Force and torque (nc, 3) N, N m on every clump after the fluid step just
        taken (dt = the fluid's dt). Collective."""
        dt = float(self.fluid.dt_c.value)
        pen, mom, ang, t_pen, first, mass = self._integrals()
        self.buoyancy, g_torque = self._weight(first, mass)
        (p1, l1), (p2, l2) = self._history
        if self.energy:  # BDF1 from the half-step density (see __init__)
            mom_new, ang_new = self._half
            rate = (mom_new - p1) / dt
            rate_ang = (ang_new - l1) / dt
        else:
            a0, a1, a2 = (float(c.value) for c in self.fluid.a)
            rate = (a0 * mom + a1 * p1 + a2 * p2) / dt
            rate_ang = (a0 * ang + a1 * l1 + a2 * l2) / dt
        self.penalty_force = -pen
        self.inertia_force = rate
        self.force = self.penalty_force + self.inertia_force + self.buoyancy
        if self._n_rot:
            self.torque = -t_pen + rate_ang - g_torque
        self._history = [(mom, ang), (p1, l1)]
        return self.force, self.torque
