"""stencil.py: the square-grid layout (bonds as lattice offsets over a padded slot grid)
and its kernels.  That the stencil kernels give the directed reference kernels' forces,
dilatations and broken bonds (plate, plate with a hole, cutting workpiece) is tested with
the other layouts in test_laminate.py::test_fast_kernels_match_the_directed_kernels_including_failure."""
import numpy as np
import pytest

from perilam.body import FIXED, MOVING, rectangle, remove_disc
from perilam.family import build_family
from perilam.layouts import InternalForce
from perilam.model import build_system
from perilam.material import Lamina
from perilam.stencil import StencilLayout, failure_bounds


def _system(n=12, m=3.0, hole=0.0, phi=0.0, layers=None):
    body = rectangle(float(n), float(n), n, n, 1.0, m, {} if layers is None else layers)
    body = remove_disc(body, (0.5 * n, 0.5 * n), hole)
    fam = build_family(body.x, m, 1.0)
    return body, fam, build_system(Lamina(), body, fam, phi, np.radians(5), horizon_factor=m)


def _half_offsets(m):
    """Lattice offsets with a bond of non-zero partial volume (|xi| < delta + dx/2), those
    after the origin in row-major order: (oy > 0) or (oy == 0 and ox > 0)."""
    r = int(np.ceil(m + 0.5))
    return {(i, j) for i in range(-r, r + 1) for j in range(0, r + 1)
            if 0 < np.hypot(i, j) < m + 0.5 and (j > 0 or i > 0)}


@pytest.mark.parametrize("m", [3.0, 4.0])
def test_layout_of_a_plain_plate(m):
    n = 12
    body, fam, s = _system(n, m)
    g = StencilLayout.build(s.x, s.offsets, s.neighbours)
    assert g is not None
    reach = int(np.ceil(m + 0.5)) - 1  # the largest |ox| or oy of a bond: 3 at m = 3, 4 at m = 4
    assert (g.nx, g.ny, g.reach) == (n, n, reach)
    assert g.dx == pytest.approx(1.0)
    assert g.n_offsets == len(_half_offsets(m))  # 20 at m = 3
    assert {(int(round(a)), int(round(b))) for a, b in zip(g.e0, g.e1)} == _half_offsets(m)
    np.testing.assert_allclose(g.L0, np.hypot(g.e0, g.e1))
    assert g.ncol == n + 2 * reach and g.nrow == n + reach and g.n_slots == g.ncol * g.nrow
    # every point has its own slot, and the slot grid maps back to it
    assert len(np.unique(g.slot)) == body.n_points
    np.testing.assert_array_equal(g.point[g.slot], np.arange(body.n_points))
    assert np.count_nonzero(g.point >= 0) == body.n_points
    # each undirected bond once, and its far end one shift away from its near end
    assert len(g.up_idx) == len(g.flat) == s.n_bonds // 2
    off, slot_k = np.divmod(g.flat, g.n_slots)
    j = s.neighbours[g.up_idx]
    np.testing.assert_array_equal(g.slot[j] - slot_k, g.shift[off])
    assert len(np.unique(g.flat)) == len(g.flat)  # no two bonds in one (offset, slot)


def test_layout_of_a_plate_with_a_hole_has_dead_slots_and_the_same_offsets():
    _, _, plain = _system(20)
    body, fam, s = _system(20, hole=8.0)
    assert body.n_points < 400
    g0 = StencilLayout.build(plain.x, plain.offsets, plain.neighbours)
    g = StencilLayout.build(s.x, s.offsets, s.neighbours)
    assert g is not None and g.n_offsets == g0.n_offsets and g.n_slots == g0.n_slots
    assert np.count_nonzero(g.point >= 0) == body.n_points
    # the hole's centre cell is a dead slot
    centre = (10 + g.reach) + 10 * g.ncol  # column 10 (+ the left padding), row 10
    assert g.point[centre] == -1
    assert len(g.flat) == s.n_bonds // 2


def test_planes_put_each_pair_value_at_its_offset_and_slot():
    _, _, s = _system(10)
    g = StencilLayout.build(s.x, s.offsets, s.neighbours)
    vals = np.arange(1, len(g.flat) + 1, dtype=np.float64)
    P = g.planes(vals, np.float64)
    assert P.shape == (g.n_offsets, g.n_slots)
    assert np.count_nonzero(P) == len(vals) and P.sum() == vals.sum()
    off, slot = np.divmod(g.flat, g.n_slots)
    np.testing.assert_array_equal(P[off, slot], vals)


