import numpy as np
import pytest

from perilam.body import FIXED, MATERIAL
from perilam.family import FIBRE
from perilam.config import CuttingConfig
from perilam.scenarios.cutting import build_cutting, build_tool, cut_layer_depth, cutting_phi, tool_start, workpiece


def small_case(**kw):
    base = dict(width=1.0, height=1.0, n=25, depth=0.2, cut_length=0.3, steps=30, substeps=1, relax_tolerance=0.0)
    base.update(kw)
    return CuttingConfig(**base)


def test_fibre_angle_convention_of_the_machining_literature():
    # t = 45: fibres rise ahead of the tool (tool moves -x), direction (-cos t, sin t)
    for t in (0.0, 30.0, 45.0, 90.0, 135.0):
        phi = cutting_phi(t)
        np.testing.assert_allclose([np.cos(phi), np.sin(phi)], [-np.cos(np.radians(t)), np.sin(np.radians(t))], atol=1e-12)
    sim = build_cutting(small_case(fiber_angle_deg=45.0))
    d = sim.family.direction[sim.system.kind == FIBRE]
    # all fibre bonds lie along +/-(-1, 1)/sqrt 2
    np.testing.assert_allclose(np.abs(d @ np.array([-1, 1]) / np.sqrt(2)), 1.0, atol=1e-9)


def test_frame_layers_and_start_of_the_tool():
    case = small_case()
    sim = build_cutting(case)
    b = sim.body
    fixed = b.region == FIXED
    assert np.all((b.x[fixed, 0] < 0) | (b.x[fixed, 1] < 0))  # left and bottom layers only
    mat = b.region == MATERIAL
    assert b.x[mat, 0].max() < case.width and b.x[mat, 1].max() < case.height
    np.testing.assert_allclose(sim.loading.start_tip, [case.width, case.height - case.depth])
    # material above the cut line next to the tool's start is left out, nothing below it
    above = mat & (b.x[:, 1] > case.height - case.depth)
    d = sim.loading.tool.geometry.distance_outside(b.x[above] - sim.loading.start_tip)
    assert np.all(d >= sim.loading.tool.r_sh - 1e-12)
    assert np.count_nonzero(mat) >= case.n * case.n - 2 * case.n  # only a sliver is removed


@pytest.mark.parametrize("rake, clearance, r_e", [(25.0, 20.0, 0.0), (25.0, 20.0, 0.05), (25.0, 20.0, 0.1), (-10.0, 7.0, 0.08)])
def test_the_tools_lowest_point_runs_on_the_cut_line(rake, clearance, r_e):
    """The depth of cut is the uncut chip thickness: the tool's lowest point, sharp or
    rounded, starts on the cut line, so an edge radius does not make the cut shallower.
    Measured from the contact's own distance function, not from ``ToolGeometry.lift``:
    a point e below the cut line is at least e from the tool, and at the edge's bottom
    exactly e (the arc's bottom, or the sharp apex, is the nearest point)."""
    case = small_case(depth=0.25, rake_deg=rake, clearance_deg=clearance, edge_radius=r_e)
    sim = build_cutting(case)
    tool = sim.loading.tool
    sim.loading.prescribe(0, np.zeros((sim.body.n_points, 2)))  # the tool at its first pose
    e = 0.01
    x = tool.tip[0] + np.linspace(-0.3, 0.3, 6001)  # 1e-4 mm apart
    below = np.column_stack([x, np.full_like(x, case.cut_line - e)])
    d = tool.geometry.distance_outside(below - tool.tip)
    assert d.min() == pytest.approx(e, abs=1e-6)
    if r_e > 0:  # the apex of the sharp wedge now lies below the cut line
        assert tool.tip[1] < case.cut_line - 0.1 * r_e


