"""A short water/air dam break (a/h = 8, fixed dt) on any number of ranks; prints
one JSON line: water volume, drift, front, max speed and an alpha field norm.
Arguments: steps (default 30), inertia (default bdf2; "consistent" also checks
div m = -(rho^n+1 - rho^n)/dt, fedem.vof.mass_flux, and reports its worst residual)."""

import json
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "demos"))

import dam_break as case  # noqa: E402

from fedem import diagnostics, fluid, mesh  # noqa: E402
from fedem.vof import measures  # noqa: E402
from fedem.vof.two_phase import TwoPhase  # noqa: E402

A = case.A
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 30
inertia = sys.argv[2] if len(sys.argv) > 2 else "bdf2"
dom = mesh.tank((3 * A, 2.5 * A), A / 8)
conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom", "top")]
tp = TwoPhase(dom, conds, gravity=(0.0, -case.G), time_stepping=fluid.TimeStepping(dt=5e-4),
              inertia=inertia)
f = tp.vof.faces
a0 = measures.cell_fractions(f, lambda x, y: (x < A) & (y < 2 * A))
tp.set_initial(a0)
no = f.n_owned
residual = 0.0
for _ in range(steps):
    tp.step()
    if inertia == "consistent":
        d = tp.mass_flux.defect(tp.rho, tp.rho_n, 5e-4)
        residual = max(residual, float(np.abs(d).max(initial=0.0)))
s = tp.vof.stats()
a = tp.vof.cell_values()
out = {"ranks": MPI.COMM_WORLD.size, "volume": s["volume"], "drift": s["drift"],
       "alpha_min": s["alpha_min"], "alpha_max": s["alpha_max"],
       "front": case.front(tp), "umax": tp.max_speed(),
       "L1_change": measures.l1_error(f, a, a0),
       "ghost_cells": int(diagnostics.global_sum(MPI.COMM_WORLD, [f.n_cells - no])[0]),
       "t": tp.t, "finite": bool(np.isfinite(a).all()),
       "mass_residual": float(diagnostics.global_max(MPI.COMM_WORLD, [residual])[0])}
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(out))
