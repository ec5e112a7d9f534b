"""Command-line interface: ``rockslide simulate | map | reproduce`` (a thin layer over the API)."""

from __future__ import annotations

import argparse
import atexit
import gc
import json
import math
import os
import sys
import threading

from .errors import ParameterError, SweepError

#: exit status: a sweep that could not go on (workers or scheduler lost); stopped with Ctrl-C
EXIT_SWEEP = 4
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    #: the subcommands' parsers by name (a case file fills their defaults)
    subcommands: dict[str, argparse.ArgumentParser]

    def error(self, message):  # one clear line, exit status 2
        self.exit(2, f"rockslide: error: {message}\n")


def _float(name):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not finite")
        return v

    return conv


def _whole(name):
    number = _float(name)

    def conv(text):
        v = number(text)
        if not (v >= 1 and v == int(v)):
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected a whole number >= 1")
        return int(v)

    return conv


def _setting(text):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected NAME=VALUE")
    try:
        return name.strip(), float(value)
    except ValueError:
        return name.strip(), value.strip()


def build_parser() -> _Parser:
    from ._version import __version__

    p = _Parser(prog="rockslide", description="Rocking, sliding and overturning of a rigid body on a shaking base.")
    p.add_argument("--version", action="version", version=f"rockslide {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("simulate", help="one run under a sine, a pulse or a recorded ground motion")
    s.add_argument("--preset", default="nozaki2009", help="nozaki2009 (default), housner-block or rounded-block")
    s.add_argument("--model", choices=("slide", "no-slide"), default="slide")
    s.add_argument("--amplitude", type=_float("--amplitude"), default=11.0, help="A in m/s^2 (default 11)")
    s.add_argument("--frequency", type=_float("--frequency"), default=1.2, help="f in Hz (default 1.2)")
    s.add_argument("--duration", type=_float("--duration"), help="run length in s (default 10; with --record the record's length plus 5 s)")
    g = s.add_argument_group("ground motion (the default is a sine of --amplitude and --frequency)")
    g.add_argument("--record", help="a record file: PEER .AT2, two-column time/acceleration, or one column with --record-dt")
    g.add_argument("--vertical", help="a second record file with the vertical component")
    g.add_argument("--units", help="units of the record values: g (default for .AT2), m/s2 (default otherwise), cm/s2")
    g.add_argument("--record-dt", type=_float("--record-dt"), help="sample spacing of a one-column record, s")
    g.add_argument("--pga", type=_float("--pga"), help="scale the record to this peak ground acceleration, m/s^2")
    g.add_argument("--scale", type=_float("--scale"), help="scale the record by this factor")
    g.add_argument("--baseline", type=int, help="remove a velocity drift of this polynomial order from the record")
    g.add_argument("--pulse", help="a pulse: one-sine, one-cosine, cycloidal-a|b|c, rectangular, ricker (with --amplitude, --frequency)")
    g.add_argument("--cycles", type=int, default=1, help="cycles of a one-sine, one-cosine or cycloidal-c pulse")
    g.add_argument("--pulse-duration", type=_float("--pulse-duration"), help="length of a rectangular pulse, s")
    s.add_argument("--theta0", type=_float("--theta0"), default=0.0, help="initial tilt, rad")
    s.add_argument("--omega0", type=_float("--omega0"), default=0.0, help="initial angular velocity, rad/s")
    s.add_argument(
        "--overturned-start", action="store_true", help="a --theta0 beyond the tipping angle is overturned at t = 0 (else refused)"
    )
    s.add_argument("--impact", help="housner, ratio:ETA or newton:E")
    s.add_argument("--pivot", choices=("free-flight", "bilateral"))
    s.add_argument("--overturn", choices=("static", "fall"), help="overturning criterion (default: the preset's, static)")
    s.add_argument("--method", choices=("adaptive", "rk4"), default="adaptive")
    s.add_argument("--dt", type=_float("--dt"), help="rk4 step, s (default 1e-6)")
    s.add_argument("--rtol", type=_float("--rtol"), help="adaptive relative tolerance (default 1e-10, 1e-9 under a sampled record)")
    gd = s.add_argument_group("guards (a run that reaches one ends failed, keeping what it computed)")
    gd.add_argument("--max-steps", type=_whole("--max-steps"), help="steps, accepted and rejected (default 2e7)")
    gd.add_argument("--max-events", type=_whole("--max-events"), help="located events (default 1e6)")
    gd.add_argument("--max-wall", type=_float("--max-wall"), help="wall time in s (default 600)")
    s.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="NAME=VALUE",
                   help="any model parameter, repeatable")  # fmt: skip
    s.add_argument("--out", help="write the time series to FILE.csv")
    s.add_argument("--plot", help="write theta(t), s1(t), lam_n, lam_t to FILE.png")
    s.add_argument("--json", action="store_true", help="print summary() as one JSON object")
    s.add_argument("--animate", help="write the motion to FILE.gif (or FILE.mp4 where ffmpeg exists)")
    s.add_argument("--fps", type=_float("--fps"), default=25.0, help="frames per second of --animate (default 25)")
    s.add_argument("--speed", type=_float("--speed"), default=1.0, help="simulated seconds per second of --animate (default 1)")

    m = sub.add_parser("map", help="classify a frequency x amplitude grid: rest, rocking, overturned")
    m.add_argument("--preset", default="nozaki2009")
    m.add_argument("--model", choices=("slide", "no-slide"), default="slide")
    for name, default, unit in (("fmin", 0.1, "Hz"), ("fmax", 1.5, "Hz"), ("fstep", 0.05, "Hz"), ("amin", 5.0, "m/s^2"),
                                ("amax", 30.0, "m/s^2"), ("astep", 0.1, "m/s^2"), ("tol", 0.01, "m/s^2")):  # fmt: skip
        m.add_argument(f"--{name}", type=_float(f"--{name}"), default=default, help=f"{unit} (default {default:g})")
    m.add_argument("--duration", type=_float("--duration"), default=10.0, help="run length in s (default 10)")
    m.add_argument("--impact", help="housner, ratio:ETA or newton:E")
    m.add_argument("--pivot", choices=("free-flight", "bilateral"))
    m.add_argument("--overturn", choices=("static", "fall"), help="overturning criterion (default: the preset's, static)")
    m.add_argument("--method", choices=("adaptive", "rk4"), default="adaptive")
    m.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="NAME=VALUE")
    _sweep_options(m)
    m.add_argument("--out", help="results file (a Parquet dataset directory, e.g. map.parquet)")
    m.add_argument("--plot", help="write the classification map to FILE.png or FILE.svg")
    m.add_argument("--json", action="store_true", help="print per frequency the thresholds and islands as JSON")

    fr = sub.add_parser("fragility", help="a lognormal fragility from a suite of records at intensity levels")
    _model_options(fr, "housner-block", overturn=True)
    fr.add_argument("--records", nargs="+", metavar="PATH", help="record files or folders (required)")
    fr.add_argument("--units", help="units of the record values: g (default for .AT2), m/s2, cm/s2")
    lv = fr.add_mutually_exclusive_group()
    lv.add_argument("--pga", type=_levels("--pga"), help="target PGA values, m/s^2, e.g. 1,2,3")
    lv.add_argument("--scale", type=_levels("--scale"), help="scale factors, e.g. 0.5,1,1.5")
    fr.add_argument("--duration", type=_float("--duration"), help="run length in s (default: each record plus 5 s)")
    fr.add_argument("--outcome", default="overturned", help="overturned (default), rocked, theta:RATIO or slide:METRES")
    fr.add_argument("--out", help="results store, required (a Parquet dataset directory, e.g. frag.parquet)")
    fr.add_argument("--plot", help="write the fragility curve to FILE.png or FILE.svg")
    fr.add_argument("--json", action="store_true", help="print median, dispersion, n_runs and the fractions per level")
    _sweep_options(fr)

    sp = sub.add_parser("spectrum", help="overturning of a block under a pulse in dimensionless axes (fall criterion)")
    _model_options(sp, "housner-block", overturn=False)
    sp.add_argument("--pulse", default="one-sine", help="one-sine (default), one-cosine, cycloidal-a|b|c")
    for name, default, what in (("wmin", 1.0, "w_p / p"), ("wmax", 10.0, "w_p / p"), ("wstep", 0.5, "w_p / p"),
                                ("amin", 1.0, "a_p / (g tan alpha)"), ("amax", 10.0, "a_p / (g tan alpha)"),
                                ("astep", 0.25, "a_p / (g tan alpha)")):  # fmt: skip
        sp.add_argument(f"--{name}", type=_float(f"--{name}"), default=default, help=f"{what} (default {default:g})")
    sp.add_argument("--out", help="results store (a Parquet dataset directory)")
    sp.add_argument("--plot", help="write the spectrum to FILE.png or FILE.svg")
    sp.add_argument("--json", action="store_true", help="print the minimum overturning amplitude per ratio as JSON")
    _sweep_options(sp)

    for cmd in (s, m, fr, sp):
        cmd.add_argument("--config", metavar="CASE.toml", help="options from a TOML case file (the command line overrides it)")
    p.subcommands = {"simulate": s, "map": m, "fragility": fr, "spectrum": sp}

    r = sub.add_parser("reproduce", help="the paper's whole numerical study: sweeps, Figs. 4-10, report.md")
    r.add_argument("--out", default="rockslide-study", help="output directory (default rockslide-study)")
    r.add_argument("--quick", action="store_true", help="a coarse version in under a minute")
    _sweep_options(r)
    return p


