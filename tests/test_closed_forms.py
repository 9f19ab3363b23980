"""Closed-form checks of the full actuator model (equations of hydroact.model.rhs).

Expected values come from textbook closed forms (no-load velocity, stall force,
static accumulator deflection, hydraulic natural frequency, Esposito's example,
volume conservation) or from eigenvalues of a linearisation derived by hand here
and computed with NumPy. Nothing is hydroact output pasted back.
"""

from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np
import pytest

from hydroact import (
    Accumulator,
    Actuator,
    Chamber,
    Disturbance,
    FixedAreaController,
    Load,
    Piston,
    Spool,
    Step,
    Valves,
    simulate,
)
from hydroact.experiments import Experiment
from hydroact.model import assembly
from hydroact.model import layout as L
from hydroact.solver import rodas


def call_integrate(p, tab, y0, t_out, bounds, imp, rtol, atol, scale, h_init, h_max, max_steps, y_out, exl=None):
    """Call the compiled ``rodas.integrate`` by parameter name.

    The solver's signature is being changed concurrently (e.g. an ``exl`` argument
    with the explicit, quadrature states); binding by name keeps this test valid.
    """
    names = [n for n, prm in inspect.signature(rodas.integrate.py_func).parameters.items()
             if prm.default is inspect.Parameter.empty]
    vals = dict(p=p, tab=tab, y0=y0, t_out=t_out, bounds=bounds, imp=imp, rtol=rtol, atol=atol, scale=scale,
                h_init=h_init, h_max=h_max, max_steps=max_steps, y_out=y_out)
    if "exl" in names:
        if exl is None:
            exl = np.array([i for i in range(y0.size) if i not in set(imp.tolist())], dtype=np.int64)
        vals["exl"] = exl
    return rodas.integrate(*[vals[n] for n in names])


# ============================================================================ no-load velocity


@pytest.mark.parametrize("ratio", [1.0, 0.5], ids=["double-rod", "single-rod A2=A1/2"])
def test_no_load_velocity(ratio: float) -> None:
    """v = Cd a sqrt((Ps - Pr)/rho) / A for a symmetric cylinder, matched critical edges.

    In steady motion q_s1 = A v = q_r2 through two equal, fully open edges and, with no
    load force, p1 = p2, so each edge takes half the drop: q = Cd a sqrt(2 (Ps-Pr)/2 / rho).
    Remaining small effects, all chosen < 0.1 %:
    - orifice regularisation: relative deficit (p_lam/dp)^2/4 = (1e4/7.85e6)^2/4 ~ 4e-7;
    - the tiny load damping B_L = 1 N s/m needs p1 - p2 = B_L v / A ~ 1 kPa, which lowers
      each edge's drop by ~0.5 kPa: a velocity deficit ~ 0.5 kPa / (2 x 7.85 MPa) ~ 3e-5;
    - valve leakage area and cross-piston leakage set to zero, no friction;
    - servovalve lag: the spool approaches x_max like exp(-t/3 ms); measured > 20 ms in.

    Single-rod variant, A2 = r A1 with the side-2 edges matched (gradient ratio r): the
    flows A1 v and A2 v through gradients w and r w make both drops equal, dP. The rod
    end sits in ambient pa, so no-load force balance is (p1 - pa) A1 = (p2 - pa) A2 with
    p1 = Ps - dP, p2 = Pr + dP:  dP = (Ps - pa - r (Pr - pa)) / (1 + r), and
    v = Cd a sqrt(2 dP / rho) / A1 (which reduces to the symmetric formula for r = 1).
    """
    a1 = 4.901e-4
    act = Actuator(
        piston=Piston(area_1=a1, area_2=ratio * a1, viscous_friction=0.0, coulomb_friction=0.0,
                      initial_position=-0.045, mass=0.5),
        load=Load(mass=0.0, damping=1.0, stiffness=0.0),
        accumulator_1=None,
        accumulator_2=None,
        valves=Valves(leakage_area=0.0),
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0,
                    side2_gradient_ratio=ratio),
    )
    # a step far beyond the stroke: the controller saturates the spool fully open
    r = simulate(act, Step(amplitude=1.0, duration=0.17, sample_time=1e-4))
    x, v = r["x"], r["v"]
    sel = (np.abs(x) < 0.02) & (r.t > 0.02)  # mid-stroke, long after the start transient
    assert sel.sum() > 100
    s, f, sp = act.supply, act.fluid, act.spool
    cd, rho, pa = act.valves.discharge_coefficient, f.density, f.ambient_pressure
    a_open = sp.area_gradient * sp.max_stroke
    if ratio == 1.0:
        v_th = cd * a_open * math.sqrt((s.supply_pressure_1 - s.return_pressure_2) / rho) / a1
    else:
        dp = (s.supply_pressure_1 - pa - ratio * (s.return_pressure_2 - pa)) / (1.0 + ratio)
        v_th = cd * a_open * math.sqrt(2.0 * dp / rho) / a1
    rel = np.abs(v[sel] - v_th) / v_th
    assert rel.max() < 1e-3, f"no-load velocity {v[sel].mean():.6g} vs closed form {v_th:.6g}"


# ============================================================================ stall force


