"""Resolved coupling, quick levels of the issue's benchmarks.

- benchmarks.falling_sphere --level quick: the seed's sphere (d = 1.67 mm,
  rho_p = 1200, Re ~ 100) settles at the drag curve's terminal velocity
  (Clift, Grace & Weber) times Di Felice's wall factor within the issue's
  5 % at 8 cells per diameter.
- benchmarks.coupling_stability --level quick: a light sphere (rho_p/rho_f =
  0.3) rises stably with the virtual-mass remedy, at a terminal speed within
  25 % of the drag curve's at 6 cells per diameter (a stable run that went
  wrong would not rise at that speed), and without it the run stops with
  the coupling's one-line message instead of blowing up.
"""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "demos"))

import falling_sphere as case  # noqa: E402

from benchmarks import coupling_stability, falling_sphere  # noqa: E402


def test_falling_sphere_quick_terminal_velocity(tmp_path, monkeypatch):
    monkeypatch.setenv("FEDEM_RESULTS_DIR", str(tmp_path))
    monkeypatch.setattr("benchmarks._common.RESULTS", tmp_path)
    row = falling_sphere.main(["--level", "quick"])
    print(row)
    assert row["error"] <= 0.05
    assert row["ok"]
    assert 80 < row["Re"] < 120  # the seed's regime


def test_light_sphere_stable_with_virtual_mass_only(tmp_path, monkeypatch):
    monkeypatch.setattr("benchmarks._common.RESULTS", tmp_path)
    row = coupling_stability.main(["--level", "quick"])
    runs = {r["virtual_mass"]: r for r in row["runs"]}
    with_vm, without = runs[1.0], runs[0.0]
    print(with_vm, without, sep="\n")
    assert with_vm["stable"]
    ref = case.reference(rho_p=300.0)["v_ref"]
    assert with_vm["v_max"] == pytest.approx(ref, rel=0.25)
    assert not without["stable"]
    assert "coupling unstable" in without["message"] and "\n" not in without["message"]
