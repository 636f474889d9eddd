"""Monolithic (fully coupled) Navier-Stokes on P2/P1 Taylor-Hood: the two-phase solver.

One step t^n -> t^n+1 solves velocity and pressure together (convection
linearised about the last velocity), with rho, mu fields (e.g. the water/air
mixture of the VOF), and div u = 0. Two inertia forms:

- constant or slowly varying density (default): variable-step BDF2,
      rho (a0 u + a1 u^n + a2 u^n-1)/dt + rho (u_e . grad) u + (rho/2) div(u_e) u,
  u_e = (1+w) u^n - w u^n-1 (as in fedem.fluid.ipcs);
- energy-stable variable density (``rho_n`` given, the previous step's density), BDF1:
      rho^n (u - u^n)/dt + (rho^n+1 - rho^n)/(2 dt) u
        + (rho^n+1/2) [((u^n . grad) u) . v - ((u^n . grad) v) . u]
  (Guermond & Quartapelle 2000). Tested with v = u the first two terms
  telescope rho |u|^2/2 from step to step and the skew-symmetric convection
  vanishes for any density, jumps of a DG0 density included, whereas the
  BDF2/Temam form leaves [rho] (u.n) |u|^2/2 on every facet where the density
  jumps. It is stable where the default is not (no-slip walls in the dam
  break) but its second term brakes every newly wetted cell; the front then
  lags by ~20 % (see fedem.vof.two_phase);
- consistent (``rho_n`` and ``mass_flux`` given): the same BDF1 form with the
  skew-symmetric convection carried by m, the VOF's own mass flux in RT1
  (fedem.vof.mass_flux), instead of rho u^n. As div m = -(rho^n+1 - rho^n)/dt
  cell by cell, the brake (rho^n+1 - rho^n)/(2 dt) u cancels (div m)/2 u
  exactly and the form is rho^n (u - u^n)/dt + (m . grad) u: momentum moves
  with the water the VOF moves. Energy-stable like the energy form, without
  its lag: the Martin & Moyce dam break at ratio 1000 holds to CFL 2 at a/h =
  24 (the BDF2 default stops at 0.5), with no-slip walls, and without grad-div.

The grad-div term ``grad_div`` * rho h^2/dt (div u, div v) is consistent (zero
for a divergence-free field) and makes the P2 velocity nearly divergence-free
cell by cell, so the face fluxes that move the VOF need only a small
correction (dam break, a/h = 12: the raw cell divergence defect falls from
~0.5 to 2e-3 of the flux with c = 1). Without it the BDF2 form blows up in the
dam break at T = t sqrt(2g/a) ~ 0.6 (velocity x3 a step whatever dt); with
c = 0.1 on free-slip walls it runs through and follows the experiment.

Why monolithic and not the IPCS splitting: with a density jump the
variable-coefficient projection is only approximate and its pressure comes
from accumulated increments; the saddle-point solve has neither problem. The
linear system is factorised by MUMPS every step (reassembled: rho, mu, u^n
change), with no splitting error, affordable in 2-D. With ``reuse_lu`` = N
an earlier step's factorisation preconditions GMRES instead and is renewed
after a step that needed more than N iterations: the matrix changes little
from step to step, so a stale LU leaves a few iterations (each a pair of
triangular solves) where a new one costs a factorisation. It pays where the
matrix changes slowly: the 3-D floating sphere, whose 42k-dof LU costs ~20 s.
Not in the landslide: grains and the surface move through cells every step,
a one-step-old LU needed 20-60 iterations, slower than the 0.38 s new LU of
its 44k dofs (2-D factorisations are cheap). A step whose GMRES fails
with a stale LU is solved again with a new one. ``refactor()`` forces a new
LU on the next step (fedem.simulation calls it at every checkpoint, so that a
restarted run, whose first LU is new, continues bit for bit).

3-D: ``linear="block"`` solves with FGMRES on a block-triangular (lower Schur)
preconditioner instead of an LU: the velocity block by block Jacobi with ILU(0),
the Schur complement by BoomerAMG on its "selfp" approximation
B diag(A)^-1 B^T. At these time steps the velocity block is dominated by the
mass rho/dt (and the penalty rho beta/dt inside bodies, the grad-div term of the
same order), so diag(A)^-1 carries the 1/rho of both phases into the pressure
Laplacian: the variable-density pressure Poisson of a projection method, built
from the matrix itself. Measured (rtol 1e-10 of |b| / 1e-8, the default):
17k dofs, the 3-D clump drop as the clump enters the water: 38 / 30
iterations, 0.6 s against MUMPS' 3.4 s, the whole quick run 28 s against
132 s with the trajectory to 3e-9; 267k dofs, the 3-D landslide site: 59 / 49
iterations, ~7 s, where MUMPS would not fit the step budget at all. The
iterations grow mildly with the mesh (x1.5 for 16x the unknowns). Zero
initial guess: the answer depends on A and b only, so a restart continues bit
for bit. A solve that fails in 150 iterations is tried again with ASM and
ILU(1) blocks on the velocity (BLOCK_ROBUST; the 3-D landslide's grains
entering the water stalled ILU(0) at 1e-3 of |b|, ILU(1) converged in 17
iterations), then, up to LU_FALLBACK_MAX unknowns, with an LU; above, the
step fails (SolverDivergedError: the run stops with its last checkpoint).

The default, ``linear="auto"``, takes the block solve in 3-D and, in 2-D, from
AUTO_BLOCK_MIN unknowns. Measured on the 2-D dam breaks (MUMPS on OpenBLAS),
whole runs: the obstacle case at 3k unknowns took the same time either way;
Martin & Moyce at 23k took 1.6x less with the block solve (14 s against 22 s),
at 91k 1.9x less (93 s against 177 s), the front position the same to 4e-9.
Below the threshold an LU is as fast and exact.

Boundary conditions: NoSlip, FreeSlip on axis-aligned planes (normal
component fixed), VelocityInlet (its value at t^n+1 each step; water/air
scenes with an inlet, fedem.scene), Outlet and OpenTop as the natural traction
sigma n = -p_bc n (so an open top is at ambient pressure, for inflow and
outflow alike). Backflow: with v = u the convection term leaves
(rho/2) (u.n) |u|^2 on open boundaries, an energy source where air flows
in (u.n < 0); unchecked it grew an air velocity at the open top of the
obstacle dam break by a fixed factor per step however small dt (t = 0.41 s).
``backflow`` = beta adds -beta rho min(u.n, 0) u.v there (Bazilevs et al.
2009; Moghadam et al. 2011); beta = 1/2 cancels the inflow's kinetic energy
exactly and leaves outflow untouched, the energy balance of the total-pressure
inflow condition that fluid.OpenTop states (p + rho |u|^2/2 = p_bc where fluid
enters). With the energy-stable inertia the kinetic energy then cannot grow
through open boundaries (tests/unit/test_coupled_ns.py; without the term a
shear flow through them blows up), and the obstacle case runs to t = 1 s.

Gravity: rho g in the volume, or with ``gravity_potential`` = (phi, rho_ref)
as the interfacial force (rho - rho_ref) grad phi on the reduced pressure
(fedem.vof.potential): a level surface through cells is then at rest
exactly, where rho g of a DG0 density is not a gradient of any P1 pressure.

Axisymmetric mode as in IPCS (r-weighted forms, hoop terms).
Without open boundaries one pressure dof is pinned and p shifted so that its
minimum is 0.
"""

