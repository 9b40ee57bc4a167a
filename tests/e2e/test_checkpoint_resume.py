"""Checkpoints and resume through the CLI, in real processes: a run killed (SIGKILL) or
interrupted (SIGINT) and resumed gives the same bits as an uninterrupted run with the same
thread count; ``perilam resume`` of a broken folder is a clean input error.  (In-process
save/load round trips: tests/unit/test_checkpoint.py.)"""
from __future__ import annotations

import signal

import pytest

from perilam import checkpoint

from _runs import assert_same_bits, kill, run, start, summary, wait_for

# real processes and whole runs: deselect with -m 'not slow' for a quick unit loop
pytestmark = pytest.mark.slow

STEPS, INC, EVERY = 900, 3, 40
ARGS = [
    "tension", "--nx", 20, "--ny", 40, "--steps", STEPS, "--increments", INC, "--grip-displacement", 1.0,
    "--checkpoint-every", EVERY, "--no-vtu", "--no-plots", "--no-progress",
]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    out = tmp_path_factory.mktemp("base") / "run"
    r = run(ARGS + ["--out", out])
    assert r.returncode == 0, r.stderr
    s = summary(out)
    assert s["completed"] and s["broken_bonds"] > 0  # failure active: a sensitive comparison
    assert not (out / checkpoint.NAME).exists()  # a finished run removes its checkpoint
    return out


def test_sigkill_then_resume_is_bit_identical(baseline, tmp_path):
    out = tmp_path / "run"
    p = start(ARGS + ["--out", out])
    try:
        assert wait_for(out / checkpoint.NAME, p), p.communicate()[1]
        kill(p, signal.SIGKILL)
        p.wait(30)
    finally:
        kill(p)
    assert p.returncode == -signal.SIGKILL
    assert not (out / "summary.json").exists(), "run finished before the kill: test not meaningful"
    k = checkpoint.step_of(out / checkpoint.NAME)
    assert 0 < k < STEPS and k % EVERY == 0
    r = run(["resume", out, "--no-progress"])
    assert r.returncode == 0, r.stderr
    assert not (out / checkpoint.NAME).exists()
    assert_same_bits(baseline, out)
    # a second resume of a finished run does nothing
    r = run(["resume", out, "--no-progress"])
    assert r.returncode == 0 and "already complete" in r.stdout


def test_sigint_stops_cleanly_and_resumes(baseline, tmp_path):
    out = tmp_path / "run"
    p = start(ARGS + ["--out", out])
    try:
        assert wait_for(out / checkpoint.NAME, p)
        kill(p, signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        kill(p)
    assert p.returncode == 130, err
    assert "Traceback" not in err and f"perilam resume {out}" in err
    s = summary(out)
    assert not s["completed"] and 0 < s["steps"] < STEPS
    assert checkpoint.step_of(out / checkpoint.NAME) == s["steps"]  # state of the stop, not an older one
    r = run(["resume", out, "--no-progress"])
    assert r.returncode == 0, r.stderr
    assert_same_bits(baseline, out)


def test_resume_of_a_broken_folder_is_a_clean_input_error(tmp_path):
    r = run(["resume", tmp_path / "nothing", "--no-progress"])
    assert r.returncode == 2 and "no config.json" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "config.json").write_text("{ not json")
    r = run(["resume", tmp_path, "--no-progress"])
    assert r.returncode == 2 and "config.json" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "config.json").write_text('{"scenario": "tension", "nx": 20, "ny": 40, "steps": 50}')
    (tmp_path / checkpoint.NAME).write_bytes(b"garbage")
    r = run(["resume", tmp_path, "--no-progress"])
    assert r.returncode == 2 and "checkpoint" in r.stderr and "Traceback" not in r.stderr