def _model_options(p, preset, overturn):
    """The options that choose the model: preset, slide, parameters, impact, pivot (and overturning)."""
    p.add_argument("--preset", default=preset, help=f"{preset} (default), nozaki2009, housner-block or rounded-block")
    p.add_argument("--model", choices=("slide", "no-slide"), default="slide")
    p.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="NAME=VALUE",
                   help="any model parameter (repeatable)")  # fmt: skip
    p.add_argument("--impact", help="housner, ratio:ETA or newton:E")
    p.add_argument("--pivot", choices=("free-flight", "bilateral"))
    if overturn:
        p.add_argument("--overturn", choices=("static", "fall"), help="overturning criterion (default: the preset's, static)")


def _levels(name):
    def conv(text):
        try:
            vals = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected numbers separated by commas") from None
        if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected positive numbers separated by commas")
        return vals

    return conv


#: sweeps of more runs than this need --yes (a typing slip in a step can ask for millions)
GRID_LIMIT = 100_000
#: seconds one map run takes on one core, for the estimate shown with the limit
RUN_SECONDS = 0.006


def _axis_count(lo, hi, step) -> int:
    """Values of an axis ``lo, lo + step, ..., hi``, counted before it is made (0 if it is not one)."""
    if not (step > 0 and hi >= lo):
        return 0
    return math.floor((hi - lo) / step + 1e-9) + 1


