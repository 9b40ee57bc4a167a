"""Figures for papers: displacement and damage maps, force curves, sweep plots (PNG).

Fully damaged points (damage >= ``hide_above``) can be hidden, as users of other PD codes
ask for; axes are in mm, forces in N.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .contact import TOOL_FACES
from .increments import increment_ends
from .output import atomic_path


def _pyplot():
    """matplotlib.pyplot on the Agg backend, imported on first use: a run without figures
    (and every import of perilam) does not pay its ~30 MB."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, dpi=150, bbox_inches="tight", format="png")
    _pyplot().close(fig)


def _marker_size(fig, ax, x, y, dx):
    """Scatter marker size (points^2) that makes each point cover about one cell."""
    fig.canvas.draw()
    bbox = ax.get_window_extent()
    span = max(np.ptp(x), np.ptp(y), dx) + dx
    px_per_mm = min(bbox.width, bbox.height) / span
    # 1.25: the colorbar added afterwards shrinks the axes; slight overlap hides no data
    size_pt = 1.25 * dx * px_per_mm * 72.0 / fig.dpi
    return max(size_pt**2, 0.05)


def _as_image(x, y, value, dx):
    """(image, extent) when the points sit on a square grid of spacing dx (holes and
    removed points become blank pixels), else None."""
    if len(x) == 0:
        return None
    i = (x - x.min()) / dx
    j = (y - y.min()) / dx
    ii, jj = np.rint(i).astype(np.int64), np.rint(j).astype(np.int64)
    if np.abs(i - ii).max() > 1e-6 or np.abs(j - jj).max() > 1e-6 or ii.max() * jj.max() > 5e7:
        return None
    img = np.full((jj.max() + 1, ii.max() + 1), np.nan)
    img[jj, ii] = value
    extent = (x.min() - dx / 2, x.max() + dx / 2, y.min() - dx / 2, y.max() + dx / 2)
    return img, extent


def field_map(path, x, y, value, title, label, dx, cmap="viridis", vmin=None, vmax=None, deformed=None, xlim=None, ylim=None):
    fig, ax = _pyplot().subplots(figsize=(5.5, 5.5 * max(np.ptp(y), 1e-9) / max(np.ptp(x), 1e-9) * 0.9 + 0.6) if xlim is None else (6.5, 5.0))
    px, py = (x, y) if deformed is None else deformed
    ax.set_aspect("equal")
    if xlim is not None:
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        sel = (px >= xlim[0] - dx) & (px <= xlim[1] + dx) & (py >= ylim[0] - dx) & (py <= ylim[1] + dx)
        px, py, value = px[sel], py[sel], value[sel]
    else:
        ax.set_xlim(np.min(px) - dx, np.max(px) + dx)
        ax.set_ylim(np.min(py) - dx, np.max(py) + dx)
    grid = _as_image(px, py, value, dx) if deformed is None else None
    if grid is not None:  # points on the reference grid: an image, one pixel per cell
        img, extent = grid
        sc = ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
    else:
        s = _marker_size(fig, ax, px if xlim is None else np.array(xlim), py if ylim is None else np.array(ylim), dx)
        sc = ax.scatter(px, py, c=value, s=s, marker="s", linewidths=0, cmap=cmap, vmin=vmin, vmax=vmax)
    fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title)
    _save(fig, Path(path))


