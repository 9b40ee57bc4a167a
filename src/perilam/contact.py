"""A rigid cutting tool and short-range contact forces (Silling & Askari 2005; docs/model.md
"Contact: short-range forces").

The tool is a wedge with rake angle beta and clearance angle alpha (optionally a rounded
edge of radius r_e), represented by rigid points laid in layers parallel to its faces at
spacing dx.  In the tool's own frame the tip is the origin and the tool moves in -x:

    rake face      from the tip along  r = (sin beta, cos beta)   (leans back for beta > 0)
    clearance face from the tip along  c = (cos alpha, sin alpha)
    body           the wedge between them, wedge angle 90 - beta - alpha

A tool point j and a workpiece point k closer than r_sh repel each other with

    f_sh = (y_j - y_k)/|y_j - y_k| * min(0, c_sh (|y_j - y_k| / r_sh - 1))      [N/mm^6]

integrated as force density sum_j f_sh V_j on k.  Optional Coulomb friction adds a
tangential force of at most mu |f_sh| against the relative sliding w of k on the tool,
regularised over a slip of 1e-3 dx so that the quasi-static iteration stays smooth:

    f_t = -mu |f_n| w_t / max(|w_t|, slip),   w_t the part of w along the tool surface.

The sliding w is that of the current tool increment (docs/model.md "Friction"): with
relaxed increments (more than one solver step each) w = (u_k - u_k^ref) - (tip - tip^ref),
the motion of k since the increment began less the tool's, so that it stays defined once
the increment has relaxed (the solver's velocity is then zero); with the study's schedule,
the tool moved at every step, w = v_k - v_tool, the velocity of the last step less the
tool's mean velocity per step.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange


def bond_based_micromodulus(E: float, thickness: float, horizon: float) -> float:
    """c = 9 E / (pi h delta^3): 2-D plane-stress bond-based micromodulus, N/mm^6."""
    return 9.0 * E / (np.pi * thickness * horizon**3)


@dataclass
class ToolGeometry:
    rake_deg: float = 25.0
    clearance_deg: float = 20.0
    edge_radius: float = 0.0  # mm

    @property
    def rake_dir(self):
        b = np.radians(self.rake_deg)
        return np.array([np.sin(b), np.cos(b)])

    @property
    def clearance_dir(self):
        a = np.radians(self.clearance_deg)
        return np.array([np.cos(a), np.sin(a)])

    @property
    def normals(self):
        """Inward normals of the rake and clearance faces."""
        r, c = self.rake_dir, self.clearance_dir
        return np.array([r[1], -r[0]]), np.array([-c[1], c[0]])

    @property
    def half_wedge(self) -> float:
        return 0.5 * np.radians(90.0 - self.rake_deg - self.clearance_deg)

    @property
    def bisector(self):
        v = self.rake_dir + self.clearance_dir
        return v / np.linalg.norm(v)

    def eroded_apex(self, e: float):
        """Apex of the sharp wedge eroded by e (moves along the bisector)."""
        return self.bisector * e / np.sin(self.half_wedge)

    @property
    def lift(self) -> float:
        """Height of the tool's lowest point above the sharp wedge's apex, mm (tool frame):
        0 for a sharp tool; with an edge radius rho, the bottom of the edge's arc,
        centre(y) - rho (the arc takes in the downward normal for any clearance > 0, and
        both faces rise from it). A cut places the tool so that this point runs on the
        cut line: the depth of cut is the uncut chip thickness, to the tool's lowest point."""
        return float(self.eroded_apex(self.edge_radius)[1] - self.edge_radius)

    def distance_outside(self, p: np.ndarray) -> np.ndarray:
        """Distance from points p (tool frame) to the tool, 0 inside (rounded edge too)."""
        q = p - self.eroded_apex(self.edge_radius)
        nr, nc = self.normals
        r, c = self.rake_dir, self.clearance_dir
        inside = (q @ nr >= 0) & (q @ nc >= 0)
        dr = np.linalg.norm(q - np.maximum(q @ r, 0)[:, None] * r, axis=1)
        dc = np.linalg.norm(q - np.maximum(q @ c, 0)[:, None] * c, axis=1)
        d = np.where(inside, 0.0, np.minimum(dr, dc))
        return np.maximum(d - self.edge_radius, 0.0)

    def outline(self, rake_length: float, clearance_length: float, arc_segments: int = 24) -> np.ndarray:
        """The tool's section as a closed convex polygon (tool frame, mm; the first vertex
        not repeated): from the far end of the rake face down to the edge, round the edge
        radius by ``arc_segments`` chords, out along the clearance face, closed by the chord
        between the two far ends. Every vertex lies on the tool's surface and the polygon
        lies inside the tool (the arc is inscribed), so a figure draws the tool that the
        contact sees. ``rake_length``/``clearance_length`` are measured from the apex as in
        ``points`` (the extents of its surface layer)."""
        r, c = self.rake_dir, self.clearance_dir
        nr, nc = self.normals
        rho = self.edge_radius
        P = self.eroded_apex(rho)
        a_r, a_c = P - rho * nr, P - rho * nc  # where the faces meet the edge's arc
        ends = [a_r + max(rake_length - a_r @ r, 0.0) * r, a_c + max(clearance_length - a_c @ c, 0.0) * c]
        if rho <= 0:
            return np.array([ends[0], P, ends[1]])
        t0, t1 = np.arctan2(-nr[1], -nr[0]), np.arctan2(-nc[1], -nc[0])  # outward normals at a_r, a_c
        dt = (t1 - t0 + np.pi) % (2 * np.pi) - np.pi  # round the edge the short way
        t = t0 + dt * np.linspace(0.0, 1.0, arc_segments + 1)
        arc = P + rho * np.column_stack([np.cos(t), np.sin(t)])
        return np.vstack([ends[0], arc, ends[1]])

    def points(self, dx: float, rake_length: float, clearance_length: float, layers: int = 3) -> np.ndarray:
        """Rigid tool points in layers offset inward by k dx from the surface, spacing dx
        along it; each layer is the boundary of the tool eroded by k dx (a convex tool
        eroded by o has its faces moved in by o and its edge radius max(r_e - o, 0))."""
        r, c = self.rake_dir, self.clearance_dir
        nr, nc = self.normals
        out = []
        for k in range(layers):
            o = k * dx
            rho = max(self.edge_radius - o, 0.0)
            P = self.eroded_apex(max(self.edge_radius, o))
            a_r, a_c = P - rho * nr, P - rho * nc  # tangent points (outward normal = -n)
            Lr = max(rake_length - (a_r @ r), 0.0)
            Lc = max(clearance_length - (a_c @ c), 0.0)
            sr = np.arange(0.0, Lr + 1e-12, dx)
            sc = np.arange(dx if rho == 0 else 0.0, Lc + 1e-12, dx)
            pts = [a_r + sr[:, None] * r, a_c + sc[:, None] * c]
            if rho > 0:
                t0, t1 = np.arctan2(-nr[1], -nr[0]), np.arctan2(-nc[1], -nc[0])
                if t1 < t0:
                    t1 += 2 * np.pi
                if t1 - t0 > np.pi:  # go round the tip the short way
                    t0, t1 = t1, t0 + 2 * np.pi
                m = max(int(np.ceil(rho * (t1 - t0) / dx)), 1)
                t = np.linspace(t0, t1, m + 1)[1:-1]
                pts.append(P + rho * np.column_stack([np.cos(t), np.sin(t)]))
            out.append(np.vstack(pts))
        return np.vstack(out)


