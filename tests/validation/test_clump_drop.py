"""benchmarks.clump_drop --level quick: a light two-sphere clump dropped into water,
3-D half tank with mirror symmetry (demos/clump_drop.py; 4 cells per diameter, to
t = 0.36 s: the fall, the entry and the braking).

What theory guarantees, with the margins argued:
- the water volume in the tank is conserved to round-off (the VOF is
  conservative; the issue's target is 1e-3, the seed's 1 %);
- before the spheres meet the water the clump falls freely: z within 2 % of
  the fall height of z0 - g t^2 / 2 (the air's buoyancy is 0.24 % of the
  weight, its drag on two spheres at 2.4 m/s, C_D ~ 0.5, under 0.2 %; the
  rest is the blunter 4-cells-per-diameter body);
- it reaches the water at the free-fall speed sqrt(2 g 0.275 m) = 2.32 m/s,
  and the water brakes it: by the end it moves down at under half its
  largest speed and is still being pushed up (w rising over the last steps);
  its centre stays above the hydrostatic energy bound (clump_drop.deepest_centre,
  0.6 m: drag, waves and the water's kinetic energy only raise it);
- the set-up is symmetric about the plane x = 0.5 m between the spheres,
  which the unstructured mesh is not: the pitch and the sideways drift of the
  centre stay small (2 deg; 0.05 R);
- alpha within the issue's [-1e-3, 1 + 1e-3];
- on 2 ranks the trajectory through the entry (to t = 0.26 s) is the serial
  one to 1e-6 relative (the same mesh, partitioned; FGMRES on the block
  preconditioner, whose ILU blocks differ with the partition, each solve to
  1e-8 of |b|; with MUMPS 3e-11 was measured). It is also the first 2-rank
  run of a mirrored domain and of the block preconditioner.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from benchmarks import clump_drop
from fedem import viz
from tests.conftest import run_mpi

case = clump_drop.case
SHORT = 0.26  # s: through the spheres' entry (first contact at 0.237 s)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("clump_drop")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("benchmarks._common.RESULTS", out)
        mp.setattr("benchmarks.clump_drop.RESULTS", out)
        row = clump_drop.main(["--level", "quick"])
    print({k: v for k, v in row.items() if k not in ("date", "track")})
    return row


def test_clump_drop_quick(quick):
    row = quick
    assert row["ok"] and row["error"] < 1e-10
    assert row["free_fall_error"] < 0.02 * (case.Z0 - case.DEPTH - case.R)
    v_entry = math.sqrt(2.0 * case.G * (case.Z0 - case.DEPTH - case.R))
    assert row["w_min"] < -0.95 * v_entry
    assert row["z_end"] < case.DEPTH  # the centre is under the still level
    assert row["w_end"] > 0.5 * row["w_min"]
    w = np.array(row["track"])[-5:, 3]
    assert np.all(np.diff(w) > 0.0)
    assert row["z_min"] > row["z_bound"] == pytest.approx(0.6, abs=1e-9)
    assert row["tilt_max_deg"] < 2.0
    assert row["x_drift"] < 0.05 * case.R
    assert row["alpha_min"] >= -1e-3 and row["alpha_max"] <= 1.0 + 1e-3
    if viz.offscreen_problem() is None:
        assert row["frames"] == case.LEVELS["quick"]["frames"]


@pytest.mark.mpi
def test_clump_drop_two_ranks_match_serial(quick):
    two = run_mpi(Path(__file__).parents[1] / "mpi" / "clump_drop_short.py", [SHORT], n=2)
    assert two["ranks"] == 2 and two["dofs"] == quick["dofs"]
    one = np.array(quick["track"])
    b = np.array(two["track"])
    a = one[: len(b)]
    # the same steps: dt follows the velocity (CFL), which the iterative solves leave
    # ~1e-7 apart (measured 9e-8 s by t = 0.27 s)
    assert len(b) > 20 and np.abs(a[:, 0] - b[:, 0]).max() <= 1e-6 * a[-1, 0]
    for k in (2, 3):  # z, w
        assert np.abs(a[:, k] - b[:, k]).max() <= 1e-6 * np.abs(a[:, k]).max(), k
    assert np.abs(a[:, 4] - b[:, 4]).max() <= 1e-6  # tilt, rad (of order 1e-4 here)
