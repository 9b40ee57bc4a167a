"""Orthogonal cutting of a lamina by a rigid tool (docs/model.md, "The two scenarios").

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
bond-based micromodulus 9 E1 / (pi h delta_c^3) of the lamina's fibre modulus (the stiffest
direction, so that no orientation lets the workpiece sink into the tool), r_sh =
contact_radius_factor * dx (the study's r_sh = dx).  delta_c = 3 dx, the study's horizon on
this grid, whatever the run's horizon: the contact's reach follows the grid, so its constant
does too, and a point pressed on the tool sinks in by the same share of r_sh at any
horizon factor (docs/model.md decision 8; equal to the study's c at horizon_factor = 3).
``contact_micromodulus = "horizon"`` (set by the study preset) takes delta_c = delta, the study's.
"""
from __future__ import annotations

import numpy as np

from ..body import FIXED, MATERIAL, rectangle
from ..config import CuttingConfig
from ..contact import TOOL_FACES, ToolContact, ToolGeometry, bond_based_micromodulus
from ..increments import Increments, increment_ends
from ..frames import cutting_phi
from ..forces import BondForce, ContactForce
from ..laminate import fictitious_density
from ..layouts import InternalForce
from ..failure import make_law
from ..bending import FibreBending
from ..failure.kink import FibreKink
from ..self_contact import SelfContact
from ..output import point_fields, vtu_point_data
from ..simulation import Loading, Simulation
from ..stats import window_stats
from ..solvers import AdaptiveDynamicRelaxation, VelocityVerlet
from .stacking import assemble_stack, laminate_summary

#: the most |mean tool force - mean fixture reaction| / |mean tool force| of forces that
#: count as equilibrium forces (issue 10's criterion for the predictive mode)
EQUILIBRIUM_IMBALANCE_MAX = 0.05


def damage_depth(x, y, damage, cut_line: float, x_from: float, x_to: float, threshold: float) -> float:
    """Depth below the cut line (mm) of the deepest point with damage >= threshold among
    the points below it whose reference x lies in [x_from, x_to]; 0 where there is none.
    ``x``, ``y``: reference positions, mm."""
    sel = (y < cut_line) & (x >= x_from) & (x <= x_to) & (damage >= threshold)
    return float(cut_line - y[sel].min()) if sel.any() else 0.0


def cut_layer_depth(y, height: float, cut_line: float, dx: float) -> float:
    """The thickness of the cut layer the grid holds, mm: the rows of points whose
    reference height ``y`` lies above the cut line, each standing for a dx-thick slab
    (cell centres), from the lowest of them to the top face.  It differs from the depth of
    cut by up to dx/2: at n = 100 (dx = 0.08 mm) a depth of 0.2 mm holds three rows, 0.24
    mm (docs/cutting.md, "The cut layer the grid holds")."""
    above = y[y > cut_line]
    return float(height - (above.min() - 0.5 * dx)) if above.size else 0.0


