"""The ``hydroact fit`` command: estimate parameters from measured responses, validate on held-out data."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from .common import (
    add_out_arguments,
    add_set_argument,
    add_source_arguments,
    announce_compilation,
    prepare_out,
    resolve_source,
)

__all__ = ["cmd_fit", "register"]

_FREE_HELP = ("a parameter to estimate: KEY=LOWER:START:UPPER[:log][:per-set], e.g. "
              "--free 'fluid.bulk_modulus=0.5 GPa:1 GPa:2 GPa:log'; 'per-set' gives each data set its own value "
              "(and the consistency check); lag.CHANNEL (e.g. lag.x) is a first-order sensor time constant. "
              "Repeatable.")


def register(sub: Any) -> None:
    """Register ``fit`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser(
        "fit", help="fit parameters to measured responses and validate them",
        description="Weighted least squares of simulated against measured responses (CSV files with units in "
                    "the header, e.g. 'x [mm]', or in a sidecar FILE.toml). The position command comes from the "
                    "data's x_command column, or from --experiment. Data sets are numbered 1, 2, ... in the order "
                    "of --data, then --validate.")
    add_source_arguments(p)
    add_set_argument(p)
    p.add_argument("--data", action="append", default=[], metavar="CSV", required=True,
                   help="a measured response to fit (repeatable)")
    p.add_argument("--validate", action="append", default=[], metavar="CSV",
                   help="a held-out response: run with the fitted values, not fitted (repeatable)")
    p.add_argument("--set-for", action="append", nargs=2, default=[], metavar=("N", "KEY=VALUE"),
                   help="a configuration difference of data set N only, e.g. --set-for 1 accumulator_1.present=false")
    p.add_argument("--free", action="append", default=[], metavar="SPEC", required=True, help=_FREE_HELP)
    p.add_argument("--like", type=int, default=1, metavar="N",
                   help="with per-set parameters: the fitted set whose values the held-out sets use (default 1)")
    p.add_argument("--channels", default=None, metavar="LIST",
                   help="channels to fit, comma-separated (default: every measured channel)")
    p.add_argument("--noise", action="append", default=[], metavar="CHANNEL=VALUE",
                   help="noise level of a channel, e.g. --noise 'x=5 um' (default: estimated from the data)")
    p.add_argument("--lag", action="append", default=[], metavar="CHANNEL=VALUE",
                   help="a known first-order sensor time constant, e.g. --lag 'x=1 ms'")
    p.add_argument("--weighting", choices=("noise", "range"), default="noise",
                   help="divide residuals by each channel's noise level (default) or by its range")
    p.add_argument("--loss", choices=("linear", "soft_l1", "huber", "cauchy", "arctan"), default="linear",
                   help="least-squares loss; the robust ones discount outliers beyond --f-scale")
    p.add_argument("--f-scale", type=float, default=1.0, help="residual size (in weights) for a robust loss")
    p.add_argument("--starts", type=int, default=1, help="number of starts (extra ones spread over the bounds)")
    p.add_argument("--seed", type=int, default=0, help="seed of the extra starts")
    p.add_argument("--max-evaluations", type=int, default=200, metavar="N",
                   help="residual evaluations per start (default 200, at most 100000); a start that needs more "
                        "is refused as not converged")
    p.add_argument("--initial", choices=("steady", "data", "config"), default="steady",
                   help="where each run starts: at rest at the measured first position (default; for data recorded "
                        "from rest), from the state measured in the first samples (data: position, velocity, "
                        "pressures), or as the configuration's [initial] table says (config)")
    p.add_argument("--initial-samples", type=int, default=5, metavar="N",
                   help="first samples that give the measured start (default 5)")
    p.add_argument("--experiment", "-e", choices=("step", "square"), default=None,
                   help="drive the runs by this experiment table of the configuration instead of x_command")
    p.add_argument("--nan", choices=("refuse", "interpolate"), default="refuse",
                   help="empty cells inside a column: refuse (default) or interpolate in time")
    p.add_argument("--jacobian", choices=("serial", "batch"), default="serial",
                   help="finite-difference runs in sequence (default) or in parallel")
    add_out_arguments(p, "fit.json, fitted_N.toml, overlay/residual figures and report.html")
    p.add_argument("--json", action="store_true", help="print fit.json on stdout and nothing else")
    p.set_defaults(func=cmd_fit)


def _pairs(items: list[str], option: str, unit_of: Any) -> dict[str, float]:
    from ..units import UnitError, parse_value

    out: dict[str, float] = {}
    for item in items:
        ch, eq, val = item.partition("=")
        ch = ch.strip()
        if not eq or not ch or not val.strip():
            raise UserError(f"{option} {item!r}: expected CHANNEL=VALUE, e.g. {option} 'x=5 um'")
        try:
            out[ch] = parse_value(val.strip(), unit_of(ch), f"{option} {ch}")
        except UnitError as exc:
            raise UserError(str(exc)) from None
    return out


def _set_overrides(pairs: list[list[str]], n_sets: int) -> dict[int, list[str]]:
    out: dict[int, list[str]] = {}
    for n, kv in pairs:
        try:
            i = int(n)
        except ValueError:
            raise UserError(f"--set-for {n!r}: N must be a data set number (1..{n_sets})") from None
        if not 1 <= i <= n_sets:
            raise UserError(f"--set-for {i}: no such data set (there are {n_sets}: --data then --validate)")
        out.setdefault(i - 1, []).append(kv)
    return out


def _clean(v: Any) -> Any:
    """JSON-ready: non-finite floats become null, tuples lists."""
    import math

    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def _progress(quiet: bool) -> Any:
    if quiet:
        return None
    tty = sys.stderr.isatty()

    def report(n: int, cost: float) -> None:
        text = f"fit: evaluation {n}, cost {cost:.6g}" if math.isfinite(cost) else f"fit: evaluation {n}, run failed"
        sys.stderr.write(("\r" + text + "   ") if tty else text + "\n")
        sys.stderr.flush()
    return report


def _figures(out: Path, k: int, ps: Any, res: Any, lag: dict[str, float], what: str) -> list[tuple[str, Path]]:
    """Overlay and residual figures of data set number ``k``."""
    from ..fit.outputs import plot_set

    return [(f"data set {ps.label} ({what}): measured and simulated",
             plot_set(ps, res, lag, out / f"overlay_{k}.png", f"{ps.label}: {what}")),
            (f"data set {ps.label} ({what}): residuals",
             plot_set(ps, res, lag, out / f"residuals_{k}.png", f"{ps.label}: residuals", "residuals"))]


def cmd_fit(args: argparse.Namespace) -> int:
    """Run ``hydroact fit``: read the data, fit, print the tables, write the files.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code (0).
    """
    from ..config import read_config
    from ..fit import FitOptions, FitSet, fit, parse_free, read_data, validate
    from ..fit.data import CHANNELS
    from ..fit.outputs import (
        consistency_table,
        fitted_toml,
        parameter_table,
        quality_table,
        write_report,
    )

    source, _, _ = resolve_source(args.config, args.preset)
    prepare_out(args.out, args.overwrite)
    files = list(args.data) + list(args.validate)
    per_set = _set_overrides(args.set_for, len(files))
    configs = [read_config(source, list(args.overrides) + per_set.get(i, [])) for i in range(len(files))]

    def unit_of(ch: str) -> str:
        if ch not in CHANNELS or ch == "t":
            raise UserError(f"unknown channel {ch!r} (known: {', '.join(c for c in CHANNELS if c != 't')})")
        return CHANNELS[ch]

    noise = _pairs(args.noise, "--noise", unit_of)
    def lag_unit(ch: str) -> str:
        unit_of(ch)  # a known channel
        return "s"

    lags = _pairs(args.lag, "--lag", lag_unit)
    channels = None if args.channels is None else tuple(c.strip() for c in args.channels.split(",") if c.strip())
    sets = []
    for i, (f, cfg) in enumerate(zip(files, configs)):
        data = read_data(f, nan=args.nan)
        exp = None if args.experiment is None else cfg.experiment(args.experiment)
        sets.append(FitSet(data, cfg.actuator, experiment=exp, channels=channels,
                           noise={c: v for c, v in noise.items() if c in data.channels},
                           lags={c: v for c, v in lags.items() if c in data.channels},
                           name=f"{i + 1}:{Path(f).stem}"))
    n_fit = len(args.data)
    announce_compilation()
    free = [parse_free(s, configs[0].actuator) for s in args.free]
    options = FitOptions(weighting=args.weighting, loss=args.loss, f_scale=args.f_scale, starts=args.starts,
                         seed=args.seed, initial=args.initial, initial_samples=args.initial_samples,
                         jacobian=args.jacobian, max_evaluations=args.max_evaluations,
                         progress=_progress(args.json))
    result = fit(sets[:n_fit], free, options)
    if not args.json:
        sys.stderr.write("\n" if sys.stderr.isatty() else "")
    like = None
    if any(p.set is not None for p in result.parameters):
        if not 1 <= args.like <= n_fit:
            raise UserError(f"--like {args.like}: no such fitted data set (1..{n_fit})")
        like = args.like - 1
    validation = validate(result, sets[n_fit:], like=like, options=options) if files[n_fit:] else None
    argv = sys.argv[1:]
    command = "hydroact " + " ".join(shlex.quote(a) for a in argv) if argv[:1] == ["fit"] else "hydroact fit"
    report = {"command": command, "data": list(args.data), "validate": list(args.validate),
              "free": list(args.free), "options": {k: getattr(options, k) for k in (
                  "weighting", "loss", "f_scale", "starts", "seed", "initial", "initial_samples", "jacobian")}}
    report |= result.to_dict()
    if validation is not None:
        report["validation"] = [q.__dict__ for q in validation.quality]
    text = json.dumps(_clean(report), indent=2, allow_nan=False)
    act = result.actuators[0]
    written: list[Path] = []
    if args.out is not None:
        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        (out / "fit.json").write_text(text + "\n", encoding="utf-8")
        written.append(out / "fit.json")
        figures: list[tuple[str, Path]] = []
        for i, (ps, res, lag) in enumerate(zip(result.sets, result.results, result.lags)):
            toml = out / f"fitted_{i + 1}.toml"
            toml.write_text(fitted_toml(result.actuators[i], configs[i].experiments, result, ps.label),
                            encoding="utf-8")
            written.append(toml)
            figures += _figures(out, i + 1, ps, res, lag, "fitted")
        if validation is not None:
            for j, (ps, res, lag) in enumerate(zip(validation.sets, validation.results, validation.lags)):
                figures += _figures(out, n_fit + j + 1, ps, res, lag, "held out, predicted")
        written += [f for _, f in figures]
        written.append(write_report(out / "report.html", result, act, validation, figures, command))
    if args.json:
        sys.stdout.write(text + "\n")
        return 0
    print(f"fitted {len(free)} parameter(s) to {n_fit} data set(s) in {result.wall_time:.1f} s "
          f"({result.evaluations} evaluations; {result.message})")
    print()
    if result.intervals_in_doubt:
        print("the intervals below are in doubt: the residuals are not like the noise (see the warnings)")
    print(parameter_table(result, act))
    print()
    print(quality_table(result.quality))
    cons = consistency_table(result, act)
    if cons:
        print()
        print("consistency between data sets (difference within its 95 % interval?)")
        print(cons)
    if validation is not None:
        print()
        print("validation on held-out data")
        print(quality_table(validation.quality))
    for w in result.warnings:
        print(f"warning: {w}")
    for p in written:
        print(f"wrote {p}")
    return 0
