"""The DEM solver: clumps, materials and walls advanced in time.

:class:`DEM` owns the clump state (a :class:`~fedem.dem.clumps.ClumpSet`),
the contact lists and their tangential history, and runs the numba step
loop of :mod:`fedem.dem.integrate`, rebuilding the neighbour lists of
:mod:`fedem.dem.search` when the Verlet skin requires. The kernels run on
numba's threads (``numba.set_num_threads``; a scene of fewer than
``THREADS_MIN_SPHERES`` spheres on one) but every threaded loop writes
disjoint outputs and every sum is taken in a fixed order, so the same input
gives a bit-identical state for any thread count: the replicated DEM of
every MPI rank stays identical without communication.

Time step: the Rayleigh-wave estimate (Li, Xu & Thornton 2005; the limit
LIGGGHTS checks), for each sphere of radius R, density rho, shear modulus
G and Poisson's ratio nu,

    dt_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766),

and a requested dt above dt_safety * min dt_R is refused, naming both.
In 2-D planar scenes a disc carries the mass of a unit-depth cylinder but
touches with the sphere law, so its contacts behave as those of a sphere
of the same mass: the estimate takes that sphere's density,
rho pi r^2 (1 m) / (4/3 pi r^3) = rho (3/4) (1 m) / r, and Young's moduli
of 2-D scenes are correspondingly larger for the same overlaps (a stiffness
per unit depth in effect).
"""

from __future__ import annotations

import contextlib
import hashlib
import math

import numba
import numpy as np

from .. import _jit
from . import integrate, search
from .clumps import ClumpSet, sphere, two_sphere
from .contact import Material, mix
from .walls import (
    MAX_WALL_CONTACTS,
    WallMotion,
    as_arrays,
    face_planes,
    motion_table,
    place_walls,
    split_moving,
)

#: steps of prescribed wall motion sampled at once (memory ~ 80 B x groups per step)
MOTION_CHUNK = 4096
#: below this many spheres a DEM runs on one numba thread whatever the thread
#: count: a step of a few parallel regions pays their start and barriers (tens
#: of us, a time slice when the cores are shared) for a few hundred us of work
#: (measured, one core busy: N = 1000, 2 threads 5.2 M sphere-steps/s, 1 thread 6.5 M)
THREADS_MIN_SPHERES = 5000


def rayleigh_dt(R, density, E, nu):
    """Rayleigh time step pi R sqrt(rho/G) / (0.1631 nu + 0.8766), s (G = E/(2(1+nu)))."""
    G = np.asarray(E, dtype=float) / (2.0 * (1.0 + np.asarray(nu, dtype=float)))
    return np.pi * np.asarray(R) * np.sqrt(np.asarray(density) / G) / (0.1631 * np.asarray(nu)
                                                                        + 0.8766)


def _warm_up():
    """Every kernel of a DEM's life, on a tiny scene with the argument types of
    real ones: a sphere just above a two-sphere clump on a floor, a face
    moving fast enough to rebuild the lists at every step; refreshed, stepped,
    its energy taken."""
    t = [sphere(0.01), two_sphere(0.01, 0.015)]
    cs = ClumpSet.from_templates(t, [[0.0, 0.0, 0.0295], [0.0, 0.0, 0.01]], kind=[0, 1],
                                 density=2500.0)
    vert = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 0.5],
                     [0.1, 0, 0.5], [0, 0.1, 0.5]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    lift = WallMotion(faces=np.array([2]), velocity=lambda t: (0.0, 0.0, 20.0))
    d = DEM(cs, Material(E=1e7, nu=0.3, e=0.5, mu=0.5), walls=(vert, faces), wall_motion=lift)
    d.refresh()
    d.step(3)
    d.energy()