@dataclass
class CellGrid:
    """Tool points binned into square cells of size ``cell`` in the tool frame."""

    origin: np.ndarray
    cell: float
    shape: tuple
    start: np.ndarray  # (ncells+1,) CSR over cells
    points: np.ndarray  # (M, 2) sorted by cell

    @classmethod
    def build(cls, pts: np.ndarray, cell: float) -> "CellGrid":
        origin = pts.min(axis=0) - cell
        idx = np.floor((pts - origin) / cell).astype(np.int64)
        shape = tuple(int(v) for v in idx.max(axis=0) + 2)
        lin = idx[:, 0] * shape[1] + idx[:, 1]
        order = np.argsort(lin, kind="stable")
        counts = np.bincount(lin, minlength=shape[0] * shape[1])
        start = np.zeros(shape[0] * shape[1] + 1, dtype=np.int64)
        np.cumsum(counts, out=start[1:])
        return cls(origin, cell, shape, start, np.ascontiguousarray(pts[order]))


@njit(cache=True)
def penetration(p0, p1, wedge):
    """Depth (mm) of a point inside the rigid tool and the outward normal there, or
    depth 0.  ``wedge`` = (apex_x, apex_y, nr_x, nr_y, nc_x, nc_y, r_x, r_y, c_x, c_y,
    edge radius, rake extent, clearance extent): the wedge eroded by the edge radius
    (apex and inward face normals), then dilated by it; truncated at the extents of the
    tool's point layers along its faces."""
    ax, ay, nrx, nry, ncx, ncy, rx, ry, cx, cy, re, ext_r, ext_c = wedge
    if p0 * rx + p1 * ry > ext_r or p0 * cx + p1 * cy > ext_c:
        return 0.0, 0.0, 0.0
    q0 = p0 - ax
    q1 = p1 - ay
    dr = q0 * nrx + q1 * nry
    dc = q0 * ncx + q1 * ncy
    if dr >= 0.0 and dc >= 0.0:  # inside the eroded wedge: out through the nearer face
        if dr < dc:
            return re + dr, -nrx, -nry
        return re + dc, -ncx, -ncy
    if re <= 0.0:
        return 0.0, 0.0, 0.0
    # outside the eroded wedge: nearest point on its boundary rays, inside if within re
    best = 1e300
    n0 = 0.0
    n1 = 0.0
    for (ux, uy) in ((rx, ry), (cx, cy)):
        t = max(q0 * ux + q1 * uy, 0.0)
        w0 = q0 - t * ux
        w1 = q1 - t * uy
        d = np.sqrt(w0 * w0 + w1 * w1)
        if d < best:
            best = d
            n0 = w0
            n1 = w1
    if best >= re or best == 0.0:
        return 0.0, 0.0, 0.0
    return re - best, n0 / best, n1 / best


