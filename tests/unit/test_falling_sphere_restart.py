"""The falling-sphere benchmark spread over sessions: a run stopped with its checkpoint
and continued by the same call is bit for bit the run that never stopped (the fluid,
the DEM, the coupling's held force and histories, the track)."""

import json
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


def test_periodic_checkpoints_and_a_wall_limit_of_one_step(tmp_path):
    """Every `checkpoint_every` steps a snapshot (the newest two kept: steps 3 and the
    stop at 5); a wall limit shorter than a step still makes one step per call."""
    kw = {"cells": 4, "log_every": 0}
    case.run(checkpoint_dir=tmp_path / "a", checkpoint_every=3, max_steps=5, **kw)
    steps = sorted(json.loads((p / "manifest.json").read_text())["step"]
                   for p in (tmp_path / "a").glob("snap-*"))
    assert steps == [3, 5]
    one = case.run(checkpoint_dir=tmp_path / "b", max_wall=1e-9, **kw)
    two = case.run(checkpoint_dir=tmp_path / "b", max_wall=1e-9, **kw)
    assert (one["complete"], one["steps"], two["steps"]) == (False, 1, 2)


def test_checkpoint_of_another_run_is_refused(tmp_path):
    case.run(cells=4, log_every=0, checkpoint_dir=tmp_path, max_steps=1)
    with pytest.raises(ValueError, match="of another run"):
        case.run(cells=4, log_every=0, checkpoint_dir=tmp_path, max_steps=1, kappa=2.0)


@pytest.mark.parametrize("kw, words", [({"max_steps": 3}, "give checkpoint_dir"),
                                       ({"checkpoint_dir": "x", "max_wall": 0.0}, "max_wall > 0"),
                                       ({"checkpoint_dir": "x", "checkpoint_every": 0}, ">= 1")])
def test_bad_stop_settings_are_refused_before_the_build(kw, words):
    with pytest.raises(ValueError, match=words):
        case.run(cells=4, **kw)
