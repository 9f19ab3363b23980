"""Verification of the compiled Rodas4 integrator on problems with known exact solutions.

Problems (hydroact.solver.problems): p[0] = 1 Prothero-Robinson y' = lam (y - sin t) + cos t,
exact y = sin t; p[0] = 2 damped oscillator y'' + 2 zeta w y' + w^2 y = 0, whose exact
solution is written out below. Fixed steps are forced with h_init = h_max = h and
tolerances so loose (1e3) that no step is ever rejected; the tests check that no step
was rejected and that the step count is T/h.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from hydroact import (
    Actuator,
    Disturbance,
    IndependentAreaController,
    Rodas4,
    Servovalve,
    SimulationError,
    Step,
    simulate,
    simulate_batch,
)
from hydroact.solver import rodas

TAB = np.zeros((3, 1))


def call_integrate(p, tab, y0, t_out, bounds, imp, rtol, atol, scale, h_init, h_max, max_steps, y_out, exl=None):
    """Call the compiled ``rodas.integrate`` by parameter name (its signature is evolving)."""
    names = [n for n, prm in inspect.signature(rodas.integrate.py_func).parameters.items()
             if prm.default is inspect.Parameter.empty]
    vals = dict(p=p, tab=tab, y0=y0, t_out=t_out, bounds=bounds, imp=imp, rtol=rtol, atol=atol, scale=scale,
                h_init=h_init, h_max=h_max, max_steps=max_steps, y_out=y_out)
    if "exl" in names:
        vals["exl"] = np.zeros(0, dtype=np.int64) if exl is None else exl
    return rodas.integrate(*[vals[n] for n in names])


def run(prob, y0, t_end, h=None, rtol=1e3, t_out=None, max_steps=1_000_000):
    """Integrate a reference problem; fixed step h if given, else adaptive with rtol."""
    y0 = np.asarray(y0, dtype=float)
    n = y0.size
    t_out = np.array([t_end]) if t_out is None else np.asarray(t_out, dtype=float)
    y_out = np.full((t_out.size, n), np.nan)
    imp = np.arange(n, dtype=np.int64)
    if h is not None:
        tol, h0, hmax = 1e3, h, h
    else:
        tol, h0, hmax = rtol, 1e-6, math.inf
    status, t_last, y_last, stats = call_integrate(
        np.asarray(prob, dtype=float), TAB, y0, t_out, np.array([0.0, t_end]), imp, tol, np.full(n, tol),
        np.ones(n), h0, hmax, max_steps, y_out)
    return status, t_last, np.asarray(y_last), np.asarray(stats), y_out


def oscillator_exact(t, w: float, zeta: float) -> np.ndarray:
    """y(0) = 1, y'(0) = 0: y = e^{-zeta w t} (cos wd t + zeta w / wd sin wd t)."""
    wd = w * math.sqrt(1.0 - zeta * zeta)
    return np.exp(-zeta * w * np.asarray(t)) * (np.cos(wd * np.asarray(t)) + zeta * w / wd * np.sin(wd * np.asarray(t)))


def observed_orders(errors: list[float]) -> np.ndarray:
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


def test_fixed_steps_are_fixed() -> None:
    """The fixed-step recipe really takes T/h steps without rejection."""
    status, t_last, _, stats, _ = run([1.0, -1.0], [0.0], 2.0, h=0.1)
    assert status == rodas.SUCCESS and t_last == 2.0
    assert stats[1] == 0
    assert stats[0] == 20


def test_order_prothero_robinson_nonstiff() -> None:
    t_end = 2.0
    errs = []
    for h in (0.2, 0.1, 0.05, 0.025):
        status, _, y, stats, _ = run([1.0, -1.0], [0.0], t_end, h=h)
        assert status == rodas.SUCCESS and stats[1] == 0
        errs.append(abs(y[0] - math.sin(t_end)))
    orders = observed_orders(errs)
    assert np.all((orders >= 3.5) & (orders <= 4.6)), f"observed orders {orders}, errors {errs}"


