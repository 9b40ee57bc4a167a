"""Checkpoints in process: save mid-run, load into a fresh build, finish: the same bits as
an uninterrupted run; a checkpoint of another config (or not a checkpoint) is refused.
(Kill/interrupt and ``perilam resume`` in real processes: tests/e2e/test_checkpoint_resume.py.)"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from perilam import checkpoint, config, job


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


def _cfg(**kw):
    d = dict(scenario="tension", nx=20, ny=40, steps=300, increments=3, grip_displacement=1.0,
             output=dict(vtu=False, plots=False, progress=False))
    d.update(kw)
    return config.parse(d)


def _state(sim):
    return [sim.state.u, sim.state.v, sim.system.intact, sim.internal.n_broken] + [
        sim.history.data[c] for c in sim.history.columns
    ]


@pytest.mark.parametrize("case", ["tension-adr", "tension-verlet", "cutting-adr", "cutting-friction"])
def test_resume_across_increment_boundaries(tmp_path, case):
    """Stop just before, at and after the start of an increment (where the tension
    loading adds its predictor), checkpoint, load into a fresh build, finish: same bits.
    Cutting: the tool position and the kernels' derived per-bond arrays must follow;
    with friction over increments of 30 steps, the increment's reference too (stops inside
    an increment and on its first step)."""
    scenario, solver = case.split("-")
    if scenario == "tension":
        cfg = _cfg(solver=solver)
        per = cfg.steps // cfg.increments
        stops = (per - 1, per, per + 1, 2 * per)
    elif solver == "friction":
        cfg = config.parse(dict(scenario="cutting", n=40, depth=0.6, cut_length=1.0, steps=300, substeps=30, relax_tolerance=0.0, friction=0.3,
                                output=dict(vtu=False, plots=False, progress=False)))
        stops = (45, 60)
    else:
        cfg = config.parse(dict(scenario="cutting", n=40, depth=0.6, cut_length=1.0, steps=300, substeps=1, relax_tolerance=0.0, solver=solver,
                                output=dict(vtu=False, plots=False, progress=False)))
        stops = (50, 151)
    ref = job.build(cfg)
    ref.run(progress=False)
    for m in stops:
        sim = job.build(cfg)
        sim.run(progress=False, stop=lambda: sim.state.step >= m)
        assert sim.state.step == m
        ck = tmp_path / f"ck{m}.npz"
        checkpoint.save(sim, ck)
        fresh = job.build(cfg)
        checkpoint.load(fresh, ck)
        if scenario == "tension":
            assert fresh.loading.current == sim.loading.current
        fresh.run(progress=False)
        for a, b in zip(_state(ref), _state(fresh)):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), f"stop at step {m}"
        if solver == "friction":  # the work of the tool's moves goes on from where it stopped
            assert fresh.loading.increment_work == ref.loading.increment_work > 0.0


def test_checkpoint_of_another_config_is_refused(tmp_path):
    sim = job.build(_cfg())
    sim.run(progress=False, stop=lambda: sim.state.step >= 5)
    ck = tmp_path / "checkpoint.npz"
    checkpoint.save(sim, ck)
    with pytest.raises(checkpoint.CheckpointError, match="does not match"):
        checkpoint.load(job.build(_cfg(nx=24, ny=48)), ck)
    ck.write_bytes(b"not a zip")
    with pytest.raises(checkpoint.CheckpointError, match="not a readable"):
        checkpoint.load(job.build(_cfg()), ck)


def test_a_laminate_with_delamination_resumes_to_the_same_bits(tmp_path):
    """A laminate's checkpoint carries its interlayer bonds' damage and history: stop
    while the interfaces soften, load into a fresh build, finish: the same bits as an
    uninterrupted run, delamination included."""
    cfg = _cfg(layup="0/90", width=20, length=40, hole_diameter=6.0, steps=240, increments=4, grip_displacement=0.6)
    ref = job.build(cfg)
    ref.run(progress=False)
    assert ref.interlayer.damage().max() > 0  # the interfaces do soften in this run
    sim = job.build(cfg)
    sim.run(progress=False, stop=lambda: sim.state.step >= 130)
    ck = tmp_path / "ck.npz"
    checkpoint.save(sim, ck)
    fresh = job.build(cfg)
    checkpoint.load(fresh, ck)
    fresh.run(progress=False)
    for a, b in zip(_state(ref) + [ref.interlayer.R, ref.interlayer.H], _state(fresh) + [fresh.interlayer.R, fresh.interlayer.H]):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
