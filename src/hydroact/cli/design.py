"""The ``hydroact design`` command: the accumulator stiffness from speed and force limits.

User errors raise exceptions that :func:`hydroact.cli.main` reports in one line with
exit code 2; an infeasible design is an answer, not an error (exit code 0).
"""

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
    prepare_out,
    resolve_source,
)

__all__ = ["register", "cmd_design"]

_DESIGN_DESCRIPTION = """\
Behaviour-based design of the intrinsic compliance (Wells et al. 1990): from the
rise time and the maximum disturbance force as functions of the stiffness of both
accumulators (a log grid, subdivided to at most 0.15 decade and refined near the
boundaries), find the set of stiffnesses that meets every limit and the optimum for
the chosen priority: 'speed' = the stiffest feasible stiffness, 'compliance' = the
softest. Besides the two limits, a design must keep its accumulators and piston off
their stops, its chamber pressures within --max-pressure and its chambers free of
cavitation in the step, and come to rest. The ends of every feasible interval are
bracketed to 0.5 %; the optimum is checked at -10 % and +10 % stiffness and flagged
as a cliff when a metric jumps by more than 10 % or a constraint fails there. When
no stiffness meets every limit it says so, exits with status 0 and reports the closest
design (smallest normalised violation). Values take units: --max-rise-time "30 ms" --max-force "9 kN"
--k-min "1e4 N/m". Without FILE or --preset, the default preset is used. The design varies the
spring stiffness of spring accumulators: a configuration with a gas-charged accumulator is refused
(its stiffness follows from its gas volume, precharge and pressure; sweep accumulator_i.gas_volume or
accumulator_i.precharge_pressure with 'hydroact sweep' instead, or --set accumulator_i.type=spring).
"""


