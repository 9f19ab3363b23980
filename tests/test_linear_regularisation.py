"""No linear verdict may move with a regularisation width.

The model smooths four nonsmooth laws for its integrator: the dry friction's sign
(``piston.friction_velocity``), the orifice law near zero drop (``valves.laminar_pressure``),
the cavitation floor (``fluid.cavitation_width``) and the end-stop contacts (their stiffness).
None of these widths is physics, so every verdict of the linear analysis (stable or not, zeta_h,
omega_h, bandwidth, margins, the least damping ratio) must stay put when each moves over two
decades around its default. Configurations: both presets, the default with soft accumulators
(8.15 MPa pushes both onto their 20 mm stops at rest: the contact stiffness is in play), and the
default with independent area control (every valve at its null). Only the public API that predates the friction-free model is used here, so that the same
file can be run against an older tree (where it fails: the friction slope 20 N / 1 mm/s was part
of the model).
"""

from __future__ import annotations

import math

import pytest

import hydroact as h
from hydroact.linear import closed_loop_stability, frequency_analysis, linear_model, stability_scan

CONFIGS = {
    "default": lambda: h.load_config("default")[0],
    "robot_joint": lambda: h.load_config("robot_joint")[0],
    "default, soft accumulators on their stops": lambda: h.load_config("default")[0].with_values(
        **{"accumulators.stiffness": 2e4}),
    "default, independent area control": lambda: h.load_config("default", ["controller.type=independent_area"])[0],
}
WIDTHS = ("piston.friction_velocity", "valves.laminar_pressure", "fluid.cavitation_width",
          "piston.end_stop_stiffness", "accumulators.end_stop_stiffness")
SCALES = (0.1, 10.0)
REL = 0.10


def _width(act: h.Actuator, key: str) -> float:
    sec, _, fld = key.partition(".")
    return float(getattr(getattr(act, "accumulator_1" if sec == "accumulators" else sec), fld))


def _verdicts(act: h.Actuator) -> dict[str, float]:
    s = closed_loop_stability(act)
    out = {"stable": float(s.stable), "min_damping_ratio": s.min_damping_ratio}
    fa = frequency_analysis(linear_model(act))
    out.update({"omega_h": fa.omega_h, "zeta_h": fa.zeta_h})
    if s.stable:  # margins and bandwidth of an unstable loop describe nothing (and are not compared)
        out.update({"bandwidth_3db": fa.bandwidth_3db, "gain_margin": fa.gain_margin,
                    "phase_margin": fa.phase_margin})
    return out


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= REL * max(abs(a), abs(b))


@pytest.mark.parametrize("config", list(CONFIGS))
def test_linear_verdicts_do_not_follow_any_regularisation_width(config: str) -> None:
    base = CONFIGS[config]()
    ref = _verdicts(base)
    moved = []
    for key in WIDTHS:
        for f in SCALES:
            act = base.with_values(**{key: f * _width(base, key)})
            got = _verdicts(act)
            assert got["stable"] == ref["stable"], (key, f, got, ref)
            for name, v in ref.items():
                if not _close(got[name], v):
                    moved.append(f"{key} x{f:g}: {name} {v:.4g} -> {got[name]:.4g}")
    assert not moved, "\n".join(moved)


@pytest.mark.parametrize("config", list(CONFIGS))
def test_scan_verdict_does_not_follow_any_regularisation_width(config: str) -> None:
    base = CONFIGS[config]()
    acts = [base] + [base.with_values(**{key: f * _width(base, key)}) for key in WIDTHS for f in SCALES]
    scan = stability_scan(acts)
    assert len(set(scan.stable.tolist())) == 1
    single = closed_loop_stability(base)  # the compiled scan and the single model are one small-signal model
    assert scan.min_damping_ratio[0] == pytest.approx(single.min_damping_ratio, rel=1e-9, abs=1e-12)
    for i in range(1, len(acts)):
        assert _close(scan.min_damping_ratio[i], scan.min_damping_ratio[0]), (i, scan.min_damping_ratio)


@pytest.mark.parametrize("config", list(CONFIGS))
def test_friction_verdict_does_not_follow_any_regularisation_width(config: str) -> None:
    from hydroact.linear import friction_verdict

    base = CONFIGS[config]()
    ref = friction_verdict(linear_model(base))
    for key in WIDTHS:
        for f in SCALES:
            got = friction_verdict(linear_model(base.with_values(**{key: f * _width(base, key)})))
            assert got.stable_without_friction == ref.stable_without_friction, (key, f)
            assert _close(got.position_amplitude, ref.position_amplitude), (key, f, got, ref)


def test_a_point_inside_a_band_is_refused_not_answered() -> None:
    from hydroact.linear import UndeterminedError

    # near stall the held load needs p2 at the supply: the open supply->2 edge works at a few Pa
    # (position feedback alone: load-pressure feedback would give way before the load is held there)
    act = h.Actuator().with_values(**{"controller.kp": 200.0, "controller.ki": 0.0, "controller.pressure_gain": 0.0,
                                      "piston.external_force": 7.8e3})
    model = linear_model(act)
    assert any("laminar" in u for u in model.undetermined)
    with pytest.raises(UndeterminedError, match="laminar_pressure"):
        closed_loop_stability(act)
    with pytest.raises(UndeterminedError):
        frequency_analysis(model)
    scan = stability_scan([act, h.Actuator()])
    assert not scan.stable[0] and math.isnan(scan.max_real_part[0])
    assert scan.reason[0].startswith("undetermined") and "laminar" in scan.reason[0]
    assert scan.reason[1] is None


def test_friction_free_zeta_h_is_merritts_closed_form() -> None:
    # without accumulators the plant's hydraulic mode is Merritt's: omega_h^2 = 4 beta A^2 / (M Vt) + K_L / M and
    # zeta_h = Kc/A sqrt(beta M / Vt) + B/(4 A) sqrt(Vt / (beta M)), B the viscous and load damping; no trace of
    # the 2e4 N s/m that the smoothed Coulomb sign used to add (it made zeta_h 0.50 here, against 0.010)
    from hydroact.linear import hydraulic_mode, valve_coefficients

    act = h.Actuator(accumulator_1=None, accumulator_2=None)
    model = linear_model(act)
    mode = hydraulic_mode(model)
    pc, area = act.piston, act.piston.area_1
    beta, m = act.fluid.bulk_modulus, pc.mass + act.load.mass
    vt = 2 * (act.chamber_1.dead_volume + area * pc.stroke / 2)
    kc = valve_coefficients(act, 0.0, float(model.point.state[2]), float(model.point.state[3])).kc
    b = pc.viscous_friction + act.load.damping
    assert mode.natural_frequency == pytest.approx(math.sqrt(4 * beta * area**2 / (m * vt) + act.load.stiffness / m),
                                                   rel=0.01)
    zeta = kc / area * math.sqrt(beta * m / vt) + b / (4 * area) * math.sqrt(vt / (beta * m))
    assert mode.damping_ratio == pytest.approx(zeta, rel=0.05)
