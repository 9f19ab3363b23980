"""Work-precision benchmark: hydroact's integrator against other solvers on the same equations.

Run:  python bench/work_precision.py [--quick] [--rounds N]

Workloads (all on hydroact's compiled model, started from its steady state):

- ``step``: the default actuator, default 10 mm step, 0.3 s;
- ``disturbance``: the default actuator, default sin^2 disturbance, 0.2 s;
- ``servo``: a long square-wave position servo, 3 s at 1 Hz, 40 mm: rigid chambers, a
  critically lapped spool, pressure feedback, a 1000 kg load; the chambers cavitate to
  the vapour floor on each reversal (the workload of issue 10);
- ``square5``: the default preset under a 5 Hz, 10 mm square wave for 3 s (never settles).

The reference of each workload is hydroact at rtol 1e-10 (its own change against rtol 1e-11
is printed). Solvers, each integrating segment by segment between the same breakpoints
and writing the same output grid:

- hydroact Rodas4 at rtol 1e-3 .. 1e-8 in half decades (1e-3, 3e-4, 1e-4, ...), and hydroact
  Tsit5Rodas4 (Tsitouras 5(4) where the problem is not stiff, Rodas4 where it is) in decades; hydroact Ros34PW2 (the
  opt-in Rosenbrock-W method, Jacobian kept over up to 8 steps: ``hydroact-w``) and the same
  with a fresh Jacobian every step (``hydroact-w1``), at rtol 1e-3 .. 1e-9 (order 3: it needs
  tighter tolerances for the same error) in decades; hydroact Rodas5P (order 5, opt-in:
  ``hydroact-5p``) at rtol 1e-3 .. 1e-8 in half decades and 1e-9;
- numbalsoda LSODA (C++) on hydroact's compiled RHS as a numba cfunc, on the states scaled
  by hydroact's state scales so that its scalar atol equals hydroact's per-state one, at rtol
  1e-3 .. 1e-8 in half decades;
- SUNDIALS CVODE (BDF, dense, hydroact's analytic Jacobian) through scikit-sundae; its
  right-hand side and Jacobian are Python callbacks into the compiled model (so this
  measures CVODE plus about 1-2 us of Python per call, not a C driver);
- SciPy solve_ivp LSODA and Radau on the compiled RHS (``hydroact.ScipyReference``);
- fixed-step classical RK4 (explicit, compiled) at the output spacing divided by 1, 2, 3, 4, 8,
  16 and 64, and fixed-step Rodas4 (implicit) divided by 1, 4 and 16.

For each workload it prints every run (time, max position error, and the rise-time or
disturbance-force error), then, for each error level from 1 mm to 1e-6 mm (for the
disturbance, whose load motion is prescribed: relative force error 1e-2 .. 1e-8), the
fastest solver that reaches it and how much slower every other solver family's fastest run is.
Times are the CPU time of the calling thread (``time.thread_time``) around the integration
alone (every solver starts from the same assembled model), medians over interleaved rounds
(every configuration once per round). CPU time rather than elapsed time: on a loaded machine a
run longer than the scheduler's time slice is preempted, and its elapsed time then counts other
jobs (measured: 3x the CPU time on the 3 s runs at a load average of 20). A missing optional
package (``pip install hydroact[bench]``) is reported and skipped.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
from numba import carray, cfunc, njit

import hydroact as h
import hydroact.metrics as hmetrics
from hydroact.components import Load, Spool
from hydroact.model import layout as L
from hydroact.model.assembly import Assembled, assemble
from hydroact.model.jacobian import actuator_jacobian
from hydroact.model.rhs import rhs
from hydroact.simulate import _run_rodas, _run_scipy

try:
    from hydroact.simulate import Ros34PW2
except ImportError:  # releases before it (--solvers hydroact on an old checkout)
    Ros34PW2 = None
try:
    from hydroact.simulate import Rodas5P
except ImportError:
    Rodas5P = None
from hydroact.solver import rodas

try:
    import numbalsoda
except ImportError:  # reported in the output
    numbalsoda = None
try:
    from sksundae.cvode import CVODE
except ImportError:
    CVODE = None

LEVELS_MM = (1.0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
LEVELS_REL = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)


# --------------------------------------------------------------------------------------- workloads
def long_servo() -> tuple[h.Actuator, h.Experiment]:
    """The cavitating square-wave servo (also in tests/test_solver_domain.py, shortened there)."""
    act = h.Actuator().replace(
        accumulator_1=None, accumulator_2=None,
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0),
        load=Load(mass=1000.0, damping=200.0, stiffness=0.0),
    ).with_values(**{"controller.pressure_gain": 2e-7, "controller.kp": 300.0, "piston.initial_position": -0.02})
    return act, h.SquareWave(duration=3.0, amplitude=0.04, frequency=1.0, sample_time=1e-3)


def workloads() -> dict[str, tuple[h.Actuator, h.Experiment]]:
    return {
        "step": (h.Actuator(), h.Step()),
        "disturbance": (h.Actuator(), h.Disturbance()),
        "servo": long_servo(),
        "square5": (h.Actuator(), h.SquareWave(duration=3.0, frequency=5.0, amplitude=0.01, sample_time=1e-3)),
    }


def metric_error(res_x: np.ndarray, res_metric: float, ref_x: np.ndarray, ref_metric: float) -> tuple[float, float]:
    err_x = float(np.max(np.abs(res_x - ref_x))) if np.all(np.isfinite(res_x)) else math.inf
    err_m = abs(res_metric - ref_metric) / abs(ref_metric) if math.isfinite(res_metric) else math.inf
    return err_x, err_m


def key_metric(exp: h.Experiment, t: np.ndarray, states: np.ndarray, asm: Assembled) -> float:
    """Rise time (step-like) or max disturbance force, from the states (so every solver is judged alike)."""
    from hydroact.result import Result, SolverStats
    from hydroact.simulate import light_outputs_of, outputs_of

    r = Result(t=t, states=states, outputs=lambda: outputs_of(asm, states), light=lambda: light_outputs_of(asm, states),
               stats=SolverStats(0, 0, 0, 0, "", 0.0), actuator=h.Actuator(), experiment=exp)
    if isinstance(exp, h.Disturbance):
        return hmetrics.max_disturbance_force(r)
    return hmetrics.rise_time(r)


# --------------------------------------------------------------------------------------- solvers
def run_hydroact(asm: Assembled, solver: h.Rodas4) -> tuple[float, np.ndarray]:
    t0 = time.thread_time()
    states, _ = _run_rodas(asm, solver)
    return time.thread_time() - t0, states


def _segments(asm: Assembled):
    for a, b in zip(asm.bounds[:-1], asm.bounds[1:], strict=True):
        sel = (asm.times > a) & (asm.times <= b)
        yield a, b, 0.5 * (a + b), asm.times[sel]


class Reduced:
    """The evolving states of one assembled run, scaled by hydroact's state scales."""

    def __init__(self, asm: Assembled) -> None:
        self.asm = asm
        self.idx = np.sort(np.concatenate([asm.implicit, asm.explicit])).astype(np.int64)
        self.sc = asm.scale[self.idx].copy()
        self.u0 = asm.y0[self.idx] / self.sc

    def full(self, u: np.ndarray) -> np.ndarray:
        y = np.repeat(self.asm.y0[None, :], u.shape[0], axis=0)
        y[:, self.idx] = u * self.sc
        return y


