import numpy as np
import pytest

from perilam.contact import TOOL_FACES, ToolContact, ToolGeometry, face_of


@pytest.mark.parametrize("r_e", [0.0, 0.05])
def test_tool_points_lie_in_the_tool_and_the_surface_layer_on_its_boundary(r_e):
    g = ToolGeometry(25.0, 20.0, r_e)
    dx = 0.02
    pts = g.points(dx, rake_length=0.5, clearance_length=0.3, layers=3)
    assert np.all(g.distance_outside(pts) < 1e-9)
    # points just outside the surface (moved along the outward normals) are outside
    nr, nc = g.normals
    far_up = np.array([0.0, 0.3]) @ np.eye(2)  # a point left of the rake face
    assert g.distance_outside(far_up[None, :] - 0.1 * nr)[0] > 0
    # the surface layer is dense: no gap wider than dx along the faces
    layer0 = g.points(dx, 0.5, 0.3, layers=1)
    d = np.sort(np.linalg.norm(layer0[:, None] - layer0[None], axis=2), axis=1)[:, 1]
    assert d.max() <= dx * 1.0001


@pytest.mark.parametrize("r_e", [0.0, 0.05])
def test_the_drawn_outline_is_the_tools_section(r_e):
    """``ToolGeometry.outline``, the polygon damage_zoom.png draws: every vertex lies on
    the tool's surface, the polygon lies inside the tool, and it covers the tool's section
    (the wedge on the apex side of the chord that closes the polygon) but for the sliver
    between the edge arc and its chords (at most their sagitta from the boundary). For the
    sharp tool its area is the triangle's."""
    from matplotlib.path import Path

    g = ToolGeometry(25.0, 20.0, r_e)
    segments = 48
    poly = g.outline(0.5, 0.3, arc_segments=segments)
    assert np.all(g.distance_outside(poly) < 1e-12)
    lo, hi = poly.min(axis=0) - 0.05, poly.max(axis=0) + 0.05
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 301), np.linspace(lo[1], hi[1], 301))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    drawn = Path(poly).contains_points(pts)
    tool = g.distance_outside(pts) == 0.0
    assert drawn.sum() > 1000 and not np.any(drawn & ~tool)  # what is drawn is tool
    a, b = poly[0], poly[-1]  # the closing chord: the tool section lies on the apex's side of it
    cross = lambda p: (b[0] - a[0]) * (p[..., 1] - a[1]) - (b[1] - a[1]) * (p[..., 0] - a[0])  # noqa: E731
    section = tool & (np.sign(cross(pts)) == np.sign(cross(g.eroded_apex(r_e))))
    # distance of each point to the polygon's boundary
    e0, e1 = poly, np.roll(poly, -1, axis=0)
    d = e1 - e0
    t = np.clip(((pts[:, None] - e0) * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    dist = np.linalg.norm(pts[:, None] - (e0 + t[..., None] * d), axis=-1).min(axis=1)
    arc = np.pi - 2 * g.half_wedge  # the edge arc's angle
    sagitta = r_e * (1 - np.cos(arc / segments / 2))
    assert np.all(drawn | ~section | (dist <= sagitta + 1e-9))
    if r_e == 0:
        r, c = 0.5 * g.rake_dir, 0.3 * g.clearance_dir
        area = 0.5 * abs(r[0] * c[1] - r[1] * c[0])
        x, y = poly[:, 0], poly[:, 1]
        assert 0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)) == pytest.approx(area, rel=1e-12)


def test_wedge_angle_and_rake_direction():
    g = ToolGeometry(25.0, 20.0)
    assert np.degrees(2 * g.half_wedge) == pytest.approx(45.0)
    # rake face leans back (towards +x) for a positive rake angle
    assert g.rake_dir[0] > 0 and g.rake_dir[1] > 0


