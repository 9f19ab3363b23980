"""TOML configuration: presets, round trips, overrides, validation (hydroact.config)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest

import hydroact as h
from hydroact.config import (
    CONFIG_EXPERIMENTS,
    ConfigError,
    config_from_dict,
    load_config,
    parse_override,
    preset_names,
    preset_path,
    read_config,
    to_toml,
)
from hydroact.controllers import IndependentAreaController, IndependentLaw
from hydroact.metrics import METRIC_SPACING


def _roundtrip(act: h.Actuator, exps: dict) -> tuple[h.Actuator, dict]:
    cfg = config_from_dict(tomllib.loads(to_toml(act, exps, "note")))
    return cfg.actuator, cfg.experiments


def test_presets_are_bundled() -> None:
    assert {"default", "robot_joint"} <= set(preset_names())
    for name in preset_names():
        assert preset_path(name).is_file()
        assert read_config(name).source.strip()


def test_default_preset_is_exactly_the_dataclass_defaults() -> None:
    act, exps = load_config("default")
    assert act == dataclasses.replace(h.Actuator(), name=act.name)
    for name, cls in CONFIG_EXPERIMENTS.items():
        assert exps[name] == cls()


def test_default_preset_lists_every_parameter() -> None:
    doc = tomllib.loads(preset_path("default").read_text(encoding="utf-8"))
    act = h.Actuator()
    for sec in h.actuator.SECTIONS:
        comp = getattr(act, sec)
        if comp is None:  # optional hardware, absent by default: only a comment names it
            assert sec in h.actuator.OPTIONAL_SECTIONS and f"# [{sec}] not fitted" in preset_path("default").read_text()
            continue
        for f in dataclasses.fields(comp):
            if f.init and getattr(comp, f.name) is not None:
                assert f.name in doc[sec], f"{sec}.{f.name} missing from default.toml"


def test_robot_joint_preset() -> None:
    act, _ = load_config("robot_joint")
    assert act.spool.side2_gradient_ratio == pytest.approx(act.piston.area_2 / act.piston.area_1, rel=1e-6)
    assert act.piston.area_1 == pytest.approx(math.pi / 4 * 0.016**2, rel=1e-6)
    assert act.piston.area_2 == pytest.approx(math.pi / 4 * (0.016**2 - 0.010**2), rel=1e-6)
    assert act.servovalve.order == 2
    assert act.servovalve.natural_frequency == pytest.approx(2 * math.pi * 250)
    # small manifold accumulators sized for the joint: 5 mm bore pistons with 10 mm of travel
    for acc in (act.accumulator_1, act.accumulator_2):
        assert acc is not None
        assert acc.area == pytest.approx(math.pi / 4 * 0.005**2, rel=0.02)
        assert (acc.travel_min, acc.travel_max) == (0.0, pytest.approx(0.01))
    assert "not a datasheet" in read_config("robot_joint").source


def _fastest_rise(act: h.Actuator, res: h.Result, amplitude: float) -> float:
    """Lower bound of the 10-90 % rise time from volume balance [s].

    The travel 0.8 |A| sweeps 0.8 |A| A_in of the filling chamber (1 extending, 2 retracting).
    That volume comes through its supply edge, at most Cd a_max sqrt(2 (Ps - p_vap)/rho)
    (fully open, the chamber at the vapour floor), or from what the chamber holds: fluid
    compressed to its initial pressure (C (p0 - p_vap)) and, twice over for the overshoot of
    its mass, the accumulator's static deflection above that at the vapour pressure.
    """
    side = 1 if amplitude > 0 else 2
    s, f, v = act.supply, act.fluid, act.valves
    a_in = act.piston.area_1 if side == 1 else act.piston.area_2
    ps = s.supply_pressure_1 if side == 1 else s.supply_pressure_2
    a_max = act.spool.max_areas()[0 if side == 1 else 2]
    if isinstance(act.controller, IndependentAreaController):
        a_max = act.independent_valves.resolved(act.spool)[0 if side == 1 else 2]
    q_max = v.discharge_coefficient * (a_max + v.leakage_area) * math.sqrt(2 * (ps - f.vapour_pressure) / f.density)
    p0 = res[f"p{side}"][0]
    chamber = act.chamber_1 if side == 1 else act.chamber_2
    vol = chamber.dead_volume + a_in * act.piston.stroke  # at most
    stored = (chamber.capacitance or vol / f.bulk_modulus) * (p0 - f.vapour_pressure)
    acc = act.accumulator_1 if side == 1 else act.accumulator_2
    if acc is not None:
        stored += 2 * acc.area * acc.area * (p0 - f.vapour_pressure) / acc.stiffness
    return (0.8 * abs(amplitude) * a_in - stored) / q_max


@pytest.mark.parametrize("preset", ["default", "robot_joint"])
@pytest.mark.parametrize("experiment", ["step", "disturbance"])
def test_presets_simulate(preset: str, experiment: str) -> None:
    """Every preset metric equals the independent reference implementation's (bench/reference,
    rtol 1e-10) with hydroact at its default rtol 1e-6, and a step is no faster than volume
    balance allows. No threshold comes from an earlier run of the code. Throttle energies
    and the supply energy get 5e-3: where a chamber cavitates (the default disturbance, the
    robot joint's disturbance with its accumulators) rtol 1e-6 leaves energy_throttle_r1
    1.6e-3 and energy_supply 8e-5 off (1e-8: 1e-6 and 2e-7 off)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from reference import simulate_reference

    act, exps = load_config(preset)
    exp = exps[experiment]
    res = h.simulate(act, exp)
    m = res.metrics()
    # the reference sampled as finely as hydroact's metric grid: both read their metrics at one resolution
    fine = dataclasses.replace(exp, sample_time=min(exp.sample_time, METRIC_SPACING))
    ref = simulate_reference(act, fine, rtol=1e-10).metrics()
    for k, v in m.items():
        if k in ("settling_time", "peak_time"):
            if k == "settling_time" or m["overshoot"] > 0.5:  # argmax of a flat top: ill-conditioned
                assert v == pytest.approx(ref[k], abs=1.0001 * exp.sample_time), k
        elif k == "steady_state_error":
            assert v == pytest.approx(ref[k], rel=1e-5, abs=1e-9), k
        elif k == "overshoot":
            assert v == pytest.approx(ref[k], rel=1e-5, abs=1e-4), k
        elif k.startswith("energy_"):
            assert v == pytest.approx(ref[k], rel=5e-3, abs=1e-4), k
        else:
            assert v == pytest.approx(ref[k], rel=1e-5), k
    if experiment == "step":
        assert m["rise_time"] >= _fastest_rise(act, res, exp.amplitude) > 0.0
    else:
        assert m["max_disturbance_force"] > 0.0


def _variants() -> list[h.Actuator]:
    base = h.Actuator()
    return [
        base,
        load_config("robot_joint")[0],
        base.replace(accumulator_1=None, name='quotes "and" unicode µ'),
        base.replace(controller=IndependentAreaController(kp=321.5, law=IndependentLaw.FLOW_MATCHED, ratio_limit=2.5)),
        base.with_values(**{"chamber_1.capacitance": 3.3e-15, "accumulator_2.travel_min": -1.234e-3,
                            "accumulator_2.travel_max": 0.0021, "independent_valves.max_area_supply_1": 2.2e-6,
                            "fluid.ambient_pressure": 101325.0, "supply.supply_pressure_2": 20684271.879505083,
                            "piston.area_1": 1 / 3 * 1e-3, "servovalve.natural_frequency": 1234.5678}),
        base.replace(accumulator_1=h.GasAccumulator(thermal_time_constant=2.0, max_fluid_volume=1 / 3 * 1e-4),
                     relief_2=h.ReliefValve(hysteresis=1.25e5, full_flow_pressure=22.5e6),
                     line_1=h.Line(segments=3, wall_bulk_modulus=5e8, length=0.123), pump=h.Pump(feeds="1"),
                     supply_relief=h.ReliefValve(cracking_pressure=18e6), tank=h.Tank(pressure=2e5),
                     supply_accumulator=h.GasAccumulator(precharge_pressure=9e6, gas_volume=3.3e-4),
                     servovalve=h.Servovalve(dead_band=0.01, hysteresis=0.002), name="hardware"),
    ]


@pytest.mark.parametrize("act", _variants(), ids=lambda a: a.name[:12])
def test_round_trip_gives_the_same_actuator(act: h.Actuator) -> None:
    exps = {k: c() for k, c in CONFIG_EXPERIMENTS.items()}
    exps["step"] = h.Step(amplitude=-0.0031, duration=0.123, start_time=0.007)
    act2, exps2 = _roundtrip(act, exps)
    assert act2 == act
    assert exps2 == exps
    assert type(act2.controller) is type(act.controller)


@pytest.mark.parametrize(("preset", "experiment"), [("default", "step"), ("robot_joint", "disturbance")])
def test_round_trip_gives_the_same_metrics(preset: str, experiment: str, tmp_path: Path) -> None:
    cfg = read_config(preset)
    path = tmp_path / "resolved.toml"
    path.write_text(cfg.to_toml(), encoding="utf-8")
    act2, exps2 = load_config(path)
    m1 = h.simulate(cfg.actuator, cfg.experiments[experiment]).metrics()
    m2 = h.simulate(act2, exps2[experiment]).metrics()
    assert m1.keys() == m2.keys()
    for k in m1:
        assert m1[k] == m2[k] or (math.isnan(m1[k]) and math.isnan(m2[k])), k


def test_resolved_toml_is_readable() -> None:
    text = read_config("default").to_toml()
    assert 'supply_pressure_1 = "16 MPa"' in text
    assert 'area_1 = "4.901 cm^2"' in text
    assert 'time_constant = "3 ms"' in text
    assert 'natural_frequency = "100 Hz"' in text
    absent = read_config("robot_joint", ["accumulator_1.present=false"]).to_toml()
    assert "[accumulator_1]\n# " in absent and "present = false" in absent


def test_overrides(tmp_path: Path) -> None:
    act, exps = load_config("default", ["accumulator_1.stiffness=2e5 N/m", "supply.supply_pressure_1=3000 psi",
                                        "experiment.step.amplitude=2 mm", "accumulator_2.present=false",
                                        "controller.type=independent_area", "controller.law=proportional",
                                        "chamber_1.capacitance=1e-14", "name=tuned"])
    assert act.accumulator_1 is not None and act.accumulator_1.stiffness == 2e5
    assert act.supply.supply_pressure_1 == pytest.approx(3000 * 6894.757293168361)
    assert exps["step"].amplitude == pytest.approx(2e-3)
    assert act.accumulator_2 is None
    assert isinstance(act.controller, IndependentAreaController)
    assert act.controller.law is IndependentLaw.PROPORTIONAL
    assert act.chamber_1.capacitance == 1e-14
    assert act.name == "tuned"
    rigid = tmp_path / "rigid.toml"
    rigid.write_text("[accumulator_1]\npresent = false\n", encoding="utf-8")
    act2, _ = load_config(rigid, {"accumulator_1.present": True, "chamber_1.capacitance": "none"})
    assert act2.accumulator_1 == h.Accumulator()
    assert act2.chamber_1.capacitance is None


def test_parse_override() -> None:
    assert parse_override("piston.mass=2") == ("piston.mass", 2)
    assert parse_override("a.b = 2 kg") == ("a.b", "2 kg")
    assert parse_override("accumulator_1.present=false") == ("accumulator_1.present", False)
    assert parse_override('controller.type="fixed_area"') == ("controller.type", "fixed_area")
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_override("piston.mass")


@pytest.mark.parametrize(
    ("doc", "fragment"),
    [
        ({"piston": {"mas": 2}}, "piston.mas: unknown key; did you mean 'mass'?"),
        ({"pistn": {}}, "pistn: unknown section or key; did you mean 'piston'?"),
        ({"piston": {"area_1": "5 kg"}}, "piston.area_1: wrong dimension"),
        ({"piston": 3}, "piston: must be a table"),
        ({"chamber_2": {"dead_volume": 0}}, "chamber_2.dead_volume: must be > 0"),
        ({"accumulator_2": {"mass": -1}}, "accumulator_2.mass: must be > 0"),
        ({"accumulator_1": {"present": "no"}}, "accumulator_1.present: must be true or false"),
        ({"controller": {"type": "pid"}}, "controller.type: unknown controller 'pid'"),
        ({"controller": {"law": "flow_matched"}}, "controller.law: unknown key"),
        ({"servovalve": {"order": 1.5}}, "servovalve.order: must be an integer"),
        ({"servovalve": {"order": 3}}, "servovalve.order: must be 1 or 2"),
        ({"experiment": {"step": {"sample_time": "1 s"}}}, "experiment.step.sample_time: must not exceed duration"),
        ({"experiment": {"series": {}}}, "experiment.series: unknown experiment"),
        ({"name": 3}, "name: must be a string"),
        ({"piston": {"mass": "none"}}, "piston.mass: cannot be unset"),
    ],
)
def test_config_errors_name_the_key(doc: dict, fragment: str) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_dict(doc)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_file_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[piston]\nmass = 2\nmass = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad.toml: malformed TOML: .*line 3"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="unknown preset 'robot_jiont'; did you mean 'robot_joint'"):
        load_config("robot_jiont")


def test_robot_joint_step_is_well_damped() -> None:
    # the claims of the preset's [controller] comment
    act, exps = load_config("robot_joint")
    r = h.simulate(act, exps["step"])
    m = r.metrics()
    assert m["rise_time"] < 0.015
    assert m["overshoot"] < 1.0
    assert m["settling_time"] < 0.025
    tail = r.t > 0.07
    assert float(r["p1"][tail].max() - r["p1"][tail].min()) < 0.01e6  # the hydraulic ripple has died out


def test_config_show_keeps_the_users_spelling_and_reloads_exactly(tmp_path: Path) -> None:
    path = tmp_path / "psi.toml"
    path.write_text('[supply]\nsupply_pressure_1 = "3000 psi"\n[load]\nmass = "3.30 kg"\n[piston]\nstroke = 0.08\n',
                    encoding="utf-8")
    cfg = read_config(str(path), ["accumulators.stiffness=2.5e5 N/m"])
    text = cfg.to_toml()
    assert 'supply_pressure_1 = "3000 psi"' in text           # the user's unit, not 20.684271879505083 MPa
    assert 'mass = "3.30 kg"' in text and 'stroke = "80 mm"' in text   # plain SI numbers: a readable unit
    assert text.count('stiffness = "2.5e5 N/m"') == 2
    again = config_from_dict(tomllib.loads(text))
    assert again.actuator == cfg.actuator and again.experiments == cfg.experiments
