"""Atomic file replacement: write a temporary file next to the target, flush it
to disk, then os.replace it over the target (atomic on POSIX), so a reader sees
the old file or the new one, never a torn one, whenever the writer dies."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np


def fsync_dir(path) -> None:
    """Flush a directory entry (a rename or a new file in it) to disk."""
    fd = os.open(str(path), os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path, data: bytes) -> None:
    """Write `data` to `path` in place of any previous file, atomically."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def write_text(path, text: str) -> None:
    """Write `text` (UTF-8) to `path` in place of any previous file, atomically."""
    write_bytes(path, text.encode())


def npz_bytes(arrays: dict) -> bytes:
    """The .npz file (uncompressed, each array's dtype kept: a round trip is bit for
    bit) of {name: numpy array of numbers}, as bytes."""
    for k, a in arrays.items():
        if not isinstance(a, np.ndarray) or a.dtype.kind not in "biufc":
            raise TypeError(f"array {k!r} must be a numpy array of numbers, "
                            f"got {type(a).__name__}")
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def write_npz(path, arrays: dict) -> None:
    """Write {name: numpy array} to the .npz file `path` in place of any previous
    file, atomically."""
    write_bytes(path, npz_bytes(arrays))
