"""self_contact.py: short-range forces between the workpiece's own points (Silling & Askari
2005): a repulsion inside d_kj = min(0.9 |xi|, 1.35 dx) only, equal and opposite, blind
to an intact lattice, within a ply only, and the same bits whenever the pairs are searched."""
from __future__ import annotations

import numpy as np
import pytest

from perilam.self_contact import SelfContact

DX = 0.1
C_SH = 2.0e5  # N/mm^6
VOL = DX * DX * 1.0


def _lattice(n=8):
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return DX * np.c_[i.ravel(), j.ravel()].astype(float)


def _force(term, u):
    f = np.zeros_like(u)
    term.add(0, type("S", (), {"u": u})(), f)
    return f


def test_an_intact_lattice_feels_nothing_until_compressed_past_ten_percent():
    """d = 0.9 |xi| for neighbours: under 9 % compression in x no pair is in reach; under
    11 % the rows' nearest neighbours repel (and only along x)."""
    x = _lattice()
    for strain, touching in ((-0.09, False), (-0.11, True), (0.05, False)):
        term = SelfContact(x, DX, C_SH, VOL)
        u = np.c_[strain * x[:, 0], np.zeros(len(x))]
        f = _force(term, u)
        assert (term.in_contact > 0) == touching
        if touching:
            assert np.abs(f[:, 1]).max() == 0.0 and np.abs(f[:, 0]).max() > 0.0
        else:
            assert np.abs(f).max() == 0.0


def test_two_loose_points_repel_by_the_short_range_law():
    """Two points that were far apart (d = 1.35 dx) and are brought to r: each is pushed
    away from the other by c_sh (1 - r/d) V, equal and opposite; nothing at r >= d."""
    x = np.array([[0.0, 0.0], [1.0, 0.3]])
    d = 1.35 * DX
    for r in (0.5 * d, 0.9 * d, 1.0 * d, 1.2 * d):
        term = SelfContact(x, DX, C_SH, VOL)
        e = np.array([0.6, 0.8])
        u = np.array([[0.0, 0.0], r * e - x[1]])  # point 1 moved to r e
        f = _force(term, u)
        expected = C_SH * max(0.0, 1.0 - r / d) * VOL
        assert f[1] @ e == pytest.approx(expected, rel=1e-12, abs=1e-12 * C_SH * VOL)
        assert np.allclose(f[0], -f[1], rtol=0, atol=1e-12 * C_SH * VOL)
        assert abs(f[1, 0] * e[1] - f[1, 1] * e[0]) < 1e-9 * C_SH * VOL  # along the line


def test_a_crushed_cloud_is_pushed_apart_with_no_net_force():
    """A lattice scrambled by +-0.4 dx: every pair in reach is found (against a brute-force
    search), the forces sum to zero (internal), and their work on a uniform dilation of the
    cloud is positive (a repulsion)."""
    rng = np.random.default_rng(3)
    x = _lattice(10)
    u = 0.4 * DX * rng.uniform(-1, 1, x.shape)
    term = SelfContact(x, DX, C_SH, VOL)
    f = _force(term, u)
    y = x + u
    xi = np.linalg.norm(x[:, None] - x[None], axis=2)
    r = np.linalg.norm(y[:, None] - y[None], axis=2)
    d = np.minimum(0.9 * xi, 1.35 * DX)
    brute = int(np.count_nonzero(np.triu(r < d, 1)))
    assert brute > 20 and term.in_contact == brute
    assert np.abs(f.sum(axis=0)).max() < 1e-9 * np.abs(f).max()
    assert np.sum(f * (y - y.mean(axis=0))) > 0.0


def test_the_forces_do_not_depend_on_when_the_pairs_were_searched():
    """Searched at u0 and used at u (a move within the skin), or searched at u: the same
    bits, up to moves near half the skin; a move past half the skin searches again."""
    rng = np.random.default_rng(5)
    x = _lattice(10)
    u0 = 0.3 * DX * rng.uniform(-1, 1, x.shape)
    u = u0 + 0.17 * DX * rng.uniform(-1, 1, x.shape)  # at most 0.24 dx: within half the skin (0.25 dx)
    a = SelfContact(x, DX, C_SH, VOL)
    _force(a, u0)
    fa = _force(a, u)
    assert a.rebuilds == 1 and a.in_contact > 0  # the list of u0 served at u
    b = SelfContact(x, DX, C_SH, VOL)
    fb = _force(b, u)
    assert np.array_equal(fa, fb)
    searches = a.rebuilds
    far = u.copy()
    far[0] += 0.3 * DX  # 0.3 dx > skin / 2 = 0.25 dx
    _force(a, far)
    assert a.rebuilds == searches + 1


def test_plies_do_not_touch_each_other():
    """A laminate's plies share their in-plane positions: the same point of two plies is
    at distance 0 in plane and must not interact; each ply's own crushed pairs do."""
    x1 = _lattice(6)
    x = np.vstack([x1, x1])
    term = SelfContact(x, DX, C_SH, VOL, n_plies=2)
    u = np.zeros_like(x)
    assert np.abs(_force(term, u)).max() == 0.0  # coinciding points of the two plies
    u[: len(x1), 0] = -0.15 * x1[:, 0]  # ply 0 crushed by 15 %, ply 1 not
    f = _force(term, u)
    assert np.abs(f[: len(x1)]).max() > 0.0 and np.abs(f[len(x1):]).max() == 0.0