def test_failure_bounds_follow_the_kind_of_each_offset():
    """Fibres along x (phi = 0): the (1, 0)-type offsets are fibre bonds, bounded by the
    fibre's critical stretch (Xt/E1, Xc/E1), all others by the matrix's (Yt/E2, Yc/E2)."""
    _, _, s = _system(12, phi=0.0)
    g = StencilLayout.build(s.x, s.offsets, s.neighbours)
    lo, hi = failure_bounds(g, s.fail_class[g.up_idx], s.s_tension, s.s_compression)
    lam = Lamina()
    fibre = (np.abs(g.e1) < 1e-12)  # horizontal offsets: within 5 deg of the fibres only when exactly on axis
    np.testing.assert_allclose(hi[fibre], lam.Xt / lam.E1)
    np.testing.assert_allclose(lo[fibre], -lam.Xc / lam.E1)
    np.testing.assert_allclose(hi[~fibre], lam.Yt / lam.E2)
    np.testing.assert_allclose(lo[~fibre], -lam.Yc / lam.E2)


def test_stencil_layout_is_refused_off_the_grid():
    """Points not on one square grid (or not in row-major order) get the pair or directed
    layout, never a wrong stencil."""
    _, _, s = _system(12)
    x = s.x.copy()
    x[5, 0] += 0.3  # one point off the grid
    assert StencilLayout.build(x, s.offsets, s.neighbours) is None
    assert StencilLayout.build(s.x, s.offsets, s.neighbours) is not None
    swapped = s.x.copy()
    swapped[[3, 4]] = swapped[[4, 3]]  # on the grid, out of row-major order
    assert StencilLayout.build(swapped, s.offsets, s.neighbours) is None
    assert StencilLayout.build(s.x[:1], s.offsets[:2], s.neighbours[:0]) is None  # a single point


def test_internal_force_falls_back_to_pairs_off_the_grid():
    _, _, s = _system(12)
    s.x[5, 0] += 0.3  # (a tiny offset, 1e-3 dx, makes StencilLayout.build size a grid of spacing 1e-3: see the report)
    assert InternalForce(s, failure=False).layout_name == "pairs"


def _holed_system(phi_deg=30.0, m=3.0, n=30):
    """A plate with a hole (dead slots inside the stencil grid) and fixed/moving layers."""
    body = rectangle(float(n), float(n), n, n, 1.0, m, {"bottom": FIXED, "top": MOVING})
    body = remove_disc(body, (0.5 * n, 0.5 * n), 0.3 * n)
    fam = build_family(body.x, m, 1.0)
    return body, fam, build_system(Lamina(), body, fam, np.radians(phi_deg), np.radians(5), horizon_factor=m)


def test_stencil_refresh_rebuilds_the_planes_from_the_directed_flags():
    """After a restart (flags restored into system.intact, then refresh) the stencil force
    equals that of a fresh InternalForce built on the same flags: all bonds back, then the
    broken ones broken again."""
    body, fam, s = _holed_system()
    u = np.random.default_rng(2).normal(scale=3e-3, size=(s.n_points, 2))
    a = InternalForce(s, failure=True)
    assert a.layout_name == "stencil"
    F = np.zeros_like(u)
    a(u, F)
    a.sync_intact()
    broken = s.intact.copy()
    assert np.count_nonzero(broken == 0) > 0  # some bonds broke: the flags matter
    a.failure = False

    def force(it):
        out = np.zeros_like(u)
        it(u, out)
        return out

    s.intact[:] = 1
    a.refresh()  # all bonds back
    F_all = force(InternalForce(s, failure=False))
    np.testing.assert_array_equal(force(a), F_all)
    s.intact[:] = broken
    a.refresh()  # and broken again, from the directed flags
    F_broken = force(InternalForce(s, failure=False))
    assert np.abs(F_broken - F_all).max() > 1e-3 * np.abs(F_all).max()
    np.testing.assert_array_equal(force(a), F_broken)