def test_short_range_force_is_a_repulsion_inside_r_sh_only():
    g = ToolGeometry(25.0, 20.0)
    tool = ToolContact(g, dx=0.1, thickness=1.0, r_sh=0.1, c_sh=1.0e6, rake_length=1.0, clearance_length=0.5)
    # three workpiece points: one left of the rake face within r_sh, one beyond, one far
    nr, _ = g.normals
    on_face = tool.local[np.abs(tool.local @ nr) < 1e-9]  # the rake-face surface layer
    surf = on_face[np.argmin(np.abs(on_face[:, 1] - 0.5))]
    x = np.array([surf - 0.05 * nr, surf - 0.15 * nr, [-5.0, -5.0]])
    u = np.zeros_like(x)
    force = np.zeros_like(x)
    scratch = np.zeros_like(x)
    tool.apply(x, u, np.zeros_like(x), np.ones(3, bool), force, scratch)
    assert force[0] @ (-nr) > 0  # pushed out of the tool
    assert np.allclose(force[1:], 0.0)
    # the magnitude follows c_sh (1 - d/r_sh) V for each tool point in range
    d = np.linalg.norm(tool.local - x[0], axis=1)
    inr = d < 0.1
    expect = ((tool.local[inr] - x[0]) / d[inr, None] * (1.0e6 * (d[inr] / 0.1 - 1.0) * 0.01)[:, None]).sum(axis=0)
    np.testing.assert_allclose(force[0], expect, rtol=1e-12)


def test_coulomb_friction_opposes_sliding_with_mu_times_the_normal_force():
    g = ToolGeometry(25.0, 20.0)
    tool = ToolContact(g, dx=0.1, thickness=1.0, r_sh=0.1, c_sh=1.0e6, rake_length=1.0, clearance_length=0.5, mu=0.3, layers=1)
    # one point 0.04 outside the clearance face, far from the tip
    c = g.clearance_dir
    _, nc = g.normals
    p = 0.35 * c - 0.04 * nc
    x = p[None, :].copy()
    u = np.zeros_like(x)
    f_none, f_slide, s = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    tool.apply(x, u, np.zeros_like(x), np.ones(1, bool), f_none, s)  # no sliding: no friction
    v = (5.0 * c)[None, :]  # sliding along the face
    tool.apply(x, u, v, np.ones(1, bool), f_slide, s)
    tangential = (f_slide - f_none)[0]
    normal = f_none[0]
    assert tangential @ c < 0  # opposes the sliding
    # mu times the normal force, up to the spread of the few tool points' normals
    assert np.linalg.norm(tangential) == pytest.approx(0.3 * np.linalg.norm(normal), rel=0.05)


def test_friction_of_a_relaxed_increment_acts_at_rest_against_the_increments_sliding():
    """With relaxed increments the solver's velocity is zero once an increment has relaxed;
    friction must then still oppose the sliding of the increment, (u - u_ref) less the
    tool's motion, with mu times the normal force: a point that slid 0.02 mm up the rake
    face while the tool stood still, and one that stood still while the tool moved 0.02 mm
    down along the face, feel the same friction, up the face on the tool."""
    g = ToolGeometry(25.0, 20.0)
    tool = ToolContact(g, dx=0.1, thickness=1.0, r_sh=0.1, c_sh=1.0e6, rake_length=1.0, clearance_length=0.5, mu=0.3, layers=1)
    r = g.rake_dir
    nr, _ = g.normals
    x = (0.5 * r - 0.04 * nr)[None, :]  # 0.04 mm outside the rake face
    at_rest = np.zeros_like(x)
    f_stick, f_up, f_tool, s = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    tool.begin_increment(np.zeros_like(x), tool.tip)
    tool.apply(x, np.zeros_like(x), at_rest, np.ones(1, bool), f_stick, s)  # no sliding yet: no friction
    tool.begin_increment(-0.02 * r[None, :], tool.tip)  # the point has slid 0.02 mm up the face since
    tool.apply(x, np.zeros_like(x), at_rest, np.ones(1, bool), f_up, s)
    tool.tip_ref = tool.tip + 0.02 * r  # the tool moved 0.02 mm down the face, the point stood
    tool.begin_increment(np.zeros_like(x), tool.tip_ref)
    tool.apply(x, np.zeros_like(x), at_rest, np.ones(1, bool), f_tool, s)
    tangential = (f_up - f_stick)[0]
    assert tangential @ r < 0  # on the point: down the face, against its sliding
    assert np.linalg.norm(tangential) == pytest.approx(0.3 * np.linalg.norm(f_stick[0]), rel=0.05)
    np.testing.assert_allclose(f_tool, f_up, rtol=1e-12)


