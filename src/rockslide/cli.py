"""Command-line interface: ``rockslide simulate`` (a thin layer over the API)."""

from __future__ import annotations

import argparse
import json
import math
import sys

from .errors import ParameterError


class _Parser(argparse.ArgumentParser):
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


def _setting(text):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected NAME=VALUE")
    try:
        return name.strip(), float(value)
    except ValueError:
        return name.strip(), value.strip()


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rockslide", description="Rocking, sliding and overturning of a rigid body on a shaking base.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("simulate", help="one run under a sinusoidal base acceleration")
    s.add_argument("--preset", default="nozaki2009", help="nozaki2009 (default) or housner-block")
    s.add_argument("--model", choices=("slide", "no-slide"), default="slide")
    s.add_argument("--amplitude", type=_float("--amplitude"), default=11.0, help="A in m/s^2 (default 11)")
    s.add_argument("--frequency", type=_float("--frequency"), default=1.2, help="f in Hz (default 1.2)")
    s.add_argument("--duration", type=_float("--duration"), default=10.0, help="run length in s (default 10)")
    s.add_argument("--theta0", type=_float("--theta0"), default=0.0, help="initial tilt, rad")
    s.add_argument("--omega0", type=_float("--omega0"), default=0.0, help="initial angular velocity, rad/s")
    s.add_argument("--impact", help="housner or ratio:ETA")
    s.add_argument("--pivot", choices=("free-flight", "bilateral"))
    s.add_argument("--method", choices=("adaptive", "rk4"), default="adaptive")
    s.add_argument("--dt", type=_float("--dt"), help="rk4 step, s (default 1e-6)")
    s.add_argument("--rtol", type=_float("--rtol"), help="adaptive relative tolerance (default 1e-9)")
    s.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="NAME=VALUE",
                   help="any model parameter, repeatable")  # fmt: skip
    s.add_argument("--out", help="write the time series to FILE.csv")
    s.add_argument("--plot", help="write theta(t), s1(t), lam_n, lam_t to FILE.png")
    s.add_argument("--json", action="store_true", help="print summary() as one JSON object")
    return p


def _simulate(args) -> int:
    from . import Sine, preset, simulate

    overrides = dict(args.settings)
    if args.impact is not None:
        overrides["impact"] = args.impact
    if args.pivot is not None:
        overrides["pivot"] = args.pivot
    if args.method == "adaptive" and args.dt is not None:
        raise ParameterError("--dt", args.dt, "only with --method rk4")
    if args.method == "rk4" and args.rtol is not None:
        raise ParameterError("--rtol", args.rtol, "only with --method adaptive")
    for name in ("--out", "--plot"):
        value = getattr(args, name[2:])
        ext = ".csv" if name == "--out" else ".png"
        if value is not None and not value.lower().endswith(ext):
            raise ParameterError(name, value, f"a file name ending in {ext}")
    model = preset(args.preset, slide=args.model == "slide", **overrides)
    res = simulate(
        model, Sine(args.amplitude, args.frequency), args.duration, method=args.method, rtol=args.rtol, dt=args.dt,
        theta0=args.theta0, omega0=args.omega0,
    )  # fmt: skip
    if args.out:
        res.to_csv(args.out)
    if args.plot:
        from .plot import plot_run

        plot_run(res, args.plot, title=f"{args.preset}, {args.model}, A = {args.amplitude:g} m/s$^2$, f = {args.frequency:g} Hz")
    summ = res.summary()
    if args.json:
        print(json.dumps(summ))
    else:
        _print_summary(args, summ)
    return 0 if res.success else 1


def _print_summary(args, s):
    from rich.console import Console

    c = Console()
    c.print(f"[bold]{args.preset}[/bold] ({args.model}), A = {args.amplitude:g} m/s^2, f = {args.frequency:g} Hz, {args.duration:g} s")
    c.print(f"status: [bold]{s['status']}[/bold]  -  {s['message']}")
    fmt = lambda v: "never" if v is None else f"{v:.4f} s"  # noqa: E731
    c.print(f"rocking from {fmt(s['t_rock'])}, overturned at {fmt(s['t_overturn'])}, first slip {fmt(s['t_first_slip'])}")
    c.print(
        f"max |theta| = {s['max_abs_theta']:.4f} rad, impacts = {s['n_impacts']}, "
        f"slip distance = {s['slip_distance']:.4f} m, max constraint residual = {s['max_constraint_residual']:.1e}"
    )
    if s["t_first_negative_lam_n"] is not None:
        c.print(f"the pivot was pulled (lam_n < 0) first at {s['t_first_negative_lam_n']:.4f} s")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "simulate":
            return _simulate(args)
    except ParameterError as exc:
        print(f"rockslide: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"rockslide: error: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
