"""The time loop: builds only the modules a scene needs, steps them, writes what it asks.

One step t^n -> t^n+1 follows DESIGN.md ("One coupled step"); each stage is an
object built only when the scene needs it, and None otherwise:

1. ``dem``         fedem.dem.DEM: the scene's clumps, the mesh boundary as walls;
2. ``projection``  fedem.coupling.Projection: the solid fraction beta (DG0) from
                   the clumps, and the Penalty (u_s, the implicit forcing);
3. ``flow``        vof -> fluid: fedem.vof.two_phase.TwoPhase (a free surface:
                   VOF alpha on the monolithic solver) or fedem.fluid.IPCS (one
                   phase), given the penalty;
4. ``forces``      fedem.coupling.HydroForces: force and torque per clump;
5. diagnostics, output (fields, bodies, gauges, tracks) and checkpoints.

Stages 1-4 of bodies in a fluid are one ``coupling`` (ResolvedCoupling).

The scenes that run: bodies without fluid (``phases.fluid = false``: the DEM
alone), one-phase flow, water/air flow, and bodies in either fluid, stepped
by fedem.coupling.ResolvedCoupling (stages 1-4 in the order above, dt from
the flow's CFL rule and the bodies' travel; the coupling picks the DEM
sub-steps itself, below dem_dt_safety x the Rayleigh step, one in free
flight, so numerics.dem_substeps applies to dry scenes).

Frames: 3-D and planar scenes share the DEM's world frame (planar: discs of
unit depth in the x-y plane). An axisymmetric scene's coordinates are (r, z);
its DEM is 3-D with the symmetry axis the world z axis (the frame of
fedem.coupling.projection): a scene point (r, z) is the world point
(r, 0, z), the clumps are rotated by +90 degrees about x into it, and the
DEM walls are the meridian boundary revolved about the axis
(:func:`revolved_walls`). Outputs (tracks, forces, body files) are written
in the scene's frame.

Restart: a checkpoint holds every array the stages step (the fluid's
velocity and pressure levels and step history, the VOF's alpha, densities
and counters, the DEM's whole state including its contact lists, spring
history and sub-step, the coupling's held force, enclosed-momentum history
and last accelerations) and the loop's own clock; a restarted run rebuilds the same objects
on the same partition and overwrites their state. Time steps are never
shortened to land on output times or on time.end (outputs are written at the
first step at or after each output time; the run ends at the first step at or
after end), so a run to T/2 followed by a restart to T takes exactly the steps
of a run to T: bit for bit on one rank, and for the replicated DEM on any
number. On several ranks the flow continues to round-off only, as two
identical parallel runs already differ by round-off (MUMPS' parallel
factorisation is not reproducible bit for bit).
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from . import diagnostics
from .scene import Box, Expression, Level, Scene, SceneError, evaluate

CHECKPOINT_KEEP = 2  # snapshots kept in out/checkpoint

# PT-SCOTCH partitions the mesh with threads by default, differently from run
# to run (measured: a 20 x 20 square on 2 ranks, three partitions in three
# calls); one thread makes it deterministic, so that a restarted parallel run
# gets back the partition its checkpoint was written on (SCOTCH 7 reads this
# at each partitioning call).
os.environ.setdefault("SCOTCH_PTHREAD_NUMBER", "1")


class RunStopped(RuntimeError):
    """The flow (or a solver) failed: one line saying where; the last good output
    and checkpoint are kept."""


# ============================================================================ building
def build_domain(scene: Scene, comm=MPI.COMM_WORLD):
    """The scene's fedem.mesh.Domain. A flat initial level in a tank is meshed
    conformally (mesh.tank(level=)): a level through cells leaves mixture cells
    whose P1 pressure / DG0 density mismatch sets still water moving."""
    from . import mesh

    d = scene.domain
    if d.builder:
        kw = scene.builder_kwargs()
        init = scene.phases.initial
        top = kw["size"][-1] if d.builder == "tank" else math.inf
        if (d.builder == "tank" and isinstance(init, Level) and "level" not in kw
                and init.level < top):
            kw["level"] = init.level
        return getattr(mesh, d.builder)(**kw, comm=comm)
    return mesh.load(scene.mesh_file(), comm=comm, h=d.params.get("h"),
                     axisymmetric=d.mode == "axisymmetric")


def conditions(scene: Scene, domain) -> list:
    """fedem.fluid boundary conditions for every boundary tag: as the scene says,
    no-slip walls where it says nothing."""
    from . import fluid

    out = []
    for tag in sorted(domain.facet_names):
        bc = scene.boundary.get(tag)
        if bc is None or bc.kind == "no_slip":
            out.append(fluid.NoSlip(tag=tag))
        elif bc.kind == "free_slip":
            out.append(fluid.FreeSlip(tag=tag, gamma=bc.gamma))
        elif bc.kind == "outlet":
            out.append(fluid.Outlet(tag=tag, p=bc.p))
        elif bc.kind == "open_top":
            out.append(fluid.OpenTop(tag=tag, p=bc.p))
        else:
            out.append(fluid.VelocityInlet(tag=tag, value=_inlet(bc.value, tag)))
    return out


def _point_names(x, t: float) -> dict:
    """The names of a scene expression (fedem.scene.evaluate) at points x (2 or 3, N)
    and time t (s): x, y, z (0 for planar points) and t, arrays of N."""
    z = x[2] if len(x) > 2 else np.zeros(x.shape[1])
    return {"x": x[0], "y": x[1], "z": z, "t": np.full(x.shape[1], float(t))}


def _inlet(value, tag: str):
    """A constant tuple, or value(x (3, N), t) -> (gdim, N) of expression strings."""
    if not any(isinstance(c, str) for c in value):
        return tuple(float(c) for c in value)
    key = f"boundary.{tag}.value"

    def u(x, t):
        names = _point_names(x, t)
        return np.stack([evaluate(c, key, names) if isinstance(c, str)
                         else np.full(x.shape[1], float(c)) for c in value])

    return u


def inflow_alpha(scene: Scene) -> dict:
    """{tag: the water fraction entering through the velocity inlet}: a number, or
    alpha(x (gdim, N), t) -> (N,) of the scene's expression (fedem.vof.advection)."""
    out = {}
    for tag, bc in scene.boundary.items():
        if bc.kind != "velocity_inlet":
            continue
        if not isinstance(bc.alpha, str):
            out[tag] = float(bc.alpha)
            continue

        def alpha(x, t, expr=bc.alpha, key=f"boundary.{tag}.alpha"):
            return evaluate(expr, key, _point_names(x, t))

        out[tag] = alpha
    return out


