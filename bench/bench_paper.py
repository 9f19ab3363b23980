"""Warm ``hydroact paper`` and ``hydroact paper --quick``: this tree against a baseline revision, side by side.

Usage::

    python bench/bench_paper.py [--baseline REV] [--runs N] [--quick-only] [--breakdown-only]

The baseline's source is exported with ``git archive`` into a cache folder (kept, so that
its numba cache stays warm between calls) and run with ``PYTHONPATH`` pointing at it, from
the same interpreter. Every run is the whole command as a user types it (interpreter
start-up, imports, the report), one warm-up run of each variant first, then the variants
interleaved round by round; medians are printed with their ratio.

The breakdown (this tree only, in one process, after a warm-up report) times each
section's build in the main process, and every figure drawn in place instead of in a
background child: ``compute`` is the section's time without its figures, ``drawing`` the
CPU time its figures take (in a normal run they are drawn in forked children while the
next sections compute, so the wall time is less than the sum). Preparations that a
normal run computes in a forked child (``figures.compute``) run in place and are listed
apart.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def export(rev: str, cache: Path) -> Path:
    """The source tree of ``rev`` (exported once into ``cache/<sha>``); returns its ``src`` folder."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", rev], capture_output=True, text=True,
                         check=True).stdout.strip()
    dest = cache / sha[:12]
    if not (dest / "src" / "hydroact").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha, "src"], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest / "src"


def run_once(src: Path, quick: bool, out: Path) -> float:
    """Wall time [s] of one ``python -m hydroact paper`` with ``src`` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-m", "hydroact", "paper", "--out", str(out), "--overwrite"] + (["--quick"] if quick else [])
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed with {src}:\n{proc.stderr[-2000:]}")
    return dt


def compare(baseline: Path, runs: int, modes: list[bool]) -> None:
    """Interleaved runs of both trees in every mode; medians and ratios."""
    trees = {"baseline": baseline, "this tree": ROOT / "src"}
    times: dict[tuple[str, bool], list[float]] = {(n, q): [] for n in trees for q in modes}
    with tempfile.TemporaryDirectory() as tmp:
        for name, src in trees.items():  # warm-up: numba caches, the OS's file cache
            for q in modes:
                run_once(src, q, Path(tmp) / "warm")
        for r in range(runs):
            for q in modes:
                for name, src in trees.items():
                    times[(name, q)].append(run_once(src, q, Path(tmp) / f"{name[:4]}{r}{q}"))
            print(f"round {r + 1}/{runs}: " + ", ".join(f"{n} {'quick' if q else 'full'} {times[(n, q)][-1]:.2f} s"
                                                       for q in modes for n in trees), flush=True)
    print(f"\nwarm `hydroact paper`, median of {runs} interleaved runs [s]")
    print(f"{'':10s}{'baseline':>10s}{'this tree':>11s}{'ratio':>8s}")
    for q in modes:
        b, t = statistics.median(times[("baseline", q)]), statistics.median(times[("this tree", q)])
        print(f"{'--quick' if q else 'default':10s}{b:10.2f}{t:11.2f}{b / t:7.2f}x")


def breakdown(quick: bool) -> None:
    """Per-section compute and per-figure drawing of this tree, in one process (figures drawn in place)."""
    sys.path.insert(0, str(ROOT / "src"))
    t0 = time.perf_counter()
    from hydroact.report import assemble, figures
    t_import = time.perf_counter() - t0

    drawing: dict[str, float] = {}
    section_of: dict[str, str] = {}
    current = [""]

    def draw_in_place(path, plot, *args, **kwargs):
        t = time.perf_counter()
        plot(*args, **kwargs)
        drawing[Path(path).name] = time.perf_counter() - t
        section_of[Path(path).name] = current[0]

    background: dict[str, float] = {}

    def compute_in_place(call, *args, **kwargs):
        t = time.perf_counter()
        value = call(*args, **kwargs)
        background[getattr(call, "__name__", "call")] = time.perf_counter() - t

        class Done:
            def result(self):
                return value
        return Done()

    builds: dict[str, float] = {}
    for section in assemble.SECTIONS:
        def timed(ctx, build=section.build, name=section.__name__.rsplit(".", 1)[-1]):
            current[0] = name
            t = time.perf_counter()
            html = build(ctx)
            builds[name] = time.perf_counter() - t
            return html
        section.build = timed
    figures.draw = draw_in_place
    figures.compute = compute_in_place
    with tempfile.TemporaryDirectory() as tmp:
        assemble.run_paper(Path(tmp) / "warm", quick=quick)  # warm: compiled code loaded, fonts, text caches
        drawing.clear()
        background.clear()
        t = time.perf_counter()
        assemble.run_paper(Path(tmp) / "out", quick=quick)
        total = time.perf_counter() - t
    print(f"\nbreakdown ({'--quick' if quick else 'default'}, one process, figures drawn in place) [s]; "
          f"import of hydroact.report {t_import:.2f}")
    print(f"{'section':12s}{'compute':>9s}{'drawing':>9s}  figures")
    tot_c = tot_d = 0.0
    for name, dt in builds.items():
        figs = {f: d for f, d in drawing.items() if section_of[f] == name}
        d = sum(figs.values())
        tot_c, tot_d = tot_c + dt - d, tot_d + d
        print(f"{name:12s}{dt - d:9.2f}{d:9.2f}  " + ", ".join(f"{f} {v:.2f}" for f, v in figs.items()))
    print(f"{'total':12s}{tot_c:9.2f}{tot_d:9.2f}  (run_paper {total:.2f})")
    print("computed in a forked child in a normal run (here in place, before the sections): "
          + (", ".join(f"{n} {v:.2f}" for n, v in background.items()) or "none"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision to compare with (default HEAD)")
    ap.add_argument("--runs", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--quick-only", action="store_true", help="only `paper --quick`")
    ap.add_argument("--breakdown-only", action="store_true", help="only the per-section breakdown of this tree")
    ap.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "hydroact-bench-paper",
                    help="where baseline trees are exported (kept between calls)")
    args = ap.parse_args()
    modes = [True] if args.quick_only else [True, False]
    if not args.breakdown_only:
        compare(export(args.baseline, args.cache), args.runs, modes)
    for q in modes:
        breakdown(q)


if __name__ == "__main__":
    main()