@njit(cache=True)
def tool_cell(x, u, k, tip, grid_origin, cell, nx, ny):
    """Point k's current position in the tool frame and the cell of the tool's grid it is
    in, or cell (-1, -1) outside the grid (no tool point within reach)."""
    p0 = x[k, 0] + u[k, 0] - tip[0]
    p1 = x[k, 1] + u[k, 1] - tip[1]
    ci = int(np.floor((p0 - grid_origin[0]) / cell))
    cj = int(np.floor((p1 - grid_origin[1]) / cell))
    if ci < 0 or cj < 0 or ci >= nx or cj >= ny:
        return p0, p1, -1, -1
    return p0, p1, ci, cj


@njit(parallel=True, cache=True)
def contact_kernel(x, u, v, u_ref, use_ref, active, tip, tool_d, grid_origin, cell, nx, ny, start, tpts, r_sh, c_sh, vol_tool, mu, slip,
                   wedge, force, out):
    """Add short-range tool forces to force density (docs/model.md contact formula) and
    return the total force on the tool in out[k] per point (N/mm^3, to be summed * V).

    A workpiece point found inside the rigid tool is pushed back out along the nearer
    face normal with c_sh V_tool depth / r_sh: the point-point forces are bounded (at
    most c_sh V_tool per tool point), so without this a hard-driven point can pass
    through the tool's layers (docs/model.md, decision 8).  The penalty starts from zero
    at the face, the profile of the point-point law of a tool point one r_sh inside, so
    the tool's force on a point is continuous in its position: a jump at the face leaves
    a point held against it (in the gap between two surface points, where the surface
    points push only along the face) with no equilibrium (docs/model.md, decision 8)."""
    n = x.shape[0]
    for k in prange(n):
        out[k, 0] = 0.0
        out[k, 1] = 0.0
        if not active[k]:
            continue
        p0, p1, ci, cj = tool_cell(x, u, k, tip, grid_origin, cell, nx, ny)
        if ci < 0:
            continue
        f0 = 0.0
        f1 = 0.0
        depth, o0, o1 = penetration(p0, p1, wedge)
        if depth > 0.0:
            fw = c_sh * vol_tool * (depth / r_sh)  # continuous: 0 at the face
            f0 += fw * o0
            f1 += fw * o1
        for a in range(max(ci - 1, 0), min(ci + 2, nx)):
            for b in range(max(cj - 1, 0), min(cj + 2, ny)):
                c = a * ny + b
                for m in range(start[c], start[c + 1]):
                    d0 = tpts[m, 0] - p0
                    d1 = tpts[m, 1] - p1
                    dist = np.sqrt(d0 * d0 + d1 * d1)
                    if dist >= r_sh or dist == 0.0:
                        continue
                    fn = c_sh * (dist / r_sh - 1.0) * vol_tool  # < 0: repulsion
                    e0 = d0 / dist
                    e1 = d1 / dist
                    f0 += fn * e0
                    f1 += fn * e1
                    if mu > 0.0:
                        # sliding of k on the tool in this increment (module docstring):
                        # u - u_ref less the tool's motion, or v less its velocity
                        if use_ref:
                            w0 = u[k, 0] - u_ref[k, 0] - tool_d[0]
                            w1 = u[k, 1] - u_ref[k, 1] - tool_d[1]
                        else:
                            w0 = v[k, 0] - tool_d[0]
                            w1 = v[k, 1] - tool_d[1]
                        wn = w0 * e0 + w1 * e1
                        t0 = w0 - wn * e0
                        t1 = w1 - wn * e1
                        tn = np.sqrt(t0 * t0 + t1 * t1)
                        if tn > 0.0:
                            scale = mu * abs(fn) / max(tn, slip)
                            f0 -= scale * t0
                            f1 -= scale * t1
        force[k, 0] += f0
        force[k, 1] += f1
        out[k, 0] = f0
        out[k, 1] = f1


