"""fedem.simulation and `fedem run`: what a run must get right, measured.

- a dry disc falls as free fall (velocity Verlet is exact for constant g) until it
  touches the floor, and leaves it with the restitution of its material;
- restart is bit for bit: a run to T equals a run to T/2 + a restart to T, for a
  dry DEM scene with colliding clumps and for water/air;
- a wave gauge in still water reads the level: to round-off when the level is
  meshed (the default for a level in a tank), to a fraction of a cell when not;
- bodies in water (the resolved coupling): a sphere released from rest starts
  with the acceleration of its weight less buoyancy over its mass plus the added
  mass, a light one rises with the same added mass, a neutrally buoyant one
  stays put, a coupled restart is bit for bit, and
  demos/scenes/falling_sphere.toml steps exactly as demos/falling_sphere.py;
- Ctrl-C leaves a readable checkpoint that continues; a run that blows up stops
  with one line and keeps its checkpoint; bad input is one line and exit code 2.
"""

from __future__ import annotations

import math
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


def dry(end=0.2, y0=0.1, height=0.2, **kw) -> dict:
    """A disc (R = 5 mm) dropped from y = y0 (m) in a planar box, no fluid."""
    d = {"name": "dry drop",
         "domain": {"builder": "tank", "mode": "planar",
                    "params": {"size": [0.1, height], "h": 0.02}},
         "phases": {"fluid": False},
         "bodies": [{"template": "sphere", "params": {"R": 0.005}, "density": 2500.0,
                     "placement": {"kind": "one", "position": [0.05, y0]}}],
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


def sphere(end, rho_p=1200.0, cells=10, **time) -> dict:
    """A sphere (R = 5 mm) released from rest on the axis of a closed cylinder of
    water (radius 6 R, height 12 R), axisymmetric; `cells` per diameter within a
    box around its path, 3 times coarser outside; 1 ms steps unless `time` says."""
    R = 0.005
    h = 2 * R / cells
    return {"name": "sphere in water",
            "domain": {"builder": "tank", "mode": "axisymmetric",
                       "params": {"size": [6 * R, 12 * R], "h": 3 * h,
                                  "refine": [{"kind": "box", "lo": [0.0, 4 * R],
                                              "hi": [1.5 * R, 10 * R], "h": h,
                                              "grow": 2 * R}]}},
            "phases": {"water": {"rho": 1000.0, "mu": 1e-3}},
            "boundary": {"left": {"kind": "free_slip"}},
            "bodies": [{"template": "sphere", "params": {"R": R}, "density": rho_p,
                        "placement": {"kind": "one", "position": [0.0, 7 * R]}}],
            "time": {"end": end, **(time or {"dt": 1e-3})},
            "numerics": {"dem_substeps": 200},  # only the scene check reads it in water
            "output": {"interval": 1e-3, "fields": [], "bodies": False, "tracks": [0]}}


def run(data, out, restart=None) -> dict:
    return Simulation(Scene.from_dict(data), out, restart=restart, progress=False).run()


def fedem(*args, **kw):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "fedem.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=600, **kw)


#: not state: the wall-clock counter, and the DEM's per-pair force scratch (written
#: for every touching pair in each force evaluation before it is read; np.empty
#: rows otherwise, and unused by the one-thread path)
NOT_STATE = ("vof.counters.wall_s", "dem._p_buf", "dem._p_out")


def assert_same_checkpoints(a, b, skip=NOT_STATE, rtol=0.0):
    """The two checkpoints hold the same state: bit for bit, or with rtol > 0 to that
    relative tolerance of each array's largest value."""
    ca, cb = checkpoint.read(a), checkpoint.read(b)
    assert (ca.t, ca.step) == (cb.t, cb.step)
    for part in ("fields", "dem"):
        A, B = getattr(ca, part), getattr(cb, part)
        assert sorted(A) == sorted(B)

        def same(x, y):
            if not rtol or x.dtype.kind not in "fc":
                return np.array_equal(x, y, equal_nan=True)
            return np.allclose(x, y, rtol=0.0, atol=rtol * max(np.abs(x).max(initial=0), 1e-300))

        diff = [k for k in A if k not in skip and not same(A[k], B[k])]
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
@pytest.mark.parametrize("reuse_lu", [0, 20])
def test_two_phase_restart_is_bit_for_bit(tmp_path, reuse_lu):
    """Also with the LU kept over steps (numerics.reuse_lu): a checkpoint renews it as a
    restart's first step does, so the restarted run takes the same Krylov steps. Bit
    for bit on DOLFINx 0.5; on Debian 13 (DOLFINx 0.9 and its PETSc) two identical runs
    of GMRES on MUMPS's LU already differ by ~1e-15 before any restart (not the BLAS
    or OpenMP thread counts: 1 thread each changes nothing), so there the restarted
    state is held to 1e-9 of each field instead (but the flux correction's potential,
    which is defined up to a constant in this closed tank: only its differences act)."""
    full, half = tmp_path / "full", tmp_path / "half"

    def case(end):
        return dam(end) | {"numerics": {"reuse_lu": reuse_lu}}

    run(case(0.04), full)
    run(case(0.02), half)
    run(case(0.04), half, restart=half)
    from fedem._dolfinx import NEW_API

    rtol = 1e-9 if reuse_lu and NEW_API else 0.0
    skip = NOT_STATE + (("fluxes._psi",) if rtol else ())
    ck = assert_same_checkpoints(full / "checkpoint", half / "checkpoint", skip, rtol)
    assert ck.step > 10 and ck.fields["fluid.dt_prev"] > 0  # BDF2 history restored
    cf, rf = timeseries.read(full / "series.csv")
    _, rh = timeseries.read(half / "series.csv")
    if rtol:  # the rows at the full run's output times (equal to ~1e-15 there)
        common = np.isclose(rh[:, None, 0], rf[None, :, 0], rtol=0, atol=1e-12).any(axis=1)
        assert np.allclose(rh[common], rf, rtol=rtol, atol=1e-15)
    else:
        common = np.isin(rh[:, 0], rf[:, 0])
        assert np.array_equal(rh[common], rf)
    drift = rf[:, cf.index("drift")]
    assert np.abs(drift).max() < 1e-12  # the VOF conserves water to round-off
    # XDMF on DOLFINx 0.5, VTX (.bp) on 0.9; the restart writes its own segment
    assert {p.stem for p in (full / "fields").iterdir()} <= {"flow_000", "phase_000",
                                                              "flow", "phase"}
    assert {"flow_001", "phase_001"} <= {p.stem for p in (half / "fields").iterdir()}
    if (full / "fields" / "phase_000.xdmf").exists():
        # XDMF: phase.xdmf indexes both segments as one series, each output time once,
        # the times of the uninterrupted run's
        tf, _ = xdmf_series(full / "fields" / "phase.xdmf", "alpha")
        th, data = xdmf_series(half / "fields" / "phase.xdmf", "alpha")
        assert np.allclose(th, tf, rtol=0, atol=1e-12) and np.all(np.diff(th) > 0)
        assert set(data) == {"phase_000.h5", "phase_001.h5"}


def xdmf_series(path, name: str) -> tuple[np.ndarray, list[str]]:
    """Times and HDF5 files of the temporal collection `name` of an XDMF file."""
    import xml.etree.ElementTree as ET

    dom = ET.parse(path).getroot().find("Domain")
    coll = next(g for g in dom.findall("Grid")
                if g.get("Name") == name and g.get("CollectionType") == "Temporal")
    grids = coll.findall("Grid")
    return (np.array([float(g.find("Time").get("Value")) for g in grids]),
            [g.find("Attribute/DataItem").text.split(":")[0] for g in grids])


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


@pytest.mark.parametrize("mode", ["planar", "axisymmetric"])
def test_series_fluid_energy_is_that_of_poiseuille_flow(tmp_path, mode):
    """The series' fluid_energy, 1/2 int rho |u|^2: for plane Poiseuille flow
    (J per metre of depth) and Hagen-Poiseuille flow in a pipe (axisymmetric, the
    revolved pipe), fed their own profile at the inlet; viscous (nu = 0.01 m^2/s,
    Re ~ 1), so steady after ~0.2 s. P2 holds the parabola exactly: what remains
    is the do-nothing outlet's disturbance (~1e-5) and the solver tolerances."""
    rho, L = 1000.0, 0.1
    if mode == "planar":  # channel 4L x L, u = 40 y (L - y), 0.1 m/s on the centre line
        size, tags = [4 * L, L], {"left": {"kind": "velocity_inlet",
                                           "value": ["40 * y * (0.1 - y)", 0.0]},
                                  "right": {"kind": "outlet"}}
        exact = 0.5 * rho * 4 * L * 1600 * L**5 / 30
    else:  # pipe R = 0.02 m, length L, u_z = 0.2 (1 - r^2/R^2)
        R = 0.02
        size, tags = [R, L], {"bottom": {"kind": "velocity_inlet",
                                         "value": [0.0, f"0.2 * (1 - (x / {R})**2)"]},
                              "top": {"kind": "outlet"}, "left": {"kind": "free_slip"}}
        exact = 0.5 * rho * L * 2 * math.pi * 0.2**2 * R**2 / 6
    d = {"gravity": [0.0, 0.0], "time": {"end": 1.0, "cfl": 0.5, "dt_max": 0.02},
         "phases": {"water": {"rho": rho, "mu": 10.0}},
         "domain": {"builder": "tank", "mode": mode, "params": {"size": size,
                                                                "h": min(size) / 5}},
         "boundary": tags, "output": {"interval": 0.1, "fields": []}}
    run(d, tmp_path)
    cols, rows = timeseries.read(tmp_path / "series.csv")
    energy = rows[:, cols.index("fluid_energy")]
    assert energy[0] == 0.0  # the fluid starts at rest
    np.testing.assert_allclose(energy[rows[:, 0] >= 0.5], exact, rtol=1e-4)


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
    # dropped from 1.9 m: 0.62 s of free fall, far more than the run gets to before
    # the interrupt lands (from 0.1 m the disc could reach the floor within the
    # 0.02 s continued after a late interrupt, and the check below failed)
    y0, height = 1.9, 2.0
    scene.write_text(Scene.from_dict(dry(end=100.0, y0=y0, height=height)).to_toml())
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
    assert ck.t + 0.02 < math.sqrt(2 * (y0 - 0.005) / G)  # still in the air at the end
    more.write_text(Scene.from_dict(dry(end=ck.t + 0.02, y0=y0, height=height)).to_toml())
    r = fedem("run", more, "--restart", out, "--quiet")
    assert r.returncode == 0, r.stderr
    cols, rows = timeseries.read(series)
    assert rows[-1, 0] >= ck.t + 0.02 - 1e-9 and np.all(np.diff(rows[:, 0]) > 0)
    t, y = rows[:, 0], rows[:, cols.index("body0_y")]
    np.testing.assert_allclose(y, y0 - 0.5 * G * t**2, rtol=0, atol=1e-12)  # still falling


def test_blow_up_stops_with_one_line_and_keeps_the_checkpoint(tmp_path):
    """A dam break held to dt = 20 ms on 1 cm cells (CFL ~2 at first, ~7 at 0.08 s):
    the explicit convection feeds the surge until the CFL passes the abort limit.
    The run stops with one line, and its last output, series row and checkpoint
    (from before the stop, not t = 0) stay readable."""
    d = dam(2.0, h=0.01, dt=0.02)
    del d["time"]["cfl"], d["time"]["dt_max"]
    d["output"]["interval"] = 0.04
    with pytest.raises(RunStopped) as e:
        run(d, tmp_path)
    msg = str(e.value)
    assert len(msg.splitlines()) == 1 and "CFL" in msg and "last checkpoint in" in msg
    t_stop = float(msg.split(" t = ")[1].split(" s")[0])
    ck = checkpoint.read(tmp_path / "checkpoint")
    assert 0.0 < ck.t < t_stop and np.isfinite(ck.fields["fluid.u"]).all()
    _, rows = timeseries.read(tmp_path / "series.csv")
    assert rows[-1, 0] == ck.t and np.isfinite(rows).all()


def test_progress_bar_shows_time_dt_cfl_drift_body_speed_and_eta():
    """The bar on a terminal: t/end, dt, CFL, dV/V, the fastest body, and an ETA
    from the simulated time per wall second so far; in a log (no terminal) one plain
    line per output time only."""
    import io

    from fedem.simulation import Progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    bar = Progress(end=2.0, t0=0.5, stream=tty)
    bar.wall0 = time.perf_counter() - 30.0  # 0.5 s simulated in 30 s: 60 s to go for 1 s
    bar.update(1.0, 2.5e-3, 0.83, -3.7e-15, 2.19, output=False)
    shown = tty.getvalue()
    assert shown.startswith("\r[" + "#" * 15 + "." * 15 + "] t 1/2 s  dt 0.0025 s  CFL 0.83"), shown
    assert "dV/V -3.7e-15  v_body 2.19 m/s  ETA 00:01:0" in shown  # 60 s + the test's own
    log = io.StringIO()  # not a terminal
    bar = Progress(end=2.0, t0=0.0, stream=log)
    bar.update(0.1, 1e-3, math.nan, math.nan, math.nan, output=False)  # NaN: not shown
    assert log.getvalue() == ""
    bar.update(0.2, 1e-3, math.nan, math.nan, math.nan, output=True)
    line = log.getvalue()
    assert line.startswith("t 0.2/2 s  dt 0.001 s  ETA ") and line.count("\n") == 1, line


@pytest.mark.parametrize("base, edit, key", [
    (dry, lambda d: d["time"].update(end=-1.0), "time.end"),
    (dry, lambda d: d["output"].update(fields=["u"]), "output.fields[0]"),
    (dry, lambda d: d["numerics"].update(virtual_mass=-1.0), "numerics.virtual_mass"),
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


def test_restart_may_shorten_the_step_as_a_stop_message_advises(tmp_path, capsys):
    """A stopped run's message says "shorten dt" or "raise virtual_mass": a restart
    may change those step controls (and the end), says so, and then steps with them."""
    run(dam(0.02), tmp_path)
    cols0, before = timeseries.read(tmp_path / "series.csv")
    assert before[1:, cols0.index("dt")].max() > 1.5e-3  # under the scene's dt_max, 2 ms
    capsys.readouterr()
    run(dam(0.04, dt_max=1e-3), tmp_path, restart=tmp_path)
    assert "restart with time.dt_max 0.002 -> 0.001" in capsys.readouterr().out
    cols, rows = timeseries.read(tmp_path / "series.csv")
    after = rows[rows[:, 0] > 0.02 + 1e-12]
    assert len(after) >= 2 and after[:, cols.index("dt")].max() <= 1e-3 + 1e-15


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


# ---------------------------------------------------------------------------- bodies in water
def test_sphere_starts_with_the_added_mass_acceleration(tmp_path):
    """From rest, before drag and the (unresolved) history force act, a sphere of
    1200 kg/m^3 in water accelerates at g (rho_p - rho_f) / (rho_p + rho_f / 2)
    (potential flow: added mass of half the displaced water). Measured over the
    first 10 ms (a = 2 |dz| / t^2, 10 steps): 0.851 of it at 10 cells per diameter,
    0.886 at 20; the diffuse penalty interface carries fluid with the body (an
    effective added mass of 0.8 and 0.7), which shrinks as the mesh is refined."""
    rho_p, rho_f = 1200.0, 1000.0
    a0 = G * (rho_p - rho_f) / (rho_p + rho_f / 2)
    err = {}
    for cells in (10, 20):
        out = tmp_path / f"c{cells}"
        sim = Simulation(Scene.from_dict(sphere(0.01, rho_p, cells)), out, progress=False)
        assert sim.coupling is not None and sim.dem.clumps.x[0].tolist() == [0, 0, 0.035]
        sim.run()
        cols, rows = timeseries.read(out / "series.csv")
        t, z = rows[:, 0], rows[:, cols.index("body0_z")]
        assert len(t) == 11 and np.all(rows[:, cols.index("body0_r")] == 0)
        err[cells] = 2 * (z[0] - z[-1]) / t[-1] ** 2 / a0 - 1
    assert abs(err[10]) < 0.17 and abs(err[20]) < 0.13
    assert abs(err[20]) < abs(err[10])  # converging


def test_light_sphere_rises_with_the_same_added_mass(tmp_path):
    """A sphere of 300 kg/m^3 rises; its start gives the same effective added-mass
    coefficient C = (rho_p - rho_f) g / (rho_f a) - rho_p / rho_f as the heavy
    sphere at the same mesh (measured 0.80 and 0.80 at 10 cells per diameter):
    the coupling's error is in the entrained fluid, not in how it treats a light
    body (virtual mass on, numerics.virtual_mass = 1). Without the virtual mass the
    explicit exchange amplifies and the run stops with one line naming the key."""
    C = {}
    for rho_p in (1200.0, 300.0):
        out = tmp_path / f"rho{rho_p:g}"
        run(sphere(0.01, rho_p), out)
        cols, rows = timeseries.read(out / "series.csv")
        t, z = rows[:, 0], rows[:, cols.index("body0_z")]
        a = 2 * (z[-1] - z[0]) / t[-1] ** 2
        C[rho_p] = (rho_p - 1000.0) * -G / (1000.0 * a) - rho_p / 1000.0
    assert C[300.0] == pytest.approx(C[1200.0], abs=0.05)
    assert 0.5 <= C[1200.0] < 1.0  # potential flow: 1/2 (the test above)
    d = sphere(0.05, 300.0)
    d["numerics"]["virtual_mass"] = 0.0
    with pytest.raises(RunStopped) as e:
        run(d, tmp_path / "explicit")
    msg = str(e.value)
    assert len(msg.splitlines()) == 1 and "coupling unstable" in msg
    assert "numerics.virtual_mass = 0" in msg and "last checkpoint in" in msg


def test_disc_starts_with_the_added_mass_of_a_cylinder(tmp_path):
    """Planar: a disc (a cylinder of unit depth) of 1200 kg/m^3 starts at
    g (rho_p - rho_f) / (rho_p + rho_f), its added mass the displaced water's;
    measured 0.86 of it over 10 ms at 10 cells per diameter. It falls
    straight: its spin from the mesh's asymmetry keeps omega R below 5 % of its
    speed (before the coupling's rotation took the disc's own moment it blew up
    within 3 steps)."""
    R = 0.005
    d = sphere(0.01)
    h = d["domain"]["params"]["refine"][0]["h"]
    d["domain"] = {"builder": "tank", "mode": "planar",
                   "params": {"size": [12 * R, 12 * R], "h": 3 * h,
                              "refine": [{"kind": "box", "lo": [4.5 * R, 4 * R],
                                          "hi": [7.5 * R, 10 * R], "h": h, "grow": 2 * R}]}}
    d["boundary"] = {}
    d["bodies"][0]["placement"]["position"] = [6 * R, 7 * R]
    run(d, tmp_path)
    cols, rows = timeseries.read(tmp_path / "series.csv")
    t, y, vy, wz = (rows[:, cols.index(c)] for c in ("t", "body0_y", "body0_vy", "body0_wz"))
    a0 = G * 200.0 / 2200.0
    assert 2 * (y[0] - y[-1]) / t[-1] ** 2 == pytest.approx(a0, rel=0.17)
    assert np.all(np.abs(wz[1:]) * R < 0.05 * np.abs(vy[1:]))
    assert np.abs(rows[:, cols.index("body0_x")] - 6 * R).max() < 1e-3 * R


def test_neutrally_buoyant_sphere_stays_put(tmp_path):
    """rho_p = rho_f: weight and buoyancy cancel, up to the projected volume's error
    eps (buoyancy rho_f g eps V too much): the sphere moves only at that
    acceleration, g eps rho_f / (rho_p + rho_f / 2) within 50 %, ~1e-5 g."""
    sim = Simulation(Scene.from_dict(sphere(0.02, 1000.0)), tmp_path, progress=False)
    eps = float(sim.projection.clump_volumes()[0] / sim.dem.clumps.volume[0] - 1)
    sim.run()
    cols, rows = timeseries.read(tmp_path / "series.csv")
    t, v = rows[:, 0], rows[:, cols.index("body0_vz")]
    a_eps = G * eps / 1.5
    assert abs(eps) < 1e-4
    np.testing.assert_allclose(v[1:] / t[1:], a_eps, rtol=0.5, atol=1e-6 * G)
    # the hydrodynamic force is the buoyancy, rho_f g V = the weight, to eps
    F = rows[:, cols.index("body0_Fz")]
    W = 1000.0 * G * sim.dem.clumps.volume[0]
    np.testing.assert_allclose(F, W, rtol=2 * max(abs(eps), 1e-5))


def test_coupled_restart_is_bit_for_bit(tmp_path):
    full, half = tmp_path / "full", tmp_path / "half"

    def scene(end):  # adaptive dt (the coupling's body-travel rule), the beta field
        d = sphere(end, cells=8, cfl=0.5, dt_max=2e-3)
        d["output"].update(fields=["u", "p", "beta"], interval=2e-3)
        return d

    run(scene(0.016), full)
    run(scene(0.008), half)
    run(scene(0.016), half, restart=half)
    ck = assert_same_checkpoints(full / "checkpoint", half / "checkpoint")
    assert ck.step >= 8 and ck.dem["dem.clock.dt"] > 0 and ck.dem["coupling.step_count"] == ck.step
    assert ck.dem["coupling.force"][0, 2] != 0 and np.any(ck.dem["coupling.accel"] != 0)
    cf, rf = timeseries.read(full / "series.csv")
    _, rh = timeseries.read(half / "series.csv")
    common = np.isin(rh[:, 0], rf[:, 0])
    assert np.array_equal(rh[common], rf)
    assert "body0_Fz" in cf and rf[-1, cf.index("body0_vz")] < -0.01  # falling
    # the segment (and on XDMF its index, flow.xdmf / phase.xdmf)
    assert {p.stem for p in (full / "fields").iterdir()} - {"flow", "phase"} == {
        "flow_000", "phase_000"}


def test_falling_sphere_scene_is_the_demo_case(tmp_path):
    """demos/scenes/falling_sphere.toml is demos/falling_sphere.py's seed case at
    its quick level (terminal velocity 4.2 % from the drag curve there): the same
    mesh and, step by step, the same sphere, to the bit."""
    import sys

    sys.path.insert(0, str(ROOT / "demos"))
    import falling_sphere as demo

    sim = Simulation(Scene.from_toml(ROOT / "demos" / "scenes" / "falling_sphere.toml"),
                     tmp_path, progress=False)
    _, cp = demo.build("seed", demo.LEVELS["quick"]["cells"])
    assert np.array_equal(sim.domain.mesh.geometry.x, cp.fluid.msh.geometry.x)
    a, b = sim.dem.clumps, cp.dem.clumps
    for _ in range(6):
        sim.step()
        s = cp.step()
        assert sim.t == s.t
        assert np.array_equal(a.x, b.x) and np.array_equal(a.v, b.v)
        assert np.array_equal(sim.forces.force, cp.forces.force)
    assert b.v[0, 2] < -0.01  # released from rest, under way


def test_landslide_scene_heap_falls_freely_through_air(tmp_path):
    """demos/scenes/landslide.toml, its first 0.05 s: 130 clumps in a heap over the
    bank fall through air before any touches the bank (the lowest is 6 cm above
    it, 0.11 s of fall) or another: their mean velocity is -g t but for the air
    (the clumps span 0.4 cells of 3 cm there and drag the air of the cells they
    touch: 0.38 % slower, measured; a virtual mass of water's density, not the
    enclosed air's, made it 1.2 %; tolerance 0.8 %), none turns sideways, and
    the water below, which nothing has touched, stays at rest (the mesh holds
    its level; through cells it ran at 0.5 m/s by then)."""
    import dataclasses

    s = Scene.from_toml(ROOT / "demos" / "scenes" / "landslide.toml")
    s = dataclasses.replace(s, time=dataclasses.replace(s.time, end=0.05),
                            output=dataclasses.replace(s.output, fields=[]))
    sim = Simulation(s, tmp_path, progress=False)
    assert sim.coupling is not None and sim.flow.solver.vof is not None
    sim.run()
    c = sim.dem.clumps
    v = (c.mass @ c.v[:, :2]) / c.mass.sum()
    print(sim.t, v, -G * sim.t, sim.flow.solver.max_speed("water"))
    assert v[1] == pytest.approx(-G * sim.t, rel=8e-3)
    assert abs(v[0]) < 1e-3 * G * sim.t
    assert sim.flow.solver.max_speed("water") < 1e-3


def test_python_api_at_the_top_level_runs_a_scene_file(tmp_path):
    """`import fedem` loads no solver; fedem.run(path) is the run of fedem.Simulation:
    the same time series, bit for bit (a dry pile, 0.02 s)."""
    import fedem
    from fedem.scene import dumps_toml

    p = tmp_path / "pile.toml"
    p.write_text(dumps_toml(pile(0.02)))
    a = fedem.run(p, tmp_path / "a", progress=False)
    b = fedem.Simulation(fedem.Scene.from_toml(p), tmp_path / "b", progress=False).run()
    assert a["steps"] == b["steps"] > 0
    ca, ra = timeseries.read(tmp_path / "a" / "series.csv")
    cb, rb = timeseries.read(tmp_path / "b" / "series.csv")
    assert ca == cb and np.array_equal(ra, rb)
    r = subprocess.run([sys.executable, "-c", "import fedem, sys; "
                        "print('dolfinx' in sys.modules or 'numba' in sys.modules)"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.stdout.strip() == "False"
