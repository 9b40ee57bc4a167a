"""Command line: ``perilam tension|cut|run|sweep|resume|stiffness``.

Bad input gives one line per field naming it and the allowed range, exit status 2, no
traceback and nothing written.  A numerical fault exits with 3 after saving the last good
state; Ctrl-C stops after the current step, leaves a resumable checkpoint and exits 130.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import types
import typing
from pathlib import Path

from pydantic import BaseModel, ValidationError

EXIT_INPUT, EXIT_FAULT, EXIT_INTERRUPTED = 2, 3, 130


class InputError(Exception):
    def __init__(self, lines):
        self.lines = [lines] if isinstance(lines, str) else list(lines)
        super().__init__("\n".join(self.lines))


def _flag_name(name: str, info) -> str:
    extra = info.json_schema_extra or {}
    return "--" + extra.get("flag", name.replace("_", "-"))


def _help(info) -> str:
    """A flag's help from its schema field: description, default and range."""
    from .config import _range

    parts = [f"default {info.default}"] if info.default is not None else []
    if _range(info):
        parts.append(_range(info).strip())
    desc = info.description or ""
    return f"{desc} ({'; '.join(parts)})" if parts else desc


def add_schema_flags(p: argparse.ArgumentParser, model, prefix: tuple = (), skip: set = frozenset(), defaults: dict | None = None) -> None:
    """One flag per field of a config model, generated from the schema: name (``flag`` in
    the field's schema extra, else the field name with dashes), type, choices and help.
    The value lands under ``dest`` = the dotted path of the field (``output.vtu``,
    ``material.E1``), so ``_to_config`` can nest it.  With ``defaults`` None, an absent
    flag is absent from the namespace and the schema's default applies; else the given
    defaults are set (commands outside the schema, such as ``stiffness``)."""
    S = argparse.SUPPRESS
    for name, info in model.model_fields.items():
        ann = info.annotation
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        if typing.get_origin(ann) in (typing.Union, types.UnionType) and len(args) == 1:
            ann = args[0]  # an optional setting (None: its default is derived): the flag takes the type
        if name in skip or (isinstance(ann, type) and issubclass(ann, BaseModel)) or name == "scenario":
            continue
        if typing.get_origin(ann) is list and typing.get_args(ann) == (float,):
            flag = _flag_name(name, info)
            p.add_argument(flag, dest=".".join(prefix + (name,)), type=_numbers(name), metavar="A,B,...",
                           help=_help(info) + " (comma-separated)", default=argparse.SUPPRESS if defaults is None else defaults.get(name, info.default))
            continue
        if getattr(ann, "__origin__", None) is not None and typing.get_origin(ann) is not typing.Literal:
            continue  # unions (the material table) are flagged through their members
        flag = _flag_name(name, info)
        if any(flag in a.option_strings for a in p._actions):
            continue
        dest = ".".join(prefix + (name,))
        kw = {"dest": dest, "metavar": name.upper() if ann is not bool else None, "help": _help(info), "default": S if defaults is None else defaults.get(name, info.default)}
        if ann is bool:
            kw.pop("metavar")
            p.add_argument(flag, action=argparse.BooleanOptionalAction, **kw)
        elif typing.get_origin(ann) is typing.Literal:
            kw.pop("metavar")
            p.add_argument(flag, choices=list(typing.get_args(ann)), **kw)
        elif ann in (int, float, str):
            p.add_argument(flag, type=ann, **kw)


