"""Bad input: every setting of the schema and the CLI is validated before any work; a
failure is one clear line per field (naming it and what is allowed), exit status 2, no
traceback, nothing written.  Property-based: random and malformed configs (dicts, TOML
files, CLI flags) give either a valid config or such an error, never a traceback."""
from __future__ import annotations

import contextlib
import io
import math
import re
import typing

import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

from perilam import cli, config

from _runs import run

MODELS = {"": (config.TensionConfig, config.CuttingConfig), "material": (config.LaminaConfig, config.IsotropicConfig),
          "output": (config.OutputConfig,)}
FIELDS = {f"{pre + '.' if pre else ''}{n}" for pre, ms in MODELS.items() for m in ms for n in m.model_fields}
REAL = FIELDS | {"config", "scenario", "material", "output", "out", "dir"}
LINE = re.compile(r"^([A-Za-z_][\w.]*): (.+)$")


def _check_lines(lines):
    assert lines, "an error must say something"
    for line in lines:
        m = LINE.match(line)
        assert m, f"not 'field: message': {line!r}"
        name, msg = m.groups()
        assert name in REAL, f"{name!r} is no field: {line!r}"
        assert "Traceback" not in line and len(line) < 600


# ---------------------------------------------------------------- strategies

def _values():
    return st.one_of(
        st.none(), st.booleans(), st.integers(-10**6, 10**6), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-1e4, 1e4), st.text(max_size=8), st.sampled_from(["tension", "cutting", "lamina", "isotropic", "adr", "verlet",
                                                                    "clamped", "sliding", "study", "calibrated", "1e3", "nan"]),
        st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
    )


def _plausible(name, info):
    """Mostly in-range values of the right type, so that valid configs occur too."""
    ann = info.annotation
    if ann is bool:
        return st.booleans()
    if ann is int:
        return st.integers(0, 400)
    if ann is float:
        return st.floats(-5, 200, allow_nan=False)
    args = typing.get_args(ann)
    if args and all(isinstance(a, str) for a in args):
        return st.sampled_from(args)
    return _values()


def _table(models, depth=0):
    keys = sorted({n for m in models for n in m.model_fields} - {"material", "output"})
    info = {n: m.model_fields[n] for m in models for n in m.model_fields}
    entries = {k: st.integers(0, 9).flatmap(lambda i, k=k: _values() if i == 0 else _plausible(k, info[k])) for k in keys}
    base = st.fixed_dictionaries({}, optional=entries)
    extra = st.dictionaries(st.text(min_size=1, max_size=6), _values(), max_size=1)
    return st.tuples(base, extra, st.booleans()).map(lambda t: {**t[0], **t[1]} if t[2] else t[0])


materials = st.one_of(_table(MODELS["material"]), _values())
outputs = st.one_of(_table(MODELS["output"]), _values())


@st.composite
def configs(draw):
    d = draw(_table(MODELS[""]))
    d["scenario"] = draw(st.one_of(st.sampled_from(["tension", "cutting"]), _values()))
    if draw(st.booleans()):
        d["material"] = draw(materials)
    if draw(st.booleans()):
        d["output"] = draw(outputs)
    if draw(st.integers(0, 9)) == 0:
        d.pop("scenario")
    return d


@st.composite
def small_tension(draw):
    """Configs near the valid region (tension), to reach the geometry rules."""
    nx = draw(st.integers(4, 40))
    d = {"scenario": "tension", "nx": nx, "ny": draw(st.sampled_from([2 * nx, 2 * nx + 1, nx])),
         "hole_diameter": draw(st.floats(0, 60)), "grip_displacement": draw(st.floats(-120, 120)),
         "horizon_factor": draw(st.floats(0.5, 9)), "tolerance_deg": draw(st.floats(0, 50)),
         "fiber_angle_deg": draw(st.floats(-400, 400)), "steps": draw(st.integers(-2, 50)),
         "increments": draw(st.integers(0, 60))}
    return {k: v for k, v in d.items() if draw(st.integers(0, 5)) or k == "scenario"}


@st.composite
def one_change(draw):
    """A default config with one setting (possibly nested) set to a random value: reaches
    every field's own rule and message."""
    scen = draw(st.sampled_from(["tension", "cutting"]))
    model = config.TensionConfig if scen == "tension" else config.CuttingConfig
    where = draw(st.sampled_from(["", "material", "isotropic", "output"]))
    d = {"scenario": scen}
    if where == "":
        key = draw(st.sampled_from(sorted(set(model.model_fields) - {"scenario", "material", "output"})))
        d[key] = draw(st.one_of(_plausible(key, model.model_fields[key]), _values()))
    else:
        m = {"material": config.LaminaConfig, "isotropic": config.IsotropicConfig, "output": config.OutputConfig}[where]
        key = draw(st.sampled_from(sorted(m.model_fields)))
        sub = {"kind": "isotropic"} if where == "isotropic" else {}
        sub[key] = draw(st.one_of(_plausible(key, m.model_fields[key]), _values()))
        d["output" if where == "output" else "material"] = sub
    if scen == "cutting" and draw(st.booleans()):
        d.update(n=40, depth=0.6, cut_length=1.0)  # small enough for quick preflight
    return d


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
    config.parse(cfg.model_dump())  # a valid config survives its own round trip
    try:
        cli._preflight(cfg)
    except cli.InputError as e:
        _check_lines(e.lines)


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
    if not isinstance(data, dict):
        return
    f = tmp_path / "case.toml"
    f.write_text(tomli_w.dumps(data))
    out = tmp_path / "out_run"
    rc, err, ran = _main(["run", str(f), "--out", str(out), "--no-progress"])
    event(f"exit {rc}")
    if rc == 0:
        assert ran and ran[0].scenario == data["scenario"]
    else:
        _assert_clean_failure(rc, err, out)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=60), st.text(max_size=60)))
