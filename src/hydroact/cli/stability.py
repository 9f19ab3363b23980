"""The ``hydroact stability`` command: a closed-loop stability map over two configuration keys."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import SweepError, UserError
from .common import (
    add_out_arguments,
    add_set_argument,
    add_source_arguments,
    announce_compilation,
    positive_int,
    prepare_out,
    resolve_source,
)

__all__ = ["cmd_stability", "register"]

# the names of hydroact.linear.stability.CONTROLLER_CHOICES, here so that building the parser imports nothing heavy
CONTROLLER_CHOICES = ("fixed_area", "pressure_compensated", "flow_matched", "proportional")
#: Default largest map (points per controller): 316 x 316, about half a GB and a minute or two.
MAX_MAP_POINTS = 100_000

_DESCRIPTION = """\
Closed-loop stability about the steady operating point over a 2-D grid of two
configuration keys, for several controllers side by side: at each point the steady state
holding the initial set point, the exact closed-loop Jacobian and its eigenvalues (the
largest real part, and the damping ratio of the least damped mode). Keys and specs are
those of 'hydroact sweep' (lin:START:STOP:N, log:START:STOP:N or a list; values take
units), e.g. --x controller.kp=lin:50:2000:100 --y "accumulators.stiffness=log:1e4 N/m:1e8 N/m:100".
--out DIR writes stability_map.png, stability.csv (one row per controller and point) and
summary.json. A point without a physical steady state is kept, with the reason, and
drawn hatched; so is a point whose answer would follow a regularisation width
("undetermined": the piston on an end stop, an open orifice near zero drop, a chamber at
the cavitation floor, a relief valve at its cracking pressure or in its hysteresis, a valve
play or dead band the rest sits in, a clipped valve flow, a gas accumulator at its precharge). Dry friction has no small-signal slope (the conservative map); the
"friction" line says for the configuration itself whether it is stable without friction
or only through it.
"""


def register(sub: Any) -> None:
    """Register ``stability`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("stability", help="closed-loop stability map over two keys, controllers side by side",
                       description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_source_arguments(p)
    p.add_argument("--x", required=True, metavar="KEY=SPEC", help="horizontal axis: a key and a grid spec")
    p.add_argument("--y", required=True, metavar="KEY=SPEC", help="vertical axis: a key and a grid spec")
    p.add_argument("--controllers", default="fixed_area,pressure_compensated", metavar="NAMES",
                   help=f"comma-separated, from {', '.join(CONTROLLER_CHOICES)} (default fixed_area,"
                        "pressure_compensated); the gains of the configuration are kept")
    p.add_argument("--max-points", type=positive_int("--max-points"), default=MAX_MAP_POINTS, metavar="N",
                   help=f"refuse maps of more points (default {MAX_MAP_POINTS}; a map holds about 5 kB per point in "
                        "memory and takes about 1 ms per point and controller); raise it on purpose")
    add_set_argument(p)
    add_out_arguments(p, "stability_map.png, stability.csv and summary.json")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object, nothing else")
    p.set_defaults(func=cmd_stability)


def _own_friction_verdict(actuator: Any) -> dict[str, Any]:
    """The describing-function friction verdict of the configuration itself (JSON-ready, key ``verdict`` always)."""
    from ..linear import linear_model
    from ..model.assembly import SteadyStateError
    from .linearize import friction_report

    try:
        model = linear_model(actuator)
    except SteadyStateError as exc:
        return {"verdict": f"no steady state ({exc})"}
    if model.undetermined:
        return {"verdict": "undetermined: " + "; ".join(model.undetermined)}
    rep = friction_report(model)
    return rep if rep is not None else {"verdict": "n/a"}


def cmd_stability(args: argparse.Namespace) -> int:
    """Run ``hydroact stability``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code.
    """
    import numpy as np

    from ..config import read_config
    from ..linear import stability_map
    from ..studies.grid import resolve_params

    names = tuple(n.strip() for n in str(args.controllers).split(",") if n.strip())
    if not names:
        raise UserError("--controllers: give at least one controller")
    for n in names:
        if n not in CONTROLLER_CHOICES:
            raise UserError(f"--controllers: unknown controller {n!r}; choose from {', '.join(CONTROLLER_CHOICES)}")
    source, preset, config = resolve_source(args.config, args.preset)
    cfg = read_config(source, args.overrides)
    try:
        cfg, specs = resolve_params(source, args.overrides, [args.x, args.y], cfg, max_points=args.max_points)
    except SweepError as exc:  # the sweep's wording names --param; here the flags are --x and --y
        msg = str(exc).replace("the sweep has", "the map has")
        for flag, text in (("--x", args.x), ("--y", args.y)):
            msg = msg.replace(f"--param {text!r}", f"{flag} {text!r}")
        raise UserError(msg) from None
    for flag, s in zip(("--x", "--y"), specs):
        if not s.is_grid:
            raise UserError(f"{flag} {s.text!r}: a stability map needs a grid (lin, log or a list), not {s.kind}")
        if s.key.startswith("experiment."):
            raise UserError(f"{flag} {s.text!r}: the linear model does not depend on the experiments")
    sx, sy = specs
    prepare_out(args.out, args.overwrite)
    announce_compilation()
    smap = stability_map(cfg.actuator, sx.key, sx.values, sy.key, sy.values, names)
    import dataclasses

    smap = dataclasses.replace(smap, x_unit=sx.unit, y_unit=sy.unit)
    frac = smap.stable_fraction()
    undetermined = int(sum(1 for r in smap.reason.ravel() if r and str(r).startswith("undetermined")))
    failed = int(np.sum(~np.isfinite(smap.max_real_part))) - undetermined
    friction = _own_friction_verdict(cfg.actuator)
    summary = {"preset": preset, "config": config, "actuator": cfg.actuator.name, "overrides": list(args.overrides),
               "x": sx.to_json(), "y": sy.to_json(), "controllers": list(names),
               "stable_fraction": {k: (None if math.isnan(v) else v) for k, v in frac.items()},
               "points_without_steady_state": failed, "points_undetermined": undetermined, "friction": friction}
    written = []
    if args.out is not None:
        from ..linear.plots import dotted_value, plot_stability_map

        out: Path = args.out
        mark = (dotted_value(cfg.actuator, sx.key), dotted_value(cfg.actuator, sy.key))
        plot_stability_map(smap, out / "stability_map.png", title=f"{cfg.actuator.name}: closed-loop stability",
                           mark=mark if None not in mark else None, mark_label="the configuration: " + ", ".join(
                               f"{k} = {v:.3g}" for k, v in zip((sx.key, sy.key), mark) if v is not None))
        smap.to_dataframe().to_csv(out / "stability.csv", index=False)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
        written = [out / n for n in ("stability_map.png", "stability.csv", "summary.json")]
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
        return 0
    nx, ny = smap.x.size, smap.y.size
    print(f"{cfg.actuator.name}: closed-loop stability over {sx.key} ({nx} values) x {sy.key} ({ny} values)")
    of = "of the points stable" if not (failed or undetermined) else "of the points with a verdict stable"
    for name in names:
        v = frac[name]
        print(f"  {name:22s} {'n/a' if math.isnan(v) else format(100 * v, '.1f') + ' %'} {of}")
    if failed:
        first = next(r for r in smap.reason.ravel() if r and not str(r).startswith("undetermined"))
        print(f"  {failed} points without a steady state (e.g. {first})")
    if undetermined:
        first = next(r for r in smap.reason.ravel() if r and str(r).startswith("undetermined"))
        print(f"  {undetermined} points undetermined (e.g. {first})")
    print(f"  friction at the configuration's own operating point: {friction['verdict']}")
    for p in written:
        print(f"wrote {p}")
    return 0