def _numbers(name: str):
    """argparse type of a comma-separated list of numbers (``--ply-thickness 0.25,0.5,0.25``)."""
    def parse(text: str) -> list[float]:
        try:
            return [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    return parse


def _scenario_flags(p: argparse.ArgumentParser, model) -> None:
    from . import config

    add_schema_flags(p, model)
    add_schema_flags(p, config.OutputConfig, ("output",))
    kinds = [m.model_fields["kind"].default for m in (config.LaminaConfig, config.IsotropicConfig)]
    p.add_argument("--material", dest="material.kind", choices=kinds, default=argparse.SUPPRESS,
                   help=f"material model (default {kinds[0]}); its constants follow as flags")
    for mat in (config.LaminaConfig, config.IsotropicConfig):
        add_schema_flags(p, mat, ("material",))
    p.add_argument("--out", dest="out", default=argparse.SUPPRESS, help="output folder")


#: flags about the run folder and the resource check, not settings of the config (issue 13)
RUN_KEYS = {"overwrite", "force", "connect_timeout"}


def _guard_flags(p, sweep: bool = False) -> None:
    p.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in the output folder")
    p.add_argument("--force", action="store_true", help="run even where the memory estimate exceeds the memory available")
    if sweep:
        p.add_argument("--connect-timeout", dest="connect_timeout", type=float, default=10.0,
                       help="s to wait for --scheduler to answer (default 10)")


def _to_config(scenario: str, ns: dict):
    """A validated config from the flags given (dotted dests nest into tables); flags not
    given are absent, so the schema's defaults apply exactly as for a TOML file."""
    from . import config

    data = {"scenario": scenario}
    for key, value in ns.items():
        if key == "out" or key in RUN_KEYS:
            continue
        *tables, name = key.split(".")
        d = data
        for t in tables:
            d = d.setdefault(t, {})
        d[name] = value
    try:
        return config.parse(data)
    except ValidationError as e:
        raise InputError(config.format_errors(e)) from None


def parser() -> argparse.ArgumentParser:
    from . import config

    from .provenance import version_text

    ap = argparse.ArgumentParser(prog="perilam", description="OSB peridynamics of UD-CFRP laminae: tension and orthogonal cutting.")
    ap.add_argument("--version", action="version", version=version_text())
    sub = ap.add_subparsers(dest="command", required=True)
    t = sub.add_parser("tension", help="open-hole tension of a lamina")
    _scenario_flags(t, config.TensionConfig)
    _guard_flags(t)
    c = sub.add_parser("cut", help="orthogonal cutting by a rigid tool")
    _scenario_flags(c, config.CuttingConfig)
    _guard_flags(c)
    r = sub.add_parser("run", help="run a TOML config file")
    r.add_argument("config")
    r.add_argument("--out", required=True)
    r.add_argument("--no-progress", dest="progress", action="store_false", default=True)
    _guard_flags(r)
    rs = sub.add_parser("resume", help="continue a checkpointed or interrupted run")
    rs.add_argument("dir")
    rs.add_argument("--no-progress", dest="progress", action="store_false", default=True)
    pl = sub.add_parser("plot", help="draw the pictures of a finished run (or a sweep and its runs) again from its files")
    pl.add_argument("dir")
    sw = sub.add_parser("sweep", help="fibre-angle sweep on Dask")
    swsub = sw.add_subparsers(dest="sweep_scenario", required=True)
    sc = swsub.add_parser("cut", help="sweep of cutting runs")
    which = sc.add_mutually_exclusive_group(required=True)
    which.add_argument("--fiber-angles", dest="sweep.fiber_angles", help="comma-separated, deg: one single-ply run per angle")
    which.add_argument("--layups", dest="sweep.layups", help='comma-separated layups, e.g. "0/90s,0/45/-45/90s": one run per layup')
    sc.add_argument("--workers", dest="sweep.workers", type=int, default=2, help="local Dask workers (default 2)")
    sc.add_argument("--threads-per-worker", dest="sweep.threads_per_worker", type=int, default=None)
    sc.add_argument("--scheduler", dest="sweep.scheduler", default=None, help="tcp://HOST:PORT of an existing Dask scheduler")
    _scenario_flags(sc, config.CuttingConfig)
    _guard_flags(sc, sweep=True)
    st = sub.add_parser("stiffness", help="effective interior stiffness vs laminate theory")
    add_schema_flags(st, config.TensionConfig, skip={n for n in config.TensionConfig.model_fields
                                                     if n not in ("fiber_angle_deg", "horizon_factor", "tolerance_deg", "bond_constants")},
                     defaults={})
    next(a for a in st._actions if a.dest == "fiber_angle_deg").required = True
    st.add_argument("--frame", choices=["tension", "cutting"], default="tension", help="fibre-angle convention")
    st.add_argument("--json", action="store_true", help="print JSON only")
    return ap


def _stopper():
    """Install SIGINT/SIGTERM handlers that ask the step loop to stop after the current
    step; a second signal aborts at once (KeyboardInterrupt).  Returns (stop, restore):
    ``stop()`` tells whether a stop was asked, ``restore()`` puts the old handlers back.
    Off the main thread (a Dask worker) no handler can be set and stop() stays False."""
    import threading

    flag = {"stop": False}

    def handler(signum, frame):
        if flag["stop"]:
            raise KeyboardInterrupt
        flag["stop"] = True
        name = "interrupt" if signum == signal.SIGINT else "terminate signal"
        print(f"\nperilam: {name} - finishing this step, saving a resumable checkpoint (Ctrl-C again to abort)", file=sys.stderr)

    old = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)

    def restore():
        for sig, h in old.items():
            signal.signal(sig, h)

    return (lambda: flag["stop"]), restore


