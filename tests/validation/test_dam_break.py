"""Water and air (issue #3) at the quick level: still water stays still, and the
Martin & Moyce dam break follows the experiment.

* Still water, 2 s, open top, density ratio 833, the still-water level on
  cell facets (mesh.tank(level=)): the largest spurious velocity must stay
  below 1e-3 m/s (measured ~1e-11 m/s), the pressure hydrostatic and the water
  volume constant to round-off. The same with the level through cells (a mesh
  that does not conform to it; measured 2e-9 m/s).
* Dam break, quick level (a/h = 12): the JSON line of the benchmark convention.
  The simulated front leads the experiment at every reference point, as every
  simulation of it does (the gate took time to lift; OpenFOAM's interIsoFoam
  leads by 10-20 % for T > 0.7): the RMS error with Lethe's time shift of
  0.175 must be <= 5 % (measured 2.2 %; 3.5 % at a/h = 24), the unshifted RMS
  error (the JSON `error`) <= 15 % (measured 9.8 % on DOLFINx 0.5, 10.0 % on 0.9
  whose gmsh meshes differ; 12.5 % at a/h = 24, where less numerical friction
  lets the front run further ahead). Water volume to 1e-12, alpha within
  [-1e-3, 1 + 1e-3].
"""

import json
import os
import subprocess
import sys

import numpy as np
from dolfinx import fem

from fedem import fluid, mesh
from fedem.vof import measures
from fedem.vof.two_phase import TwoPhase
from tests.conftest import ROOT

G, L, H, D = 9.81, 1.0, 0.6, 0.3


def _still_water(dom, alpha, t_end=2.0, **kw):
    conds = [fluid.NoSlip(tag=t) for t in ("left", "right", "bottom")]
    conds.append(fluid.OpenTop(tag="top"))
    tp = TwoPhase(dom, conds, gravity=(0.0, -G),
                  time_stepping=fluid.TimeStepping(cfl=0.5, dt_max=0.01), **kw)
    tp.set_initial(alpha(tp.vof.faces))
    while tp.t < t_end - 1e-9:
        tp.step()
    return tp


def _hydrostatic(tp, x):
    ph = tp.phases
    return np.where(x[1] < D, ph.rho_air * G * (H - D) + ph.rho_water * G * (D - x[1]),
                    ph.rho_air * G * (H - x[1]))


def test_still_water_stays_still():
    tp = _still_water(mesh.tank((L, H), 0.04, level=D),
                      lambda f: measures.cell_fractions(f, lambda x, y: y < D))
    umax = tp.max_speed()
    print("still water, level on facets: max spurious velocity after 2 s", umax, "m/s")
    assert umax < 1e-3
    pe = fem.Function(tp.fluid.Q)
    pe.interpolate(lambda x: _hydrostatic(tp, x))
    assert np.abs(tp.fluid.p.x.array - pe.x.array).max() < 1e-6 * tp.phases.rho_water * G * D
    assert abs(tp.vof.stats()["drift"]) < 1e-12


def test_still_water_level_through_cells():
    """The level cuts cells (a mesh that does not conform to it): the interface cells
    hold the exact fractions of the level (measures.level_fractions). Gravity as the
    interfacial force of fedem.vof.potential (gravity_form="interface") balances it
    exactly (the reduced pressure is uniform); with rho g in the volume this state
    blows up at t ~ 0.13 s. Measured: 2e-9 m/s after 2 s at h = 0.04."""
    Dc = 0.31  # not a multiple of h: the level runs through cells
    tp = _still_water(mesh.tank((L, H), 0.04), lambda f: measures.level_fractions(f, Dc),
                      gravity_form="interface")
    f = tp.vof.faces
    a = tp.vof.cell_values()
    assert np.count_nonzero((a[: f.n_owned] > 1e-3) & (a[: f.n_owned] < 1 - 1e-3)) > 10
    umax = tp.max_speed()
    print("still water, level through cells: max spurious velocity after 2 s", umax, "m/s")
    assert umax < 1e-3
    ph = tp.phases
    P = tp.fluid.p_reduced.x.array
    assert np.ptp(P) < 1e-6 * ph.rho_water * G * Dc  # uniform (measured 1e-10 relative)
    # the physical pressure is hydrostatic at every vertex outside the interface cells
    Q = tp.fluid.Q
    xq = Q.tabulate_dof_coordinates()
    pe = np.where(xq[:, 1] < Dc, ph.rho_air * G * (H - Dc) + ph.rho_water * G * (Dc - xq[:, 1]),
                  ph.rho_air * G * (H - xq[:, 1]))
    away = np.abs(xq[:, 1] - Dc) > 2 * 0.04
    assert np.abs(tp.fluid.p.x.array - pe)[away].max() < 1e-6 * ph.rho_water * G * Dc
    assert abs(tp.vof.stats()["drift"]) < 1e-12


