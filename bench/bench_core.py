"""Core performance benchmark of hydroact, side by side with plain SciPy.

Run:  python bench/bench_core.py [--quick]   (from the repository root, in the project's venv)

Prints, in one run:

1. machine info (cores, numba threading layer and thread count, versions);
2. per-simulation wall time of ``hydroact.simulate`` (default Rodas4, after a
   warm-up so no JIT compile is timed; median of >= 20 runs) and its solver-only
   time ``Result.stats.wall_time``, against the independent plain-Python model
   integrated by SciPy LSODA (bench/reference_numpy.py) and against SciPy LSODA on
   hydroact's compiled RHS (``ScipyReference(method="LSODA")``), at the same
   tolerances, for the Step and the Disturbance experiments on ``Actuator()``;
3. a breakdown of where ``simulate()`` spends its time (assemble / steady-state
   root solve / compiled integration / outputs / Result construction) and a short
   cProfile;
4. agreement of the metrics between hydroact and the independent reference;
5. a 1000-point accumulator-stiffness sweep (log-spaced 1e4..1e8 N/m on both
   accumulators), both experiments per point, through ``simulate_batch``: total
   wall time, points/s, and the split into assembly, compiled batch integration
   and result construction;
6. the targets next to the measurements.

The instrumentation wraps hydroact functions in this process only (monkeypatching
module attributes, restored afterwards); nothing under src/ is modified.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import importlib
import io
import math
import os
import platform
import pstats
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np

T_IMPORT0 = time.perf_counter()
import numba
import reference_numpy as ref
import scipy

import hydroact as h
import hydroact.model.assembly as hasm
from hydroact import metrics

# the module (the attribute hydroact.simulate is the function)
hsim = importlib.import_module("hydroact.simulate")

T_IMPORT = time.perf_counter() - T_IMPORT0

TARGET_STEP_S = 1e-3
TARGET_SPEEDUP = 50.0
TARGET_SWEEP_S = 1.0


# --------------------------------------------------------------------------------------
# instrumentation helpers
# --------------------------------------------------------------------------------------
class Timers:
    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self.n: dict[str, int] = defaultdict(int)

    def wrap(self, name: str, fn):  # type: ignore[no-untyped-def]
        def inner(*a, **k):  # type: ignore[no-untyped-def]
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[name] += time.perf_counter() - t0
                self.n[name] += 1

        return inner


@contextlib.contextmanager
def instrumented(timers: Timers):
    """Time assemble, steady_state, outputs_of, Result() and the compiled batch call."""
    patches = [
        (hsim, "assemble"),
        (hsim, "outputs_of"),
        (hsim, "Result"),
        (hasm, "steady_state"),
        (hsim.rodas, "integrate_batch"),
        (hsim.rodas, "integrate"),
    ]
    saved = []
    for mod, name in patches:
        if hasattr(mod, name):
            orig = getattr(mod, name)
            saved.append((mod, name, orig))
            setattr(mod, name, timers.wrap(name, orig))
    try:
        yield timers
    finally:
        for mod, name, orig in saved:
            setattr(mod, name, orig)


def med(xs: list[float]) -> float:
    return statistics.median(xs)


def fmt_t(s: float) -> str:
    if not math.isfinite(s):
        return "nan"
    if s < 1e-3:
        return f"{s * 1e6:7.1f} us"
    if s < 1.0:
        return f"{s * 1e3:7.2f} ms"
    return f"{s:7.2f} s "


def ok(flag: bool) -> str:
    return "MET" if flag else "NOT MET"


def rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


# --------------------------------------------------------------------------------------
def machine_info() -> None:
    cpu = platform.processor() or "?"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count() or 1
    try:
        layer = numba.threading_layer()
    except ValueError:
        layer = "(not initialised yet)"
    print("== machine ==")
    print(f"  load average      : {' '.join(f'{x:.2f}' for x in os.getloadavg())} (other work on the machine skews timings)")
    print(f"  cpu               : {cpu}")
    print(f"  cores             : os.cpu_count()={os.cpu_count()}, usable (affinity)={affinity}")
    print(f"  numba             : {numba.__version__}, threading layer={layer}, "
          f"threads={numba.get_num_threads()} (NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS})")
    print(f"  python / numpy / scipy / hydroact : {platform.python_version()} / {np.__version__} / "
          f"{scipy.__version__} / {h.__version__}")
    print(f"  import hydroact   : {T_IMPORT:.2f} s (numba cache load / compile)")


def time_side_by_side(act: h.Actuator, exp, rounds: int, hy_per_round: int = 10) -> dict:
    """Interleaved timing: each round runs the reference, LSODA on the compiled RHS, and
    ``hy_per_round`` hydroact simulations, so that all three see the same machine load."""
    hy, hy_solver, rf, sc, paired = [], [], [], [], []
    r_hy = r_ref = r_sc = None
    scipy_solver = h.ScipyReference(method="LSODA")
    for _ in range(rounds):
        t0 = time.perf_counter()
        r_ref = ref.simulate_reference(act, exp)
        rf.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        r_sc = h.simulate(act, exp, scipy_solver)
        sc.append(time.perf_counter() - t0)
        this_round = []
        for _ in range(hy_per_round):
            t0 = time.perf_counter()
            r_hy = h.simulate(act, exp)
            this_round.append(time.perf_counter() - t0)
            hy_solver.append(r_hy.stats.wall_time)
        hy += this_round
        # the reference against hydroact in the same round (same machine load)
        paired.append(rf[-1] / med(this_round))
    return {
        "hy": {"wall": med(hy), "wall_min": min(hy), "solver": med(hy_solver), "result": r_hy, "n": len(hy)},
        "ref": {"wall": med(rf), "wall_min": min(rf), "result": r_ref, "n": len(rf), "paired": med(paired)},
        "sc": {"wall": med(sc), "wall_min": min(sc), "result": r_sc, "n": len(sc)},
    }


def breakdown_simulate(act: h.Actuator, exp, n: int) -> dict:
    """Median split of one simulate() call: assemble (of which steady state), integrate, outputs, Result."""
    timers = Timers()
    walls = []
    with instrumented(timers):
        for _ in range(n):
            t0 = time.perf_counter()
            h.simulate(act, exp)
            walls.append(time.perf_counter() - t0)
    per = {k: v / n for k, v in timers.t.items()}
    per["wall"] = sum(walls) / n
    # steady-state residual evaluations (each one a Python -> numba dispatch)
    asm = hasm.assemble(act, exp)
    free_count = asm.implicit.size - (2 if exp.prescribed_motion else 0)
    per["free_states"] = free_count
    return per


def rest_method(act: h.Actuator, exp) -> str:
    """Which stage of the rest-state search found the initial state (and its residual)."""
    found: list = []
    orig = hasm.steady_state

    def recording(*a, **k):  # type: ignore[no-untyped-def]
        rs = orig(*a, **k)
        found.append(rs)
        return rs

    hasm.steady_state = recording  # type: ignore[assignment]
    try:
        hasm.assemble(act, exp)
    finally:
        hasm.steady_state = orig  # type: ignore[assignment]
    return f"{found[0].method}, residual {found[0].residual:.1e}" if found else "given state"


def profile_simulate(act: h.Actuator, exp, n: int, top: int) -> str:
    pr = cProfile.Profile()
    pr.enable()
    for _ in range(n):
        h.simulate(act, exp)
    pr.disable()
    s = io.StringIO()
    ps = pstats.Stats(pr, stream=s).strip_dirs().sort_stats("tottime")
    ps.print_stats(top)
    lines = [ln for ln in s.getvalue().splitlines() if ln.strip()]
    # keep the table (header + rows)
    start = next((i for i, ln in enumerate(lines) if ln.lstrip().startswith("ncalls")), 0)
    return "\n".join("    " + ln for ln in lines[start - 1 if start else 0:start + top + 1])


def _steps(results: list) -> np.ndarray:
    return np.array([(r.stats.accepted_steps + r.stats.rejected_steps) if r is not None else -1 for r in results])


def sweep(points: int, exps: list, reps: int = 2) -> dict:
    ks = np.logspace(4, 8, points)
    t0 = time.perf_counter()
    acts = [h.Actuator().with_values(**{"accumulator_1.stiffness": float(k), "accumulator_2.stiffness": float(k)})
            for k in ks]
    t_build = time.perf_counter() - t0
    out = {"build": t_build, "points": points, "exps": {}, "acts": acts}
    for exp in exps:
        # plain runs: the headline (best of ``reps``: the machine may be shared)
        totals = []
        br = None
        for _ in range(reps):
            br = None  # drop the previous run's ~0.5 GB of arrays first
            t0 = time.perf_counter()
            br = h.simulate_batch(acts, exp)
            totals.append(time.perf_counter() - t0)
        total = min(totals)
        ok_res = [r for r in br.results if r is not None]
        e = {
            "total": total, "totals": totals, "batch_wall_time": br.wall_time, "failures": sum(x is not None for x in br.errors),
            "errors": [x for x in br.errors if x][:2],
            "accepted": sum(r.stats.accepted_steps for r in ok_res),
            "rejected": sum(r.stats.rejected_steps for r in ok_res),
            "rhs": sum(r.stats.rhs_evaluations for r in ok_res), "jac": sum(r.stats.jacobians for r in ok_res),
            "steps": _steps(br.results),
            "bytes": sum(r.states.nbytes + r.outputs.nbytes for r in ok_res),
        }
        del br, ok_res
        # instrumented run: the split
        timers = Timers()
        with instrumented(timers):
            t1 = time.perf_counter()
            br2 = h.simulate_batch(acts, exp)
            e["i_total"] = time.perf_counter() - t1
        e["i_batch_wall_time"] = br2.wall_time
        del br2
        for key, name in (("assemble", "assemble"), ("steady", "steady_state"), ("integrate", "integrate_batch"),
                          ("outputs", "outputs_of"), ("result_ctor", "Result")):
            e[key] = timers.t.get(name, 0.0)  # outputs_of runs only when a result's outputs are read
        out["exps"][exp.name] = e
    return out


def thread_scaling(acts: list, exp, threads: int) -> tuple[float, float]:
    """Compiled batch time with 1 thread and with ``threads`` threads (instrumented integrate_batch)."""
    res = []
    for nt in (1, threads):
        numba.set_num_threads(nt)
        timers = Timers()
        with instrumented(timers):
            h.simulate_batch(acts, exp)
        res.append(timers.t.get("integrate_batch", math.nan))
    numba.set_num_threads(threads)
    return res[0], res[1]


def rhs_cost(act: h.Actuator, exp, n: int = 200_000) -> float:
    """Seconds per call of hydroact's compiled RHS, called from compiled code (no dispatch overhead)."""
    from numba import njit

    from hydroact.model.rhs import rhs

    @njit(cache=False)
    def loop(p, tab, y0, n):  # pragma: no cover - compiled
        dy = np.empty(y0.size)
        y = y0.copy()
        acc = 0.0
        for i in range(n):
            y[0] = y0[0] + 1e-9 * (i % 7)
            rhs(0.01, y, p, tab, 0.15, dy)
            acc += dy[2]
        return acc

    asm = hasm.assemble(act, exp)
    loop(asm.params, asm.table, asm.y0, 10)
    t0 = time.perf_counter()
    loop(asm.params, asm.table, asm.y0, n)
    return (time.perf_counter() - t0) / n