@pytest.mark.parametrize("m", [3.0, 4.0])
def test_one_sweep_gives_the_bits_of_the_two_phased_passes(m):
    """stencil_bond_force_kernel (dilatation and force in one sweep per block of stripes,
    the seams between blocks afterwards) against stencil_dilatation_kernel followed by
    stencil_force_kernel: the same theta, force, broken bonds and planes, to the bit, for
    one to five blocks, with bonds breaking in the dilatation pass.  Each slot sums the
    bonds of its own stripe and of the stripe below it; a sweep that reordered the two
    would differ in the last bits, which is what this test sees."""
    from perilam.stencil import MIN_BLOCK_STRIPES, stencil_bond_force_kernel, stencil_dilatation_kernel, stencil_force_kernel, sweep_blocks

    n, ny = 40, 40 * (int(np.ceil(m + 0.5)) - 1)  # 40 stripes of one bond reach
    body = rectangle(float(n), float(ny), n, ny, 1.0, m, {"bottom": FIXED, "top": MOVING})
    body = remove_disc(body, (0.5 * n, 0.5 * ny), 0.25 * n)
    fam = build_family(body.x, m, 1.0)
    s = build_system(Lamina(), body, fam, np.radians(30.0), np.radians(5), horizon_factor=m)
    it = InternalForce(s, failure=True)
    assert it.layout_name == "stencil"
    impl, g = it.impl, it.impl.grid
    rng = np.random.default_rng(7)
    U0, U1 = (rng.normal(scale=4e-3, size=g.n_slots) for _ in range(2))

    def run(sweep, blocks=None):
        W, K, I = impl.W.copy(), impl.K.copy(), impl.I.copy()
        TH, F0, F1 = (np.full(g.n_slots, np.nan) for _ in range(3))
        nb = np.zeros_like(impl.n_broken)
        scratch = np.zeros_like(impl.scratch)
        args = (U0, U1, W, K, impl.FC, I, g.shift, g.e0, g.e1, g.L0, s.s_tension, s.s_compression, impl.bound_lo, impl.bound_hi, True)
        if sweep:
            stencil_bond_force_kernel(*args, s.dd, s.A, g.ncol, g.nx, g.ny, g.reach, g.n_stripes, blocks, g.point, nb, TH, F0, F1,
                                      scratch, np.zeros(g.n_stripes, np.uint8))
        else:
            stencil_dilatation_kernel(*args, s.dd, g.ncol, g.nx, g.ny, g.reach, g.phase_ptr, g.phase_stripes, g.point, nb, TH, scratch)
            stencil_force_kernel(U0, U1, W, K, TH, g.shift, g.e0, g.e1, g.L0, s.A, g.ncol, g.nx, g.ny, g.reach, g.phase_ptr,
                                 g.phase_stripes, F0, F1, scratch)
        return TH, F0, F1, W, K, I, nb

    ref = run(False)
    assert ref[-1].sum() > 0  # bonds broke
    seen = set()
    for threads in range(1, 6):
        blocks = sweep_blocks(g.n_stripes, threads)
        assert blocks[0] == 0 and np.all(blocks[1:] % 3 == 2)
        assert np.all(np.diff(np.append(blocks, g.n_stripes)) >= MIN_BLOCK_STRIPES)
        seen.add(len(blocks))
        for a, b in zip(run(True, blocks), ref):
            np.testing.assert_array_equal(a, b)
    assert {1, 2, 3} <= seen  # 40 stripes: up to four blocks of >= 9


@pytest.mark.parametrize("threads", [2, 3, 4, 8])
def test_sweep_blocks_give_the_threads_equal_work(threads):
    """In stripe passes (one dilatation or one force of one stripe) a sweep's first block of
    L stripes does 2 L - 1, a middle one 2 L - 6, the last 2 L - 5 (the seams take the
    rest).  A seam must sit at m = 2 (mod 3), so it can miss the point of equal work by up
    to 1.5 stripes, 3 passes on each side: two blocks then differ by at most 6 passes
    across one seam and a middle block by at most 12 from another.  Blocks split at equal
    stripe counts instead differ by about 6 passes per block (105 against 93 at 102
    stripes)."""
    from perilam.stencil import MIN_BLOCK_STRIPES, sweep_blocks

    for n in range(1, 1200):
        blocks = sweep_blocks(n, threads)
        lengths = np.diff(np.append(blocks, n))
        assert blocks[0] == 0 and np.all(blocks[1:] % 3 == 2)
        assert len(blocks) <= threads and (len(blocks) == 1 or lengths.min() >= MIN_BLOCK_STRIPES)
        if len(blocks) == 1:
            assert n < 2 * MIN_BLOCK_STRIPES + 4 or threads == 1
            continue
        loads = np.concatenate([[2 * lengths[0] - 1], 2 * lengths[1:-1] - 6, [2 * lengths[-1] - 5]])
        assert loads.max() - loads.min() <= (6 if len(blocks) == 2 else 12), (n, blocks, loads)
