"""Calibrated bond constants: any fibre angle at laminate-theory stiffness.

The study's constants (MODEL.md, "Parameters") give the exact stiffness only where the
fibre and matrix bonds lie exactly along the fibre and transverse axes (0 and 90 deg on a
square grid).  With the angle tolerance any fibre angle runs, but at 30 or 60 deg the
"fibre" bonds sit 3-4 deg off the fibres, and the effective stiffness C_k of a point
(``laminate.point_stiffness``) misses Qbar by up to ~30 % in some components.

This module keeps the model's energy and force form (laminate.py docstring)

    W_k = a theta_k^2 + sum_j c_kj s_kj^2,          c_kj = delta G^b b_kj w_kj |xi_kj|
    f_kj = [A wd Lambda/|xi| (theta_k + theta_j) + kb s] y/|y|,   kb = 2 (c_kj + c_jk)/|xi|

(``system.bond_energy_coeff`` holds c_kj; kb_kj = 2 delta G (b_kj + b_jk) w is the same
thing) and only chooses the bond energy coefficients c_kj.  Bond kinds and failure
classes are unchanged, so the failure rules still act by kind.

(The rejected per-point alternative, ``own_family_calibration`` / ``solve_constants``,
parametrises b_kj = beta_F muF + beta_T muT + beta_0 + beta_c2 cos 2psi + beta_s2 sin 2psi
+ beta_c4 cos 4psi + beta_s4 sin 4psi, psi the bond angle from the fibre axis: the study's
bF, bT, bFT plus four harmonics of the arbitrary part.)

Under a uniform strain s = g.eps (g = (nx^2, ny^2, nx ny)) and theta = h.eps,

    C_k = 2 a h_k h_k^T + 2 sum_j c_kj g g^T,

linear in c.  The bond part has the Cauchy symmetry (its 12 and 66 entries are the same
moment), so C12 - C66 = 2a (h1 h2 - h3^2) is fixed by the dilatation alone: a = (Q12 -
Q66)/2 and an exact dilatation (h = (1, 1, 0)) give Qbar12 - Qbar66 = Q12 - Q66, which is
rotation invariant.  The calibration therefore

1. makes the dilatation exact under uniform strain along x and y at every point (the
   dilatation factor of the Madenci-Oterkus correction, ellipse rule, the same factor
   ``laminate.surface_correction`` uses; identical to it when surface correction is on);
2. takes the bond constants of an *interior* point from a small QP solved once per
   (angle, horizon, tolerance) (``interior_table``): one energy coefficient c(xi) per
   lattice bond pair, the five bond moments of C = Qbar (with the exact interior
   dilatation this gives C_k = Qbar exactly), closest to the study's c, bounded below by
   min(c_study, 0);
3. uses those interior constants at every point, surface points included, scaled by each
   point's own energy factors S_x, S_y (uniform strain along x and along y against the
   calibrated target 0.5 Qbar_ii - a h_i^2; ellipse rule over the bond direction, as in
   ``laminate.surface_correction``).  The energy form allows c_kj != c_jk; kb uses their
   sum.  Near a surface C_k is therefore only close to Qbar, not exact.

Surface points are *not* calibrated with their own truncated family.  That alternative
(``own_family_calibration``: the 7-parameter harmonic family fitted per point with
``solve_constants``, a minimum-norm least-squares problem of 6 equations in 7 unknowns per
point, batched) makes every C_k exact but was measured unstable: the assembled stiffness
of the probe plate has negative eigenvalues near free surfaces at every off-axis angle
(and the per-point harmonic family is unstable in the bulk at 30/60 deg with delta = 3 dx).
It is kept only for that comparison (tests/unit/test_calibration.py,
docs/anisotropy.md).

Stability: some calibrated bonds are negative (they are in the study too: bFT + bT < 0 at
4dx).  ``calibrate`` refuses a configuration whose interior lattice operator is not
positive definite (Fourier symbol of the bulk, exact for the interior) or whose small
probe plate with grips and a hole (``probe_stability``) has a non-positive smallest
eigenvalue of the assembled tangent stiffness.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp

from .family import ARBITRARY, FIBRE, MATRIX, Family, bond_kinds, partial_volume
from .laminate import CORRECTION_STRAIN, BondSystem, ConfigurationError, ellipse_rule_of_points, strain_projector

#: names of the per-point parameters, in column order
PARAMETERS = ("beta_F", "beta_T", "beta_0", "beta_c2", "beta_s2", "beta_c4", "beta_s4")
#: Voigt index pairs of the six stiffness components fitted
COMPONENTS = ((0, 0), (1, 1), (0, 1), (2, 2), (0, 2), (1, 2))
#: a stiffness eigenvalue below -STABILITY_TOL * (largest) counts as unstable
STABILITY_TOL = 1.0e-9


def _bincount_cols(owner: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sum rows of ``values`` (nb, ...) per owner point -> (n, ...)."""
    flat = values.reshape(len(owner), -1)
    out = np.empty((n, flat.shape[1]))
    for c in range(flat.shape[1]):
        out[:, c] = np.bincount(owner, weights=flat[:, c], minlength=n)
    return out.reshape((n,) + values.shape[1:])


