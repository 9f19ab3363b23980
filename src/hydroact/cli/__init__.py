"""The ``hydroact`` command: presets, resolved configurations, simulations, sweeps, design, the paper report.

One module per command (:mod:`~hydroact.cli.config` holds ``presets`` and ``config``), each
with ``register(sub)`` (its options and help) and the function it runs; what they share is
in :mod:`hydroact.cli.common`. Adding a command = adding a module, importing it below and
naming it in :data:`COMMANDS`. The command modules import the library only inside the
function they run, so that building the parser (and ``--version``) stays fast.

Every user error (bad file, bad key, bad unit, non-physical value, failed simulation) is
reported as one line on stderr starting with ``error:``, with exit code 2 and no traceback.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from ..errors import RunError, UserError
from . import config, design, paper, simulate, sweep
from .common import Parser, fail
from .simulate import metrics_table

__all__ = ["main", "build_parser", "metrics_table", "UserError", "COMMANDS"]

#: The command modules, in the order of ``hydroact --help``.
COMMANDS = (config, simulate, sweep, design, paper)


def _version() -> str:
    from .. import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hydroact`` command.

    Returns
    -------
    argparse.ArgumentParser
        The parser with every sub-command of :data:`COMMANDS`.
    """
    parser = Parser(
        prog="hydroact",
        description="Hydraulic actuator design toolkit: the generic actuator model of Wells et al. (1990).",
        epilog="Run 'hydroact COMMAND --help' for the options of each command.",
    )
    parser.add_argument("--version", action="version", version=f"hydroact {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hydroact`` command; returns the exit code (2 for user errors).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for bad input or a failed run, 130 when interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (UserError, RunError) as exc:
        fail(str(exc))
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        fail(f"cannot write output{where}: {exc.strerror or exc}")
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
