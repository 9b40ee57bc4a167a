"""A grid study of the cut at one horizon, from finished runs.  Writes docs/fixed_horizon.md
and docs/validation/cutting/fixed_horizon_forces.png.

    .venv/bin/python docs/fixed_horizon.py RUN_DIR [RUN_DIR ...] [--doc PATH] [--figure PATH]

Each RUN_DIR is a relaxed `perilam cut` (summary.json, config.json, increments.csv and its frame
series); runs stopped before their last increment get a table of their own, against the next
coarser finished grid over the same tool travel.
Every run must have the same horizon and differ from the others only in the grid (`n`), the
horizon factor (m = delta / dx, so that delta stays fixed) and the fibre angle; anything else
is refused, naming the field.  A fixed-horizon series is made with

    perilam cut --n N --fiber-angle T --horizon 0.24        (m = delta / dx = 0.24 N / 8 mm)

or, the same runs, ``--horizon-factor M`` with M = delta N / W (W = 8 mm, the default width):
at delta = 0.24 mm, n = 100 / 120 / 150 / 200 at m = 3 / 3.6 / 4.5 / 6 (docs/cutting.md,
"What is not reached yet").  Per angle the table gives each run's steady-window means and
their 95 % half-widths, the change of F_c from the previous grid and whether that change
lies inside both runs' intervals, the equilibrium imbalance, the points left inside the
tool, and the share of the cut layer the tool has passed that is left behind under it
(docs/chip_path.py): a converged force with most of the layer left behind is a converged
ploughing force, not a chip-forming one.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "docs"))

from chip_path import chip_path  # noqa: E402
from damage_depth import row as damage_depth_row  # noqa: E402

from perilam.job import read_summary  # noqa: E402
from perilam.output import read_csv  # noqa: E402
from perilam.plots import grid_study_figure  # noqa: E402

DOC = ROOT / "docs" / "fixed_horizon.md"
FIGURE = ROOT / "docs" / "validation" / "cutting" / "fixed_horizon_forces.png"
#: the fields a grid study may change between its runs (the default schedule scales steps
#: and substeps with n); every other input that both runs record must agree
VARIED = {"n", "horizon_factor", "horizon", "fiber_angle_deg", "steps", "substeps", "output"}
#: what the code did before a field existed, for the page's notes
BEFORE = {"contact_micromodulus": "before commit c369e97 the code had one rule, the grid's from e6e2931 on and the "
                                  "horizon's before it; at m = 3 the two are the same bits (docs/model.md, decision 8)"}


def read_run(run: Path) -> dict:
    """One run's row: summary.json's figures, its config as written (config.json, so that a
    field newer than the run shows as absent) and its increments.csv; a finished run also
    gets the share of its cut layer left behind (docs/chip_path.py)."""
    summary = read_summary(run)
    cfg = json.loads((run / "config.json").read_text())
    if summary.get("scenario") != "cutting" or cfg.get("substeps") == 1:
        raise SystemExit(f"{run}: not a relaxed cut (scenario {summary.get('scenario')!r}, substeps {cfg.get('substeps')!r})")
    row = {k: summary.get(k) for k in ("fiber_angle_deg", "mean_cutting_force_N", "cutting_force_ci95_N", "mean_thrust_force_N",
                                        "thrust_force_ci95_N", "equilibrium_imbalance", "points_inside_tool", "steps",
                                        "damage_depth_mm", "wall_time_s", "horizon_mm", "dx_mm", "steady_samples",
                                        "steady_window_mm", "tool_increments", "completed")}
    row.update(run=str(run), n=cfg["n"], points_per_horizon=cfg["horizon_factor"], config=cfg,
               commit=summary["provenance"].get("git_commit", "?")[:7],
               met_both=f"{summary.get('converged_increments')} of {summary.get('tool_increments')}",
               increments=read_csv(run / "increments.csv"))
    row["left_behind"] = chip_path(run)["share_behind"] if row["completed"] else None
    # under the steady window's cut only (summary.json's since 2026-12-25; recomputed from the
    # final fields for older runs, by the same function: docs/damage_depth.py)
    row["steady_damage_depth_mm"] = damage_depth_row(run)["steady"] if row["completed"] else None
    return row


def mean_over_travel(row: dict, lo: float, hi: float) -> float:
    """Mean relaxed F_c of a run's increments whose tool travel lies in [lo, hi] mm."""
    inc = row["increments"]
    t = inc["tool_travel_mm"]
    keep = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    return float(inc["cutting_force_N"][keep].mean())


