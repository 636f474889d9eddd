"""fedem.simulation and `fedem run`: what a run must get right, measured.

- a dry disc falls as free fall (velocity Verlet is exact for constant g) until it
  touches the floor, and leaves it with the restitution of its material;
- restart is bit for bit: a run to T equals a run to T/2 + a restart to T, for a
  dry DEM scene with colliding clumps and for water/air;
- a wave gauge in still water reads the level: to round-off when the level is
  meshed (the default for a level in a tank), to a fraction of a cell when not;
- Ctrl-C leaves a readable checkpoint that continues; a run that blows up stops
  with one line and keeps its checkpoint; bad input is one line and exit code 2.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fedem.io import checkpoint, timeseries
from fedem.scene import Scene, SceneError
from fedem.simulation import RunStopped, Simulation
from tests.conftest import ROOT

G = 9.81


def dry(end=0.2, **kw) -> dict:
    """A disc (R = 5 mm) dropped from y = 0.1 m in a planar box, no fluid."""
    d = {"name": "dry drop",
         "domain": {"builder": "tank", "mode": "planar",
                    "params": {"size": [0.1, 0.2], "h": 0.02}},
         "phases": {"fluid": False},
         "bodies": [{"template": "sphere", "params": {"R": 0.005}, "density": 2500.0,
                     "placement": {"kind": "one", "position": [0.05, 0.1]}}],
         "time": {"end": end, "dt": 1e-3},
         "numerics": {"dem_substeps": 40, "min_cells_per_diameter": 0.1},
         "output": {"interval": 0.005, "fields": [], "tracks": [0]}}
    d.update(kw)
    return d


def pile(end) -> dict:
    """Six discs resting on the floor side by side in two layers and a rock clump
    (3 discs) thrown onto them: contacts that last, with tangential springs."""
    d = dry(end)
    d["bodies"] = [{"template": "sphere", "params": {"R": 0.006}, "density": 2500.0,
                    "placement": {"kind": "lattice", "origin": [0.02, 0.0061],
                                  "counts": [3, 2], "spacing": [0.0122, 0.0122]}},
                   {"template": "rock", "params": {"R": 0.006, "n_spheres": 3, "seed": 1},
                    "density": 2500.0, "velocity": [0.3, -0.5],
                    "placement": {"kind": "one", "position": [0.035, 0.06]}}]
    d["output"] = {"interval": 0.01, "fields": [], "tracks": [0, 6]}
    d["numerics"]["dem_substeps"] = 60
    return d


def dam(end, h=0.01, **time) -> dict:
    """A small water column collapsing in a closed planar tank, with floor gauges."""
    return {"name": "small dam break",
            "domain": {"builder": "tank", "mode": "planar",
                       "params": {"size": [0.2, 0.12], "h": h}},
            "phases": {"initial": {"kind": "box", "lo": [0.0, 0.0], "hi": [0.05, 0.1]}},
            "boundary": {t: {"kind": "free_slip"} for t in ("left", "right", "bottom", "top")},
            "time": {"end": end, "cfl": 0.5, "dt_max": 2e-3, **time},
            "output": {"interval": 0.01, "fields": ["u", "p", "alpha"],
                       "gauges": [{"name": "g", "start": [0.02], "end": [0.18], "n": 5}]}}


def run(data, out, restart=None) -> dict:
    return Simulation(Scene.from_dict(data), out, restart=restart, progress=False).run()


def fedem(*args, **kw):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "fedem.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=600, **kw)


#: not state: the wall-clock counter, and the DEM's per-pair force scratch (written
#: for every touching pair in each force evaluation before it is read; np.empty
#: rows otherwise, and unused by the one-thread path)
NOT_STATE = ("vof.counters.wall_s", "dem._p_buf", "dem._p_f", "dem._p_ti", "dem._p_tj",
             "dem._p_en")


def assert_same_checkpoints(a, b, skip=NOT_STATE):
    ca, cb = checkpoint.read(a), checkpoint.read(b)
    assert (ca.t, ca.step) == (cb.t, cb.step)
    for part in ("fields", "dem"):
        A, B = getattr(ca, part), getattr(cb, part)
        assert sorted(A) == sorted(B)
        diff = [k for k in A if k not in skip and not np.array_equal(A[k], B[k], equal_nan=True)]
        assert not diff, f"{part} arrays differ after restart: {diff}"
    return ca


# ---------------------------------------------------------------------------- DEM only
def test_dry_disc_falls_freely_then_rebounds_with_its_restitution(tmp_path, capsys):
    d = dry()  # stiff: a contact of 0.5 ms, during which gravity hardly acts
    d["bodies"][0]["material"] = {"E": 1e10}
    d["numerics"]["dem_substeps"] = 400
    sim = Simulation(Scene.from_dict(d), tmp_path, progress=False)
    assert sim.flow is None and sim.projection is None and sim.forces is None
    assert "no fluid (dry) | DEM 1 clump (1 disc" in capsys.readouterr().out
    sim.run()
    cols, rows = timeseries.read(tmp_path / "series.csv")
    t, y, vy = (rows[:, cols.index(c)] for c in ("t", "body0_y", "body0_vy"))
    R, y0 = 0.005, 0.1
    t_hit = np.sqrt(2 * (y0 - R) / G)
    free = t < t_hit - 1e-3
    assert free.sum() > 20
    # the Verlet update is exact for a constant force: free fall to round-off
    np.testing.assert_allclose(y[free], y0 - 0.5 * G * t[free] ** 2, rtol=0, atol=1e-13)
    np.testing.assert_allclose(vy[free], -G * t[free], rtol=0, atol=1e-11)
    # it leaves the floor with e = 0.5 (the default material) of its impact speed:
    # the flight to the next impact is a parabola whose apex says how fast
    v_in = G * t_hit
    flight = (t > t_hit + 0.005) & (t < t_hit + v_in / G - 0.005)
    c2, c1, c0 = np.polyfit(t[flight], y[flight], 2)
    assert c2 == pytest.approx(-G / 2, rel=1e-9)  # still free flight, in the air
    apex = c0 - c1**2 / (4 * c2)
    assert np.sqrt(2 * G * (apex - R)) / v_in == pytest.approx(0.5, rel=0.01)


def test_dry_restart_is_bit_for_bit(tmp_path):
    full, half = tmp_path / "full", tmp_path / "half"
    run(pile(0.08), full)
    run(pile(0.04), half)
    r = run(pile(0.08), half, restart=half)
    assert r["reason"] == "end"
    ck = assert_same_checkpoints(full / "checkpoint", half / "checkpoint")
    assert np.count_nonzero(ck.dem["dem._touch"]) > 0  # touching: springs carried over
    cf, rf = timeseries.read(full / "series.csv")
    ch, rh = timeseries.read(half / "series.csv")
    assert cf == ch
    common = np.isin(rh[:, 0], rf[:, 0])  # the half run's end is an extra row
    assert np.array_equal(rh[common], rf) and (~common).sum() <= 1


# ---------------------------------------------------------------------------- water/air
def test_two_phase_restart_is_bit_for_bit(tmp_path):
    full, half = tmp_path / "full", tmp_path / "half"
    run(dam(0.04), full)
    run(dam(0.02), half)
    run(dam(0.04), half, restart=half)
    ck = assert_same_checkpoints(full / "checkpoint", half / "checkpoint")
    assert ck.step > 10 and ck.fields["fluid.dt_prev"] > 0  # BDF2 history restored
    cf, rf = timeseries.read(full / "series.csv")
    _, rh = timeseries.read(half / "series.csv")
    common = np.isin(rh[:, 0], rf[:, 0])
    assert np.array_equal(rh[common], rf)
    drift = rf[:, cf.index("drift")]
    assert np.abs(drift).max() < 1e-12  # the VOF conserves water to round-off
    # XDMF on DOLFINx 0.5, VTX (.bp) on 0.9; the restart writes its own segment
    assert {p.stem for p in (full / "fields").iterdir()} == {"flow_000", "phase_000"}
    assert {"flow_001", "phase_001"} <= {p.stem for p in (half / "fields").iterdir()}


def test_one_phase_restart_is_bit_for_bit(tmp_path):
    def channel(end):  # Poiseuille inflow (an expression of y), do-nothing outlet
        return {"gravity": [0.0, 0.0], "time": {"end": end, "cfl": 0.5, "dt_max": 0.05},
                "domain": {"builder": "tank", "mode": "planar",
                           "params": {"size": [0.4, 0.1], "h": 0.02}},
                "boundary": {"left": {"kind": "velocity_inlet",
                                      "value": ["40 * y * (0.1 - y)", 0.0]},
                             "right": {"kind": "outlet"}},
                "output": {"interval": 0.1, "fields": ["u", "p"]}}

    run(channel(0.6), tmp_path / "full")
    run(channel(0.3), tmp_path / "half")
    run(channel(0.6), tmp_path / "half", restart=tmp_path / "half")
    ck = assert_same_checkpoints(tmp_path / "full" / "checkpoint", tmp_path / "half" / "checkpoint")
    assert ck.step == 12 and "vof.alpha" not in ck.fields  # IPCS alone, no VOF


@pytest.mark.parametrize("meshed", [True, False])
def test_still_water_gauge_reads_the_level(tmp_path, meshed):
    level, h = 0.063, 0.01
    d = dam(0.1 if meshed else 0.002, h=h, dt=1e-3)
    d["phases"]["initial"] = ({"kind": "level", "level": level} if meshed else
                              {"kind": "box", "lo": [0.0, 0.0], "hi": [0.2, level]})
    run(d, tmp_path)
    cols, rows = timeseries.read(tmp_path / "series.csv")
    eta = rows[:, [c.startswith("eta_") for c in cols]]
    if meshed:  # the level lies on facets: alpha is 0 or 1, the column integral exact,
        # and the water stays at rest for 100 steps
        assert len(eta) == 11
        np.testing.assert_allclose(eta, level, rtol=0, atol=1e-12)
    else:  # cut cells: alpha times the line's length in them, measured 0.19-0.23 h off
        assert np.abs(eta[0] - level).max() < 0.5 * h


# ---------------------------------------------------------------------------- the command
def test_ctrl_c_writes_a_checkpoint_that_continues(tmp_path):
    scene = tmp_path / "drop.toml"
    scene.write_text(Scene.from_dict(dry(end=100.0)).to_toml())
    out = tmp_path / "out"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "fedem.cli", "run", str(scene), "--out", str(out),
                          "--quiet"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    series = out / "series.csv"
    deadline = time.time() + 300
    while time.time() < deadline and (not series.exists() or
                                      len(series.read_text().splitlines()) < 5):
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) == 1
    assert "interrupted at t =" in stderr and "--restart" in stderr
    ck = checkpoint.read(out / "checkpoint")
    assert ck.t > 0.01 and ck.dem["clumps.x"].shape == (1, 3)
    # the checkpoint holds the free-fall state of its time
    assert ck.dem["clumps.v"][0, 1] == pytest.approx(-G * ck.t, rel=1e-9)
    more = tmp_path / "more.toml"  # the same scene with another end
    more.write_text(Scene.from_dict(dry(end=ck.t + 0.02)).to_toml())
    r = fedem("run", more, "--restart", out, "--quiet")
    assert r.returncode == 0, r.stderr
    cols, rows = timeseries.read(series)
    assert rows[-1, 0] >= ck.t + 0.02 - 1e-9 and np.all(np.diff(rows[:, 0]) > 0)
    t, y = rows[:, 0], rows[:, cols.index("body0_y")]
    np.testing.assert_allclose(y, 0.1 - 0.5 * G * t**2, rtol=0, atol=1e-12)  # still falling


def test_blow_up_stops_with_one_line_and_keeps_the_checkpoint(tmp_path):
    # an inflow at 1 m/s with dt = 0.5 s on 2 cm cells: CFL ~ 25 > the abort limit 20
    d = {"domain": {"builder": "tank", "mode": "planar", "params": {"size": [0.4, 0.1],
                                                                     "h": 0.02}},
         "boundary": {"left": {"kind": "velocity_inlet", "value": [1.0, 0.0]},
                      "right": {"kind": "outlet"}},
         "time": {"end": 5.0, "dt": 0.5}, "output": {"interval": 0.5, "fields": ["u", "p"]}}
    with pytest.raises(RunStopped) as e:
        run(d, tmp_path)
    msg = str(e.value)
    assert len(msg.splitlines()) == 1 and "CFL" in msg and "last checkpoint in" in msg
    ck = checkpoint.read(tmp_path / "checkpoint")  # the last good state: t = 0
    assert ck.t == 0.0 and np.isfinite(ck.fields["fluid.u"]).all()


@pytest.mark.parametrize("base, edit, key", [
    (dry, lambda d: d["time"].update(end=-1.0), "time.end"),
    (dry, lambda d: d["output"].update(fields=["u"]), "output.fields[0]"),
    (dry, lambda d: d.update(phases={"fluid": True}), "bodies"),  # bodies in water: issue #5
    (dam, lambda d: d["numerics"].update(degree=3), "numerics.degree"),  # not ignored
])
def test_bad_scene_is_one_line_and_exit_2(tmp_path, base, edit, key):
    d = base(0.01)
    d.setdefault("numerics", {})
    edit(d)
    p = tmp_path / "bad.toml"
    from fedem.scene import dumps_toml

    p.write_text(dumps_toml(d))
    r = fedem("run", p, "--out", tmp_path / "out")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert r.stderr.startswith(f"fedem run: error: {key}:")


def test_restart_refuses_another_scene(tmp_path):
    run(dry(end=0.01), tmp_path)
    other = dry(end=0.02)
    other["numerics"]["dem_substeps"] = 50
    with pytest.raises(SceneError, match=r"^numerics.dem_substeps: differs from the scene"):
        run(other, tmp_path, restart=tmp_path)


def test_grains_demo_scene_only_loses_energy(tmp_path):
    """demos/scenes/grains.toml (0.4 s of it): gravity does the only work, contacts
    dissipate (e = 0.3, friction), so the total energy never exceeds its start."""
    import dataclasses

    s = Scene.from_toml(ROOT / "demos" / "scenes" / "grains.toml")
    s = dataclasses.replace(s, time=dataclasses.replace(s.time, end=0.4))
    Simulation(s, tmp_path, progress=False).run()
    cols, rows = timeseries.read(tmp_path / "series.csv")
    E = rows[:, cols.index("dem_energy")]
    assert np.all(E <= E[0] * (1 + 1e-9)) and E[-1] < 0.97 * E[0]
