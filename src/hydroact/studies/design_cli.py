"""The ``hydroact design`` and ``hydroact paper`` commands (options, help, and what they run).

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

__all__ = ["add_design_parsers", "cmd_design", "cmd_paper"]

_DESIGN_DESCRIPTION = """\
Behaviour-based design of the intrinsic compliance (Wells et al. 1990): from the
rise time and the maximum disturbance force as functions of the stiffness of both
accumulators (a log grid, refined near the boundaries), find the stiffness range that
meets both limits and the optimum for the chosen priority: 'speed' = the stiffest
feasible stiffness (fastest within the force limit), 'compliance' = the softest
(most compliant within the speed limit). When no stiffness meets both limits it says
so, exits with status 0 and reports the closest design (smallest normalised
violation). Values take units: --max-rise-time "30 ms" --max-force "9 kN"
--k-min "1e4 N/m". Without FILE or --preset, the default preset is used.
"""


def add_design_parsers(sub: Any, set_help: str) -> None:
    """Register ``design`` and ``paper`` on the sub-command parser ``sub``."""
    p = sub.add_parser("design", help="choose the accumulator stiffness from speed and force limits",
                       description=_DESIGN_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", nargs="?", default=None, metavar="FILE", help="a TOML configuration file")
    p.add_argument("--preset", default=None, metavar="NAME", help="a bundled preset (see 'hydroact presets')")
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
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=set_help)
    p.add_argument("--out", default=None, metavar="DIR", type=Path,
                   help="write design.json, design_curves.csv and design.png to DIR")
    p.add_argument("--json", action="store_true", help="print the result (SI units) as one JSON object, nothing else")
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("paper", help="reproduce all studies of the paper into a folder with report.html",
                       description="Reproduce the studies of Wells et al. (1990) on one actuator: validation-style "
                                   "responses (Figs. 2-3), rise time and disturbance force vs accumulator stiffness "
                                   "(Figs. 4-5), fixed vs independent area control at several load conditions "
                                   "(Figs. 6-9), a behaviour-based design example and a Pareto front. Writes PNG "
                                   "figures, CSV tables and one self-contained report.html into DIR.")
    p.add_argument("--out", default=Path("out/paper"), metavar="DIR", type=Path,
                   help="output folder (default: out/paper)")
    p.add_argument("--preset", default="default", metavar="NAME|FILE",
                   help="a bundled preset or a TOML configuration file (default: default)")
    p.add_argument("--quick", action="store_true", help="coarser grids (a few seconds; for tests and previews)")
    p.set_defaults(func=cmd_paper)


def _user_error(msg: str) -> Exception:
    from ..cli import UserError

    return UserError(msg)


def _source(args: argparse.Namespace) -> tuple[str, str | None, str | None]:
    from ..config import preset_names, preset_path

    if args.config is not None and args.preset is not None:
        raise _user_error("give either FILE or --preset, not both")
    if args.preset is not None:
        preset_path(args.preset)  # unknown preset: ConfigError with suggestions
        return args.preset, args.preset, None
    if args.config is not None:
        if not Path(args.config).exists() and args.config in preset_names():
            return args.config, args.config, None
        return args.config, None, args.config
    return "default", "default", None


def _positive(text: str, unit: str, key: str) -> float:
    from ..units import parse_value

    v = parse_value(text, unit, key)
    if not v > 0:
        raise _user_error(f"{key}: must be positive, got {text!r}")
    return v


def cmd_design(args: argparse.Namespace) -> int:
    """Run ``hydroact design``."""
    import numpy as np

    from ..config import read_config
    from ..studies.compliance import stiffness_grid
    from ..studies.design import design_compliance

    rmax = _positive(args.max_rise_time, "s", "--max-rise-time")
    fmax = _positive(args.max_force, "N", "--max-force")
    kmin = _positive(args.k_min, "N/m", "--k-min")
    kmax = _positive(args.k_max, "N/m", "--k-max")
    try:
        points = int(str(args.points).strip())
    except ValueError:
        raise _user_error(f"--points: expected an integer, got {args.points!r}") from None
    if not 2 <= points <= 2000:
        raise _user_error(f"--points: must lie in 2..2000, got {points}")
    if not kmax > kmin:
        raise _user_error(f"--k-max ({kmax:g} N/m) must be above --k-min ({kmin:g} N/m)")
    source, preset, config = _source(args)
    cfg = read_config(source, args.overrides)
    grid = stiffness_grid(kmin, kmax, points)
    res = design_compliance(cfg.actuator, rmax, fmax, args.priority, grid,
                            step=cfg.experiments["step"], disturbance=cfg.experiments["disturbance"])
    if not np.isfinite(res.rise).any() and not np.isfinite(res.force).any():
        raise _user_error(f"{cfg.actuator.name!r}: every simulation of the grid failed")
    report: dict[str, Any] = {"preset": preset, "config": config, "actuator": cfg.actuator.name,
                              "overrides": list(args.overrides)}
    report.update(res.to_dict())
    written = []
    if args.out is not None:
        out: Path = args.out
        out.mkdir(parents=True, exist_ok=True)
        (out / "design.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        import pandas as pd

        pd.DataFrame({"stiffness": res.grid, "rise_time": res.rise, "max_disturbance_force": res.force,
                      "violation": np.maximum(res.rise / rmax - 1, res.force / fmax - 1)}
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
                        rise_limit=rmax, force_limit=fmax, feasible=res.feasible_range)
        written = [out / n for n in ("design.json", "design_curves.csv", "design.png")]
    if args.json:
        sys.stdout.write(json.dumps(report) + "\n")
        return 0
    print(f"{cfg.actuator.name} ({preset if preset is not None else config}): accumulator stiffness design, "
          f"{points} grid points {kmin:.3g} .. {kmax:.3g} N/m, {res.evaluations} simulations per experiment")
    print(res.message())
    for p in written:
        print(f"wrote {p}")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    """Run ``hydroact paper``."""
    from ..config import preset_names, read_config
    from ..report import run_paper

    if args.preset not in preset_names() and not Path(args.preset).exists():
        read_config(args.preset)  # raises the one-line unknown-preset / missing-file error
    read_config(args.preset)  # validate before any work
    rep = run_paper(args.out, args.preset, quick=args.quick,
                    log=lambda s: print(s, file=sys.stderr, flush=True))
    print(f"wrote {len(rep.files)} files to {args.out} in {rep.runtime:.1f} s")
    print(f"report: {rep.report}")
    return 0

