"""The stencil's two drivers against each other, in one process: the two phased passes
(``stencil_dilatation_kernel`` then ``stencil_force_kernel``, the reference) and the one
sweep the step runs (``stencil_bond_force_kernel``), on the same planes and displacements.

    python bench/stencil_sweep.py                      # 0 deg ply, isotropic plate, [0/45/-45/90]s
    NUMBA_NUM_THREADS=1 python bench/stencil_sweep.py --cases laminate

Plates of bench/laminate.py (open hole, 150 x 300, elastic) and bench/vs_lammps.py
(isotropic, plain); random displacements of 1e-4 mm.  The drivers alternate in
``--rounds`` rounds of ``--calls`` calls each, so a slow spell of a shared machine hits
both; per case best and median ms of one evaluation, and whether the two gave the same
bits (they must: docs/performance.md, item 12).  Prints one JSON line.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, machine  # noqa: E402


def _build(case: str, nx: int):
    from perilam import job
    from perilam.config import TensionConfig, material_config
    from perilam.material import Isotropic

    if case == "isotropic":
        cfg = TensionConfig(material=material_config(Isotropic(E=70000.0, nu=0.25)), hole_diameter=0.0, nx=nx, ny=2 * nx, steps=10,
                            failure=False, output={"progress": False})
    else:
        ply = {"fiber_angle_deg": 0.0} if case == "ply" else {"layup": "0/45/-45/90s"}
        cfg = TensionConfig(nx=nx, ny=2 * nx, steps=10, failure=False, output={"progress": False}, **ply)
    return job.build(cfg)


def compare(case: str, nx: int, rounds: int, calls: int) -> dict:
    import numba
    import numpy as np

    from perilam.stencil import stencil_bond_force_kernel, stencil_dilatation_kernel, stencil_force_kernel, sweep_blocks

    sim = _build(case, nx)
    it = sim.internal.impl
    if it.name != "stencil":
        raise SystemExit(f"{case}: the {it.name} layout runs, not the stencil")
    g, s = it.grid, it.s
    rng = np.random.default_rng(0)
    it.U0[:] = 1e-4 * rng.standard_normal(g.n_slots)
    it.U1[:] = 1e-4 * rng.standard_normal(g.n_slots)
    blocks = sweep_blocks(g.n_stripes, numba.get_num_threads())
    common = (it.U0, it.U1, it.W, it.K, it.FC, it.I, g.shift, g.e0, g.e1, g.L0, s.s_tension, s.s_compression, it.bound_lo, it.bound_hi, False)

    def phased():
        stencil_dilatation_kernel(*common, s.dd, g.ncol, g.nx, g.ny, g.reach, g.phase_ptr, g.phase_stripes, g.point, it.n_broken, it.TH,
                                  it.scratch)
        stencil_force_kernel(it.U0, it.U1, it.W, it.K, it.TH, g.shift, g.e0, g.e1, g.L0, s.A, g.ncol, g.nx, g.ny, g.reach, g.phase_ptr,
                             g.phase_stripes, it.F0, it.F1, it.scratch)

    def sweep():
        stencil_bond_force_kernel(*common, s.dd, s.A, g.ncol, g.nx, g.ny, g.reach, g.n_stripes, blocks, g.point, it.n_broken, it.TH, it.F0,
                                  it.F1, it.scratch, it.done)

    def result(fn):
        fn()
        return it.TH.copy(), it.F0.copy(), it.F1.copy()

    same = all(np.array_equal(a, b) for a, b in zip(result(phased), result(sweep)))  # also the JIT warm-up
    ts = {"two_passes": [], "one_sweep": []}
    for _ in range(rounds):
        for name, fn in (("two_passes", phased), ("one_sweep", sweep)):
            for _ in range(calls):
                t0 = time.perf_counter()
                fn()
                ts[name].append(time.perf_counter() - t0)
    out = {"n_stripes": int(g.n_stripes), "blocks": blocks.tolist(), "same_bits": bool(same)}
    for name, v in ts.items():
        out[name] = {"best_ms": round(1e3 * min(v), 3), "median_ms": round(1e3 * float(np.median(v)), 3)}
    log(f"  {case}: {out}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--nx", type=int, default=150)
    ap.add_argument("--cases", default="ply,isotropic,laminate", help="comma list of ply, isotropic, laminate")
    ap.add_argument("--rounds", type=int, default=12)
    ap.add_argument("--calls", type=int, default=15)
    a = ap.parse_args()
    figures = {"nx": a.nx, "ny": 2 * a.nx, "rounds": a.rounds, "calls": a.calls}
    for case in a.cases.split(","):
        figures[case] = compare(case.strip(), a.nx, a.rounds, a.calls)
    figures["machine"] = machine()
    emit(figures)


if __name__ == "__main__":
    main()
