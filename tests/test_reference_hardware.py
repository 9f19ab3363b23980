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

The components are hydroact's own classes on its Actuator where hydroact has them; else
they are stood in for by frozen dataclasses carrying exactly the documented field names
and defaults, on an actuator wrapper that adds the new sections to a hydroact.Actuator.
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

from reference import ReferenceModel, simulate_reference, state_names
from reference.steady import steady_state
from reference_hardware_sample import cases

import hydroact as h

PA = 101325.0


# ------------------------------------------------------------------------------ stand-ins


@dataclass(frozen=True)
class _GasAccumulator:
    precharge_pressure: float = 4.0e6
    gas_volume: float = 7.5e-5
    polytropic_exponent: float = 1.4
    thermal_time_constant: float | None = None
    heat_capacity_ratio: float = 1.4
    inlet_resistance: float = 1.0e9
    inlet_inertance: float = 5.0e5
    max_fluid_volume: float | None = None


@dataclass(frozen=True)
class _ReliefValve:
    cracking_pressure: float = 20.0e6
    full_flow_pressure: float | None = None
    rated_flow: float = 2.0e-4
    time_constant: float = 2.0e-3
    hysteresis: float = 0.0


@dataclass(frozen=True)
class _Pump:
    feeds: str = "both"
    flow: float = 2.0e-4
    leakage_coefficient: float = 6.25e-13
    pump_volume: float = 5.0e-5
    line_resistance: float = 2.5e9
    supply_volume: float = 1.0e-4


@dataclass(frozen=True)
class _Tank:
    pressure: float = 0.101325e6
    line_resistance: float = 1.0e9
    line_volume: float = 1.0e-4


@dataclass(frozen=True)
class _Line:
    length: float = 0.5
    inner_diameter: float = 6e-3
    segments: int = 4
    wall_bulk_modulus: float | None = None


#: the new fields of existing components, with their documented defaults
NEW_FIELDS = {"Fluid": {"kinematic_viscosity": 32e-6, "air_fraction": 0.0, "air_polytropic_exponent": 1.4},
              "Servovalve": {"dead_band": 0.0, "hysteresis": 0.0}, "Valves": {"max_flow": None}}
OPTIONAL = ("relief_1", "relief_2", "pump", "supply_relief", "supply_accumulator", "tank", "line_1", "line_2")


class _Extended:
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


class _HwActuator:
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
        return _Extended(value) if type(value).__name__ in NEW_FIELDS else value


def _build(act: Any, **parts: Any) -> _HwActuator:
    base = act._base if isinstance(act, _HwActuator) else act
    own = act._parts if isinstance(act, _HwActuator) else {}
    return _HwActuator(base, **{**own, **parts})


def _extend(comp: Any, **fields: Any) -> _Extended:
    return _Extended(comp, **fields)


def _hydroact_has_the_components() -> bool:
    from hydroact import components

    names = ("GasAccumulator", "ReliefValve", "Pump", "Tank", "Line")
    return all(hasattr(components, n) for n in names) and "relief_1" in {f.name for f in dataclasses.fields(h.Actuator)}


if _hydroact_has_the_components():  # hydroact's own classes, on its own Actuator
    from reference_hardware_sample import hydroact_parts

    PARTS = hydroact_parts()

    def HwActuator(base: h.Actuator, **parts: Any) -> h.Actuator:
        return base.replace(**parts)

    def Extended(comp: Any, **fields: Any) -> Any:
        return dataclasses.replace(comp, **fields)
else:
    PARTS = SimpleNamespace(GasAccumulator=_GasAccumulator, ReliefValve=_ReliefValve, Pump=_Pump, Tank=_Tank,
                            Line=_Line, build=_build, extend=_extend)
    HwActuator, Extended = _HwActuator, _Extended  # type: ignore[assignment, misc]
GasAccumulator, ReliefValve, Pump, Tank, Line = (PARTS.GasAccumulator, PARTS.ReliefValve, PARTS.Pump, PARTS.Tank,
                                                 PARTS.Line)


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


# ------------------------------------------------------------------------------ gas accumulator

#: chamber 1 sealed: an overlapped spool at null (kp = 0) with a leakage area of 1e-14 m^2, no accumulator 2
SEALED = h.Actuator(controller=h.FixedAreaController(kp=0.0), accumulator_2=None,
                    spool=h.Spool(lap_supply_1=1e-5, lap_return_1=1e-5, lap_supply_2=1e-5, lap_return_2=1e-5),
                    valves=h.Valves(leakage_area=1e-14))
#: the piston pushed 10.2 mm into chamber 1 over 0.2 s (quasi-static for the accumulator's ~200 Hz port mode)
PUSH = h.Disturbance(peak_velocity=-0.102, pulse_duration=0.2, start_time=0.01, duration=0.22, sample_time=2e-3)


def _charge(acc: GasAccumulator) -> tuple[Any, np.ndarray, np.ndarray]:
    """Gas pressure seen at the port (chamber pressure less the inlet drop) and the fluid volume from the
    chamber's own mass balance: with the valves shut, V dp/beta = -dV, so the chamber's whole volume (its
    share of the accumulator's fluid included) is V(0) exp(-(p - p(0))/beta)."""
    run = simulate_reference(HwActuator(SEALED, accumulator_1=acc), PUSH, rtol=1e-9)
    pi, beta = SEALED.piston, SEALED.fluid.bulk_modulus
    p1 = run["p1"]
    v_total = (SEALED.chamber_1.dead_volume + pi.area_1 * (pi.stroke / 2 + run["x"]) + run["xa1"])
    v_chamber0 = float(v_total[0])
    vf = v_chamber0 * np.exp(-(p1 - p1[0]) / beta) - SEALED.chamber_1.dead_volume - pi.area_1 * (pi.stroke / 2 + run["x"])
    return run, p1 - acc.inlet_resistance * run["va1"], vf


