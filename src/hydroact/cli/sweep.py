"""The ``hydroact sweep`` command: options and help (light to import; the engine loads on use)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from ..studies.options import DEFAULT_CHUNK_SIZE, EXPERIMENT_CHOICES, MAX_POINTS, SAMPLING_METHODS
from .common import add_set_argument, add_source_arguments, announce_compilation, positive_int, resolve_source

__all__ = ["register", "cmd_sweep"]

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


def _positive_seconds(name: str) -> Any:
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number of seconds, got {text!r}") from None
        if not 0 < v < float("inf"):
            raise argparse.ArgumentTypeError(f"{name} must be > 0 and finite, got {text}")
        return v

    return conv


def register(sub: Any) -> None:
    """Register ``sweep`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("sweep", help="sweep parameters (grid or samples) and store all metrics",
                       description=_DESCRIPTION, epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_source_arguments(p)
    p.add_argument("--param", "-p", dest="params", action="append", default=[], metavar="KEY=SPEC",
                   help="a swept parameter, e.g. accumulators.stiffness=log:1e4:1e8:20 (accumulators.FIELD "
                        "sets both accumulators); repeatable; required")
    p.add_argument("--samples", type=positive_int("--samples"), default=None, metavar="N",
                   help="number of samples of the distributions (uniform:..., normal:...)")
    p.add_argument("--sampling", choices=SAMPLING_METHODS, default="lhs",
                   help="lhs: Latin hypercube (default); random: independent draws")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the sampling and of the shuffle of points into chunks (default 0)")
    p.add_argument("--rtol", type=float, default=None, metavar="TOL",
                   help="relative tolerance of the solver (default 3e-5, the study tolerance: every metric "
                        "within 1e-3 of its converged value on the presets and a random sample)")
    p.add_argument("--check-convergence", type=positive_int("--check-convergence"), default=None, metavar="N",
                   help="afterwards rerun N random points at a tenth of the tolerance and write each metric's "
                        "largest relative change to DIR/convergence.csv (a warning above 1e-3)")
    p.add_argument("--experiment", "-e", choices=EXPERIMENT_CHOICES, default="both",
                   help="experiments to run at each point (default: both = step and disturbance)")
    add_set_argument(p)
    p.add_argument("--out", required=True, type=Path, metavar="DIR",
                   help="output folder (must be new or empty, unless --resume or --overwrite)")
    p.add_argument("--overwrite", action="store_true",
                   help="start over in DIR: remove the stored sweep there (meta.json, parts/, results.*) first")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep stored in DIR: only chunks without a part file are computed; "
                        "the sweep must be the same")
    p.add_argument("--chunk-size", type=positive_int("--chunk-size"), default=None, metavar="N",
                   help=f"points per chunk (default {DEFAULT_CHUNK_SIZE}; on --resume, the stored one)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run the chunks on an existing Dask cluster, e.g. tcp://HOST:8786")
    where.add_argument("--workers", type=positive_int("--workers"), default=None, metavar="N",
                       help="start a local Dask cluster of N single-threaded worker processes")
    p.add_argument("--worker-timeout", type=_positive_seconds("--worker-timeout"), default=60.0, metavar="S",
                   help="with Dask: when every worker is lost, wait this long for one to (re)join before stopping "
                        "(finished chunks are kept for --resume; default 60)")
    p.add_argument("--max-points", type=positive_int("--max-points"), default=MAX_POINTS, metavar="N",
                   help=f"refuse sweeps of more points (default {MAX_POINTS}; every point is held in memory and "
                        f"in meta.json: a million points take about 1 GiB to plan); raise it on purpose")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar (shown only on a terminal anyway)")
    p.set_defaults(func=cmd_sweep)


def _remove_stored_sweep(out: Path) -> None:
    """Remove what a sweep wrote in ``out`` (refusing a folder that is not a sweep's, or holds other files)."""
    import shutil

    from ..studies.store import LOCK, META, PARTS, RESULTS, lock

    if not out.is_dir() or not any(out.iterdir()):
        return
    if not (out / META).is_file():
        raise UserError(f"--overwrite: {str(out)!r} holds no stored sweep ({META}); choose a new folder")
    from ..studies.spot_checks import CONVERGENCE_FILE

    ours = {META, PARTS, f"{RESULTS}.parquet", f"{RESULTS}.csv", CONVERGENCE_FILE}
    other = sorted(p.name for p in out.iterdir() if p.name not in ours and not p.name.startswith("."))
    if other:
        raise UserError(f"--overwrite: {str(out)!r} holds files a sweep did not write ({', '.join(other[:3])}); "
                        f"choose a new folder")
    with lock(out):  # not under a sweep that runs there; its lock file stays (it is the lock)
        for p in out.iterdir():
            if p.name != LOCK:
                shutil.rmtree(p) if p.is_dir() else p.unlink()


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``hydroact sweep``: plan the sweep, run it (resumably), print its summary.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code (0, or 130 when interrupted).
    """
    from ..studies.sweep import plan_sweep, run_sweep, stored_chunk_size

    source, _, file = resolve_source(args.config, args.preset)
    if file is not None and not Path(file).exists():
        raise UserError(f"cannot read {file!r}: no such file")
    if not args.params:
        raise UserError("give at least one --param KEY=SPEC, e.g. --param accumulators.stiffness=log:1e4:1e8:20 "
                        "(see 'hydroact sweep --help')")
    if args.overwrite:
        if args.resume:
            raise UserError("give either --overwrite (start over) or --resume (continue), not both")
        _remove_stored_sweep(args.out)
    chunk_size = args.chunk_size
    if chunk_size is None:
        chunk_size = (stored_chunk_size(args.out) if args.resume else None) or DEFAULT_CHUNK_SIZE
    announce_compilation()
    try:
        plan = plan_sweep(source, args.params, overrides=args.overrides, experiments=args.experiment,
                          samples=args.samples, sampling=args.sampling, seed=args.seed, chunk_size=chunk_size,
                          rtol=args.rtol, max_points=args.max_points)
        summary = run_sweep(plan, args.out, resume=args.resume, scheduler=args.scheduler, workers=args.workers,
                            quiet=args.quiet, worker_timeout=args.worker_timeout)
    except KeyboardInterrupt:
        sys.stderr.write(f"error: interrupted; the finished chunks are in {args.out}/parts; "
                         f"run the same command with --resume to continue\n")
        return 130
    except (OSError, TimeoutError) as exc:
        if args.scheduler is not None and not isinstance(exc, (FileNotFoundError, PermissionError)):
            raise UserError(f"cannot use the Dask scheduler {args.scheduler!r}: {exc}") from None
        raise
    print(summary.text())
    if args.check_convergence:
        _check_convergence(plan, args.out, args.check_convergence, args.seed)
    return 0


def _check_convergence(plan: Any, out: Path, n: int, seed: int) -> None:
    """Spot-check ``n`` points of the finished sweep; write the table, print the worst change, warn."""
    import math

    from ..studies.spot_checks import CONVERGENCE_FILE, WARN_ABOVE, spot_check

    df = spot_check(plan, n, seed=seed)
    df.to_csv(out / CONVERGENCE_FILE, index=False)
    checked = df[df["error"] == ""]
    failed = len(df) - len(checked)
    where = f"{len(df)} runs ({df['point'].nunique()} points) at rtol {plan.rtol * 0.1:g}"
    if checked.empty:
        print(f"convergence check: none of {where} could be checked ({out / CONVERGENCE_FILE})")
        return
    worst = checked.loc[checked["max_change"].idxmax()]
    change = float(worst["max_change"])
    print(f"convergence check, {where}: largest relative metric change {change:.2g} "
          f"({worst['experiment']}.{worst['worst_metric']} at point {int(worst['point'])})"
          + (f"; {failed} runs failed" if failed else "") + f"; table in {out / CONVERGENCE_FILE}")
    if not change <= WARN_ABOVE or math.isnan(change):
        sys.stderr.write(f"warning: a metric changed by {change:.2g} (more than {WARN_ABOVE:g}) when the tolerance "
                         f"was cut tenfold: the sweep's rtol {plan.rtol:g} is too loose for these parameters; "
                         f"rerun with a smaller --rtol\n")
