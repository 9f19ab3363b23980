"""The ``hydroact compile`` command: build the ahead-of-time compiled core (:mod:`hydroact.aot`)."""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import UserError

__all__ = ["cmd_compile", "register"]


def register(sub: Any) -> None:
    """Register ``compile`` on the sub-command parser ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-commands of the ``hydroact`` parser.
    """
    p = sub.add_parser("compile", help="build the ahead-of-time compiled core (a faster start for simulate)",
                       description="Build an extension module of the compiled model and solver (with a C "
                                   "compiler, through numba.pycc) into the user cache folder, so that "
                                   "'hydroact simulate' starts without loading numba. It is used only while "
                                   "it matches the sources, numba, numpy, Python and the CPU it was built for "
                                   "(results are the same bit for bit); otherwise the JIT runs as before. "
                                   "Set HYDROACT_NO_AOT=1 to turn it off.")
    p.add_argument("--force", action="store_true", help="build again even if a matching core is there")
    p.set_defaults(func=cmd_compile)


def cmd_compile(args: argparse.Namespace) -> int:
    """Run ``hydroact compile``: build the core unless a matching one is there; say what and where.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit code (0).

    Raises
    ------
    UserError
        No C compiler, or the build failed (one line).
    """
    from ..aot import find_core
    from ..aot.build import NO_COMPILER, BuildError, build, compiler_available

    found = None if args.force else find_core()
    if found is not None:
        print(f"the ahead-of-time core is up to date: {found.folder / found.manifest['file']}")
        return 0
    if not compiler_available():
        raise UserError(NO_COMPILER)
    print("building the ahead-of-time core (numba compiles first if its cache is cold: about two minutes on 2 cores)...",
          flush=True)
    try:
        built = build(force=args.force)
    except BuildError as exc:
        raise UserError(str(exc)) from None
    from .. import aot

    if aot.disabled():
        print(f"note: {aot.ENV_OFF} (or NUMBA_DISABLE_JIT) is set, so runs do not use it")
    if built.built:  # else another process built it meanwhile
        print(f"built the ahead-of-time core (model, rest-state search, Rodas4/Tsit5Rodas4/Rodas5P integrators, "
              f"outputs) in {built.seconds:.0f} s: {built.path}")
    else:
        print(f"the ahead-of-time core is up to date: {built.path}")
    return 0
