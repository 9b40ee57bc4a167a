"""cli.py in process (the stepping stubbed out): TOML files, malformed files and random
flags give a valid config that reaches the run with the values given, or a clean failure
(exit 2, one line per field, no traceback, nothing written); the named rules of each
field.  (Real processes: tests/e2e/test_cli_runs.py.)"""
from __future__ import annotations

import contextlib
import io
import re
import tomllib

import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from perilam import cli, config

from _inputs import _check_lines, configs, one_change, small_tension

# ---------------------------------------------------------------- CLI: run FILE, flags

def _main(argv):
    """cli.main with the stepping stubbed out: (exit status, stderr)."""
    err = io.StringIO()
    ran = []
    real = cli._run
    cli._run = lambda cfg, out, progress, **kw: ran.append(cfg) or 0
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = cli.main(argv)
            except SystemExit as e:  # argparse: bad flag syntax
                rc = e.code
    finally:
        cli._run = real
    return rc, err.getvalue(), ran


def _assert_clean_failure(rc, err, out):
    assert rc == 2, err
    assert "Traceback" not in err
    assert not out.exists(), "nothing may be written on bad input"
    lines = [l.removeprefix("perilam: error: ") for l in err.strip().splitlines() if l.startswith("perilam: error: ")]
    if lines:
        _check_lines([l for l in lines if not l.endswith("is not a valid perilam config:")])
    else:  # argparse's own message names the flag
        assert re.search(r"error: (argument --[\w-]+|the following arguments|unrecognized arguments)", err), err


def _toml_safe(v):
    if v is None:
        return "none"
    if isinstance(v, dict):
        return {str(k): _toml_safe(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_toml_safe(x) for x in v]
    if isinstance(v, int) and not -2**63 <= v < 2**63:
        return str(v)
    return v


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(configs(), small_tension(), one_change()))
def test_run_toml_file(tmp_path, data):
    data = _toml_safe(data)
    f = tmp_path / "case.toml"
    f.write_text(tomli_w.dumps(data))
    out = tmp_path / "out_run"
    rc, err, ran = _main(["run", str(f), "--out", str(out), "--no-progress"])
    event(f"exit {rc}")
    if rc == 0:
        # the run got exactly the config the file describes
        assert ran == [config.parse(tomllib.loads(f.read_text()))], err
    else:
        _assert_clean_failure(rc, err, out)
        assert not ran


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=60), st.text(max_size=60)))
def test_malformed_toml_file(tmp_path, blob):
    f = tmp_path / "bad.toml"
    f.write_bytes(blob if isinstance(blob, bytes) else blob.encode())
    out = tmp_path / "out_bad"
    rc, err, ran = _main(["run", str(f), "--out", str(out), "--no-progress"])
    event(f"exit {rc}")
    if rc == 0:  # only if the blob happens to be a valid config: then that config ran
        assert ran == [config.parse(tomllib.loads(f.read_text()))], err
    else:
        _assert_clean_failure(rc, err, out)
        assert not ran


FLAGS = {
    "tension": ["--nx", "--ny", "--width", "--length", "--hole-diameter", "--grip-displacement", "--grip", "--increments"],
    "cut": ["--n", "--depth", "--rake", "--clearance", "--edge-radius", "--cut-length", "--contact-factor",
            "--contact-radius", "--contact-micromodulus", "--friction", "--vtu-frames"],
    "common": ["--fiber-angle", "--horizon-factor", "--horizon", "--tolerance", "--thickness", "--steps", "--bond-constants",
               "--solver", "--material", "--checkpoint-every"],
}
#: the config field each flag sets (a flag that lands in the wrong field fails test_cli_flags)
FIELD_OF = {
    "--nx": "nx", "--ny": "ny", "--width": "width", "--length": "length", "--hole-diameter": "hole_diameter",
    "--grip-displacement": "grip_displacement", "--grip": "grip", "--increments": "increments", "--n": "n",
    "--depth": "depth", "--rake": "rake_deg", "--clearance": "clearance_deg", "--edge-radius": "edge_radius",
    "--cut-length": "cut_length", "--contact-factor": "contact_factor", "--contact-radius": "contact_radius_factor",
    "--contact-micromodulus": "contact_micromodulus",
    "--friction": "friction", "--vtu-frames": "output.vtu_frames", "--fiber-angle": "fiber_angle_deg",
    "--horizon-factor": "horizon_factor", "--horizon": "horizon", "--tolerance": "tolerance_deg", "--thickness": "thickness", "--steps": "steps",
    "--bond-constants": "bond_constants", "--solver": "solver", "--material": "material.kind",
    "--checkpoint-every": "output.checkpoint_every",
}


