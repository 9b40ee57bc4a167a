"""layouts.py: the stencil, pair and directed layouts of the bond forces are one interface
over the same equations; InternalForce only selects one."""
import numpy as np
import pytest

from perilam.body import FIXED, MOVING, rectangle
from perilam.family import build_family
from perilam.failure import FailureLaw, all_blocks
from perilam.layouts import LAYOUTS, BondLayout, InternalForce
from perilam.material import Lamina
from perilam.model import build_system


def _system(material, phi, m=3.0, n=24, sc=True):
    body = rectangle(float(n), float(n), n, n, 1.0, m, {"bottom": FIXED, "top": MOVING})
    fam = build_family(body.x, m, 1.0)
    return body, fam, build_system(material, body, fam, phi, np.radians(5), surface_corr=sc, horizon_factor=m)


def _holed_system(phi_deg=30.0, m=3.0, n=30):
    """A plate with a hole (dead slots inside the stencil grid) and fixed/moving layers."""
    from perilam.body import remove_disc

    body = rectangle(float(n), float(n), n, n, 1.0, m, {"bottom": FIXED, "top": MOVING})
    body = remove_disc(body, (0.5 * n, 0.5 * n), 0.3 * n)
    fam = build_family(body.x, m, 1.0)
    return body, fam, build_system(Lamina(), body, fam, np.radians(phi_deg), np.radians(5), horizon_factor=m)


def _cutting_system():
    """The cutting workpiece: fixed bottom and left layers, the corner under the tool cut away."""
    from perilam.config import CuttingConfig
    from perilam.scenarios.cutting import build_cutting

    sim = build_cutting(CuttingConfig(fiber_angle_deg=120, n=36, depth=0.25, cut_length=0.2, horizon_factor=4.0, steps=4, bond_constants="study"))
    return sim.body, sim.family, sim.system


@pytest.mark.parametrize("layout", ["pairs", "stencil"])
@pytest.mark.parametrize("case", ["plate", "holed", "cutting"])
def test_fast_kernels_match_the_directed_kernels_including_failure(layout, case):
    """The pair and stencil kernels (each undirected bond once, scattered to both ends)
    must give the directed reference kernels' dilatation, force and broken bonds, to
    round-off: the same float32 weights and float64 sums in another order, whose
    round-off, amplified by the cancellation between a point's bond forces, stays below
    1e-10 of the largest value, while one wrong or missing bond is of order 1e-2."""
    body, fam, s = {"plate": lambda: _system(Lamina(), np.radians(30), m=3.0, n=30), "holed": _holed_system, "cutting": _cutting_system}[case]()
    rng = np.random.default_rng(1)
    u = rng.normal(scale=3e-3 * body.dx, size=(s.n_points, 2))  # breaks some bonds
    intact0 = s.intact.copy()
    ref = InternalForce(s, failure=True, layout="directed")
    F_ref = np.zeros_like(u)
    ref(u, F_ref)
    intact_ref = s.intact.copy()
    s.intact[:] = intact0
    fast = InternalForce(s, failure=True, layout=layout)
    assert fast.layout_name == layout
    F = np.zeros_like(u)
    fast(u, F)
    fast.sync_intact()
    assert ref.broken_bonds() == fast.broken_bonds() > 0
    np.testing.assert_array_equal(s.intact, intact_ref)
    np.testing.assert_allclose(fast.theta, ref.theta, rtol=0, atol=1e-10 * np.abs(ref.theta).max())
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-10 * np.abs(F_ref).max())
    # a second evaluation sees the broken bonds as broken (zero weights), as the reference
    ref(u, F_ref)
    fast(u, F)
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-10 * np.abs(F_ref).max())


