import os
import sys

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
# One numba thread for in-process tests: the suite is many small runs, where the barrier
# cost of parallel regions outweighs the work (badly so on a loaded machine); tests that
# need two threads start subprocesses with NUMBA_NUM_THREADS set explicitly.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# tests/_runs.py (subprocess runs, bit-level comparisons) is shared by tests/unit,
# tests/e2e and tests/regression: make it importable from each of them.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def pytest_collection_modifyitems(config, items):
    """Files marked `longest` (minutes each) go first.  `make test` runs two pytest-xdist
    workers with `--dist loadfile`, which hands out whole files in collection order; a
    file of minutes collected last would run alone on one worker while the other idles
    (the suite on a 2-core AMD EPYC: 12 min 38 s on one worker; on two, 8 min 28 s in
    xdist's default order (files by test count, the four-test fracture-energy file late),
    7 min 32 s with it first)."""
    items.sort(key=lambda item: item.get_closest_marker("longest") is None)  # stable: order kept otherwise