class DEM:
    """Discrete elements: rigid clumps with Hertz-Mindlin contacts and walls.

    clumps: ClumpSet (its arrays are the live state, advanced in place).
    materials: list of :class:`~fedem.dem.contact.Material`; clumps and wall
    faces carry indices into it. walls: (vertices (nv, 3), faces (nf, 3|2))
    or an object with .vertices/.faces (fedem.mesh's Walls), or None.
    wall_material: index or (nf,) indices. gravity (3,) m/s^2 (default
    -9.81 along z in 3-D, along y in 2-D). dt s (default dt_safety * dt_R).
    skin m (default half the smallest radius). restitution / friction /
    rolling: per-pair overrides {(i, j): value} of the min mixing rule (e,
    mu, mu_r). wall_motion: a :class:`~fedem.dem.walls.WallMotion` or a list
    of them, prescribed rigid motions of groups of faces (``vertices`` then
    holds the current wall positions; moving groups get vertices of their
    own, appended after the given ones).

    The external force ``force_ext`` and torque ``torque_ext`` (nc, 3), N and
    N m about each centre of mass (the fluid coupling's input), are held over
    a step; write into them in place. After editing the clump state by hand,
    call :meth:`refresh`.
    """

    def __init__(self, clumps: ClumpSet, materials, *, walls=None, wall_material=0,
                 gravity=None, dt: float | None = None, dt_safety: float = 0.2,
                 skin: float | None = None, restitution: dict | None = None,
                 friction: dict | None = None, rolling: dict | None = None,
                 wall_motion=None):
        _jit.warm("DEM", _warm_up)
        self.clumps = c = clumps
        self.dim = c.dim
        self.planar = c.dim == 2
        self.materials = [materials] if isinstance(materials, Material) else list(materials)
        nm = len(self.materials)
        if c.n_clumps and (c.material.min() < 0 or c.material.max() >= nm):
            raise ValueError(f"clump material index out of range: {nm} materials")
        for k in np.unique(c.material):
            if not math.isfinite(self.materials[k].E):
                raise ValueError(f"material {k} is rigid (E = inf): only walls may be rigid")
        self.table = mix(self.materials, restitution=restitution, friction=friction,
                         rolling=rolling)
        vert, faces = as_arrays(walls, c.dim)
        motions = [wall_motion] if isinstance(wall_motion, WallMotion) else list(
            wall_motion or [])
        self.wall_motion = motions
        self.vertices, self.faces, self._f_grp, self._v_grp = split_moving(vert, faces, motions)
        nf = len(self.faces)
        G = len(motions)
        self._vert_ref = self.vertices.copy()  # positions at t = 0
        self._vert0 = self.vertices.copy()  # positions at the last rebuild
        self._centre0 = np.array([np.asarray(m.centre, float).reshape(3) for m in motions]
                                 ).reshape(G, 3)
        self._wall_d = np.zeros((G, 3))
        self._wall_q = np.tile([1.0, 0.0, 0.0, 0.0], (G, 1))
        self._g_kin = np.zeros((G, 9))
        self._m_faces = np.flatnonzero(self._f_grp >= 0).astype(np.int64)
        if c.dim == 2 and np.any(self._centre0[:, 2] != 0):
            raise ValueError("2-D wall motions need a centre with z = 0")
        self._planes = face_planes(self.vertices, self.faces)
        self.wall_material = np.broadcast_to(np.asarray(wall_material, dtype=np.int64),
                                             (nf,)).copy()
        if nf and (self.wall_material.min() < 0 or self.wall_material.max() >= nm):
            raise ValueError(f"wall_material index out of range: {nm} materials")
        if gravity is None:
            gravity = (0.0, -9.81, 0.0) if self.planar else (0.0, 0.0, -9.81)
        self.gravity = np.array(gravity, dtype=float).reshape(3)
        if self.planar and self.gravity[2] != 0:
            raise ValueError("gravity must lie in the x-y plane in 2-D")
        self.dt_safety = float(dt_safety)
        self.dt_rayleigh = self.rayleigh_dt()
        limit = self.dt_safety * self.dt_rayleigh
        if dt is None:
            if not math.isfinite(limit):
                raise ValueError("dt is needed: there are no spheres to take it from")
            dt = limit
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        if dt > limit * (1 + 1e-12):
            raise ValueError(
                f"dt = {dt:.6g} s exceeds the critical DEM time step {limit:.6g} s "
                f"({self.dt_safety:g} x Rayleigh time {self.dt_rayleigh:.6g} s); "
                f"use dt <= {limit:.6g} s")
        self.dt = float(dt)
        r_min = c.radius.min() if c.n_spheres else 1.0
        self.skin = 0.5 * r_min if skin is None else float(skin)
        if not self.skin > 0:
            raise ValueError(f"skin must be positive, got {self.skin}")
        nc, ns = c.n_clumps, c.n_spheres
        self.force_ext = np.zeros((nc, 3))
        self.torque_ext = np.zeros((nc, 3))
        self.contact_force = np.zeros((nc, 3))
        self.contact_torque = np.zeros((nc, 3))
        self._s_pos = np.zeros((ns, 3))
        self._s_pos0 = np.zeros((ns, 3))
        self._disp2 = np.zeros(nc)
        self._pair_i = np.zeros(0, dtype=np.int64)
        self._pair_j = np.zeros(0, dtype=np.int64)
        self._shear = np.zeros((0, 3))
        self._touch = np.zeros(0, dtype=np.int8)
        self._p_buf = np.empty((0, 10))
        S = MAX_WALL_CONTACTS
        self._w_count = np.zeros(ns, dtype=np.int64)
        self._w_key = np.zeros((ns, S, 3), dtype=np.int64)
        self._w_n = np.zeros((ns, S, 3))
        self._w_shear = np.zeros((ns, S, 3))
        self._w_f = np.zeros((ns, S, 3))  # per wall slot: force, moment, energy
        self._w_t = np.zeros((ns, S, 3))
        self._w_en = np.zeros((ns, S))
        self._stats = np.zeros(8)
        self.t = 0.0
        self.n_steps = 0
        self.n_rebuilds = 0
        self.refresh()

    # ------------------------------------------------------------------ set-up
    def rayleigh_dt(self) -> float:
        """Smallest Rayleigh time step over all spheres, s (inf without spheres)."""
        c = self.clumps
        if c.n_spheres == 0:
            return math.inf
        E = np.array([m.E for m in self.materials])[c.material[c.clump]]
        nu = np.array([m.nu for m in self.materials])[c.material[c.clump]]
        rho = c.density[c.clump]
        if self.planar:  # the sphere of the disc's unit-depth mass (module docstring)
            rho = rho * 0.75 / c.radius
        return float(rayleigh_dt(c.radius, rho, E, nu).min())

    @contextlib.contextmanager
    def _threads(self):
        """numba's thread count for the kernels: one below THREADS_MIN_SPHERES
        (same bits either way), restored on exit."""
        before = numba.get_num_threads()
        small = self.clumps.n_spheres < THREADS_MIN_SPHERES
        if small and before > 1:
            numba.set_num_threads(1)
        try:
            yield
        finally:
            if small and before > 1:
                numba.set_num_threads(before)

    def _rebuild(self):
        c = self.clumps
        s_pos = self._s_pos
        pi, pj, self._wc_start, self._wc_face = search.rebuild(
            s_pos, c.radius, c.clump, self.skin, self.vertices, self.faces)
        self._shear, self._touch = search.carry_history(self._pair_i, self._pair_j, self._shear,
                                                        self._touch, pi, pj)
        self._pair_i, self._pair_j = pi, pj
        npair = len(pi)
        if len(self._p_buf) < npair:  # per pair: force on i, moments on i and j, energy
            self._p_buf = np.empty((npair + npair // 2 + 16, 10))
        self._p_out = self._p_buf[:npair]  # rows of a C array: one numba signature
        self._cp_start, self._cp_entry = search.clump_pairs(pi, pj, c.clump, c.n_clumps)
        self._s_pos0[:] = s_pos
        self._vert0[:] = self.vertices
        self.n_rebuilds += 1

    def _forces(self, dt_spring: float):
        c, T = self.clumps, self.table
        integrate.contact_forces(
            c.x, c.v, c.omega, c.mass, c.material, c.first, self._s_pos, c.radius, c.clump,
            self._pair_i, self._pair_j, self._shear, self._touch, self._p_out, self._cp_start,
            self._cp_entry, self.vertices, self.faces, self._planes, self.wall_material,
            self._f_grp, self._g_kin, self._wc_start, self._wc_face, self._w_count, self._w_key,
            self._w_n, self._w_shear, self._w_f, self._w_t, self._w_en, T.E_star, T.G_star,
            T.beta, T.mu, T.mu_r, dt_spring, self.contact_force, self.contact_torque,
            self._stats, numba.get_num_threads() == 1)
        self._check_overflow()

    def _check_overflow(self):
        if self._stats[4]:
            raise RuntimeError(f"a sphere touches more than {MAX_WALL_CONTACTS} wall features; "
                               "raise fedem.dem.walls.MAX_WALL_CONTACTS")

    def refresh(self):
        """Re-place spheres, rebuild the lists and re-evaluate contact forces
        (springs not advanced) after the state was edited by hand."""
        c = self.clumps
        c.validate()
        if self.wall_motion:
            vel, omg = self._sample_motion(np.array([self.t]))
            self._g_kin[:, 0:3] = vel[0]
            self._g_kin[:, 3:6] = omg[0]
            self._g_kin[:, 6:9] = self._centre0 + self._wall_d
            place_walls(self._wall_d, self._wall_q, self._centre0, self._vert_ref, self._v_grp,
                        self.vertices, self.faces, self._m_faces, self._planes, self._vert0)
        with self._threads():
            integrate.clump_stage(c.v, c.omega, c.x, c.q, c.mass, c.inertia,
                                  self.contact_force, self.contact_torque, self.force_ext,
                                  self.torque_ext, self.gravity, 0.0, 0.0, self.planar,
                                  c.first, c.offset, self._s_pos, self._s_pos0, self._disp2,
                                  False, False, True)
            self._rebuild()
            self._forces(0.0)

    def free_flight(self, reach: float) -> bool:
        """True when no contact can start while no sphere moves more than `reach` (m):
        the Verlet lists hold no sphere pair and no wall candidate and stay valid
        (displacement since their build + reach below half the skin), so one step
        of any length under a held force is as exact as many short ones. When the
        displacement so far would invalidate them the lists are rebuilt first (with
        no contact in them nothing else changes). False with moving walls."""
        if self.wall_motion or not reach < 0.25 * self.skin:
            return False
        if len(self._pair_i) or len(self._wc_face):
            return False
        moved = math.sqrt(float(self._disp2.max())) if len(self._disp2) else 0.0
        if moved + reach >= 0.5 * self.skin:
            self.refresh()
            return not (len(self._pair_i) or len(self._wc_face))
        return True

    # ------------------------------------------------------------------ stepping
    def _sample_motion(self, t):
        """Velocities and angular velocities (n, G, 3) of the wall motions at times t (n,) s."""
        G = len(self.wall_motion)
        vel = np.zeros((len(t), G, 3))
        omg = np.zeros((len(t), G, 3))
        for g, m in enumerate(self.wall_motion):
            for k, tk in enumerate(t):
                vel[k, g], omg[k, g] = m.kinematics(float(tk))
        if self.planar and (np.any(vel[..., 2] != 0) or np.any(omg[..., :2] != 0)):
            raise ValueError("2-D wall motions must stay in the x-y plane "
                             "(v_z = 0, omega = (0, 0, w))")
        return vel, omg

    def step(self, n: int = 1):
        """Advance n steps of dt."""
        done = 0
        while done < n:
            m = n - done
            if self.wall_motion:  # the prescribed wall poses of the next steps
                m = min(m, MOTION_CHUNK)
                vel, omg = self._sample_motion(self.t + (done + np.arange(m) + 0.5) * self.dt)
                m_d, m_q = motion_table(self._wall_d, self._wall_q, vel, omg, self.dt)
                m_kin = np.concatenate([vel, omg, self._centre0 + m_d], axis=2)
            else:
                m_d = np.zeros((1, 0, 3))
                m_q = np.zeros((1, 0, 4))
                m_kin = np.zeros((1, 0, 9))
            with self._threads():
                self._advance(m, m_d, m_q, m_kin)
            if self.wall_motion:
                self._wall_d[:] = m_d[-1]
                self._wall_q[:] = m_q[-1]
            done += m
        self.n_steps += n
        self.t += n * self.dt

    def _advance(self, n, m_d, m_q, m_kin):
        """n steps of the numba loop, rebuilding the lists whenever it asks."""
        c, T = self.clumps, self.table
        serial = numba.get_num_threads() == 1
        moving = bool(self.wall_motion)
        done = 0
        resume = False
        while done < n:
            k = integrate.advance(
                n - done, resume, self.dt, self.gravity, self.planar, 0.5 * self.skin,
                c.x, c.q, c.v, c.omega, c.mass, c.inertia, c.material, c.first,
                self.force_ext, self.torque_ext, self.contact_force, self.contact_torque,
                c.offset, c.radius, c.clump, self._s_pos, self._s_pos0, self._disp2,
                self._pair_i, self._pair_j, self._shear, self._touch, self._p_out, self._cp_start,
                self._cp_entry, self.vertices, self.faces, self._planes, self.wall_material,
                self._wc_start, self._wc_face, self._w_count, self._w_key, self._w_n,
                self._w_shear, self._w_f, self._w_t, self._w_en, T.E_star, T.G_star, T.beta,
                T.mu, T.mu_r, self._stats, serial, self._f_grp, self._g_kin,
                m_d[done:] if moving else m_d, m_q[done:] if moving else m_q,
                m_kin[done:] if moving else m_kin,
                self._centre0, self._vert_ref, self._v_grp, self._m_faces, self._vert0)
            self._check_overflow()
            done += k
            resume = done < n
            if resume:
                self._rebuild()

    # ------------------------------------------------------------------ diagnostics
    @property
    def n_contacts(self) -> tuple[int, int]:
        """(sphere-sphere, sphere-wall) contacts in the current state."""
        return int(self._stats[0]), int(self._stats[1])

    @property
    def n_contacts_started(self) -> int:
        """Contacts that began since the start (collisions), counted once each."""
        return int(self._stats[3])

    def energy(self) -> dict:
        """Energies, J: kinetic (translation, rotation), gravity potential
        -sum m g.x, elastic (Hertz normal springs 8/15 E* sqrt(R*) delta^(5/2))
        and their total. Tangential springs and dissipation are not included."""
        c = self.clumps
        kt, kr = c.kinetic_energy()
        pot = -float(np.sum(c.mass * (c.x @ self.gravity)))
        el = float(integrate.elastic_energy(self._touch, self._p_out, self._w_count, self._w_en))
        return {"translational": kt, "rotational": kr, "gravity": pot, "elastic": el,
                "total": kt + kr + pot + el}

    def checksum(self) -> str:
        """SHA-256 of the clump state bytes (x, q, v, omega): equal on every rank
        of a replicated run."""
        c = self.clumps
        h = hashlib.sha256()
        for a in (c.x, c.q, c.v, c.omega):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()