def check_same_study(rows: list[dict]) -> tuple[float, list[str]]:
    """The common horizon (mm), and the inputs some runs do not record (fields added to
    perilam after those runs: each is listed in the page, with the runs' commits); exits
    naming the first field that two runs record with different values."""
    first = rows[0]
    unrecorded = set()
    for r in rows[1:]:
        if abs(r["horizon_mm"] - first["horizon_mm"]) > 1e-9 * first["horizon_mm"]:
            raise SystemExit(f"horizon_mm: {r['run']} has {r['horizon_mm']:g} mm, {first['run']} {first['horizon_mm']:g} mm; "
                             "a fixed-horizon study gives each grid the same --horizon (mm)")
    for r in rows:
        for key in sorted(set(first["config"]) | set(r["config"])):
            if key in VARIED:
                continue
            if key not in first["config"] or key not in r["config"]:
                unrecorded.add(key)
            elif first["config"][key] != r["config"][key]:
                raise SystemExit(f"{key}: {r['run']} has {r['config'][key]!r}, {first['run']} {first['config'][key]!r}; "
                                 "only n, horizon_factor (or horizon) and fiber_angle_deg may differ")
    notes = []
    for key in sorted(unrecorded):
        without = sorted({f"{r['fiber_angle_deg']:g} deg n = {r['n']} ({r['commit']})" for r in rows if key not in r["config"]})
        notes.append(f"`{key}` is not recorded by: {', '.join(without)}; the field is newer than those runs"
                     + (f": {BEFORE[key]}." if key in BEFORE else "."))
    return first["horizon_mm"], notes