@pytest.mark.parametrize("r_e", [0.0, 0.05])
def test_a_point_inside_the_rigid_tool_is_pushed_out_through_the_nearer_face(r_e):
    g = ToolGeometry(25.0, 20.0, r_e)
    tool = ToolContact(g, dx=0.02, thickness=1.0, r_sh=0.02, c_sh=1.0e6, rake_length=0.6, clearance_length=0.4, layers=1)
    nr, nc = g.normals
    # deep inside, nearer the rake face (0.1 in from the rake face, further from the other)
    p = 0.45 * g.rake_dir + 0.1 * nr
    assert g.distance_outside(p[None, :])[0] == 0.0
    x = p[None, :].copy()
    f, s = np.zeros_like(x), np.zeros_like(x)
    tool.apply(x, np.zeros_like(x), np.zeros_like(x), np.ones(1, bool), f, s)
    assert f[0] @ (-nr) > 0.9 * np.linalg.norm(f[0])  # out through the rake face
    assert np.linalg.norm(f[0]) >= 1.0e6 * 0.02**2 * (0.1 / 0.02) * 0.999


@pytest.mark.parametrize("along", [0.5, 0.25])
def test_the_tool_force_is_continuous_across_its_face(along):
    """A point crossing the rake face through the gap between two surface points (0.5)
    or a quarter of the way from one (0.25): the force changes by O(step), not by a
    jump.  A penalty that jumps by c_sh V at the face gave a point held in the gap no
    equilibrium: the n = 300 cut chattered there (docs/model.md decision 8)."""
    dx = 0.02
    g = ToolGeometry(25.0, 20.0, 0.0)
    tool = ToolContact(g, dx=dx, thickness=1.0, r_sh=dx, c_sh=1.0e6, rake_length=0.6, clearance_length=0.4)
    nr, _ = g.normals
    p = (10 + along) * dx * g.rake_dir
    forces = []
    for gap in (1e-7 * dx, -1e-7 * dx):  # just outside, just inside
        x = (p - gap * nr)[None, :]
        f, s = np.zeros_like(x), np.zeros_like(x)
        tool.apply(x, np.zeros_like(x), np.zeros_like(x), np.ones(1, bool), f, s)
        forces.append(f[0].copy())
    c_sh_v = 1.0e6 * dx**2
    assert np.linalg.norm(forces[1] - forces[0]) < 1e-5 * c_sh_v