def initial_alpha(scene: Scene, faces) -> np.ndarray:
    """Water fraction per local cell of the scene's phases.initial: the mean of the
    indicator (or of the expression) over sub-sample points of each cell (the 64
    sub-triangle centroids of fedem.vof.measures in 2-D, 84 barycentric-lattice
    points in 3-D)."""
    from .vof import measures

    init = scene.phases.initial

    def alpha(x, y, z):
        if isinstance(init, Level):
            return ((y if faces.gdim == 2 else z) < init.level).astype(float)
        if isinstance(init, Box):
            pts = (x, y) if faces.gdim == 2 else (x, y, z)
            inside = np.ones(np.shape(x), dtype=bool)
            for c, lo, hi in zip(pts, init.lo, init.hi, strict=True):
                inside &= (c >= lo) & (c <= hi)
            return inside.astype(float)
        assert isinstance(init, Expression)
        return evaluate(init.expression, "phases.initial.expression", {"x": x, "y": y, "z": z})

    if faces.gdim == 2:
        return measures.cell_fractions(faces, lambda x, y: alpha(x, y, np.zeros_like(x)))
    n = 6  # interior barycentric lattice of a tetrahedron, equal weights
    lat = np.array([(i, j, k, n - 3 - i - j - k) for i in range(n - 2) for j in range(n - 2 - i)
                    for k in range(n - 2 - i - j)], dtype=float) + 0.75
    lat /= lat.sum(axis=1, keepdims=True)
    p = np.einsum("qk,ckd->cqd", lat, faces.vertices)
    return alpha(p[..., 0], p[..., 1], p[..., 2]).mean(axis=1)


# ============================================================================ state capture
def _function_arrays(objects: dict) -> dict:
    """{obj.attr: local array} of every dolfinx Function held by the given objects."""
    from dolfinx import fem

    out = {}
    for name, obj in objects.items():
        for k, v in sorted(vars(obj).items()):
            if isinstance(v, fem.Function):
                out[f"{name}.{k}"] = v.x.array.copy()
    return out


def _scalars(obj, names, prefix: str) -> dict:
    """{prefix.name: 0-d array} of scalar attributes (None as NaN)."""
    return {f"{prefix}.{k}": np.array(np.nan if getattr(obj, k) is None else getattr(obj, k),
                                      dtype=float) for k in names}


def _set_scalars(obj, names, prefix: str, arrays: dict, ints=()) -> None:
    for k in names:
        v = float(arrays[f"{prefix}.{k}"])
        setattr(obj, k, None if math.isnan(v) else (int(v) if k in ints else v))


FLUID_SCALARS = ("t", "step_count", "dt_prev", "last_cfl")
DEM_SCALARS = ("t", "n_steps", "n_rebuilds", "dt")


def fluid_state(objects: dict, fluid) -> dict:
    """This rank's arrays of a flow: every dolfinx Function the named `objects`
    ({name: solver object}) hold, the clocks of `fluid` (the Navier-Stokes object:
    IPCS or CoupledNS) and its mesh nodes, so that :func:`set_fluid_state` can check
    that a restart has the same mesh and partition."""
    out = _function_arrays(objects) | _scalars(fluid, FLUID_SCALARS, "fluid")
    out["mesh.x"] = fluid.msh.geometry.x.copy()
    return out


def set_fluid_state(objects: dict, fluid, arrays: dict) -> None:
    """Put a :func:`fluid_state` back into the same objects of a run built alike
    (collective: every rank checks its mesh nodes)."""
    from dolfinx import fem

    x = fluid.msh.geometry.x
    same = x.shape == arrays["mesh.x"].shape and np.array_equal(x, arrays["mesh.x"])
    if not diagnostics.global_min(fluid.comm, [float(same)])[0]:
        raise ValueError("checkpoint: this run's mesh or its partition over the ranks "
                         "differs from the checkpoint's (another gmsh version or "
                         "partitioner?); it cannot continue it")
    for name, obj in objects.items():
        for k, v in vars(obj).items():
            key = f"{name}.{k}"
            if isinstance(v, fem.Function) and key in arrays:
                v.x.array[:] = arrays[key]
    _set_scalars(fluid, FLUID_SCALARS, "fluid", arrays, ints=("step_count",))