@pytest.mark.parametrize("ratio", [1.0, 0.5], ids=["double-rod", "single-rod A2=A1/2"])
def test_stall_force(ratio: float) -> None:
    """Stall force (Ps - Pr) A of a double-rod cylinder pushing a very stiff spring.

    Pressures are absolute. Net force on piston and rod: p1 A1 - p2 A2 - pa (A1 - A2),
    the rod cross-section A1 - A2 being in ambient. At stall no flow passes: chamber 1
    sees only the open supply edge (critical lap, no leakage), so p1 -> Ps; chamber 2
    only the return edge, p2 -> Pr. Double rod: F = (Ps - Pr) A; single rod:
    F = (Ps - pa) A1 - (Pr - pa) A2.
    """
    a1 = 4.901e-4
    act = Actuator(
        piston=Piston(area_1=a1, area_2=ratio * a1, viscous_friction=0.0, coulomb_friction=0.0),
        load=Load(mass=20.0, damping=5e3, stiffness=1e7),
        accumulator_1=None,
        accumulator_2=None,
        valves=Valves(leakage_area=0.0),
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0),
    )
    r = simulate(act, Step(amplitude=0.5, duration=0.2, sample_time=1e-3))
    s, pa = act.supply, act.fluid.ambient_pressure
    f_th = s.supply_pressure_1 * a1 - s.return_pressure_2 * ratio * a1 - pa * (a1 - ratio * a1)
    if ratio == 1.0:
        assert f_th == pytest.approx((s.supply_pressure_1 - s.return_pressure_2) * a1, rel=1e-12)
    f = r["force_actuator"][-1]
    assert f == pytest.approx(f_th, rel=1e-2)
    assert f == pytest.approx(f_th, rel=1e-4)  # measured: far better than 1 %
    # spring deflection carries the force (static equilibrium)
    assert r["x"][-1] == pytest.approx(f_th / act.load.stiffness, rel=1e-3)


# ============================================================================ accumulator static deflection


@pytest.mark.parametrize("preload", [0.0, 60.0])
def test_accumulator_static_deflection(preload: float) -> None:
    """x_acc = ((p - p_ambient) A_acc - F_pre) / K at the initial steady state."""
    acc1 = Accumulator(area=1.2e-4, stiffness=3e5, preload=preload)
    acc2 = Accumulator(area=0.8e-4, stiffness=1e5, preload=preload)
    act = Actuator(accumulator_1=acc1, accumulator_2=acc2, piston=Piston(external_force=300.0))
    r = simulate(act, Step(duration=0.01, sample_time=1e-3))
    pa = act.fluid.ambient_pressure
    for acc, xa, pres in ((acc1, "xa1", "p1"), (acc2, "xa2", "p2")):
        p = r[pres][0]
        expected = ((p - pa) * acc.area - acc.preload) / acc.stiffness
        assert r[xa][0] == pytest.approx(expected, rel=1e-6)
    # the external force makes the chamber pressures differ: the two deflections differ
    assert r["p1"][0] != pytest.approx(r["p2"][0], rel=1e-3)


# ============================================================================ hydraulic natural frequency


def closed_valve_actuator(a1: float, a2: float, stroke: float, dead: float, mass: float,
                          acc: Accumulator | None = None, cap: float | None = None, x0: float = 0.0) -> Actuator:
    """Actuator with all valves shut: overlapped spool held at null (kp = 0), no leakage,
    no friction, no load damping or spring: a pure mass on two fluid springs."""
    ch = Chamber(dead_volume=dead, capacitance=cap)
    return Actuator(
        piston=Piston(area_1=a1, area_2=a2, stroke=stroke, mass=mass, viscous_friction=0.0,
                      coulomb_friction=0.0, initial_position=x0, leakage_coefficient=0.0),
        chamber_1=ch,
        chamber_2=ch,
        load=Load(mass=0.0, damping=0.0, stiffness=0.0),
        accumulator_1=acc,
        accumulator_2=acc,
        valves=Valves(leakage_area=0.0),
        spool=Spool(lap_supply_1=1e-4, lap_return_1=1e-4, lap_supply_2=1e-4, lap_return_2=1e-4),
        controller=FixedAreaController(kp=0.0),
    )


def equilibrium_state(act: Actuator, p2: float = 8e6, v0: float = 0.0) -> np.ndarray:
    """Force balance (p1 - pa) A1 = (p2 - pa) A2, accumulators at static deflection."""
    pa = act.fluid.ambient_pressure
    y0 = np.zeros(L.N_STATES)
    y0[L.X] = act.piston.initial_position
    y0[L.V] = v0
    y0[L.P2] = p2
    y0[L.P1] = pa + (p2 - pa) * act.piston.area_2 / act.piston.area_1
    for acc, k, pr in ((act.accumulator_1, L.XA1, y0[L.P1]), (act.accumulator_2, L.XA2, y0[L.P2])):
        if acc is not None:
            y0[k] = ((pr - pa) * acc.area - acc.preload) / acc.stiffness
    return y0


def chamber_volumes(act: Actuator, y0: np.ndarray) -> tuple[float, float]:
    pi = act.piston
    half = 0.5 * pi.stroke
    x = y0[L.X]
    v1 = act.chamber_1.dead_volume + pi.area_1 * (half + x)
    v2 = act.chamber_2.dead_volume + pi.area_2 * (half - x)
    if act.accumulator_1 is not None:
        v1 += act.accumulator_1.area * y0[L.XA1]
    if act.accumulator_2 is not None:
        v2 += act.accumulator_2.area * y0[L.XA2]
    return v1, v2