@pytest.mark.parametrize("n", [1.4, 1.0])
def test_gas_accumulator_charge_curve_is_the_polytropic_law(n: float) -> None:
    acc = GasAccumulator(precharge_pressure=4e6, gas_volume=2e-5, polytropic_exponent=n, inlet_resistance=1e7)
    _, p_gas, vf = _charge(acc)
    p0, v0 = acc.precharge_pressure, acc.gas_volume
    assert vf[-1] - vf[0] > 0.2 * v0 and p_gas[-1] > 1.8 * p_gas[0]  # a real charge, still below the full stop
    assert float(np.max(vf)) < 0.75 * v0
    assert np.max(np.abs(p_gas * (v0 - vf) ** n / (p0 * v0**n) - 1.0)) < 2e-4  # p V^n = p0 V0^n


@pytest.mark.parametrize("tau, n", [(1e-4, 1.0), (1e3, 1.4)], ids=["fast exchange: isothermal", "none: adiabatic"])
def test_thermal_gas_accumulator_limits(tau: float, n: float) -> None:
    """Heat exchange much faster than the charge: p V = const; much slower: p V^gamma = const."""
    acc = GasAccumulator(precharge_pressure=4e6, gas_volume=2e-5, thermal_time_constant=tau, heat_capacity_ratio=1.4,
                         inlet_resistance=1e7)
    _, p_gas, vf = _charge(acc)
    p0, v0 = acc.precharge_pressure, acc.gas_volume
    # the rest state is isothermal (theta = 1): the curve starts on p V = p0 V0 in both cases
    assert p_gas[0] * (v0 - vf[0]) / (p0 * v0) == pytest.approx(1.0, rel=1e-6)
    const = p_gas[0] * (v0 - vf[0]) ** n
    assert np.max(np.abs(p_gas * (v0 - vf) ** n / const - 1.0)) < 1e-3


def test_gas_accumulator_rests_at_its_gas_law_balance() -> None:
    acc = GasAccumulator(precharge_pressure=4e6, gas_volume=2e-5, polytropic_exponent=1.3)
    _, y = rest(HwActuator(h.Actuator(), accumulator_1=acc))
    p = y["p1"]
    assert y["xa1"] == pytest.approx(acc.gas_volume * (1.0 - (acc.precharge_pressure / p) ** (1 / 1.3)), rel=1e-9)
    assert abs(y["va1"]) < 1e-15


def test_gas_accumulator_below_precharge_sits_on_its_seat() -> None:
    """Precharge above the chamber's rest pressure: the poppet is shut, the fluid volume is the seat's small
    deflection, (p0 - p)/(k_s + n p0/V0) with k_s = 1000 n p0/V0, and no fluid leaves when the pressure falls."""
    acc = GasAccumulator(precharge_pressure=12e6, gas_volume=2e-5, polytropic_exponent=1.4)
    _, y = rest(HwActuator(h.Actuator(), accumulator_1=acc))
    p0, v0, n = acc.precharge_pressure, acc.gas_volume, 1.4
    k = 1001.0 * n * p0 / v0
    assert y["p1"] < p0
    assert y["xa1"] == pytest.approx(-(p0 - y["p1"]) / k, rel=1e-3)
    run = simulate_reference(HwActuator(h.Actuator(), accumulator_1=acc), h.Disturbance(duration=0.1))
    assert float(np.min(run["p1"])) < y["p1"] - 2e6  # the disturbance draws chamber 1 down
    assert float(np.min(run["xa1"])) > -(p0 - float(np.min(run["p1"]))) / k * 1.05  # only the seat gives


def test_gas_accumulator_small_signal_equals_its_equivalent_spring() -> None:
    """Linearised at rest, a gas accumulator and a spring accumulator of area A, stiffness A^2 k_h (k_h =
    n p / Vg(p)), mass A^2 L and damping A^2 R holding the same fluid volume give the same eigenvalues."""
    acc = GasAccumulator(precharge_pressure=4e6, gas_volume=2e-5, polytropic_exponent=1.4)
    base = h.Actuator(accumulator_2=None)
    m_gas, y_gas = rest(HwActuator(base, accumulator_1=acc))
    p, vf = y_gas["p1"], y_gas["xa1"]
    vg = acc.gas_volume * (acc.precharge_pressure / p) ** (1 / 1.4)
    k_h = 1.4 * p / vg
    area = 1e-4
    spring = h.Accumulator(area=area, stiffness=area**2 * k_h, mass=area**2 * acc.inlet_inertance,
                           damping=area**2 * acc.inlet_resistance, preload=(p - PA) * area - area * k_h * vf,
                           travel_min=None, travel_max=None)
    m_spr, y_spr = rest(base.replace(accumulator_1=spring))
    assert y_spr["p1"] == pytest.approx(p, rel=1e-9) and y_spr["xa1"] * area == pytest.approx(vf, rel=1e-9)
    names = ["x", "v", "p1", "p2", "xa1", "va1", "valve_s1"]
    ev_gas = np.linalg.eigvals(jacobian(m_gas, [y_gas[n] for n in m_gas.names], names))
    ev_spr = np.linalg.eigvals(jacobian(m_spr, [y_spr[n] for n in m_spr.names], names))
    for a, b in ((ev_gas, ev_spr), (ev_spr, ev_gas)):  # each eigenvalue of one has its twin in the other
        assert max(float(np.min(np.abs(b - z))) / abs(z) for z in a) < 1e-6
    assert any(abs(z.imag) > 100.0 for z in ev_gas)  # the accumulator's port mode is among them


# ------------------------------------------------------------------------------ relief valves


def _relief_flow(p: float, p_t: float, p_c: float, p_f: float, rated: float, p_t0: float) -> float:
    """The documented static characteristic (away from the laminar region)."""
    return rated * min(max((p - p_c) / (p_f - p_c), 0.0), 1.0) * math.sqrt((p - p_t) / (p_f - p_t0))