def coupling_state(coupling) -> dict:
    """{coupling.name: array} of a fedem.coupling.ResolvedCoupling (its held force,
    histories and watch), to be stored beside the :func:`dem_state`."""
    return {f"coupling.{k}": v for k, v in coupling.state().items()}


def set_coupling_state(coupling, arrays: dict) -> None:
    """Put a :func:`coupling_state` back (the keys of `arrays` without the prefix are
    ignored) and renew the solid fraction and rigid velocity of the restored bodies;
    the DEM must be restored first."""
    coupling.set_state({k.partition(".")[2]: v for k, v in arrays.items()
                        if k.startswith("coupling.")})
    coupling.projection.update()  # beta and u_s of the restored clumps
    coupling.penalty.update()


def dem_state(dem) -> dict:
    """Every array of a fedem.dem.DEM and its ClumpSet (positions, velocities,
    contact lists, spring history, wall-contact slots, forces of the last step),
    with the DEM's clock: what a restart needs to continue bit for bit."""
    out = {f"dem.{k}": v.copy() for k, v in vars(dem).items() if isinstance(v, np.ndarray)}
    out |= {f"clumps.{k}": v.copy() for k, v in vars(dem.clumps).items()
            if isinstance(v, np.ndarray)}
    return out | _scalars(dem, DEM_SCALARS, "dem.clock")


def set_dem_state(dem, arrays: dict) -> None:
    """Put a :func:`dem_state` back into a DEM built from the same scene.

    Arrays of the same shape are copied in place: numba compiled the kernels
    for each argument's memory layout (a strided view is another type than a
    contiguous copy, and a new type means minutes of compiling). The per-pair
    result rows ``_p_out`` of ``_p_buf`` that DEM._rebuild slices are sliced again."""
    for key, v in arrays.items():
        owner, _, k = key.partition(".")
        if k.startswith("clock.") or owner not in ("dem", "clumps"):
            continue
        obj = dem.clumps if owner == "clumps" else dem
        cur = getattr(obj, k, None)
        if isinstance(cur, np.ndarray) and cur.shape == v.shape and cur.dtype == v.dtype \
                and cur.flags.writeable:
            cur[...] = v
        else:
            setattr(obj, k, v.copy())
    dem._p_out = dem._p_buf[:len(dem._pair_i)]
    _set_scalars(dem, DEM_SCALARS, "dem.clock", arrays, ints=("n_steps", "n_rebuilds"))


# ============================================================================ stages
class Flow:
    """Stage 3 (vof -> fluid): the scene's flow solver with a common face.

    solver: TwoPhase (a free surface) or IPCS (one phase); fluid: the
    Navier-Stokes object (u, p, t, step_count); vof: the Advection or None;
    penalty: the fedem.coupling.Penalty of bodies in the fluid, or None."""

    def __init__(self, scene: Scene, domain, penalty=None):
        import ufl

        from . import _dolfinx, fluid

        t, n = scene.time, scene.numerics
        ts = fluid.TimeStepping(dt=t.dt, cfl=t.cfl, dt_min=t.dt_min, dt_max=t.dt_max)
        conds = conditions(scene, domain)
        water, air = scene.phases.water, scene.phases.air
        if scene.two_phase:
            from .vof import sharpening
            from .vof.two_phase import Phases, TwoPhase

            # what the water/air solver cannot take is refused, not ignored
            if n.petsc:
                raise SceneError("numerics.petsc", "the water/air solver (monolithic, "
                                 "MUMPS) takes no momentum/pressure/correction options")
            if n.degree != 2:
                raise SceneError("numerics.degree", f"the water/air solver is P2/P1; got "
                                 f"{n.degree}")

            thinc = sharpening.THINC(beta=n.vof_sharpening) if n.vof_sharpening > 0 else None
            self.solver = TwoPhase(domain, conds, gravity=scene.g, time_stepping=ts,
                                   phases=Phases(rho_water=water.rho, rho_air=air.rho,
                                                 mu_water=water.mu, mu_air=air.mu),
                                   sharpening=thinc, vof_cfl=n.vof_cfl, penalty=penalty,
                                   reuse_lu=n.reuse_lu, air_cfl=t.air_cfl,
                                   linear=scene.linear_solver(),
                                   gravity_form=scene.gravity_form(),
                                   inertia=scene.inertia(),
                                   alpha_inflow=inflow_alpha(scene))
            self.fluid, self.vof = self.solver.fluid, self.solver.vof
            self.solver.set_initial(initial_alpha(scene, self.vof.faces))
        else:
            self.solver = self.fluid = fluid.IPCS(
                domain, conds, rho=water.rho, mu=water.mu, gravity=scene.g,
                time_stepping=ts, petsc=n.petsc or None, degree=n.degree, penalty=penalty,
                convection=scene.convection())
            self.vof = None
            self.fluid.hydrostatic_pressure()
        f = self.fluid  # the kinetic energy, for the density the solver updates in place
        w = 2.0 * math.pi * f.r if f.axisymmetric else 1.0  # revolved, as the volume
        self._kinetic = _dolfinx.form(0.5 * f.rho * ufl.inner(f.u, f.u) * w * f.dx)

    def next_dt(self) -> float:
        return self.solver.next_dt()

    def step(self, dt: float):
        """Advance over dt (s)."""
        return self.solver.step(dt)

    def drift(self) -> float:
        """Relative water-volume change since t = 0 (NaN without a free surface)."""
        if self.vof is None:
            return math.nan
        V = self.vof.volume()
        return (V - self.vof.volume0) / self.vof.volume0

    def kinetic_energy(self) -> float:
        """The fluid's kinetic energy 1/2 int rho |u|^2 (J; planar: per metre of depth;
        axisymmetric: of the revolved domain), over all ranks (collective)."""
        from dolfinx import fem

        return self.fluid.comm.allreduce(fem.assemble_scalar(self._kinetic))

    def functions(self) -> dict:
        out = {"u": self.fluid.u, "p": self.fluid.p}
        if self.vof is not None:
            out["alpha"] = self.vof.alpha
        return out

    def _objects(self) -> dict:
        if self.vof is None:
            return {"fluid": self.fluid}
        out = {"fluid": self.fluid, "vof": self.vof, "two_phase": self.solver,
               "fluxes": self.solver.fluxes}
        potential = getattr(self.solver, "potential", None)
        if potential is not None:  # the interface gravity potential: its solve starts
            out["potential"] = potential  # from the last phi
        return out

    def state(self) -> dict:
        """This rank's arrays and clocks of the flow, with its mesh nodes (to check
        that a restart has the same mesh and partition)."""
        out = fluid_state(self._objects(), self.fluid)
        if self.vof is not None:
            c = dataclasses.asdict(self.vof.counters)
            out |= {f"vof.counters.{k}": np.array(v, dtype=float) for k, v in c.items()}
            out |= _scalars(self.vof, ("t", "volume0"), "vof")
        return out

    def set_state(self, arrays: dict) -> None:
        """Put a :meth:`state` back (collective; the same mesh and partition)."""
        set_fluid_state(self._objects(), self.fluid, arrays)
        if self.vof is not None:
            c = self.vof.counters
            for f in dataclasses.fields(c):
                v = float(arrays[f"vof.counters.{f.name}"])
                setattr(c, f.name, int(v) if isinstance(getattr(c, f.name), int) else v)
            _set_scalars(self.vof, ("t", "volume0"), "vof", arrays)


