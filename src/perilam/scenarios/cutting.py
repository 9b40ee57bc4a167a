"""Orthogonal cutting of a lamina by a rigid tool (MODEL.md, "The study's two scenarios").

Frame (fixed; other tools rely on it): workpiece x in [0, W], y in [0, H] (default
8 x 8 mm, h = 1 mm), top surface y = H.  The tool starts with its tip on the right face,
x = W, at y = H - depth, and moves in -x in equal increments of cut_length / steps.
Material above the cut line inside the tool's start position (dilated by r_sh) is left
out.  Bottom and left faces are held by fixed fictitious layers one horizon deep.
Fibre angle t as in the machining literature: clockwise from the cutting direction,
fibre direction (-cos t, sin t): for 0 < t < 90 the fibres rise ahead of the tool to the
free surface, for 90 < t < 180 they dip beneath the machined surface.

Forces on the tool, N for the lamina's thickness: F_c along the cutting direction
(positive when the workpiece resists the tool's motion, i.e. pushes it in +x) and F_t
normal to it (positive when the workpiece pushes the tool up, +y).

Contact constants (decision, see docs/cutting.md): c_sh = contact_factor * c with c the
bond-based micromodulus 9 E1 / (pi h delta^3) of the lamina's fibre modulus (the stiffest
direction, so that no orientation lets the workpiece sink into the tool), r_sh =
contact_radius_factor * dx (the study's r_sh = dx).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..body import FIXED, MATERIAL, rectangle
from ..contact import ToolContact, ToolGeometry, bond_based_micromodulus, contact_totals
from ..laminate import InternalForce, fictitious_density
from ..material import Lamina
from ..simulation import Simulation
from ..solvers import AdaptiveDynamicRelaxation, VelocityVerlet
from .common import History, assemble


def cutting_phi(fiber_angle_deg: float) -> float:
    """Fibre-axis angle from +x (rad): direction (-cos t, sin t) = angle 180 - t."""
    return np.radians(180.0 - fiber_angle_deg)


@dataclass
class CuttingCase:
    """Inputs of an orthogonal cutting run; lengths in mm, angles in deg."""

    fiber_angle_deg: float = 0.0
    width: float = 8.0
    height: float = 8.0
    thickness: float = 1.0
    n: int = 300
    horizon_factor: float = 3.0
    tolerance_deg: float = 5.0
    depth: float = 0.2
    rake_deg: float = 25.0
    clearance_deg: float = 20.0
    edge_radius: float = 0.0
    cut_length: float = 3.0
    contact_factor: float = 0.1
    contact_radius_factor: float = 1.0
    friction: float = 0.0
    steady_from: float = 0.5
    damage_threshold: float = 0.3
    steps: int = 4000
    substeps: int = 1
    failure: bool = True
    surface_correction: bool = True
    bond_constants: str = "calibrated"
    solver: str = "adr"
    kernel_layout: str = "auto"  # InternalForce layout: auto, stencil, pairs, directed (same equations)
    material: object = field(default_factory=Lamina)

    @property
    def dx(self) -> float:
        return self.width / self.n

    @property
    def cut_line(self) -> float:
        return self.height - self.depth


class CuttingLoading:
    """Fixed layers, the moving tool and the observables of a cutting run."""

    def __init__(self, case: CuttingCase, body, tool: ToolContact):
        self.case, self.body, self.tool = case, body, tool
        self.free = np.zeros((body.n_points, 2), dtype=bool)
        self.free[body.region == MATERIAL] = True
        self.active = body.region == MATERIAL
        self.fixed = np.flatnonzero(body.region == FIXED)
        self.scratch = np.zeros((body.n_points, 2))
        self.V = body.volume
        # the tool advances every ``substeps`` solver steps, in equal increments; the
        # study moves it at every step (substeps = 1)
        self.increments = max(case.steps // case.substeps, 1)
        self.increment = case.cut_length / self.increments
        self.start_tip = np.array([case.width, case.cut_line])
        self.history = History(
            case.steps,
            ["step", "tool_travel_mm", "cutting_force_N", "thrust_force_N", "reaction_x_N", "reaction_y_N", "broken_bonds", "residual", "relaxed"],
        )
        self.out_dir = None
        self.frames: list[tuple[float, str]] = []
        self.frame_every = 0
        self.contact_sum = (0.0, 0.0)

    def travel_at(self, n: int) -> float:
        return self.increment * min(n // self.case.substeps + 1, self.increments)

    def prescribe(self, n: int, u: np.ndarray) -> None:
        self.tool.tip = self.start_tip - np.array([self.travel_at(n), 0.0])
        # mean tool velocity per pseudo-time step (enters only the friction direction)
        self.tool.velocity = np.array([-self.case.cut_length / self.case.steps, 0.0])

    def external(self, n, u, force) -> None:
        # the pseudo-velocity (needed for friction only) is that of the simulation's state
        f = self.tool.apply(self.body.x, u, self.sim.state.v, self.active, force, self.scratch)
        sx, sy, ss = contact_totals(f)
        self.contact_sum = (sx, sy)  # force density summed over the workpiece, N/mm^3
        # the contact forces are loads too: the residual is measured against them and
        # the fixture's reactions together
        self.sim.solver.extra_norm = float(np.sqrt(ss))

    def record(self, n, state, internal, solver) -> None:
        # force on the tool, N: minus the contact forces on the workpiece of this step
        f_tool = -np.asarray(self.contact_sum) * self.V
        react = -state.force[self.fixed].sum(axis=0) * self.V  # force the fixture exerts
        self.history.set(
            n,
            step=n,
            tool_travel_mm=self.travel_at(n),
            cutting_force_N=f_tool[0],
            thrust_force_N=f_tool[1],
            reaction_x_N=react[0],
            reaction_y_N=react[1],
            broken_bonds=internal.broken_bonds() // 2,
            residual=solver.residual if n > 0 else np.nan,
            relaxed=float((n + 1) % self.case.substeps == 0),
        )
        if self.out_dir is not None and self.frame_every and (n % self.frame_every == 0 or n == self.case.steps - 1):
            self.write_frame(n, state, internal)

    # -- outputs --------------------------------------------------------------------
    def attach_output(self, out: Path, cfg) -> None:
        self.out_dir = Path(out)
        frames = cfg.output.vtu_frames if cfg.output.vtu else 0
        self.frame_every = max(self.case.steps // frames, 1) if frames else 0

    def write_frame(self, n, state, internal) -> None:
        from ..output import write_pvd, write_vtu

        m = self.active
        dmg = internal.damage()
        name = f"series/frame_{n:06d}.vtu"
        write_vtu(
            self.out_dir / name,
            self.body.x[m] + state.u[m],
            {"displacement": state.u[m], "damage": dmg[m], "reference": self.body.x[m]},
        )
        tool = f"series/tool_{n:06d}.vtu"
        write_vtu(self.out_dir / tool, self.tool.world_points(), {})
        self.frames = [f for f in self.frames if f[0] != n] + [(float(n), name, 0), (float(n), tool, 1)]
        write_pvd(self.out_dir / "series.pvd", sorted(self.frames))

    def sync(self, n, u) -> None:
        if n > 0:
            self.prescribe(n - 1, u)
        if self.out_dir is not None and (self.out_dir / "series").exists():
            self.frames = sorted(
                (float(p.stem.split("_")[1]), f"series/{p.name}", 0 if p.name.startswith("frame") else 1)
                for p in (self.out_dir / "series").glob("*_*.vtu")
                if int(p.stem.split("_")[1]) < n
            )

    def steady_window(self, hist) -> np.ndarray:
        """Steps whose tool travel is past steady_from * cut_length (docs/cutting.md); with
        substeps > 1 only the last, relaxed step of each tool increment counts."""
        win = hist["tool_travel_mm"] >= self.case.steady_from * self.case.cut_length
        if self.case.substeps > 1:
            win &= hist["relaxed"] > 0
        return win

    @staticmethod
    def imbalance(hist, win) -> float | None:
        if not win.any():
            return None
        F = np.array([hist["cutting_force_N"][win].mean(), hist["thrust_force_N"][win].mean()])
        R = np.array([hist["reaction_x_N"][win].mean(), hist["reaction_y_N"][win].mean()])
        return float(np.linalg.norm(F - R) / max(np.linalg.norm(F), 1e-300))

    def damage_depth(self, fields, travel: float) -> float:
        """Depth below the machined surface y = H - depth of the deepest point with damage
        >= threshold, among points under the tool path (reference x in [W - travel, W])."""
        y_m = self.case.cut_line
        sel = (fields["y"] < y_m) & (fields["x"] >= self.case.width - travel) & (fields["damage"] >= self.case.damage_threshold)
        return float(y_m - fields["y"][sel].min()) if sel.any() else 0.0

    def points_inside_tool(self, u) -> int:
        m = self.active
        p = self.body.x[m] + u[m] - self.tool.tip
        d = self.tool.geometry.distance_outside(p)
        # only the part of the tool that exists (its layers' extent), with a small margin
        lo, hi = self.tool.local.min(axis=0), self.tool.local.max(axis=0)
        within = (p[:, 0] >= lo[0]) & (p[:, 0] <= hi[0]) & (p[:, 1] >= lo[1]) & (p[:, 1] <= hi[1])
        return int(np.count_nonzero((d <= 0.0) & within))

    def summary(self, sim, hist, fields) -> dict:
        win = self.steady_window(hist)
        travel = float(hist["tool_travel_mm"][-1]) if len(hist["tool_travel_mm"]) else 0.0
        mean = lambda k: float(np.mean(hist[k][win])) if win.any() else None  # noqa: E731
        chip = (fields["y"] > self.case.cut_line) & (fields["x"] >= self.case.width - travel)
        return {
            "tool_travel_mm": travel,
            "mean_cutting_force_N": mean("cutting_force_N"),
            "mean_thrust_force_N": mean("thrust_force_N"),
            "std_cutting_force_N": float(np.std(hist["cutting_force_N"][win])) if win.any() else None,
            "mean_reaction_x_N": mean("reaction_x_N"),
            "mean_reaction_y_N": mean("reaction_y_N"),
            # |mean tool force - mean fixture reaction| / |mean tool force| over the window:
            # 0 in equilibrium; the study's substeps = 1 leaves part of the load to the ADR
            # pseudo-dynamics (docs/cutting.md)
            "equilibrium_imbalance": self.imbalance(hist, win),
            "steady_window_mm": [self.case.steady_from * self.case.cut_length, self.case.cut_length],
            "damage_depth_mm": self.damage_depth(fields, travel),
            "damage_threshold": self.case.damage_threshold,
            "depth_of_cut_mm": self.case.depth,
            "chip_points": int(np.count_nonzero(chip)),
            "chip_points_detached": int(np.count_nonzero(chip & (fields["damage"] >= 0.5))),
            "points_inside_tool": self.points_inside_tool(sim.state.u),
            "tool_points": int(len(self.tool.local)),
            "contact_c_sh_N_per_mm6": float(self.tool.c_sh),
            "contact_r_sh_mm": float(self.tool.r_sh),
        }

    def figures(self, out, res) -> list:
        from ..plots import cutting_figures

        return cutting_figures(out, res, self)


def build_cutting(case: CuttingCase) -> Simulation:
    mat = case.material
    dx = case.dx
    n_y = int(round(case.height / dx))
    horizon = case.horizon_factor * dx
    body = rectangle(case.width, case.height, case.n, n_y, case.thickness, horizon, {"bottom": FIXED, "left": FIXED})
    E_contact = getattr(mat, "E1", getattr(mat, "E", None))
    c = bond_based_micromodulus(E_contact, case.thickness, horizon)
    r_sh = case.contact_radius_factor * dx
    geom = ToolGeometry(case.rake_deg, case.clearance_deg, case.edge_radius)
    tool = ToolContact(
        geom, dx, case.thickness, r_sh, case.contact_factor * c,
        rake_length=case.depth + max(1.0, case.cut_length), clearance_length=1.0, mu=case.friction,
    )
    # leave out material above the cut line under the tool's start position (+ r_sh)
    start = np.array([case.width, case.cut_line])
    d = geom.distance_outside(body.x - start)
    body = body.subset(~((d < r_sh) & (body.x[:, 1] > case.cut_line) & body.is_material))
    phi = cutting_phi(case.fiber_angle_deg)
    fam, system = assemble(mat, body, case.horizon_factor, phi, case.tolerance_deg, case.surface_correction, case.bond_constants)
    internal = InternalForce(system, failure=case.failure, layout=case.kernel_layout)
    lam = fictitious_density(system, extra=tool.stiffness_bound())
    solver = AdaptiveDynamicRelaxation(case.steps) if case.solver == "adr" else VelocityVerlet(case.steps, mat.density)
    loading = CuttingLoading(case, body, tool)
    sim = Simulation(system, internal, loading, solver, lam, runaway_limit=10.0 * max(case.width, case.height))
    loading.sim = sim
    sim.body, sim.family, sim.case, sim.phi = body, fam, case, phi
    return sim
