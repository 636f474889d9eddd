"""Dam-break benchmark (Martin & Moyce 1952, n^2 = 2 column, 2-D water/air).

--case martin_moyce (default), --level quick|full: JSON `error` = RMS of the
relative surge-front error over the reference points with T = t sqrt(2g/a) in
[0.5, 3]; also volume_drift, cells, steps, wall_s (results/dam_break.csv).
--inertia consistent|energy, --walls noslip and --cfl C run another scheme, a
series of its own in the CSV and the chart (the default: bdf2, freeslip, CFL 0.4).

--case obstacle, --level quarter|half|quick|2x|4x: OpenFOAM's damBreak tutorial geometry
(demos/dam_break.py says which) to t = 1 s (results/dam_break_obstacle.csv).
JSON `error` = RMS relative front error against Martin & Moyce (a = 0.1461 m)
at the reference points with T >= 0.5 before the front reaches the obstacle;
also the arrival time, volume drift, whether the run held to t = 1 s.
--peer openfoam also runs interIsoFoam on its own tutorial at the same
refinement (benchmarks/peers/openfoam.py; the Debian packages are installed
if missing), prints both side by side and puts its figures under "peer" (its
wall_s is the solver process, loop_cpu_s its own clock after start-up; fedem's
wall_s is its time loop).
Each obstacle run redraws results/dam_break_obstacle_speed_accuracy.png: front
error against wall time, the latest row of each level, for fedem and (where a
row holds one) the peer, so the two codes' error at equal wall time, and their
wall time at equal error, can be read off.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "demos"))

import dam_break as case  # noqa: E402

from benchmarks._common import RESULTS, report  # noqa: E402
from benchmarks._common import parse as _parse  # noqa: E402
from fedem.viz import plots  # noqa: E402

CASES = {"martin_moyce": case.LEVELS, "obstacle": case.OBSTACLE_LEVELS}
FRONT_TIMES = (0.0, 0.02, 0.04, 0.06, 0.08, 0.10, 0.12, 0.14)  # s, side-by-side table


def _options(ap) -> None:
    ap.add_argument("--case", choices=list(CASES), default="martin_moyce")
    ap.add_argument("--inertia", choices=["bdf2", "energy", "consistent"], default="bdf2",
                    help="martin_moyce: the TwoPhase inertia (default bdf2)")
    ap.add_argument("--walls", choices=["freeslip", "noslip"], default="freeslip",
                    help="martin_moyce: floor and side walls (default freeslip)")
    ap.add_argument("--cfl", type=float, default=None,
                    help="martin_moyce: fluid CFL instead of the level's 0.4")
    ap.add_argument("--peer", choices=["openfoam"], default=None,
                    help="obstacle case: also run this code on its own tutorial")


def _check(ap, a) -> None:
    if a.level not in CASES[a.case]:
        ap.error(f"--level for --case {a.case} must be one of {list(CASES[a.case])}")
    if a.peer and a.case != "obstacle":
        ap.error("--peer runs with --case obstacle only")
    if a.case == "obstacle" and (a.inertia != "bdf2" or a.walls != "freeslip" or a.cfl):
        ap.error("--inertia, --walls and --cfl are for --case martin_moyce (the obstacle "
                 "levels take theirs from demos/dam_break.py)")
    if a.cfl is not None and not a.cfl > 0.0:
        ap.error(f"--cfl must be > 0, got {a.cfl}")


def parse(argv=None):
    """--case, --level (martin_moyce: quick|full; obstacle: quarter … 4x), --np, --peer."""
    return _parse("dam_break", None, argv, options=_options, check=_check)


def martin_moyce(level: str, inertia: str = "bdf2", walls: str = "freeslip",
                 cfl: float | None = None) -> dict:
    """A Martin & Moyce row. The default scheme (BDF2, free slip, the level's CFL)
    is case "dam_break"; any other is its own series, "dam_break <inertia>[, <walls>]
    [, CFL c]", with its own picture."""
    res = case.run(level, progress=False, inertia=inertia, walls=walls, cfl=cfl)
    err = case.errors(res)
    p = case.LEVELS[level]
    variant = [x for x, d in ((inertia, "bdf2"), (walls, "freeslip")) if x != d]
    variant += [f"CFL {cfl:g}"] if cfl else []
    name = "dam_break" + (" " + ", ".join(variant) if variant else "")
    tag = "_".join(v.replace(" ", "") for v in variant)
    png = RESULTS / f"dam_break_{level}{'_' + tag if tag else ''}.png"
    if MPI.COMM_WORLD.rank == 0:
        RESULTS.mkdir(parents=True, exist_ok=True)
        case.plot(res, png)
    return report("dam_break", {
        "case": name, "level": level, "inertia": inertia, "walls": walls,
        "cfl": cfl or p["cfl"],
        "resolution": f"a/h={p['cells_per_a']} ({res['cells']} cells)",
        "dofs": res["dofs"], "steps": res["steps"], "wall_s": round(res["wall_s"], 2),
        "error": err["rms"], "reference": "Martin & Moyce 1952, n^2 = 2, a = 2.25 in (table)",
        "ok": bool(err["rms"] <= p["tol"]), "volume_drift": res["volume_drift"],
        "alpha_min": res["alpha_min"], "alpha_max": res["alpha_max"], "plot": str(png),
        "error_gate_shifted": err["rms_gate_shifted"], "gate_shift_T": case.GATE_SHIFT,
        "front": {f"{T:.2f}": [round(float(z), 4), float(zr)]
                  for T, z, zr in zip(err["T"], err["Z"], err["Z_ref"], strict=True)},
    })


def _before(t, x, t_arr) -> dict:
    """x_front (m) at FRONT_TIMES up to the arrival at the obstacle."""
    return {f"{s:.2f}": round(float(np.interp(s, t, x)), 4) for s in FRONT_TIMES
            if not s > t_arr}


def _peer(level: str) -> dict:
    from benchmarks.peers import openfoam

    r = openfoam.run(case.OBSTACLE_LEVELS[level]["refine"], case.OBS_T_END)
    r.update(case.arrival(r["t"], r["x_front"], r["h"]))
    mm = case.obstacle_front({"t": r["t"], "x": r["x_front"], "x_arrival": r["x_arrival"]})
    return {"code": r["code"], "cells": r["cells"], "steps": r["steps"],
            "wall_s": round(r["wall_s"], 2), "loop_cpu_s": round(r["loop_cpu_s"], 2),
            "volume_error": r["volume_error"],
            "t_arrival": r["t_arrival"], "T_arrival": r["T_arrival"],
            "error": float(np.sqrt(np.mean(mm["rel"] ** 2))),
            "front_x": _before(r["t"], r["x_front"], r["t_arrival"]),
            "front": {f"{T:.2f}": [round(float(z), 4), float(zr)]
                      for T, z, zr in zip(mm["T"], mm["Z"], mm["Z_ref"], strict=True)},
            "note": "front = floor samples (y = 1 mm); initial column = the cells "
                    "setFields puts in the box (wider than 0.1461 m on coarse meshes)"}


def side_by_side(row: dict, peer: dict) -> None:
    lines = [("", "fedem", "OpenFOAM"),
             ("cells", row["cells"], peer["cells"]),
             ("steps", row["steps"], peer["steps"]),
             ("wall s", f"{row['wall_s']:.1f}", f"{peer['wall_s']:.1f}"),
             ("time loop s", f"{row['wall_s']:.2f}", f"{peer['loop_cpu_s']:.2f} CPU"),
             ("volume error", f"{row['volume_drift']:.1e}", f"{peer['volume_error']:.1e}"),
             ("reached t s", f"{row['t_reached']:.3f}", f"{case.OBS_T_END:.3f}"),
             ("arrival t s", f"{row['t_arrival']:.4f}", f"{peer['t_arrival']:.4f}"),
             ("front err vs M&M", f"{100 * row['error']:.1f} %", f"{100 * peer['error']:.1f} %")]
    lines += [(f"x_front(t={s}) m", row["front_x"].get(s, "-"), peer["front_x"].get(s, "-"))
              for s in sorted(set(row["front_x"]) | set(peer["front_x"]), key=float)]
    for k, a, b in lines:
        print(f"{k:>20}  {a!s:>12}  {b!s:>12}")


def obstacle_chart(rows: list[dict], png: Path):
    """Front error against wall time for fedem and its peer, from obstacle rows
    (dicts as in the CSV; "peer" a dict or its JSON, may be empty)."""
    pts = []
    for r in rows:  # speed_accuracy keeps the last row of each (code, level, cells)
        if r["case"] != "dam_break_obstacle" or str(r.get("stable")) != "True":
            continue  # a run that stopped early has no comparable wall time
        pts.append({"case": "fedem", "level": r["level"], "resolution": f"{r['cells']} cells",
                    "wall_s": r["wall_s"], "error": r["error"]})
        p = r.get("peer") or {}
        p = json.loads(p) if isinstance(p, str) else p
        if p:
            pts.append({"case": "OpenFOAM interIsoFoam", "level": r["level"],
                        "resolution": f"{p['cells']} cells", "wall_s": p["wall_s"],
                        "error": p["error"]})
    return plots.speed_accuracy(pts, png, title="Dam break with obstacle, to t = 1 s: "
                                "front error vs Martin & Moyce before the obstacle")


def obstacle(level: str, peer: str | None) -> dict:
    res = case.run_obstacle(level, progress=False)
    mm = case.obstacle_front(res)
    err = float(np.sqrt(np.mean(mm["rel"] ** 2)))
    row = {
        "case": "dam_break_obstacle", "level": level,
        "resolution": f"h={res['h']:.5g} m ({res['cells']} cells)", "cells": res["cells"],
        "dofs": res["dofs"], "steps": res["steps"], "wall_s": round(res["wall_s"], 2),
        "error": err,
        "reference": "Martin & Moyce 1952, n^2 = 2, a = 0.1461 m, front before the obstacle",
        "ok": bool(res["stable"] and err <= 0.20 and abs(res["balance"]) < 1e-12),
        "stable": res["stable"], "message": res["message"], "t_end": case.OBS_T_END,
        "t_reached": res["t_reached"], "walls": res["walls"], "top": res["top"],
        "scheme": {**case.OBSTACLE_SCHEME, **case.OBS_STEPPING},
        "volume_drift": res["volume_drift"],
        "volume_drift_arrival": res["drift_arrival"], "volume_balance": res["balance"],
        "outflow": res["outflow"],
        "alpha_min": res["alpha_min"], "alpha_max": res["alpha_max"],
        "t_arrival": res["t_arrival"], "T_arrival": res["T_arrival"],
        "T_arrival_ref": res["T_arrival_ref"],
        "front_x": _before(res["t"], res["x"], res["t_arrival"]),
        "front": {f"{T:.2f}": [round(float(z), 4), float(zr)]
                  for T, z, zr in zip(mm["T"], mm["Z"], mm["Z_ref"], strict=True)},
    }
    if peer == "openfoam" and MPI.COMM_WORLD.rank == 0:
        row["peer"] = _peer(level)
        side_by_side(row, row["peer"])
    row = report("dam_break_obstacle", row)
    if MPI.COMM_WORLD.rank == 0:
        obstacle_chart(plots.read_rows(RESULTS / "dam_break_obstacle.csv"),
                       RESULTS / "dam_break_obstacle_speed_accuracy.png")
    return row


def main(argv=None) -> dict:
    a = parse(argv)
    if a.case == "martin_moyce":
        return martin_moyce(a.level, a.inertia, a.walls, a.cfl)
    return obstacle(a.level, a.peer)


if __name__ == "__main__":
    main()
