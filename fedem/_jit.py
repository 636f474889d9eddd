"""The numba flags of fedem's kernels (DEM, coupling, VOF), in one place.

Every hot loop of fedem.dem, fedem.coupling.projection and fedem.vof.stage
is a small function decorated with :func:`njit` (serial) or :func:`pnjit`
(threaded over independent items, no reductions, so results do not depend
on the thread count). Outside dem/ and coupling/, only fedem.vof.stage
(and advection.py, to warm it) import this module; fluid/ and vof/ never
import numba or dem/ themselves (tests/unit/test_layout.py). ``fastmath``
stays off: contraction and reassociation would make the replicated DEM
differ between builds and break the bit-identical state on every MPI rank.

Kernels are compiled once and cached on disk. numba only notices edits to a
kernel's own file, not to the kernels it calls from other files, so the
cache lives in a directory named after a hash of all fedem/dem sources, the
kernel files of fedem.coupling (projection.py) and fedem.vof (stage.py) and
this file (under $NUMBA_CACHE_DIR if set, else fedem/__pycache__): any edit
to them starts a fresh cache instead of running stale machine code.

OpenMP threads (numba's default threading layer here) wait passively
(``OMP_WAIT_POLICY=PASSIVE`` unless set): libgomp's default spins at every
barrier, and with the cores shared a spinning thread holds the core its
partner needs, so a DEM step of a few parallel regions took one scheduler
time slice each (measured: 2 threads 40x slower than 1 on N = 1000 spheres
with one core busy; passive, 0.8x). It must be set before libgomp starts,
which numba does at the first threaded call (if another library started it
earlier, its setting stays).

A cold cache is filled by one process at a time (:func:`warm`): the ranks of
an MPI run, or parallel test workers, would otherwise each compile the same
kernels at once (a minute or more of CPU each) and then race to write them.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numba.core.config

# read when libgomp starts (numba's first threaded call; importing numba does not)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

_SRC = Path(__file__).resolve().parent  # fedem/
# every file that holds kernels (and this one, whose flags they are compiled with)
_KERNELS = [*sorted((_SRC / "dem").glob("*.py")), _SRC / "coupling" / "projection.py",
            _SRC / "vof" / "stage.py", _SRC / "_jit.py"]
_DIGEST = hashlib.sha256(b"".join(p.read_bytes() for p in _KERNELS if p.exists())).hexdigest()
CACHE_DIR = str(Path(numba.core.config.CACHE_DIR or _SRC / "__pycache__") / f"numba-{_DIGEST[:16]}")

FLAGS = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}
_WARM: set[str] = set()


def warm(tag: str, run: Callable[[], None]) -> None:
    """Compile (or load) a group of kernels once, before the process needs them.

    ``run()`` calls the kernels on a tiny problem with the argument types of
    real ones. On a cold cache the first process to get here runs it under
    an exclusive lock on the cache directory (announced on stderr) and
    leaves a marker ``warm-<tag>``; processes arriving meanwhile wait for the
    lock and then load the compiled code instead of compiling it too. Once
    per process; with a marker already there, nothing is done (the kernels
    load at their first call); without a writable cache, no lock.
    """
    if tag in _WARM:
        return
    _WARM.add(tag)  # first: run() may construct what calls warm()
    marker = Path(CACHE_DIR) / f"warm-{tag}"
    if marker.exists():
        return
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        lock = open(marker.parent / "compile.lock", "a")  # noqa: SIM115 (held below)
    except OSError:
        run()
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if marker.exists():  # another process compiled them while this one waited
            return
        print(f"fedem: compiling the {tag} kernels into {CACHE_DIR} (once after installing or "
              "editing fedem; a minute or two) ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        run()
        marker.write_text(f"compiled in {time.perf_counter() - t0:.1f} s\n")


def _compile(fn, flags):
    old = numba.core.config.CACHE_DIR
    numba.core.config.CACHE_DIR = CACHE_DIR  # read once, when the cache is set up
    try:
        return numba.njit(**flags)(fn)
    finally:
        numba.core.config.CACHE_DIR = old


def njit(fn):
    """Serial kernel: deterministic, cached, strict IEEE arithmetic."""
    return _compile(fn, FLAGS)


def pnjit(fn):
    """Threaded kernel (numba.prange): only for loops whose iterations write
    disjoint outputs, so the result does not depend on the thread count."""
    return _compile(fn, {**FLAGS, "parallel": True})


prange = numba.prange
