"""Start-up time of the hydroact command, warm (numba, unit and bytecode caches filled).

Run:  python bench/bench_startup.py [--runs N] [--baseline REV|DIR] [--importtime]
      (from the repository root, in the project's venv)

Runs each command N times, interleaved, and prints the median wall and CPU time (user + sys
of the child process): ``hydroact --version``, ``hydroact presets``, ``hydroact simulate
--preset default --experiment step --json``, and the floor under any command that simulates:
importing numpy and numba and loading numba's registries, before any hydroact code runs. CPU
time is the figure to compare on a loaded machine. With ``--baseline REV`` the same commands
also run from that git revision (checked out into a temporary worktree; or give the folder of
a checkout to reuse its warm numba cache), interleaved with this tree's runs, and the ratios
are printed; the JSON printed by ``simulate`` must be byte-identical in both trees (it is
compared, for every experiment).
Each tree's bytecode is compiled first (``compileall``, as ``pip install`` does), so that the
figures do not depend on ``PYTHONDONTWRITEBYTECODE``.
``--importtime`` prints the largest cumulative entries of ``python -X importtime`` for
``import hydroact`` and for the ``simulate --json`` command.

``simulate --json`` runs on the ahead-of-time compiled core where the tree has one (built
first with ``hydroact compile`` into the user cache folder; no numba is loaded), and the row
``simulate, JIT`` runs the same command on numba's JIT (``HYDROACT_NO_AOT=1``), interleaved;
the JSON of both must be byte-identical for every experiment (printed).

Goals (issue 10): warm ``--version`` <= 0.3 s and ``simulate --json`` <= 0.7 s.
"""

from __future__ import annotations

import argparse
import compileall
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SIMULATE = ["simulate", "--preset", "default", "--experiment", "step", "--json"]
#: What runs before any hydroact code can: numpy, numba and numba's registries (as the command loads them).
FLOOR = ("import numpy, numba\n"
         "try:\n    from hydroact.cli.common import load_numba_registries\n"
         "except ImportError:\n    from numba.core.registry import cpu_target\n"
         "    load_numba_registries = cpu_target.target_context.refresh\n"
         "load_numba_registries()")
JIT = {"HYDROACT_NO_AOT": "1"}
#: name -> (arguments of python, extra environment)
COMMANDS: dict[str, tuple[list[str], dict[str, str]]] = {
    "--version": (["-m", "hydroact", "--version"], {}),
    "presets": (["-m", "hydroact", "presets"], {}),
    "simulate --json": (["-m", "hydroact", *SIMULATE], {}),
    "simulate, JIT": (["-m", "hydroact", *SIMULATE], JIT),
    "floor": (["-c", FLOOR], {}),
}
GOALS = {"--version": 0.3, "simulate --json": 0.7}


def _env(src: Path, extra: dict[str, str] | None = None) -> dict[str, str]:
    path = os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env = {k: v for k, v in os.environ.items() if k != "HYDROACT_NO_AOT"}
    return {**env, "PYTHONPATH": path, **(extra or {})}


def _once(src: Path, args: list[str], extra: dict[str, str] | None = None) -> tuple[float, float, bytes]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, *args], check=True, stdout=subprocess.PIPE,
                         env=_env(src, extra)).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out


def _importtime(src: Path, argv: list[str], top: int = 12) -> str:
    """The ``top`` largest cumulative import times [ms] of ``python -X importtime`` running ``argv``."""
    err = subprocess.run([sys.executable, "-X", "importtime", *argv], check=True, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, env=_env(src), text=True).stderr
    rows = []
    for line in err.splitlines():
        parts = line.removeprefix("import time:").split("|")
        if len(parts) == 3 and parts[1].strip().isdigit():
            rows.append((int(parts[1]), int(parts[0]), parts[2].rstrip()))
    rows.sort(reverse=True)
    return "\n".join(f"  {cum / 1e3:7.1f} ms cumulative {own / 1e3:6.1f} ms own  {name}"
                     for cum, own, name in rows[:top])