def _get(cfg, dotted):
    for part in dotted.split("."):
        cfg = getattr(cfg, part)
    return cfg


def _same(value, text):
    if isinstance(value, str):
        return value == text
    return value == (int(text) if isinstance(value, int) and not isinstance(value, bool) else float(text))


flag_values = st.one_of(st.integers(-10, 500).map(str), st.floats(-100, 500).map(repr),
                        st.sampled_from(["abc", "", "1e400", "-0", "inf", "clamped", "adr", "isotropic", "study", "grid", "3", "0.5"]))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(["tension", "cut"]), st.data())
def test_cli_flags(tmp_path, cmd, data):
    names = data.draw(st.lists(st.sampled_from(FLAGS[cmd] + FLAGS["common"]), max_size=5, unique=True))
    argv = [cmd]
    for n in names:
        argv += [n, data.draw(flag_values)]
    out = tmp_path / "out_flags"
    rc, err, ran = _main(argv + ["--no-vtu", "--no-plots", "--no-progress", "--out", str(out)])
    event(f"exit {rc}" + (" (argparse)" if "usage:" in err else ""))
    if rc == 0:
        assert len(ran) == 1, err
        cfg = ran[0]
        assert cfg.scenario == ("tension" if cmd == "tension" else "cutting")
        assert config.parse(cfg.model_dump()) == cfg  # a valid config
        for n, v in zip(argv[1::2], argv[2::2]):  # every flag's value reached its field
            assert _same(_get(cfg, FIELD_OF[n]), v), (n, v, _get(cfg, FIELD_OF[n]))
        assert (cfg.output.vtu, cfg.output.plots, cfg.output.progress) == (False, False, False)
    else:
        _assert_clean_failure(rc, err, out)
        assert not ran


# ---------------------------------------------------------------- named rules

CASES = [
    (["tension", "--hole-diameter", "60"], "hole_diameter", "inside the"),
    (["tension", "--nx", "20", "--ny", "41"], "ny", "square"),
    (["tension", "--horizon-factor", "0.5"], "horizon_factor", "[1, 8]"),
    (["cut", "--n", "150", "--horizon", "0.5"], "horizon", "must be in [1, 8] dx = [0.05333, 0.4267] mm"),
    (["cut", "--n", "150", "--horizon", "0.24", "--horizon-factor", "3"], "horizon", "give either horizon or horizon_factor"),
    (["tension", "--tolerance", "45"], "tolerance_deg", "(0, 45)"),
    (["tension", "--fiber-angle", "10", "--tolerance", "1"], "fiber_angle_deg", "no fibre"),
    (["tension", "--grip-displacement", "0"], "grip_displacement", "non-zero"),
    (["tension", "--increments", "50", "--steps", "10"], "increments", "steps"),
    (["tension", "--checkpoint-every", "-1"], "output.checkpoint_every", "[0, "),
    (["tension", "--width", "-5"], "width", "(0, 10000]"),
    (["cut", "--depth", "7.9"], "depth", "the workpiece height less the fixture layers"),
    # the failure laws and presets (issue: cutting forces that are predictions)
    (["tension", "--G-mt", "0"], "material.G_mt", "(0, 1000000]"),
    (["tension", "--G-ft", "nan"], "material.G_ft", "finite number"),
    (["cut", "--G-fc", "-1"], "material.G_fc", "fracture energy"),
    (["tension", "--notch-length", "49.5", "--nx", "50", "--ny", "100"], "notch_length", "shorter than the width"),
    (["cut", "--preset", "study", "--relax-tolerance", "1e-3"], "relax_tolerance", "substeps >= 2"),
    (["cut", "--preset", "study", "--substeps", "5000"], "substeps", "<= steps (4000)"),
    # a tool increment beyond the contact radius (docs/cutting.md "Step cap and increment on fine grids")
    (["cut", "--n", "300", "--steps", "300000", "--substeps", "3000"], "steps", "must be <= the contact radius"),
    (["cut", "--increment-dx", "1.5"], "steps", "increment_dx <= 1, or cut_length <="),
    # a derived setting leaves a non-finite input to its field's own rule (no traceback)
    (["cut", "--cut-length", "inf", "--increment-dx", "0.5"], "cut_length", "finite number"),
]


