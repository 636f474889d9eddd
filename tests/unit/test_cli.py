"""`fedem info`, `fedem mesh` and `fedem run` as a user runs them."""

import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT


def fedem(*args):
    return subprocess.run([sys.executable, "-m", "fedem.cli", *args], capture_output=True,
                          text=True, cwd=ROOT, env=dict(os.environ), timeout=300)


def test_info_lists_versions():
    r = fedem("info")
    assert r.returncode == 0
    for word in ("DOLFINx", "PETSc", "numba", "gmsh", "MPI", "size 1"):
        assert word in r.stdout


def test_mesh_writes_and_reports(tmp_path):
    out = tmp_path / "flume.msh"
    r = fedem("mesh", "meshes/flume.geo", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.exists() and out.stat().st_size > 0
    assert "cells" in r.stdout and "quality" in r.stdout and "ramp" in r.stdout
    r2 = fedem("mesh", str(out))  # the written .msh reads back with the same cells
    assert r2.stdout.split(",")[1] == r.stdout.split(",")[1]


def test_mesh_bad_file_is_one_line_exit_2():
    r = fedem("mesh", "meshes/missing.geo")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "missing.geo" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name, end", [("dam_break", 0.005), ("grains", 0.01),
                                       ("falling_sphere", 0.05), ("landslide", 0.01),
                                       ("landslide_3d", 0.004)])
def test_fedem_run_on_a_demo_scene(tmp_path, name, end):
    """`fedem run` on every shipped scene, as a user types it: --end shortens the run
    (the 3-D landslide to its first step, ~30 s: the gmsh site, 196 clumps, the block
    solver), which writes its series, fields and a checkpoint at that time. What the
    scenes compute is tested elsewhere (test_simulation, the demos' benchmarks)."""
    from fedem.io import checkpoint, timeseries

    r = subprocess.run([sys.executable, "-m", "fedem.cli", "run", f"demos/scenes/{name}.toml",
                        "--end", str(end), "--out", str(tmp_path), "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "done: t = " in r.stdout
    cols, rows = timeseries.read(tmp_path / "series.csv")
    t = rows[-1, 0]  # the first step that reaches end
    assert end <= t < 1.1 * end and len(rows) >= 2
    assert checkpoint.read(tmp_path / "checkpoint").t == t
