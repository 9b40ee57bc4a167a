"""Memory and time of a run, estimated from its config before anything is built.

Points are counted from the geometry (the grid, its fictitious layers, less the hole),
directed bonds exactly for a rectangle of points from the lattice family of the horizon
factor (``family``'s own rule: offsets with |v| < m + 1/2 and a partial volume > 0):
an offset (i, j) joins (a - |i|)(b - |j|) ordered pairs of an a x b block of points.

Peak memory (max RSS) = P(m) + C_BOND * bonds + C_POINT * points + the history (8 bytes
per step and column of the step budget, ``history_bytes``), where

* P(m) is the peak of the process before the body is built: Python, numpy, scipy and the
  compiled kernels (128 MB), or, with the calibrated bond constants, the stability probe
  of ``calibration.probe_stability`` (a shift-invert eigen-solve of a probe plate 8
  horizons square; it grows steeply with m: 232 MB at m = 3, 1.0 GB at m = 5);
* C_BOND and C_POINT are the bytes the build and the stencil layout keep per directed
  bond and per point (CSR family, bond constants, float32 stencil planes, solver state).

Where the constants come from (2-core AMD EPYC VM, Python 3.11, numpy 2.4, numba 0.68, one
numba thread; ``python bench/memory.py``, one fresh process per run, its VmHWM):
P(m) measured alone for m = 2..6 (``probe_stability`` after ``import perilam``), then
C_BOND, C_POINT fitted by least squares to the peaks of cutting n = 100, 200, 300 and
tension nx = 50, 100, 150 (m = 3) and cutting n = 150, 300 and tension nx = 50 (m = 4),
each run 20 steps, --no-plots --no-vtu.  docs/reliability.md lists the measurements.

Time per step = STEP_S + NS_PER_BOND * bonds / threads: a fixed ~1.5 ms of Python per
step (loading, contact, history) and the stencil kernels' ~4.5 ns per directed bond and
step on one thread of that machine (a fit to the same runs: 2.5 ms at 0.18 M bonds to
14 ms at 3.3 M); an estimate, stated as one.

The layout is the one ``InternalForce(layout="auto")`` takes for every config (both
scenarios build one square grid: "stencil"); the pairs and directed layouts are
developer choices (bench/) and are not calibrated here.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .body import layer_count
from .family import partial_volume

MB = 2**20
#: peak RSS before the body is built, MB, by horizon factor m (calibrated constants:
#: the stability probe); measured, interpolated log-linearly between, extrapolated beyond
PROBE_MB = {2.0: 192.3, 3.0: 232.3, 4.0: 458.4, 5.0: 1025.4, 6.0: 2568.2}
IMPORT_MB = 128.0  # study constants (no probe): Python + numpy + scipy + numba + perilam
C_BOND = 76.7  # bytes per directed bond (least-squares fit, see above)
C_POINT = 1433.0  # bytes per point, fictitious layers included (same fit)
NS_PER_BOND = 4.5  # ns per directed bond and step on one thread (stencil layout)
STEP_S = 1.5e-3  # s of fixed work per step
LAYOUT = "stencil"


class ResourceError(ValueError):
    """A run whose estimated peak memory exceeds what is available; the message starts
    with the grid field (``n:`` or ``nx:``)."""


@dataclass
class Estimate:
    points: int  # all points, fictitious layers included
    bonds: int  # directed bonds
    layout: str
    peak_bytes: float
    seconds_per_step: float  # at ``threads``
    threads: int
    base_bytes: float

    def header(self, available: float | None) -> str:
        avail = f" of {_size(available)} available" if available else ""
        return (f"perilam: estimate: {self.points:,} points, {self.bonds:,} bonds ({self.layout} layout); "
                f"peak memory about {_size(self.peak_bytes)}{avail}; about {_dur(self.seconds_per_step)} per step "
                f"on {self.threads} thread{'s' if self.threads != 1 else ''}")


def _size(b: float) -> str:
    return f"{b / 2**30:.1f} GB" if b >= 2**30 else f"{b / MB:.0f} MB"


def _dur(s: float) -> str:
    return f"{s:.3g} s" if s >= 1 else f"{s * 1e3:.3g} ms"


def lattice_offsets(horizon_factor: float) -> np.ndarray:
    """Integer offsets (k, 2) of the family of an interior point (``family.lattice_directions``)."""
    r = int(math.ceil(horizon_factor + 0.5))
    ii, jj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1))
    v = np.column_stack([ii.ravel(), jj.ravel()])
    L = np.hypot(v[:, 0], v[:, 1])
    keep = (L > 0) & (L < horizon_factor + 0.5) & (partial_volume(L, horizon_factor, 1.0) > 1e-12)
    return v[keep]


def block_bonds(a: int, b: int, offsets: np.ndarray) -> int:
    """Directed bonds of an a x b block of grid points with the lattice family ``offsets``."""
    ox, oy = np.abs(offsets[:, 0]), np.abs(offsets[:, 1])
    return int(np.sum(np.clip(a - ox, 0, None) * np.clip(b - oy, 0, None)))


def count(cfg) -> tuple[int, int]:
    """(points, directed bonds) of a config, from its geometry alone: a laminate has its
    ply's points and bonds once per ply, plus about one interlayer bond per in-ply bond and
    interface (counted as bonds: the same order of bytes)."""
    points, bonds = _count_ply(cfg)
    n = len(cfg.plies_deg)
    return n * points, n * bonds + (n - 1) * bonds


def _count_ply(cfg) -> tuple[int, int]:
    m = cfg.horizon_factor
    off = lattice_offsets(m)
    fam = len(off)
    if cfg.scenario == "tension":
        dx = cfg.width / cfg.nx
        L = layer_count(m * dx, dx)
        a, b = cfg.nx, cfg.ny + 2 * L  # grips: layers at the bottom and the top
        hole = int(round(math.pi * (0.5 * cfg.hole_diameter) ** 2 / dx**2))
        return a * b - hole, max(block_bonds(a, b, off) - hole * fam, 0)
    dx = cfg.width / cfg.n
    L = layer_count(m * dx, dx)
    n_y = int(round(cfg.height / dx))
    a, b = cfg.n + L, n_y + L  # fixture: layers at the left and the bottom
    return a * b, block_bonds(a, b, off)


def base_bytes(cfg) -> float:
    if cfg.bond_constants != "calibrated":
        return IMPORT_MB * MB
    m = float(cfg.horizon_factor)
    ks = sorted(PROBE_MB)
    if m <= ks[0]:
        mb = max(IMPORT_MB, PROBE_MB[ks[0]] * (m / ks[0]))
    else:
        lo = max(k for k in ks if k <= m) if m < ks[-1] else ks[-2]
        hi = ks[ks.index(lo) + 1]
        t = (m - lo) / (hi - lo)
        mb = math.exp((1 - t) * math.log(PROBE_MB[lo]) + t * math.log(PROBE_MB[hi]))
    return mb * MB


def threads() -> int:
    try:
        import numba

        return int(numba.get_num_threads())
    except Exception:
        return int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1))


def history_bytes(cfg) -> float:
    """The run's history: one float64 per step and column, allocated for the whole step
    budget (``observers.History``); 9 columns for a cut (2 more per ply of a laminate), 6
    for tension.  Negligible at the 20 steps of the fit, 37 MB for the default cut at
    n = 300 (508 500 steps)."""
    if cfg.scenario == "cutting":
        plies = len(cfg.plies_deg)
        columns = 9 + (2 * plies if plies > 1 else 0)
    else:
        columns = 6
    return 8.0 * columns * cfg.steps


def estimate(cfg, n_threads: int | None = None) -> Estimate:
    points, bonds = count(cfg)
    base = base_bytes(cfg)
    peak = base + C_BOND * bonds + C_POINT * points + history_bytes(cfg)
    t = n_threads or threads()
    return Estimate(points, bonds, LAYOUT, peak, STEP_S + NS_PER_BOND * 1e-9 * bonds / max(t, 1), t, base)


def available_bytes() -> float | None:
    """Memory a new run may use: MemAvailable, and the cgroup's limit less its use where lower."""
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    if avail is None:
        try:
            import psutil

            avail = float(psutil.virtual_memory().available)
        except Exception:
            return None
    try:
        lim = open("/sys/fs/cgroup/memory.max").read().strip()
        if lim != "max":
            cur = float(open("/sys/fs/cgroup/memory.current").read().strip())
            avail = min(avail, float(lim) - cur)
    except (OSError, ValueError):
        pass
    return avail


def check(cfg, force: bool = False, available: float | None = None, echo=print) -> Estimate:
    """Estimate, print the header line, and refuse (ResourceError) a run that does not fit
    unless ``force``."""
    est = estimate(cfg)
    avail = available_bytes() if available is None else available
    if avail is not None and est.peak_bytes > avail and not force:
        field = "nx" if cfg.scenario == "tension" else "n"
        n = getattr(cfg, field)
        room = avail - est.base_bytes
        # memory grows with the square of the grid size: the largest grid that fits
        fit = int(n * math.sqrt(room / (est.peak_bytes - est.base_bytes))) if room > 0 else 0
        hint = f"a coarser grid ({field} <= {fit}" + (", ny in proportion" if field == "nx" else "") + ")" if fit >= 4 else "a smaller horizon factor"
        raise ResourceError(
            f"{field}: this run needs an estimated {_size(est.peak_bytes)} of memory at its peak "
            f"({est.points:,} points, {est.bonds:,} bonds) but {_size(avail)} is available; "
            f"use {hint}, or --force to run anyway"
        )
    echo(est.header(avail))
    return est
