"""Sweep throughput: ``hydroact sweep`` points/s before/after a change, and local vs a Dask LocalCluster.

Run:  python bench/bench_sweep.py [--points 1000] [--repeat 3] [--baseline REV] [--dask] [--workers 2]

The sweep is an accumulator-stiffness sweep (log-spaced 1e4..1e8 N/m on both
accumulators, the step and the disturbance experiment at every point, default
durations and the sweep's tolerance, ``hydroact.simulate.STUDY_RTOL``), run by the command line in a fresh
subprocess each time, as users run it:

    hydroact sweep --preset default --param "accumulators.stiffness=log:1e4 N/m:1e8 N/m:N" --out DIR

Reported per source tree (this one, and with ``--baseline REV`` that git revision,
checked out into a temporary worktree): the sweep's own points/s (after start-up, as
it prints it), and, measured in the same rounds, ``simulate_batch`` alone on the same
points and its compiled integration alone (``BatchResult.wall_time``), which bound what
a sweep can reach. Runs are interleaved (one of each per round, ``--repeat`` rounds) and
medians reported, since other load on the machine slows single runs. Each tree gets one
untimed warm-up run first (a fresh checkout compiles its numba cache).

With ``--dask``, the sweep also runs on a ``LocalCluster`` of ``--workers`` single-threaded
workers (``hydroact sweep --workers N``) and the per-core throughput ratio to the local
run is printed.

Target (issue 10): ``hydroact sweep`` of both experiments >= 1500 points/s on 2 cores at
the study tolerance; the integration should dominate the sweep's time.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = "accumulators.stiffness=log:1e4 N/m:1e8 N/m:{n}"
REPO = Path(__file__).resolve().parents[1]


def batch_child(n: int) -> None:
    """simulate_batch alone over the sweep's points, both experiments, at the sweep's tolerance (prints JSON)."""
    import numpy as np

    import hydroact as h
    from hydroact.simulate import STUDY_RTOL, Rodas4

    solver = Rodas4(rtol=STUDY_RTOL)  # the sweep's tolerance
    act, exps = h.load_config("default")
    acts = [act.with_values(**{"accumulators.stiffness": k}) for k in np.geomspace(1e4, 1e8, n)]
    h.simulate_batch(acts[:2], exps["step"], solver)  # load the compiled code
    t = time.perf_counter()
    integ = 0.0
    for name in ("step", "disturbance"):
        integ += h.simulate_batch(acts, exps[name], solver).wall_time
    wall = time.perf_counter() - t
    print(json.dumps({"batch_pps": n / wall, "integration_pps": n / integ}))


def _env(src: Path) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(src))


def sweep_run(src: Path, n: int, workers: int | None = None) -> float:
    """Points/s that ``hydroact sweep`` prints for ``n`` points with the package in ``src``."""
    with tempfile.TemporaryDirectory(prefix="hydroact-bench-sweep-") as tmp:
        cmd = [sys.executable, "-m", "hydroact", "sweep", "--preset", "default", "--param", SPEC.format(n=n),
               "--out", str(Path(tmp) / "out"), "--quiet"]
        if workers:
            cmd += ["--workers", str(workers)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=_env(src), cwd=tmp)
    m = re.search(r"([0-9.]+) points/s", proc.stdout)
    if proc.returncode != 0 or m is None:
        raise SystemExit(f"sweep with {src} failed:\n{proc.stdout}\n{proc.stderr}")
    return float(m.group(1))


def batch_run(src: Path, n: int) -> dict[str, float]:
    proc = subprocess.run([sys.executable, __file__, "--child", "--points", str(n)], capture_output=True,
                          text=True, check=False, env=_env(src))
    if proc.returncode != 0:
        raise SystemExit(f"simulate_batch with {src} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds; medians are reported (default 3)")
    ap.add_argument("--baseline", default=None, metavar="REV", help="also run this git revision (before/after)")
    ap.add_argument("--dask", action="store_true", help="also run on a local Dask cluster")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        batch_child(a.points)
        return
    trees: dict[str, Path] = {"this tree": REPO / "src"}
    tmp_tree = None
    if a.baseline:
        tmp_tree = Path(tempfile.mkdtemp(prefix="hydroact-bench-baseline-")) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tmp_tree), a.baseline],
                       check=True)
        trees = {f"baseline {a.baseline}": tmp_tree / "src", **trees}
    try:
        import numba

        print(f"{os.cpu_count()} cores, numba {numba.__version__}, python {sys.version.split()[0]}; "
              f"sweep {SPEC.format(n=a.points)}, step + disturbance, {a.repeat} interleaved rounds, medians")
        for src in trees.values():  # untimed: compiles a cold numba cache
            sweep_run(src, 8)
        runs: dict[tuple[str, str], list[float]] = {}
        for _ in range(a.repeat):
            for label, src in trees.items():
                runs.setdefault((label, "sweep"), []).append(sweep_run(src, a.points))
                b = batch_run(src, a.points)
                runs.setdefault((label, "batch"), []).append(b["batch_pps"])
                runs.setdefault((label, "integration"), []).append(b["integration_pps"])
                if a.dask:
                    runs.setdefault((label, "dask"), []).append(sweep_run(src, a.points, a.workers))
        med = {k: statistics.median(v) for k, v in runs.items()}
        print()
        print(f"{'points/s (median)':<34}" + "".join(f"{label:>22}" for label in trees))
        rows = [("hydroact sweep (local)", "sweep"), ("simulate_batch alone", "batch"),
                ("compiled integration alone", "integration")]
        if a.dask:
            rows.append((f"hydroact sweep --workers {a.workers}", "dask"))
        for title, key in rows:
            print(f"{title:<34}" + "".join(f"{med[(label, key)]:>22.0f}" for label in trees))
        print()
        for label in trees:
            share = med[(label, "sweep")] / med[(label, "integration")]
            print(f"{label}: the sweep runs at {share:.0%} of the integration-only rate "
                  f"(all runs: {', '.join(f'{v:.0f}' for v in runs[(label, 'sweep')])} points/s)")
            if a.dask:
                print(f"{label}: dask / local per-core throughput = "
                      f"{med[(label, 'dask')] / a.workers / (med[(label, 'sweep')] / (os.cpu_count() or 1)):.2f}")
        if a.baseline:
            before, after = (med[(label, "sweep")] for label in trees)
            print(f"\nhydroact sweep: {before:.0f} -> {after:.0f} points/s ({after / before:.2f}x); "
                  f"target >= 1500 points/s: {'met' if after >= 1500 else 'NOT met'}")
    finally:
        if tmp_tree is not None:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tmp_tree)], check=False)


if __name__ == "__main__":
    main()