# numbalsoda: data = [t_seg, n_act, n_par, n_tab, idx(n_act), scale(n_act), y0(25), params, table(3 x n_tab)]
_LSODA_SIG = "void(float64, CPointer(float64), CPointer(float64), CPointer(float64))"


@cfunc(numbalsoda.lsoda_sig if numbalsoda is not None else _LSODA_SIG)
def _lsoda_rhs(t, u_, du_, data_):
    head = carray(data_, (4,))
    na, npar, ntab = int(head[1]), int(head[2]), int(head[3])
    d = carray(data_, (4 + 2 * na + L.N_STATES + npar + 3 * ntab,))
    u = carray(u_, (na,))
    du = carray(du_, (na,))
    o = 4
    idx = d[o:o + na]
    sc = d[o + na:o + 2 * na]
    o += 2 * na
    y = d[o:o + L.N_STATES].copy()
    o += L.N_STATES
    p = d[o:o + npar]
    tab = d[o + npar:o + npar + 3 * ntab].reshape((3, ntab))
    for a in range(na):
        y[int(idx[a])] = u[a] * sc[a]
    dy = np.empty(L.N_STATES)
    rhs(t, y, p, tab, head[0], dy)
    for a in range(na):
        du[a] = dy[int(idx[a])] / sc[a]


