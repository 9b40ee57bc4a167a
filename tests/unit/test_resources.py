"""Resource estimate (perilam.resources): points and bonds counted from the geometry agree
with the built model; the peak-memory estimate is within 25 % of the peak measured in a
fresh process (max RSS) for cutting n = 100, 200, 300 and tension nx = 50, 100, 150; a
run that does not fit is refused with one line naming the grid field, or run with --force."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from perilam import cli, config, job, resources

from _runs import env

TOL = 0.25  # the bound; the fit itself is within 3 % on this machine (docs/reliability.md)


@pytest.mark.parametrize("data", [
    dict(scenario="tension", nx=20, ny=40),
    dict(scenario="tension", nx=24, ny=48, hole_diameter=0.0, horizon_factor=4.0),
    dict(scenario="tension", nx=30, ny=60, hole_diameter=20.0, horizon_factor=2.5),
    dict(scenario="cutting", n=40, depth=0.6, cut_length=0.1),  # built with 10 steps: one increment within r_sh
    dict(scenario="cutting", n=50, depth=0.6, cut_length=0.1, horizon_factor=4.0),
])
def test_counts_match_the_built_model(data):
    cfg = config.parse(dict(data, steps=10))
    points, bonds = resources.count(cfg)
    sim = job.build(cfg)
    n_pts, n_b = sim.body.n_points, sim.system.n_bonds
    assert abs(points - n_pts) <= 0.01 * n_pts, (points, n_pts)
    assert abs(bonds - n_b) <= 0.02 * n_b, (bonds, n_b)
    assert sim.internal.layout_name == resources.LAYOUT


def _peak_mb(argv) -> tuple[float, dict]:
    """Peak RSS (MB, VmHWM) of a fresh process running the CLI, and the run's summary."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        # VmHWM, the peak RSS of this process image: ru_maxrss would carry the parent's
        # peak over fork + exec (Linux), so a large test process would mask the child's
        code = ("import sys; from perilam.cli import main; rc = main(sys.argv[1:]); "
                "print('MAXRSS_KB', next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM:'))); sys.exit(rc)")
        r = subprocess.run([sys.executable, "-c", code, *map(str, argv), "--steps", "5", "--no-plots", "--no-vtu", "--no-progress",
                            "--out", str(out)], env=env(1), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        kb = int(next(l for l in r.stdout.splitlines() if l.startswith("MAXRSS_KB")).split()[1])
        return kb / 1024, json.loads((out / "summary.json").read_text())


GRIDS = [("cut", "--n", 100), ("cut", "--n", 200), ("cut", "--n", 300),
         ("tension", "--nx", 50), ("tension", "--nx", 100), ("tension", "--nx", 150)]


@pytest.mark.parametrize("cmd, flag, n", GRIDS, ids=[f"{c}-{n}" for c, _, n in GRIDS])
def test_estimate_within_25_percent_of_measured_peak(cmd, flag, n):
    # a cut's 5 steps are one increment: a short travel keeps it within the contact radius
    argv = [cmd, flag, n] + (["--ny", 2 * n] if cmd == "tension" else ["--cut-length", 0.02])
    peak, s = _peak_mb(argv)
    est = resources.estimate(config.parse(s["inputs"]), n_threads=1)
    assert est.points == pytest.approx(s["n_points_total"], rel=0.01)
    assert est.bonds == pytest.approx(s["n_directed_bonds"], rel=0.01)
    ratio = est.peak_bytes / 2**20 / peak
    print(f"{cmd} {flag} {n}: estimate {est.peak_bytes / 2**20:.0f} MB, measured {peak:.0f} MB, ratio {ratio:.3f}")
    assert abs(ratio - 1) <= TOL, f"estimate {est.peak_bytes / 2**20:.0f} MB vs measured peak {peak:.0f} MB"


def test_refusal_names_estimate_available_and_the_way_out(capsys):
    cfg = config.parse(dict(scenario="cutting", n=1000))
    est = resources.estimate(cfg)
    with pytest.raises(resources.ResourceError) as e:
        resources.check(cfg, available=0.5 * est.peak_bytes)
    msg = str(e.value)
    assert msg.startswith("n: this run needs an estimated ") and "is available" in msg
    assert "coarser grid (n <= " in msg and "--force" in msg
    n_fit = int(msg.split("n <= ")[1].split(")")[0])
    smaller = config.parse(dict(scenario="cutting", n=n_fit))
    assert resources.estimate(smaller).peak_bytes <= 0.5 * est.peak_bytes * 1.02  # the suggested grid fits
    assert capsys.readouterr().out == ""  # no header for a refused run
    resources.check(cfg, force=True, available=0.5 * est.peak_bytes)  # --force: goes on
    assert "peak memory about" in capsys.readouterr().out


def test_cli_refuses_before_the_build(tmp_path, monkeypatch, capsys):
    built = []
    monkeypatch.setattr(job, "build", lambda cfg: built.append(cfg))
    monkeypatch.setattr(resources, "available_bytes", lambda: 100 * 2**20)  # 100 MB
    out = tmp_path / "o"
    assert cli.main(["tension", "--nx", "100", "--ny", "200", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("perilam: error: nx: this run needs an estimated ") and "100 MB is available" in err[0]
    assert not built and not out.exists()


def test_header_states_memory_and_time_per_step(capsys):
    est = resources.check(config.parse(dict(scenario="tension", nx=50, ny=100)), available=8 * 2**30)
    line = capsys.readouterr().out.strip()
    assert line.startswith("perilam: estimate: ") and f"{est.bonds:,} bonds" in line
    assert "peak memory about" in line and "of 8.0 GB available" in line and "per step" in line
    assert est.seconds_per_step > resources.STEP_S


def test_available_memory_is_positive_and_at_most_the_machine():
    a = resources.available_bytes()
    with open("/proc/meminfo") as fh:
        total = next(float(l.split()[1]) * 1024 for l in fh if l.startswith("MemTotal:"))
    assert a is not None and 0 < a <= total