def test_malformed_toml_file(tmp_path, blob):
    f = tmp_path / "bad.toml"
    f.write_bytes(blob if isinstance(blob, bytes) else blob.encode())
    out = tmp_path / "out_bad"
    rc, err, ran = _main(["run", str(f), "--out", str(out), "--no-progress"])
    if rc != 0:
        _assert_clean_failure(rc, err, out)


FLAGS = {
    "tension": ["--nx", "--ny", "--width", "--length", "--hole-diameter", "--grip-displacement", "--grip", "--increments"],
    "cut": ["--n", "--depth", "--rake", "--clearance", "--edge-radius", "--cut-length", "--contact-factor",
            "--contact-radius", "--friction", "--vtu-frames"],
    "common": ["--fiber-angle", "--horizon-factor", "--tolerance", "--thickness", "--steps", "--bond-constants",
               "--solver", "--material", "--checkpoint-every"],
}
flag_values = st.one_of(st.integers(-10, 500).map(str), st.floats(-100, 500).map(repr),
                        st.sampled_from(["abc", "", "1e400", "-0", "inf", "clamped", "adr", "isotropic", "study", "3", "0.5"]))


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
        assert ran
    else:
        _assert_clean_failure(rc, err, out)


# ---------------------------------------------------------------- named rules, real processes

CASES = [
    (["tension", "--hole-diameter", "60"], "hole_diameter", "inside the"),
    (["tension", "--nx", "20", "--ny", "41"], "ny", "square"),
    (["tension", "--horizon-factor", "0.5"], "horizon_factor", "[1, 8]"),
    (["tension", "--tolerance", "45"], "tolerance_deg", "(0, 45)"),
    (["tension", "--fiber-angle", "10", "--tolerance", "1"], "fiber_angle_deg", "no fibre"),
    (["tension", "--grip-displacement", "0"], "grip_displacement", "non-zero"),
    (["tension", "--increments", "50", "--steps", "10"], "increments", "steps"),
    (["tension", "--checkpoint-every", "-1"], "output.checkpoint_every", "[0, "),
    (["tension", "--width", "-5"], "width", "(0, 10000]"),
    (["cut", "--depth", "7.9"], "depth", "the workpiece height less the fixture layers"),
]


@pytest.mark.parametrize("argv, field, text", CASES)
def test_named_rules_in_process(tmp_path, argv, field, text):
    out = tmp_path / "o"
    rc, err, ran = _main(argv + ["--out", str(out)])
    _assert_clean_failure(rc, err, out)
    assert f"perilam: error: {field}: " in err and text in err, err
    assert not ran


def test_real_process_exit_status_and_nothing_written(tmp_path):
    out = tmp_path / "o" / "deeper"
    for argv in (["tension", "--hole-diameter", "60"], ["cut", "--depth", "7.9"], ["tension", "--nx", "abc"]):
        r = run(argv + ["--out", out])
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert not (tmp_path / "o").exists()
    f = tmp_path / "afile"
    f.write_text("")
    r = run(["tension", "--nx", "20", "--ny", "40", "--out", f / "sub"])
    assert r.returncode == 2 and "out: " in r.stderr and "Traceback" not in r.stderr
    r = run(["run", tmp_path / "missing.toml", "--out", out])
    assert r.returncode == 2 and "config: file not found" in r.stderr


def test_messages_name_range_and_unit():
    with pytest.raises(ValidationError) as e:
        config.parse({"scenario": "tension", "thickness": "thick", "material": {"E1": -1}, "output": {"vtu_frames": 1.5},
                      "colour": "red"})
    lines = config.format_errors(e.value)
    assert "thickness: must be a finite number in (0, 1000] (lamina thickness h, mm); got 'thick'" in lines
    assert "material.E1: must be a finite number in (0, 10000000] (fibre-direction modulus, MPa); got -1" in lines
    assert any(l.startswith("output.vtu_frames: must be an integer in [0, 10000]") for l in lines)
    assert any(l.startswith("config: unknown setting 'colour'; allowed settings: ") and "grip_displacement" in l for l in lines)
    assert math.isfinite(len(lines)) and len(lines) == 4
