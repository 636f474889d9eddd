"""DEM.free_flight: when one long step may replace many (the coupling's free flight).

A sphere of R = 1 mm falls towards a triangulated floor. Far above it the
Verlet lists are empty and free_flight holds for a reach below a quarter of
the skin; as the accumulated displacement would outgrow the lists, it
rebuilds them and still holds; within the skin of the floor it is False.
A long free-flight step reproduces free fall exactly (velocity Verlet is
exact for a constant force).
"""

import numpy as np
import pytest

from fedem import dem
from tests.unit.test_dem_walls import grid_floor

R = 1e-3
G = 9.81


def falling(z0):
    V, F = grid_floor()
    c = dem.ClumpSet.from_templates(dem.sphere(R), [[0.5, 0.5, z0]], density=2500.0)
    return dem.DEM(c, dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.3), walls=(V, F),
                   gravity=(0.0, 0.0, -G))


def test_free_flight_far_from_walls_and_exact_free_fall():
    d = falling(0.1)
    q = 0.2 * d.skin
    assert d.free_flight(q)
    assert not d.free_flight(0.3 * d.skin)  # beyond a quarter of the skin
    rebuilds = d.n_rebuilds
    t = 0.0
    for _ in range(5):  # each step moves q: the lists must be rebuilt on the way
        dt = np.sqrt(2 * q / G) if t == 0 else q / abs(d.clumps.v[0, 2])
        assert d.free_flight(q * 0.999)
        d.dt = dt
        d.step(1)
        t += dt
    assert d.n_rebuilds > rebuilds
    assert d.clumps.x[0, 2] == pytest.approx(0.1 - 0.5 * G * t * t, rel=1e-12)
    assert d.clumps.v[0, 2] == pytest.approx(-G * t, rel=1e-12)


def test_no_free_flight_within_the_skin_of_a_wall():
    d = falling(R + 0.5 * falling(1.0).skin)
    assert not d.free_flight(1e-9)