def table(rows: list[dict]) -> list[str]:
    lines = ["| angle (deg) | n | m | dx (mm) | F_c (N) | change of F_c | inside both intervals | F_t (N) | imbalance | "
             "met both tests | points inside the tool | cut layer left behind | damage depth (mm) | under the steady cut (mm) | "
             "steps | wall (s) | commit |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for angle in sorted({r["fiber_angle_deg"] for r in rows}):
        prev = None
        for r in sorted((r for r in rows if r["fiber_angle_deg"] == angle), key=lambda r: r["points_per_horizon"]):
            fc, ci = r["mean_cutting_force_N"], r["cutting_force_ci95_N"]
            change, inside = "-", "-"
            if prev is not None:
                change = f"{100 * (fc / prev['mean_cutting_force_N'] - 1):+.1f} %"
                step = abs(fc - prev["mean_cutting_force_N"])
                inside = "yes" if step <= ci and step <= prev["cutting_force_ci95_N"] else "no"
            lines.append(f"| {angle:g} | {r['n']} | {r['points_per_horizon']:g} | {r['dx_mm']:.4f} | {fc:.2f} +- {ci:.2f} | {change} | "
                         f"{inside} | {r['mean_thrust_force_N']:.2f} +- {r['thrust_force_ci95_N']:.2f} | "
                         f"{r['equilibrium_imbalance']:.3f} | {r['met_both']} | {r['points_inside_tool']} | "
                         f"{100 * r['left_behind']:.0f} % | {r['damage_depth_mm']:.2f} | {r['steady_damage_depth_mm']:.2f} | {r['steps']} | {r['wall_time_s']:.0f} | "
                         f"{r['commit']} |")
            prev = r
    return lines


def unfinished_table(rows: list[dict], finished: list[dict]) -> list[str]:
    """Runs stopped before their last increment (resumable with `perilam resume`): how far
    each got, the mean of the part of its steady window it reached (summary.json), and the
    finished run of the next coarser grid of its angle over the same tool travel."""
    lines = ["| angle (deg) | n | m | increments reached | window increments reached | F_c over them (N) | range (N) | "
             "next coarser grid over the same travel (N) | change | points inside the tool | increments at the step cap | "
             "steps | commit |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["fiber_angle_deg"], r["points_per_horizon"])):
        inc = r["increments"]
        lo, hi = r["steady_window_mm"][0], float(inc["tool_travel_mm"][-1])
        window = inc["cutting_force_N"][inc["steady_window"] > 0]
        coarser = [f for f in finished if f["fiber_angle_deg"] == r["fiber_angle_deg"] and f["points_per_horizon"] < r["points_per_horizon"]]
        ref, change = "-", "-"
        if coarser and r["cutting_force_ci95_N"] is not None:  # too few window samples for batch means: no comparison
            f = max(coarser, key=lambda f: f["points_per_horizon"])
            base = mean_over_travel(f, lo, hi)
            ref = f"{base:.2f} (n = {f['n']}, {lo:g}-{hi:g} mm)"
            change = f"{100 * (r['mean_cutting_force_N'] / base - 1):+.0f} %"
        mean = "-" if not r["steady_samples"] else f"{r['mean_cutting_force_N']:.2f}" + (
            f" +- {r['cutting_force_ci95_N']:.2f}" if r["cutting_force_ci95_N"] is not None else " (no ci95: too few samples)")
        span = f"{window.min():.2f}-{window.max():.2f}" if len(window) else "-"
        lines.append(f"| {r['fiber_angle_deg']:g} | {r['n']} | {r['points_per_horizon']:g} | {len(inc['increment'])} of "
                     f"{r['tool_increments']} | {r['steady_samples']} | {mean} | {span} | {ref} | {change} | "
                     f"{r['points_inside_tool']} | {int(inc['capped'].sum())} | {r['steps']} | {r['commit']} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--doc", type=Path, default=DOC)
    ap.add_argument("--figure", type=Path, default=FIGURE)
    a = ap.parse_args(argv)
    every = [read_run(r) for r in a.runs]
    delta, notes = check_same_study(every)
    rows = [r for r in every if r["completed"]]
    stopped = [r for r in every if not r["completed"]]
    if not rows:
        raise SystemExit("runs: none of them is finished; the table and figure need finished runs")
    width = rows[0]["config"]["width"]
    grid_study_figure(a.figure, rows, horizon_mm=delta, width_mm=width, thickness_mm=rows[0]["config"]["thickness"])
    try:
        shown = a.figure.resolve().relative_to(a.doc.resolve().parent)
    except ValueError:
        shown = a.figure
    text = [
        "# The cut at a fixed horizon",
        "",
        f"Written by `docs/fixed_horizon.py` from {len(rows)} finished runs (and {len(stopped)} not finished) at a horizon of {delta:g} mm "
        f"(`perilam cut --n N --fiber-angle T --horizon {delta:g}`, or the same runs with `--horizon-factor M`, "
        f"M = {delta:g} N / {width:g} mm; every other input the predictive default). What the series says is in docs/cutting.md, \"What is not reached yet\".",
        "",
        "Change of F_c: from the previous grid of the same angle. Inside both intervals: that change is no larger than "
        "either run's 95 % half-width of its mean (batch means over the steady window). Cut layer left behind: the share "
        "of the cut layer the tool has passed that lies under it at the end (docs/chip_path.py); most of it left "
        "behind means a ploughing force, not a chip-forming one. Damage depth: under the whole tool path "
        "(`damage_depth_mm`); under the steady cut: under the material the tool passed in the steady window only "
        "(`steady_damage_depth_mm`, which leaves out the tool's entry at the free face; docs/cutting.md, \"Damage depth: "
        "the entry and the steady cut\"). Wall time: one thread, on a shared 2-core machine, "
        "not a speed figure. Commit: the one the run (or its last resume) ran at.",
        "",
        *table(rows),
        "",
        *[f"- {n}" for n in notes],
        "" if notes else None,
        *(["## Not finished", "", "Stopped before their last increment; `perilam resume RUN_DIR` continues them. Not in "
           "the table above nor in the figure. Change: the mean over the window increments reached against the next "
           "coarser finished grid's mean over the same tool travel (their increments.csv).", "",
           *unfinished_table(stopped, rows), ""] if stopped else []),
        f"![F_c and F_t against the points per horizon]({shown})",
        "",
    ]
    a.doc.write_text("\n".join(t for t in text if t is not None))
    print(a.doc, a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
