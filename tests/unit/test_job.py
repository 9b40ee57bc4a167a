"""job.py: config -> simulation -> Result -> files."""
from __future__ import annotations

import numba
import numpy as np
import pytest

import perilam
from perilam import config, job, output
from perilam.laminate import ConfigurationError

OUT = dict(vtu=False, plots=False, progress=False)
#: the summary keys every scenario reports (README: "Every run folder holds summary.json")
COMMON_KEYS = {"scenario", "inputs", "n_points", "n_points_total", "n_bonds", "n_directed_bonds", "dx_mm", "horizon_mm",
               "steps", "steps_requested", "completed", "wall_time_s", "fiber_angle_deg", "thickness_mm", "final_residual",
               "broken_bonds", "max_damage", "solver", "units"}
TENSION_KEYS = {"hole_diameter_mm", "grip_displacement_mm", "reaction_force_N", "peak_reaction_force_N", "width_mm",
                "length_mm", "grip", "increments"}


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


def _tension(**kw):
    d = dict(scenario="tension", nx=20, ny=40, steps=40, output=OUT)
    d.update(kw)
    return config.parse(d)


def test_summarise_keys_and_values_of_a_tension_run():
    cfg = _tension()
    res = job.run(cfg)
    s = res.summary
    assert COMMON_KEYS | TENSION_KEYS <= set(s), (COMMON_KEYS | TENSION_KEYS) - set(s)
    sim = res.simulation
    assert s["scenario"] == "tension" and s["inputs"] == cfg.model_dump()
    assert s["steps"] == s["steps_requested"] == 40 and s["completed"] is True
    assert s["n_points"] == sim.body.n_material < s["n_points_total"] == sim.body.n_points
    assert s["n_directed_bonds"] == 2 * s["n_bonds"] == sim.system.n_bonds
    assert s["dx_mm"] == pytest.approx(50.0 / 20) and s["horizon_mm"] == pytest.approx(3 * 50.0 / 20)
    assert s["reaction_force_N"] == res.history["reaction_force_N"][-1] > 0
    assert s["final_residual"] == res.history["residual"][-1]
    assert s["units"]["force"] == "N"
    assert set(res.fields) == {"x", "y", "ux", "uy", "damage"} and len(res.fields["x"]) == s["n_points"]
    assert all(len(v) == 40 for v in res.history.values())


def test_summarise_of_a_stopped_run_is_not_completed():
    cfg = _tension()
    sim = job.build(cfg)
    sim.run(progress=False, stop=lambda: sim.state.step >= 10)
    res = job.summarise(cfg, sim)
    assert res.summary["steps"] == 10 and res.summary["completed"] is False
    assert all(len(v) == 10 for v in res.history.values())


def test_run_with_out_writes_the_run_folder(tmp_path):
    cfg = _tension(output=dict(OUT, checkpoint_every=10))
    res = perilam.run(cfg, out=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json", "fields.npz", "history.csv", "summary.json"]
    s = job.read_summary(tmp_path)
    assert s["reaction_force_N"] == res.summary["reaction_force_N"] and res.summary["pictures"] == []
    assert config.parse(job.read_summary(tmp_path)["inputs"]) == cfg
    rows = (tmp_path / "history.csv").read_text().splitlines()
    assert rows[0].split(",") == list(res.history) and len(rows) == 41


def test_results_write_failing_before_summary_leaves_no_summary(tmp_path, monkeypatch):
    """summary.json is written last: a failure while writing the other files leaves none,
    so a folder with a summary.json always holds a complete result."""
    cfg = _tension(steps=20)
    res = job.run(cfg)

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(output, "write_csv", boom)
    with pytest.raises(OSError):
        job.write_result(cfg, res, tmp_path)
    assert not (tmp_path / "summary.json").exists()


def test_fibre_axis_of_each_scenario_convention():
    assert job.fibre_axis(_tension(fiber_angle_deg=0)) == pytest.approx(np.pi / 2)  # fibres along the load (+y)
    cut = config.parse(dict(scenario="cutting", fiber_angle_deg=30))
    assert job.fibre_axis(cut) == pytest.approx(np.radians(150))  # (-cos t, sin t)


def test_preflight_refuses_an_angle_without_fibre_bonds():
    with pytest.raises(ConfigurationError, match="fiber_angle_deg"):
        job.preflight(_tension(fiber_angle_deg=10, tolerance_deg=1))
    job.preflight(_tension(fiber_angle_deg=45))


def test_a_cut_writes_one_row_per_increment_and_its_window_gives_the_summarys_means(tmp_path):
    """increments.csv holds the last state of every tool increment (the samples of the
    statistics): as many rows as increments, the steps they used adding up to the run's,
    the rows the cap ended matching the increments that did not meet the tests, the
    steady-window rows averaging to summary.json's mean forces, and the forces on the
    tool's three faces adding up to the tool force."""
    cfg = config.parse(dict(scenario="cutting", n=40, cut_length=0.4, steps=240, substeps=24, fiber_angle_deg=90, output=OUT))
    res = perilam.run(cfg, out=tmp_path)
    s = res.summary
    t = output.read_csv(tmp_path / "increments.csv")
    assert len(t["increment"]) == s["tool_increments"] == 10
    assert t["steps_used"].sum() == s["steps"] and np.all(t["steps_used"] <= cfg.substeps)
    assert int((t["capped"] == 0).sum()) == s["converged_increments"]
    w = t["steady_window"] == 1
    assert int(w.sum()) == s["steady_samples"] > 0
    assert t["cutting_force_N"][w].mean() == pytest.approx(s["mean_cutting_force_N"], rel=1e-12)
    assert t["thrust_force_N"][w].mean() == pytest.approx(s["mean_thrust_force_N"], rel=1e-12)
    # the tool force split over its rake face, edge and clearance face adds up to it, row
    # by row and in the window's means (a sum in another order: round-off)
    for k in ("cutting_force_N", "thrust_force_N"):
        parts = sum(t[f"{f}_{k}"] for f in ("rake", "edge", "clearance"))
        np.testing.assert_allclose(parts, t[k], rtol=0, atol=1e-9 * np.abs(t[k]).max())
        assert sum(s["tool_faces"][f][k] for f in s["tool_faces"]) == pytest.approx(s[f"mean_{k}"], rel=1e-9)
    # the steady window's damage depth is over part of the material the whole-path one is
    assert 0.0 <= s["steady_damage_depth_mm"] <= s["damage_depth_mm"]
    # dx = 0.2 mm: the 0.2 mm depth of cut is one row of points above the cut line
    assert s["cut_layer_depth_mm"] == pytest.approx(cfg.dx, rel=1e-12)
    assert s["cut_line_mm"] == cfg.height - cfg.depth  # the default places it at the depth


def test_the_progress_bar_counts_relaxed_increments_and_else_steps(capsys):
    """A run that ends when its last relaxed increment has (a predictive cut) cannot
    know its steps in advance, so its bar counts increments, to the last one; the study's
    loading (the tool moved at every step) counts its steps."""
    for kw, total, unit in ((dict(steps=240, substeps=24), 10, "increment"), (dict(preset="study", steps=40), 40, "step")):
        cfg = config.parse(dict(scenario="cutting", n=40, cut_length=0.4, fiber_angle_deg=90, output=dict(OUT, progress=True), **kw))
        job.run(cfg)
        bar = capsys.readouterr().err.replace("\r", "\n").splitlines()
        assert any(f"{total}/{total} [" in line and f"{unit}/s" in line for line in bar), bar[-3:]