def run_numbalsoda(asm: Assembled, rtol: float) -> tuple[float, np.ndarray]:
    red = Reduced(asm)
    data = np.concatenate([[0.0, red.idx.size, asm.params.size, asm.table.shape[1]], red.idx.astype(float), red.sc,
                           asm.y0, asm.params, asm.table.ravel()])
    u = red.u0.copy()
    rows = [u[None, :]]
    t0 = time.thread_time()
    for a, b, mid, t_in in _segments(asm):
        data[0] = mid
        t_eval = np.concatenate([[a], t_in[t_in < b], [b]])
        sol, ok = numbalsoda.lsoda(_lsoda_rhs.address, u, t_eval, data=data, rtol=rtol, atol=rtol, mxstep=500_000)
        if not ok:
            return time.thread_time() - t0, np.full((asm.times.size, L.N_STATES), np.nan)
        u = sol[-1].copy()
        rows.append(sol[1:] if t_in.size and t_in[-1] == b else sol[1:-1])
    wall = time.thread_time() - t0
    return wall, red.full(np.vstack(rows))


def run_cvode(asm: Assembled, rtol: float) -> tuple[float, np.ndarray]:
    red = Reduced(asm)
    n = L.N_STATES
    y = asm.y0.copy()
    dy = np.empty(n)
    jac = np.zeros((n, n))
    work = np.zeros(max(32, 2 * n))
    ix, sc = red.idx, red.sc
    ratio = sc[None, :] / sc[:, None]
    state = {"mid": 0.0}

    def f(t, u, du):
        y[ix] = u * sc
        rhs(t, y, asm.params, asm.table, state["mid"], dy)
        du[:] = dy[ix] / sc

    def jf(t, u, du, jj):
        y[ix] = u * sc
        actuator_jacobian(t, y, asm.params, asm.table, state["mid"], jac, work, dy)
        jj[:, :] = jac[np.ix_(ix, ix)] * ratio

    u = red.u0.copy()
    rows = [u[None, :]]
    t0 = time.thread_time()
    for a, b, mid, t_in in _segments(asm):
        state["mid"] = mid
        solver = CVODE(f, method="BDF", rtol=rtol, atol=rtol, linsolver="dense", jacfn=jf, max_num_steps=500_000)
        t_eval = np.concatenate([[a], t_in[t_in < b], [b]])
        sol = solver.solve(t_eval, u)
        if not sol.success:
            return time.thread_time() - t0, np.full((asm.times.size, L.N_STATES), np.nan)
        u = sol.y[-1].copy()
        rows.append(sol.y[1:] if t_in.size and t_in[-1] == b else sol.y[1:-1])
    wall = time.thread_time() - t0
    return wall, red.full(np.vstack(rows))


def run_scipy(asm: Assembled, method: str, rtol: float) -> tuple[float, np.ndarray]:
    t0 = time.thread_time()
    try:
        states, _ = _run_scipy(asm, h.ScipyReference(method=method, rtol=rtol))
    except h.SimulationError:
        return math.nan, np.full((asm.times.size, L.N_STATES), np.nan)
    return time.thread_time() - t0, states


@njit(cache=True)
def _rk4(p, tab, y0, times, bounds, m, y_out):
    """Classical RK4 with m equal steps per output interval (steps never straddle a breakpoint:
    the breakpoints lie on the output grid)."""
    y = y0.copy()
    n = y.size
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    yt = np.empty(n)
    y_out[0] = y
    s = 0
    for i in range(1, times.size):
        ta, tb = times[i - 1], times[i]
        # a breakpoint and its output time may differ in the last bits: compare with a margin
        while s < bounds.size - 2 and ta >= bounds[s + 1] - 1e-9 * (tb - ta):
            s += 1
        mid = 0.5 * (bounds[s] + bounds[s + 1])
        hh = (tb - ta) / m
        for j in range(m):
            t = ta + j * hh
            rhs(t, y, p, tab, mid, k1)
            for q in range(n):
                yt[q] = y[q] + 0.5 * hh * k1[q]
            rhs(t + 0.5 * hh, yt, p, tab, mid, k2)
            for q in range(n):
                yt[q] = y[q] + 0.5 * hh * k2[q]
            rhs(t + 0.5 * hh, yt, p, tab, mid, k3)
            for q in range(n):
                yt[q] = y[q] + hh * k3[q]
            rhs(t + hh, yt, p, tab, mid, k4)
            for q in range(n):
                y[q] += hh / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
        y_out[i] = y


def run_rk4(asm: Assembled, m: int) -> tuple[float, np.ndarray]:
    y_out = np.empty((asm.times.size, L.N_STATES))
    with np.errstate(all="ignore"):
        t0 = time.thread_time()
        _rk4(asm.params, asm.table, asm.y0, asm.times, asm.bounds, m, y_out)
        return time.thread_time() - t0, y_out