from __future__ import annotations

import time

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import _dolfinx as dfx
from .. import diagnostics
from ..linear import make_ksp
from . import bcs as bcmod
from .ipcs import IPCS, SolverDivergedError, StepInfo, TimeStepping

LU_OPTIONS = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
# GMRES on an earlier step's LU (reuse_lu): rtol 1e-10 of the preconditioned residual,
# i.e. of the error in the solution once the LU is a fair inverse
REUSE_OPTIONS = {"ksp_type": "gmres", "ksp_rtol": 1e-10, "ksp_atol": 0.0, "ksp_max_it": 200,
                 "ksp_gmres_restart": 200, "pc_type": "lu",
                 "pc_factor_mat_solver_type": "mumps"}
# linear="block" (module docstring): rtol 1e-8 of |b| from a zero guess (1e-10: 20 % more
# iterations; the VOF fluxes are made conservative whatever the solve leaves)
BLOCK_OPTIONS = {"ksp_type": "fgmres", "ksp_rtol": 1e-8, "ksp_atol": 0.0, "ksp_max_it": 150,
                 "ksp_gmres_restart": 100, "pc_fieldsplit_type": "schur",
                 "pc_fieldsplit_schur_fact_type": "lower",
                 "pc_fieldsplit_schur_precondition": "selfp",
                 "fieldsplit_u_ksp_type": "preonly", "fieldsplit_u_pc_type": "bjacobi",
                 "fieldsplit_p_ksp_type": "preonly", "fieldsplit_p_pc_type": "hypre",
                 "fieldsplit_p_pc_hypre_type": "boomeramg"}
