"""Many-body runs in a closed box of wall triangles: energy conservation of
elastic collisions, determinism, and independence of the neighbour lists.

Reference: with e = 1 and mu = 0 the Hertz contacts are conservative, so
kinetic + elastic energy is a constant; velocity Verlet keeps its error
bounded (no drift) when the contacts are resolved in time.
"""

import numba
import numpy as np
import pytest

from fedem import dem

R, L = 0.01, 0.1


def box(L=L):
    """The closed cube [0, L]^3 as 12 triangles (vertex id = x + 2y + 4z)."""
    V = np.array([[x, y, z] for z in (0, L) for y in (0, L) for x in (0, L)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return V, np.array([f for a, b, c, d in quads for f in ([a, b, c], [a, c, d])])


def gas(n=3, seed=1, **kw):
    """n^3 spheres on a lattice in the box with random velocities (zero mean)."""
    g = (np.arange(n) + 0.5) * L / n
    X = np.array([[x, y, z] for x in g for y in g for z in g])
    rng = np.random.default_rng(seed)
    v = rng.normal(size=X.shape)
    v -= v.mean(axis=0)
    w = rng.normal(scale=50.0, size=X.shape)
    return dem.ClumpSet.from_templates(dem.sphere(R), X, velocity=v, omega=w, density=2500.0,
                                       **kw)


def test_elastic_spheres_in_a_box_conserve_energy_over_1000_collisions():
    mat = dem.Material(E=1e7, nu=0.3, e=1.0, mu=0.0)
    cs = gas()
    probe = dem.DEM(cs.copy(), mat, walls=box(), gravity=(0, 0, 0))
    d = dem.DEM(cs, mat, walls=box(), gravity=(0, 0, 0), dt=0.05 * probe.dt_rayleigh)
    E0 = d.energy()["total"]
    err = []
    while d.n_contacts_started < 1000:
        d.step(100)
        err.append(d.energy()["total"] / E0 - 1)
        assert d.t < 2.0
    assert max(np.abs(err)) < 1e-3
    assert d.n_rebuilds > 10  # the lists were rebuilt many times on the way
    # everything stayed inside the box
    assert np.all(cs.x > 0) and np.all(cs.x < L)


def settle(skin, steps=1500):
    """Frictional spheres and two-sphere clumps falling into the box."""
    mat = dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.5)
    g = (np.arange(3) + 0.5) * L / 3
    X = np.array([[x, y, z] for x in g for y in g for z in g])
    rng = np.random.default_rng(7)
    q = rng.normal(size=(27, 4))
    cs = dem.ClumpSet.from_templates([dem.sphere(R), dem.two_sphere(0.8 * R, R)], X,
                                     kind=np.arange(27) % 2, orientation=q,
                                     velocity=rng.normal(scale=0.3, size=(27, 3)),
                                     density=2500.0)
    d = dem.DEM(cs, mat, walls=box(), skin=skin)
    d.step(steps)
    return d


def test_same_input_gives_bit_identical_state():
    a, b = settle(0.5 * R), settle(0.5 * R)
    assert a.checksum() == b.checksum()
    for name in ("x", "q", "v", "omega"):
        assert np.array_equal(getattr(a.clumps, name), getattr(b.clumps, name))


def test_state_does_not_depend_on_the_skin():
    """Rebuilds every few steps (small skin) or never (large skin) give the
    same bits: the lists only add non-touching pairs and the tangential
    history survives every rebuild."""
    a, b = settle(0.05 * R), settle(3.0 * R)
    assert a.n_rebuilds > 20 * b.n_rebuilds
    assert sum(a.n_contacts) > 10  # frictional contacts carried springs across rebuilds
    assert np.array_equal(a.clumps.x, b.clumps.x) and np.array_equal(a.clumps.omega,
                                                                      b.clumps.omega)


def test_state_does_not_depend_on_the_thread_count(monkeypatch):
    """One numba thread adds each pair force to its clumps as it goes; two
    evaluate pairs and wall contacts on their own and gather per clump: the
    same numbers added in the same order, so the same bits."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has a single thread on this machine")
    monkeypatch.setattr(dem.solver, "THREADS_MIN_SPHERES", 0)  # thread this small box too
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = settle(0.5 * R, steps=600)
        numba.set_num_threads(2)
        b = settle(0.5 * R, steps=600)
    finally:
        numba.set_num_threads(before)
    assert a.n_contacts_started > 10 and sum(a.n_contacts) > 0 and a.n_contacts == b.n_contacts
    assert a.checksum() == b.checksum()
    assert a.energy() == b.energy()
    assert np.array_equal(a.contact_force, b.contact_force)


def test_dt_above_the_rayleigh_limit_names_both_numbers():
    mat = dem.Material(E=1e7, nu=0.3, e=0.5, mu=0.5)
    cs = gas()
    limit = 0.2 * float(dem.rayleigh_dt(R, 2500.0, 1e7, 0.3))
    assert limit == pytest.approx(0.2 * np.pi * R * np.sqrt(2500.0 / (1e7 / 2.6))
                                  / (0.1631 * 0.3 + 0.8766), rel=1e-14)
    with pytest.raises(ValueError) as err:
        dem.DEM(cs, mat, walls=box(), dt=1.5 * limit)
    msg = str(err.value)
    assert f"{1.5 * limit:.6g}" in msg and f"{limit:.6g}" in msg
    assert dem.DEM(cs, mat, walls=box()).dt == pytest.approx(limit, rel=1e-14)
