"""The VOF's mass flux as an RT1 field (fedem.vof.mass_flux): its dofs carry the
facet fluxes whatever the reference orientation of each facet (unstructured
triangles and tetrahedra), and in a water/air step with the consistent inertia
div m = -(rho^n+1 - rho^n)/dt holds cell by cell to round-off, open top included."""

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fedem import _dolfinx as dfx
from fedem import fluid, mesh
from fedem.vof import faces as facesmod
from fedem.vof import measures
from fedem.vof.mass_flux import MassFlux
from fedem.vof.two_phase import TwoPhase


def _cell_divergence(m: fem.Function, V0) -> np.ndarray:
    """int_K div m dx per local DG0 dof (owned entries exact)."""
    q = ufl.TestFunction(V0)
    return dfx.fem_petsc.assemble_vector(dfx.form(ufl.div(m) * q * ufl.dx)).array


@pytest.mark.parametrize("dim", [2, 3])
def test_rt_dofs_carry_arbitrary_facet_fluxes(dim):
    dom = mesh.tank((1.0, 0.6), 0.07) if dim == 2 else mesh.tank((0.5, 0.4, 0.3), 0.1)
    f = facesmod.build(dom)
    mf = MassFlux(f)
    rng = np.random.default_rng(1)
    nb = len(f.area) - f.n_interior
    rate = rng.normal(size=len(f.area))  # kg/s from cells[:, 0] to cells[:, 1]
    # volume flux 0, water flux = rate: m = (rho_w - rho_a) water / dt = rate
    mf.set(rate, np.zeros_like(rate), 1.0, 2.0, 1.0)
    V0 = dfx.function_space(dom.mesh, "DG", 0)
    div = _cell_divergence(mf.m, V0)[f.dof[: f.n_owned]]
    out = f.net_outflow(rate)[: f.n_owned]
    assert nb > 0 and np.abs(mf.scale).min() > 0.0
    np.testing.assert_allclose(div, out, rtol=0.0, atol=1e-12 * np.abs(out).max())


def test_consistent_step_moves_the_density_with_the_mass_flux():
    a = 0.05
    dom = mesh.tank((3 * a, 2.5 * a), a / 8)
    conds = [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom")]
    conds.append(fluid.OpenTop(tag="top"))
    tp = TwoPhase(dom, conds, gravity=(0.0, -9.81), inertia="consistent",
                  time_stepping=fluid.TimeStepping(dt=1e-3))
    f = tp.vof.faces
    tp.set_initial(measures.cell_fractions(f, lambda x, y: (x < a) & (y < 2 * a)))
    worst, scale, top = 0.0, 0.0, 0.0
    for _ in range(30):
        tp.step()
        no = f.n_owned
        r = (tp.rho.x.array[f.dof[:no]] - tp.rho_n.x.array[f.dof[:no]]) * f.volume[:no] / 1e-3
        d = tp.mass_flux.defect(tp.rho, tp.rho_n, 1e-3)
        worst, scale = max(worst, np.abs(d).max()), max(scale, np.abs(r).max())
        top = max(top, np.abs(tp.vof.transport[1][f.n_interior:]).max())
    print("worst residual", worst, "of", scale, "largest boundary volume flux", top)
    assert top > 0.0  # air crossed the open top: boundary facets carry mass flux
    assert scale > 0.0 and worst < 1e-12 * scale


def test_axisymmetric_meshes_are_refused():
    dom = mesh.tank((0.3, 0.4), 0.05, axisymmetric=True)
    with pytest.raises(ValueError, match="axisymmetric"):
        TwoPhase(dom, [fluid.FreeSlip(tag=t) for t in ("left", "right", "bottom", "top")],
                 gravity=(0.0, -9.81), inertia="consistent")