@njit(cache=True)
def contact_energy(x, u, active, tip, grid_origin, cell, nx, ny, start, tpts, r_sh, c_sh, vol_tool, wedge, volumes):
    """The contact forces' potential, N mm: the energy ``contact_kernel``'s normal forces
    store with the tool at ``tip`` and the points at x + u (friction stores none),

        Phi = sum_k V_k [ sum_j c_sh V_j r_sh (1 - |y_j - y_k| / r_sh)^2 / 2
                          + c_sh V_j depth_k^2 / (2 r_sh) ],

    each pair within r_sh, depth_k that of ``penetration``: minus its gradient in y_k is
    the kernel's force density on k.  Moving the tool by d with the points held changes
    Phi by the work the tool does on the workpiece.  Serial: a diagnostic, summed in one
    order on any thread count."""
    total = 0.0
    for k in range(x.shape[0]):
        if not active[k]:
            continue
        p0, p1, ci, cj = tool_cell(x, u, k, tip, grid_origin, cell, nx, ny)
        if ci < 0:
            continue
        e = 0.0
        depth, o0, o1 = penetration(p0, p1, wedge)
        if depth > 0.0:
            e += 0.5 * c_sh * vol_tool * depth * depth / r_sh
        for a in range(max(ci - 1, 0), min(ci + 2, nx)):
            for b in range(max(cj - 1, 0), min(cj + 2, ny)):
                c = a * ny + b
                for m in range(start[c], start[c + 1]):
                    d0 = tpts[m, 0] - p0
                    d1 = tpts[m, 1] - p1
                    dist = np.sqrt(d0 * d0 + d1 * d1)
                    if dist >= r_sh or dist == 0.0:
                        continue
                    g = 1.0 - dist / r_sh
                    e += 0.5 * c_sh * vol_tool * r_sh * g * g
        total += volumes[k] * e
    return total


