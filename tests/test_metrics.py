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