@pytest.mark.parametrize("argv, field, text", CASES)
def test_named_rules_in_process(tmp_path, argv, field, text):
    out = tmp_path / "o"
    rc, err, ran = _main(argv + ["--out", str(out)])
    _assert_clean_failure(rc, err, out)
    assert f"perilam: error: {field}: " in err and text in err, err
    assert not ran


def test_flags_reach_the_config_that_runs(tmp_path):
    """A fixed example of the property above, so that a broken mapping shows by name."""
    rc, err, ran = _main(["tension", "--nx", "30", "--ny", "60", "--fiber-angle", "45", "--bond-constants", "study",
                          "--material", "isotropic", "--checkpoint-every", "7", "--no-failure", "--out", str(tmp_path / "o")])
    assert rc == 0, err
    (cfg,) = ran
    assert (cfg.nx, cfg.ny, cfg.fiber_angle_deg, cfg.bond_constants, cfg.material.kind, cfg.output.checkpoint_every,
            cfg.failure) == (30, 60, 45.0, "study", "isotropic", 7, False)


def test_the_contact_micromodulus_flag_and_the_study_preset(tmp_path):
    """--contact-micromodulus reaches its field, the study preset sets the study's rule
    (c at the run's horizon, docs/model.md decision 8), and a flag given beside the preset
    wins over it."""
    got = []
    for extra in ([], ["--preset", "study"], ["--preset", "study", "--contact-micromodulus", "grid"], ["--contact-micromodulus", "horizon"]):
        rc, err, ran = _main(["cut", "--n", "40", *extra, "--out", str(tmp_path / f"o{len(got)}")])
        assert rc == 0, err
        got.append(ran[0].contact_micromodulus)
    assert got == ["grid", "horizon", "grid", "horizon"]


def test_a_horizon_in_mm_holds_the_horizon_across_grids(tmp_path):
    """--horizon 0.24 sets m = delta / dx on each grid: exactly the horizon factors a
    fixed-horizon grid study gives by hand (docs/fixed_horizon.md: 3 / 3.6 / 4.5 / 6 at
    n = 100 / 120 / 150 / 200), so the same config and the same run; a consistent
    horizon_factor beside it (as in a run's config.json) is accepted."""
    for n, m in ((100, "3"), (120, "3.6"), (150, "4.5"), (200, "6")):
        rc, err, ran = _main(["cut", "--n", str(n), "--fiber-angle", "45", "--horizon", "0.24", "--out", str(tmp_path / f"h{n}")])
        assert rc == 0, err
        rc, err, by_hand = _main(["cut", "--n", str(n), "--fiber-angle", "45", "--horizon-factor", m, "--out", str(tmp_path / f"m{n}")])
        assert rc == 0, err
        assert ran[0].horizon_factor == float(m)  # to the bit: the family is the same
        assert ran[0].model_dump() == {**by_hand[0].model_dump(), "horizon": 0.24}
        assert config.parse(ran[0].model_dump()) == ran[0]
    rc, err, ran = _main(["tension", "--nx", "100", "--ny", "200", "--horizon", "1.5", "--out", str(tmp_path / "t")])
    assert rc == 0, err
    assert ran[0].horizon_factor == 3.0 and ran[0].horizon_factor * ran[0].dx == pytest.approx(1.5, rel=1e-15)