#: the parts of the tool's surface a contact force is booked to (``face_of``), in the
#: order of ``face_totals``'s rows and of the ``<face>_cutting_force_N`` columns
TOOL_FACES = ("rake", "edge", "clearance")


@njit(cache=True)
def face_of(p0, p1, wedge):
    """The part of the tool's surface nearest the point p (tool frame): 0 the rake face,
    1 the edge, 2 the clearance face.  On the wedge eroded by the edge radius (``wedge`` as
    in ``penetration``): a point inside it goes to the nearer face (as ``penetration``
    pushes it out); outside, to the face whose ray is nearer, and to the edge where the
    nearest point is the eroded apex itself, i.e. where q.r <= 0 and q.c <= 0 (the cone
    between the two faces' outward normals: the edge's arc for r_e > 0, the apex of a
    sharp tool, whose nearest tool points round it off over r_sh)."""
    ax, ay, nrx, nry, ncx, ncy, rx, ry, cx, cy = wedge[0], wedge[1], wedge[2], wedge[3], wedge[4], wedge[5], wedge[6], wedge[7], wedge[8], wedge[9]
    q0 = p0 - ax
    q1 = p1 - ay
    dr = q0 * nrx + q1 * nry
    dc = q0 * ncx + q1 * ncy
    if dr >= 0.0 and dc >= 0.0:
        return 0 if dr < dc else 2
    tr = q0 * rx + q1 * ry
    tc = q0 * cx + q1 * cy
    if tr <= 0.0 and tc <= 0.0:
        return 1
    tr = max(tr, 0.0)
    tc = max(tc, 0.0)
    wr = (q0 - tr * rx) ** 2 + (q1 - tr * ry) ** 2
    wc = (q0 - tc * cx) ** 2 + (q1 - tc * cy) ** 2
    return 0 if wr <= wc else 2


@njit(cache=True)
def face_totals(x, u, tip, out, volumes, wedge):
    """(3, 2) force on the tool from each part of its surface (rows as TOOL_FACES), N: minus
    the per-point contact force densities ``out`` of ``contact_kernel`` times the points'
    volumes, each point booked to the face nearest its current position (``face_of``).
    The three rows add up to the tool force (to round-off: a different order of sums)."""
    tot = np.zeros((3, 2))
    for k in range(out.shape[0]):
        a = out[k, 0]
        b = out[k, 1]
        if a == 0.0 and b == 0.0:
            continue
        f = face_of(x[k, 0] + u[k, 0] - tip[0], x[k, 1] + u[k, 1] - tip[1], wedge)
        tot[f, 0] -= a * volumes[k]
        tot[f, 1] -= b * volumes[k]
    return tot


@njit(cache=True)
def contact_totals(out):
    """(sum_x, sum_y, sum of squares) of the per-point contact force densities, in point
    order (deterministic); one pass, where numpy's axis-0 sum of an (N, 2) array is slow."""
    sx = 0.0
    sy = 0.0
    ss = 0.0
    for k in range(out.shape[0]):
        a = out[k, 0]
        b = out[k, 1]
        sx += a
        sy += b
        ss += a * a + b * b
    return sx, sy, ss


