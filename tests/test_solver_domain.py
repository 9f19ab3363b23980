"""Never silently wrong at any tolerance: physical-domain safety of the integrator.

The workload is a square-wave position servo whose chambers cavitate on every
reversal (rigid chambers, critically lapped spool, pressure feedback, a 1000 kg load
on a 32 mm cylinder). Without the domain check Rodas4 at rtol 1e-2..1e-4 let trial
stages drive a chamber below the vapour pressure, where the model's fluid is all
compliance, and ended tens of millimetres away from the converged trajectory with a
successful exit. The expected values below come from a run at rtol 1e-10 (whose
own error is checked against 1e-11) and from the tolerance the user asked for.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import Actuator, Rodas4, SquareWave, Step, simulate
from hydroact.components import Load, Spool
from hydroact.model import layout as L
from hydroact.model.assembly import pack
from hydroact.solver.domain import STAGE_WIDTHS, actuator_in_domain
from tests.test_solver import oscillator_exact, run


def cavitating_servo(duration: float = 1.5) -> tuple[Actuator, SquareWave]:
    """The long servo of bench/work_precision.py, shortened (three reversals)."""
    act = Actuator().replace(
        accumulator_1=None, accumulator_2=None,
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0),
        load=Load(mass=1000.0, damping=200.0, stiffness=0.0),
    ).with_values(**{"controller.pressure_gain": 2e-7, "controller.kp": 300.0, "piston.initial_position": -0.02})
    return act, SquareWave(duration=duration, amplitude=0.04, frequency=1.0, sample_time=1e-3)


@pytest.fixture(scope="module")
def servo_reference():
    act, exp = cavitating_servo()
    ref = simulate(act, exp, Rodas4(rtol=1e-10))
    return act, exp, ref


def test_servo_cavitates_in_the_reference(servo_reference) -> None:
    """The workload does what it is for: a chamber reaches the cavitation floor."""
    act, _, ref = servo_reference
    pmin = min(ref["p1"].min(), ref["p2"].min())
    assert act.fluid.vapour_pressure < pmin < act.fluid.vapour_pressure + act.fluid.cavitation_width


@pytest.mark.parametrize("rtol", [1e-2, 1e-3, 1e-4, 1e-6])
def test_loose_tolerance_stays_near_the_converged_servo(servo_reference, rtol: float) -> None:
    """Max position error within 10x what the tolerance implies (rtol x the 1 cm position scale).

    Before the domain check: 74-83 mm at 1e-2..1e-4 (piston at the stroke end), now
    at most about the implied error."""
    act, exp, ref = servo_reference
    r = simulate(act, exp, Rodas4(rtol=rtol))
    implied = rtol * 0.01
    err = float(np.max(np.abs(r["x"] - ref["x"])))
    assert err <= 10.0 * implied, f"rtol {rtol}: max |x - x_ref| = {err * 1e3:.3g} mm"
    # the states the integrator accepted never leave the physical domain
    assert min(r.states[:, L.P1].min(), r.states[:, L.P2].min()) > act.fluid.vapour_pressure - STAGE_WIDTHS * 1e4
    if rtol <= 1e-3:
        assert r.stats.domain_rejections > 0  # the check is what keeps it there


def test_reference_itself_converged(servo_reference) -> None:
    act, exp, ref = servo_reference
    tighter = simulate(act, exp, Rodas4(rtol=1e-11))
    assert np.max(np.abs(tighter["x"] - ref["x"])) < 1e-9


@pytest.mark.parametrize("rtol", [10.0 ** -k for k in range(2, 11)])
def test_no_tolerance_is_far_from_the_exact_solution(rtol: float) -> None:
    """Small problems with known solutions, rtol 1e-2..1e-10 (atol = rtol): the error at
    every output time stays within 10x its tolerance-implied size atol + rtol |y|."""
    t_out = np.linspace(0.0, 5.0, 101)
    status, _, _, _, y = run([2.0, 1.0, 0.1], [1.0, 0.0], 5.0, rtol=rtol, t_out=t_out)
    assert status == 0
    exact = oscillator_exact(t_out, 1.0, 0.1)
    assert np.max(np.abs(y[:, 0] - exact) / (rtol + rtol * np.abs(exact))) <= 10.0
    status, _, _, _, y = run([1.0, -1e4], [0.0], 2.0, rtol=rtol, t_out=t_out * 0.4)
    assert status == 0
    exact = np.sin(t_out * 0.4)
    assert np.max(np.abs(y[:, 0] - exact) / (rtol + rtol * np.abs(exact))) <= 10.0


@pytest.mark.parametrize("rtol", [1e-2, 1e-4, 1e-6, 1e-8])
def test_default_step_within_implied_error(rtol: float) -> None:
    """The default actuator's step response: position within 10x rtol x 1 cm of rtol 1e-11."""
    exp = Step(duration=0.1)
    ref = simulate(Actuator(), exp, Rodas4(rtol=1e-11))
    r = simulate(Actuator(), exp, Rodas4(rtol=rtol))
    assert np.max(np.abs(r["x"] - ref["x"])) <= 10.0 * rtol * 0.01


def _state(p1: float = 8e6, p2: float = 8e6, x: float = 0.0) -> np.ndarray:
    y = np.zeros(L.N_STATES)
    y[L.P1], y[L.P2], y[L.X] = p1, p2, x
    return y


def test_domain_pressure_floor() -> None:
    """Vapour pressure 3 kPa, width 10 kPa (defaults): a stage may reach 3 widths below
    the floor, a step's result must stay above it."""
    p = pack(Actuator())
    pv, w = 3e3, 1e4
    assert actuator_in_domain(_state(), p, False)
    assert actuator_in_domain(_state(p1=pv + 1.0), p, False)
    assert not actuator_in_domain(_state(p1=pv), p, False)
    assert actuator_in_domain(_state(p2=pv - 2.9 * w), p, True)
    assert not actuator_in_domain(_state(p2=pv - 3.1 * w), p, True)
    assert not actuator_in_domain(_state(p1=math.nan), p, True)


def test_domain_stops() -> None:
    """Stroke 0.1 m, stop stiffness 1e8 N/m, largest force (16 MPa - 3 kPa) x 2 x 4.901 cm^2 =
    15.7 kN: allowed penetration max(10 x 15.7 kN / 1e8, 5 % x 0.1 m) = 5 mm."""
    act = Actuator()
    p = pack(act)
    half = 0.05
    assert actuator_in_domain(_state(x=half + 4.9e-3), p, True)
    assert not actuator_in_domain(_state(x=half + 5.1e-3), p, True)
    assert not actuator_in_domain(_state(x=-half - 5.1e-3), p, False)
    # an accumulator with 10 mm travel and 1e8 N/m stops: max(10 x 15.997e6 Pa x 1 cm^2 / 1e8 = 0.16 mm,
    # 5 % x 10 mm) = 0.5 mm allowed
    acc = act.accumulator_1.__class__(travel_min=0.0, travel_max=0.01)
    p = pack(act.replace(accumulator_1=acc))
    y = _state()
    y[L.XA1] = 0.01 + 0.45e-3
    assert actuator_in_domain(y, p, True)
    y[L.XA1] = 0.01 + 0.55e-3
    assert not actuator_in_domain(y, p, True)
    y[L.XA1] = -0.55e-3
    assert not actuator_in_domain(y, p, True)
    # no limits set: no check
    y[L.XA1] = 1.0
    free = act.accumulator_1.__class__(travel_min=None, travel_max=None)
    assert actuator_in_domain(y, pack(act.replace(accumulator_1=free)), True)