def fluid_capacitances(act: Actuator, y0: np.ndarray) -> tuple[float, float]:
    v1, v2 = chamber_volumes(act, y0)
    beta = act.fluid.bulk_modulus
    c1 = act.chamber_1.capacitance if act.chamber_1.capacitance is not None else v1 / beta
    c2 = act.chamber_2.capacitance if act.chamber_2.capacitance is not None else v2 / beta
    return c1, c2


def omega_quasi_static(act: Actuator, y0: np.ndarray) -> float:
    """omega_h^2 = (A1^2/C1 + A2^2/C2)/M, with an accumulator's A_acc^2/K added to C."""
    c1, c2 = fluid_capacitances(act, y0)
    if act.accumulator_1 is not None:
        c1 += act.accumulator_1.area ** 2 / act.accumulator_1.stiffness
    if act.accumulator_2 is not None:
        c2 += act.accumulator_2.area ** 2 / act.accumulator_2.stiffness
    m = act.piston.mass + act.load.mass
    return math.sqrt((act.piston.area_1 ** 2 / c1 + act.piston.area_2 ** 2 / c2) / m)


def linearised_matrix(act: Actuator, y0: np.ndarray) -> np.ndarray:
    """Hand-derived linearisation about the closed-valve equilibrium.

    States z = (x, v, p1, p2, xa1, va1, xa2, va2) (perturbations):
        x'   = v
        M v' = A1 p1 - A2 p2
        C1 p1' = -A1 v - Aa1 va1            (C depends on x, xa, but multiplies p' = 0
        C2 p2' = +A2 v - Aa2 va2             at equilibrium, so it is frozen)
        xa_i' = va_i
        Ma_i va_i' = Aa_i p_i - K_i xa_i - B_i va_i
    """
    pi = act.piston
    m = pi.mass + act.load.mass
    c1, c2 = fluid_capacitances(act, y0)
    j = np.zeros((8, 8))
    j[0, 1] = 1.0
    j[1, 2] = pi.area_1 / m
    j[1, 3] = -pi.area_2 / m
    j[2, 1] = -pi.area_1 / c1
    j[3, 1] = pi.area_2 / c2
    for acc, ip, ix, c in ((act.accumulator_1, 2, 4, c1), (act.accumulator_2, 3, 6, c2)):
        if acc is None:
            # a rigid wall: decouple the two unused states with real, decaying eigenvalues so
            # that they can never be mistaken for an oscillatory mode
            j[ix, ix] = j[ix + 1, ix + 1] = -1.0
            continue
        j[ip, ix + 1] = -acc.area / c
        j[ix, ix + 1] = 1.0
        j[ix + 1, ip] = acc.area / acc.mass
        j[ix + 1, ix] = -acc.stiffness / acc.mass
        j[ix + 1, ix + 1] = -acc.damping / acc.mass
    return j


def oscillatory_eigs(act: Actuator, y0: np.ndarray) -> np.ndarray:
    ev = np.linalg.eigvals(linearised_matrix(act, y0))
    w = np.sort(ev[ev.imag > 1e-6].imag)
    return w


def free_oscillation_frequency(act: Actuator, y0: np.ndarray, omega_guess: float, n_periods: int = 12,
                               skip_periods: int = 2) -> float:
    """Integrate the full nonlinear model from y0 (small initial velocity) and measure
    the angular frequency from the zero crossings of the velocity.

    Velocity crossings of a (possibly damped) single mode are spaced exactly pi/omega_d;
    the first ``skip_periods`` are dropped so that any fast, damped accumulator mode has
    died out.
    """
    p = assembly.pack(act)
    tab = np.ascontiguousarray(Experiment().command_table(act.piston.initial_position)[0], dtype=float)
    t_end = n_periods * 2 * math.pi / omega_guess
    t_out = np.linspace(0.0, t_end, 400 * n_periods + 1)
    imp = assembly.implicit_states(act)
    scale = assembly.state_scales(act)
    exl = assembly.explicit_states(act) if hasattr(assembly, "explicit_states") else None
    rtol = 1e-10
    y_out = np.full((t_out.size, L.N_STATES), np.nan)
    status, t_last, _, stats = call_integrate(p, tab, y0, t_out, np.array([0.0, t_end]), imp, rtol,
                                              rtol * 1e-2 * scale, scale, 1e-7, math.inf, 2_000_000, y_out, exl=exl)
    assert status == rodas.SUCCESS, f"integration failed at t = {t_last}"
    v = y_out[:, L.V]
    # the valves are really shut: no flow ever reached the chambers
    assert np.all(y_out[:, L.VOL_IN1] == 0.0) and np.all(y_out[:, L.VOL_IN2] == 0.0)
    k0 = np.searchsorted(t_out, skip_periods * 2 * math.pi / omega_guess)
    t, v = t_out[k0:], v[k0:]
    i = np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
    tc = t[i] - v[i] * (t[i + 1] - t[i]) / (v[i + 1] - v[i])
    assert tc.size >= 2 * (n_periods - skip_periods) - 2
    return math.pi * (tc.size - 1) / (tc[-1] - tc[0])


