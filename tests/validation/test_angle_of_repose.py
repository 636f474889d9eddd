"""The angle-of-repose demo at its quick level: fedem's sphere pile against
LIGGGHTS's pile of the same spheres released the same way (~25-50 s).

The tolerance is the demo's, 15 % of the angle: the quick piles are 5-6
grains high, and the fitted flank's standard error from the grain-scale
roughness of its surface is 1-2 degrees of ~16 (measured: fedem 15.2,
LIGGGHTS 15.9 degrees, 4 %). A monolayer (the failure of a flat floor,
2 degrees in both codes) or a pile that does not stop fails.
"""

import shutil
import sys

import numba
import pytest

from tests.conftest import ROOT

sys.path.insert(0, str(ROOT / "demos"))

import angle_of_repose as case  # noqa: E402


@pytest.mark.skipif(shutil.which("liggghts") is None,
                    reason="LIGGGHTS (Debian package liggghts) is not installed: no peer")
def test_sphere_pile_angle_matches_liggghts(tmp_path):
    numba.set_num_threads(1)
    runs = case.run("quick")
    ev = case.evaluate(runs)
    s, lg, rk = runs["spheres"], runs["liggghts"], runs["rocks"]
    assert s["settled"] and s["stopped"] and rk["settled"] and rk["stopped"]
    assert lg["atoms_end"] == s["grains"]  # no grain left LIGGGHTS's box
    for r in (s, lg):  # resolved piles (the 200 quick rocks' fit has se ~ 4 deg)
        assert r["angle"] > 5.0 and r["se"] < 3.0, (r["angle"], r["se"])
    assert rk["angle"] > 5.0  # a pile, not a monolayer
    assert ev["error"] <= case.LEVELS["quick"]["tol"], ev
    png = tmp_path / "repose.png"
    case.plot(runs, ev, png)
    assert png.stat().st_size > 10_000
