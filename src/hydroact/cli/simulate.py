"""The ``hydroact simulate`` command: one experiment on one configuration, its metrics."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from .common import (
    add_out_arguments,
    add_set_argument,
    add_source_arguments,
    announce_compilation,
    one_line,
    positive_int,
    prepare_out,
    resolve_source,
)

__all__ = ["METRIC_UNITS", "cmd_simulate", "metrics_table", "register"]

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
    "energy_throttle_total": ("energy throttled, total (valves and reliefs)", "J", 1.0),
    "energy_relief_1": ("energy lost in relief valve 1", "J", 1.0),
    "energy_relief_2": ("energy lost in relief valve 2", "J", 1.0),
    "energy_relief_supply": ("energy lost in the supply relief", "J", 1.0),
    "energy_pump": ("energy from the pump (hydraulic work)", "J", 1.0),
    "accumulator_travel_1": ("accumulator 1 travel used", "mm", 1e3),
    "accumulator_travel_fraction_1": ("accumulator 1 share of its travel", "%", 1e2),
    "accumulator_travel_2": ("accumulator 2 travel used", "mm", 1e3),
    "accumulator_travel_fraction_2": ("accumulator 2 share of its travel", "%", 1e2),
    "accumulator_stop_time_1": ("accumulator 1 time on its upper stop", "ms", 1e3),
    "accumulator_stop_time_2": ("accumulator 2 time on its upper stop", "ms", 1e3),
    "piston_stop_time": ("piston time on an end stop", "ms", 1e3),
    "min_pressure_1": ("lowest pressure, chamber 1", "MPa", 1e-6),
    "min_pressure_2": ("lowest pressure, chamber 2", "MPa", 1e-6),
    "cavitation_time": ("time cavitating (either chamber)", "ms", 1e3),
}

#: SI unit of each metric, written with the JSON output.
METRIC_UNITS = {
    "rise_time": "s", "overshoot": "%", "settling_time": "s", "steady_state_error": "m", "peak_time": "s",
    "max_disturbance_force": "N", "max_disturbance_force_load": "N", "max_force_change_after_start": "N",
    "peak_pressure_1": "Pa",
    "peak_pressure_2": "Pa", "energy_supply": "J", "energy_throttle_s1": "J", "energy_throttle_r1": "J",
    "energy_throttle_s2": "J", "energy_throttle_r2": "J", "energy_throttle_total": "J",
    "accumulator_travel_1": "m", "accumulator_travel_2": "m", "accumulator_travel_fraction_1": "1",
    "accumulator_travel_fraction_2": "1", "accumulator_stop_time_1": "s", "accumulator_stop_time_2": "s",
    "piston_stop_time": "s", "min_pressure_1": "Pa", "min_pressure_2": "Pa", "cavitation_time": "s", "settled": "",
    "energy_relief_1": "J", "energy_relief_2": "J", "energy_relief_supply": "J", "energy_pump": "J",
}

#: A gas accumulator's travel is its fluid volume: (label, unit, factor) and SI unit of those metrics.
_GAS_DISPLAY: dict[str, tuple[str, str, float, str]] = {
    "accumulator_travel_{i}": ("accumulator {i} fluid volume taken in", "cm^3", 1e6, "m^3"),
    "accumulator_travel_fraction_{i}": ("accumulator {i} share of its fluid volume", "%", 1e2, "1"),
    "accumulator_stop_time_{i}": ("accumulator {i} time at its largest fluid volume", "ms", 1e3, "s"),
}


def _gas_keys(actuator: Any) -> dict[str, tuple[str, str, float, str]]:
    """The display of the travel metrics of ``actuator``'s gas accumulators (none without an actuator)."""
    out = {}
    for i in (1, 2):
        if actuator is not None and hasattr(getattr(actuator, f"accumulator_{i}"), "precharge_pressure"):
            for key, (label, unit, factor, si) in _GAS_DISPLAY.items():
                out[key.format(i=i)] = (label.format(i=i), unit, factor, si)
    return out