@pytest.mark.parametrize("tank", [None, Tank(pressure=0.2e6)], ids=["to return", "to tank line"])
def test_relief_static_characteristic(tank: Tank | None) -> None:
    rv = ReliefValve(cracking_pressure=12e6, rated_flow=1.5e-4)
    act = HwActuator(h.Actuator(), relief_1=rv, tank=tank)
    model = ReferenceModel(act, h.Step())
    p_c, p_f = 12e6, 12e6 + 0.1 * (12e6 - PA)  # the documented default full-flow pressure
    p_t0 = act.supply.return_pressure_1 if tank is None else tank.pressure  # the nominal drain sizes the area
    p_t = 0.35e6 if tank is not None else p_t0  # a tank line node away from nominal
    for p in np.linspace(11e6, 14e6, 31):
        y = [0.0] * len(model.names)
        y[model.ix["p1"]], y[model.ix["p2"]] = p, 8e6
        s = min(max((p - p_c) / (p_f - p_c), 0.0), 1.0)
        y[model.ix["relief_1"]] = s
        if tank is not None:
            y[model.ix["p_return"]] = p_t
        dy, out = model.evaluate(0.0, y, 0, False, (0.0, 0.0))
        q = _relief_flow(p, p_t, p_c, p_f, rv.rated_flow, p_t0)
        assert out["flow_relief_1"] == pytest.approx(q, rel=1e-6, abs=1e-15), p
        assert dy[model.ix["relief_1"]] == pytest.approx(0.0, abs=1e-9)  # the static opening holds
        assert dy[model.ix["energy_relief_1"]] == pytest.approx((p - p_t) * q, rel=1e-6, abs=1e-12)
    assert q == pytest.approx(rv.rated_flow * math.sqrt((14e6 - p_t) / (p_f - p_t0)), rel=1e-6)


def test_relief_lag_and_hysteresis() -> None:
    """First-order opening towards the static opening; with hysteresis h it closes only along the ramp
    moved h lower, and holds in between."""
    rv = ReliefValve(cracking_pressure=12e6, full_flow_pressure=13e6, hysteresis=0.4e6, time_constant=2e-3)
    model = ReferenceModel(HwActuator(h.Actuator(), relief_1=rv), h.Step())
    j = model.ix["relief_1"]

    def rate(p: float, s: float) -> float:
        y = [0.0] * len(model.names)
        y[2], y[3], y[j] = p, 8e6, s
        return model.evaluate(0.0, y, 0, False, (0.0, 0.0))[0][j]

    assert rate(12.5e6, 0.2) == pytest.approx((0.5 - 0.2) / 2e-3)          # opening
    assert rate(12.5e6, 0.7) == pytest.approx(0.0)                         # inside the band (0.5 .. 0.9): holds
    assert rate(12.5e6, 0.95) == pytest.approx((0.9 - 0.95) / 2e-3)        # closing along the lower ramp
    assert rate(11.7e6, 0.1) == pytest.approx(0.0)                         # below cracking, above p_c - h
    assert rate(11.5e6, 0.1) == pytest.approx(-0.1 / 2e-3)                 # shuts below p_c - h


def test_relief_open_at_rest() -> None:
    """A chamber relief cracking below the chamber's rest pressure: at rest it passes, at its static
    opening, what the valves feed the chamber."""
    rv = ReliefValve(cracking_pressure=7.5e6, rated_flow=2e-5)
    model, y = rest(HwActuator(h.Actuator(), relief_1=rv))
    p = y["p1"]
    p_f = 7.5e6 + 0.1 * (7.5e6 - PA)
    assert 7.5e6 < p < p_f
    assert y["relief_1"] == pytest.approx((p - 7.5e6) / (p_f - 7.5e6), rel=1e-9)
    _, out = model.evaluate(-1.0, [y[n] for n in model.names], 0, False, model.inputs.initial())
    q = _relief_flow(p, 0.3e6, 7.5e6, p_f, 2e-5, 0.3e6)
    assert q > 1e-7
    assert out["flow_relief_1"] == pytest.approx(q, rel=1e-6)
    assert out["flow_s1"] - out["flow_r1"] == pytest.approx(q, rel=1e-6)


# ------------------------------------------------------------------------------ pump-fed supply

#: valves shut at rest (independent control with 1e-14 m^2 of leakage): the supply feeds nothing
SHUT = h.Actuator(controller=h.IndependentAreaController(), valves=h.Valves(leakage_area=1e-14))


@pytest.mark.parametrize("tank", [None, Tank(pressure=0.15e6, line_resistance=2e9)], ids=["to return", "to tank"])
def test_pump_and_relief_rest_at_the_flow_balance(tank: Tank | None) -> None:
    """The pump's delivered flow Q = flow - C_l (p - pa) all goes through the supply relief: solve
    Q(p) = q_relief(p, p_t) (and, with a tank line, p_t = P + R_t q_relief) for the supply pressure."""
    pump, rv = Pump(flow=2e-4, leakage_coefficient=6.25e-13), ReliefValve(cracking_pressure=15e6, rated_flow=2.5e-4)
    _, y = rest(HwActuator(SHUT, pump=pump, supply_relief=rv, tank=tank))
    p_c, p_f = 15e6, 15e6 + 0.1 * (15e6 - PA)
    p_t0 = SHUT.supply.return_pressure_1 if tank is None else tank.pressure  # the nominal drain sizes the area

    def drain(q: float) -> float:
        return p_t0 if tank is None else tank.pressure + tank.line_resistance * q

    def balance(p: float) -> float:
        q = pump.flow - pump.leakage_coefficient * (p - PA)
        return q - _relief_flow(p, drain(q), p_c, p_f, rv.rated_flow, p_t0)

    p = optimize.brentq(balance, p_c + 1.0, 2 * p_f, xtol=1e-6)
    assert y["p_pump"] == pytest.approx(p, rel=1e-7)
    assert y["p_supply"] == pytest.approx(p, rel=1e-7)  # nothing drawn: no drop in the supply line
    assert y["relief_supply"] == pytest.approx((p - p_c) / (p_f - p_c), rel=1e-7)
    if tank is not None:
        assert y["p_return"] == pytest.approx(drain(pump.flow - pump.leakage_coefficient * (p - PA)), rel=1e-7)


