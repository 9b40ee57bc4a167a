"""Regenerate the stiffness-error table and plot of docs/anisotropy.md.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python docs/anisotropy_table.py [--oht]

Prints a markdown table of the largest interior stiffness error (diagnostics.stiffness_report,
normalisation in its docstring) for 0..180 deg in 15 deg steps, horizons 3dx and 4dx, study
vs calibrated, and writes docs/anisotropy/stiffness_errors.png.  With --oht it also prints
the open-hole tension tables (PD vs FEM, one per grid) from the measurements in
docs/anisotropy/oht_nx*.jsonl, which docs/anisotropy/oht_grid.py writes (one run per grid:
``docs/anisotropy/oht_grid.py 60 --tol 1e-6 --out docs/anisotropy``; 18 runs, about 2 min
at nx = 60, 5 min at nx = 90 on one core).
"""
import json
import sys
from pathlib import Path

import numpy as np

from perilam.diagnostics import stiffness_report

HERE = Path(__file__).parent
angles = list(range(0, 181, 15))
rows = {}
for m in (3.0, 4.0):
    for bc in ("study", "calibrated"):
        rows[(m, bc)] = [stiffness_report(t, m, 5.0, bc, stability=False)["max_error"] for t in angles]
print("| angle (deg) | study 3dx | calibrated 3dx | study 4dx | calibrated 4dx |")
print("|---|---|---|---|---|")
for i, t in enumerate(angles):
    print(f"| {t} | " + " | ".join(f"{100 * rows[k][i]:.2f} %" for k in ((3.0, "study"), (3.0, "calibrated"), (4.0, "study"), (4.0, "calibrated"))) + " |")
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(6, 3.5))
for (m, bc), v in rows.items():
    ax.plot(angles, 100 * np.array(v), "o-" if bc == "study" else "s--", label=f"{bc}, delta = {m:g} dx")
ax.set_xlabel("fibre angle (deg, tension frame)")
ax.set_ylabel("largest stiffness error (%)")
ax.set_xticks(angles[::2])
ax.legend()
fig.tight_layout()
(HERE / "anisotropy").mkdir(exist_ok=True)
fig.savefig(HERE / "anisotropy" / "stiffness_errors.png", dpi=120)
if "--oht" in sys.argv:
    for f in sorted((HERE / "anisotropy").glob("oht_nx*.jsonl"), key=lambda p: int(p.stem[6:])):
        recs = {(r["angle"], r["bc"]): r for r in map(json.loads, f.read_text().splitlines())}
        nx = int(f.stem[6:])
        print(f"\nnx = {nx} (dx = {50 / nx:.3g} mm, delta = {150 / nx:.3g} mm)\n")
        print("| angle | study u_y | cal u_y | study u_x | cal u_x | study R | cal R | ADR steps (study / cal) |")
        print("|---|---|---|---|---|---|---|---|")
        for t in sorted({k[0] for k in recs}):
            s_, c_ = recs.get((t, "study")), recs.get((t, "calibrated"))
            cell = lambda d, k: "-" if d is None else (f"{100 * d[k]:+.2f} %" if k == "reaction" else f"{100 * d[k]:.2f} %")  # noqa: E731
            steps = " / ".join("-" if d is None else str(d["steps"]) for d in (s_, c_))
            print(f"| {t:g} | " + " | ".join(cell(d, k) for k in ("uy", "ux", "reaction") for d in (s_, c_)) + f" | {steps} |")