def _check_out(out: Path) -> None:
    """Refuse an output folder that cannot be written, before any work (nothing created)."""
    import os

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"out: {out} exists and is not a folder")
    p = out
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    if p.exists() and (not p.is_dir() or not os.access(p, os.W_OK | os.X_OK)):
        raise InputError(f"out: cannot create or write {out} ({p} is not a writable folder)")


def _run(cfg, out: Path, progress: bool, sim=None, resume: bool = False, overwrite: bool = False) -> int:
    """Build (unless ``sim`` is given, already restored from a checkpoint), run, write.

    Exit status: 0 done, 3 numerical fault (last good state saved as checkpoint and
    results), 130 stopped by SIGINT/SIGTERM (resumable checkpoint saved)."""
    from . import checkpoint, job
    from .solvers.state import NumericalFault

    out = Path(out)
    _check_out(out)
    _take_folder(out, cfg, overwrite=overwrite, resume=resume)  # lock held until the finally below
    stop, restore = _stopper()
    try:
        if sim is None:
            try:
                sim = job.build(cfg)
            except ValueError as e:  # ConfigurationError from the model
                raise InputError(str(e)) from None
        ck = out / checkpoint.NAME
        try:
            res = job.run(cfg, out, progress=progress, stop=stop, sim=sim, resume=resume)
        except NumericalFault as e:
            checkpoint.save(sim, ck)
            res = job.summarise(cfg, sim)
            res.summary.update(fault=str(e), fault_step=int(e.step), fault_point=int(e.point))
            job.write_result(cfg, res, out)
            print(f"perilam: error: {e}; results and checkpoint of that state in {out}", file=sys.stderr)
            return EXIT_FAULT
        s = res.summary
        if not s["completed"]:
            checkpoint.save(sim, ck)
            print(f"perilam: stopped after step {s['steps']} of {s['steps_requested']}; continue with: perilam resume {out}", file=sys.stderr)
            return EXIT_INTERRUPTED
        if ck.exists():  # also when checkpoint_every = 0 and this run was resumed
            ck.unlink()
        _report(s, out)
        return 0
    finally:
        restore()
        from .rundir import release

        release(out)


def _take_folder(out: Path, cfg, overwrite: bool, resume: bool) -> None:
    """Lock ``out`` for this run and apply the one-run-per-folder rule (perilam.rundir):
    a folder in use, or holding another run's results without --overwrite, is bad input."""
    from . import rundir

    try:
        rundir.take(out, cfg.model_dump(), overwrite=overwrite, resume=resume)
    except rundir.RunDirError as e:
        raise InputError(str(e)) from None


def _report(s: dict, out) -> None:
    keys = [
        "n_points", "n_bonds", "dx_mm", "horizon_mm", "steps", "wall_time_s", "final_residual",
        "reaction_force_N", "mean_cutting_force_N", "mean_thrust_force_N", "damage_depth_mm", "steady_damage_depth_mm",
        "depth_of_cut_mm", "cut_layer_depth_mm",
        "equilibrium_imbalance", "points_inside_tool", "broken_bonds",
    ]
    # a mean force is printed with the 95 % half-width of its mean (batch means, stats.py)
    ci = {"mean_cutting_force_N": "cutting_force_ci95_N", "mean_thrust_force_N": "thrust_force_ci95_N"}
    print(f"perilam {s['scenario']}: results in {out}")
    for k in keys:
        if k in s and s[k] is not None:
            v = s[k]
            text = f"{v:.6g}" if isinstance(v, float) else f"{v}"
            if s.get(ci.get(k)) is not None:
                text += f" +- {s[ci[k]]:.2g} (95 % of the mean)"
            print(f"  {k:24s} {text}")
    for p in s.get("pictures", []):
        print(f"  picture: {p}")
    if s.get("equilibrium_met") is False:
        from .scenarios.cutting import EQUILIBRIUM_IMBALANCE_MAX

        # the forces are reported, but not as equilibrium forces: say so where it is read
        print(f"perilam: warning: equilibrium_imbalance {s['equilibrium_imbalance']:.3g} is above {EQUILIBRIUM_IMBALANCE_MAX:g} "
              f"({s.get('converged_increments')} of {s.get('tool_increments')} increments met the relaxation tests, "
              "the rest hit --substeps): these are not equilibrium forces; give each increment more steps "
              "(--substeps, --steps) or smaller increments (--increment-dx), docs/cutting.md \"Relaxed increments\"",
              file=sys.stderr)