#: azimuthal segments of the revolved DEM walls of an axisymmetric scene: the
#: outer wall is a 16-gon (inscribed radius 0.981 R), where a body on the axis
#: never reaches; horizontal walls, which it does reach, are exact
REVOLVE_SEGMENTS = 16

#: the rotation from an axisymmetric scene's frame ((r, z) in the x-y plane) to the
#: DEM's world frame (r, 0, z): +90 degrees about x, (x, y, z) -> (x, -z, y)
AXISYMMETRIC_ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def scene_clumps(scene: Scene):
    """(ClumpSet, materials) of the scene in the DEM's world frame: as placed for
    3-D and planar scenes, rotated into (r, 0, z) for axisymmetric ones."""
    cs, mats, _ = scene.clumps()
    if scene.domain.mode == "axisymmetric":
        R = AXISYMMETRIC_ROTATION
        cs.x[:] = cs.x @ R.T
        cs.v[:] = cs.v @ R.T
        cs.omega[:] = cs.omega @ R.T
        s = math.sqrt(0.5)  # q_R (w, x, y, z) composed before each clump's own rotation
        w, x, y, z = cs.q.T.copy()
        cs.q[:] = np.stack([s * (w - x), s * (x + w), s * (y - z), s * (z + y)], axis=1)
    return cs, mats


def to_scene_frame(scene: Scene, a: np.ndarray) -> np.ndarray:
    """World vectors (n, 3) in the scene's components (n, gdim): (r, z) = (x, z)
    in axisymmetric scenes, the first gdim otherwise."""
    if scene.domain.mode == "axisymmetric":
        return a[:, [0, 2]]
    return a[:, : scene.gdim]


