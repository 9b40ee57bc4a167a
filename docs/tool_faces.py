"""Where on the tool does the force of a finished cut act?  Writes docs/tool_faces.md.

    .venv/bin/python docs/tool_faces.py RUN_DIR [RUN_DIR ...] [--doc PATH] [--figure PATH]
    .venv/bin/python docs/tool_faces.py RUN_DIR ... --misplace MM   # what the check sees of a misplaced tool

Each RUN_DIR is a relaxed `perilam cut` (config.json, summary.json, increments.csv and
fields.npz).  The tool force is split over the three parts of the tool's surface that
``perilam.contact.face_of`` defines: the rake face, the edge (the points whose nearest
part of the tool is the edge itself: the arc of an edge radius, or the apex of a sharp
tool, which its contact points round off over r_sh = dx) and the clearance face.

- A run made since the split is recorded has it in its summary.json (``tool_faces``, the
  steady window's means): that is the row's "window" split.
- Every run also gets the split of its final state, from fields.npz and the tool where the
  run ended: the contact forces are evaluated again on the final positions with the run's
  tool (``scenarios.cutting.build_tool``).  Their sum is checked against the last row of
  increments.csv, the same state one solver step earlier (``CHECK_RTOL``): a run whose
  check fails is refused, since then fields.npz is not the state the forces were
  reported for.  One state is one sample of a
  force that scatters along the cut (its increments' spread is the run's std), so the
  final split says where the force acts, not its window mean.

The runs with a window split are drawn in docs/validation/cutting/tool_faces.png
(``plots.tool_faces_figure``).  docs/cutting.md ("Where on the tool the force acts") reads
the table.  Not part of
``make validation``: it reads runs of 5-120 minutes.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from perilam import config  # noqa: E402
from perilam.contact import TOOL_FACES  # noqa: E402
from perilam.job import read_summary  # noqa: E402
from perilam.output import read_csv  # noqa: E402
from perilam.plots import tool_faces_figure  # noqa: E402
from perilam.scenarios.cutting import build_tool, tool_start  # noqa: E402

DOC = ROOT / "docs" / "tool_faces.md"
FIGURE = ROOT / "docs" / "validation" / "cutting" / "tool_faces.png"
#: the largest relative difference between the final state's re-evaluated tool force and
#: the one the run wrote for it.  The check is of the reconstruction: the tool where the
#: run left it, with the run's contact constants.  fields.npz holds the displacements
#: after the run's last solver step, one update after the forces of its last row were
#: evaluated, and that update moves a relaxed state's tool force by 3e-6 to 5e-3 of it
#: (the check column of docs/tool_faces.md).  A tool placed one increment off (0.03 mm)
#: moves it 16 to 205 times its size (``--misplace 0.03`` and ``--misplace -0.03`` on
#: f_n100_h024_e90 and c_n200_m6_e45, two runs of docs/tool_faces.md).
CHECK_RTOL = 0.02


def final_split(run: Path, misplace: float = 0.0, check: bool = True) -> dict:
    """The final state's tool force on each face (N), and the check against increments.csv;
    ``misplace`` (mm) moves the tool along the cut from where the run left it, to show what
    the check sees of a tool that is not the run's (``check`` False: report, do not refuse)."""
    cfg = config.parse(json.loads((run / "config.json").read_text()))
    if cfg.scenario != "cutting" or cfg.substeps <= 1:
        raise SystemExit(f"{run}: not a relaxed cut")
    if cfg.friction > 0:  # friction needs the increment's reference state, which fields.npz does not keep
        raise SystemExit(f"{run}: friction {cfg.friction}: the final split needs the increment's sliding")
    inc = read_csv(run / "increments.csv")
    f = np.load(run / "fields.npz")
    if np.ndim(f["ux"]) != 1:
        raise SystemExit(f"{run}: a laminate; the split reads one ply")
    x = np.column_stack([f["x"], f["y"]])
    u = np.column_stack([f["ux"], f["uy"]])
    tool = build_tool(cfg)
    tool.tip = tool_start(cfg, tool.geometry) - np.array([float(inc["tool_travel_mm"][-1]) + misplace, 0.0])
    out = np.zeros_like(x)
    tool.apply(x, u, np.zeros_like(u), np.ones(len(x), bool), np.zeros_like(x), out)
    split = tool.face_forces(x, u, out, np.full(len(x), cfg.dx**2 * cfg.thickness))
    total = split.sum(axis=0)
    wrote = np.array([inc["cutting_force_N"][-1], inc["thrust_force_N"][-1]])
    err = float(np.abs(total - wrote).max() / max(np.abs(wrote).max(), 1e-12))
    if check and err > CHECK_RTOL:
        why = ("its last increment ended at the step cap, so the state was still moving when fields.npz was written"
               if int(inc["capped"][-1]) else "fields.npz is not that state, or the run's tool is not the one of this code "
               "(the tool's start changed in commit 297295a for an edge radius)")
        raise SystemExit(f"{run}: the final state's tool force {total} is not the one increments.csv has for it {wrote} "
                         f"(relative {err:.2e} > {CHECK_RTOL:g}): {why}")
    return {"split": split, "total": total, "check": err, "cfg": cfg, "incr": len(inc["increment"])}


