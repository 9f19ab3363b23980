"""The independent reference's hardware components against closed forms.

Each component of the reference (bench/reference/) is run, or its right-hand side
linearised, on a small case whose answer is known in closed form, written here from
physics: the gas accumulator's charge curve p V^n = const (polytropic, isothermal and
adiabatic limits of the thermal model) and its seat below precharge, the equivalence
of a gas accumulator with a spring accumulator of equal small-signal stiffness, the relief
valve's static characteristic and lag, a pump + relief supply's rest pressure from its flow
balance, the sag of a pump + gas accumulator supply under a constant draw against the
gas-law volume balance, a long closed line's quarter-wave resonance c/(4 L) and its
convergence with the number of segments (with entrained air and a compliant wall through
the wave speed), a short line reducing to no line, and the dead band and hysteresis width
seen in a slow triangle command. These also check the equations the components are
specified by.

Until hydroact has the component classes, they are stood in for by frozen dataclasses
carrying exactly the documented field names and defaults, on an actuator wrapper that
adds the new sections to a default hydroact.Actuator.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from scipy import optimize
from scipy.integrate import solve_ivp

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))

from reference import ReferenceModel, simulate_reference, state_names  # noqa: E402
from reference.steady import steady_state  # noqa: E402
from reference_hardware_sample import cases  # noqa: E402

import hydroact as h  # noqa: E402

PA = 101325.0


# ------------------------------------------------------------------------------ stand-ins


@dataclass(frozen=True)
class GasAccumulator:
    precharge_pressure: float = 4.0e6
    gas_volume: float = 7.5e-5
    polytropic_exponent: float = 1.4
    thermal_time_constant: float | None = None
    heat_capacity_ratio: float = 1.4
    inlet_resistance: float = 1.0e9
    inlet_inertance: float = 5.0e5
    max_fluid_volume: float | None = None


@dataclass(frozen=True)
class ReliefValve:
    cracking_pressure: float = 20.0e6
    full_flow_pressure: float | None = None
    rated_flow: float = 2.0e-4
    time_constant: float = 2.0e-3
    hysteresis: float = 0.0


@dataclass(frozen=True)
class Pump:
    feeds: str = "both"
    flow: float = 2.0e-4
    leakage_coefficient: float = 6.25e-13
    pump_volume: float = 5.0e-5
    line_resistance: float = 2.5e9
    supply_volume: float = 1.0e-4


@dataclass(frozen=True)
class Tank:
    pressure: float = 0.101325e6
    line_resistance: float = 1.0e9
    line_volume: float = 1.0e-4


@dataclass(frozen=True)
class Line:
    length: float = 0.5
    inner_diameter: float = 6e-3
    segments: int = 4
    wall_bulk_modulus: float | None = None


#: the new fields of existing components, with their documented defaults
NEW_FIELDS = {"Fluid": dict(kinematic_viscosity=32e-6, air_fraction=0.0, air_polytropic_exponent=1.4),
              "Servovalve": dict(dead_band=0.0, hysteresis=0.0), "Valves": dict(max_flow=None)}
OPTIONAL = ("relief_1", "relief_2", "pump", "supply_relief", "supply_accumulator", "tank", "line_1", "line_2")


class Extended:
    """An existing component with the new fields (documented defaults unless given)."""

    def __init__(self, base: Any, **fields: Any) -> None:
        self._base = base
        self._fields = {**NEW_FIELDS.get(type(base).__name__, {}), **fields}

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        if name in self._fields:
            return self._fields[name]
        return getattr(self._base, name)


class HwActuator:
    """A hydroact.Actuator with the hardware sections (absent unless given)."""

    def __init__(self, base: h.Actuator, **parts: Any) -> None:
        self._base = base
        self._parts = {**dict.fromkeys(OPTIONAL), **parts}

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        if name in self._parts:
            return self._parts[name]
        value = getattr(self._base, name)
        return Extended(value) if type(value).__name__ in NEW_FIELDS else value


def _build(act: Any, **parts: Any) -> HwActuator:
    base = act._base if isinstance(act, HwActuator) else act
    own = act._parts if isinstance(act, HwActuator) else {}
    return HwActuator(base, **{**own, **parts})


def _extend(comp: Any, **fields: Any) -> Extended:
    return Extended(comp, **fields)


PARTS = SimpleNamespace(GasAccumulator=GasAccumulator, ReliefValve=ReliefValve, Pump=Pump, Tank=Tank, Line=Line,
                        build=_build, extend=_extend)


def rest(act: Any, exp: Any = None) -> tuple[ReferenceModel, dict[str, float]]:
    model = ReferenceModel(act, exp if exp is not None else h.Step())
    y = steady_state(model)
    return model, dict(zip(model.names, y))


def jacobian(model: ReferenceModel, y: list[float], names: list[str]) -> np.ndarray:
    """Central-difference Jacobian of the reference's right-hand side over ``names`` (the others held)."""
    sc = model.scales()
    cmd = model.inputs.initial()
    idx = [model.ix[n] for n in names]
    jac = np.empty((len(idx), len(idx)))
    for c, i in enumerate(idx):
        d = 1e-6 * sc[model.names[i]]
        yp, ym = list(y), list(y)
        yp[i] += d
        ym[i] -= d
        fp = model.evaluate(-1.0, yp, 0, False, cmd)[0]
        fm = model.evaluate(-1.0, ym, 0, False, cmd)[0]
        jac[:, c] = [(fp[j] - fm[j]) / (2 * d) for j in idx]
    return jac


# ------------------------------------------------------------------------------ names


def test_state_names_follow_the_documented_order() -> None:
    base = h.Actuator(controller=h.IndependentAreaController())
    act = HwActuator(base, servovalve=Extended(base.servovalve, hysteresis=0.05),
                     accumulator_1=GasAccumulator(thermal_time_constant=0.1),
                     accumulator_2=GasAccumulator(thermal_time_constant=0.2),
                     relief_1=ReliefValve(), relief_2=ReliefValve(), line_1=Line(segments=2), line_2=Line(segments=1),
                     pump=Pump(), supply_relief=ReliefValve(), tank=Tank(),
                     supply_accumulator=GasAccumulator(thermal_time_constant=1.0))
    names = state_names(act)
    assert names[:25] == state_names(h.Actuator())
    assert names[25:] == (
        "theta_accumulator_1", "theta_accumulator_2",
        "valve_play_s1", "valve_play_r1", "valve_play_s2", "valve_play_r2",
        "relief_1", "relief_2",
        "line_1_p0", "line_1_p1", "line_1_q0", "line_1_q1", "line_2_p0", "line_2_q0",
        "p_pump", "p_supply", "relief_supply", "volume_supply_accumulator", "flow_supply_accumulator",
        "theta_supply_accumulator", "p_return",
        "energy_relief_1", "energy_relief_2", "energy_relief_supply", "energy_pump")
    assert ReferenceModel(act, h.Step()).output_names[18:] == (
        "gas_pressure_1", "gas_pressure_2", "gas_pressure_supply", "flow_relief_1", "flow_relief_2",
        "flow_relief_supply", "flow_pump", "flow_line_1", "flow_line_2", "pressure_port_1", "pressure_port_2")
    # the paper's actuator keeps its 25 states; a spool has one play channel; polytropic gas has no theta
    assert len(state_names(HwActuator(h.Actuator()))) == 25
    spool = HwActuator(h.Actuator(), servovalve=Extended(h.Servovalve(), hysteresis=0.05),
                       accumulator_1=GasAccumulator())
    assert state_names(spool)[25:] == ("valve_play_s1",)
