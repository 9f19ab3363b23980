"""The compiled model of the gas accumulator, entrained air and relief valves against closed forms.

Each check goes through hydroact's own compiled model (the rest-state search, the analytic
Jacobian, :func:`hydroact.simulate`); the expected values come from tests/hw_closed_forms.py or
from formulas written here, never from hydroact.physics / hydroact.model. Also: the analytic
Jacobian of configurations that use every new part against finite differences, rest states that
exist or are refused with the reason, and the command line's refusal of bad hardware.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.equilibrium import rest_eigenvalues
from hydroact.model.jacobian import actuator_jacobian
from hydroact.model.rhs import rhs

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tests' helpers, under --import-mode=importlib
from hw_closed_forms import gas_fluid_volume, merritt_modulus, relief_static_flow
from test_jacobian import check_jacobian

PA = 101325.0
G = h.GasAccumulator
#: a short experiment whose first sample is the rest state (the step comes after the last sample)
AT_REST = h.Step(amplitude=1e-3, start_time=2e-3, duration=3e-3, sample_time=1e-3)


def rest_jacobian(act: h.Actuator) -> tuple[np.ndarray, np.ndarray, object]:
    """(rest state, analytic Jacobian there, assembled model)."""
    asm = assemble(act, AT_REST)
    y = asm.y0.copy()
    jac = np.zeros((y.size, y.size))
    actuator_jacobian(-1.0, y, asm.params, asm.table, -1.0, jac, np.zeros(64), np.empty(y.size))
    return y, jac, asm


def rest_differences(act: h.Actuator, step: dict[int, float]) -> tuple[np.ndarray, np.ndarray]:
    """(rest state, central differences of the RHS at rest by the states ``step`` names, one column each):
    the right-hand side itself, independently of the analytic Jacobian."""
    asm = assemble(act, AT_REST)
    y = asm.y0.copy()
    cols = np.zeros((y.size, y.size))
    fp, fm = np.empty(y.size), np.empty(y.size)
    for j, dj in step.items():
        yp, ym = y.copy(), y.copy()
        yp[j] += dj
        ym[j] -= dj
        rhs(-1.0, yp, asm.params, asm.table, -1.0, fp)
        rhs(-1.0, ym, asm.params, asm.table, -1.0, fm)
        cols[:, j] = (fp - fm) / (2 * dj)
    return y, cols


def rest_eigs(act: h.Actuator) -> np.ndarray:
    asm = assemble(act, AT_REST)
    return rest_eigenvalues(asm.params, asm.table, asm.y0, asm.implicit)


def matched(ref: np.ndarray, other: np.ndarray) -> float:
    """Largest distance of an eigenvalue of ``ref`` to its nearest in ``other``, relative to its size."""
    return max(np.min(np.abs(other - lam)) / max(abs(lam), 1.0) for lam in ref)


# --------------------------------------------------------------------------- 1. the analytic Jacobian
RELIEFS = {"relief_1": h.ReliefValve(cracking_pressure=9.0e6, hysteresis=3e5),
           "relief_2": h.ReliefValve(cracking_pressure=9.5e6, hysteresis=2e5)}
#: wider underlap: no return edge closes in the small step (a closed edge's tiny flow into the tank node is
#: a difference of large flows there, below the differences' roundoff)
WIDE = h.Spool(lap_supply_1=-2e-5, lap_return_1=-2e-5, lap_supply_2=-2e-5, lap_return_2=-2e-5)
PUMPED = {"spool": WIDE, "pump": h.Pump(flow=2.5e-4),
          "supply_relief": h.ReliefValve(cracking_pressure=16e6, rated_flow=4e-4),
          "supply_accumulator": G(precharge_pressure=8e6, gas_volume=3e-4), "tank": h.Tank()}
IMPERFECT = {"servovalve": h.Servovalve(dead_band=0.05, hysteresis=0.04), "valves": h.Valves(max_flow=1e-4)}
JACOBIAN_CASES = {
    # name: (actuator, experiment, {output or state: smallest peak |value| the run must reach})
    "lines: rigid 1 segment, walled 4 segments": (
        h.Actuator(line_1=h.Line(segments=1), line_2=h.Line(segments=4, wall_bulk_modulus=5e8)), h.Step(),
        {"flow_line_1": 1e-4, "flow_line_2": 1e-4}),
    "gas accumulators: polytropic and thermal": (
        h.Actuator(accumulator_1=G(), accumulator_2=G(thermal_time_constant=0.05)), h.Step(),
        {"va1": 1e-5, "va2": 1e-5}),
    "chamber reliefs with hysteresis, relief 2 pushed open": (
        h.Actuator(**RELIEFS), h.Disturbance(), {"relief_2": 0.1, "flow_relief_2": 1e-5}),
    "chamber reliefs with hysteresis, relief 1 pushed open": (
        h.Actuator(**RELIEFS), h.Disturbance(peak_velocity=-0.1), {"relief_1": 0.1, "flow_relief_1": 1e-5}),
    "pump, supply relief, supply gas accumulator, tank": (
        h.Actuator(**PUMPED), h.Step(amplitude=5e-4), {"flow_relief_supply": 1e-4, "flow_supply_accumulator": 1e-6}),
    "entrained air": (h.Actuator(fluid=h.Fluid(air_fraction=0.01)), h.Step(), {"flow_s1": 1e-4}),
    "play, dead band, flow saturation: fixed area": (
        h.Actuator(**IMPERFECT), h.Step(), {"valve_play_s1": 1e-4}),
    "play, dead band, flow saturation: independent control, 2nd-order valve": (
        h.Actuator(controller=h.IndependentAreaController(),
                   servovalve=h.Servovalve(order=2, dead_band=0.05, hysteresis=0.04), valves=h.Valves(max_flow=1e-4)),
        h.Step(), {"valve_play_s1": 1e-6, "valve_play_r2": 1e-6}),
}


@pytest.mark.parametrize("name", list(JACOBIAN_CASES))
def test_hardware_jacobian_matches_differences(name: str) -> None:
    act, exp, active = JACOBIAN_CASES[name]
    check_jacobian(act, exp)
    # and not vacuously: the parts are used in the run the Jacobian is checked along
    res = h.simulate(act, exp)
    for key, least in active.items():
        assert np.max(np.abs(res[key])) > least, (key, np.max(np.abs(res[key])))
    if "max_flow" in name or "saturation" in name:
        assert np.max(np.abs(res["flow_s1"])) == pytest.approx(1e-4, rel=1e-12, abs=0.0)  # the saturation is reached


# --------------------------------------------------------------------------- 2. the gas accumulator
@pytest.mark.parametrize(("n", "thermal"), [(1.0, False), (1.2, False), (1.4, False), (1.4, True)])
def test_gas_accumulator_rest_volume_is_on_the_charge_curve(n: float, thermal: bool) -> None:
    """At rest p_gas = p_chamber: Vf = V0 (1 - (p0/p)^(1/n)), isothermal (n = 1) for the thermal model."""
    p0, v0 = 3.0e6, 1.0e-4
    acc = G(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=n,
            thermal_time_constant=0.1 if thermal else None)
    seen = []
    for force in (-2500.0, 0.0, 2500.0):  # chamber 1 and 2 rest pressures from ~5 to ~11 MPa
        act = h.Actuator(accumulator_1=acc, accumulator_2=acc).with_values(**{"piston.external_force": force})
        y = assemble(act, AT_REST).y0
        for p, vf in ((y[L.P1], y[L.XA1]), (y[L.P2], y[L.XA2])):
            assert p > 1.2 * p0
            assert vf == pytest.approx(gas_fluid_volume(p, p0, v0, 1.0 if thermal else n), rel=1e-9, abs=0.0)
            seen.append(p)
    assert max(seen) - min(seen) > 4e6


def test_gas_accumulator_below_its_precharge_rests_on_its_seat() -> None:
    """Precharge above the chamber's rest pressure: the poppet is shut, Vf is the seat's small deflection
    p - p_gas(Vf) + k_s (0 - Vf) = 0 with k_s = 1000 n p0 / V0, solved here."""
    p0, v0, n = 12.0e6, 7.5e-5, 1.4
    act = h.Actuator(accumulator_1=G(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=n))
    y = assemble(act, AT_REST).y0
    p = y[L.P1]
    assert p < p0 - 2e6
    ks = 1000.0 * n * p0 / v0
    # Newton on the seat balance (gas law with Vf < 0 and the seat's spring)
    vf = (p - p0) / ks
    for _ in range(30):
        f = p - p0 * (v0 / (v0 - vf)) ** n - ks * vf
        df = -n * p0 * v0 ** n / (v0 - vf) ** (n + 1) - ks
        vf -= f / df
    assert y[L.XA1] < 0.0 and y[L.VA1] == 0.0
    assert y[L.XA1] == pytest.approx(vf, rel=1e-6, abs=0.0)
    assert abs(y[L.XA1]) < 1e-3 * v0  # no fluid to speak of has left the chamber


def test_gas_accumulator_stiffness_and_equivalent_spring() -> None:
    """k_h = n p / Vg(p) from the model's Jacobian; the spring accumulator of A^2 k_h, A^2 L, A^2 R linearises
    to the same eigenvalues; a 0.1 mm step is the same with either."""
    acc = G(precharge_pressure=4.0e6, gas_volume=7.5e-5, polytropic_exponent=1.3)
    gas = h.Actuator(accumulator_1=acc, accumulator_2=acc).with_values(**{"piston.external_force": 1500.0})
    y, jac, _ = rest_jacobian(gas)
    _, dif = rest_differences(gas, {L.XA1: 1e-11, L.XA2: 1e-11})
    for ix, iq, ip in ((L.XA1, L.VA1, L.P1), (L.XA2, L.VA2, L.P2)):
        p = y[ip]
        vg = 7.5e-5 * (4.0e6 / p) ** (1.0 / 1.3)
        for d in (jac, dif):  # L dq/dt = p - p_g(Vf) - R q: the analytic Jacobian and the RHS's differences
            k_model = -acc.inlet_inertance * d[iq, ix]
            assert k_model == pytest.approx(1.3 * p / vg, rel=1e-6, abs=0.0)  # (the issue asks 0.5 %)
    area = 1.0e-4
    spring = gas.replace(accumulator_1=acc.equivalent_spring(area, y[L.P1], PA),
                         accumulator_2=acc.equivalent_spring(area, y[L.P2], PA))
    ys = assemble(spring, AT_REST).y0
    assert area * ys[L.XA1] == pytest.approx(y[L.XA1], rel=1e-6, abs=0.0)  # the same fluid volume at rest
    e_gas, e_spring = rest_eigs(gas), rest_eigs(spring)
    assert e_gas.size == e_spring.size
    assert max(matched(e_gas, e_spring), matched(e_spring, e_gas)) < 1e-6
    osc = e_gas[np.abs(e_gas.imag) > 10.0]
    assert osc.size >= 2  # the hydraulic mode is among them
    # small steps: the same motion; what differs is the gas law's curvature, (n+1)/(2n) dp/p of the pressure
    # swing (a second-order term: it halves with the step)
    rel = []
    for amp in (5e-5, 1e-4):
        step = h.Step(amplitude=amp, duration=0.1)
        r_gas, r_spring = h.simulate(gas, step), h.simulate(spring, step)
        assert np.max(np.abs(r_gas["x"] - r_spring["x"])) < 0.005 * amp
        rel.append(np.max(np.abs(r_gas["p1"] - r_spring["p1"])) / np.ptp(r_gas["p1"]))
    assert rel[1] < 0.01 and 1.5 < rel[1] / rel[0] < 2.2, rel


@pytest.mark.parametrize("slow", [True, False])
def test_thermal_gas_accumulator_is_isothermal_slow_and_adiabatic_fast(slow: bool) -> None:
    """Thermal model: with a thermal time constant far below the hydraulic mode's period the linearised
    actuator equals one with isothermal gas (n = 1, same precharge); far above, one with adiabatic gas
    (n = gamma, precharge p (p0/p)^gamma so that it holds the same fluid at the rest pressure p)."""
    p0, v0, gamma = 4.0e6, 7.5e-5, 1.4
    tau = 1e-5 if slow else 1e4
    thermal = G(precharge_pressure=p0, gas_volume=v0, thermal_time_constant=tau, heat_capacity_ratio=gamma)
    act = h.Actuator(accumulator_1=thermal, accumulator_2=thermal)
    p = assemble(act, AT_REST).y0[L.P1]
    if slow:
        ref = G(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=1.0)
    else:
        ref = G(precharge_pressure=p * (p0 / p) ** gamma, gas_volume=v0, polytropic_exponent=gamma)
    ref_act = h.Actuator(accumulator_1=ref, accumulator_2=ref)
    assert assemble(ref_act, AT_REST).y0[L.XA1] == pytest.approx(assemble(act, AT_REST).y0[L.XA1], rel=1e-8, abs=0.0)
    e_ref, e_th = rest_eigs(ref_act), rest_eigs(act)
    assert e_th.size == e_ref.size + 2  # the two gas temperatures
    assert matched(e_ref, e_th) < 2e-3
    # and the two limits differ by far more than that (the test tells them apart)
    other = G(precharge_pressure=p0, gas_volume=v0, polytropic_exponent=1.0) if not slow else \
        G(precharge_pressure=p * (p0 / p) ** gamma, gas_volume=v0, polytropic_exponent=gamma)
    assert matched(e_ref, rest_eigs(h.Actuator(accumulator_1=other, accumulator_2=other))) > 2e-2


# --------------------------------------------------------------------------- 7. entrained air
@pytest.mark.parametrize(("x", "n"), [(0.0, 1.4), (0.005, 1.4), (0.02, 1.0), (0.02, 1.4)])
def test_chamber_capacitance_with_air_is_merritts(x: float, n: float) -> None:
    """C = V / beta_e(p) at rest, from dp/dt by piston velocity (-A / C): the analytic Jacobian's and the RHS's."""
    act = h.Actuator(fluid=h.Fluid(air_fraction=x, air_polytropic_exponent=n)).with_values(
        **{"piston.external_force": 3000.0})  # chamber 2 high, chamber 1 near 3 MPa
    y, jac, _ = rest_jacobian(act)
    _, dif = rest_differences(act, {L.V: 1e-3})  # dp/dt is linear in v: exact differences
    pi, acc = act.piston, act.accumulator_1
    volumes = (act.chamber_1.dead_volume + pi.area_1 * (pi.stroke / 2 + y[L.X]) + acc.area * y[L.XA1],
               act.chamber_2.dead_volume + pi.area_2 * (pi.stroke / 2 - y[L.X]) + acc.area * y[L.XA2])
    for ip, vol, area, sign in ((L.P1, volumes[0], pi.area_1, -1.0), (L.P2, volumes[1], pi.area_2, 1.0)):
        beta = act.fluid.bulk_modulus if x == 0.0 else merritt_modulus(y[ip], 1.2e9, x, n, PA)
        assert sign * area / jac[ip, L.V] == pytest.approx(vol / beta, rel=1e-9, abs=0.0)
        assert sign * area / dif[ip, L.V] == pytest.approx(vol / beta, rel=1e-9, abs=0.0)
    if x == 0.02 and n == 1.4:  # the air matters here: 17 % softer at 5.1 MPa
        assert merritt_modulus(y[L.P1], 1.2e9, x, n, PA) < 1.0e9


# --------------------------------------------------------------------------- 8. rest states
def test_rest_state_with_a_chamber_relief_open() -> None:
    """Relief below the chamber's rest pressure: at rest it bleeds its static flow, which the valves make up."""
    pc, rated = 7.5e6, 2.0e-5
    act = h.Actuator(relief_1=h.ReliefValve(cracking_pressure=pc, rated_flow=rated))
    res = h.simulate(act, AT_REST)
    p1 = res["p1"][0]
    pf = pc + 0.1 * (pc - PA)
    assert pc < p1 < pf
    assert res["relief_1"][0] == pytest.approx((p1 - pc) / (pf - pc), rel=1e-9, abs=0.0)
    q = relief_static_flow(p1, pc, pf, rated, 0.3e6, 0.3e6)
    assert q > 1e-7
    assert res["flow_relief_1"][0] == pytest.approx(q, rel=1e-6, abs=0.0)  # turbulent: the p_lam term is 1e-7 here
    # chamber 1 at rest: what the valves deliver leaves through the relief
    assert res["flow_s1"][0] - res["flow_r1"][0] == pytest.approx(q, rel=1e-6, abs=0.0)


