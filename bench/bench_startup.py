"""Start-up time of the hydroact command, warm (numba cache and pint's definition cache filled).

Run:  python bench/bench_startup.py [--runs N]   (from the repository root, in the project's venv)

Runs each command N times, interleaved, and prints the median wall and CPU time (user + sys
of the child process): ``hydroact --version``, ``hydroact presets`` and ``hydroact simulate
--json``. CPU time is the figure to compare on a loaded machine. Goals (issue 10): warm
``--version`` <= 0.3 s and ``simulate --json`` <= 0.7 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "--version": ["--version"],
    "presets": ["presets"],
    "simulate --json": ["simulate", "--json"],
}


def _once(args: list[str]) -> tuple[float, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hydroact", *args], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    """Measure and print the medians."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    runs = ap.parse_args().runs
    for args in COMMANDS.values():  # warm the caches
        _once(args)
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in COMMANDS}
    for _ in range(runs):
        for name, args in COMMANDS.items():
            times[name].append(_once(args))
    print(f"hydroact start-up, {runs} interleaved runs each, medians ({os.cpu_count()} cores)")
    print(f"{'command':<18} {'wall [s]':>9} {'cpu [s]':>9}")
    for name, vals in times.items():
        print(f"{name:<18} {statistics.median(w for w, _ in vals):9.3f} {statistics.median(c for _, c in vals):9.3f}")


if __name__ == "__main__":
    main()
