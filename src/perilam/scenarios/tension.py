"""Open-hole tension of a lamina (MODEL.md, "The study's two scenarios").

Frame (fixed; other tools rely on it): body x in [0, W], y in [0, L], points at cell
centres, optional central hole.  Fibre direction (-sin t, cos t): t is measured
counter-clockwise from the load axis +y; t = 0 means fibres along the load.  Grips are
fictitious layers one horizon deep: bottom fixed (u = 0), top displaced to u_y = U with
u_x = 0 ("clamped", the default) or u_x free ("sliding", for closed-form checks), applied
in equal increments so that a failure run gives a force-displacement curve.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..body import FIXED, MATERIAL, MOVING, rectangle, remove_disc
from ..laminate import ConfigurationError, InternalForce, fictitious_density
from ..material import Isotropic, Lamina
from ..simulation import Simulation
from ..solvers import AdaptiveDynamicRelaxation, VelocityVerlet
from .common import History, assemble


def tension_phi(fiber_angle_deg: float) -> float:
    """Fibre-axis angle from +x (rad) for the tension frame: direction (-sin t, cos t)."""
    return np.radians(90.0 + fiber_angle_deg)


@dataclass
class TensionCase:
    """Inputs of an open-hole (or plain) tension run; lengths in mm, angles in deg."""

    fiber_angle_deg: float = 0.0
    width: float = 50.0
    length: float = 100.0
    thickness: float = 1.0
    nx: int = 150
    ny: int = 300
    horizon_factor: float = 3.0
    tolerance_deg: float = 5.0
    hole_diameter: float = 10.0
    grip_displacement: float = 0.1
    grip: str = "clamped"  # or "sliding"
    increments: int = 1
    steps: int = 2000
    failure: bool = True
    surface_correction: bool = True
    bond_constants: str = "calibrated"
    solver: str = "adr"
    material: object = field(default_factory=Lamina)

    def check(self) -> None:
        """Geometry and discretisation checks the schema cannot make alone."""
        if self.hole_diameter >= min(self.width, self.length):
            raise ConfigurationError(
                "hole_diameter", f"{self.hole_diameter:g} mm must be smaller than the plate (< {min(self.width, self.length):g} mm)"
            )
        dx = self.width / self.nx
        if abs(self.length / self.ny - dx) > 1e-9 * dx:
            raise ConfigurationError(
                "ny", f"the grid must be square: width/nx = {dx:g} mm, so ny must be length/dx = {self.length / dx:g}"
            )
        if self.increments > self.steps:
            raise ConfigurationError("increments", f"must be <= steps ({self.steps}), got {self.increments}")


class TensionLoading:
    """Grips as fictitious layers; equal increments of the top grip displacement.

    At the start of each increment the free points get the increment's uniform-strain
    field, du_y = dU * y / L, as a predictor (ADR then only solves the perturbation of the
    hole); the predictor undershoots at stress concentrations, so it breaks no bond that
    equilibrium would not.
    """

    def __init__(self, case: TensionCase, body, steps: int):
        self.case, self.body = case, body
        reg = body.region
        self.free = np.zeros((body.n_points, 2), dtype=bool)
        self.free[reg == MATERIAL] = True
        self.top = np.flatnonzero(reg == MOVING)
        if case.grip == "sliding":
            self.free[self.top, 0] = True
            self.free[reg == FIXED, 0] = True
            # keep one bottom point pinned in x against rigid-body drift
            bottom = np.flatnonzero(reg == FIXED)
            pin = bottom[np.argmin(np.abs(body.x[bottom, 0] - 0.5 * case.width) + np.abs(body.x[bottom, 1]))]
            self.free[pin, 0] = False
        self.steps = steps
        self.per_increment = steps / case.increments
        self.ramp = np.clip(body.x[:, 1] / case.length, 0.0, 1.0)
        self.history = History(steps, ["step", "grip_displacement_mm", "reaction_force_N", "broken_bonds", "residual"])
        self.current = 0.0
        self.V = body.volume

    def grip_at(self, n: int) -> float:
        inc = min(self.case.increments, int(n // self.per_increment) + 1)
        return self.case.grip_displacement * inc / self.case.increments

    def prescribe(self, n: int, u: np.ndarray) -> None:
        U = self.grip_at(n)
        if U != self.current:
            dU = U - self.current
            mat = self.body.region == MATERIAL
            u[mat, 1] += dU * self.ramp[mat]
            self.current = U
        u[self.top, 1] = U
        if self.case.grip == "clamped":
            u[self.top, 0] = 0.0

    def external(self, n, u, force) -> None:
        return None

    def reaction(self, force: np.ndarray) -> float:
        """Force on the top grip, N, positive in tension: minus the force density the
        body exerts on the grip points times their volume."""
        return float(-force[self.top, 1].sum() * self.V)

    def record(self, n, state, internal, solver) -> None:
        self.history.set(
            n,
            step=n,
            grip_displacement_mm=self.grip_at(n),
            reaction_force_N=self.reaction(state.force),
            broken_bonds=internal.broken_bonds() // 2,
            residual=solver.residual if n > 0 else np.nan,
        )

    def summary(self, sim, hist, fields) -> dict:
        R = hist["reaction_force_N"]
        return {
            "hole_diameter_mm": float(self.case.hole_diameter),
            "grip_displacement_mm": float(hist["grip_displacement_mm"][-1]) if len(R) else 0.0,
            "reaction_force_N": float(R[-1]) if len(R) else 0.0,
            "peak_reaction_force_N": float(np.nanmax(R)) if len(R) else 0.0,
            "width_mm": float(self.case.width),
            "length_mm": float(self.case.length),
            "grip": self.case.grip,
            "increments": int(self.case.increments),
        }

    def load_curve(self, hist) -> tuple[np.ndarray, np.ndarray]:
        """Grip displacement and reaction at the end of each increment (its last step)."""
        U, R = hist["grip_displacement_mm"], hist["reaction_force_N"]
        if len(U) == 0:
            return U, R
        last = np.flatnonzero(np.r_[U[1:] != U[:-1], True])
        return np.r_[0.0, U[last]], np.r_[0.0, R[last]]

    def figures(self, out, res) -> list:
        from ..plots import field_map, line_plot, tension_figures

        hist = dict(res.history)
        U, R = self.load_curve(hist)
        pics = tension_figures(out, res.fields, {"grip_displacement_mm": U, "reaction_force_N": R}, self.body.dx, self.case.fiber_angle_deg)
        p = out / "convergence.png"
        line_plot(p, hist["step"], hist["reaction_force_N"], "ADR step", "reaction force (N)", "reaction force during the solve")
        return pics + [p]

    def sync(self, n: int, u: np.ndarray) -> None:
        """After a restart at step n: the grip already stands at its value for step n-1."""
        self.current = self.grip_at(n - 1) if n > 0 else 0.0


def build_tension(case: TensionCase) -> Simulation:
    case.check()
    mat = case.material
    horizon = case.horizon_factor * case.width / case.nx
    body = rectangle(case.width, case.length, case.nx, case.ny, case.thickness, horizon, {"bottom": FIXED, "top": MOVING})
    body = remove_disc(body, (0.5 * case.width, 0.5 * case.length), case.hole_diameter)
    phi = tension_phi(case.fiber_angle_deg)
    fam, system = assemble(mat, body, case.horizon_factor, phi, case.tolerance_deg, case.surface_correction, case.bond_constants)
    internal = InternalForce(system, failure=case.failure)
    lam = fictitious_density(system)
    if case.solver == "adr":
        solver = AdaptiveDynamicRelaxation(case.steps)
    else:
        solver = VelocityVerlet(case.steps, mat.density)
    loading = TensionLoading(case, body, case.steps)
    sim = Simulation(system, internal, loading, solver, lam, runaway_limit=10.0 * max(case.width, case.length))
    sim.body, sim.family, sim.case, sim.phi = body, fam, case, phi
    return sim
