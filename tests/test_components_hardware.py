"""The hardware components' Python faces: checks, closed forms of their helpers, config and command line.

Expected values come from the physics written out here (the gas law, Hagen-Poiseuille, the
Reynolds number from the mean velocity, the lumped line's ladder), never from the code's output.
No compiled model runs in this file.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

import hydroact as h
from hydroact.actuator import OPTIONAL_SECTIONS
from hydroact.cli import main
from hydroact.components import GasAccumulator, Line, Pump, ReliefValve, Tank
from hydroact.config import ConfigError, config_from_dict, load_config, read_config, to_toml
from hydroact.errors import ParameterError
from hydroact.fit.params import parameter_unit

PA = 101325.0


# --------------------------------------------------------------------------- one component at a time

@pytest.mark.parametrize(
    ("cls", "kwargs", "fragment"),
    [
        (GasAccumulator, {"gas_volume": 0.0}, "gas_volume: must be > 0"),
        (GasAccumulator, {"precharge_pressure": 0.0}, "precharge_pressure: must be > 0"),
        (GasAccumulator, {"polytropic_exponent": 0.9}, "polytropic_exponent: must lie in [1, 1.4]"),
        (GasAccumulator, {"polytropic_exponent": 1.5}, "polytropic_exponent: must lie in [1, 1.4]"),
        (GasAccumulator, {"heat_capacity_ratio": 1.0}, "heat_capacity_ratio: must lie in (1, 1.67]"),
        (GasAccumulator, {"heat_capacity_ratio": 1.7}, "heat_capacity_ratio: must lie in (1, 1.67]"),
        (GasAccumulator, {"thermal_time_constant": 0.0}, "thermal_time_constant: must be > 0"),
        (GasAccumulator, {"inlet_inertance": 0.0}, "inlet_inertance: must be > 0"),
        (GasAccumulator, {"inlet_resistance": -1.0}, "inlet_resistance: must be >= 0"),
        (GasAccumulator, {"max_fluid_volume": 7.5e-5}, "max_fluid_volume: must be below gas_volume (7.5e-05 m^3)"),
        (GasAccumulator, {"max_fluid_volume": 0.0}, "max_fluid_volume: must be > 0"),
        (ReliefValve, {"full_flow_pressure": 20e6}, "full_flow_pressure: must be above cracking_pressure (2e+07 Pa)"),
        (ReliefValve, {"rated_flow": 0.0}, "rated_flow: must be > 0"),
        (ReliefValve, {"time_constant": 0.0}, "time_constant: must be > 0"),
        (ReliefValve, {"hysteresis": -1.0}, "hysteresis: must be >= 0"),
        (Pump, {"feeds": "3"}, "feeds: must be one of both, 1, 2"),
        (Pump, {"feeds": True}, "feeds: must be one of both, 1, 2"),
        (Pump, {"flow": 0.0}, "flow: must be > 0"),
        (Pump, {"leakage_coefficient": -1e-13}, "leakage_coefficient: must be >= 0"),
        (Pump, {"supply_volume": 0.0}, "supply_volume: must be > 0"),
        (Pump, {"line_resistance": 0.0}, "line_resistance: must be > 0"),
        (Tank, {"pressure": -1.0}, "pressure: must be >= 0"),
        (Tank, {"line_volume": 0.0}, "line_volume: must be > 0"),
        (Line, {"inner_diameter": 0.0}, "inner_diameter: must be > 0"),
        (Line, {"length": 0.0}, "length: must be > 0"),
        (Line, {"segments": 0}, "segments: must be >= 1"),
        (Line, {"segments": 1.5}, "segments: must be a whole number"),
        (Line, {"wall_bulk_modulus": 0.0}, "wall_bulk_modulus: must be > 0"),
        (h.Fluid, {"kinematic_viscosity": 0.0}, "kinematic_viscosity: must be > 0"),
        (h.Fluid, {"air_fraction": 1.0}, "air_fraction: must be < 1"),
        (h.Fluid, {"air_fraction": -0.01}, "air_fraction: must be >= 0"),
        (h.Fluid, {"air_polytropic_exponent": 1.41}, "air_polytropic_exponent: must lie in [1, 1.4]"),
        (h.Servovalve, {"dead_band": 1.0}, "dead_band: must lie in [0, 1)"),
        (h.Servovalve, {"hysteresis": -0.1}, "hysteresis: must lie in [0, 1)"),
        (h.Valves, {"max_flow": 0.0}, "max_flow: must be > 0"),
        (h.Accumulator, {"preload": -1.0}, "preload: must be >= 0 with a seat (travel_min set)"),
    ],
)
def test_component_refuses_with_the_key_and_the_limit(cls: type, kwargs: dict, fragment: str) -> None:
    with pytest.raises(ParameterError) as info:
        cls(**kwargs)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_defaults_are_valid_and_optional_hardware_is_absent() -> None:
    act = h.Actuator()
    for sec in OPTIONAL_SECTIONS:
        assert getattr(act, sec) is None, sec
    assert act.fluid.air_fraction == 0.0 and act.servovalve.dead_band == 0.0 and act.valves.max_flow is None
    for cls in (GasAccumulator, ReliefValve, Pump, Tank, Line):
        cls()


# --------------------------------------------------------------------------- checks between components

def _gas(**kw: float) -> GasAccumulator:
    return GasAccumulator(**kw)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"accumulator_1": _gas(precharge_pressure=17e6)},
         "accumulator_1.precharge_pressure: must be below the highest supply pressure it sees "
         "(supply.supply_pressure_1 = 1.6e+07 Pa)"),
        ({"accumulator_2": _gas(precharge_pressure=16e6)}, "accumulator_2.precharge_pressure: must be below"),
        ({"accumulator_2": _gas(precharge_pressure=0.1e6)},
         "accumulator_2.precharge_pressure: must be above the ambient pressure (fluid.ambient_pressure = 101325 Pa"),
        ({"relief_1": ReliefValve(cracking_pressure=0.2e6)},
         "relief_1.cracking_pressure: must be above the pressure it drains to (supply.return_pressure_1 = 300000 Pa)"),
        ({"relief_2": ReliefValve(cracking_pressure=1e6, hysteresis=0.8e6)},
         "relief_2.hysteresis: closes the valve only at 200000 Pa, not above the pressure it drains to"),
        ({"tank": Tank(pressure=0.5e6), "relief_1": ReliefValve(cracking_pressure=0.4e6)},
         "relief_1.cracking_pressure: must be above the pressure it drains to (tank.pressure = 500000 Pa)"),
        ({"supply_relief": ReliefValve()}, "supply_relief: needs a [pump]"),
        ({"supply_accumulator": _gas()}, "supply_accumulator: needs a [pump]"),
        ({"pump": Pump(), "supply_relief": ReliefValve(cracking_pressure=12e6),
          "supply_accumulator": _gas(precharge_pressure=12e6)},
         "supply_accumulator.precharge_pressure: must be below the supply relief's cracking pressure "
         "(supply_relief.cracking_pressure = 1.2e+07 Pa)"),
        ({"pump": Pump(feeds="2"), "supply_accumulator": _gas(precharge_pressure=16.5e6),
          "supply": h.Supply(supply_pressure_1=20e6)},
         "supply_accumulator.precharge_pressure: must be below the nominal supply pressure "
         "(supply.supply_pressure_2 = 1.6e+07 Pa)"),
        ({"pump": Pump(), "supply_relief": ReliefValve(cracking_pressure=0.2e6)},
         "supply_relief.cracking_pressure: must be above the pressure it drains to (supply.return_pressure_1"),
        ({"tank": Tank(pressure=16e6)},
         "tank.pressure: must be below the supply pressure (supply.supply_pressure_1 = 1.6e+07 Pa)"),
        ({"relief_1": h.Accumulator()}, "relief_1: must be a ReliefValve or None, got Accumulator"),
        ({"accumulator_1": ReliefValve()}, "accumulator_1: must be an Accumulator, a GasAccumulator or None"),
    ],
)
def test_actuator_refuses_inconsistent_hardware(changes: dict, fragment: str) -> None:
    with pytest.raises(ParameterError) as info:
        h.Actuator(**changes)
    assert fragment in str(info.value)


def test_precharge_limit_with_a_pump_relief_is_its_full_flow_pressure() -> None:
    # the pump node rises to the relief's full-flow pressure, 20 + 0.1 (20 - 0.101325) = 21.99 MPa
    base = {"pump": Pump(), "supply_relief": ReliefValve(cracking_pressure=20e6)}
    h.Actuator(**base, accumulator_1=_gas(precharge_pressure=21.9e6))
    with pytest.raises(ParameterError, match="supply_relief.full_flow_pressure = 2.19899e"):
        h.Actuator(**base, accumulator_1=_gas(precharge_pressure=22e6))
    # a side the pump does not feed keeps its nominal supply as the limit
    with pytest.raises(ParameterError, match="supply.supply_pressure_2"):
        h.Actuator(pump=Pump(feeds="1"), supply_relief=ReliefValve(), accumulator_2=_gas(precharge_pressure=17e6))


def test_relief_drains_to_the_tank_when_there_is_one() -> None:
    act = h.Actuator(tank=Tank(pressure=0.2e6), relief_1=ReliefValve(cracking_pressure=0.25e6))
    assert act.drain_pressure("relief_1") == 0.2e6 and act.drain_pressure("supply_relief") == 0.2e6
    act = h.Actuator(supply=h.Supply(return_pressure_2=0.5e6), relief_2=ReliefValve())
    assert act.drain_pressure("relief_2") == 0.5e6 and act.drain_pressure("relief_1") == 0.3e6


def test_given_start_covers_gas_accumulators_and_reliefs_and_refuses_the_rest() -> None:
    given = h.InitialState(mode="given")
    h.Actuator(initial=given, accumulator_1=_gas(), relief_1=ReliefValve())  # documented defaults
    for changes, what in (({"line_1": Line()}, "line_1"), ({"pump": Pump()}, "pump"), ({"tank": Tank()}, "tank"),
                          ({"servovalve": h.Servovalve(hysteresis=0.02)}, "servovalve.hysteresis")):
        with pytest.raises(ParameterError, match=f"initial.mode: a given start does not cover {what} .*'steady'"):
            h.Actuator(initial=given, **changes)
    with pytest.raises(ParameterError, match="initial.accumulator_1_position: accumulator_1 is a gas accumulator"):
        h.Actuator(initial=h.InitialState(mode="given", accumulator_1_position=1e-3), accumulator_1=_gas())
    h.Actuator(line_1=Line(), pump=Pump(), servovalve=h.Servovalve(hysteresis=0.02))  # steady: no limit


def test_with_values_on_the_new_sections() -> None:
    act = h.Actuator(line_1=Line(), accumulator_1=_gas(), accumulator_2=_gas())
    act2 = act.with_values(**{"line_1.length": 2.0, "accumulators.precharge_pressure": 5e6,
                              "fluid.air_fraction": 0.01, "servovalve.dead_band": 0.05})
    assert act2.line_1 == Line(length=2.0)
    assert act2.accumulator_1 == act2.accumulator_2 == _gas(precharge_pressure=5e6)
    assert act2.fluid.air_fraction == 0.01 and act2.servovalve.dead_band == 0.05
    with pytest.raises(ParameterError, match="relief_1.cracking_pressure: relief_1 is absent; add it first"):
        act.with_values(**{"relief_1.cracking_pressure": 20e6})
    with pytest.raises(ParameterError, match="unknown parameter 'stiffness' of accumulator_1"):
        act.with_values(**{"accumulator_1.stiffness": 1e5})
    with pytest.raises(ParameterError, match="accumulator_1.precharge_pressure: must be below"):
        act.with_values(**{"accumulator_1.precharge_pressure": 30e6})


def test_fit_knows_the_units_of_the_new_keys() -> None:
    act = h.Actuator(accumulator_1=_gas())
    assert parameter_unit(act, "accumulator_1.precharge_pressure") == "Pa"
    assert parameter_unit(act, "relief_1.cracking_pressure") == "Pa"  # absent: its class still names the unit
    assert parameter_unit(act, "line_2.inner_diameter") == "m"
    assert parameter_unit(act, "fluid.kinematic_viscosity") == "m^2/s"


# --------------------------------------------------------------------------- closed forms of the helpers

@pytest.mark.parametrize("n", [1.0, 1.25, 1.4])
def test_gas_charge_curve_is_p_v_to_the_n_constant(n: float) -> None:
    acc = GasAccumulator(precharge_pressure=3e6, gas_volume=1.6e-4, polytropic_exponent=n)
    invariant = 3e6 * 1.6e-4 ** n
    for p in (3e6, 5e6, 10e6, 21e6):
        vg = acc.gas_volume_at(p)
        assert p * vg ** n == pytest.approx(invariant, rel=1e-12)
        assert acc.gas_pressure(1.6e-4 - vg) == pytest.approx(p, rel=1e-12)
    assert acc.gas_volume_at(2e6) == 1.6e-4  # below the precharge the poppet holds the gas at V0
    thermal = GasAccumulator(precharge_pressure=3e6, gas_volume=1.6e-4, thermal_time_constant=1.0)
    assert thermal.gas_volume_at(12e6) == pytest.approx(1.6e-4 / 4.0, rel=1e-12)  # isothermal at rest


def _pg(vf: float, p0: float, v0: float, n: float) -> float:
    return p0 * (v0 / (v0 - vf)) ** n


@pytest.mark.parametrize(("n", "p"), [(1.4, 4.0e6), (1.4, 9.0e6), (1.0, 15.0e6), (1.2, 6.5e6)])
def test_hydraulic_stiffness_against_a_central_difference(n: float, p: float) -> None:
    p0, v0 = 4.0e6, 7.5e-5
    acc = GasAccumulator(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=n)
    vf = v0 * (1.0 - (p0 / p) ** (1.0 / n))  # rest fluid volume
    dv = 1e-5 * v0
    central = (_pg(vf + dv, p0, v0, n) - _pg(vf - dv, p0, v0, n)) / (2.0 * dv)
    assert acc.hydraulic_stiffness(p) == pytest.approx(central, rel=1e-6)  # the contract asks 0.5 %
    with pytest.raises(ValueError, match="below the precharge"):
        acc.hydraulic_stiffness(0.9 * p0)


def test_thermal_stiffness_is_isothermal_slow_and_adiabatic_fast() -> None:
    p0, v0, p = 4.0e6, 7.5e-5, 10.0e6
    acc = GasAccumulator(precharge_pressure=p0, gas_volume=v0, thermal_time_constant=0.5, heat_capacity_ratio=1.4)
    vg = v0 * p0 / p  # isothermal rest
    dv = 1e-5 * v0
    slow = (p * vg / (vg - dv) - p * vg / (vg + dv)) / (2 * dv)
    fast = (p * (vg / (vg - dv)) ** 1.4 - p * (vg / (vg + dv)) ** 1.4) / (2 * dv)
    assert acc.hydraulic_stiffness(p) == pytest.approx(slow, rel=1e-6)
    assert acc.hydraulic_stiffness(p, fast=True) == pytest.approx(fast, rel=1e-6)
    assert acc.seat_stiffness() == pytest.approx(1000 * 1.4 * p0 / v0)


def test_equivalent_spring_has_the_same_linearised_dynamics() -> None:
    """Both port equations in volume units, differentiated here by central differences: the
    spring's (m/A^2) dq/dt = (p - pa) - F/A - (k/A^2) V - (b/A^2) q and the gas one's
    L dq/dt = p - p_g(V) - R q agree in their rest point and in all three partial derivatives."""
    p0, v0, n, p, area = 4.0e6, 7.5e-5, 1.4, 12.0e6, 0.8e-4
    gas = GasAccumulator(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=n,
                         inlet_resistance=2e9, inlet_inertance=6e5)
    spring = gas.equivalent_spring(area, p, PA)
    assert spring.travel_min is None and spring.travel_max is None
    vf = v0 * (1.0 - (p0 / p) ** (1.0 / n))

    def qdot_gas(v: float, q: float, pn: float) -> float:
        return (pn - _pg(v, p0, v0, n) - 2e9 * q) / 6e5

    def qdot_spring(v: float, q: float, pn: float) -> float:
        x, xdot = v / area, q / area
        force = (pn - PA) * area - spring.preload - spring.stiffness * x - spring.damping * xdot
        return area * force / spring.mass

    assert qdot_spring(vf, 0.0, p) == pytest.approx(0.0, abs=1e-9 * p / 6e5)  # rest at the same fluid volume
    assert qdot_gas(vf, 0.0, p) == pytest.approx(0.0, abs=1e-9 * p / 6e5)
    steps = (1e-6 * v0, 1e-9, 1e-3 * p)
    for i, d in enumerate(steps):
        def shifted(f: object, s: float, i: int = i) -> float:
            args = [vf, 0.0, p]
            args[i] += s
            return f(*args)  # type: ignore[operator]
        dg = (shifted(qdot_gas, d) - shifted(qdot_gas, -d)) / (2 * d)
        ds = (shifted(qdot_spring, d) - shifted(qdot_spring, -d)) / (2 * d)
        assert ds == pytest.approx(dg, rel=1e-6), i
    # at a high pressure ratio the spring needs tension at x = 0 to rest at the same volume
    assert gas.equivalent_spring(area, 16e6, PA).preload < 0.0 < gas.equivalent_spring(area, 6e6, PA).preload
    assert h.Accumulator(preload=-5.0, travel_min=None).preload == -5.0


def test_line_reynolds_number_of_a_known_case() -> None:
    # 12 L/min in a 6 mm bore of ISO VG 32 at 40 C: mean velocity 7.074 m/s, Re = v d / nu = 1326
    line = Line(inner_diameter=6e-3)
    q = 12e-3 / 60.0
    v = q / (math.pi * 0.003 ** 2)
    assert v == pytest.approx(7.0736, rel=1e-4)
    assert line.reynolds(q, 32e-6) == pytest.approx(v * 6e-3 / 32e-6, rel=1e-12)
    assert line.reynolds(-q, 32e-6) == pytest.approx(1326.29, rel=1e-5)


def test_line_laminar_resistance_is_hagen_poiseuille() -> None:
    # dp = 8 mu L q / (pi r^4): 0.5 m of 6 mm bore, mu = 870 kg/m^3 * 32 mm^2/s = 0.02784 Pa s
    line = Line(length=0.5, inner_diameter=6e-3, segments=5)
    mu = 870.0 * 32e-6
    total = 8 * mu * 0.5 / (math.pi * 0.003 ** 4)
    assert total == pytest.approx(4.3762e8, rel=1e-4)
    assert 5 * line.segment_resistance(mu) == pytest.approx(total, rel=1e-12)
    assert h.Fluid().dynamic_viscosity == pytest.approx(mu, rel=1e-15)
    assert 5 * line.segment_inertance(870.0) == pytest.approx(870.0 * 0.5 / (math.pi * 0.003 ** 2), rel=1e-12)
    walled = Line(wall_bulk_modulus=0.6e9)  # a hose: 1.2 GPa oil in series with 0.6 GPa of wall -> 0.4 GPa
    assert walled.line_bulk_modulus(1.2e9) == pytest.approx(0.4e9, rel=1e-12)
    assert walled.segment_capacitance(1.2e9) == pytest.approx(walled.area * walled.segment_length / 0.4e9, rel=1e-12,
                                                             abs=0.0)


@pytest.mark.parametrize("segments", [1, 4, 16])
def test_lumped_line_approaches_the_quarter_wave(segments: int) -> None:
    """The segments' L and C as the contract lays them out (node 0 held, half a segment at the closed
    end), without resistance: the lowest eigenfrequency is sin(pi/4N)/(pi/4N) of c/(4 length)."""
    line = Line(length=2.0, inner_diameter=8e-3, segments=segments)
    beta, rho = 1.2e9, 870.0
    c = math.sqrt(beta / rho)
    assert line.quarter_wave_frequency(beta, rho) == pytest.approx(c / 8.0, rel=1e-12)
    ls, cs = line.segment_inertance(rho), line.segment_capacitance(beta)
    n = segments
    a = np.zeros((2 * n, 2 * n))  # states p_1..p_N, q_0..q_{N-1}
    caps = [cs] * (n - 1) + [cs / 2.0]
    for j in range(n):
        a[j, n + j] += 1.0 / caps[j]           # C dp_{j+1}/dt = q_j - q_{j+1}
        if j + 1 < n:
            a[j, n + j + 1] -= 1.0 / caps[j]
        a[n + j, j] -= 1.0 / ls                # L dq_j/dt = p_j - p_{j+1}, p_0 held
        if j >= 1:
            a[n + j, j - 1] += 1.0 / ls
    w = np.abs(np.linalg.eigvals(a).imag)
    f1 = float(np.min(w[w > 0])) / (2 * math.pi)
    x = math.pi / (4 * n)
    assert f1 == pytest.approx(c / 8.0 * math.sin(x) / x, rel=1e-9)
    if segments >= 4:
        assert abs(f1 / (c / 8.0) - 1.0) < 0.0065  # the docstring's "0.6 % low" at 4 segments


def test_relief_and_pump_derived_values() -> None:
    relief = ReliefValve(cracking_pressure=21e6, rated_flow=3e-4)
    pf = relief.resolved_full_flow_pressure(PA)
    assert pf == pytest.approx(21e6 + 0.1 * (21e6 - PA))
    area = relief.port_area(PA, 0.3e6, 870.0, 0.67)
    assert 0.67 * area * math.sqrt(2 * (pf - 0.3e6) / 870.0) == pytest.approx(3e-4, rel=1e-12)
    assert ReliefValve(full_flow_pressure=25e6).resolved_full_flow_pressure(PA) == 25e6
    assert ReliefValve(cracking_pressure=5e6, hysteresis=1e6).closing_pressure() == 4e6
    pump = Pump(flow=2e-4, leakage_coefficient=6.25e-13)
    assert pump.delivered_flow(16e6 + PA, PA) == pytest.approx(0.95 * 2e-4, rel=1e-12)  # 5 % loss at 16 MPa
    assert pump.delivered_flow(pump.deadhead_pressure(PA), PA) == pytest.approx(0.0, abs=1e-18)
    assert Pump(leakage_coefficient=0.0).deadhead_pressure(PA) == math.inf
    assert (Pump().fed_sides(), Pump(feeds="2").fed_sides(), Pump(feeds=1).feeds) == ((1, 2), (2,), "1")
    assert GasAccumulator(gas_volume=1e-4).resolved_max_fluid_volume() == pytest.approx(0.75e-4)


# --------------------------------------------------------------------------- configuration files

_HARDWARE_TOML = """
[fluid]
air_fraction = 0.005
kinematic_viscosity = "46 mm^2/s"
[accumulator_1]
type = "gas"
precharge_pressure = "40 bar"
gas_volume = "0.16 L"
max_fluid_volume = "0.1 L"
[accumulator_2]
type = "gas"
thermal_time_constant = "1.5 s"
[relief_1]
cracking_pressure = "210 bar"
rated_flow = "12 L/min"
hysteresis = "5 bar"
[relief_2]
full_flow_pressure = "23 MPa"
[pump]
feeds = "both"
flow = "15 L/min"
[supply_relief]
cracking_pressure = "180 bar"
[supply_accumulator]
precharge_pressure = "100 bar"
gas_volume = "0.5 L"
[tank]
pressure = "1.5 bar"
[line_1]
inner_diameter = "6 mm"
length = "1.5 m"
segments = 6
wall_bulk_modulus = "0.8 GPa"
[line_2]
[servovalve]
dead_band = 0.02
hysteresis = 0.01
[valves]
max_flow = "20 L/min"
"""


def test_units_of_catalogue_values_parse() -> None:
    cfg = config_from_dict(tomllib.loads(_HARDWARE_TOML))
    act = cfg.actuator
    assert isinstance(act.accumulator_1, GasAccumulator) and isinstance(act.accumulator_2, GasAccumulator)
    assert act.accumulator_1.precharge_pressure == pytest.approx(4.0e6, rel=1e-15)
    assert act.accumulator_1.gas_volume == pytest.approx(1.6e-4, rel=1e-15)
    assert act.relief_1.cracking_pressure == pytest.approx(21e6, rel=1e-15)
    assert act.relief_1.rated_flow == pytest.approx(2e-4, rel=1e-15)
    assert act.line_1.inner_diameter == pytest.approx(6e-3, rel=1e-15)
    assert act.fluid.kinematic_viscosity == pytest.approx(46e-6, rel=1e-15)
    assert act.line_2 == Line() and act.pump.feeds == "both" and act.valves.max_flow == pytest.approx(20e-3 / 60)


def test_hardware_round_trip_gives_the_same_actuator() -> None:
    cfg = config_from_dict(tomllib.loads(_HARDWARE_TOML))
    text = cfg.to_toml()
    assert 'type = "gas"' in text and "[supply_accumulator]" in text and 'precharge_pressure = "40 bar"' in text
    again = config_from_dict(tomllib.loads(text))
    assert again.actuator == cfg.actuator
    # and from the dataclasses, without the user's spelling: every value in a unit that reads back exactly
    act = dataclasses.replace(cfg.actuator, pump=Pump(feeds="2", flow=1 / 3 * 1e-3), name="odd numbers")
    assert config_from_dict(tomllib.loads(to_toml(act))).actuator == act


def test_absent_hardware_is_written_as_a_hint_and_reads_back_absent() -> None:
    text = read_config("default").to_toml()
    for sec in OPTIONAL_SECTIONS:
        assert f"# [{sec}] not fitted: " in text and f"\n[{sec}]\n" not in text
    assert 'type = "spring"  # spring, gas' in text
    again = config_from_dict(tomllib.loads(text)).actuator
    assert all(getattr(again, sec) is None for sec in OPTIONAL_SECTIONS)


def test_overrides_add_and_remove_hardware(tmp_path) -> None:  # type: ignore[no-untyped-def]
    act, _ = load_config("default", ["relief_1.cracking_pressure=20MPa", "line_1.length=2m", "pump.feeds=1",
                                     "accumulator_2.type=gas", "accumulator_2.precharge_pressure=30 bar"])
    assert act.relief_1 == ReliefValve(cracking_pressure=20e6)  # added with its defaults for the rest
    assert act.line_1 == Line(length=2.0)
    assert act.pump == Pump(feeds="1")
    assert act.accumulator_2 == GasAccumulator(precharge_pressure=3e6)  # the spring keys dropped with the type
    path = tmp_path / "hw.toml"
    path.write_text('[relief_1]\ncracking_pressure = "25 MPa"\n[line_1]\npresent = false\n', encoding="utf-8")
    act, _ = load_config(path, ["relief_1.present=false"])
    assert act.relief_1 is None and act.line_1 is None
    with pytest.raises(ConfigError, match=r"line_1.length: line_1 is absent \(present = false\)"):
        read_config(path, ["line_1.length=2 m"])
    act, _ = load_config(path, ["line_1.present=true"])
    assert act.line_1 == Line()


@pytest.mark.parametrize(
    ("doc", "fragment"),
    [
        ({"accumulator_1": {"type": "bladder"}},
         "accumulator_1.type: unknown accumulator type 'bladder' (choose one of spring, gas)"),
        ({"accumulator_1": {"type": "gas", "stiffness": 1e5}}, "accumulator_1.stiffness: unknown key"),
        ({"accumulator_1": {"present": False, "type": "gas"}}, "accumulator_1: present = false takes no other keys"),
        ({"relief_1": {"present": "no"}}, "relief_1.present: must be true or false"),
        ({"pump": {"feeds": 3}}, "pump.feeds: must be one of both, 1, 2, got 3"),
        ({"pump": {"feeds": "left"}}, "pump.feeds: must be one of both, 1, 2, got 'left'"),
        ({"supply_relief": {}}, "supply_relief: needs a [pump]"),
        ({"line_2": {"inner_diameter": "0 mm"}}, "line_2.inner_diameter: must be > 0"),
        ({"accumulator_2": {"type": "gas", "gas_volume": 0}}, "accumulator_2.gas_volume: must be > 0"),
        ({"accumulator_1": {"type": "gas", "max_fluid_volume": "0.1 L"}},
         "accumulator_1.max_fluid_volume: must be below gas_volume"),
        ({"supply_accumulator": {"type": "gas"}}, "supply_accumulator.type: unknown key"),
    ],
)
def test_hardware_config_errors_name_the_key(doc: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_dict(doc)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("setting", "fragments"),
    [
        ("accumulator_1.precharge_pressure=200 bar",
         ["--set accumulator_1.precharge_pressure", "below the highest supply pressure", "supply.supply_pressure_1"]),
        ("relief_2.cracking_pressure=2 bar",
         ["--set relief_2.cracking_pressure", "above the pressure it drains to", "supply.return_pressure_2"]),
        ("line_1.inner_diameter=0 mm", ["--set line_1.inner_diameter", "must be > 0"]),
        ("accumulator_2.gas_volume=0 L", ["--set accumulator_2.gas_volume", "must be > 0"]),
    ],
)
def test_command_line_refuses_bad_hardware_with_exit_2(setting: str, fragments: list[str], tmp_path,  # type: ignore[no-untyped-def]
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "gas.toml"
    path.write_text('[accumulator_1]\ntype = "gas"\n[accumulator_2]\ntype = "gas"\n', encoding="utf-8")
    with pytest.raises(SystemExit) as info:
        main(["config", "show", str(path), "--set", setting])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err


def test_the_configuration_page_lists_every_key_of_the_hardware() -> None:
    """docs/configuration.md: each component's table names exactly the keys of its class."""
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "configuration.md").read_text(encoding="utf-8")
    parts = re.split(r"^### ", page, flags=re.M)
    tables = {part.split("\n", 1)[0]: set(re.findall(r"^\| `([\w.]+)` \|", part, flags=re.M)) for part in parts}

    def keys(cls: type, prefix: str = "") -> set[str]:
        return {prefix + f.name for f in dataclasses.fields(cls) if f.init}

    def table(word: str) -> set[str]:
        (found,) = [v for k, v in tables.items() if word in k]
        return found

    assert table('type = "gas"') == keys(GasAccumulator)
    assert table("[relief_1]") == keys(ReliefValve)
    assert table("[pump]") == keys(Pump)
    assert table("[tank]") == keys(Tank)
    assert table("[line_1]") == keys(Line)
    new = keys(h.Fluid, "fluid.") - {f"fluid.{k}" for k in (
        "density", "bulk_modulus", "ambient_pressure", "vapour_pressure", "cavitation_width")}
    new |= {"servovalve.dead_band", "servovalve.hysteresis", "valves.max_flow"}
    assert table("New keys") == new
