"""Benchmark: the four-angle predictive cutting study (the default method: cohesive bonds,
every tool increment relaxed) against the study preset, in one run.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/cutting_predictive.py [--n 300]
        [--angles 0,45,90,135] [--horizon-factor 3] [--preset-angle 90]

Each angle is built and run with the predictive defaults (``perilam cut --n N
--fiber-angle T``); then the study preset (``--preset study``: brittle bonds, the study's
constants, the tool moved at every one of 4000 steps) at ``--preset-angle``.  Wall times
are ``sim.run`` only (numba warmed up on a tiny case first).  Absolute times on shared
machines vary several-fold from day to day, so the figure that counts is
``ratio_to_study_preset``: each angle's predictive wall over the study preset's, measured
in the same process (the preset runs before and after the angles; the ratio takes the mean
of the two).  Target: <= 15.  The JSON line also carries each angle's mean forces,
their 95 % half-widths and the equilibrium imbalance, so the speed is read beside what it
bought.  Last stdout line: JSON.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import Timer, emit, log, machine, peak_rss_mb  # noqa: E402

TARGET_RATIO = 15.0


def _run(cfg):
    from perilam import job

    sim = job.build(cfg)
    with Timer() as t:
        sim.run(progress=False)
    s = job.summarise(cfg, sim).summary
    return t.s, s


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--angles", default="0,45,90,135")
    ap.add_argument("--horizon-factor", type=float, default=3.0)
    ap.add_argument("--preset-angle", type=float, default=90.0)
    args = ap.parse_args(argv)
    from perilam.config import CuttingConfig

    off = {"output": {"progress": False, "vtu": False, "plots": False}}
    with Timer() as tw:
        _run(CuttingConfig(n=40, steps=20, substeps=2, cut_length=0.2, **off))
        _run(CuttingConfig(n=40, steps=5, preset="study", cut_length=0.2, **off))
    log(f"warm-up (JIT / cache load): {tw.s:.2f} s")
    study = lambda: _run(CuttingConfig(n=args.n, fiber_angle_deg=args.preset_angle, horizon_factor=args.horizon_factor,  # noqa: E731
                                       preset="study", **off))
    # the study preset before and after the predictive angles: the ratio takes their mean,
    # so a load that changes on a shared machine during the run biases it less
    wall_p0, sp = study()
    log(f"study preset {args.preset_angle:g} deg (before): {wall_p0:.1f} s, {sp['steps']} steps")
    per, forces = {}, {}
    steps = {}
    for a in [float(t) for t in args.angles.split(",")]:
        wall, s = _run(CuttingConfig(n=args.n, fiber_angle_deg=a, horizon_factor=args.horizon_factor, **off))
        per[f"{a:g}"] = round(wall, 2)
        steps[f"{a:g}"] = s["steps"]
        forces[f"{a:g}"] = {k: s.get(k) for k in ("mean_cutting_force_N", "cutting_force_ci95_N", "mean_thrust_force_N",
                                                  "thrust_force_ci95_N", "equilibrium_imbalance", "damage_depth_mm", "relaxed_increments")}
        log(f"predictive {a:g} deg: {wall:.1f} s, {s['steps']} steps, F_c {s.get('mean_cutting_force_N')} N")
    wall_p1, _ = study()
    log(f"study preset {args.preset_angle:g} deg (after): {wall_p1:.1f} s")
    wall_p = 0.5 * (wall_p0 + wall_p1)
    ratio = {k: round(v / wall_p, 2) for k, v in per.items()}
    fig = {
        "bench": "cutting_predictive", "n": args.n, "horizon_factor": args.horizon_factor,
        "wall_s": round(sum(per.values()), 2), "per_angle_wall_s": per, "steps": steps,
        "study_preset_wall_s": round(wall_p, 2), "study_preset_wall_before_after_s": [round(wall_p0, 2), round(wall_p1, 2)], "study_preset_steps": sp["steps"], "study_preset_angle": args.preset_angle,
        "ratio_to_study_preset": ratio, "target_ratio": TARGET_RATIO,
        "meets_target": all(r <= TARGET_RATIO for r in ratio.values()), "forces": forces,
        "peak_rss_mb": round(peak_rss_mb(), 1), **machine(),
    }
    emit(fig)
    return fig


if __name__ == "__main__":
    main()
