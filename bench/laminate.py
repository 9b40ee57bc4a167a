"""Speed and memory of a laminate against one ply, measured in one run.

    python bench/laminate.py               # [0/45/-45/90]s vs 0 deg, open hole 150 x 300, 2000 steps
    python bench/laminate.py --nx 50       # a quick look

Each case runs elastic (``--no-failure``) through the CLI in its own process (peak RSS:
the child's VmHWM, bench/memory.py).  Prints one JSON line: per case wall_s (the step
loop, summary.json's wall_time_s), bonds/s (in-ply bonds times steps per second; the
laminate's interlayer bonds come on top), peak_rss_mb; and the ratios the issue sets
targets for: wall <= 10 x the single ply, memory <= 8 x single ply + 20 %.  ``--repeat R``
runs each case R times, alternating, and takes each case's best wall (a shared machine's
run-to-run spread is larger than the margin to the target); ``all_wall_s`` lists them.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, machine  # noqa: E402
from memory import measure  # noqa: E402


def _term_ms(nx: int, **ply) -> dict:
    """Best of 10 calls, ms, of each force term of the bench's plate (elastic, random
    displacements of 1e-4 mm): where a step's time goes, ply against laminate."""
    import numpy as np

    from perilam import job
    from perilam.config import TensionConfig

    sim = job.build(TensionConfig(nx=nx, ny=2 * nx, steps=10, failure=False, output={"progress": False}, **ply))
    st = sim.state
    st.u[:] = 1e-4 * np.random.default_rng(0).standard_normal(st.u.shape)
    out = {}
    for term in sim.terms:
        ts = []
        for _ in range(11):
            t0 = time.perf_counter()
            term.write(0, st, st.force)
            ts.append(time.perf_counter() - t0)
        out[term.name] = round(1e3 * min(ts[1:]), 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nx", type=int, default=150)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--layup", default="0/45/-45/90s")
    ap.add_argument("--threads", type=int, default=int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)))
    ap.add_argument("--repeat", type=int, default=1, help="runs of each case, alternating; the best wall of each counts")
    ap.add_argument("--profile", action="store_true", help="also: best ms per step of each force term of both cases, in process")
    a = ap.parse_args()
    base = ["tension", "--nx", str(a.nx), "--ny", str(2 * a.nx), "--steps", str(a.steps), "--no-failure"]
    cases = {"single_ply": base + ["--fiber-angle", "0"], "laminate": base + ["--layup", a.layup]}
    figures = {"nx": a.nx, "ny": 2 * a.nx, "steps": a.steps, "layup": a.layup}
    walls = {name: [] for name in cases}
    for _ in range(max(1, a.repeat)):  # alternating, so a machine's slow spell hits both cases
        for name, argv in cases.items():
            log(f"{name}: perilam {' '.join(argv)}")
            rss, s = measure(argv, a.threads)
            wall = s["wall_time_s"]
            walls[name].append(wall)
            if wall > min(walls[name]):
                continue
            figures[name] = {"wall_s": round(wall, 2), "bonds_per_s": s["n_bonds"] * s["steps"] / wall, "peak_rss_mb": round(rss, 1),
                             "n_points": s["n_points"], "n_bonds": s["n_bonds"], "n_plies": s["n_plies"], "kernel_layout": s["kernel_layout"]}
            log(f"  {figures[name]}")
    for name in cases:
        figures[name]["all_wall_s"] = [round(w, 2) for w in walls[name]]
    if a.profile:
        figures["term_ms"] = {"single_ply": _term_ms(a.nx, fiber_angle_deg=0.0), "laminate": _term_ms(a.nx, layup=a.layup)}
        log(f"  per step, ms: {figures['term_ms']}")
    one, lam = figures["single_ply"], figures["laminate"]
    n = lam["n_plies"]
    figures["wall_ratio"] = round(lam["wall_s"] / one["wall_s"], 2)
    figures["memory_ratio"] = round(lam["peak_rss_mb"] / one["peak_rss_mb"], 2)
    figures["targets"] = {"wall_ratio_max": 10.0, "memory_ratio_max": round(1.2 * n, 2) if n == 8 else None,
                          "memory_rule": "<= 8 x single ply + 20 % (for the 8-ply default)"}
    figures["machine"] = machine()
    emit(figures)


if __name__ == "__main__":
    main()