def test_pump_and_gas_accumulator_supply_sag_under_a_constant_draw() -> None:
    """A constant draw above the pump's flow: the supply accumulator gives up fluid and its pressure sags
    along the gas law. Quasi-static closed form (inertance neglected): with g = p0 (V0/(V0 - Vf))^n and
    g' = n g/(V0 - Vf), the accumulator inflow q = dVf/dt follows from the pump's flow balance,
    q [C_p g' + C_l R_a + (1 + C_l R_l)(1 + C_s g')] = F - C_l (g - pa) - (1 + C_l R_l) q_d,
    C_p, C_s the pump and supply volumes' capacitances, R_a, R_l the inlet and line resistances."""
    pump = Pump(feeds="1", flow=1e-4, leakage_coefficient=7e-12)
    acc = GasAccumulator(precharge_pressure=6e6, gas_volume=1e-4, polytropic_exponent=1.4, inlet_resistance=2e8)
    act = HwActuator(h.Actuator(), pump=pump, supply_accumulator=acc)
    model = ReferenceModel(act, h.Step())
    beta, q_d = act.fluid.bulk_modulus, 1.6e-4
    p0, v0, n, cl = 6e6, 1e-4, 1.4, pump.leakage_coefficient
    c_p, c_s = pump.pump_volume / beta, pump.supply_volume / beta
    r_a, r_l = acc.inlet_resistance, pump.line_resistance
    p_rest = PA + pump.flow / cl  # nothing drawn before t = 0: the pump's leakage takes its whole flow
    names = ["p_pump", "p_supply", "volume_supply_accumulator", "flow_supply_accumulator"]
    idx = [model.ix[k] for k in names]
    y0 = [p_rest, p_rest, v0 * (1 - (p0 / p_rest) ** (1 / n)), 0.0]

    def f(t: float, z: np.ndarray) -> np.ndarray:
        y = [0.0] * len(model.names)
        for i, v in zip(idx, z):
            y[i] = v
        dy = [0.0] * len(model.names)
        model.supply_rates(y, [0.3e6, 0.3e6], (q_d, 0.0), dy, {})
        return np.array([dy[i] for i in idx])

    t = np.linspace(0.0, 0.3, 31)
    ref = solve_ivp(f, (0.0, 0.3), y0, method="Radau", rtol=1e-9, atol=[1.0, 1.0, 1e-12, 1e-12], t_eval=t)

    def closed(_t: float, vf: np.ndarray) -> list[float]:
        g = p0 * (v0 / (v0 - vf[0])) ** n
        dg = n * g / (v0 - vf[0])
        q = (pump.flow - cl * (g - PA) - (1 + cl * r_l) * q_d) / (c_p * dg + cl * r_a + (1 + cl * r_l) * (1 + c_s * dg))
        return [q]

    cf = solve_ivp(closed, (0.0, 0.3), [y0[2]], rtol=1e-10, atol=1e-14, t_eval=t, dense_output=True)
    vf = cf.y[0]
    g = p0 * (v0 / (v0 - vf)) ** n
    q = np.array([closed(0.0, np.array([v]))[0] for v in vf])
    p_closed = g + r_a * q
    late = t >= 0.02  # after the port's start transient (overdamped, a few ms)
    assert p_rest - ref.y[1][-1] > 3e6  # a real sag
    assert np.max(np.abs(ref.y[1][late] - p_closed[late]) / (p_rest - p_closed[late])) < 2e-3
    assert np.max(np.abs(ref.y[2][late] - vf[late])) < 1e-3 * (vf[0] - vf[-1])


# ------------------------------------------------------------------------------ lines

#: chamber 1 closed: the piston at its end (no swept volume), a 1e-12 m^3 dead volume, no accumulators
CLOSED_END = h.Actuator(accumulator_1=None, accumulator_2=None, chamber_1=h.Chamber(dead_volume=1e-12),
                        piston=h.Piston(initial_position=-0.05))


def _lowest_line_mode(line: Line, fluid: Any = None, p: float = 10e6) -> float:
    """Lowest natural frequency [Hz] of line 1 closed at the chamber and held at ``p`` at the valve port:
    the reference's right-hand side linearised over the line's other states and the chamber pressure."""
    act = HwActuator(CLOSED_END, line_1=line, **({} if fluid is None else {"fluid": fluid}))
    model = ReferenceModel(act, h.Step())
    y = [0.0] * len(model.names)
    y[model.ix["x"]] = -0.05
    y[model.ix["p1"]] = y[model.ix["p2"]] = p
    for j in range(line.segments):
        y[model.ix[f"line_1_p{j}"]] = p
    names = [f"line_1_p{j}" for j in range(1, line.segments)] + [f"line_1_q{j}" for j in range(line.segments)]
    ev = np.linalg.eigvals(jacobian(model, y, names + ["p1"]))
    osc = ev[np.abs(ev.imag) > 1.0]
    # each segment has the same R/L, so every mode is s^2 + (R/L) s + w^2: |s| is its undamped frequency
    return float(np.min(np.abs(osc))) / (2 * math.pi)


