"""Relief valves, the pump-fed supply and the energy account of the compiled model against closed forms.

Through hydroact's own model (rest states, :func:`hydroact.simulate`); the expected values are
solved or integrated here from the contract's equations (tests/hw_closed_forms.py), never read
from hydroact.physics / hydroact.model.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import hydroact as h

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tests' helpers, under --import-mode=importlib
from hw_closed_forms import gas_law_pressure, relief_static_flow, trapezoid

PA = 101325.0
PR = 0.3e6  # the default return pressure, where the reliefs drain without a tank
AT_REST = h.Step(amplitude=1e-3, start_time=2e-3, duration=3e-3, sample_time=1e-3)


def full_flow_pressure(pc: float) -> float:
    """The default full-flow pressure: a 10 % override of the cracking pressure above ambient."""
    return pc + 0.1 * (pc - PA)


# --------------------------------------------------------------------------- 3, 4. relief and pump at rest
@pytest.mark.parametrize("flow", [2.2e-4, 3.0e-4, 4.0e-4, 5.0e-4])
def test_pump_and_supply_relief_rest_on_the_flow_balance(flow: float) -> None:
    """At rest the pump's delivery Q = flow - k_l (p - pa) leaves through the relief's static characteristic
    and the valves' draw: the supply pressure solved here from that balance, over pump flows that put the
    relief partly open and (5e-4 > rated) fully open on its sqrt branch."""
    pc, rated, kl, r_line = 16e6, 4e-4, 6.25e-13, 2.5e9
    pf = full_flow_pressure(pc)
    act = h.Actuator(pump=h.Pump(flow=flow, leakage_coefficient=kl, line_resistance=r_line),
                     supply_relief=h.ReliefValve(cracking_pressure=pc, rated_flow=rated))
    res = h.simulate(act, AT_REST)
    draw = res["flow_s1"][0] + res["flow_s2"][0]  # what the two supply valves take at rest
    assert 0.0 < draw < 0.02 * flow

    def balance(p: float) -> float:
        return flow - kl * (p - PA) - relief_static_flow(p, pc, pf, rated, PR, PR) - draw

    p_expected = brentq(balance, pc, 4 * pc, xtol=1e-6)
    p_pump = res["p_pump"][0]
    assert p_pump == pytest.approx(p_expected, rel=1e-7, abs=0.0)
    assert res["flow_pump"][0] == pytest.approx(flow - kl * (p_pump - PA), rel=1e-12, abs=0.0)
    q_relief = relief_static_flow(p_pump, pc, pf, rated, PR, PR)
    assert res["flow_relief_supply"][0] == pytest.approx(q_relief, rel=1e-6, abs=0.0)
    assert res["relief_supply"][0] == pytest.approx(min((p_pump - pc) / (pf - pc), 1.0), rel=1e-9, abs=0.0)
    # the supply node sits one line drop below, passing just the draw
    assert res["p_supply"][0] == pytest.approx(p_pump - r_line * draw, rel=1e-9, abs=0.0)
    # delivered = relief + draw (the leakage is inside the delivery)
    assert res["flow_pump"][0] == pytest.approx(res["flow_relief_supply"][0] + draw, rel=1e-7, abs=0.0)
    if flow > rated:
        assert p_pump > pf and res["relief_supply"][0] == 1.0


def test_relief_opens_at_cracking_and_closes_hysteresis_lower() -> None:
    """A slow triangle (10 mm up in 1 s against the load spring, back in 1 s) ramps chamber 1 through the
    relief's cracking pressure: it opens at p_c and closes only at p_c - h (a fast valve: tau = 0.1 ms)."""
    pc, hys, rated = 11.5e6, 0.5e6, 2e-5
    span = full_flow_pressure(pc) - pc
    act = h.Actuator(relief_1=h.ReliefValve(cracking_pressure=pc, hysteresis=hys, rated_flow=rated,
                                            time_constant=1e-4))
    tri = h.CommandSeries(time=(0.0, 1.0, 2.0), position=(0.0, 0.01, 0.0), duration=2.5, sample_time=1e-3)
    res = h.simulate(act, tri)
    s, p = res["relief_1"], res["p1"]
    thr = 1e-3
    up = int(np.argmax(s > thr))
    down = int(s.size - 1 - np.argmax(s[::-1] > thr))
    assert 0 < up < down < s.size - 1 and p.max() > pc + 0.1 * span
    assert p[up] == pytest.approx(pc + thr * span, abs=20e3)  # opens at the cracking pressure
    assert p[down] == pytest.approx(pc - hys + thr * span, abs=20e3)  # closes h lower
    # on the way down the valve holds its opening until the pressure is h below its rising line
    top = int(np.argmax(p))
    band = (np.arange(s.size) > top) & (p > p[top] - hys + 0.05 * span)
    assert band.sum() > 10 and np.ptp(s[band]) < 0.02 * s[top]
    assert s[top] == pytest.approx((p[top] - pc) / span, rel=1e-2, abs=0.0)  # at the peak: on the rising line
    # and its flow is the static characteristic of its opening, throughout
    q_static = rated * s * np.sqrt(np.maximum(p - PR, 0.0) / (pc + span - PR))
    np.testing.assert_allclose(res["flow_relief_1"], q_static, rtol=1e-6, atol=1e-12)


