"""Helpers shared by the bench scripts (timing, memory, JSON line, thread count).

Every bench script ends with exactly one JSON line of its figures on stdout; all other
output goes to stderr so ``python bench/x.py | tail -1`` is machine-readable.
"""
from __future__ import annotations

import json
import os
import platform
import resource
import sys
import time

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), ".numba_cache"))


def log(*args) -> None:
    print(*args, file=sys.stderr, flush=True)


def peak_rss_mb() -> float:
    """Peak resident set size of this process, MiB (ru_maxrss is KiB on Linux)."""
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024.0 if sys.platform != "darwin" else r / 2**20


def machine() -> dict:
    import numba

    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    return {
        "cpu_count": os.cpu_count(),
        "numba_threads": int(numba.get_num_threads()),
        "numba_threading_layer": _layer(),
        "load_avg_1min_at_start": round(load, 2),
        "python": platform.python_version(),
        "numba": numba.__version__,
    }


def _layer() -> str:
    import numba

    try:
        return numba.threading_layer()
    except ValueError:  # no parallel kernel run yet
        return "unset"


def emit(figures: dict) -> None:
    """The one JSON line of a bench script, last on stdout."""
    sys.stdout.write(json.dumps(figures, sort_keys=False) + "\n")
    sys.stdout.flush()


def cpu_seconds() -> float:
    """User + system CPU time of this process so far (all its threads), s."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class Timer:
    """Wall time ``s`` and process CPU time ``cpu`` of a block.  On a shared machine
    cpu / s shows how much of the cores the block actually got (2.0 = both of 2)."""

    def __enter__(self):
        self.c0 = cpu_seconds()
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.s = time.perf_counter() - self.t0
        self.cpu = cpu_seconds() - self.c0
        return False


def best_ms(fn, reps: int) -> float:
    """Best of ``reps`` timed calls of fn (after one untimed warm-up call), in ms."""
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * min(ts)
