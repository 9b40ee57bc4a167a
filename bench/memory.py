"""Peak memory (max RSS) and time per step of short CLI runs, each in its own process:
the measurements behind the constants of ``perilam.resources`` (docs/reliability.md).

    python bench/memory.py                      # cutting n = 100, 200, 300; tension nx = 50, 100, 150
    python bench/memory.py --cut 100 --tension  # a subset

Prints one JSON line per run: scenario, grid, points, bonds, layout, measured peak (MB,
VmHWM of the child: its own peak RSS; ru_maxrss would carry the parent's over fork),
the estimate of perilam.resources (MB) and the measured time per step (s)."""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path


def measure(argv: list[str], threads: int = 1) -> tuple[float, dict]:
    """(peak RSS of the child in MB, its summary) of one ``perilam`` run in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        # VmHWM, the peak RSS of this process image: ru_maxrss would carry the parent's
        # peak over fork + exec (Linux), so a large test process would mask the child's
        code = ("import sys; from perilam.cli import main; rc = main(sys.argv[1:]); "
                "print('MAXRSS_KB', next(l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM:'))); sys.exit(rc)")
        r = subprocess.run([sys.executable, "-c", code, *argv, "--out", str(out), "--no-progress", "--no-plots", "--no-vtu", "--force"],
                           env=env, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(r.stderr[-2000:])
        kb = int([l for l in r.stdout.splitlines() if l.startswith("MAXRSS_KB")][0].split()[1])
        s = json.loads((out / "summary.json").read_text())
    return kb / 1024.0, s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cut", type=int, nargs="*", default=None)
    ap.add_argument("--tension", type=int, nargs="*", default=None)
    ap.add_argument("--steps", type=int, default=20)
    a = ap.parse_args()
    from perilam import config, resources

    cuts = [100, 200, 300] if a.cut is None and a.tension is None else (a.cut or [])
    tens = [50, 100, 150] if a.cut is None and a.tension is None else (a.tension or [])
    # a short travel: the steps' one increment may move the tool by at most the contact radius
    jobs = [["cut", "--n", str(n), "--steps", str(a.steps), "--cut-length", "0.02"] for n in cuts]
    jobs += [["tension", "--nx", str(n), "--ny", str(2 * n), "--steps", str(a.steps)] for n in tens]
    for argv in jobs:
        peak, s = measure(argv)
        cfg = config.parse(s["inputs"])
        est = resources.estimate(cfg)
        print(json.dumps({
            "argv": " ".join(argv), "points": s["n_points_total"], "bonds": s["n_directed_bonds"],
            "est_points": est.points, "est_bonds": est.bonds, "layout": s.get("provenance", {}).get("kernel_layout"),
            "peak_MB": round(peak, 1), "estimate_MB": round(est.peak_bytes / 2**20, 1),
            "ratio": round(est.peak_bytes / 2**20 / peak, 3), "s_per_step": s["wall_time_s"] / max(s["steps"], 1),
        }), flush=True)


if __name__ == "__main__":
    main()
