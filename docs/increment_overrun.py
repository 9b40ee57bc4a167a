"""Why a tool increment may not exceed the contact radius.  Writes docs/increment_overrun.md.

    .venv/bin/python docs/increment_overrun.py [--cases 60:0.75,60:1.125,60:1.5,100:1.125,100:1.5]
        [--angle 90] [--travel 1.5] [--doc PATH]

The predictive default cut (docs/cutting.md) at n points along the workpiece, with the tool
moved by f dx per relaxed increment (``increment_dx = f``) over ``--travel`` mm.  The
contact radius is r_sh = dx: a workpiece point farther than r_sh from every tool point
feels no contact force, so an advance beyond it carries the tool's first layer of points
past the points at its faces.  ``CuttingConfig`` refuses f > contact_radius_factor since
this page was made; to measure what such an increment does, this script builds those
configs without that one rule (``model_construct`` on the values of the f = 1 config,
with the increment count and budget of f: every other field as validated).  Each row
reports how many increments met both relaxation tests (docs/cutting.md, "Relaxed
increments") and the steady window's equilibrium imbalance (<= 0.05: equilibrium forces).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from perilam import config, job  # noqa: E402

DOC = ROOT / "docs" / "increment_overrun.md"
OFF = {"output": {"progress": False, "vtu": False, "plots": False}}


def case(n: int, f: float, angle: float, travel: float) -> config.CuttingConfig:
    """The default cut at n with increments of f dx (f > 1 past the contact-radius rule)."""
    valid = config.CuttingConfig(n=n, fiber_angle_deg=angle, cut_length=travel, increment_dx=min(f, 1.0), **OFF)
    if f <= 1.0:
        return valid
    count = max(math.ceil(travel / (f * valid.dx) - 1e-9), 1)  # _increments_per_dx's count
    return config.CuttingConfig.model_construct(**{**dict(valid), "increment_dx": f, "steps": count * valid.substeps})


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="60:0.75,60:1.125,60:1.5,100:1.125,100:1.5")
    ap.add_argument("--angle", type=float, default=90.0)
    ap.add_argument("--travel", type=float, default=1.5)
    ap.add_argument("--doc", default=str(DOC))
    a = ap.parse_args()
    lines = ["# Tool increments beyond the contact radius", "",
             f"Made by `docs/increment_overrun.py` (`make validation`). The predictive default cut (docs/cutting.md) at",
             f"{a.angle:g} deg, {a.travel:g} mm of tool travel in increments of f dx; the contact radius r_sh is dx.",
             "\"relaxed\": increments that met both relaxation tests (the rest stopped at the step cap);",
             "imbalance: |F_tool - R| / |F_tool| of the steady window (<= 0.05: equilibrium forces). f > 1 is refused",
             "by `perilam cut` (docs/cutting.md, \"Step cap and increment on fine grids\"); this page builds those",
             "cases past that one rule to show why.", "",
             "| n | f = increment / dx | increments | relaxed | imbalance | points inside tool | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for item in a.cases.split(","):
        n, f = int(item.split(":")[0]), float(item.split(":")[1])
        cfg = case(n, f, a.angle, a.travel)
        t0 = time.perf_counter()
        sim = job.build(cfg)
        sim.run(progress=False)
        s = job.summarise(cfg, sim).summary
        wall = time.perf_counter() - t0
        row = (f"| {n} | {f:g} | {s['tool_increments']} | {s['converged_increments']} | {s['equilibrium_imbalance']:.3g} | "
               f"{s['points_inside_tool']} | {s['steps']} | {wall:.0f} |")
        print(row, flush=True)
        lines.append(row)
    Path(a.doc).write_text("\n".join(lines) + "\n")
    print(f"wrote {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