def test_tool_moves_in_equal_increments_and_holds_for_substeps():
    sim = build_cutting(small_case(steps=40, substeps=4))
    L = sim.loading
    travel = []
    for n in range(40):  # the fixed schedule: the increment is a function of the step alone
        L.prescribe(n, sim.state.u)
        travel.append(L.travel())
    travel = np.array(travel)
    assert travel[-1] == pytest.approx(0.3)
    np.testing.assert_allclose(np.unique(np.round(np.diff(travel), 12)), [0.0, 0.03])
    assert np.all(travel[0:4] == travel[0])


def test_a_short_cut_pushes_the_tool_back_and_keeps_points_out_of_it():
    sim = build_cutting(small_case(steps=300, cut_length=0.15))
    sim.run(progress=False)
    h = sim.history.data
    assert np.nanmax(h["cutting_force_N"]) > 0  # the workpiece resists the tool's motion
    assert sim.loading.points_inside_tool(sim.state.u) == 0


def _contact_pressure(case, share):
    """The pressure (N/mm^2) the cut's tool puts on a lone workpiece point that lies a
    share of r_sh off the middle of its rake face: force density x point volume over the
    point's face area dx h."""
    tool = build_cutting(case).loading.tool
    nr, _ = tool.geometry.normals
    face = tool.local[np.abs(tool.local @ nr) < 1e-9]
    mid = face[np.argmin(np.abs(face @ tool.geometry.rake_dir - 0.5 * (face @ tool.geometry.rake_dir).max()))]
    x = (mid + tool.tip - share * tool.r_sh * nr)[None, :]
    force, scratch = np.zeros_like(x), np.zeros_like(x)
    tool.apply(x, np.zeros_like(x), np.zeros_like(x), np.ones(1, bool), force, scratch)
    return float(force[0] @ -nr) * case.dx


def test_a_pressed_point_sinks_in_by_a_share_of_r_sh_set_by_neither_grid_nor_horizon():
    """The contact constant follows the grid as its reach does (docs/model.md decision 8):
    at a given pressure a point sits the same share of r_sh off the tool at horizon factor
    3 and 4.5 on one grid, and on a grid twice as fine.  With c_sh from the run's horizon
    (as before 2026-12-24) the 4.5 dx case would carry (3/4.5)^3 = 0.30 of the pressure, so
    a fixed-horizon grid study pushed its points ever deeper into the tool.  At 3 dx c_sh is
    the study's 0.1 x 9 E1 / (pi h delta^3)."""
    base = dict(width=2.0, height=2.0, depth=0.3, cut_length=0.3, steps=30, substeps=1, relax_tolerance=0.0)
    cases = [CuttingConfig(n=40, **base), CuttingConfig(n=40, horizon_factor=4.5, **base), CuttingConfig(n=80, **base)]
    for share in (0.25, 0.5):
        p = [_contact_pressure(c, share) for c in cases]
        assert p[0] > 0
        np.testing.assert_allclose(p[1:], p[0], rtol=1e-9)
    case = cases[0]
    E1 = case.material.build().E1
    delta = case.horizon_factor * case.dx
    assert build_cutting(case).loading.tool.c_sh == pytest.approx(0.1 * 9 * E1 / (np.pi * case.thickness * delta**3), rel=1e-14)
    # the study preset keeps the study's c_sh = 0.1 c at the run's horizon (its 4 dx sweep)
    study = CuttingConfig(n=40, horizon_factor=4.5, preset="study", **base)
    assert study.contact_micromodulus == "horizon"
    delta = 4.5 * study.dx
    assert build_cutting(study).loading.tool.c_sh == pytest.approx(0.1 * 9 * E1 / (np.pi * study.thickness * delta**3), rel=1e-14)


