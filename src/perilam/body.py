"""The body: material points on a square grid, plus fictitious boundary layers.

Points sit at cell centres of a uniform square grid of spacing ``dx`` (mm); each point
carries the volume ``dx**2 * t`` (mm^3) with t the thickness of its ply, and a ply id
(``ply``; 0 for a single lamina), by which the model assembly gives each point its ply's
fibre angle.  A laminate (``stack_plies``) is one copy of the in-plane points per ply,
ply 0 on top, laid ply after ply; ``thickness`` is then the laminate's.  Boundary conditions are imposed on
fictitious layers of points outside the body, one horizon deep (docs/model.md,
"Discretisation"); only points of region ``MATERIAL`` are reported as results.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: region codes of points
MATERIAL = 0  #: real material point, free
FIXED = 1  #: fictitious layer held at u = 0
MOVING = 2  #: fictitious layer with a prescribed (moving) displacement


@dataclass
class Body:
    """Reference coordinates ``x`` (N, 2) in mm, region code per point, grid spacing and
    thickness in mm."""

    x: np.ndarray
    region: np.ndarray
    dx: float
    thickness: float
    meta: dict = field(default_factory=dict)
    ply: np.ndarray | None = None  # (N,) int16 ply id of each point (0 for a single lamina)
    ply_thickness: np.ndarray | None = None  # (n_plies,) mm, from the top (default: thickness / n_plies each)

    def __post_init__(self):
        self.x = np.ascontiguousarray(self.x, dtype=np.float64)
        self.region = np.ascontiguousarray(self.region, dtype=np.int8)
        if self.ply is None:
            self.ply = np.zeros(len(self.x), dtype=np.int16)
        self.ply = np.ascontiguousarray(self.ply, dtype=np.int16)
        if self.ply.shape != (len(self.x),):
            raise ValueError(f"ply: one id per point expected, got shape {self.ply.shape} for {len(self.x)} points")
        if self.ply_thickness is None:
            n = int(self.ply.max()) + 1 if len(self.ply) else 1
            self.ply_thickness = np.full(n, self.thickness / n)
        self.ply_thickness = np.asarray(self.ply_thickness, dtype=np.float64)

    @property
    def n_plies(self) -> int:
        return int(self.ply.max()) + 1 if len(self.ply) else 1

    @property
    def n_points(self) -> int:
        return len(self.x)

    @property
    def uniform_volume(self) -> bool:
        """Every point has the same volume (one ply, or plies of equal thickness)."""
        t = self.ply_thickness
        return len(t) == 1 or bool(np.all(t == t[0]))

    @property
    def volume(self) -> float:
        """Volume of one point, mm^3 (the points of every ply alike; ``point_volumes``
        where plies differ in thickness)."""
        if not self.uniform_volume:
            raise ValueError("volume: the plies differ in thickness; use point_volumes")
        return self.dx * self.dx * float(self.ply_thickness[0])

    @property
    def point_volumes(self) -> np.ndarray:
        """(N,) volume of every point, dx^2 t of its ply, mm^3."""
        return self.dx * self.dx * self.ply_thickness[self.ply]

    def total(self, density: np.ndarray, idx) -> np.ndarray:
        """sum of density * V over the points ``idx`` (a force density (.., 2) into N);
        with uniform volumes the sum times V, so a single ply keeps its figures' bits."""
        if self.uniform_volume:
            return density[idx].sum(axis=0) * self.volume
        return (density[idx] * self.point_volumes[idx].reshape((-1,) + (1,) * (density.ndim - 1))).sum(axis=0)

    def ply_body(self, p: int) -> "Body":
        """Ply p alone, as a single-ply body of its own thickness."""
        keep = self.ply == p
        t = float(self.ply_thickness[p])
        return Body(self.x[keep], self.region[keep], self.dx, t, dict(self.meta), np.zeros(int(keep.sum()), np.int16), np.array([t]))

    @property
    def is_material(self) -> np.ndarray:
        return self.region == MATERIAL

    @property
    def n_material(self) -> int:
        return int(np.count_nonzero(self.is_material))

    def subset(self, keep: np.ndarray) -> "Body":
        return Body(self.x[keep], self.region[keep], self.dx, self.thickness, dict(self.meta), self.ply[keep], self.ply_thickness)