_EXPERIMENT_CHOICES = ("step", "disturbance", "square")
#: ``--solver`` names (lower case) of the option classes of :mod:`hydroact.simulate`, and ``auto``.
SOLVERS = ("auto", "rodas4", "rodas5p", "tsit5rodas4", "ros34pw2")
#: ``--solver auto`` takes Rodas5P at this rtol and tighter (bench/work_precision.py: 0.64-0.90x Rodas4's
#: time at rtol 1e-7 .. 1e-8 on every workload; at the default 1e-6 it would change every default run).
AUTO_RODAS5P_RTOL = 1e-7


def register(sub: Any) -> None:
    """Register ``simulate`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("simulate", help="simulate an experiment and print its metrics",
                       description="Simulate one experiment on a preset or a TOML configuration and print "
                                   "the metrics (rise time, overshoot, disturbance force, peak pressures, "
                                   "energy). Without FILE or --preset, the default preset is used.")
    add_source_arguments(p)
    p.add_argument("--experiment", "-e", default="step", choices=_EXPERIMENT_CHOICES,
                   help="the experiment to run (default: step)")
    add_set_argument(p)
    add_out_arguments(p, "timeseries.csv (its units in timeseries.csv.toml), metrics.json, config.toml and figure.png")
    p.add_argument("--json", action="store_true",
                   help="print the metrics (SI units) as one JSON object on stdout, and nothing else")
    p.add_argument("--max-steps", type=positive_int("--max-steps"), default=None, metavar="N",
                   help="the solver's step budget (default 200000); raise it for long runs, e.g. a 1000 s "
                        "square wave")
    p.add_argument("--rtol", default=None, metavar="TOL", help="relative tolerance of the solver (default 1e-6)")
    p.add_argument("--solver", default="auto", choices=SOLVERS,
                   help=f"the integrator (default auto: Rodas5P at --rtol {AUTO_RODAS5P_RTOL:g} and tighter, where "
                        "it measured 0.6-0.9x Rodas4's time, else Rodas4)")
    p.add_argument("--check-convergence", action="store_true",
                   help="rerun at a tenth of the tolerance and report how much each metric changed")
    p.set_defaults(func=cmd_simulate)


def _rtol(text: str | None) -> float:
    from ..simulate import Rodas4

    if text is None:
        return Rodas4().rtol
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"--rtol: {text!r} is not a number") from None
    if not 1e-13 <= value < 1.0:
        raise UserError(f"--rtol: {text} must lie in [1e-13, 1)")
    return value


def _solver(name: str, rtol: float, max_steps: int | None) -> Any:
    """The option object of ``--solver name`` at ``rtol`` (and ``--max-steps``)."""
    from ..simulate import Rodas4, Rodas5P, Ros34PW2, Tsit5Rodas4

    if name == "auto":
        name = "rodas5p" if rtol <= AUTO_RODAS5P_RTOL else "rodas4"
    kind = {"rodas4": Rodas4, "rodas5p": Rodas5P, "tsit5rodas4": Tsit5Rodas4, "ros34pw2": Ros34PW2}[name]
    return kind(rtol=rtol, **({} if max_steps is None else {"max_steps": max_steps}))


def _fmt(value: float, factor: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    v = value * factor
    return f"{v:.0f}" if abs(v) >= 1e4 else f"{v:.4g}"


def metrics_table(metrics: dict[str, float], actuator: Any = None) -> str:
    """The metrics as an aligned text table with readable units.

    Parameters
    ----------
    metrics : dict
        Metric name -> value (SI units).
    actuator : Actuator, optional
        The simulated actuator: a gas accumulator's travel metrics are fluid volumes (cm^3), not
        displacements (mm).

    Returns
    -------
    str
        One line per metric: label, value and unit.
    """
    gas = _gas_keys(actuator)
    rows = []
    for key, value in metrics.items():
        if key == "settled":
            rows.append(("at rest at the end", _yes_no(value), ""))
            continue
        if key == "peak_time" and not metrics.get("overshoot", 0.0) > 0.0:
            continue  # no overshoot: no peak to time
        label, unit, factor = gas[key][:3] if key in gas else (_METRIC_DISPLAY.get(key) or _guess_display(key))
        if unit == "N" and isinstance(value, float) and abs(value) >= 1e3:
            unit, factor = "kN", 1e-3
        shown = _fmt(value, factor)
        rows.append((label, shown, "" if shown == "n/a" else unit))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    return "\n".join(f"{a:<{w0}}  {b:>{w1}} {c}".rstrip() for a, b, c in rows)


def _yes_no(value: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    return "yes" if value else "no"


def _guess_display(key: str) -> tuple[str, str, float]:
    """Display of a metric this table does not know yet, from its name."""
    for word, unit, factor in (("pressure", "MPa", 1e-6), ("force", "N", 1.0), ("energy", "J", 1.0),
                               ("time", "ms", 1e3)):
        if word in key:
            return key.replace("_", " "), unit, factor
    return key.replace("_", " "), "", 1.0


def _si_unit(key: str, actuator: Any = None) -> str:
    gas = _gas_keys(actuator)
    if key in gas:
        return gas[key][3]
    if key in METRIC_UNITS:
        return METRIC_UNITS[key]
    unit = _guess_display(key)[1]
    return {"MPa": "Pa", "ms": "s"}.get(unit, unit)


def _jsonable(values: dict[str, float], flags: tuple[str, ...] = ()) -> dict[str, float | bool | None]:
    """Numbers for JSON: non-finite ones as null, the keys in ``flags`` (yes/no metrics) as booleans."""
    out: dict[str, float | bool | None] = {}
    for k, v in values.items():
        if isinstance(v, float) and not math.isfinite(v):
            out[k] = None
        else:
            out[k] = bool(v) if k in flags else float(v)
    return out


def cmd_simulate(args: argparse.Namespace) -> int:
    """Run ``hydroact simulate``: simulate, print the metrics, optionally write files.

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
    from ..errors import RunError
    from ..hardware_summary import hardware_lines, hardware_notes, hardware_summary
    from ..limits import run_warnings
    from ..simulate import Rodas4, Rodas5P, Tsit5Rodas4, check_convergence, simulate

    solver = _solver(args.solver, _rtol(args.rtol), args.max_steps)
    source, preset, config = resolve_source(args.config, args.preset)
    cfg = read_config(source, args.overrides)
    exp = cfg.experiment(args.experiment)
    prepare_out(args.out, args.overwrite)
    watch = announce_compilation(uses_core=type(solver) in (Rodas4, Tsit5Rodas4, Rodas5P))  # what the core holds
    try:
        result = simulate(cfg.actuator, exp, solver)
        conv = check_convergence(cfg.actuator, exp, solver, result=result) if args.check_convergence else None
    except RunError as exc:
        raise UserError(f"{cfg.actuator.name!r}, {args.experiment} experiment: {exc}") from None
    metrics = result.metrics()
    warnings = run_warnings(metrics, cfg.actuator) + hardware_notes(cfg.actuator)
    hardware = hardware_summary(result)
    from ..metrics import settling

    # which signal is not at rest and what was seen ("" when at rest)
    unsettled = settling(result).reason if metrics.get("settled") == 0.0 else ""
    report: dict[str, Any] = {
        "preset": preset,
        "config": config,
        "actuator": cfg.actuator.name,
        "experiment": args.experiment,
        "overrides": list(args.overrides),
        "metrics": _jsonable(metrics, flags=("settled",)),
        "units": {k: _si_unit(k, cfg.actuator) for k in metrics},
        "rtol": solver.rtol,
        "solver": type(solver).__name__,
        "warnings": warnings,
        "unsettled_reason": unsettled,
    }
    if hardware:  # the optional hardware's figures (SI): supply sag, relief flows, line flows
        report["hardware"] = _jsonable(hardware)
    if conv is not None:
        report["convergence"] = {"reference_rtol": conv.reference_rtol, "max_change": conv.max_change,
                                 "worst": conv.worst, "changes": _jsonable(conv.changes)}
    written: list[Path] = []
    if args.out is not None:
        out: Path = args.out
        result.to_dataframe().to_csv(out / "timeseries.csv", index=False)
        (out / "timeseries.csv.toml").write_text(units_sidecar(result.units), encoding="utf-8")
        (out / "metrics.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        (out / "config.toml").write_text(cfg.to_toml(), encoding="utf-8")
        result.plot(out / "figure.png")
        written = [out / n for n in ("timeseries.csv", "timeseries.csv.toml", "metrics.json", "config.toml",
                                     "figure.png")]
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        sys.stdout.flush()
        _build_core_after(watch.compiled)
        return 0
    label = preset if preset is not None else config
    print(f"{cfg.actuator.name} ({label}), {args.experiment} experiment, {exp.duration * 1e3:g} ms simulated")
    print(metrics_table(metrics, cfg.actuator))
    for line in hardware_lines(hardware):
        print(line)
    if unsettled:
        print(f"not at rest: {unsettled}")
    for w in warnings:
        print(f"warning: {w['message']}")
    if conv is not None:
        verdict = "converged" if conv.converged() else "NOT converged: tighten --rtol"
        print(f"convergence: rerun at rtol {conv.reference_rtol:g} changed the metrics by at most "
              f"{conv.max_change:.2g} (relative, {conv.worst}): {verdict} (threshold 1e-3)")
    for p in written:
        print(f"wrote {p}")
    sys.stdout.flush()
    _build_core_after(watch.compiled)
    return 0


def units_sidecar(units: dict[str, str]) -> str:
    """The sidecar TOML of ``timeseries.csv``: each column's SI unit, as :mod:`hydroact.fit.data` reads it.

    Columns that are channels a rig measures get their unit; the others are ``"ignore"`` for the
    fit, with their unit in a comment, so ``hydroact fit --data DIR/timeseries.csv`` reads the file.

    Parameters
    ----------
    units : dict of str to str
        Signal name -> SI unit (:attr:`hydroact.result.Result.units`), in the order of the columns after ``t``.

    Returns
    -------
    str
        TOML text.
    """
    from ..fit.data import CHANNELS

    lines = ["# Units of timeseries.csv (SI; pressures absolute), read by hydroact fit with the file.",
             "# Columns that are not measured channels are ignored by the fit; their unit is in the comment.",
             "[columns]", 't = "s"']
    for name, unit in units.items():
        lines.append(f'{name} = "{unit}"' if name in CHANNELS else f'{name} = "ignore"  # {unit or "dimensionless"}')
    return "\n".join(lines) + "\n"


def _build_core_after(cold: bool) -> None:
    """After a run that compiled numba's code (a cold start), build the ahead-of-time core too.

    It then costs 10-20 s against the minute the run spent compiling, and later runs start
    without numba (:mod:`hydroact.aot`). Off with ``HYDROACT_NO_AOT=1``; a failure (no C
    compiler) is one line on stderr and changes nothing else.
    """
    from .. import aot

    if not cold or aot.disabled():
        return
    from ..aot.build import BuildError, build

    sys.stderr.write(f"building the ahead-of-time core once, for a faster start (10-20 s; {aot.ENV_OFF}=1 turns "
                     "this off)...\n")
    sys.stderr.flush()
    try:
        built = build()
    except BuildError as exc:
        sys.stderr.write(f"note: {one_line(exc)}\n")
        return
    sys.stderr.write(f"built {built.path} in {built.seconds:.0f} s\n")