def panels(path, x, y, values, titles, label, dx, cmap="inferno_r", vmin=0.0, vmax=1.0, suptitle=""):
    """One map per row of ``values`` (k, n) side by side, one shared colour scale: a
    laminate's plies or interfaces."""
    plt = _pyplot()
    k = len(values)
    cols = min(k, 4)
    rows = int(np.ceil(k / cols))
    aspect = max(np.ptp(y), 1e-9) / max(np.ptp(x), 1e-9)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols + 0.8, 3.2 * rows * aspect + 0.9), squeeze=False)
    sc = None
    for i, ax in enumerate(axes.ravel()):
        if i >= k:
            ax.axis("off")
            continue
        img, extent = _as_image(x, y, values[i], dx)
        sc = ax.imshow(img, origin="lower", extent=extent, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
        ax.set_aspect("equal")
        ax.set_title(titles[i], fontsize=9)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("y (mm)", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.colorbar(sc, ax=axes.ravel().tolist(), label=label, shrink=0.8)
    fig.suptitle(suptitle)
    _save(fig, Path(path))


def laminate_figures(out: Path, fields: dict, dx: float, layup: list[float], where: str = "") -> list[Path]:
    """damage_plies.png (one damage panel per ply, from the top) and delamination.png
    (one panel per interface) of a laminate's fields."""
    if np.ndim(fields["damage"]) == 1:
        return []
    x, y = fields["x"], fields["y"]
    p = out / "damage_plies.png"
    panels(p, x, y, fields["damage"], [f"ply {i} ({a:g} deg)" for i, a in enumerate(layup)], "damage index", dx,
           suptitle=f"damage per ply{where}")
    pics = [p]
    if "interface_damage" in fields:
        p = out / "delamination.png"
        titles = [f"interface {i}: {layup[i]:g} / {layup[i + 1]:g} deg" for i in range(len(layup) - 1)]
        panels(p, x, y, fields["interface_damage"], titles, "delamination (interface damage)", dx, cmap="magma_r",
               suptitle=f"delamination{where}")
        pics.append(p)
    return pics


def stacking_label(case) -> str:
    """'fibre angle 45 deg' of one ply, 'layup 0/45/-45/90s' of a laminate."""
    if getattr(case, "layup", None) is not None:
        return f"layup {case.layup}"
    return f"fibre angle {case.fiber_angle_deg:g} deg"


def _planar(fields: dict) -> dict:
    """The fields a single-ply figure draws: a laminate's thickness means and, for damage,
    the largest over its plies."""
    if np.ndim(fields["damage"]) == 1:
        return fields
    return {**fields, "ux": fields["ux_mean"], "uy": fields["uy_mean"], "damage": fields["damage"].max(axis=0)}


def line_plot(path, xs, ys, xlabel, ylabel, title, labels=None, markers=False):
    fig, ax = _pyplot().subplots(figsize=(6, 4))
    if not isinstance(ys, (list, tuple)):
        ys = [ys]
    for k, yv in enumerate(ys):
        ax.plot(xs, yv, "-o" if markers else "-", ms=4, lw=1.2, label=None if labels is None else labels[k])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if labels is not None:
        ax.legend()
    _save(fig, Path(path))


def tension_figures(out: Path, fields: dict, history: dict, dx: float, fiber_angle: float | str) -> list[Path]:
    """u_x, u_y, damage maps and the force-displacement curve; ``fiber_angle``: deg, or
    the label of a laminate's stacking."""
    where = f"fibre angle {fiber_angle:g} deg" if not isinstance(fiber_angle, str) else fiber_angle
    fields = _planar(fields)
    x, y = fields["x"], fields["y"]
    names = []
    for key, lab in (("ux", "u_x (mm)"), ("uy", "u_y (mm)")):
        p = out / f"{key}.png"
        field_map(p, x, y, fields[key], f"{lab[:3]}, {where}", lab, dx, cmap="jet")
        names.append(p)
    p = out / "damage.png"
    field_map(p, x, y, fields["damage"], f"damage, {where}", "damage index", dx, cmap="inferno_r", vmin=0, vmax=1)
    names.append(p)
    p = out / "force_displacement.png"
    line_plot(p, history["grip_displacement_mm"], history["reaction_force_N"], "grip displacement (mm)", "reaction force (N)", "force - displacement")
    names.append(p)
    return names


def tension_run_figures(out: Path, res, loading) -> list[Path]:
    """The pictures of a tension run: fields, the force-displacement curve (ends of the
    load increments) and the reaction force over the solver steps."""
    hist = dict(res.history)
    U, R = loading.load_curve(hist)
    pics = tension_figures(out, res.fields, {"grip_displacement_mm": U, "reaction_force_N": R}, loading.body.dx, stacking_label(loading.case))
    p = out / "convergence.png"
    line_plot(p, hist["step"], hist["reaction_force_N"], "ADR step", "reaction force (N)", "reaction force during the solve")
    return pics + [p] + laminate_figures(out, res.fields, loading.body.dx, loading.case.plies_deg)


def cutting_figures(out: Path, res, loading) -> list[Path]:
    """damage_zoom.png (deformed, near the tool, like the study's Figs. 10 and 13),
    damage.png (whole workpiece, reference positions), forces.png (the forces reported,
    with their means and 95 % bands) and, with relaxed increments, convergence.png (every
    solver step): ``force_figures``."""
    f, h, case = _planar(res.fields), res.history, loading.case
    dx = loading.body.dx
    pics = []
    tip = loading.tool.tip
    pos = (f["x"] + f["ux"], f["y"] + f["uy"])
    xl = (tip[0] - 1.2, tip[0] + 1.6)
    yl = (case.cut_line - 1.2, case.height + 1.6)
    p = out / "damage_zoom.png"
    fig, ax = _pyplot().subplots(figsize=(6.5, 5.6))
    sel = (pos[0] > xl[0] - dx) & (pos[0] < xl[1] + dx) & (pos[1] > yl[0] - dx) & (pos[1] < yl[1] + dx)
    ax.set_aspect("equal")
    ax.set_xlim(*xl)
    ax.set_ylim(*yl)
    s = _marker_size(fig, ax, np.array(xl), np.array(yl), dx)
    sc = ax.scatter(pos[0][sel], pos[1][sel], c=f["damage"][sel], s=s, marker="s", linewidths=0, cmap="inferno_r", vmin=0, vmax=1)
    # the tool's section itself (not its contact points, whose squares leave gaps)
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(loading.tool.world_outline(), closed=True, facecolor="0.6", edgecolor="0.25", lw=0.8, zorder=3, label="tool"))
    ax.axhline(case.cut_line, color="tab:blue", lw=0.6, ls="--", label="cut line")
    fig.colorbar(sc, ax=ax, label="damage index", shrink=0.8)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"chip and damage near the tool, {stacking_label(case)}")
    ax.legend(loc="lower right", fontsize=8)
    _save(fig, p)
    pics.append(p)
    p = out / "damage.png"
    field_map(p, f["x"], f["y"], f["damage"], f"damage (reference positions), {stacking_label(case)}", "damage index", dx, cmap="inferno_r", vmin=0, vmax=1)
    pics.append(p)
    pics += force_figures(out, h, res.summary, case)
    return pics + laminate_figures(out, res.fields, dx, case.plies_deg)


