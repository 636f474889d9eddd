"""Fluid-solid coupling: the only bridge between fedem.dem and the fluid side.

    projection  solid fraction beta (DG0) of every cell from the clumps, rigid velocity u_s
    forcing     the implicit penalty term rho beta (u_s - u)/(kappa dt) of the fluid solvers
    forces      hydrodynamic force and torque per clump (penalty reaction + enclosed inertia)
    resolved    one coupled step: dem -> projection -> (vof) -> fluid -> forces
"""

from .forces import HydroForces
from .forcing import Penalty
from .projection import Projection, rigid_velocity
from .resolved import CoupledStep, CouplingUnstableError, ResolvedCoupling

__all__ = ["CoupledStep", "CouplingUnstableError", "HydroForces", "Penalty", "Projection",
           "ResolvedCoupling", "rigid_velocity"]