# the second try of a failed block solve: ASM with ILU(1) blocks on the velocity (the
# 3-D landslide's grains entering the water stalled ILU(0) at 1e-3 of |b| in 300
# iterations; this converged in 17, at about 2.5x ILU(0)'s cost a solve where both do)
BLOCK_ROBUST = {"ksp_max_it": 500, "fieldsplit_u_pc_type": "asm",
                "fieldsplit_u_sub_pc_type": "ilu", "fieldsplit_u_sub_pc_factor_levels": 1}
LINEAR = ("auto", "lu", "block")
# linear="auto": the block solve from this many unknowns (and always in 3-D), an LU below
# (module docstring)
AUTO_BLOCK_MIN = 10_000


def resolve_linear(linear: str, gdim: int, reuse_lu: int, unknowns: int | None = None) -> str:
    """linear="auto" resolved: "lu" whenever reuse_lu keeps an LU, else "block" in 3-D
    and from AUTO_BLOCK_MIN global unknowns, "lu" below; "auto" again while the
    unknowns are not known yet (a 2-D scene before its mesh). Other values pass."""
    if linear != "auto":
        return linear
    if reuse_lu:
        return "lu"
    if gdim == 3:
        return "block"
    if unknowns is None:
        return "auto"
    return "block" if unknowns >= AUTO_BLOCK_MIN else "lu"
# the largest system (unknowns) a failed block solve is redone by an LU: the 3-D landslide
# site's 267k took > 10 min and 5 GB a rank in MUMPS; above it the run stops instead
LU_FALLBACK_MAX = 100_000


