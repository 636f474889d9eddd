"""OpenFOAM peer: interIsoFoam on its own damBreak tutorial (v1912, Debian packages).

The tutorial (multiphase/interIsoFoam/damBreak of the `openfoam-examples`
package) is copied to a temporary directory at run time, never committed. Its
blockMesh cell counts are scaled so that `refine = 1` is the 2268-cell mesh of
the classic damBreak (interFoam/laminar/damBreak: 23+4+19 cells across, 8+42
up); the interIsoFoam tutorial's own mesh is `refine = 2`. A fractional refine
rounds each block's counts (1/2: 12+2+10 across, 4+21 up, 592 cells). The end time is set
(1 s by default); everything else (isoAdvector, maxAlphaCo 0.5, maxCo 10,
no-slip walls, totalPressure atmosphere) is the tutorial's.

Measured from the run:
* wall time of interIsoFoam alone (blockMesh/setFields excluded) and its steps;
* volume error: the integral of alpha.water (cell volumes from
  writeCellVolumes) at t = 0 and at the end time, fields written at 12 digits,
  relative;
* the front: a `sets` function object samples alpha.water (cell values) at the
  cell centres crossed by the line y = 1 mm along the floor after every step;
  the front is the furthest x where alpha = 1/2 between neighbouring samples
  (linear in between), or the furthest sample with alpha >= 1/2.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

PACKAGES = ("openfoam", "openfoam-examples")
BASHRC = Path("/usr/share/openfoam/etc/bashrc")
TUTORIAL = Path("/usr/share/doc/openfoam-examples/examples/multiphase/interIsoFoam/damBreak")
BASE_BLOCKS = ((23, 8), (19, 8), (23, 42), (4, 42), (19, 42))  # cells of the 2268-cell mesh
BLOCK_X = (0.292, 0.31599948)  # m, the obstacle faces (scale 0.146 x 2, x 2.16438)
FLOOR_Y = 1.0e-3  # m, the sampling line (inside the first cell row up to refine = 5)


def installed() -> bool:
    """True if the OpenFOAM packages and the tutorial are present."""
    return BASHRC.exists() and TUTORIAL.is_dir()


def ensure_installed() -> None:
    """Install the Debian packages if missing (needs root; the peer is optional, so
    scripts/setup.sh never installs them)."""
    if installed():
        return
    if os.geteuid() != 0:
        raise RuntimeError("OpenFOAM peer: packages openfoam, openfoam-examples missing; "
                           "install them as root: apt-get install -y --no-install-recommends "
                           + " ".join(PACKAGES))
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(["apt-get", "update", "-qq"], check=True, env=env)
    subprocess.run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *PACKAGES],
                   check=True, env=env)
    if not installed():
        raise RuntimeError(f"OpenFOAM peer: {BASHRC} or {TUTORIAL} missing after install")


def _foam(case: Path, cmd: str, log: str) -> float:
    """Run an OpenFOAM command in `case` with the Debian bashrc sourced; wall seconds."""
    tic = time.perf_counter()
    r = subprocess.run(["bash", "-c", f". {BASHRC} >/dev/null 2>&1; {cmd} > {log} 2>&1"],
                       cwd=case)
    wall = time.perf_counter() - tic
    if r.returncode != 0:
        tail = (case / log).read_text()[-2000:] if (case / log).exists() else ""
        raise RuntimeError(f"OpenFOAM peer: `{cmd}` failed ({r.returncode}):\n{tail}")
    return wall


def _set(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"^(\s*{key}\s+)[^;]*;", rf"\g<1>{value};", text, flags=re.M)
    if n != 1:
        raise RuntimeError(f"OpenFOAM peer: controlDict key {key!r} found {n} times")
    return new


FUNCTIONS = """
functions
{
    floor
    {
        type            sets;
        libs            ("libsampling.so");
        writeControl    timeStep;
        writeInterval   1;
        interpolationScheme cell;
        setFormat       raw;
        fields          (alpha.water);
        sets
        (
            line
            {
                type    midPoint;
                axis    x;
                start   (1e-6 %(y)g 0.0073);
                end     (0.584 %(y)g 0.0073);
            }
        );
    }
}
"""


def block_counts(refine: float) -> list[tuple[int, int]]:
    """Cells (across, up) of each block at `refine` x the 2268-cell mesh, rounded."""
    if not refine > 0:
        raise ValueError(f"OpenFOAM peer: refine must be > 0, got {refine!r}")
    return [(max(1, round(refine * bx)), max(1, round(refine * by))) for bx, by in BASE_BLOCKS]


def prepare(case: Path, refine: float, end_time: float) -> int:
    """Copy the tutorial into `case`, scale its blocks by refine/2 of its own counts
    (= refine x the 2268-cell mesh, rounded), set the end time. Returns the cell count."""
    counts = block_counts(refine)
    shutil.copytree(TUTORIAL, case)
    shutil.copytree(case / "0.orig", case / "0")
    bm = (case / "system" / "blockMeshDict").read_text()
    hexes = re.findall(r"hex \(([\d ]+)\) \((\d+) (\d+) 1\)", bm)
    if len(hexes) != len(BASE_BLOCKS):
        raise RuntimeError(f"OpenFOAM peer: expected 5 blocks in blockMeshDict, got {hexes}")
    for (verts, nx, ny), (bx, by), (cx, cy) in zip(hexes, BASE_BLOCKS, counts, strict=True):
        if (int(nx), int(ny)) != (2 * bx, 2 * by):
            raise RuntimeError(f"OpenFOAM peer: unexpected tutorial block ({nx} {ny})")
        bm = bm.replace(f"hex ({verts}) ({nx} {ny} 1)", f"hex ({verts}) ({cx} {cy} 1)")
    (case / "system" / "blockMeshDict").write_text(bm)
    cd = (case / "system" / "controlDict").read_text()
    cd = _set(cd, "endTime", f"{end_time:g}")
    cd = _set(cd, "writeInterval", f"{end_time:g}")  # write t = 0 and the end only
    cd = _set(cd, "writePrecision", "12")
    cd = cd.replace("// ***", FUNCTIONS % {"y": FLOOR_Y} + "\n// ***", 1)
    (case / "system" / "controlDict").write_text(cd)
    return sum(cx * cy for cx, cy in counts)


def _front(x: np.ndarray, a: np.ndarray) -> float:
    """Furthest alpha = 1/2 crossing between neighbouring samples (x ascending); no
    interpolation across a gap (the obstacle: no cells on the line there)."""
    o = np.argsort(x)
    x, a = x[o], a[o]
    wet = np.where(a >= 0.5)[0]
    if len(wet) == 0:
        return 0.0
    i = wet[-1]
    gap = i + 1 < len(a) and i > 0 and x[i + 1] - x[i] > 1.5 * (x[i] - x[i - 1])
    if i + 1 < len(a) and a[i + 1] < a[i] and not gap:
        return float(x[i] + (a[i] - 0.5) / (a[i] - a[i + 1]) * (x[i + 1] - x[i]))
    return float(x[i])


def front_series(case: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, x_front) from the floor samples written after every step."""
    root = case / "postProcessing" / "floor"
    out = []
    for d in root.iterdir():
        f = next(d.glob("*alpha.water*.xy"), None)
        if f is None:
            continue
        xa = np.loadtxt(f, ndmin=2)
        out.append((float(d.name), _front(xa[:, 0], xa[:, 1])))
    out.sort()
    t, x = np.array(out).T
    return t, x


