"""PETSc linear solvers configured from option dictionaries (shared by fluid and vof)."""

from __future__ import annotations

from petsc4py import PETSc


def make_ksp(comm, A, prefix: str, options: dict) -> PETSc.KSP:
    """A KSP on operator A whose options (e.g. {"ksp_type": "cg"}) are set under
    `prefix` and removed again from PETSc's global options database, so that one
    solver's options never leak into another's (prefixes are unique per solver).

    Except the factor matrix's ("mat_mumps_icntl_7", ...): PETSc reads those when
    the first solve creates the factorisation, long after setFromOptions, so they
    stay under the prefix (deleted with the rest, MUMPS ran on its defaults)."""
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    ksp.setOptionsPrefix(prefix)
    opts = PETSc.Options()
    for k, v in options.items():
        opts[prefix + k] = v
    ksp.setFromOptions()
    for k in options:
        if not k.startswith("mat_"):
            opts.delValue(prefix + k)
    return ksp
