"""Every command that compiles says so, at the first compilation, whichever functions it needs.

The notice hangs on numba's ``numba:compile`` event, which fires when a function is compiled and
not when it is loaded from the on-disk cache. A cold run of the real model takes a minute or
more, so these tests compile small functions of their own in a subprocess (a fresh process:
numba's state and the notice's listener as a command sees them), with a cache folder of their own.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from hydroact.cli.common import COMPILE_NOTICE

ROOT = Path(__file__).resolve().parents[1]

_MODULE = """
from numba import njit

@njit(cache=True)
def cached_twice(x):
    return 2.0 * x
"""

_SCRIPT = """
import sys
sys.path.insert(0, {folder!r})
from numba import njit
from hydroact.cli.common import announce_compilation

watch = announce_compilation()
print("before", watch.compiled, flush=True)
import cached_mod
cached_mod.cached_twice(1.0)            # compiled the first time, loaded from the cache the second
print("cached", watch.compiled, flush=True)

@njit
def fresh(x):
    return x + 1.0

fresh(1.0)                              # always compiled (no cache)
fresh(2.0)                              # already compiled: no event
print("fresh", watch.compiled, flush=True)
again = announce_compilation()          # the next command in the same process: its own notice

@njit
def other(x):
    return x - 1.0

other(1.0)
print("other", again.compiled, flush=True)
"""


def _run(tmp_path: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT / "src")}
    code = _SCRIPT.format(folder=str(tmp_path))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)


def test_the_notice_comes_with_each_commands_first_compilation_and_not_from_the_cache(tmp_path: Path) -> None:
    (tmp_path / "cached_mod.py").write_text(_MODULE, encoding="utf-8")
    first = _run(tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.split() == ["before", "False", "cached", "True", "fresh", "True", "other", "True"]
    notices = [line for line in first.stderr.splitlines() if line == COMPILE_NOTICE]
    assert len(notices) == 2, first.stderr  # once per command, not once per function

    second = _run(tmp_path)  # cached_twice now loads from the cache: no compilation until `fresh`
    assert second.returncode == 0, second.stderr
    assert second.stdout.split() == ["before", "False", "cached", "False", "fresh", "True", "other", "True"]
    assert second.stderr.splitlines().count(COMPILE_NOTICE) == 2, second.stderr


def test_every_command_that_runs_compiled_code_installs_the_notice() -> None:
    """The commands that run the model (all but presets, config and compile) watch numba before
    their work; the watch is installed once in the handler, before the first model call."""
    cli = ROOT / "src" / "hydroact" / "cli"
    for name in ("simulate", "sweep", "linearize", "stability", "design", "paper", "fit"):
        text = (cli / f"{name}.py").read_text(encoding="utf-8")
        handler = text[text.index(f"def cmd_{name}("):]
        assert re.search(r"\bannounce_compilation\(", handler), name


_FORK = """
import os
from numba import njit
from hydroact.cli.common import announce_compilation

announce_compilation()
pid = os.fork()
if pid == 0:                            # a child working beside the command: silent
    njit(lambda x: x * 3.0)(1.0)
    os._exit(0)
os.waitpid(pid, 0)
njit(lambda x: x * 5.0)(1.0)            # the command itself: says so
"""


def test_a_forked_child_does_not_repeat_the_notice() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    run = subprocess.run([sys.executable, "-c", _FORK], capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stderr.splitlines().count(COMPILE_NOTICE) == 1, run.stderr


def test_a_simulate_that_compiled_anything_builds_the_core(monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    """Whatever it compiled (not only the three functions a cache check used to look at), a
    simulate that compiled builds the ahead-of-time core afterwards; a warm one does not."""
    import importlib

    from numba import njit

    from hydroact.cli import main
    from hydroact.cli import simulate as cli_simulate

    hs = importlib.import_module("hydroact.simulate")  # the module (the package's `simulate` is the function)
    calls: list[bool] = []
    monkeypatch.setattr(cli_simulate, "_build_core_after", calls.append)
    real = hs.simulate
    assert main(["simulate", "--json"]) == 0  # warms whatever the cache lacked
    calls.clear()

    def compiling(*args, **kwargs):  # type: ignore[no-untyped-def]
        njit(lambda x: x + 7.0)(1.0)  # one function the cache cannot hold
        return real(*args, **kwargs)

    monkeypatch.setattr(hs, "simulate", compiling)
    assert main(["simulate", "--json"]) == 0
    assert COMPILE_NOTICE in capsys.readouterr().err
    monkeypatch.setattr(hs, "simulate", real)
    assert main(["simulate", "--json"]) == 0
    assert calls == [True, False]
    assert COMPILE_NOTICE not in capsys.readouterr().err