def fmt(v: float) -> str:
    return f"{v:.2f}"


def table(runs: list[Path]) -> tuple[str, list[dict]]:
    """The page's table, and the figure's rows (the runs with a window split)."""
    head = ("| run | angle (deg) | n | m | r_e (mm) | state | F_c (N) | rake F_c | edge F_c | clearance F_c | F_t (N) | rake F_t | edge F_t | "
            "clearance F_t | check |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows, bars = [], []
    for run in runs:
        s = read_summary(run)
        fin = final_split(run)
        cfg = fin["cfg"]
        key = (cfg.fiber_angle_deg, cfg.edge_radius, cfg.n, cfg.horizon_factor, run.name)
        m = f"{cfg.horizon_factor:g}"
        lead = f"| {run.name} | {cfg.fiber_angle_deg:g} | {cfg.n} | {m} | {cfg.edge_radius:g} |"
        sp = fin["split"]
        rows.append((key, f"{lead} final (increment {fin['incr']}) | {fmt(fin['total'][0])} | "
                    + " | ".join(fmt(sp[i, 0]) for i in range(3)) + f" | {fmt(fin['total'][1])} | "
                    + " | ".join(fmt(sp[i, 1]) for i in range(3)) + f" | {fin['check']:.0e} |"))
        tf = s.get("tool_faces")
        if tf:
            rows.append((key, f"{lead} window mean | {fmt(s['mean_cutting_force_N'])} | "
                        + " | ".join(fmt(tf[f]["cutting_force_N"]) for f in TOOL_FACES) + f" | {fmt(s['mean_thrust_force_N'])} | "
                        + " | ".join(fmt(tf[f]["thrust_force_N"]) for f in TOOL_FACES) + " | - |"))
            label = f"{cfg.fiber_angle_deg:g} deg\nn = {cfg.n}" + (f"\nr_e = {cfg.edge_radius:g} mm" if cfg.edge_radius else "\nsharp")
            bars.append((key, {"label": label, "total": (s["mean_cutting_force_N"], s["mean_thrust_force_N"]),
                               "faces": {f: (tf[f]["cutting_force_N"], tf[f]["thrust_force_N"]) for f in TOOL_FACES}}))
    rows.sort(key=lambda r: r[0])
    bars.sort(key=lambda r: r[0])
    return head + "\n" + "\n".join(r for _, r in rows), [b for _, b in bars]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--doc", type=Path, default=DOC)
    ap.add_argument("--figure", type=Path, default=FIGURE)
    ap.add_argument("--misplace", type=float, default=None,
                    help="mm: print each run's check with the tool moved this far along the cut, and write nothing")
    a = ap.parse_args(argv)
    if a.misplace is not None:
        for run in a.runs:
            print(f"{run}: check {final_split(run, a.misplace, check=False)['check']:.3g} with the tool moved {a.misplace:g} mm")
        return 0
    tab, bars = table(a.runs)
    text = (
        "# Where on the tool the force acts\n\n"
        f"Written by `docs/tool_faces.py` from {len(a.runs)} finished runs. The tool force on its rake face, its edge "
        "(the points nearest the edge itself: the apex of the sharp tool, rounded off by its contact points over "
        "r_sh = dx) and its clearance face, N for h = 1 mm, as `perilam.contact.face_of` books each point's contact "
        "force. F_c is positive when the workpiece resists the tool's motion, F_t when it pushes the tool up.\n\n"
        "- **final**: the run's last relaxed state, its contact forces evaluated again from fields.npz with the run's "
        "tool; check: the relative difference of their sum from the force increments.csv has for that state (the "
        "same state one solver step earlier: fields.npz is written after the last update). One state of a force that scatters along the cut.\n"
        "- **window mean**: the steady window's means, recorded per increment by the runs made since the split exists "
        "(summary.json `tool_faces`).\n\n"
        "What the table says is in docs/cutting.md, \"Where on the tool the force acts\".\n\n"
        + tab + "\n"
    )
    if bars:
        tool_faces_figure(a.figure, bars)
        rel = Path("validation/cutting") / a.figure.name if a.figure.parent == FIGURE.parent else a.figure
        text += f"\n![The window means by part of the tool]({rel})\n"
    a.doc.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
