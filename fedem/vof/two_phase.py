"""Water and air: the VOF indicator on a variable-density Navier-Stokes solver, one step.

A step t^n -> t^n+1 (the vof -> fluid part of DESIGN.md's step):

1. dt from the fluid CFL (``TimeStepping``); the VOF sub-cycles inside it
   under its own CFL, so it never forces the fluid dt down;
2. face fluxes of u^n (the P2 velocity at facet Gauss points), made
   divergence-free cell by cell by :class:`~fedem.vof.conservative.ConservativeFluxes`,
   advect alpha^n -> alpha^n+1 (SSP-RK3 sub-steps, THINC sharpening);
3. rho^n+1 = rho_a + (rho_w - rho_a) alpha, mu^n+1 likewise (or harmonic),
   cell-wise (DG0), from alpha clipped to [0, 1] (the scheme keeps alpha in
   bounds; the clip only guards the material law against round-off) and, with
   gravity_form="interface", the interface potential phi of alpha^n+1;
4. the fluid step with those fields: by default the monolithic Taylor-Hood
   solver (fedem.fluid.coupled, BDF2) with grad-div c = 0.1 and backflow
   stabilisation on open boundaries.

Gravity (``gravity_form``): "volume" (default) is rho g with the DG0 rho. A
level surface that cuts cells is then not at rest: rho g is not the gradient
of any continuous P1 pressure, and still water (h = 0.04, level through
cells) accelerates at ~g in the interface cells from the first step and blows
up at t = 0.13 s, at any CFL or grad-div. "interface" puts gravity on the
interface (fedem.vof.potential) and keeps that water at rest (2e-9 m/s after
2 s; 4e-12 with the level on facets); use it for reservoirs on meshes that do
not hold the still-water level. It is not the default because it is less
robust in violent flow: the a/h = 8 dam break of benchmarks/vof_stability.py
blows up at T = 1.1-1.3 with it (air next to the thin residual water left
where the column stood, alpha ~ 1e-3-1e-2; the fitting weight gamma 10-1000,
PLIC normals and closest-point targets changed only when). At a/h = 12 it ran
through, its front ~1 % further ahead (error 10.9 % against 9.8 %, with the
first, vertical-cut version of the potential).

Bodies (``penalty``, fedem.coupling): the fictitious fluid inside a body moves
with it, so the VOF carries the body's own water down as it sinks, and that
interior column, not the outside level, would set the pressure around it (a
sphere held 0.1 R below the level with its water dragged along felt 0.86 of
the restoring force, and the mismatch drove a 0.2 m/s current). Gravity
therefore acts in every cell a body touches on rho_g, the density of the
water below the free surface outside continued through the body (the
interface potential fitted to the untouched cells only, even with
gravity_form="volume"); the body's dragged water keeps its place in the
inertia and in the volume balance. That sphere is then at rest (2e-12 m/s)
and feels Archimedes' force of the outside level exactly (tests/unit/
test_coupling_forces.py). With bodies the inertia defaults to "energy": the
BDF2 form's convection is an energy source where the density jumps and the
moving body feeds it (a floating disc blew up at t = 0.09 s, 0.36 s with
rho_g; with a skew-symmetric convection it ran, as it does with the energy
form, demos/floating_sphere.py).

The initial pressure is the discrete hydrostatic state of the initial density,
so water at rest starts in balance.

Axisymmetric domains (x[0] = r, the axis r = 0 needs FreeSlip): the fluid's
forms are r-weighted (fedem.fluid), the VOF works with revolved cell volumes
and revolved face fluxes 2 pi int_f r u.n ds (fedem.vof.faces, fluxes), made
divergence-free in that sense by ConservativeFluxes; alpha is then a fraction
of the revolved cell volume and the water volume is in m^3.

What was measured to choose this (benchmarks/vof_stability.py has the map):
the IPCS splitting (variable- or constant-coefficient pressure) blows up in
the Martin & Moyce dam break at density ratio 10 and above; the monolithic
solve without grad-div too, because the P2 velocity is then far from
divergence-free cell by cell (raw flux defect ~0.5), which feeds the density
jumps through the convection; with grad-div (defect ~2e-3) it runs and the
front follows the experiment. The energy-stable inertia
(``inertia="energy"``, see fedem.fluid.coupled) is stable on no-slip walls as
well but brakes every newly wetted cell by (rho^n+1 - rho^n)/(2 dt) u and
lags the front by ~20 % at T = 3. The consistent inertia (``inertia="consistent"``)
removes that brake by convecting momentum with the mass flux the VOF step moved
(fedem.vof.mass_flux): stable to CFL 2 at ratio 1000 on every mesh of the map,
no-slip walls included; its front leads Martin & Moyce by 14.0 % (a/h 12) and
14.7 % (a/h 24) RMS, converged, where BDF2's 9.8 % and 12.5 % still grow with
refinement toward it (benchmarks.dam_break).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from dolfinx import fem

from .. import _dolfinx as dfx
from .. import diagnostics
from ..fluid import bcs as bcmod
from ..fluid.coupled import CoupledNS
from ..fluid.ipcs import IPCS, TimeStepping
from . import fluxes
from .advection import DEFAULT_SHARPENING, Advection
from .conservative import ConservativeFluxes
from .mass_flux import MassFlux
from .potential import InterfacePotential
from .sharpening import THINC


@dataclass(frozen=True, kw_only=True)
class Phases:
    """Water and air properties (kg/m^3, Pa s); viscosity: "arithmetic" or "harmonic"
    mixing of mu in interface cells."""

    rho_water: float = 1000.0
    rho_air: float = 1.2
    mu_water: float = 1.0e-3
    mu_air: float = 1.8e-5
    viscosity: str = "arithmetic"

    def __post_init__(self):
        for k in ("rho_water", "rho_air", "mu_water", "mu_air"):
            if not getattr(self, k) > 0.0:
                raise ValueError(f"Phases.{k} must be > 0, got {getattr(self, k)!r}")
        if self.viscosity not in ("arithmetic", "harmonic"):
            raise ValueError(f"Phases.viscosity must be 'arithmetic' or 'harmonic', "
                             f"got {self.viscosity!r}")

    def density(self, alpha: np.ndarray) -> np.ndarray:
        """rho (kg/m^3) of a mixture with water fraction alpha."""
        return self.rho_air + (self.rho_water - self.rho_air) * alpha

    def viscosity_of(self, alpha: np.ndarray) -> np.ndarray:
        """mu (Pa s) of a mixture with water fraction alpha."""
        if self.viscosity == "harmonic":
            return 1.0 / (alpha / self.mu_water + (1.0 - alpha) / self.mu_air)
        return self.mu_air + (self.mu_water - self.mu_air) * alpha


DEFAULT_PHASES = Phases()
DEFAULT_STEPPING = TimeStepping(cfl=0.5)
# a cell of air alone, for the air's CFL target (air_cfl): THINC keeps the interface
# within ~3 cells; below 0.05 (the interface band) a cell is air or spray
AIR_ALPHA = 0.05


@dataclass
class TwoPhaseStep:
    step: int
    t: float
    dt: float
    cfl: float  # fluid CFL of u^n+1
    vof_substeps: int
    vof_cfl: float
    flux_defect: float  # relative cell divergence of the raw P2 fluxes
    wall_s: float


class TwoPhase:
    """Water/air flow on a Domain: VOF alpha (DG0) + variable-density Navier-Stokes.

    conditions: fedem.fluid boundary conditions by tag; gravity (gdim,) m/s^2;
    phases: :class:`Phases`; time_stepping: fluid dt rule (CFL-adaptive or fixed);
    sharpening: THINC or None; vof_cfl: CFL of the VOF sub-steps (<= 1);
    alpha_inflow: {tag: alpha} for inflow boundaries (default air);
    solver: "coupled" (monolithic, default) or "ipcs" (splitting; unstable at
    large density ratios, kept for the stability map) with pressure "variable"
    or "constant" (rho_min = rho_air); inertia: "bdf2", "energy" or "consistent"
    (the energy form convected by the VOF's mass flux, fedem.vof.mass_flux; planar
    and 3-D meshes) (default bdf2, energy with a penalty) and grad_div (c of
    c rho h^2/dt (div u, div v)) for the coupled solver;
    petsc: linear-solver option overrides; penalty: the implicit body forcing
    of fedem.coupling (fedem.coupling.Penalty), handed to the fluid solver: the
    VOF is then advected with the penalised velocity and gravity acts inside bodies on
    ``rho_g`` (module docstring), and inertia defaults to "energy"; gravity_form: "volume"
    (rho g) or "interface" (the interfacial force on a reduced pressure, coupled
    solver only; see the module docstring); reuse_lu: the coupled solver's GMRES
    iterations up to which an earlier step's LU stays its preconditioner (0: a new LU
    every step; fedem.fluid.coupled); air_cfl: the CFL target in cells of air alone
    (alpha <= AIR_ALPHA; default the time stepping's cfl, as in water), see
    :meth:`_two_cfl_rate`; linear: the coupled solver's linear solve, "lu" (MUMPS),
    "block" (FGMRES on a Schur-complement block preconditioner) or "auto" (block in
    3-D and for large 2-D systems, fedem.fluid.coupled.AUTO_BLOCK_MIN).
    """

    def __init__(self, domain, conditions, *, gravity, phases: Phases = DEFAULT_PHASES,
                 time_stepping: TimeStepping = DEFAULT_STEPPING,
                 sharpening: THINC | None = DEFAULT_SHARPENING, vof_cfl: float = 0.5,
                 alpha_inflow: dict | None = None, pressure: str = "variable",
                 solver: str = "coupled", inertia: str | None = None, grad_div: float = 0.1,
                 petsc=None, penalty=None, gravity_form: str = "volume", reuse_lu: int = 0,
                 air_cfl: float | None = None, linear: str = "auto"):
        self.domain, self.phases = domain, phases
        if air_cfl is not None and not air_cfl >= time_stepping.cfl:
            raise ValueError(f"air_cfl must be >= the CFL target {time_stepping.cfl}, "
                             f"got {air_cfl!r}")
        self.air_cfl = air_cfl
        if reuse_lu and solver != "coupled":
            raise ValueError("reuse_lu applies to the coupled solver only")
        if linear not in ("auto", "lu") and solver != "coupled":
            raise ValueError("linear applies to the coupled solver only")
        self.vof = Advection(domain, sharpening=sharpening, cfl=vof_cfl, inflow=alpha_inflow)
        V0 = self.vof.V
        if inertia is None:  # bodies in the free surface need the energy form (docstring)
            inertia = "energy" if penalty is not None else "bdf2"
        if inertia not in ("bdf2", "energy", "consistent"):
            raise ValueError(f"inertia must be 'bdf2', 'energy' or 'consistent', "
                             f"got {inertia!r}")
        self.mass_flux = None  # "consistent": the VOF's mass flux (fedem.vof.mass_flux)
        if inertia == "consistent":
            if solver != "coupled":
                raise ValueError("inertia='consistent' needs the coupled solver")
            self.mass_flux = MassFlux(self.vof.faces)
            self.vof.track_transport()
        self.rho = fem.Function(V0, name="rho")
        self.rho_n = fem.Function(V0)  # rho of the previous step (energy-stable inertia)
        self.mu = fem.Function(V0, name="mu")
        self.rho_g = self.rho  # the density gravity acts on (bodies: see below)
        if gravity_form not in ("interface", "volume"):
            raise ValueError(f"gravity_form must be 'interface' or 'volume', got {gravity_form!r}")
        self.potential = self.level = None
        self.penalty = penalty
        if gravity_form == "interface" and solver == "coupled":
            self.potential = self.level = InterfacePotential(domain, self.vof.faces, gravity)
        if penalty is not None and solver == "coupled":
            # bodies: gravity acts inside them on the water of the free surface outside
            # continued through them, not on their fictitious water (it moves with the
            # body, so a sinking body drags its own level down, and that interior column
            # held only 0.86 of the hydrostatic restoring force of the outside level)
            if self.level is None:
                self.level = InterfacePotential(domain, self.vof.faces, gravity)
            self.rho_g = fem.Function(V0, name="rho_gravity")
            self._beta_dofs = dfx.cell_dofs(penalty.beta.function_space)[:, 0]
        self._update_materials()
        if solver == "coupled":
            self.fluid = CoupledNS(domain, conditions, rho=self.rho, mu=self.mu,
                                   gravity=gravity, time_stepping=time_stepping, petsc=petsc,
                                   rho_n=None if inertia == "bdf2" else self.rho_n,
                                   mass_flux=None if self.mass_flux is None
                                   else self.mass_flux.m,
                                   grad_div=grad_div, penalty=penalty,
                                   gravity_potential=None if self.potential is None else
                                   (self.potential.phi, phases.rho_air),
                                   rho_gravity=self.rho_g, reuse_lu=reuse_lu,
                                   linear=linear)
        elif solver == "ipcs":
            rho_min = phases.rho_air if pressure == "constant" else None
            self.fluid = IPCS(domain, conditions, rho=self.rho, mu=self.mu, rho_min=rho_min,
                              pressure=pressure, gravity=gravity, time_stepping=time_stepping,
                              petsc=petsc, penalty=penalty)
        else:
            raise ValueError(f"solver must be 'coupled' or 'ipcs', got {solver!r}")
        open_tags = [c.tag for c in conditions if isinstance(c, (bcmod.Outlet, bcmod.OpenTop))]
        fixed = [c.tag for c in conditions if isinstance(c, bcmod.VelocityInlet)]
        self.fluxes = ConservativeFluxes(domain, self.vof.faces, open_tags=open_tags,
                                         fixed_tags=fixed)
        self.wall_s = {"vof": 0.0, "fluxes": 0.0, "fluid": 0.0}
        g = np.asarray(gravity, dtype=float)
        x = domain.mesh.geometry.x[:, : len(g)]
        if np.linalg.norm(g) > 0.0:
            e = g / np.linalg.norm(g)
            hi, neg_lo = diagnostics.global_max(self.fluid.comm,
                                                [float((x @ e).max()), float(-(x @ e).min())])
            depth = hi + neg_lo
            self.wave_speed = float(np.sqrt(np.linalg.norm(g) * depth))
        else:
            self.wave_speed = 0.0
        self._alpha_dofs = dfx.cell_dofs(V0)[:, 0]

    @property
    def t(self) -> float:
        return self.fluid.t

    def _update_materials(self) -> None:
        a = np.clip(self.vof.alpha.x.array, 0.0, 1.0)
        self.rho.x.array[:] = self.phases.density(a)
        self.mu.x.array[:] = self.phases.viscosity_of(a)
        if self.level is None:
            return
        cells = self.vof.cell_values()
        if self.rho_g is self.rho:
            self.level.update(cells)
            return
        # with bodies: the level fitted to the water of the cells they do not touch, and
        # in every cell they touch the gravity density of that level's water,
        # rho_g = rho(fraction below the level); blending it with the cell's own alpha
        # by beta left the cut cells' dragged water in: 0.92 of the restoring force and
        # a 0.06 m/s current, where this holds the body's still water at rest (2e-12 m/s)
        beta = self.penalty.beta.x.array[self._beta_dofs[: len(cells)]]
        touched = beta > 0.0
        self.level.update(cells, weight=np.where(touched, 0.0, 1.0))
        self.rho_g.x.array[:] = self.rho.x.array
        inside = np.flatnonzero(touched)
        if len(inside):
            fill = self.level.water_fraction(inside)
            self.rho_g.x.array[self.vof.faces.dof[inside]] = self.phases.density(fill)

    def set_initial(self, alpha_cells: np.ndarray, u0=None, hydrostatic: bool = True) -> None:
        """alpha per local cell (owned first, as Faces orders them), optional initial
        velocity u0 (callable of x), and the hydrostatic pressure of that state."""
        self.vof.set_initial(alpha_cells)
        self._update_materials()
        self.rho_n.x.array[:] = self.rho.x.array
        self.fluid.set_initial(u0)
        if hydrostatic:
            self.fluid.hydrostatic_pressure()

    def next_dt(self) -> float:
        """The fluid's dt (s), and with a CFL rule at most cfl h_min / c with c =
        sqrt(|g| H) the speed of gravity waves as deep as the domain (H its extent
        along g): the velocity of water released from rest is not yet a time scale,
        and one step of dt_max out of rest (measured: 0.05 s in the dam break)
        leaves a state that blows up later at any CFL."""
        f = self.fluid
        dt = f.next_dt(None if self.air_cfl is None else self._two_cfl_rate())
        if f.ts.dt is None and self.wave_speed > 0.0:
            dt = min(dt, f.ts.cfl * f.h_min / self.wave_speed)
        return dt

    def _two_cfl_rate(self) -> float:
        """The CFL per unit dt (1/s, global) that the fluid's rule aims at its target cfl
        with, when cells of air alone (alpha <= AIR_ALPHA) aim at air_cfl instead. Why:
        at 1/1000 of the water's density the air's own motion hardly acts on the
        water, and the implicit, energy-stable inertia stays stable above CFL 1, so
        fast air need not set dt. Measured in the landslide: air leaving the cavity
        behind the plunging grains at 10 m/s in 8 mm cells held dt at 8e-4 s, where
        water and interface cells allowed 1e-2 s. The VOF sub-cycles on its own
        fluxes; the reported CFL stays the all-cell one."""
        f = self.fluid
        rate = f.cell_rates()
        air = self.vof.alpha.x.array[self._alpha_dofs[: len(rate)]] <= AIR_ALPHA
        return float(diagnostics.global_max(f.comm, [
            rate[~air].max(initial=0.0),
            rate[air].max(initial=0.0) * f.ts.cfl / self.air_cfl]).max())

    def step(self, dt: float | None = None) -> TwoPhaseStep:
        """One coupled step of dt (s; default from :meth:`next_dt`)."""
        tic = time.perf_counter()
        f = self.fluid
        dt = self.next_dt() if dt is None else float(dt)
        F = self.fluxes(fluxes.from_function(self.vof.faces, f.u))
        t2 = time.perf_counter()
        info = self.vof.advance(F, dt, t=f.t)
        if self.mass_flux is not None:
            ph = self.phases
            self.mass_flux.set(*self.vof.transport, dt, ph.rho_water, ph.rho_air)
        self.rho_n.x.array[:] = self.rho.x.array
        self._update_materials()
        t3 = time.perf_counter()
        s = f.step(dt)
        t4 = time.perf_counter()
        w = self.wall_s
        w["fluxes"] += t2 - tic
        w["vof"] += t3 - t2
        w["fluid"] += t4 - t3
        return TwoPhaseStep(s.step, s.t, dt, s.cfl, info["substeps"], info["cfl"],
                            self.fluxes.last["defect"], time.perf_counter() - tic)

    def max_speed(self, phase: str | None = None) -> float:
        """max |u| (m/s) at the velocity dofs, optionally only in cells of one phase
        ("water": alpha > 0.5, "air": alpha <= 0.5), over all ranks."""
        f = self.fluid
        U = f.u.x.array.reshape(-1, f.gdim)
        cell = np.sqrt(np.sum(U**2, axis=1))[f.vdofs].max(axis=1)  # per local cell
        if phase is not None:
            a = self.vof.alpha.x.array[self._alpha_dofs[: len(cell)]]
            cell = cell[a > 0.5] if phase == "water" else cell[a <= 0.5]
        return float(diagnostics.global_max(self.fluid.comm, [cell.max(initial=0.0)])[0])