def _check_size(args, n_runs: int) -> None:
    """Refuse a sweep above ``GRID_LIMIT`` runs unless ``--yes``, with its count and estimated time."""
    if n_runs > GRID_LIMIT and not args.yes:
        cores = args.workers or os.cpu_count() or 1
        hours = n_runs * RUN_SECONDS / cores / 3600.0
        raise ParameterError(
            "grid", f"{n_runs:,} runs", f"at most {GRID_LIMIT:,} runs without --yes (this one: about {hours:.3g} h on {cores} cores)"
        )


def _sweep_options(p):
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a Dask scheduler (default: local processes)")
    p.add_argument("--timeout", type=_float("--timeout"),
                   help="s a Dask sweep waits with no worker or no answer from its scheduler (default 60)")  # fmt: skip
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--overwrite", action="store_true", help="replace results written with other inputs")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.add_argument("--yes", action="store_true", help=f"run a sweep of more than {GRID_LIMIT:,} runs")


def _simulate(args) -> int:
    from . import preset, simulate

    overrides = _overrides(args)
    if args.method == "adaptive" and args.dt is not None:
        raise ParameterError("--dt", args.dt, "only with --method rk4")
    if args.method == "rk4" and args.rtol is not None:
        raise ParameterError("--rtol", args.rtol, "only with --method adaptive")
    for name in ("--out", "--plot"):
        value = getattr(args, name[2:])
        ext = ".csv" if name == "--out" else ".png"
        if value is not None and not value.lower().endswith(ext):
            raise ParameterError(name, value, f"a file name ending in {ext}")
    if args.animate is not None and not args.animate.lower().endswith((".gif", ".mp4")):
        raise ParameterError("--animate", args.animate, "a file name ending in .gif or .mp4")
    _check_outputs(args)
    for name in ("fps", "speed"):
        if not getattr(args, name) > 0:
            raise ParameterError(f"--{name}", getattr(args, name), "a number > 0")
    model = preset(args.preset, slide=args.model == "slide", **overrides)
    excitation, duration, what = _excitation(args)
    # the summary needs no time series: keep one only for a file or a picture
    series = args.out or args.plot or args.animate
    res = simulate(
        model, excitation, duration, method=args.method, rtol=args.rtol, dt=args.dt, theta0=args.theta0,
        omega0=args.omega0, save_dt=None if series else -1.0, max_steps=args.max_steps, max_events=args.max_events,
        max_wall=args.max_wall, overturned_start=args.overturned_start,
    )  # fmt: skip
    if args.out:
        res.to_csv(args.out)
    if args.plot:
        from .plot import plot_run

        plot_run(res, args.plot, title=f"{args.preset}, {args.model}, {what}")
    if args.animate:
        try:
            res.animate(args.animate, fps=args.fps, speed=args.speed)
        except ValueError as exc:
            raise ParameterError("--animate", args.animate, str(exc)) from None
    summ = res.summary()
    if args.json:
        print(_json(summ))
    else:
        _print_summary(args, summ, what, duration)
    return 0 if res.success else 1