# default geometry: 32/20 mm double rod, 100 mm stroke, 5 cm^3 dead volume
A_SYM = 4.901e-4
STROKE = 0.1
DEAD = 5e-6
MASS = 20.5

# accumulator light enough that its own mode is far (>= 30x) above omega_h, lightly damped
# so that it dies out within the skipped periods
ACC_LIGHT = Accumulator(area=1e-4, mass=1e-4, damping=2.0, stiffness=2e5)


@pytest.mark.parametrize(
    "label, a2, x0, acc",
    [
        ("symmetric mid-stroke", A_SYM, 0.0, None),
        ("single-rod A2=A1/2 off-centre", 0.5 * A_SYM, 0.02, None),
        ("symmetric + accumulators", A_SYM, 0.0, ACC_LIGHT),
        ("single-rod off-centre + accumulators", 0.5 * A_SYM, 0.02, ACC_LIGHT),
    ],
)
def test_hydraulic_natural_frequency(label: str, a2: float, x0: float, acc: Accumulator | None) -> None:
    act = closed_valve_actuator(A_SYM, a2, STROKE, DEAD, MASS, acc=acc, x0=x0)
    y0 = equilibrium_state(act, v0=1e-3)
    w_qs = omega_quasi_static(act, y0)
    w_eig = oscillatory_eigs(act, y0)
    w_meas = free_oscillation_frequency(act, y0, w_qs)
    if acc is None:
        # two-state fluid spring: the eigenvalue is the closed form exactly
        assert w_eig[0] == pytest.approx(w_qs, rel=1e-9)
        assert w_meas == pytest.approx(w_qs, rel=1e-6), label
    else:
        # the accumulator's own mode must be far above for the quasi-static formula
        assert w_eig[-1] / w_eig[0] >= 30.0
        assert w_meas == pytest.approx(w_qs, rel=1e-2), label
        assert w_meas == pytest.approx(w_eig[0], rel=1e-5), label
    # a correct model differs from the rigid-wall value when accumulators are present
    if acc is not None:
        rigid = omega_quasi_static(dataclasses.replace(act, accumulator_1=None, accumulator_2=None), y0)
        assert w_meas < 0.9 * rigid


def test_symmetric_mid_stroke_merritt_form() -> None:
    """Symmetric cylinder at mid-stroke: omega_h = sqrt(4 beta A^2 / (Vt M)) (Merritt)."""
    act = closed_valve_actuator(A_SYM, A_SYM, STROKE, DEAD, MASS)
    y0 = equilibrium_state(act, v0=1e-3)
    vt = 2 * (DEAD + A_SYM * STROKE / 2)
    w_th = math.sqrt(4 * act.fluid.bulk_modulus * A_SYM ** 2 / (vt * MASS))
    assert free_oscillation_frequency(act, y0, w_th) == pytest.approx(w_th, rel=1e-6)


def test_natural_frequency_paper_capacitance_form() -> None:
    """Paper's constant C_F: omega^2 = (A1^2/C1 + A2^2/C2)/M, independent of position."""
    cf = 2.0e-14
    act = closed_valve_actuator(A_SYM, 0.6 * A_SYM, STROKE, DEAD, MASS, cap=cf, x0=-0.03)
    y0 = equilibrium_state(act, v0=1e-3)
    w_th = math.sqrt((A_SYM ** 2 / cf + (0.6 * A_SYM) ** 2 / cf) / MASS)
    assert free_oscillation_frequency(act, y0, w_th) == pytest.approx(w_th, rel=1e-6)


@pytest.mark.parametrize("form", ["dead volume", "paper C_F"])
def test_esposito_example(form: str) -> None:
    """Esposito, Ex. 17 (SI): A = 32.3 cm^2, beta = 1200 MPa, V = 819 cm^3 per side,
    M = 450 kg: omega_h = A sqrt(2 beta / (V M)) = 260.6 rad/s."""
    a, beta, vol, m = 32.3e-4, 1200e6, 819e-6, 450.0
    stroke = 0.2
    if form == "dead volume":
        dead = vol - a * stroke / 2  # each chamber holds 819 cm^3 at mid-stroke
        cap = None
    else:
        dead = 1e-6
        cap = vol / beta
    act = closed_valve_actuator(a, a, stroke, dead, m, cap=cap)
    act = act.replace(fluid=dataclasses.replace(act.fluid, bulk_modulus=beta))
    y0 = equilibrium_state(act, v0=1e-3)
    w = free_oscillation_frequency(act, y0, 260.6)
    assert w == pytest.approx(260.6, rel=1e-2)
    assert w == pytest.approx(a * math.sqrt(2 * beta / (vol * m)), rel=1e-6)


# ============================================================================ fluid volume balance


