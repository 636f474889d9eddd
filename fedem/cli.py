"""`fedem info | mesh | check | run | bench | plot`: a thin command line over the API.

Bad input ends with a one-line message and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _info(args) -> int:
    import dolfinx
    import gmsh
    import numba
    import numpy
    from mpi4py import MPI
    from petsc4py import PETSc

    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        petsc = ".".join(map(str, PETSc.Sys.getVersion()))
        print(f"fedem      {_version()}")
        print(f"DOLFINx    {dolfinx.__version__}")
        print(f"PETSc      {petsc} (petsc4py {_dist('petsc4py')})")
        print(f"numba      {numba.__version__}")
        print(f"numpy      {numpy.__version__}")
        print(f"gmsh       {gmsh.__version__}")
        print(f"MPI        {MPI.Get_library_version().splitlines()[0].strip()}; "
              f"size {comm.size}")
    return 0


def _version() -> str:
    from . import __version__

    return __version__


def _dist(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


def _mesh(args) -> int:
    from mpi4py import MPI

    from . import mesh

    path = Path(args.file)
    out = Path(args.out) if args.out else path.with_suffix(".msh")
    dom = mesh.load(path, h=args.h, save_msh=out if path.suffix == ".geo" else None)
    st = mesh.stats(dom)
    if MPI.COMM_WORLD.rank == 0:
        print(f"{path}: {dom.gdim}-D, {st['cells']} cells, edge length "
              f"{st['h_min']:.4g} .. {st['h_max']:.4g} m, shape quality min {st['q_min']:.3f} "
              f"mean {st['q_mean']:.3f} (1 = equilateral)")
        print(f"boundary tags: {', '.join(sorted(dom.facet_names))}; "
              f"cell tags: {', '.join(sorted(dom.cell_names))}")
        if path.suffix == ".geo":
            print(f"wrote {out}")
    return 0


def _check(args) -> int:
    from .scene import Scene

    scene = Scene.from_toml(Path(args.scene)).validate()
    print(f"{args.scene}: ok{f' ({scene.name})' if scene.name else ''}")
    print(scene.model())
    return 0


def _run_dirs(args) -> tuple[Path, Path | None]:
    """(output directory, checkpoint to restart from): --out, else the restarted
    run's own directory, else out/<scene file stem>."""
    restart = Path(args.restart) if args.restart else None
    if args.out:
        return Path(args.out), restart
    if restart is not None:
        return (restart if (restart / "checkpoint").is_dir() else restart.parent), restart
    return Path("out") / Path(args.scene).stem, None


def _quiet_compiles() -> None:
    """FFCx's C compiles go through distutils, which sets the root logger to INFO
    at every compile (each gcc line then reaches stderr): the root handlers keep
    warnings and errors only."""
    import logging

    for h in logging.getLogger().handlers:
        h.addFilter(lambda record: record.levelno >= logging.WARNING)


