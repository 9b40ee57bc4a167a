"""stiffness.py: the assembled secant stiffness against the force kernel it linearises."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from perilam.config import CuttingConfig
from perilam.scenarios.cutting import build_cutting
from perilam.stiffness import bond_majorant, bond_operators, secant_stiffness


def small_cut(**kw):
    base = dict(width=1.0, height=1.0, n=25, depth=0.2, cut_length=0.3, steps=30, substeps=1, relax_tolerance=0.0, failure_law="cohesive")
    base.update(kw)
    return build_cutting(CuttingConfig(**base))


def kernel_force(sim, u):
    """The in-ply bond force density of displacement u (N/mm^3), through the run's own kernels."""
    st = sim.state
    st.u[:] = u
    f = np.zeros_like(u)
    sim.terms[0].write(0, st, f)
    return f


def relative_misfit(sim, rng):
    """|K u + F(u)| / |F(u)| for a random displacement of 1e-7 mm: F is linear there to the
    stretch, ~1e-7, so a misfit beyond 1e-5 is an assembly error, not the linearisation."""
    sim.internal.sync_intact()
    K = secant_stiffness(sim.system)
    u = rng.standard_normal(sim.state.u.shape) * 1e-7
    f = kernel_force(sim, u)
    return float(np.linalg.norm(K @ u.ravel() + f.ravel()) / np.linalg.norm(f)), K


@pytest.mark.parametrize("angle", [0.0, 45.0, 90.0, 135.0])
@pytest.mark.parametrize("constants", ["calibrated", "study"])
def test_secant_stiffness_is_the_kernels_linearisation_and_symmetric(angle, constants):
    rng = np.random.default_rng(1)
    sim = small_cut(fiber_angle_deg=angle, bond_constants=constants)
    misfit, K = relative_misfit(sim, rng)
    assert misfit < 1e-5, misfit
    # the model is the gradient of one energy: K = K^T to round-off
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()


def test_secant_stiffness_carries_each_bonds_damage():
    """After the tool has damaged the cohesive bonds of a small cut, a tiny displacement
    leaves every bond's damage where it was (its stretch is far below its history), so
    the kernel's force is the damaged secant stiffness times it."""
    rng = np.random.default_rng(2)
    sim = small_cut(fiber_angle_deg=90.0, steps=400, cut_length=0.3)
    sim.run(progress=False)
    sim.internal.sync_intact()
    left = sim.system.remaining * sim.system.intact
    assert np.any((left > 0) & (left < 1)) and np.any(left == 0)  # softened and broken bonds both present
    undamaged = secant_stiffness(replace(sim.system, intact=np.ones_like(sim.system.intact), remaining=np.ones_like(sim.system.remaining)))
    misfit, K = relative_misfit(sim, rng)
    assert misfit < 1e-5, misfit
    # and the damage matters: the undamaged stiffness misses the same force by far more
    u = rng.standard_normal(sim.state.u.shape) * 1e-7
    f = kernel_force(sim, u)
    assert np.linalg.norm(undamaged @ u.ravel() + f.ravel()) > 100 * 1e-5 * np.linalg.norm(f)


def test_deformed_directions_give_the_stiffness_of_a_rigidly_turned_body():
    """A whole cut turned rigidly by 30 deg carries no stress, so the kernels' force of a
    further tiny displacement is the stiffness with the turned bond directions (and the
    dilatation's Lambda = cos 30 of the kernels), while the reference stiffness misses it."""
    rng = np.random.default_rng(3)
    sim = small_cut(fiber_angle_deg=45.0)
    sim.internal.sync_intact()
    a = np.radians(30.0)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    x = sim.system.x
    u0 = x @ R.T - x
    f0 = kernel_force(sim, u0)
    du = rng.standard_normal(u0.shape) * 1e-7
    df = kernel_force(sim, u0 + du) - f0
    turned = secant_stiffness(sim.system, u0)
    misfit = np.linalg.norm(turned @ du.ravel() + df.ravel()) / np.linalg.norm(df)
    assert misfit < 1e-4, misfit
    assert np.linalg.norm(secant_stiffness(sim.system) @ du.ravel() + df.ravel()) > 0.1 * np.linalg.norm(df)


@pytest.mark.parametrize("material", [None, dict(kind="isotropic", E=70000.0, nu=0.45)], ids=["lamina-A<0", "isotropic-A>0"])
@pytest.mark.parametrize("angle", [0.0, 90.0])
def test_bond_majorant_lies_above_the_secant_stiffness_and_is_sparser(angle, material):
    """M of ``bond_majorant`` must leave M - K positive semi-definite for a damaged cut in a
    deformed state (what a preconditioned relaxation relies on for a stable dt = 1 step),
    with fewer entries than K: for the lamina (A < 0, M the bond term) and for an
    isotropic body with nu = 0.45 (A > 0, M with the dilatation's Gershgorin diagonal).
    The bound is 1e-12 of K's largest entry: a dense symmetric eigensolve is exact to
    ~1e-15 of it."""
    sim = small_cut(fiber_angle_deg=angle, steps=300, cut_length=0.3, **({"material": material} if material else {}))
    sim.run(progress=False)
    sim.internal.sync_intact()
    assert np.any(sim.system.remaining * sim.system.intact < 1)
    u = sim.state.u
    K, M = secant_stiffness(sim.system, u), bond_majorant(sim.system, u)
    scale = abs(K).max()
    assert np.linalg.eigvalsh((M - K).toarray())[0] >= -1e-12 * scale
    assert M.nnz < 0.5 * K.nnz, (M.nnz, K.nnz)
    if material:  # not trivially so: where A > 0 the bond term alone lies below K
        o = bond_operators(sim.system, u)
        assert np.linalg.eigvalsh((-(o.E @ sp.diags(o.kb) @ o.S) - K).toarray())[0] < -1e-3 * scale
