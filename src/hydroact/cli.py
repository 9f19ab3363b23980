"""The ``hydroact`` command: presets, resolved configurations, simulations.

Every user error (bad file, bad key, bad unit, non-physical value, failed
simulation) is reported as one line on stderr starting with ``error:``, with
exit code 2 and no traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, NoReturn, Sequence

__all__ = ["main", "build_parser", "metrics_table"]

#: Display of each metric in the table: (label, unit, factor applied to the SI value).
_METRIC_DISPLAY: dict[str, tuple[str, str, float]] = {
    "rise_time": ("rise time (10-90 %)", "ms", 1e3),
    "overshoot": ("overshoot", "%", 1.0),
    "settling_time": ("settling time (2 %)", "ms", 1e3),
    "steady_state_error": ("steady-state error", "mm", 1e3),
    "peak_time": ("peak time", "ms", 1e3),
    "max_disturbance_force": ("max disturbance force (actuator)", "N", 1.0),
    "max_disturbance_force_load": ("max disturbance force (load)", "N", 1.0),
    "max_force_change_after_start": ("max force change after the start", "N", 1.0),
    "peak_pressure_1": ("peak pressure, chamber 1", "MPa", 1e-6),
    "peak_pressure_2": ("peak pressure, chamber 2", "MPa", 1e-6),
    "energy_supply": ("energy from the supply", "J", 1.0),
    "energy_throttle_s1": ("energy throttled, supply->1", "J", 1.0),
    "energy_throttle_r1": ("energy throttled, 1->return", "J", 1.0),
    "energy_throttle_s2": ("energy throttled, supply->2", "J", 1.0),
    "energy_throttle_r2": ("energy throttled, 2->return", "J", 1.0),
    "energy_throttle_total": ("energy throttled, total", "J", 1.0),
}

#: SI unit of each metric, written with the JSON output.
METRIC_UNITS = {
    "rise_time": "s", "overshoot": "%", "settling_time": "s", "steady_state_error": "m", "peak_time": "s",
    "max_disturbance_force": "N", "max_disturbance_force_load": "N", "max_force_change_after_start": "N",
    "peak_pressure_1": "Pa",
    "peak_pressure_2": "Pa", "energy_supply": "J", "energy_throttle_s1": "J", "energy_throttle_r1": "J",
    "energy_throttle_s2": "J", "energy_throttle_r2": "J", "energy_throttle_total": "J",
}

_EXPERIMENT_CHOICES = ("step", "disturbance", "square")


class UserError(Exception):
    """An error caused by the user's input: reported in one line, exit code 2."""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _fail(message: str) -> NoReturn:
    sys.stderr.write(f"error: {_one_line(message)}\n")
    raise SystemExit(2)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``error: ...``) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        _fail(f"{message} (see '{self.prog} --help')")


