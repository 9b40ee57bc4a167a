"""Where did the cut layer go?  Tracks the points of a finished cut through its saved frames.

    .venv/bin/python docs/chip_path.py RUN_DIR

RUN_DIR is a cut's output folder with its frame series (``series/frame_*.vtu`` and
``series/tool_*.vtu``, written by default).  The cut layer is the points with reference y
above the cut line and reference x 0.2-1.5 mm behind the tool's final edge (material the
tool has passed).  Those that end the run behind the tool (current x more than 0.2 mm
past the edge, below the line of its clearance face) are counted, with their share of the
layer; for them it prints

- the lowest y each reached in any frame (median and minimum), and the share that went
  below the cut line: a layer pressed down under the edge that springs back behind it;
- the share seen inside the tool's wedge (between its rake and clearance faces, past the
  edge) in at least one frame: a layer that passes through the tool;
- the rows (reference y) they came from.

A chip rising along the rake face leaves no cut-layer point behind the tool at all.

It also measures the fibre bonds of the final state that cross the cut line under the
passed layer (``crossing_fibre_bonds``): how far each has turned from its reference
direction (degrees) and its stretch, beside the strength stretches s0 of the run's failure
law.  A bond turned by tens of degrees at a stretch below s0 is a fibre that has been bent
over at the cut line without being loaded to its strength: the layer hinges there.  (The
frames carry no bond damage, so a broken bond, one severed by ``--fibre-kink`` say, counts
with the stretch of the gap between its points.)  The
frames are some 25 000 steps apart, so "seen inside" is a lower bound.  docs/cutting.md
("Step cap and increment on fine grids") quotes it for the n = 200 and n = 300 default cuts
at 90 deg.  Not part of ``make validation``: it reads runs of 40-100 minutes.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import meshio
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from perilam.config import CuttingConfig  # noqa: E402
from perilam.contact import ToolGeometry  # noqa: E402
from perilam.frames import cutting_phi  # noqa: E402


def edge(tool_points: np.ndarray) -> np.ndarray:
    """The tool edge of a sharp tool: its lowest point (the faces rise from it)."""
    return tool_points[np.argmin(tool_points[:, 1])]


def contact_points(tool_vtu) -> np.ndarray:
    """The tool's contact points of a frame (since 2026-12-24 its section's outline
    follows them, as a polygon cell)."""
    pts = tool_vtu.points[:, :2]
    poly = tool_vtu.cells_dict.get("polygon")
    return pts if poly is None else pts[: int(poly.min())]


def chip_path(run: Path) -> dict:
    cfg = json.loads((run / "config.json").read_text())
    frames = sorted((run / "series").glob("frame_*.vtu"))
    tools = sorted((run / "series").glob("tool_*.vtu"))
    if not frames or len(frames) != len(tools):
        raise SystemExit(f"{run}: no frame series (series/frame_*.vtu with series/tool_*.vtu)")
    geom = ToolGeometry(cfg["rake_deg"], cfg["clearance_deg"], cfg["edge_radius"])
    nr, nc = geom.normals
    cut_line = CuttingConfig.model_validate(cfg).cut_line  # H - depth, or between rows (cut_line_placement)
    last = meshio.read(frames[-1])
    ref = last.point_data["reference"][:, :2]
    tip = edge(contact_points(meshio.read(tools[-1])))
    layer = (ref[:, 1] > cut_line) & (ref[:, 0] > tip[0] + 0.2) & (ref[:, 0] < tip[0] + 1.5)
    under = (last.points[:, :2] - tip) @ nc < 0.0  # on the machined side of the clearance face's line
    behind = layer & (last.points[:, 0] > tip[0] + 0.2) & under
    idx = np.flatnonzero(behind)
    lowest = np.full(len(idx), np.inf)
    inside = np.zeros(len(idx), dtype=bool)
    for f, t in zip(frames, tools):
        pos = meshio.read(f).points[idx, :2]
        q = pos - edge(contact_points(meshio.read(t)))
        lowest = np.minimum(lowest, pos[:, 1])
        inside |= (q @ nr > 0.0) & (q @ nc > 0.0)
    out = {"run": str(run), "frames": len(frames), "cut_line_mm": cut_line, "cut_layer_points": int(layer.sum()),
           "behind_the_tool": int(len(idx)), "share_behind": float(len(idx) / max(int(layer.sum()), 1))}
    if len(idx):
        out.update(lowest_y_median_mm=float(np.median(lowest)), lowest_y_min_mm=float(lowest.min()),
                   went_below_cut_line=float(np.mean(lowest < cut_line)), seen_inside_tool=float(inside.mean()),
                   behind_reference_rows_mm=np.unique(np.round(ref[idx, 1], 6)).tolist())
    out.update(crossing_fibres(run, ref, last.points[:, :2], tip, cut_line))
    return out


def crossing_fibres(run: Path, ref: np.ndarray, cur: np.ndarray, tip: np.ndarray, cut_line: float) -> dict:
    """Fibre bonds (within the run's tolerance of the fibre axis, inside its horizon) from a
    point below the cut line to one above it, with reference x 0.2-1.5 mm behind the tool's
    final edge: their turn from the reference direction and their stretch."""
    from scipy.spatial import cKDTree

    cfg = json.loads((run / "config.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    pairs = cKDTree(ref).query_pairs(summary["horizon_mm"] * (1 + 1e-9), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    xi, y = ref[j] - ref[i], cur[j] - cur[i]
    phi = cutting_phi(cfg["fiber_angle_deg"])
    off = np.abs((np.arctan2(xi[:, 1], xi[:, 0]) - phi + np.pi / 2) % np.pi - np.pi / 2)
    lo, hi = np.minimum(ref[i, 1], ref[j, 1]), np.maximum(ref[i, 1], ref[j, 1])
    xm = 0.5 * (ref[i, 0] + ref[j, 0])
    sel = (off <= np.radians(cfg["tolerance_deg"]) + 1e-9) & (lo < cut_line) & (hi > cut_line)
    sel &= (xm > tip[0] + 0.2) & (xm < tip[0] + 1.5)
    if not sel.any():
        return {"crossing_fibre_bonds": 0}
    L, ell = np.linalg.norm(xi[sel], axis=1), np.linalg.norm(y[sel], axis=1)
    stretch = (ell - L) / L
    a, b = xi[sel], y[sel]
    turn = np.degrees(np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b))))
    law = summary.get("failure_law", {})
    out = {"crossing_fibre_bonds": int(sel.sum()),
           "turn_deg_median": float(np.median(turn)), "turn_deg_p95": float(np.percentile(turn, 95)),
           "stretch_p5": float(np.percentile(stretch, 5)), "stretch_p95": float(np.percentile(stretch, 95)),
           "stretch_max": float(stretch.max()), "stretch_min": float(stretch.min())}
    if "s0_tension" in law:  # the cohesive law's strength stretches (class 1: fibre)
        out.update(fibre_s0_tension=law["s0_tension"][1], fibre_s0_compression=law["s0_compression"][1])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path)
    args = ap.parse_args(argv)
    if not (args.run_dir / "config.json").is_file():
        ap.error(f"run_dir: {args.run_dir} holds no config.json")
    print(json.dumps(chip_path(args.run_dir)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
