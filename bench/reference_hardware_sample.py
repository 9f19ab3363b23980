"""Configurations with the hardware components on which hydroact and the independent reference are compared.

Each one mixes components: gas accumulators (polytropic and thermal) on the chambers,
hoses in segments (rigid and with a wall modulus), chamber relief valves with hysteresis,
a pump-fed supply (shared or one side) with its relief and gas accumulator, a tank line,
a servovalve dead band and hysteresis, valve flow saturation and entrained air; under
fixed and independent area control, first- and second-order servovalves, with a step and
a disturbance each. Sizes are catalogue-like (a 10 cm^3 diaphragm accumulator precharged
to 5 MPa, a 0.5 m, 6 mm hose, a 12 L/min pump relieved at 16 MPa). Each component acts in
at least one run: the gas accumulators reach their seats in the disturbances, every
chamber relief opens, the supply reliefs pass the pump's flow at rest and the supplies sag
by 0.5-2 MPa in the steps, the flow limit is reached in its step.

``cases()`` has the interface of ``reference_sample.cases()``. The component classes are
hydroact's (:mod:`hydroact.components`); ``cases(parts)`` builds the same configurations
from other classes with the same field names (``parts`` gives the five classes,
``build(actuator, **components)`` and ``extend(component, **fields)``), which is how the
reference's own tests use it before the classes exist.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace
from typing import Any

import hydroact as h

A1 = math.pi / 4 * 0.032**2                 # 32 mm bore
A2 = math.pi / 4 * (0.032**2 - 0.020**2)    # 20 mm rod
SINGLE_ROD = dict(area_1=A1, area_2=A2)
MATCHED = h.Spool(side2_gradient_ratio=A2 / A1)
SV2 = h.Servovalve(order=2, natural_frequency=2 * math.pi * 120.0, damping_ratio=0.6)


def hydroact_parts() -> SimpleNamespace:
    """hydroact's own component classes and Actuator.replace / dataclasses.replace."""
    from hydroact import components as c

    return SimpleNamespace(GasAccumulator=c.GasAccumulator, ReliefValve=c.ReliefValve, Pump=c.Pump, Tank=c.Tank,
                           Line=c.Line, build=lambda act, **kw: act.replace(**kw), extend=dataclasses.replace)


def configs(parts: Any = None) -> dict[str, Any]:
    """The mixed configurations by label."""
    p = hydroact_parts() if parts is None else parts
    gas = p.GasAccumulator(precharge_pressure=5.0e6, gas_volume=1.0e-5)
    gas_thermal = p.GasAccumulator(precharge_pressure=5.0e6, gas_volume=1.0e-5, thermal_time_constant=0.05)
    supply_gas = p.GasAccumulator(precharge_pressure=9.0e6, gas_volume=1.6e-4, polytropic_exponent=1.3)
    supply_relief = p.ReliefValve(cracking_pressure=16.0e6, rated_flow=2.5e-4)
    base = h.Actuator()
    air = p.extend(base.fluid, air_fraction=0.005)
    return {
        "fixed, gas accumulators (polytropic 1, thermal 2), 0.5 m lines in 4 segments": p.build(
            base, accumulator_1=gas, accumulator_2=gas_thermal, line_1=p.Line(), line_2=p.Line()),
        "fixed, shared pump + supply relief + supply gas accumulator + tank, spring accumulators": p.build(
            base, pump=p.Pump(), supply_relief=supply_relief, supply_accumulator=supply_gas, tank=p.Tank()),
        "independent pressure-compensated, single rod, gas acc 1, reliefs, hose 1 (3 segments, wall), "
        "pump feeds 1, 0.5 % air": p.build(
            base.replace(piston=h.Piston(**SINGLE_ROD, initial_position=0.005), spool=MATCHED,
                         controller=h.IndependentAreaController(law="pressure_compensated", kp=250.0)),
            fluid=air, accumulator_1=gas, accumulator_2=None,
            relief_1=p.ReliefValve(cracking_pressure=8.8e6, hysteresis=0.2e6),
            relief_2=p.ReliefValve(cracking_pressure=14.0e6, rated_flow=1.0e-4),
            line_1=p.Line(length=1.0, inner_diameter=8e-3, segments=3, wall_bulk_modulus=1.5e9),
            pump=p.Pump(feeds="1", flow=2.5e-4), supply_relief=supply_relief),
        "fixed, chamber reliefs with hysteresis, dead band + hysteresis, flow saturation, tank": p.build(
            base.replace(piston=h.Piston(external_force=300.0)),
            servovalve=p.extend(base.servovalve, dead_band=0.02, hysteresis=0.03),
            valves=p.extend(base.valves, max_flow=1.6e-4), relief_1=p.ReliefValve(cracking_pressure=12.0e6, hysteresis=0.5e6),
            relief_2=p.ReliefValve(cracking_pressure=8.5e6, full_flow_pressure=9.5e6),
            tank=p.Tank(pressure=0.2e6)),
        "independent flow-matched, 2nd-order valve with dead band, shared pump + thermal supply accumulator, "
        "hose 2, gas acc 2": p.build(
            base.replace(controller=h.IndependentAreaController(law="flow_matched"),
                         piston=h.Piston(external_force=-800.0)),
            servovalve=p.extend(SV2, dead_band=0.03), accumulator_2=gas, line_2=p.Line(length=0.8, segments=5),
            pump=p.Pump(flow=2.2e-4), supply_relief=supply_relief,
            supply_accumulator=p.GasAccumulator(precharge_pressure=9.0e6, gas_volume=1.6e-4,
                                                thermal_time_constant=1.0),
            tank=p.Tank()),
    }


#: a step and a disturbance per configuration: both signs, start times 0 and > 0; the disturbances keep the
#: chambers above 0.2 MPa but the last (which cavitates, as the default actuator's does)
EXPERIMENTS: list[tuple[h.Step, h.Disturbance]] = [
    (h.Step(amplitude=0.01), h.Disturbance(peak_velocity=0.05)),
    (h.Step(amplitude=-0.008, start_time=0.01), h.Disturbance(peak_velocity=-0.04)),
    (h.Step(amplitude=0.006, start_time=0.005), h.Disturbance(peak_velocity=0.08, start_time=0.01)),
    (h.Step(amplitude=0.01, start_time=0.01), h.Disturbance(peak_velocity=-0.05, pulse_duration=0.03)),
    (h.Step(amplitude=-0.01, start_time=0.003), h.Disturbance(peak_velocity=0.1, start_time=0.005)),
]


def cases(parts: Any = None) -> list[tuple[str, Any, h.experiments.Experiment]]:
    """(label, actuator, experiment) for every configuration, one step and one disturbance each."""
    out = []
    for (name, act), (step, dist) in zip(configs(parts).items(), EXPERIMENTS, strict=True):
        out.append((f"{name} | step", act, step))
        out.append((f"{name} | disturbance", act, dist))
    return out
