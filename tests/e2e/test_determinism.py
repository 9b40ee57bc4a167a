"""Determinism: the same input and thread count give the same bits; NUMBA_NUM_THREADS=1
and 2 agree within 1e-10 relative; kernels compiled in the process and loaded from the
cache give the same bits (each run in its own process)."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from _runs import assert_same_bits, cli, env, fields, run

# real processes and whole runs: deselect with -m 'not slow' for a quick unit loop
pytestmark = [pytest.mark.slow, pytest.mark.longest]

OUT = ["--no-vtu", "--no-plots", "--no-progress"]
CASES = {
    # bonds break (grip 1 mm = 1 % strain > Yt/E2): the most sensitive case
    "tension": ["tension", "--nx", 20, "--ny", 40, "--steps", 240, "--increments", 3, "--grip-displacement", 1.0] + OUT,
    "cutting": ["cut", "--n", 40, "--depth", 0.6, "--cut-length", 1.0, "--steps", 200, "--substeps", 1, "--relax-tolerance", 0] + OUT,
}
RTOL = 1e-10


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    done = {}

    def get(case, threads, tag=""):
        key = (case, threads, tag)
        if key not in done:
            out = tmp_path_factory.mktemp(f"{case}_{threads}{tag}")
            r = run(CASES[case] + ["--out", out], threads=threads)
            assert r.returncode == 0, r.stderr
            done[key] = out
        return done[key]

    return get


def test_same_input_same_threads_same_bits(runs):
    import json

    a = runs("tension", 2)
    assert json.loads((a / "summary.json").read_text())["broken_bonds"] > 0  # failure active: a sensitive case
    assert_same_bits(a, runs("tension", 2, "again"))


def _columns(out):
    import csv

    with open(out / "history.csv") as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([float(r[i]) if r[i] else np.nan for r in rows[1:]]) for i, name in enumerate(rows[0])}


@pytest.mark.parametrize("case", list(CASES))
def test_thread_counts_agree(runs, case):
    a, b = runs(case, 1), runs(case, 2)
    worst = {}
    for name, (x, y) in {**{f"fields.{k}": (v, fields(b)[k]) for k, v in fields(a).items()},
                         **{f"history.{k}": (v, _columns(b)[k]) for k, v in _columns(a).items()}}.items():
        assert x.shape == y.shape, name
        assert (np.isnan(x) == np.isnan(y)).all(), name
        ok = ~np.isnan(x)
        scale = max(np.abs(x[ok]).max() if ok.any() else 0.0, 1e-300)
        worst[name] = float(np.abs(x[ok] - y[ok]).max() / scale) if ok.any() else 0.0
    bad = {k: v for k, v in worst.items() if v > RTOL}
    assert not bad, f"1 vs 2 threads differ beyond {RTOL:g} (relative to each array's max): {bad}"


#: the tension case through every kernel module: the stencil layout (the default), the
#: pair list, the directed bonds, and two plies tied by interlayer bonds
KERNEL_CASES = {
    "stencil": [],
    "pairs": ["--kernel-layout", "pairs"],
    "directed": ["--kernel-layout", "directed"],
    "interlayer": ["--layup", "0/90"],
}


@pytest.mark.parametrize("kernels", list(KERNEL_CASES))
def test_compiled_and_cached_kernels_give_the_same_bits(tmp_path, kernels):
    """The same command run twice into one empty numba cache: the first process compiles
    every kernel, the second loads them.  Both give the same bits (docs/reliability.md,
    "What bits depend on": with FMA contraction allowed the stencil kernels did not, on an
    Intel Xeon; the stencil case failed there, and the same case run for 900 steps ended
    after 691 against 613 steps)."""
    e = {**env(1), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # an empty cache of its own
    outs = []
    for tag in ("compiled", "cached"):
        out = tmp_path / tag
        args = CASES["tension"] + KERNEL_CASES[kernels] + ["--out", out]
        r = subprocess.run(cli(*args), env=e, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        outs.append(out)
    assert json.loads((outs[0] / "summary.json").read_text())["broken_bonds"] > 0
    assert_same_bits(*outs)
