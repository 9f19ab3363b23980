"""The ``hydroact presets`` and ``hydroact config show`` commands."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import Parser, add_set_argument

__all__ = ["register", "cmd_presets", "cmd_config_show"]


def register(sub: Any) -> None:
    """Register ``presets`` and ``config`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("presets", help="list the bundled presets",
                       description="List the bundled presets, each with its source note.")
    p.set_defaults(func=cmd_presets)

    p = sub.add_parser("config", help="show a resolved configuration",
                       description="Work with configuration files (TOML).")
    csub = p.add_subparsers(dest="config_command", metavar="ACTION", parser_class=Parser)
    csub.required = True
    show = csub.add_parser("show", help="print the complete resolved configuration with units",
                           description="Print the complete resolved configuration (every parameter, with "
                                       "readable units) of a preset or TOML file; the output is itself a "
                                       "valid configuration file that loads back to the same actuator.")
    show.add_argument("config", nargs="?", default="default", metavar="PRESET|FILE",
                      help="a preset name or a TOML file (default: the default preset)")
    add_set_argument(show)
    show.set_defaults(func=cmd_config_show)


def cmd_presets(args: argparse.Namespace) -> int:
    """Run ``hydroact presets``: each bundled preset with its source note.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code (0).
    """
    from ..presets import preset_names, preset_source

    names = preset_names()
    width = max(len(n) for n in names)
    for n in names:
        print(f"{n:<{width}}  {preset_source(n)}")
    return 0


def cmd_config_show(args: argparse.Namespace) -> int:
    """Run ``hydroact config show``: the complete resolved configuration as TOML.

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

    cfg = read_config(args.config, args.overrides)
    sys.stdout.write(cfg.to_toml())
    return 0