def test_self_contact_is_a_force_term_of_the_cut_and_in_its_density():
    """--self-contact adds the short-range forces between the workpiece's own points as a
    term of the step loop, over the workpiece's points (each ply on its own), and the ADR
    density carries its stiffness bound (else the explicit pseudo-dynamics could go
    unstable once chip points press on each other)."""
    from perilam.self_contact import SelfContact

    plain = build_cutting(small_case(failure_law="cohesive"))
    sim = build_cutting(small_case(failure_law="cohesive", self_contact=True))
    terms = [t for t in sim.terms if isinstance(t, SelfContact)]
    assert len(terms) == 1 and not any(isinstance(t, SelfContact) for t in plain.terms)
    term = terms[0]
    assert np.array_equal(term.x, sim.body.x) and term.c_sh == sim.loading.tool.c_sh
    # lambda >= 1/4 sum |K| (laminate.fictitious_density): a quarter of the bound on top
    np.testing.assert_allclose(sim.lam - plain.lam, 0.25 * term.stiffness_bound(), rtol=1e-9)
    lam2 = build_cutting(small_case(failure_law="cohesive", self_contact=True, layup="0/90"))
    assert [t for t in lam2.terms if isinstance(t, SelfContact)][0].n_plies == 2


def test_fictitious_density_keeps_the_adr_step_stable_at_every_fibre_angle():
    """dt = 1 central differences are stable while every eigenvalue of Lambda^-1 K lies in
    [0, 4] (omega dt <= 2).  The density lambda >= 1/4 sum |K| (Gershgorin) promises it;
    here the extreme eigenvalues of Lambda^-1/2 K Lambda^-1/2 on the free dofs are computed
    independently of that bound, by Lanczos on the internal-force kernel (K v from the force
    of a displacement of 1e-7 mm, well inside the elastic range), for the cohesive default at
    four fibre angles.  The smallest is positive: the fixture leaves no rigid-body mode."""
    from scipy.sparse.linalg import LinearOperator, eigsh

    for angle in (0.0, 45.0, 90.0, 135.0):
        sim = build_cutting(small_case(failure_law="cohesive", fiber_angle_deg=angle))
        st = sim.state
        idx = np.flatnonzero(sim.loading.free.ravel())
        scale = np.repeat(np.sqrt(sim.lam), 2)[idx]
        eps = 1e-7
        f = np.zeros_like(st.u)

        def matvec(x):
            u = np.zeros(st.u.size)
            u[idx] = x / scale * eps
            st.u[:] = u.reshape(-1, 2)
            f[:] = 0.0
            sim.terms[0].write(0, st, f)
            return -(f.ravel()[idx] / eps) / scale

        op = LinearOperator((len(idx), len(idx)), matvec=matvec, dtype=float)
        hi = eigsh(op, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0]
        lo = eigsh(op, k=1, which="SA", return_eigenvectors=False, tol=1e-6, maxiter=20_000)[0]
        assert 0.0 < lo and hi <= 4.0, (angle, lo, hi)
        assert sim.internal.broken_bonds() == 0  # the probe displacements broke nothing (any law)


@pytest.mark.parametrize("kw", [dict(), dict(edge_radius=0.05, friction=0.3, horizon_factor=4.0), dict(contact_micromodulus="horizon", horizon_factor=4.0)])
def test_build_tool_gives_the_tool_a_run_cuts_with(kw):
    """``build_tool`` (what docs/tool_faces.py re-evaluates a finished run's contact with)
    is the tool of ``build_cutting``: the same contact points, constants and wedge, and
    the tool at its start position there is the run's."""
    case = small_case(**kw)
    sim = build_cutting(case)
    run_tool, tool = sim.loading.tool, build_tool(case)
    np.testing.assert_array_equal(tool.local, run_tool.local)
    assert (tool.c_sh, tool.r_sh, tool.mu, tool.vol, tool.wedge) == (run_tool.c_sh, run_tool.r_sh, run_tool.mu, run_tool.vol, run_tool.wedge)
    np.testing.assert_array_equal(tool_start(case, tool.geometry), sim.loading.start_tip)


