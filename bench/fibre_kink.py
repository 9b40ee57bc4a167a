"""What the fibre kink check (``--fibre-kink``, docs/model.md decision 19) costs beside the
bond forces of one step, on the default cut.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python bench/fibre_kink.py [--n 300] [--angle 90] [--reps 30]

Builds ``perilam cut --n N --fiber-angle T --fibre-kink`` and times (best of --reps, ms
per call, on the undeformed body) the kink check (``FibreKink.check``: the kink angle of
every vertex, nothing severed) and one evaluation of the bond forces (the layout's
``evaluate``, which every step runs). Prints one JSON line: both times, their ratio and
the number of kink vertices.
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import best_ms, emit, log, machine  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--angle", type=float, default=90.0)
    ap.add_argument("--reps", type=int, default=30)
    args = ap.parse_args(argv)

    from perilam import config, job

    cfg = config.parse({"scenario": "cutting", "n": args.n, "fiber_angle_deg": args.angle, "fibre_kink": True})
    sim = job.build(cfg)
    kink, layout = sim.internal.kink, sim.internal.impl
    u = np.zeros_like(sim.body.x)
    out = np.zeros_like(u)
    check_ms = best_ms(lambda: kink.check(u, layout), args.reps)
    bonds_ms = best_ms(lambda: layout.evaluate(u, out), args.reps)
    log(f"n = {args.n}, {args.angle:g} deg, {len(kink.vertex)} kink vertices: check {check_ms:.3f} ms, "
        f"bond forces ({layout.name}) {bonds_ms:.3f} ms per step")
    emit({"n": args.n, "fiber_angle_deg": args.angle, "kink_vertices": int(len(kink.vertex)), "kink_check_ms": check_ms,
          "bond_forces_ms": bonds_ms, "kink_to_bond_forces": check_ms / bonds_ms, "layout": layout.name,
          "threads": numba.get_num_threads(), **machine()})


if __name__ == "__main__":
    main()