class CoupledNS:
    """Monolithic Taylor-Hood Navier-Stokes (see the module docstring).

    domain: fedem.mesh.Domain; conditions: fedem.fluid boundary conditions;
    rho (kg/m^3), mu (Pa s): floats or UFL coefficients; gravity (gdim,) m/s^2;
    time_stepping: TimeStepping; petsc: options of the linear solve (default LU);
    rho_n: a Function holding the previous step's density: switches to the
    energy-stable BDF1 inertia for variable density (see the module docstring);
    mass_flux: with rho_n, an RT1 Function m (kg/(m^2 s)) whose divergence is
    -(rho - rho_n)/dt cell by cell (fedem.vof.mass_flux): the energy-stable form then
    convects with m instead of rho u^n (the "consistent" inertia, module docstring);
    grad_div: c of the grad-div term c rho h^2/dt (div u, div v) (0 = off);
    penalty: implicit forcing with ``term(u, v, rho, dt, mu)`` (as in IPCS), acting on u;
    rho_gravity: the density of the gravity term if not rho (kg/m^3; a coefficient);
    gravity_potential: (phi, rho_ref), a P1 Function phi (m^2/s^2) equal to g.x on
    the interface and rho_ref (kg/m^3, the light phase): gravity enters as the force
    (rho - rho_ref) grad phi and the unknown is the reduced pressure
    P = p - rho_ref g.x - (rho - rho_ref)(g.x - phi) (``p_reduced``; ``p`` stays the
    physical pressure), see fedem.vof.potential;
    reuse_lu: GMRES iterations up to which an earlier step's LU stays the
    preconditioner (0: a new factorisation every step, direct), see the module docstring;
    linear: "lu" (MUMPS), "block" (FGMRES on a Schur-complement block preconditioner)
    or "auto" (default: block in 3-D and from AUTO_BLOCK_MIN unknowns, unless reuse_lu
    keeps an LU; an LU below; module docstring).
    Exposes the same state and step interface as IPCS (u, p, t, step, next_dt, cfl).
    """

    _count = 0
    # the CFL and time-step rule and the axisymmetric operators are IPCS's
    cfl = IPCS.cfl
    cell_rates = IPCS.cell_rates
    next_dt = IPCS.next_dt
    _cell_data = IPCS._cell_data
    div = IPCS.div
    strain_inner = IPCS.strain_inner
    _assemble_rhs = IPCS._assemble_rhs
    _solve = IPCS._solve
    _converged = IPCS._converged
    flux = IPCS.flux
    divergence_l2 = IPCS.divergence_l2
    n_dofs = IPCS.n_dofs
    set_initial = IPCS.set_initial
    _shift_levels = IPCS._shift_levels
    _finish_step = IPCS._finish_step

    def __init__(self, domain, conditions, *, rho=1.0, mu=1e-3, gravity=None,
                 time_stepping: TimeStepping | None = None, petsc=None, degree=2,
                 rho_n=None, grad_div: float = 0.0, penalty=None, gravity_potential=None,
                 backflow: float = 0.5, rho_gravity=None, reuse_lu: int = 0,
                 linear: str = "auto", mass_flux=None):
        msh = domain.mesh
        if mass_flux is not None and rho_n is None:
            raise ValueError("mass_flux (the consistent inertia) needs rho_n")
        self.mass_flux = mass_flux  # RT1 Function: momentum moves with the VOF's mass
        if int(reuse_lu) != reuse_lu or reuse_lu < 0:
            raise ValueError(f"reuse_lu must be an integer >= 0, got {reuse_lu!r}")
        if linear not in LINEAR:
            raise ValueError(f"linear must be one of {LINEAR}, got {linear!r}")
        if linear == "block" and reuse_lu:
            raise ValueError("reuse_lu keeps an LU: it does not combine with linear='block'")
        self.linear = linear  # "auto" is resolved in _solver, once the unknowns are known
        self.krylov_its = 0  # linear="block": iterations of the last solve
        self.reuse_lu = int(reuse_lu)
        self.lu_count = 0  # factorisations so far (reuse_lu: how often the LU was renewed)
        self.backflow = float(backflow)
        self.potential = gravity_potential  # (phi, rho_ref): gravity as an interfacial force
        self.penalty = penalty
        self.domain, self.msh, self.comm = domain, msh, msh.comm
        gdim = msh.geometry.dim
        self.gdim = gdim
        self.ts = time_stepping or TimeStepping(dt=1e-3)
        self.axisymmetric = bool(domain.axisymmetric)
        self.W = W = dfx.taylor_hood_space(msh, degree)
        self.V, self._vmap = W.sub(0).collapse()
        self.Q, self._qmap = W.sub(1).collapse()
        V, Q = self.V, self.Q

        def const(v):
            return fem.Constant(msh, PETSc.ScalarType(v))

        self.rho = const(rho) if isinstance(rho, (int, float)) else rho
        self.rho_n = rho_n  # the density of the previous step: energy-stable BDF1 form
        # the density gravity acts on (fedem.vof.two_phase: the outside level's water
        # inside bodies); rho by default
        self.rho_gravity = self.rho if rho_gravity is None else rho_gravity
        if grad_div < 0.0:
            raise ValueError(f"grad_div must be >= 0, got {grad_div!r}")
        self.grad_div = float(grad_div)
        self.mu = const(mu) if isinstance(mu, (int, float)) else mu
        g = np.zeros(gdim) if gravity is None else np.asarray(gravity, dtype=float)
        self.g = fem.Constant(msh, PETSc.ScalarType(tuple(g)))
        self.u = fem.Function(V, name="u")
        self.u_n, self.u_nm1 = fem.Function(V), fem.Function(V)
        self.u_penalised = self.u  # the velocity the penalty forcing acts on
        self.p = fem.Function(Q, name="p")
        self.p_n = fem.Function(Q)
        self.w = fem.Function(W)
        self.t, self.step_count = 0.0, 0
        self.dt_c = const(self.ts.dt or self.ts.dt_min)
        self.a = [const(1.0), const(-1.0), const(0.0)]
        self.w_c = const(0.0)
        self.dt_prev = None
        self.last_cfl = 0.0
        x = ufl.SpatialCoordinate(msh)
        self.r = x[0] if self.axisymmetric else None
        self.wr = self.r if self.axisymmetric else 1
        self.dx = ufl.dx(domain=msh)
        self._conditions(domain, conditions)
        self._forms()
        self._solver(petsc)
        self._cell_data()

    def _conditions(self, domain, conditions):
        """Dirichlet conditions on the velocity block; open boundaries as tractions.
        Also what hydrostatic_pressure needs (p_facets, p_dofs, p_target, nullspace)."""
        W, V, Q = self.W, self.V, self.Q
        msh = self.msh
        tdim = msh.topology.dim
        msh.topology.create_connectivity(tdim - 1, tdim)
        self.bcs, self.open, p_facets, updates = [], [], [], []
        for c in conditions:
            facets = domain.facets(c.tag)
            if isinstance(c, bcmod.NoSlip):
                dofs = fem.locate_dofs_topological((W.sub(0), V), tdim - 1, facets)
                self.bcs.append(fem.dirichletbc(fem.Function(V), dofs, W.sub(0)))
            elif isinstance(c, bcmod.FreeSlip):
                axis = bcmod._axis_of(Q, facets, self.comm)
                if axis is None:
                    raise NotImplementedError(
                        f"coupled solver: free slip on {c.tag!r} needs an axis-aligned plane")
                Wi = W.sub(0).sub(axis)
                Vi, _ = Wi.collapse()
                dofs = fem.locate_dofs_topological((Wi, Vi), tdim - 1, facets)
                self.bcs.append(fem.dirichletbc(fem.Function(Vi), dofs, Wi))
            elif isinstance(c, bcmod.VelocityInlet):
                g, update = bcmod.inlet_function(V, c, facets)
                updates.append(update)
                dofs = fem.locate_dofs_topological((W.sub(0), V), tdim - 1, facets)
                self.bcs.append(fem.dirichletbc(g, dofs, W.sub(0)))
            elif isinstance(c, (bcmod.Outlet, bcmod.OpenTop)):
                self.open.append((domain.facet_id(c.tag), float(c.p)))
                p_facets.append((fem.locate_dofs_topological(Q, tdim - 1, facets), c))
            else:
                raise NotImplementedError(f"coupled solver: {type(c).__name__} on {c.tag!r} "
                                          "is not supported yet (use IPCS)")
        self.built = bcmod.Built([], updates, p_facets,
                                 ufl.Measure("ds", domain=msh, subdomain_data=domain.facet_tags))
        self.p_target = fem.Function(Q)
        self.p_dofs = (np.unique(np.concatenate([d for d, _ in p_facets])) if p_facets
                       else np.zeros(0, dtype=np.int32))
        for d, c in p_facets:
            self.p_target.x.array[d] = c.p
        closed = self.comm.allreduce(len(self.p_dofs), op=MPI.SUM) == 0
        self.nullspace = PETSc.NullSpace().create(constant=True, comm=self.comm) \
            if closed else None
        self.closed = closed
        if closed:
            self.bcs.append(self._pressure_pin())

    def _pressure_pin(self):
        """p = 0 at one pressure dof (the highest owned one, lowest rank on ties): fixes
        the constant of a closed domain (shifted afterwards so that min p = 0)."""
        Q, W = self.Q, self.W
        n_owned = Q.dofmap.index_map.size_local
        xq = Q.tabulate_dof_coordinates()[:n_owned, : self.gdim]
        j = int(np.argmax(xq[:, -1])) if n_owned else -1
        best = xq[j, -1] if n_owned else -np.inf
        top = self.comm.allreduce(best, op=MPI.MAX)
        rank = self.comm.allreduce(self.comm.rank if best == top else self.comm.size,
                                   op=MPI.MIN)
        pick = [j] if self.comm.rank == rank else []
        dofs = [np.array([self._qmap[i] for i in pick], dtype=np.int32),
                np.array(pick, dtype=np.int32)]
        return fem.dirichletbc(fem.Function(Q), dofs, W.sub(1))

    def _forms(self):
        W = self.W
        u, p = ufl.TrialFunctions(W)
        v, q = ufl.TestFunctions(W)
        rho, mu, dt, wr, dx = self.rho, self.mu, self.dt_c, self.wr, self.dx
        a0, a1, a2 = self.a
        w = self.w_c
        u_e = (1 + w) * self.u_n - w * self.u_nm1
        n = ufl.FacetNormal(self.msh)
        if self.rho_n is None:
            inertia = (rho / dt * ufl.dot(a0 * u + a1 * self.u_n + a2 * self.u_nm1, v)
                       + rho * ufl.dot(ufl.grad(u) * u_e, v)
                       + 0.5 * rho * self.div(u_e) * ufl.dot(u, v))
        else:
            # energy-stable for any density field (Guermond & Quartapelle 2000), BDF1:
            # rho^n (u - u^n)/dt + (rho^n+1 - rho^n)/(2 dt) u telescopes the kinetic energy
            # rho |u|^2/2, and the skew-symmetric convection is energy-neutral for any
            # weight, including the jumps of a DG0 density (the non-conservative
            # rho (u.grad)u + rho/2 div(u) u leaves [rho] (u.n) |u|^2/2 on every facet)
            rn = self.rho_n
            inertia = (rn / dt * ufl.dot(u - self.u_n, v)
                       + 0.5 * (rho - rn) / dt * ufl.dot(u, v))
            if self.mass_flux is None:
                inertia += 0.5 * rho * (ufl.dot(ufl.grad(u) * self.u_n, v)
                                        - ufl.dot(ufl.grad(v) * self.u_n, u))
            else:  # the consistent inertia: the mass flux of the VOF
                m = self.mass_flux
                inertia += 0.5 * (ufl.dot(ufl.grad(u) * m, v) - ufl.dot(ufl.grad(v) * m, u))
        hc = ufl.CellDiameter(self.msh)
        x = ufl.SpatialCoordinate(self.msh)
        gx = ufl.dot(self.g, x)
        rho_g = self.rho_gravity
        if self.potential is None:
            body = rho_g * self.g
        else:
            phi, rho_ref = self.potential
            body = (rho_g - rho_ref) * ufl.grad(phi)
        F = (inertia
             + self.grad_div * rho * hc**2 / dt * self.div(u) * self.div(v)
             + mu * self.strain_inner(u, v)
             - p * self.div(v) - q * self.div(u)
             - ufl.dot(body, v)) * wr * dx
        if self.penalty is not None:
            F += self.penalty.term(u, v, rho, dt, mu) * wr * dx
        ds = self.built.ds
        u_adv = self.u_n if self.rho_n is not None else u_e
        for tid, _ in self.open:
            if self.rho_n is not None:  # the boundary part of the skew form
                if self.mass_flux is None:
                    F += 0.5 * rho * ufl.dot(self.u_n, n) * ufl.dot(u, v) * wr * ds(tid)
                else:
                    F += 0.5 * ufl.dot(self.mass_flux, n) * ufl.dot(u, v) * wr * ds(tid)
            # backflow: the convection lets inflow bring rho (u.n)|u|^2/2 of kinetic energy
            # in through a traction boundary; cancel it where u.n < 0 (see the docstring)
            if self.backflow:
                un_in = 0.5 * (ufl.dot(u_adv, n) - abs(ufl.dot(u_adv, n)))
                F -= self.backflow * rho * un_in * ufl.dot(u, v) * wr * ds(tid)
        for tid, p_bc in self.open:
            if self.potential is not None:  # the reduced pressure of p = p_bc
                P_bc = p_bc - rho_ref * gx - (rho_g - rho_ref) * (gx - phi)
                F += P_bc * ufl.dot(v, n) * wr * ds(tid)
            elif p_bc != 0.0:
                F += p_bc * ufl.dot(v, n) * wr * ds(tid)  # traction -p_bc n
        self.a_form, self.L_form = dfx.form(ufl.lhs(F)), dfx.form(ufl.rhs(F))
        # the hydrostatic initial pressure of IPCS.hydrostatic_pressure
        qq = ufl.TestFunction(self.Q)
        self.L_hydro = dfx.form(ufl.inner(body / rho, ufl.grad(qq)) * wr * dx)
        if self.potential is not None:
            # p at the P1 dofs: rho - rho_ref as the lumped L2 projection (vertex average)
            self.p_reduced = fem.Function(self.Q, name="p_reduced")
            self._phi_q, self._gx_q = fem.Function(self.Q), fem.Function(self.Q)
            g = self.g.value.copy()
            self._gx_q.interpolate(lambda y: np.einsum("i,ij->j", g, y[: len(g)]))
            self._lump = dfx.form(qq * wr * dx)
            self._rho_lump = dfx.form((rho_g - rho_ref) * qq * wr * dx)
            self._mass = dfx.fem_petsc.create_vector(self._lump)
            self._rho_v = dfx.fem_petsc.create_vector(self._lump)
            self._assemble_vector(self._mass, self._lump)

    def _solver(self, petsc):
        CoupledNS._count += 1
        prefix = f"fedem_ns{CoupledNS._count}_"
        self.A = dfx.fem_petsc.create_matrix(self.a_form)
        self.b = dfx.fem_petsc.create_vector(self.L_form)
        self.linear = resolve_linear(self.linear, self.gdim, self.reuse_lu, self.A.getSize()[0])
        base = REUSE_OPTIONS if self.reuse_lu else LU_OPTIONS
        self._split = None  # linear="block": the velocity and pressure rows
        if self.linear == "block":
            base, self._split = BLOCK_OPTIONS, self._fields()
        self._petsc = dict(petsc or {})
        self._ksp_args = (prefix, {**base, **self._petsc})
        self.ksp = make_ksp(self.comm, self.A, *self._ksp_args, fields=self._split)
        self._robust = None  # linear="block": the second try of a failed solve (BLOCK_ROBUST)
        self.robust_count = 0  # steps that needed it
        self._lu_fallback = None  # linear="block": the LU a failed Krylov solve falls back on
        self._new_lu = True

    def _fields(self) -> list:
        """[("u", IS), ("p", IS)]: the global rows of the owned velocity and pressure
        dofs of W (sorted, as PCFieldSplit needs)."""
        n_owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        offset = self.A.getOwnershipRange()[0]

        def rows(m):
            m = np.asarray(m)
            return PETSc.IS().createGeneral(
                np.sort(m[m < n_owned]).astype(PETSc.IntType) + offset, comm=self.comm)

        return [("u", rows(self._vmap)), ("p", rows(self._qmap))]

    def refactor(self) -> None:
        """reuse_lu: a new solver, hence a new LU, on the next step (a checkpoint calls
        it). New from scratch, as a restarted run's is: a numeric refactorisation alone
        would keep the first step's MUMPS analysis (orderings and scalings chosen from
        that step's values)."""
        if self.reuse_lu:
            self.ksp.destroy()
            self.ksp = make_ksp(self.comm, self.A, *self._ksp_args)
        self._new_lu = True

    def _linear_solve(self) -> bool:
        """Solve A w = b: a new LU each step, (reuse_lu) GMRES on a kept one, or
        (linear="block") FGMRES on the block preconditioner. True if it failed."""
        x = dfx.petsc_vec(self.w)
        if self.linear == "block":
            return self._block_solve(x)
        if not self.reuse_lu:
            self.lu_count += 1
            self.ksp.solve(self.b, x)
            return self.ksp.getConvergedReason() < 0
        pc = self.ksp.getPC()
        for new in ((True,) if self._new_lu else (False, True)):
            pc.setReusePreconditioner(not new)
            # a new LU starts from zero (the answer then depends on A and b only, so a
            # restart continues bit for bit); a kept one from the last solution
            self.ksp.setInitialGuessNonzero(not new)
            if new:
                x.set(0.0)
                self.lu_count += 1
            self.ksp.solve(self.b, x)
            if self.ksp.getConvergedReason() > 0:
                break
        self._new_lu = self.ksp.getIterationNumber() > self.reuse_lu
        return self.ksp.getConvergedReason() < 0

    def _block_solve(self, x) -> bool:
        """linear="block": FGMRES on the block preconditioner from zero; if that fails,
        again with ASM / ILU(1) velocity blocks, then (up to LU_FALLBACK_MAX unknowns)
        an LU. True if all failed."""
        x.set(0.0)
        self.ksp.solve(self.b, x)
        self.krylov_its = self.ksp.getIterationNumber()
        if self.ksp.getConvergedReason() > 0:
            return False
        if self._robust is None:  # again, with ILU(1) blocks
            self._robust = make_ksp(self.comm, self.A, self._ksp_args[0] + "robust_",
                                    {**BLOCK_OPTIONS, **BLOCK_ROBUST, **self._petsc},
                                    fields=self._split)
        x.set(0.0)
        self._robust.solve(self.b, x)
        self.robust_count += 1
        self.krylov_its += self._robust.getIterationNumber()
        if self._robust.getConvergedReason() > 0:
            return False
        if self.A.getSize()[0] > LU_FALLBACK_MAX:
            return True
        if self._lu_fallback is None:  # once more, directly (where an LU is affordable)
            self._lu_fallback = make_ksp(self.comm, self.A, self._ksp_args[0] + "lu_",
                                         LU_OPTIONS)
        self.lu_count += 1
        self._lu_fallback.solve(self.b, x)
        return self._lu_fallback.getConvergedReason() < 0

    def step(self, dt: float | None = None) -> StepInfo:
        """Advance one step of size dt (s; default from the time-stepping rule)."""
        t0 = time.perf_counter()
        dt = self.next_dt() if dt is None else float(dt)
        self._shift_levels(dt)
        for update in self.built.u_updates:  # inlet values at t^n+1
            update(self.t + dt)
        A = self.A
        A.zeroEntries()
        dfx.fem_petsc.assemble_matrix(A, self.a_form, self.bcs)
        A.assemble()
        self._assemble_rhs(self.b, self.L_form, self.a_form, self.bcs)
        if self._linear_solve():
            raise SolverDivergedError(
                f"coupled solve failed at step {self.step_count}, t = {self.t:.6g} s "
                f"(PETSc reason {self.ksp.getConvergedReason()}"
                + (f", {self.krylov_its} FGMRES iterations in two tries" if self.linear == "block"
                   else "")
                + f"); last CFL {self.last_cfl:.3g}")
        self.w.x.scatter_forward()
        self.u.x.array[:] = self.w.x.array[self._vmap]
        self.p.x.array[:] = self.w.x.array[self._qmap]
        if self.potential is not None:
            self._physical_pressure()
        if self.closed:
            self.p.x.array[:] -= diagnostics.global_min(self.comm, [self.p.x.array.min()])[0]
        return self._finish_step(dt, t0, {})

    def _assemble_vector(self, b, L):
        with b.localForm() as loc:
            loc.set(0)
        dfx.fem_petsc.assemble_vector(b, L)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD_VALUES, mode=PETSc.ScatterMode.REVERSE)
        b.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _physical_pressure(self) -> None:
        """self.p holds the reduced P: keep it as p_reduced and set p = P + rho_ref g.x
        + (rho - rho_ref)(g.x - phi) at the P1 dofs, rho - rho_ref vertex-averaged
        (exact away from the interface cells, where rho is one phase)."""
        phi, _ = self.potential
        self.p_reduced.x.array[:] = self.p.x.array
        self._phi_q.interpolate(phi)
        self._assemble_vector(self._rho_v, self._rho_lump)
        with self._rho_v.localForm() as r, self._mass.localForm() as m:
            rbar = r.array / m.array
        gx = self._gx_q.x.array
        self.p.x.array[:] += gx * self._rho_ref() + rbar * (gx - self._phi_q.x.array)

    def _rho_ref(self) -> float:
        return float(self.potential[1])

    def hydrostatic_pressure(self, p_ref: float = 0.0) -> None:
        """p (Pa) at rest for the current density: (grad p / rho, grad q) = (f / rho,
        grad q) with f the body force (rho g, or (rho - rho_ref) grad phi for the
        reduced pressure), p = p_bc on open boundaries; closed domains: min p = p_ref."""
        if self.potential is None:
            return IPCS.hydrostatic_pressure(self, p_ref)
        # the reduced pressure's boundary values from p = p_bc, then p from P
        self.p.x.array[:] = 0.0
        self._physical_pressure()
        offset = self.p.x.array.copy()  # p - P for P = 0
        target = self.p_target.x.array.copy()
        self.p_target.x.array[self.p_dofs] = target[self.p_dofs] - offset[self.p_dofs]
        try:
            IPCS.hydrostatic_pressure(self, p_ref)
        finally:
            self.p_target.x.array[:] = target
        self._physical_pressure()
        if self.closed:
            shift = p_ref - diagnostics.global_min(self.comm, [self.p.x.array.min()])[0]
            self.p.x.array[:] += shift
        self.p_n.x.array[:] = self.p.x.array