def _tree(rev: str, tmp: Path) -> Path:
    """The source folder of ``rev``: a checkout folder as given, or a temporary git worktree of the revision."""
    given = Path(rev)
    if (given / "src" / "hydroact").is_dir():
        return given / "src"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tmp), rev], check=True)
    return tmp / "src"


def main() -> None:
    """Measure and print the medians (and the ratios to the baseline)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--baseline", default=None, metavar="REV", help="also run this git revision or checkout folder")
    ap.add_argument("--importtime", action="store_true", help="print the top entries of python -X importtime")
    a = ap.parse_args()
    trees: dict[str, Path] = {"this tree": REPO / "src"}
    tmp = Path(tempfile.mkdtemp(prefix="hydroact-bench-startup-"))
    worktree = tmp / "tree"
    try:
        if a.baseline:
            trees = {"baseline": _tree(a.baseline, worktree), **trees}
        outputs: dict[str, dict[str, bytes]] = {}
        for label, src in trees.items():  # untimed: fills cold caches (numba compiles about a minute)
            compileall.compile_dir(str(src / "hydroact"), quiet=1)
            for args, extra in COMMANDS.values():
                _once(src, args, extra)
            if (src / "hydroact" / "cli" / "compile.py").exists():
                _once(src, ["-m", "hydroact", "compile"])
            for mode, extra in (("", {}), (", JIT", JIT)):
                outputs[label + mode] = {exp: _once(src, ["-m", "hydroact", "simulate", "--experiment", exp, "--json"],
                                                    extra)[2] for exp in ("step", "disturbance", "square")}
        times: dict[tuple[str, str], list[tuple[float, float]]] = {}
        for _ in range(a.runs):
            for name, (args, extra) in COMMANDS.items():
                for label, src in trees.items():
                    times.setdefault((label, name), []).append(_once(src, args, extra)[:2])
        med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for k, v in times.items()}
        print(f"hydroact start-up, {a.runs} interleaved runs each, medians ({os.cpu_count()} cores, load average "
              f"{os.getloadavg()[0]:.1f})" + (f"; baseline: {a.baseline}" if a.baseline else ""))
        print(f"{'command':<18} {'tree':<10} {'wall [s]':>9} {'cpu [s]':>9}")
        for name in COMMANDS:
            for label in trees:
                wall, cpu = med[(label, name)]
                print(f"{name:<18} {label:<10} {wall:9.3f} {cpu:9.3f}")
        if a.baseline:
            base, this = trees
            print("\nthis tree / baseline (wall, cpu):")
            for name in COMMANDS:
                (bw, bc), (tw, tc) = med[(base, name)], med[(this, name)]
                print(f"  {name:<18} {tw / bw:5.2f} {tc / bc:5.2f}")
            same = [exp for exp in outputs[this] if outputs[this][exp] == outputs[base][exp]]
            print(f"simulate --json output byte-identical to the baseline: {len(same)}/{len(outputs[this])} "
                  f"experiments ({', '.join(same) or 'none'})")
        print("\nsimulate --json, this tree / its JIT run (wall, cpu): "
              + " ".join(f"{med[('this tree', 'simulate --json')][i] / med[('this tree', 'simulate, JIT')][i]:5.2f}"
                         for i in (0, 1)))
        this = outputs["this tree"]
        same = [exp for exp in this if this[exp] == outputs["this tree, JIT"][exp]]
        print(f"simulate --json output byte-identical to its JIT run: {len(same)}/{len(this)} experiments "
              f"({', '.join(same) or 'none'})")
        for name, goal in GOALS.items():
            wall = med[("this tree", name)][0]
            print(f"goal {name} <= {goal} s: {wall:.3f} s, {'met' if wall <= goal else 'NOT met'}")
        if a.importtime:
            for label, src in trees.items():
                print(f"\n{label}: python -X importtime -c 'import hydroact' (largest cumulative)")
                print(_importtime(src, ["-c", "import hydroact"], 6))
                print(f"{label}: python -X importtime -m hydroact {' '.join(SIMULATE)} (largest cumulative)")
                print(_importtime(src, ["-m", "hydroact", *SIMULATE]))
    finally:
        if worktree.exists():
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(worktree)], check=False)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
