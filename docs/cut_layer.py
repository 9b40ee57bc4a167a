"""The cut layer the grid holds, and what the forces do when it changes.

    .venv/bin/python docs/cut_layer.py [--n 100 120 150 ...] [--depth 0.2] [RUN_DIR ...]

The points sit at cell centres y = (j + 1/2) dx, and the tool's lowest point runs on the
cut line y = H - depth. The cut layer is the rows above that line, so as dx-thick slabs the
grid cuts the depth rounded to a whole number of rows (``cut_layer_depth_mm``); where a row
lies on the line itself, round-off in its height decides which side it is on, and the
tool's apex meets that row head-on. The first table gives, per grid of the default
workpiece, the rows above the line, the thickness they hold and the nearest row's distance
from the line in dx (0: a row on the line; 0.5: the line halfway between two rows). It is
computed from the points ``build_cutting`` starts from (``workpiece``) and the ``y > cut
line`` test it uses.

Given finished cuts, the second table gives each one's depth of cut, the cut layer its grid
held (recomputed from fields.npz: the reference heights of its points), the steady-window
forces with their 95 % half-widths, the imbalance and the steady damage depth, so that
runs whose depths differ by a round-off (0.2 +- 1e-6 mm) can be set beside runs whose cut
line lies halfway between rows. docs/cutting.md ("The cut layer the grid holds") quotes
both. Not part of ``make validation``: the runs take minutes each.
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
from perilam.scenarios.cutting import cut_layer_depth, workpiece  # noqa: E402


def grid_row(n: int, depth: float) -> dict:
    """The rows of the default workpiece at n points across (``workpiece``, the points
    build_cutting starts from)."""
    cfg = CuttingConfig(n=n, depth=depth)
    y = np.unique(workpiece(cfg).x[:, 1])
    off = (y - cfg.cut_line) / cfg.dx
    return {"n": n, "dx": cfg.dx, "rows": int(np.count_nonzero(y > cfg.cut_line)),
            "held": cut_layer_depth(y, cfg.height, cfg.cut_line, cfg.dx), "offset": off[np.argmin(np.abs(off))]}


def run_row(run: Path) -> dict:
    cfg = json.loads((run / "config.json").read_text())
    s = json.loads((run / "summary.json").read_text())
    y = np.load(run / "fields.npz")["y"]
    line = CuttingConfig.model_validate(cfg).cut_line  # H - depth, or between rows (cut_line_placement)
    return {"run": run.name, "angle": cfg["fiber_angle_deg"], "n": cfg["n"], "depth": cfg["depth"],
            "held": cut_layer_depth(y, cfg["height"], line, s["dx_mm"]), "summary_held": s.get("cut_layer_depth_mm"),
            "edge": (y[y > line].min() - line) / s["dx_mm"],
            "fc": s["mean_cutting_force_N"], "fc_ci": s["cutting_force_ci95_N"], "ft": s["mean_thrust_force_N"],
            "ft_ci": s["thrust_force_ci95_N"], "imb": s["equilibrium_imbalance"], "steady": s.get("steady_damage_depth_mm")}


def _pm(v, ci) -> str:
    return "-" if v is None else f"{v:.2f}" + ("" if ci is None else f" +- {ci:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="*", type=Path)
    ap.add_argument("--n", nargs="+", type=int, default=[100, 120, 150, 200, 250, 300])
    ap.add_argument("--depth", type=float, default=0.2, help="depth of cut of the grid table, mm")
    a = ap.parse_args(argv)
    print(f"| n | dx (mm) | rows above the cut line | cut layer held (mm), depth {a.depth:g} mm | nearest row from the line (dx) |")
    print("|---|---|---|---|---|")
    for r in (grid_row(n, a.depth) for n in a.n):
        print(f"| {r['n']} | {r['dx']:.4g} | {r['rows']} | {r['held']:.4g} | {r['offset']:+.3g} |")
    if not a.runs:
        return 0
    rows = [run_row(r) for r in a.runs]
    print()
    print("| run | angle (deg) | n | depth of cut (mm) | cut layer held (mm) | edge to the lowest row cut (dx) | F_c (N) | "
          "F_t (N) | imbalance | steady damage depth (mm) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['run']} | {r['angle']:g} | {r['n']} | {r['depth']:g} | {r['held']:.3g} | {r['edge']:.3g} | "
              f"{_pm(r['fc'], r['fc_ci'])} | "
              f"{_pm(r['ft'], r['ft_ci'])} | {r['imb']:.3f} | {_pm(r['steady'], None)} |")
    bad = [r["run"] for r in rows if r["summary_held"] is not None and abs(r["summary_held"] - r["held"]) > 1e-12]
    if bad:
        print(f"the cut layer recomputed from fields.npz differs from summary.json for {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
