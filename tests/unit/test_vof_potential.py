"""fedem.vof.potential: the water level of a cut simplex, and the interface potential
of a level surface (constant: the still-water balance rests on it)."""

import numpy as np
import pytest

from fedem import mesh
from fedem.vof import faces as facesmod
from fedem.vof import measures
from fedem.vof.potential import InterfacePotential, fraction_below, level_heights

RNG = np.random.default_rng(3)


def test_triangle_fraction_analytic():
    # right triangle (0,0) (1,0) (0,1): the part below y = l has area (1 - (1 - l)^2)/2
    s = np.array([[0.0, 0.0, 1.0]] * 5)
    lv = np.array([-0.5, 0.2, 0.5, 0.9, 1.5])
    np.testing.assert_allclose(fraction_below(s, lv), np.clip(1 - (1 - np.clip(lv, 0, 1))**2, 0, 1),
                               atol=1e-15)


def test_tetrahedron_fraction_analytic():
    # unit corner tetrahedron: below z = l lies 1 - (1 - l)^3 of it
    s = np.array([[0.0, 0.0, 0.0, 1.0]] * 4)
    lv = np.array([0.1, 0.3, 0.6, 0.95])
    np.testing.assert_allclose(fraction_below(s, lv), 1 - (1 - lv) ** 3, atol=1e-6)



@pytest.mark.filterwarnings("error::RuntimeWarning")  # no 0/0 on the way
@pytest.mark.parametrize("d", [3, 4])
def test_flat_cell_is_dry_at_and_above_its_height_wet_below(d):
    # all vertices at one height (phi = g.x where no cell holds interface data)
    s = np.zeros((3, d))
    np.testing.assert_array_equal(fraction_below(s, np.array([-0.1, 0.0, 0.1])), [0, 0, 1])


def test_level_inverts_fraction():
    for d in (3, 4):
        s = RNG.uniform(0.0, 1.0, (200, d))
        a = RNG.uniform(0.0, 1.0, 200)
        level = level_heights(s, a)
        np.testing.assert_allclose(fraction_below(s, level), a, atol=1e-9)


def test_potential_of_a_level_surface_is_constant():
    G, D = 9.81, 0.31
    dom = mesh.tank((1.0, 0.6), 0.05)
    f = facesmod.build(dom)
    pot = InterfacePotential(dom, f, (0.0, -G))
    a = measures.level_fractions(f, D)
    pot.update(a)
    assert pot.data_cells > 10
    np.testing.assert_allclose(pot.phi.x.array, -G * D, rtol=1e-9)
    # no interface at all: phi = g.x, the body force rho g
    pot.update(np.ones_like(a))
    x = pot.phi.function_space.tabulate_dof_coordinates()
    np.testing.assert_allclose(pot.phi.x.array, -G * x[:, 1], atol=1e-12)
