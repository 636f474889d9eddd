"""2 MPI ranks must give the serial answer: the mesh module (stats, tags, walls)
and the fluid solver (DFG: c_D, c_L, dp over the first steps, relative 1e-8)."""

from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_mpi

HERE = Path(__file__).parent


def test_mesh_same_on_two_ranks():
    one, two = run_mpi(HERE / "mesh_walls.py", n=1), run_mpi(HERE / "mesh_walls.py", n=2)
    for case in one:
        a, b = one[case], two[case]
        assert b["ranks"] == 2
        assert a["names"] == b["names"]
        assert a["walls_f"] == b["walls_f"]
        assert a["walls_v"] == pytest.approx(b["walls_v"], rel=1e-12)
        for k in ("cells", "h_min", "h_max", "q_min", "q_mean"):
            assert a["stats"][k] == pytest.approx(b["stats"][k], rel=1e-12)


def test_dfg_two_ranks_match_serial():
    one = run_mpi(HERE / "dfg_short.py", ["30"], n=1)
    two = run_mpi(HERE / "dfg_short.py", ["30"], n=2)
    assert one["dofs"] == two["dofs"]
    for k in ("cD", "cL", "dp"):
        a, b = np.array(one[k]), np.array(two[k])
        scale = np.abs(a).max()
        assert scale > 0
        assert np.abs(a - b).max() <= 1e-8 * scale, k
    assert abs(one["cD"][-1]) > 1.0  # the flow did develop: drag of order one


def test_advective_plug_flow_two_ranks_match_serial():
    """The IPCS convection option (the advective form) on 2 ranks: the deviation from the
    plug every 10 steps is the serial one."""
    one, two = run_mpi(HERE / "plug_flow.py", n=1), run_mpi(HERE / "plug_flow.py", n=2)
    assert (one["ranks"], two["ranks"]) == (1, 2)
    a, b = np.array(one["dev"]), np.array(two["dev"])
    assert a.min() > 0.01  # the start-up transient, not round-off
    assert np.abs(a - b).max() <= 1e-8 * a.max()