# --------------------------------------------------------------------------------------
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions and a 100-point sweep")
    ap.add_argument("--rounds", type=int, default=15,
                    help="interleaved timing rounds (each: 1 run of each SciPy version, 10 of hydroact)")
    ap.add_argument("--points", type=int, default=1000, help="sweep points")
    ap.add_argument("--sweep-reps", type=int, default=2, help="plain sweep repetitions (best is reported)")
    ap.add_argument("--max-load", type=float, default=0.5, help="wait for a load average below this")
    ap.add_argument("--wait", type=float, default=30.0, help="seconds to wait for a quiet machine")
    args = ap.parse_args()
    if args.quick:
        args.rounds, args.points = 5, 100
    t_start = time.perf_counter()
    # a shared machine skews every number below: wait (a little) for a quiet moment
    t_wait = time.perf_counter()
    while os.getloadavg()[0] > args.max_load and time.perf_counter() - t_wait < args.wait:
        time.sleep(2.0)
    if os.getloadavg()[0] > args.max_load:
        print(f"WARNING: 1-min load average {os.getloadavg()[0]:.2f} > {args.max_load}: other processes are "
              "competing for the cores; timings (and thread scaling) are pessimistic.\n")

    act = h.Actuator()
    experiments = [h.Step(), h.Disturbance()]

    # warm-up: JIT / cache load of every compiled entry point used below
    t0 = time.perf_counter()
    for exp in experiments:
        h.simulate(act, exp)
        h.simulate(act, exp, h.ScipyReference(method="LSODA"))
        h.simulate_batch([act, act], exp)
    t_warm = time.perf_counter() - t0

    machine_info()
    print(f"  warm-up (first calls incl. JIT/cache load): {t_warm:.2f} s")
    print()

    rows = {}
    for exp in experiments:
        rows[exp.name] = time_side_by_side(act, exp, args.rounds)

    print(f"== one simulation, default Actuator(), rtol={h.Rodas4().rtol:g}, "
          f"atol={h.Rodas4().rtol * h.Rodas4().atol_factor:g}*scale, same for both (wall, median) ==")
    print(f"  {'experiment':12s} {'hydroact':>11s} {'(min)':>11s} {'(solver)':>11s} {'py-overhd':>9s} | "
          f"{'ref LSODA':>11s} {'ratio':>7s} | {'LSODA+numba':>11s} {'ratio':>7s} | steps acc/rej, RHS evals, Jacobians")
    for name, r in rows.items():
        hy, rf, sc = r["hy"], r["ref"], r["sc"]
        st = hy["result"].stats
        over = (hy["wall"] - hy["solver"]) / hy["wall"]
        print(f"  {name:12s} {fmt_t(hy['wall']):>11s} {fmt_t(hy['wall_min']):>11s} {fmt_t(hy['solver']):>11s} "
              f"{over * 100:8.0f}% | "
              f"{fmt_t(rf['wall']):>11s} {rf['wall'] / hy['wall']:6.1f}x | {fmt_t(sc['wall']):>11s} "
              f"{sc['wall'] / hy['wall']:6.1f}x | {st.accepted_steps}/{st.rejected_steps}, {st.rhs_evaluations}, "
              f"{st.jacobians}")
    print(f"  (interleaved rounds: medians of {rows['step']['hy']['n']} hydroact runs and of "
          f"{rows['step']['ref']['n']} runs of each SciPy version; 'ratio' = SciPy wall / hydroact wall)")
    for name, r in rows.items():
        print(f"  {name:12s} ratio of the fastest runs (min/min): ref LSODA {r['ref']['wall_min'] / r['hy']['wall_min']:.1f}x, "
              f"LSODA+numba {r['sc']['wall_min'] / r['hy']['wall_min']:.1f}x; median of the per-round ratios "
              f"(each round's reference run over its hydroact median): {r['ref']['paired']:.1f}x")
    for name, r in rows.items():
        rf, sc = r["ref"], r["sc"]
        print(f"  {name:12s} ref LSODA: {rf['result'].stats.rhs_evaluations} RHS evals, "
              f"{fmt_t(rf['wall'] / max(rf['result'].stats.rhs_evaluations, 1))}/eval incl. integrator | "
              f"LSODA+numba RHS: {sc['result'].stats.rhs_evaluations} evals, "
              f"{fmt_t(sc['wall'] / max(sc['result'].stats.rhs_evaluations, 1))}/eval")
    print()

    print("== where simulate() spends its time (mean per call, instrumented) ==")
    c_rhs = rhs_cost(act, h.Step())
    st = rows["step"]["hy"]["result"].stats
    per_step = rows["step"]["hy"]["solver"] / max(st.accepted_steps + st.rejected_steps, 1)
    print(f"  compiled RHS: {fmt_t(c_rhs)} per call (from compiled code); Rodas4 step: {fmt_t(per_step)} per "
          f"attempted step, {st.rhs_evaluations / max(st.accepted_steps + st.rejected_steps, 1):.1f} RHS calls "
          f"per step -> RHS share of solver time ~{c_rhs * st.rhs_evaluations / rows['step']['hy']['solver'] * 100:.0f}%")
    for exp in experiments:
        b = breakdown_simulate(act, exp, 20)
        how = rest_method(act, exp)
        integ = b.get("integrate", math.nan)
        asmb = b.get("assemble", math.nan)
        steady = b.get("steady_state", math.nan)
        outs = b.get("outputs_of", 0.0)  # lazy: only when the outputs are read
        res = b.get("Result", 0.0)
        rest = b["wall"] - asmb - integ - outs - res
        print(f"  {exp.name:12s} total {fmt_t(b['wall'])}: assemble {fmt_t(asmb)} "
              f"(rest state {fmt_t(steady)}, {how}, {b['free_states']} free states) | "
              f"compiled integrate {fmt_t(integ)} ({integ / b['wall'] * 100:.0f}%) | outputs_of (lazy) {fmt_t(outs)} | "
              f"Result() {fmt_t(res)} | other {fmt_t(rest)}")
    print("  cProfile of 20 x simulate(Actuator(), Step()) (tottime, top 10):")
    print(profile_simulate(act, h.Step(), 20, 10))
    print()

    print("== metric agreement: hydroact (Rodas4) vs independent reference (LSODA) ==")
    for name, r in rows.items():
        a, b = r["hy"]["result"], r["ref"]["result"]
        c = r["sc"]["result"]
        if name == "step":
            pairs = [("rise_time", metrics.step_info(a).rise_time, metrics.step_info(b).rise_time,
                      metrics.step_info(c).rise_time)]
        else:
            pairs = [("max_disturbance_force", metrics.max_disturbance_force(a), metrics.max_disturbance_force(b),
                      metrics.max_disturbance_force(c))]
        pa, pb, pc = metrics.peak_pressures(a), metrics.peak_pressures(b), metrics.peak_pressures(c)
        pairs += [("peak_pressure_1", pa[0], pb[0], pc[0]), ("peak_pressure_2", pa[1], pb[1], pc[1])]
        for key, va, vb, vc in pairs:
            print(f"  {name:12s} {key:22s} hydroact {va:.8g}  reference {vb:.8g}  rel.diff {rel(va, vb):.1e}  "
                  f"(LSODA+numba {vc:.8g}, rel.diff {rel(va, vc):.1e})  tol 1e-3 {ok(rel(va, vb) <= 1e-3)}")
    print()

    print(f"== {args.points}-point accumulator-stiffness sweep (1e4..1e8 N/m, both accumulators), simulate_batch ==")
    sw = sweep(args.points, experiments, args.sweep_reps)
    tot = sum(e["total"] for e in sw["exps"].values())
    print(f"  building {args.points} Actuator objects (with_values): {fmt_t(sw['build'])} (not in the sweep time)")
    for name, e in sw["exps"].items():
        other = e["i_total"] - e["assemble"] - e["integrate"] - e["outputs"] - e["result_ctor"]
        print(f"  {name:12s} total {fmt_t(e['total'])} ({args.points / e['total']:6.0f} points/s; best of "
              f"{', '.join(fmt_t(x).strip() for x in e['totals'])}), "
              f"BatchResult.wall_time {fmt_t(e['batch_wall_time'])} (= stacking + integrate_batch + outputs_of/Result loop), failures {e['failures']}")
        print(f"  {'':12s} split (instrumented run, total {fmt_t(e['i_total'])}): "
              f"assemble {fmt_t(e['assemble'])} ({fmt_t(e['assemble'] / args.points)}/pt; steady-state root "
              f"{fmt_t(e['steady'])}) | compiled integrate_batch {fmt_t(e['integrate'])} "
              f"({fmt_t(e['integrate'] / args.points)}/pt wall on {numba.get_num_threads()} threads) | "
              f"outputs_of (lazy) {fmt_t(e['outputs'])} | Result() {fmt_t(e['result_ctor'])} | other {fmt_t(other)}")
        print(f"  {'':12s} solver work: {e['accepted']} accepted + {e['rejected']} rejected steps "
              f"({e['accepted'] / args.points:.0f}+{e['rejected'] / args.points:.0f} per point), "
              f"{e['rhs']} RHS evals, {e['jac']} Jacobians; "
              f"{fmt_t(e['integrate'] * numba.get_num_threads() / max(e['accepted'] + e['rejected'], 1))} "
              f"core-time per step")
        if e["errors"]:
            print(f"  {'':12s} first errors: {e['errors']}")
    # the step count across stiffness (where the work is)
    for name, e in sw["exps"].items():
        ks = np.logspace(4, 8, args.points)
        steps = e["steps"]
        sel = [0, args.points // 4, args.points // 2, 3 * args.points // 4, args.points - 1]
        print(f"  {name:12s} steps vs k: " + ", ".join(f"k={ks[i]:.0e}: {steps[i]}" for i in sel))
    print(f"  sweep, both experiments: {fmt_t(tot)}  ({args.points / tot:.0f} points/s for both experiments); "
          f"states+outputs kept in memory: {sum(e['bytes'] for e in sw['exps'].values()) / 1e6:.0f} MB")
    nthr = numba.get_num_threads()
    t1, tn = thread_scaling(sw["acts"], experiments[0], nthr)
    print(f"  thread scaling of the compiled step batch: 1 thread {fmt_t(t1)}, {nthr} threads {fmt_t(tn)} "
          f"-> speed-up {t1 / tn:.2f}x")
    print()

    nm = next(iter(rows))
    step_wall = rows["step"]["hy"]["wall"]
    speed = min(r["ref"]["wall"] / r["hy"]["wall"] for r in rows.values())
    scale_note = "" if args.points == 1000 else f" (scaled x{1000 / args.points:g} from {args.points} points)"
    tot1000 = tot * 1000 / args.points
    del nm
    print("== targets ==")
    print(f"  one step simulation <= 1 ms           : {fmt_t(step_wall)} (solver only "
          f"{fmt_t(rows['step']['hy']['solver'])})  {ok(step_wall <= TARGET_STEP_S)}")
    speed_min = min(r["ref"]["wall_min"] / r["hy"]["wall_min"] for r in rows.values())
    speed_paired = min(r["ref"]["paired"] for r in rows.values())
    print(f"  >= 50x faster than the SciPy version  : {speed:.1f}x (medians; {speed_min:.1f}x fastest runs; "
          f"{speed_paired:.1f}x per-round pairs; the lower of step/disturbance)  {ok(speed >= TARGET_SPEEDUP)}")
    print(f"  1000-point sweep, both exps, <= 1 s   : {fmt_t(tot1000)}{scale_note} on "
          f"{numba.get_num_threads()} threads  {ok(tot1000 <= TARGET_SWEEP_S)}")
    comp = sum(e["integrate"] for e in sw["exps"].values()) * 1000 / args.points
    py = sum(e["assemble"] + e["outputs"] + e["result_ctor"] for e in sw["exps"].values()) * 1000 / args.points
    print(f"    of which (instrumented runs): compiled integrate_batch {fmt_t(comp)}, Python-side assemble + "
          f"outputs_of + Result {fmt_t(py)}")
    print(f"\n(benchmark wall time {time.perf_counter() - t_start:.1f} s; load average now "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})")


if __name__ == "__main__":
    main()