def test_long_closed_line_quarter_wave_resonance_and_its_convergence() -> None:
    length = 2.0
    c = math.sqrt(1.2e9 / 870.0)
    f_exact = c / (4 * length)
    errors = {}
    for n in (4, 8, 16, 32):
        f = _lowest_line_mode(Line(length=length, inner_diameter=6e-3, segments=n))
        k = math.pi / (4 * n)  # the lumped chain (held end, half a segment at the closed end): f_exact sin(k)/k
        assert f == pytest.approx(f_exact * math.sin(k) / k, rel=1e-6)
        errors[n] = f / f_exact - 1.0
    # the lumped line is low by 0.103/N^2: 0.64 % at N = 4, 0.04 % at 16
    assert abs(errors[4]) < 7e-3 and abs(errors[8]) < 2e-3 and abs(errors[16]) < 5e-4 and abs(errors[32]) < 1.2e-4
    assert all(e < 0.0 for e in errors.values())
    for n in (4, 8, 16):  # second order in the segment length
        assert 3.5 < errors[n] / errors[2 * n] < 4.5


def test_line_closed_at_both_ends_half_wave() -> None:
    """Valves shut (no leakage) and the chamber closed: the line's lowest mode is the half wave c/(2 L), which
    needs half a segment's capacitance at each end."""
    shut = CLOSED_END.replace(valves=h.Valves(leakage_area=0.0), spool=h.Spool(
        lap_supply_1=1e-5, lap_return_1=1e-5, lap_supply_2=1e-5, lap_return_2=1e-5))
    length, n, p = 2.0, 16, 10e6
    act = HwActuator(shut, line_1=Line(length=length, segments=n))
    model = ReferenceModel(act, h.Step())
    y = [0.0] * len(model.names)
    y[model.ix["x"]] = -0.05
    y[model.ix["p1"]] = y[model.ix["p2"]] = p
    for j in range(n):
        y[model.ix[f"line_1_p{j}"]] = p
    names = [f"line_1_p{j}" for j in range(n)] + [f"line_1_q{j}" for j in range(n)] + ["p1"]
    ev = np.linalg.eigvals(jacobian(model, y, names))
    f = float(np.min(np.abs(ev[np.abs(ev.imag) > 1.0]))) / (2 * math.pi)
    f_exact = math.sqrt(1.2e9 / 870.0) / (2 * length)
    k = math.pi / (2 * n)  # the lumped chain's own lowest mode is f_exact sin(k)/k
    assert f == pytest.approx(f_exact * math.sin(k) / k, rel=1e-6)


def test_line_wave_speed_with_entrained_air_and_a_compliant_wall() -> None:
    """c^2 = beta_l / rho, 1/beta_l = 1/beta_e + 1/E_wall, beta_e of oil with free air: the mixture's
    compliance is the volume-weighted sum of the liquid's (1/beta) and the air's (1/(n p)), the air's
    volume shrinking from x/(1-x) of the liquid's at ambient as (pa/p)^(1/n)."""
    x_air, n_air, p, beta, wall = 0.01, 1.4, 4e6, 1.2e9, 2e9
    fluid = Extended(h.Fluid(), air_fraction=x_air, air_polytropic_exponent=n_air)
    v_air = x_air / (1 - x_air) * (PA / p) ** (1 / n_air)  # per unit liquid volume
    compliance = (1.0 / beta + v_air / (n_air * p)) / (1.0 + v_air)
    beta_l = 1.0 / (compliance + 1.0 / wall)
    assert beta_l < 0.7 * beta  # the air and the wall matter
    f = _lowest_line_mode(Line(length=2.0, segments=32, wall_bulk_modulus=wall), fluid=fluid, p=p)
    assert f == pytest.approx(math.sqrt(beta_l / 870.0) / 8.0, rel=3e-4)


def test_short_line_reduces_to_no_line() -> None:
    """As a hose shrinks, the step response converges to that without one (the change ~ its volume)."""
    exp = h.Step(duration=0.08, sample_time=1e-3)
    base = simulate_reference(h.Actuator(), exp, rtol=1e-9).metrics()
    change = {}
    for length in (0.04, 0.01):
        m = simulate_reference(HwActuator(h.Actuator(), line_1=Line(length=length, segments=1),
                                          line_2=Line(length=length, segments=1)), exp, rtol=1e-9).metrics()
        change[length] = max(abs(m[k] / base[k] - 1.0) for k in ("rise_time", "peak_pressure_1", "energy_supply"))
    assert change[0.01] < 5e-4
    assert 3.5 < change[0.04] / change[0.01] < 4.5


# ------------------------------------------------------------------------------ valve imperfections

#: the piston held by a 1e12 N/m load spring (it moves < 0.01 um), so the valve command follows kp x_d alone
HELD = h.Actuator(load=h.Load(stiffness=1e12), servovalve=h.Servovalve(time_constant=1e-5))


def _triangle(amplitude: float, period: float, cycles: int = 2) -> h.CommandSeries:
    k = 4 * cycles
    t = tuple(period / 4 * i for i in range(k + 1))
    x = tuple(amplitude * (0.0, 1.0, 0.0, -1.0)[i % 4] for i in range(k + 1))
    return h.CommandSeries(time=t, position=x, interpolation="linear", duration=t[-1], sample_time=2e-4)


def _crossings(u: np.ndarray, y: np.ndarray, level: float, rising: bool) -> list[float]:
    """Values of ``u`` where ``y`` crosses ``level`` upwards (or downwards), interpolated."""
    out = []
    for i in range(len(y) - 1):
        a, b = y[i] - level, y[i + 1] - level
        if (a < 0.0 <= b) if rising else (a > 0.0 >= b):
            out.append(float(u[i] + (u[i + 1] - u[i]) * a / (a - b)))
    return out


