"""The OSB-PD laminate model of Oterkus & Madenci (MODEL.md, "OSB-PD laminate theory").

Setup is numpy over flat bond arrays; the hot loops are the numba kernels at the bottom
(``dilatation_kernel``, ``force_kernel``), each citing the equation it implements.

Energy of point k (the model's own strain-energy density, from which the force state
follows by differentiation):

    W_k = a theta_k^2 + delta * sum_j G^b_kj b_kj s_kj^2 |xi_kj| w_kj
    theta_k = d delta sum_j G^d_kj s_kj Lambda_kj w_kj
    b_kj = bFT + muF bF_k + muT bT_k

with w_kj = (partial-volume factor) * V_j, and G^d, G^b the surface-correction factors of
the bond (1 without correction).  Differentiating the total energy sum_k W_k V_k gives the
pairwise force density along the deformed bond,

    f_kj = [ 2 delta a d G^d Lambda/|xi| (theta_k + theta_j) + 2 delta G^b (b_kj + b_jk) s ] w_kj,

which is MODEL.md's t_kj - t_jk with the surface correction applied.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .body import Body
from .failure import critical_stretch_tables, damage_kernel, failure_classes
from .family import ARBITRARY, FIBRE, MATRIX, Family, bond_kinds, lattice_directions
from .stencil import StencilLayout, failure_bounds, gather_force, scatter_displacement, stencil_dilatation_kernel, stencil_force_kernel

#: uniform strain used to derive the surface-correction factors (MODEL.md)
CORRECTION_STRAIN = 1.0e-3


class ConfigurationError(ValueError):
    """A setting that the model cannot run with; the message names the field."""

    def __init__(self, field_name: str, message: str):
        self.field = field_name
        super().__init__(f"{field_name}: {message}")


@dataclass
class LaminateConstants:
    """The model parameters of MODEL.md for one body (per point where they vary)."""

    a: float  # MPa, (Q12 - Q66)/2
    d: float  # 1/mm^4, 2/(pi h delta^3)
    bFT: float  # MPa/mm^4, 6 Q66/(pi h delta^4)
    bF: np.ndarray  # (N,) MPa/mm^4
    bT: np.ndarray  # (N,) MPa/mm^4
    horizon: float


@dataclass
class BondSystem:
    """Flat arrays the kernels run over; built once, mutated only in ``intact``."""

    x: np.ndarray  # (N, 2) reference positions, mm
    offsets: np.ndarray  # (N+1,) int64
    neighbours: np.ndarray  # (nb,) int32
    weight: np.ndarray  # (nb,) partial volume * V_j, mm^3 (damage bookkeeping)
    wd: np.ndarray  # (nb,) G^d * weight: dilatation weight
    kb: np.ndarray  # (nb,) 2 delta G^b (b_kj + b_jk) weight: bond stiffness, N/mm^3
    kind: np.ndarray  # (nb,) int8 FIBRE / MATRIX / ARBITRARY
    fail_class: np.ndarray  # (nb,) int8
    intact: np.ndarray  # (nb,) uint8
    s_tension: np.ndarray  # (3,) critical stretch in tension per failure class
    s_compression: np.ndarray  # (3,) critical stretch (magnitude) in compression
    A: float  # 2 delta a d
    dd: float  # d delta
    constants: LaminateConstants
    point_factors: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return len(self.x)

    @property
    def n_bonds(self) -> int:
        return len(self.neighbours)


# --------------------------------------------------------------------------- setup


def fibre_bond_check(phi: float, horizon_factor: float, tolerance: float) -> None:
    """Refuse a fibre angle whose interior family holds no fibre or no matrix bond inside
    the tolerance, and say which horizon factor or tolerance would work."""
    dirs = lattice_directions(horizon_factor)
    kinds = bond_kinds(dirs, phi, tolerance)
    missing = [name for code, name in ((FIBRE, "fibre"), (MATRIX, "matrix")) if not np.any(kinds == code)]
    if not missing:
        return
    # suggestions: the smallest horizon factor (same tolerance), the smallest tolerance
    # (same horizon) that give both kinds
    ok_m = next(
        (m for m in np.arange(3.0, 8.01, 1.0) if _has_both(lattice_directions(m), phi, tolerance)), None
    )
    angles = _offaxis_angles(dirs, phi)
    tol_needed = np.degrees(max(angles)) + 0.01
    hint = []
    if ok_m is not None:
        hint.append(f"--horizon-factor {ok_m:g}")
    hint.append(f"--tolerance {tol_needed:.2f}")
    raise ConfigurationError(
        "fiber_angle_deg",
        f"fibre angle {np.degrees(phi) % 180:.2f} deg (from +x) leaves no {' and no '.join(missing)} "
        f"bond within +/-{np.degrees(tolerance):g} deg in a horizon of {horizon_factor:g} dx "
        f"(bond directions on the grid are discrete); use " + " or ".join(hint),
    )


def _has_both(dirs, phi, tol):
    k = bond_kinds(dirs, phi, tol)
    return np.any(k == FIBRE) and np.any(k == MATRIX)


def _offaxis_angles(dirs, phi):
    """Smallest angle of any bond to the fibre axis, and to the transverse axis (rad)."""
    n = np.array([np.cos(phi), np.sin(phi)])
    m = np.array([-np.sin(phi), np.cos(phi)])
    af = np.arccos(np.clip(np.abs(dirs @ n), 0, 1)).min()
    am = np.arccos(np.clip(np.abs(dirs @ m), 0, 1)).min()
    return af, am


def laminate_constants(material, body: Body, fam: Family, kind: np.ndarray) -> LaminateConstants:
    """a, d, bFT, and per-point bF, bT (MODEL.md eqs. for the parameters).

    bF_k and bT_k divide by the sum of |xi| V over the fibre (matrix) bonds that exist in
    k's family.  Where that sum is zero (a point with no such bond, e.g. in a corner) the
    constant is set to 0: there is no bond it would act on, so nothing divides by zero.
    """
    Q11, Q22, Q12, Q66 = material.Q()
    h, delta = body.thickness, fam.horizon
    a = 0.5 * (Q12 - Q66)
    d = 2.0 / (np.pi * h * delta**3)
    bFT = 6.0 * Q66 / (np.pi * h * delta**4)
    lv = fam.length * fam.volume_fraction * body.volume
    N = body.n_points
    SF = np.bincount(fam.owner, weights=np.where(kind == FIBRE, lv, 0.0), minlength=N)
    ST = np.bincount(fam.owner, weights=np.where(kind == MATRIX, lv, 0.0), minlength=N)
    with np.errstate(divide="ignore", invalid="ignore"):
        bF = np.where(SF > 0, (Q11 - Q12 - 2 * Q66) / (2 * delta * SF), 0.0)
        bT = np.where(ST > 0, (Q22 - Q12 - 2 * Q66) / (2 * delta * ST), 0.0)
    return LaminateConstants(a, d, bFT, bF, bT, delta)


def bond_constant(c: LaminateConstants, fam: Family, kind: np.ndarray) -> np.ndarray:
    """b_kj = bFT + muF bF_k + muT bT_k for every directed bond k->j."""
    b = np.full(fam.n_bonds, c.bFT)
    own = fam.owner
    b += np.where(kind == FIBRE, c.bF[own], 0.0)
    b += np.where(kind == MATRIX, c.bT[own], 0.0)
    return b


def strain_projector(direction: np.ndarray) -> np.ndarray:
    """g with s = g . (eps_xx, eps_yy, gamma_xy) for a small uniform strain."""
    nx, ny = direction[:, 0], direction[:, 1]
    return np.column_stack([nx * nx, ny * ny, nx * ny])


def point_stiffness(
    fam: Family, weight_d: np.ndarray, bond_energy_coeff: np.ndarray, a: float, dd: float, n_points: int
) -> np.ndarray:
    """Effective 3x3 stiffness of each point from its own energy W_k under uniform strain.

    With s = g.eps (g = strain_projector) and Lambda = 1 to first order,
    theta_k = h_k.eps, h_k = dd sum_j wd g, and W_k = 1/2 eps^T C_k eps with
    C_k = 2 a h_k h_k^T + 2 delta sum_j (G^b b w |xi|) g g^T.
    ``bond_energy_coeff`` is delta G^b b w |xi| per bond.
    """
    g = strain_projector(fam.direction)
    h = np.zeros((n_points, 3))
    for c in range(3):
        h[:, c] = dd * np.bincount(fam.owner, weights=weight_d * g[:, c], minlength=n_points)
    C = 2.0 * a * h[:, :, None] * h[:, None, :]
    for p in range(3):
        for q in range(p, 3):
            v = 2.0 * np.bincount(fam.owner, weights=bond_energy_coeff * g[:, p] * g[:, q], minlength=n_points)
            C[:, p, q] += v
            if q != p:
                C[:, q, p] += v
    return C


@njit(cache=True)
def ellipse_rule_of_points(px, py, owner, neighbours, direction, mean):
    """Bond factor 1/sqrt((n_x/f_x)^2 + (n_y/f_y)^2) from factors f_x, f_y along x and y
    (Madenci & Oterkus 2014, eq. 4.31), taken from the per-point factors px, py as the mean
    of the bond's two points (``mean``) or the owner's alone; one pass, no temporaries."""
    nb = len(owner)
    out = np.empty(nb)
    for b in range(nb):
        i = owner[b]
        if mean:
            j = neighbours[b]
            fx = 0.5 * (px[i] + px[j])
            fy = 0.5 * (py[i] + py[j])
        else:
            fx = px[i]
            fy = py[i]
        out[b] = 1.0 / np.sqrt((direction[b, 0] / fx) ** 2 + (direction[b, 1] / fy) ** 2)
    return out


def surface_correction(material, body: Body, fam: Family, b: np.ndarray, c: LaminateConstants, phi: float):
    """Bond factors G^d (dilatation) and G^b (bond stiffness) from this model's own
    dilatation and strain energy under uniform strains along x and y (MODEL.md, "Surface
    correction").

    For a uniaxial strain eps0 along x the continuum dilatation is eps0 and the continuum
    energy density 1/2 Qbar11 eps0^2, of which a*theta^2 = a eps0^2 is carried by the
    dilatation term once theta is corrected; the bond term must carry the rest,
    (1/2 Qbar11 - a) eps0^2.  Point factors are continuum / PD of each part; a bond takes
    the mean of its two points' factors, combined over its direction by the ellipse rule.
    Deriving the energy factor from the bond-based energy instead is the known bug noted in
    MODEL.md (right only at nu = 1/4).
    """
    N = body.n_points
    Qb = material.Qbar(phi)
    w = fam.volume_fraction * body.volume
    direction = fam.direction
    dd = c.d * c.horizon
    eps0 = CORRECTION_STRAIN
    factors = {}
    blw = b * fam.length * w  # per-bond energy weight, one temporary for both axes
    for comp, axis in ((0, "x"), (1, "y")):
        s = eps0 * direction[:, comp] ** 2  # stretch of each bond under eps0 along the axis
        theta = dd * np.bincount(fam.owner, weights=w * s, minlength=N)
        wbond = c.horizon * np.bincount(fam.owner, weights=blw * s * s, minlength=N)
        target = (0.5 * Qb[comp, comp] - c.a) * eps0**2
        with np.errstate(divide="ignore", invalid="ignore"):
            Dk = np.where(theta > 0, eps0 / theta, 1.0)
            Sk = np.where(wbond > 0, target / wbond, 1.0)
        factors["dilatation_" + axis] = Dk
        factors["energy_" + axis] = Sk
        del s
    del blw
    i, j = fam.owner, fam.neighbours
    Gd = ellipse_rule_of_points(factors["dilatation_x"], factors["dilatation_y"], i, j, direction, True)
    Gb = ellipse_rule_of_points(factors["energy_x"], factors["energy_y"], i, j, direction, True)
    return Gd, Gb, factors


def build_bond_system(
    material,
    body: Body,
    fam: Family,
    phi: float,
    tolerance: float,
    surface_corr: bool = True,
    horizon_factor: float | None = None,
) -> BondSystem:
    """Assemble the flat arrays of the OSB laminate model for a body and its family."""
    if material.anisotropic and horizon_factor is not None:
        fibre_bond_check(phi, horizon_factor, tolerance)
    kind = bond_kinds(fam.direction, phi, tolerance) if material.anisotropic else np.full(fam.n_bonds, ARBITRARY, np.int8)
    c = laminate_constants(material, body, fam, kind)
    b = bond_constant(c, fam, kind)
    w = fam.volume_fraction * body.volume
    if surface_corr:
        Gd, Gb, factors = surface_correction(material, body, fam, b, c, phi)
    else:
        Gd = Gb = np.ones(fam.n_bonds)
        factors = {}
    rev = fam.reverse().astype(np.int32)
    kb = b[rev]  # 2 delta G^b (b_kj + b_jk) w, in place: the build's memory peak
    kb += b
    kb *= Gb
    kb *= w
    kb *= 2.0 * c.horizon
    s_t, s_c = critical_stretch_tables(material)
    fail_class = failure_classes(kind, body.region, fam.owner, fam.neighbours)
    system = BondSystem(
        x=body.x,
        offsets=fam.offsets,
        neighbours=fam.neighbours,
        weight=w,
        wd=Gd * w,
        kb=kb,
        kind=kind,
        fail_class=fail_class,
        intact=np.ones(fam.n_bonds, dtype=np.uint8),
        s_tension=s_t,
        s_compression=s_c,
        A=2.0 * c.horizon * c.a * c.d,
        dd=c.d * c.horizon,
        constants=c,
        point_factors=factors,
    )
    b *= Gb  # delta G^b b w |xi| for point_stiffness, in place
    b *= w
    b *= fam.length
    b *= c.horizon
    system.bond_energy_coeff = b
    system.reverse = rev  # bond j->k of each bond k->j
    return system


def effective_stiffness(system: BondSystem, fam: Family) -> np.ndarray:
    """(N, 3, 3) effective stiffness of every point of an assembled system, MPa."""
    return point_stiffness(fam, system.wd, system.bond_energy_coeff, system.constants.a, system.dd, system.n_points)


def fictitious_density(system: BondSystem, extra: float = 0.0) -> np.ndarray:
    """ADR fictitious density per point, lambda_ii >= 1/4 dt^2 sum_j |K_ij| (Kilic &
    Madenci 2010, eq. 21), with dt = 1, from a Gershgorin bound of the linearised
    stiffness built from absolute values, so it stays positive even where a bond
    stiffness (bFT + bT) is negative.

    Bond term: row sum of |kb/|xi| e e^T| <= (1 + sqrt2)/2 |kb|/|xi|, counted twice for
    the diagonal.  Dilatation term: |A wd/|xi|| times the 1-norm of d(theta_k + theta_j)/du,
    at most 2 sqrt2 (SB_k + SB_j) with SB_k = dd sum |wd|/|xi|.  ``extra`` adds a
    per-point stiffness (contact), N/mm^3 per mm.
    """
    return _fictitious_density(system.x, system.offsets, system.neighbours, system.wd, system.kb, system.A, system.dd, float(extra))


@njit(cache=True)
def _fictitious_density(x, offsets, neighbours, wd, kb, A, dd, extra):
    """The bound of ``fictitious_density`` in two passes over the bonds, no temporaries."""
    n = len(offsets) - 1
    SB = np.zeros(n)
    for k in range(n):
        acc = 0.0
        for b in range(offsets[k], offsets[k + 1]):
            j = neighbours[b]
            L0 = np.sqrt((x[j, 0] - x[k, 0]) ** 2 + (x[j, 1] - x[k, 1]) ** 2)
            acc += abs(wd[b]) / L0
        SB[k] = dd * acc
    lam = np.empty(n)
    c_bond = 1.0 + np.sqrt(2.0)
    c_dil = 2.0 * np.sqrt(2.0)
    for k in range(n):
        bond = 0.0
        dil = 0.0
        for b in range(offsets[k], offsets[k + 1]):
            j = neighbours[b]
            L0 = np.sqrt((x[j, 0] - x[k, 0]) ** 2 + (x[j, 1] - x[k, 1]) ** 2)
            bond += abs(kb[b]) / L0
            dil += abs(A * wd[b]) / L0 * (SB[k] + SB[j])
        lam[k] = 0.25 * (c_bond * bond + c_dil * dil + extra)
    return lam


# --------------------------------------------------------------------------- kernels


@njit(parallel=True, fastmath=True, cache=True)
def dilatation_kernel(x, u, offsets, neighbours, wd, kb, fail_class, s_t, s_c, intact, dd, check_failure, theta, n_broken):
    """theta_k = d delta sum_j G^d s_kj Lambda_kj w_kj (MODEL.md "Dilatation"), breaking
    first every intact bond whose stretch passes its critical value (MODEL.md "Failure":
    s > s_t or s < -s_c of its class).

    A broken bond keeps its slot with zero weights (wd = kb = 0), so the loops carry no
    branch on ``intact``; bond k->j and j->k see the same stretch, so both ends break in
    the same step without any shared write.  ``tiny`` keeps a broken bond whose two points
    coincide from making 0/0."""
    n = len(offsets) - 1
    tiny = 1e-300
    for k in prange(n):
        xk0 = x[k, 0]
        xk1 = x[k, 1]
        uk0 = u[k, 0]
        uk1 = u[k, 1]
        acc = 0.0
        broke = 0
        for b in range(offsets[k], offsets[k + 1]):
            j = neighbours[b]
            e0 = x[j, 0] - xk0
            e1 = x[j, 1] - xk1
            y0 = e0 + u[j, 0] - uk0
            y1 = e1 + u[j, 1] - uk1
            L0 = np.sqrt(e0 * e0 + e1 * e1)
            L = np.sqrt(y0 * y0 + y1 * y1) + tiny
            s = (L - L0) / L0
            if check_failure:
                fc = fail_class[b]
                if (s > s_t[fc] or s < -s_c[fc]) and intact[b] != 0:
                    intact[b] = 0
                    wd[b] = 0.0
                    kb[b] = 0.0
                    broke += 1
            lam = (y0 * e0 + y1 * e1) / (L * L0)
            acc += wd[b] * s * lam
        theta[k] = dd * acc
        n_broken[k] += broke


@njit(parallel=True, fastmath=True, cache=True)
def force_kernel(x, u, offsets, neighbours, wd, kb, theta, A, force):
    """Internal force density of every point, N/mm^3 (MODEL.md "Force density" and
    "Equation of motion"): sum_j (t_kj - t_jk) V_j =
    sum_j [A G^d Lambda/|xi| (theta_k + theta_j) + 2 delta G^b (b_kj + b_jk) s] w y/|y|,
    with A = 2 delta a d; kb holds the bracketed bond term times w; broken bonds have
    wd = kb = 0."""
    n = len(offsets) - 1
    tiny = 1e-300
    for k in prange(n):
        xk0 = x[k, 0]
        xk1 = x[k, 1]
        uk0 = u[k, 0]
        uk1 = u[k, 1]
        thk = theta[k]
        f0 = 0.0
        f1 = 0.0
        for b in range(offsets[k], offsets[k + 1]):
            j = neighbours[b]
            e0 = x[j, 0] - xk0
            e1 = x[j, 1] - xk1
            y0 = e0 + u[j, 0] - uk0
            y1 = e1 + u[j, 1] - uk1
            L0 = np.sqrt(e0 * e0 + e1 * e1)
            L = np.sqrt(y0 * y0 + y1 * y1) + tiny
            s = (L - L0) / L0
            lam = (y0 * e0 + y1 * e1) / (L * L0)
            t = (A * wd[b] * lam / L0 * (thk + theta[j]) + kb[b] * s) / L
            f0 += t * y0
            f1 += t * y1
        force[k, 0] = f0
        force[k, 1] = f1


# --- pair kernels: every undirected bond once, forces scattered to both ends ----------
#
# The bond geometry (xi, y, |xi|, |y|, s) is written out in each kernel on purpose: an
# inline njit helper returning it as a tuple measured 25 % slower (bench/tension.py on a
# variant that was not kept: 15.8 s against 12.6 s).  The directed kernels above are the reference the pair kernels
# are tested against (tests/unit/test_laminate.py).
#
# Bond k->j and j->k carry the same weights (wd, kb symmetric) and the same stretch, so
# one evaluation serves both ends: half the arithmetic and half the bond data.  Points
# are sorted by grid row; rows are grouped in stripes at least one bond reach tall, so a
# stripe's bonds only touch itself and its two neighbours.  Stripes s = 0, 1, 2 (mod 3)
# run in three phases, each phase's stripes in parallel: no two threads write one point,
# and the order in which any point receives its contributions is fixed by the stripes,
# not by the thread count (same bits with any NUMBA_NUM_THREADS).


@njit(parallel=True, fastmath=True, cache=True)
def pair_dilatation_kernel(x, u, poff, pnbr, pwd, pkb, pfail, s_t, s_c, pintact, dd, check_failure, theta, n_broken, stripe_start, phase_ptr, phase_stripes):
    """theta_k = d delta sum_j G^d s_kj Lambda_kj w_kj over the pair list (MODEL.md
    "Dilatation"), breaking first every intact bond past its critical stretch (MODEL.md
    "Failure"); a broken pair keeps its slot with zero weights."""
    n = len(theta)
    theta[:] = 0.0
    tiny = 1e-300
    # no bond of any class breaks inside (-s_c.min(), s_t.min()): one compare per bond
    s_lo = -s_c.min()
    s_hi = s_t.min()
    for p in range(3):
        for q in prange(phase_ptr[p + 1] - phase_ptr[p]):
            st = phase_stripes[phase_ptr[p] + q]
            for k in range(stripe_start[st], stripe_start[st + 1]):
                xk0 = x[k, 0]
                xk1 = x[k, 1]
                uk0 = u[k, 0]
                uk1 = u[k, 1]
                acc = 0.0
                for b in range(poff[k], poff[k + 1]):
                    j = pnbr[b]
                    e0 = x[j, 0] - xk0
                    e1 = x[j, 1] - xk1
                    y0 = e0 + u[j, 0] - uk0
                    y1 = e1 + u[j, 1] - uk1
                    L0 = np.sqrt(e0 * e0 + e1 * e1)
                    L = np.sqrt(y0 * y0 + y1 * y1) + tiny
                    s = (L - L0) / L0
                    if check_failure and (s > s_hi or s < s_lo):
                        fc = pfail[b]
                        if (s > s_t[fc] or s < -s_c[fc]) and pintact[b] != 0:
                            pintact[b] = 0
                            pwd[b] = 0.0
                            pkb[b] = 0.0
                            n_broken[k] += 1
                            n_broken[j] += 1
                    c = pwd[b] * s * (y0 * e0 + y1 * e1) / (L * L0)
                    acc += c
                    theta[j] += c
                theta[k] += acc
    for k in range(n):
        theta[k] *= dd


@njit(parallel=True, fastmath=True, cache=True)
def pair_force_kernel(x, u, poff, pnbr, pwd, pkb, theta, A, force, stripe_start, phase_ptr, phase_stripes):
    """Internal force density, N/mm^3 (MODEL.md "Force density", "Equation of motion"):
    f_kj = [A G^d Lambda/|xi| (theta_k + theta_j) + 2 delta G^b (b_kj + b_jk) s] w y/|y|
    added to k and subtracted from j (the pair force is antisymmetric)."""
    force[:, :] = 0.0
    tiny = 1e-300
    for p in range(3):
        for q in prange(phase_ptr[p + 1] - phase_ptr[p]):
            st = phase_stripes[phase_ptr[p] + q]
            for k in range(stripe_start[st], stripe_start[st + 1]):
                xk0 = x[k, 0]
                xk1 = x[k, 1]
                uk0 = u[k, 0]
                uk1 = u[k, 1]
                thk = theta[k]
                f0 = 0.0
                f1 = 0.0
                for b in range(poff[k], poff[k + 1]):
                    j = pnbr[b]
                    e0 = x[j, 0] - xk0
                    e1 = x[j, 1] - xk1
                    y0 = e0 + u[j, 0] - uk0
                    y1 = e1 + u[j, 1] - uk1
                    L0 = np.sqrt(e0 * e0 + e1 * e1)
                    L = np.sqrt(y0 * y0 + y1 * y1) + tiny
                    s = (L - L0) / L0
                    lam = (y0 * e0 + y1 * e1) / (L * L0)
                    t = (A * pwd[b] * lam / L0 * (thk + theta[j]) + pkb[b] * s) / L
                    g0 = t * y0
                    g1 = t * y1
                    f0 += g0
                    f1 += g1
                    force[j, 0] -= g0
                    force[j, 1] -= g1
                force[k, 0] += f0
                force[k, 1] += f1


@njit(cache=True)
def _pair_counts(offsets, neighbours, row):
    """Pairs (j > k) per point and the largest row distance of a bond, no temporaries."""
    n = len(offsets) - 1
    counts = np.zeros(n, dtype=np.int64)
    reach = 0
    for k in range(n):
        for b in range(offsets[k], offsets[k + 1]):
            j = neighbours[b]
            if j > k:
                counts[k] += 1
            d = abs(row[j] - row[k])
            if d > reach:
                reach = d
    return counts, reach


def pair_layout(system: BondSystem):
    """The pair list (bonds k->j with j > k) and the stripe colouring, or None where the
    points are not sorted by grid row."""
    y = system.x[:, 1]
    dx = np.min(np.diff(np.unique(np.round(y, 9)))) if system.n_points > 1 else 1.0
    row = np.round((y - y.min()) / dx).astype(np.int64)
    if np.any(np.diff(row) < 0):
        return None
    counts, reach = _pair_counts(system.offsets, system.neighbours, row)
    stripe = row // max(int(reach), 1)
    n_stripes = int(stripe.max()) + 1
    stripe_start = np.searchsorted(stripe, np.arange(n_stripes + 1)).astype(np.int64)
    phases = [np.arange(p, n_stripes, 3, dtype=np.int64) for p in range(3)]
    phase_ptr = np.array([0] + list(np.cumsum([len(ph) for ph in phases])), dtype=np.int64)
    poff = np.zeros(system.n_points + 1, dtype=np.int64)
    np.cumsum(counts, out=poff[1:])
    own = np.repeat(np.arange(system.n_points, dtype=np.int32), np.diff(system.offsets))
    up = system.neighbours > own
    del own
    return {
        "up": up,
        "poff": poff,
        "pnbr": np.ascontiguousarray(system.neighbours[up]),
        "stripe_start": stripe_start,
        "phase_ptr": phase_ptr,
        "phase_stripes": np.concatenate(phases),
    }


class InternalForce:
    """Callable evaluating the internal force density of a BondSystem for displacements u.

    Three interchangeable layouts of the same equations, fastest first:

    * ``stencil`` (``perilam.stencil``): points on one square grid, every undirected bond
      as (lattice offset, slot), loops over contiguous slots in SIMD, no index arrays;
    * ``pairs``: each undirected bond once from a CSR pair list (points in grid-row order);
    * ``directed``: the reference kernels over the directed CSR family.

    The first two run on float32 copies of the bond weights with broken bonds zeroed
    (sums in float64); ``system.intact`` (directed, used by damage, checkpoints and
    reports) is kept in step by ``sync_intact()``, and ``refresh()`` rebuilds the copies
    from it after a restart.  ``layout`` = "auto" takes the fastest that applies;
    "stencil", "pairs" or "directed" ask for one (falling back down the list where it does
    not apply); ``layout_name`` says which one runs."""

    LAYOUTS = ("auto", "stencil", "pairs", "directed")

    def __init__(self, system: BondSystem, failure: bool = True, layout: str = "auto"):
        if layout not in self.LAYOUTS:
            raise ValueError(f"layout: must be one of {self.LAYOUTS}, got {layout!r}")
        stencil = layout in ("auto", "stencil")
        pairs = layout != "directed"
        self.s = system
        self.failure = failure
        self._theta = np.zeros(system.n_points)
        self.n_broken = np.zeros(system.n_points, dtype=np.int64)
        self.rev = None
        self.layout = None
        self.grid = None
        if pairs or stencil:
            rev = getattr(system, "reverse", None)
            if rev is None:
                own = np.repeat(np.arange(system.n_points, dtype=np.int32), np.diff(system.offsets))
                rev = np.lexsort((own, system.neighbours)).astype(np.int32)
            symmetric = np.allclose(system.kb, system.kb[rev], rtol=1e-9, atol=0) and np.allclose(system.wd, system.wd[rev], rtol=1e-9, atol=0)
            if symmetric:
                self.rev = rev  # bond j->k of each bond k->j
                if stencil:
                    self.grid = StencilLayout.build(system.x, system.offsets, system.neighbours)
                if self.grid is None and pairs:
                    self.layout = pair_layout(system)
                    if self.layout is not None:
                        self.up_idx = np.flatnonzero(self.layout["up"])
        if self.grid is not None:
            g = self.grid
            self.up_idx = g.up_idx
            shape = (g.n_offsets, g.n_slots)
            self.W = np.zeros(shape, np.float32)
            self.K = np.zeros(shape, np.float32)
            self.I = np.zeros(shape, np.uint8)
            self.FC = g.planes(system.fail_class[g.up_idx], np.int8)
            self.bound_lo, self.bound_hi = failure_bounds(g, system.fail_class[g.up_idx], system.s_tension, system.s_compression)
            self.U0, self.U1, self.TH, self.F0, self.F1 = (np.zeros(g.n_slots) for _ in range(5))
            self.scratch = np.zeros((g.n_stripes, 2, g.nx))  # per-stripe row buffers of the kernels
        self.refresh()

    @property
    def layout_name(self) -> str:
        return "stencil" if self.grid is not None else "pairs" if self.layout is not None else "directed"

    @property
    def theta(self) -> np.ndarray:
        """Dilatation of every point at the last evaluation."""
        if self.grid is not None:
            return self.TH[self.grid.slot]
        return self._theta

    def refresh(self) -> None:
        s = self.s
        ok = s.intact != 0
        if self.grid is None and self.layout is None:
            self.wd_eff = np.where(ok, s.wd, 0.0).astype(np.float32)
            self.kb_eff = np.where(ok, s.kb, 0.0).astype(np.float32)
            return
        up = self.up_idx
        pok = ok[up] & ok[self.rev[up]]
        if self.grid is not None:
            flat = self.grid.flat
            self.I.ravel()[flat] = pok
            self.W.ravel()[flat] = np.where(pok, s.wd[up], 0.0)
            self.K.ravel()[flat] = np.where(pok, s.kb[up], 0.0)
            return
        self.p_intact = pok.astype(np.uint8)
        self.p_wd = np.where(pok, s.wd[up], 0.0).astype(np.float32)
        self.p_kb = np.where(pok, s.kb[up], 0.0).astype(np.float32)
        self.p_fail = np.ascontiguousarray(s.fail_class[up])

    def bond_flags(self) -> np.ndarray:
        """A copy of the intact flags in this layout's own order (cheap: no scatter to the
        directed list); ``set_bond_flags`` puts them back."""
        if self.grid is not None:
            return self.I.copy()
        if self.layout is not None:
            return self.p_intact.copy()
        return self.s.intact.copy()

    def set_bond_flags(self, flags: np.ndarray) -> None:
        """Restore flags from ``bond_flags`` and zero the weights of the broken bonds."""
        if self.grid is not None:
            self.I[:] = flags
        elif self.layout is not None:
            self.p_intact[:] = flags
        else:
            self.s.intact[:] = flags
            self.refresh()
            return
        self.sync_intact()
        self.refresh()

    def sync_intact(self) -> None:
        """Write the fast layout's intact flags back to the directed ``system.intact``."""
        if self.grid is None and self.layout is None:
            return
        flags = self.I.ravel()[self.grid.flat] if self.grid is not None else self.p_intact
        idx = self.up_idx
        self.s.intact[idx] = flags
        self.s.intact[self.rev[idx]] = flags

    def __call__(self, u: np.ndarray, out: np.ndarray) -> None:
        s = self.s
        if self.grid is not None:
            g = self.grid
            scatter_displacement(u, g.slot, self.U0, self.U1)
            stencil_dilatation_kernel(
                self.U0, self.U1, self.W, self.K, self.FC, self.I, g.shift, g.e0, g.e1, g.L0, s.s_tension, s.s_compression,
                self.bound_lo, self.bound_hi, self.failure, s.dd, g.ncol, g.nx, g.ny, g.reach, g.phase_ptr, g.phase_stripes, g.point, self.n_broken, self.TH, self.scratch,
            )
            stencil_force_kernel(
                self.U0, self.U1, self.W, self.K, self.TH, g.shift, g.e0, g.e1, g.L0, s.A, g.ncol, g.nx, g.ny, g.reach,
                g.phase_ptr, g.phase_stripes, self.F0, self.F1, self.scratch,
            )
            gather_force(self.F0, self.F1, g.slot, out)
            return
        if self.layout is None:
            dilatation_kernel(
                s.x, u, s.offsets, s.neighbours, self.wd_eff, self.kb_eff, s.fail_class, s.s_tension, s.s_compression,
                s.intact, s.dd, self.failure, self._theta, self.n_broken,
            )
            force_kernel(s.x, u, s.offsets, s.neighbours, self.wd_eff, self.kb_eff, self._theta, s.A, out)
            return
        L = self.layout
        pair_dilatation_kernel(
            s.x, u, L["poff"], L["pnbr"], self.p_wd, self.p_kb, self.p_fail, s.s_tension, s.s_compression,
            self.p_intact, s.dd, self.failure, self._theta, self.n_broken, L["stripe_start"], L["phase_ptr"], L["phase_stripes"],
        )
        pair_force_kernel(s.x, u, L["poff"], L["pnbr"], self.p_wd, self.p_kb, self._theta, s.A, out, L["stripe_start"], L["phase_ptr"], L["phase_stripes"])

    def broken_bonds(self) -> int:
        """Directed bonds broken so far (each bond counted at both ends)."""
        return int(self.n_broken.sum())

    def damage(self) -> np.ndarray:
        self.sync_intact()
        out = np.empty(self.s.n_points)
        damage_kernel(self.s.offsets, self.s.weight, self.s.intact, out)
        return out