def _mean_band(ax, lo, hi, mean, ci, color):
    """The steady-window mean (a line over the window) and its 95 % band, if known."""
    if mean is None:
        return
    ax.hlines(mean, lo, hi, colors=color, lw=1.6, ls="--", zorder=3)
    if ci is not None:
        ax.fill_between([lo, hi], mean - ci, mean + ci, color=color, alpha=0.18, lw=0, zorder=2)


def force_figures(out: Path, hist: dict, summary: dict, case) -> list[Path]:
    """forces.png: the tool forces the statistics are made of, against the tool travel,
    with the steady window and each force's mean and 95 % band (summary.json's
    ``mean_*_force_N`` and ``*_force_ci95_N``). With relaxed increments (``substeps`` > 1)
    those are the last states of the increments, one marker each (open: the increment
    ended at its step cap), and a second figure, convergence.png, shows every solver step:
    the tool force jumps when the tool moves and relaxes to that state, so a curve of all
    steps would show the transients, up to tens of times the equilibrium force, instead
    of the forces reported. With the study's loading (the tool moved at every step) every
    step is a sample and forces.png draws them all."""
    plt = _pyplot()
    lo, hi = summary.get("steady_window_mm") or (case.steady_from * case.cut_length, case.cut_length)
    series = (("cutting_force_N", "cutting force $F_c$", "tab:blue", "o"), ("thrust_force_N", "thrust force $F_t$", "tab:orange", "s"))
    relaxed = case.substeps > 1
    p = out / "forces.png"
    fig, ax = plt.subplots(figsize=(6.5, 4))
    ax.axvspan(lo, hi, color="0.92", zorder=0, label="steady window")
    if relaxed:
        ends = increment_ends(hist, case.substeps, case.relax_tolerance > 0)
        t, cap = np.asarray(hist["tool_travel_mm"])[ends["row"]], ends["capped"]
        for key, label, color, m in series:
            f = np.asarray(hist[key])[ends["row"]]
            ax.plot(t, f, "-", color=color, lw=0.6, alpha=0.6, zorder=4)
            ax.plot(t[~cap], f[~cap], m, color=color, ms=3.5, ls="none", label=label, zorder=5)
            if cap.any():
                ax.plot(t[cap], f[cap], m, mfc="white", mec=color, ms=3.5, ls="none", zorder=5)
        if cap.any():
            ax.plot([], [], "o", mfc="white", mec="0.3", ms=3.5, ls="none", label="ended at the step cap")
        title = "tool forces at equilibrium (each increment's relaxed state)"
    else:
        t = hist["tool_travel_mm"]
        for key, label, color, _ in series:
            ax.plot(t, hist[key], color=color, lw=0.8, label=label)
        title = "tool forces (every solver step)"
    for key, _, color, _ in series:
        stem = key.replace("_N", "")
        _mean_band(ax, lo, hi, summary.get(f"mean_{key}"), summary.get(f"{stem}_ci95_N"), color)
    ax.plot([], [], "--", color="0.3", lw=1.6, label="window mean, 95 % band")
    ax.set_xlabel("tool travel (mm)")
    ax.set_ylabel(f"force (N, for h = {case.thickness:g} mm)")
    ax.set_title(f"{title}\n{stacking_label(case)}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(fig, p)
    pics = [p]
    if relaxed:
        p = out / "convergence.png"
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True)
        n = np.asarray(hist["step"])
        last = np.asarray(hist["relaxed"]) > 0  # each increment's last step: the states reported
        for key, label, color, _ in series:
            a1.plot(n, hist[key], color=color, lw=0.5, label=label, rasterized=True)
            a1.plot(n[last], np.asarray(hist[key])[last], ".", color="k", ms=2, zorder=5)
        a1.plot([], [], ".", color="k", label="each increment's last state (reported)")
        a1.set_ylabel(f"tool force (N, h = {case.thickness:g} mm)")
        a1.set_title(f"the path to equilibrium, every solver step\n{stacking_label(case)}", fontsize=10)
        a1.grid(alpha=0.3)
        a1.legend(fontsize=8)
        res = np.asarray(hist["residual"], dtype=float)
        ok = np.isfinite(res) & (res > 0)
        a2.semilogy(n[ok], res[ok], color="0.3", lw=0.5, rasterized=True)
        if case.relax_tolerance > 0:
            a2.axhline(case.relax_tolerance, color="tab:red", lw=0.8, ls="--", label=f"relax_tolerance {case.relax_tolerance:g}")
            a2.legend(fontsize=8)
        a2.set_xlabel("solver step")
        a2.set_ylabel("residual |F_free| / |loads|")
        a2.grid(alpha=0.3)
        _save(fig, p)
        pics.append(p)
    return pics