@pytest.mark.parametrize("r_e", [0.0, 0.05])
def test_each_contact_force_is_booked_to_the_part_of_the_tool_nearest_its_point(r_e):
    """``face_forces`` splits the tool force over the rake face, the edge and the clearance
    face: a point beside a face far from the edge goes to that face, one in the cone
    between the two outward normals below the edge goes to the edge, one inside the tool
    to the face it is pushed out through; and the three parts of a cloud of points add up
    to the tool force (minus the contact forces on the points, times their volume)."""
    dx = 0.02
    g = ToolGeometry(25.0, 20.0, r_e)
    tool = ToolContact(g, dx=dx, thickness=1.0, r_sh=dx, c_sh=1.0e6, rake_length=0.6, clearance_length=0.4)
    nr, nc = g.normals
    apex = g.eroded_apex(r_e)
    down = -(nr + nc) / np.linalg.norm(nr + nc)  # outward, the middle of the edge's cone
    cases = [
        (0.4 * g.rake_dir - 0.5 * dx * nr, "rake"),
        (0.3 * g.clearance_dir - 0.5 * dx * nc, "clearance"),
        (apex + (r_e + 0.5 * dx) * down, "edge"),
        (0.4 * g.rake_dir + 0.05 * nr, "rake"),  # inside, nearer the rake face
        (0.3 * g.clearance_dir + 0.02 * nc, "clearance"),
    ]
    for p, face in cases:
        assert TOOL_FACES[face_of(p[0], p[1], tool.wedge)] == face, (p, face)
    rng = np.random.default_rng(3)
    x = apex + rng.uniform(-0.1, 0.4, size=(400, 2))
    vol = np.full(len(x), dx * dx)
    force, out = np.zeros_like(x), np.zeros_like(x)
    tool.apply(x, np.zeros_like(x), np.zeros_like(x), np.ones(len(x), bool), force, out)
    split = tool.face_forces(x, np.zeros_like(x), out, vol)
    assert np.count_nonzero(np.abs(out).sum(axis=1)) > 50
    assert np.all(np.abs(split).sum(axis=1) > 0)  # every part carries some of it
    np.testing.assert_allclose(split.sum(axis=0), -out.sum(axis=0) * dx * dx, rtol=1e-12)
    # a point beside the rake face only: all of its force on the rake face, pressing the
    # tool inwards (the tool's surface points are not placed symmetrically about every
    # point, so the force need not lie along the normal)
    p = (0.4 * g.rake_dir - 0.5 * dx * nr)[None, :]
    tool.apply(p, np.zeros_like(p), np.zeros_like(p), np.ones(1, bool), np.zeros_like(p), out[:1])
    one = tool.face_forces(p, np.zeros_like(p), out[:1], vol[:1])
    assert np.all(one[1:] == 0.0) and one[0] @ nr > 0.9 * np.linalg.norm(one[0])
    np.testing.assert_array_equal(one[0], -out[0] * vol[0])


@pytest.mark.parametrize("r_e", [0.0, 0.05])
def test_the_contact_energy_is_the_potential_of_the_contact_forces(r_e):
    """``contact_energy`` is the potential of the normal contact forces: moving the tool by
    d with the points held changes it by the work the tool does on them, (minus the force
    on the tool) . d, to first order. A cloud of points around the edge, some inside the
    tool, with unequal volumes; central differences at 1e-6 dx, where the force is
    continuous (test above) and the difference errs by O(step^2) away from the points
    crossing r_sh or a face in that step, so 1e-5 of the force bounds it."""
    dx = 0.02
    g = ToolGeometry(25.0, 20.0, r_e)
    tool = ToolContact(g, dx=dx, thickness=1.0, r_sh=dx, c_sh=1.0e6, rake_length=0.6, clearance_length=0.4)
    rng = np.random.default_rng(7)
    x = g.eroded_apex(r_e) + rng.uniform(-0.08, 0.3, size=(600, 2))
    vol = rng.uniform(0.5, 1.5, size=len(x)) * dx * dx
    active = np.ones(len(x), bool)
    force, out = np.zeros_like(x), np.zeros_like(x)
    tool.apply(x, np.zeros_like(x), np.zeros_like(x), active, force, out)
    on_tool = -(out * vol[:, None]).sum(axis=0)  # N
    assert np.count_nonzero(np.abs(out).sum(axis=1)) > 50 and g.distance_outside(x).min() == 0.0
    h = 1e-6 * dx
    for axis in (0, 1):
        e = np.zeros(2)
        e[axis] = h
        dphi = tool.energy(x, np.zeros_like(x), active, vol, tip=tool.tip + e) - tool.energy(x, np.zeros_like(x), active, vol, tip=tool.tip - e)
        assert dphi / (2 * h) == pytest.approx(-on_tool[axis], rel=1e-5, abs=1e-5 * np.linalg.norm(on_tool))
    # no point in range: no energy; inactive points store none
    assert tool.energy(x, np.zeros_like(x), active, vol, tip=np.array([50.0, 50.0])) == 0.0
    assert tool.energy(x, np.zeros_like(x), np.zeros(len(x), bool), vol) == 0.0
