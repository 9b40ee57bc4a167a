"""The step loop shared by every scenario: loading -> internal force -> solver update ->
record, with progress bar, fault guard and checkpoints.

A scenario supplies a *loading* object with:
  free            (N, 2) bool, the degrees of freedom the solver moves
  prescribe(n, u) write the prescribed displacements of step n into u
  external(n, u, force)   add external force density (contact) into force
  record(n, state, internal, solver)  store the history row of step n
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from tqdm.auto import tqdm

from .laminate import BondSystem, InternalForce
from .solvers.state import NumericalFault, SolverState, check_finite


@dataclass
class Simulation:
    system: BondSystem
    internal: InternalForce
    loading: object
    solver: object
    lam: np.ndarray
    runaway_limit: float = 1.0e3  # mm: a displacement beyond this is a numerical fault
    guard_every: int = 50
    state: SolverState | None = None
    wall_time_s: float = 0.0
    good: dict | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.state is None:
            self.state = SolverState.zeros(self.system.n_points)
            self.solver.prepare(self.lam, self.state)

    # -- snapshots of everything that changes, for fault recovery and checkpoints
    def snapshot(self) -> dict:
        return {
            "u": self.state.u.copy(),
            "v": self.state.v.copy(),
            "force": self.state.force.copy(),
            "force_prev": getattr(self.solver, "force_prev", self.state.force).copy(),
            "step": self.state.step,
            "intact": self.system.intact.copy(),
            "n_broken": self.internal.n_broken.copy(),
        }

    def restore(self, snap: dict) -> None:
        self.state = SolverState(snap["u"].copy(), snap["v"].copy(), snap["force"].copy(), int(snap["step"]))
        self.solver.prepare(self.lam, self.state)
        if hasattr(self.solver, "force_prev"):
            self.solver.force_prev = snap["force_prev"].copy()
        self.system.intact[:] = snap["intact"]
        self.internal.n_broken[:] = snap["n_broken"]

    def run(self, progress: bool = True, checkpoint=None, checkpoint_every: int = 0, stop=None, label: str = "steps"):
        """Run from the current step to solver.steps.  ``checkpoint(sim)`` is called every
        ``checkpoint_every`` steps; ``stop()`` returning True ends the loop cleanly after
        the current step (Ctrl-C handling).  Returns the number of steps done."""
        st, loading, solver = self.state, self.loading, self.solver
        t0 = time.perf_counter()
        n_end = solver.steps
        self.good = self.snapshot()
        bar = tqdm(total=n_end, initial=st.step, desc=label, disable=not progress, unit="step", mininterval=0.5)
        done = 0
        try:
            for n in range(st.step, n_end):
                loading.prescribe(n, st.u)
                self.internal(st.u, st.force)
                loading.external(n, st.u, st.force)
                loading.record(n, st, self.internal, solver)
                solver.step(st, loading.free)
                st.step = n + 1
                done += 1
                if st.step % self.guard_every == 0 or st.step == n_end:
                    try:
                        check_finite(st.step, st.u, self.runaway_limit)
                    except NumericalFault:
                        self.restore(self.good)
                        raise
                    self.good = self.snapshot()
                if checkpoint is not None and checkpoint_every and st.step % checkpoint_every == 0:
                    checkpoint(self)
                bar.update(1)
                if stop is not None and stop():
                    break
        finally:
            bar.close()
            self.wall_time_s += time.perf_counter() - t0
        return done