def sweep_figures(out: Path, table: dict) -> list[Path]:
    """Mean forces (error bars: the 95 % half-width of each mean, where the sweep has it)
    and damage depth against fibre angle."""
    ang = np.asarray(table["fiber_angle_deg"], dtype=float)
    order = np.argsort(ang)
    col = lambda k: np.array([np.nan if v is None else v for v in table.get(k, [None] * len(ang))], dtype=float)[order]  # noqa: E731
    pics = []
    p = out / "sweep_forces.png"
    fig, ax = _pyplot().subplots(figsize=(6.5, 4))
    for key, err, label, m in (("mean_cutting_force_N", "cutting_force_ci95_N", "$F_c$", "o"),
                               ("mean_thrust_force_N", "thrust_force_ci95_N", "$F_t$", "s")):
        e = col(err)
        ax.errorbar(ang[order], col(key), yerr=np.where(np.isfinite(e), e, 0.0), marker=m, capsize=3, lw=1, label=label)
    ax.set_xlabel("fibre angle (deg)")
    ax.set_ylabel("mean force (N)")
    ax.set_title("mean tool forces vs fibre angle (bars: 95 % of the mean)")
    ax.grid(alpha=0.3)
    ax.legend()
    _save(fig, p)
    pics.append(p)
    p = out / "sweep_damage_depth.png"
    depths, labels = [col("damage_depth_mm")], ["under the whole tool path"]
    if np.isfinite(col("steady_damage_depth_mm")).any():
        depths.append(col("steady_damage_depth_mm"))
        labels.append("under the steady window's cut")
    line_plot(p, ang[order], depths, "fibre angle (deg)", "damage depth (mm)", "sub-surface damage depth vs fibre angle",
              labels=labels, markers=True)
    pics.append(p)
    return pics


