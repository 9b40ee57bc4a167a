"""The validated input schema: a config file (TOML) and the CLI are two faces of it.

Every setting is checked before any work starts (types, ranges in the units stated in
each field's description, geometry that fits); ``format_errors`` turns a failure into
one line per field that names it and the allowed range.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .body import layer_count


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class LaminaConfig(_Strict):
    """UD lamina, moduli and strengths in MPa (T300/epoxy defaults), density t/mm^3."""

    kind: Literal["lamina"] = "lamina"
    E1: float = Field(133_000.0, gt=0, le=1e7, description="fibre-direction modulus, MPa")
    E2: float = Field(8_000.0, gt=0, le=1e7, description="transverse modulus, MPa")
    G12: float = Field(3_700.0, gt=0, le=1e7, description="in-plane shear modulus, MPa")
    nu12: float = Field(0.33, gt=0, lt=1, description="major Poisson's ratio")
    Xt: float = Field(1_900.0, gt=0, le=1e6, description="fibre tensile strength, MPa")
    Xc: float = Field(1_300.0, gt=0, le=1e6, description="fibre compressive strength, MPa")
    Yt: float = Field(41.0, gt=0, le=1e6, description="transverse tensile strength, MPa")
    Yc: float = Field(170.0, gt=0, le=1e6, description="transverse compressive strength, MPa")
    S: float = Field(81.0, gt=0, le=1e6, description="in-plane shear strength, MPa")
    density: float = Field(1.6e-9, gt=0, le=1e-6, description="t/mm^3")

    @model_validator(mode="after")
    def _positive_definite(self):
        nu21 = self.nu12 * self.E2 / self.E1
        if self.nu12 * nu21 >= 1:
            raise ValueError(f"nu12 = {self.nu12} with E2/E1 = {self.E2 / self.E1:g} gives nu12*nu21 >= 1 (stiffness not positive definite)")
        return self

    def build(self):
        from .material import Lamina

        return Lamina(**self.model_dump(exclude={"kind"}))


class IsotropicConfig(_Strict):
    """Isotropic plane-stress material (the limit bF = bT = 0 of the laminate model)."""

    kind: Literal["isotropic"] = "isotropic"
    E: float = Field(70_000.0, gt=0, le=1e7, description="Young's modulus, MPa")
    nu: float = Field(0.25, gt=-1, lt=1, description="Poisson's ratio (plane stress: -1 < nu < 1)")
    critical_stretch_tension: float = Field(1e-2, gt=0, le=10)
    density: float = Field(2.7e-9, gt=0, le=1e-6, description="t/mm^3")

    def build(self):
        from .material import Isotropic

        return Isotropic(**self.model_dump(exclude={"kind"}))


Material = Annotated[Union[LaminaConfig, IsotropicConfig], Field(discriminator="kind")]


class OutputConfig(_Strict):
    vtu: bool = True
    plots: bool = True
    vtu_frames: int = Field(20, ge=0, le=10_000, description="frames of the VTU series (cutting)")
    checkpoint_every: int = Field(0, ge=0, le=10_000_000, description="steps between checkpoints, 0 = none")
    progress: bool = True


class _Common(_Strict):
    fiber_angle_deg: float = Field(0.0, ge=-360, le=360, description="fibre angle, deg")
    thickness: float = Field(1.0, gt=0, le=1e3, description="lamina thickness h, mm")
    horizon_factor: float = Field(3.0, ge=1.0, le=8.0, description="delta / dx")
    tolerance_deg: float = Field(5.0, gt=0, le=45, description="fibre/matrix bond angle tolerance, deg")
    surface_correction: bool = True
    bond_constants: Literal["study", "calibrated"] = "study"
    solver: Literal["adr", "verlet"] = "adr"
    failure: bool = True
    material: Material = Field(default_factory=LaminaConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)


class TensionConfig(_Common):
    """Open-hole tension (frame: x in [0, width], y in [0, length]; load along +y)."""

    scenario: Literal["tension"] = "tension"
    width: float = Field(50.0, gt=0, le=1e4, description="W, mm")
    length: float = Field(100.0, gt=0, le=1e4, description="L, mm")
    nx: int = Field(150, ge=4, le=4000)
    ny: int = Field(300, ge=4, le=4000)
    hole_diameter: float = Field(10.0, ge=0, le=1e4, description="mm, 0 = plain plate")
    grip_displacement: float = Field(0.1, gt=-1e3, le=1e3, description="top grip u_y, mm")
    grip: Literal["clamped", "sliding"] = "clamped"
    increments: int = Field(1, ge=1, le=10_000_000)
    steps: int = Field(4000, ge=1, le=10_000_000, description="solver steps")

    @model_validator(mode="after")
    def _geometry(self):
        dx = self.width / self.nx
        if abs(self.length / self.ny - dx) > 1e-6 * dx:
            raise ValueError(f"ny: the grid must be square; width/nx = {dx:g} mm needs ny = length/dx = {self.length / dx:g}")
        if self.hole_diameter >= min(self.width, self.length) - 2 * dx:
            raise ValueError(f"hole_diameter: {self.hole_diameter:g} mm must be < {min(self.width, self.length) - 2 * dx:g} mm (inside the plate)")
        if self.grip_displacement == 0:
            raise ValueError("grip_displacement: must be non-zero (mm)")
        if self.increments > self.steps:
            raise ValueError(f"increments: must be <= steps ({self.steps}), got {self.increments}")
        return self


class CuttingConfig(_Common):
    """Orthogonal cutting (frame: x in [0, width], y in [0, height], top y = height,
    tool from the right face moving in -x)."""

    scenario: Literal["cutting"] = "cutting"
    width: float = Field(8.0, gt=0, le=1e3, description="workpiece length along x, mm")
    height: float = Field(8.0, gt=0, le=1e3, description="workpiece height along y, mm")
    n: int = Field(300, ge=10, le=4000, description="grid points along x")
    depth: float = Field(0.2, gt=0, le=1e3, description="depth of cut, mm")
    rake_deg: float = Field(25.0, gt=-45, lt=60, description="rake angle, deg")
    clearance_deg: float = Field(20.0, gt=0, lt=60, description="clearance angle, deg")
    edge_radius: float = Field(0.0, ge=0, le=1e3, description="cutting-edge radius, mm")
    cut_length: float = Field(3.0, gt=0, le=1e3, description="tool travel, mm")
    contact_factor: float = Field(0.1, gt=0, le=100, description="c_sh / c")
    contact_radius_factor: float = Field(1.0, gt=0, le=10, description="r_sh / dx")
    friction: float = Field(0.0, ge=0, le=2, description="Coulomb friction coefficient")
    steady_from: float = Field(0.5, ge=0, lt=1, description="steady window: fraction of travel after which means are taken")
    damage_threshold: float = Field(0.3, gt=0, lt=1, description="damage index above which a point counts as damaged")
    steps: int = Field(4000, ge=1, le=10_000_000, description="solver steps")

    @model_validator(mode="after")
    def _geometry(self):
        dx = self.width / self.n
        if self.depth >= self.height - (layer_count(self.horizon_factor * dx, dx) + 2) * dx:
            raise ValueError(f"depth: {self.depth:g} mm must be below the workpiece height {self.height:g} mm")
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


def format_errors(err: ValidationError) -> list[str]:
    """One line per failing field: dotted name, what is allowed, what was given."""
    lines = []
    for e in err.errors():
        loc = [str(p) for p in e["loc"] if p not in ("config",) and not str(p).endswith("Config")]
        loc = [p for p in loc if p not in ("tension", "cutting", "lamina", "isotropic")] or ["config"]
        msg = e["msg"].removeprefix("Value error, ")
        name = ".".join(loc)
        if msg.split(":")[0].strip().isidentifier() and ":" in msg and name in ("config",):
            name, msg = msg.split(":", 1)
            msg = msg.strip()
        given = e.get("input")
        extra = "" if isinstance(given, dict) or given is None else f" (got {given!r})"
        lines.append(f"{name}: {msg}{extra}")
    return lines
