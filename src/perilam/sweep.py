"""Sweeps on Dask: one run per fibre angle in DIR/angle_XXX/ (or per layup in
DIR/layup_.../), ``sweep.csv`` and plots of the mean forces and damage depth against the
fibre angle (or per layup, with the delamination depth).

Runs go to a local cluster by default (``workers`` processes) or to an existing
scheduler (``scheduler="tcp://HOST:PORT"``).  Each finished angle is written by its
worker as it finishes, and the table is rewritten after every angle, so nothing finished
is lost: a task whose worker dies is run again by Dask (``retries``), and a re-run of the
sweep skips the angles whose folder already holds a completed summary.json.

Run folders (perilam.rundir): the sweep holds the lock of DIR, each task the lock of its
angle folder; an angle folder holding another config's results is refused before anything
is submitted unless ``overwrite``.  A scheduler that cannot be reached within
``connect_timeout`` seconds, or that is lost mid-sweep, raises ``SweepInputError`` (one
line, exit 2 from the CLI); every angle finished by then is on disk and a re-run
continues.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from . import checkpoint, config, job, output, rundir
from .errors import SweepInputError
from .plots import layup_sweep_figures, sweep_figures
from .provenance import command_for
from .scheduler import connect, lost

#: the energy audit (docs/cutting.md, "Energy of a cut"); empty for the study's law
ENERGY_COLUMNS = ("tool_work_Nmm", "tool_increment_work_Nmm", "dissipated_energy_Nmm", "dissipated_energy_fibre_Nmm", "dissipated_energy_matrix_Nmm")

COLUMNS = ["fiber_angle_deg", "mean_cutting_force_N", "mean_thrust_force_N", "cutting_force_std_N", "cutting_force_ci95_N",
           "thrust_force_std_N", "thrust_force_ci95_N", "equilibrium_imbalance", "damage_depth_mm", "steady_damage_depth_mm",
           "cut_layer_depth_mm",
           "tool_travel_mm", "broken_bonds", "n_points", "wall_time_s", "dir", *ENERGY_COLUMNS]


#: the extra columns of a layup sweep
LAYUP_COLUMNS = ["layup", "n_plies", "delamination_depth_mm"]


def angle_dir(out: Path, angle: float) -> Path:
    name = f"angle_{int(round(angle)):03d}" if float(angle).is_integer() else f"angle_{angle:g}"
    return Path(out) / name


def case_key(cfg):
    """What tells the runs of a sweep apart: the layup text, else the fibre angle."""
    return cfg.layup if cfg.layup is not None else cfg.fiber_angle_deg


def case_dir(out: Path, cfg) -> Path:
    """DIR/angle_045 for one ply, DIR/layup_0_45_m45_90s for a laminate ('-' as 'm')."""
    if cfg.layup is None:
        return angle_dir(out, cfg.fiber_angle_deg)
    text = cfg.layup.strip().replace(" ", "").replace("[", "").replace("]", "")
    return Path(out) / ("layup_" + text.replace("/", "_").replace("-", "m").replace(".", "p"))


def _done(folder: Path, cfg_dump: dict) -> dict | None:
    """The summary of a completed run of the same config in ``folder``, else None."""
    f = folder / "summary.json"
    if not f.exists():
        return None
    try:
        s = json.loads(f.read_text())
    except (OSError, ValueError):
        return None
    same = json.loads(json.dumps(s.get("inputs", {}))) == json.loads(json.dumps(cfg_dump))
    return s if s.get("completed") and same else None


def run_angle(cfg_dump: dict, folder: str, command: str | None = None) -> dict:
    """Dask task: run one config into ``folder`` (resuming a checkpoint left there),
    holding the folder's lock throughout."""
    with rundir.locked(Path(folder), command):
        return _run_angle(cfg_dump, Path(folder), command)


def _run_angle(cfg_dump: dict, folder: Path, command: str | None) -> dict:
    cfg = config.parse(cfg_dump)
    prev = _done(folder, cfg.model_dump())
    if prev is not None:
        return prev
    sim = job.build(cfg)
    ck = folder / checkpoint.NAME
    resumed = False
    if ck.exists():
        job.attach_output(sim, cfg, folder)
        try:
            checkpoint.load(sim, ck)  # a worker died mid-run: continue where it stopped
            resumed = True
        except checkpoint.CheckpointError:  # a checkpoint of another config: start afresh
            sim = job.build(cfg)
    # the sweep has refused foreign results before submitting (run_sweep); what is left
    # here is this angle's own unfinished run: continue it, or replace it
    res = job.run(cfg, folder, progress=False, sim=sim, resume=resumed, overwrite=not resumed, command=command)
    return res.summary


