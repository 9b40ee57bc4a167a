"""Pieces shared by the scenarios: model assembly and the history table."""
from __future__ import annotations

import numpy as np

from ..body import Body
from ..family import build_family
from ..laminate import BondSystem, build_bond_system


def assemble(material, body: Body, horizon_factor: float, phi: float, tolerance_deg: float, surface_correction: bool, bond_constants: str = "study"):
    """body -> family -> bond system (the one-way data flow of the method)."""
    horizon = horizon_factor * body.dx
    fam = build_family(body.x, horizon, body.dx)
    system = build_bond_system(
        material, body, fam, phi, np.radians(tolerance_deg), surface_corr=surface_correction,
        horizon_factor=horizon_factor,
    )
    if bond_constants == "calibrated":
        from ..calibration import calibrate  # optional formulation (issue: any fibre angle)

        calibrate(system, fam, material, phi)
    fam.__dict__.pop("_direction", None)  # setup is done: free the cached unit vectors
    return fam, system


class History:
    """Preallocated per-step columns; ``rows(n)`` gives the first n as a dict of arrays."""

    def __init__(self, steps: int, columns: list[str]):
        self.columns = list(columns)
        self.data = {c: np.full(steps, np.nan) for c in columns}

    def set(self, n: int, **values) -> None:
        for k, v in values.items():
            self.data[k][n] = v

    def upto(self, n: int) -> dict[str, np.ndarray]:
        return {c: self.data[c][:n] for c in self.columns}