def test_the_steady_damage_depth_leaves_out_the_material_cut_before_the_window():
    """A crack at the tool's entry (deep) and a shallower one under the material the tool
    passed in the steady window: damage_depth_mm reads the entry's, the steady depth the
    window's; material not yet reached, and damage above the cut line, count in neither."""
    case = small_case(cut_length=0.6, steady_from=0.5)
    load = build_cutting(case).loading
    x, y = np.meshgrid(np.arange(25) * 0.04 + 0.02, np.arange(25) * 0.04 + 0.02)
    x, y = x.ravel(), y.ravel()
    damage = np.zeros_like(x)
    line = case.height - case.depth
    entry = (x > case.width - 0.2) & (y < line) & (y > line - 0.5)  # passed at 0-0.2 mm of travel
    window = (x > case.width - 0.55) & (x < case.width - 0.35) & (y < line) & (y > line - 0.2)  # at 0.35-0.55 mm
    ahead = (x < case.width - 0.65) & (y < line) & (y > line - 0.8)  # not reached at 0.6 mm
    chip = (y > line)
    damage[entry | window | ahead | chip] = 1.0
    fields = {"x": x, "y": y, "damage": damage}
    deepest = lambda sel: line - y[sel].min()  # noqa: E731
    assert load.damage_depth(fields, 0.6) == pytest.approx(deepest(entry))
    assert load.steady_damage_depth(fields, 0.6) == pytest.approx(deepest(window))
    assert deepest(window) < deepest(entry) < deepest(ahead)
    assert load.steady_damage_depth(fields, 0.25) is None  # before the window: no steady material yet


@pytest.mark.parametrize("depth", [0.2, 0.21, 0.23, 0.17])
def test_the_cut_layer_is_the_depth_rounded_to_whole_rows_of_points(depth):
    """Rows of points at y = (j + 1/2) dx: those above the cut line H - depth are the cut
    layer, and as dx-thick slabs they hold the depth rounded to the nearest whole number of
    rows (dx = 0.04 mm: 0.2 and 0.21 hold five rows, 0.23 six, 0.17 four)."""
    case = small_case(depth=depth)
    load = build_cutting(case).loading
    rows = np.floor(depth / case.dx + 0.5)
    assert cut_layer_depth(load.body.x[load.active, 1], case.height, case.cut_line, case.dx) == pytest.approx(rows * case.dx, rel=1e-12)


@pytest.mark.parametrize("depth", [0.2, 0.21, 0.22, 0.23])
def test_between_rows_runs_the_tool_halfway_between_two_rows(depth):
    """cut_line_placement = "between_rows": the tool's lowest point (the sharp apex) starts
    on a line dx/2 from the nearest row of points, with depth / dx rounded (halves up)
    whole rows above it, within dx/2 of H - depth (dx = 0.04 mm: 0.22 mm is 5.5 rows, a
    row on H - depth; it cuts six)."""
    case = small_case(depth=depth, cut_line_placement="between_rows")
    load = build_cutting(case).loading
    y = np.unique(load.body.x[load.active, 1])
    assert load.start_tip[1] == pytest.approx(case.cut_line, abs=1e-12)
    assert np.abs(y - case.cut_line).min() == pytest.approx(case.dx / 2, rel=1e-9)
    assert np.count_nonzero(y > case.cut_line) == np.floor(depth / case.dx + 0.5 + 1e-9)
    assert abs(case.cut_line - (case.height - depth)) <= case.dx / 2 * (1 + 1e-9)


@pytest.mark.parametrize("n", [100, 150, 300])
def test_between_rows_cuts_the_layer_at_depth_cuts_on_the_default_grids(n):
    """On the grids where a row lies on H - depth (n = 100 and 300 for 0.2 mm) and where
    none does (n = 150), the two placements cut the same rows: only the tool moves."""
    at, between = (CuttingConfig(n=n, cut_line_placement=p) for p in ("at_depth", "between_rows"))
    y = np.unique(workpiece(at).x[:, 1])
    assert np.count_nonzero(y > at.cut_line) == np.count_nonzero(y > between.cut_line)
    assert np.abs(y - between.cut_line).min() == pytest.approx(at.dx / 2, rel=1e-9)
    assert at.cut_line == at.height - at.depth
