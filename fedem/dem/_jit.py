"""The numba flags of the DEM kernels, in one place.

Every hot loop of fedem.dem is a small function decorated with :func:`njit`
(serial) or :func:`pnjit` (threaded over independent items, no reductions,
so results do not depend on the thread count). ``fastmath`` stays off:
contraction and reassociation would make the replicated DEM differ between
builds and break the bit-identical state on every MPI rank.

Kernels are compiled once and cached on disk. numba only notices edits to a
kernel's own file, not to the kernels it calls from other files, so the
cache lives in a directory named after a hash of all fedem/dem sources
(under $NUMBA_CACHE_DIR if set, else fedem/dem/__pycache__): any edit to
the DEM starts a fresh cache instead of running stale machine code.

OpenMP threads (numba's default threading layer here) wait passively
(``OMP_WAIT_POLICY=PASSIVE`` unless set): libgomp's default spins at every
barrier, and with the cores shared a spinning thread holds the core its
partner needs, so a DEM step of a few parallel regions took one scheduler
time slice each (measured: 2 threads 40x slower than 1 on N = 1000 spheres
with one core busy; passive, 0.8x). It must be set before libgomp starts,
which numba does at the first threaded call (if another library started it
earlier, its setting stays).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
import numba.core.config

# read when libgomp starts (numba's first threaded call; importing numba does not)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

_SRC = Path(__file__).resolve().parent
_DIGEST = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(_SRC.glob("*.py")))).hexdigest()
CACHE_DIR = str(Path(numba.core.config.CACHE_DIR or _SRC / "__pycache__") / f"numba-{_DIGEST[:16]}")

FLAGS = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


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
