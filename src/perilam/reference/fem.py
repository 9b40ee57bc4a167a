"""Plane-stress FEM reference of the tension plate (scikit-fem, quadratic triangles).

The same problem as ``perilam.scenarios.tension`` in the continuum: a plate
x in [0, W], y in [0, L], thickness h, with an optional central hole of diameter D, of a
homogeneous anisotropic material with the plane-stress stiffness ``Qbar`` (3 x 3, Voigt
order xx, yy, gamma_xy with engineering shear strain, MPa).

Boundary conditions (the continuum counterpart of the PD grips, whose fictitious layers
start at the edges y = 0 and y = L of the material cells):

* ``grip="clamped"``: bottom edge u = 0, top edge u_y = U, u_x = 0;
* ``grip="sliding"``: bottom edge u_y = 0, top edge u_y = U, u_x free on both edges, and
  u_x = 0 at the single node (W/2, 0) against rigid-body drift - the same pin as the PD
  scenario.  An isotropic or orthotropic-on-axis plate without hole is then in exact
  uniform uniaxial stress.

Mesh: ``triangle`` (Shewchuk) constrained quality mesh, max element edge about
``mesh_size`` away from features, graded down to ``mesh_size / 8`` on the hole (a
polygon inscribed in the circle) and at the four corners, where the grips meet the free
edges (the clamped-corner stress singularity would otherwise slow the convergence of the
reaction).  Elements: P2 Lagrange (``ElementVector(ElementTriP2())``).

The reaction is taken from the assembled system, R = (K u)_dofs of the top edge in y,
summed: the nodal forces the grip exerts on the plate, positive in tension.

    >>> from perilam.material import Lamina
    >>> sol = solve_plate(50, 100, 1, 10, Lamina().Qbar(np.pi / 2), 0.1)   # doctest: +SKIP
    >>> sol.reaction_force, sol.displacement_at(np.array([[25.0, 75.0]]))  # doctest: +SKIP
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

#: mesh grading: smallest element edge = mesh_size / REFINE at the hole and corners
REFINE = 8.0
#: growth factor of edge spacing away from the corners
GROWTH = 1.25


def _graded(length: float, h: float, hc: float) -> np.ndarray:
    """Parameters in [0, length] spaced hc at both ends, growing by GROWTH up to h."""
    steps = []
    s = hc
    while sum(steps) + s < 0.5 * length and s < h:
        steps.append(s)
        s *= GROWTH
    left = np.cumsum([0.0] + steps)
    mid_len = length - 2 * left[-1]
    n_mid = max(1, int(np.ceil(mid_len / h)))
    mid = left[-1] + np.linspace(0.0, mid_len, n_mid + 1)
    right = length - left[::-1]
    t = np.unique(np.round(np.concatenate([left, mid, right]), 12))
    return t


def plate_mesh(width: float, length: float, hole_diameter: float = 0.0, mesh_size: float | None = None):
    """MeshTri of the plate (hole polygon inscribed in the circle), see module doc."""
    import triangle
    from skfem import MeshTri

    h = mesh_size if mesh_size is not None else min(width, length) / 25.0
    hc = h / REFINE
    # outer boundary, counter-clockwise, with a vertex at (W/2, 0) for the sliding pin
    tb = _graded(width, h, hc)
    if not np.any(np.isclose(tb, 0.5 * width)):
        tb = np.unique(np.r_[tb, 0.5 * width])
    tl = _graded(length, h, hc)
    bottom = np.column_stack([tb[:-1], np.zeros(len(tb) - 1)])
    right = np.column_stack([np.full(len(tl) - 1, width), tl[:-1]])
    top = np.column_stack([width - tb[:-1], np.full(len(tb) - 1, length)])
    left = np.column_stack([np.zeros(len(tl) - 1), length - tl[:-1]])
    outer = np.vstack([bottom, right, top, left])
    n0 = len(outer)
    seg = [np.column_stack([np.arange(n0), (np.arange(n0) + 1) % n0])]
    verts = [outer]
    holes = []
    if hole_diameter > 0:
        R = 0.5 * hole_diameter
        nh = max(32, int(np.ceil(np.pi * hole_diameter / hc)))
        a = 2 * np.pi * np.arange(nh) / nh
        circ = np.column_stack([0.5 * width + R * np.cos(a), 0.5 * length + R * np.sin(a)])
        verts.append(circ)
        seg.append(n0 + np.column_stack([np.arange(nh), (np.arange(nh) + 1) % nh]))
        holes.append([0.5 * width, 0.5 * length])
    pslg = {"vertices": np.vstack(verts), "segments": np.vstack(seg)}
    if holes:
        pslg["holes"] = np.array(holes)
    area = np.sqrt(3.0) / 4.0 * h * h
    tri = triangle.triangulate(pslg, f"pq30a{area:.10g}")
    return MeshTri(tri["vertices"].T.copy(), tri["triangles"].T.copy())


@dataclass
class PlateSolution:
    """FE solution of the plate.  ``displacement_at(points)`` interpolates u at (n, 2)
    points; ``reaction_force`` is the force on the top edge (N, positive in tension)."""

    mesh: object
    basis: object
    u: np.ndarray
    reaction_force: float
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        self._comp = self.basis.split(self.u)  # [(u_x dofs, scalar basis), (u_y, ...)]
        m = self.mesh
        self._tree = cKDTree(m.p[:, m.t].mean(axis=1).T)

    def _locate(self, pts: np.ndarray) -> np.ndarray:
        """Element of each point; a point just outside the mesh (e.g. in a sliver between
        the inscribed hole polygon and the circle) takes its least-outside candidate and
        the field is extrapolated from it (counted in info['extrapolated'])."""
        m = self.mesh
        k = min(12, m.t.shape[1])
        _, cand = self._tree.query(pts, k)
        cand = np.atleast_2d(cand)
        P = m.p[:, m.t]  # (2, 3, ne)
        a, b, c = P[:, 0, cand], P[:, 1, cand], P[:, 2, cand]  # (2, n, k)
        v0, v1 = b - a, c - a
        r = pts.T[:, :, None] - a
        det = v0[0] * v1[1] - v0[1] * v1[0]
        l1 = (r[0] * v1[1] - r[1] * v1[0]) / det
        l2 = (v0[0] * r[1] - v0[1] * r[0]) / det
        lmin = np.minimum(np.minimum(l1, l2), 1.0 - l1 - l2)
        best = np.argmax(lmin, axis=1)
        self.info["extrapolated"] = int(np.count_nonzero(lmin[np.arange(len(pts)), best] < -1e-10))
        return cand[np.arange(len(pts)), best]

    def displacement_at(self, points: np.ndarray) -> np.ndarray:
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        cells = self._locate(pts)
        out = np.empty((len(pts), 2))
        for c, (uc, sb) in enumerate(self._comp):
            X = sb.mapping.invF(pts.T[:, :, None], tind=cells)
            val = np.zeros(len(pts))
            for i in range(sb.Nbfun):
                phi = np.asarray(sb.elem.gbasis(sb.mapping, X, i, tind=cells)[0])[:, 0]
                val += phi * uc[sb.element_dofs[i, cells]]
            out[:, c] = val
        return out


def solve_plate(
    width: float,
    length: float,
    thickness: float,
    hole_diameter: float,
    Qbar: np.ndarray,
    grip_displacement: float,
    grip: str = "clamped",
    mesh_size: float | None = None,
) -> PlateSolution:
    """Solve the plane-stress plate with the grips of the tension scenario (module doc)."""
    from skfem import Basis, BilinearForm, ElementTriP2, ElementVector, asm, condense, solve

    if grip not in ("clamped", "sliding"):
        raise ValueError(f"grip must be 'clamped' or 'sliding', got {grip!r}")
    Q = np.asarray(Qbar, dtype=float)
    t0 = time.perf_counter()
    mesh = plate_mesh(width, length, hole_diameter, mesh_size)
    basis = Basis(mesh, ElementVector(ElementTriP2()))

    @BilinearForm
    def stiffness(u, v, w):
        eu = (u.grad[0][0], u.grad[1][1], u.grad[0][1] + u.grad[1][0])
        ev = (v.grad[0][0], v.grad[1][1], v.grad[0][1] + v.grad[1][0])
        return thickness * sum(Q[i, j] * eu[j] * ev[i] for i in range(3) for j in range(3))

    K = asm(stiffness, basis)
    tol = 1e-9 * max(width, length)
    bot = basis.get_dofs(lambda x: np.abs(x[1]) < tol)
    top = basis.get_dofs(lambda x: np.abs(x[1] - length) < tol)
    top_y = top.all("u^2")
    u = np.zeros(basis.N)
    u[top_y] = grip_displacement
    if grip == "clamped":
        fixed = np.concatenate([bot.all(), top.all()])
    else:
        node = int(np.argmin(np.hypot(mesh.p[0] - 0.5 * width, mesh.p[1])))
        pin = basis.nodal_dofs[0, node]
        fixed = np.concatenate([bot.all("u^2"), top_y, [pin]])
    fixed = np.unique(fixed)
    u = solve(*condense(K, x=u, D=fixed))
    reaction = float((K @ u)[top_y].sum())
    info = {
        "n_elements": int(mesh.t.shape[1]),
        "n_dofs": int(basis.N),
        "mesh_size": float(mesh_size if mesh_size is not None else min(width, length) / 25.0),
        "solve_time_s": time.perf_counter() - t0,
        "grip": grip,
    }
    return PlateSolution(mesh, basis, u, reaction, info)
