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
import warnings
from typing import Sequence

from ..errors import RunError, UserError
from . import compile, config, design, fit, linearize, paper, simulate, stability, sweep
from .common import Parser, fail, one_line
from .simulate import metrics_table

__all__ = ["main", "build_parser", "metrics_table", "UserError", "COMMANDS"]

#: The command modules, in the order of ``hydroact --help``.
COMMANDS = (config, simulate, sweep, design, fit, linearize, stability, paper, compile)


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


def _run(args: argparse.Namespace) -> int:
    """Run the command; numerical RuntimeWarnings (overflow, invalid values) become one summary line.

    A failing run reports only its error; a successful one that warned says so once,
    other warnings are shown as usual.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        code = int(args.func(args))
    numeric = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    for w in caught:
        if w not in numeric:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if numeric:
        sys.stderr.write(f"warning: {len(numeric)} numerical warning{'s' if len(numeric) > 1 else ''} during the run "
                         f"({one_line(numeric[0].message)}); check the inputs for extreme values\n")
    return code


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
        return _run(args)
    except (UserError, RunError) as exc:
        fail(getattr(exc, "command_line", None) or str(exc))  # an override is a --set here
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