def stack_plies(body: Body, thicknesses) -> Body:
    """A laminate of one ply per entry of ``thicknesses`` (mm, from the top) on the
    in-plane points of ``body``: the points tiled ply after ply, ply ids 0 (top) up."""
    t = np.asarray(thicknesses, dtype=np.float64)
    n, m = len(t), body.n_points
    if n == 1:
        return Body(body.x, body.region, body.dx, float(t[0]), dict(body.meta), None, t)
    out = Body(np.tile(body.x, (n, 1)), np.tile(body.region, n), body.dx, float(t.sum()), dict(body.meta),
               np.repeat(np.arange(n, dtype=np.int16), m), t)
    out.meta["points_per_ply"] = m
    return out


def cell_centres(x0: float, x1: float, y0: float, y1: float, dx: float) -> np.ndarray:
    """Cell-centre points of the grid of spacing dx filling [x0, x1] x [y0, y1]."""
    nx = int(round((x1 - x0) / dx))
    ny = int(round((y1 - y0) / dx))
    xs = x0 + dx * (np.arange(nx) + 0.5)
    ys = y0 + dx * (np.arange(ny) + 0.5)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    return np.column_stack([X.ravel(), Y.ravel()])


def layer_count(horizon: float, dx: float) -> int:
    """Number of fictitious layers needed to cover one horizon."""
    return int(np.ceil(horizon / dx - 1e-9))


def rectangle(
    width: float,
    height: float,
    nx: int,
    ny: int,
    thickness: float,
    horizon: float,
    layers: dict[str, int],
) -> Body:
    """A width x height rectangle, x in [0, width], y in [0, height], on an nx x ny grid.

    ``layers`` maps a side ('bottom', 'top', 'left', 'right') to the region code of its
    fictitious layer, which is ``ceil(horizon/dx)`` points deep.  Where two layered sides
    meet, FIXED wins over MOVING, so a corner is never dragged by a moving grip.
    """
    dx = width / nx
    if abs(height / ny - dx) > 1e-9 * dx:
        raise ValueError(
            f"grid is not square: width/nx = {dx:g} mm but height/ny = {height / ny:g} mm"
        )
    depth = layer_count(horizon, dx) * dx
    x0 = -depth if "left" in layers else 0.0
    x1 = width + depth if "right" in layers else width
    y0 = -depth if "bottom" in layers else 0.0
    y1 = height + depth if "top" in layers else height
    pts = cell_centres(x0, x1, y0, y1, dx)
    region = np.full(len(pts), MATERIAL, dtype=np.int8)
    px, py = pts[:, 0], pts[:, 1]
    side_mask = {
        "bottom": py < 0.0,
        "top": py > height,
        "left": px < 0.0,
        "right": px > width,
    }
    # MOVING first, then FIXED, so that FIXED wins at shared corners.
    for code in (MOVING, FIXED):
        for side, c in layers.items():
            if c == code:
                region[side_mask[side]] = code
    body = Body(pts, region, dx, thickness)
    body.meta.update(width=width, height=height, nx=nx, ny=ny, layer_depth=depth)
    return body


def remove_disc(body: Body, centre: tuple[float, float], diameter: float) -> Body:
    """Remove material points inside a circular hole (a centre inside the disc is out)."""
    if diameter <= 0:
        return body
    r2 = (body.x[:, 0] - centre[0]) ** 2 + (body.x[:, 1] - centre[1]) ** 2
    keep = ~((r2 < (0.5 * diameter) ** 2) & body.is_material)
    return body.subset(keep)