def main(argv=None) -> int:
    """Exit status: 0 done, 2 bad input (one line per field, nothing written), 3
    numerical fault, 130 interrupted (SIGINT/SIGTERM; resumable unless aborted by a
    second signal)."""
    from . import provenance

    ap = parser()
    ns = ap.parse_args(argv)  # bad flags: argparse prints usage and exits with 2
    provenance.set_cli_argv(sys.argv[1:] if argv is None else argv)  # summary.json records the command
    try:
        return _dispatch(ap, ns)
    except InputError as e:
        for line in e.lines:
            print(f"perilam: error: {line}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("perilam: aborted; the last periodic checkpoint (if any) is kept: perilam resume DIR", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        provenance.set_cli_argv(None)


def _dispatch(ap, ns) -> int:
    from . import config

    args = vars(ns).copy()
    cmd = args.pop("command")
    if cmd in ("tension", "cut"):
        out = Path(args.get("out", f"out/{cmd}"))
        cfg = _to_config("tension" if cmd == "tension" else "cutting", args)
        _preflight(cfg)
        _resources(cfg, args["force"])
        return _run(cfg, out, cfg.output.progress, overwrite=args["overwrite"])
    if cmd == "run":
        try:
            cfg = config.load(args["config"])
        except FileNotFoundError:
            raise InputError(f"config: file not found: {args['config']}") from None
        except ValidationError as e:
            raise InputError(config.format_errors(e)) from None
        except Exception as e:  # TOML syntax
            raise InputError(f"config: cannot read {args['config']}: {e}") from None
        _preflight(cfg)
        _resources(cfg, args["force"])
        return _run(cfg, Path(args["out"]), args["progress"] and cfg.output.progress, overwrite=args["overwrite"])
    if cmd == "resume":
        return _resume(Path(args["dir"]), args["progress"])
    if cmd == "plot":
        return _plot(Path(args["dir"]))
    if cmd == "sweep":
        from .sweep import run_sweep

        angles = args.pop("sweep.fiber_angles", None)
        layups = args.pop("sweep.layups", None)
        angles = _angles(angles) if angles is not None else None
        layups = _layups(layups) if layups is not None else None
        out = Path(args.pop("out", "out/sweep"))
        workers, tpw, sched = args.pop("sweep.workers"), args.pop("sweep.threads_per_worker"), args.pop("sweep.scheduler")
        guard = {k: args.pop(k) for k in RUN_KEYS}
        args.pop("sweep_scenario")
        args.setdefault("output.progress", False)
        if workers < 1:
            raise InputError(f"workers: must be >= 1, got {workers}")
        if layups is not None and ("fiber_angle_deg" in args or "layup" in args):
            raise InputError("layups: a layup sweep sets each run's plies; give neither --fiber-angle nor --layup with it")
        if angles is not None and "layup" in args:
            raise InputError("fiber_angles: an angle sweep runs single plies; give no --layup with it")
        base = _to_config("cutting", args)
        if angles is not None:
            cfgs = [base.model_copy(update={"fiber_angle_deg": a}) for a in angles]
        else:  # each layup through the schema: a malformed one is refused before any work
            dump = {k: v for k, v in base.model_dump().items() if k != "fiber_angle_deg"}
            cfgs = []
            for text in layups:
                try:
                    cfgs.append(config.parse({**dump, "layup": text}))
                except ValidationError as e:
                    raise InputError(config.format_errors(e)) from None
        for c in cfgs:
            _preflight(config.parse(c.model_dump()))
        if guard["connect_timeout"] <= 0:
            raise InputError(f"connect_timeout: must be > 0 s, got {guard['connect_timeout']:g}")
        _resources(max(cfgs, key=lambda c: len(c.plies_deg)), guard["force"])  # the angle changes neither points nor bonds; plies do
        from .sweep import SweepInputError

        try:
            table = run_sweep(cfgs, out, workers=workers, threads_per_worker=tpw, scheduler=sched,
                              overwrite=guard["overwrite"], connect_timeout=guard["connect_timeout"])
        except SweepInputError as e:
            raise InputError(str(e)) from None
        print(f"perilam sweep: {len(table['dir'])} {'layups' if layups is not None else 'angles'}, table {out / 'sweep.csv'}")
        return 0
    if cmd == "stiffness":
        from .diagnostics import print_stiffness

        try:
            return print_stiffness(**args)
        except ValueError as e:
            raise InputError(str(e)) from None
    ap.error(f"unknown command {cmd}")
    return EXIT_INPUT


def _plot(folder: Path) -> int:
    """``perilam plot DIR``: the pictures of the finished run in DIR, drawn again."""
    from . import job, rundir

    try:
        pics = job.replot(folder)
    except FileNotFoundError as e:
        raise InputError(f"dir: {e}") from None
    except rundir.RunDirError as e:
        raise InputError(str(e)) from None
    print(f"perilam plot: {len(pics)} pictures in {folder}")
    for p in pics:
        print(f"  picture: {p}")
    return 0


def _layups(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise InputError('layups: give at least one layup, e.g. "0/90s,0/45/-45/90s"')
    return items


def _angles(text: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise InputError(f"fiber_angles: expected comma-separated numbers in degrees, got {text!r}") from None
    if not vals:
        raise InputError("fiber_angles: give at least one angle, e.g. 0,45,90")
    return vals


def _resources(cfg, force: bool) -> None:
    """Estimate peak memory and time per step before any work (perilam.resources); print
    them in the run header; refuse a run that cannot fit unless ``force``."""
    from . import resources

    try:
        resources.check(cfg, force=force)
    except resources.ResourceError as e:
        raise InputError(str(e)) from None


def _preflight(cfg) -> None:
    """Model-level checks that need no build (fibre/matrix bonds inside the tolerance)."""
    from .job import preflight

    try:
        preflight(cfg)
    except ValueError as e:
        raise InputError(str(e)) from None


def _resume(out: Path, progress: bool) -> int:
    """``_resume_locked`` holding the folder's lock (a second resume of one folder is refused)."""
    from . import rundir

    out = Path(out)
    if not (out / "config.json").is_file():
        return _resume_locked(out, progress)  # not a run folder: its own error, nothing created
    try:
        rundir.acquire(out)
    except rundir.RunDirError as e:
        raise InputError(str(e)) from None
    try:
        return _resume_locked(out, progress)
    finally:
        rundir.release(out)


def _resume_locked(out: Path, progress: bool) -> int:
    """Continue the run in ``out`` from its checkpoint (or from the start where the run
    stopped before its first checkpoint); a finished run is left alone."""
    from . import checkpoint, config, job

    out = Path(out)
    cfile = out / "config.json"
    if not cfile.is_file():
        raise InputError(f"dir: {out} holds no config.json: not a perilam run folder")
    text = cfile.read_text()
    try:
        cfg = config.parse(json.loads(text))
    except ValueError as e:  # JSONDecodeError and ValidationError are ValueErrors
        lines = config.format_errors(e) if isinstance(e, ValidationError) else [str(e)]
        raise InputError([f"dir: {cfile} is not a valid perilam config:"] + lines) from None
    ck = out / checkpoint.NAME
    if (out / "summary.json").exists():
        try:
            done = bool(job.read_summary(out).get("completed"))
        except ValueError:
            done = False
        if done:
            if ck.exists():  # killed after writing the results, before removing it
                ck.unlink()
            print(f"perilam: {out} is already complete")
            return 0
    _preflight(cfg)
    try:
        sim = job.build(cfg)
    except ValueError as e:
        raise InputError(str(e)) from None
    job.attach_output(sim, cfg, out)  # before load: its sync then sees the frames written so far
    if ck.exists():
        try:
            checkpoint.load(sim, ck, config_text=text)
        except checkpoint.CheckpointError as e:
            raise InputError(f"dir: {e}") from None
    return _run(cfg, out, progress, sim=sim, resume=True)


if __name__ == "__main__":
    sys.exit(main())
