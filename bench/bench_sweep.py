"""Sweep throughput: ``hydroact sweep`` points/s before/after a change, and local vs a Dask LocalCluster.

Run:  python bench/bench_sweep.py [--points 1000] [--repeat 3] [--baseline REV] [--phases] [--dask]
      [--workers 2]

The sweep is an accumulator-stiffness sweep (log-spaced 1e4..1e8 N/m on both
accumulators, the step and the disturbance experiment at every point, default
durations and the sweep's tolerance ``hydroact.simulate.STUDY_RTOL``), run by the
command line in a fresh subprocess each time, as users run it:

    hydroact sweep --preset default --param "accumulators.stiffness=log:1e4 N/m:1e8 N/m:N" --out DIR

Reported per source tree (this one, and with ``--baseline REV`` that git revision,
checked out into a temporary worktree): the sweep's own points/s (after start-up, as
it prints it), and, measured in the same rounds at the same tolerance, ``simulate_batch``
alone on the same points, its compiled integration alone (``BatchResult.wall_time``),
which bounds what a sweep can reach, and (trees that have it) the compiled loop of the
sweep's own path, integration plus metrics (``simulate_batch(output="metrics")``). The
sweep's rate is printed as a share of the integration-only rate. Runs are interleaved (one
of each per round, ``--repeat`` rounds); medians are reported and, since other load on the
machine slows single runs, the best round too. Each tree gets one untimed warm-up run
first (a fresh checkout compiles its numba cache).

With ``--phases``, each round also times the phases of the sweep path in-process for each
tree (building the points, assembling both experiments, simulate_batch and its integration,
the Python metrics over stacked Results, the compiled metrics path).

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
    """simulate_batch alone over the sweep's points, both experiments, at the sweep's tolerance (prints JSON).

    ``integration_pps``: the compiled integration alone (``BatchResult.wall_time`` with Result
    objects); ``fused_pps``: where the tree has it, the compiled loop of the sweep's path, the
    integration with each run's metrics (``output="metrics"``).
    """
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
    out = {"batch_pps": n / wall, "integration_pps": n / integ}
    try:
        h.simulate_batch(acts[:2], exps["step"], solver, output="metrics")
    except TypeError:  # a tree without compiled metrics
        pass
    else:
        fused = sum(h.simulate_batch(acts, exps[name], solver, output="metrics").wall_time
                    for name in ("step", "disturbance"))
        out["fused_pps"] = n / fused
    print(json.dumps(out))


class _Stacked:
    """Results of one batch as the (n_runs, n_times) rows metrics.summaries reads (copied per signal)."""

    def __init__(self, results: list) -> None:  # type: ignore[type-arg]
        self.t, self.experiment = results[0].t, results[0].experiment
        self.actuator, self.actuators = results[0].actuator, [r.actuator for r in results]
        import numpy as np

        self.atol = np.stack([r.atol for r in results])  # the solver tolerances: the settling check's noise floors
        self._results = results

    def __getitem__(self, name: str) -> object:
        import numpy as np

        return np.stack([r[name] for r in self._results])


def phases_child(n: int) -> None:
    """In-process time of each phase of the sweep path for ``n`` points x (step, disturbance) (prints JSON).

    Second of two rounds (the first loads the compiled code and warms the caches of the tree);
    a tree with a rest-state cache has it emptied before assembling.
    """
    import numpy as np

    import hydroact as h
    from hydroact import metrics
    from hydroact.config import read_config
    from hydroact.model import assembly
    from hydroact.simulate import STUDY_RTOL, Rodas4
    from hydroact.studies.grid import apply_point

    solver = Rodas4(rtol=STUDY_RTOL)
    cfg = read_config("default", [])
    ks = np.geomspace(1e4, 1e8, n)
    out: dict[str, float] = {}
    for _ in range(2):
        for cache in ("_REST_CACHE", "_PARTS_CACHE"):
            getattr(assembly, cache, {}).clear()
        t = time.perf_counter()
        points = [apply_point(cfg, ("accumulators.stiffness",), [k]) for k in ks]
        out["build points (apply_point)"] = time.perf_counter() - t
        acts = [a for a, _ in points]
        t = time.perf_counter()
        for name in ("step", "disturbance"):
            for a in acts:
                assembly.assemble(a, cfg.experiments[name])
        out["assemble (2 experiments)"] = time.perf_counter() - t
        for cache in ("_REST_CACHE", "_PARTS_CACHE"):
            getattr(assembly, cache, {}).clear()
        sb = integ = met = 0.0
        for name in ("step", "disturbance"):
            t = time.perf_counter()
            b = h.simulate_batch(acts, cfg.experiments[name], solver)
            sb += time.perf_counter() - t
            integ += b.wall_time
            t = time.perf_counter()
            metrics.summaries(_Stacked([r.metric_signals for r in b.results if r is not None]))
            met += time.perf_counter() - t
            del b
        out["simulate_batch (Results)"], out["  of which integrate_batch"] = sb, integ
        out["metrics.summaries (Python)"] = met
        try:
            for cache in ("_REST_CACHE", "_PARTS_CACHE"):
                getattr(assembly, cache, {}).clear()
            sm = fused = 0.0
            for name in ("step", "disturbance"):
                t = time.perf_counter()
                b = h.simulate_batch(acts, cfg.experiments[name], solver, output="metrics")
                sm += time.perf_counter() - t
                fused += b.wall_time
            out["simulate_batch (output=metrics)"], out["  of which integrate_and_measure"] = sm, fused
        except TypeError:  # a tree without compiled metrics
            pass
    print(json.dumps(out))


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


def batch_run(src: Path, n: int, child: str = "--child") -> dict[str, float]:
    proc = subprocess.run([sys.executable, __file__, child, "--points", str(n)], capture_output=True,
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
    ap.add_argument("--phases", action="store_true", help="also time each phase of the sweep path in-process")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--phases-child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        batch_child(a.points)
        return
    if a.phases_child:
        phases_child(a.points)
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
              f"sweep {SPEC.format(n=a.points)}, step + disturbance, rtol = STUDY_RTOL, {a.repeat} interleaved "
              f"rounds, medians (best of the rounds in brackets)")
        for src in trees.values():  # untimed: compiles a cold numba cache
            sweep_run(src, 8)
            batch_run(src, 8)
        runs: dict[tuple[str, str], list[float]] = {}
        phases: dict[str, list[dict[str, float]]] = {}
        for _ in range(a.repeat):
            for label, src in trees.items():
                runs.setdefault((label, "sweep"), []).append(sweep_run(src, a.points))
                b = batch_run(src, a.points)
                for key, col in (("batch_pps", "batch"), ("integration_pps", "integration"), ("fused_pps", "fused")):
                    if key in b:
                        runs.setdefault((label, col), []).append(b[key])
                if a.dask:
                    runs.setdefault((label, "dask"), []).append(sweep_run(src, a.points, a.workers))
                if a.phases:
                    phases.setdefault(label, []).append(batch_run(src, a.points, "--phases-child"))
        med = {k: statistics.median(v) for k, v in runs.items()}
        best = {k: max(v) for k, v in runs.items()}
        print()
        print(f"{'points/s, median (best)':<40}" + "".join(f"{label:>24}" for label in trees))
        rows = [("hydroact sweep (local)", "sweep"), ("simulate_batch alone (Results)", "batch"),
                ("compiled integration alone", "integration"),
                ("compiled integration + metrics alone", "fused")]
        if a.dask:
            rows.append((f"hydroact sweep --workers {a.workers}", "dask"))
        for title, key in rows:
            cells = [f"{med[(label, key)]:.0f} ({best[(label, key)]:.0f})" if (label, key) in med else "-"
                     for label in trees]
            print(f"{title:<40}" + "".join(f"{c:>24}" for c in cells))
        print()
        for label in trees:
            share = med[(label, "sweep")] / med[(label, "integration")]
            share_best = best[(label, "sweep")] / best[(label, "integration")]
            print(f"{label}: the sweep runs at {share:.0%} of the integration-only rate (best rounds: "
                  f"{share_best:.0%}; all sweep runs: {', '.join(f'{v:.0f}' for v in runs[(label, 'sweep')])} "
                  f"points/s)")
            if (label, "fused") in med:
                print(f"{label}: ... and at {med[(label, 'sweep')] / med[(label, 'fused')]:.0%} of its own compiled "
                      f"loop (integration + metrics, no time series kept) alone (best rounds: "
                      f"{best[(label, 'sweep')] / best[(label, 'fused')]:.0%})")
            if a.dask:
                print(f"{label}: dask / local per-core throughput = "
                      f"{med[(label, 'dask')] / a.workers / (med[(label, 'sweep')] / (os.cpu_count() or 1)):.2f}")
        if a.baseline:
            before, after = (med[(label, "sweep")] for label in trees)
            b_best, a_best = (best[(label, "sweep")] for label in trees)
            print(f"\nhydroact sweep: {before:.0f} -> {after:.0f} points/s ({after / before:.2f}x; best rounds "
                  f"{b_best:.0f} -> {a_best:.0f}); target >= 1500 points/s: {'met' if after >= 1500 else 'NOT met'}")
        if phases:
            keys = list(dict.fromkeys(k for rounds in phases.values() for r in rounds for k in r))
            print(f"\n{'phase, s per ' + str(a.points) + ' points (median)':<40}"
                  + "".join(f"{label:>24}" for label in phases))
            for k in keys:
                cells = [f"{statistics.median(r[k] for r in rounds):.3f}" if all(k in r for r in rounds) else "-"
                         for rounds in phases.values()]
                print(f"{k:<40}" + "".join(f"{c:>24}" for c in cells))
    finally:
        if tmp_tree is not None:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tmp_tree)], check=False)


if __name__ == "__main__":
    main()