def register(sub: Any) -> None:
    """Register ``design`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("design", help="choose the accumulator stiffness from speed and force limits",
                       description=_DESIGN_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_source_arguments(p)
    p.add_argument("--max-rise-time", required=True, metavar="TIME",
                   help="largest acceptable 10-90 %% rise time of the step experiment, e.g. '30 ms'")
    p.add_argument("--max-force", required=True, metavar="FORCE",
                   help="largest acceptable maximum disturbance force, e.g. '9 kN'")
    p.add_argument("--priority", default="speed", choices=("speed", "compliance"),
                   help="speed: the stiffest feasible design; compliance: the softest (default: speed)")
    p.add_argument("--k-min", default="1e4 N/m", metavar="STIFFNESS",
                   help="softest stiffness of the grid (default 1e4 N/m)")
    p.add_argument("--k-max", default="1e8 N/m", metavar="STIFFNESS",
                   help="stiffest stiffness of the grid (default 1e8 N/m)")
    p.add_argument("--points", default="30", metavar="N", help="grid points, log spaced (default 30)")
    p.add_argument("--rtol", type=float, default=None, metavar="TOL",
                   help="relative tolerance of the solver (default 3e-5, the study tolerance: every metric "
                        "within 1e-3 of its converged value on the presets and a random sample)")
    p.add_argument("--max-overshoot", default=None, metavar="PERCENT",
                   help="largest acceptable step overshoot in %%, e.g. 5 (default: no limit)")
    p.add_argument("--max-settling-time", default=None, metavar="TIME",
                   help="largest acceptable 2 %% settling time of the step, e.g. '40 ms' (default: no limit)")
    p.add_argument("--min-damping-ratio", default=None, metavar="ZETA",
                   help="smallest acceptable damping ratio of the least damped closed-loop mode at rest, e.g. 0.1 "
                        "(default: no limit; unstable designs are always excluded)")
    p.add_argument("--max-pressure", default=None, metavar="PRESSURE",
                   help="largest acceptable chamber pressure (absolute) in either experiment, e.g. '20 MPa', or "
                        "'none' (default: the higher supply pressure plus 10 %%, about where a relief valve opens)")
    p.add_argument("--allow-stops", action="store_true",
                   help="also accept designs whose accumulators press on their upper travel stops or whose piston "
                        "touches an end stop (by default they are excluded: the spring takes no part there)")
    p.add_argument("--cavitation-in", default="step", choices=("step", "both", "none"),
                   help="experiments in which a cavitating design (a chamber below the vapour pressure + 0.1 MPa) "
                        "is excluded: step (default; in the disturbance the driven load empties a chamber at "
                        "nearly every stiffness), both, or none")
    p.add_argument("--stability-friction", default="exclude", choices=("exclude", "regularised"),
                   help="how dry friction enters the stability and damping limits at rest: exclude (default, the "
                        "conservative answer: Coulomb friction adds no small-signal damping) or regularised (the "
                        "simulated model's smoothed friction, which can make an actuator look stable only "
                        "through its smoothing)")
    p.add_argument("--allow-unsettled", action="store_true",
                   help="also accept designs that do not come to rest within the experiments or are unstable "
                        "at rest (by default they are excluded)")
    add_set_argument(p)
    add_out_arguments(p, "design.json, design_curves.csv and design.png")
    p.add_argument("--json", action="store_true", help="print the result (SI units) as one JSON object, nothing else")
    p.set_defaults(func=cmd_design)


def _positive(text: str, unit: str, key: str) -> float:
    from ..units import parse_value

    v = parse_value(text, unit, key)
    if not v > 0:
        raise UserError(f"{key}: must be positive, got {text!r}")
    return v


def cmd_design(args: argparse.Namespace) -> int:
    """Run ``hydroact design``: the feasible stiffness range and the chosen design.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code (0, also when no design is feasible).
    """
    import numpy as np

    from ..config import read_config
    from ..studies.compliance import require_spring_accumulators, stiffness_grid
    from ..studies.design import design_compliance

    rmax = _positive(args.max_rise_time, "s", "--max-rise-time")
    fmax = _positive(args.max_force, "N", "--max-force")
    kmin = _positive(args.k_min, "N/m", "--k-min")
    kmax = _positive(args.k_max, "N/m", "--k-max")
    try:
        points = int(str(args.points).strip())
    except ValueError:
        raise UserError(f"--points: expected an integer, got {args.points!r}") from None
    if not 2 <= points <= 2000:
        raise UserError(f"--points: must lie in 2..2000, got {points}")
    max_os = None
    if args.max_overshoot is not None:
        from ..units import parse_value

        # a percentage: "5" and "5 %" both mean five percent
        max_os = parse_value(str(args.max_overshoot).strip().rstrip("%").strip(), "", "--max-overshoot")
        if not max_os >= 0:
            raise UserError(f"--max-overshoot: must be >= 0 (percent), got {args.max_overshoot!r}")
    max_ts = None if args.max_settling_time is None else _positive(args.max_settling_time, "s", "--max-settling-time")
    zeta = None if args.min_damping_ratio is None else _positive(args.min_damping_ratio, "", "--min-damping-ratio")
    max_p = None
    if args.max_pressure is not None:
        max_p = math.inf if str(args.max_pressure).strip().lower() == "none" else \
            _positive(args.max_pressure, "Pa", "--max-pressure")
    if not kmax > kmin:
        raise UserError(f"--k-max ({kmax:g} N/m) must be above --k-min ({kmin:g} N/m)")
    source, preset, config = resolve_source(args.config, args.preset)
    cfg = read_config(source, args.overrides)
    require_spring_accumulators(cfg.actuator)  # before any output folder is made or model compiled
    prepare_out(args.out, args.overwrite)
    announce_compilation()
    grid = stiffness_grid(kmin, kmax, points)
    res = design_compliance(cfg.actuator, rmax, fmax, args.priority, grid,
                            step=cfg.experiment("step"), disturbance=cfg.experiment("disturbance"),
                            max_overshoot=max_os, max_settling_time=max_ts, require_settled=not args.allow_unsettled,
                            min_damping_ratio=zeta, rtol=args.rtol, max_pressure=max_p,
                            allow_stops=args.allow_stops, friction=args.stability_friction,
                            cavitation_in={"step": ("step",), "both": ("step", "disturbance"),
                                           "none": ()}[args.cavitation_in])
    if not np.isfinite(res.rise).any() and not np.isfinite(res.force).any():
        raise UserError(f"{cfg.actuator.name!r}: every simulation of the grid failed")
    report: dict[str, Any] = {"preset": preset, "config": config, "actuator": cfg.actuator.name,
                              "overrides": list(args.overrides), "stability_friction": args.stability_friction}
    report.update(res.to_dict())
    written = []
    if args.out is not None:
        out: Path = args.out
        (out / "design.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        import pandas as pd

        pd.DataFrame({"stiffness": res.grid, "rise_time": res.rise, "max_disturbance_force": res.force,
                      "rise_force_violation": np.maximum(res.rise / rmax - 1, res.force / fmax - 1),
                      "settled": res.settled, "fails": [" ".join(x) for x in res.failures],
                      "excluded_because": res.reasons}
                     ).to_csv(out / "design_curves.csv", index=False)
        from ..studies.compliance import plot_compliance

        rows = {"stiffness": list(res.grid), "rigid": [False] * res.grid.size, "rise_time": list(res.rise),
                "max_disturbance_force": list(res.force)}
        if res.rigid is not None:
            rows["stiffness"].append(math.inf)
            rows["rigid"].append(True)
            rows["rise_time"].append(res.rigid.rise_time)
            rows["max_disturbance_force"].append(res.rigid.max_disturbance_force)
        plot_compliance(pd.DataFrame(rows), out / "design.png", title=f"{cfg.actuator.name}: design",
                        rise_limit=rmax, force_limit=fmax, feasible=res.intervals,
                        feasible_label="feasible set (meets every limit)")
        written = [out / n for n in ("design.json", "design_curves.csv", "design.png")]
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    print(f"{cfg.actuator.name} ({preset if preset is not None else config}): accumulator stiffness design, "
          f"{points} grid points {kmin:.3g} .. {kmax:.3g} N/m ({res.grid.size} scanned), {res.evaluations} "
          f"simulations per experiment")
    print(res.message())
    for p in written:
        print(f"wrote {p}")
    return 0
