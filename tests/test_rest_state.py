"""The initial rest state: found wherever the load can be held, exact enough that nothing drifts.

Holdability is decided here independently of hydroact's solver: the force the
actuator can hold at rest is computed from the orifice law and the valve areas at
full command (each control law's own area rule, as its docstring states), with
SciPy's brentq on the two chamber flow balances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import hydroact as h
from hydroact.components import InitialState
from hydroact.errors import SteadyStateError
from hydroact.model.assembly import assemble

RHO_DEFAULT = 870.0


def _q(act: h.Actuator, area: float, dp: float) -> float:
    v, f = act.valves, act.fluid
    return v.discharge_coefficient * area * math.sqrt(2.0 / f.density) * dp / (dp * dp + v.laminar_pressure ** 2) ** 0.25


def _full_command_areas(act: h.Actuator, extend: bool, p1: float, p2: float) -> tuple[float, float, float, float]:
    """Valve areas (s1, r1, s2, r2) at full valve command, from the documented laws."""
    s, pi = act.supply, act.piston
    leak = act.valves.leakage_area
    ctrl = act.controller
    if isinstance(ctrl, h.IndependentAreaController):
        amax = act.independent_valves.resolved(act.spool)
        if ctrl.law == h.IndependentLaw.FLOW_MATCHED:
            # supply valve fully open; return valve a_s r g(dp_s / dp_r), g = min(sqrt(.), limit)
            if extend:
                dps, dpr, r, a_s, cap = s.supply_pressure_1 - p1, p2 - s.return_pressure_2, pi.area_2 / pi.area_1, amax[0], amax[3]
            else:
                dps, dpr, r, a_s, cap = s.supply_pressure_2 - p2, p1 - s.return_pressure_1, pi.area_1 / pi.area_2, amax[2], amax[1]
            g = 0.0 if dps <= 0 else min(math.sqrt(dps / max(dpr, 1.0)), ctrl.ratio_limit)
            a_r = min(a_s * r * g, cap)
            areas = (a_s, 0.0, 0.0, a_r) if extend else (0.0, a_r, a_s, 0.0)
        else:
            # pressure compensated and proportional both open fully at stall
            areas = (amax[0], 0.0, 0.0, amax[3]) if extend else (0.0, amax[1], amax[2], 0.0)
    else:
        sp = act.spool
        w1, w2, xm = sp.area_gradient, sp.area_gradient * sp.side2_gradient_ratio, sp.max_stroke
        x = xm if extend else -xm
        areas = (w1 * max(0.0, x - sp.lap_supply_1), w1 * max(0.0, -x - sp.lap_return_1),
                 w2 * max(0.0, -x - sp.lap_supply_2), w2 * max(0.0, x - sp.lap_return_2))
    return tuple(a + leak for a in areas)  # type: ignore[return-value]


def holding_force(act: h.Actuator, extend: bool) -> float:
    """Hydraulic force at rest with the valve command at its limit [N] (independent of hydroact)."""
    s, pi, pa = act.supply, act.piston, act.fluid.ambient_pressure
    cl = pi.leakage_coefficient
    lo = min(s.return_pressure_1, s.return_pressure_2) - 1.0
    hi = max(s.supply_pressure_1, s.supply_pressure_2) + 1.0

    def p1_of(p2: float) -> float:
        def n1(p1: float) -> float:
            a = _full_command_areas(act, extend, p1, p2)
            return _q(act, a[0], s.supply_pressure_1 - p1) - _q(act, a[1], p1 - s.return_pressure_1) - cl * (p1 - p2)
        return brentq(n1, min(lo, p2 - 1), max(hi, p2 + 1), xtol=1e-4, rtol=1e-15)

    def n2(p2: float) -> float:
        p1 = p1_of(p2)
        a = _full_command_areas(act, extend, p1, p2)
        return _q(act, a[2], s.supply_pressure_2 - p2) - _q(act, a[3], p2 - s.return_pressure_2) + cl * (p1 - p2)

    p2 = brentq(n2, lo, hi, xtol=1e-4, rtol=1e-15)
    return (p1_of(p2) - pa) * pi.area_1 - (p2 - pa) * pi.area_2


def _hold(act: h.Actuator, duration: float = 1.0) -> h.CommandSeries:
    return h.CommandSeries(time=(0.0,), position=(act.piston.initial_position,), duration=duration, sample_time=1e-3)


def _drift(act: h.Actuator) -> tuple[float, float]:
    r = h.simulate(act, _hold(act))
    dx = float(np.max(np.abs(r["x"] - r["x"][0])))
    dp = max(float(np.max(np.abs(r["p1"] - r["p1"][0]))), float(np.max(np.abs(r["p2"] - r["p2"][0]))))
    return dx, dp


def _stable(act: h.Actuator) -> bool:
    """Stable at rest by the linear analysis of the simulated model (its friction smoothing included).

    Not the bare Jacobian at the rest state: where the valve rests at a corner of its characteristic
    (independent valves at null) its one-sided slope can call an unstable rest stable (a flow-matched
    law at kp 1000 1/m: +96 1/s, and the piston drifts 2.7 mm in 1 s), so the drift check would blame
    the rest state for an instability of the loop."""
    from hydroact.linear import UndeterminedError, closed_loop_stability

    try:
        return bool(closed_loop_stability(act, friction="regularised").stable)
    except UndeterminedError:
        return False


REPRODUCER = {
    "spool.lap_supply_1": 0.0, "spool.lap_return_1": 0.0, "spool.lap_supply_2": 0.0, "spool.lap_return_2": 0.0,
    "valves.leakage_area": 1e-11, "controller.pressure_gain": 3e-9, "piston.initial_position": 0.01,
    "piston.leakage_coefficient": 1e-11,
}


def test_issue_reproducer_has_a_rest_state_that_holds() -> None:
    """Critical laps, 6 L/min of cross-piston leakage at 10 MPa, pressure feedback, off mid-stroke:
    a 5 kN spring load against a 7.7 kN stall force. The old solver landed on a negative pressure."""
    act = h.Actuator().with_values(**REPRODUCER)
    assert holding_force(act, True) > act.load.stiffness * 0.01
    asm = assemble(act, _hold(act))
    pv = act.fluid.vapour_pressure
    assert asm.y0[2] > pv and asm.y0[3] > pv
    # the spring pushes with K x: the hydraulic force at rest balances it
    f_hyd = (asm.y0[2] - act.fluid.ambient_pressure) * act.piston.area_1 - (
        asm.y0[3] - act.fluid.ambient_pressure) * act.piston.area_2
    assert f_hyd == pytest.approx(act.load.stiffness * asm.y0[0], rel=1e-9)
    dx, dp = _drift(act)
    assert dx < 1e-6 and dp < 1e3


def test_tiny_leakage_rest_state_does_not_drift() -> None:
    """A critically lapped spool with 1e-13 m^2 of valve leakage: nearly flat flow balances."""
    act = h.Actuator().with_values(**{**REPRODUCER, "valves.leakage_area": 1e-13, "piston.leakage_coefficient": 0.0})
    dx, dp = _drift(act)
    assert dx < 1e-6 and dp < 1e3


def test_unholdable_load_is_refused_with_the_numbers() -> None:
    act = h.Actuator().with_values(**{"piston.external_force": -9000.0, "load.stiffness": 0.0})  # stall 7.7 kN
    assert holding_force(act, True) < 9000.0
    with pytest.raises(SteadyStateError, match="cannot hold") as err:
        assemble(act, _hold(act))
    assert "N" in str(err.value) and "u = +1" in str(err.value)


def test_cavitating_rest_state_is_refused() -> None:
    """Every source below the cavitation floor: no physical rest state."""
    act = h.Actuator(fluid=h.Fluid(vapour_pressure=4e6), supply=h.Supply(3.9e6, 3.9e6, 1e5, 1e5))
    with pytest.raises(SteadyStateError, match="cavitation floor"):
        assemble(act, _hold(act))


@st.composite
def physical_actuators(draw: st.DrawFn) -> tuple[h.Actuator, float, float]:
    """Random physical configurations with a load between -95 % and +95 % of the holding force."""
    u = lambda lo, hi: draw(st.floats(lo, hi, allow_nan=False))  # noqa: E731
    logu = lambda lo, hi: 10 ** u(math.log10(lo), math.log10(hi))  # noqa: E731
    a1 = logu(1e-4, 2e-3)
    a2 = a1 * (u(0.35, 1.0) if draw(st.booleans()) else 1.0)
    ps1 = u(7e6, 21e6)
    ps2 = ps1 if draw(st.booleans()) else u(7e6, 21e6)
    pr1 = u(1e5, 5e5)
    pr2 = pr1 if draw(st.booleans()) else u(1e5, 5e5)
    stroke = u(0.02, 0.3)
    lap = lambda: draw(st.sampled_from([0.0, u(-5e-6, 5e-6)]))  # noqa: E731
    spool = h.Spool(area_gradient=logu(1e-3, 2e-2), max_stroke=u(2e-4, 1e-3),
                    side2_gradient_ratio=a2 / a1 if draw(st.booleans()) else 1.0,
                    lap_supply_1=lap(), lap_return_1=lap(), lap_supply_2=lap(), lap_return_2=lap())
    x0 = u(-0.45, 0.45) * stroke
    # gains: the steady error (at most 2 / kp) keeps the piston inside the stroke, and
    # pressure feedback alone cannot saturate the valve (see the module docstring)
    kp = max(logu(20, 2000), 2.2 / (0.5 * stroke - abs(x0)))
    ki = draw(st.sampled_from([0.0, logu(10, 2000)]))
    kpp = draw(st.sampled_from([0.0, logu(1e-3, 0.9) / max(ps1, ps2)]))
    law = draw(st.sampled_from(["fixed", "pressure_compensated", "flow_matched", "proportional"]))
    ctrl = (h.FixedAreaController(kp=kp, ki=ki, pressure_gain=kpp) if law == "fixed" else
            h.IndependentAreaController(kp=kp, ki=ki, pressure_gain=kpp, law=law))
    acc = lambda: None if draw(st.booleans()) else h.Accumulator(stiffness=logu(1e4, 1e7), area=logu(2e-5, 3e-4))  # noqa: E731
    sv = h.Servovalve(order=1) if draw(st.booleans()) else h.Servovalve(order=2, natural_frequency=2 * math.pi * u(50, 300))
    kl = draw(st.sampled_from([0.0, logu(1e3, 1e6)]))
    # cross-piston leakage as a fraction of the valve's full flow at the full pressure
    # drop, so that holding a load needs anything from a crack to a wide-open valve
    dp_full = max(ps1, ps2) - min(pr1, pr2)
    q_full = 0.67 * spool.area_gradient * spool.max_stroke * math.sqrt(2.0 * dp_full / RHO_DEFAULT)
    c_leak = draw(st.sampled_from([0.0, u(0.02, 0.9)])) * q_full / dp_full
    base = h.Actuator(supply=h.Supply(ps1, ps2, pr1, pr2), spool=spool, controller=ctrl, servovalve=sv,
                      accumulator_1=acc(), accumulator_2=acc(), valves=h.Valves(leakage_area=logu(1e-13, 1e-9)),
                      piston=h.Piston(area_1=a1, area_2=a2, stroke=stroke, initial_position=x0,
                                      leakage_coefficient=c_leak),
                      load=h.Load(mass=logu(0.5, 100), stiffness=kl))
    f_lo, f_hi = holding_force(base, False), holding_force(base, True)
    frac = u(-0.95, 0.95)
    f_req = frac * (f_hi if frac > 0 else -f_lo)
    act = base.with_values(**{"piston.external_force": kl * x0 - f_req})
    return act, f_lo, f_hi


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(physical_actuators())
def test_holdable_loads_get_a_rest_state_that_does_not_drift(case: tuple[h.Actuator, float, float]) -> None:
    act, f_lo, f_hi = case
    need = act.load.stiffness * act.piston.initial_position - act.piston.external_force
    holdable = 0.999 * f_lo < need < 0.999 * f_hi
    try:
        assemble(act, _hold(act))
    except SteadyStateError as exc:
        assert not holdable, f"refused a holdable load ({f_lo:.6g} < {need:.6g} < {f_hi:.6g} N): {exc}"
        return
    if _stable(act):  # an unstable equilibrium is exact too, but rounding grows on it
        dx, dp = _drift(act)
        assert dx < 1e-6, f"piston drifted {dx:.3g} m in 1 s"
        assert dp < 1e3, f"pressure drifted {dp:.3g} Pa in 1 s"


def test_start_up_from_tank_pressure_sags_then_recovers_and_matches_the_reference() -> None:
    """Both chambers at return pressure at t = 0 with a 2 kN weight on the piston: it sags until
    the valve has built the holding pressure, then the loop brings it back."""
    act = h.Actuator(initial=InitialState(mode="given"), piston=h.Piston(external_force=-2000.0),
                     load=h.Load(stiffness=0.0))
    exp = h.CommandSeries(time=(0.0,), position=(0.0,), duration=0.3, sample_time=1e-4)
    ours = h.simulate(act, exp, h.Rodas4(rtol=1e-8))
    ref = h.simulate(act, exp, h.ScipyReference(method="Radau", rtol=1e-8))
    x = ours["x"]
    assert x[0] == 0.0 and ours["p1"][0] == act.supply.return_pressure_1
    i_min = int(np.argmin(x))
    assert x[i_min] < -1e-4  # it sags (the weight wins while the pressures build)
    assert abs(x[-1]) < 0.05 * abs(x[i_min])  # and recovers
    # the final pressures hold the weight: (p1 - p2) A = -F_ext
    f_hyd = (ours["p1"][-1] - ours["p2"][-1]) * act.piston.area_1
    assert f_hyd == pytest.approx(2000.0, rel=0.02)
    assert np.max(np.abs(x - ref["x"])) < 1e-3 * abs(x[i_min])
    assert np.max(np.abs(ours["p1"] - ref["p1"])) < 1e-3 * np.ptp(ref["p1"])


def test_given_state_fields_land_in_the_state_vector() -> None:
    ini = InitialState(mode="given", position=0.01, velocity=0.02, p1=5e6, p2=2e6, accumulator_1_position=1e-3,
                       spool_position=1e-4, integral_error=1e-3)
    act = h.Actuator(initial=ini, controller=h.FixedAreaController(ki=1.0))
    y = assemble(act, h.Step()).y0
    assert (y[0], y[1], y[2], y[3], y[4], y[8], y[16]) == (0.01, 0.02, 5e6, 2e6, 1e-3, 1e-4, 1e-3)
    # accumulator 2 unset: at rest where its spring balances p2 (k x = (p2 - pa) A)
    acc = act.accumulator_2
    assert y[6] == pytest.approx((2e6 - act.fluid.ambient_pressure) * acc.area / acc.stiffness)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"mode": "rest"}, "initial.mode"),
    ({"p1": 5e6}, "only used with mode = 'given'"),
    ({"mode": "given", "p1": -1.0}, "initial.p1"),
    ({"mode": "given", "area_s1": -1e-6}, "initial.area_s1"),
])
def test_initial_state_validation(kwargs: dict, fragment: str) -> None:
    with pytest.raises(h.ParameterError, match=fragment.replace(".", r"\.").replace("(", r"\(")):
        InitialState(**kwargs)


def test_initial_state_cross_checks_against_the_actuator() -> None:
    with pytest.raises(h.ParameterError, match="initial.position"):
        h.Actuator(initial=InitialState(mode="given", position=0.2))
    with pytest.raises(h.ParameterError, match="initial.spool_position"):
        h.Actuator(initial=InitialState(mode="given", spool_position=1e-2))
    with pytest.raises(h.ParameterError, match="accumulator_2 is absent"):
        h.Actuator(accumulator_2=None, initial=InitialState(mode="given", accumulator_2_position=0.0))


def test_initial_table_in_config_roundtrips_and_is_sweepable(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from hydroact.config import load_config, read_config

    act, _ = load_config("default", ["initial.mode=given", "initial.p1=5 MPa"])
    assert act.initial.p1 == 5e6
    text = read_config("default", ["initial.mode=given", "initial.p1=5 MPa"]).to_toml()
    assert "[initial]" in text
    path = tmp_path / "c.toml"
    path.write_text(text)
    again, _ = load_config(str(path))
    assert again == act
    with pytest.raises(h.ConfigError, match="initial.mode"):
        load_config("default", ["initial.mode=rest"])
    from hydroact.studies.sweep import plan_sweep

    plan = plan_sweep("default", ["initial.p1=[2e6, 4e6]"], overrides=["initial.mode=given"], experiments="step")
    assert plan is not None
