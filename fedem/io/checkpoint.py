"""Checkpoints: each rank's field arrays, the replicated DEM state, time and the
scene, written so that a process killed at any moment leaves the previous
checkpoint intact and readable.

Layout of a checkpoint directory ``root``::

    root/LATEST              name of the newest complete snapshot (one line)
    root/snap-000007/        manifest.json, rank0000.npz, rank0001.npz, ..., dem.npz,
                             scene.toml

A snapshot is written under a hidden temporary name (``.tmp-snap-000007``):
every rank writes its ``rankNNNN.npz``, rank 0 the DEM state, the scene and
last the manifest (time, step, rank count, SHA-256 of every file). Then
rank 0 renames the directory into place and only then replaces LATEST
(temp file + os.replace). Until that replace, LATEST names the previous
snapshot, which nothing touches; older snapshots beyond ``keep`` are removed
after the switch. Reading checks every checksum, so a damaged snapshot is
an error, never silently wrong data. Arrays are stored uncompressed with
their dtype: a round trip is bit for bit.

Field arrays are per rank (a rank's owned dofs, say): a checkpoint is read
back on the same number of ranks (the mesh partition of DOLFINx is then
the same). The DEM state is replicated, so rank 0 stores one copy.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .atomic import fsync_dir, npz_bytes, write_text

#: test hook: called as STAGE_HOOK(stage) at each step of a write (None: no-op),
#: so a test can kill the writer at a known point
STAGE_HOOK = None
LATEST = "LATEST"


def _stage(name: str) -> None:
    if STAGE_HOOK is not None:
        STAGE_HOOK(name)


@dataclass
class Checkpoint:
    """What :func:`read` returns on each rank: t (s), step, this rank's fields,
    the DEM arrays, the scene TOML text, free-form info and the snapshot path."""

    t: float
    step: int
    fields: dict
    dem: dict
    scene: str = ""
    info: dict = field(default_factory=dict)
    path: Path | None = None


def _write_file(path: Path, data: bytes, split_stage: str | None = None) -> str:
    """Write bytes (in two halves around a stage when asked), fsync; SHA-256 hex."""
    with open(path, "wb") as f:
        half = len(data) // 2
        f.write(data[:half])
        if split_stage:
            f.flush()
            _stage(split_stage)
        f.write(data[half:])
        f.flush()
        os.fsync(f.fileno())
    return hashlib.sha256(data).hexdigest()


def _snapshots(root: Path) -> list[Path]:
    return sorted(p for p in root.glob("snap-*") if p.is_dir())


def write(root, *, t: float, step: int, fields: dict, dem: dict | None = None,
          scene: str = "", info: dict | None = None, comm=MPI.COMM_WORLD,
          keep: int = 2) -> Path:
    """Write a checkpoint collectively; returns the snapshot directory.

    root: checkpoint directory (created); t: simulated time (s); step: step
    count; fields: {name: array} of this rank; dem: {name: array} of the
    replicated DEM state (rank 0's copy is written); scene: the scene TOML;
    info: small JSON-able extras (dt history, counters); keep: snapshots kept.
    """
    root = Path(root)
    if comm.rank == 0:
        root.mkdir(parents=True, exist_ok=True)
        for stale in root.glob(".tmp-snap-*"):  # left by a writer that was killed
            shutil.rmtree(stale, ignore_errors=True)
        done = _snapshots(root)
        seq = int(done[-1].name.split("-")[1]) + 1 if done else 0
        name = f"snap-{seq:06d}"
        (root / f".tmp-{name}").mkdir()
    else:
        name = None
    name = comm.bcast(name, root=0)
    tmp = root / f".tmp-{name}"
    _stage("started")
    data = npz_bytes(dict(fields))
    mine = {"file": f"rank{comm.rank:04d}.npz", "sha256": _write_file(
        tmp / f"rank{comm.rank:04d}.npz", data, "rank file half written"),
        "arrays": sorted(fields)}
    ranks = comm.gather(mine, root=0)
    _stage("rank files written")
    if comm.rank == 0:
        dem_sha = _write_file(tmp / "dem.npz", npz_bytes(dict(dem or {})))
        scene_sha = _write_file(tmp / "scene.toml", scene.encode())
        manifest = {"format": 1, "t": float(t), "step": int(step), "ranks": comm.size,
                    "rank_files": ranks, "dem": {"file": "dem.npz", "sha256": dem_sha},
                    "scene": {"file": "scene.toml", "sha256": scene_sha},
                    "info": info or {}}
        _write_file(tmp / "manifest.json", json.dumps(manifest, indent=1).encode())
        fsync_dir(tmp)
        _stage("manifest written")
        tmp.rename(root / name)
        fsync_dir(root)
        _stage("snapshot renamed")
        write_text(root / LATEST, name + "\n")
        _stage("latest replaced")
        for old in _snapshots(root)[:-keep] if keep > 0 else []:
            if old.name != name:
                shutil.rmtree(old, ignore_errors=True)
    comm.Barrier()
    return root / name


def latest(root) -> Path | None:
    """The newest complete snapshot of a checkpoint directory, or None."""
    p = Path(root) / LATEST
    if not p.is_file():
        return None
    snap = Path(root) / p.read_text().strip()
    return snap if (snap / "manifest.json").is_file() else None


def _load(path: Path, sha: str) -> bytes:
    data = path.read_bytes()
    if hashlib.sha256(data).hexdigest() != sha:
        raise ValueError(f"checkpoint file {path} is damaged (checksum mismatch)")
    return data


def _arrays(data: bytes) -> dict:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def read(root, comm=MPI.COMM_WORLD) -> Checkpoint:
    """Read the newest complete checkpoint of `root` on every rank (collective).

    Raises FileNotFoundError if there is none, ValueError if it was written by
    another number of ranks or a file fails its checksum.
    """
    root = Path(root)
    snap = latest(root) if comm.rank == 0 else None
    snap = comm.bcast(snap, root=0)
    if snap is None:
        raise FileNotFoundError(f"no complete checkpoint in {root}")
    m = json.loads((snap / "manifest.json").read_text())
    if m["ranks"] != comm.size:
        raise ValueError(f"checkpoint {snap} was written by {m['ranks']} ranks; "
                         f"restart it with mpirun -n {m['ranks']} (this run has {comm.size})")
    mine = m["rank_files"][comm.rank]
    fields = _arrays(_load(snap / mine["file"], mine["sha256"]))
    dem = _arrays(_load(snap / m["dem"]["file"], m["dem"]["sha256"]))
    scene = _load(snap / m["scene"]["file"], m["scene"]["sha256"]).decode()
    return Checkpoint(t=m["t"], step=m["step"], fields=fields, dem=dem, scene=scene,
                      info=m["info"], path=snap)
