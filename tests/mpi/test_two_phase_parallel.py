"""Water/air on 2 ranks gives the serial answer: a short dam break (a/h = 8, 60
fixed steps of 5e-4 s, through T = 0.56) conserves the same water volume to round-off and
moves the front and the alpha field alike (MUMPS on 1 and 2 ranks differs only
by round-off, which the flow amplifies a little over 60 steps); with the
consistent inertia too, whose RT mass flux carries the density change cell by
cell to round-off on both rank counts (process-boundary facets included)."""

from pathlib import Path

import pytest

from tests.conftest import run_mpi

HERE = Path(__file__).parent


@pytest.mark.mpi
@pytest.mark.parametrize("inertia", ["bdf2", "consistent"])
def test_two_phase_two_ranks_match_serial(inertia):
    one = run_mpi(HERE / "two_phase_short.py", ["60", inertia], n=1)
    two = run_mpi(HERE / "two_phase_short.py", ["60", inertia], n=2)
    print(one, two, sep="\n")
    assert one["ranks"] == 1 and two["ranks"] == 2 and two["ghost_cells"] > 0
    assert one["finite"] and two["finite"]
    assert abs(one["drift"]) < 1e-12 and abs(two["drift"]) < 1e-12
    assert two["volume"] == pytest.approx(one["volume"], rel=1e-12)
    assert two["front"] == pytest.approx(one["front"], rel=1e-6)
    assert two["L1_change"] == pytest.approx(one["L1_change"], rel=1e-6)
    assert two["umax"] == pytest.approx(one["umax"], rel=1e-5)
    assert one["front"] > 1.05 * 0.05715  # the column has started to collapse
    # kg/s per cell, against density changes of ~1000 kg/m^3 x cell area / dt ~ 1e2
    assert one["mass_residual"] < 1e-9 and two["mass_residual"] < 1e-9
