"""The ``hydroact sweep`` command: options and help (light to import; the engine loads on use)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_sweep_parser", "cmd_sweep", "EXPERIMENT_CHOICES", "DEFAULT_CHUNK_SIZE"]

#: Experiments a sweep can run ("both" = step and disturbance).
EXPERIMENT_CHOICES = ("step", "disturbance", "both")
DEFAULT_CHUNK_SIZE = 128
SAMPLING_CHOICES = ("lhs", "random")

# --------------------------------------------------------------------------- command line

_DESCRIPTION = """\
Sweep parameters over a grid or a random / Latin-hypercube sample and run the
step and/or disturbance experiment at every point. All metrics are recorded per
point (columns EXPERIMENT.METRIC, SI units), with the parameter values (SI), a
status (ok/failed) and the failure reason; a failing point never stops the sweep.

Points are run in chunks; each finished chunk is written to DIR/parts/ at once,
and DIR/results.parquet and DIR/results.csv (sorted by point) are written at the
end, next to DIR/meta.json (version, resolved configuration, specs, points). An
interrupted sweep continues with --resume (same command); the result is the same
as an uninterrupted run.

SPEC is one of:
  lin:START:STOP:N      N values from START to STOP, evenly spaced
  log:START:STOP:N      N values from START to STOP, evenly spaced in log (> 0)
  [V1, V2, ...]         explicit values (also V1,V2,... or one value)
  uniform:LO:HI         uniform distribution      } with --samples N
  normal:MEAN:SD        normal distribution       }
Values may carry units ("log:1e4 N/m:1e8 N/m:50"); plain numbers are SI. Several
--param give the full grid (all combinations); distributions are sampled jointly
and combined with every grid point.
"""

_EPILOG = """\
examples:
  hydroact sweep --preset default --param "accumulators.stiffness=log:1e4 N/m:1e8 N/m:50" --out out/k
  hydroact sweep my.toml --param "piston.mass=lin:0.1 kg:1 kg:10" \\
      --param "accumulator_1.stiffness=[1e4, 1e5, 1e6]" --experiment step --out out/grid
  hydroact sweep --preset robot_joint --param "load.mass=normal:4 kg:0.2 kg" \\
      --param "supply.supply_pressure_1=uniform:15 MPa:17 MPa" --samples 500 --out out/tol
  hydroact sweep ... --out out/k --resume                   # continue an interrupted sweep
  hydroact sweep ... --workers 8                            # local Dask cluster, 8 processes
  hydroact sweep ... --scheduler tcp://10.0.0.5:8786        # existing Dask cluster
"""


def _positive_int(name: str) -> Any:
    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {v}")
        return v

    return conv


def add_sweep_parser(sub: Any, set_help: str) -> argparse.ArgumentParser:
    """Register the ``sweep`` subcommand on the subparsers ``sub`` of the hydroact parser."""
    p = sub.add_parser("sweep", help="sweep parameters (grid or samples) and store all metrics",
                       description=_DESCRIPTION, epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", nargs="?", default=None, metavar="FILE", help="a TOML configuration file")
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="a bundled preset (see 'hydroact presets'); default: the default preset")
    p.add_argument("--param", "-p", dest="params", action="append", default=[], metavar="KEY=SPEC",
                   help="a swept parameter, e.g. accumulators.stiffness=log:1e4:1e8:20 (accumulators.FIELD "
                        "sets both accumulators); repeatable; required")
    p.add_argument("--samples", type=_positive_int("--samples"), default=None, metavar="N",
                   help="number of samples of the distributions (uniform:..., normal:...)")
    p.add_argument("--sampling", choices=SAMPLING_CHOICES, default="lhs",
                   help="lhs: Latin hypercube (default); random: independent draws")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the sampling and of the shuffle of points into chunks (default 0)")
    p.add_argument("--experiment", "-e", choices=EXPERIMENT_CHOICES, default="both",
                   help="experiments to run at each point (default: both = step and disturbance)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=set_help)
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="output folder (must be new or empty, unless --resume)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep stored in DIR: only chunks without a part file are computed; "
                        "the sweep must be the same")
    p.add_argument("--chunk-size", type=_positive_int("--chunk-size"), default=None, metavar="N",
                   help=f"points per chunk (default {DEFAULT_CHUNK_SIZE}; on --resume, the stored one)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run the chunks on an existing Dask cluster, e.g. tcp://HOST:8786")
    where.add_argument("--workers", type=_positive_int("--workers"), default=None, metavar="N",
                       help="start a local Dask cluster of N single-threaded worker processes")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar (shown only on a terminal anyway)")
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    """The ``hydroact sweep`` command."""
    from ..cli import UserError
    from ..config import preset_names, preset_path
    from .grid import SweepError
    from .sweep import plan_sweep, run_sweep, stored_chunk_size

    if args.config is not None and args.preset is not None:
        raise UserError("give either FILE or --preset, not both")
    if args.preset is not None:
        preset_path(args.preset)  # unknown preset: one-line error with suggestions
        source = args.preset
    elif args.config is not None:
        source = args.config
        if not Path(source).exists() and source not in preset_names():
            raise UserError(f"cannot read {source!r}: no such file")
    else:
        source = "default"
    if not args.params:
        raise UserError("give at least one --param KEY=SPEC, e.g. --param accumulators.stiffness=log:1e4:1e8:20 "
                        "(see 'hydroact sweep --help')")
    chunk_size = args.chunk_size
    if chunk_size is None:
        chunk_size = (stored_chunk_size(args.out) if args.resume else None) or DEFAULT_CHUNK_SIZE
    try:
        plan = plan_sweep(source, args.params, overrides=args.overrides, experiments=args.experiment,
                          samples=args.samples, sampling=args.sampling, seed=args.seed, chunk_size=chunk_size)
        summary = run_sweep(plan, args.out, resume=args.resume, scheduler=args.scheduler, workers=args.workers,
                            quiet=args.quiet)
    except SweepError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt:
        sys.stderr.write(f"error: interrupted; the finished chunks are in {args.out}/parts; "
                         f"run the same command with --resume to continue\n")
        return 130
    except (OSError, TimeoutError) as exc:
        if args.scheduler is not None and not isinstance(exc, (FileNotFoundError, PermissionError)):
            raise UserError(f"cannot use the Dask scheduler {args.scheduler!r}: {exc}") from None
        raise
    print(summary.text())
    return 0