class CuttingLoading(Loading):
    """Fixed layers, the moving tool and the observables of a cutting run.  ``contact`` is
    the tool's force term, whose total is the tool force of every step."""

    columns = ["step", "tool_travel_mm", "cutting_force_N", "thrust_force_N", "reaction_x_N", "reaction_y_N", "broken_bonds", "residual", "relaxed"]
    #: the tool force split over the parts of its surface (contact.face_of), on the last
    #: row of each increment of a relaxed cut (empty on the others, and with the study's loading,
    #: where every step is a sample and the split would cost a pass over the points each)
    face_columns = [f"{f}_{k}" for f in TOOL_FACES for k in ("cutting_force_N", "thrust_force_N")]
    columns = columns + face_columns

    def __init__(self, case: CuttingConfig, body, tool: ToolContact, contact: ContactForce, interlayer=None):
        self.case, self.body, self.tool, self.contact = case, body, tool, contact
        self.interlayer = interlayer  # a laminate's interlayer term: its delamination goes into the frames
        self.free = np.zeros((body.n_points, 2), dtype=bool)
        self.free[body.region == MATERIAL] = True
        self.active = body.region == MATERIAL
        self.fixed = np.flatnonzero(body.region == FIXED)
        self.volumes = body.point_volumes
        self.n_plies = body.n_plies
        if self.n_plies > 1:  # a laminate: each ply's share of the tool force is a column too
            self.columns = self.columns + [f"ply{p}_{k}" for p in range(self.n_plies) for k in ("cutting_force_N", "thrust_force_N")]
        # the tool advances in equal increments of at most ``substeps`` solver steps, each
        # relaxed to relax_tolerance and relax_balance (increments.py); the study moves it at every step
        # (substeps = 1)
        self.increments = max(case.steps // case.substeps, 1)
        self.increment = case.cut_length / self.increments
        self.inc = Increments(self.increments, case.substeps, case.relax_tolerance, self.free, case.relax_balance)
        # the apex of the sharp wedge; an edge radius lifts the tool's lowest point above it,
        # so the apex goes that much below the cut line (ToolGeometry.lift)
        self.start_tip = tool_start(case, tool.geometry)
        # the work the tool has done on the workpiece, N mm: with relaxed increments it moves
        # only between them, the points held, so that work is the contact potential its
        # moves added (``prescribe``); NaN where unknown (a checkpoint without it)
        self.increment_work = 0.0

    @property
    def finished(self) -> bool:
        return self.inc.finished

    def travel(self) -> float:
        """Tool travel of the current increment, mm."""
        return self.increment * (self.inc.k + 1)

    def _place_tool(self) -> None:
        self.tool.tip = self.start_tip - np.array([self.travel(), 0.0])

    def prescribe(self, n: int, u: np.ndarray) -> None:
        self.inc.begin(n)
        before = self.start_tip - np.array([self.increment * self.inc.k, 0.0])  # the tip as the increment began
        moved = n == 0 or not np.array_equal(self.tool.tip, self.start_tip - np.array([self.travel(), 0.0]))
        # a move's work: the contact potential it adds with the points held (contact.
        # contact_energy; the tool comes to its first place from out of range)
        audit = moved and self.case.substeps > 1
        held = self.tool.energy(self.contact.x, u, self.contact.active, self.volumes, tip=before) if audit and n > 0 else 0.0
        self._place_tool()
        if audit:
            self.increment_work += self.tool.energy(self.contact.x, u, self.contact.active, self.volumes) - held
        if self.tool.mu > 0 and self.case.substeps > 1 and moved:
            # friction takes the sliding of the increment from here (contact.py)
            self.tool.begin_increment(u, before)
        # mean tool velocity per pseudo-time step (the friction direction of the study's schedule)
        self.tool.velocity = np.array([-self.case.cut_length / self.case.steps, 0.0])

    def measure(self, n, state, internal, solver) -> dict:
        # force on the tool, N: minus the contact forces on the workpiece of this step
        body = self.body
        if self.n_plies == 1:
            f_tool = -np.asarray(self.contact.total) * body.volume
            plies = {}
        else:
            per = body.n_points // self.n_plies
            f_ply = [-body.total(self.contact.scratch, slice(p * per, (p + 1) * per)) for p in range(self.n_plies)]
            f_tool = np.sum(f_ply, axis=0)
            plies = {f"ply{p}_{k}": f[i] for p, f in enumerate(f_ply) for i, k in enumerate(("cutting_force_N", "thrust_force_N"))}
        react = -body.total(state.force, self.fixed)  # force the fixture exerts
        F = float(np.hypot(f_tool[0], f_tool[1]))
        # the state's net load on the body, tool against fixture (None without a tool load)
        imb = float(np.hypot(f_tool[0] - react[0], f_tool[1] - react[1])) / F if F > 0 else None
        relaxed, _ = self.inc.relaxed(state.force, self.contact.load_norm, imb)
        faces = {}
        if relaxed and self.case.substeps > 1:  # an increment's last state (a sample): where on the tool its force acts
            split = self.tool.face_forces(self.contact.x, state.u, self.contact.scratch, self.volumes)
            faces = {c: split.flat[i] for i, c in enumerate(self.face_columns)}
        return dict(
            **plies,
            **faces,
            step=n,
            tool_travel_mm=self.travel(),
            cutting_force_N=f_tool[0],
            thrust_force_N=f_tool[1],
            reaction_x_N=react[0],
            reaction_y_N=react[1],
            broken_bonds=internal.broken_bonds() // 2,
            residual=solver.residual if n > 0 else np.nan,
            relaxed=float(relaxed),
        )

    def frame(self, state, internal) -> list:
        if self.n_plies > 1:  # a laminate: the thickness-mean motion, every ply's fields
            between = self.interlayer.damage() if self.interlayer is not None else None
            f = point_fields(self.body, state.u, internal.damage(), between)
            ref = np.column_stack([f["x"], f["y"]])
            data = vtu_point_data(f)
            data["reference"] = ref
            return [("frame", ref + data["displacement"], data), self._tool_part()]
        m = self.active
        dmg = internal.damage()
        return [
            ("frame", self.body.x[m] + state.u[m], {"displacement": state.u[m], "damage": dmg[m], "reference": self.body.x[m]}),
            self._tool_part(),
        ]

    def _tool_part(self) -> tuple:
        """The tool's frame part: its contact points (first, as before), then the vertices
        of its section as one polygon, which ParaView draws filled."""
        pts, outline = self.tool.world_points(), self.tool.world_outline()
        return ("tool", np.vstack([pts, outline]), {}, len(pts) + np.arange(len(outline)))

    def sync(self, n, u) -> None:
        if n > 0:
            if not self.inc.adaptive:
                self.inc.begin(n - 1)  # the fixed schedule is a function of the step alone
            self._place_tool()

    def increment_table(self, hist) -> dict | None:
        """increments.csv: one row per tool increment of a cut with ``substeps`` > 1, its
        last state (the relaxed state, or where the step cap ended it): the forces the
        statistics are made of, without the per-step rows of history.csv (800 000 of
        them at n = 300). None with the study's loading (every step is a sample)."""
        if self.case.substeps <= 1:
            return None
        ends = increment_ends(hist, self.case.substeps, self.inc.adaptive)
        r = ends["row"]
        win = self.steady_window(hist)[r]
        cols = ["step", "tool_travel_mm", "cutting_force_N", "thrust_force_N", "reaction_x_N", "reaction_y_N", "broken_bonds", "residual"]
        cols += [c for c in self.columns if c.startswith("ply")]  # a laminate's forces per ply
        cols += self.face_columns
        return {"increment": np.arange(1, len(r) + 1), **{k: np.asarray(hist[k])[r] for k in cols},
                "steps_used": ends["steps_used"], "capped": ends["capped"].astype(np.int64), "steady_window": win.astype(np.int64)}

    def pose(self, hist) -> None:
        travel = float(hist["tool_travel_mm"][-1]) if len(hist["tool_travel_mm"]) else self.travel()
        self.tool.tip = self.start_tip - np.array([travel, 0.0])

    def progress(self) -> tuple[int, int] | None:
        return (self.inc.done(), self.inc.count) if self.inc.adaptive else None

    def checkpoint_state(self) -> dict:
        return {**self.inc.state(), "increment_work": self.increment_work}

    def restore_state(self, d: dict) -> None:
        self.inc.restore(d)
        self.increment_work = float(d["increment_work"]) if "increment_work" in d else float("nan")

    def samples(self, hist) -> np.ndarray:
        """The steps the statistics are made of: with substeps > 1 the last, relaxed step of
        each tool increment; with the study's loading (the tool moved at every step) all."""
        if self.case.substeps > 1:
            return hist["relaxed"] > 0
        return np.ones(len(hist["tool_travel_mm"]), dtype=bool)

    def steady_window(self, hist) -> np.ndarray:
        """The samples whose tool travel is past steady_from * cut_length (docs/cutting.md)."""
        return (hist["tool_travel_mm"] >= self.case.steady_from * self.case.cut_length) & self.samples(hist)

    @staticmethod
    def imbalance(hist, win) -> float | None:
        if not win.any():
            return None
        F = np.array([hist["cutting_force_N"][win].mean(), hist["thrust_force_N"][win].mean()])
        R = np.array([hist["reaction_x_N"][win].mean(), hist["reaction_y_N"][win].mean()])
        return float(np.linalg.norm(F - R) / max(np.linalg.norm(F), 1e-300))

    def damage_depth(self, fields, travel: float, damage: np.ndarray | None = None, passed_from: float = 0.0) -> float:
        """Depth below the machined surface y = H - depth of the deepest point with damage
        >= threshold, among points under the tool path (reference x in [W - travel, W];
        with ``passed_from`` > 0, only those the tool passed after that travel, x in
        [W - travel, W - passed_from]); ``damage``: another damage field on the same points
        (a ply's, an interface's), else the fields' (a laminate's: the largest over its
        plies)."""
        if damage is None:
            damage = fields["damage"] if np.ndim(fields["damage"]) == 1 else fields["damage"].max(axis=0)
        return damage_depth(fields["x"], fields["y"], damage, self.case.cut_line, self.case.width - travel,
                            self.case.width - passed_from, self.case.damage_threshold)

    def steady_damage_depth(self, fields, travel: float) -> float | None:
        """The damage depth under the material the tool passed in the steady window (tool
        travel from steady_from * cut_length on), so that the tool's entry at the
        workpiece's free edge does not set it (docs/cutting.md, "Forces and results");
        None before the window."""
        start = self.case.steady_from * self.case.cut_length
        return self.damage_depth(fields, travel, passed_from=start) if travel > start else None

    def laminate_summary(self, sim, hist, win, fields, travel) -> dict:
        """A laminate's entries: each ply's mean tool force and damage depth, each
        interface's largest delamination and the depth of delamination below the
        machined surface."""
        if self.n_plies == 1:
            return {}
        out = laminate_summary(sim)
        mean = lambda k: float(np.mean(hist[k][win])) if win.any() else None  # noqa: E731
        out["ply_cutting_force_N"] = [mean(f"ply{p}_cutting_force_N") for p in range(self.n_plies)]
        out["ply_thrust_force_N"] = [mean(f"ply{p}_thrust_force_N") for p in range(self.n_plies)]
        out["ply_damage_depth_mm"] = [self.damage_depth(fields, travel, d) for d in fields["damage"]]
        if "interface_damage" in fields:
            out["interface_delamination_depth_mm"] = [self.damage_depth(fields, travel, d) for d in fields["interface_damage"]]
            out["delamination_depth_mm"] = max(out["interface_delamination_depth_mm"], default=0.0)
        return out

    def points_inside_tool(self, u) -> int:
        m = self.active
        p = self.body.x[m] + u[m] - self.tool.tip
        d = self.tool.geometry.distance_outside(p)
        # only the part of the tool that exists (its layers' extent), with a small margin
        lo, hi = self.tool.local.min(axis=0), self.tool.local.max(axis=0)
        within = (p[:, 0] >= lo[0]) & (p[:, 0] <= hi[0]) & (p[:, 1] >= lo[1]) & (p[:, 1] <= hi[1])
        return int(np.count_nonzero((d <= 0.0) & within))

    def equilibrium_met(self, imbalance: float | None) -> bool | None:
        """Relaxed increments: whether the steady window's ``imbalance`` is within
        EQUILIBRIUM_IMBALANCE_MAX, the promise of the predictive mode (docs/cutting.md,
        "Relaxed increments"); a run whose increments hit the step cap breaks it.  None
        where there is no claim to test: the study's loading, or no steady window yet."""
        if self.case.substeps <= 1 or imbalance is None:
            return None
        return bool(imbalance <= EQUILIBRIUM_IMBALANCE_MAX)

    def summary(self, sim, hist, fields) -> dict:
        win = self.steady_window(hist)
        travel = float(hist["tool_travel_mm"][-1]) if len(hist["tool_travel_mm"]) else 0.0
        mean = lambda k: float(np.mean(hist[k][win])) if win.any() else None  # noqa: E731
        fc, ft = window_stats(hist["cutting_force_N"][win]), window_stats(hist["thrust_force_N"][win])
        chip = (fields["y"] > self.case.cut_line) & (fields["x"] >= self.case.width - travel)
        dmg = fields["damage"] if np.ndim(fields["damage"]) == 1 else fields["damage"].max(axis=0)
        imbalance = self.imbalance(hist, win)
        return {
            "tool_travel_mm": travel,
            "mean_cutting_force_N": mean("cutting_force_N"),
            "mean_thrust_force_N": mean("thrust_force_N"),
            "std_cutting_force_N": fc["std"],
            # the spread of the steady-window samples and the 95 % half-width of their mean
            # (batch means, stats.py): the uncertainty of the reported forces
            "cutting_force_std_N": fc["std"],
            "cutting_force_ci95_N": fc["ci95"],
            "thrust_force_std_N": ft["std"],
            "thrust_force_ci95_N": ft["ci95"],
            "steady_samples": int(np.count_nonzero(win)),
            "failure_law": sim.internal.law.describe() if sim.internal.law is not None else None,
            "tool_increments": int(self.increments),
            "relaxed_increments": int(np.nansum(hist["relaxed"])),
            # of those, the increments that met relax_tolerance and relax_balance (the rest hit the step cap)
            "converged_increments": int(self.inc.converged),
            "mean_reaction_x_N": mean("reaction_x_N"),
            "mean_reaction_y_N": mean("reaction_y_N"),
            # |mean tool force - mean fixture reaction| / |mean tool force| over the window:
            # 0 in equilibrium; the study's substeps = 1 leaves part of the load to the ADR
            # pseudo-dynamics (docs/cutting.md)
            "equilibrium_imbalance": imbalance,
            # whether the forces are equilibrium forces (imbalance <= EQUILIBRIUM_IMBALANCE_MAX);
            # None for the study's loading (substeps = 1), which is not meant to be
            "equilibrium_met": self.equilibrium_met(imbalance),
            "steady_window_mm": [self.case.steady_from * self.case.cut_length, self.case.cut_length],
            "damage_depth_mm": self.damage_depth(fields, travel),
            # the same under the material cut in the steady window only: the entry transient left out
            "steady_damage_depth_mm": self.steady_damage_depth(fields, travel),
            "damage_threshold": self.case.damage_threshold,
            "depth_of_cut_mm": self.case.depth,
            # where the tool's lowest point runs (config.cut_line_placement) and the rows above
            # it, as slabs of dx: what the grid cuts (within dx/2 of the depth)
            "cut_line_mm": self.case.cut_line,
            "cut_layer_depth_mm": cut_layer_depth(self.body.x[self.active, 1], self.case.height, self.case.cut_line, self.body.dx),
            "chip_points": int(np.count_nonzero(chip)),
            "chip_points_detached": int(np.count_nonzero(chip & (dmg >= 0.5))),
            "points_inside_tool": self.points_inside_tool(sim.state.u),
            "tool_points": int(len(self.tool.local)),
            "contact_c_sh_N_per_mm6": float(self.tool.c_sh),
            "contact_r_sh_mm": float(self.tool.r_sh),
            "tool_faces": self.face_summary(hist, win),
            **self.energy_summary(sim, hist),
            **({"self_contact": t.describe() for t in sim.terms if t.name == "self_contact"}),
            **self.laminate_summary(sim, hist, win, fields, travel),
        }

    def face_summary(self, hist, win) -> dict | None:
        """The steady window's mean tool force on each part of the tool's surface
        (contact.face_of), N: {face: {"cutting_force_N", "thrust_force_N"}}, the three
        adding up to the mean tool force.  None without a window, with the study's loading
        (no split recorded), or where part of the window has none (a run resumed from a
        checkpoint written before the split was recorded)."""
        if not win.any() or any(np.isnan(hist[c][win]).any() for c in self.face_columns):
            return None
        return {f: {k: float(np.mean(hist[f"{f}_{k}"][win])) for k in ("cutting_force_N", "thrust_force_N")} for f in TOOL_FACES}

    def tool_work(self, hist) -> float:
        """The work of the reported cutting force over the tool's travel, N mm: the
        trapezoid rule over the samples the statistics are made of (``samples``), from
        (0, 0): the work of the forces reported, i.e. the mean cutting force times the
        travel where the force is steady."""
        s = self.samples(hist)
        t = np.concatenate([[0.0], np.asarray(hist["tool_travel_mm"], dtype=float)[s]])
        f = np.concatenate([[0.0], np.asarray(hist["cutting_force_N"], dtype=float)[s]])
        return float(np.trapezoid(f, t))

    def energy_summary(self, sim, hist) -> dict:
        """The energy audit of the cut (docs/cutting.md, "Energy of a cut"): the tool's work
        (``tool_work``) and the energy the failure law dissipated, in all and in the fibre
        and matrix bonds apart, N mm (the dissipated ones None for the study's law, which
        keeps no record). The work is not a bound of the dissipation: where a crack runs
        unstably within an increment, the energy it releases is not in the relaxed
        states' forces. The work of the tool's moves (``increment_work``, relaxed
        increments only) is: it is all the energy the workpiece took in."""
        work = self.increment_work if self.case.substeps > 1 and np.isfinite(self.increment_work) else None
        return {
            "tool_work_Nmm": self.tool_work(hist),
            "tool_increment_work_Nmm": work,
            **sim.dissipation_summary(),
        }


CONTACT_HORIZON_FACTOR = 3.0  # delta_c / dx of the contact constant (the study's horizon factor)


def tool_start(cfg: CuttingConfig, geom: ToolGeometry) -> np.ndarray:
    """Where the sharp wedge's apex starts, mm: on the right face, as far below the cut
    line as the edge radius lifts the tool's lowest point above the apex, so that the
    tool's lowest point runs on the cut line (the cut line itself for a sharp tool)."""
    return np.array([cfg.width, cfg.cut_line - geom.lift])


def build_tool(cfg: CuttingConfig, mat=None) -> ToolContact:
    """The run's rigid tool and its contact constants (module docstring), at the origin."""
    mat = cfg.material.build() if mat is None else mat
    dx = cfg.dx
    E_contact = mat.E1 if mat.anisotropic else mat.E
    c = bond_based_micromodulus(E_contact, cfg.thickness, CONTACT_HORIZON_FACTOR * dx if cfg.contact_micromodulus == "grid" else cfg.horizon_factor * dx)
    geom = ToolGeometry(cfg.rake_deg, cfg.clearance_deg, cfg.edge_radius)
    return ToolContact(
        geom, dx, cfg.thickness, cfg.contact_radius_factor * dx, cfg.contact_factor * c,
        rake_length=cfg.depth + max(1.0, cfg.cut_length), clearance_length=1.0, mu=cfg.friction,
    )


def workpiece(cfg: CuttingConfig):
    """The workpiece's points before the tool's start is cut out: the width x height
    rectangle on cell centres, held by fixed layers at its bottom and left faces."""
    n_y = int(round(cfg.height / cfg.dx))
    return rectangle(cfg.width, cfg.height, cfg.n, n_y, cfg.thickness, cfg.horizon_factor * cfg.dx, {"bottom": FIXED, "left": FIXED})


def build_cutting(cfg: CuttingConfig) -> Simulation:
    mat = cfg.material.build()
    dx = cfg.dx
    body = workpiece(cfg)
    tool = build_tool(cfg, mat)
    geom, r_sh = tool.geometry, tool.r_sh
    # leave out material above the cut line under the tool's start position (+ r_sh)
    start = tool_start(cfg, geom)
    d = geom.distance_outside(body.x - start)
    body = body.subset(~((d < r_sh) & (body.x[:, 1] > cfg.cut_line) & body.is_material))
    model, interlayer = assemble_stack(cfg, body, cutting_phi, mat)
    law = make_law(cfg.failure_law, mat, model.system, model.family, model.phi, model.body.ply) if cfg.failure else None
    kink = FibreKink(model.system, model.body.region, model.phi, mat, model.body.dx, model.body.n_plies, cfg.kink_scale) if cfg.fibre_kink and cfg.failure else None
    internal = InternalForce(model.system, failure=cfg.failure, layout=cfg.kernel_layout, law=law, kink=kink)
    extra = tool.stiffness_bound()
    self_contact = None
    if cfg.self_contact:
        self_contact = SelfContact(model.body.x, dx, tool.c_sh, model.system.point_volume, model.body.n_plies)
        extra = extra + self_contact.stiffness_bound()
    if interlayer is not None:
        extra = extra + interlayer.stiffness_bound()
    bending = FibreBending(kink, mat) if kink is not None and cfg.fibre_bending else None
    if bending is not None:
        extra = extra + bending.stiffness_bound()
    lam = fictitious_density(model.system, extra=extra)
    # relaxed increments damp the motion of the increment (the velocity Rayleigh quotient,
    # solvers/adr.py); the fixed schedules (the study's included) keep Kilic & Madenci's
    rayleigh = "velocity" if cfg.relax_tolerance > 0 else "displacement"
    solver = AdaptiveDynamicRelaxation(cfg.steps, rayleigh) if cfg.solver == "adr" else VelocityVerlet(cfg.steps, mat.density)
    contact = ContactForce(tool, model.body.x, model.body.region == MATERIAL)
    loading = CuttingLoading(cfg, model.body, tool, contact, interlayer)
    terms = [BondForce(internal), contact] + ([interlayer] if interlayer is not None else []) + ([self_contact] if self_contact is not None else []) + ([bending] if bending is not None else [])
    return Simulation(
        model.body, model.family, model.system, internal, terms, loading, solver, lam, model.phi, cfg,
        runaway_limit=10.0 * max(cfg.width, cfg.height), interlayer=interlayer,
    )