def test_order_damped_oscillator() -> None:
    w, zeta, t_end = 1.0, 0.1, 5.0
    errs = []
    for h in (0.25, 0.125, 0.0625, 0.03125):
        status, _, y, stats, _ = run([2.0, w, zeta], [1.0, 0.0], t_end, h=h)
        assert status == rodas.SUCCESS and stats[1] == 0
        errs.append(abs(y[0] - oscillator_exact(t_end, w, zeta)))
    orders = observed_orders(errs)
    assert np.all((orders >= 3.5) & (orders <= 4.6)), f"observed orders {orders}, errors {errs}"


def test_prothero_robinson_stiff() -> None:
    """lam = -1e4 with h |lam| up to 2000: stable, small error, decreasing with h.

    A Rosenbrock method has stage order 1, so in the stiff regime the classical order is
    not seen (order reduction); for this stiffly accurate, L-stable method the error is
    instead O(h / |lam|), which vanishes as the problem gets stiffer.
    """
    t_end = 2.0
    errs = []
    for h in (0.2, 0.1, 0.05, 0.025):
        status, _, y, stats, _ = run([1.0, -1e4], [0.0], t_end, h=h)
        assert status == rodas.SUCCESS and stats[1] == 0
        errs.append(abs(y[0] - math.sin(t_end)))
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    assert max(errs) < 1e-6
    # stiffer is more accurate at fixed h (error ~ 1/|lam|)
    e = [abs(run([1.0, lam], [0.0], t_end, h=0.05)[2][0] - math.sin(t_end)) for lam in (-1e4, -1e6)]
    assert e[1] < 0.05 * e[0]


def test_tolerance_proportionality() -> None:
    w, zeta, t_end = 1.0, 0.1, 5.0
    rtols = (1e-4, 1e-6, 1e-8, 1e-10)
    errs = []
    for rtol in rtols:
        status, _, y, _, _ = run([2.0, w, zeta], [1.0, 0.0], t_end, rtol=rtol)
        assert status == rodas.SUCCESS
        errs.append(abs(y[0] - oscillator_exact(t_end, w, zeta)))
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    ratio = np.asarray(errs) / np.asarray(rtols)
    # error proportional to the tolerance: the ratio stays within a factor 10 over 6 decades
    assert ratio.max() / ratio.min() < 10.0, ratio
    assert ratio.max() < 10.0


def test_dense_output_order() -> None:
    """Outputs between steps come from Rodas4's continuous extension (order 3): error O(h^4).

    Halving a fixed step must divide the error between steps by about 2^4 = 16 (an
    extension of order 2 would give 8); at h = 0.1 the error (4e-7 measured) is far below
    linear interpolation's h^2/8 max|y''| = 1.2e-3 for y = sin t.
    """
    t_end = 2.0
    errs = []
    for h in (0.1, 0.05, 0.025):
        t_out = np.arange(0.0, t_end, h) + 0.37 * h  # never on a step
        status, _, _, _, y_out = run([1.0, -1.0], [0.0], t_end, h=h, t_out=t_out)
        assert status == rodas.SUCCESS
        errs.append(np.max(np.abs(y_out[:, 0] - np.sin(t_out))))
    assert errs[0] < 1e-6
    orders = observed_orders(errs)
    assert np.all((orders > 3.5) & (orders < 4.5)), orders


def test_dense_output_stiff_within_tolerance() -> None:
    """Stiff Prothero-Robinson (lam = -1e4), rtol 1e-6: the steps grow to ~0.1 s while the
    solution (sin t) still bends; without control of the extension's own error the outputs
    between steps were 560x the tolerance off (a Hermite interpolant: 670x) while every
    step end was within it. The extension's start slope is now checked against the end slope
    of the step before."""
    t_out = np.linspace(0.0, 2.0, 401)
    status, _, _, _, y = run([1.0, -1e4], [0.0], 2.0, rtol=1e-6, t_out=t_out)
    assert status == rodas.SUCCESS
    assert np.max(np.abs(y[:, 0] - np.sin(t_out)) / (1e-6 * (1.0 + np.abs(np.sin(t_out))))) < 10.0


