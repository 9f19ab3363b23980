"""Sweep throughput and memory: local executor vs a Dask LocalCluster with 2 workers.

Run:  python bench/bench_sweep.py [--points 1000 10000] [--workers 2] [--chunk-size 128] [--repeat 2]

For each number of points, an accumulator-stiffness sweep (log-spaced 1e4..1e8 N/m on
both accumulators, the step and the disturbance experiment at every point, default
durations) is run twice, each time in a fresh subprocess:

- local: ``run_sweep`` in-process, chunks one after another, each parallel over all
  cores with numba threads;
- dask: a ``LocalCluster`` of N single-threaded worker processes (numba limited to
  one thread each, as ``hydroact sweep --workers N`` does), chunks as tasks.

Each case runs ``--repeat`` times (local and dask alternating) and the fastest run is
reported, since other load on the machine slows single runs. Reported: wall time of
the sweep (after warm-up / cluster start-up, which is shown separately), points per
second, points per second per core, and peak resident memory (``ru_maxrss``) of the
process running the sweep and, for Dask, of each worker.

Targets: Dask within 10 % of the local per-core throughput at 10000 points; peak
memory < 1 GiB for 10000 points.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = "accumulators.stiffness=log:1e4 N/m:1e8 N/m:{n}"


def _maxrss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def child(mode: str, n: int, workers: int, chunk_size: int, out: str) -> None:
    from hydroact.studies import plan_sweep, run_sweep
    from hydroact.studies.executors import DaskExecutor

    plan = plan_sweep("default", [SPEC.format(n=n)], experiments="both", chunk_size=chunk_size)
    rss_before = _maxrss_mib()
    report: dict[str, object] = {"mode": mode, "points": n}
    if mode == "local":
        s = run_sweep(plan, out)
        cores = os.cpu_count() or 1
        report.update(cores=cores, worker_rss_mib=[])
    else:
        t = time.perf_counter()
        with DaskExecutor(n_workers=workers) as ex:
            start = time.perf_counter() - t
            s = run_sweep(plan, out, scheduler=ex.cluster.scheduler_address)
            rss = ex.client.run(_maxrss_mib)
        report.update(cores=workers, worker_rss_mib=sorted(rss.values()), cluster_start_s=start)
    report.update(wall_s=s.wall_time, startup_s=s.startup_time, ok=s.n_ok, failed=s.n_failed,
                  pps=s.points_per_second, rss_mib=_maxrss_mib(), rss_before_sweep_mib=rss_before,
                  executor=s.executor)
    print(json.dumps(report))


def run(mode: str, n: int, workers: int, chunk_size: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="hydroact-bench-sweep-") as tmp:
        cmd = [sys.executable, __file__, "--child", mode, "--points", str(n), "--workers", str(workers),
               "--chunk-size", str(chunk_size), "--out", str(Path(tmp) / "out")]
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        total = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"{mode} {n}: failed\n{proc.stderr}")
    rep = json.loads(proc.stdout.strip().splitlines()[-1])
    rep["process_s"] = total
    return rep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunk-size", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs of each case, alternating local and dask; the fastest is reported (default 2)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        child(a.child, a.points[0], a.workers, a.chunk_size, a.out)
        return
    import numba

    import hydroact

    print(f"hydroact {hydroact.__version__}, {os.cpu_count()} cores, numba {numba.__version__} "
          f"({numba.config.NUMBA_NUM_THREADS} threads), python {sys.version.split()[0]}")
    print(f"sweep: {SPEC.format(n='N')}, step + disturbance (default durations), chunk size {a.chunk_size}")
    print()
    head = (f"{'points':>7} {'executor':<22} {'wall s':>7} {'start s':>7} {'pts/s':>7} {'pts/s/core':>10} "
            f"{'peak MiB (sweep proc)':>21} {'workers MiB':>14}")
    print(head)
    print("-" * len(head))
    results: dict[tuple[int, str], dict] = {}
    for n in a.points:
        runs: dict[str, list[dict]] = {"local": [], "dask": []}
        for _ in range(a.repeat):  # alternate, so a busy moment on the machine hits both
            for mode in ("local", "dask"):
                runs[mode].append(run(mode, n, a.workers, a.chunk_size))
        for mode in ("local", "dask"):
            r = min(runs[mode], key=lambda x: x["wall_s"])
            r["all_pps"] = [x["pps"] for x in runs[mode]]
            results[(n, mode)] = r
            label = "local" if mode == "local" else f"dask LocalCluster x{a.workers}"
            start = r.get("cluster_start_s", r["startup_s"])
            wrk = "/".join(f"{v:.0f}" for v in r["worker_rss_mib"]) or "-"
            print(f"{n:>7} {label:<22} {r['wall_s']:>7.1f} {start:>7.1f} {r['pps']:>7.1f} "
                  f"{r['pps'] / r['cores']:>10.1f} {r['rss_mib']:>21.0f} {wrk:>14}", flush=True)
            if a.repeat > 1:
                print(f"        (points/s of the {a.repeat} runs: {', '.join(f'{v:.1f}' for v in r['all_pps'])})")
            if r["failed"]:
                print(f"        ({r['failed']} points failed)")
    print()
    print("targets:")
    for n in a.points:
        loc, dsk = results[(n, "local")], results[(n, "dask")]
        ratio = (dsk["pps"] / dsk["cores"]) / (loc["pps"] / loc["cores"])
        mark = "" if n != 10000 else ("  [target: >= 0.90] " + ("met" if ratio >= 0.9 else "NOT met"))
        print(f"  {n:>6} points: dask / local per-core throughput = {ratio:.3f}{mark}")
        total_dask = dsk["rss_mib"] + sum(dsk["worker_rss_mib"])
        mem_mark = "" if n != 10000 else ("  [target: < 1024 MiB] " + ("met" if loc["rss_mib"] < 1024 else
                                                                         "NOT met"))
        print(f"  {n:>6} points: peak memory local {loc['rss_mib']:.0f} MiB{mem_mark}; dask client "
              f"{dsk['rss_mib']:.0f} MiB + workers {sum(dsk['worker_rss_mib']):.0f} MiB = {total_dask:.0f} MiB")


if __name__ == "__main__":
    main()
