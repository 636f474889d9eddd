"""Output and restart: checkpoints, body (sphere) series for ParaView, CSV time series.

    checkpoint  per-rank field arrays + DEM state + time + scene, written atomically
    bodies      spheres as VTP files per output time with a .pvd series
    timeseries  CSV rows under a fixed header, truncated on restart
    gauges      wave gauges: free-surface elevation from the alpha column integral
    fields      u, p, alpha, beta for ParaView (XDMF / VTX through fedem._dolfinx)

Plain numpy and XML: apart from ``fields`` (imported on its own, not here)
nothing in fedem.io imports dolfinx or vtk. Rank 0 writes what is global
(bodies, time series); every rank writes its part of a checkpoint.
"""

from . import bodies, checkpoint, timeseries
from .bodies import BodyWriter
from .checkpoint import Checkpoint
from .timeseries import TimeSeries

__all__ = ["BodyWriter", "Checkpoint", "TimeSeries", "bodies", "checkpoint", "timeseries"]
