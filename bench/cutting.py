"""Benchmark: the study's full orthogonal cutting case, 300 x 300 grid, horizon 4 dx,
4000 ADR steps, fibre angle 90 deg, failure on (the run the study reports).
Targets: wall <= 60 s for the step loop, >= 3e8 directed bonds/s on 2 threads, peak
memory <= 1 GB.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/cutting.py [--n 300] [--steps 4000]
        [--angle 90] [--horizon-factor 4] [--profile]

Build and numba JIT warm-up (a tiny run of the same code path) are timed apart; ``wall_s``
is ``sim.run`` only.  ``directed_bonds_per_s`` = n_bonds * steps / wall_s with
n_bonds = sim.system.n_bonds at build (each bond at both ends; broken bonds still counted:
the kernels still visit them).  ``--profile`` adds a per-piece breakdown of one step
(internal force, contact, record, solver) on stderr and in the JSON line.
Last stdout line: JSON.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import Timer, best_ms, emit, log, machine, peak_rss_mb  # noqa: E402

TARGET_WALL_S = 60.0
TARGET_BONDS_PER_S = 3.0e8
TARGET_RSS_MB = 1024.0


def piece_profile(sim, reps: int = 20) -> dict:
    """ms per call of each piece of the step loop, at the run's final state."""
    import numpy as np

    st, ld, sv, it = sim.state, sim.loading, sim.solver, sim.internal
    n = st.step - 1
    out = {}

    def best(fn):
        return round(best_ms(fn, reps), 4)

    intact0 = sim.system.intact.copy()
    nb0 = it.n_broken.copy()
    f = np.empty_like(st.force)
    out["prescribe"] = best(lambda: ld.prescribe(n, st.u))
    out["internal_force(dilatation+force)"] = best(lambda: it(st.u, f))
    out["contact(external)"] = best(lambda: sim.terms[1].add(n, st, f))
    out["record"] = best(lambda: ld.measure(n, st, it, sv))
    out["solver.step"] = best(lambda: sv.step(st.copy(), ld.free))
    out["guard+snapshot(every 50)"] = best(lambda: sim.snapshot(full=False))
    sim.system.intact[:] = intact0
    it.n_broken[:] = nb0
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--angle", type=float, default=90.0, help="fibre angle, deg (default 90)")
    ap.add_argument("--horizon-factor", type=float, default=4.0)
    ap.add_argument("--bond-constants", default="study", choices=["study", "calibrated"],
                    help="the study's case uses the study's constants (default); calibrated adds its build memory")
    ap.add_argument("--layout", default="auto", choices=["auto", "stencil", "pairs", "directed"],
                    help="kernel layout of InternalForce (same equations; for comparing layouts)")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--stop-after", type=int, default=0,
                    help="time only the first K steps of the case (built with --steps); "
                         "wall_s is then extrapolated to all steps and flagged")
    args = ap.parse_args(argv)

    from perilam.config import CuttingConfig
    from perilam.scenarios.cutting import build_cutting

    with Timer() as tw:  # JIT warm-up on the same code path
        w = build_cutting(CuttingConfig(fiber_angle_deg=args.angle, n=40, horizon_factor=args.horizon_factor, steps=5, cut_length=0.2, failure_law="study", substeps=1, relax_tolerance=0.0,  bond_constants=args.bond_constants, kernel_layout=args.layout))
        w.run(progress=False)
        del w
    log(f"warm-up (JIT / cache load): {tw.s:.2f} s")

    with Timer() as tb:
        sim = build_cutting(CuttingConfig(fiber_angle_deg=args.angle, n=args.n, horizon_factor=args.horizon_factor, steps=args.steps, failure_law="study", substeps=1, relax_tolerance=0.0,  bond_constants=args.bond_constants, kernel_layout=args.layout))
    rss_build = peak_rss_mb()
    nb, npts = sim.system.n_bonds, sim.system.n_points
    log(f"build {tb.s:.2f} s: {npts} points, {nb} directed bonds ({nb / npts:.1f}/point), peak RSS {rss_build:.0f} MB")
    K = args.stop_after if 0 < args.stop_after < args.steps else 0
    with Timer() as tr:
        sim.run(progress=False, stop=(lambda: sim.state.step >= K) if K else None)
    steps_done = sim.state.step
    wall = tr.s * (args.steps / steps_done)  # = tr.s unless --stop-after
    steps = args.steps
    log(f"step loop {tr.s:.2f} s for {steps_done} steps" + (f" -> extrapolated {wall:.1f} s for {steps}" if K else ""))
    bps = nb * steps_done / tr.s
    rss = peak_rss_mb()
    full = args.n == 300 and args.steps == 4000 and args.horizon_factor == 4.0 and not K
    fig = {
        "bench": "cutting",
        "bond_constants": args.bond_constants,
        "kernel_layout": sim.internal.layout_name,
        "n": args.n,
        "horizon_factor": args.horizon_factor,
        "fiber_angle_deg": args.angle,
        "steps": steps,
        "steps_timed": steps_done,
        "wall_extrapolated": bool(K),
        "points": npts,
        "bonds": nb,
        "bonds_per_point": round(nb / npts, 2),
        "broken_bonds_at_end": int(sim.internal.broken_bonds() // 2),
        "build_s": round(tb.s, 3),
        "wall_s": round(wall, 3),
        "steps_per_s": round(steps / wall, 2),
        "directed_bonds_per_s": float(f"{bps:.4g}"),
        "ns_per_directed_bond_step": round(1e9 / bps, 3),
        "cpu_s": round(tr.cpu, 3),
        "cores_used": round(tr.cpu / tr.s, 2),
        "directed_bonds_per_cpu_s": float(f"{nb * steps_done / tr.cpu:.4g}"),
        "peak_rss_mb": round(rss, 1),
        "peak_rss_after_build_mb": round(rss_build, 1),
        "targets": {"wall_s": TARGET_WALL_S, "directed_bonds_per_s": TARGET_BONDS_PER_S, "peak_rss_mb": TARGET_RSS_MB},
        "meets_targets": {
            "wall_s": wall <= TARGET_WALL_S,
            "directed_bonds_per_s": bps >= TARGET_BONDS_PER_S,
            "peak_rss_mb": rss <= TARGET_RSS_MB,
        } if full else None,
        **machine(),
    }
    if args.profile:
        prof = piece_profile(sim)
        step_ms = 1e3 * wall / steps
        for k, v in prof.items():
            log(f"  {k:36s} {v:9.3f} ms  ({100 * v / step_ms:5.1f} % of the mean step {step_ms:.2f} ms)")
        fig["profile_ms"] = prof
        fig["mean_step_ms"] = round(step_ms, 4)
    emit(fig)
    return fig


if __name__ == "__main__":
    main()
