"""The benchmark convention of DESIGN.md: arguments, the CSV row, the JSON line."""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import os
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

RESULTS = Path(os.environ.get("FEDEM_RESULTS_DIR", Path(__file__).parent / "results"))
REQUIRED = ("case", "level", "resolution", "dofs", "steps", "wall_s", "error", "reference", "ok")


def parse(name: str, levels, argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog=f"python -m benchmarks.{name}")
    ap.add_argument("--level", choices=list(levels), default="quick")
    ap.add_argument("--np", type=int, default=1, help="MPI ranks (re-launches under mpirun)")
    a = ap.parse_args(argv)
    if a.np > 1 and MPI.COMM_WORLD.size == 1:
        cmd = ["mpirun", "--allow-run-as-root", "-n", str(a.np), sys.executable, "-m",
               f"benchmarks.{name}", "--level", a.level]
        if a.np > (os.cpu_count() or 1):
            cmd.insert(3, "--oversubscribe")
        # this process is an MPI singleton already (mpi4py initialised on import): its
        # OMPI_/PMIX_ variables would make the child mpirun exit 1 without a word
        env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
        sys.exit(subprocess.call(cmd, env=env))
    return a


def report(name: str, row: dict) -> dict:
    """Append `row` to benchmarks/results/NAME.csv and print it as the last JSON line (rank 0)."""
    missing = [k for k in REQUIRED if k not in row]
    if missing:
        raise KeyError(f"benchmark row lacks {missing}")
    row = {"date": datetime.datetime.now().isoformat(timespec="seconds"),
           "ranks": MPI.COMM_WORLD.size, **row}
    if MPI.COMM_WORLD.rank == 0:
        RESULTS.mkdir(parents=True, exist_ok=True)
        path = RESULTS / f"{name}.csv"
        flat = {k: (json.dumps(v) if isinstance(v, (dict, list)) else v) for k, v in row.items()}
        rows = list(csv.DictReader(open(path, newline=""))) if path.exists() else []
        header = list(rows[0].keys()) if rows else []
        if rows and not set(flat) <= set(header):
            # a row with new columns: rewrite the file under the union of the headers,
            # so no value lands under another column's name
            header += [k for k in flat if k not in header]
            with open(path, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=header)
                w.writeheader()
                w.writerows(rows)
        with open(path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=header or list(flat), extrasaction="ignore")
            if not header:
                w.writeheader()
            w.writerow(flat)
        print(json.dumps(row), flush=True)
    return row