def run_fixed_rodas(asm: Assembled, hstep: float) -> tuple[float, np.ndarray]:
    y_out = np.full((asm.times.size, L.N_STATES), np.nan)
    atol = np.full(L.N_STATES, 1e3) * asm.scale
    t0 = time.thread_time()
    status, _, _, _ = rodas.integrate(asm.params, asm.table, asm.y0, asm.times, asm.bounds, asm.implicit,
                                      asm.explicit, 1e3, atol, asm.scale, hstep, hstep, 10_000_000, y_out)
    wall = time.thread_time() - t0
    return wall, y_out if status == rodas.SUCCESS else np.full_like(y_out, np.nan)


# --------------------------------------------------------------------------------------- driver
def configurations(act: h.Actuator, exp: h.Experiment, asm: Assembled, quick: bool) -> list[tuple[str, str, Callable]]:
    rt = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
    # the leading families also at half decades, and the fixed steps at every divisor up to 4 of the
    # output spacing: with decades and 4x steps only, a run a level asks for may fall between two
    # samples and the table credit a family with the next, more expensive one (the 5 Hz square wave at
    # 1e-2 mm: RK4 at 500 us beats Rodas4 at rtol 1e-3; with 1 ms and 250 us only it did not show)
    rt_fine = tuple(sorted({*rt, *(3.0 * r for r in rt[1:])}, reverse=True))
    cfg: list[tuple[str, str, Callable]] = [("hydroact", f"rtol {r:g}", (lambda r=r: run_hydroact(asm, h.Rodas4(r))))
                                            for r in rt_fine]
    if hasattr(h, "Tsit5Rodas4"):  # absent in releases before it (--solvers hydroact on an old checkout)
        cfg += [("hydroact-auto", f"rtol {r:g}", (lambda r=r: run_hydroact(asm, h.Tsit5Rodas4(r)))) for r in rt]
    if Ros34PW2 is not None:
        rw = (*rt, 1e-9)
        big = 5_000_000  # order 3: at rtol 1e-9 the 5 Hz square wave takes more than the default budget
        cfg += [("hydroact-w", f"rtol {r:g}", (lambda r=r: run_hydroact(asm, Ros34PW2(r, max_steps=big))))
                for r in rw]
        cfg += [("hydroact-w1", f"rtol {r:g}",
                 (lambda r=r: run_hydroact(asm, Ros34PW2(r, max_steps=big, jacobian_reuse=1)))) for r in rw]
    if Rodas5P is not None:
        cfg += [("hydroact-5p", f"rtol {r:g}", (lambda r=r: run_hydroact(asm, Rodas5P(r)))) for r in (*rt_fine, 1e-9)]
    if numbalsoda is not None:
        cfg += [("numbalsoda", f"rtol {r:g}", (lambda r=r: run_numbalsoda(asm, r))) for r in rt_fine]
    if CVODE is not None:
        cfg += [("cvode", f"rtol {r:g}", (lambda r=r: run_cvode(asm, r))) for r in (rt[::2] if quick else rt)]
    sp = (1e-3, 1e-5) if quick else (1e-3, 1e-5, 1e-7)
    cfg += [("scipy-lsoda", f"rtol {r:g}", (lambda r=r: run_scipy(asm, "LSODA", r))) for r in sp]
    cfg += [("scipy-radau", f"rtol {r:g}", (lambda r=r: run_scipy(asm, "Radau", r))) for r in sp]
    dt = float(asm.times[1] - asm.times[0])
    cfg += [("rk4-fixed", f"h {dt / m * 1e6:.3g} us", (lambda m=m: run_rk4(asm, m))) for m in (1, 2, 3, 4, 8, 16, 64)]
    cfg += [("rodas4-fixed", f"h {dt / m * 1e6:.3g} us", (lambda m=m: run_fixed_rodas(asm, dt / m)))
            for m in (1, 4, 16)]
    return cfg


