"""config.py: the schema.  Random and malformed configs give either a valid config (that
survives its own round trip) or one 'field: message' line per bad field; the messages
name the range and the unit."""
from __future__ import annotations

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from perilam import cli, config

from _inputs import _check_lines, _values, configs, one_change, small_tension

# ---------------------------------------------------------------- config.parse


@settings(max_examples=400, deadline=None)
@given(st.one_of(configs(), small_tension(), one_change(), _values()))
def test_parse_gives_config_or_field_errors(data):
    try:
        cfg = config.parse(data)
    except ValidationError as e:
        lines = config.format_errors(e)
        event("invalid: " + lines[0].split(":")[0])
        _check_lines(lines)
        return
    event("valid " + cfg.scenario)
    assert cfg.scenario in ("tension", "cutting")
    assert config.parse(cfg.model_dump()) == cfg  # a valid config survives its own round trip
    try:
        cli._preflight(cfg)
    except cli.InputError as e:
        _check_lines(e.lines)


def test_messages_name_range_and_unit():
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "tension", "thickness": "thick", "material": {"E1": -1}, "output": {"vtu_frames": 1.5},
                      "colour": "red"})
    lines = config.format_errors(e.value)
    assert "thickness: must be a finite number in (0, 1000] (lamina (or whole laminate) thickness h, mm); got 'thick'" in lines
    assert "material.E1: must be a finite number in (0, 10000000] (fibre-direction modulus, MPa); got -1" in lines
    assert any(l.startswith("output.vtu_frames: must be an integer in [0, 10000]") for l in lines)
    assert any(l.startswith("config: unknown setting 'colour'; allowed settings: ") and "grip_displacement" in l for l in lines)
    assert len(lines) == 4, lines  # one line per bad field, nothing else


# ---------------------------------------------------------------- named pieces of the schema

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name, scenario", [("tension.toml", "tension"), ("cutting.toml", "cutting"), ("cutting_study.toml", "cutting")])
def test_example_files_load(name, scenario):
    cfg = config.load(ROOT / "examples" / name)
    assert cfg.scenario == scenario
    assert config.parse(cfg.model_dump()) == cfg


def test_load_reads_a_toml_file(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('scenario = "tension"\nnx = 30\nny = 60\n[material]\nG12 = 4000.0\n[output]\nvtu = false\n')
    cfg = config.load(f)
    assert isinstance(cfg, config.TensionConfig)
    assert (cfg.nx, cfg.ny, cfg.material.G12, cfg.output.vtu) == (30, 60, 4000.0, False)
    assert cfg.material.build().G12 == 4000.0 and cfg.material.build().E1 == 133_000.0


def test_defaults_and_the_scenario_tag():
    t = config.TensionConfig()
    assert (t.nx, t.ny, t.hole_diameter, t.bond_constants, t.material.kind) == (150, 300, 10.0, "calibrated", "lamina")
    c = config.parse({"scenario": "cutting"})
    assert isinstance(c, config.CuttingConfig) and (c.n, c.depth, c.rake_deg) == (300, 0.2, 25.0)
    iso = config.parse({"scenario": "tension", "material": {"kind": "isotropic", "E": 1000.0}}).material.build()
    assert (iso.E, iso.nu) == (1000.0, 0.25)


def test_assignment_is_validated_too():
    cfg = config.TensionConfig(nx=30, ny=60)
    with pytest.raises(ValidationError):
        cfg.nx = 2
    assert cfg.nx == 30


def test_geometry_rules_name_their_field():
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "tension", "nx": 20, "ny": 41})
    assert any(line.startswith("ny: ") and "square" in line for line in config.format_errors(e.value))
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "cutting", "steps": 10, "substeps": 20})
    assert any(line.startswith("substeps: ") for line in config.format_errors(e.value))


def test_grid_spacing_and_cut_line_of_each_scenario():
    t = config.TensionConfig(width=50.0, nx=100, length=100.0, ny=200)
    assert t.dx == 0.5 and not hasattr(t, "cut_line")
    c = config.CuttingConfig(width=8.0, n=200, height=8.0, depth=0.2)
    assert c.dx == 0.04 and c.cut_line == pytest.approx(7.8)


def test_cutting_schedule_defaults_predictive_study_and_every_step():
    """The predictive default: 100 relaxed increments of at most 3000 steps (residual 1e-2
    and the balance test, docs/model.md decision 10); the tool moved every step keeps its
    old budget of 60 000 steps; the study preset its 4000."""
    c = config.CuttingConfig(n=100)
    assert (c.steps, c.substeps, c.relax_tolerance, c.relax_balance) == (300_000, 3000, 1e-2, 0.02)
    assert c.steps // c.substeps == 100
    c = config.CuttingConfig(substeps=1)
    assert (c.steps, c.relax_tolerance) == (60_000, 0.0)
    c = config.CuttingConfig(preset="study")
    assert (c.steps, c.substeps, c.relax_tolerance) == (4000, 1, 0.0)
    assert config.CuttingConfig(steps=500, cut_length=0.02).substeps == 500


