"""The VOF's face mass fluxes as an H(div) field, for mass-consistent momentum.

Over one fluid step the VOF moves, through each facet f, a water volume
Phi_f (the SSP-RK3-weighted sum of its sub-step fluxes alpha_f F_f) and a
total volume G_f (the same sum of F_f), so the cell densities change by

    |K| (rho^n+1_K - rho^n_K) = - sum_f (rho_air G_f + (rho_water - rho_air) Phi_f)

(outward signs) exactly, as the DG0 density is rho(alpha) of the advected
alpha. :class:`MassFlux` puts m_f = (rho_air G_f + (rho_w - rho_a) Phi_f)/dt
into the lowest-order Raviart-Thomas space (one dof a facet, the normal flux),
so that div m = -(rho^n+1 - rho^n)/dt holds cell by cell to round-off. The
fluid's "consistent" inertia (fedem.fluid.coupled) convects momentum with m:
its skew-symmetric convection is energy-neutral for any m, and with this m
its (rho^n+1 - rho^n)/(2 dt) u term cancels (div m)/2 u exactly, so the form
is rho^n (u - u^n)/dt + (m . grad) u: the momentum moves with the water the
VOF moves (Rudman 1997's consistent mass-momentum transport), where the
energy-stable form with m = rho u^n brakes every newly wetted cell.

RT dofs: a dof is its facet's normal flux up to a sign and scale set by the
reference-facet orientation (basix, and the DOLFINx version's dof
transformations). Both are read once from the interpolation of two constant
fields, which RT0 holds exactly, so nothing here depends on the convention.

Planar 2-D and 3-D meshes (the axisymmetric VOF volumes are revolved).
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem

from .. import _dolfinx as dfx


class MassFlux:
    """m, a mass flux density (kg/(m^2 s)) in RT1 on the mesh of ``faces``
    (fedem.vof.faces.Faces), whose flux through each facet is the mass per second
    (kg/s; per metre of depth in planar 2-D) that the VOF moved through it;
    :meth:`set` from the facet water and volume transports of a step."""

    def __init__(self, faces):
        if faces.axisymmetric:
            raise ValueError("the mass-consistent inertia is for planar 2-D and 3-D meshes, "
                             "not axisymmetric ones")
        msh = faces.mesh
        tdim = msh.topology.dim
        self.faces = faces
        self.V = dfx.function_space(msh, "RT", 1)
        self.m = fem.Function(self.V, name="mass_flux")
        msh.topology.create_connectivity(tdim, tdim - 1)
        c2f = msh.topology.connectivity(tdim, tdim - 1)
        layout = self.V.dofmap.dof_layout
        # the RT dof of each facet, through cells[:, 0]: its local facet index there
        # (simplices: tdim + 1 facets a cell) and that facet's one dof
        c0 = faces.cells[:, 0]
        local = c2f.array.reshape(-1, tdim + 1)[c0] == faces.facet[:, None]
        lf = np.argmax(local, axis=1)
        entity = np.array([layout.entity_dofs(tdim - 1, i)[0] for i in range(tdim + 1)])
        self.dof = dfx.cell_dofs(self.V)[c0, entity[lf]].astype(np.int64)
        # dof per unit flux from cells[:, 0] to cells[:, 1]: interpolate e_k, whose
        # flux through f is area n_k; take the k with the largest |n_k| per facet
        gdim = faces.gdim
        k = np.argmax(np.abs(faces.normal), axis=1)
        self.scale = np.zeros(len(self.dof))
        for axis in range(gdim):
            e = np.zeros(gdim)
            e[axis] = 1.0
            self.m.interpolate(lambda x, e=e: np.tile(e[:, None], (1, x.shape[1])))
            pick = k == axis
            flux = faces.planar_area[pick] * faces.normal[pick, axis]
            self.scale[pick] = self.m.x.array[self.dof[pick]] / flux
        self.m.x.array[:] = 0.0
        self._div_form = None  # defect(): int_K div m, built on first use

    def set(self, water: np.ndarray, volume: np.ndarray, dt: float,
            rho_water: float, rho_air: float) -> None:
        """m from the water volume (water, m^3 (m^2 in 2-D) per facet) and total
        volume (volume) that crossed each facet from cells[:, 0] to cells[:, 1]
        (outward on the boundary) during dt (s); densities kg/m^3."""
        rate = (rho_air * volume + (rho_water - rho_air) * water) / dt
        # the other dofs (facets between two ghost cells) stay 0 from __init__
        self.m.x.array[self.dof] = self.scale * rate

    def defect(self, rho, rho_n, dt: float) -> np.ndarray:
        """int_K div m dx + |K| (rho - rho_n)/dt (kg/s; per metre in planar 2-D) on the
        owned cells, for DG0 densities rho, rho_n (Functions) and the step dt (s):
        zero to round-off after a consistent step (the check of the module docstring)."""
        if self._div_form is None:
            q = ufl.TestFunction(rho.function_space)
            self._div_form = dfx.form(ufl.div(self.m) * q * ufl.dx)
        f = self.faces
        dof = f.dof[: f.n_owned]
        div = dfx.fem_petsc.assemble_vector(self._div_form).array[dof]
        return div + (rho.x.array[dof] - rho_n.x.array[dof]) * f.volume[: f.n_owned] / dt