def test_fluid_volume_balance_paper_form() -> None:
    """Volume conservation with constant C_F and cross-piston leakage.

    Integrating C1 p1' = q_in1 - q_leak - A1 v - Aa1 va1 (cavitation factor 1):
        volume_in_1 = A1 dx + Aa1 dxa1 + C1 dp1 + volume_leak
    and C2 p2' = q_in2 + q_leak + A2 v - Aa2 va2:
        volume_in_2 = -A2 dx + Aa2 dxa2 + C2 dp2 - volume_leak
    """
    c1, c2 = 3e-14, 2e-14
    act = Actuator(
        chamber_1=Chamber(capacitance=c1),
        chamber_2=Chamber(capacitance=c2),
        piston=Piston(leakage_coefficient=5e-12),
    )
    r = simulate(act, Step(amplitude=0.01, duration=0.1, sample_time=1e-4))
    # cavitation factor is exactly 1 only well above the vapour pressure
    pv, w = act.fluid.vapour_pressure, act.fluid.cavitation_width
    assert min(r["p1"].min(), r["p2"].min()) > pv + 40 * w
    pi, a1, a2 = act.piston, act.accumulator_1, act.accumulator_2
    d = {k: r[k] - r[k][0] for k in ("x", "xa1", "xa2", "p1", "p2", "volume_in_1", "volume_in_2", "volume_leak")}
    assert np.abs(d["volume_leak"]).max() > 1e-8  # leakage really is exercised
    side1 = pi.area_1 * d["x"] + a1.area * d["xa1"] + c1 * d["p1"] + d["volume_leak"]
    side2 = -pi.area_2 * d["x"] + a2.area * d["xa2"] + c2 * d["p2"] - d["volume_leak"]
    for vin, rhs in ((d["volume_in_1"], side1), (d["volume_in_2"], side2)):
        ref = np.abs(vin).max()
        assert ref > 1e-6  # the step really moves fluid
        assert np.abs(vin - rhs).max() <= 1e-6 * ref


# ============================================================================ physical initial state


def test_initial_state_that_cannot_be_held_is_refused() -> None:
    """Holding a 5e5 N/m load spring 45 mm off its rest point needs 22.5 kN of retracting force;
    the most the cylinder can give is (Ps2 - pa) A2 - (p_vap - pa) A1 = 7.9 kN (full supply on
    side 2, chamber 1 at the vapour floor). No steady state exists with physical pressures:
    the model must refuse with SteadyStateError rather than start from a negative absolute
    pressure."""
    act = Actuator(piston=Piston(initial_position=-0.045), load=Load(stiffness=5e5))
    s, pi, pa, pv = act.supply, act.piston, act.fluid.ambient_pressure, act.fluid.vapour_pressure
    f_max = (s.supply_pressure_2 - pa) * pi.area_2 - (pv - pa) * pi.area_1
    assert 5e5 * 0.045 > 2.5 * f_max
    with pytest.raises(assembly.SteadyStateError, match="steady"):
        simulate(act, Step(duration=0.01, sample_time=1e-3))
    # and just inside the limit (80 % of it) it starts, with physical pressures
    x_ok = -0.8 * f_max / 5e5
    r = simulate(act.with_values(**{"piston.initial_position": x_ok}), Step(duration=0.01, sample_time=1e-3))
    for key in ("p1", "p2"):
        assert pv < r[key][0] <= max(s.supply_pressure_1, s.supply_pressure_2)


# ============================================================================ energy, valve dynamics, imposed motion


def test_energy_rates_in_no_load_motion() -> None:
    """Steady no-load motion, double rod, p1 = p2 = (Ps + Pr)/2, flow q = A v:
    supply power (gauge) = (Ps - pa) q, each metering edge throttles (Ps - Pr)/2 * q."""
    act = Actuator(
        piston=Piston(viscous_friction=0.0, coulomb_friction=0.0, initial_position=-0.045, mass=0.5),
        load=Load(mass=0.0, damping=1.0, stiffness=0.0),
        accumulator_1=None,
        accumulator_2=None,
        valves=Valves(leakage_area=0.0),
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0),
    )
    r = simulate(act, Step(amplitude=1.0, duration=0.17, sample_time=1e-4))
    sel = np.nonzero((np.abs(r["x"]) < 0.02) & (r.t > 0.02))[0]
    i0, i1 = sel[0], sel[-1]
    dt = r.t[i1] - r.t[i0]
    s, f, sp = act.supply, act.fluid, act.spool
    ps, pr, pa = s.supply_pressure_1, s.return_pressure_2, f.ambient_pressure
    q = act.valves.discharge_coefficient * sp.area_gradient * sp.max_stroke * math.sqrt((ps - pr) / f.density)
    rate = {k: (r[k][i1] - r[k][i0]) / dt for k in ("energy_supply", "energy_throttle_s1", "energy_throttle_r2",
                                                   "energy_throttle_r1", "energy_throttle_s2")}
    assert rate["energy_supply"] == pytest.approx((ps - pa) * q, rel=1e-3)
    assert rate["energy_throttle_s1"] == pytest.approx(0.5 * (ps - pr) * q, rel=1e-3)
    assert rate["energy_throttle_r2"] == pytest.approx(0.5 * (ps - pr) * q, rel=1e-3)
    assert abs(rate["energy_throttle_r1"]) < 1e-9 and abs(rate["energy_throttle_s2"]) < 1e-9


