"""Where the open-hole error sits: share of the squared L2 error of u_x and u_y per zone.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python docs/anisotropy/oht_where.py [DIR]

Reads the fields written by ``docs/anisotropy/oht_grid.py NX --fields --out DIR`` (DIR,
default /tmp/oht).  Zones
(first match wins), delta = 5 mm at nx = 30, 3 dx in general: "grip" (within one horizon of
y = 0 or y = L), "hole" (within one horizon of the hole surface), "edge" (within one horizon
of x = 0 or x = W), "bulk" (the rest).  Prints, per case, the share of
sum (u_pd - u_fem)^2 in each zone and the zone's share of the points.
"""
import re
import sys
from pathlib import Path

import numpy as np

W, L, D = 50.0, 100.0, 10.0
d = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/oht")


def zones(x, dx):
    delta = 3.0 * dx
    r = np.hypot(x[:, 0] - W / 2, x[:, 1] - L / 2)
    z = np.full(len(x), "bulk", dtype=object)
    edge = (x[:, 0] < delta) | (x[:, 0] > W - delta)
    hole = r < D / 2 + delta
    grip = (x[:, 1] < delta) | (x[:, 1] > L - delta)
    z[edge] = "edge"
    z[hole] = "hole"
    z[grip] = "grip"
    return z


names = ("grip", "hole", "edge", "bulk")
print(f"{'nx':>3s} {'bc':10s} {'angle':>5s} | {'u_x error share: ' + ' '.join(f'{n:>5s}' for n in names):s} | "
      f"u_y error share: {' '.join(f'{n:>5s}' for n in names)} | point share: {' '.join(f'{n:>5s}' for n in names)}")
files = sorted(d.glob("oht_nx*_*.npz"), key=lambda p: (int(re.search(r"nx(\d+)", p.name).group(1)), p.name.split("_")[2],
                                                         float(p.stem.split("_")[-1])))
for f in files:
    nx, bc, t = re.match(r"oht_nx(\d+)_(\w+?)_([\d.]+)\.npz", f.name).groups()
    z = np.load(f, allow_pickle=True)
    x, u, uf, dx = z["x"], z["u"], z["uf"], float(z["dx"])
    zz = zones(x, dx)
    e2 = (u - uf) ** 2
    sx = [e2[zz == n, 0].sum() / e2[:, 0].sum() for n in names]
    sy = [e2[zz == n, 1].sum() / e2[:, 1].sum() for n in names]
    sp = [np.mean(zz == n) for n in names]
    print(f"{nx:>3s} {bc:10s} {t:>5s} | {'':17s}{' '.join(f'{100 * v:5.1f}' for v in sx)} | {'':17s}"
          f"{' '.join(f'{100 * v:5.1f}' for v in sy)} | {'':13s}{' '.join(f'{100 * v:5.1f}' for v in sp)}")