def grid_study_figure(path, rows: list[dict], horizon_mm: float, width_mm: float, thickness_mm: float = 1.0) -> Path:
    """A grid study at one horizon: the mean cutting and thrust forces (bars: the 95 %
    half-width of each mean) against the points per horizon m = delta / dx, one line per
    fibre angle, with the grid (n points along the workpiece's width, n = m W / delta)
    on the top axis. ``rows``: one dict per run with ``fiber_angle_deg``,
    ``points_per_horizon`` and summary.json's ``mean_*_force_N`` and ``*_force_ci95_N``."""
    plt = _pyplot()
    path = Path(path)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    angles = sorted({r["fiber_angle_deg"] for r in rows})
    markers = "osD^v<>p"
    for ax, (key, err, label) in zip(axes, (("mean_cutting_force_N", "cutting_force_ci95_N", "cutting force $F_c$"),
                                            ("mean_thrust_force_N", "thrust_force_ci95_N", "thrust force $F_t$"))):
        for k, angle in enumerate(angles):
            mine = sorted((r for r in rows if r["fiber_angle_deg"] == angle), key=lambda r: r["points_per_horizon"])
            m = [r["points_per_horizon"] for r in mine]
            f = [r[key] for r in mine]
            e = [0.0 if r.get(err) is None else r[err] for r in mine]
            ax.errorbar(m, f, yerr=e, marker=markers[k % len(markers)], capsize=3, lw=1, label=f"{angle:g} deg")
        ax.set_xlabel(r"points per horizon $m = \delta / \Delta x$")
        ax.set_ylabel(f"steady-window mean force (N, for h = {thickness_mm:g} mm)")
        ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))  # from zero: a step reads at its true size
        ax.set_title(f"{label} at a fixed horizon of {horizon_mm:g} mm\n(bars: 95 % of each mean)", fontsize=10)
        ax.grid(alpha=0.3)
        top = ax.secondary_xaxis("top", functions=(lambda m: m * width_mm / horizon_mm, lambda n: n * horizon_mm / width_mm))
        top.set_xlabel("n (points along the width)", fontsize=9)
    # below both plots: inside either one it hides points, whichever corner it takes
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, title="fibre angle", fontsize=8, loc="lower center", ncol=max(len(angles), 1))
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
    _save(fig, path)
    return path


def tool_faces_figure(path, rows: list[dict], thickness_mm: float = 1.0) -> Path:
    """Where on the tool a cut's force acts: for each run, the cutting and thrust forces on
    the tool's rake face, edge and clearance face (grouped bars, N) and the tool force they
    add up to (a black bar). ``rows``: one dict per run with ``label``, ``faces``
    ({face: (F_c, F_t)}, the faces of ``contact.TOOL_FACES``) and ``total`` ((F_c, F_t))."""
    plt = _pyplot()
    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(max(6.0, 1.1 * len(rows) + 2.0), 7.5), sharex=True)
    at = np.arange(len(rows), dtype=float)
    w = 0.2
    for i, (ax, name) in enumerate(zip(axes, ("cutting force $F_c$", "thrust force $F_t$"))):
        for j, face in enumerate(TOOL_FACES):
            ax.bar(at + (j - 1.5) * w, [r["faces"][face][i] for r in rows], w, label=face)
        ax.bar(at + 1.5 * w, [r["total"][i] for r in rows], w, color="k", label="tool force (their sum)")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xticks(at, [r["label"] for r in rows], fontsize=8)
        ax.set_ylabel(f"force on the tool (N, for h = {thickness_mm:g} mm)")
        ax.set_title(f"{name} by part of the tool's surface", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=len(labels))
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 1.0))
    _save(fig, path)
    return path


def layup_sweep_figures(out: Path, table: dict) -> list[Path]:
    """A layup sweep: mean forces (bars: 95 % of each mean) and the damage and
    delamination depths, one group of bars per layup."""
    names = list(table["layup"])
    at = np.arange(len(names))
    val = lambda k: np.array([np.nan if v is None else v for v in table.get(k, [None] * len(names))], dtype=float)  # noqa: E731
    pics = []
    p = out / "sweep_forces.png"
    fig, ax = _pyplot().subplots(figsize=(1.6 * len(names) + 3, 4))
    for i, (key, err, label) in enumerate((("mean_cutting_force_N", "cutting_force_ci95_N", "$F_c$"),
                                          ("mean_thrust_force_N", "thrust_force_ci95_N", "$F_t$"))):
        e = val(err)
        ax.bar(at + (i - 0.5) * 0.38, val(key), 0.36, yerr=np.where(np.isfinite(e), e, 0.0), capsize=3, label=label)
    pics.append(_finish_bars(fig, ax, at, names, "mean force (N)", "mean tool forces per layup (bars: 95 % of the mean)", p))
    p = out / "sweep_damage_depth.png"
    fig, ax = _pyplot().subplots(figsize=(1.6 * len(names) + 3, 4))
    ax.bar(at - 0.19, val("damage_depth_mm"), 0.36, label="damage depth")
    ax.bar(at + 0.19, val("delamination_depth_mm"), 0.36, label="delamination depth")
    pics.append(_finish_bars(fig, ax, at, names, "depth below the machined surface (mm)", "sub-surface damage and delamination per layup", p))
    return pics


def _finish_bars(fig, ax, at, names, ylabel, title, path):
    """Labels, grid and legend of a grouped bar chart, saved to ``path`` (returned)."""
    ax.set_xticks(at, names)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    _save(fig, path)
    return path
