"""A small frictional pour run on every rank (replicated DEM): prints one JSON
line on rank 0 with the state checksum of every rank.

Scene: spheres and rock-like clumps dropped from a jittered lattice into an
open box of wall triangles whose floor is a fine triangulation (contacts on
faces, shared edges and vertices), Hertz-Mindlin with friction and rolling
resistance; the floor shakes sideways (a prescribed wall motion), so the
moving-wall and rolling-torque paths are in the checksum too. Rank r runs
the threaded kernels on 1 + r % 2 numba threads, so a 2-rank run also shows
that the state does not depend on the thread count.

    python tests/mpi/dem_replicated.py [steps]
"""

from __future__ import annotations

import json
import os
import sys
import time

# mpirun binds each rank to one core, which numba would take as its thread
# limit: allow two threads anyway (they share the core; only bits matter here)
os.environ.setdefault("NUMBA_NUM_THREADS", "2")

import numba  # noqa: E402
import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402

from fedem import dem  # noqa: E402

R = 2e-3  # sphere radius, m
W = 0.04  # box width, m


def box(W, H, n_floor=6):
    """Open box [0, W]^2 x [0, H]: an n x n triangulated floor and four walls
    of two triangles each (vertices, faces)."""
    xs = np.linspace(0, W, n_floor + 1)
    V = [[x, y, 0.0] for y in xs for x in xs]
    F = []
    for j in range(n_floor):
        for i in range(n_floor):
            a = j * (n_floor + 1) + i
            b, c, d = a + 1, a + n_floor + 1, a + n_floor + 2
            F += [[a, b, d], [a, d, c]] if (i + j) % 2 else [[a, b, c], [b, d, c]]
    corners = [[0, 0], [W, 0], [W, W], [0, W]]
    for k in range(4):
        (x0, y0), (x1, y1) = corners[k], corners[(k + 1) % 4]
        o = len(V)
        V += [[x0, y0, 0.0], [x1, y1, 0.0], [x1, y1, H], [x0, y0, H]]
        F += [[o, o + 1, o + 2], [o, o + 2, o + 3]]
    return np.array(V), np.array(F, dtype=np.int64)


def scene() -> dem.DEM:
    """324 spheres in four lattice layers, 24 five-sphere rocks above them."""
    rng = np.random.default_rng(2024)
    g = (np.arange(9) + 0.5) * W / 9
    X = [[x, y, 1.2 * R + 2.3 * R * k] for k in range(4) for y in g for x in g]
    gr = (np.arange(4) + 0.5) * W / 4
    rocks = [[x, y, 1.2 * R + 2.3 * R * 4 + 3.4 * R * (k + 0.5)] for k in range(2) for y in gr
             for x in gr[:3]]
    X = np.array(X + rocks)
    X[:, :2] += rng.uniform(-0.05 * R, 0.05 * R, (len(X), 2))
    kind = np.r_[np.zeros(324, dtype=np.int64), np.ones(len(rocks), dtype=np.int64)]
    templates = [dem.sphere(R), dem.rock(R, elongation=1.6, n_spheres=5, seed=5)]
    cs = dem.ClumpSet.from_templates(templates, X, kind=kind,
                                     orientation=rng.normal(size=(len(X), 4)),
                                     velocity=rng.normal(scale=0.05, size=(len(X), 3)),
                                     density=2500.0)
    mat = dem.Material(E=5e6, nu=0.3, e=0.5, mu=0.5, mu_r=0.05)
    shake = dem.WallMotion(faces=np.arange(2 * 6 * 6),  # the floor of box()
                           velocity=lambda t: [0.05 * np.sin(2 * np.pi * 20 * t), 0.0, 0.0])
    return dem.DEM(cs, mat, walls=box(W, 0.06), wall_motion=shake)


def main(steps: int) -> dict:
    comm = MPI.COMM_WORLD
    threads = min(1 + comm.rank % 2, numba.config.NUMBA_NUM_THREADS)
    numba.set_num_threads(threads)
    threads = numba.get_num_threads()
    dem.solver.THREADS_MIN_SPHERES = 0  # thread this small scene too
    d = scene()
    t0 = time.perf_counter()
    d.step(steps)
    wall = time.perf_counter() - t0
    row = {"checksum": d.checksum(), "threads": threads, "wall_s": wall,
           "contacts": d.n_contacts, "started": d.n_contacts_started,
           "rebuilds": d.n_rebuilds, "spheres": d.clumps.n_spheres,
           "clumps": d.clumps.n_clumps, "steps": steps, "z_max": float(d.clumps.x[:, 2].max())}
    rows = comm.gather(row, root=0)
    if comm.rank != 0:
        return row
    out = {"ranks": comm.size, "checksums": [r["checksum"] for r in rows],
           "threads": [r["threads"] for r in rows],
           **{k: v for k, v in row.items() if k not in ("checksum", "threads")}}
    print(json.dumps(out), flush=True)
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3000)