def bench_workload(name: str, act: h.Actuator, exp: h.Experiment, rounds: int, quick: bool,
                   families: set[str] | None = None) -> None:
    asm = assemble(act, exp)
    ref = h.simulate(act, exp, h.Rodas4(rtol=1e-10))
    ref11 = h.simulate(act, exp, h.Rodas4(rtol=1e-11))
    ref_x = ref["x"]
    ref_m = key_metric(exp, ref.t, ref.states, asm)
    mname = "force" if isinstance(exp, h.Disturbance) else "rise time"
    print(f"\n=== {name}: {exp.duration:g} s, reference rtol 1e-10 ({ref.stats.accepted_steps} steps); "
          f"its max |x| change against rtol 1e-11: {np.max(np.abs(ref11['x'] - ref_x)) * 1e3:.2g} mm")
    cfgs = [c for c in configurations(act, exp, asm, quick) if families is None or c[0] in families]
    times: dict[int, list[float]] = {i: [] for i in range(len(cfgs))}
    errs: dict[int, tuple[float, float]] = {}
    for i, (fam, setting, fn) in enumerate(cfgs):  # warm-up (compilation), and the errors
        wall, states = fn()
        if states.shape[0] != asm.times.size:  # a solver that lost output rows is reported, not judged
            print(f"note: {fam} {setting} returned {states.shape[0]} of {asm.times.size} output rows")
            states = np.full((asm.times.size, L.N_STATES), np.nan)
        errs[i] = metric_error(states[:, L.X], key_metric(exp, asm.times, states, asm) if np.all(
            np.isfinite(states[:, L.X])) else math.nan, ref_x, ref_m)
    for rnd in range(rounds):
        for i, (fam, _, fn) in enumerate(cfgs):
            slow = fam.startswith("scipy") or fam == "cvode"
            if slow and rnd >= max(1, rounds // 3):
                continue
            reps = 1 if slow else 3
            times[i].append(statistics.median(fn()[0] for _ in range(reps)))
    med = {i: statistics.median(v) if v else math.nan for i, v in times.items()}
    print(f"{'solver':<14}{'setting':<14}{'time ms':>10}{'max |dx| mm':>13}{'rel ' + mname + ' err':>20}")
    for i, (fam, setting, _) in enumerate(cfgs):
        ex, em = errs[i]
        print(f"{fam:<14}{setting:<14}{med[i] * 1e3:>10.3f}{ex * 1e3:>13.3g}{em:>20.3g}")
    fams = list(dict.fromkeys(f for f, _, _ in cfgs))
    # under the disturbance the load motion is prescribed: the position error says nothing,
    # the force the actuator develops is what the experiment measures
    by_force = isinstance(exp, h.Disturbance)
    what, levels, unit = (("relative max-force error", LEVELS_REL, "rel") if by_force
                          else ("max position error", LEVELS_MM, "mm"))
    print(f"\nfastest per error level ({what}), {name}:")
    print(f"{'level ' + unit:>9}  {'fastest':<26}{'time ms':>9}   every other solver's fastest run / hydroact Rodas4's")
    for lev in levels:
        best: dict[str, tuple[float, str]] = {}
        for i, (fam, setting, _) in enumerate(cfgs):
            e = errs[i][1] if by_force else errs[i][0] * 1e3
            if e <= lev and math.isfinite(med[i]):
                if fam not in best or med[i] < best[fam][0]:
                    best[fam] = (med[i], setting)
        if not best:
            print(f"{lev:>9g}  (no solver)")
            continue
        win = min(best, key=lambda f: best[f][0])
        hyd = best.get("hydroact")
        ratios = "  ".join(f"{f} {best[f][0] / hyd[0]:.2f}x" if f in best else f"{f} -" for f in fams
                           if f != "hydroact") if hyd else "hydroact does not reach it"
        print(f"{lev:>9g}  {win + ' (' + best[win][1] + ')':<26}{best[win][0] * 1e3:>9.3f}   {ratios}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer rounds and tolerances")
    ap.add_argument("--rounds", type=int, default=None, help="interleaved timing rounds (default 9, quick 3)")
    ap.add_argument("--only", default=None, help="comma-separated workloads (step,disturbance,servo,square5)")
    ap.add_argument("--solvers", default=None,
                    help="comma-separated solver families (hydroact,hydroact-auto,hydroact-w,hydroact-w1,hydroact-5p,"
                         "numbalsoda,"
                         "cvode,scipy-lsoda,"
                         "scipy-radau,rk4-fixed,rodas4-fixed); default all")
    args = ap.parse_args()
    rounds = args.rounds or (3 if args.quick else 9)
    print(f"hydroact work-precision benchmark, python {sys.version.split()[0]}, {rounds} interleaved rounds")
    for pkg, mod in (("numbalsoda", numbalsoda), ("scikit-sundae (CVODE)", CVODE)):
        if mod is None:
            print(f"MISSING: {pkg} is not installed: its rows are left out (pip install 'hydroact[bench]')")
    wl = workloads()
    for name in (args.only.split(",") if args.only else wl):
        act, exp = wl[name]
        bench_workload(name, act, exp, rounds, args.quick, set(args.solvers.split(",")) if args.solvers else None)


if __name__ == "__main__":
    main()