@pytest.mark.parametrize("layout", ["directed", "pairs", "stencil"])
def test_bond_flags_round_trip_restores_the_broken_bonds(layout):
    """The guard's cheap snapshot (flags in the layout's own order) must bring back exactly
    the bonds that were broken when it was taken, weights included."""
    body, fam, s = _holed_system()
    rng = np.random.default_rng(3)
    it = InternalForce(s, failure=True, layout=layout)
    F0, F1 = np.zeros((s.n_points, 2)), np.zeros((s.n_points, 2))
    it(rng.normal(scale=2e-3, size=(s.n_points, 2)), F0)
    flags = it.bond_state()
    it.sync_intact()
    intact_then = s.intact.copy()
    it(rng.normal(scale=4e-3, size=(s.n_points, 2)), F1)  # breaks more
    it.sync_intact()
    assert np.count_nonzero(s.intact == 0) > np.count_nonzero(intact_then == 0)
    it.set_bond_state(flags)
    it.sync_intact()
    np.testing.assert_array_equal(s.intact, intact_then)
    u = rng.normal(scale=1e-4, size=(s.n_points, 2))
    ref = InternalForce(s, failure=False, layout="directed")
    it.failure = False
    Fa, Fb = np.zeros_like(u), np.zeros_like(u)
    it(u, Fa)
    ref(u, Fb)
    np.testing.assert_allclose(Fa, Fb, rtol=0, atol=1e-10 * np.abs(Fb).max())  # round-off, as above


def test_every_layout_implements_the_whole_interface():
    """A new backend is one class: each layout provides every method the base class leaves
    to it (the stretch pass, the kernels, its flags, refresh, the scatter to directed
    bonds, the dilatation); the failure law, bond state and damage are shared."""
    body, fam, s = _system(Lamina(), np.radians(30), n=20)
    for name, cls in LAYOUTS.items():
        it = InternalForce(s, failure=True, layout=name)
        assert it.layout_name == name and type(it.impl) is cls
        for meth in ("_stretch", "_kernels", "_flags", "_set_flags", "refresh", "_to_directed"):
            assert getattr(cls, meth) is not getattr(BondLayout, meth), (name, meth)
        assert cls.dilatation is not BondLayout.dilatation


def test_auto_takes_the_fastest_that_applies_and_unknown_layouts_are_refused():
    body, fam, s = _system(Lamina(), np.radians(30), n=20)
    assert InternalForce(s).layout_name == "stencil"
    with pytest.raises(ValueError, match="kernel_layout"):
        InternalForce(s, layout="gpu")


class DecayingLaw(FailureLaw):
    """A test law whose damaged bonds go on losing stiffness at every step, whatever their
    stretch (as a time-dependent law might): 1 - D = 1/2 at the critical stretch, then x 0.8
    per step.  Its elastic interval holds only for undamaged bonds, so the stencil layout
    must keep handing it the blocks that hold damage."""

    name = "decaying"
    fused = False

    def update(self, stretch, fclass, history, remaining, blocks=None):
        blocks = all_blocks(len(stretch)) if blocks is None else blocks
        for a, b, _ in blocks:
            s, r, c = stretch[a:b], remaining[a:b], fclass[a:b]
            damaged = (r > 0) & (r < 1)
            r[damaged] *= np.float32(0.8)
            start = (r == 1) & ((s > self.params[c, 0]) | (s < -self.params[c, 1]))
            r[start] = 0.5
        return 0

    def dissipated(self, fclass, history, remaining, scale):
        return None

    def elastic_stretch(self):
        return self.params[:, 0].copy(), self.params[:, 1].copy()


def _cohesive(s, fam, layout, law="cohesive"):
    from perilam.failure import StudyLaw, make_law

    if law == "decaying":
        return InternalForce(s, failure=True, layout=layout, law=DecayingLaw(StudyLaw.build(Lamina(), s, fam, 0.0).params))
    return InternalForce(s, failure=True, layout=layout, law=make_law("cohesive", Lamina(), s, fam, np.radians(30)))


@pytest.mark.parametrize("law", ["cohesive", "decaying"])
def test_the_stencil_updates_only_the_bonds_the_law_can_change(law):
    """The stencil layout hands the law only the (offset, row, segment) blocks that left
    the elastic interval or hold damage.  Over a loading history that softens and breaks
    bonds, then unloads, it must give exactly the forces and bond damage of the same layout
    made to update every block, and the directed reference's (which updates every bond)
    to round-off (the summation order, as above)."""
    body, fam, s = _holed_system()
    rng = np.random.default_rng(7)
    field = rng.normal(size=(s.n_points, 2))
    sel, every, ref = _cohesive(s, fam, "stencil", law), _cohesive(s, fam, "stencil", law), _cohesive(s, fam, "directed", law)
    assert sel.impl.unfused
    for k in list(range(1, 9)) + [3, 1]:  # load, then unload: damaged bonds back inside the interval
        u = field * (k * 6e-4 * body.dx)
        every.impl.damaged[...] = 1  # every block active, as a full pass
        F = [np.zeros_like(u) for _ in range(3)]
        for it, f in zip((sel, every, ref), F):
            it(u, f)
        np.testing.assert_array_equal(F[0], F[1])
        np.testing.assert_allclose(F[0], F[2], rtol=0, atol=1e-10 * np.abs(F[2]).max())
    assert sel.impl.active.sum() < 0.9 * sel.impl.active.size  # the selection skipped blocks
    np.testing.assert_array_equal(sel.impl.R, every.impl.R)
    np.testing.assert_array_equal(sel.impl.H, every.impl.H)
    for it in (sel, ref):
        it.sync_intact()
    d_sel, d_ref = sel.damage(), ref.damage()
    assert 0 < np.count_nonzero(d_ref > 0) < len(d_ref)  # some points damaged, not all
    np.testing.assert_allclose(d_sel, d_ref, rtol=0, atol=1e-6)
    if law == "cohesive":
        assert sel.impl.dissipated() == pytest.approx(ref.impl.dissipated(), rel=1e-9)


