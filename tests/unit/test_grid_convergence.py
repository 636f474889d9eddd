"""Roache's three-grid analysis (benchmarks.grid_convergence) on sequences of known order."""

import math

import pytest

from benchmarks import grid_convergence as gc


@pytest.mark.parametrize("p", [1.0, 2.0, 3.5])
def test_roache_recovers_order_and_limit_of_a_power_law(p):
    # f(h) = f_ext + C h^p on h = 1, 1/r, 1/r^2: the order, the limit and the GCI exactly
    f_ext, C, r = 0.8, -0.3, gc.RATIO
    f3, f2, f1 = (f_ext + C * (1.0 / r**k) ** p for k in (0, 1, 2))
    g = gc.roache(f1, f2, f3)
    assert g["monotone"]
    assert g["order"] == pytest.approx(p, rel=1e-12)
    assert g["extrapolated"] == pytest.approx(f_ext, rel=1e-12)
    # the GCI bounds the fine grid's true error |f1 - f_ext| / f1 with the safety factor
    assert g["gci"] == pytest.approx(gc.SAFETY * abs(f1 - f_ext) / abs(f1), rel=1e-9)


def test_roache_refuses_oscillating_and_diverging_sequences():
    assert not gc.roache(1.0, 1.1, 0.95)["monotone"]  # the differences change sign
    g = gc.roache(1.0, 1.1, 1.15)  # the differences grow under refinement
    assert not g["monotone"] and g["order"] < 0 and g["gci"] is None
    assert not gc.roache(1.0, 1.0, 1.2)["monotone"]


def test_unknown_case_or_level_is_a_usage_error(capsys):
    for argv in (["--case", "clump"], ["--case", "clump_drop", "--level", "c24"]):
        with pytest.raises(SystemExit) as e:
            gc.main(argv)
        assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err
    # the grids are the coarse one refined by r = 1.5 twice
    assert math.isclose(gc.LEVELS["clump_drop"]["quick"]["cells"] * gc.RATIO**2, 6.0)
