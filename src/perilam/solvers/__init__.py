"""Time solvers: adaptive dynamic relaxation (quasi-static) and explicit velocity Verlet."""
from .adr import AdaptiveDynamicRelaxation
from .explicit import VelocityVerlet
from .state import NumericalFault, SolverState

__all__ = ["AdaptiveDynamicRelaxation", "VelocityVerlet", "SolverState", "NumericalFault"]
