"""Matplotlib charts: benchmark speed against accuracy, time series against references.

Figures are built on ``matplotlib.figure.Figure`` (the Agg canvas, no pyplot
state), so they draw without a display and inside any process. matplotlib is
imported on first use. Each function saves a PNG and returns the Figure, whose
artists carry gids ("series:CASE", "target:CASE:LEVEL", "not-ok",
"column:NAME", "reference:NAME") for tests and callers to inspect.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

SPEED_COLUMNS = ("case", "level", "resolution", "wall_s", "error")
TARGET_COLUMNS = ("tolerance", "target")  # a benchmark row's own pass threshold, if it has one


# --------------------------------------------------------------------------- reading
def _float(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def read_rows(path) -> list[dict]:
    """The rows of a benchmark CSV (benchmarks/results/NAME.csv) as dicts of strings."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such benchmark CSV")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no benchmark rows")
    missing = [c for c in SPEED_COLUMNS if c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: benchmark CSV lacks column(s) {', '.join(missing)}")
    return rows


def _latest(rows: list[dict]) -> list[dict]:
    """One row per (case, level, resolution, ranks): the last one appended (reruns replace)."""
    keep: dict = {}
    for r in rows:
        key = (r["case"], r["level"], r["resolution"], str(r.get("ranks", "1")))
        keep.pop(key, None)  # re-insert so the dict keeps append order of the survivors
        keep[key] = r
    return list(keep.values())


def read_table(path, *, numeric_only: bool = False) -> dict:
    """{column: list of values} of a CSV whose '#' lines are comments (the reference files).

    Values are floats; a column with any non-number is dropped when
    numeric_only, else it raises ValueError naming the file, line and column.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such CSV file")
    with open(path, newline="") as f:
        lines = [(i, ln) for i, ln in enumerate(f, 1) if ln.strip() and not ln.startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty CSV")
    header = next(csv.reader([lines[0][1]]))
    cols: dict = {c.strip(): [] for c in header}
    bad: dict = {}
    for i, ln in lines[1:]:
        vals = next(csv.reader([ln]))
        if len(vals) != len(header):
            raise ValueError(f"{path}:{i}: {len(vals)} values for {len(header)} columns")
        for c, v in zip(cols, vals, strict=True):
            x = _float(v)
            if math.isnan(x) and v.strip().lower() != "nan":
                bad.setdefault(c, i)
            cols[c].append(x)
    if bad and not numeric_only:
        c, i = next(iter(bad.items()))
        raise ValueError(f"{path}:{i}: column {c!r} is not a number")
    return {c: v for c, v in cols.items() if c not in bad}


def _source(path) -> str:
    """The first comment line of a reference CSV (its source), or the file name."""
    with open(path) as f:
        first = f.readline()
    return first.lstrip("# ").strip()[:80] if first.startswith("#") else Path(path).name


# --------------------------------------------------------------------------- charts
def speed_accuracy(sources, out_png, *, targets: dict | None = None, title: str | None = None):
    """Relative error against wall time (s), log-log: one series per case, one point per
    (case, level, resolution, ranks) — the latest such row — labelled with level and
    resolution.

    sources: a benchmark CSV path, a row dict, or a list of them (rows as written by
    benchmarks/_common.report: case, level, resolution, wall_s, error, reference, ok).
    Target lines: a row's own "tolerance"/"target" column, else targets[level] or
    targets[(case, level)] (relative error). Rows with ok false get a red ring.
    Rows whose error or wall time is not a positive number cannot sit on log axes;
    they are counted in a note on the chart. Writes out_png; returns the Figure.
    """
    from matplotlib.figure import Figure

    if isinstance(sources, (str, Path, dict)):
        sources = [sources]
    rows = []
    for s in sources:
        rows += [s] if isinstance(s, dict) else read_rows(s)
    for r in rows:
        missing = [c for c in SPEED_COLUMNS if c not in r]
        if missing:
            raise ValueError(f"benchmark row lacks {', '.join(missing)}: {r}")
    rows = _latest(rows)
    drawn = [r for r in rows if _float(r["error"]) > 0 and _float(r["wall_s"]) > 0]
    if not drawn:
        raise ValueError("no benchmark row has a positive error and wall time to chart")
    targets = targets or {}

    fig = Figure(figsize=(7.5, 5.0))
    ax = fig.add_subplot()
    ax.set_xscale("log")
    ax.set_yscale("log")
    cases = list(dict.fromkeys(r["case"] for r in drawn))
    for k, case in enumerate(cases):
        color = f"C{k}"
        pts = sorted((r for r in drawn if r["case"] == case), key=lambda r: _float(r["wall_s"]))
        x = [_float(r["wall_s"]) for r in pts]
        y = [_float(r["error"]) for r in pts]
        ax.plot(x, y, "o-", color=color, ms=7, label=case, gid=f"series:{case}")
        for r, xi, yi in zip(pts, x, y, strict=True):
            ranks = str(r.get("ranks", "1"))
            note = f", {ranks} ranks" if ranks not in ("", "1") else ""
            ax.annotate(f"{r['level']}: {r['resolution']}{note}", (xi, yi),
                        xytext=(6, 6), textcoords="offset points", fontsize=8, color=color)
        seen = set()
        for r in pts:
            t = next((_float(r[c]) for c in TARGET_COLUMNS if c in r and _float(r[c]) > 0),
                     _float(targets.get((case, r["level"]), targets.get(r["level"]))))
            if t > 0 and (r["level"], t) not in seen:
                seen.add((r["level"], t))
                ax.axhline(t, color=color, ls="--", lw=1, alpha=0.7,
                           gid=f"target:{case}:{r['level']}")
                ax.annotate(f"target {r['level']} ≤ {t:.3g}", (0.01, t),
                            xycoords=("axes fraction", "data"), xytext=(0, 3),
                            textcoords="offset points", fontsize=8, color=color)
    bad = [r for r in drawn if str(r.get("ok", "True")).strip().lower() in ("false", "0")]
    if bad:
        ax.plot([_float(r["wall_s"]) for r in bad], [_float(r["error"]) for r in bad], "o",
                ms=14, mfc="none", mec="red", mew=1.5, ls="none", label="ok = False",
                gid="not-ok")
    left_out = len(rows) - len(drawn)
    if left_out:
        ax.text(0.99, 0.01, f"{left_out} row(s) without a positive error/wall time not drawn",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8, color="red")
    # room for the labels on the log axes: half a decade around the points
    xs = [_float(r["wall_s"]) for r in drawn]
    ys = [_float(r["error"]) for r in drawn] + [line.get_ydata()[0] for line in ax.lines
                                                 if str(line.get_gid()).startswith("target:")]
    ax.set_xlim(min(xs) / 3, max(xs) * 3)
    ax.set_ylim(min(ys) / 3, max(ys) * 3)
    refs = sorted({r.get("reference", "") for r in drawn} - {""})
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("relative error against the reference")
    # several series name themselves in the legend; the title keeps to one line
    auto = cases[0] if len(cases) == 1 else cases[0].split()[0] + " (series in the legend)"
    ax.set_title(title or f"speed vs accuracy: {auto}", fontsize=11)
    if refs:
        fig.text(0.5, 0.005, "reference: " + "; ".join(refs), ha="center", va="bottom",
                 fontsize=8)
    ax.grid(which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=120)
    return fig


def time_series(csv_path, columns=None, out_png=None, *, reference=None,
                title: str | None = None):
    """One panel per column of a time-series CSV (fedem.io.timeseries) against time.

    The time axis is column "t" (s) if present, else the first column. columns:
    names to plot (default: all but time); an unknown name raises ValueError
    listing the known ones. reference: a CSV path (first column time, '#' header
    naming its source; columns with the same names are drawn as black markers)
    or {column: (t, values)}; it must share at least one column with the plot.
    out_png defaults to the CSV path with .png. Returns the Figure.
    """
    from matplotlib.figure import Figure

    data = read_table(csv_path)
    names = list(data)
    tname = "t" if "t" in data else names[0]
    if isinstance(columns, str):
        columns = [c.strip() for c in columns.split(",") if c.strip()]
    columns = list(columns) if columns else [c for c in names if c != tname]
    unknown = [c for c in columns if c not in data or c == tname]
    if unknown or not columns:
        raise ValueError(f"{csv_path}: unknown column(s) {', '.join(unknown) or '(none given)'}; "
                         f"known: {', '.join(c for c in names if c != tname)}")
    ref, ref_label = {}, "reference"
    if reference is not None:
        if isinstance(reference, dict):
            ref = {c: v for c, v in reference.items() if c in columns}
        else:
            table = read_table(reference, numeric_only=True)
            with open(reference) as f:  # time is the header's first column
                head = next(ln for ln in f if ln.strip() and not ln.startswith("#"))
            rt = table.get(next(csv.reader([head]))[0].strip())
            if rt is None:
                raise ValueError(f"{reference}: first column (time) is not numeric")
            ref = {c: (rt, v) for c, v in table.items() if c in columns}
            ref_label = _source(reference)
        if not ref:
            raise ValueError(f"reference shares no column with {', '.join(columns)}")

    fig = Figure(figsize=(7.5, 1.2 + 2.2 * len(columns)))
    axes = fig.subplots(len(columns), 1, sharex=True, squeeze=False)[:, 0]
    for ax, c in zip(axes, columns, strict=True):
        ax.plot(data[tname], data[c], "-", color="C0", label="fedem", gid=f"column:{c}")
        if c in ref:
            ax.plot(*ref[c], "k.", ms=5, label=ref_label, gid=f"reference:{c}")
        ax.set_ylabel(c)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(f"{tname} (s)" if tname == "t" else tname)
    axes[0].set_title(title or Path(csv_path).name, fontsize=11)
    fig.tight_layout()
    out_png = Path(out_png) if out_png else Path(csv_path).with_suffix(".png")
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=120)
    return fig
