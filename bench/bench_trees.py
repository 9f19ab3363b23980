"""This source tree against another revision, interleaved: the compiled integration of the
work-precision workloads and ``simulate_batch`` on a sweep.

Run:  python bench/bench_trees.py --baseline REV [--rounds 9] [--rtols 1e-4,1e-6,1e-8] [--points 200]

Why: a change to the model's structure (issue 20: optional parts laid out as blocks) must not
slow the configurations that use none of them. Each tree (this one, and ``REV`` checked out
into a temporary worktree) runs in its own fresh subprocess per round, alternating, so that
load on the machine falls on both alike; each subprocess warms up (compiles or loads its numba
cache) untimed, then times, per workload and tolerance, the compiled Rodas4 integration from the
same assembled model (``time.thread_time`` around ``hydroact.simulate._run_rodas``: the CPU time
of the integration alone, robust to preemption), the best of three calls, and one
``simulate_batch`` of ``--points`` accumulator stiffnesses (log 1e4..1e8 N/m, the step, metrics
only: the sweep path's compiled loop; its ``wall_time``). Medians over rounds are printed, and the
ratio this tree / baseline (< 1: this tree is faster). The workloads are bench/work_precision.py's
(step, disturbance, the cavitating servo, a 5 Hz square wave), imported from each tree itself.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
sys.path.insert(0, {bench!r})
import numpy as np
import hydroact as h
from hydroact.model.assembly import assemble
from hydroact.simulate import _run_rodas
import work_precision as wp

rtols = {rtols!r}
out = {{}}
for name, (act, exp) in wp.workloads().items():
    asm = assemble(act, exp)
    _run_rodas(asm, h.Rodas4(rtol=rtols[0]), asm.times)  # warm-up: compile or load the cache
    for rt in rtols:
        best = float("inf")
        for _ in range(3):
            t0 = time.thread_time()
            _run_rodas(asm, h.Rodas4(rtol=rt), asm.times)
            best = min(best, time.thread_time() - t0)
        out[f"{{name}} rtol {{rt:g}}"] = best
acts = [h.Actuator().with_values(**{{"accumulators.stiffness": float(k)}})
        for k in np.logspace(4, 8, {points})]
h.simulate_batch(acts[:4], h.Step(), output="metrics")
b = h.simulate_batch(acts, h.Step(), output="metrics")
out["simulate_batch {points} points (wall)"] = b.wall_time
print(json.dumps(out))
"""


def _run(src: Path, rtols: list[float], points: int) -> dict[str, float]:
    code = CHILD.format(bench=str(src / "bench"), rtols=rtols, points=points)
    env = {"PYTHONPATH": str(src / "src"), "PATH": "/usr/bin:/bin", "NUMBA_NUM_THREADS": "2", "HOME": str(Path.home())}
    proc = subprocess.run([sys.executable, "-c", code], cwd=src, env=env, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{src}: child failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="git revision to compare with (e.g. main)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--rtols", default="1e-4,1e-6,1e-8")
    ap.add_argument("--points", type=int, default=200)
    args = ap.parse_args()
    rtols = [float(r) for r in args.rtols.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.baseline], cwd=REPO, check=True,
                       capture_output=True)
        try:
            trees = {"this": REPO, "baseline": base}
            for src in trees.values():  # untimed: fill each tree's numba cache
                _run(src, rtols[:1], 8)
            times: dict[str, dict[str, list[float]]] = {k: {} for k in trees}
            for r in range(args.rounds):
                order = list(trees.items()) if r % 2 == 0 else list(trees.items())[::-1]
                for label, src in order:
                    for key, v in _run(src, rtols, args.points).items():
                        times[label].setdefault(key, []).append(v)
                print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=REPO, check=False,
                           capture_output=True)
    print(f"{'workload':40s} {'this [ms]':>10s} {'baseline [ms]':>14s} {'ratio':>7s}")
    ratios = []
    for key in times["this"]:
        a = statistics.median(times["this"][key]) * 1e3
        b = statistics.median(times["baseline"][key]) * 1e3
        ratios.append(a / b)
        print(f"{key:40s} {a:10.3f} {b:14.3f} {a / b:7.3f}")
    geo = statistics.geometric_mean(ratios)
    print(f"geometric mean ratio this/baseline: {geo:.3f} over {len(ratios)} workloads, {args.rounds} rounds")


if __name__ == "__main__":
    main()
