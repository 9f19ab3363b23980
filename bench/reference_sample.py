"""The configuration sample on which hydroact and the independent reference are compared.

Chosen to exercise what equal-sided configurations hide: asymmetric piston areas (a
32/20 mm single-rod cylinder) with matched spool edges, unequal supply and return
pressures per side, both controllers and every independent-area law, an accumulator
on one side only, non-zero initial positions and external forces, second-order
servovalves, integral action, force and pressure feedback, laps, Stribeck friction,
leakage, the paper's constant capacitance and accumulator travel limits. Used by
tests/test_independent_reference.py and bench/reference_agreement.py.
"""

from __future__ import annotations

import math

import hydroact as h

A1 = math.pi / 4 * 0.032**2                 # 32 mm bore
A2 = math.pi / 4 * (0.032**2 - 0.020**2)    # 20 mm rod
UNEQUAL = h.Supply(supply_pressure_1=16e6, supply_pressure_2=12e6, return_pressure_1=0.3e6, return_pressure_2=0.8e6)
SINGLE_ROD = dict(area_1=A1, area_2=A2)
MATCHED = h.Spool(side2_gradient_ratio=A2 / A1)
SV2 = h.Servovalve(order=2, natural_frequency=2 * math.pi * 120.0, damping_ratio=0.6)

CONFIGS: dict[str, h.Actuator] = {
    "fixed, default": h.Actuator(),
    "fixed, single rod, unequal, acc 1 only, x0 +10 mm, F_ext +600 N": h.Actuator(
        supply=UNEQUAL, piston=h.Piston(**SINGLE_ROD, initial_position=0.01, external_force=600.0),
        spool=MATCHED, accumulator_2=None),
    "fixed, single rod, unequal, acc 2 only, 2nd-order valve, x0 -6 mm, F_ext -900 N": h.Actuator(
        supply=UNEQUAL, piston=h.Piston(**SINGLE_ROD, initial_position=-0.006, external_force=-900.0),
        spool=MATCHED, accumulator_1=None, servovalve=SV2),
    "independent pressure-compensated, single rod, unequal, x0 +5 mm": h.Actuator(
        supply=UNEQUAL, piston=h.Piston(**SINGLE_ROD, initial_position=0.005), spool=MATCHED,
        controller=h.IndependentAreaController(law="pressure_compensated", kp=250.0)),
    "independent flow-matched, single rod, unequal, acc 1 only, F_ext -1200 N": h.Actuator(
        supply=UNEQUAL, piston=h.Piston(**SINGLE_ROD, external_force=-1200.0), spool=MATCHED, accumulator_2=None,
        controller=h.IndependentAreaController(law="flow_matched")),
    "independent proportional, single rod, unequal, rigid, 2nd-order valve, PI + kd": h.Actuator(
        supply=UNEQUAL, piston=h.Piston(**SINGLE_ROD, initial_position=-0.004, external_force=400.0),
        spool=MATCHED, accumulator_1=None, accumulator_2=None, servovalve=SV2,
        controller=h.IndependentAreaController(law="proportional", ki=2000.0, kd=0.2)),
    "fixed, laps, Stribeck, leakage, C_F side 2, acc travel limits, force + pressure gains": h.Actuator(
        supply=h.Supply(supply_pressure_1=14e6, supply_pressure_2=17e6, return_pressure_1=0.5e6,
                        return_pressure_2=0.2e6),
        piston=h.Piston(stribeck_friction=60.0, leakage_coefficient=2e-12, external_force=300.0),
        spool=h.Spool(lap_supply_1=1e-6, lap_return_1=-3e-6, lap_supply_2=0.0, lap_return_2=-1e-6),
        chamber_2=h.Chamber(capacitance=2e-14),
        accumulator_1=h.Accumulator(travel_min=-2e-4, travel_max=2.5e-3, preload=20.0),
        controller=h.FixedAreaController(force_gain=4e-6, pressure_gain=2e-9)),
    "independent pressure-compensated, unequal returns, 2nd-order valve, own max areas, preload": h.Actuator(
        supply=h.Supply(return_pressure_1=0.2e6, return_pressure_2=1.0e6),
        piston=h.Piston(initial_position=0.008, external_force=-500.0), servovalve=SV2,
        accumulator_2=h.Accumulator(stiffness=5e5, preload=40.0),
        independent_valves=h.IndependentValves(max_area_supply_1=3.0e-6, max_area_return_2=2.0e-6),
        controller=h.IndependentAreaController(ratio_limit=2.5, nominal_drop_fraction=0.4)),
}

#: the step and the disturbance of each configuration: both signs, start times 0 and > 0
EXPERIMENTS: list[tuple[h.Step, h.Disturbance]] = [
    (h.Step(amplitude=0.01), h.Disturbance()),
    (h.Step(amplitude=-0.008, start_time=0.01), h.Disturbance(peak_velocity=-0.08)),
    (h.Step(amplitude=0.006, start_time=0.005), h.Disturbance(peak_velocity=0.12, start_time=0.01)),
    (h.Step(amplitude=-0.012), h.Disturbance(peak_velocity=-0.1, pulse_duration=0.03)),
    (h.Step(amplitude=0.008, start_time=0.02), h.Disturbance(peak_velocity=0.1)),
    # a target within the stall force: beyond it, integral action with conditional
    # integration slides along the saturation boundary (a sliding mode that makes any
    # integrator crawl)
    (h.Step(amplitude=0.012, start_time=0.01), h.Disturbance(peak_velocity=-0.06)),
    (h.Step(amplitude=-0.01, start_time=0.003), h.Disturbance(peak_velocity=0.1, start_time=0.005)),
    (h.Step(amplitude=-0.006), h.Disturbance(peak_velocity=-0.1, pulse_duration=0.04)),
]


def cases() -> list[tuple[str, h.Actuator, h.experiments.Experiment]]:
    """(label, actuator, experiment) for every configuration, one step and one disturbance each."""
    out = []
    for (name, act), (step, dist) in zip(CONFIGS.items(), EXPERIMENTS, strict=True):
        out.append((f"{name} | step", act, step))
        out.append((f"{name} | disturbance", act, dist))
    return out