class ToolContact:
    """The moving rigid tool: its points, position per step and contact forces."""

    def __init__(self, geometry: ToolGeometry, dx: float, thickness: float, r_sh: float, c_sh: float, rake_length: float, clearance_length: float, mu: float = 0.0, layers: int = 3):
        self.geometry = geometry
        self.local = geometry.points(dx, rake_length, clearance_length, layers)
        self.grid = CellGrid.build(self.local, r_sh)
        self.r_sh, self.c_sh, self.mu = r_sh, c_sh, mu
        self.vol = dx * dx * thickness
        self.slip = 1e-3 * dx
        self.tip = np.zeros(2)
        self.velocity = np.zeros(2)  # the tool's mean velocity per solver step (the study's schedule)
        # relaxed increments: the displacements and the tip when the increment began
        self.u_ref: np.ndarray | None = None
        self.tip_ref = np.zeros(2)
        g = geometry
        apex = g.eroded_apex(g.edge_radius)
        (nr, nc), r, c = g.normals, g.rake_dir, g.clearance_dir
        self.wedge = (
            float(apex[0]), float(apex[1]), float(nr[0]), float(nr[1]), float(nc[0]), float(nc[1]),
            float(r[0]), float(r[1]), float(c[0]), float(c[1]), float(g.edge_radius),
            float((self.local @ r).max()), float((self.local @ c).max()),
        )

    def max_neighbours(self) -> int:
        """Most tool points within r_sh of any tool point: a bound for the ADR density."""
        from scipy.spatial import cKDTree

        t = cKDTree(self.local)
        return int(max(len(v) for v in t.query_ball_point(self.local, self.r_sh)))

    def stiffness_bound(self) -> float:
        """Per-point bound of the contact stiffness, N/mm^3 per mm (Gershgorin, x2)."""
        # tool points in range plus the penetration penalty (slope c_sh V / r_sh)
        return 2.0 * (self.max_neighbours() + 2) * self.c_sh * self.vol / self.r_sh * (1.0 + self.mu)

    def begin_increment(self, u: np.ndarray, tip_before: np.ndarray) -> None:
        """A relaxed increment begins: friction takes the sliding from here (u, and the tip
        before the tool moved)."""
        if self.u_ref is None or self.u_ref.shape != u.shape:
            self.u_ref = np.empty_like(u)
        self.u_ref[:] = u
        self.tip_ref = np.array(tip_before, dtype=np.float64)

    def apply(self, x, u, v, active, force, scratch) -> np.ndarray:
        g = self.grid
        use_ref = self.u_ref is not None
        u_ref = self.u_ref if use_ref else u
        tool_d = self.tip - self.tip_ref if use_ref else self.velocity
        contact_kernel(
            x, u, v, u_ref, use_ref, active, self.tip, tool_d, g.origin, g.cell, g.shape[0], g.shape[1], g.start, g.points,
            self.r_sh, self.c_sh, self.vol, self.mu, self.slip, self.wedge, force, scratch,
        )
        return scratch

    def energy(self, x, u, active, volumes, tip=None) -> float:
        """The contact forces' potential with the tool at ``tip`` (where it is now), N mm
        (``contact_energy``)."""
        g = self.grid
        at = self.tip if tip is None else np.asarray(tip, dtype=np.float64)
        return contact_energy(x, u, active, at, g.origin, g.cell, g.shape[0], g.shape[1], g.start, g.points,
                              self.r_sh, self.c_sh, self.vol, self.wedge, volumes)

    def face_forces(self, x, u, out, volumes) -> np.ndarray:
        """(3, 2) force on the tool, N, from its rake face, edge and clearance face
        (TOOL_FACES, ``face_totals``), of the contact forces ``out`` that ``apply`` returned
        for the positions x + u with the tool where it is now."""
        return face_totals(x, u, self.tip, out, volumes, self.wedge)

    def world_points(self) -> np.ndarray:
        return self.local + self.tip

    def world_outline(self) -> np.ndarray:
        """The tool's section where it is now (``ToolGeometry.outline`` over the extent of
        its surface layer), mm: what a figure draws."""
        g = self.geometry
        return g.outline(float((self.local @ g.rake_dir).max()), float((self.local @ g.clearance_dir).max())) + self.tip
