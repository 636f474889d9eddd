"""The OpenFOAM dam-break peer's mesh scaling, the obstacle speed-accuracy chart and
the dam-break benchmark's option checks (pure Python: neither OpenFOAM nor a fedem
run is needed)."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks import dam_break  # noqa: E402
from benchmarks.peers import openfoam  # noqa: E402


def test_block_counts_scale_the_2268_cell_mesh():
    """refine 1 is the classic damBreak's 2268 cells; 2 and 4 multiply each block's
    counts exactly (9072, 36288 cells); 1/2 rounds them (12+2+10 across, 4+21 up).
    The obstacle keeps at least one cell across at every refine."""
    cells = {r: sum(nx * ny for nx, ny in openfoam.block_counts(r)) for r in (0.5, 1, 2, 4)}
    assert cells == {0.5: 592, 1: 2268, 2: 9072, 4: 36288}
    assert openfoam.block_counts(0.5)[3] == (2, 21)
    assert min(min(c) for c in openfoam.block_counts(0.1)) >= 1
    with pytest.raises(ValueError, match="refine must be > 0"):
        openfoam.block_counts(0)


def test_obstacle_chart_draws_both_codes_and_skips_stopped_runs(tmp_path):
    """One point per level for fedem and for the peer where a row holds one; a run
    that stopped early (stable False) is left out, a rerun replaces its level."""
    def row(level, cells, wall, err, stable=True, peer=None):
        return {"case": "dam_break_obstacle", "level": level, "resolution": f"{cells}",
                "cells": str(cells), "wall_s": str(wall), "error": str(err),
                "stable": str(stable), "peer": json.dumps(peer) if peer else ""}
    of = {"cells": 2268, "wall_s": 5.9, "error": 0.193}
    rows = [row("quick", 2418, 225.0, 0.047, stable=False),
            row("quick", 2418, 139.0, 0.047, peer=of),
            row("2x", 8811, 1401.0, 0.055)]
    fig = dam_break.obstacle_chart(rows, tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 0
    lines = {ln.get_gid(): ln for ln in fig.axes[0].get_lines() if ln.get_gid()}
    assert sorted(lines["series:fedem"].get_xdata()) == [139.0, 1401.0]
    assert list(lines["series:OpenFOAM interIsoFoam"].get_ydata()) == [0.193]


@pytest.mark.parametrize("argv, words", [
    (["--case", "obstacle", "--inertia", "consistent"], "for --case martin_moyce"),
    (["--case", "obstacle", "--peer", "openfoam", "--cfl", "2"], "for --case martin_moyce"),
    (["--cfl", "0"], "--cfl must be > 0"),
    (["--level", "quick", "--peer", "openfoam"], "--peer runs with --case obstacle only"),
])
def test_dam_break_options_that_do_not_apply_are_refused(argv, words, capsys):
    with pytest.raises(SystemExit) as e:
        dam_break.parse(argv)
    assert e.value.code == 2 and words in capsys.readouterr().err
