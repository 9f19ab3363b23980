"""Every shell command and Python example in README.md and docs/*.md runs as shown.

The commands are read from the fenced ``sh`` blocks (continuation lines joined, ``&&`` chains
split, comments dropped) and run in-process, in order, from a folder of their own per page in
which ``examples/`` is the repository's, so ``--out`` folders are fresh and a page that reuses
one without ``--overwrite`` fails here as it would for a reader. Exceptions, each with its reason:

- :data:`SKIPPED`: not hydroact commands (environment setup, the test suite itself, servers,
  mutation testing that takes hours), or a template with placeholders (``...``, ``HOST``);
- :data:`DRY`: long-running commands (minutes on a cold cache), run up to their main work: the
  command line is parsed and the configuration, ``--set`` keys, axes and ``--out`` checked, then
  the study is replaced by a stand-in that stops the command.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from hydroact.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: Command prefixes that are not run, with the reason.
SKIPPED = {
    "python3.11 -m venv": "creates an environment and installs the package: this test runs inside one",
    ".venv/bin/pip install": "installs the package (as above)",
    "pip install": "installs the package (as above)",
    ". .venv/bin/activate": "changes the shell, not hydroact",
    ".venv/bin/python -m pytest": "the test suite itself",
    "dask ": "starts a Dask scheduler or worker, servers that run until stopped (tests/test_dask_ports.py)",
    "pdoc ": "the API reference build, tested in tests/test_docs.py",
    "python tools/mutation.py": "mutation testing: hours of runs over the test suite",
}
#: hydroact commands checked up to their main work, with the reason and the function that does that work.
DRY = {
    "paper": ("reproduces every study of the paper: minutes on a cold cache (tests/test_report_*.py run it "
              "with --quick)", "hydroact.report", "run_paper"),
    "stability": ("10 000 linearisations per controller (the README's map is run once, below, for the "
                  "fractions its text quotes)", "hydroact.linear", "stability_map"),
}


class _Stop(Exception):
    """Raised by a stand-in for a long command's main work."""


def _commands(page: Path) -> list[tuple[int, str]]:
    """(line, command) of every command in the page's ``sh`` blocks."""
    text = page.read_text(encoding="utf-8")
    found = []
    for block in re.finditer(r"^```(?:sh|bash|shell)\n(.*?)^```", text, re.S | re.M):
        first = text[: block.start()].count("\n") + 2
        lines = block.group(1).split("\n")
        i = 0
        while i < len(lines):
            start, cmd = i, lines[i]
            while cmd.rstrip().endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd.rstrip()[:-1] + " " + lines[i].strip()
            i += 1
            words = shlex.split(cmd, comments=True)
            while words:
                cut = words.index("&&") if "&&" in words else len(words)
                found.append((first + start, shlex.join(words[:cut])))
                words = words[cut + 1:]
    return found


def _argv(command: str) -> list[str] | None:
    words = shlex.split(command)
    if words and words[0] in ("hydroact", ".venv/bin/hydroact"):
        return words[1:]
    return None


CASES = [pytest.param(page, line, cmd, id=f"{page.name}:{line}:{cmd[:60]}")
         for page in PAGES for line, cmd in _commands(page)]


def test_the_pages_hold_the_commands_this_test_expects() -> None:
    """The extraction finds the commands (a broken pattern would make every test below vacuous)."""
    readme = [cmd for page, _, cmd in (c.values for c in CASES) if page.name == "README.md"]
    assert sum(_argv(cmd) is not None for cmd in readme) >= 20, readme
    assert any(cmd.startswith("hydroact fit ") for page, _, cmd in (c.values for c in CASES)
               if page.name == "fitting.md")


@pytest.fixture(scope="module")
def page_dirs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    dirs: dict[str, Path] = {}
    for page in PAGES:
        d = tmp_path_factory.mktemp(page.stem)
        (d / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
        dirs[page.name] = d
    return dirs


def _skip_reason(command: str) -> str | None:
    for prefix, reason in SKIPPED.items():
        if command.startswith(prefix):
            return reason
    if "..." in shlex.split(command) or "HOST" in command:
        return "a template: '...' and HOST stand for the reader's own arguments"
    return None


@pytest.mark.parametrize(("page", "line", "command"), CASES)
def test_command_runs_as_shown(page: Path, line: int, command: str, page_dirs: dict[str, Path],
                               monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    reason = _skip_reason(command)
    if reason is not None:
        pytest.skip(reason)
    argv = _argv(command)
    assert argv is not None, f"{page.name}:{line}: not a hydroact command, and not in SKIPPED with a reason: {command!r}"
    monkeypatch.chdir(page_dirs[page.name])
    dry = DRY.get(argv[0]) if argv and argv[0] in DRY else None
    if dry is not None:
        import importlib

        def stop(*args: object, **kwargs: object) -> None:
            raise _Stop

        monkeypatch.setattr(importlib.import_module(dry[1]), dry[2], stop)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse (--version, --help) and one-line errors
        code = exc.code
    except _Stop:
        code = 0
    out, err = capsys.readouterr()
    assert code == 0, f"{page.name}:{line}: {command}\n{err}"
    if "--json" in argv:
        json.loads(out)


def test_the_readme_quotes_the_stable_fractions_the_stability_command_prints(
        page_dirs: dict[str, Path], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """The sentence beside the README's stability command gives the two fractions it prints."""
    cmds = [c for _, c in _commands(ROOT / "README.md") if c.startswith("hydroact stability ")]
    assert len(cmds) == 1
    monkeypatch.chdir(page_dirs["README.md"])
    argv = _argv(cmds[0])
    assert argv is not None
    argv = [a if a != "out/stability" else "out/stability_fractions" for a in argv]
    assert main(argv) == 0
    out = capsys.readouterr().out
    fixed = re.search(r"fixed_area\s+([\d.]+) %", out)
    indep = re.search(r"pressure_compensated\s+([\d.]+) %", out)
    assert fixed and indep, out
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert f"from {fixed.group(1)} % to {indep.group(1)} % of the map" in readme, (fixed.group(1), indep.group(1))


def _python_blocks() -> list[tuple[Path, int, str]]:
    blocks = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for block in re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M):
            blocks.append((page, text[: block.start()].count("\n") + 2, block.group(1)))
    return blocks


@pytest.mark.parametrize(("page", "line", "code"), [pytest.param(*b, id=f"{b[0].name}:{b[1]}")
                                                     for b in _python_blocks()])
def test_python_example_runs_as_shown(page: Path, line: int, code: str, page_dirs: dict[str, Path],
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(page_dirs[page.name])
    exec(compile(code, f"{page.name}:{line}", "exec"), {"__name__": "__doc_example__"})  # noqa: S102