def _version() -> str:
    from . import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hydroact`` command."""
    parser = _Parser(
        prog="hydroact",
        description="Hydraulic actuator design toolkit: the generic actuator model of Wells et al. (1990).",
        epilog="Run 'hydroact COMMAND --help' for the options of each command.",
    )
    parser.add_argument("--version", action="version", version=f"hydroact {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("presets", help="list the bundled presets",
                       description="List the bundled presets, each with its source note.")
    p.set_defaults(func=_cmd_presets)

    set_help = ("change one parameter, e.g. --set accumulator_1.stiffness='2e5 N/m' or "
                "--set experiment.step.amplitude='5 mm'; repeatable. Plain numbers are SI.")

    p = sub.add_parser("config", help="show a resolved configuration",
                       description="Work with configuration files (TOML).")
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", parser_class=_Parser)
    csub.required = True
    show = csub.add_parser("show", help="print the complete resolved configuration with units",
                           description="Print the complete resolved configuration (every parameter, with "
                                       "readable units) of a preset or TOML file; the output is itself a "
                                       "valid configuration file that loads back to the same actuator.")
    show.add_argument("config", nargs="?", default="default", metavar="PRESET|FILE",
                      help="a preset name or a TOML file (default: the default preset)")
    show.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=set_help)
    show.set_defaults(func=_cmd_config_show)

    p = sub.add_parser("simulate", help="simulate an experiment and print its metrics",
                       description="Simulate one experiment on a preset or a TOML configuration and print "
                                   "the metrics (rise time, overshoot, disturbance force, peak pressures, "
                                   "energy). Without FILE or --preset, the default preset is used.")
    p.add_argument("config", nargs="?", default=None, metavar="FILE", help="a TOML configuration file")
    p.add_argument("--preset", default=None, metavar="NAME", help="a bundled preset (see 'hydroact presets')")
    p.add_argument("--experiment", "-e", default="step", choices=_EXPERIMENT_CHOICES,
                   help="the experiment to run (default: step)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=set_help)
    p.add_argument("--out", default=None, metavar="DIR", type=Path,
                   help="write timeseries.csv, metrics.json, config.toml and figure.png to DIR")
    p.add_argument("--json", action="store_true",
                   help="print the metrics (SI units) as one JSON object on stdout, and nothing else")
    p.set_defaults(func=_cmd_simulate)

    from .studies.sweep_cli import add_sweep_parser  # the sweep engine registers its own options

    add_sweep_parser(sub, set_help)

    from .studies.design_cli import add_design_parsers  # design and paper register their own options

    add_design_parsers(sub, set_help)
    return parser


# --------------------------------------------------------------------------- commands

def _cmd_presets(args: argparse.Namespace) -> int:
    from .config import preset_names, preset_source

    names = preset_names()
    width = max(len(n) for n in names)
    for n in names:
        print(f"{n:<{width}}  {preset_source(n)}")
    return 0


def _cmd_config_show(args: argparse.Namespace) -> int:
    from .config import read_config

    cfg = read_config(args.config, args.overrides)
    sys.stdout.write(cfg.to_toml())
    return 0


def _fmt(value: float, factor: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    v = value * factor
    return f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.4g}"


def metrics_table(metrics: dict[str, float]) -> str:
    """The metrics as an aligned text table with readable units."""
    rows = []
    for key, value in metrics.items():
        label, unit, factor = _METRIC_DISPLAY.get(key) or _guess_display(key)
        if unit == "N" and isinstance(value, float) and abs(value) >= 1e3:
            unit, factor = "kN", 1e-3
        shown = _fmt(value, factor)
        rows.append((label, shown, "" if shown == "n/a" else unit))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return "\n".join(f"{a:<{w0}}  {b:>{w1}} {c}".rstrip() for a, b, c in rows)


def _guess_display(key: str) -> tuple[str, str, float]:
    """Display of a metric this table does not know yet, from its name."""
    for word, unit, factor in (("pressure", "MPa", 1e-6), ("force", "N", 1.0), ("energy", "J", 1.0),
                               ("time", "ms", 1e3)):
        if word in key:
            return key.replace("_", " "), unit, factor
    return key.replace("_", " "), "", 1.0


def _si_unit(key: str) -> str:
    if key in METRIC_UNITS:
        return METRIC_UNITS[key]
    unit = _guess_display(key)[1]
    return {"MPa": "Pa", "ms": "s"}.get(unit, unit)


def _jsonable(metrics: dict[str, float]) -> dict[str, float | None]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else float(v)) for k, v in metrics.items()}


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .config import preset_names, read_config
    from .simulate import simulate

    if args.config is not None and args.preset is not None:
        raise UserError("give either FILE or --preset, not both")
    if args.preset is not None:
        if args.preset not in preset_names():
            from .config import preset_path

            preset_path(args.preset)  # raises the unknown-preset error with suggestions
        source, preset, config = args.preset, args.preset, None
    elif args.config is not None:
        source, preset, config = args.config, None, args.config
        if not Path(args.config).exists() and args.config in preset_names():
            preset, config = args.config, None
    else:
        source, preset, config = "default", "default", None
    cfg = read_config(source, args.overrides)
    exp = cfg.experiments[args.experiment]
    try:
        result = simulate(cfg.actuator, exp)
    except Exception as exc:
        from .model.assembly import SteadyStateError
        from .result import SimulationError

        if isinstance(exc, (SteadyStateError, SimulationError)):
            raise UserError(f"{cfg.actuator.name!r}, {args.experiment} experiment: {exc}") from None
        raise
    metrics = result.metrics()
    report: dict[str, Any] = {
        "preset": preset,
        "config": config,
        "actuator": cfg.actuator.name,
        "experiment": args.experiment,
        "overrides": list(args.overrides),
        "metrics": _jsonable(metrics),
        "units": {k: _si_unit(k) for k in metrics},
    }
    written: list[Path] = []
    if args.out is not None:
        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        result.to_dataframe().to_csv(out / "timeseries.csv", index=False)
        (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        (out / "config.toml").write_text(cfg.to_toml(), encoding="utf-8")
        result.plot(out / "figure.png")
        written = [out / n for n in ("timeseries.csv", "metrics.json", "config.toml", "figure.png")]
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    label = preset if preset is not None else config
    print(f"{cfg.actuator.name} ({label}), {args.experiment} experiment, {exp.duration * 1e3:g} ms simulated")
    print(metrics_table(metrics))
    for p in written:
        print(f"wrote {p}")
    return 0


# --------------------------------------------------------------------------- entry point

def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hydroact`` command; returns the exit code (2 for user errors)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from .components import ParameterError
    from .config import ConfigError
    from .units import UnitError

    try:
        return int(args.func(args))
    except (UserError, ConfigError, ParameterError, UnitError) as exc:
        _fail(str(exc))
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        _fail(f"cannot write output{where}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
