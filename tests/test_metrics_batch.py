"""The compiled batch metrics: closed forms on synthetic state arrays, and equality with metrics.summary."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroact as h
from hydroact import metrics
from hydroact.controllers import IndependentAreaController
from hydroact.metrics_batch import batch_summaries
from hydroact.model import layout as L
from hydroact.model.assembly import pack, state_scales
from hydroact.result import Result, SolverStats
from hydroact.simulate import STUDY_RTOL, Rodas4
from hydroact.solver.tolerances import SIMULATION_RTOL

STUDY = Rodas4(rtol=STUDY_RTOL)


def _measure(act: h.Actuator, exp: h.experiments.Experiment, states: np.ndarray) -> dict[str, float]:
    """Compiled metrics of one synthetic run (its states on ``exp.times()``)."""
    p = pack(act, exp)
    tab, linear = exp.command_table(act.piston.initial_position)
    p[L.K_CMD_MODE] = 1.0 if linear else 0.0
    bounds = np.array([0.0] + sorted(b for b in set(exp.breakpoints()) if 0.0 < b < exp.duration) + [exp.duration])
    atol = SIMULATION_RTOL * state_scales(act)
    out = batch_summaries(states[None], p[None], tab, exp.times(), bounds, exp, [act.controller.uses_spool], atol[None])
    return {k: float(v[0]) for k, v in out.items()}


def _at_rest(t: np.ndarray, act: h.Actuator) -> np.ndarray:
    """States of an actuator holding still at mid-stroke, both chambers at 8 MPa."""
    y = np.zeros((t.size, L.N_STATES))
    y[:, L.P1] = y[:, L.P2] = 8e6
    y[:, L.XA1] = y[:, L.XA2] = (8e6 - act.fluid.ambient_pressure) * 1e-4 / 2e5
    return y


# ----------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("x0, amp, ts", [(0.012, -0.007, 0.023), (0.0, 0.004, 0.0), (0.003, 0.01, 0.05)])
def test_first_order_step(x0: float, amp: float, ts: float) -> None:
    """x = x0 + A (1 - exp(-(t - ts)/tau)): rise tau ln 9, 2 % settling tau ln 50 after ts, no overshoot,
    final error A exp(-(T - ts)/tau)."""
    tau, dt = 0.008, 1e-5
    act = h.Actuator().with_values(**{"piston.initial_position": x0})
    exp = h.Step(amplitude=amp, start_time=ts, duration=0.2, sample_time=dt)
    t = exp.times()
    y = _at_rest(t, act)
    y[:, L.X] = x0 + amp * np.where(t >= ts, 1.0 - np.exp(-np.clip(t - ts, 0.0, None) / tau), 0.0)
    m = _measure(act, exp, y)
    assert m["rise_time"] == pytest.approx(tau * math.log(9.0), abs=1e-8)
    assert m["settling_time"] == pytest.approx(tau * math.log(50.0), abs=1.0001 * dt)
    assert m["overshoot"] == 0.0
    assert m["steady_state_error"] == pytest.approx(amp * math.exp(-(t[-1] - ts) / tau), rel=1e-9)
    assert m["settled"] == 1.0


def test_underdamped_second_order_step() -> None:
    """zeta 0.35, wn 150 rad/s: overshoot 100 exp(-zeta pi / sqrt(1 - zeta^2)) %, peak at pi / wd."""
    zeta, wn, dt, amp = 0.35, 150.0, 1e-5, 0.01
    wd = wn * math.sqrt(1 - zeta**2)
    act = h.Actuator()
    exp = h.Step(amplitude=amp, duration=0.3, sample_time=dt)
    t = exp.times()
    y = _at_rest(t, act)
    y[:, L.X] = amp * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)))
    m = _measure(act, exp, y)
    assert m["overshoot"] == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-6)
    assert m["peak_time"] == pytest.approx(math.pi / wd, abs=1.0001 * dt)


def test_never_reaching_90_percent_has_no_rise_time() -> None:
    """A ramp to half the commanded 10 mm: no 90 % crossing, never in the band, and still moving
    (1.25 mm in the final quarter against a 0.2 mm band)."""
    act, exp = h.Actuator(), h.Step(duration=0.1, sample_time=1e-4)
    y = _at_rest(exp.times(), act)
    y[:, L.X] = 5e-3 * exp.times() / 0.1
    m = _measure(act, exp, y)
    assert math.isnan(m["rise_time"]) and math.isnan(m["settling_time"]) and m["settled"] == 0.0


def test_disturbance_forces_from_the_chamber_pressures() -> None:
    """Chamber 1 carries a force F(t) = (p1 - pa) A1 that steps up before the pulse (never counted),
    dips by 300 N inside the pulse and rises by 500 N after it; the rod force adds the piston's inertia
    under the prescribed sin^2 velocity, m_p a(t), whose extreme is m_p V pi / T (on a sample)."""
    act = h.Actuator().with_values(**{"piston.coulomb_friction": 0.0, "piston.viscous_friction": 0.0})
    exp = h.Disturbance(start_time=0.02, pulse_duration=0.05, duration=0.2, sample_time=1e-4)
    t = exp.times()

    def tri(center: float, width: float, height: float) -> np.ndarray:
        return height * np.clip(1.0 - np.abs(t - center) / width, 0.0, None)

    t0, dur = exp.start_time, exp.pulse_duration
    force = 1500.0 + 266.0 * (t >= t0 - 0.005) + tri(t0 + 0.8 * dur, 3e-3, -300.0) + tri(t0 + dur + 0.02, 3e-3, 500.0)
    y = _at_rest(t, act)
    pa = act.fluid.ambient_pressure
    y[:, L.P2] = pa
    y[:, L.P1] = pa + force / act.piston.area_1
    m = _measure(act, exp, y)
    assert m["max_disturbance_force"] == pytest.approx(300.0, rel=1e-9)
    assert m["max_force_change_after_start"] == pytest.approx(500.0, rel=1e-9)
    inertia = act.piston.mass * exp.peak_velocity * math.pi / dur
    assert m["max_disturbance_force_load"] == pytest.approx(300.0 + inertia * math.sin(2 * math.pi * 0.8), rel=1e-6)


def test_energies_peaks_and_accumulator_travel() -> None:
    """Energies are end minus start of their quadratures; travel from the seat over the full travel;
    NaN without an accumulator and a NaN fraction without an upper stop."""
    act = h.Actuator(accumulator_2=None).with_values(**{"accumulator_1.travel_min": 1e-3})
    exp = h.Step(duration=0.1, sample_time=1e-3)
    t = exp.times()
    y = _at_rest(t, act)
    y[:, L.X] = np.where(t > 0.0, 0.01, 0.0)
    y[:, L.XA1] = 1e-3 + 7e-3 * np.sin(math.pi * t / t[-1])  # peak 7 mm above the seat, mid-run
    y[:, L.P2] = 8e6 + 1e6 * np.sin(math.pi * t / t[-1])
    for k, slope in enumerate((100.0, 1.0, 2.0, 3.0, 4.0)):
        y[:, L.E_SUPPLY + k] = 5.0 + slope * t
    m = _measure(act, exp, y)
    assert m["energy_supply"] == pytest.approx(10.0, rel=1e-12)
    assert m["energy_throttle_total"] == pytest.approx(1.0, rel=1e-12)
    assert m["energy_throttle_r2"] == pytest.approx(0.4, rel=1e-12)
    assert m["peak_pressure_1"] == 8e6 and m["peak_pressure_2"] == pytest.approx(9e6, rel=1e-12)
    assert m["accumulator_travel_1"] == pytest.approx(7e-3, rel=1e-9)
    assert m["accumulator_travel_fraction_1"] == pytest.approx(7e-3 / 19e-3, rel=1e-9)
    assert math.isnan(m["accumulator_travel_2"]) and math.isnan(m["accumulator_travel_fraction_2"])
    free = act.with_values(**{"accumulator_1.travel_max": None})
    m = _measure(free, exp, y)
    assert m["accumulator_travel_1"] == pytest.approx(7e-3, rel=1e-9)
    assert math.isnan(m["accumulator_travel_fraction_1"])


@pytest.mark.parametrize("moves, tau, settled", [(0.015, math.inf, 0.0), (0.005, 0.02, 1.0), (0.005, math.inf, 0.0)])
def test_settled_reads_every_valve_channel_of_independent_control(moves: float, tau: float, settled: float) -> None:
    """Under independent area control each valve must stay within 2 % of its own maximum area in the final
    quarter: the return valve of side 2 (half the others' maximum) swinging by +-1.5 % of it is not at
    rest; by +-0.5 % and dying out (time constant 20 ms) it is; by +-0.5 % without dying out it is not
    (a sustained oscillation inside the band)."""
    act = h.Actuator(controller=IndependentAreaController())
    half = 0.5 * act.independent_valves.resolved(act.spool)[3]
    act = act.with_values(**{"independent_valves.max_area_return_2": half})
    amax = act.independent_valves.resolved(act.spool)
    exp = h.Step(duration=0.1, sample_time=1e-3)
    t = exp.times()
    y = _at_rest(t, act)
    y[:, L.X] = np.where(t > 0.0, 0.01, 0.0)
    y[:, L.U0 + 3] = moves * amax[3] * np.sin(2 * math.pi * t / 0.01) * np.exp(-t / tau)
    assert _measure(act, exp, y)["settled"] == settled
    assert metrics.settling(_as_result(act, exp, y)).settled == bool(settled)


def _as_result(act: h.Actuator, exp: h.experiments.Experiment, y: np.ndarray) -> Result:
    outputs = np.zeros((y.shape[0], L.N_OUTPUTS))
    outputs[:, L.O_XD] = exp.command_table(act.piston.initial_position)[0][1, -1]
    return Result(t=exp.times(), states=y, outputs=outputs, stats=SolverStats(0, 0, 0, 0, "", 0.0),
                           actuator=act, experiment=exp)


# ----------------------------------------------------------------------------- equality with metrics.summary


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def _cases() -> list[tuple[list[h.Actuator], h.experiments.Experiment]]:
    base = h.Actuator()
    indep = base.replace(controller=IndependentAreaController(kp=300.0))
    soft = [base.with_values(**{"accumulators.stiffness": k}) for k in (1e4, 1e6, 1e8)]
    varied = [
        base.replace(accumulator_1=None, accumulator_2=None),  # rigid chambers
        base.with_values(**{"accumulator_1.travel_max": None, "accumulator_2.travel_min": None}),
        base.with_values(**{"servovalve.order": 2}),
        base.with_values(**{"controller.kp": 2000.0}),  # rings: not settled by the end
        base.with_values(**{"piston.external_force": 2e4}),  # beyond the holding force: no rest state
        indep, indep.with_values(**{"accumulators.stiffness": 3e4}),
    ]
    return [
        (soft + varied, h.Step(duration=0.06)),
        (soft + varied, h.Disturbance(duration=0.1, start_time=0.0133, pulse_duration=0.04)),
        ([a.with_values(**{"piston.initial_position": 2e-3}) for a in soft + varied[:4]],
         h.Step(amplitude=-3e-3, start_time=5e-3, duration=0.03)),
        (soft + [indep], h.SquareWave(duration=0.05, frequency=20.0, amplitude=5e-3, sample_time=2e-4)),
        (soft[:2] + [indep], h.CommandSeries(time=(0.0, 0.01, 0.02), position=(0.0, 0.004, 0.002), duration=0.04,
                                             interpolation="linear")),
        (soft, h.Step(duration=0.02)),  # still moving at the end
    ]


def test_compiled_batch_metrics_equal_summary_bit_for_bit() -> None:
    """simulate_batch(output="both") computes the metrics in compiled code from the state arrays; each
    run's equal metrics.summary of its Result exactly; failed runs carry NaN and their reason."""
    n_failed = n_unsettled = 0
    for acts, exp in _cases():
        b = h.simulate_batch(acts, exp, STUDY, output="both")
        only = h.simulate_batch(acts, exp, STUDY, output="metrics")
        assert b.metrics is not None and only.metrics is not None
        assert only.results == [None] * len(acts) and only.errors == b.errors
        for i, (res, err) in enumerate(zip(b.results, b.errors)):
            if res is None:
                assert err and all(math.isnan(v[i]) and math.isnan(only.metrics[k][i]) for k, v in b.metrics.items())
                n_failed += 1
                continue
            single = metrics.summary(res)
            assert list(single) == list(b.metrics) == list(only.metrics)
            for k, v in single.items():
                assert _same(v, float(b.metrics[k][i])) and _same(v, float(only.metrics[k][i])), (exp, i, k)
            n_unsettled += single["settled"] == 0.0
    assert n_failed >= 2 and n_unsettled >= 5  # the cases cover failures and runs still moving


def test_integration_failures_fail_alone_with_their_reason() -> None:
    """A step budget that the ringing run (high gain) cannot meet fails that run only, with the integrator's
    reason; the calm run keeps its metrics."""
    acts = [h.Actuator(), h.Actuator().with_values(**{"controller.kp": 2000.0})]
    exp = h.Step(duration=0.05)
    steps = [(lambda s: s.accepted_steps + s.rejected_steps)(h.simulate(a, exp, STUDY).stats) for a in acts]
    assert 2 * steps[0] < steps[1]
    budget = Rodas4(rtol=STUDY_RTOL, max_steps=(steps[0] + steps[1]) // 2)
    b = h.simulate_batch(acts, exp, budget, output="metrics")
    assert b.errors[0] is None and b.metrics is not None
    assert "step" in str(b.errors[1]).lower() and math.isnan(b.metrics["rise_time"][1])
    assert b.metrics["rise_time"][0] == h.simulate(acts[0], exp, budget).metrics()["rise_time"]


def test_output_is_checked() -> None:
    with pytest.raises(ValueError, match="output"):
        h.simulate_batch([h.Actuator()], h.Step(duration=0.01), output="everything")


# ----------------------------------------------------------------------------- stops and cavitation


def _both(act: h.Actuator, exp: h.experiments.Experiment, y: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
    """The compiled metrics and metrics.summary of one synthetic run."""
    return _measure(act, exp, y), metrics.summary(_as_result(act, exp, y))


def test_time_on_the_stops_from_the_crossings() -> None:
    """Accumulator 1 swings to twice its 20 mm travel, x = 2 x_max sin(pi t / T): above the stop while
    sin > 1/2, i.e. T (1 - 2 asin(1/2) / pi) = 2 T / 3. The piston overshoots its +50 mm end by
    s sin(2 pi t / T) for half of the run. Accumulator 2 never reaches its stop."""
    act = h.Actuator()
    exp = h.Step(duration=0.1, sample_time=1e-4)
    t = exp.times()
    T = t[-1]
    y = _at_rest(t, act)
    top = act.accumulator_1.travel_max
    y[:, L.XA1] = 2 * top * np.sin(math.pi * t / T)
    y[:, L.X] = 0.5 * act.piston.stroke + 1e-3 * np.sin(2 * math.pi * t / T)
    for m in _both(act, exp, y):
        assert m["accumulator_stop_time_1"] == pytest.approx(2 * T / 3, abs=1e-6)
        assert m["accumulator_stop_time_2"] == 0.0
        assert m["piston_stop_time"] == pytest.approx(T / 2, abs=1e-6)
    # the same signal on a ten times coarser grid: the same time within the interpolation error
    coarse = h.Step(duration=0.1, sample_time=1e-3)
    yc = _at_rest(coarse.times(), act)
    yc[:, L.XA1] = 2 * top * np.sin(math.pi * coarse.times() / T)
    assert _measure(act, coarse, yc)["accumulator_stop_time_1"] == pytest.approx(2 * T / 3, abs=2e-5)
    none = h.Actuator(accumulator_2=None).with_values(**{"accumulator_1.travel_max": None})
    for m in _both(none, exp, y):
        assert m["accumulator_stop_time_1"] == 0.0 and math.isnan(m["accumulator_stop_time_2"])


def test_cavitation_time_and_lowest_pressure() -> None:
    """p1 = 0.3 MPa - 0.25 MPa sin(pi t / T) dips to 0.05 MPa: below the vapour pressure + 0.1 MPa while
    sin > (0.3 MPa - p_floor) / 0.25 MPa; p2 stays at 8 MPa. The threshold follows the fluid's vapour
    pressure and not its cavitation width."""
    act = h.Actuator()
    exp = h.Step(duration=0.1, sample_time=1e-4)
    t = exp.times()
    T = t[-1]
    y = _at_rest(t, act)
    y[:, L.P1] = 0.3e6 - 0.25e6 * np.sin(math.pi * t / T)
    for a in (act, act.with_values(**{"fluid.cavitation_width": 1e5})):
        floor = a.fluid.vapour_pressure + 1e5
        expected = T * (1 - 2 * math.asin((0.3e6 - floor) / 0.25e6) / math.pi)
        for m in _both(a, exp, y):
            assert m["cavitation_time"] == pytest.approx(expected, abs=1e-6)
            assert m["min_pressure_1"] == pytest.approx(0.05e6, rel=1e-6) and m["min_pressure_2"] == 8e6
    high = act.with_values(**{"fluid.vapour_pressure": 1e5})  # floor 0.2 MPa: a longer dip
    for m in _both(high, exp, y):
        assert m["cavitation_time"] == pytest.approx(T * (1 - 2 * math.asin(0.1e6 / 0.25e6) / math.pi), abs=1e-6)
