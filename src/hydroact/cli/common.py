"""What every ``hydroact`` command shares: one-line errors, the configuration source, ``--set``, ``--out``.

Light to import (argparse, os and pathlib only): the library loads where a command runs.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Callable, NoReturn

from ..errors import UserError, shorten

__all__ = ["Parser", "fail", "one_line", "positive_int", "add_out_arguments", "prepare_out", "announce_compilation",
           "CompileWatch", "COMPILE_NOTICE", "load_numba_registries", "add_source_arguments", "add_set_argument",
           "resolve_source", "SET_HELP"]

SET_HELP = ("change one parameter, e.g. --set accumulator_1.stiffness='2e5 N/m' or "
            "--set experiment.step.amplitude='5 mm'; repeatable. Plain numbers are SI.")


#: Longest word (a run without spaces) and longest message printed in an error line [characters];
#: longer ones (a pasted value of thousands of digits) are cut in the middle.
MAX_WORD, MAX_MESSAGE = 200, 1000


def one_line(text: object) -> str:
    """``text`` on one line: white space (newlines included) made one space, very long words and text cut.

    Parameters
    ----------
    text : object
        A message (its ``str`` is used).

    Returns
    -------
    str
        The message on one line.
    """
    return shorten(" ".join(shorten(w, MAX_WORD) for w in str(text).split()), MAX_MESSAGE)


def fail(message: object) -> NoReturn:
    """Print ``error: MESSAGE`` (one line) on stderr and exit with status 2.

    Parameters
    ----------
    message : object
        What went wrong (its ``str`` is used).
    """
    sys.stderr.write(f"error: {one_line(message)}\n")
    raise SystemExit(2)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``error: ...``) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Report a command-line error in one line and exit with status 2.

        Parameters
        ----------
        message : str
            argparse's description of the problem.
        """
        fail(f"{message} (see '{self.prog} --help')")


def positive_int(name: str) -> Callable[[str], int]:
    """An argparse ``type`` for a whole number >= 1 (at most 10**12), with a one-line error naming ``name``.

    Parameters
    ----------
    name : str
        The option, e.g. ``--workers``.

    Returns
    -------
    callable
        Text -> int.
    """
    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {shorten(repr(text))}") from None
        if not 1 <= v <= 10**12:
            raise argparse.ArgumentTypeError(f"{name} must lie in 1 .. 10^12, got {shorten(v)}")
        return v

    return conv


def add_out_arguments(p: argparse.ArgumentParser, what: str, default: Path | None = None) -> None:
    """Add ``--out DIR`` and ``--overwrite`` (the one output-folder policy of every command).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser of one command.
    what : str
        What the command writes there, for the help text.
    default : Path, optional
        The default folder (default: no output unless ``--out`` is given).
    """
    where = f" (default: {default})" if default is not None else ""
    p.add_argument("--out", default=default, metavar="DIR", type=Path,
                   help=f"write {what} to DIR{where}; DIR must be new or empty unless --overwrite")
    p.add_argument("--overwrite", action="store_true",
                   help="write into a non-empty --out folder, replacing the files this command writes")


def prepare_out(out: Path | None, overwrite: bool) -> None:
    """Check the ``--out`` folder before any work: new or empty, or ``overwrite``; then create it.

    Parameters
    ----------
    out : Path or None
        The folder (None: the command writes no files).
    overwrite : bool
        Allow a non-empty folder (the command's files in it are replaced, others are kept).

    Raises
    ------
    UserError
        ``out`` is a file, or a non-empty folder without ``overwrite``.
    """
    if out is None:
        return
    if out.exists() and not out.is_dir():
        raise UserError(f"cannot write output {str(out)!r}: it is a file, not a folder")
    if out.is_dir() and not overwrite:
        entries = sorted(p.name for p in out.iterdir())
        if entries:
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise UserError(f"--out {str(out)!r} is not empty ({len(entries)} entr{'y' if len(entries) == 1 else 'ies'}"
                            f": {shown}); choose a new folder, or add --overwrite to replace its files")
    out.mkdir(parents=True, exist_ok=True)


