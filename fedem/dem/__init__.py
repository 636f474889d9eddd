"""Discrete elements: rigid multi-sphere clumps with Hertz-Mindlin contacts.

Numba kernels over plain arrays (flags in :mod:`fedem._jit`); no
dolfinx, ufl or fedem.mesh imports: walls are (vertices, faces) arrays or
any object with ``.vertices`` and ``.faces`` (fedem.mesh's ``Walls``).

    clumps     Template, ClumpSet, sphere / two_sphere / rock templates, mass properties
    contact    Material, mixing rules, the Hertz-Mindlin law
    search     cell-grid neighbour lists with a Verlet skin
    walls      sphere-triangle / sphere-segment contacts without double counting,
               prescribed wall motions
    integrate  velocity Verlet + splitting free rotor, the step loop
    solver     DEM: the time loop, critical time step, diagnostics
    surface    clumps filled into a closed triangulated surface (STL, gmsh)
"""

from .clumps import ClumpSet, Template, from_spheres, rock, sphere, two_sphere, union_moments
from .contact import Material, mix
from .solver import DEM, rayleigh_dt
from .surface import from_surface, read_surface, surface_moments
from .walls import WallMotion

#: the kernels have a threaded path (numba.set_num_threads); any thread count
#: gives the same bits
THREADED = True

__all__ = ["DEM", "THREADED", "ClumpSet", "Material", "Template", "from_spheres", "mix",
           "rayleigh_dt", "rock", "sphere", "two_sphere", "union_moments", "WallMotion",
           "from_surface", "read_surface", "surface_moments"]