# --------------------------------------------------------------------------- 4. supply sag
def test_supply_sag_follows_the_gas_law_volume_balance() -> None:
    """A 10 mm step draws more than a 7.2 L/min pump delivers: the supply accumulator makes up the rest and
    the supply sags. Integrating the run's own flows into the supply node, Vf(t) = Vf0 + integral(q_line -
    draw) - (Vs / beta) (p_s - p_s0), and p_gas = p0 (V0 / (V0 - Vf))^n must follow the supply pressure."""
    p0, v0, n = 8e6, 1e-4, 1.4
    pump = h.Pump(flow=1.2e-4)
    acc = h.GasAccumulator(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=n, inlet_resistance=1e7,
                           inlet_inertance=1e4)
    act = h.Actuator(pump=pump, supply_relief=h.ReliefValve(cracking_pressure=16e6, rated_flow=2e-4),
                     supply_accumulator=acc)
    res = h.simulate(act, h.Step(duration=0.3, sample_time=1e-4))
    t, ps = res.t, res["p_supply"]
    q_line = (res["p_pump"] - ps) / pump.line_resistance
    net = q_line - (res["flow_s1"] + res["flow_s2"])
    vol = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(t))])
    vf = res["volume_supply_accumulator"][0] + vol - pump.supply_volume / 1.2e9 * (ps - ps[0])
    sag = ps[0] - ps.min()
    assert sag > 1e6  # a real sag, and a recovery
    assert ps[-1] > ps.min() + 0.5 * sag
    dv = np.ptp(vf)
    # measured: 1.5e-5 of the volume swing, 0.18 % of the 1.0 MPa sag (the inlet's R q and L dq/dt)
    assert np.max(np.abs(vf - res["volume_supply_accumulator"])) < 2e-4 * dv  # the model keeps the volume
    assert np.max(np.abs(gas_law_pressure(vf, p0, v0, n) - ps)) < 0.01 * sag  # and the gas law


# --------------------------------------------------------------------------- 9. the energy account
def test_energy_account_over_a_run_from_rest_to_rest() -> None:
    """A 5 mm move and back, from rest to rest (rigid chamber walls: no accumulator damping unaccounted):

    pump side:     E_pump = leakage + E_relief_supply + (p_r - pa) V_relief + line loss + E_supply
    actuator side: E_supply = sum E_throttle + E_relief_1 + (p_r - pa) (V_r1 + V_r2 + V_relief_1) + W_piston

    with the leakage k_l integral (p_pump - pa)^2, the line loss integral (p_pump - p_s)^2 / R_line, the
    piston's work integral F_actuator v and the return volumes from the run's flows (trapezoid on a 0.1 ms
    grid); the energy stored in the fluid returns with the rest state. Pump side within 1e-5 (measured 5e-9),
    actuator side within 5e-4 (measured 8e-5: the chambers' compression over a cycle, the trapezoid).
    """
    pump = h.Pump(flow=2.5e-4)
    act = h.Actuator(accumulator_1=None, accumulator_2=None, pump=pump,
                     supply_relief=h.ReliefValve(cracking_pressure=16e6, rated_flow=4e-4),
                     relief_1=h.ReliefValve(cracking_pressure=10.5e6, rated_flow=2e-5))
    cyc = h.CommandSeries(time=(0.0, 0.05, 0.3, 0.35), position=(0.0, 0.005, 0.005, 0.0), duration=0.8,
                          sample_time=1e-4)
    res = h.simulate(act, cyc)
    t = res.t
    end = {k: res[k][-1] - res[k][0] for k in res.names if k.startswith("energy_")}
    assert end["energy_relief_1"] > 0.1 and abs(res["x"][-1]) < 1e-9  # the chamber relief opened; back at rest
    pp, ps = res["p_pump"], res["p_supply"]
    leakage = trapezoid(pump.leakage_coefficient * (pp - PA) ** 2, t)
    line = trapezoid((pp - ps) ** 2 / pump.line_resistance, t)
    v_relief = trapezoid(res["flow_relief_supply"], t)
    pump_side = leakage + end["energy_relief_supply"] + (PR - PA) * v_relief + line + end["energy_supply"]
    assert end["energy_pump"] == pytest.approx(pump_side, rel=1e-5, abs=0.0)
    throttle = sum(end[f"energy_throttle_{v}"] for v in ("s1", "r1", "s2", "r2"))
    returned = (PR - PA) * trapezoid(res["flow_r1"] + res["flow_r2"] + res["flow_relief_1"], t)
    work = trapezoid(res["force_actuator"] * res["v"], t)
    actuator_side = throttle + end["energy_relief_1"] + returned + work
    assert end["energy_supply"] == pytest.approx(actuator_side, rel=5e-4, abs=0.0)
