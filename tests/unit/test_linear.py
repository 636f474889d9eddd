"""PETSc solvers from option dictionaries (fedem.linear.make_ksp)."""

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from fedem.linear import make_ksp


def laplacian_1d(n: int) -> PETSc.Mat:
    A = PETSc.Mat().createAIJ([n, n], nnz=3, comm=MPI.COMM_SELF)
    for i in range(n):
        A[i, i] = 2.0
        if i:
            A[i, i - 1] = A[i - 1, i] = -1.0
    A.assemble()
    return A


def test_options_reach_the_solver_and_the_factorisation_but_no_other_solver():
    """ksp_ and pc_ options act at once, MUMPS's when the first solve factorises (they
    used to be deleted before that, so ICNTL(7) stayed MUMPS's default 7), and a
    solver made later under another prefix sees none of them."""
    A = laplacian_1d(40)
    b = A.createVecLeft()
    b.set(1.0)
    ksp = make_ksp(MPI.COMM_SELF, A, "t_lin1_", {
        "ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps",
        "mat_mumps_icntl_7": 2})
    x = b.duplicate()
    ksp.solve(b, x)
    assert ksp.getType() == "preonly"
    assert ksp.getPC().getFactorMatrix().getMumpsIcntl(7) == 2  # AMF, as asked
    r = b.duplicate()
    A.mult(x, r)
    assert np.allclose(r.array, 1.0, atol=1e-12)
    other = make_ksp(MPI.COMM_SELF, A, "t_lin2_", {"pc_type": "jacobi"})
    assert other.getType() != "preonly" and other.getPC().getType() == "jacobi"


def test_fieldsplit_sub_solvers_get_their_options():
    """fields: a fieldsplit preconditioner on the given rows; its sub-solvers, created
    at the first solve, get their options (deleted before, they ran GMRES + ILU: the
    3-D block preconditioner of fedem.fluid.coupled took 50x its time)."""
    n = 40
    A = laplacian_1d(n)
    b = A.createVecLeft()
    b.set(1.0)
    rows = [PETSc.IS().createGeneral(np.arange(k, n, 2, dtype=PETSc.IntType),
                                     comm=MPI.COMM_SELF) for k in (0, 1)]
    ksp = make_ksp(MPI.COMM_SELF, A, "t_lin3_", {
        "ksp_type": "fgmres", "ksp_rtol": 1e-12, "pc_fieldsplit_type": "multiplicative",
        "fieldsplit_a_ksp_type": "preonly", "fieldsplit_a_pc_type": "asm",
        "fieldsplit_a_sub_pc_type": "lu",
        "fieldsplit_b_ksp_type": "preonly", "fieldsplit_b_pc_type": "jacobi"},
        fields=[("a", rows[0]), ("b", rows[1])])
    x = b.duplicate()
    ksp.solve(b, x)
    assert ksp.getConvergedReason() > 0
    sub_a, sub_b = ksp.getPC().getFieldSplitSubKSP()
    assert sub_a.getType() == "preonly" and sub_b.getType() == "preonly"
    assert sub_a.getPC().getType() == "asm" and sub_b.getPC().getType() == "jacobi"
    assert sub_a.getPC().getASMSubKSP()[0].getPC().getType() == "lu"
    r = b.duplicate()
    A.mult(x, r)
    assert np.allclose(r.array, 1.0, atol=1e-9)