def bond_basis(fam: Family, kind: np.ndarray, phi: float) -> np.ndarray:
    """(nb, 7) basis of b_kj: muF, muT, 1, cos 2psi, sin 2psi, cos 4psi, sin 4psi."""
    d = fam.direction
    psi = np.arctan2(d[:, 1], d[:, 0]) - phi
    return np.column_stack(
        [
            (kind == FIBRE).astype(float),
            (kind == MATRIX).astype(float),
            np.ones(len(psi)),
            np.cos(2 * psi),
            np.sin(2 * psi),
            np.cos(4 * psi),
            np.sin(4 * psi),
        ]
    )


def exact_dilatation_weights(fam: Family, weight: np.ndarray, dd: float, n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Dilatation weights wd = G^d w with G^d from per-point factors that make theta exact
    under uniform strain along x and along y (ellipse rule of the two points' mean
    factors, as in ``laminate.surface_correction``).  Returns (wd, point factors (N, 2))."""
    d = fam.direction
    eps0 = CORRECTION_STRAIN
    D = np.ones((n_points, 2))
    for comp in (0, 1):  # g_comp = d_comp^2 of strain_projector, one column at a time
        theta = dd * np.bincount(fam.owner, weights=weight * eps0 * d[:, comp] ** 2, minlength=n_points)
        with np.errstate(divide="ignore", invalid="ignore"):
            D[:, comp] = np.where(theta > 0, eps0 / theta, 1.0)
    i, j = fam.owner, fam.neighbours
    Gd = ellipse_rule_of_points(np.ascontiguousarray(D[:, 0]), np.ascontiguousarray(D[:, 1]), i, j, fam.direction, True)
    return Gd * weight, D


def solve_constants(fam: Family, kind: np.ndarray, phi: float, weight: np.ndarray, wd: np.ndarray, a: float, dd: float,
                    Qbar: np.ndarray, beta_study: np.ndarray, n_points: int, basis=None, scale=None):
    """Per-point beta (N, 7) with C_k(beta) = Qbar (least squares, minimum norm change).

    Returns (beta, bond energy coefficients c (nb,), dilatation vectors h (N, 3)).
    """
    own = fam.owner
    delta = fam.horizon
    g = strain_projector(fam.direction)
    B = bond_basis(fam, kind, phi) if basis is None else basis  # (nb, P)
    P = B.shape[1]
    scale_b = delta * weight * fam.length if scale is None else scale  # c = scale_b * (B @ beta)
    h = dd * _bincount_cols(own, wd[:, None] * g, n_points)  # (N, 3)
    # moments: M_k[r, p] = 2 sum_b scale_b B_bp g_b,ip g_b,jp  (C_k bond part is M beta)
    gg = np.column_stack([g[:, i] * g[:, j] for i, j in COMPONENTS])  # (nb, 6)
    cb = scale_b[:, None] * B  # (nb, 7), c per unit beta
    M = 2.0 * _bincount_cols(own, gg[:, :, None] * cb[:, None, :], n_points)  # (N, 6, 7)
    hh = np.stack([h[:, i] * h[:, j] for i, j in COMPONENTS], axis=1)  # (N, 6)
    target = np.array([Qbar[i, j] for i, j in COMPONENTS])[None, :] - 2.0 * a * hh  # (N, 6)
    # Gram of the per-bond change in c: G_k = sum_b cb cb^T
    G = _bincount_cols(own, cb[:, :, None] * cb[:, None, :], n_points)  # (N, 7, 7)
    # columns absent from a family (no fibre bond, ...) get a unit diagonal: they do not
    # change C_k, so the minimum-norm solution leaves them at the study value
    diag = np.einsum("npp->np", G)
    ref = diag.max(axis=1, keepdims=True)
    ref = np.where(ref > 0, ref, 1.0)
    G = G + (np.where(diag <= 1e-12 * ref, ref, 0.0) + 1e-10 * ref)[:, :, None] * np.eye(P)[None]
    L = np.linalg.cholesky(G)  # G = L L^T;  z = L^T dbeta
    Linv_T = np.linalg.inv(L).transpose(0, 2, 1)  # L^{-T}
    qscale = max(abs(Qbar[0, 0]), abs(Qbar[1, 1]))
    resid = (target - np.einsum("nrp,np->nr", M, beta_study)) / qscale
    Mz = np.einsum("nrp,npq->nrq", M, Linv_T) / qscale
    z = np.einsum("nqr,nr->nq", np.linalg.pinv(Mz, rcond=1e-10), resid)
    beta = beta_study + np.einsum("npq,nq->np", Linv_T, z)
    c = scale_b * np.einsum("bp,bp->b", B, beta[own])
    return beta, c, h


def own_family_calibration(system: BondSystem, fam: Family, material, phi: float) -> None:
    """Alternative measured and rejected (docs/anisotropy.md): every point fitted with its
    own truncated family in the harmonic parametrisation (``solve_constants``).  Exact C_k
    at every point, but unstable (negative stiffness eigenvalues near free surfaces at all
    off-axis angles, and in the bulk at 30/60 deg with delta = 3dx)."""
    c0 = system.constants
    N = system.n_points
    wd, D = exact_dilatation_weights(fam, system.weight, system.dd, N)
    beta_study = np.column_stack([c0.bF, c0.bT, np.full(N, c0.bFT), np.zeros((N, 4))])
    beta, c, h = solve_constants(fam, system.kind, phi, system.weight, wd, c0.a, system.dd, material.Qbar(phi), beta_study, N)
    system.wd = wd
    system.bond_energy_coeff = c
    rev = getattr(system, "reverse", None)
    system.kb = 2.0 * (c + c[fam.reverse() if rev is None else rev]) / fam.length
    system.calibration = {"method": "own-family harmonic", "beta": beta}


def lattice_vectors(horizon_factor: float):
    """Integer bond vectors of an interior family (dx = 1), their lengths and partial-volume
    factors."""
    r = int(np.ceil(horizon_factor + 0.5))
    ii, jj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1))
    v = np.column_stack([ii.ravel(), jj.ravel()]).astype(float)
    L = np.hypot(v[:, 0], v[:, 1])
    f = partial_volume(L, horizon_factor, 1.0)
    keep = (L > 0) & (f > 1e-12)
    return v[keep], L[keep], f[keep], r


@lru_cache(maxsize=512)
def interior_table(material, phi: float, horizon_factor: float, tolerance: float):
    """Calibrated energy coefficients c(xi) of an interior point, per lattice bond vector.

    Unknowns: one c per bond pair +/-xi (so c_kj = c_jk in the bulk).  Equations: the five
    bond moments of C = Qbar (11, 22, 12 = 66, 16, 26; with the exact interior dilatation
    the 12 - 66 difference is exact, see module docstring).  Objective: the smallest
    sum (c - c_study)^2 over the bonds.  Bound: c >= min(c_study, 0) - no bond is made more
    negative than the study makes it, and a positive study bond is at most switched off.
    A small QP (SLSQP, <= 40 unknowns), once per (angle, horizon, tolerance).

    Returns (vectors (n, 2) int, c (n,), c_study (n,), kind (n,), wd/w factor D, radius r).
    """
    from scipy.optimize import minimize

    xi, L, f, r = lattice_vectors(horizon_factor)
    e = xi / L[:, None]
    Q11, Q22, Q12, Q66 = material.Q()
    m = horizon_factor
    a = 0.5 * (Q12 - Q66)
    dd = 2.0 / (np.pi * m**2)  # d delta with h = 1, dx = 1
    if material.anisotropic:
        kind = bond_kinds(e, phi, tolerance)
    else:
        kind = np.full(len(e), ARBITRARY, np.int8)
    bFT = 6.0 * Q66 / (np.pi * m**4)
    lv = L * f
    SF, ST = lv[kind == FIBRE].sum(), lv[kind == MATRIX].sum()
    b = np.full(len(e), bFT)
    if SF > 0:
        b += np.where(kind == FIBRE, (Q11 - Q12 - 2 * Q66) / (2 * m * SF), 0.0)
    if ST > 0:
        b += np.where(kind == MATRIX, (Q22 - Q12 - 2 * Q66) / (2 * m * ST), 0.0)
    c_study = m * f * L * b
    g = strain_projector(e)
    D = 1.0 / (dd * np.sum(f * g[:, 0]))
    h = dd * D * (f[:, None] * g).sum(axis=0)
    Qb = material.Qbar(phi)
    comps = [COMPONENTS[i] for i in (0, 1, 2, 4, 5)]
    Mm = np.array([2.0 * g[:, i] * g[:, j] for i, j in comps])
    T = np.array([Qb[i, j] - 2.0 * a * h[i] * h[j] for i, j in comps])
    canon = np.where((xi[:, 0] > 0) | ((xi[:, 0] == 0) & (xi[:, 1] > 0)), 1.0, -1.0)[:, None] * xi
    uniq, first, pair = np.unique(canon, axis=0, return_index=True, return_inverse=True)
    pair = pair.ravel()
    P = np.zeros((len(xi), len(uniq)))
    P[np.arange(len(xi)), pair] = 1.0
    MP = Mm @ P
    p0 = c_study[first]
    lo = np.minimum(p0, 0.0)
    sc = float(np.abs(p0).max())
    Ts = float(np.abs(T).max())
    res = minimize(
        lambda p: float(((p - p0) ** 2).sum()) / sc**2, np.maximum(p0, lo), jac=lambda p: 2.0 * (p - p0) / sc**2,
        bounds=[(lv_, None) for lv_ in lo], method="SLSQP", options={"maxiter": 1000, "ftol": 1e-16},
        constraints=[{"type": "eq", "fun": lambda p: (MP @ p - T) / Ts, "jac": lambda p: MP / Ts}],
    )
    c = P @ res.x
    err = np.abs(Mm @ c - T).max() / Ts
    if not res.success and err > 1e-9:
        raise ConfigurationError(
            "bond_constants",
            f"no calibrated interior constants for fibre axis {np.degrees(phi) % 180:.2f} deg from +x and "
            f"horizon {m:g} dx ({res.message}); use bond_constants = 'study'",
        )
    return xi.astype(np.int64), c, c_study, kind, float(D), r


def calibrate(system: BondSystem, fam: Family, material, phi: float, check: bool = True, surface: str = "factors") -> None:
    """Replace the study's bond constants of ``system`` by calibrated ones, in place.

    Interior: the per-vector table of ``interior_table`` (C_k = Qbar exactly).  Near a
    surface (truncated family): the same constants, scaled by energy factors G^b from
    uniform strains along x and y (ellipse rule, as ``laminate.surface_correction`` but with
    the calibrated energy), and the exact-dilatation weights.  Sets ``system.wd``,
    ``system.bond_energy_coeff`` (c_kj G^b) and ``system.kb`` = 2 G^b (c_kj + c_jk)/|xi|;
    kinds, failure classes and weights are unchanged; the tables go to
    ``system.calibration``.  With ``check`` it refuses (ConfigurationError on
    'bond_constants') a configuration that is not stable (bulk symbol, probe plate).
    """
    N = system.n_points
    dx = _grid_spacing(fam)
    m = round(fam.horizon / dx, 9)
    tol = round(_tolerance_of(system.kind, fam, phi), 9)
    phi_r = round(float(phi), 12)
    if check:  # first, before this body's arrays are allocated: the probe plate has its own
        bulk = bulk_symbol_min(material, phi_r, m, tol)
        if bulk < -STABILITY_TOL:
            raise ConfigurationError(
                "bond_constants",
                f"calibrated constants are unstable for fibre axis {np.degrees(phi) % 180:.2f} deg from +x "
                f"(interior lattice operator has a negative eigenvalue, {bulk:.3g} relative); use bond_constants = 'study'",
            )
        lam = probe_stability(material, phi_r, m, tol)
        if lam["negative"] > 0:
            raise ConfigurationError(
                "bond_constants",
                f"calibrated constants are unstable for fibre axis {np.degrees(phi) % 180:.2f} deg from +x "
                f"(probe plate with grips and a hole: {lam['negative']} negative stiffness eigenvalues); "
                f"use bond_constants = 'study'",
            )
    vecs, c_tab, c_study, kind_tab, D_int, r = interior_table(material, phi_r, m, tol)
    n = 2 * r + 1
    lookup = np.full(n * n, -1, dtype=np.int64)
    lookup[(vecs[:, 0] + r) * n + (vecs[:, 1] + r)] = np.arange(len(vecs))
    # lattice vector of every bond, one int32 column at a time (the build's memory peak)
    ix = np.rint(fam.xi[:, 0] / dx).astype(np.int32)
    ix += r
    ix *= n
    iy = np.rint(fam.xi[:, 1] / dx).astype(np.int32)
    ix += iy + r
    del iy
    idx = lookup[ix]
    del ix
    if np.any(idx < 0):
        raise ConfigurationError("bond_constants", "calibration needs a uniform square grid (a bond is off the lattice)")
    c_int = c_tab[idx]
    del idx
    system.wd = None  # replaced below; freed first (the build's memory peak)
    wd, D = exact_dilatation_weights(fam, system.weight, system.dd, N)
    system.wd = wd
    d = fam.direction
    h = np.empty((N, 3))
    for comp, gc in enumerate((lambda: d[:, 0] ** 2, lambda: d[:, 1] ** 2, lambda: d[:, 0] * d[:, 1])):
        h[:, comp] = system.dd * np.bincount(fam.owner, weights=wd * gc(), minlength=N)  # g of strain_projector
    Qb = material.Qbar(phi)
    a = system.constants.a
    S = np.ones((N, 2))
    for comp in (0, 1):
        pd = np.bincount(fam.owner, weights=c_int * d[:, comp] ** 4, minlength=N)  # c g_comp^2
        target = 0.5 * Qb[comp, comp] - a * h[:, comp] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            S[:, comp] = np.where((pd > 0) & (target > 0), target / pd, 1.0)
    i = fam.owner
    if surface == "harmonic":
        # per-point multiplicative modulation of the interior constants,
        # c_kj = c_int (alpha_0 + alpha_c2 cos 2psi + alpha_s2 sin 2psi + alpha_c4 cos 4psi + alpha_s4 sin 4psi),
        # fitted so that C_k = Qbar (least squares), minimum change from alpha = (1, 0, 0, 0, 0)
        B = bond_basis(fam, system.kind, phi)[:, 2:]
        one = np.zeros((N, 5))
        one[:, 0] = 1.0
        fam_fit = fam
        _, cmod, _ = solve_constants(fam_fit, system.kind, phi, system.weight, wd, a, system.dd, Qb, one, N,
                                     basis=c_int[:, None] * B, scale=np.ones(fam.n_bonds))
        c = cmod
        S = None
    else:
        # own-point factors (the energy form allows c_kj != c_jk; kb uses their sum)
        c = ellipse_rule_of_points(np.ascontiguousarray(S[:, 0]), np.ascontiguousarray(S[:, 1]), i, fam.neighbours, fam.direction, False)
        c *= c_int  # G^b c_int
    del c_int
    system.bond_energy_coeff = c
    system.kb = None
    rev = getattr(system, "reverse", None)
    kb = c[fam.reverse() if rev is None else rev]  # 2 (c_kj + c_jk) / |xi|, in place
    kb += c
    kb /= fam.length
    kb *= 2.0
    system.kb = kb
    system.calibration = {
        "method": "interior table + energy surface factors",
        "vectors": vecs,
        "c": c_tab,
        "c_study": c_study,
        "energy_factors": S,
        "dilatation_factors": D,
        "phi": float(phi),
        "horizon_factor": float(m),
        "tolerance": float(tol),
    }


# --------------------------------------------------------------------------- stability


def _grid_spacing(fam: Family) -> float:
    return float(fam.length.min())


def _tolerance_of(kind: np.ndarray, fam: Family, phi: float) -> float:
    """A tolerance (rad) that classifies the lattice bonds as ``kind`` does: the largest
    off-axis angle of a fibre or matrix bond, plus a hair."""
    d = fam.direction
    n = np.array([np.cos(phi), np.sin(phi)])
    m = np.array([-np.sin(phi), np.cos(phi)])
    af = np.arccos(np.clip(np.abs(d @ n), 0, 1))
    am = np.arccos(np.clip(np.abs(d @ m), 0, 1))
    off = np.concatenate([af[kind == FIBRE], am[kind == MATRIX], [0.0]])
    return float(off.max() + 1e-6)


def bulk_symbol_min(material, phi: float, horizon_factor: float, tolerance: float, nq: int = 48) -> float:
    """Smallest eigenvalue of the Fourier symbol K(q) of the interior lattice operator of
    the calibrated model over a grid of wave vectors in the Brillouin zone, relative to the
    largest.  Negative means a growing mode in the bulk (unstable constants).

    For u_k = U exp(i q.x_k): s_b = e.U (exp(i q.xi) - 1)/|xi|, theta = dd sum wd s_b, and
    the energy per point a |theta|^2 + sum_b c_b |s_b|^2 = U* K(q) U.
    """
    vecs, c, _, _, D, _ = interior_table(material, phi, horizon_factor, tolerance)
    xi = vecs.astype(float)
    L = np.hypot(xi[:, 0], xi[:, 1])
    e = xi / L[:, None]
    f = partial_volume(L, horizon_factor, 1.0)
    dd = 2.0 / (np.pi * horizon_factor**2)
    wd = D * f
    Q = material.Q()
    a = 0.5 * (Q[2] - Q[3])
    qs = np.linspace(-np.pi, np.pi, nq, endpoint=False) + np.pi / nq
    QX, QY = np.meshgrid(qs, qs)
    q = np.column_stack([QX.ravel(), QY.ravel()])
    ph = np.exp(1j * q @ xi.T) - 1.0
    v = (dd * (ph * (wd / L))[:, :, None] * e[None, :, :]).sum(axis=1)
    K = np.einsum("qb,bi,bj->qij", np.abs(ph) ** 2 * (c / L**2), e, e) + a * np.einsum("qi,qj->qij", v.conj(), v)
    ev = np.linalg.eigvalsh(0.5 * (K + K.conj().transpose(0, 2, 1)))
    return float(ev.min() / ev.max())


def tangent_stiffness(system: BondSystem, fam: Family) -> sp.csr_matrix:
    """Assembled linear stiffness K = -d(force density)/du at u = 0 (2N x 2N, dof 2k+c),
    from the force of ``laminate.force_kernel`` linearised (Lambda = 1, y/|y| = e)."""
    N, nb = system.n_points, fam.n_bonds
    own, nbr = fam.owner.astype(np.int64), fam.neighbours.astype(np.int64)
    e, L = fam.direction, fam.length
    rows = np.repeat(np.arange(nb), 4)
    cols = np.column_stack([2 * nbr, 2 * nbr + 1, 2 * own, 2 * own + 1]).ravel()
    vals = (np.column_stack([e[:, 0], e[:, 1], -e[:, 0], -e[:, 1]]) / L[:, None]).ravel()
    S = sp.csr_matrix((vals, (rows, cols)), shape=(nb, 2 * N))  # s = S u
    Th = sp.csr_matrix((system.dd * system.wd, (own, np.arange(nb))), shape=(N, nb))  # theta = Th s
    ar = np.arange(nb)
    OwNb = sp.csr_matrix((np.ones(2 * nb), (np.r_[ar, ar], np.r_[own, nbr])), shape=(nb, N))
    Fm = sp.csr_matrix(
        (np.column_stack([e[:, 0], e[:, 1]]).ravel(), (np.column_stack([2 * own, 2 * own + 1]).ravel(), np.repeat(ar, 2))),
        shape=(2 * N, nb),
    )
    q = sp.diags(system.A * system.wd / L) @ (OwNb @ (Th @ S)) + sp.diags(system.kb) @ S
    return (-(Fm @ q)).tocsr()


def stiffness_spectrum(K: sp.spmatrix, free: np.ndarray) -> dict:
    """Inertia and extreme eigenvalues of K restricted to the free dofs (Dirichlet grips).

    The number of negative eigenvalues is read from the pivots of an LU factorisation
    without pivoting (Sylvester's law of inertia: for symmetric K the pivots are the D of
    L D L^T); the eigenvalue closest to zero (or the most negative) from ARPACK in
    shift-invert mode."""
    from scipy.sparse.linalg import eigsh, splu

    idx = np.flatnonzero(free.ravel())
    Kf = K[idx][:, idx]
    Kf = (0.5 * (Kf + Kf.T)).tocsc()
    lu = splu(Kf, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    neg = int(np.count_nonzero(lu.U.diagonal() < 0))
    lmax = float(eigsh(Kf, k=1, which="LA", return_eigenvectors=False, tol=1e-3)[0])
    sigma = -lmax if neg else 0.0
    lmin = float(eigsh(Kf, k=1, sigma=sigma, which="LM", return_eigenvectors=False)[0])
    return {"negative": neg, "lambda_min": lmin, "lambda_max": lmax, "ratio": lmin / lmax, "positive_definite": neg == 0 and lmin > 0}


def plate_stability(system: BondSystem, fam: Family, region: np.ndarray) -> dict:
    """Spectrum of the assembled stiffness with the fictitious layers held (MATERIAL
    points free): positive definite or not, smallest/largest eigenvalue."""
    from .body import MATERIAL

    K = tangent_stiffness(system, fam)
    free = np.repeat((region == MATERIAL)[:, None], 2, axis=1)
    return stiffness_spectrum(K, free)


def probe_plate(material, phi: float, horizon_factor: float, tolerance: float, bond_constants: str,
                horizons: float = 8.0, hole_horizons: float = 3.0, method=None):
    """A small plate (``horizons`` horizons square, dx = 1) with a fixed bottom and a moving
    top grip and a central hole, assembled as ``scenarios.common.assemble`` does
    (``method`` replaces ``calibrate`` for the comparison of alternatives)."""
    from .body import FIXED, MOVING, rectangle, remove_disc
    from .family import build_family
    from .laminate import build_bond_system

    n = int(round(horizons * horizon_factor))
    body = rectangle(float(n), float(n), n, n, 1.0, horizon_factor, {"bottom": FIXED, "top": MOVING})
    body = remove_disc(body, (0.5 * n, 0.5 * n), hole_horizons * horizon_factor)
    fam = build_family(body.x, horizon_factor, 1.0)
    system = build_bond_system(material, body, fam, phi, tolerance, True, horizon_factor)
    if method is not None:
        method(system, fam, material, phi)
    elif bond_constants == "calibrated":
        calibrate(system, fam, material, phi, check=False)
    return body, fam, system


@lru_cache(maxsize=256)
def probe_stability(material, phi: float, horizon_factor: float, tolerance: float) -> dict:
    """``plate_stability`` of the calibrated probe plate (cached per configuration)."""
    body, fam, system = probe_plate(material, phi, horizon_factor, tolerance, "calibrated")
    return plate_stability(system, fam, body.region)