def _json(obj) -> str:
    """Strict JSON: a non-finite number (an undefined value) is written as null."""
    from .io.store import json_safe

    return json.dumps(json_safe(obj), allow_nan=False)


def _excitation(args):
    """The excitation, the run length and a short description, from the options."""
    from . import Pulse, Record, Sine

    record_only = ("--vertical", "--units", "--record-dt", "--pga", "--scale", "--baseline")
    if args.record is None:
        for name in record_only:
            if getattr(args, name[2:].replace("-", "_")) is not None:
                raise ParameterError(name, getattr(args, name[2:].replace("-", "_")), "only with --record")
    if args.pga is not None and args.scale is not None:
        raise ParameterError("--pga", args.pga, "either --pga or --scale, not both")
    if args.record is not None:
        if args.pulse is not None:
            raise ParameterError("--pulse", args.pulse, "either --record or --pulse, not both")
        rec = Record.read(args.record, units=args.units, dt=args.record_dt, vertical=args.vertical, baseline=args.baseline)
        if args.pga is not None:
            rec = rec.scaled(pga=args.pga)
        elif args.scale is not None:
            rec = rec.scaled(args.scale)
        duration = rec.t[-1] + 5.0 if args.duration is None else args.duration
        return rec, duration, f"record {rec.name}, PGA {rec.pga:.3g} m/s$^2$"
    duration = 10.0 if args.duration is None else args.duration
    if args.pulse is not None:
        pulse = Pulse(args.pulse, args.amplitude, args.frequency, n=args.cycles, duration=args.pulse_duration)
        return pulse, duration, f"{args.pulse} pulse, A = {args.amplitude:g} m/s$^2$, f = {args.frequency:g} Hz"
    return Sine(args.amplitude, args.frequency), duration, f"A = {args.amplitude:g} m/s$^2$, f = {args.frequency:g} Hz"


