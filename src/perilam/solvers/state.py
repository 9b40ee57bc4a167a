"""What a solver carries from step to step, and the guard against numerical faults."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class NumericalFault(RuntimeError):
    """NaN, Inf or runaway displacement; names the step and the point."""

    def __init__(self, step: int, point: int, what: str):
        self.step, self.point, self.what = step, point, what
        super().__init__(f"numerical fault at step {step}, point {point}: {what}")


@dataclass
class SolverState:
    """Displacement u (N, 2) mm, velocity v (N, 2), last total force density F (N, 2)."""

    u: np.ndarray
    v: np.ndarray
    force: np.ndarray
    step: int = 0  # number of completed steps

    @classmethod
    def zeros(cls, n_points: int) -> "SolverState":
        z = lambda: np.zeros((n_points, 2))  # noqa: E731
        return cls(z(), z(), z(), 0)

    def copy(self) -> "SolverState":
        return SolverState(self.u.copy(), self.v.copy(), self.force.copy(), self.step)
