"""fedem.io: checkpoints round-trip bit for bit and survive a kill at any point of
a write; VTP/pvd body series parse with the right counts; time series truncate
on restart."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from fedem.io import atomic, bodies, checkpoint, timeseries
from fedem.io.bodies import BodyWriter
from fedem.io.timeseries import TimeSeries
from tests.conftest import ROOT

SCENE = (ROOT / "demos" / "scenes" / "falling_sphere.toml").read_text()


def awkward_fields(seed: int = 0) -> dict:
    """Arrays whose bits a careless writer would change: -0.0, subnormals, nan
    payloads, inf, float32, int64 extremes, booleans, an empty array."""
    rng = np.random.default_rng(seed)
    f = rng.standard_normal(1000)
    f[:5] = [-0.0, 5e-324, np.inf, -np.inf, np.nan]
    f[5] = np.frombuffer(np.uint64(0x7FF8_0000_DEAD_BEEF).tobytes(), dtype=np.float64)[0]
    return {"u": f, "p": rng.standard_normal(333).astype(np.float32),
            "ids": np.array([np.iinfo(np.int64).min, -1, 0, np.iinfo(np.int64).max]),
            "mask": rng.random(17) > 0.5, "empty": np.zeros((0, 3))}


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_checkpoint_round_trip_is_bit_for_bit(tmp_path):
    fields = awkward_fields()
    dem = {"x": np.random.default_rng(1).random((7, 3)), "q": np.eye(4)[:3],
           "shear": np.full((2, 3), 1 / 3)}
    t = 0.1 + 0.2  # not 0.3: the exact double must come back
    path = checkpoint.write(tmp_path / "ck", t=t, step=42, fields=fields, dem=dem, scene=SCENE,
                            info={"dt_prev": [1e-3, 9.5e-4]})
    ck = checkpoint.read(tmp_path / "ck")
    assert ck.path == path and ck.t == t and ck.step == 42 and ck.scene == SCENE
    assert ck.info == {"dt_prev": [1e-3, 9.5e-4]}
    assert set(ck.fields) == set(fields) and set(ck.dem) == set(dem)
    for k in fields:
        assert same_bits(ck.fields[k], fields[k]), k
    for k in dem:
        assert same_bits(ck.dem[k], dem[k]), k


def test_write_npz_replaces_the_file_with_the_same_bits(tmp_path):
    """fedem.io.atomic.write_npz (the landslide demo's impact snapshot): the arrays come
    back bit for bit, a second write replaces the first and leaves no temporary file;
    anything but a numeric array is refused before the file is touched."""
    path = tmp_path / "snap.npz"
    arrays = awkward_fields()
    atomic.write_npz(path, {"old": np.zeros(3)})
    atomic.write_npz(path, arrays)
    with np.load(path) as z:
        assert sorted(z.files) == sorted(arrays)
        for k in arrays:
            assert same_bits(z[k], arrays[k]), k
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snap.npz"]
    for bad in (0.5, np.array(["a"]), np.array([None])):
        with pytest.raises(TypeError, match="'t' must be a numpy array of numbers"):
            atomic.write_npz(path, {"t": bad})
    with np.load(path) as z:
        assert sorted(z.files) == sorted(arrays)


def test_checkpoint_keeps_the_newest_and_rejects_damage(tmp_path):
    root = tmp_path / "ck"
    for i in range(4):
        checkpoint.write(root, t=float(i), step=i, fields={"u": np.full(10, float(i))}, keep=2)
    snaps = sorted(p.name for p in root.glob("snap-*"))
    assert snaps == ["snap-000002", "snap-000003"]
    assert checkpoint.read(root).t == 3.0
    f = root / "snap-000003" / "rank0000.npz"
    data = bytearray(f.read_bytes())
    data[-40] ^= 0xFF
    f.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="damaged"):
        checkpoint.read(root)
    with pytest.raises(FileNotFoundError):
        checkpoint.read(tmp_path / "nothing")


WRITER = textwrap.dedent("""
    import sys, time
    import numpy as np
    from fedem.io import checkpoint
    root, stage = sys.argv[1], sys.argv[2]
    checkpoint.write(root, t=1.0, step=1, fields={"u": np.full(1000, 1.0)},
                     dem={"x": np.ones((3, 3))}, scene="a = 1")
    def hook(s):
        if s == stage:
            print("AT", s, flush=True)
            time.sleep(120)
    checkpoint.STAGE_HOOK = hook
    checkpoint.write(root, t=2.0, step=2, fields={"u": np.full(1000, 2.0)},
                     dem={"x": np.full((3, 3), 2.0)}, scene="a = 2")
    print("DONE", flush=True)
""")
STAGES = ["started", "rank file half written", "rank files written", "manifest written",
          "snapshot renamed", "latest replaced"]


def kill_at(root, stage: str) -> None:
    p = subprocess.Popen([sys.executable, "-c", WRITER, str(root), stage], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         stdin=subprocess.DEVNULL)
    try:
        line = p.stdout.readline()
        assert line.strip() == f"AT {stage}", line + p.stderr.read()
        os.kill(p.pid, signal.SIGKILL)
        assert p.wait(timeout=30) == -signal.SIGKILL
    finally:
        if p.poll() is None:
            p.kill()


@pytest.mark.parametrize("stage", STAGES)
def test_sigkill_during_a_checkpoint_write_leaves_a_complete_one(tmp_path, stage):
    root = tmp_path / "ck"
    kill_at(root, stage)
    ck = checkpoint.read(root)
    # before LATEST moves the old checkpoint stands whole; after, the new one
    expect = 2.0 if stage == "latest replaced" else 1.0
    assert ck.t == expect and ck.scene == f"a = {int(expect)}"
    assert np.array_equal(ck.fields["u"], np.full(1000, expect))
    assert np.array_equal(ck.dem["x"], np.full((3, 3), expect))
    # the next write clears the debris of the killed one and becomes the newest
    checkpoint.write(root, t=3.0, step=3, fields={"u": np.zeros(3)})
    assert not list(root.glob(".tmp-*")) and checkpoint.read(root).t == 3.0


LOOPER = textwrap.dedent("""
    import sys
    import numpy as np
    from fedem.io import checkpoint
    root = sys.argv[1]
    big = np.arange(4_000_000, dtype=np.float64)
    for i in range(10_000):
        checkpoint.write(root, t=float(i), step=i, fields={"u": big + i}, scene=str(i))
        print(i, flush=True)
""")


def test_sigkill_at_an_arbitrary_moment_of_repeated_large_writes(tmp_path):
    """No hook: kill a loop of 32 MB checkpoints after a while, wherever it is."""
    root = tmp_path / "ck"
    p = subprocess.Popen([sys.executable, "-c", LOOPER, str(root)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         stdin=subprocess.DEVNULL)
    try:
        for _ in range(3):  # a few complete ones first
            assert p.stdout.readline(), p.stderr.read()
        time.sleep(0.37)
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    ck = checkpoint.read(root)
    i = ck.step
    assert i >= 2 and ck.t == float(i) and ck.scene == str(i)
    assert np.array_equal(ck.fields["u"], np.arange(4_000_000, dtype=np.float64) + i)


def test_bodies_vtp_and_pvd_parse_with_the_right_counts(tmp_path):
    rng = np.random.default_rng(3)
    out = tmp_path / "out"
    w = BodyWriter(out)
    frames = []
    for k, n in enumerate([5, 5, 8]):
        x, r = rng.random((n, 3)), rng.uniform(0.01, 0.02, n)
        c, v = np.arange(n) // 2, rng.standard_normal((n, 3))
        w.write(0.1 * k, x, r, c, v)
        frames.append((x, r, c, v))
    series = bodies.read_pvd(out / "bodies.pvd")
    assert [t for t, _ in series] == [0.0, 0.1, 0.2]
    for (t, f), (x, r, c, v) in zip(series, frames, strict=True):
        root = ET.parse(out / f).getroot()
        piece = root.find("PolyData/Piece")
        n = len(r)
        assert piece.get("NumberOfPoints") == str(n) and piece.get("NumberOfVerts") == str(n)
        arrays = {a.get("Name") or "points": np.array(a.text.split(), dtype=float)
                  for a in root.iter("DataArray")}

        def values(name, arrays=arrays):
            return arrays[name]
        assert np.array_equal(values("points").reshape(n, 3), x)  # repr: exact
        assert np.array_equal(values("radius"), r)
        assert np.array_equal(values("clump"), c)
        assert np.array_equal(values("velocity").reshape(n, 3), v)
        assert np.array_equal(values("offsets"), np.arange(1, n + 1))
        assert values("TimeValue")[0] == t
    # a restart at t = 0.1 drops the later frame and continues the numbering
    w2 = BodyWriter(out, restart_time=0.1)
    assert [t for t, _ in bodies.read_pvd(out / "bodies.pvd")] == [0.0, 0.1]
    assert not (out / series[2][1]).exists()
    p = w2.write(0.15, *frames[0])
    assert p.name == series[2][1] and len(bodies.read_pvd(out / "bodies.pvd")) == 3


def test_sphere_velocities_are_the_rigid_motion_of_a_clump():
    from fedem.dem import ClumpSet, two_sphere

    t = two_sphere(0.01, 0.03)
    omega = np.array([[0.0, 0.0, 2.0]])
    cs = ClumpSet.from_templates(t, [[0.5, 0.5, 0.5]], velocity=[[1.0, 0.0, 0.0]],
                                 omega=omega, density=2650.0)
    s = bodies.sphere_state(cs)
    rel = s["centres"] - cs.x[0]
    spin = s["velocity"] - cs.v[0]
    assert np.allclose(np.einsum("ij,ij->i", spin, rel), 0.0, atol=1e-15)  # perpendicular
    assert np.allclose(np.linalg.norm(spin, axis=1), 2.0 * np.linalg.norm(rel, axis=1))
    assert np.allclose(spin.sum(axis=0), 0.0, atol=1e-15)  # symmetric about the centre
    assert list(s["clump"]) == [0, 0] and np.array_equal(s["radii"], [0.01, 0.01])


def test_time_series_appends_flushes_and_truncates_on_restart(tmp_path):
    path = tmp_path / "series.csv"
    ts = TimeSeries(path, ["volume", "gauge_1"])
    times = np.cumsum(np.full(10, 0.1))  # inexact sums: the comparison is by bits
    for t in times:
        ts.append(t, {"volume": 1 / 3 + t, "gauge_1": -t})
        cols, rows = timeseries.read(path)  # flushed: readable while open
    assert cols == ["t", "volume", "gauge_1"] and len(rows) == 10
    assert np.array_equal(rows[:, 0], times) and np.array_equal(rows[:, 1], 1 / 3 + times)
    with open(path, "a") as f:  # a row torn by a kill
        f.write("1.1,0.4")
    ts.close()
    ts = TimeSeries(path, ["volume", "gauge_1"], restart_time=times[5])
    for t in times[6:]:
        ts.append(t, [7.0, 8.0])
    ts.close()
    cols, rows = timeseries.read(path)
    assert np.array_equal(rows[:, 0], times)  # no duplicates, no torn row, same header
    assert np.array_equal(rows[:6, 1], 1 / 3 + times[:6]) and np.all(rows[6:, 1] == 7.0)
    with pytest.raises(ValueError, match="header"):
        TimeSeries(path, ["volume"], restart_time=0.5)
    with pytest.raises(ValueError, match="columns"):
        TimeSeries(path, ["a,b"])
    fresh = TimeSeries(path, ["volume", "gauge_1"])  # no restart time: a new series
    fresh.close()
    assert timeseries.read(path)[1].shape == (0, 3)