def test_the_default_schedule_grows_with_the_grid_beyond_100_points_across():
    """Finer than 100 points across, the step cap grows with the points across, 30 steps
    per point (ADR's relaxation time, docs/cutting.md "Step cap and increment on fine
    grids"), and the tool moves by at most 3/4 of the contact radius (dx) per increment, the
    share at which the force measured at n = 100 does not yet move; up to 100 points
    across the schedule is the measured 100 x 3000."""
    for n in (60, 100):
        c = config.CuttingConfig(n=n)
        assert (c.steps, c.substeps) == (300_000, 3000)
    for n, cap in ((150, 4500), (200, 6000)):
        c = config.CuttingConfig(n=n)
        assert (c.steps, c.substeps) == (100 * cap, cap)
    c = config.CuttingConfig()  # n = 300: dx = 8/300 mm, 3 mm of travel
    assert (c.steps // c.substeps, c.substeps) == (150, 9000)
    assert c.cut_length / (c.steps // c.substeps) <= 0.75 * c.dx * (1 + 1e-12)
    # the same run as the spelled-out settings of docs/cutting.md's n = 300 runs
    d = config.CuttingConfig(increment_dx=0.75, substeps=9000)
    assert (d.steps, d.substeps) == (c.steps, c.substeps)
    # a tall workpiece is more points across than n: its height sets the cap
    tall = config.CuttingConfig(n=100, height=24.0)
    assert tall.substeps == 9000 and tall.steps // tall.substeps == 100
    # a long travel: more increments, never more than 3/4 dx each
    long = config.CuttingConfig(n=200, cut_length=6.0)
    assert (long.steps // long.substeps, long.substeps) == (200, 6000)
    # the finest grid a cut accepts: the default stays within substeps' own bound
    assert config.CuttingConfig(n=4000).substeps == config.SUBSTEPS_MAX
    # given settings win: substeps alone keeps the default's increments, the preset its own budget
    assert config.CuttingConfig(substeps=9000).steps == 150 * 9000
    assert config.CuttingConfig(n=100, substeps=2000).steps == 100 * 2000
    assert config.CuttingConfig(preset="study").steps == 4000


def test_an_increment_per_dx_sets_the_increments_and_reads_back():
    """increment_dx = f: ceil(cut_length / (f dx)) increments of at most substeps steps, so
    the tool advances by at most f dx per increment at any grid (docs/cutting.md, "Tool
    increment"); a dump carrying its own steps reads back as the same config, other
    steps are refused by name, before any work."""
    for n, f in ((60, 0.25), (150, 0.25), (100, 0.3)):
        c = config.CuttingConfig(n=n, increment_dx=f)
        count = c.steps // c.substeps
        assert c.steps % c.substeps == 0 and c.substeps == (4500 if n == 150 else 3000)
        assert c.cut_length / count <= f * c.dx * (1 + 1e-12) < c.cut_length / (count - 1)
    c = config.CuttingConfig(n=150, increment_dx=0.25, substeps=2000)
    assert (c.steps, c.substeps) == (225 * 2000, 2000)
    assert config.CuttingConfig(**c.model_dump()) == c
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "cutting", "n": 100, "increment_dx": 0.25, "steps": 1000})
    assert any(line.startswith("increment_dx: ") and "450000" in line for line in config.format_errors(e.value))
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "cutting", "increment_dx": 0})
    assert any(line.startswith("increment_dx: ") for line in config.format_errors(e.value))


def test_an_increment_per_dx_leaves_a_bad_substeps_to_its_own_error():
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "cutting", "increment_dx": 0.25, "substeps": 0})
    assert any(line.startswith("substeps: ") for line in config.format_errors(e.value))


@pytest.mark.parametrize("kw, need", [(dict(n=300, steps=300_000, substeps=3000), 113),  # the old n = 300 default: 1.125 dx
                                      (dict(n=100, increment_dx=1.5), 38),
                                      (dict(n=200, contact_radius_factor=0.5, steps=300_000, substeps=3000), 150),
                                      (dict(n=300, steps=100, substeps=1), 113)])
def test_a_tool_increment_beyond_the_contact_radius_is_refused(kw, need):
    """An increment larger than r_sh = contact_radius_factor dx carries the tool past the
    points at its faces (docs/cutting.md "Step cap and increment on fine grids"): refused
    before any work, naming steps, the increment, r_sh and the increments needed."""
    with pytest.raises(ValueError) as e:
        config.CuttingConfig(**kw)
    msg = str(e.value)
    assert "steps: the tool increment" in msg and "contact radius" in msg and f"steps >= {need} x substeps" in msg
    # the increment of exactly r_sh is allowed, and a default schedule never exceeds it
    config.CuttingConfig(n=100, increment_dx=1.0)
    for n in (40, 150, 300, 600):
        c = config.CuttingConfig(n=n, contact_radius_factor=0.5)
        assert c.cut_length / (c.steps // c.substeps) <= 0.5 * c.dx * (1 + 1e-9)


@pytest.mark.parametrize("field", ["cut_length", "width", "height", "contact_radius_factor"])
@pytest.mark.parametrize("value", [float("inf"), float("nan")])
def test_a_non_finite_number_in_the_schedule_is_named_not_a_crash(field, value):
    """The default schedule is worked out before the fields' own checks; a non-finite
    travel or size must reach those checks (one 'field:' line) instead of failing there
    (hypothesis found `--cut-length 1e400` raising OverflowError)."""
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "cutting", field: value})
    lines = config.format_errors(e.value)
    assert any(line.startswith(f"{field}: must be a finite number") for line in lines), lines
