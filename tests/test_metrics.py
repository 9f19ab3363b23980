"""Metrics against closed forms on synthetic responses, and on the square wave."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroact as h
from hydroact import metrics
from hydroact.model import layout as L
from hydroact.result import Result, SolverStats


def _synthetic(t: np.ndarray, x: np.ndarray, x_cmd: float, exp: h.Step) -> Result:
    states = np.zeros((t.size, L.N_STATES))
    states[:, L.X] = x
    outputs = np.zeros((t.size, L.N_OUTPUTS))
    outputs[:, L.O_XD] = x_cmd
    stats = SolverStats(0, 0, 0, 0, "synthetic", 0.0)
    return Result(t=t, states=states, outputs=outputs, stats=stats, actuator=h.Actuator(), experiment=exp)


def test_first_order_rise_and_settling() -> None:
    tau, a = 0.01, 0.01
    t = np.linspace(0.0, 0.3, 300_001)
    r = _synthetic(t, a * (1 - np.exp(-t / tau)), a, h.Step(amplitude=a))
    info = metrics.step_info(r)
    assert info.rise_time == pytest.approx(tau * math.log(9.0), rel=1e-6)  # 10-90 %: tau ln 9
    assert info.settling_time == pytest.approx(tau * math.log(50.0), abs=2e-6)  # 2 % band: tau ln 50
    assert info.overshoot == 0.0


def test_second_order_overshoot_and_peak() -> None:
    zeta, wn, a = 0.3, 200.0, 0.01
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, 0.3, 300_001)
    x = a * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)))
    info = metrics.step_info(_synthetic(t, x, a, h.Step(amplitude=a)))
    assert info.overshoot == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-5)
    assert info.peak_time == pytest.approx(math.pi / wd, abs=2e-6)


def test_never_reaching_gives_nan_not_a_number_made_up() -> None:
    t = np.linspace(0.0, 0.1, 1001)
    info = metrics.step_info(_synthetic(t, 0.5e-3 * t / 0.1, 0.01, h.Step()))
    assert math.isnan(info.rise_time)


def test_square_wave_first_half_period_is_a_step() -> None:
    act = h.Actuator()
    sq = h.simulate(act, h.SquareWave(duration=10.0, frequency=0.1, sample_time=1e-3)).metrics()
    st = h.simulate(act, h.Step(duration=5.0, sample_time=1e-3)).metrics()
    for key in ("rise_time", "overshoot", "settling_time", "peak_pressure_1"):
        assert sq[key] == pytest.approx(st[key], rel=1e-4, abs=1e-9), key


# ----------------------------------------------------------------------------- closed forms, general steps


class _Signals:
    """A synthetic time series with the shape the metrics read (t, signals, actuator, experiment)."""

    def __init__(self, t: np.ndarray, exp: h.experiments.Experiment, **signals: np.ndarray) -> None:
        self.t, self.experiment, self.actuator = t, exp, h.Actuator()
        self._s = signals

    def __getitem__(self, name: str) -> np.ndarray:
        return self._s[name]


def _step_signals(t: np.ndarray, x0: float, amp: float, ts: float, progress) -> _Signals:  # type: ignore[no-untyped-def]
    """Position x0 + amp * progress(t - ts) after the step at ts (x0 before), command x0 -> x0 + amp."""
    tau = np.clip(t - ts, 0.0, None)
    x = x0 + amp * np.where(t >= ts, progress(tau), 0.0)
    xd = np.where(t >= ts, x0 + amp, x0)
    exp = h.Step(amplitude=amp, start_time=ts, duration=float(t[-1]), sample_time=float(t[1] - t[0]))
    return _Signals(t, exp, x=x, x_command=xd)


@pytest.mark.parametrize("x0, amp, ts", [(0.012, -0.007, 0.023), (-0.02, 0.004, 0.0), (0.003, 0.01, 0.05)])
def test_first_order_step_from_anywhere(x0: float, amp: float, ts: float) -> None:
    """x = x0 + A (1 - exp(-(t - ts)/tau)): rise tau ln 9 and 2 % settling tau ln 50 after ts,
    whatever the sign of A, the start x0 and the step time; final error A exp(-(T - ts)/tau)."""
    tau, dt = 0.008, 1e-5
    t = np.arange(0.0, 0.2 + dt / 2, dt)
    info = metrics.step_info(_step_signals(t, x0, amp, ts, lambda s: 1.0 - np.exp(-s / tau)))
    assert info.rise_time == pytest.approx(tau * math.log(9.0), abs=1e-8)
    assert info.settling_time == pytest.approx(tau * math.log(50.0), abs=1.0001 * dt)
    assert info.overshoot == 0.0
    assert info.steady_state_error == pytest.approx(amp * math.exp(-(t[-1] - ts) / tau), rel=1e-9)


def _second_order(zeta: float, wn: float):  # type: ignore[no-untyped-def]
    wd = wn * math.sqrt(1 - zeta**2)
    return lambda s: 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * s))


@pytest.mark.parametrize("x0, amp, ts", [(0.0, 0.01, 0.0), (0.015, -0.006, 0.017), (-0.01, 0.02, 0.004)])
def test_overshooting_second_order_step(x0: float, amp: float, ts: float) -> None:
    """Underdamped second order (zeta 0.35, wn 150 rad/s): overshoot exp(-zeta pi / sqrt(1 - zeta^2)),
    peak at pi / wd, rise between the first 10 % and 90 % crossings and 2 % settling at the last
    band crossing, both located by root finding on the analytic response (brentq)."""
    from scipy.optimize import brentq

    zeta, wn, dt = 0.35, 150.0, 1e-5
    y = _second_order(zeta, wn)
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 0.3 + dt / 2, dt)
    info = metrics.step_info(_step_signals(t, x0, amp, ts, y))
    t10 = brentq(lambda s: y(s) - 0.1, 0.0, math.pi / wd)
    t90 = brentq(lambda s: y(s) - 0.9, 0.0, math.pi / wd)
    assert info.rise_time == pytest.approx(t90 - t10, abs=1e-8)
    assert info.overshoot == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-6)
    assert info.peak_time == pytest.approx(math.pi / wd, abs=1.0001 * dt)
    # settling: |y - 1| last equals 0.02 between two extrema of the decaying oscillation
    s = np.arange(0.0, 0.25, 1e-6)
    outside = np.flatnonzero(np.abs(y(s) - 1.0) > 0.02)
    k = outside[-1]
    level = 1.0 + 0.02 * np.sign(y(s[k]) - 1.0)
    t_settle = brentq(lambda u: y(u) - level, s[k], s[k + 1])
    assert info.settling_time == pytest.approx(t_settle, abs=1.0001 * dt)


# ----------------------------------------------------------------------------- disturbance metric


def test_disturbance_metric_window_on_a_synthetic_force() -> None:
    """max |F - F(t0)| over the pulse t0..t0+T, F(t0) from the samples around t0 (t0 off the grid).
    The force steps from 1234 N to 1500 N before the pulse and has peaks: +900 N before the
    pulse (never counted), -300 N at t0 + 0.8 T (inside), +500 N 20 ms after it (only with
    window="all")."""
    exp = h.Disturbance(start_time=0.02035, pulse_duration=0.05, duration=0.2, sample_time=1e-4)
    t = exp.times()

    def tri(center: float, width: float, height: float) -> np.ndarray:
        return height * np.clip(1.0 - np.abs(t - center) / width, 0.0, None)

    t0, dur = exp.start_time, exp.pulse_duration
    c_in = round((t0 + 0.8 * dur) / 1e-4) * 1e-4  # peaks on samples
    c_out = round((t0 + dur + 0.02) / 1e-4) * 1e-4
    f = (1234.0 + 266.0 * (t >= t0 - 0.005) + tri(t0 - 0.01, 2e-3, 900.0) + tri(c_in, 3e-3, -300.0)
         + tri(c_out, 3e-3, 500.0))
    sig = _Signals(t, exp, force_actuator=f, force_load=0.5 * f)
    assert metrics.max_disturbance_force(sig) == pytest.approx(300.0, rel=1e-12)
    assert metrics.max_disturbance_force(sig, window="all") == pytest.approx(500.0, rel=1e-12)
    assert metrics.max_disturbance_force(sig, signal="force_load") == pytest.approx(150.0, rel=1e-12)


# ----------------------------------------------------------------------------- definitions at their edges
# (gaps a mutation sample found)
# - An ideal step response (the position takes the commanded value at the first sample of the
#   step): inside the settling band throughout, so the settling time is 0; the 10 % and 90 %
#   crossings are linearly interpolated between the last sample before the step and the first
#   one after it, so the rise time is 0.8 of a sample.
# - The oscillation verdict of :func:`hydroact.metrics.settling`: "a signal that reverses
#   direction by more than its band three or more times" in the final window oscillates. A
#   decaying zigzag with extremes 0 -> +5L -> -4L -> +3L -> -2L (L the band) reverses three
#   times, each by more than L; stopped at +3L it reverses twice and only "still moves".

_DT = 1e-3


@pytest.mark.parametrize("x0, amp", [(0.0, 0.01), (0.004, -0.007)])
def test_an_ideal_step_settles_at_once(x0: float, amp: float) -> None:
    t = np.arange(0, 101) * _DT
    ts = 0.02
    x = np.where(t >= ts - 1e-12, x0 + amp, x0)
    exp = h.Step(amplitude=amp, start_time=ts, duration=0.1, sample_time=_DT)
    info = metrics.step_info(_Signals(t, exp, x=x, x_command=x.copy()))
    assert info.settling_time == 0.0
    assert info.overshoot == 0.0
    assert info.rise_time == pytest.approx(0.8 * _DT, rel=1e-9)


def _zigzag(extremes: tuple[float, ...]) -> _Signals:
    """A 10 mm first-order step (tau 10 ms, at rest long before the final window), then a zigzag through
    ``extremes`` (in bands) in the final window."""
    t = np.arange(0, 401) * _DT
    amp = 0.01
    band = metrics.SETTLING_BAND * amp  # the position band: 2 % of the commanded change
    window_start = t[-1] - metrics.SETTLING_WINDOW * t[-1]
    knots = np.linspace(window_start + 5 * _DT, t[-1], len(extremes))
    x = amp * (1 - np.exp(-t / 0.01)) + band * np.interp(t, knots, extremes)
    n = t.size
    exp = h.Step(amplitude=amp, duration=float(t[-1]), sample_time=_DT)
    return _Signals(t, exp, x=x, x_command=np.full(n, amp), p1=np.full(n, 8e6), p2=np.full(n, 8e6),
                    valve_s1=np.zeros(n))


def test_three_reversals_beyond_the_band_oscillate() -> None:
    s = metrics.settling(_zigzag((0.0, 5.0, -4.0, 3.0, -2.0)))
    assert not s.settled and s.oscillating and "position oscillates" in s.reason


def test_two_reversals_only_still_move() -> None:
    s = metrics.settling(_zigzag((0.0, 5.0, -4.0, 3.0)))
    assert not s.settled and not s.oscillating and "position still moves" in s.reason
