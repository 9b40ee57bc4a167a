"""The validated input schema: a config file (TOML) and the CLI are two faces of it.

Every setting is checked before any work starts (types, ranges in the units stated in
each field's description, geometry that fits); ``format_errors`` turns a failure into
one line per field that names it and the allowed range.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Annotated, ClassVar, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, field_validator, model_serializer, model_validator

from .body import layer_count
from .layup import parse_layup, ply_thicknesses
from .material import Isotropic, Lamina


def _flag(name: str) -> dict:
    """The CLI flag of a field whose flag is not its name with dashes (``cli`` reads it)."""
    return {"json_schema_extra": {"flag": name}}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class LaminaConfig(_Strict):
    """UD lamina, moduli and strengths in MPa (T300/epoxy defaults), density t/mm^3."""

    kind: Literal["lamina"] = Field("lamina", description="material model", **_flag("material"))
    E1: float = Field(133_000.0, gt=0, le=1e7, description="fibre-direction modulus, MPa")
    E2: float = Field(8_000.0, gt=0, le=1e7, description="transverse modulus, MPa")
    G12: float = Field(3_700.0, gt=0, le=1e7, description="in-plane shear modulus, MPa")
    nu12: float = Field(0.33, gt=0, lt=1, description="major Poisson's ratio")
    Xt: float = Field(1_900.0, gt=0, le=1e6, description="fibre tensile strength, MPa")
    Xc: float = Field(1_300.0, gt=0, le=1e6, description="fibre compressive strength, MPa")
    Yt: float = Field(41.0, gt=0, le=1e6, description="transverse tensile strength, MPa")
    Yc: float = Field(170.0, gt=0, le=1e6, description="transverse compressive strength, MPa")
    G_ft: float = Field(91.6, gt=0, le=1e6, description="fracture energy, fibre tension, N/mm")
    G_fc: float = Field(79.9, gt=0, le=1e6, description="fracture energy, fibre compression, N/mm")
    G_mt: float = Field(0.21, gt=0, le=1e6, description="fracture energy, matrix tension (mode I), N/mm")
    G_mc: float = Field(0.8, gt=0, le=1e6, description="fracture energy, matrix compression and shear (mode II), N/mm")
    G13: float = Field(3_700.0, gt=0, le=1e7, description="interlaminar (transverse) shear modulus, MPa (laminates)")
    S_il: float = Field(80.0, gt=0, le=1e6, description="interlaminar shear strength, MPa (laminates)")
    G_IIc: float = Field(1.45, gt=0, le=1e6, description="interlaminar fracture energy, mode II (delamination), N/mm")
    density: float = Field(1.6e-9, gt=0, le=1e-6, description="t/mm^3")
    fibre_diameter: float = Field(0.007, gt=0, le=1.0, description="fibre diameter, mm (T300: 7 um; the fibre-scale kink and fibre_bending)")

    @model_validator(mode="after")
    def _positive_definite(self):
        nu21 = self.nu12 * self.E2 / self.E1
        if self.nu12 * nu21 >= 1:
            raise ValueError(f"nu12: {self.nu12} with E2/E1 = {self.E2 / self.E1:g} gives nu12*nu21 >= 1 (stiffness not positive definite)")
        return self

    def build(self):
        return Lamina(**self.model_dump(exclude={"kind"}))


class IsotropicConfig(_Strict):
    """Isotropic plane-stress material (the limit bF = bT = 0 of the laminate model)."""

    kind: Literal["isotropic"] = Field("isotropic", description="material model", **_flag("material"))
    E: float = Field(70_000.0, gt=0, le=1e7, description="Young's modulus, MPa")
    nu: float = Field(0.25, gt=-1, lt=1, description="Poisson's ratio (plane stress: -1 < nu < 1)")
    critical_stretch_tension: float = Field(1e-2, gt=0, le=10, description="critical bond stretch")
    fracture_energy: float = Field(10.0, gt=0, le=1e6, description="fracture energy (mode I), N/mm")
    density: float = Field(2.7e-9, gt=0, le=1e-6, description="t/mm^3")

    def build(self):
        return Isotropic(**self.model_dump(exclude={"kind"}))


Material = Annotated[Union[LaminaConfig, IsotropicConfig], Field(discriminator="kind")]


def material_config(material) -> "LaminaConfig | IsotropicConfig":
    """The validated config of a material object (``material.Lamina`` or ``Isotropic``),
    so that an API user holding one can put it into a run config."""
    cls = LaminaConfig if material.anisotropic else IsotropicConfig
    return cls(**dataclasses.asdict(material))


class OutputConfig(_Strict):
    vtu: bool = Field(True, description="write fields.vtu (and the cutting VTU series)")
    plots: bool = Field(True, description="draw the PNG figures")
    vtu_frames: int = Field(20, ge=0, le=10_000, description="frames of the VTU series (cutting)")
    checkpoint_every: int = Field(0, ge=0, le=10_000_000, description="steps between checkpoints, 0 = none")
    progress: bool = Field(True, description="progress bar")


def _material_kind(v):
    """Tag of a material table: ``kind``, "lamina" where the table leaves it out."""
    if isinstance(v, dict):
        return v.get("kind", "lamina")
    return getattr(v, "kind", None)


_MaterialOrLamina = Annotated[
    Union[Annotated[LaminaConfig, Tag("lamina")], Annotated[IsotropicConfig, Tag("isotropic")]],
    Discriminator(_material_kind),
]


#: what ``preset = "study"`` sets (the study's whole method), per scenario; settings given
#: explicitly override it (docs/cutting.md, "Presets")
STUDY_PRESET = {
    "tension": {"failure_law": "study", "bond_constants": "study"},
    "cutting": {"failure_law": "study", "bond_constants": "study", "substeps": 1, "relax_tolerance": 0.0, "steps": 4000,
                "contact_micromodulus": "horizon", "cut_line_placement": "at_depth"},
}


#: the horizon factors m = delta / dx a run may have
HORIZON_FACTOR_RANGE = (1.0, 8.0)


def _positive_numbers(*values) -> bool:
    """All values are finite numbers > 0 (not bools): what a before-validator needs before it
    derives a setting from them; otherwise it leaves the input to the fields' own validation,
    which names what is wrong."""
    return all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values)


class _Common(_Strict):
    @model_validator(mode="before")
    @classmethod
    def _horizon_in_mm(cls, data):
        """``horizon`` (mm) sets horizon_factor = horizon / dx on the run's grid (dx = width /
        the field ``GRID_COUNT`` names).
        The factor is rounded to 1e-9, so that a horizon that is a decimal number of grid
        spacings (0.24 mm at dx = 8/150 mm: 4.5) gives that number and not its round-off
        neighbour: the family reaches to (m + 1/2) dx, and a bond at exactly that lattice
        distance (at m = 4.5: |(3, 4)| = 5) would be in or out with the last bit."""
        if not isinstance(data, dict) or data.get("horizon") is None:
            return data
        h, width, count = data["horizon"], *(data.get(k, cls.model_fields[k].default) for k in ("width", cls.GRID_COUNT))
        if not _positive_numbers(h, width, count):
            return data  # the fields' own validation names what is wrong
        dx = width / count
        m = round(h / dx, 9)
        lo, hi = HORIZON_FACTOR_RANGE
        if not lo <= m <= hi:
            raise ValueError(f"horizon: {h:g} mm is {m:.4g} grid spacings (dx = {dx:.4g} mm); on this grid it must be in "
                             f"[{lo:g}, {hi:g}] dx = [{lo * dx:.4g}, {hi * dx:.4g}] mm")
        given = data.get("horizon_factor")
        if given is None:
            return {**data, "horizon_factor": m}
        if isinstance(given, bool) or not isinstance(given, (int, float)) or abs(given - m) > 1e-9 * m:
            raise ValueError(f"horizon: {h:g} mm sets horizon_factor = {m:g} on this grid (dx = {dx:.4g} mm); give either "
                             f"horizon or horizon_factor, got horizon_factor = {given!r}")
        return data  # both, and they agree (a run's config.json carries both): the given factor stays

    #: the field that counts the grid points along the width: dx = width / that count
    GRID_COUNT: ClassVar[str]

    @property
    def dx(self) -> float:
        """Grid spacing, mm."""
        return self.width / getattr(self, self.GRID_COUNT)

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        """Fill in the settings of a preset that the input does not give itself (the
        scenarios' derived defaults call this first, so a preset wins over them)."""
        if isinstance(data, dict) and data.get("preset") == "study":
            scenario = cls.model_fields["scenario"].default
            data = {**STUDY_PRESET.get(scenario, {}), **data}
        return data

    @model_validator(mode="before")
    @classmethod
    def _one_stacking(cls, data):
        """A layup and a single fibre angle are two answers to one question: refuse both."""
        if isinstance(data, dict) and data.get("layup") is not None and "fiber_angle_deg" in data:
            raise ValueError("layup: give either layup (a laminate) or fiber_angle_deg (one ply), not both")
        return data

    fiber_angle_deg: float = Field(0.0, ge=-360, le=360, description="fibre angle, deg (one ply)", **_flag("fiber-angle"))
    layup: str | None = Field(
        None, description="plies' fibre angles from the top, deg, e.g. 0/45/-45/90s (trailing s: mirrored; in TOML also "
        "a list of angles); each ply a layer of the in-plane grid, tied by interlayer bonds")
    thickness: float = Field(1.0, gt=0, le=1e3, description="lamina (or whole laminate) thickness h, mm")
    ply_thickness: list[float] | None = Field(
        None, description="thickness of each ply from the top, mm (default: thickness split equally); must add up to thickness")
    horizon_factor: float = Field(3.0, ge=HORIZON_FACTOR_RANGE[0], le=HORIZON_FACTOR_RANGE[1],
                                  description="horizon delta / grid spacing dx")
    horizon: float | None = Field(
        None, gt=0, le=1e3, description="horizon delta, mm: sets horizon_factor = delta / dx on the run's grid, so that a grid "
        "study can hold the horizon (not with a different horizon_factor; default: horizon_factor x dx)")
    tolerance_deg: float = Field(5.0, gt=0, lt=45, description="fibre/matrix bond angle tolerance, deg (< 45 so that no bond is both)",
                                 **_flag("tolerance"))
    surface_correction: bool = Field(True, description="surface correction of the bond constants")
    # the default is chosen by measurement (docs/anisotropy.md): calibrated constants meet
    # the FEM criteria at every fibre angle, the study's only on the grid axes
    bond_constants: Literal["study", "calibrated"] = Field(
        "calibrated", description="calibrated: laminate-theory stiffness at any angle; study: the study's formulation")
    solver: Literal["adr", "verlet"] = Field("adr", description="adaptive dynamic relaxation or explicit velocity Verlet")
    failure: bool = Field(True, description="bonds break (false: elastic run)")
    failure_law: Literal["cohesive", "study"] = Field(
        "cohesive", description="cohesive: linear softening with the material's fracture energy; study: brittle at the strength stretch")
    fibre_kink: bool = Field(
        False, description="a fibre bundle bent over its line past 2 min(Xt, Xc)/E1 (times l^2/dx^2) is severed there "
        "(docs/model.md decision 19; cohesive law; in a laminate, each ply on its own lines)")
    kink_scale: Literal["bundle", "fibre"] = Field(
        "bundle", description="the fibre kink's bending: bundle, the point's bundle as one beam (psi_c = 2 eps_c l^2/dx^2); "
        "fibre, each fibre of material.fibre_diameter on its own (psi_c = 2 eps_c l/d_f, a grid-independent curvature)")
    fibre_bending: bool = Field(
        False, description="the fibres' own bending stiffness along every fibre line, EI = E1 A d_f^2 / 16 "
        "(docs/model.md, 'Fibre bending'; needs fibre_kink)")
    preset: Literal["predictive", "study"] = Field(
        "predictive", description="study: the study's whole method (failure law and bond constants study; cutting: the tool moved "
        "every step, 4000 steps); explicit settings override it")
    # same equations in each layout (docs/performance.md); auto takes the fastest that applies
    kernel_layout: Literal["auto", "stencil", "pairs", "directed"] = Field("auto", description="bond-force kernel layout")
    material: _MaterialOrLamina = Field(default_factory=LaminaConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)

    @field_validator("layup", mode="before")
    @classmethod
    def _layup_text(cls, v):
        """A TOML list of angles becomes the layup text of the same plies ("0/45/-45/90");
        anything malformed is refused here, naming the field."""
        if v is None:
            return v
        if isinstance(v, (list, tuple)):
            v = "/".join(_num(a) if isinstance(a, (int, float)) and not isinstance(a, bool) else repr(a) for a in v)
        if not isinstance(v, str):
            raise ValueError(f"layup: expected text such as '0/45/-45/90s' or a list of angles in deg, got {v!r}")
        parse_layup(v)
        return v

    @model_validator(mode="after")
    def _stacking(self):
        if self.layup is not None:
            angles = parse_layup(self.layup)
            if self.material.kind != "lamina":
                raise ValueError("layup: a laminate needs the lamina material (its plies have fibre angles)")
        else:
            angles = [self.fiber_angle_deg]
        if self.ply_thickness is not None and self.layup is None:
            raise ValueError("ply_thickness: needs a layup (one ply takes thickness)")
        ply_thicknesses(self.thickness, len(angles), self.ply_thickness)
        if self.fibre_kink:
            if self.failure_law != "cohesive":
                raise ValueError("fibre_kink: needs failure_law = 'cohesive' (the study's brittle law keeps no bond damage to sever)")
            if self.material.kind != "lamina":
                raise ValueError("fibre_kink: needs the lamina material (an isotropic body has no fibres)")
        elif self.fibre_bending:
            raise ValueError("fibre_bending: needs fibre_kink = true (the kink is where a bent fibre line breaks)")
        elif self.kink_scale != "bundle":
            raise ValueError(f"kink_scale: {self.kink_scale!r} needs fibre_kink = true (without the kink it has no effect)")
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        """A laminate's dump leaves out the single-ply fibre angle it does not use, so that
        the dump (config.json, a sweep's task) reads back as the same config."""
        d = handler(self)
        if isinstance(d, dict) and self.layup is not None:
            d.pop("fiber_angle_deg", None)
        return d

    @property
    def plies_deg(self) -> list[float]:
        """Fibre angle of every ply from the top, deg (one entry for a single lamina)."""
        return parse_layup(self.layup) if self.layup is not None else [float(self.fiber_angle_deg)]

    @property
    def ply_thicknesses(self) -> list[float]:
        """Thickness of every ply from the top, mm."""
        return ply_thicknesses(self.thickness, len(self.plies_deg), self.ply_thickness)


class TensionConfig(_Common):
    """Open-hole tension (frame: x in [0, width], y in [0, length]; load along +y)."""

    scenario: Literal["tension"] = "tension"
    GRID_COUNT: ClassVar[str] = "nx"
    width: float = Field(50.0, gt=0, le=1e4, description="W, mm")
    length: float = Field(100.0, gt=0, le=1e4, description="L, mm")
    nx: int = Field(150, ge=4, le=4000, description="grid points along x")
    ny: int = Field(300, ge=4, le=4000, description="grid points along y")
    hole_diameter: float = Field(10.0, ge=0, le=1e4, description="mm, 0 = plain plate")
    grip_displacement: float = Field(0.1, gt=-1e3, le=1e3, description="top grip u_y, mm")
    grip: Literal["clamped", "sliding"] = Field("clamped", description="top grip: u_x held (clamped) or free (sliding)")
    increments: int | None = Field(None, ge=1, le=10_000_000, description="load increments (default: 1 elastic, 50 with failure, at most steps)")
    steps: int | None = Field(None, ge=1, le=10_000_000, description="solver steps, the budget (default: 4000 elastic, 40000 with failure)")
    relax_tolerance: float | None = Field(
        None, ge=0, lt=1, description="residual below which a load increment is relaxed and the load moves on "
        "(0: steps/increments steps each; default: 0 elastic, 1e-3 with failure)")
    notch_length: float = Field(0.0, ge=0, le=1e4, description="edge notch from the left edge at mid-length, mm (0 = none)")

    @model_validator(mode="before")
    @classmethod
    def _ramp(cls, data):
        """A run with failure ramps its load (50 increments unless given), so that bonds soften
        and break in equilibrium; an elastic run takes the whole load at once."""
        data = cls._preset(data)
        if isinstance(data, dict):
            failure = data.get("failure", True) is not False
            for key, (elastic, with_failure) in (("steps", (4000, 40_000)), ("relax_tolerance", (0.0, 1e-3))):
                if data.get(key) is None:
                    data = {**data, key: with_failure if failure else elastic}
            if data.get("increments") is None:
                steps = data["steps"] if isinstance(data["steps"], int) and data["steps"] > 0 else 1
                data = {**data, "increments": min(50, steps) if failure else 1}
        return data

    @model_validator(mode="after")
    def _geometry(self):
        dx = self.width / self.nx
        # the same 1e-9 as body.rectangle, so that a config accepted here always builds
        if abs(self.length / self.ny - dx) > 1e-9 * dx:
            raise ValueError(
                f"ny: the grid must be square; width/nx = {dx:g} mm needs ny = length/dx = {self.length / dx:g}, got {self.ny}"
            )
        horizon = self.horizon_factor * dx
        if self.width < 2 * horizon or self.length < 2 * horizon:
            raise ValueError(
                f"nx: the plate ({self.width:g} x {self.length:g} mm) must be at least two horizons "
                f"(2 x {horizon:g} mm) wide and long: nx >= {2 * self.horizon_factor:g}"
            )
        if self.hole_diameter >= min(self.width, self.length) - 2 * dx:
            raise ValueError(
                f"hole_diameter: must be in [0, {min(self.width, self.length) - 2 * dx:g}) mm "
                f"(inside the {self.width:g} x {self.length:g} mm plate with a ligament of at least one grid spacing), got {self.hole_diameter:g}"
            )
        if self.grip_displacement == 0 or abs(self.grip_displacement) >= self.length:
            raise ValueError(
                f"grip_displacement: must be non-zero with |U| < length = {self.length:g} mm, got {self.grip_displacement:g}"
            )
        if self.increments > self.steps:
            raise ValueError(f"increments: must be in [1, steps = {self.steps}], got {self.increments}")
        if self.notch_length > self.width - 2 * dx:
            raise ValueError(
                f"notch_length: must be in [0, {self.width - 2 * dx:g}] mm (shorter than the width {self.width:g} mm "
                f"less two grid spacings of ligament), got {self.notch_length:g}"
            )
        return self


#: most solver steps per relaxed tool increment unless ``substeps`` is given, on grids of
#: up to SUBSTEPS_GRID points across the workpiece
SUBSTEPS_DEFAULT = 3000
#: points across the workpiece up to which SUBSTEPS_DEFAULT holds; on finer grids the cap
#: grows in proportion to the points across, 30 steps per point (docs/cutting.md, "Step
#: cap and increment on fine grids"): ADR's steps to relax scale with the slowest mode's
#: period, ~ points across; the increments of the n = 300 cuts needed up to 30 steps per
#: point across (8985) to meet both tests of a relaxed increment
SUBSTEPS_GRID = 100
#: most steps per tool increment a cut may ask for, and the default's ceiling (reached at
#: n > 3333 on the default square workpiece)
SUBSTEPS_MAX = 100_000
#: tool increments of the default schedule, unless an increment would exceed
#: INCREMENT_SHARE of the contact radius
INCREMENTS_DEFAULT = 100
#: the default's largest tool increment as a share of the contact radius r_sh (the bound a
#: schedule may not exceed is r_sh itself). Measured at n = 100, 90 deg (docs/cutting.md,
#: "Step cap and increment on fine grids"): increments of 0.236-0.75 r_sh give the same F_c
#: within 3 % and the same damage depth; at 1.0 r_sh the tool squeezes the layer between its
#: faces, F_c halves and the fibre bonds dissipate 3.6 times the reported force's work. 0.75 is the
#: share the default already takes at n = 200 (30 um at dx = 40 um). Not free of the
#: increment: at 45 deg and n = 150, 0.75 against 0.5625 r_sh moves F_c by +15 %
INCREMENT_SHARE = 0.75


def default_schedule(width, height, n, cut_length, contact_radius_factor=1.0) -> tuple[int, int]:
    """(increments, substeps) of the predictive default for a workpiece of ``width`` x
    ``height`` mm with ``n`` points along x, a tool travel ``cut_length`` mm and the
    contact radius r_sh = ``contact_radius_factor`` dx.

    - substeps: SUBSTEPS_DEFAULT, scaled by m / SUBSTEPS_GRID where the workpiece is
      m > SUBSTEPS_GRID points across (m = max(n, height / dx)), at most SUBSTEPS_MAX:
      the pseudo-time an increment takes to relax is the slowest mode's period, which
      grows linearly with the points across (ADR's iteration count ~ sqrt of the
      stiffness' condition number ~ m);
    - increments: INCREMENTS_DEFAULT, or more where that would move the tool by more
      than INCREMENT_SHARE of the contact radius per increment: ceil(cut_length /
      (INCREMENT_SHARE r_sh)) (an advance of r_sh lets the tool squeeze the layer between
      its faces; one beyond r_sh carries it past the points at its faces, and
      ``CuttingConfig`` refuses it).

    On the default 8 x 8 mm workpiece with its 3 mm travel: 100 x 3000 up to n = 100,
    100 x 4500 at n = 150, 100 x 6000 at n = 200, 150 x 9000 at n = 300."""
    if not _positive_numbers(width, height, n, cut_length, contact_radius_factor):
        return INCREMENTS_DEFAULT, SUBSTEPS_DEFAULT  # the fields' own validation names what is wrong
    dx = width / n
    across = max(float(n), height / dx)
    substeps = max(SUBSTEPS_DEFAULT, math.ceil(SUBSTEPS_DEFAULT * across / SUBSTEPS_GRID - 1e-9))
    substeps = min(substeps, SUBSTEPS_MAX)  # the default stays within the field's own bound
    # 1e-9: a travel that is a whole number of increments (in round-off) is not one more
    increments = max(INCREMENTS_DEFAULT, math.ceil(cut_length / (INCREMENT_SHARE * contact_radius_factor * dx) - 1e-9))
    return increments, substeps


class CuttingConfig(_Common):
    """Orthogonal cutting (frame: x in [0, width], y in [0, height], top y = height,
    tool from the right face moving in -x)."""

    scenario: Literal["cutting"] = "cutting"
    GRID_COUNT: ClassVar[str] = "n"
    width: float = Field(8.0, gt=0, le=1e3, description="workpiece length along x, mm")
    height: float = Field(8.0, gt=0, le=1e3, description="workpiece height along y, mm")
    n: int = Field(300, ge=10, le=4000, description="grid points along x (the workpiece length)")
    depth: float = Field(0.2, gt=0, le=1e3, description="depth of cut, mm")
    rake_deg: float = Field(25.0, gt=-45, lt=60, description="rake angle, deg", **_flag("rake"))
    clearance_deg: float = Field(20.0, gt=0, lt=60, description="clearance angle, deg", **_flag("clearance"))
    edge_radius: float = Field(0.0, ge=0, le=1e3, description="cutting-edge radius, mm")
    cut_length: float = Field(3.0, gt=0, le=1e3, description="tool travel, mm")
    contact_factor: float = Field(0.1, gt=0, le=100, description="c_sh / c")
    contact_radius_factor: float = Field(1.0, gt=0, le=10, description="r_sh / dx", **_flag("contact-radius"))
    contact_micromodulus: Literal["grid", "horizon"] = Field(
        "grid", description="where c of c_sh = contact_factor x c is taken: at 3 dx, the study's horizon on the grid, so "
        "that a pressed point sinks in by the same share of r_sh at any horizon factor ('grid'), or at the run's horizon, "
        "as the study ('horizon'); the same at horizon_factor 3 (docs/model.md decision 8)")
    cut_line_placement: Literal["at_depth", "between_rows"] = Field(
        "at_depth", description="where the tool's lowest point runs: at y = H - depth, as the study ('at_depth'), which "
        "is a different place among the rows of points on each grid (on a row at n = 100 and 300 for the default 0.2 mm, "
        "a quarter of dx from one at n = 150), or halfway between the two rows nearest that line ('between_rows'), the "
        "same place on every grid, with whole rows above it (the depth rounded to them); the forces depend on that place "
        "(docs/model.md decision 20)", **_flag("cut-line"))
    friction: float = Field(0.0, ge=0, le=2, description="Coulomb friction coefficient")
    self_contact: bool = Field(
        False, description="short-range forces between the workpiece's own points (Silling & Askari 2005), so broken "
        "material cannot pass through itself (docs/model.md \"Workpiece self-contact\")")
    steady_from: float = Field(0.5, ge=0, lt=1, description="steady window: fraction of travel after which means are taken")
    damage_threshold: float = Field(0.3, gt=0, lt=1, description="damage index above which a point counts as damaged")
    steps: int | None = Field(
        None, ge=1, le=1_000_000_000, description="solver steps, the budget (default increments x substeps of the default schedule: "
        "300 000 up to 100 points across, docs/cutting.md; 60 000 with substeps = 1); "
        "a relaxed run ends when its last tool increment has relaxed")
    substeps: int | None = Field(
        None, ge=1, le=SUBSTEPS_MAX, description="most solver steps per tool increment (default min(3000, steps), x points across / 100 on "
        "finer grids; given without steps, the default's number of increments stays: steps = increments x substeps; "
        "1 = the study: the tool moves every step)")
    relax_tolerance: float | None = Field(
        None, ge=0, lt=1, description="residual below which a tool increment is relaxed and the tool moves on "
        "(0: always substeps steps; default 1e-2, 0 where substeps = 1)")
    relax_balance: float = Field(
        0.02, ge=0, lt=1, description="with relax_tolerance > 0, a tool increment is relaxed only once also "
        "|tool force - fixture reaction| / |tool force| is below this (0: the residual alone)")
    increment_dx: float | None = Field(
        None, gt=0, le=10, description="tool increment as a fraction of dx: ceil(cut_length / (increment_dx dx)) increments, "
        "a budget of that many times substeps steps (not with steps; at most contact_radius_factor; default: 100 increments, "
        "more where 1/100 of the travel exceeds 3/4 of the contact radius, docs/cutting.md \"Tool increment\")")

    @model_validator(mode="before")
    @classmethod
    def _schedule(cls, data):
        """The predictive schedule unless given: 100 tool increments of at most 3000 steps
        (more steps on grids finer than 100 points across, more increments where one would
        exceed 3/4 of the contact radius, ``default_schedule``), each
        relaxed to a residual of 1e-2 with the tool force balanced by the fixture to
        relax_balance (docs/cutting.md, "Relaxed increments"); a budget of 60 000 steps
        where the tool moves every step (substeps = 1, as before the relaxed default)."""
        if isinstance(data, dict) and data.get("increment_dx") is not None:
            data = cls._increments_per_dx(data)  # before the preset: an explicit setting wins over it
        data = cls._preset(data)
        if isinstance(data, dict):
            increments, substeps = cls._grid_schedule(data)
            if data.get("steps") is None:
                # a given substeps keeps the default's increments: --substeps K is "each
                # increment at most K steps", not a change of the increment
                sub = data.get("substeps")
                per = sub if isinstance(sub, int) and not isinstance(sub, bool) and sub >= 2 else substeps
                data = {**data, "steps": 60_000 if sub == 1 else increments * per}
            steps = data["steps"]
            steps = steps if isinstance(steps, int) and steps > 0 else 1
            if data.get("substeps") is None:
                data = {**data, "substeps": min(substeps, steps)}
            if data.get("relax_tolerance") is None:
                sub = data["substeps"]
                data = {**data, "relax_tolerance": 1e-2 if not isinstance(sub, int) or sub >= 2 else 0.0}
        return data

    @classmethod
    def _grid_schedule(cls, data: dict) -> tuple[int, int]:
        """``default_schedule`` of the workpiece ``data`` gives (its fields' defaults where
        it gives none)."""
        keys = ("width", "height", "n", "cut_length", "contact_radius_factor")
        return default_schedule(*(data.get(k, cls.model_fields[k].default) for k in keys))

    @classmethod
    def _increments_per_dx(cls, data: dict) -> dict:
        """``increment_dx`` sets the step budget: ceil(cut_length / (increment_dx dx))
        increments of at most substeps (default 3000) steps each.  The relaxed force is
        periodic in the tool travel with the grid spacing (docs/cutting.md, "Tool
        increment"), so a fixed increment samples that period at a rate that changes with
        the grid; a fraction of dx samples it alike at every grid."""
        f = data["increment_dx"]
        width, n, travel = (data.get(k, cls.model_fields[k].default) for k in ("width", "n", "cut_length"))
        sub = cls._grid_schedule(data)[1] if data.get("substeps") is None else data["substeps"]
        if not _positive_numbers(f, width, n, travel, sub) or not isinstance(sub, int):
            return data  # the fields' own validation names what is wrong
        # 1e-9: a travel that is a whole number of f dx (in round-off) is not one increment more
        steps = max(math.ceil(travel / (f * width / n) - 1e-9), 1) * sub
        if data.get("steps") is not None and data["steps"] != steps:  # a dump (config.json) carries the same steps
            raise ValueError(f"increment_dx: sets steps to {steps} (steps // substeps increments); give either steps or increment_dx, "
                             f"got steps = {data['steps']}")
        return {**data, "steps": steps, "substeps": sub}

    @property
    def cut_line(self) -> float:
        """Height of the machined surface, mm, where the tool's lowest point runs: y = H -
        depth, or with ``cut_line_placement = "between_rows"`` H - k dx, k = depth / dx
        rounded to the nearest whole number, halves up (the points sit at cell centres
        (j + 1/2) dx, so that line lies halfway between two rows).  Halves go up because
        on those grids (n = 100 and 300 for 0.2 mm) the row on H - depth lies above it
        by round-off (1e-14 dx) and has been cut with the layer, so that the cut layer
        stays the one "at_depth" cuts and only the tool moves, by dx/2."""
        if self.cut_line_placement == "at_depth":
            return self.height - self.depth
        return self.height - math.floor(self.depth / self.dx + 0.5 + 1e-9) * self.dx

    @model_validator(mode="after")
    def _geometry(self):
        dx = self.width / self.n
        if self.substeps > self.steps:
            raise ValueError(f"substeps: must be <= steps ({self.steps}), got {self.substeps}")
        # the tool may advance by at most the contact radius r_sh per increment: a workpiece
        # point farther than r_sh from every tool point feels no contact, so a larger
        # advance carries the tool's first layer of points past the points at its faces
        # (measured: docs/cutting.md "Step cap and increment on fine grids")
        count = max(self.steps // self.substeps, 1)
        r_sh = self.contact_radius_factor * dx
        if self.cut_length / count > r_sh * (1 + 1e-9):
            need = math.ceil(self.cut_length / r_sh - 1e-9)
            raise ValueError(
                f"steps: the tool increment cut_length / (steps // substeps) = {self.cut_length:g} / {count} = "
                f"{self.cut_length / count:.4g} mm must be <= the contact radius r_sh = {r_sh:.4g} mm "
                f"(contact_radius_factor x dx): give steps >= {need} x substeps ({need * self.substeps}), "
                f"increment_dx <= {self.contact_radius_factor:g}, or cut_length <= {count * r_sh:.4g} mm"
            )
        if self.relax_tolerance > 0 and self.substeps < 2:
            raise ValueError(
                f"relax_tolerance: relaxing a tool increment needs substeps >= 2, got substeps = {self.substeps} "
                f"(the study preset moves the tool every step: give --substeps, or --relax-tolerance 0)"
            )
        limit = self.height - (layer_count(self.horizon_factor * dx, dx) + 2) * dx
        if self.depth >= limit:
            raise ValueError(f"depth: must be in [{dx:g}, {limit:g}) mm (the workpiece height less the fixture layers and 2 dx), got {self.depth:g}")
        if self.depth < dx:
            raise ValueError(f"depth: {self.depth:g} mm must be at least one grid spacing dx = {dx:g} mm")
        if self.cut_length >= self.width - self.horizon_factor * dx:
            raise ValueError(f"cut_length: {self.cut_length:g} mm must be < {self.width - self.horizon_factor * dx:g} mm (the workpiece length less a horizon)")
        if 90 - self.rake_deg - self.clearance_deg <= 5:
            raise ValueError(f"rake_deg: the wedge angle 90 - rake - clearance = {90 - self.rake_deg - self.clearance_deg:g} deg must be > 5 deg")
        if self.edge_radius > 0.5 * self.depth:
            raise ValueError(f"edge_radius: {self.edge_radius:g} mm must be <= depth/2 = {0.5 * self.depth:g} mm")
        return self


RunConfig = Annotated[Union[TensionConfig, CuttingConfig], Field(discriminator="scenario")]


class _Root(_Strict):
    config: RunConfig


def parse(data: dict):
    """Validate a config dict (raises ValidationError)."""
    return _Root(config=data).config


def load(path: str | Path):
    """Read and validate a TOML config file."""
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    return parse(data)


_TAGS = {"tension": TensionConfig, "cutting": CuttingConfig, "lamina": LaminaConfig, "isotropic": IsotropicConfig}
_UNIONS = {"config": ("scenario", ("tension", "cutting")), "material": ("kind", ("lamina", "isotropic"))}


def _walk(loc):
    """Dotted field name, FieldInfo (or None) and enclosing model of an error location."""
    names, info, model, union = [], None, None, "config"
    for p in loc[1:] if loc and loc[0] == "config" else loc:
        p = str(p)
        if model is None and union is not None and p in _TAGS:
            model, union = _TAGS[p], None
            continue
        if model is not None and p in model.model_fields:
            info = model.model_fields[p]
            names.append(p)
            ann = info.annotation
            if isinstance(ann, type) and issubclass(ann, BaseModel):
                model, union = ann, None
            elif p in _UNIONS:
                model, union = None, p
            else:
                model, union = None, None
            continue
        names.append(p)
        info = None
    return ".".join(names), info, model, union


def _num(v) -> str:
    v = float(v)
    return str(int(v)) if v == int(v) and abs(v) < 1e15 else f"{v:g}"


def _range(info) -> str:
    """'in (0, 1e4]' from a field's bounds, '' where it has none."""
    lo = hi = None
    for m in getattr(info, "metadata", []):
        for attr, side in (("gt", "("), ("ge", "[")):
            if getattr(m, attr, None) is not None:
                lo = f"{side}{_num(getattr(m, attr))}"
        for attr, side in (("lt", ")"), ("le", "]")):
            if getattr(m, attr, None) is not None:
                hi = f"{_num(getattr(m, attr))}{side}"
    if lo is None and hi is None:
        return ""
    return f" in {lo or '(-inf'}, {hi or 'inf)'}"


def _allowed(info) -> str:
    """What a field accepts, in words: type, range, unit/meaning."""
    if info is None:
        return ""
    ann = info.annotation
    desc = f" ({info.description})" if info.description else ""
    if ann is bool:
        return "must be true or false" + desc
    if ann is int:
        return "must be an integer" + _range(info) + desc
    if ann is float:
        return "must be a finite number" + _range(info) + desc
    args = getattr(ann, "__args__", None)
    if args and all(isinstance(a, str) for a in args):
        return "must be one of " + ", ".join(repr(a) for a in args) + desc
    return ""


def _given(e) -> str:
    given = e.get("input")
    if isinstance(given, dict) or given is None:
        return ""
    r = repr(given)
    return f"; got {r if len(r) <= 60 else r[:57] + '...'}"


def format_errors(err: ValidationError) -> list[str]:
    """One line per failing field: dotted name, what is allowed (type, range, unit), what
    was given.  Every line starts with the name of a real field (or ``config`` for the
    file as a whole; for an unknown key, the key itself, called an unknown setting)."""
    lines = []
    for e in err.errors():
        name, info, model, union = _walk(tuple(e["loc"]))
        typ, msg = e["type"], e["msg"]
        if typ == "value_error":  # from a model validator: "field: text" names the field
            msg = msg.removeprefix("Value error, ")
            head, sep, rest = msg.partition(":")
            if sep and head.strip().isidentifier():
                h = head.strip()  # a field validator's own field is already the location
                name = name if name.rpartition(".")[2] == h else (f"{name}.{h}" if name else h)
                msg = rest.strip()
            lines.append(f"{name or 'config'}: {msg}")
            continue
        if typ == "extra_forbidden":
            parent, _, key = name.rpartition(".")
            pname, _, pmodel, _ = _walk(tuple(e["loc"])[:-1])
            allowed = ", ".join(pmodel.model_fields) if pmodel is not None else ""
            lines.append(f"{pname or 'config'}: unknown setting {key!r}; allowed settings: {allowed}")
            continue
        if typ in ("union_tag_not_found", "union_tag_invalid") and not isinstance(e.get("input"), dict):
            lines.append(f"{name or 'config'}: must be a table (dict) of settings{_given(e)}")
            continue
        if typ in ("union_tag_not_found", "union_tag_invalid"):
            tag, options = _UNIONS.get(name.rpartition(".")[2] if name else "config", ("scenario", ("tension", "cutting")))
            full = f"{name}.{tag}" if name else tag
            got = e.get("ctx", {}).get("tag")
            lines.append(f"{full}: must be one of {', '.join(repr(o) for o in options)}" + (f"; got {got!r}" if got else " (missing)"))
            continue
        if typ in ("model_type", "model_attributes_type", "dict_type") or (info is None and model is not None):
            lines.append(f"{name or 'config'}: must be a table (dict) of settings{_given(e)}")
            continue
        allowed = _allowed(info)
        lines.append(f"{name or 'config'}: {allowed or msg}{_given(e)}")
    return lines
