"""`fedem run` on 2 ranks: the serial answer, and restart bit for bit there too.

A small water/air dam break (planar, 20 cells across the tank, 40 steps) run
with `mpirun -n 2 fedem run` conserves the same water volume as the serial
run to round-off and reads the same floor gauges (the column integral is
summed over each rank's owned cells and reduced); MUMPS on 1 and 2 ranks
differs by round-off only. A 2-rank run to T/2 restarted on 2 ranks to T
continues on the checkpoint's partition (PT-SCOTCH on one thread) and ends
where the 2-rank run to T does, to round-off: not bit for bit, because two
identical 2-rank runs already differ by round-off (MUMPS' parallel
factorisation is not reproducible; serial restarts are bit for bit, see
tests/unit/test_simulation.py). The dry DEM (the same on every rank) gives
the serial series bit for bit. A sphere falling in water (the resolved
coupling: each rank projects onto its own cells, the hydrodynamic force is
summed over the ranks and the replicated DEM moves with it) follows the
serial trajectory and force to round-off.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from fedem.io import checkpoint, timeseries
from fedem.scene import Scene
from tests.conftest import mpirun
from tests.unit.test_simulation import dam, dry, sphere


def write(tmp: Path, name: str, data: dict) -> Path:
    p = tmp / f"{name}.toml"
    p.write_text(Scene.from_dict(data).to_toml())
    return p


def fedem_run(n: int, scene: Path, out: Path, *extra):
    return mpirun("-m", ["fedem.cli", "run", scene, "--out", out, "--quiet", *extra], n=n)


@pytest.mark.mpi
def test_two_phase_two_ranks_match_serial_and_restart_continues(tmp_path):
    full, half = write(tmp_path, "full", dam(0.04)), write(tmp_path, "half", dam(0.02))
    fedem_run(1, full, tmp_path / "one")
    fedem_run(2, full, tmp_path / "two")
    fedem_run(2, half, tmp_path / "two_half")
    r = fedem_run(2, full, tmp_path / "two_half", "--restart", tmp_path / "two_half")
    assert r.stdout.count("model: ") == 1  # rank 0 prints
    c1, s1 = timeseries.read(tmp_path / "one" / "series.csv")
    c2, s2 = timeseries.read(tmp_path / "two" / "series.csv")
    assert c1 == c2 and len(s1) == len(s2) > 4
    np.testing.assert_array_equal(s1[:, 0], s2[:, 0])  # the same steps (dt rule)
    vol = c1.index("volume")
    np.testing.assert_allclose(s2[:, vol], s1[:, vol], rtol=1e-13)
    assert np.abs(s2[:, c2.index("drift")]).max() < 1e-12
    energy = c1.index("fluid_energy")  # summed over the ranks' cells
    assert s1[-1, energy] > 1e-4  # J/m: the column has started to fall
    np.testing.assert_allclose(s2[:, energy], s1[:, energy], rtol=1e-8)
    gauges = [i for i, c in enumerate(c1) if c.startswith("eta_")]
    assert s1[0, gauges[0]] == pytest.approx(0.1, abs=0.005)  # the column, 10 cm
    np.testing.assert_allclose(s2[:, gauges], s1[:, gauges], rtol=0, atol=1e-12)  # 7e-16
    # the restart continued the same run on the same partition: as close to the
    # uninterrupted one as two 2-rank runs are to each other (round-off)
    m = close_snapshots(tmp_path / "two" / "checkpoint", tmp_path / "two_half" / "checkpoint")
    assert m["ranks"] == 2 and m["step"] > 10
    _, sh = timeseries.read(tmp_path / "two_half" / "series.csv")
    common = np.isin(sh[:, 0], s2[:, 0])
    np.testing.assert_allclose(sh[common][:, gauges], s2[:, gauges], rtol=0, atol=1e-12)


def close_snapshots(a, b) -> dict:
    """Assert two checkpoints of one scene on the same ranks hold the same mesh
    partition and fields equal to round-off (max difference <= 1e-10 of the
    field's size); return a's manifest."""
    sa, sb = checkpoint.latest(a), checkpoint.latest(b)
    ma = json.loads((sa / "manifest.json").read_text())
    mb = json.loads((sb / "manifest.json").read_text())
    assert (ma["t"], ma["step"]) == (mb["t"], mb["step"])
    for fa, fb in zip(ma["rank_files"], mb["rank_files"], strict=True):
        A, B = np.load(sa / fa["file"]), np.load(sb / fb["file"])
        assert np.array_equal(A["mesh.x"], B["mesh.x"])
        for k in ("fluid.u", "fluid.p", "vof.alpha"):
            scale = max(np.abs(A[k]).max(), 1e-300)
            assert np.abs(A[k] - B[k]).max() <= 1e-10 * scale, k
    return ma


@pytest.mark.mpi
def test_dry_dem_two_ranks_is_the_serial_run(tmp_path):
    scene = write(tmp_path, "drop", dry(end=0.05))
    fedem_run(1, scene, tmp_path / "one")
    fedem_run(2, scene, tmp_path / "two")
    c1, s1 = timeseries.read(tmp_path / "one" / "series.csv")
    c2, s2 = timeseries.read(tmp_path / "two" / "series.csv")
    assert c1 == c2 and np.array_equal(s1, s2)
    ck1 = np.load(checkpoint.latest(tmp_path / "one" / "checkpoint") / "dem.npz")
    ck2 = np.load(checkpoint.latest(tmp_path / "two" / "checkpoint") / "dem.npz")
    for k in ("clumps.x", "clumps.v", "clumps.q", "clumps.omega"):
        assert np.array_equal(ck1[k], ck2[k])


@pytest.mark.mpi
def test_coupled_sphere_two_ranks_follow_the_serial_trajectory(tmp_path):
    scene = write(tmp_path, "sphere", sphere(0.012, cells=8, cfl=0.5, dt_max=2e-3))
    fedem_run(1, scene, tmp_path / "one")
    fedem_run(2, scene, tmp_path / "two")
    c1, s1 = timeseries.read(tmp_path / "one" / "series.csv")
    c2, s2 = timeseries.read(tmp_path / "two" / "series.csv")
    assert c1 == c2 and len(s1) == len(s2) > 6
    np.testing.assert_allclose(s2[:, 0], s1[:, 0], rtol=1e-12)  # the same steps
    for k in ("body0_z", "body0_vz", "body0_Fz"):
        i = c1.index(k)
        np.testing.assert_allclose(s2[1:, i], s1[1:, i], rtol=1e-6, err_msg=k)
    assert s1[-1, c1.index("body0_vz")] < -0.01  # it did fall


@pytest.mark.mpi
def test_two_phase_inlet_two_ranks_match_serial(tmp_path):
    """The water/air velocity inlet (tests/unit/test_two_phase_inlet.py) to t = 0.1 s on
    2 ranks: the serial steps, water volume (what the inlet let in) and gauges."""
    from tests.unit.test_two_phase_inlet import inlet_tank

    scene = write(tmp_path, "inlet", inlet_tank(end=0.1))
    fedem_run(1, scene, tmp_path / "one")
    fedem_run(2, scene, tmp_path / "two")
    c1, s1 = timeseries.read(tmp_path / "one" / "series.csv")
    c2, s2 = timeseries.read(tmp_path / "two" / "series.csv")
    assert c1 == c2 and len(s1) == len(s2) > 5
    np.testing.assert_allclose(s2[:, 0], s1[:, 0], rtol=1e-12)
    vol = c1.index("volume")
    assert s1[-1, vol] - s1[0, vol] > 1e-3  # 0.02 m^2/s for ~0.1 s
    np.testing.assert_allclose(s2[:, vol], s1[:, vol], rtol=1e-13)
    gauges = [i for i, c in enumerate(c1) if c.startswith("eta_")]
    np.testing.assert_allclose(s2[:, gauges], s1[:, gauges], rtol=0, atol=1e-9)
