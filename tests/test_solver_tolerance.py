"""The convergence check and the study tolerance.

``metric_changes`` is checked against hand-computed relative changes; the study
tolerance (``STUDY_RTOL``, the default of sweeps and design) against runs at rtol 1e-9
on the presets and a seeded random sample of configurations, both experiments: every
metric within 1e-3 relative of the converged value (docs/model.md gives the wider
sample it was chosen on).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import (
    Actuator,
    Disturbance,
    IndependentAreaController,
    Rodas4,
    Servovalve,
    Step,
    check_convergence,
    load_config,
    simulate,
)
from hydroact.simulate import STUDY_RTOL, metric_changes


@pytest.fixture(scope="module")
def step_result():
    return simulate(Actuator(), Step(duration=0.1))


def test_metric_changes_by_hand(step_result) -> None:
    ref = {"rise_time": 0.028, "overshoot": 0.0, "settling_time": 0.0550, "steady_state_error": 1e-5,
           "peak_pressure_1": 1.3e7, "energy_supply": 90.0, "energy_throttle_r1": 2.0,
           "max_disturbance_force": math.nan}
    val = {"rise_time": 0.02803, "overshoot": 0.005, "settling_time": 0.0552, "steady_state_error": 2e-5,
           "peak_pressure_1": 1.3e7 * (1 + 2e-4), "energy_supply": 90.09, "energy_throttle_r1": 2.009,
           "max_disturbance_force": math.nan}
    ch = metric_changes(val, ref, step_result)
    assert ch["rise_time"] == pytest.approx(0.00003 / 0.028)
    assert ch["overshoot"] == pytest.approx(0.005)               # 0.005 % against the 1 % floor
    assert ch["settling_time"] == pytest.approx(0.0002 / 0.055)  # interpolated: no allowance for a grid
    assert ch["steady_state_error"] == pytest.approx(1e-5 / 0.01)  # relative to the 10 mm step
    assert ch["peak_pressure_1"] == pytest.approx(2e-4)
    assert ch["energy_supply"] == pytest.approx(0.001)            # every energy relative to the largest, 90 J
    assert ch["energy_throttle_r1"] == pytest.approx(0.009 / 90.0)
    assert ch["max_disturbance_force"] == 0.0                     # nan in both agrees
    ch = metric_changes({**val, "rise_time": math.nan}, ref, step_result)
    assert ch["rise_time"] == math.inf


def test_peak_time_judged_by_the_response(step_result) -> None:
    """A flat peak: moving its time along the plateau changes nothing that matters."""
    t, x = step_result.t, step_result["x"]
    i = int(np.argmax(x))
    ref = {"peak_time": float(t[i])}
    late = float(t[-1])
    ch = metric_changes({"peak_time": late}, ref, step_result)
    expected = abs(x[i] - np.interp(late, t, x)) / 0.01
    assert ch["peak_time"] == pytest.approx(expected)
    assert ch["peak_time"] < 1e-3


def test_check_convergence_tells_loose_from_tight() -> None:
    loose = check_convergence(Actuator(), Step(duration=0.1), Rodas4(rtol=1e-2))
    assert loose.reference_rtol == pytest.approx(1e-3)
    assert not loose.converged()
    tight = check_convergence(Actuator(), Step(duration=0.1), Rodas4(rtol=1e-6))
    assert tight.converged() and tight.max_change < 1e-4
    assert set(tight.changes) == set(tight.metrics)


def _sample(rng: np.random.Generator) -> Actuator:
    act = Actuator().with_values(**{
        "accumulators.stiffness": 10 ** rng.uniform(4, 8), "load.mass": 10 ** rng.uniform(0, 2),
        "supply.supply_pressure_1": (ps := rng.uniform(7e6, 21e6)), "supply.supply_pressure_2": ps,
        "controller.kp": rng.uniform(100, 400), "load.stiffness": float(rng.choice([0.0, 2e5, 5e5]))})
    if rng.random() < 0.3:
        act = act.replace(accumulator_1=None, accumulator_2=None)
    if rng.random() < 0.3:
        act = act.replace(controller=IndependentAreaController(kp=act.controller.kp))
    if rng.random() < 0.3:
        act = act.replace(servovalve=Servovalve(order=2))
    return act


_CASES = [load_config("default")[0], load_config("robot_joint")[0]] + [_sample(np.random.default_rng(s))
                                                                        for s in range(4)]


@pytest.mark.parametrize("experiment", [Step(), Disturbance()], ids=["step", "disturbance"])
@pytest.mark.parametrize("act", _CASES, ids=["default", "robot_joint"] + [f"random{s}" for s in range(4)])
def test_study_tolerance_metrics_within_1e3(act: Actuator, experiment) -> None:
    ref = simulate(act, experiment, Rodas4(rtol=1e-9))
    ch = metric_changes(simulate(act, experiment, Rodas4(rtol=STUDY_RTOL)).metrics(), ref.metrics(), ref)
    worst = max(ch, key=ch.get)
    assert ch[worst] <= 1e-3, f"{worst}: {ch[worst]:.2e}"


def test_cli_check_convergence(capsys) -> None:
    import json

    from hydroact.cli import main

    assert main(["simulate", "--rtol", "1e-2", "--check-convergence", "--json",
                 "--set", "experiment.step.duration=0.1 s"]) == 0
    report = json.loads(capsys.readouterr().out)
    conv = report["convergence"]
    assert report["rtol"] == 1e-2 and conv["reference_rtol"] == pytest.approx(1e-3)
    assert conv["max_change"] > 1e-3 and conv["worst"] in report["metrics"]
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--rtol", "0", "--json"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --rtol") and err.count("\n") == 1