def test_failure_reports_time_and_state() -> None:
    status, t_last, y_last, stats, y_out = run([2.0, 1.0, 0.1], [1.0, 0.0], 5.0, rtol=1e-8, max_steps=5,
                                               t_out=np.linspace(0.0, 5.0, 11))
    assert status == rodas.MAX_STEPS
    assert 0.0 < t_last < 5.0
    assert np.all(np.isfinite(y_last))
    # the state returned is the solution at t_last
    assert y_last[0] == pytest.approx(float(oscillator_exact(t_last, 1.0, 0.1)), abs=1e-6)
    assert np.isnan(y_out[-1]).all()  # the unreached outputs are not invented


def test_nonfinite_rhs_fails_cleanly() -> None:
    """An unknown problem code makes the RHS NaN: the integrator must stop with an error."""
    status, t_last, y_last, _, _ = run([99.0], [1.0], 1.0, rtol=1e-6)
    assert status != rodas.SUCCESS
    assert status in rodas.STATUS_TEXT
    assert t_last == 0.0 and y_last[0] == 1.0


def test_simulate_raises_simulation_error() -> None:
    with pytest.raises(SimulationError, match=r"t = ") as info:
        simulate(Actuator(), Step(duration=0.1), solver=Rodas4(max_steps=5))
    err = info.value
    assert 0.0 <= err.t < 0.1
    assert all(math.isfinite(v) for v in err.state.values())
    assert "maximum number of steps" in str(err)


def test_successful_run_has_no_nan() -> None:
    """A run long enough to settle: finite states, outputs and metrics (a metric is only
    nan by design when the response never reaches a level, e.g. not settled yet, and the
    peak time of a response without overshoot)."""
    r = simulate(Actuator(), Step())
    assert np.all(np.isfinite(r.states)) and np.all(np.isfinite(r.outputs))
    m = r.metrics()
    assert all(math.isfinite(v) for k, v in m.items() if not (k == "peak_time" and m["overshoot"] == 0.0))
    assert math.isfinite(m["peak_time"]) == (m["overshoot"] > 0.0)


@pytest.mark.parametrize("duration, sample_time", [(0.03, 1e-4), (0.7, 1e-3)])
def test_output_grid_ends_at_duration_without_nan(duration: float, sample_time: float) -> None:
    exp = Step(duration=duration, sample_time=sample_time)
    t = exp.times()
    assert t[0] == 0.0 and t[-1] <= duration
    r = simulate(Actuator(), exp)
    assert np.all(np.isfinite(r.states)) and np.all(np.isfinite(r.outputs))


@pytest.mark.parametrize("experiment", [Step(duration=0.1), Disturbance()], ids=["step", "disturbance"])
def test_batch_rows_equal_single_runs_bit_for_bit(experiment) -> None:
    """simulate_batch runs the integrator compiled inside a parallel loop; each row must
    still be exactly what simulate() gives for that actuator, whatever else is in the
    batch (sweeps compare tables from different processes and resumed runs exactly)."""
    base = Actuator()
    acts = [base.with_values(**{"accumulators.stiffness": float(k)}) for k in np.logspace(4, 8, 16)] + [
        base.replace(accumulator_1=None, accumulator_2=None),
        base.replace(controller=IndependentAreaController()),
        base.replace(servovalve=Servovalve(order=2)),
    ]
    batch = simulate_batch(acts, experiment)
    assert batch.errors == [None] * len(acts)
    for act, row in zip(acts, batch.results, strict=True):
        single = simulate(act, experiment)
        assert row is not None
        np.testing.assert_array_equal(row.states, single.states)
        assert row.stats.accepted_steps == single.stats.accepted_steps