def _print_summary(args, s, what, duration):
    from rich.console import Console

    c = Console()
    c.print(f"[bold]{args.preset}[/bold] ({args.model}), {what.replace('$^2$', '^2')}, {duration:g} s")
    c.print(f"status: [bold]{s['status']}[/bold]  -  {s['message']}")
    fmt = lambda v: "never" if v is None else f"{v:.4f} s"  # noqa: E731
    c.print(f"rocking from {fmt(s['t_rock'])}, overturned at {fmt(s['t_overturn'])}, first slip {fmt(s['t_first_slip'])}")
    c.print(
        f"max |theta| = {s['max_abs_theta']:.4f} rad, impacts = {s['n_impacts']}, "
        f"slip distance = {s['slip_distance']:.4f} m, max constraint residual = {s['max_constraint_residual']:.1e}"
    )
    c.print(f"energy residual = {s['energy_residual']:.1e}, slid on both sites: {'yes' if s['slid_on_both'] else 'no'}")
    if s["t_static_limit"] is not None:
        c.print(f"G passed over the pivot (static limit) first at {s['t_static_limit']:.4f} s")
    if s["t_first_negative_lam_n"] is not None:
        c.print(f"the pivot was pulled (lam_n < 0) first at {s['t_first_negative_lam_n']:.4f} s")


def _overrides(args) -> dict:
    overrides = dict(args.settings)
    if "slide" in overrides:
        raise ParameterError("--set slide", overrides["slide"], "the model chosen with --model slide|no-slide")
    if args.impact is not None:
        overrides["impact"] = args.impact
    if args.pivot is not None:
        overrides["pivot"] = args.pivot
    if getattr(args, "overturn", None) is not None:
        overrides["overturn"] = args.overturn
    return overrides


def _scheduler(args):
    """The ``--scheduler`` as given, or a Dask executor with the ``--timeout``."""
    if args.timeout is not None and not args.timeout > 0:
        raise ParameterError("--timeout", args.timeout, "a time in seconds > 0")
    if args.scheduler in (None, "local", "serial"):
        if args.timeout is not None:
            raise ParameterError("--timeout", args.timeout, "only with a Dask --scheduler")
        return args.scheduler
    import logging

    import distributed  # noqa: F401  (its loggers exist once it is imported)

    from .sweep import make_executor

    # the sweep reports a lost cluster in one line; Dask's own log (and asyncio's, for the
    # gathers it leaves behind) would add tracebacks
    for name in ["asyncio", *[n for n in logging.root.manager.loggerDict if n == "distributed" or n.startswith("distributed.")]]:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    if getattr(args, "executor", None) is None:
        args.executor = make_executor(args.scheduler, args.workers, timeout=args.timeout)
    return args.executor


def _check_workers(args):
    if args.workers is not None and args.workers < 1:
        raise ParameterError("--workers", args.workers, "a whole number >= 1")
    _check_outputs(args)


def _check_outputs(args):
    """Every output path must be writable before any work starts (nothing a run made is then lost)."""
    from pathlib import Path

    for name in ("out", "plot", "animate"):
        value = getattr(args, name, None)
        if value is None:
            continue
        target = Path(value)
        parent = target.parent if str(target.parent) else Path(".")
        if not parent.is_dir():
            raise ParameterError(f"--{name}", value, f"a path in an existing directory ({parent} does not exist)")
        if not os.access(parent, os.W_OK) or (target.exists() and not target.is_dir() and not os.access(target, os.W_OK)):
            raise ParameterError(f"--{name}", value, "a writable path")


