"""Workpiece self-contact: short-range forces between the points of one ply (Silling &
Askari 2005, section 6; docs/model.md "Workpiece self-contact").

Once its bonds have failed, a point of the workpiece feels no other point: the chip of a
cut is a cloud of points that pass through one another and through the machined surface.
Short-range forces give the broken material its impenetrability back.  Two points k and
j of the same ply whose deformed distance |y_jk| is below

    d_kj = min(0.9 |x_j - x_k|, 1.35 (r_k + r_j)),   r = dx / 2     (Silling & Askari)

repel each other with the force density of the tool's short-range contact (``contact``),

    f_k = -(y_jk / |y_jk|) c_sh (1 - |y_jk| / d_kj) V_j,   f_j = -f_k   (V_k = V_j in a ply),

c_sh the tool's contact constant (``contact_factor`` c).  The distance d_kj keeps an
intact lattice free of these forces: neighbours at dx repel only once compressed by 10 %,
pairs further apart only once nearer than 1.35 dx.  They act between every pair, bonded
or not (as in Silling & Askari), and only within a ply: the plies of a laminate share
their in-plane positions.

The pairs are searched (``scipy.spatial.cKDTree``) within 1.35 dx plus a skin of dx / 2
on the deformed positions, and searched again once a point has moved by more than half
the skin since: a pair left out was farther apart than reach + skin, and two points that
each moved less than skin / 2 are still farther apart than reach.  The candidate
pairs are kept sorted, and a pair out of reach adds exactly 0, so the forces do not depend
on when the list was rebuilt (a restarted run gives the same bits).  The forces are equal
and opposite: they change neither the tool's force nor the fixture's reaction.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .forces import ForceTerm

#: Silling & Askari's short-range distances: 0.9 of the reference distance, at most
#: 1.35 (r_k + r_j) = 1.35 dx
REFERENCE_FRACTION = 0.9
NODE_RADII = 1.35


@njit(cache=True)
def self_contact_kernel(x, u, first, second, reach, c_sh, vol, force):
    """Add the short-range force densities of the candidate pairs (first[p], second[p])
    into ``force`` (module docstring); returns the number of pairs in contact.  ``vol``:
    (N,) point volumes (the two points of a pair are of one ply, V_j = V_k).  One
    sequential pass in pair order (the bits do not depend on the thread count)."""
    n = 0
    for p in range(len(first)):
        k, j = first[p], second[p]
        xi0 = x[j, 0] - x[k, 0]
        xi1 = x[j, 1] - x[k, 1]
        d = min(REFERENCE_FRACTION * np.sqrt(xi0 * xi0 + xi1 * xi1), reach)
        y0 = xi0 + u[j, 0] - u[k, 0]
        y1 = xi1 + u[j, 1] - u[k, 1]
        r = np.sqrt(y0 * y0 + y1 * y1)
        if r >= d or r == 0.0:
            continue
        f = c_sh * (1.0 - r / d) / r  # magnitude per unit separation vector
        v = vol[j]
        force[k, 0] -= f * y0 * v
        force[k, 1] -= f * y1 * v
        force[j, 0] += f * y0 * v
        force[j, 1] += f * y1 * v
        n += 1
    return n


class SelfContact(ForceTerm):
    """Short-range forces between the points of each ply (module docstring).

    ``x``  (N, 2) reference positions, ``n_plies`` blocks of equal size (one for a ply)
    ``dx`` the grid spacing, ``c_sh`` N/mm^6, ``vol`` the point volume dx^2 t (mm^3),
    one for all or one per point (a laminate's plies may differ in thickness)
    """

    name = "self_contact"

    def __init__(self, x: np.ndarray, dx: float, c_sh: float, vol, n_plies: int = 1):
        self.x = np.ascontiguousarray(x, dtype=np.float64)
        self.dx, self.c_sh, self.n_plies = float(dx), float(c_sh), int(n_plies)
        self.vol = np.ascontiguousarray(np.broadcast_to(np.asarray(vol, dtype=np.float64), (len(self.x),)))
        self.reach = NODE_RADII * self.dx
        self.skin = 0.5 * self.dx
        self.first = np.zeros(0, np.int32)
        self.second = np.zeros(0, np.int32)
        self.u_built: np.ndarray | None = None
        self.rebuilds = 0
        self.in_contact = 0

    def stiffness_bound(self) -> float:
        """Per point, a bound of sum |d f / d u| (N/mm^3 per mm) for the ADR density: at
        most 12 partners within 1.35 dx of a point packed no closer than 0.9 dx (a close
        packing holds 6 at 0.9 dx, 12 with the next ring), each of slope c_sh V / (0.9 dx),
        the same on the point's own row; x2 for the two components (Gershgorin)."""
        return 2.0 * 2.0 * 12 * self.c_sh * float(self.vol.max()) / (REFERENCE_FRACTION * self.dx)

    def _search(self, u: np.ndarray) -> None:
        y = self.x + u
        m = len(y) // self.n_plies
        parts = []
        for p in range(self.n_plies):
            pairs = cKDTree(y[p * m:(p + 1) * m]).query_pairs(self.reach + self.skin, output_type="ndarray")
            parts.append(pairs.astype(np.int64) + p * m)
        pairs = np.concatenate(parts) if parts else np.zeros((0, 2), np.int64)
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]  # sorted: the order of the sum is fixed
        self.first = np.ascontiguousarray(pairs[:, 0], dtype=np.int32)
        self.second = np.ascontiguousarray(pairs[:, 1], dtype=np.int32)
        self.u_built = u.copy()
        self.rebuilds += 1

    def add(self, n, state, force):
        u = state.u
        if self.u_built is None or self.u_built.shape != u.shape or _moved_beyond(u, self.u_built, 0.5 * self.skin):
            self._search(u)
        self.in_contact = self_contact_kernel(self.x, u, self.first, self.second, self.reach, self.c_sh, self.vol, force)

    def describe(self) -> dict:
        return {"c_sh_N_per_mm6": self.c_sh, "reach_mm": self.reach, "pairs_in_contact": int(self.in_contact),
                "searches": int(self.rebuilds)}


@njit(cache=True)
def _moved_beyond(u, u0, limit):
    """True once any point has moved by more than ``limit`` since u0."""
    l2 = limit * limit
    for i in range(u.shape[0]):
        a = u[i, 0] - u0[i, 0]
        b = u[i, 1] - u0[i, 1]
        if a * a + b * b > l2:
            return True
    return False