def test_hysteresis_width_seen_in_a_slow_triangle() -> None:
    """A play operator of width w = h x_smax between the spool's servo position and its effective
    position: going up the spool opens w/2 late, going down w/2 early, so the loop is w wide; and the
    effective position never reverses on a ramp (no chattering)."""
    hyst, xs = 0.08, HELD.spool.max_stroke
    act = HwActuator(HELD, servovalve=Extended(HELD.servovalve, hysteresis=hyst))
    # u = kp x_d: +-0.5 of full command (Radau: LSODA crawls on the 1e12 N/m load spring's stiff mode)
    run = simulate_reference(act, _triangle(0.5 / 200.0, 0.4), rtol=1e-8, method="Radau")
    u, y = run["valve_s1"], run["valve_play_s1"]
    up, down = _crossings(u, y, 0.0, True), _crossings(u, y, 0.0, False)
    assert len(up) >= 1 and len(down) >= 2  # (the first rise starts from the centred rest, on zero)
    w = hyst * xs
    for a in up:
        assert a == pytest.approx(w / 2, rel=2e-3)
    for b in down:
        assert b == pytest.approx(-w / 2, rel=2e-3)
    def reversals(z: np.ndarray) -> int:
        d = np.diff(z)
        sign = np.sign(d[np.abs(d) > 1e-9 * xs])
        return int(np.count_nonzero(sign[1:] != sign[:-1]))

    assert reversals(u) == 4 and reversals(y) == 4  # y turns only where the command turns (twice a cycle)
    # the switch from holding to following is complete within eps = w/100 of the play's edge
    model = ReferenceModel(act, h.Step())
    j = model.ix["valve_play_s1"]
    for gap, share in ((w / 2, 1.0), (w / 2 - w / 200, 0.5), (w / 2 - w / 100, 0.0)):
        yy = [0.0] * len(model.names)
        yy[2] = yy[3] = 8e6
        yy[j] = -gap  # the servo position (0) is gap above the effective position, and rising
        dy = model.evaluate(0.0, yy, 0, False, (1e-3, 0.0))[0]
        assert dy[j] == pytest.approx(share * dy[8], rel=1e-9, abs=1e-12 * abs(dy[8])), gap
    assert np.max(np.abs(u - y)) < w / 2 * (1 + 1e-3)


def test_dead_band_seen_in_a_slow_triangle() -> None:
    """Commands inside |u| <= d/2 leave the spool at null; outside it opens as (|u| - d/2)/(1 - d/2). The
    band's edges, found by extrapolating the opening's crossings of two levels to zero, are at +-d/2."""
    band = 0.1
    act = HwActuator(HELD, servovalve=Extended(HELD.servovalve, dead_band=band))
    run = simulate_reference(act, _triangle(0.5 / 200.0, 0.4), rtol=1e-8, method="Radau")
    u, xs = run["valve_command"], HELD.spool.max_stroke
    s = run["valve_s1"] / xs
    lo, hi = 0.02, 0.1  # opening levels: u = d/2 + level (1 - d/2) on the way out of the band
    for sign in (1.0, -1.0):  # leaving the band upwards, then downwards
        a, b = _crossings(u, sign * s, lo, True), _crossings(u, sign * s, hi, True)
        assert len(a) == len(b) >= 1
        for ua, ub in zip(a, b):
            assert ua - (ub - ua) * lo / (hi - lo) == pytest.approx(sign * band / 2, abs=2e-3 * band)
            assert (hi - lo) / (ub - ua) == pytest.approx(sign / (1 - band / 2), rel=1e-4)  # full command opens fully
    inside = np.abs(u) < band / 2 * 0.9
    assert np.max(np.abs(s[inside])) < 1e-3


def test_flow_saturation_clips_every_valve() -> None:
    q_max = 1e-4
    act = HwActuator(h.Actuator(), valves=Extended(h.Valves(), max_flow=q_max))
    model = ReferenceModel(act, h.Step())
    y = [0.0] * len(model.names)
    y[2], y[3] = 2e6, 14e6
    y[8] = act.spool.max_stroke  # fully open towards chamber 1: supply -> 1 and 2 -> return at 14 MPa drops
    _, out = model.evaluate(0.0, y, 0, False, (0.0, 0.0))
    unclipped = 0.67 * (act.spool.area_gradient * (act.spool.max_stroke + 2e-6) + 1e-11) * math.sqrt(2 * 14e6 / 870)
    assert unclipped > 2 * q_max
    assert out["flow_s1"] == pytest.approx(q_max) and out["flow_r2"] == pytest.approx(q_max)
    assert abs(out["flow_r1"]) < q_max and abs(out["flow_s2"]) < q_max


# ------------------------------------------------------------------------------ rest states and the sample


def test_rest_state_of_every_component() -> None:
    """At rest a line that carries no flow sits at its chamber's pressure; one feeding a chamber whose
    relief is open at rest carries the relief's flow with the laminar drop N R_s q (Hagen-Poiseuille,
    R_s = 128 mu l_s / (pi d^4)); a valve's play is centred on it, a thermal gas is at wall temperature;
    and the rest state is a root of the full right-hand side."""
    base = h.Actuator(piston=h.Piston(external_force=400.0))
    line_2 = Line(length=1.0, inner_diameter=4e-3, segments=2, wall_bulk_modulus=1e9)
    act = HwActuator(base, servovalve=Extended(base.servovalve, hysteresis=0.05),
                     accumulator_1=GasAccumulator(precharge_pressure=5e6, gas_volume=1e-5, thermal_time_constant=0.1),
                     line_1=Line(segments=3), line_2=line_2,
                     relief_2=ReliefValve(cracking_pressure=7.0e6, rated_flow=1e-4), tank=Tank(),
                     pump=Pump(), supply_relief=ReliefValve(cracking_pressure=15e6))
    model, y = rest(act)
    for j in range(3):
        assert y[f"line_1_p{j}"] == pytest.approx(y["p1"], rel=1e-9)
        assert abs(y[f"line_1_q{j}"]) < 1e-12
    _, out = model.evaluate(-1.0, [y[n] for n in model.names], 0, False, model.inputs.initial())
    q = out["flow_relief_2"]
    assert y["p2"] > 7.0e6 and q > 1e-7  # relief 2 open at rest, fed through line 2
    r_s = 128 * 870.0 * 32e-6 * 0.5 / (math.pi * 4e-3**4)
    for j in range(2):
        assert y[f"line_2_q{j}"] == pytest.approx(q, rel=1e-7)
    assert y["line_2_p0"] - y["p2"] == pytest.approx(2 * r_s * q, rel=1e-6)
    assert out["pressure_port_2"] == y["line_2_p0"] and out["flow_line_2"] == y["line_2_q1"]
    assert y["valve_play_s1"] == pytest.approx(y["valve_s1"], rel=1e-9)
    assert y["theta_accumulator_1"] == pytest.approx(1.0, rel=1e-12)
    assert y["p_pump"] > 15e6 and y["relief_supply"] > 0.0
    dy, _ = model.evaluate(-1.0, [y[n] for n in model.names], 0, False, model.inputs.initial())
    sc = model.scales()
    for n in model.active:
        if n not in model.quadratures and n != "integral_error":
            assert abs(dy[model.ix[n]]) * 1e-3 / sc[n] < 1e-9, n


