"""Checkpoints: the whole changing state of a run, written atomically, and resume.

A checkpoint holds u, v, F, the ADR force of the previous step, the intact flags of all
bonds, the broken-bond counters and the history so far.  Restoring it and continuing
gives the same bits as an uninterrupted run with the same thread count (the loading is a
pure function of the step number).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .output import write_npz

NAME = "checkpoint.npz"


class Checkpointer:
    def __init__(self, out: Path):
        self.path = Path(out) / NAME

    def __call__(self, sim) -> None:
        save(sim, self.path)

    def clear(self) -> None:
        if self.path.exists():
            self.path.unlink()


def save(sim, path: Path) -> None:
    snap = sim.snapshot()
    hist = sim.loading.history.data
    arrays = {k: np.asarray(v) for k, v in snap.items()}
    for k, v in hist.items():
        arrays["history__" + k] = v
    extra = sim.loading.checkpoint_state() if hasattr(sim.loading, "checkpoint_state") else {}
    for k, v in extra.items():
        arrays["loading__" + k] = np.asarray(v)
    arrays["wall_time_s"] = np.asarray(sim.wall_time_s)
    write_npz(path, **arrays)


def load(sim, path: Path) -> None:
    """Put the state of a checkpoint into a freshly built simulation of the same config."""
    with np.load(path) as z:
        snap = {k: z[k] for k in ("u", "v", "force", "force_prev", "step", "intact", "n_broken")}
        hist = {k[len("history__"):]: z[k] for k in z.files if k.startswith("history__")}
        extra = {k[len("loading__"):]: z[k] for k in z.files if k.startswith("loading__")}
        wall = float(z["wall_time_s"])
    if snap["intact"].shape != sim.system.intact.shape:
        raise ValueError(f"{path}: checkpoint does not match this configuration (bond count differs)")
    sim.restore(snap)
    for k, v in hist.items():
        sim.loading.history.data[k][: len(v)] = v
    sim.loading.sync(int(snap["step"]), sim.state.u)
    if extra and hasattr(sim.loading, "restore_state"):
        sim.loading.restore_state(extra)
    sim.wall_time_s = wall
