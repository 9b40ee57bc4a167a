"""The assembled stiffness of the OSB laminate model: K = -dF/du of the in-ply bond forces,
linearised, with each bond's current damage, about the reference configuration or with
the bonds' current directions.

Used by solvers that need a matrix (bench/newton_probe.py, bench/preconditioned_dr.py);
the step loop itself never assembles one.  With the linearised stretch
s_b = e_b . (u_j - u_k) / |xi_b| of directed bond b = k->j (e_b the unit direction of the
bond) and the bond's remaining stiffness 1 - D_b on its dilatation weight
wd and bond stiffness kb (``laminate.BondSystem``), the force density of
docs/model.md ("Dilatation and force density") becomes

    theta_k = dd sum_b wd_b s_b                                   (b in the family of k)
    F_k     = sum_b [kb_b s_b + A wd_b / |xi_b| (theta_k + theta_j)] e_b

and, with S (bonds x dofs, the stretch), P (points x bonds, the owner k of b), Q (bonds x
points, the neighbour j of b) and E (dofs x bonds, e_b at the owner's dofs),

    K = -E [diag(kb) S + diag(A wd / |xi|) (P^T + Q) dd P diag(wd) S].

The model is the gradient of one energy, so K is symmetric (to round-off).  Interlayer,
contact and self-contact terms are not in it: they are separate force terms.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class BondOperators:
    """The sparse factors of the module doc's K, with the bonds' damage: S (bonds x dofs,
    the linearised stretch), E (dofs x bonds, e_b at the owner's dofs), P (points x
    bonds, the owner), Q (bonds x points, the neighbour), and per bond the damaged
    stiffness kb, the damaged dilatation weight wd (times Lambda) and the length |xi|."""

    S: sp.csr_matrix
    E: sp.csr_matrix
    P: sp.csr_matrix
    Q: sp.csr_matrix
    kb: np.ndarray
    wd: np.ndarray
    length: np.ndarray


def bond_operators(system, u: np.ndarray | None = None) -> BondOperators:
    """The ``BondOperators`` of a ``BondSystem`` with the damage in its directed ``intact``
    and ``remaining`` (a layout's ``sync_intact()`` writes them).  With ``u`` (N, 2) the
    bond directions e_b are those of the deformed bonds (y/|y|, lengths still |xi|) and
    the dilatation weight carries the kernels' Lambda = cos(y, xi)."""
    s = system
    npts, nb = s.n_points, s.n_bonds
    k = np.repeat(np.arange(npts), np.diff(s.offsets))
    j = s.neighbours.astype(np.int64)
    xi = s.x[j] - s.x[k]
    length = np.hypot(xi[:, 0], xi[:, 1])
    y = xi if u is None else xi + u[j] - u[k]
    ylen = np.maximum(np.hypot(y[:, 0], y[:, 1]), 1e-300)
    e = y / ylen[:, None]
    # the kernels' Lambda = cos(y, xi) weighs the dilatation (1 in the reference configuration)
    cos = np.ones(nb) if u is None else np.einsum("bi,bi->b", y, xi) / (ylen * length)
    left = s.intact.astype(np.float64)
    if s.remaining is not None:
        left = left * s.remaining
    b = np.arange(nb)
    S = sp.csr_matrix(
        (np.concatenate([e[:, 0], e[:, 1], -e[:, 0], -e[:, 1]]) / np.tile(length, 4),
         (np.tile(b, 4), np.concatenate([2 * j, 2 * j + 1, 2 * k, 2 * k + 1]))),
        shape=(nb, 2 * npts),
    )
    P = sp.csr_matrix((np.ones(nb), (k, b)), shape=(npts, nb))
    Q = sp.csr_matrix((np.ones(nb), (b, j)), shape=(nb, npts))
    E = sp.csr_matrix((np.concatenate([e[:, 0], e[:, 1]]), (np.concatenate([2 * k, 2 * k + 1]), np.tile(b, 2))), shape=(2 * npts, nb))
    return BondOperators(S, E, P, Q, s.kb * left, s.wd * left * cos, length)


def secant_stiffness(system, u: np.ndarray | None = None) -> sp.csr_matrix:
    """K (2N x 2N, N/mm^3 per mm, dofs ordered x0, y0, x1, ...) of a ``BondSystem``, from
    ``bond_operators(system, u)``: with ``u``, the stiffness of a state without initial
    stress (a rigidly turned piece is exact), without the initial-stress term of a
    stretched one."""
    o = bond_operators(system, u)
    theta = system.dd * (o.P @ sp.diags(o.wd) @ o.S)  # points x dofs
    bond = sp.diags(o.kb) @ o.S + sp.diags(system.A * o.wd / o.length) @ ((o.P.T + o.Q) @ theta)
    return (-(o.E @ bond)).tocsr()


def bond_majorant(system, u: np.ndarray | None = None) -> sp.csr_matrix:
    """A sparser matrix M with M - K positive semi-definite: the bond term of K as it is,
    and in place of the dilatation term K_d = -E diag(A wd/|xi|) (P^T + Q) dd P diag(wd) S
    (A times a positive semi-definite form of the dilatations):

    - where A <= 0 (2-D plane stress with nu < 1/3, every lamina default): nothing, since
      K_d only lowers K;
    - where A > 0: the diagonal of |E| |diag(A wd/|xi|)| (P^T + Q) |dd| P |diag(wd)| |S| 1,
      which bounds K_d's absolute row sums; a symmetric matrix lies below the diagonal of
      its absolute row sums (Gershgorin).

    M couples only the points one bond apart, where K couples those two bonds apart
    (3-4 x fewer entries at 3 dx)."""
    o = bond_operators(system, u)
    M = -(o.E @ sp.diags(o.kb) @ o.S)
    if system.A > 0:
        ones = np.ones(o.S.shape[1])
        pointwise = abs(system.dd) * (o.P @ (np.abs(o.wd) * (abs(o.S) @ ones)))
        M = M + sp.diags(abs(o.E) @ (np.abs(system.A * o.wd / o.length) * ((o.P.T + o.Q) @ pointwise)))
    return M.tocsr()
