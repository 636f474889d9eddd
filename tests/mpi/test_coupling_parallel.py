"""Resolved coupling on 2 ranks gives the serial trajectory: the falling sphere
(seed case, 6 cells per diameter, 40 coupled steps). The fluid's Krylov
solves stop at rtol 1e-8, so serial and parallel differ by that much per step;
the issue's tolerance on the trajectory is 1e-6 relative."""

from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_mpi

HERE = Path(__file__).parent


@pytest.mark.mpi
def test_falling_sphere_two_ranks_match_serial():
    one = run_mpi(HERE / "falling_sphere_short.py", ["40"], n=1)
    two = run_mpi(HERE / "falling_sphere_short.py", ["40"], n=2)
    assert one["ranks"] == 1 and two["ranks"] == 2
    assert np.allclose(two["t"], one["t"], rtol=1e-6, atol=0)  # dt follows the CFL of u
    dz = np.abs(np.array(two["z"]) - one["z"]).max() / abs(one["z"][0] - one["z"][-1])
    dv = np.abs(np.array(two["v"]) - one["v"]).max() / np.abs(one["v"]).max()
    print(f"largest relative difference: fall distance {dz:.1e}, velocity {dv:.1e}")
    assert dz < 1e-6 and dv < 1e-6
    assert one["v"][-1] < -0.02  # it is falling