@pytest.mark.parametrize("label, act, exp", [pytest.param(*c, id=c[0]) for c in cases(PARTS)])
def test_hardware_sample_runs_from_its_rest_state(label: str, act: Any, exp: Any) -> None:
    """Every mixed configuration of bench/reference_hardware_sample.py has a rest state, stays there until
    its experiment starts (the rest state is a root) and then moves."""
    model, _ = rest(act, exp)
    t0 = exp.start_time
    end = t0 + (exp.pulse_duration if isinstance(exp, h.Disturbance) else 0.01)
    run = simulate_reference(act, dataclasses.replace(exp, duration=end, sample_time=5e-4), rtol=1e-7)
    assert set(run.names) == set(model.names) | set(model.output_names)
    quiet = run.t <= t0
    for n in ("x", "p1", "p2"):
        assert np.ptp(run[n][quiet]) <= 1e-6 * model.scales()[n], n
    assert np.all(np.isfinite(run["p1"])) and np.ptp(run["x"]) > 1e-5  # the experiment moves it
    m = run.metrics()
    assert m["peak_pressure_1"] >= float(np.max(run["p1"])) and math.isfinite(m["energy_supply"])
    for i in (1, 2):
        if getattr(act, f"accumulator_{i}") is not None:
            assert math.isfinite(m[f"accumulator_travel_{i}"])


# ------------------------------------------------------------------------------ wiring of the nodes


def _orifice(area: float, dp: float) -> float:
    """The documented regularised orifice with the default valves (Cd 0.67, p_lam 1e4 Pa, rho 870)."""
    return 0.67 * area * math.sqrt(2 / 870.0) * dp / (dp * dp + 1e8) ** 0.25


def test_pump_feeding_one_side_and_the_tank_line_wiring() -> None:
    """With a pump feeding side 1 only and a tank line: the side-1 supply valve draws from p_supply, the
    side-2 one from its nominal supply pressure; both return valves and the reliefs drain into p_return;
    the supply node loses only side 1's supply flow; energy_supply counts each valve's own supply node,
    energy_pump the displacement's work (p_pump - pa) flow."""
    act = HwActuator(h.Actuator(controller=h.IndependentAreaController()), pump=Pump(feeds="1"), tank=Tank(),
                     relief_1=ReliefValve(cracking_pressure=9e6), supply_relief=ReliefValve(cracking_pressure=15e6))
    model = ReferenceModel(act, h.Step())
    ix = model.ix
    y = [0.0] * len(model.names)
    p1, p2, p_pump, p_s, p_r = 9.5e6, 7e6, 15.5e6, 15e6, 0.4e6
    for n, v in (("p1", p1), ("p2", p2), ("p_pump", p_pump), ("p_supply", p_s), ("p_return", p_r),
                 ("relief_1", 0.3), ("relief_supply", 0.2)):
        y[ix[n]] = v
    a = (2e-6, 1e-6, 1.5e-6, 0.5e-6)  # openings of s1, r1, s2, r2
    for i, v in enumerate(a):
        y[ix["valve_s1"] + i] = v
    dy, out = model.evaluate(0.0, y, 0, False, (0.0, 0.0))
    leak = act.valves.leakage_area
    q_s1, q_r1 = _orifice(a[0] + leak, p_s - p1), _orifice(a[1] + leak, p1 - p_r)
    q_s2, q_r2 = _orifice(a[2] + leak, 16e6 - p2), _orifice(a[3] + leak, p2 - p_r)
    for n, q in (("flow_s1", q_s1), ("flow_r1", q_r1), ("flow_s2", q_s2), ("flow_r2", q_r2)):
        assert out[n] == pytest.approx(q, rel=1e-12), n
    q_rel, q_srel = out["flow_relief_1"], out["flow_relief_supply"]
    assert q_rel > 0.0 and q_srel > 0.0
    c_s = Pump().supply_volume / 1.2e9
    q_line = (p_pump - p_s) / Pump().line_resistance
    assert dy[ix["p_supply"]] == pytest.approx((q_line - q_s1) / c_s, rel=1e-9)
    c_r = Tank().line_volume / 1.2e9
    assert dy[ix["p_return"]] == pytest.approx((q_r1 + q_r2 + q_rel + q_srel - (p_r - PA) / 1e9) / c_r, rel=1e-9)
    q_pump = 2e-4 - 6.25e-13 * (p_pump - PA)
    assert out["flow_pump"] == pytest.approx(q_pump, rel=1e-12)
    assert dy[ix["p_pump"]] == pytest.approx((q_pump - q_srel - q_line) / (Pump().pump_volume / 1.2e9), rel=1e-9)
    assert dy[ix["energy_supply"]] == pytest.approx((p_s - PA) * q_s1 + (16e6 - PA) * q_s2, rel=1e-12)
    assert dy[ix["energy_pump"]] == pytest.approx((p_pump - PA) * 2e-4, rel=1e-12)
    assert dy[ix["energy_relief_supply"]] == pytest.approx((p_pump - p_r) * q_srel, rel=1e-12)
    assert dy[ix["energy_throttle_s1"]] == pytest.approx((p_s - p1) * q_s1, rel=1e-12)


