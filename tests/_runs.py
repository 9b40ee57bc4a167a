"""Helpers shared by the end-to-end and unit tests: CLI runs in subprocesses, run folders
compared bit for bit.  Importable from every test folder (tests/conftest.py puts tests/ on
sys.path)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CACHE = os.environ.get("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
#: summary entries that legitimately differ between two runs of the same input
TIMING_KEYS = {"wall_time_s", "build_time_s", "pictures", "provenance"}  # provenance: start/end times, command


def env(threads: int = 1) -> dict:
    e = dict(os.environ)
    e["NUMBA_NUM_THREADS"] = str(threads)
    e["NUMBA_CACHE_DIR"] = CACHE
    e["PYTHONUNBUFFERED"] = "1"
    return e


def cli(*args) -> list[str]:
    return [sys.executable, "-m", "perilam.cli", *map(str, args)]


def run(args, threads=1, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run(cli(*args), env=env(threads), capture_output=True, text=True, timeout=timeout)


def start(args, threads=1) -> subprocess.Popen:
    return subprocess.Popen(cli(*args), env=env(threads), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(path: Path, proc: subprocess.Popen, timeout=90.0) -> bool:
    """Poll until ``path`` exists; False if the process ended first."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists():
            return True
        if proc.poll() is not None:
            return path.exists()
        time.sleep(0.01)
    return False


def kill(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    if proc.poll() is None:
        proc.send_signal(sig)


def fields(out: Path) -> dict:
    with np.load(Path(out) / "fields.npz") as z:
        return {k: z[k].copy() for k in z.files}


def summary(out: Path) -> dict:
    return json.loads((Path(out) / "summary.json").read_text())


def assert_same_bits(a: Path, b: Path) -> None:
    """fields.npz, history.csv and summary.json numbers of two run folders are identical."""
    fa, fb = fields(a), fields(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        assert fa[k].dtype == fb[k].dtype and fa[k].shape == fb[k].shape, k
        assert fa[k].tobytes() == fb[k].tobytes(), f"fields.npz[{k}] differs"
    assert (Path(a) / "history.csv").read_text() == (Path(b) / "history.csv").read_text()
    sa, sb = summary(a), summary(b)
    for k in (sa.keys() | sb.keys()) - TIMING_KEYS:
        assert sa.get(k) == sb.get(k), f"summary[{k}]: {sa.get(k)!r} != {sb.get(k)!r}"


def inject_force(monkeypatch, step: int, point: int, value: float):
    """Spoil the force density of ``point`` (y component) at ``step`` of every run in the
    test, through the loop's first force term; returns the original method to put back."""
    from perilam.forces import BondForce

    orig = BondForce.write  # the loop's first term writes the force density

    def write(self, n, state, force):
        orig(self, n, state, force)
        if n == step:
            force[point, 1] = value

    monkeypatch.setattr(BondForce, "write", write)
    return orig
