"""The ``hydroact paper`` command: every study of Wells et al. (1990) on one actuator, as an HTML report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..errors import UserError
from .common import add_out_arguments, add_set_argument, announce_compilation, prepare_out

__all__ = ["register", "cmd_paper"]


def register(sub: Any) -> None:
    """Register ``paper`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("paper", help="reproduce all studies of the paper into a folder with report.html",
                       description="Reproduce the studies of Wells et al. (1990) on one actuator: validation-style "
                                   "responses (Figs. 2-3), rise time and disturbance force vs accumulator stiffness "
                                   "(Figs. 4-5), fixed vs independent area control at several load conditions "
                                   "(Figs. 6-9), a behaviour-based design example and a Pareto front. Writes PNG "
                                   "figures, CSV tables and one self-contained report.html into DIR. Without "
                                   "FILE or --preset, the default preset is used.")
    p.add_argument("config", nargs="?", default=None, metavar="FILE", help="a TOML configuration file")
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="a bundled preset (see 'hydroact presets'; a FILE is accepted here too)")
    add_set_argument(p)
    add_out_arguments(p, "the figures, tables and report.html", default=Path("out/paper"))
    p.add_argument("--quick", action="store_true", help="coarser grids (a few seconds; for tests and previews)")
    p.set_defaults(func=cmd_paper)


def cmd_paper(args: argparse.Namespace) -> int:
    """Run ``hydroact paper``: all studies, their figures, tables and report.html.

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
    from ..report import run_paper

    if args.config is not None and args.preset is not None:
        raise UserError("give either FILE or --preset, not both")
    source = args.config or args.preset or "default"
    read_config(source, args.overrides)  # validate before any work: one-line unknown-preset / file / key error
    prepare_out(args.out, args.overwrite)
    announce_compilation()
    rep = run_paper(args.out, source, quick=args.quick, log=lambda s: print(s, file=sys.stderr, flush=True),
                    overrides=args.overrides)
    print(f"wrote {len(rep.files)} files to {args.out} in {rep.runtime:.1f} s")
    print(f"report: {rep.report}")
    return 0