def test_rest_refused_when_the_relief_is_below_what_the_load_needs() -> None:
    """Relief 2 at 3 MPa cannot hold 3 kN pushing against chamber 2 (it needs ~6 MPa more than chamber 1)."""
    act = h.Actuator(relief_2=h.ReliefValve(cracking_pressure=3e6, rated_flow=1e-3)).with_values(
        **{"piston.external_force": 3000.0, "load.stiffness": 0.0})
    with pytest.raises(h.SteadyStateError, match="cannot hold its initial command") as info:
        h.simulate(act, AT_REST)
    assert "needs -3000 N" in str(info.value)


@pytest.mark.parametrize(("flow", "tank"), [(1e-7, False), (3e-6, False), (3e-6, True)])
def test_rest_refused_when_the_pump_is_too_small_for_the_leakage(flow: float, tank: bool) -> None:
    """The pump's leakage takes its whole flow at the dead head pa + flow / leakage: 0.26 MPa (below the
    return) or 4.9 MPa, where the stall force (p_r - pa) A1 - (p_dead - pa) A2 is short of the 3 kN load
    (p_r the return pressure, or the tank's). The refusal names the pump and the pressure it reaches."""
    pump = h.Pump(flow=flow)
    dead_head = PA + flow / pump.leakage_coefficient
    act = h.Actuator(pump=pump, tank=h.Tank() if tank else None).with_values(
        **{"piston.external_force": 3000.0, "load.stiffness": 0.0})
    with pytest.raises(h.SteadyStateError) as info:
        h.simulate(act, AT_REST)
    msg = str(info.value)
    assert msg.startswith("no steady state: the pump") and f"at most {dead_head / 1e6:.3g} MPa" in msg, msg
    if dead_head < 0.3e6:
        assert "not above the return pressure (supply.return_pressure_1 = 0.3 MPa)" in msg
    else:
        a = act.piston.area_1
        stall = ((PA if tank else 0.3e6) - PA) * a - (dead_head - PA) * a
        assert f"holds {stall:.5g} .. {-stall:.5g} N" in msg and "needs -3000 N" in msg, msg


@pytest.mark.parametrize(
    ("setting", "key", "limit"),
    [
        ("accumulator_1.precharge_pressure=170 bar", "accumulator_1.precharge_pressure", "supply.supply_pressure_1"),
        ("relief_1.cracking_pressure=0.2 MPa", "relief_1.cracking_pressure", "supply.return_pressure_1"),
        ("line_2.inner_diameter=0 mm", "line_2.inner_diameter", "> 0"),
        ("accumulator_2.gas_volume=0 L", "accumulator_2.gas_volume", "> 0"),
    ],
)
def test_simulate_refuses_bad_hardware_in_one_line(cli, setting: str, key: str,  # type: ignore[no-untyped-def]
                                                   limit: str) -> None:
    extra = ["--set", "accumulator_1.type=gas"] if setting.startswith("accumulator_1") else []
    extra += ["--set", "accumulator_2.type=gas"] if setting.startswith("accumulator_2") else []
    code, out, err = cli(["simulate", *extra, "--set", setting])
    assert code == 2, (out, err)
    line = err.strip()
    assert line.startswith("error: ") and "\n" not in line and "Traceback" not in line
    assert key in line and limit in line, line
