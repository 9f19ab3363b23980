"""Linear analysis of actuators with the optional hardware, against closed forms written here.

Each part's small-signal law: a gas accumulator's hydraulic stiffness ``k_h = n p / V_g`` (and the
identical dynamics of its equivalent spring accumulator), a line's quarter-wave mode, a relief valve
closed (no flow) or open (its static characteristic's slope), a pump-fed supply with its relief and
gas accumulator, a tank line, entrained air's effective bulk modulus, the dead band's slope. And
the points where no linear law holds, refused with the reason: a relief valve at its cracking
pressure or in its hysteresis band, a valve play not engaged, a command inside the dead band, a
clipped valve flow, a gas accumulator exactly at its precharge.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import optimize

from hydroact.cli import main
from hydroact.components import Accumulator
from hydroact.config import read_config
from hydroact.linear import (
    UndeterminedError,
    closed_loop_stability,
    frequency_analysis,
    linear_model,
    point_at,
    stability_scan,
)
from hydroact.linear.modes import modes


def _act(*sets: str):
    return read_config("default", list(sets)).actuator


def _eig(model, loop: str = "closed", load: str = "free") -> np.ndarray:
    return np.linalg.eigvals(model.matrices(loop, load)[0])


def _matched(expected: np.ndarray, got: np.ndarray, rtol: float) -> None:
    """Every expected eigenvalue has a model eigenvalue within ``rtol`` of its magnitude."""
    for lam in expected:
        assert np.min(np.abs(got - lam)) <= rtol * abs(lam), (lam, got)


def _entry(model, row: str, col: str, loop: str = "plant") -> float:
    a = model.matrices(loop)[0]
    return float(a[model.state_names.index(row), model.state_names.index(col)])


# --- gas accumulator ---------------------------------------------------------------------------------------------

def test_gas_accumulator_stiffness_is_the_gas_law_slope() -> None:
    act = _act("accumulator_1.type=gas")
    model = linear_model(act)
    acc, y = act.accumulator_1, model.point.state
    p = float(y[2])
    n, p0, v0 = acc.polytropic_exponent, acc.precharge_pressure, acc.gas_volume
    vg = v0 * (p0 / p) ** (1.0 / n)  # p V^n = p0 V0^n
    k_h = n * p / vg
    assert y[4] == pytest.approx(v0 - vg, rel=1e-9)  # at rest on its charge curve
    # L dq/dt = p - p_g(Vf) - R q: the model's rows in volume units
    assert -_entry(model, "va1", "xa1") * acc.inlet_inertance == pytest.approx(k_h, rel=1e-9)
    assert _entry(model, "va1", "p1") * acc.inlet_inertance == pytest.approx(1.0, rel=1e-12)
    assert -_entry(model, "va1", "va1") * acc.inlet_inertance == pytest.approx(acc.inlet_resistance, rel=1e-12)
    assert acc.hydraulic_stiffness(p) == pytest.approx(k_h, rel=1e-12)
    assert any(f"k_h = n p/V_g = {k_h:.4g}" in note for note in model.notes)


def test_gas_accumulator_has_the_eigenvalues_of_its_equivalent_spring() -> None:
    act = _act("accumulator_1.type=gas")
    model = linear_model(act)
    p, pa = float(model.point.state[2]), act.fluid.ambient_pressure
    spring = act.replace(accumulator_1=act.accumulator_1.equivalent_spring(1.0e-4, p, pa))
    other = linear_model(spring)
    assert other.point.state[2] == pytest.approx(p, rel=1e-9)
    assert model.state_names == other.state_names
    a, b = np.sort_complex(_eig(model)), np.sort_complex(_eig(other))
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-8
    assert closed_loop_stability(act).max_real_part == pytest.approx(closed_loop_stability(spring).max_real_part,
                                                                     rel=1e-8)


@pytest.mark.parametrize(("tau", "fast"), [("1e4 s", True), ("1e-7 s", False)])
def test_thermal_gas_accumulator_between_isothermal_and_adiabatic(tau: str, fast: bool) -> None:
    """Slow heat exchange: the gas spring of motions faster than tau is adiabatic (n = gamma); quick
    exchange: isothermal (n = 1). Either way the rest is isothermal, V_g = V0 p0/p."""
    act = _act("accumulator_1.type=gas", f"accumulator_1.thermal_time_constant={tau}")
    model = linear_model(act)
    assert "theta_accumulator_1" in model.state_names
    acc, p, pa = act.accumulator_1, float(model.point.state[2]), act.fluid.ambient_pressure
    vg = acc.gas_volume * acc.precharge_pressure / p
    n = acc.heat_capacity_ratio if fast else 1.0
    area = 1.0e-4
    k = area ** 2 * n * p / vg
    spring = Accumulator(area=area, mass=area ** 2 * acc.inlet_inertance, damping=area ** 2 * acc.inlet_resistance,
                         stiffness=k, preload=area * (p - pa) - k * (acc.gas_volume - vg) / area,
                         travel_min=None, travel_max=None)
    ref = linear_model(act.replace(accumulator_1=spring))
    assert ref.point.state[2] == pytest.approx(p, rel=1e-9)
    # the slowest mode (the accumulator charging through the valve's leakage, 0.07 1/s) is 700 times 1/tau
    # in the slow case: it keeps a trace of the heat exchange, 4e-4 of its rate
    _matched(_eig(ref), _eig(model), 1e-3 if fast else 1e-5)


def test_gas_accumulator_on_its_seat_is_a_rigid_wall() -> None:
    # precharged above the rest pressure: the poppet is shut, pressed on its seat by (p0 - p)
    act = _act("accumulator_1.type=gas", "accumulator_1.precharge_pressure=12 MPa")
    model = linear_model(act)
    vf = float(model.point.state[4])
    assert vf < 0.0 and "xa1" not in model.state_names and "va1" not in model.state_names
    assert any("accumulator 1 pressed against its travel limit" in n for n in model.notes)
    # a rigid wall: the chamber without the accumulator, its volume less the seat's deflection
    wall = _act("accumulator_1.present=false", f"chamber_1.dead_volume={act.chamber_1.dead_volume + vf} m^3")
    a, b = np.sort_complex(_eig(model)), np.sort_complex(_eig(linear_model(wall)))
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-7


def test_gas_accumulator_exactly_at_its_precharge_is_undetermined() -> None:
    act = _act("accumulator_1.type=gas")
    model = linear_model(act, point_at(act, {"xa1": 0.0, "va1": 0.0}))
    assert any("sits exactly on its seat" in u for u in model.undetermined)
    with pytest.raises(UndeterminedError, match="seat"):
        frequency_analysis(model)


# --- lines ---------------------------------------------------------------------------------------------------------

def _quarter_wave_case(segments: int, wall: str | None = None) -> tuple[float, float, float]:
    """(lowest line mode of the model [Hz], the continuous line's mode [Hz], c / (4 length) [Hz]).

    A 2 m line into a 20 L chamber (no accumulators), the piston held (imposed motion), the valve
    at its null (its underlap's flow-pressure coefficient is 1e-3 of the line's admittance A/(rho c):
    the valve end is closed). The chamber end is a compliance C_ch: with p = P cos(k x) from the
    closed end, the flow at the chamber end -j P sin(kL)/Z0 equals j w C_ch p(L), so theta = kL solves
    tan(theta) = -theta C_ch/C_line in (pi/2, pi): the quarter wave c/(4 length) as C_ch/C_line grows.
    """
    sets = ["accumulator_1.present=false", "accumulator_2.present=false", "line_1.length=2 m",
            f"line_1.segments={segments}", "chamber_1.dead_volume=20 L"]
    if wall is not None:
        sets.append(f"line_1.wall_bulk_modulus={wall}")
    act = _act(*sets)
    model = linear_model(act)
    fluid, line = act.fluid, act.line_1
    beta_l = 1.0 / (1.0 / fluid.bulk_modulus + (0.0 if wall is None else 1.0 / line.wall_bulk_modulus))
    c = math.sqrt(beta_l / fluid.density)
    length = 2.0
    v_ch = act.chamber_1.dead_volume + act.piston.area_1 * (0.5 * act.piston.stroke + model.point.state[0])
    ratio = (v_ch / fluid.bulk_modulus) / (line.area * length / beta_l)
    theta = optimize.brentq(lambda t: math.tan(t) + t * ratio, math.pi / 2 + 1e-12, math.pi - 1e-12)
    f_line = theta * c / (2.0 * math.pi * length)
    lam = _eig(model, "plant", "imposed")
    f_model = np.abs(lam) / (2.0 * math.pi)
    return float(f_model[np.argmin(np.abs(f_model - f_line))]), f_line, c / (4.0 * length)


@pytest.mark.parametrize("segments", [4, 16])
def test_line_quarter_wave_mode(segments: int) -> None:
    f_model, f_line, f_quarter = _quarter_wave_case(segments)
    ladder = math.sin(math.pi / (4 * segments)) / (math.pi / (4 * segments))  # the lumped ladder's dispersion
    assert f_line == pytest.approx(f_quarter, rel=2e-3)  # a 20 L chamber holds the line's end at its pressure
    assert f_model == pytest.approx(ladder * f_line, rel=1e-3)
    assert abs(f_model / f_line - 1.0) <= (1.0 - ladder) + 1e-3  # within the lumped model's error


def test_line_quarter_wave_follows_the_wall_modulus() -> None:
    f_model, f_line, f_quarter = _quarter_wave_case(16, "0.5 GPa")
    assert f_quarter == pytest.approx(math.sqrt(1.0 / (1 / 1.2e9 + 1 / 0.5e9) / 870.0) / 8.0, rel=1e-12)
    assert f_model == pytest.approx(f_line, rel=2e-3)


def test_line_modes_are_labelled_and_noted() -> None:
    act = _act("line_1.length=1 m")
    model = linear_model(act)
    assert model.state_names[-8:] == tuple(f"line_1_p{j}" for j in range(4)) + tuple(f"line_1_q{j}" for j in range(4))
    assert any(m.label.startswith("line 1") for m in modes(model))
    assert any("quarter-wave frequency c/(4 length)" in n for n in model.notes)


def test_line_reynolds_warning() -> None:
    act = _act("line_1.inner_diameter=2 mm")
    f, s, sp = act.fluid, act.supply, act.spool
    # the valve's full-open flow at the whole supply-return drop (the edge open by its stroke plus its 2 um underlap)
    area = sp.area_gradient * (sp.max_stroke - sp.lap_supply_1)
    q = act.valves.discharge_coefficient * area * math.sqrt(2 * (s.supply_pressure_1 - s.return_pressure_1) / f.density)
    re = 4 * q / (math.pi * 2e-3 * f.kinematic_viscosity)
    assert re > 2300
    assert any(f"warning: Reynolds number {re:.4g}" in n for n in linear_model(act).notes)
    assert not any("Reynolds" in n for n in linear_model(_act("line_1.inner_diameter=6 mm")).notes)  # 1/3 of it


# --- relief valves -------------------------------------------------------------------------------------------------

def test_closed_relief_adds_no_flow() -> None:
    base = _act()
    act = _act("relief_1.cracking_pressure=12 MPa")
    model = linear_model(act)
    tau = act.relief_1.time_constant
    # its opening decoupled (a lag that no pressure drives), the rest unchanged
    assert _entry(model, "relief_1", "p1") == 0.0 and _entry(model, "p1", "relief_1") == 0.0
    got = _eig(model)
    _matched(np.append(_eig(linear_model(base)), -1.0 / tau), got, 1e-9)
    assert any("relief_1 closed" in n for n in model.notes)


def test_open_relief_has_the_slope_of_its_characteristic() -> None:
    act = _act("relief_1.cracking_pressure=8 MPa")
    model = linear_model(act)
    r, fluid, y = act.relief_1, act.fluid, model.point.state
    pc, pt, rho, cd = 8.0e6, act.supply.return_pressure_1, fluid.density, act.valves.discharge_coefficient
    pf = pc + 0.1 * (pc - fluid.ambient_pressure)
    p, s = float(y[2]), float(y[model.point.state_names.index("relief_1")])
    assert pc < p < pf and s == pytest.approx((p - pc) / (pf - pc), rel=1e-9)
    tau = r.time_constant
    assert _entry(model, "relief_1", "p1") == pytest.approx(1.0 / ((pf - pc) * tau), rel=1e-12)
    assert _entry(model, "relief_1", "relief_1") == pytest.approx(-1.0 / tau, rel=1e-12)
    c1 = act.piston.area_1 / -_entry(model, "p1", "v")  # chamber capacitance: A1 / C1 is the v column
    area = r.rated_flow / (cd * math.sqrt(2.0 * (pf - pt) / rho))
    dq_ds = area * cd * math.sqrt(2.0 * (p - pt) / rho)
    assert -_entry(model, "p1", "relief_1") * c1 == pytest.approx(dq_ds, rel=1e-6)  # the orifice law beyond p_lam
    # the pressure partial: against the same state without the relief
    base = _act()
    other = linear_model(base, point_at(base, dict(zip(model.point.state_names[:25], y[:25]))))
    dq_dp = -(_entry(model, "p1", "p1") - _entry(other, "p1", "p1")) * c1
    # static: s follows (p - pc)/(pf - pc), so the small-signal flow is the characteristic's slope
    z = (p - pc) / (pf - pc)
    slope = r.rated_flow * (math.sqrt((p - pt) / (pf - pt)) / (pf - pc) + z * 0.5 / math.sqrt((p - pt) * (pf - pt)))
    assert dq_dp + dq_ds / (pf - pc) == pytest.approx(slope, rel=1e-6)


def test_relief_at_its_cracking_pressure_is_undetermined() -> None:
    act = _act("relief_1.cracking_pressure=12 MPa")
    model = linear_model(act, point_at(act, {"p1": 12.0e6, "relief_1": 0.0}))
    assert any("relief_1 sits at its cracking pressure" in u for u in model.undetermined)
    with pytest.raises(UndeterminedError, match="cracking"):
        model.require_verdict()


def test_relief_in_its_hysteresis_band_is_undetermined_outside_it_is_not() -> None:
    # rest at 8.15 MPa: inside 8.5 - 1 .. 8.5 + 10 % MPa; a valve cracking at 12 MPa is closed well outside its band
    inside = _act("relief_1.cracking_pressure=8.5 MPa", "relief_1.hysteresis=1 MPa")
    with pytest.raises(UndeterminedError, match="hysteresis band"):
        closed_loop_stability(inside)
    outside = _act("relief_1.cracking_pressure=12 MPa", "relief_1.hysteresis=1 MPa")
    assert closed_loop_stability(outside).max_real_part == pytest.approx(closed_loop_stability(_act()).max_real_part,
                                                                         rel=1e-9)


# --- pump-fed supply, tank line ------------------------------------------------------------------------------------

def test_pump_at_its_relief_setting_has_the_supply_network_poles() -> None:
    act = _act("pump.flow=12 L/min", "supply_relief.cracking_pressure=15 MPa",
               "supply_accumulator.precharge_pressure=8 MPa")
    model = linear_model(act)
    names, y = model.point.state_names, model.point.state
    pump, rel, acc, fluid = act.pump, act.supply_relief, act.supply_accumulator, act.fluid
    pp, ps, s = (float(y[names.index(k)]) for k in ("p_pump", "p_supply", "relief_supply"))
    pc, pt, rho, cd, beta = 15e6, act.supply.return_pressure_1, fluid.density, act.valves.discharge_coefficient, \
        fluid.bulk_modulus
    pf = pc + 0.1 * (pc - fluid.ambient_pressure)
    area = rel.rated_flow / (cd * math.sqrt(2.0 * (pf - pt) / rho))
    q_rel = s * area * cd * math.sqrt(2.0 * (pp - pt) / rho)
    # at rest the relief passes what the pump delivers less what the valves draw at null (their underlap)
    out = model.point.outputs()
    assert out["flow_relief_supply"] == pytest.approx(q_rel, rel=1e-6)
    delivery = pump.flow - pump.leakage_coefficient * (pp - fluid.ambient_pressure)
    assert q_rel + out["flow_s1"] + out["flow_s2"] == pytest.approx(delivery, rel=1e-6)
    n, p0, v0 = acc.polytropic_exponent, acc.precharge_pressure, acc.gas_volume
    k_h = n * ps / (v0 * (p0 / ps) ** (1.0 / n))
    cp, cs, rl = pump.pump_volume / beta, pump.supply_volume / beta, pump.line_resistance
    tau, span = rel.time_constant, pf - pc
    # the valves at null draw their underlap's flow: a conductance q/(2 dp) on the supply node (turbulent orifices)
    g_draw = out["flow_s1"] / (2 * (ps - y[2])) + out["flow_s2"] / (2 * (ps - y[3]))
    # states p_pump, p_supply, s, Vf, q: the contract's equations, linearised by hand
    a = np.array([
        [(-pump.leakage_coefficient - q_rel / (2 * (pp - pt)) - 1 / rl) / cp, 1 / (rl * cp), -q_rel / s / cp, 0, 0],
        [1 / (rl * cs), (-1 / rl - g_draw) / cs, 0, 0, -1 / cs],
        [1 / (span * tau), 0, -1 / tau, 0, 0],
        [0, 0, 0, 0, 1],
        [0, 1 / acc.inlet_inertance, 0, -k_h / acc.inlet_inertance, -acc.inlet_resistance / acc.inlet_inertance],
    ])
    _matched(np.linalg.eigvals(a), _eig(model), 1e-3)


def test_supply_accumulator_on_its_seat_is_a_rigid_wall() -> None:
    # the supply node sagged below the 15.5 MPa precharge: the poppet shut, pressed on its seat
    act = _act("pump.flow=12 L/min", "supply_relief.cracking_pressure=16 MPa",
               "supply_accumulator.precharge_pressure=15.5 MPa")
    point = point_at(act, {"p_pump": 15.2e6, "p_supply": 15e6, "volume_supply_accumulator": -1e-9,
                           "flow_supply_accumulator": 0.0})
    model = linear_model(act, point)
    assert "volume_supply_accumulator" not in model.state_names and "flow_supply_accumulator" not in model.state_names
    assert "p_supply" in model.state_names
    assert any(n.startswith("the supply accumulator pressed against its travel limit") for n in model.notes)
    # off the seat (the same point, 1e-9 m^3 of fluid in): its states are back
    off = linear_model(act, point_at(act, {"p_pump": 15.2e6, "p_supply": 15e6, "volume_supply_accumulator": 1e-9,
                                           "flow_supply_accumulator": 0.0}))
    assert "volume_supply_accumulator" in off.state_names


@pytest.mark.parametrize("key", ["valves.laminar_pressure", "fluid.cavitation_width", "piston.friction_velocity"])
def test_hardware_verdicts_do_not_move_with_a_regularisation_width(key: str) -> None:
    sets = ["accumulator_1.type=gas", "line_1.length=1 m", "pump.flow=12 L/min", "supply_relief.cracking_pressure=15 MPa",
            "supply_accumulator.precharge_pressure=8 MPa", "tank.pressure=0.1 MPa"]
    base = _act(*sets)
    sec, _, fld = key.partition(".")
    width = float(getattr(getattr(base, sec), fld))
    ref = closed_loop_stability(base)
    ref_h = frequency_analysis(linear_model(base)).omega_h
    for scale in (0.1, 10.0):
        act = _act(*sets, f"{key}={width * scale}")
        s = closed_loop_stability(act)
        assert s.stable == ref.stable
        assert s.min_damping_ratio == pytest.approx(ref.min_damping_ratio, rel=1e-2)
        assert frequency_analysis(linear_model(act)).omega_h == pytest.approx(ref_h, rel=1e-2)


def test_tank_line_pole() -> None:
    act = _act("tank.pressure=0.1 MPa")
    tank = act.tank
    _matched(np.array([-act.fluid.bulk_modulus / (tank.line_resistance * tank.line_volume)]),
             _eig(linear_model(act)), 1e-3)


def test_entrained_air_sets_the_chamber_stiffness() -> None:
    act = _act("fluid.air_fraction=0.01")
    model = linear_model(act)
    y, f, pi = model.point.state, act.fluid, act.piston
    x, n, pa, beta = 0.01, f.air_polytropic_exponent, f.ambient_pressure, f.bulk_modulus

    def beta_e(p: float) -> float:  # Merritt: liquid plus free air
        r = x / (1 - x) * (pa / p) ** (1 / n)
        return beta * (1 + r) / (1 + r * beta / (n * p))

    v1 = act.chamber_1.dead_volume + pi.area_1 * (0.5 * pi.stroke + y[0]) + act.accumulator_1.area * y[4]
    assert -pi.area_1 / _entry(model, "p1", "v") == pytest.approx(v1 / beta_e(float(y[2])), rel=1e-9)
    # oil of that modulus without air: the same linear model (both chambers at the same pressure at rest)
    assert y[2] == pytest.approx(y[3], rel=1e-9)
    oil = linear_model(_act(f"fluid.bulk_modulus={beta_e(float(y[2]))} Pa"))
    a, b = np.sort_complex(_eig(model)), np.sort_complex(_eig(oil))
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-6


# --- valve imperfections -------------------------------------------------------------------------------------------

def test_valve_play_at_rest_is_undetermined() -> None:
    act = _act("servovalve.hysteresis=0.02")
    with pytest.raises(UndeterminedError, match="play"):
        closed_loop_stability(act)
    model = linear_model(act)
    assert any("valve_play_s1" in u and "no verdict" in u for u in model.undetermined)


def test_engaged_valve_play_follows_the_servovalve() -> None:
    # the servovalve opening (towards +4e-5 m at x = -0.4 mm), its output dragged at half the play behind
    act = _act("servovalve.hysteresis=0.02")
    half = 0.5 * 0.02 * act.spool.max_stroke
    model = linear_model(act, point_at(act, {"x": -4e-4, "valve_s1": 0.0, "valve_play_s1": -half}))
    assert not model.undetermined and "valve_play_s1" not in model.state_names
    # the same as a valve without play whose spool sits where the play's output is
    base = _act()
    ref = linear_model(base, point_at(base, {"x": -4e-4, "valve_s1": -half}))
    a, b = np.sort_complex(_eig(model)), np.sort_complex(_eig(ref))
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-9
    np.testing.assert_allclose(model.matrices()[2], ref.matrices()[2], rtol=1e-12, atol=0.0)


def test_dead_band_inside_is_undetermined_outside_it_scales_the_valve() -> None:
    d = 0.1
    act = _act(f"servovalve.dead_band={d}")
    with pytest.raises(UndeterminedError, match="dead band"):
        closed_loop_stability(act)
    point = point_at(act, {"x": -4e-4})  # a position error beyond the dead band's command
    model = linear_model(act, point)
    assert not model.undetermined and abs(point.outputs()["valve_command"]) > d / 2
    base = _act()
    ref = linear_model(base, point_at(base, {"x": -4e-4}))
    b, b0 = model.matrices("plant")[1][:, 0], ref.matrices("plant")[1][:, 0]
    k = model.state_names.index("valve_s1")
    assert b[k] == pytest.approx(b0[k] / (1.0 - d / 2), rel=1e-12)  # u_d = (u - d/2) / (1 - d/2)
    assert np.count_nonzero(b) == 1


def test_clipped_flow_is_undetermined_unclipped_changes_nothing() -> None:
    act = _act("valves.max_flow=5 L/min")
    assert closed_loop_stability(act).max_real_part == pytest.approx(closed_loop_stability(_act()).max_real_part,
                                                                     rel=1e-12)
    # 0.4 mm of spool at 8 MPa across the edge: 0.67 * 5.4 mm * 0.4 mm * sqrt(2 * 8 MPa / 870) = 11.8 L/min
    model = linear_model(act, point_at(act, {"valve_s1": 4e-4, "p1": 8.15e6, "p2": 8.15e6}))
    assert any("clipped at valves.max_flow" in u for u in model.undetermined)


# --- the batched scan and the command line -------------------------------------------------------------------------

def test_stability_scan_mixes_layouts() -> None:
    acts = [_act(), _act("accumulator_1.type=gas"), _act("line_1.length=1 m", "line_1.segments=6"),
            _act("pump.flow=12 L/min", "supply_relief.cracking_pressure=15 MPa"),
            _act("relief_1.cracking_pressure=8.5 MPa", "relief_1.hysteresis=1 MPa"), None]
    scan = stability_scan(acts, parallel=False)
    for r in range(4):
        assert scan.reason[r] is None
        assert scan.max_real_part[r] == pytest.approx(closed_loop_stability(acts[r]).max_real_part, rel=1e-6)
    assert scan.reason[4].startswith("undetermined: relief_1") and "hysteresis band" in scan.reason[4]
    assert scan.reason[5] == "invalid parameters"


def test_parallel_scan_pads_rows_of_different_layouts() -> None:
    acts = [_act("line_1.length=1 m", "line_1.segments=2"), _act("line_1.length=1 m", "line_1.segments=8"),
            _act("pump.flow=12 L/min", "supply_relief.cracking_pressure=15 MPa", "tank.pressure=0.1 MPa"), _act()]
    scan = stability_scan(acts)
    for r, act in enumerate(acts):
        assert scan.reason[r] is None
        assert scan.max_real_part[r] == pytest.approx(closed_loop_stability(act).max_real_part, rel=1e-6)
        assert scan.min_damping_ratio[r] == pytest.approx(closed_loop_stability(act).min_damping_ratio, rel=1e-6)


def test_linearize_cli_with_hardware(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["linearize", "--set", "accumulator_1.type=gas", "--set", "line_1.length=1m", "--set",
            "pump.flow=20L/min", "--set", "supply_relief.cracking_pressure=16MPa", "--set", "tank.pressure=0.1MPa"]
    assert main(args + ["--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["undetermined"] == [] and rep["stability"]["stable"] is not None
    for part in ("gas accumulator_1", "line_1:", "pump-fed supply", "tank line", "supply_relief open"):
        assert any(n.startswith(part) for n in rep["notes"]), part
    assert main(["linearize", "--set", "servovalve.hysteresis=0.02"]) == 0
    text = capsys.readouterr().out
    assert "undetermined: no linear verdict here" in text and "valve play" in text
