"""Interlayer bonds (perilam.interlayer): what they load, their stiffness, energy and failure."""
from __future__ import annotations

import numpy as np
import pytest

from perilam.body import FIXED, rectangle, stack_plies
from perilam.interlayer import InterlayerForce, build_interlayer, interface_law, interlayer_force_kernel
from perilam.material import Lamina

DX, M_H = 1.0, 3.0


def laminate(thick=(0.5, 0.5), n=12, layers=None):
    body = rectangle(n * DX, n * DX, n, n, 1.0, M_H * DX, layers or {})
    return stack_plies(body, thick)


def force(term, u):
    out = np.zeros_like(u)
    term.add(0, type("S", (), {"u": u})(), out)
    return out


def test_a_strain_every_ply_shares_loads_no_interlayer_bond():
    """Classical laminate theory's kinematics (one in-plane strain field through the
    thickness, here uniform stretch and shear plus a rigid motion) leave the bonds alone."""
    body = laminate((0.3, 0.5, 0.2))
    term = InterlayerForce(build_interlayer(body, M_H * DX, 3700.0), None)
    x = body.x
    u = np.column_stack([1e-3 * x[:, 0] + 4e-4 * x[:, 1] + 0.2, -3e-4 * x[:, 0] + 2e-3 * x[:, 1] - 0.1])
    f = force(term, u)
    assert np.abs(f).max() < 1e-12 * 3700.0 * 1e-3


def test_uniform_slip_gives_the_interface_traction_K_delta():
    """Ply 1 slid by Delta: an interior point of ply 1 feels f = -K Delta / t1 (N/mm^3),
    of ply 0 +K Delta / t0, with K = G13 / ((t0 + t1) / 2)."""
    t0, t1, G13 = 0.4, 0.6, 3700.0
    body = laminate((t0, t1), n=15)
    b = build_interlayer(body, M_H * DX, G13)
    term = InterlayerForce(b, None)
    delta = np.array([2e-3, -1e-3])
    u = np.zeros((body.n_points, 2))
    u[b.m:] = delta
    f = force(term, u)
    K = G13 / (0.5 * (t0 + t1))
    assert b.stiffness[0] == pytest.approx(K)
    centre = int(np.argmin(np.hypot(*(body.x[:b.m] - 7.5).T)))
    np.testing.assert_allclose(f[b.m + centre], -K * delta / t1, rtol=1e-6)
    np.testing.assert_allclose(f[centre], K * delta / t0, rtol=1e-6)


def test_interlayer_forces_are_equal_and_opposite_and_derive_from_the_energy():
    """sum f V = 0 for any displacement (Newton's third law over the interface), and f is
    minus the gradient of E = 1/4 c sum a_l a_m |g_lm|^2 over the point volumes."""
    body = laminate((0.25, 0.5, 0.25), n=8)
    b = build_interlayer(body, M_H * DX, 3700.0)
    term = InterlayerForce(b, None)
    rng = np.random.default_rng(3)
    u = 1e-3 * rng.standard_normal((body.n_points, 2))
    f = force(term, u)
    V = body.point_volumes[:, None]
    assert np.abs((f * V).sum(axis=0)).max() < 1e-12 * np.abs(f * V).sum()

    def energy(u):
        E = 0.0
        own = np.repeat(np.arange(b.m), np.diff(b.offsets))
        a_l = b.area[b.offsets[:-1]][own]
        for i in range(b.n_interfaces):
            s = u[(i + 1) * b.m:(i + 2) * b.m] - u[i * b.m:(i + 1) * b.m]
            g = 0.5 * (s[own] + s[b.neighbours])
            E += 0.25 * b.c[i] * np.sum(a_l * b.area * (g * g).sum(axis=1))
        return E

    k, h = b.m + 17, 1e-7  # a point of the middle ply, and one of the top ply
    for dof in ((k, 0), (3, 1)):
        up, dn = u.copy(), u.copy()
        up[dof] += h
        dn[dof] -= h
        grad = (energy(up) - energy(dn)) / (2 * h)
        assert f[dof] * V[dof[0], 0] == pytest.approx(-grad, rel=1e-5)