@pytest.mark.parametrize("order", [1, 2])
def test_servovalve_step_response(order: int) -> None:
    """Saturated command from t = 0 (u = 1): the spool follows the servovalve's unit-step
    response towards x_max: 1st order 1 - exp(-t/T); 2nd order
    1 - exp(-z wn t) (cos wd t + z/sqrt(1 - z^2) sin wd t)."""
    from hydroact import Servovalve

    sv = Servovalve(order=order, time_constant=3e-3, natural_frequency=2 * math.pi * 100.0, damping_ratio=0.5)
    act = Actuator(servovalve=sv, load=Load(stiffness=0.0), accumulator_1=None, accumulator_2=None)
    r = simulate(act, Step(amplitude=0.5, duration=0.025, sample_time=1e-4))
    assert np.all(r["valve_command"] == 1.0)  # saturated throughout
    t = r.t
    if order == 1:
        unit = 1.0 - np.exp(-t / sv.time_constant)
    else:
        z, wn = sv.damping_ratio, sv.natural_frequency
        wd = wn * math.sqrt(1 - z * z)
        unit = 1.0 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    xs = act.spool.max_stroke
    assert np.max(np.abs(r["valve_s1"] - xs * unit)) < 1e-5 * xs


def test_disturbance_imposed_motion() -> None:
    """The load follows v = V sin^2(pi (t - t0)/T): x = x0 + V ((t-t0)/2 - T/(4 pi) sin(2 pi (t-t0)/T)),
    ending displaced by V T / 2."""
    exp = Disturbance(peak_velocity=0.1, pulse_duration=0.05, start_time=0.02, duration=0.1, sample_time=1e-4)
    r = simulate(Actuator(), exp)
    tau = np.clip(r.t - exp.start_time, 0.0, exp.pulse_duration)
    x_th = r["x"][0] + exp.peak_velocity * (tau / 2 - exp.pulse_duration / (4 * math.pi)
                                             * np.sin(2 * math.pi * tau / exp.pulse_duration))
    assert np.max(np.abs(r["x"] - x_th)) < 1e-6 * exp.peak_velocity * exp.pulse_duration
    assert r["x"][-1] - r["x"][0] == pytest.approx(exp.peak_velocity * exp.pulse_duration / 2, rel=1e-6)
    v_th = np.where((r.t > exp.start_time) & (r.t < exp.start_time + exp.pulse_duration),
                    exp.peak_velocity * np.sin(math.pi * tau / exp.pulse_duration) ** 2, 0.0)
    # v's absolute tolerance is rtol x 0.1 m/s = 1e-7 m/s; outputs between steps come from the solver's
    # continuous extension, whose error is controlled to about that tolerance (1.3e-7 measured), not below it
    assert np.max(np.abs(r["v"] - v_th)) < 2e-6 * exp.peak_velocity


# ============================================================================ initial steady state, cavitation floor


@pytest.mark.parametrize("f_ext, x0", [(0.0, 0.0), (500.0, 0.01), (-800.0, -0.005)])
def test_initial_steady_state_force_balance(f_ext: float, x0: float) -> None:
    """At t = 0 the piston is at rest: (p1 - pa) A1 - (p2 - pa) A2 = K_L x - F_ext, and the
    accumulators sit at their static deflections."""
    act = Actuator(piston=Piston(external_force=f_ext, initial_position=x0))
    r = simulate(act, Step(duration=0.002, sample_time=1e-3))
    pi, pa = act.piston, act.fluid.ambient_pressure
    f_hyd = (r["p1"][0] - pa) * pi.area_1 - (r["p2"][0] - pa) * pi.area_2
    assert r["v"][0] == pytest.approx(0.0, abs=1e-12)
    # the friction force at rest is zero (v = 0), so the hydraulic force holds spring and F_ext
    assert f_hyd == pytest.approx(act.load.stiffness * r["x"][0] - f_ext, rel=1e-6, abs=1e-6)
    assert r["force_actuator"][0] == pytest.approx(f_hyd, rel=1e-12, abs=1e-9)
    # proportional control: the position stays within a valve-opening's worth of the command
    assert abs(r["x"][0] - x0) < 1.0 / act.controller.kp


def test_absolute_pressure_never_negative_under_cavitation() -> None:
    act = Actuator()
    for v in (0.5, 1.0):
        r = simulate(act, Disturbance(peak_velocity=v, pulse_duration=0.02))
        # the pressure reaches the cavitation floor (the pulse draws more than the valves supply)
        assert min(r["p1"].min(), r["p2"].min()) < act.fluid.vapour_pressure + act.fluid.cavitation_width
        # ... but never goes below it (a hair of integration error allowed)
        assert min(r["p1"].min(), r["p2"].min()) >= act.fluid.vapour_pressure - 1.0


# ============================================================================ independent-area gain bound


@pytest.mark.parametrize("dps", [2.8, 2.8e5])
def test_flow_matched_gain_bound_does_not_depend_on_units(dps: float) -> None:
    """Flow matching a_r = a_s r g(dp_s/dp_r), g = min(sqrt(q), limit): with the return drop
    reversed (p1 below the return pressure) the ratio is unbounded and g is the limit,
    however small the supply drop is in pascals (a 1 Pa floor once gave sqrt(2.8) here)."""
    from hydroact import IndependentAreaController
    from hydroact.model.control_laws import independent_areas

    act = Actuator(controller=IndependentAreaController(law="flow_matched", ratio_limit=4.0))
    p = assembly.pack(act)
    s = act.supply
    u = -0.2  # retract: supply 2 in, return 1 out
    p2 = s.supply_pressure_2 - dps
    p1 = s.return_pressure_1 - 2e5
    a_s1, a_r1, a_s2, a_r2 = independent_areas(u, p1, p2, p)
    amax = act.independent_valves.resolved(act.spool)
    assert a_s1 == 0.0 and a_r2 == 0.0
    assert a_s2 == pytest.approx(abs(u) * amax[2], rel=1e-12)
    r = act.piston.area_1 / act.piston.area_2
    assert a_r1 == pytest.approx(min(a_s2 * r * 4.0, amax[1]), rel=1e-12)


