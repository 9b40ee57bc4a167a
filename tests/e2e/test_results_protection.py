"""Runs that protect their results (issue 13), end to end in real processes:

* two runs into one folder: the second is refused at once (exit 2, one line naming the
  folder and the holder's pid) and the folder holds only the first run's files;
* a killed run's stale lock is taken over with a warning (``perilam resume``);
* ``--overwrite`` removes every old file; without it another run's results are refused;
* ``perilam cut --n 4000`` is refused before any work, in under 2 s;
* an unreachable scheduler gives one line and exit 2 within ``--connect-timeout``; a
  scheduler killed mid-sweep leaves the finished angles on disk and a re-run continues.
"""
from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from _runs import env, kill, run, start, summary, wait_for

LOCK = ".perilam.lock"
# long enough (about 5 s) that a second process starts and is refused while it runs
LONG = ["tension", "--nx", 20, "--ny", 40, "--steps", 8000, "--no-plots", "--no-progress"]
DASK = str(Path(sys.executable).parent / "dask")


def _error_lines(stderr: str) -> list[str]:
    return [l for l in stderr.strip().splitlines() if l.strip()]


def _files(folder: Path) -> dict[str, tuple[int, int]]:
    """name -> (inode, mtime) of every file below ``folder``."""
    return {str(p.relative_to(folder)): (p.stat().st_ino, p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()}


def test_second_run_into_a_folder_in_use_is_refused(tmp_path):
    out = tmp_path / "same"
    a = start(LONG + ["--fiber-angle", 0, "--out", out])
    try:
        assert wait_for(out / LOCK, a), a.communicate()[1]
        t0 = time.monotonic()
        b = run(LONG + ["--fiber-angle", 45, "--out", out])
        refused_in = time.monotonic() - t0
        assert a.poll() is None, "the first run ended before the second was refused: test not meaningful"
        so, se = a.communicate(timeout=120)
    finally:
        kill(a)
    assert a.returncode == 0, se
    assert b.returncode == 2, b.stderr
    lines = _error_lines(b.stderr)
    assert len(lines) == 1 and "Traceback" not in b.stderr, b.stderr
    assert lines[0].startswith(f"perilam: error: out: {out} is in use by process {a.pid}"), lines[0]
    assert refused_in < 30
    # every file is the first run's: its inputs, written after it started, none of the second's
    s = summary(out)
    assert s["fiber_angle_deg"] == 0.0 and s["inputs"]["fiber_angle_deg"] == 0.0 and s["completed"]
    assert json.loads((out / "config.json").read_text())["fiber_angle_deg"] == 0.0
    assert sorted(_files(out)) == ["config.json", "fields.npz", "fields.vtu", "history.csv", "summary.json"]
    assert s["provenance"]["command"].endswith(f"--fiber-angle 0 --out {out}")


def test_killed_run_leaves_a_stale_lock_that_is_taken_over(tmp_path):
    out = tmp_path / "killed"
    args = LONG + ["--checkpoint-every", 200, "--out", out]
    a = start(args)
    try:
        assert wait_for(out / "checkpoint.npz", a), a.communicate()[1]
        kill(a, signal.SIGKILL)
        a.wait(30)
    finally:
        kill(a)
    assert (out / LOCK).exists() and json.loads((out / LOCK).read_text())["pid"] == a.pid
    # a fresh run is refused (the unfinished run is there) and told how to continue it
    r = run(args)
    assert r.returncode == 2 and len(_error_lines(r.stderr)) == 1 and f"perilam resume {out}" in r.stderr, r.stderr
    assert (out / LOCK).exists()  # a refused run leaves the stale lock (and all else) as it was
    r = run(["resume", out, "--no-progress"])
    assert r.returncode == 0, r.stderr
    assert "stale lock" in r.stderr and f"process {a.pid}" in r.stderr, r.stderr
    assert summary(out)["completed"] and not (out / LOCK).exists()


def test_overwrite_removes_every_old_file(tmp_path):
    out = tmp_path / "old"
    r = run(["cut", "--n", 40, "--depth", 0.6, "--cut-length", 0.5, "--steps", 200, "--substeps", 1, "--relax-tolerance", 0, "--vtu-frames", 4, "--no-plots",
             "--no-progress", "--out", out])
    assert r.returncode == 0, r.stderr
    (out / "damage_zoom.png").write_bytes(b"an old picture")  # what an earlier run with plots left
    (out / ".fields.npz.x1y2.tmp").write_bytes(b"a temp file of a killed write")
    (out / "notes.txt").write_text("the user's own file")
    old = _files(out)
    assert "series.pvd" in old and any(k.startswith("series/") for k in old)
    new = ["tension", "--nx", 20, "--ny", 40, "--steps", 50, "--no-plots", "--no-progress", "--out", out]
    r = run(new)
    assert r.returncode == 2 and len(_error_lines(r.stderr)) == 1, r.stderr
    assert "holds the results of another run" in r.stderr and "--overwrite" in r.stderr
    assert _files(out) == old  # refused: nothing touched
    r = run(new + ["--overwrite"])
    assert r.returncode == 0, r.stderr
    now = _files(out)
    survivors = [k for k in old if k in now and now[k] == old[k] and k != "notes.txt"]
    assert survivors == [], f"old files left beside the new run's: {survivors}"
    assert sorted(now) == ["config.json", "fields.npz", "fields.vtu", "history.csv", "notes.txt", "summary.json"]
    assert summary(out)["scenario"] == "tension"


def test_cut_n4000_is_refused_before_any_work(tmp_path, monkeypatch):
    from perilam import cli, resources

    out = tmp_path / "big"
    # in-process on a "24 GB machine": the refusal itself, timed
    monkeypatch.setattr(resources, "available_bytes", lambda: 24 * 2**30)
    t0 = time.perf_counter()
    rc = cli.main(["cut", "--n", "4000", "--out", str(out)])
    took = time.perf_counter() - t0
    assert rc == 2 and took < 2.0, took
    assert not out.exists()
    monkeypatch.undo()
    # a real process on this machine, where it has less memory than the estimate
    need = resources.estimate(cli._to_config("cutting", {"n": 4000})).peak_bytes
    if (resources.available_bytes() or 0) >= need:
        pytest.skip("this machine has the memory for n = 4000")
    t0 = time.monotonic()
    r = run(["cut", "--n", 4000, "--out", out])
    took = time.monotonic() - t0
    assert r.returncode == 2, r.stderr
    line, = _error_lines(r.stderr)
    assert line.startswith("perilam: error: n: this run needs an estimated ") and "--force" in line and "coarser grid" in line
    assert took < 10.0, took  # process start and imports included; the check itself is timed above
    assert not out.exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# the tool moved at every step: each run takes all its steps (a relaxed single increment of
# 0.5 mm would be refused: it exceeds the contact radius, config.CuttingConfig)
SWEEP = ["--n", 40, "--depth", 0.6, "--cut-length", 0.5, "--substeps", 1, "--relax-tolerance", 0, "--no-plots", "--no-vtu"]


def test_unreachable_scheduler_is_one_line_within_the_timeout(tmp_path):
    out = tmp_path / "sweep"
    port = _free_port()  # bound and released: nothing listens there
    t0 = time.monotonic()
    r = run(["sweep", "cut", "--fiber-angles", "0,90", "--steps", 200, "--scheduler", f"tcp://127.0.0.1:{port}",
             "--connect-timeout", 2, "--out", out] + SWEEP, timeout=60)
    took = time.monotonic() - t0
    assert r.returncode == 2, r.stderr
    line, = _error_lines(r.stderr)
    assert line.startswith(f"perilam: error: scheduler: cannot connect to tcp://127.0.0.1:{port} within 2 s"), line
    assert 2.0 <= took < 2.0 + 10.0, took  # waits the timeout, then a few s of start-up and shut-down at most
    assert not out.exists()
    r = run(["sweep", "cut", "--fiber-angles", "0", "--scheduler", "tcp://127.0.0.1", "--out", out] + SWEEP, timeout=60)
    assert r.returncode == 2 and len(_error_lines(r.stderr)) == 1 and "not a scheduler address" in r.stderr, r.stderr


def test_scheduler_killed_mid_sweep_keeps_finished_angles_and_rerun_continues(tmp_path):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "dask.log", "w")
    out = tmp_path / "sweep"
    first, second = out / "angle_000", out / "angle_090"
    # angle 0 first: one worker, one thread, tasks in submission order; the scheduler dies
    # once the second angle has started
    args = ["sweep", "cut", "--fiber-angles", "0,90", "--steps", 1500, "--scheduler", addr, "--out", out] + SWEEP
    procs = []
    try:
        sched = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                 env=env(1), stdout=log, stderr=log)
        procs.append(sched)
        worker = subprocess.Popen([DASK, "worker", addr, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                                   "--no-dashboard", "--death-timeout", "30"], env=env(1), stdout=log, stderr=log)
        procs.append(worker)
        sweep = start(args)
        procs.append(sweep)
        t0 = time.monotonic()
        while not ((first / "summary.json").exists() and (second / "config.json").exists()):
            assert sweep.poll() is None, sweep.communicate()[1]
            assert time.monotonic() - t0 < 180, "timed out waiting for the first angle"
            time.sleep(0.02)
        sched.send_signal(signal.SIGKILL)
        # a worker that lost its scheduler ends its task anyway, and an angle of 1500 steps
        # at n = 40 takes about 0.5 s, less than the sweep may take to see the scheduler
        # gone (the test failed 3 times in 8 on 2026-12-25 when the worker was killed after
        # the sweep had ended): killed with the scheduler, it leaves the second angle unfinished
        worker.send_signal(signal.SIGKILL)
        worker.wait(30)
        so, se = sweep.communicate(timeout=120)
    finally:
        for p in procs:
            kill(p)
        log.close()
    assert sweep.returncode == 2, se
    assert "Traceback" not in se
    line, = [l for l in _error_lines(se) if l.startswith("perilam: error:")]
    assert line.startswith("perilam: error: scheduler: lost the connection to the scheduler") and "after 1 of 2 angles" in line, line
    assert len([l for l in _error_lines(se) if not l.startswith("perilam: warning")]) == 1, se
    s0 = summary(first)
    assert s0["completed"] and s0["fiber_angle_deg"] == 0.0
    assert not (second / "summary.json").exists()
    stamp = (first / "summary.json").stat().st_mtime_ns
    # re-run on a local cluster: angle 0 is skipped, angle 90 runs (taking over its stale lock)
    r = run(["sweep", "cut", "--fiber-angles", "0,90", "--steps", 1500, "--workers", 1, "--out", out] + SWEEP, timeout=240)
    assert r.returncode == 0, r.stderr
    assert "angle 0 deg done" not in r.stdout and "angle 90 deg done" in r.stdout
    assert (first / "summary.json").stat().st_mtime_ns == stamp
    assert summary(second)["completed"]
    assert len((out / "sweep.csv").read_text().splitlines()) == 3
