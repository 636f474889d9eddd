"""One resolved CFD-DEM step, t^n -> t^n+1, in the order of DESIGN.md:

1. dem: m sub-steps over dt with the hydrodynamic force of step n held;
2. projection: beta^n+1 and the rigid-motion coefficients of u_s^n+1;
3. (vof, when the flow is two-phase: inside the flow's own step);
4. fluid: one step with the penalty implicit;
5. forces: the hydrodynamic force and torque for step n+1.

dt is the flow's (CFL rule) and at most what keeps each body's travel in a
step, |v| dt + |a| dt^2/2, below ``body_cfl`` h (a from the held force
and gravity, which also bounds the first step out of rest; h the shortest
edge of the cells the body covers, so a grain on a coarse bank is not held
to the step of the finest cell elsewhere: the landslide's grains ran down
3 cm cells at the 3.8 mm shortest edge's dt); the
DEM sub-steps are dt / m with m the smallest count that keeps them under
the DEM's critical step (dem.dt_safety x Rayleigh), or m = 1 in free flight
(fedem.dem.DEM.free_flight: empty Verlet lists that stay valid over the
step's reach, so no contact can start, and one velocity-Verlet step under
the held force is as exact as many).

Light bodies (virtual mass, Schwarz, Kempe & Froehlich 2015): the explicit
exchange above makes the body respond to the force of the previous step;
for rho_p/rho_f below about 1 that lag amplifies (the enclosed-fluid
inertia d/dt int rho u is larger than the body's own). With
``virtual_mass`` = C_V > 0 the body is advanced with the mass
m + m_v, m_v = C_V int rho beta (the fluid it encloses: rho_f V in one fluid,
mostly air's above a free surface), and the extra term m_v a^n (a^n its acceleration
over the last step) is added to the force, which is consistent (it cancels
as dt -> 0) and damps the lag; the rotation likewise with the inertia.
Contacts act on the same augmented mass, so a body at rest on a wall
carries its whole submerged weight.
Units SI.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from .. import _dolfinx as dfx
from .. import diagnostics
from ..fluid.ipcs import SolverDivergedError
from .forces import HydroForces

#: consecutive steps of a sign-flipping, growing body acceleration that stop a run
OSCILLATION_STEPS = 6


class CouplingUnstableError(SolverDivergedError):
    """The explicit fluid-body exchange amplifies: a body's acceleration flips sign
    and grows step after step (light bodies without virtual mass, mostly)."""


@dataclass
class CoupledStep:
    step: int
    t: float  # s
    dt: float  # s
    cfl: float  # fluid CFL of u^n+1
    dem_substeps: int
    body_speed: float  # largest clump speed, m/s
    wall_s: float


class ResolvedCoupling:
    """Advance a DEM and a flow together (see the module docstring).

    dem: fedem.dem.DEM (replicated on every rank); projection:
    fedem.coupling.Projection of dem.clumps; penalty: the
    fedem.coupling.Penalty given to the fluid; flow: the fluid solver (IPCS,
    CoupledNS) or a fedem.vof.TwoPhase built with that penalty.
    body_cfl: largest body travel per step in units of the shortest edge of the
    cells the body covers;
    virtual_mass: C_V of the light-body stabilisation (default 1, 0 = off;
    benchmarks.coupling_stability maps where it is needed);
    rho_fluid: the fluid density (kg/m^3; water's) the stability message quotes the
    density ratio against (the virtual mass itself is the enclosed fluid's).
    mirror: world axes normal to the symmetry planes a half or quarter domain is
    cut along through the bodies (fedem.coupling.forces, HydroForces); the
    forces, the enclosed mass and :meth:`water_volumes` are then the whole
    flow's, and the DEM holds the whole bodies.
    ``wall_s`` accumulates the wall time of each stage (dem, projection,
    fluid, forces) so the projection's share of a step can be reported.
    """

    def __init__(self, dem, projection, penalty, flow, *, body_cfl: float = 0.5,
                 virtual_mass: float = 1.0, rho_fluid: float = 1000.0, mirror=()):
        self.dem, self.projection, self.penalty, self.flow = dem, projection, penalty, flow
        self.fluid = getattr(flow, "fluid", flow)
        if not body_cfl > 0.0:
            raise ValueError(f"body_cfl must be > 0, got {body_cfl!r}")
        if virtual_mass < 0.0:
            raise ValueError(f"virtual_mass must be >= 0, got {virtual_mass!r}")
        self.body_cfl = float(body_cfl)
        self.forces = HydroForces(penalty, self.fluid, mirror=mirror)
        c = dem.clumps
        # the clumps' own mass and inertia: the step augments the live arrays, then restores
        self.mass = c.mass.copy()
        self.inertia = c.inertia.copy()
        self.virtual_mass = float(virtual_mass)
        self.rho_fluid = float(rho_fluid)
        self._virtual()
        self._accel = np.zeros((c.n_clumps, 3))
        self._free = np.zeros((c.n_clumps, 3))  # F/m + g of the last step (the watch)
        self._flips = np.zeros(c.n_clumps, dtype=np.int64)
        self._alpha = np.zeros((c.n_clumps, 3))
        self.dem_dt_max = dem.dt_safety * dem.dt_rayleigh
        self.wall_s = {"dem": 0.0, "projection": 0.0, "fluid": 0.0, "forces": 0.0}
        self.step_count = 0
        self._beta_dofs = None

    @property
    def t(self) -> float:
        return self.fluid.t

    def _virtual(self) -> None:
        """The virtual mass C_V int rho beta (the fluid each body encloses now: water's
        in water, air's in air, a blend across the surface; a fixed C_V rho_w V
        slowed a heap falling through air by 1.2 % in 0.05 s) and inertia, I_v
        proportional to I on every principal axis."""
        self.m_v = self.virtual_mass * self.forces.enclosed_mass
        self.I_v = (self.m_v / self.mass)[:, None] * self.inertia

    def water_volumes(self) -> tuple[float, float]:
        """Water volume inside and outside the bodies (m^3; m^2 per metre planar,
        revolved on axisymmetric meshes, completed by the mirror images with
        ``mirror``): sum_K V_K alpha_K beta_K and its complement, over all ranks,
        so water lost into (or out of) the bodies cannot hide in the total.
        Two-phase flows only. Collective."""
        vof = getattr(self.flow, "vof", None)
        if vof is None:
            raise ValueError("water_volumes: the flow has no VOF (one-phase fluid)")
        f = vof.faces
        no = f.n_owned
        water = vof.cell_values()[:no] * f.volume[:no]
        if self._beta_dofs is None:
            self._beta_dofs = dfx.cell_dofs(self.projection.beta.function_space)[:no, 0]
        beta = self.projection.beta.x.array[self._beta_dofs]
        inside = float(np.dot(water, beta))
        total = float(water.sum())
        inside, total = self.fluid.comm.allreduce(np.array([inside, total]), op=MPI.SUM)
        if self.forces.mirror:
            inside, total = (2.0 ** len(self.forces.mirror)) * np.array([inside, total])
        return float(inside), float(total - inside)

    def state(self) -> dict:
        """The coupling's own state between steps (arrays, copied): the held force
        and torque, the enclosed-momentum history, the last accelerations (virtual
        mass) and the oscillation watch. With the DEM, fluid and projection
        restored, :meth:`set_state` continues a run bit for bit."""
        f = self.forces
        (p1, l1), (p2, l2) = f._history
        return {k: np.array(v, copy=True) for k, v in {
            "force": f.force, "torque": f.torque, "momentum": p1, "momentum_prev": p2,
            "angular": l1, "angular_prev": l2, "accel": self._accel, "alpha": self._alpha,
            "flips": self._flips, "free": self._free, "step_count": self.step_count,
            "enclosed_mass": f.enclosed_mass}.items()}

    def set_state(self, state: dict) -> None:
        """Restore what :meth:`state` returned."""
        f = self.forces
        f.force, f.torque = state["force"].copy(), state["torque"].copy()
        f._history = [(state["momentum"].copy(), state["angular"].copy()),
                      (state["momentum_prev"].copy(), state["angular_prev"].copy())]
        self._accel, self._alpha = state["accel"].copy(), state["alpha"].copy()
        self._flips = state["flips"].copy()
        self.step_count = int(state["step_count"])
        if "free" in state:
            self._free = state["free"].copy()
        if "enclosed_mass" in state:  # older checkpoints: the constructor's
            f.enclosed_mass = state["enclosed_mass"].copy()
        self._virtual()

    def clump_cell_size(self) -> np.ndarray:
        """Per clump, the shortest edge (m) of the cells it covers (beta > 0), over all
        ranks; h_min for a clump in no cell."""
        pr, f = self.projection, self.fluid
        h = np.full(self.dem.clumps.n_clumps, np.inf)
        np.minimum.at(h, pr.pair_clump, f.h_cell[pr.pair_cell])
        h = diagnostics.global_min(self.fluid.comm, h)
        return np.where(np.isfinite(h), h, f.h_min)

    def next_dt(self) -> float:
        """The flow's dt, limited so that no body travels more than body_cfl h in a
        step, |v| dt + |a| dt^2 / 2 <= body_cfl h, a the acceleration of the held
        force and gravity, h the shortest edge of the cells it covers (s)."""
        dt = self.flow.next_dt()
        c = self.dem.clumps
        if c.n_clumps:
            v = np.linalg.norm(c.v, axis=1)
            a = np.linalg.norm(self.forces.force / self.mass[:, None] + self.dem.gravity,
                               axis=1)
            s = self.body_cfl * self.clump_cell_size()
            # the positive root of a/2 dt^2 + v dt - s = 0, per clump
            lim = 2.0 * s / (v + np.sqrt(v * v + 2.0 * a * s))
            dt = min(dt, float(lim.min()))
        return dt

    def _free_flight(self, dt: float) -> bool:
        """No contact can start within dt (DEM.free_flight with each sphere's reach
        under the held force, gravity and spin)."""
        dem, c = self.dem, self.dem.clumps
        a = np.linalg.norm(self.forces.force / self.mass[:, None] + dem.gravity, axis=1)
        arm = np.linalg.norm(c.offset, axis=1).max() if c.n_spheres else 0.0
        reach = (np.linalg.norm(c.v, axis=1) + 0.5 * a * dt
                 + np.linalg.norm(c.omega, axis=1) * arm).max() * dt
        return dem.free_flight(float(reach))

    def _dem(self, dt: float) -> int:
        """Advance the DEM by dt with the held hydrodynamic force; returns m."""
        dem, c = self.dem, self.dem.clumps
        m = 1 if self._free_flight(dt) else max(1, math.ceil(dt / self.dem_dt_max
                                                               * (1 - 1e-12)))
        dem.dt = dt / m
        F, T = self.forces.force, self.forces.torque
        v0, w0 = c.v.copy(), c.omega.copy()
        if self.virtual_mass:
            # (m + m_v) a = F + F_contact + m g + m_v a^n: the DEM advances the mass
            # m + m_v, whose weight it takes as (m + m_v) g, so m_v g comes off the
            # force; contacts then act on the same mass and a body at rest on a wall
            # carries its whole submerged weight. The rotation likewise: I_v is
            # proportional to I on every principal axis; its term in the world frame.
            c.mass[:] = self.mass + self.m_v
            c.inertia[:] = self.inertia + self.I_v
            dem.force_ext[:] = F + self.m_v[:, None] * (self._accel - dem.gravity)
            R = c.rotation()
            body = np.einsum("cba,cb->ca", R, self._alpha)
            dem.torque_ext[:] = T + np.einsum("cab,cb->ca", R, self.I_v * body)
        else:
            dem.force_ext[:] = F
            dem.torque_ext[:] = T
        try:
            dem.step(m)
        finally:
            c.mass[:], c.inertia[:] = self.mass, self.inertia
        if not np.isfinite(c.v).all():
            raise CouplingUnstableError(f"body velocity not finite at t = {self.t:.6g} s")
        self._accel = (c.v - v0) / dt
        self._alpha = (c.omega - w0) / dt
        return m

    def _watch(self) -> None:
        """Stop with a message when a body's free acceleration under the fluid, F/m + g,
        flips sign and grows for OSCILLATION_STEPS steps in a row, beyond |g| (a
        physical oscillation of a body in a fluid decays). Contacts are left out: a
        grain rattling in a dense granular flow flips and grows as often as not (a
        landslide's clump tripped the watch at 445 m/s^2 with them counted)."""
        c = self.dem.clumps
        a = self.forces.force / self.mass[:, None] + self.dem.gravity
        prev = self._free
        self._free = a
        flip = ((a * prev).sum(axis=1) < 0.0) & (
            np.linalg.norm(a, axis=1) > np.linalg.norm(prev, axis=1)) & (
            np.linalg.norm(a, axis=1) > np.linalg.norm(self.dem.gravity))
        self._flips = np.where(flip, self._flips + 1, 0)
        if len(self._flips) and self._flips.max() >= OSCILLATION_STEPS:
            k = int(np.argmax(self._flips))
            ratio = c.density[k] / self.rho_fluid
            raise CouplingUnstableError(
                f"fluid-body coupling unstable at t = {self.t:.6g} s: clump {k} "
                f"(density ratio {ratio:.3g}) oscillates with growing acceleration "
                f"{np.linalg.norm(a[k]):.3g} m/s^2 for {OSCILLATION_STEPS} steps; "
                f"virtual_mass = {self.virtual_mass:g}: raise it (>= 0.5 for light "
                "bodies) or shorten dt")

    def step(self) -> CoupledStep:
        """One coupled step (dt from :meth:`next_dt`). Collective."""
        tic = time.perf_counter()
        w = self.wall_s
        dt = self.next_dt()
        m = self._dem(dt)
        t1 = time.perf_counter()
        self.projection.update()
        self.penalty.update()
        t2 = time.perf_counter()
        info = self.flow.step(dt)
        t3 = time.perf_counter()
        self.forces.compute()
        self._watch()
        self._virtual()
        t4 = time.perf_counter()
        w["dem"] += t1 - tic
        w["projection"] += t2 - t1
        w["fluid"] += t3 - t2
        w["forces"] += t4 - t3
        self.step_count += 1
        c = self.dem.clumps
        vmax = float(np.sqrt((c.v ** 2).sum(axis=1)).max()) if c.n_clumps else 0.0
        return CoupledStep(self.step_count, self.fluid.t, dt, info.cfl, m, vmax, t4 - tic)