def internal_field(path: Path, n: int) -> np.ndarray:
    """The internalField of an ascii volScalarField file (uniform or nonuniform), n cells."""
    text = path.read_text()
    m = re.search(r"internalField\s+uniform\s+([^;\s]+);", text)
    if m:
        return np.full(n, float(m.group(1)))
    m = re.search(r"internalField\s+nonuniform\s+List<scalar>\s*(\d+)\s*\(([^)]*)\)", text)
    if not m or int(m.group(1)) != n:
        raise RuntimeError(f"OpenFOAM peer: no internalField of {n} values in {path}")
    return np.array(m.group(2).split(), dtype=float)


def run(refine: float = 1, end_time: float = 1.0, keep: str | None = None) -> dict:
    """Run interIsoFoam's damBreak at `refine` x the 2268-cell mesh to `end_time` (s).

    Returns cells, h (floor cell length left of the obstacle, m), steps, wall_s
    (the interIsoFoam process), loop_cpu_s (its last ExecutionTime: CPU seconds of
    the solver after start-up), volume_error (relative change of the alpha.water
    integral), t and x_front arrays (m), and the case dir if kept.
    """
    ensure_installed()
    tmp = Path(tempfile.mkdtemp(prefix="fedem_openfoam_")) if keep is None else Path(keep)
    case = tmp / "damBreak"
    try:
        cells = prepare(case, refine, end_time)
        _foam(case, "blockMesh", "log.blockMesh")
        _foam(case, "setFields", "log.setFields")
        wall = _foam(case, "interIsoFoam", "log.interIsoFoam")
        log = (case / "log.interIsoFoam").read_text()
        steps = len(re.findall(r"^Time = ", log, flags=re.M))
        # the solver's own clock after its last step: CPU seconds from the Time object's
        # creation, i.e. without the process start-up that `wall` includes
        cpu = re.findall(r"^ExecutionTime = ([0-9.eE+-]+) s", log, flags=re.M)
        ncell = re.search(r"nCells:\s*(\d+)", (case / "log.blockMesh").read_text())
        if ncell and int(ncell.group(1)) != cells:
            raise RuntimeError(f"OpenFOAM peer: blockMesh made {ncell.group(1)} cells, "
                               f"expected {cells}")
        _foam(case, "postProcess -func writeCellVolumes -time 0", "log.writeCellVolumes")
        vol = internal_field(case / "0" / "V", cells)
        v0, v1 = (float(vol @ internal_field(case / d / "alpha.water", cells))
                  for d in ("0", f"{end_time:g}"))
        t, x = front_series(case)
        dx = BLOCK_X[0] / block_counts(refine)[0][0]  # floor cells left of the obstacle
        return {"code": "OpenFOAM v1912 interIsoFoam", "cells": cells, "steps": steps, "h": dx,
                "wall_s": wall, "loop_cpu_s": float(cpu[-1]) if cpu else float("nan"),
                "volume_error": (v1 - v0) / v0, "volume_0": v0,
                "t": t, "x_front": x, "case": str(case) if keep else None}
    finally:
        if keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