def test_the_skip_test_never_hides_a_block_that_leaves_its_interval():
    """The stencil's selection skips a block without evaluating it while the points it
    touches have moved too little since the reference field to take any of its bonds out
    of the elastic interval (stencil_select_kernel).  Under a slow drift that takes bonds
    past their strength one after another (the way an ADR run creeps), plus noise, every
    step must give the bits of evaluating every block; and the selection must have
    skipped blocks, made blocks active along the way, and reset its reference field.
    Every fifth step a few single points are kicked by 1 % of dx, past the matrix's
    elastic stretch on their own: a block sees such a kick only through the tile of the
    bond's far end, a row or more above its own."""
    body, fam, s = _holed_system()
    rng = np.random.default_rng(11)
    drift = rng.normal(size=(s.n_points, 2))
    sel, every = _cohesive(s, fam, "stencil"), _cohesive(s, fam, "stencil")
    u = np.zeros((s.n_points, 2))
    skipped, resets, newly_active = 0, 0, 0
    was_active = np.zeros_like(sel.impl.active)
    for step in range(80):
        u += drift * (1.5e-4 * body.dx) + rng.normal(size=u.shape) * (2e-5 * body.dx)
        if step % 5 == 4:
            u[rng.choice(s.n_points, 3, replace=False)] += rng.normal(size=(3, 2)) * (1e-2 * body.dx)
        every.impl.damaged[...] = 1  # every block evaluated, as a full pass
        full = sel.impl.full_pass
        F, G = np.zeros_like(u), np.zeros_like(u)
        sel(u, F)
        every(u, G)
        np.testing.assert_array_equal(F, G)
        impl = sel.impl
        resets += int(full)
        if not full:
            skipped += impl.active.size - impl.evaluated_blocks - int(impl.damaged.sum())
        newly_active += int(np.count_nonzero(impl.active & ~was_active))
        was_active |= impl.active
    np.testing.assert_array_equal(sel.impl.R, every.impl.R)
    np.testing.assert_array_equal(sel.impl.H, every.impl.H)
    assert 0 < np.count_nonzero(sel.impl.R < 1) < sel.impl.R.size  # bonds softened, not all
    assert skipped > 0 and newly_active > 0 and resets > 1


def test_a_restored_stencil_state_keeps_updating_its_damaged_blocks():
    """After set_bond_state the record of damaged blocks comes from the restored 1 - D: a
    run resumed from a snapshot takes the same steps as one that went on."""
    body, fam, s = _holed_system()
    rng = np.random.default_rng(8)
    field = rng.normal(size=(s.n_points, 2))
    a = _cohesive(s, fam, "stencil")
    F = np.zeros((s.n_points, 2))
    a(field * 4e-3 * body.dx, F)
    snap = {k: v.copy() for k, v in a.bond_state().items()}
    b = _cohesive(s, fam, "stencil")
    b.set_bond_state(snap)
    assert b.impl.damaged.any()
    np.testing.assert_array_equal(b.impl.damaged, a.impl.damaged)
    for k in range(5):  # unloading and reloading: damaged bonds inside the elastic range
        u = field * (2e-3 + 1e-3 * k) * body.dx
        Fa, Fb = np.zeros_like(F), np.zeros_like(F)
        a(u, Fa)
        b(u, Fb)
        np.testing.assert_array_equal(Fa, Fb)
