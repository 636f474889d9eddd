"""DEM deposition benchmark (issue 4): a pour into a box, speed against LIGGGHTS.

N spheres (R = 1 mm, rho = 2500 kg/m^3, E = 5 MPa, nu = 0.3, e = 0.5,
mu = 0.5) start at rest on a non-overlapping square lattice (pitch 2.2 R,
jittered by +-0.05 R across) in an open box 40 R wide whose floor and sides
are 10 wall triangles, and fall under gravity; dt = 20 % of the Rayleigh
step. The same pour is run with 3-sphere clumps (equilateral triangles of
side 1.2 R, random orientations) of the same total sphere count. Every
case runs single-threaded and, if the kernels have a threaded path, on 2
numba threads (scenes below ``fedem.dem.solver.THREADS_MIN_SPHERES``
run on one whatever the count: ``threads_used``); the two states must be
bit-identical.

Speed: body-steps/s and sphere-steps/s of ``DEM.step`` (wall time, JIT
compiled beforehand). ``--peer liggghts`` runs the sphere case in LIGGGHTS
3.8 (Debian's ``liggghts``, installed if missing) right after fedem's
single-threaded run of the same N, with the same particles (read from a
data file), material, dt, skin, mesh walls (an STL of the same triangles)
and step count, and divides by its "Loop time"; without it the ratio is
taken against 4.0e6 sphere-steps/s, the middle of the 3-6 M range measured
for LIGGGHTS on this kind of machine (``peer_measured`` false). The CPU
time of fedem's run and of the whole LIGGGHTS process (set-up included)
ride along, for runs on a loaded machine.

Physics check (``error``): the settled bed. Two sphere pours, N_a and N_b
(quick 1000 and 2000, full 1000 and 10000), run until they are at rest
(mean kinetic energy per sphere below 1e-3 m g R); the height of a uniform
bed with the same centroid is H = 2 z_c (z_c the mean sphere height). The
floor layer and the rough top add the same offset to both, so the slope
gives the solid fraction of the bed,

    phi = (N_b - N_a) V_sphere / (A (H_b - H_a)),    A = (40 R)^2,

and ``error`` = |phi / 0.60 - 1| against the random loose packing of poured
frictional spheres (Onoda & Liniger 1990, Phys. Rev. Lett. 64, 2727).
``ok``: both pours settled, phi in [0.52, 0.64] (the band allows for the
looser layers along the four side walls, about 10 % of the section) and
the states of 1 and 2 threads bit-identical. The timed runs also report
the mean height z_c after their steps, and so does LIGGGHTS, so the two
codes can be compared on the same pour.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from benchmarks._common import parse, report
from benchmarks.peers import liggghts
from fedem import dem

R, RHO, E, NU, E_REST, MU = 1e-3, 2500.0, 5e6, 0.3, 0.5, 0.5
G = 9.81
WIDTH = 40 * R
PITCH = 2.2 * R  # lattice pitch of the spheres
PEER_DEFAULT = 4.0e6  # LIGGGHTS sphere-steps per CPU-second, middle of 3-6 M
PHI_RLP, PHI_BAND = 0.60, (0.52, 0.64)
REST = 1e-3  # mean kinetic energy per body at rest, in m g R

LEVELS = {
    # timed: N -> steps (the first part of the pour, all cases the same
    # physical time per N); settle: the two sphere pours of the bed check
    # (quick: 0.1 s of pour, impact and compaction included)
    "quick": {"timed": {1000: 4000, 10000: 4000}, "settle": (1000, 2000)},
    "full": {"timed": {1000: 6000, 10000: 12000, 50000: 4000}, "settle": (1000, 10000)},
}
SETTLE_MAX_STEPS = 40000
TARGET_N = 10000


def trimer() -> dem.Template:
    """Three spheres of radius R on an equilateral triangle of side 1.2 R."""
    a = 1.2 * R / math.sqrt(3)
    c = [[a * math.cos(t), a * math.sin(t), 0.0] for t in (0, 2 * math.pi / 3, 4 * math.pi / 3)]
    return dem.from_spheres(np.array(c), [R, R, R])


def lattice(n: int, pitch: float, z0: float, seed: int = 1):
    """n points on square layers of pitch >= `pitch` across the box, from z0 up,
    jittered by +-0.05 R in x and y (no overlaps). Returns (n, 3) m."""
    k = int(WIDTH // pitch)
    g = (np.arange(k) + 0.5) * WIDTH / k
    layers = -(-n // (k * k))
    X = np.array([[x, y, z0 + pitch * m] for m in range(layers) for y in g for x in g])[:n]
    X[:, :2] += np.random.default_rng(seed).uniform(-0.05 * R, 0.05 * R, (n, 2))
    return X


def box_walls(height: float):
    """Open box [0, W]^2 x [0, height]: floor and 4 sides, 2 triangles each."""
    W, H = WIDTH, height
    V = np.array([[0, 0, 0], [W, 0, 0], [W, W, 0], [0, W, 0],
                  [0, 0, H], [W, 0, H], [W, W, H], [0, W, H]], dtype=float)
    F = np.array([[0, 2, 1], [0, 3, 2],  # floor, normals up (walls are two-sided anyway)
                  [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                  [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return V, F


def scene(N: int, kind: str) -> dem.DEM:
    """The pour of N spheres as single spheres or as N // 3 trimers."""
    mat = dem.Material(E=E, nu=NU, e=E_REST, mu=MU)
    if kind == "spheres":
        X = lattice(N, PITCH, 1.2 * R)
        cs = dem.ClumpSet.from_templates(dem.sphere(R), X, density=RHO)
    else:
        t = trimer()
        pitch = 2 * t.r_bound + 0.2 * R
        X = lattice(N // 3, pitch, 0.5 * pitch)
        q = np.random.default_rng(2).normal(size=(len(X), 4))
        cs = dem.ClumpSet.from_templates(t, X, orientation=q, density=RHO)
    top = cs.sphere_positions()[:, 2].max() + cs.radius.max()
    return dem.DEM(cs, mat, walls=box_walls(top + 2 * R))


def bed(x, v, mass, volume):
    """(z_c m, mean kinetic energy per body / (m g R)): z_c = the volume-weighted
    mean height of the bodies (the bed's centroid)."""
    zc = float(np.sum(volume * x[:, 2]) / np.sum(volume))
    ke = 0.5 * np.sum(mass * np.sum(v * v, axis=1)) / len(mass)
    return zc, float(ke / (np.mean(mass) * G * R))


def settle(N: int) -> dict:
    """Pour N spheres until at rest: (steps, H = 2 z_c m, settled)."""
    d = scene(N, "spheres")
    c = d.clumps
    t0 = time.perf_counter()
    zc, ke = bed(c.x, c.v, c.mass, c.volume)
    while d.n_steps < SETTLE_MAX_STEPS:
        d.step(500)
        zc, ke = bed(c.x, c.v, c.mass, c.volume)
        if ke < REST and d.n_steps >= 2000:
            break
    return {"N": N, "steps": d.n_steps, "wall_s": round(time.perf_counter() - t0, 2),
            "H": 2 * zc, "ke_over_mgR": ke, "settled": bool(ke < REST),
            "phi_centroid": N * 4 / 3 * math.pi * R ** 3 / (WIDTH * WIDTH * 2 * zc)}


def threaded() -> bool:
    """Whether the DEM kernels have a threaded (numba prange) path."""
    return bool(getattr(dem, "THREADED", False))


def warm_up():
    """Compile (or load) every kernel on a tiny pour, outside the timings."""
    for kind in ("spheres", "clumps"):
        scene(60, kind).step(20)


def run_fedem(N: int, kind: str, steps: int, threads: int) -> dict:
    numba.set_num_threads(threads)
    d = scene(N, kind)
    t0, c0 = time.perf_counter(), time.process_time()
    d.step(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    c = d.clumps
    zc, ke = bed(c.x, c.v, c.mass, c.volume)
    # a small scene runs on one thread whatever the count (fedem.dem.solver)
    used = 1 if c.n_spheres < getattr(dem.solver, "THREADS_MIN_SPHERES", 0) else threads
    return {"N": N, "kind": kind, "threads": threads, "threads_used": used,
            "clumps": c.n_clumps, "steps": steps,
            "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
            "body_steps_per_s": c.n_clumps * steps / wall,
            "sphere_steps_per_s": c.n_spheres * steps / wall, "rebuilds": d.n_rebuilds,
            "contacts": list(d.n_contacts), "z_c": zc, "ke_over_mgR": ke,
            "checksum": d.checksum()[:16]}


# --------------------------------------------------------------------------- LIGGGHTS
LIGGGHTS_IN = """\
# fedem benchmarks/dem_deposition.py: the sphere pour of fedem, same particles
{header}{material}pair_style gran {model}
pair_coeff * *
timestep {dt!r}
fix gravi all gravity {g} vector 0.0 0.0 -1.0
fix cad all mesh/surface file box.stl type 1
fix walls all wall/gran {model} mesh n_meshes 1 meshes cad
fix integr all nve/sphere
thermo_style custom step atoms ke
thermo {steps}
run {steps}
write_dump all custom final.dump id x y z vx vy vz
"""


def run_liggghts(N: int, steps: int, exe: str) -> dict:
    """The sphere pour of N in LIGGGHTS, single process: its loop time and bed."""
    d = scene(N, "spheres")
    c = d.clumps
    V, F = d.vertices, d.faces
    pad = 2 * R
    mat, keys = liggghts.model(E, NU, E_REST, MU)
    script = LIGGGHTS_IN.format(header=liggghts.HEADER.format(skin=d.skin), material=mat,
                                model=keys, dt=d.dt, g=G, steps=steps)
    out = liggghts.run(script, {
        "box.stl": lambda p: liggghts.write_stl(p, V, F, "box"),
        "data.in": lambda p: liggghts.write_data(p, c.x, c.radius, RHO, [-pad, -pad, -pad],
                                                 [WIDTH + pad, WIDTH + pad, V[:, 2].max() + pad])},
        exe)
    dump = out["dump"]
    vol = np.full(len(dump), 4 / 3 * math.pi * R ** 3)
    zc, ke = bed(dump[:, 1:4], dump[:, 4:7], RHO * vol, vol)
    return {"N": N, "steps": steps, "loop_s": out["loop_s"],
            "process_cpu_s": out["process_cpu_s"], "atoms_end": out["atoms"],
            "sphere_steps_per_s": N * steps / out["loop_s"], "z_c": zc, "ke_over_mgR": ke}


# --------------------------------------------------------------------------- main
def main(argv=None) -> dict:
    a = parse("dem_deposition", LEVELS, argv, options=lambda ap: ap.add_argument(
        "--peer", choices=["liggghts"], default=None))
    plan = LEVELS[a.level]
    thread_counts = (1, 2) if threaded() and numba.config.NUMBA_NUM_THREADS >= 2 else (1,)
    warm_up()
    table = []
    peer = {}
    exe = liggghts.ensure() if a.peer == "liggghts" else None
    for N, steps in plan["timed"].items():
        for kind in ("spheres", "clumps"):
            for t in thread_counts:
                table.append(run_fedem(N, kind, steps, t))
                print(f"# {table[-1]}", flush=True)
                if exe and kind == "spheres" and t == 1:  # back to back on the same machine
                    peer[N] = run_liggghts(N, steps, exe)
                    print(f"# LIGGGHTS {peer[N]}", flush=True)
    for row in table:
        ref = peer[row["N"]]["sphere_steps_per_s"] if peer else PEER_DEFAULT
        row["ratio_to_liggghts"] = row["sphere_steps_per_s"] / ref
    identical = all(r["checksum"] == s["checksum"] for r in table for s in table
                    if (r["N"], r["kind"]) == (s["N"], s["kind"]))
    beds = [settle(N) for N in plan["settle"]]
    for b in beds:
        print(f"# settle {b}", flush=True)
    a_, b_ = beds
    phi = (b_["N"] - a_["N"]) * 4 / 3 * math.pi * R ** 3 / (WIDTH * WIDTH * (b_["H"] - a_["H"]))
    err = abs(phi / PHI_RLP - 1)
    ok = a_["settled"] and b_["settled"] and identical and PHI_BAND[0] <= phi <= PHI_BAND[1]
    target = next(r for r in table
                  if (r["N"], r["kind"], r["threads"]) == (TARGET_N, "spheres", 1))
    return report("dem_deposition", {
        "case": "dem_deposition", "level": a.level,
        "resolution": "N=" + ",".join(str(n) for n in plan["timed"]) + " spheres; R=1mm, box 40R",
        "dofs": max(plan["timed"]), "steps": target["steps"],
        "wall_s": round(sum(r["wall_s"] for r in table), 2), "error": err,
        "reference": f"random loose packing phi = {PHI_RLP} (Onoda & Liniger 1990), band "
                     f"{list(PHI_BAND)}: bed solid fraction from the settled heights of "
                     f"N={a_['N']} and {b_['N']}",
        "ok": bool(ok), "phi": phi, "settle": beds,
        "sphere_steps_per_s": target["sphere_steps_per_s"],
        "ratio_to_liggghts": target["ratio_to_liggghts"],
        "peer_measured": bool(peer),
        "peer": "LIGGGHTS 3.8.0 (Debian), 1 process" if peer
                else f"LIGGGHTS assumed {PEER_DEFAULT:.1e} sphere-steps/s (not measured)",
        "peer_runs": list(peer.values()),
        "threads": list(thread_counts),
        "threaded_kernels": threaded(),
        "bit_identical_across_threads": identical,
        "target": f"ratio >= 1 on N={TARGET_N} spheres, 1 thread",
        "target_met": bool(target["ratio_to_liggghts"] >= 1),
        "dt": scene(60, "spheres").dt,
        "table": table,
    })


if __name__ == "__main__":
    main()
