"""The describing-function view of Coulomb friction (hydroact.linear.friction) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hydroact as h
from hydroact.linear import friction_verdict, linear_model
from hydroact.linear.friction import coulomb_equivalent_damping, damping_to_boundary
from hydroact.physics import friction_force

#: Position feedback alone (kp = 200 1/m, no pressure feedback, no integral) with lightly damped accumulators
#: (40 N s/m): the hydraulic mode has little damping but the viscous friction's and the load's, and the
#: friction-free loop is unstable (5.0 1/s at 85 Hz).
BARE = {"controller.kp": 200.0, "controller.ki": 0.0, "controller.pressure_gain": 0.0, "accumulators.damping": 40.0}


def _bare(**values: float) -> h.Actuator:
    return h.Actuator().with_values(**BARE, **values)


@pytest.mark.parametrize("amplitude", [0.01, 0.1, 1.0])
def test_equivalent_damping_is_the_first_harmonic_of_the_friction_force(amplitude: float) -> None:
    # a sine of velocity through the model's own friction law (smoothing 1e-3 of the amplitude):
    # the in-phase first harmonic over the velocity amplitude is the equivalent damper
    fc, w = 20.0, 2 * math.pi * 50.0
    t = np.linspace(0.0, 2 * math.pi / w, 20001)[:-1]
    v = amplitude * np.sin(w * t)
    f = np.array([friction_force(float(x), 0.0, fc, fc, 0.01, 1e-3 * amplitude) for x in v])
    b1 = 2.0 * np.mean(f * np.sin(w * t))
    assert b1 / amplitude == pytest.approx(coulomb_equivalent_damping(fc, amplitude), rel=2e-3)
    assert coulomb_equivalent_damping(fc, amplitude) == pytest.approx(4 * fc / (math.pi * amplitude), rel=1e-12)


@pytest.mark.parametrize("m, k, c0", [(2.0, 800.0, 5.0), (20.5, 5e5, 300.0), (0.1, 1e7, 1e-2)])
def test_negative_damping_mass_spring_needs_exactly_its_missing_damping(m: float, k: float, c0: float) -> None:
    # m x'' + (dc - c0) x' + k x = 0 is on the boundary at dc = c0, oscillating at sqrt(k/m)
    dc, w = damping_to_boundary(lambda dc: np.array([[0.0, 1.0], [-k / m, (c0 - dc) / m]]))
    assert dc == pytest.approx(c0, rel=1e-6)
    assert w == pytest.approx(math.sqrt(k / m), rel=1e-6)
    fc = 15.0
    v_star = 4 * fc / (math.pi * dc)  # velocity amplitude at which friction's damper equals c0
    assert v_star == pytest.approx(4 * fc / (math.pi * c0), rel=1e-6)


def test_boundary_search_reports_stable_and_hopeless_systems() -> None:
    stable = np.array([[0.0, 1.0], [-100.0, -1.0]])
    assert damping_to_boundary(lambda dc: stable) == (0.0, pytest.approx(math.sqrt(100.0 - 0.25)))
    # a growing real mode that no damping touches
    dc, w = damping_to_boundary(lambda dc: np.array([[1.0, 0.0], [0.0, -dc]]))
    assert math.isnan(dc) and math.isnan(w)


def test_actuator_verdict_equals_a_configured_viscous_friction_at_the_boundary() -> None:
    # independent check: configure the missing damping as viscous friction and read the eigenvalues
    act = _bare()
    fv = friction_verdict(linear_model(act))
    assert not fv.stable_without_friction and fv.coulomb_force == act.piston.coulomb_friction
    b = act.piston.viscous_friction
    for factor, stable in ((0.99, False), (1.01, True)):
        probe = act.with_values(**{"piston.viscous_friction": b + factor * fv.damping_needed})
        ev = np.linalg.eigvals(linear_model(probe).matrices("closed")[0])
        assert (ev.real.max() < 0.0) == stable, factor
    assert fv.velocity_amplitude == pytest.approx(4 * 20.0 / (math.pi * fv.damping_needed), rel=1e-12)
    assert fv.position_amplitude == pytest.approx(fv.velocity_amplitude / fv.frequency, rel=1e-12)
    assert "stable only through friction" in fv.text and f"below {fv.position_amplitude * 1e3:.3g} mm" in fv.text


def test_verdict_wording_follows_the_cases() -> None:
    damped = _bare(**{"piston.viscous_friction": 2000.0})
    assert friction_verdict(linear_model(damped)).text == "stable without friction"
    bare = _bare(**{"piston.coulomb_friction": 0.0})
    fv = friction_verdict(linear_model(bare))
    assert not fv.stable_without_friction and fv.text.startswith("unstable (no Coulomb friction")
    with pytest.raises(ValueError, match="friction-free"):
        friction_verdict(linear_model(h.Actuator(), friction="regularised"))


def test_friction_slope_is_excluded_by_default_and_regularised_on_request() -> None:
    # the only difference between the two models is the smoothed sign's slope Fc / v_s on the piston
    act = h.Actuator()
    a_ex = linear_model(act).matrices("plant")[0]
    a_rg = linear_model(act, friction="regularised").matrices("plant")[0]
    m = linear_model(act)
    iv = m.state_names.index("v")
    mtot = act.piston.mass + act.load.mass
    slope = act.piston.coulomb_friction / act.piston.friction_velocity
    d = a_rg - a_ex
    assert d[iv, iv] == pytest.approx(-slope / mtot, rel=1e-9)
    d[iv, iv] = 0.0
    assert np.abs(d).max() == 0.0
    assert any(n.startswith("Coulomb/Stribeck friction excluded") for n in m.notes)
    assert any("follows piston.friction_velocity" in n for n in linear_model(act, friction="regularised").notes)


def test_friction_holds_what_the_verdict_says_in_the_nonlinear_model() -> None:
    # critically lapped spool (its null gain is the corner's mean slope at any amplitude) at twice the gain:
    # unstable without dry friction. A velocity kick of 0.3 V* into the rest state dies out with 20 N of
    # Coulomb friction and grows without it, in simulations of the full nonlinear model
    crit = h.Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0)
    base = h.Actuator(spool=crit).with_values(**{**BARE, "controller.kp": 400.0})
    model = linear_model(base)
    fv = friction_verdict(model)
    assert "stable only through friction" in fv.text
    y = model.point.state
    amps = {}
    for fc in (20.0, 0.0):
        init = h.InitialState(mode="given", position=0.0, velocity=0.3 * fv.velocity_amplitude,
                              p1=float(y[2]), p2=float(y[3]))
        act = base.replace(initial=init).with_values(**{"piston.coulomb_friction": fc})
        res = h.simulate(act, h.Step(amplitude=1e-9, duration=0.5, sample_time=1e-4))
        x, t = res["x"], res.t
        amps[fc] = [float(np.ptp(x[(t >= a) & (t < a + 0.05)])) / 2 for a in (0.05, 0.4)]
    held, free = amps[20.0], amps[0.0]
    assert held[1] < 0.01 * held[0]          # friction holds it: the oscillation dies out
    assert free[1] > 2.0 * free[0]           # without friction the same kick grows