def _map(args) -> int:
    from .io import make_progress
    from .study import run_map
    from .sweep import SweepSpec, axis

    _check_workers(args)
    if args.plot is not None and not args.plot.lower().endswith((".png", ".svg")):
        raise ParameterError("--plot", args.plot, "a file name ending in .png or .svg")
    for name in ("fmin", "amin"):
        if not getattr(args, name) > 0:
            raise ParameterError(f"--{name}", getattr(args, name), "a number > 0 (frequencies and amplitudes of a map are positive)")
    # counted before the axes exist: a huge grid is refused before it takes the memory
    _check_size(args, _axis_count(args.fmin, args.fmax, args.fstep) * _axis_count(args.amin, args.amax, args.astep))
    spec = SweepSpec(
        args.preset, args.model == "slide", _overrides(args), axis(args.fmin, args.fmax, args.fstep, "--fmin/--fmax/--fstep"),
        axis(args.amin, args.amax, args.astep, "--amin/--amax/--astep"), tol=args.tol, duration=args.duration,
        method=args.method,
    )  # fmt: skip
    progress = make_progress(quiet=args.quiet or args.json, stream=sys.stderr if args.json else sys.stdout)
    result = run_map(spec, args.out, _scheduler(args), args.workers, args.overwrite, progress, label="map")
    if args.plot:
        from .plot import plot_map

        plot_map(result, args.plot)
    if args.json:
        print(_json(result.to_json()))
    elif not args.quiet:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=f"{args.preset} ({args.model}): thresholds in m/s^2")
        for col in ("f [Hz]", "rocking", "overturning", "safe islands"):
            table.add_column(col)
        for t in result.thresholds:
            isl = ", ".join(f"{a:g}-{b:g}" for a, b in t["islands"]) or "-"
            table.add_row(f"{t['frequency']:g}", str(t["rocking_threshold"]), str(t["overturning_threshold"]), isl)
        Console().print(table)
    return _failed_status([r for r in result.rows if r["class"] == "failed"], len(result.rows))


#: exit status when every run of a sweep failed (2 is bad input, 1 a failed single run)
ALL_FAILED = 3


def _failed_status(failed, n) -> int:
    """Say on stderr how many runs failed (they count as no class); ``ALL_FAILED`` if all did."""
    if failed:
        print(f"rockslide: {len(failed)} of {n} runs failed, e.g. {failed[0].get('message')}", file=sys.stderr)
    return ALL_FAILED if n and len(failed) == n else 0


def _fragility(args) -> int:
    from .fragility import run_fragility
    from .io import make_progress

    for name in ("records", "out"):
        if getattr(args, name) is None:
            raise ParameterError(f"--{name}", None, "a value (on the command line or in the case file)")
    if (args.pga is None) == (args.scale is None):
        raise ParameterError("--pga/--scale", (args.pga, args.scale), "exactly one of --pga or --scale")
    _check_workers(args)
    if args.plot is not None and not args.plot.lower().endswith((".png", ".svg")):
        raise ParameterError("--plot", args.plot, "a file name ending in .png or .svg")
    measure, levels = ("pga", args.pga) if args.pga is not None else ("scale", args.scale)
    from .sweep.suite import record_files

    _check_size(args, len(record_files(args.records)) * len(levels))
    progress = make_progress(quiet=args.quiet or args.json, stream=sys.stderr if args.json else sys.stdout)
    fit, runs = run_fragility(
        args.preset, args.records, levels, measure, slide=args.model == "slide", overrides=_overrides(args),
        duration=args.duration, units=args.units, outcome=args.outcome, out=args.out, scheduler=_scheduler(args),
        workers=args.workers, overwrite=args.overwrite, progress=progress,
    )  # fmt: skip
    if args.plot:
        from .plot import plot_fragility

        plot_fragility(fit, args.plot, title=f"{args.preset} ({args.model}): P({args.outcome})")
    if args.json:
        print(_json(fit.as_dict()))
    elif not args.quiet:
        from rich.console import Console
        from rich.table import Table

        unit = "m/s^2" if measure == "pga" else "x"
        table = Table(title=f"{args.preset}: P({args.outcome}) = Phi(ln(x / {fit.median:.4g}) / {fit.dispersion:.3g})")
        for col in (f"{measure} [{unit}]", "runs", args.outcome, "fraction", "failed"):
            table.add_column(col)
        for x, n, z, f, nf in zip(fit.levels, fit.n, fit.z, fit.fractions, fit.n_failed, strict=True):
            table.add_row(f"{x:g}", str(int(n)), str(int(z)), f"{f:.2f}", str(int(nf)))
        Console().print(table)
    return _failed_status(runs[runs["status"] == "failed"].to_dict("records"), len(runs))