def test_stiffness_command_prints_the_report(capsys):
    assert cli.main(["stiffness", "--fiber-angle", "0", "--json"]) == 0
    import json

    r = json.loads(capsys.readouterr().out)
    # the default constants are the schema's, the same a run would use
    assert r["bond_constants"] == config.TensionConfig.model_fields["bond_constants"].default == "calibrated"
    assert r["fiber_angle_deg"] == 0.0 and set(r["error"]) == {
        "C11", "C22", "C12", "C66", "C16", "C26"}
    assert cli.main(["stiffness", "--fiber-angle", "0"]) == 0
    assert "C11" in capsys.readouterr().out


def test_bad_stiffness_angle_is_an_input_error(capsys):
    assert cli.main(["stiffness", "--fiber-angle", "10", "--tolerance", "1"]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert err.startswith("perilam: error: fiber_angle_deg: ") and "Traceback" not in err


@pytest.mark.parametrize("text, field", [('failure_law = "gauss"', "failure_law"), ('preset = "fast"', "preset")])
def test_unknown_law_or_preset_in_a_file_names_the_field(tmp_path, capsys, text, field):
    f = tmp_path / "bad.toml"
    f.write_text(f'scenario = "tension"\n{text}\n')
    out = tmp_path / "out"
    assert cli.main(["run", str(f), "--out", str(out)]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert f"perilam: error: {field}: must be one of" in err and not out.exists()


def test_the_study_preset_sets_the_studys_method_and_explicit_settings_win():
    c = config.parse({"scenario": "cutting", "preset": "study"})
    assert (c.failure_law, c.bond_constants, c.substeps, c.relax_tolerance, c.steps) == ("study", "study", 1, 0.0, 4000)
    t = config.parse({"scenario": "tension", "preset": "study"})
    assert (t.failure_law, t.bond_constants) == ("study", "study")
    c = config.parse({"scenario": "cutting", "preset": "study", "bond_constants": "calibrated", "steps": 2000})
    assert (c.bond_constants, c.steps, c.failure_law) == ("calibrated", 2000, "study")
    ns = vars(cli.parser().parse_args(["cut", "--preset", "study", "--failure-law", "cohesive"]))
    ns.pop("command")
    c = cli._to_config("cutting", ns)
    assert (c.failure_law, c.bond_constants, c.substeps) == ("cohesive", "study", 1)
    p = config.parse({"scenario": "cutting"})  # the default: the predictive method
    assert (p.failure_law, p.bond_constants, p.relax_tolerance > 0, p.substeps > 1) == ("cohesive", "calibrated", True, True)


@pytest.mark.parametrize("command, scenario", [("tension", "tension"), ("cut", "cutting")])
def test_no_flags_and_a_bare_toml_file_give_identical_inputs(tmp_path, command, scenario):
    """One schema: the CLI with no setting flags and a TOML file holding only the scenario
    give the same validated config (what summary.json echoes as ``inputs``), every default
    from the pydantic fields."""
    ns = vars(cli.parser().parse_args([command]))
    ns.pop("command")
    from_flags = cli._to_config(scenario, ns)
    f = tmp_path / "bare.toml"
    f.write_text(f'scenario = "{scenario}"\n')
    assert from_flags.model_dump() == config.load(f).model_dump()
    cls = config.TensionConfig if scenario == "tension" else config.CuttingConfig
    assert from_flags.model_dump() == cls().model_dump()


def test_every_schema_field_has_a_flag_with_its_description():
    """The flags are generated from the schema: each field of the scenario, output and
    material models appears, its help carrying the field's description."""
    helptext = {a.dest: a.help for a in cli.parser()._subparsers._group_actions[0].choices["cut"]._actions}
    for prefix, model in (("", config.CuttingConfig), ("output.", config.OutputConfig), ("material.", config.LaminaConfig)):
        for name, info in model.model_fields.items():
            if name in ("scenario", "material", "output"):
                continue
            assert prefix + name in helptext, prefix + name
            assert (info.description or "") in helptext[prefix + name]


@pytest.mark.parametrize("argv", [
    ["tension", "--layup", "0/abc"],
    ["cut", "--layup", ""],
    ["cut", "--layup", "s"],
    ["tension", "--layup", "/".join(["0"] * 65)],
    ["tension", "--layup", "0/90", "--fiber-angle", "45"],
    ["cut", "--layup", "0/90s", "--ply-thickness", "0.5,0.5"],
    ["cut", "--layup", "0/90", "--ply-thickness", "0.5,0.6"],
    ["tension", "--layup", "0/90", "--ply-thickness", "1.5,-0.5"],
])
def test_bad_layups_exit_2_naming_the_field_with_nothing_written(argv, tmp_path):
    out = tmp_path / "run"
    rc, err, ran = _main(argv + ["--out", str(out)])
    _assert_clean_failure(rc, err, out)
    assert not ran
    assert "layup" in err or "ply_thickness" in err


def test_layup_flag_reaches_the_config(tmp_path):
    rc, err, ran = _main(["cut", "--layup", "0/45/-45/90s", "--ply-thickness", "0.1,0.1,0.1,0.2,0.2,0.1,0.1,0.1", "--out", str(tmp_path / "r")])
    assert rc == 0, err
    assert ran[0].plies_deg == [0, 45, -45, 90, 90, -45, 45, 0] and sum(ran[0].ply_thicknesses) == pytest.approx(1.0)


def test_layup_sweep_flags(tmp_path, monkeypatch):
    """--layups gives one config per layup through the schema; a bad one, or --layups with
    --fiber-angle or --fiber-angles, exits 2 before any work."""
    import perilam.sweep as sw

    seen = []
    monkeypatch.setattr(sw, "run_sweep", lambda cfgs, out, **kw: seen.extend(cfgs) or {"dir": [1] * len(cfgs)})
    rc, err, _ = _main(["sweep", "cut", "--layups", "0/90s,45/-45s", "--n", "40", "--out", str(tmp_path / "s")])
    assert rc == 0, err
    assert [c.plies_deg for c in seen] == [[0, 90, 90, 0], [45, -45, -45, 45]]
    for argv in (["--layups", "0/abc"], ["--layups", "0/90", "--fiber-angle", "30"], ["--layups", "0/90", "--fiber-angles", "0,45"]):
        out = tmp_path / "bad"
        rc, err, _ = _main(["sweep", "cut", *argv, "--out", str(out)])
        _assert_clean_failure(rc, err, out)


def test_a_cut_short_of_equilibrium_is_reported_with_a_warning(tmp_path):
    """cli._report prints a warning on stderr exactly when summary.json says the forces are
    not equilibrium forces (equilibrium_met false), naming the imbalance and the
    increments that relaxed; a balanced run and the study's loading (None) print none."""
    base = {"scenario": "cutting", "mean_cutting_force_N": 50.7, "equilibrium_imbalance": 0.867, "converged_increments": 3,
            "tool_increments": 100}
    for met, warned in ((False, True), (True, False), (None, False)):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            cli._report({**base, "equilibrium_met": met}, tmp_path)
        lines = [l for l in err.getvalue().splitlines() if l.startswith("perilam: warning: ")]
        assert len(lines) == warned
        if warned:
            assert "equilibrium_imbalance 0.867 is above 0.05" in lines[0] and "3 of 100 increments" in lines[0]


def test_the_report_prints_each_mean_force_with_its_interval(tmp_path):
    """The default mode reports equilibrium forces with their uncertainty, and the lines a
    user reads say so: each mean force with the 95 % half-width of its mean where
    summary.json has one, the bare mean where it has none (too few samples)."""
    s = {"scenario": "cutting", "mean_cutting_force_N": 6.41, "cutting_force_ci95_N": 0.7046, "mean_thrust_force_N": 4.56,
         "thrust_force_ci95_N": None}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        cli._report(s, tmp_path)
    lines = {l.split()[0]: l for l in out.getvalue().splitlines()[1:]}
    assert lines["mean_cutting_force_N"].split()[1:] == ["6.41", "+-", "0.7", "(95", "%", "of", "the", "mean)"]
    assert lines["mean_thrust_force_N"].split()[1:] == ["4.56"]
