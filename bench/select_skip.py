"""How much of the stencil's stretch pass the skip test saves (docs/model.md, "Failure
laws"; stencil.py ``stencil_select_kernel``), on a predictive cut.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/select_skip.py [--n 100]
        [--angle 90] [--cut-length 3] [--probe-at 3000]

Runs ``perilam cut --n N --fiber-angle T --cut-length L`` (defaults otherwise) and records
at every step how many undamaged blocks the pass evaluated and whether it was a full pass.
At step ``--probe-at`` it also times one call of the pass as it runs (skipping) and as a
full pass (every block evaluated; the layout's state is restored after), best of 200
calls.  Prints a table on stderr and one JSON line on stdout.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import emit, log, machine  # noqa: E402

import numpy as np  # noqa: E402


def _best_ms(call, reps: int = 200) -> float:
    call()
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t)
    return 1e3 * best


def probe(layout, u) -> dict:
    """One stretch pass timed skipping and as a full pass, at displacement u; the
    layout's skip state, active blocks and stretches are put back after."""
    keep = {k: getattr(layout, k).copy() for k in ("U0r", "U1r", "T", "M", "active", "S")}
    flag = layout.full_pass

    def skipping():
        layout.full_pass = False
        for k in ("U0r", "U1r", "M"):
            getattr(layout, k)[...] = keep[k]
        layout._stretch(u)

    def full():
        layout.full_pass = True
        layout._stretch(u)

    out = {"skip_ms": _best_ms(skipping), "full_ms": _best_ms(full)}
    for k, v in keep.items():
        getattr(layout, k)[...] = v
    layout.full_pass = flag
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--angle", type=float, default=90.0)
    ap.add_argument("--cut-length", type=float, default=3.0)
    ap.add_argument("--probe-at", type=int, default=3000)
    a = ap.parse_args(argv)

    from perilam.config import CuttingConfig
    from perilam.observers import Observer
    from perilam.scenarios.cutting import build_cutting

    sim = build_cutting(CuttingConfig(n=a.n, fiber_angle_deg=a.angle, cut_length=a.cut_length))
    layout = sim.internal.impl
    if not hasattr(layout, "full_pass"):
        raise SystemExit("select_skip: the cut does not run the stencil layout with an unfused law")
    rec, probed = [], {}

    class Record(Observer):
        def observe(self, n, sim):
            rec.append((layout.evaluated_blocks, int(layout.full_pass)))
            if n == a.probe_at:
                probed.update(probe(layout, sim.state.u))

    sim.observers.append(Record())
    t0 = time.perf_counter()
    sim.run(progress=False)
    wall = time.perf_counter() - t0
    r = np.array(rec)
    blocks = layout.active.size
    fig = {
        "bench": "select_skip", "n": a.n, "angle_deg": a.angle, "cut_length_mm": a.cut_length, "steps": len(r),
        "blocks": int(blocks), "evaluated_share_mean": float(r[:, 0].mean() / blocks),
        "full_passes": int(r[:, 1].sum()), "damaged_share_final": float(layout.damaged.sum() / blocks),
        "probe_step": a.probe_at if probed else None, **{k: round(v, 4) for k, v in probed.items()},
        "wall_s": round(wall, 2), **machine(),
    }
    log(f"{fig['steps']} steps, {blocks} blocks: {100 * fig['evaluated_share_mean']:.1f} % evaluated per step on average, "
        f"{fig['full_passes']} full passes; one pass at step {a.probe_at}: {probed.get('skip_ms', float('nan')):.3f} ms "
        f"skipping, {probed.get('full_ms', float('nan')):.3f} ms full")
    emit(fig)
    return fig


if __name__ == "__main__":
    main()