def _spectrum(args) -> int:
    from .io import make_progress
    from .study import spectrum
    from .sweep import axis
    from .sweep.spectrum import SpectrumSpec

    _check_workers(args)
    if args.plot is not None and not args.plot.lower().endswith((".png", ".svg")):
        raise ParameterError("--plot", args.plot, "a file name ending in .png or .svg")
    overrides = _overrides(args)
    _check_size(args, _axis_count(args.wmin, args.wmax, args.wstep) * _axis_count(args.amin, args.amax, args.astep))
    spec = SpectrumSpec(args.preset, args.model == "slide", overrides, args.pulse,
                        axis(args.wmin, args.wmax, args.wstep, "--wmin/--wmax/--wstep"),
                        axis(args.amin, args.amax, args.astep, "--amin/--amax/--astep"))  # fmt: skip
    from .model import preset as make_preset

    make_preset(args.preset, slide=args.model == "slide", **overrides)  # bad parameters fail before any run
    progress = make_progress(quiet=args.quiet or args.json, stream=sys.stderr if args.json else sys.stdout)
    result = spectrum(spec, args.out, _scheduler(args), args.workers, args.overwrite, progress)
    if args.plot:
        from .plot import plot_spectrum

        plot_spectrum(result, args.plot)
    if args.json:
        print(_json(result.to_json()))
    elif not args.quiet:
        from rich.console import Console

        c = Console()
        for r, a in result.minimum_overturning().items():
            c.print(f"w_p/p = {r:g}: minimum overturning a_p/(g tan alpha) = {a if a is not None else 'none in range'}")
        c.print(f"{len(result.safe())} safe points above the minimum")
    return _failed_status([r for r in result.rows if r["class"] == "failed"], len(result.rows))


def _reproduce(args) -> int:
    from .study import reproduce

    _check_workers(args)
    out = reproduce(args.out, args.quick, _scheduler(args), args.workers, args.overwrite, args.quiet)
    if not args.quiet:
        from rich.console import Console

        c = Console()
        for line in out["checks"]:
            c.print(line, markup=False)
        c.print(f"wrote {len(out['figures'])} figures, the data and report.md to {args.out} in {out['timings']['total']:.1f} s")
    return 0 if all(line.startswith("- HOLDS") for line in out["checks"]) else 1


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if getattr(args, "config", None):
            from .io.case import load_case

            sub = parser.subcommands[args.command]
            sub.set_defaults(**load_case(args.config, sub))
            args = parser.parse_args(argv)
        if args.command == "simulate":
            return _simulate(args)
        if args.command == "map":
            return _map(args)
        if args.command == "fragility":
            return _fragility(args)
        if args.command == "spectrum":
            return _spectrum(args)
        if args.command == "reproduce":
            return _reproduce(args)
    except ParameterError as exc:
        print(f"rockslide: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"rockslide: error: {exc}", file=sys.stderr)
        return 2
    except SweepError as exc:
        print(f"rockslide: error: {exc}", file=sys.stderr)
        return EXIT_SWEEP
    except KeyboardInterrupt:
        kept = "; the finished runs are kept in --out (the same command resumes)" if getattr(args, "out", None) else ""
        print(f"rockslide: stopped (Ctrl-C){kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if getattr(args, "executor", None) is not None:
            args.executor.close()
    return 2


def run() -> None:
    """The ``rockslide`` command: :func:`main`, then the process ends with its status.

    The objects made by the package's import (NumPy's, Numba's, the
    package's modules) are moved out of the collector's reach first: they
    last as long as the process, and walking them again and again took
    about 0.1 s of a 1-s command.
    The interpreter's own teardown (freeing every module and compiled
    function one by one) takes 0.15-0.4 s and keeps nothing, so it is
    skipped: what a normal exit does that matters is done here first, in
    its order (threads not daemonic joined with their shutdown hooks, as
    the interpreter's ``threading._shutdown`` does; the exit handlers; the
    output streams flushed).
    """
    # what the import made lives as long as the process: frozen, no collection walks it again
    gc.freeze()
    code = main()
    threading._shutdown()  # type: ignore[attr-defined]
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed stream, or a reader gone (``| head``), takes no more
            pass
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
