"""The hardware_joint preset end to end: its catalogue figures, its rest state against closed forms, both experiments.

The rest state is checked against the components' own equations written out here (the gas law of
each accumulator, the relief's static opening, the pump's flow balance and the supply line's drop),
not against hydroact.physics or hydroact.model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroact as h
from hydroact.components import GasAccumulator
from hydroact.config import load_config, preset_names, read_config
from hydroact.metrics import settling

LPM = 1e-3 / 60


@pytest.fixture(scope="module")
def preset() -> tuple:
    act, exps = load_config("hardware_joint")
    return act, exps, {name: h.simulate(act, exps[name]) for name in ("step", "disturbance")}


def test_hardware_joint_is_listed_and_says_where_its_values_come_from() -> None:
    assert "hardware_joint" in preset_names()
    source = read_config("hardware_joint").source
    assert "catalogue" in source and "not a datasheet" in source


def test_hardware_joint_values_are_in_the_catalogue_ranges(preset: tuple) -> None:
    act, _, res = preset
    pa = act.fluid.ambient_pressure
    p_rest = res["step"]["p1"][0]
    for acc in (act.accumulator_1, act.accumulator_2):
        assert isinstance(acc, GasAccumulator)
        assert 0.075e-3 <= acc.gas_volume <= 0.16e-3
        assert 0.6 <= acc.precharge_pressure / p_rest <= 0.9  # precharge against the working (rest) pressure
    for line in (act.line_1, act.line_2):
        assert line.inner_diameter == pytest.approx(6.4e-3) and 0.5 <= line.length <= 1.0
        assert line.wall_bulk_modulus is not None and 0.1e9 <= line.wall_bulk_modulus <= 1.5e9
    pump, relief = act.pump, act.supply_relief
    assert pump is not None and relief is not None and act.supply_accumulator is not None and act.tank is not None
    efficiency = 1 - pump.leakage_coefficient * (16e6 - pa) / pump.flow
    assert 0.9 <= efficiency <= 0.95
    assert relief.rated_flow >= pump.flow  # the relief can take the whole pump flow
    assert 0.0 < act.servovalve.hysteresis <= 0.05
    # the Reynolds number of the preset's comment at the valve's full flow (about 15 L/min): laminar
    re_full = 4 * 15 * LPM / (math.pi * act.line_1.inner_diameter * act.fluid.kinematic_viscosity)
    assert re_full == pytest.approx(1550, rel=0.02) and re_full < 2300


def test_hardware_joint_rest_state_obeys_the_component_equations(preset: tuple) -> None:
    act, _, res = preset
    r = res["step"]
    pa, y = act.fluid.ambient_pressure, {name: float(r[name][0]) for name in r.names}
    for i, acc in ((1, act.accumulator_1), (2, act.accumulator_2)):  # gas law: Vf = V0 (1 - (p0/p)^(1/n))
        p = y[f"p{i}"]
        assert y[f"xa{i}"] == pytest.approx(acc.gas_volume * (1 - (acc.precharge_pressure / p) ** (1 / 1.4)),
                                             rel=1e-6)
        assert y[f"va{i}"] == pytest.approx(0.0, abs=1e-12)
    # the stiffness the preset's comment states, n p / Vg, about 200 times softer than a mid-stroke chamber's oil
    vg = act.accumulator_1.gas_volume - y["xa1"]
    k_h = 1.4 * y["p1"] / vg
    assert k_h == pytest.approx(1.94e11, rel=0.01)
    v_mid = act.chamber_1.dead_volume + act.piston.area_1 * act.piston.stroke / 2
    assert (act.fluid.bulk_modulus / v_mid) / k_h == pytest.approx(200, rel=0.1)
    # the supply relief regulates at rest: partly open, at its static opening
    relief, pump = act.supply_relief, act.pump
    s = (y["p_pump"] - relief.cracking_pressure) / (relief.full_flow_pressure - relief.cracking_pressure)
    assert 0.0 < s < 1.0 and y["relief_supply"] == pytest.approx(s, rel=1e-6)
    assert 16.0e6 < y["p_supply"] < 16.5e6
    # pump flow balance: what it delivers leaves through the relief and the supply valves
    delivered = pump.flow - pump.leakage_coefficient * (y["p_pump"] - pa)
    drawn = y["flow_s1"] + y["flow_s2"]
    assert delivered == pytest.approx(y["flow_relief_supply"] + drawn, rel=1e-6)
    assert y["p_pump"] - y["p_supply"] == pytest.approx(pump.line_resistance * drawn, rel=1e-4, abs=1.0)
    sa = act.supply_accumulator
    assert y["volume_supply_accumulator"] == pytest.approx(
        sa.gas_volume * (1 - (sa.precharge_pressure / y["p_supply"]) ** (1 / 1.4)), rel=1e-6)


@pytest.mark.parametrize("experiment", ["step", "disturbance"])
def test_hardware_joint_comes_to_rest_in_both_experiments(preset: tuple, experiment: str) -> None:
    act, exps, res = preset
    r = res[experiment]
    st = settling(r)
    assert st.settled, st.reason
    m = r.metrics()
    if experiment == "step":
        amp = exps["step"].amplitude
        assert abs(r["x"][-1] - amp) < 0.01 * abs(amp)
        assert 0 < m["rise_time"] < exps["step"].duration and m["overshoot"] < 5.0
    else:
        assert 0 < m["max_disturbance_force"] < act.stall_force
    assert np.all(np.isfinite(r.states))


def test_hardware_joint_valve_play_does_not_limit_cycle_over_the_square_wave() -> None:
    # 3 % play between command and opening in a position loop: the 10 s square wave must end at rest, not hunting
    act, exps = load_config("hardware_joint")
    r = h.simulate(act, exps["square"])
    st = settling(r)
    assert st.settled, st.reason
    assert np.ptp(r["valve_play_s1"][r.t > 9.5]) < 0.01 * act.spool.max_stroke
