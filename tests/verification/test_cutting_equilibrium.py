"""Global equilibrium in quasi-static cutting.

With the tool held for enough solver steps per increment (``substeps``) the ADR iteration
converges between increments, and then the force the workpiece exerts on the tool must be
balanced by the reaction of the fixed layers (the body carries no net load): R = F_tool,
component by component.  The two are computed independently (contact forces summed on the
tool; internal forces summed on the fixed layers), so the test checks the contact force
bookkeeping, the fixture reaction and the convergence together.  Tolerance: 5 % of the
force magnitude (median over the increments whose ADR residual is below 2 %; 10 % for
any single one): the residual is an L2 measure over points while the imbalance is a net
sum, so a converged increment still leaves a few per cent where loose chip points carry
out-of-balance force.  800 steps per increment of 0.2 dx converge this 24 x 24 workpiece
with the study's bond constants (the calibrated ones converge more slowly here: at the
same substeps one increment is left at 12 %, so this check pins the formulation it was
sized for; the bookkeeping it tests is the same for both).
"""
import numpy as np
import pytest

from perilam.config import CuttingConfig
from perilam.scenarios.cutting import build_cutting


def test_tool_force_is_balanced_by_the_fixture_reaction_when_relaxed():
    case = CuttingConfig(width=0.8, height=0.8, n=24, depth=0.2, cut_length=0.08, steps=9600, substeps=800, relax_tolerance=0.0, fiber_angle_deg=45.0, bond_constants="study")
    sim = build_cutting(case)
    sim.run(progress=False)
    h = sim.history.data
    relaxed = (h["relaxed"] > 0) & (h["residual"] < 0.02) & (np.abs(h["cutting_force_N"]) > 1e-3)
    assert relaxed.sum() >= 5
    F = np.column_stack([h["cutting_force_N"], h["thrust_force_N"]])[relaxed]
    R = np.column_stack([h["reaction_x_N"], h["reaction_y_N"]])[relaxed]
    imbalance = np.linalg.norm(F - R, axis=1) / np.linalg.norm(F, axis=1)
    assert np.median(imbalance) < 0.05
    assert imbalance.max() < 0.10
    assert sim.loading.points_inside_tool(sim.state.u) == 0


def test_study_setting_is_not_quasi_static_and_the_summary_says_so():
    """The study moves the tool at every ADR step.  docs/cutting.md claims that then part
    of the tool force is carried by the ADR pseudo-dynamics, not by the fixture: on this
    workpiece the imbalance is about 0.5 (against < 0.05 relaxed, above), so > 0.2 is a
    safe margin for the claim.  The summary's figure must also be the one its history
    gives (mean tool force vs mean fixture reaction over the steady window)."""
    import perilam

    cfg = perilam.CuttingConfig(width=0.8, height=0.8, n=24, cut_length=0.1, steps=300, substeps=1, relax_tolerance=0.0, bond_constants="study",
                                output={"progress": False, "vtu": False, "plots": False})
    res = perilam.run(cfg)
    h = res.history
    win = h["tool_travel_mm"] >= cfg.steady_from * cfg.cut_length
    F = np.array([h["cutting_force_N"][win].mean(), h["thrust_force_N"][win].mean()])
    R = np.array([h["reaction_x_N"][win].mean(), h["reaction_y_N"][win].mean()])
    assert res.summary["equilibrium_imbalance"] == pytest.approx(np.linalg.norm(F - R) / np.linalg.norm(F), rel=1e-12)
    assert res.summary["equilibrium_imbalance"] > 0.2
    assert res.summary["equilibrium_met"] is None  # the study's loading makes no equilibrium claim


def test_the_predictive_default_relaxes_every_increment_to_a_balanced_load():
    """The default cut (cohesive law, calibrated constants, relaxed increments with the
    balance test, docs/model.md decision 10) on a small workpiece: every increment must
    end by meeting both tests (not the step cap), and the summary's imbalance, defined as
    for every run (means over the steady window), must then be below the 0.05 the method
    promises; each relaxed state meets relax_balance = 0.02 itself."""
    import perilam

    cfg = perilam.CuttingConfig(width=0.8, height=0.8, n=24, depth=0.2, cut_length=0.08, steps=30_000, fiber_angle_deg=45.0,
                                output={"progress": False, "vtu": False, "plots": False})
    assert cfg.substeps == 3000 and cfg.relax_tolerance == 1e-2 and cfg.relax_balance == 0.02
    res = perilam.run(cfg)
    s, h = res.summary, res.history
    assert s["tool_increments"] == 10 and s["converged_increments"] == 10
    relaxed = h["relaxed"] > 0
    F = np.column_stack([h["cutting_force_N"], h["thrust_force_N"]])[relaxed]
    R = np.column_stack([h["reaction_x_N"], h["reaction_y_N"]])[relaxed]
    loaded = np.linalg.norm(F, axis=1) > 0
    assert (np.linalg.norm(F - R, axis=1)[loaded] / np.linalg.norm(F, axis=1)[loaded] < 0.02).all()
    assert s["equilibrium_imbalance"] < 0.05
    assert s["equilibrium_met"] is True


def test_increments_cut_short_by_the_step_cap_are_not_called_equilibrium():
    """The default's promise fails where the step cap stops every increment before it
    relaxes (n = 300 at the default 3000 steps per increment: imbalance 0.87,
    docs/cutting.md): summary.json must then say equilibrium_met = false, not pass the
    forces off as equilibrium forces.  20 steps per increment on the small workpiece
    above (which relaxes in a few hundred per increment) leave the fixture far behind."""
    import perilam

    cfg = perilam.CuttingConfig(width=0.8, height=0.8, n=24, depth=0.2, cut_length=0.08, steps=200, substeps=20, fiber_angle_deg=45.0,
                                output={"progress": False, "vtu": False, "plots": False})
    s = perilam.run(cfg).summary
    assert s["converged_increments"] == 0
    assert s["equilibrium_imbalance"] > 0.05 and s["equilibrium_met"] is False