def _row(s: dict, folder: Path) -> dict:
    return {
        "fiber_angle_deg": s["fiber_angle_deg"],
        "mean_cutting_force_N": s.get("mean_cutting_force_N"),
        "mean_thrust_force_N": s.get("mean_thrust_force_N"),
        **{k: s.get(k) for k in ("cutting_force_std_N", "cutting_force_ci95_N", "thrust_force_std_N", "thrust_force_ci95_N",
                                 "equilibrium_imbalance")},
        "damage_depth_mm": s.get("damage_depth_mm"),
        "steady_damage_depth_mm": s.get("steady_damage_depth_mm"),
        "cut_layer_depth_mm": s.get("cut_layer_depth_mm"),
        "tool_travel_mm": s.get("tool_travel_mm"),
        "broken_bonds": s.get("broken_bonds"),
        "n_points": s.get("n_points"),
        "wall_time_s": s.get("wall_time_s"),
        "dir": folder.name,
        **{k: s.get(k) for k in ENERGY_COLUMNS},
        "layup": (s.get("inputs") or {}).get("layup"),
        "n_plies": s.get("n_plies", 1),
        "delamination_depth_mm": s.get("delamination_depth_mm"),
    }


def write_table(out: Path, rows: dict, order: list | None = None) -> dict:
    """sweep.csv of the rows so far: angles in increasing order, layups in the order given."""
    keys = [k for k in order if k in rows] if order is not None and any(isinstance(k, str) for k in rows) else sorted(rows)
    ordered = [rows[k] for k in keys]
    cols = COLUMNS + (LAYUP_COLUMNS if any(isinstance(k, str) for k in rows) else [])
    table = {c: [r[c] for r in ordered] for c in cols}
    text = ("dir", "layup")
    num = {c: np.array([np.nan if v is None else v for v in table[c]], dtype=float) if c not in text else np.array(table[c]) for c in cols}
    output.write_csv(out / "sweep.csv", num)
    return table


def run_sweep(cfgs, out, workers: int = 2, threads_per_worker: int | None = None, scheduler: str | None = None, retries: int = 3,
              plots: bool = True, overwrite: bool = False, connect_timeout: float = 10.0) -> dict:
    """Run configs (one per angle) on Dask; returns the sweep table as a dict of lists.

    ``connect_timeout``: seconds to wait for ``scheduler``.  Raises SweepInputError
    for a folder in use or holding other results, an unreachable or
    a lost scheduler."""
    out = Path(out)
    try:
        rundir.acquire(out)
    except rundir.RunDirError as e:
        raise SweepInputError(str(e)) from None
    try:
        _check_folders(cfgs, out, overwrite)
        return _run_sweep(cfgs, out, workers, threads_per_worker, scheduler, retries, plots, connect_timeout)
    finally:
        rundir.release(out)


def _check_folders(cfgs, out: Path, overwrite: bool) -> None:
    """Before any work: no angle folder in use, none holding results of another config
    (a finished run of the same config is skipped, an unfinished one continued)."""
    for cfg in cfgs:
        folder = case_dir(out, cfg)
        dump = cfg.model_dump()
        own = _done(folder, dump) is not None or rundir._resumable(folder, dump)
        try:
            rundir.check_free(folder, dump, overwrite=overwrite, resume=own)
        except rundir.RunDirError as e:
            raise SweepInputError(str(e)) from None


def _run_sweep(cfgs, out: Path, workers, threads_per_worker, scheduler, retries, plots, connect_timeout) -> dict:
    from dask.distributed import Client, LocalCluster, as_completed

    out.mkdir(parents=True, exist_ok=True)
    rows, todo = {}, []
    order = [case_key(c) for c in cfgs]
    unit = "layups" if any(c.layup is not None for c in cfgs) else "angles"
    for cfg in cfgs:
        folder = case_dir(out, cfg)
        prev = _done(folder, cfg.model_dump())
        if prev is not None:
            rows[case_key(cfg)] = _row(prev, folder)
        else:
            todo.append((cfg, folder))
    if rows:
        write_table(out, rows, order)
    if todo:
        cluster = None
        if scheduler:
            client = connect(scheduler, connect_timeout)
        else:
            tpw = threads_per_worker or max((os.cpu_count() or 2) // workers, 1)
            os.environ["NUMBA_NUM_THREADS"] = str(tpw)  # inherited by the worker processes
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            cmd = command_for(cfgs[0]) if cfgs else None
            futs = {client.submit(run_angle, cfg.model_dump(), str(folder), cmd, key=f"perilam-{folder.name}-{abs(hash(json.dumps(cfg.model_dump(), sort_keys=True)))}", retries=retries, pure=False): (cfg, folder) for cfg, folder in todo}
            for fut in as_completed(list(futs)):
                cfg, folder = futs[fut]
                try:
                    s = fut.result()
                except Exception as e:
                    why = lost(client, e)
                    if why is None:
                        raise
                    raise SweepInputError(
                        f"scheduler: {why} after {len(rows)} of {len(cfgs)} {unit}; the finished {unit} are in {out}, "
                        f"run the same command again to continue"
                    ) from None
                rows[case_key(cfg)] = _row(s, folder)
                write_table(out, rows, order)
                what = f"layup {cfg.layup}" if cfg.layup is not None else f"angle {cfg.fiber_angle_deg:g} deg"
                print(f"perilam sweep: {what} done -> {folder}", flush=True)
        finally:
            try:
                client.close(timeout=2) if scheduler else client.close()
            except Exception:  # a lost scheduler: nothing left to close
                pass
            if cluster is not None:
                cluster.close()
    table = write_table(out, rows, order)
    if plots and len(rows) > 0:
        (layup_sweep_figures if "layup" in table else sweep_figures)(out, table)
    return table
