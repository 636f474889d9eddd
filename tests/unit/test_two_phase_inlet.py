"""A velocity inlet in a water/air scene: the water the inlet's alpha lets in is the
water the tank gains, and the bore it pushes into still water runs at the speed of
shallow-water theory.

A planar tank 0.4 x 0.2 m, water at rest to y = h = 0.1 m (the mesh conforms to the
level, cells of 1 cm), open top, free-slip walls; the left wall lets water in below
the level at U = 0.2 m/s (value "0.2 * (y < 0.1025)", alpha "y < 0.1": water through
the facets below the level, a little air through the one above it, a closed wall
higher up): q = U h = 0.02 m^2/s (per metre of depth). A bore of height d and speed c
carries it, q = c d with c = sqrt(g (h + d) (2 h + d) / (2 h)) (mass and momentum
across the jump): d = 17.8 mm, c = 1.122 m/s (sqrt(g h) = 0.99 m/s). The scene's
"auto" numerics take the energy-stable inertia and gravity on the interface for an
inlet (fedem.scene: BDF2 blew this bore up at t = 0.19 s; rho g in every cell, with
the level the inflow raises cutting cells, drove an air current of metres per
second)."""

import math

import numpy as np
import pytest

from fedem.io import timeseries
from fedem.scene import Scene
from fedem.simulation import Simulation

H, G = 0.1, 9.81


def inlet_tank(U=0.2, end=0.45, **numerics) -> dict:
    return {"name": "tank filled through an inlet",
            "domain": {"builder": "tank", "mode": "planar",
                       "params": {"size": [0.4, 0.2], "h": 0.01, "level": H}},
            "phases": {"initial": {"kind": "level", "level": H}},
            # the profile's step between the mesh nodes at y = 0.1 and 0.105: at a node
            # it would depend on the round-off of the node's y, which differs between
            # partitions (0.1 on 2 ranks, 0.09999999999999999 on 1: 1.7 % less inflow)
            "boundary": {"left": {"kind": "velocity_inlet",
                                  "value": [f"{U} * (y < 0.1025)", 0.0], "alpha": "y < 0.1"},
                         "right": {"kind": "free_slip"}, "bottom": {"kind": "free_slip"},
                         "top": {"kind": "open_top"}},
            "time": {"end": end, "cfl": 0.5, "dt_max": 5e-3},
            "numerics": numerics,
            "output": {"interval": 0.01, "fields": [],
                       "gauges": [{"name": "g", "start": [0.1], "end": [0.3], "n": 2}]}}


def bore(q: float) -> tuple[float, float]:
    """Height d (m) and speed c (m/s) of the bore carrying q (m^2/s) into depth H."""
    from scipy.optimize import brentq

    d = brentq(lambda d: q - d * math.sqrt(G * (H + d) * (2 * H + d) / (2 * H)), 1e-9, H)
    return d, q / d


def test_inlet_fills_the_tank_exactly_and_its_bore_runs_at_theory_speed(tmp_path):
    U = 0.2
    scene = Scene.from_dict(inlet_tank(U)).validate()
    m = scene.model()
    assert "energy-stable BDF1" in m and "gravity on the interface" in m
    sim = Simulation(scene, tmp_path, progress=False)
    sim.run()
    cols, rows = timeseries.read(tmp_path / "series.csv")
    t, V = rows[:, 0], rows[:, cols.index("volume")]
    q = U * H
    # the VOF moves with the velocity of the step before (zero in the first step), then
    # with the inlet's, whose flux is exact (constant u on straight facets)
    np.testing.assert_allclose(np.diff(V[1:]), q * np.diff(t[1:]), rtol=0, atol=1e-12)
    assert q * (t[-1] - 5e-3) <= V[-1] - V[0] <= q * t[-1]
    stats = sim.flow.vof.stats()
    assert stats["inflow"] == pytest.approx(V[-1] - V[0], rel=1e-12)
    assert abs(stats["balance"]) < 1e-12
    # the bore's mid-height passes the gauges at x = 0.1 and 0.3 m: its speed within
    # 10 % of theory (measured -6 %; the front is an undular bore, its lead wave ~1.4 d)
    d, c = bore(q)
    eta = rows[:, [cols.index("eta_g_0"), cols.index("eta_g_1")]] - H
    arrive = [np.interp(0.5 * d, eta[: np.argmax(eta[:, j] > 0.5 * d) + 1, j],
                        t[: np.argmax(eta[:, j] > 0.5 * d) + 1]) for j in (0, 1)]
    speed = 0.2 / (arrive[1] - arrive[0])
    print(f"bore d {d * 1e3:.1f} mm, c {c:.3f} m/s; fedem {speed:.3f} m/s")
    assert speed == pytest.approx(c, rel=0.10)
    assert 0.8 * d < eta[-1, 0] < 1.6 * d  # the raised level behind the front


def test_volume_gravity_lets_the_risen_level_drive_an_air_current(tmp_path):
    """What gravity_form "auto" avoids: a gentle inflow (U = 0.05 m/s) with rho g in
    every cell, the level it raises cutting cells: metres per second of air current at
    the surface by 0.3 s (measured 1.2 m/s; 0.085 m/s with gravity on the interface)."""
    sim = Simulation(Scene.from_dict(inlet_tank(0.05, 0.3, gravity_form="volume")).validate(),
                     tmp_path, progress=False)
    sim.run()
    y = sim.flow.fluid.V.tabulate_dof_coordinates()[:, 1]
    speed = np.linalg.norm(sim.flow.fluid.u.x.array.reshape(-1, 2), axis=1)
    assert speed[y > 0.12].max() > 0.5
