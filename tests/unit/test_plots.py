"""plots.py: figures are written as PNG files of the size the figure asks for.

The pixel size is read from the PNG header (IHDR chunk, bytes 16-24) and checked against
the figure: ``_save`` writes at dpi 150 with ``bbox_inches="tight"``, so the image is the
figure's tight bounding box (plus matplotlib's 0.1 inch pad) times the dpi; the figure is
caught just before it is closed to measure that box.  The dpi itself is read from the
pHYs chunk."""
from __future__ import annotations

import struct

import matplotlib.image
import numpy as np
import pytest

from perilam import plots
from perilam.config import CuttingConfig
from perilam.increments import increment_ends

DPI = 150


def png_header(path):
    """(width, height, pixels per metre or None) from the IHDR and pHYs chunks."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG file"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    ppm = None
    i = 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        kind = data[i + 4:i + 8]
        if kind == b"pHYs":
            px, py, unit = struct.unpack(">IIB", data[i + 8:i + 17])
            assert unit == 1 and px == py
            ppm = px
        if kind in (b"IDAT", b"IEND"):
            break
        i += 12 + n
    return w, h, ppm


@pytest.fixture
def caught(monkeypatch):
    """The figures plots._save closes, with their tight box in inches at save time."""
    boxes = []
    real_close = plots._pyplot().close

    def close(fig):
        fig.set_dpi(DPI)  # measure as savefig does, at the dpi it writes with
        fig.canvas.draw()
        bb = fig.get_tightbbox(fig.canvas.get_renderer()).padded(0.1)  # savefig's default pad_inches
        boxes.append((tuple(fig.get_size_inches()), bb.width, bb.height))
        real_close(fig)

    monkeypatch.setattr(plots._pyplot(), "close", close)
    return boxes


def _check_size(path, box):
    w, h, ppm = png_header(path)
    figsize, bw, bh = box
    assert abs(w - bw * DPI) <= 2 and abs(h - bh * DPI) <= 2, (w, h, bw * DPI, bh * DPI)
    # the tight box is the figure less its blank margins (equal-aspect maps leave more),
    # plus labels that stick out: within (0.5, 1.25) x figsize * dpi
    assert 0.5 * figsize[0] * DPI < w < 1.25 * figsize[0] * DPI
    assert 0.5 * figsize[1] * DPI < h < 1.25 * figsize[1] * DPI
    assert ppm == round(DPI / 0.0254)
    img = matplotlib.image.imread(path)
    assert img.shape[:2] == (h, w)
    assert img.std() > 0  # something was drawn
    return w, h


def test_line_plot_png_is_written_at_its_figure_size(tmp_path, caught):
    p = tmp_path / "curve.png"
    plots.line_plot(p, np.arange(10), [np.arange(10) ** 2, np.arange(10)], "x", "y", "title", labels=["a", "b"])
    assert p.exists() and len(caught) == 1 and caught[0][0] == (6.0, 4.0)
    _check_size(p, caught[0])
    assert [q.name for q in tmp_path.iterdir()] == ["curve.png"]  # no temp file left


def test_field_map_on_a_grid_with_a_hole(tmp_path, caught):
    x, y = np.meshgrid(np.arange(20) + 0.5, np.arange(40) + 0.5)
    x, y = x.ravel(), y.ravel()
    keep = np.hypot(x - 10, y - 20) > 4
    p = tmp_path / "uy.png"
    plots.field_map(p, x[keep], y[keep], y[keep] * 1e-3, "u_y", "u_y (mm)", 1.0)
    w, h = _check_size(p, caught[0])
    assert h > w  # a plate twice as long as wide stays portrait


def test_tension_figures_names_and_sizes(tmp_path, caught):
    x, y = np.meshgrid(np.arange(10) + 0.5, np.arange(20) + 0.5)
    f = {"x": x.ravel(), "y": y.ravel(), "ux": -1e-4 * x.ravel(), "uy": 1e-3 * y.ravel(), "damage": np.zeros(200)}
    h = {"grip_displacement_mm": np.array([0.0, 0.05, 0.1]), "reaction_force_N": np.array([0.0, 10.0, 20.0])}
    pics = plots.tension_figures(tmp_path, f, h, 1.0, 45.0)
    assert [p.name for p in pics] == ["ux.png", "uy.png", "damage.png", "force_displacement.png"]
    assert len(caught) == 4
    for p, box in zip(pics, caught):
        _check_size(p, box)


def test_sweep_figures(tmp_path, caught, monkeypatch):
    table = {"fiber_angle_deg": [90, 0, 45], "mean_cutting_force_N": [3.0, 1.0, 2.0], "mean_thrust_force_N": [1.0, 0.5, 0.7],
             "damage_depth_mm": [0.3, 0.1, 0.2]}
    pics = plots.sweep_figures(tmp_path, table)
    assert [p.name for p in pics] == ["sweep_forces.png", "sweep_damage_depth.png"]
    for p, box in zip(pics, caught):
        _check_size(p, box)
    # a sweep whose runs give the steady window's depth as well draws it beside the other
    # (one run without it: a gap, not an error)
    drawn = []
    real = plots.line_plot
    monkeypatch.setattr(plots, "line_plot", lambda *a, **k: drawn.append((a[2], k["labels"])) or real(*a, **k))
    plots.sweep_figures(tmp_path, table)
    table["steady_damage_depth_mm"] = [0.2, None, 0.15]
    plots.sweep_figures(tmp_path, table)
    assert [len(ys) for ys, _ in drawn] == [1, 2]
    np.testing.assert_array_equal(drawn[1][0][1], [np.nan, 0.15, 0.2])  # in angle order, the gap where it is missing


def _cut_history(lengths, jump=200.0):
    """A synthetic cut history: increment k takes lengths[k] steps; within each the tool
    force jumps to ``jump`` N when the tool moves and relaxes towards 5 + k N, its last
    (relaxed) step."""
    rows = []
    n = 0
    for k, m in enumerate(lengths):
        for s in range(m):
            last = s == m - 1
            fc = 5.0 + k if last else jump * np.exp(-s / 10.0) + 5.0 + k
            rows.append((n, 0.03 * (k + 1), fc, 0.5 * fc, float(last), 10.0 ** (-s / 50.0)))
            n += 1
    a = np.array(rows)
    return {"step": a[:, 0], "tool_travel_mm": a[:, 1], "cutting_force_N": a[:, 2], "thrust_force_N": a[:, 3], "relaxed": a[:, 4],
            "residual": a[:, 5]}


def test_forces_png_draws_the_reported_states_not_the_transients(tmp_path, caught, monkeypatch):
    """With relaxed increments forces.png draws each increment's last state (the samples
    of the statistics), the increment that used its whole step budget as open markers,
    and the window means at summary.json's values; the per-step transients (40 times the
    relaxed force here) go to convergence.png. Before, forces.png drew every step, and a
    reader saw the transients as the force."""
    case = CuttingConfig(n=40)
    lengths = [40, case.substeps, 25, 30]
    h = _cut_history(lengths)
    ends = increment_ends(h, case.substeps, True)
    assert list(ends["capped"]) == [False, True, False, False] and list(ends["steps_used"]) == lengths
    assert list(h["cutting_force_N"][ends["row"]]) == [5.0, 6.0, 7.0, 8.0]
    figs = []
    real_save = plots._save
    monkeypatch.setattr(plots, "_save", lambda fig, path: (figs.append(fig), real_save(fig, path)))
    summary = {"steady_window_mm": [0.06, 0.12], "mean_cutting_force_N": 7.0, "cutting_force_ci95_N": 0.5,
               "mean_thrust_force_N": 3.5, "thrust_force_ci95_N": None}
    pics = plots.force_figures(tmp_path, h, summary, case)
    assert [p.name for p in pics] == ["forces.png", "convergence.png"]
    for p, box in zip(pics, caught):
        _check_size(p, box)
    ax = figs[0].axes[0]
    drawn = np.concatenate([ln.get_ydata() for ln in ax.lines if len(ln.get_ydata())])
    assert drawn.max() <= 8.0 + 1e-12  # no transient (up to 208 N in the history)
    open_marks = [ln for ln in ax.lines if ln.get_markerfacecolor() == "white" and len(ln.get_xdata())]
    assert sorted(np.concatenate([ln.get_ydata() for ln in open_marks])) == [3.0, 6.0]  # the capped increment's F_t and F_c
    means = sorted(float(s[0][1]) for c in ax.collections for s in (c.get_segments() if hasattr(c, "get_segments") else []) if len(s))
    assert means == [3.5, 7.0]
    # the convergence figure has every step
    assert max(ln.get_ydata().max() for ln in figs[1].axes[0].lines if len(ln.get_ydata())) > 200.0


def test_forces_png_of_the_study_loading_draws_every_step(tmp_path, caught):
    """With the tool moved at every step (``substeps`` = 1) every step is a sample:
    forces.png draws them all, and there is no convergence figure."""
    case = CuttingConfig(n=40, preset="study")
    assert case.substeps == 1
    h = _cut_history([1] * 50)
    pics = plots.force_figures(tmp_path, h, {"steady_window_mm": [0.75, 1.5], "mean_cutting_force_N": 40.0}, case)
    assert [p.name for p in pics] == ["forces.png"]
    _check_size(pics[0], caught[0])


def test_grid_study_figure_draws_one_line_per_angle_in_the_order_of_m(tmp_path, caught, monkeypatch):
    rows = [{"fiber_angle_deg": a, "points_per_horizon": m, "mean_cutting_force_N": f, "cutting_force_ci95_N": 0.1 * f,
             "mean_thrust_force_N": 0.5 * f, "thrust_force_ci95_N": None}
            for a, m, f in ((90, 6.0, 4.66), (90, 3.0, 6.41), (45, 4.5, 2.90), (90, 4.5, 4.69), (45, 3.0, 4.93))]
    drawn = []
    real = plots._pyplot().Axes.errorbar

    def errorbar(ax, x, y, yerr=None, **kw):
        drawn.append((kw.get("label"), list(x), list(y), list(yerr)))
        return real(ax, x, y, yerr=yerr, **kw)

    monkeypatch.setattr(plots._pyplot().Axes, "errorbar", errorbar)
    p = plots.grid_study_figure(tmp_path / "grid.png", rows, horizon_mm=0.24, width_mm=8.0)
    _check_size(p, caught[0])
    # F_c panel first, then F_t; angles ascending; each line sorted by m
    assert [d[0] for d in drawn] == ["45 deg", "90 deg", "45 deg", "90 deg"]
    assert drawn[1][1:] == ([3.0, 4.5, 6.0], [6.41, 4.69, 4.66], [pytest.approx(0.641), pytest.approx(0.469), pytest.approx(0.466)])
    assert drawn[3][2:] == ([3.205, 2.345, 2.33], [0.0, 0.0, 0.0])  # no ci95 given: no bar


def test_tool_faces_figure_draws_each_face_and_their_sum_per_run(tmp_path, caught, monkeypatch):
    rows = [{"label": "90 deg, n = 100", "faces": {"rake": (0.0, 0.0), "edge": (6.91, 2.83), "clearance": (-0.49, 1.73)}, "total": (6.42, 4.56)},
            {"label": "135 deg, n = 150", "faces": {"rake": (1.1, -0.8), "edge": (4.66, 2.07), "clearance": (-0.39, 1.54)}, "total": (5.37, 2.81)}]
    drawn = []
    real = plots._pyplot().Axes.bar

    def bar(ax, x, height, *a, **kw):
        drawn.append((kw.get("label"), list(height)))
        return real(ax, x, height, *a, **kw)

    monkeypatch.setattr(plots._pyplot().Axes, "bar", bar)
    p = plots.tool_faces_figure(tmp_path / "faces.png", rows)
    _check_size(p, caught[0])
    # F_c panel, then F_t: the three faces in TOOL_FACES order, then the sum, one bar per run
    assert [d[0] for d in drawn] == ["rake", "edge", "clearance", "tool force (their sum)"] * 2
    assert drawn[1][1] == [6.91, 4.66] and drawn[3][1] == [6.42, 5.37]
    assert drawn[6][1] == [1.73, 1.54] and drawn[7][1] == [4.56, 2.81]