def test_dam_break_quick(tmp_path):
    env = {"FEDEM_RESULTS_DIR": str(tmp_path), "OMP_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-m", "benchmarks.dam_break", "--level", "quick"],
                       capture_output=True, text=True, cwd=ROOT, env={**os.environ, **env},
                       timeout=1200)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    row = json.loads(r.stdout.strip().splitlines()[-1])
    print({k: row[k] for k in ("error", "error_gate_shifted", "resolution", "steps", "wall_s")})
    assert row["error_gate_shifted"] <= 0.05
    assert row["error"] <= 0.15
    assert all(0.0 < (z - zr) / zr < 0.20 for z, zr in row["front"].values())
    assert abs(row["volume_drift"]) < 1e-12
    assert -1e-3 <= row["alpha_min"] and row["alpha_max"] <= 1 + 1e-3
    assert (tmp_path / "dam_break.csv").exists()
    assert (tmp_path / "dam_break_quick.png").stat().st_size > 10_000


def test_dam_break_obstacle_half():
    """OpenFOAM's damBreak (obstacle on the floor) at the half level (646 cells; the
    benchmark's quick level, the tutorial's ~2400 cells, is a benchmark row), the
    conditions and time step of demos/dam_break.py (OBSTACLE_WALLS, OBSTACLE_TOP,
    OBSTACLE_SCHEME: the tutorial's no-slip walls, the consistent inertia at fluid CFL
    4, the VOF sub-cycled). Measured: 42 steps, front errors -7.5, 2.9, 5.9 % at T =
    0.84, 1.19, 1.43; arrival T 1.49 against 1.61 (the front leads the experiment, as
    interIsoFoam's does: README); drift at arrival 1.5e-15, balance at the end 1.4e-14.

    Physics: water volume to 1e-12 (drift when the front reaches the obstacle; at the
    end the balance with the open top's outflow: splashes leave the tank), alpha within
    [-1e-3, 1 + 1e-3], the front before the obstacle within 20 % of Martin & Moyce
    (the column is again n^2 = 2, a = 0.1461 m) at every reference T >= 0.5, and the
    arrival at the obstacle (front within h/2 of it) at Martin & Moyce's T within 20 %.
    Stability: the run reaches the tutorial's t = 1 s (before the backflow term of
    fedem.fluid.coupled an air velocity at the open top grew by a fixed factor per
    step and it stopped at t = 0.37-0.41 s), with the water volume balanced against
    the open top's outflow to 1e-12.
    """
    sys.path.insert(0, str(ROOT / "demos"))
    import dam_break as case

    res = case.run_obstacle("half", progress=False)
    mm = case.obstacle_front(res)
    print({k: res[k] for k in ("cells", "steps", "wall_s", "volume_drift", "drift_arrival",
                               "balance", "outflow", "t_arrival",
                               "T_arrival", "T_arrival_ref", "t_reached", "message")})
    print("front rel. errors before the obstacle", dict(zip(mm["T"], mm["rel"], strict=True)))
    assert res["stable"], res["message"]
    assert res["t_reached"] >= case.OBS_T_END - 1e-9
    assert abs(res["drift_arrival"]) < 1e-12 and abs(res["balance"]) < 1e-12
    assert -1e-3 <= res["alpha_min"] and res["alpha_max"] <= 1 + 1e-3
    assert len(mm["T"]) >= 3 and np.all(np.abs(mm["rel"]) < 0.20)
    assert abs(res["T_arrival"] - res["T_arrival_ref"]) < 0.20 * res["T_arrival_ref"]
