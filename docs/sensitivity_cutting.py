"""Which toughness drives the cutting force: writes docs/sensitivity_cutting.md.

    .venv/bin/python docs/sensitivity_cutting.py [--n 60] [--angles 0,90] [--doc PATH]

The predictive default cut (cohesive law, calibrated constants, relaxed tool increments;
docs/cutting.md) at fibre angles 0 and 90 deg, once with the T300/epoxy defaults and once
with each of G_ft, G_fc, G_mt, G_mc halved and doubled (the others at their defaults):
F_c and F_t over the steady window with their 95 % half-widths (batch means), the
equilibrium imbalance and the change of F_c against the default run.  The grid is coarse
(n = 60 by default: dx = 0.133 mm, 1.5 dx per depth of cut) so that the 18 runs finish on
a 2-core machine in about half an hour; the table states it.  A toughness "drives" the
force where halving and doubling it moves F_c beyond the default run's own 95 % interval.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from perilam import config, job  # noqa: E402

DOC = ROOT / "docs" / "sensitivity_cutting.md"
OFF = {"output": {"vtu": False, "plots": False, "progress": False}}
TOUGHNESS = ("G_ft", "G_fc", "G_mt", "G_mc")
FACTORS = (0.5, 2.0)


def run(n: int, angle: float, **overrides) -> tuple[dict, float]:
    """The predictive default cut at ``n`` and ``angle`` with config ``overrides``: its
    summary and wall time (s).  docs/cutting_terms.py runs its cases through it too."""
    cfg = config.CuttingConfig(n=n, fiber_angle_deg=angle, **overrides, **OFF)
    t0 = time.perf_counter()
    s = job.run(cfg).summary
    return s, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--angles", default="0,90")
    ap.add_argument("--doc", default=str(DOC))
    a = ap.parse_args()
    angles = [float(x) for x in a.angles.split(",")]
    defaults = config.CuttingConfig().material
    lines = ["# Cutting force: sensitivity to the fracture energies", "",
             f"Made by `docs/sensitivity_cutting.py --n {a.n}` (`make validation`). The predictive default cut",
             f"(docs/cutting.md) at n = {a.n} (dx = {8.0 / a.n:.3f} mm, horizon 3 dx), depth 0.2 mm, rake 25 deg, 3 mm",
             "of travel, steady window the last half; each toughness halved and doubled with the others at the",
             "T300/epoxy defaults (G_ft, G_fc, G_mt, G_mc = "
             f"{defaults.G_ft:g}, {defaults.G_fc:g}, {defaults.G_mt:g}, {defaults.G_mc:g} N/mm). Forces in N for h = 1 mm;",
             "+- is the 95 % half-width of the steady-window mean (batch means).", "",
             "| angle (deg) | toughness | factor | F_c (N) | F_t (N) | F_c vs default | imbalance | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    verdict = []
    for ang in angles:
        base, wall = run(a.n, ang)
        fc0, ci0 = base["mean_cutting_force_N"], base["cutting_force_ci95_N"]
        lines.append(f"| {ang:g} | (defaults) | 1 | {fc0:.2f} +- {ci0:.2f} | {base['mean_thrust_force_N']:.2f} +- "
                     f"{base['thrust_force_ci95_N']:.2f} | - | {base['equilibrium_imbalance']:.3f} | {wall:.0f} |")
        print(lines[-1], flush=True)
        for g in TOUGHNESS:
            moved, rels = [], []
            for f in FACTORS:
                s, wall = run(a.n, ang, material={g: getattr(defaults, g) * f})
                fc = s["mean_cutting_force_N"]
                rel = (fc - fc0) / fc0
                moved.append(abs(fc - fc0) > ci0 + s["cutting_force_ci95_N"])
                rels.append(abs(rel))
                lines.append(f"| {ang:g} | {g} | {f:g} | {fc:.2f} +- {s['cutting_force_ci95_N']:.2f} | "
                             f"{s['mean_thrust_force_N']:.2f} +- {s['thrust_force_ci95_N']:.2f} | {rel * 100:+.1f} % | "
                             f"{s['equilibrium_imbalance']:.3f} | {wall:.0f} |")
                print(lines[-1], flush=True)
            verdict.append((ang, g, all(moved), any(moved), max(rels) < 1e-3))
    lines += ["", "## Which toughness drives the force", "",
              "A toughness drives F_c at an angle where both its halving and its doubling move F_c by more than the",
              "two runs' 95 % half-widths together; \"partly\" where one of the two does; \"no effect\" where neither",
              "moves it by 0.1 % (the bonds of that mode do not reach their softening branch in this cut).", ""]
    for ang in angles:
        drives = [g for (x, g, both, _, _) in verdict if x == ang and both]
        partly = [g for (x, g, both, one, _) in verdict if x == ang and one and not both]
        none = [g for (x, g, _, _, flat) in verdict if x == ang and flat]
        lines.append(f"- {ang:g} deg: drives: {', '.join(drives) or 'none'}; partly: {', '.join(partly) or 'none'}; "
                     f"no effect: {', '.join(none) or 'none'}.")
    Path(a.doc).write_text("\n".join(lines) + "\n")
    print(f"wrote {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