def load_numba_registries() -> None:
    """Load numba's implementation registries now, without importing all of ``scipy.linalg``.

    numba loads them before the first compiled function comes from its cache; one of them
    (``numba.np.arraymath``) checks for BLAS by importing ``scipy.linalg.cython_blas``, and Python
    imports a submodule's package first: all of ``scipy.linalg`` with SciPy's array-API layer and
    ``numpy.testing``, about a sixth of a warm ``hydroact simulate``, for a command that uses none of
    it. So, while the registries load, ``scipy.linalg`` is an empty module of its own spec (the
    extension modules under it load as usual); afterwards it is dropped from ``sys.modules`` with
    what was imported under it, and a later ``import scipy.linalg`` is the ordinary import. Should
    anything ask the stand-in for a name meanwhile, it runs the real module first and stays. numba's
    third-party extensions are initialised before, with the ordinary imports. Nothing happens when
    either module is already imported.
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    import importlib.util

    try:
        from numba.core import entrypoints
        from numba.core.registry import cpu_target

        refresh = cpu_target.target_context.refresh
        entrypoints.init_all()
    except (ImportError, AttributeError):  # numba's internals moved: numba loads them itself, as usual
        return
    spec = importlib.util.find_spec("scipy.linalg") if "scipy.linalg" not in sys.modules else None
    if spec is None or spec.loader is None:
        return
    stand_in = importlib.util.module_from_spec(spec)
    executed = False

    def __getattr__(name: str) -> object:
        nonlocal executed
        if executed:  # asked while its own code runs: as for any module still being imported
            raise AttributeError(f"partially initialized module 'scipy.linalg' has no attribute {name!r}")
        executed = True
        del stand_in.__getattr__
        spec.loader.exec_module(stand_in)  # type: ignore[union-attr]
        return getattr(stand_in, name)

    stand_in.__getattr__ = __getattr__  # type: ignore[method-assign]
    sys.modules["scipy.linalg"] = stand_in
    try:
        refresh()
    finally:
        if sys.modules.get("scipy.linalg") is stand_in and not executed:
            del stand_in.__getattr__
            for name in [n for n in sys.modules if n == "scipy.linalg" or n.startswith("scipy.linalg.")]:
                del sys.modules[name]


#: The notice printed when a command starts compiling (tests filter stderr lines starting with its first words).
COMPILE_NOTICE = "compiling the model (first run only, about two minutes on 2 cores)..."


class CompileWatch:
    """What numba compiled while one command ran: ``compiled`` is True after its first compilation.

    The notice is printed at that moment, by a listener on numba's ``numba:compile`` event (fired
    only when a function is compiled, never when it is loaded from the on-disk cache), so every
    path that compiles says so, whichever of the compiled functions it needs. Only the command's
    own process prints it: a child forked to work beside it (``paper``'s figures and stability map)
    inherits the listener, and would say it a second time.
    """

    def __init__(self) -> None:
        self.compiled = False
        self.pid = os.getpid()

    def started(self) -> None:
        """A compilation started: print the notice at the first one."""
        if not self.compiled:
            self.compiled = True
            if os.getpid() == self.pid:
                sys.stderr.write(COMPILE_NOTICE + "\n")
                sys.stderr.flush()


_WATCH = CompileWatch()
_listening = False


def _listen() -> None:
    """Register the process's one listener on numba's compile event (once)."""
    global _listening
    if _listening:
        return
    try:
        from numba.core import event
    except ImportError:  # numba's event API moved: compile silently rather than fail
        return

    class _Listener(event.Listener):
        def on_start(self, event: object) -> None:
            _WATCH.started()

        def on_end(self, event: object) -> None:
            pass

    event.register("numba:compile", _Listener())
    _listening = True


def announce_compilation(uses_core: bool = False) -> CompileWatch:
    """From now on, say on stderr (once per command) when numba starts compiling.

    Loads numba's registries first (:func:`load_numba_registries`), as the compiled code is next.

    Parameters
    ----------
    uses_core : bool
        The command runs only what the ahead-of-time core holds (:mod:`hydroact.aot`): with a
        matching core there is nothing to compile and numba is not loaded.

    Returns
    -------
    CompileWatch
        Its ``compiled`` tells, after the work, whether this command compiled anything.
    """
    _WATCH.compiled, _WATCH.pid = False, os.getpid()
    if uses_core:
        from .. import aot

        if aot.active():
            return CompileWatch()  # numba is not loaded: nothing compiles
    load_numba_registries()
    _listen()
    return _WATCH


def add_source_arguments(p: argparse.ArgumentParser) -> None:
    """Add the configuration source: a positional ``FILE`` and ``--preset NAME``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser of one command.
    """
    p.add_argument("config", nargs="?", default=None, metavar="FILE", help="a TOML configuration file")
    p.add_argument("--preset", default=None, metavar="NAME", help="a bundled preset (see 'hydroact presets')")


def add_set_argument(p: argparse.ArgumentParser) -> None:
    """Add the repeatable ``--set KEY=VALUE`` option (stored as ``args.overrides``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The parser of one command.
    """
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=SET_HELP)


def resolve_source(config: str | None, preset: str | None) -> tuple[str, str | None, str | None]:
    """The configuration a command reads, from its ``FILE`` and ``--preset`` arguments.

    Parameters
    ----------
    config : str or None
        The positional ``FILE`` (a preset name is accepted too, when no such file exists).
    preset : str or None
        The ``--preset`` argument.

    Returns
    -------
    source : str
        What to pass to :func:`hydroact.config.read_config`.
    preset : str or None
        The preset's name, when the source is a bundled preset.
    file : str or None
        The file's name, when the source is a file.

    Raises
    ------
    UserError
        Both given, or an unknown preset (with suggestions).
    """
    from ..presets import preset_names, preset_path

    if config is not None and preset is not None:
        raise UserError("give either FILE or --preset, not both")
    if preset is not None:
        preset_path(preset)  # unknown preset: one-line ConfigError with suggestions
        return preset, preset, None
    if config is not None:
        if not Path(config).exists() and config in preset_names():
            return config, config, None
        return config, None, config
    return "default", "default", None