def test_play_width_of_each_independent_valve() -> None:
    """Under independent control each valve's play is h times that valve's maximum area."""
    hyst = 0.1
    base = h.Actuator(controller=h.IndependentAreaController(),
                      independent_valves=h.IndependentValves(max_area_supply_1=3e-6, max_area_return_2=1.5e-6))
    act = HwActuator(base, servovalve=Extended(base.servovalve, hysteresis=hyst))
    model = ReferenceModel(act, h.Step())
    amax = (3e-6, *base.spool.max_areas()[1:3], 1.5e-6)
    for i, ch in enumerate(("s1", "r1", "s2", "r2")):
        w, j = hyst * amax[i], model.ix[f"valve_play_{ch}"]
        for gap, share in ((w / 2, 1.0), (w / 2 - w / 100, 0.0)):
            y = [0.0] * len(model.names)
            y[2] = y[3] = 8e6
            y[model.ix[f"valve_{ch}"]] = 1e-6
            y[j] = 1e-6 - gap  # the valve gap above its effective opening; its command (0) pulls it down
            dy = model.evaluate(0.0, y, 0, False, (0.0, 0.0))[0]
            rate = dy[model.ix[f"valve_{ch}"]]
            assert rate < 0.0
            # moving down, the play engages when the valve is w/2 below y; here it is above: y holds
            assert dy[j] == 0.0
            y[j] = 1e-6 + gap
            dy = model.evaluate(0.0, y, 0, False, (0.0, 0.0))[0]
            assert dy[j] == pytest.approx(share * rate, rel=1e-9, abs=1e-12 * abs(rate)), (ch, gap)


def test_pump_too_small_for_the_leakage_is_refused() -> None:
    """A 0.18 L/min pump cannot keep up with what the underlapped spool passes at rest and still hold the
    load 10 mm out against its spring: the only rest has the valve saturated, which is refused."""
    from reference import ReferenceSteadyStateError

    act = HwActuator(h.Actuator(piston=h.Piston(initial_position=0.01)), pump=Pump(flow=3e-6),
                     supply_relief=ReliefValve(cracking_pressure=16e6))
    with pytest.raises(ReferenceSteadyStateError, match="cannot hold its initial command"):
        rest(act)
    _, y = rest(HwActuator(h.Actuator(piston=h.Piston(initial_position=0.01)), pump=Pump(flow=2e-4),
                           supply_relief=ReliefValve(cracking_pressure=16e6)))
    assert y["x"] == pytest.approx(0.01, abs=1e-5)  # a pump of the valve's size holds it


def test_gas_accumulator_small_motions_equal_its_equivalent_spring() -> None:
    """A small disturbance gives the same force history with the gas accumulator as with its equivalent
    spring (to second order in the motion); a large one does not (the gas law stiffens)."""
    acc = GasAccumulator(precharge_pressure=4e6, gas_volume=2e-5, polytropic_exponent=1.4)
    base = h.Actuator(accumulator_2=None)
    _, y = rest(HwActuator(base, accumulator_1=acc))
    p, vf = y["p1"], y["xa1"]
    k_h = 1.4 * p / (acc.gas_volume * (acc.precharge_pressure / p) ** (1 / 1.4))
    area = 1e-4
    spring = h.Accumulator(area=area, stiffness=area**2 * k_h, mass=area**2 * acc.inlet_inertance,
                           damping=area**2 * acc.inlet_resistance, preload=(p - PA) * area - area * k_h * vf,
                           travel_min=None, travel_max=None)
    diff = {}
    for v in (0.002, 0.1):
        exp = h.Disturbance(peak_velocity=v, duration=0.08, sample_time=2e-4)
        f_gas = simulate_reference(HwActuator(base, accumulator_1=acc), exp, rtol=1e-9)["force_actuator"]
        f_spr = simulate_reference(base.replace(accumulator_1=spring), exp, rtol=1e-9)["force_actuator"]
        diff[v] = float(np.max(np.abs(f_gas - f_spr)) / np.max(np.abs(f_spr - f_spr[0])))
    assert diff[0.002] < 2e-3
    assert diff[0.1] > 10 * diff[0.002]


@pytest.mark.parametrize("p", [0.5e6, 4e6, 16e6])
def test_chamber_compliance_with_entrained_air(p: float) -> None:
    """A sealed chamber compressed by the piston: dp/dt = A v / C with C = V / beta_e(p), beta_e the
    liquid-plus-free-air modulus (compliances added by volume)."""
    x_air, n_air, beta = 0.02, 1.2, 1.2e9
    act = HwActuator(SEALED, fluid=Extended(h.Fluid(), air_fraction=x_air, air_polytropic_exponent=n_air))
    model = ReferenceModel(act, h.Step())
    y = [0.0] * len(model.names)
    y[model.ix["p1"]], y[model.ix["p2"]], y[model.ix["v"]] = p, p, -0.01
    dy, _ = model.evaluate(0.0, y, 0, False, (0.0, 0.0))
    v_air = x_air / (1 - x_air) * (PA / p) ** (1 / n_air)
    beta_e = (1.0 + v_air) / (1.0 / beta + v_air / (n_air * p))
    volume = SEALED.chamber_1.dead_volume + SEALED.piston.area_1 * SEALED.piston.stroke / 2
    leak = sum(_orifice(1e-14, d) for d in (16e6 - p, -(p - 0.3e6)))  # the shut valves' leakage paths
    assert dy[model.ix["p1"]] == pytest.approx((SEALED.piston.area_1 * 0.01 + leak) * beta_e / volume, rel=1e-9)
    assert beta_e < (0.5 if p < 1e6 else 0.99) * beta  # the air matters, most at low pressure
