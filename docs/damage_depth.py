"""Where along the cut the sub-surface damage is deepest: the tool's entry or the steady cut.

    .venv/bin/python docs/damage_depth.py RUN_DIR [RUN_DIR ...]

For each finished cut (its fields.npz, config.json and summary.json) it prints a markdown
row: ``damage_depth_mm`` as summary.json has it (under the whole tool path), the same
recomputed from the final fields (a check: the two must agree), the deepest damage under
the material the tool passed in three stretches of its travel (the entry, 0-0.5 mm; 0.5 mm
to the steady window's start; the steady window), and ``steady_damage_depth_mm`` (the last
stretch; summary.json has it for runs since it was added, and it is recomputed here for
older ones). Depths in mm below the machined surface, damage >= the run's threshold, as
docs/cutting.md ("Forces and results") defines them; the computation is
``perilam.scenarios.cutting.damage_depth``, the one summary.json's figures come from.

docs/cutting.md ("Damage depth: the entry and the steady cut") quotes its rows. Not part of
``make validation``: it reads runs of minutes to hours.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from perilam.config import CuttingConfig  # noqa: E402
from perilam.scenarios.cutting import damage_depth  # noqa: E402

#: the end of the entry stretch, mm of tool travel
ENTRY_MM = 0.5


def row(run: Path) -> dict:
    cfg = json.loads((run / "config.json").read_text())
    s = json.loads((run / "summary.json").read_text())
    f = np.load(run / "fields.npz")
    d = f["damage"] if f["damage"].ndim == 1 else f["damage"].max(axis=0)
    W, line, thr = cfg["width"], CuttingConfig.model_validate(cfg).cut_line, cfg["damage_threshold"]
    travel, start = s["tool_travel_mm"], cfg["steady_from"] * cfg["cut_length"]
    under = lambda a, b: damage_depth(f["x"], f["y"], d, line, W - b, W - a, thr)  # noqa: E731  passed at travel a..b
    return {
        "run": run.name, "angle": cfg["fiber_angle_deg"], "n": cfg["n"], "m": s["horizon_mm"] / s["dx_mm"],
        "edge_radius": cfg.get("edge_radius", 0.0), "summary": s["damage_depth_mm"], "whole": under(0.0, travel),
        "entry": under(0.0, ENTRY_MM), "middle": under(ENTRY_MM, start), "steady": under(start, travel),
        "summary_steady": s.get("steady_damage_depth_mm"), "start": start, "travel": travel,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args(argv)
    rows = [row(r) for r in a.runs]
    bad = [r["run"] for r in rows if abs(r["whole"] - r["summary"]) > 1e-9
           or (r["summary_steady"] is not None and abs(r["steady"] - r["summary_steady"]) > 1e-9)]
    print(f"| run | angle (deg) | n (m) | edge radius (mm) | damage_depth_mm | entry, 0-{ENTRY_MM:g} mm | "
          "to the window | steady window (steady_damage_depth_mm) | set by |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        by = "the entry" if r["entry"] > max(r["middle"], r["steady"]) else "the cut"
        print(f"| {r['run']} | {r['angle']:g} | {r['n']} ({r['m']:.3g}) | {r['edge_radius']:g} | {r['summary']:.2f} | "
              f"{r['entry']:.2f} | {r['middle']:.2f} | {r['steady']:.2f} ({r['start']:g}-{r['travel']:.2f} mm) | {by} |")
    if bad:
        print(f"recomputed depths differ from summary.json for {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
