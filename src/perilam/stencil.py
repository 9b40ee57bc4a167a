"""The OSB laminate kernels on the square grid: every bond as a lattice offset.

On the body's square grid a bond k -> j is one of a few dozen grid offsets (ox, oy), the
same for every point: xi = (ox, oy) dx, |xi| and the direction are constants of the
offset.  Laid out on a padded rectangular grid of *slots* (row-major, dead slots where
the body has no point: holes, the cut-away corner, padding), the neighbour of slot k
along offset o is slot k + shift_o.  A kernel then runs, per grid row and per offset,
one loop over contiguous slots with no index array and no gather: the loop LLVM turns
into SIMD code.  Per-bond data are (offset, slot) planes: dilatation weight W, bond
stiffness K (float32, zero where the bond is broken or does not exist), failure class
and intact flag.

Only the half of the offsets with j after k in row-major order is stored: each undirected
bond is evaluated once and its contribution is added to k and to j (as the pair kernels of
``laminate``).  Rows are grouped in stripes at least one bond reach tall; a row's bonds
write to its own stripe and the next one, so stripes s = 0, 1, 2 (mod 3) run in three
phases, each phase's stripes in parallel: race-free, and every slot receives its
contributions in an order fixed by the layout, not by the thread count.  The step's
kernel, ``stencil_bond_force_kernel``, sweeps the stripes once for both passes, in an
order that gives the phases' bits (below).

The equations are those of ``laminate`` (docs/model.md "Dilatation and force density", "Force density",
"Failure"); the directed kernels there are the reference these are tested against.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .jit import FASTMATH  # no FMA contraction, no reassociation: the same bits compiled or cached


#: most distinct bond offsets a stencil layout accepts (a horizon of 8 dx has 100 half-offsets)
MAX_OFFSETS = 400


class StencilLayout:
    """Slots, offsets and stripes of a body on a square grid, or ``build`` returns None."""

    @classmethod
    def build(cls, x: np.ndarray, offsets: np.ndarray, neighbours: np.ndarray):
        n = len(x)
        if n < 2:
            return None
        ys = np.unique(np.round(x[:, 1], 9))
        xs = np.unique(np.round(x[:, 0], 9))
        if len(ys) < 2 or len(xs) < 2:
            return None
        dx = float(min(np.diff(ys).min(), np.diff(xs).min()))
        x0, y0 = x[:, 0].min(), x[:, 1].min()
        iy = np.rint((x[:, 1] - y0) / dx).astype(np.int64)
        dx = float((x[:, 1].max() - y0) / iy.max())  # refined over the whole height
        ix = np.rint((x[:, 0] - x0) / dx).astype(np.int64)
        iy = np.rint((x[:, 1] - y0) / dx).astype(np.int64)
        off_grid = max(np.abs(x[:, 0] - x0 - ix * dx).max(), np.abs(x[:, 1] - y0 - iy * dx).max())
        if off_grid > 1e-6 * dx:
            return None
        nx, ny = int(ix.max()) + 1, int(iy.max()) + 1
        if nx * ny > 4 * n:  # a near-duplicate coordinate gave a tiny spacing: not this body's grid
            return None
        lin = iy * nx + ix
        if np.any(np.diff(lin) <= 0):  # points must be in strict row-major order
            return None
        own = np.repeat(np.arange(n, dtype=np.int32), np.diff(offsets))
        up = neighbours > own
        k, j = own[up], neighbours[up]
        del own
        ix32, iy32 = ix.astype(np.int32), iy.astype(np.int32)
        ox, oy = ix32[j] - ix32[k], iy32[j] - iy32[k]
        del ix32, iy32
        reach = int(max(np.abs(ox).max(initial=0), oy.max(initial=0), 1))
        code = oy * (2 * reach + 1) + (ox + reach)
        del ox, oy, j
        uniq, inverse = np.unique(code, return_inverse=True)
        del code
        if len(uniq) > MAX_OFFSETS:
            return None
        self = cls()
        self.dx, self.nx, self.ny, self.reach = dx, nx, ny, reach
        self.ncol = nx + 2 * reach  # dead columns either side: no offset wraps onto a real point
        self.nrow = ny + reach  # dead rows on top take the writes of the last rows' bonds
        self.n_slots = self.ncol * self.nrow
        uy, ux = np.divmod(uniq, 2 * reach + 1)
        ux = ux - reach
        self.shift = (uy * self.ncol + ux).astype(np.int64)
        self.rise = uy.astype(np.int64)  # rows from k up to j
        self.e0 = (ux * dx).astype(np.float64)
        self.e1 = (uy * dx).astype(np.float64)
        self.L0 = np.hypot(self.e0, self.e1)
        self.n_offsets = len(uniq)
        self.slot = (iy * self.ncol + ix + reach).astype(np.int64)  # slot of each point
        self.point = np.full(self.n_slots, -1, dtype=np.int32)  # point of each slot
        self.point[self.slot] = np.arange(n, dtype=np.int32)
        self.up_idx = np.flatnonzero(up)  # directed bonds k -> j with j > k
        flat = inverse.astype(np.int64)  # (offset, slot of k) of every pair, flattened
        del inverse
        flat *= self.n_slots
        flat += self.slot[k]
        self.flat = flat
        stripes = (ny + reach - 1) // reach
        self.n_stripes = stripes
        self.phase_stripes = np.concatenate([np.arange(p, stripes, 3, dtype=np.int64) for p in range(3)])
        self.phase_ptr = np.array([0] + [len(range(p, stripes, 3)) for p in range(3)], dtype=np.int64).cumsum()
        return self

    def planes(self, values: np.ndarray, dtype, fill=0) -> np.ndarray:
        """(n_offsets, n_slots) plane of per-pair values (up_idx order), ``fill`` elsewhere."""
        out = np.full(self.n_offsets * self.n_slots, fill, dtype=dtype)
        out[self.flat] = values
        return out.reshape(self.n_offsets, self.n_slots)


def failure_bounds(layout: StencilLayout, fail_class: np.ndarray, s_t: np.ndarray, s_c: np.ndarray):
    """Per offset, the stretch interval (-min s_c, min s_t) over the failure classes its
    bonds have (``fail_class`` in up_idx order): inside it no bond of the offset breaks.
    An offset's bonds share one kind, so a fibre offset is bounded by the fibre's critical
    stretch, not the matrix's (the scalar check would otherwise run on every loaded fibre
    row)."""
    lo = np.full(layout.n_offsets, -np.inf)
    hi = np.full(layout.n_offsets, np.inf)
    off = layout.flat // layout.n_slots
    for c in np.unique(fail_class):
        has = np.unique(off[fail_class == c])
        hi[has] = np.minimum(hi[has], s_t[c])
        lo[has] = np.maximum(lo[has], -s_c[c])
    return lo, hi


@njit(parallel=True, cache=True)
def scatter_displacement(u, slot, U0, U1):
    """Displacements of the points into the slot grid (dead slots stay 0)."""
    for i in prange(len(slot)):
        U0[slot[i]] = u[i, 0]
        U1[slot[i]] = u[i, 1]


@njit(parallel=True, cache=True)
def gather_force(F0, F1, slot, force):
    for i in prange(len(slot)):
        force[i, 0] = F0[slot[i]]
        force[i, 1] = F1[slot[i]]


# The stripe kernels repeat their per-row, per-offset set-up (offset constants, the four
# displacement views) and the bond geometry on purpose, as the pair kernels of
# ``laminate`` do: each loop body stays one flat block that LLVM vectorises, and the
# geometry helper tried there was slower (docs/performance.md, "Kernel variants").  The
# dilatation loop keeps its ``near`` count even where no bond may break: it decides how
# LLVM vectorises the loop, and so the bits of theta.
#
# Two drivers run the same stripe kernels.  ``stencil_dilatation_kernel`` and
# ``stencil_force_kernel`` are two passes over all stripes in the three phases (the
# reference).  ``stencil_bond_force_kernel`` runs both passes in one sweep (a wavefront:
# a stripe's force follows its dilatation one or two stripes later, while its planes are still
# in cache) and gives the same bits: every slot receives the contributions of its own
# stripe and of the stripe below it, and the sweep keeps their order (docs/performance.md,
# "One sweep").


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _dilatation_stripe(st, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure,
                       ncol, nx, ny, reach, point, n_broken, TH, tmp):
    """The unscaled dilatation sums sum_j G^d s_kj Lambda_kj w_kj (docs/model.md "Dilatation and force density")
    of the bonds owned by the rows of stripe ``st``, added to k and to j, with
    s = (|y| - |xi|)/|xi| and Lambda = (y . xi)/(|y| |xi|); every intact bond past its
    critical stretch (docs/model.md "Failure": s > s_t or s < -s_c of its class) is broken
    first (W = K = 0), as the directed reference kernel does.  No bond of offset o breaks
    inside (bound_lo[o], bound_hi[o]) (``failure_bounds``): one vectorised count per row
    and offset, and the per-class check only where it is not zero."""
    tiny = 1e-300
    for r in range(st * reach, min(st * reach + reach, ny)):
        base = r * ncol + reach
        for o in range(len(shift)):
            sh = shift[o]
            e0 = E0[o]
            e1 = E1[o]
            l0 = L0[o]
            il0 = 1.0 / l0
            s_lo = bound_lo[o]
            s_hi = bound_hi[o]
            near = 0  # bonds past the quick bound: a count vectorises, min/max do not
            u0k = U0[base:base + nx]
            u0j = U0[base + sh:base + sh + nx]
            u1k = U1[base:base + nx]
            u1j = U1[base + sh:base + sh + nx]
            w = W[o, base:base + nx]
            for c in range(nx):  # contiguous slots, no index array: SIMD
                y0 = e0 + (u0j[c] - u0k[c])
                y1 = e1 + (u1j[c] - u1k[c])
                L = np.sqrt(y0 * y0 + y1 * y1) + tiny
                s = (L - l0) * il0
                near += (s > s_hi) | (s < s_lo)
                tmp[c] = w[c] * s * (y0 * e0 + y1 * e1) * il0 / L
            if check_failure and near > 0:
                for c in range(nx):
                    k = base + c
                    if I[o, k] == 0:
                        continue
                    y0 = e0 + (U0[k + sh] - U0[k])
                    y1 = e1 + (U1[k + sh] - U1[k])
                    s = (np.sqrt(y0 * y0 + y1 * y1) + tiny - l0) * il0
                    fc = FC[o, k]
                    if s > s_t[fc] or s < -s_c[fc]:
                        I[o, k] = 0
                        W[o, k] = 0.0
                        K[o, k] = 0.0
                        tmp[c] = 0.0
                        n_broken[point[k]] += 1
                        n_broken[point[k + sh]] += 1
            tk = TH[base:base + nx]
            for c in range(nx):
                tk[c] += tmp[c]
            tj = TH[base + sh:base + sh + nx]
            for c in range(nx):
                tj[c] += tmp[c]


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _force_stripe(st, U0, U1, W, K, TH, shift, E0, E1, L0, A, ncol, nx, ny, reach, F0, F1, g0, g1):
    """Internal force density, N/mm^3 (docs/model.md "Dilatation and force density", "Equation of motion"),
    of the bonds owned by the rows of stripe ``st``:
    f_kj = [A G^d Lambda/|xi| (theta_k + theta_j) + 2 delta G^b (b_kj + b_jk) s] w y/|y|
    with A = 2 delta a d; K holds the bond term times w.  Added to k, subtracted from j."""
    tiny = 1e-300
    for r in range(st * reach, min(st * reach + reach, ny)):
        base = r * ncol + reach
        for o in range(len(shift)):
            sh = shift[o]
            e0 = E0[o]
            e1 = E1[o]
            l0 = L0[o]
            il0 = 1.0 / l0
            a = A * il0 * il0
            u0k = U0[base:base + nx]
            u0j = U0[base + sh:base + sh + nx]
            u1k = U1[base:base + nx]
            u1j = U1[base + sh:base + sh + nx]
            tk = TH[base:base + nx]
            tj = TH[base + sh:base + sh + nx]
            w = W[o, base:base + nx]
            kb = K[o, base:base + nx]
            for c in range(nx):  # contiguous slots, no index array: SIMD
                y0 = e0 + (u0j[c] - u0k[c])
                y1 = e1 + (u1j[c] - u1k[c])
                L = np.sqrt(y0 * y0 + y1 * y1) + tiny
                iL = 1.0 / L
                s = (L - l0) * il0
                t = (a * w[c] * (y0 * e0 + y1 * e1) * iL * (tk[c] + tj[c]) + kb[c] * s) * iL
                g0[c] = t * y0
                g1[c] = t * y1
            f0k = F0[base:base + nx]
            f1k = F1[base:base + nx]
            for c in range(nx):
                f0k[c] += g0[c]
                f1k[c] += g1[c]
            f0j = F0[base + sh:base + sh + nx]
            f1j = F1[base + sh:base + sh + nx]
            for c in range(nx):
                f0j[c] -= g0[c]
                f1j[c] -= g1[c]


@njit(fastmath=FASTMATH, cache=True)
def _scale_stripe(st, TH, dd, reach, ncol, n_stripes):
    """theta = d delta x (the stripe's sums), once they are complete; the last stripe takes
    the dead rows above it too."""
    stop = len(TH) if st == n_stripes - 1 else (st + 1) * reach * ncol
    for i in range(st * reach * ncol, stop):
        TH[i] *= dd


@njit(parallel=True, fastmath=FASTMATH, error_model="numpy", cache=True)
def stencil_dilatation_kernel(U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure, dd,
                              ncol, nx, ny, reach, phase_ptr, phase_stripes, point, n_broken, TH, scratch):
    """theta_k = d delta sum_j G^d s_kj Lambda_kj w_kj (docs/model.md "Dilatation and force density") over all
    stripes, in the three phases (``_dilatation_stripe``)."""
    TH[:] = 0.0
    for p in range(3):
        for q in prange(phase_ptr[p + 1] - phase_ptr[p]):
            st = phase_stripes[phase_ptr[p] + q]
            _dilatation_stripe(st, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure,
                               ncol, nx, ny, reach, point, n_broken, TH, scratch[st, 0])
    for i in prange(len(TH)):
        TH[i] *= dd


@njit(parallel=True, fastmath=FASTMATH, error_model="numpy", cache=True)
def stencil_force_kernel(U0, U1, W, K, TH, shift, E0, E1, L0, A, ncol, nx, ny, reach, phase_ptr, phase_stripes, F0, F1, scratch):
    """Internal force density over all stripes, in the three phases (``_force_stripe``)."""
    F0[:] = 0.0
    F1[:] = 0.0
    for p in range(3):
        for q in prange(phase_ptr[p + 1] - phase_ptr[p]):
            st = phase_stripes[phase_ptr[p] + q]
            _force_stripe(st, U0, U1, W, K, TH, shift, E0, E1, L0, A, ncol, nx, ny, reach, F0, F1, scratch[st, 0], scratch[st, 1])


#: fewest stripes in a block of ``stencil_bond_force_kernel`` (a seam's work spans stripes
#: m - 1 .. m + 4, and two seams must not touch the same stripe)
MIN_BLOCK_STRIPES = 9


def sweep_blocks(n_stripes: int, n_threads: int) -> np.ndarray:
    """First stripe of each block of ``stencil_bond_force_kernel``: up to one block per
    thread, at least MIN_BLOCK_STRIPES each, each block after the first starting at a seam
    stripe m = 2 (mod 3).  Any choice gives the same bits; this one gives the threads equal
    work.  In stripe passes (one dilatation or one force of a stripe) the first block of
    L stripes does 2 L - 1 (it leaves the force of its last stripe to the seam), a middle
    one 2 L - 6 (the seam's dilatation and four forces, and its last force) and the last
    one 2 L - 5: equal when the middle blocks are 2.5 stripes and the last 2 stripes
    longer than the first."""
    def first_length(k):
        return (n_stripes - 2.0 - 2.5 * max(k - 2, 0)) / k

    n_blocks = max(1, int(n_threads))
    while n_blocks > 1 and first_length(n_blocks) < MIN_BLOCK_STRIPES + 1:  # a seam moves by up to a stripe
        n_blocks -= 1
    first = first_length(n_blocks)
    starts = [0]
    for b in range(1, n_blocks):
        t = int(round(first + (b - 1) * (first + 2.5)))
        m = t - 1 + (2 - (t - 1)) % 3  # the seam stripe (= 2 mod 3) among t - 1, t, t + 1
        if m - starts[-1] >= MIN_BLOCK_STRIPES and n_stripes - m >= MIN_BLOCK_STRIPES:
            starts.append(m)
    return np.array(starts, dtype=np.int64)


@njit(cache=True)
def _sweep_order(i, n_stripes):
    """The stripe at position i of the sweep: 0, 1, 3, 2, 4, 6, 5, 7, 9, 8, ...  A stripe
    m = 0 (mod 3) goes before m - 1, any other after it, as in the three phases."""
    if i % 3 == 2 and i + 1 < n_stripes:
        return i + 1
    if i % 3 == 0 and i >= 3:
        return i - 1
    return i


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _sweep_block(lo, hi, n_stripes, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure, dd, A,
                 ncol, nx, ny, reach, point, n_broken, TH, F0, F1, scratch, done):
    """Stripes lo .. hi - 1 in one sweep: the dilatation of a stripe, the scaling of every
    theta its stripe and the one below complete, then every force whose theta (own stripe
    and the one above) is scaled.  A block starting at a seam (lo > 0) leaves the seam's
    dilatation and the forces of lo .. lo + 3 to ``_sweep_seam``; a block ending at one
    leaves the force of hi - 1."""
    seam_lo = lo > 0
    d_from = lo + 1 if seam_lo else lo
    f_from = lo + 4 if seam_lo else lo
    f_to = hi - 1 if hi < n_stripes else hi
    sc = lo + 2 if seam_lo else lo  # next stripe to scale
    fp = lo  # next sweep position of a force
    for i in range(lo, hi):
        st = _sweep_order(i, n_stripes)
        if st >= d_from:
            _dilatation_stripe(st, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure,
                               ncol, nx, ny, reach, point, n_broken, TH, scratch[st, 0])
            done[st] = 1
        while sc < hi and done[sc] == 1 and (sc == 0 or done[sc - 1] == 1):
            _scale_stripe(sc, TH, dd, reach, ncol, n_stripes)
            sc += 1
        while fp < hi:
            sf = _sweep_order(fp, n_stripes)
            if sf < f_from or sf >= f_to:
                fp += 1
                continue
            if sf >= sc or (sf + 1 >= sc and sf + 1 < n_stripes):
                break
            _force_stripe(sf, U0, U1, W, K, TH, shift, E0, E1, L0, A, ncol, nx, ny, reach, F0, F1, scratch[sf, 0], scratch[sf, 1])
            fp += 1


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _sweep_seam(m, n_stripes, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure, dd, A,
                ncol, nx, ny, reach, point, n_broken, TH, F0, F1, scratch):
    """What the blocks left at seam m = 2 (mod 3): its dilatation (after m - 1's and m + 1's,
    as in the phases), the scaling of m and m + 1, and the forces of m - 1, m + 1, m, m + 2,
    m + 3, in an order that keeps each slot's (m + 4 went before m + 3, m - 2 before m - 1)."""
    _dilatation_stripe(m, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure,
                       ncol, nx, ny, reach, point, n_broken, TH, scratch[m, 0])
    _scale_stripe(m, TH, dd, reach, ncol, n_stripes)
    _scale_stripe(m + 1, TH, dd, reach, ncol, n_stripes)
    for sf in (m - 1, m + 1, m, m + 2, m + 3):
        _force_stripe(sf, U0, U1, W, K, TH, shift, E0, E1, L0, A, ncol, nx, ny, reach, F0, F1, scratch[sf, 0], scratch[sf, 1])


@njit(parallel=True, fastmath=FASTMATH, error_model="numpy", cache=True)
def stencil_bond_force_kernel(U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi, check_failure, dd, A,
                              ncol, nx, ny, reach, n_stripes, blocks, point, n_broken, TH, F0, F1, scratch, done):
    """Dilatation and internal force density (``_dilatation_stripe``, ``_force_stripe``) in one
    sweep per block of stripes (``sweep_blocks``), the blocks in parallel, then their seams
    in parallel: the bits of ``stencil_dilatation_kernel`` followed by
    ``stencil_force_kernel``, for any blocks."""
    TH[:] = 0.0
    F0[:] = 0.0
    F1[:] = 0.0
    done[:] = 0
    nb = len(blocks)
    for b in prange(nb):
        hi = blocks[b + 1] if b + 1 < nb else n_stripes
        _sweep_block(blocks[b], hi, n_stripes, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi,
                     check_failure, dd, A, ncol, nx, ny, reach, point, n_broken, TH, F0, F1, scratch, done)
    for b in prange(nb - 1):
        _sweep_seam(blocks[b + 1], n_stripes, U0, U1, W, K, FC, I, shift, E0, E1, L0, s_t, s_c, bound_lo, bound_hi,
                    check_failure, dd, A, ncol, nx, ny, reach, point, n_broken, TH, F0, F1, scratch)


#: slots per block of a row in ``stencil_select_kernel``: short enough that a crack's rows
#: do not keep the whole width active, long enough for a vectorised loop
SELECT_SEGMENT = 64


#: absolute slack on a stretch in the skip test of ``stencil_select_kernel``: far above
#: the rounding of a computed stretch (about 1e-16), far below any elastic margin (1e-3)
SELECT_SLACK = 1e-9


@njit(parallel=True, fastmath=FASTMATH, error_model="numpy", cache=True)
def select_tiles(U0, U1, U0r, U1r, ncol, nrow, nx, reach, seg, T):
    """T[r, b] = max over the slots of row r, columns b seg .. b seg + m + 2 reach (the
    block's own slots and every neighbour an offset reaches from them) of
    |U0 - U0r| + |U1 - U1r|: a bound on how far any of those points moved since the
    reference displacements U0r, U1r (the skip test of ``stencil_select_kernel``)."""
    n_seg = T.shape[1]
    for r in prange(nrow):
        base = r * ncol
        for b in range(n_seg):
            lo = base + b * seg
            hi = base + min(b * seg + seg, nx) + 2 * reach
            t = 0.0
            for k in range(lo, hi):
                d = abs(U0[k] - U0r[k]) + abs(U1[k] - U1r[k])
                if d > t:
                    t = d
            T[r, b] = t


@njit(parallel=True, fastmath=FASTMATH, error_model="numpy", cache=True)
def stencil_select_kernel(U0, U1, shift, rise, E0, E1, L0, ncol, nx, ny, reach, seg, lo, hi, damaged, S, active,
                          T, M, full, slack):
    """The bonds an unfused failure law must see this step, by block of ``seg`` slots of
    one row and one offset: a block is active (active[o, r, b] = 1, the stretch
    s = (|y| - |xi|)/|xi| of its bonds written to S, docs/model.md "Discretisation") where
    a bond's stretch leaves the offset's elastic interval [lo[o], hi[o]]
    (``FailureLaw.elastic_stretch`` through ``failure_bounds``) or where the block already
    holds a damaged bond (damaged[o, r, b], kept by ``apply_damage_blocks``); elsewhere the
    law would change nothing and S is not written.  The test is one vectorised count per
    block, as in the dilatation kernel.

    A block is not evaluated at all where it provably stays inside its interval: |y| is
    1-Lipschitz, so a bond's stretch moves by at most (|du_k| + |du_j|) / |xi| between two
    displacement fields.  With T (``select_tiles``: how far the block's points moved since
    the reference field) and M[o, r, b] (the block's margin to its interval when it was
    last evaluated, less its own T then over |xi|; the margin is counted at four levels,
    so it is taken up to a factor of 2 low, and as 0 below 1/8 of an unstretched bond's),
    the block is inside its interval while (T[r, b] + T[r + rise_o, b]) / |xi| <
    M[o, r, b]; it is then inactive, which is what evaluating it would give.  ``full``:
    evaluate every block (the reference field was just reset, T = 0).  Returns the
    number of undamaged blocks evaluated."""
    tiny = 1e-300
    n_off = len(shift)
    n_seg = active.shape[2]
    evaluated = 0
    for r in prange(ny):
        base = r * ncol + reach
        for o in range(n_off):
            sh = shift[o]
            e0 = E0[o]
            e1 = E1[o]
            l0 = L0[o]
            il0 = 1.0 / l0
            s_lo = lo[o]
            s_hi = hi[o]
            # margin levels: d = the margin of an unstretched bond (lo < 0 < hi, finite:
            # StencilBonds clips them, FASTMATH assumes no Inf), in fractions 3/4 .. 1/8
            d = min(s_hi, -s_lo)
            h1, g1 = s_hi - 0.75 * d, s_lo + 0.75 * d
            h2, g2 = s_hi - 0.5 * d, s_lo + 0.5 * d
            h3, g3 = s_hi - 0.25 * d, s_lo + 0.25 * d
            h4, g4 = s_hi - 0.125 * d, s_lo + 0.125 * d
            rj = r + rise[o]
            for b in range(n_seg):
                moved = (T[r, b] + T[rj, b]) * il0
                undamaged = damaged[o, r, b] == 0
                if undamaged and not full and moved < M[o, r, b]:
                    active[o, r, b] = 0
                    continue
                k0 = base + b * seg
                m = min(seg, nx - b * seg)
                u0k = U0[k0:k0 + m]
                u0j = U0[k0 + sh:k0 + sh + m]
                u1k = U1[k0:k0 + m]
                u1j = U1[k0 + sh:k0 + sh + m]
                near = 0
                n1 = 0
                n2 = 0
                n3 = 0
                n4 = 0
                for c in range(m):  # contiguous slots, no index array: SIMD (counts, no min)
                    y0 = e0 + (u0j[c] - u0k[c])
                    y1 = e1 + (u1j[c] - u1k[c])
                    s = (np.sqrt(y0 * y0 + y1 * y1) + tiny - l0) * il0
                    near += (s > s_hi) | (s < s_lo)
                    n1 += (s > h1) | (s < g1)
                    n2 += (s > h2) | (s < g2)
                    n3 += (s > h3) | (s < g3)
                    n4 += (s > h4) | (s < g4)
                # the margin, to a factor of 2: the widest of d/8, d/4, d/2, 3d/4 that no
                # bond of the block comes nearer to a bound
                if n4 > 0:
                    margin = 0.0
                elif n3 > 0:
                    margin = 0.125 * d
                elif n2 > 0:
                    margin = 0.25 * d
                elif n1 > 0:
                    margin = 0.5 * d
                else:
                    margin = 0.75 * d
                M[o, r, b] = margin - moved - slack
                evaluated += undamaged
                if near == 0 and undamaged:
                    active[o, r, b] = 0
                    continue
                active[o, r, b] = 1
                out = S[o, k0:k0 + m]
                for c in range(m):
                    y0 = e0 + (u0j[c] - u0k[c])
                    y1 = e1 + (u1j[c] - u1k[c])
                    out[c] = (np.sqrt(y0 * y0 + y1 * y1) + tiny - l0) * il0
    return evaluated


@njit(cache=True)
def active_blocks(active, n_slots, ncol, reach, nx, seg, blocks):
    """The active blocks of ``stencil_select_kernel`` as (start, stop, id) ranges of the
    flattened (offset, slot) planes, id the block's flat index in ``active``; returns
    their count."""
    n_off, ny, n_seg = active.shape
    m = 0
    for o in range(n_off):
        for r in range(ny):
            for b in range(n_seg):
                if active[o, r, b]:
                    start = o * n_slots + r * ncol + reach + b * seg
                    blocks[m, 0] = start
                    blocks[m, 1] = start + min(seg, nx - b * seg)
                    blocks[m, 2] = (o * ny + r) * n_seg + b
                    m += 1
    return m