def revolved_walls(vertices: np.ndarray, faces: np.ndarray,
                   n: int = REVOLVE_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """The triangles (world frame, m) of the meridian segments (vertices (nv, 3)
    as (r, z, 0), faces (nf, 2)) revolved about the z axis in n sectors; segments
    on the axis are dropped, a segment with one end on the axis becomes a fan."""
    r, z = vertices[:, 0], vertices[:, 1]
    on_axis = np.abs(r) <= 1e-12 * max(float(np.abs(vertices).max()), 1e-300)
    th = 2.0 * np.pi * np.arange(n) / n
    ring = np.stack([r[:, None] * np.cos(th), r[:, None] * np.sin(th),
                     np.broadcast_to(z[:, None], (len(r), n))], axis=-1)  # (nv, n, 3)
    idx = np.arange(len(r) * n).reshape(len(r), n)
    idx[on_axis] = idx[on_axis][:, :1]  # one vertex for a point on the axis
    k, k1 = np.arange(n), (np.arange(n) + 1) % n
    tris = []
    for a, b in faces:
        if on_axis[a] and on_axis[b]:
            continue
        if on_axis[a]:
            tris.append(np.stack([idx[a, k], idx[b, k], idx[b, k1]], axis=1))
        elif on_axis[b]:
            tris.append(np.stack([idx[a, k], idx[b, k], idx[a, k1]], axis=1))
        else:
            tris.append(np.stack([idx[a, k], idx[b, k], idx[b, k1]], axis=1))
            tris.append(np.stack([idx[a, k], idx[b, k1], idx[a, k1]], axis=1))
    tris = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    used, inv = np.unique(tris, return_inverse=True)
    return ring.reshape(-1, 3)[used].copy(), inv.reshape(-1, 3).astype(np.int64)


def build_dem(scene: Scene, domain, dt: float, clumps=None, materials=None,
              comm=MPI.COMM_WORLD):
    """Stage 1: the DEM of the scene's bodies (clumps, materials: scene_clumps(scene)
    by default), with the whole mesh boundary as its walls (one wall material: the
    first body's; revolved about the axis in axisymmetric scenes), sub-step dt /
    dem_substeps. On several ranks (each replicates the DEM, the ranks fill the
    cores) it runs on one thread; small scenes run on one anyway
    (fedem.dem.solver.THREADS_MIN_SPHERES). In a fluid the sub-step is also capped
    by the DEM's critical step (the coupling re-picks it each step)."""
    import numba

    from .dem import DEM

    if clumps is None:
        clumps, materials = scene_clumps(scene)
    if comm.size > 1:
        numba.set_num_threads(1)
    g = np.zeros(3)
    g[: scene.gdim] = scene.g
    walls = (domain.walls.vertices, domain.walls.faces)
    if scene.domain.mode == "axisymmetric":
        g = AXISYMMETRIC_ROTATION @ g
        walls = revolved_walls(*walls)
    sub = dt / scene.numerics.dem_substeps
    wet = scene.phases.fluid
    # in a fluid the coupling picks the sub-steps itself every step (below the critical
    # step), so the first one only has to be admissible: the DEM's own limit caps it
    dem = DEM(clumps, materials, walls=walls, wall_material=0, gravity=g,
              dt=None if wet else sub, dt_safety=scene.numerics.dem_dt_safety)
    if wet:
        dem.dt = min(dem.dt, sub)
    return dem


# ============================================================================ progress
class Progress:
    """Rank 0's progress: a redrawn bar on a terminal (at most 5 times a second),
    plain lines at each output time otherwise (CI logs)."""

    def __init__(self, end: float, t0: float, stream=None, enabled: bool = True):
        self.stream = stream or sys.stdout
        self.enabled = enabled
        self.tty = enabled and self.stream.isatty()
        self.end, self.t0 = end, t0
        self.wall0 = time.perf_counter()
        self._last = 0.0

    def line(self, t, dt, cfl, drift, vmax) -> str:
        wall = time.perf_counter() - self.wall0
        rate = (t - self.t0) / wall if wall > 0 else 0.0
        eta = (self.end - t) / rate if rate > 0 else math.inf
        eta = max(eta, 0.0)
        eta_s = "?" if not math.isfinite(eta) else time.strftime("%H:%M:%S", time.gmtime(eta))
        parts = [f"t {t:.4g}/{self.end:g} s", f"dt {dt:.3g} s"]
        if not math.isnan(cfl):
            parts.append(f"CFL {cfl:.3g}")
        if not math.isnan(drift):
            parts.append(f"dV/V {drift:+.1e}")
        if not math.isnan(vmax):
            parts.append(f"v_body {vmax:.3g} m/s")
        parts.append(f"ETA {eta_s}")
        return "  ".join(parts)

    def update(self, t, dt, cfl, drift, vmax, output: bool) -> None:
        if not self.enabled:
            return
        if self.tty:
            now = time.perf_counter()
            if now - self._last < 0.2 and not output:
                return
            self._last = now
            frac = min(max(t / self.end, 0.0), 1.0)
            bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
            self.stream.write(f"\r[{bar}] {self.line(t, dt, cfl, drift, vmax)}\x1b[K")
            self.stream.flush()
        elif output:
            print(self.line(t, dt, cfl, drift, vmax), file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
            self.tty = False  # once


# ============================================================================ simulation
class Simulation:
    """A scene's run: builds the stages it needs (see the module docstring).

    scene: a Scene (validated here); out: the output directory (fields/,
    bodies/, series.csv, checkpoint/); restart: a checkpoint directory (or a
    run's output directory holding checkpoint/) to continue from; progress:
    show the progress bar (rank 0). Prints the model line (with its hint) on
    rank 0 at start. Raises SceneError for scenes it cannot run.
    """

    def __init__(self, scene: Scene, out="out", *, restart=None, progress: bool = True,
                 comm=MPI.COMM_WORLD):
        scene.validate()
        self.scene, self.comm = scene, comm
        self.out = Path(out)
        self.rank0 = comm.rank == 0
        self.show_progress = progress
        ckpt = self._read_restart(restart) if restart is not None else None
        self._say(scene.model())
        self.domain = build_domain(scene, comm)
        self.dt_fixed = scene.time.dt if scene.time.dt is not None else scene.time.dt_max
        self.projection = self.penalty = self.forces = self.coupling = None
        clumps, materials = scene_clumps(scene) if scene.bodies else (None, None)
        if scene.bodies and scene.phases.fluid:
            from .coupling import Penalty, Projection

            self.projection = Projection(self.domain, clumps)
            self.penalty = Penalty(self.projection, kappa=scene.numerics.kappa)
        self.flow = Flow(scene, self.domain, self.penalty) if scene.phases.fluid else None
        self.dem = (build_dem(scene, self.domain, self._dem_dt0(), clumps, materials, comm)
                    if scene.bodies else None)
        if self.projection is not None:
            from .coupling import ResolvedCoupling

            self.coupling = ResolvedCoupling(
                self.dem, self.projection, self.penalty, self.flow.solver,
                virtual_mass=scene.numerics.virtual_mass, rho_fluid=scene.phases.water.rho)
            self.forces = self.coupling.forces
        self.t, self.step_count, self.n_out, self.segment = 0.0, 0, 0, 0
        self.last_dt, self.last_cfl, self.last_substeps = 0.0, 0.0, 0
        self._out_step = self._ck_step = -1  # the steps of the last output and checkpoint
        if ckpt is not None:
            self._restore(ckpt)
        self.checkpoint_dir = self.out / "checkpoint"
        self._open_outputs(restart_time=self.t if ckpt is not None else None)

    # ------------------------------------------------------------------ helpers
    def _say(self, text: str) -> None:
        if self.rank0:
            print(text, flush=True)

    def _dem_dt0(self) -> float:
        return self.flow.next_dt() if self.flow is not None else self.dt_fixed

    def _read_restart(self, restart):
        from .io import checkpoint

        root = Path(restart)
        # rank 0 decides (checkpoint.read trusts its view of the directory too)
        if self.comm.bcast((root / "checkpoint" / checkpoint.LATEST).is_file()
                           if self.comm.rank == 0 else None, root=0):
            root = root / "checkpoint"
        ck = checkpoint.read(root, self.comm)
        old = Scene.from_toml(ck.scene).to_dict()
        new = self.scene.to_dict()
        changed = []
        for dotted in RESTART_MAY_CHANGE:
            part, name = dotted.split(".")
            a, b = old.get(part, {}).pop(name, None), new.get(part, {}).pop(name, None)
            if a != b and dotted != "time.end":
                changed.append(f"{dotted} {a} -> {b}")
        key = _first_difference(old, new, "")
        if key is not None:
            raise SceneError(key or "scene", f"differs from the scene of checkpoint {ck.path}; "
                             "a restart continues the same scene (it may change only "
                             f"{', '.join(RESTART_MAY_CHANGE)})")
        if changed and self.comm.rank == 0:
            print(f"restart with {', '.join(changed)}: the run goes on from the checkpoint, "
                  "no longer bit for bit with one that never stopped", flush=True)
        return ck

    # ------------------------------------------------------------------ outputs
    def _open_outputs(self, restart_time) -> None:
        from .io import BodyWriter, TimeSeries
        from .io.fields import FieldWriter
        from .io.gauges import WaveGauges, gauge_points

        o, gdim = self.scene.output, self.scene.gdim
        if self.rank0:
            self.out.mkdir(parents=True, exist_ok=True)
            from .io.atomic import write_text

            write_text(self.out / "scene.toml", self.scene.to_toml())
        self.comm.Barrier()
        self.fields = None
        if self.flow is not None and o.fields:
            funcs = self.flow.functions()
            if self.projection is not None:
                funcs["beta"] = self.projection.beta
            self.fields = FieldWriter(self.out / "fields", self.domain.mesh, funcs, o.fields,
                                      self.segment)
        self.bodies = None
        if self.dem is not None and o.bodies:
            self.bodies = BodyWriter(self.out / "bodies", restart_time=restart_time,
                                     comm=self.comm)
        self.gauges = None
        cols = ["dt", "cfl"] + (["fluid_energy"] if self.flow is not None else [])
        if self.flow is not None and self.flow.vof is not None:
            cols += ["volume", "drift"]
            if o.gauges:
                pts, names = gauge_points(o.gauges, gdim)
                f = self.flow.vof.faces
                size = float(np.ptp(self.domain.walls.vertices, axis=0).max())
                self.gauges = WaveGauges(f.vertices[: f.n_owned], pts, names, self.comm, size)
                cols += [f"eta_{n}" for n in names]
        if self.dem is not None:
            cols += ["max_body_speed", "dem_energy"]
            if self.coupling is not None:
                cols += ["dem_substeps"]
            for k in o.tracks:
                cols += self._track_columns(k)
        self.series = TimeSeries(self.out / "series.csv", cols, restart_time=restart_time,
                                 comm=self.comm)

    def _axes(self) -> tuple[str, str]:
        """(position/force component names, angular ones) in the scene's frame."""
        mode = self.scene.domain.mode
        if mode == "axisymmetric":  # the bodies sit on the axis and do not spin
            return "rz", ""
        return ("xy", "z") if mode == "planar" else ("xyz", "xyz")

    def _track_columns(self, k: int) -> list:
        axes, rot = self._axes()
        cols = [f"body{k}_{a}" for a in axes] + [f"body{k}_v{a}" for a in axes]
        cols += [f"body{k}_w{a}" for a in rot]
        if self.coupling is not None:
            cols += [f"body{k}_F{a}" for a in axes] + [f"body{k}_T{a}" for a in rot]
        return cols

    def row(self) -> dict:
        """The time-series values now (collective): dt (s), CFL, the fluid's kinetic
        energy (J; planar: per metre), water volume (m^3, m^2 in 2-D) and drift,
        gauge elevations (m), max body speed (m/s), DEM energy (J), the DEM
        sub-steps of the last coupled step, tracked clumps' centre (m), velocity
        (m/s), angular velocity (rad/s) and, in a fluid, the hydrodynamic force
        (N; planar: per metre of depth) and torque (N m) on them, all in the
        scene's frame."""
        r = {"dt": self.last_dt, "cfl": self.last_cfl}
        if self.flow is not None:
            r["fluid_energy"] = self.flow.kinetic_energy()
        if self.flow is not None and self.flow.vof is not None:
            v = self.flow.vof
            r["volume"] = v.volume()
            r["drift"] = (r["volume"] - v.volume0) / v.volume0
            if self.gauges is not None:
                eta = self.gauges.read(v.cell_values()[: v.faces.n_owned])
                r |= {f"eta_{n}": e for n, e in zip(self.gauges.names, eta, strict=True)}
        if self.dem is not None:
            c = self.dem.clumps
            r["max_body_speed"] = self.max_body_speed()
            r["dem_energy"] = self.dem.energy()["total"]
            if self.coupling is not None:
                r["dem_substeps"] = self.last_substeps
            axes, rot = self._axes()
            tracks = list(self.scene.output.tracks)
            vec = {"": c.x, "v": c.v}
            if self.forces is not None:
                vec["F"] = self.forces.force
            for name, a in vec.items():
                a = to_scene_frame(self.scene, a[tracks])
                for j, k in enumerate(tracks):
                    r |= {f"body{k}_{name}{ax}": a[j, i] for i, ax in enumerate(axes)}
            ang = {"w": c.omega} | ({"T": self.forces.torque} if self.forces is not None else {})
            for name, a in ang.items():
                for k in tracks:
                    r |= {f"body{k}_{name}{ax}": a[k, "xyz".index(ax)] for ax in rot}
        return r

    def write_output(self) -> None:
        """Fields, bodies and a time-series row at the current time (collective)."""
        self._out_step = self.step_count
        if self.fields is not None:
            self.fields.write(self.t)
        if self.bodies is not None:
            from .io.bodies import sphere_state

            st = sphere_state(self.dem.clumps)
            if self.scene.domain.mode == "axisymmetric":  # in the mesh's (r, z, 0)
                for k in ("centres", "velocity"):
                    st[k] = st[k] @ AXISYMMETRIC_ROTATION
            self.bodies.write(self.t, **st)
        self.series.append(self.t, self.row())

    def max_body_speed(self) -> float:
        """max |v| over the clumps' centres of mass (m/s), NaN without bodies."""
        if self.dem is None or self.dem.clumps.n_clumps == 0:
            return math.nan
        return float(np.sqrt((self.dem.clumps.v ** 2).sum(axis=1)).max())

    # ------------------------------------------------------------------ checkpoints
    def write_checkpoint(self) -> Path:
        """Checkpoint the whole state (collective, atomic; keeps the newest two)."""
        from .io import checkpoint

        self._ck_step = self.step_count
        fields = self.flow.state() if self.flow is not None else {}
        if self.flow is not None and self.flow.vof is not None:
            # a kept LU is renewed here, as a restart's first step renews it: bit for bit
            self.flow.fluid.refactor()
        dem = dem_state(self.dem) if self.dem is not None else None
        if self.coupling is not None:
            dem |= coupling_state(self.coupling)
        info = {"t": self.t, "step": self.step_count, "n_out": self.n_out,
                "segment": self.segment, "last_dt": self.last_dt, "last_cfl": self.last_cfl}
        return checkpoint.write(self.checkpoint_dir, t=self.t, step=self.step_count,
                                fields=fields, dem=dem,
                                scene=self.scene.to_toml(), info=info, comm=self.comm,
                                keep=CHECKPOINT_KEEP)

    def _restore(self, ck) -> None:
        if self.flow is not None:
            self.flow.set_state(ck.fields)
        if self.dem is not None:
            set_dem_state(self.dem, ck.dem)
        if self.coupling is not None:
            set_coupling_state(self.coupling, ck.dem)
        i = ck.info
        self.t, self.step_count, self.n_out = float(i["t"]), int(i["step"]), int(i["n_out"])
        self.last_dt, self.last_cfl = float(i["last_dt"]), float(i["last_cfl"])
        self.segment = int(i["segment"]) + 1
        self._ck_step = self._out_step = self.step_count
        self._say(f"restart from {ck.path} at t = {self.t:.6g} s (step {self.step_count})")

    # ------------------------------------------------------------------ stepping
    def next_dt(self) -> float:
        """dt (s) of the next step: the coupling's (the flow's CFL rule and the bodies'
        travel), the flow's, or the fixed dt without fluid."""
        if self.coupling is not None:
            return self.coupling.next_dt()
        return self.flow.next_dt() if self.flow is not None else self.dt_fixed

    def step(self) -> None:
        """One step t^n -> t^n+1 through the stages the scene has."""
        if self.coupling is not None:  # dem -> projection -> (vof) -> fluid -> forces
            s = self.coupling.step()
            self.t, self.last_cfl, self.last_dt = s.t, s.cfl, s.dt
            self.last_substeps = s.dem_substeps
            self.step_count += 1
            return
        dt = self.next_dt()
        if self.dem is not None:
            n = self.scene.numerics.dem_substeps
            self.dem.dt = dt / n
            self.dem.step(n)
        if self.flow is not None:
            info = self.flow.step(dt)
            self.t, self.last_cfl = self.flow.fluid.t, info.cfl
        else:
            self.t += dt
        self.last_dt = dt
        self.step_count += 1

    def _output_due(self) -> bool:
        tol = 1e-9 * self.scene.output.interval
        return self.t >= self.n_out * self.scene.output.interval - tol

    def run(self) -> dict:
        """Step to time.end: output at the first step at or after each multiple of
        output.interval (and a checkpoint with it), a final checkpoint at the end.
        SIGINT (Ctrl-C) or SIGTERM: checkpoint and return with reason "interrupted".
        A failing solver: RunStopped (one line), last output and checkpoint kept.
        Returns {t, steps, wall_s, reason, checkpoint}."""
        end = self.scene.time.end
        tol = 1e-9 * max(self.last_dt, self.next_dt())
        bar = Progress(end, self.t, enabled=self.show_progress and self.rank0)
        flag = {"stop": 0}
        handlers = self._install_signals(flag)
        wall0 = time.perf_counter()
        reason, ck = "end", None
        try:
            if self.step_count == 0 and self._output_due():  # the initial state
                self.write_output()
                self.n_out += 1
                ck = self.write_checkpoint()
            while self.t < end - tol:
                try:
                    self.step()
                except Exception as e:
                    if not _is_solver_failure(e):
                        raise
                    bar.close()
                    last = self.checkpoint_dir if (self.checkpoint_dir / "LATEST").exists() \
                        else None
                    where = f"; last checkpoint in {last}" if last else ""
                    msg = str(e).splitlines()[0]
                    if self.coupling is not None:  # name the scene's key
                        msg = msg.replace("virtual_mass = ", "numerics.virtual_mass = ")
                    if "t = " not in msg:  # the fluid's messages name step, time and CFL
                        msg += f" (step {self.step_count + 1} from t = {self.t:.6g} s)"
                    raise RunStopped(f"run stopped: {msg}{where}") from None
                out = self._output_due()
                drift = self.flow.drift() if self.flow is not None else math.nan
                cfl = self.last_cfl if self.flow is not None else math.nan
                bar.update(self.t, self.last_dt, cfl, drift, self.max_body_speed(), out)
                if out:
                    self.write_output()
                    while self._output_due():
                        self.n_out += 1
                    ck = self.write_checkpoint()
                stop = diagnostics.global_max(self.comm, [float(flag["stop"])])[0]
                if stop:
                    reason = "interrupted"
                    break
            if reason == "end" and self._out_step != self.step_count:
                self.write_output()  # the final state, between two output times
            if self._ck_step != self.step_count:
                ck = self.write_checkpoint()
        finally:
            bar.close()
            self._restore_signals(handlers)
            self.close()
        return {"t": self.t, "steps": self.step_count, "wall_s": time.perf_counter() - wall0,
                "reason": reason, "checkpoint": str(ck)}

    def _install_signals(self, flag: dict):
        import threading

        if threading.current_thread() is not threading.main_thread():
            return {}

        def handler(signum, frame):
            if flag["stop"]:  # a second Ctrl-C: stop at once
                raise KeyboardInterrupt
            flag["stop"] = signum

        return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

    @staticmethod
    def _restore_signals(handlers: dict) -> None:
        for s, h in handlers.items():
            signal.signal(s, h)

    def close(self) -> None:
        if self.fields is not None:
            self.fields.close()
            self.fields = None
        self.series.close()


def _is_solver_failure(e: Exception) -> bool:
    """A blown-up flow or a failed linear solve (fluid, VOF fluxes)."""
    from .fluid.ipcs import SolverDivergedError

    return isinstance(e, SolverDivergedError) or (
        isinstance(e, RuntimeError) and "solve failed" in str(e))


#: what a restart may change: when the run ends, and the step controls that a stopped
#: run's message names (a shorter dt, more virtual mass), so that its advice can be
#: followed from the last checkpoint; the state the checkpoint holds stays the same
RESTART_MAY_CHANGE = ("time.end", "time.cfl", "time.air_cfl", "time.dt_max", "time.dt_min",
                      "numerics.virtual_mass")


def _first_difference(a, b, key: str):
    """The dotted key of the first difference between two plain-data scenes, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{key}.{k}" if key else k
            d = _first_difference(a[k], b[k], f"{key}.{k}" if key else k)
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _first_difference(x, y, f"{key}[{i}]")
            if d is not None:
                return d
        return None
    return None if a == b else key


def run(scene: Scene | str | os.PathLike, out="out", *, restart=None,
        progress: bool = True) -> dict:
    """Run a scene (a Scene or a TOML path) to its end; see :class:`Simulation`."""
    if not isinstance(scene, Scene):
        scene = Scene.from_toml(Path(scene))
    return Simulation(scene, out, restart=restart, progress=progress).run()