# ============================================================================ per-side pressures, both directions

# unequal supplies and returns per side, all four different, and a single-rod cylinder
PS1, PS2, PR1, PR2 = 16e6, 11e6, 0.4e6, 0.9e6
A_BORE = math.pi / 4 * 0.032**2
A_ANNULUS = math.pi / 4 * (0.032**2 - 0.020**2)


def _per_side_actuator(**piston: float) -> Actuator:
    from hydroact import Supply

    r = A_ANNULUS / A_BORE
    return Actuator(
        supply=Supply(supply_pressure_1=PS1, supply_pressure_2=PS2, return_pressure_1=PR1, return_pressure_2=PR2),
        piston=Piston(area_1=A_BORE, area_2=A_ANNULUS, viscous_friction=0.0, coulomb_friction=0.0, **piston),
        accumulator_1=None,
        accumulator_2=None,
        valves=Valves(leakage_area=0.0),
        spool=Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0, side2_gradient_ratio=r),
    )


@pytest.mark.parametrize("direction", [1, -1], ids=["extend", "retract"])
def test_stall_force_per_side(direction: int) -> None:
    """Stall against a stiff spring. Extending, chamber 1 sees only its open supply edge
    (p1 -> Ps1) and chamber 2 only its return edge (p2 -> Pr2): F = (Ps1 - pa) A1 - (Pr2 - pa) A2.
    Retracting, the mirror: F = (Pr1 - pa) A1 - (Ps2 - pa) A2. Swapping any two of the four
    pressures changes the force by >= 0.5 kN (> 5 %)."""
    # a 1e-13 m^2 leakage area fixes the initial pressures of the critically lapped spool;
    # against the 2.7 mm^2 open edge it moves the stall pressures by ~(1e-13/2.7e-6)^2
    act = _per_side_actuator().replace(load=Load(mass=20.0, damping=5e3, stiffness=1e7),
                                       valves=Valves(leakage_area=1e-13))
    r = simulate(act, Step(amplitude=0.5 * direction, duration=0.2, sample_time=1e-3))
    pa = act.fluid.ambient_pressure
    if direction > 0:
        f_th = (PS1 - pa) * A_BORE - (PR2 - pa) * A_ANNULUS
        p_th = (PS1, PR2)
    else:
        f_th = (PR1 - pa) * A_BORE - (PS2 - pa) * A_ANNULUS
        p_th = (PR1, PS2)
    assert r["p1"][-1] == pytest.approx(p_th[0], rel=1e-5)
    assert r["p2"][-1] == pytest.approx(p_th[1], rel=1e-5)
    assert r["force_actuator"][-1] == pytest.approx(f_th, rel=1e-5)
    assert r["x"][-1] == pytest.approx(f_th / act.load.stiffness, rel=1e-4)


@pytest.mark.parametrize("direction", [1, -1], ids=["extend", "retract"])
def test_no_load_velocity_per_side(direction: int) -> None:
    """Steady no-load motion of a single-rod cylinder (A2 = r A1) with matched edges (side-2
    gradient r w) and unequal supplies. Flows A1 v and A2 v through areas a and r a make the
    two metering drops equal, dP; force balance (p1 - pa) A1 = (p2 - pa) A2 then gives
    extending (p1 = Ps1 - dP, p2 = Pr2 + dP):  dP = (Ps1 - pa - r (Pr2 - pa)) / (1 + r),
    retracting (p2 = Ps2 - dP, p1 = Pr1 + dP): dP = (r (Ps2 - pa) - (Pr1 - pa)) / (1 + r),
    and |v| = Cd a sqrt(2 dP / rho) / A1. Small effects (< 1e-4) as in test_no_load_velocity."""
    act = _per_side_actuator(initial_position=-0.045 * direction, mass=0.5).replace(
        load=Load(mass=0.0, damping=1.0, stiffness=0.0))
    res = simulate(act, Step(amplitude=direction * 1.0, duration=0.17, sample_time=1e-4))
    sel = (np.abs(res["x"]) < 0.02) & (res.t > 0.02)
    assert sel.sum() > 100
    pa, rho, cd = act.fluid.ambient_pressure, act.fluid.density, act.valves.discharge_coefficient
    r = A_ANNULUS / A_BORE
    if direction > 0:
        dp = (PS1 - pa - r * (PR2 - pa)) / (1 + r)
        p_th = (PS1 - dp, PR2 + dp)
    else:
        dp = (r * (PS2 - pa) - (PR1 - pa)) / (1 + r)
        p_th = (PR1 + dp, PS2 - dp)
    v_th = direction * cd * act.spool.area_gradient * act.spool.max_stroke * math.sqrt(2 * dp / rho) / A_BORE
    assert np.max(np.abs(res["v"][sel] / v_th - 1.0)) < 1e-4
    for key, p in zip(("p1", "p2"), p_th):
        assert np.max(np.abs(res[key][sel] - p)) < 2e-4 * p, key


