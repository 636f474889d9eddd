"""Meshes: gmsh builders (tank, cylinder, flume, DFG channel), .geo/.msh loading, size fields.

Every function returns a :class:`Domain` with named cell and facet tags and
the boundary as wall arrays (``Domain.walls``) for the DEM.
"""

from .builders import cylinder, dfg_channel, flume, tank
from .domain import Domain, MeshTagError, Walls
from .load import from_dolfinx, load, quality, stats
from .refinement import Band, InBox, NearCurves, NearPoints

__all__ = ["Domain", "Walls", "MeshTagError", "tank", "cylinder", "flume", "dfg_channel", "load",
           "from_dolfinx", "quality", "stats", "Band", "InBox", "NearCurves", "NearPoints"]