def _run(args) -> int:
    from mpi4py import MPI

    from .scene import Scene
    from .simulation import RunStopped, Simulation

    rank0 = MPI.COMM_WORLD.rank == 0
    _quiet_compiles()
    out, restart = _run_dirs(args)
    scene = Scene.from_toml(Path(args.scene))
    if args.end is not None:  # a shorter (or, on restart, longer) run of the same scene
        import dataclasses

        scene = dataclasses.replace(scene, time=dataclasses.replace(scene.time, end=args.end))
    try:
        res = Simulation(scene, out, restart=restart, progress=not args.quiet).run()
    except RunStopped as e:
        if rank0:
            print(f"fedem run: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # before the loop (or a second Ctrl-C): nothing to save
        if rank0:
            print(f"fedem run: interrupted without a new checkpoint (the last one, if any, "
                  f"is in {out / 'checkpoint'})", file=sys.stderr)
        return 130
    if rank0:
        if res["reason"] == "interrupted":
            print(f"fedem run: interrupted at t = {res['t']:.6g} s (step {res['steps']}); "
                  f"checkpoint {res['checkpoint']}; continue with: fedem run {args.scene} "
                  f"--restart {out}", file=sys.stderr)
        else:
            made = ", ".join(p.name + ("/" if p.is_dir() else "") for p in sorted(out.iterdir()))
            print(f"done: t = {res['t']:.6g} s, {res['steps']} steps, {res['wall_s']:.1f} s "
                  f"wall; output in {out} ({made})")
    return 130 if res["reason"] == "interrupted" else 0


def _bench_root() -> Path:
    """The source checkout holding benchmarks/ (FEDEM_BENCH_ROOT overrides, for tests)."""
    import os

    return Path(os.environ.get("FEDEM_BENCH_ROOT", Path(__file__).resolve().parents[1]))


def _bench_levels(root: Path, name: str) -> dict:
    """LEVELS of benchmarks.NAME (its own or its demo's, `case.LEVELS`), by importing it."""
    import importlib

    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    mod = importlib.import_module(f"benchmarks.{name}")
    levels = getattr(mod, "LEVELS", None) or getattr(getattr(mod, "case", None), "LEVELS", None)
    if not levels:
        raise ValueError(f"benchmarks.{name} defines no LEVELS")
    return levels


def _bench(args) -> int:
    import json
    import os
    import subprocess

    from .viz import speed_accuracy

    root = _bench_root()
    known = sorted(p.stem for p in (root / "benchmarks").glob("*.py")
                   if not p.stem.startswith("_"))
    if args.name not in known:
        raise ValueError(f"unknown benchmark {args.name!r}; known: {', '.join(known) or 'none'} "
                         f"(in {root / 'benchmarks'})")
    results = Path(os.environ.get("FEDEM_RESULTS_DIR", root / "benchmarks" / "results"))
    csv_path = results / f"{args.name}.csv"
    try:
        levels = _bench_levels(root, args.name)
    except Exception as e:  # a broken benchmark module still lets its old rows be charted
        if not args.chart_only:
            raise ValueError(f"cannot read the levels of benchmarks.{args.name}: {e}") from e
        print(f"fedem bench: note: no target lines ({type(e).__name__} importing "
              f"benchmarks.{args.name}: {e})")
        levels = {}
    failed = []
    if not args.chart_only:
        if args.sweep and args.level:
            raise ValueError("give --level or --sweep, not both")
        run = list(levels) if args.sweep else [args.level or "quick"]
        bad = [lv for lv in run if lv not in levels]
        if bad:
            raise ValueError(f"benchmark {args.name} has no level {bad[0]!r}; "
                             f"levels: {', '.join(levels)}")
        for lv in run:
            cmd = [sys.executable, "-m", f"benchmarks.{args.name}", "--level", lv]
            if args.np > 1:
                cmd += ["--np", str(args.np)]
            print(f"fedem bench: {' '.join(cmd[1:])}", flush=True)
            # stream the benchmark's output and keep its last line: the JSON row
            proc = subprocess.Popen(cmd, cwd=root, stdout=subprocess.PIPE, text=True)
            last = ""
            for line in proc.stdout:
                sys.stdout.write(line)
                last = line.strip() or last
            if proc.wait() != 0:
                print(f"fedem bench: error: benchmarks.{args.name} --level {lv} exited with "
                      f"code {proc.returncode}", file=sys.stderr)
                return 1
            try:
                row = json.loads(last)
            except json.JSONDecodeError:
                row = {}
            if not row.get("ok", False):
                failed.append(lv)
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no results yet (run `fedem bench {args.name}`)")
    targets = {lv: p["tol"] for lv, p in levels.items() if isinstance(p, dict) and "tol" in p}
    out = results / f"{args.name}_speed_accuracy.png"
    fig = speed_accuracy(csv_path, out, targets=targets)
    n = sum(len(line.get_xdata()) for line in fig.axes[0].lines
            if str(line.get_gid()).startswith("series:"))
    print(f"wrote {out} ({n} points from {csv_path})")
    if failed:
        print(f"fedem bench: {args.name} level(s) {', '.join(failed)} reported ok = false",
              file=sys.stderr)
        return 1
    return 0


def _plot(args) -> int:
    from .viz import time_series

    out = Path(args.out) if args.out else Path(args.csv).with_suffix(".png")
    fig = time_series(args.csv, args.columns, out, reference=args.reference)
    cols = [ax.get_ylabel() for ax in fig.axes]
    print(f"wrote {out} ({', '.join(cols)} against time)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="fedem", description="resolved CFD-DEM on FEniCSx")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="versions of DOLFINx, PETSc, numba, gmsh; MPI size")
    m = sub.add_parser("mesh", help="mesh a .geo (or read a .msh), print size and quality")
    m.add_argument("file")
    m.add_argument("--h", type=float, default=None, help="maximum element size (m)")
    m.add_argument("--out", default=None, help="output .msh (default: next to the .geo)")
    r = sub.add_parser("run", help="run a scene: fields, bodies, time series, checkpoints")
    r.add_argument("scene", help="scene TOML file")
    r.add_argument("--restart", default=None,
                   help="continue from a checkpoint (a run's output directory or its checkpoint/)")
    r.add_argument("--out", default=None,
                   help="output directory (default: the restarted run's, else out/<scene name>)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--end", type=float, default=None,
                   help="simulated time to stop at (s; default the scene's time.end)")
    c = sub.add_parser("check", help="validate a scene file and print the model it builds")
    c.add_argument("scene", help="scene TOML file")
    b = sub.add_parser("bench", help="run a benchmark's levels, chart error against wall time")
    b.add_argument("name", help="benchmark module in benchmarks/ (e.g. dfg_cylinder)")
    b.add_argument("--level", default=None, help="the level to run (default quick)")
    b.add_argument("--sweep", action="store_true", help="run every level of the benchmark")
    b.add_argument("--chart-only", action="store_true",
                   help="only draw NAME_speed_accuracy.png from the existing CSV rows")
    b.add_argument("--np", type=int, default=1, help="MPI ranks per benchmark run")
    pl = sub.add_parser("plot", help="plot columns of a time-series CSV against time")
    pl.add_argument("csv", help="time-series CSV (first column or 't' is time in s)")
    pl.add_argument("--columns", default=None, help="comma-separated names (default: all)")
    pl.add_argument("--out", default=None, help="output PNG (default: next to the CSV)")
    pl.add_argument("--reference", default=None,
                    help="reference CSV with the same column names, drawn as markers")
    args = ap.parse_args(argv)
    try:
        return {"info": _info, "mesh": _mesh, "check": _check, "bench": _bench,
                "plot": _plot, "run": _run}[args.command](args)
    except (FileNotFoundError, ValueError, KeyError, NotImplementedError) as e:
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank == 0:  # every rank meets the same bad input
            print(f"fedem {args.command}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