def test_blocked_asymmetric_cylinder_steady_pressures() -> None:
    """A blocked cylinder with the spool at null (kp = 0): no flow passes the piston, so each
    chamber is the junction of its own two edges in series, q(a_s, Ps - p) = q(a_r, p - Pr),
    with each edge's underlap times its gradient plus the leakage area, whatever the piston
    areas. For the turbulent law that is a_s^2 (Ps - p) = a_r^2 (p - Pr), i.e.
    p = (a_s^2 Ps + a_r^2 Pr) / (a_s^2 + a_r^2); the regularised law (p_lam = 1e4 Pa) moves it
    by ~1e-5, so the root of the regularised balance is solved for here (brentq). The load
    spring then carries the hydraulic force plus the external force."""
    from scipy.optimize import brentq
    laps = (-3e-6, -1e-6, -2e-6, -4e-6)
    act = _per_side_actuator(external_force=-250.0).replace(
        spool=Spool(lap_supply_1=laps[0], lap_return_1=laps[1], lap_supply_2=laps[2], lap_return_2=laps[3],
                    side2_gradient_ratio=0.7),
        valves=Valves(leakage_area=2e-11),
        load=Load(mass=5.0, damping=100.0, stiffness=1e9),
        controller=FixedAreaController(kp=0.0),
    )
    res = simulate(act, Step(amplitude=0.01, duration=0.02, sample_time=1e-3))
    w1 = act.spool.area_gradient
    w2 = 0.7 * w1
    leak = act.valves.leakage_area
    a = (w1 * -laps[0] + leak, w1 * -laps[1] + leak, w2 * -laps[2] + leak, w2 * -laps[3] + leak)
    p1_turb = (a[0] ** 2 * PS1 + a[1] ** 2 * PR1) / (a[0] ** 2 + a[1] ** 2)
    p2_turb = (a[2] ** 2 * PS2 + a[3] ** 2 * PR2) / (a[2] ** 2 + a[3] ** 2)
    plam = act.valves.laminar_pressure

    def q(area: float, dp: float) -> float:  # docs/model.md; Cd sqrt(2/rho) cancels
        return area * dp / (dp * dp + plam * plam) ** 0.25

    p1 = brentq(lambda p: q(a[0], PS1 - p) - q(a[1], p - PR1), PR1, PS1, xtol=1e-6, rtol=1e-15)
    p2 = brentq(lambda p: q(a[2], PS2 - p) - q(a[3], p - PR2), PR2, PS2, xtol=1e-6, rtol=1e-15)
    assert p1 == pytest.approx(p1_turb, rel=1e-4) and p2 == pytest.approx(p2_turb, rel=1e-4)
    pa = act.fluid.ambient_pressure
    f_hyd = (p1 - pa) * A_BORE - (p2 - pa) * A_ANNULUS
    for k in (0, -1):  # at the start and after the (ignored) step command
        assert res["p1"][k] == pytest.approx(p1, rel=1e-8)
        assert res["p2"][k] == pytest.approx(p2, rel=1e-8)
        assert res["x"][k] == pytest.approx((f_hyd - 250.0) / 1e9, rel=1e-6)


def test_valves_closed_disturbance_force_is_the_hydraulic_spring() -> None:
    """Valves shut (overlapped spool, kp = 0), constant capacitances C1, C2, no accumulators:
    an imposed displacement dx compresses the fluid, dp1 = -A1 dx / C1, dp2 = A2 dx / C2, so
    F_hyd - F_hyd(t0) = -k_h dx with k_h = A1^2/C1 + A2^2/C2. The sin^2 pulse moves the load by
    V ((t - t0)/2 - T/(4 pi) sin(2 pi (t - t0)/T)); the largest change over the pulse is at its
    end: max_disturbance_force = k_h V T / 2. A tiny leakage area (1e-14 m^2) fixes the
    initial pressures; its flow over the pulse is < 1e-6 of A dx."""
    from hydroact import metrics

    c1, c2 = 1.0e-12, 0.7e-12
    act = _per_side_actuator(leakage_coefficient=0.0).replace(
        chamber_1=Chamber(capacitance=c1), chamber_2=Chamber(capacitance=c2),
        spool=Spool(lap_supply_1=1e-4, lap_return_1=1e-4, lap_supply_2=1e-4, lap_return_2=1e-4),
        valves=Valves(leakage_area=1e-14),
        controller=FixedAreaController(kp=0.0),
    )
    exp = Disturbance(peak_velocity=-0.06, pulse_duration=0.04, start_time=0.013, duration=0.08, sample_time=1e-4)
    res = simulate(act, exp)
    k_h = A_BORE**2 / c1 + A_ANNULUS**2 / c2
    f_th = k_h * abs(exp.peak_velocity) * exp.pulse_duration / 2
    assert metrics.max_disturbance_force(res) == pytest.approx(f_th, rel=1e-5)
    assert metrics.max_disturbance_force(res, window="all") == pytest.approx(f_th, rel=1e-5)
    tau = np.clip(res.t - exp.start_time, 0.0, exp.pulse_duration)
    T = exp.pulse_duration
    dx = exp.peak_velocity * (tau / 2 - T / (4 * math.pi) * np.sin(2 * math.pi * tau / T))
    f0 = res["force_actuator"][0]
    assert np.max(np.abs(res["force_actuator"] - (f0 - k_h * dx))) < 1e-5 * f_th
