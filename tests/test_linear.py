"""Linear analysis against closed forms, against the nonlinear model, and against finite differences.

Expected values come from physics (the hydraulic natural frequency of a cylinder,
the series compliance of an accumulator), Merritt's valve coefficients (the facts
file's worked numbers), the nonlinear simulation of the same actuator, and central
differences of the right-hand side.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hydroact as h
from hydroact.errors import SteadyStateError
from hydroact.linear import (
    frequency_analysis,
    hydraulic_mode,
    linear_model,
    point_at,
    stability_scan,
    valve_coefficients,
)
from hydroact.model import layout as L
from hydroact.model.rhs import rhs

BETA = 1.2e9


def _closed_valve_cylinder(area_1: float, area_2: float, x0: float, accumulator: h.Accumulator | None = None):
    """A cylinder whose valves are shut (overlapped spool, no leakage), no spring, no friction."""
    act = h.Actuator(
        fluid=h.Fluid(bulk_modulus=BETA),
        piston=h.Piston(area_1=area_1, area_2=area_2, mass=0.5, viscous_friction=0.0, coulomb_friction=0.0,
                        initial_position=x0),
        accumulator_1=accumulator, accumulator_2=accumulator,
        valves=h.Valves(leakage_area=0.0),
        spool=h.Spool(lap_supply_1=1e-4, lap_return_1=1e-4, lap_supply_2=1e-4, lap_return_2=1e-4),
        load=h.Load(mass=20.0, damping=0.0, stiffness=0.0),
    )
    # a resting state holding no force: (p1 - pa) A1 = (p2 - pa) A2
    pa = act.fluid.ambient_pressure
    p1 = 8e6
    p2 = pa + (p1 - pa) * area_1 / area_2
    values = {"x": x0, "p1": p1, "p2": p2}
    if accumulator is not None:  # accumulators at rest under their pressure
        values["xa1"] = (p1 - pa) * accumulator.area / accumulator.stiffness
        values["xa2"] = (p2 - pa) * accumulator.area / accumulator.stiffness
    return act, point_at(act, values)


def _omega_h_closed_form(act: h.Actuator, x: float, compliance_extra: float = 0.0) -> float:
    pi, c1, c2 = act.piston, act.chamber_1, act.chamber_2
    v1 = c1.dead_volume + pi.area_1 * (0.5 * pi.stroke + x)
    v2 = c2.dead_volume + pi.area_2 * (0.5 * pi.stroke - x)
    m = pi.mass + act.load.mass
    return math.sqrt((pi.area_1 ** 2 / (v1 / BETA + compliance_extra)
                      + pi.area_2 ** 2 / (v2 / BETA + compliance_extra)) / m)


@pytest.mark.parametrize("area_2", [4.9e-4, 2.0e-4], ids=["symmetric", "asymmetric"])
@pytest.mark.parametrize("x", [-0.04, -0.01, 0.0, 0.02, 0.045])
def test_omega_h_equals_closed_form(area_2: float, x: float) -> None:
    act, op = _closed_valve_cylinder(4.9e-4, area_2, x)
    mode = hydraulic_mode(linear_model(act, op))
    assert mode is not None
    assert mode.natural_frequency == pytest.approx(_omega_h_closed_form(act, x), rel=5e-3)
    assert abs(mode.damping_ratio) < 1e-6  # no friction, no leakage, shut valves: undamped


@pytest.mark.parametrize("area_2", [4.9e-4, 2.0e-4], ids=["symmetric", "asymmetric"])
def test_omega_h_is_lowest_where_the_closed_form_says(area_2: float) -> None:
    a1 = 4.9e-4
    base, _ = _closed_valve_cylinder(a1, area_2, 0.0)
    pi, v01, v02 = base.piston, base.chamber_1.dead_volume, base.chamber_2.dead_volume
    # d/dx (A1^2/V1 + A2^2/V2) = 0  <=>  V1 / V2 = (A1 / A2)^(3/2)
    r = (a1 / area_2) ** 1.5
    half = 0.5 * pi.stroke
    x_star = (r * (v02 + area_2 * half) - v01 - a1 * half) / (a1 + r * area_2)
    xs = np.linspace(-0.045, 0.045, 61)
    w = [hydraulic_mode(linear_model(*_closed_valve_cylinder(a1, area_2, float(x)))).natural_frequency for x in xs]
    assert abs(xs[int(np.argmin(w))] - x_star) <= 0.5 * (xs[1] - xs[0]) + 1e-12
    if area_2 == a1:
        assert abs(x_star) < 1e-12  # symmetric cylinder, equal dead volumes: mid-stroke


@pytest.mark.parametrize("stiffness", [2e5, 1e6, 5e6])
def test_accumulators_lower_omega_h_as_the_series_compliance_predicts(stiffness: float) -> None:
    # light accumulator piston, no damping: its own resonance lies far above omega_h (quasi-static)
    acc = h.Accumulator(area=1e-4, mass=1e-4, damping=0.0, stiffness=stiffness)
    act, op = _closed_valve_cylinder(4.9e-4, 4.9e-4, 0.01, acc)
    w_acc = hydraulic_mode(linear_model(act, op)).natural_frequency
    w_rigid = _omega_h_closed_form(act, 0.01)
    w_series = _omega_h_closed_form(act, 0.01, compliance_extra=acc.area ** 2 / acc.stiffness)
    assert w_acc < w_rigid
    assert w_acc == pytest.approx(w_series, rel=5e-3)


# --- Merritt's valve coefficients (facts file: Cd 0.67, w = pi 0.01 m, rho 890, 19.9 MPa across) ---

CD, W, RHO, PS, PR = 0.67, math.pi * 0.01, 890.0, 20.0e6, 0.1e6


def _merritt_valve(lap: float) -> h.Actuator:
    return h.Actuator(
        fluid=h.Fluid(density=RHO),
        supply=h.Supply(supply_pressure_1=PS, supply_pressure_2=PS, return_pressure_1=PR, return_pressure_2=PR),
        valves=h.Valves(discharge_coefficient=CD, leakage_area=0.0),
        spool=h.Spool(area_gradient=W, max_stroke=1e-3, lap_supply_1=lap, lap_return_1=lap, lap_supply_2=lap,
                      lap_return_2=lap),
    )


def test_valve_coefficients_at_null_match_merritt() -> None:
    ps = PS - PR
    mid = 0.5 * (PS + PR)
    crit = valve_coefficients(_merritt_valve(0.0), 0.0, mid, mid)
    assert crit.kq == pytest.approx(3.147, rel=2e-4)  # Cd w sqrt(Ps/rho)
    assert crit.kq == pytest.approx(CD * W * math.sqrt(ps / RHO), rel=1e-5)
    u = 1e-4
    under = valve_coefficients(_merritt_valve(-u), 0.0, mid, mid)
    assert under.kq == pytest.approx(6.295, rel=2e-4)
    assert under.kc == pytest.approx(1.58e-11, rel=3e-3)
    assert under.kc == pytest.approx(CD * W * u * math.sqrt(ps / RHO) / ps, rel=1e-5)
    assert under.kp == pytest.approx(3.98e11, rel=3e-3)
    assert under.kp == pytest.approx(2 * ps / u, rel=1e-5)


@pytest.mark.parametrize("xv, pl", [(2e-4, 0.0), (5e-4, 5e6), (8e-4, -3e6)])
def test_valve_coefficients_off_null_match_merritt(xv: float, pl: float) -> None:
    # critical centre off null (Merritt eqs. 5-42..5-44): Kq = Cd w sqrt((Ps - pL)/rho),
    # Kc = Cd w xv sqrt((Ps - pL)/rho) / (2 (Ps - pL)), Kp = 2 (Ps - pL) / xv
    ps = PS - PR
    p1 = PR + 0.5 * (ps + pl)
    p2 = PR + 0.5 * (ps - pl)
    vc = valve_coefficients(_merritt_valve(0.0), xv / 1e-3, p1, p2)
    assert vc.kq == pytest.approx(CD * W * math.sqrt((ps - pl) / RHO), rel=1e-5)
    assert vc.kc == pytest.approx(CD * W * xv * math.sqrt((ps - pl) / RHO) / (2 * (ps - pl)), rel=1e-5)
    assert vc.kp == pytest.approx(2 * (ps - pl) / xv, rel=1e-5)
    assert vc.load_flow == pytest.approx(CD * W * xv * math.sqrt((ps - pl) / RHO), rel=1e-5)


# --- linear vs nonlinear ----------------------------------------------------------------------

def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    k = int(np.argmax(y >= level))
    assert k > 0 and y[k] >= level
    return float(t[k - 1] + (level - y[k - 1]) * (t[k] - t[k - 1]) / (y[k] - y[k - 1]))


def _rise_time(t: np.ndarray, x: np.ndarray, amplitude: float) -> float:
    """10-90 % rise time of a step of ``amplitude`` from ``x[0]`` (first crossings, interpolated)."""
    y = (x - x[0]) / amplitude
    return _crossing(t, y, 0.9) - _crossing(t, y, 0.1)


def _linear_step(model, t: np.ndarray, amplitude: float) -> np.ndarray:
    import control

    a, b, c, d, ins, outs = model.matrices("closed")
    i, j = ins.index("x_command"), outs.index("x")
    sys = control.ss(a, b[:, [i]], c[[j]], d[[j]][:, [i]])
    return control.step_response(sys, T=t).outputs.ravel() * amplitude


CRITICAL = h.Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0)
# (actuator, step as a fraction of the stroke). An underlapped spool is linear only while its
# excursion stays well below the underlap (2 um on the default valve: a 1e-4-of-stroke step
# moves the spool 1 um and the rise time differs by 16 %, see the next test), so those steps are smaller.
# The corner cases are linear at any amplitude, but their steps stay at 1e-5 of the stroke so that the
# piston's velocity stays far below piston.friction_velocity, where the simulated friction is the smoothed
# sign's damper (friction="regularised"): a 10 um step of the default loop reaches about 1 mm/s.
SMALL_STEPS = {
    "fixed area, underlapped spool": (h.Actuator(), 1e-6),
    "fixed area, critically lapped (valve null: corner)": (h.Actuator(spool=CRITICAL), 1e-5),
    "independent, pressure compensated (valve null: corner)": (
        h.Actuator(controller=h.IndependentAreaController(kp=200.0)), 1e-5),
    "independent, flow matched": (
        h.Actuator(controller=h.IndependentAreaController(kp=200.0, law="flow_matched")), 1e-5),
    "robot joint preset": (h.load_config("robot_joint")[0], 1e-6),
}


@pytest.mark.parametrize("name", list(SMALL_STEPS))
def test_small_step_rise_time_matches_nonlinear(name: str) -> None:
    act, frac = SMALL_STEPS[name]
    amp = frac * act.piston.stroke
    exp = h.Step(amplitude=amp, duration=0.1, sample_time=2e-5)
    res = h.simulate(act, exp, h.Rodas4(rtol=1e-8))
    # velocities here stay far below piston.friction_velocity, where the model's friction is its smoothed
    # sign's slope: the linearisation is checked against that model (the default linear model excludes it)
    lin = _linear_step(linear_model(act, friction="regularised"), res.t, amp)
    t_nl = _rise_time(res.t, res["x"], amp)
    t_lin = _rise_time(res.t, res["x"][0] + lin, amp)
    assert t_lin == pytest.approx(t_nl, rel=0.02)


def test_underlapped_valve_leaves_its_linear_range_within_the_underlap() -> None:
    act = h.Actuator()  # 2 um underlap, full command at 5 mm error: 10 um of error moves the spool 1 um
    m = linear_model(act, friction="regularised")  # as the model is below the friction velocity (see above)
    errs = []
    for amp in (1e-7, 1e-5):
        res = h.simulate(act, h.Step(amplitude=amp, duration=0.05, sample_time=1e-5), h.Rodas4(rtol=1e-9))
        t_lin = _rise_time(res.t, res["x"][0] + _linear_step(m, res.t, amp), amp)
        errs.append(abs(_rise_time(res.t, res["x"], amp) / t_lin - 1.0))
    assert errs[0] < 1e-3 < 0.05 < errs[1]


def test_large_step_diverges_from_linear() -> None:
    act = h.Actuator()
    amp = 0.008  # the valve saturates: the linear model knows no flow limit
    exp = h.Step(amplitude=amp, duration=0.3, sample_time=2e-4)
    res = h.simulate(act, exp)
    t_nl = _rise_time(res.t, res["x"], amp)
    t_lin = _rise_time(res.t, res["x"][0] + _linear_step(linear_model(act, friction="regularised"), res.t, amp), amp)
    assert t_nl > 1.5 * t_lin


@pytest.mark.parametrize("hz", [2.0, 10.0, 30.0, 60.0, 100.0])
def test_sine_response_matches_bode(hz: float) -> None:
    act = h.Actuator()
    model = linear_model(act, friction="regularised")  # a 1e-7 m sine stays below the friction velocity
    w = 2 * math.pi * hz
    amp = 1e-7  # within the underlapped valve's linear range (see above)
    settle = 0.15
    dur = settle + 4.0 / hz
    tt = np.arange(0.0, dur + 1e-12, 1.0 / (hz * 200))
    exp = h.CommandSeries(time=tuple(tt), position=tuple(amp * np.sin(w * tt)), duration=float(tt[-1]),
                          sample_time=1.0 / (hz * 200))
    res = h.simulate(act, exp, h.Rodas4(rtol=1e-8))
    keep = res.t >= settle
    t, x = res.t[keep], res["x"][keep] - res["x"][0]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), t - t.mean()])
    (s, c, _, _), *_ = np.linalg.lstsq(basis, x, rcond=None)
    mag_nl = math.hypot(s, c) / amp
    ph_nl = math.degrees(math.atan2(c, s))
    g = frequency_analysis(model, np.array([w])).closed_loop[0]
    assert 20 * math.log10(mag_nl) == pytest.approx(20 * math.log10(abs(g)), abs=0.5)
    d = (ph_nl - math.degrees(np.angle(g)) + 180.0) % 360.0 - 180.0
    assert abs(d) < 3.0


# --- Jacobian of the linear model vs central differences ----------------------------------------

def _fd_closed(model) -> tuple[np.ndarray, np.ndarray]:
    op = model.point
    idx = np.array(model.state_index)
    y0, p, tab = op.state, op.params.copy(), op.table
    f1, f2 = np.empty(L.N_STATES), np.empty(L.N_STATES)
    a = np.zeros((idx.size, idx.size))
    independent = int(p[L.K_CTRL_KIND]) != 0
    for j, k in enumerate(idx):
        d = 1e-6 * op.scale[k]
        yp, ym = y0.copy(), y0.copy()
        yp[k] += d
        # a closed independent valve never goes below closed: the upward difference is its slope
        one_sided = independent and L.U0 <= k < L.U0 + 4 and y0[k] <= 0.0
        if not one_sided:
            ym[k] -= d
        rhs(op.time, yp, p, tab, op.segment_time, f1)
        rhs(op.time, ym, p, tab, op.segment_time, f2)
        a[:, j] = (f1 - f2)[idx] / ((1 if one_sided else 2) * d)
    # inputs: position command (table), external force (parameter)
    b = np.zeros((idx.size, 2))
    for col, (where, k, d) in enumerate((("tab", 1, 1e-7), ("p", L.K_FEXT, 1e-2))):
        outs = []
        for sgn in (1.0, -1.0):
            pp, tt = p.copy(), tab.copy()
            if where == "tab":
                tt[k, :] += sgn * d
            else:
                pp[k] += sgn * d
            f = np.empty(L.N_STATES)
            rhs(op.time, y0, pp, tt, op.segment_time, f)
            outs.append(f[idx])
        b[:, col] = (outs[0] - outs[1]) / (2 * d)
    return a, b


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    x0=st.floats(-0.03, 0.03),
    load_fraction=st.floats(-0.4, 0.4),
    kp=st.floats(50.0, 600.0),
    log_k=st.floats(4.5, 7.5),
    independent=st.booleans(),
    order=st.sampled_from([1, 2]),
)
def test_linear_model_equals_central_differences(x0, load_fraction, kp, log_k, independent, order) -> None:
    act = h.Actuator().with_values(**{"piston.initial_position": x0, "controller.kp": kp,
                                      "accumulators.stiffness": 10 ** log_k, "servovalve.order": order})
    act = act.with_values(**{"piston.external_force": load_fraction * act.stall_force + act.load.stiffness * x0})
    if independent:
        act = act.replace(controller=h.IndependentAreaController(kp=kp))
    try:
        model = linear_model(act, friction="regularised")  # the right-hand side's own friction slope
    except SteadyStateError:
        return
    if any("null" in n or "lap point" in n for n in model.notes) or model.undetermined:
        return  # a corner of the valve characteristic: one-sided differences do not apply
    a, b, _, _, ins, _ = model.matrices("closed")
    a_fd, b_fd = _fd_closed(model)
    sc = model.point.scale[np.array(model.state_index)]
    a_s, a_fd_s = a * sc[None, :] / sc[:, None], a_fd * sc[None, :] / sc[:, None]
    np.testing.assert_allclose(a_s, a_fd_s, rtol=0, atol=1e-6 * np.abs(a_fd_s).max())
    for col, name in enumerate(("x_command", "external_force")):
        ref = b_fd[:, col] / sc
        np.testing.assert_allclose(b[:, ins.index(name)] / sc, ref, rtol=0, atol=1e-6 * np.abs(ref).max())


# --- stability ----------------------------------------------------------------------------------

def test_scan_agrees_with_single_and_with_simulation_near_the_boundary() -> None:
    # no dry friction: the friction-free linear model is then the small-signal model of the simulation
    base = h.Actuator().with_values(**{"piston.coulomb_friction": 0.0, "controller.ki": 0.0,
                                       "controller.pressure_gain": 0.0, "accumulators.damping": 40.0})
    kps = np.linspace(50.0, 600.0, 40)
    acts = [base.with_values(**{"controller.kp": float(k)}) for k in kps]
    scan = stability_scan(acts)
    for i in (0, 20, 39):
        single = h.closed_loop_stability(acts[i])
        assert single.max_real_part == pytest.approx(scan.max_real_part[i], rel=1e-9, abs=1e-9)
    k = int(np.nonzero(~scan.stable)[0][0])  # first unstable gain
    assert 0 < k
    # nonlinear cross-check on both sides of the boundary: a tiny step settles or grows
    for i, grows in ((max(k - 3, 0), False), (min(k + 3, kps.size - 1), True)):
        rate = scan.max_real_part[i]
        dur = min(max(4.0 / abs(rate), 0.1), 1.0)
        res = h.simulate(acts[i], h.Step(amplitude=1e-7, duration=dur, sample_time=1e-4))
        e = res["x"] - res["x_command"]
        q = e.size // 4
        early, late = np.std(e[q:2 * q]), np.std(e[3 * q:])
        assert (late > early) == grows, (kps[i], rate, early, late)


def test_stability_refuses_without_steady_state() -> None:
    act = h.Actuator().with_values(**{"piston.external_force": 3.0 * h.Actuator().stall_force})
    with pytest.raises(SteadyStateError):
        h.closed_loop_stability(act)
    scan = stability_scan([act, h.Actuator()])
    assert math.isnan(scan.max_real_part[0]) and scan.reason[0]
    assert np.isfinite(scan.max_real_part[1]) and scan.reason[1] is None


def test_stability_map_on_one_thread_in_another_process_equals_a_parallel_scan_of_each_point() -> None:
    from hydroact.linear import controller_variant, stability_map
    from hydroact.report import figures

    base = h.Actuator()
    forces = np.array([-0.3, 0.0, 0.4, 3.0]) * base.stall_force   # 3 x stall: the spool has no steady state
    kps = np.array([300.0, 900.0, 2000.0])
    laws = ("fixed_area", "pressure_compensated")
    args = (base, "piston.external_force", forces, "controller.kp", kps, laws)
    forked = figures.compute(stability_map, *args, parallel=False).result()  # one thread, forked, pickled back
    for c, name in enumerate(laws):
        acts = [controller_variant(base, name).with_values(**{"piston.external_force": float(f), "controller.kp": k})
                for f in forces for k in kps]
        scan = stability_scan(acts)                                 # all cores, actuators built another way
        np.testing.assert_array_equal(forked.max_real_part[c].ravel(), scan.max_real_part)
        np.testing.assert_array_equal(forked.min_damping_ratio[c].ravel(), scan.min_damping_ratio)
        assert list(forked.reason[c].ravel()) == scan.reason
    assert all(forked.reason[0, -1]) and np.isnan(forked.max_real_part[0, -1]).all()
    assert np.isfinite(forked.max_real_part[:, :-1]).all()


def test_frequency_analysis_margins_agree_with_python_control() -> None:
    import control

    # a stable loop without integral action, whose margins mean something (python-control's polynomial
    # form overflows on robot_joint, and finds no finite margin past an integrator's phase)
    act = h.Actuator().with_values(**{"controller.kp": 200.0, "controller.ki": 0.0, "controller.pressure_gain": 0.0})
    model = linear_model(act, friction="regularised")
    fa = frequency_analysis(model)
    a, b, _, _, ins, _ = model.matrices("plant")
    kfb = model.matrices("closed")[2][-1]
    gm, pm, _, wp, wc, _ = control.stability_margins(control.ss(a, b[:, [0]], -kfb[None, :], 0.0))
    assert fa.gain_margin == pytest.approx(gm, rel=1e-6)
    assert fa.phase_margin == pytest.approx(pm, rel=1e-6)
    assert fa.gain_crossover == pytest.approx(wc, rel=1e-6)
    # the low-frequency dynamic stiffness approaches the static one
    assert fa.stiffness[0] == pytest.approx(fa.static_stiffness, rel=0.02)


@pytest.mark.parametrize("law", ["pressure_compensated", "flow_matched", "proportional"])
def test_linear_model_equals_central_differences_along_a_trajectory(law: str) -> None:
    # independent area control holds its set point at the valve null (a corner); along a step
    # response the command is away from it and the one-sided derivative is the derivative
    from hydroact.linear import state_at

    act = h.Actuator(controller=h.IndependentAreaController(kp=200.0, law=law))
    res = h.simulate(act, h.Step(amplitude=0.003, duration=0.05))
    checked = 0
    for t in (0.004, 0.01, 0.02):
        model = linear_model(act, state_at(res, t), friction="regularised")
        if "null" in " ".join(model.notes):
            continue
        a = model.matrices("closed")[0]
        a_fd, _ = _fd_closed(model)
        sc = model.point.scale[np.array(model.state_index)]
        a_s, a_fd_s = a * sc[None, :] / sc[:, None], a_fd * sc[None, :] / sc[:, None]
        np.testing.assert_allclose(a_s, a_fd_s, rtol=0, atol=1e-6 * np.abs(a_fd_s).max(), err_msg=f"t = {t}")
        checked += 1
    assert checked >= 2


def test_docstring_examples() -> None:
    import doctest

    import hydroact.linear.friction
    import hydroact.linear.stability
    import hydroact.linear.statespace
    import hydroact.linear.valve

    attempted = 0
    for mod in (hydroact.linear.statespace, hydroact.linear.stability, hydroact.linear.valve,
                hydroact.linear.friction):
        r = doctest.testmod(mod)
        assert r.failed == 0
        attempted += r.attempted
    assert attempted >= 10
