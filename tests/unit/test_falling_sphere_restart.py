"""The falling-sphere benchmark spread over sessions: a run stopped with its checkpoint
and continued by the same call is bit for bit the run that never stopped (the fluid,
the DEM, the coupling's held force and histories, the track)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "demos"))

import falling_sphere as case  # noqa: E402

from fedem.io import checkpoint  # noqa: E402


def test_stopped_and_continued_run_is_bit_for_bit(tmp_path):
    kw = {"cells": 4, "log_every": 0}
    whole = case.run(checkpoint_dir=tmp_path / "whole", max_steps=12, **kw)
    first = case.run(checkpoint_dir=tmp_path / "parts", max_steps=7, **kw)
    second = case.run(checkpoint_dir=tmp_path / "parts", max_steps=5, **kw)
    assert not whole["complete"]
    assert (first["steps"], second["steps"], whole["steps"]) == (7, 12, 12)
    a, b = checkpoint.read(tmp_path / "whole"), checkpoint.read(tmp_path / "parts")
    assert a.t == b.t > 0
    for name in ("fields", "dem"):
        x, y = getattr(a, name), getattr(b, name)
        assert sorted(x) == sorted(y)
        for k in x:
            np.testing.assert_array_equal(x[k], y[k], err_msg=k)
    track = a.dem["track"]
    assert track.shape == (13, 3) and track[-1, 2] < -1e-3  # the sphere is sinking
    assert b.info["wall_s"] > 0


def test_checkpoint_of_another_run_is_refused(tmp_path):
    case.run(cells=4, log_every=0, checkpoint_dir=tmp_path, max_steps=1)
    with pytest.raises(SystemExit, match="of another run"):
        case.run(cells=4, log_every=0, checkpoint_dir=tmp_path, max_steps=1, kappa=2.0)


def test_stopping_early_needs_a_checkpoint_directory():
    with pytest.raises(ValueError, match="give checkpoint_dir"):
        case.run(cells=4, max_steps=3)