def test_cohesive_interface_dissipates_G_IIc_per_area_when_it_slips_apart():
    """A uniform slip ramped past g_f breaks every bond along the triangle: each bond
    dissipates 1/4 c a_l a_m g0 g_f, so the interface dissipates G_IIc times
    sum_l a_l A_l / A_H (A_l: the area of l's bonds; = the area inside, less at the edges)."""
    mat = Lamina()
    body = laminate((0.5, 0.5), n=14)
    b = build_interlayer(body, M_H * DX, mat.G13)
    term = InterlayerForce(b, [interface_law("cohesive", mat, b.stiffness[0])])
    g0, gf = term.laws[0].info["slip_strength_mm"], term.laws[0].info["slip_final_mm"]
    assert g0 == pytest.approx(mat.S_il / b.stiffness[0]) and gf == pytest.approx(2 * mat.G_IIc / mat.S_il)
    u = np.zeros((body.n_points, 2))
    for g in np.linspace(0, 1.5 * gf, 200):
        u[b.m:, 0] = g
        force(term, u)
    own = np.repeat(np.arange(b.m), np.diff(b.offsets))
    A_l = np.bincount(own, weights=b.area, minlength=b.m)
    expected = mat.G_IIc * np.sum(b.area[b.offsets[:-1]] * A_l) / b.horizon_area
    assert term.dissipated() == pytest.approx(expected, rel=1e-6)
    assert term.damage().min() == pytest.approx(1.0)
    np.testing.assert_allclose(force(term, u), 0.0, atol=1e-12)


def test_bonds_into_fictitious_layers_never_fail_and_study_law_is_brittle():
    mat = Lamina()
    body = laminate((0.5, 0.5), n=10, layers={"bottom": FIXED})
    b = build_interlayer(body, M_H * DX, mat.G13)
    term = InterlayerForce(b, [interface_law("study", mat, b.stiffness[0])])
    g0 = mat.S_il / b.stiffness[0]
    u = np.zeros((body.n_points, 2))
    u[b.m:, 0] = 0.99 * g0
    force(term, u)
    assert term.damage().max() == 0.0
    u[b.m:, 0] = 1.01 * g0
    force(term, u)
    dmg = term.damage()[0]
    inside = body.region[:b.m] == 0
    assert dmg[~inside].max() < 1.0 and np.all(dmg[inside & (body.x[:b.m, 1] > 3.5)] == 1.0)
    assert term.dissipated() is None


@pytest.mark.parametrize("failing", [False, True])
def test_slot_kernels_agree_with_the_csr_reference(failing):
    """The step's slot-grid kernels (intact and damaged paths) give the forces of the
    reference CSR kernel, for a body with a hole and fixture layers, unequal plies, random
    displacements and (damaged path) random bond damage; and they add into their output."""
    from perilam.body import remove_disc

    mat = Lamina()
    body = stack_plies(remove_disc(rectangle(14.0, 12.0, 14, 12, 1.0, M_H * DX, {"bottom": FIXED, "left": FIXED}), (7.0, 6.0), 4.0),
                       [0.2, 0.5, 0.3])
    b = build_interlayer(body, M_H * DX, mat.G13)
    laws = [interface_law("cohesive", mat, K) for K in b.stiffness] if failing else None
    term = InterlayerForce(b, laws)
    rng = np.random.default_rng(7)
    if failing:
        R = term.R.reshape(b.n_interfaces, -1)
        R[:, b.entry_plane] = rng.uniform(0.2, 1.0, (b.n_interfaces, b.n_entries)).astype(np.float32)
    u = 1e-5 * rng.standard_normal((body.n_points, 2))  # below the slip strength: the damage stays as set
    out = np.ones_like(u)
    term.add(0, type("S", (), {"u": u})(), out)
    ref = np.zeros_like(u)
    interlayer_force_kernel(u, b.m, b.offsets, b.neighbours, b.area, term.remaining(), b.c, b.ply_thickness, b.n_interfaces, ref)
    # the slot kernels hold the slip and the traction sums in float32 (InterlayerForce),
    # the reference in float64: they agree to float32 rounding of a sum of ~30 terms
    # (each 6e-8 of the largest), 1e-6 of the largest force; an index error is O(1)
    np.testing.assert_allclose(out - 1.0, ref, rtol=1e-6, atol=1e-6 * np.abs(ref).max())


def test_snapshots_carry_the_delamination():
    """The interlayer term's damage and history go into a snapshot (checkpoints, the fault
    guard) and come back on restore."""
    from perilam import job
    from perilam.config import TensionConfig

    cfg = TensionConfig(nx=12, ny=24, width=12, length=24, layup="0/90", hole_diameter=0, steps=20, increments=2,
                        output={"progress": False})
    sim = job.build(cfg)
    sim.run(progress=False)
    term = sim.interlayer
    where = term.b.entry_plane[:5]
    term.R.reshape(1, -1)[0, where] = 0.25
    term.H[0, 0, where] = 7.0
    snap = sim.snapshot()
    term.R[...] = 1.0
    term.H[...] = 0.0
    sim.restore(snap)
    assert np.all(term.R.reshape(1, -1)[0, where] == 0.25) and np.all(term.H[0, 0, where] == 7.0)
