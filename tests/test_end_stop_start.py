"""A retracted cylinder resting on its end stop is a valid start, and a command at a stroke end is valid.

Positions are measured from mid-stroke, so the ends of the 100 mm default stroke are x = -+50 mm.
A command at an end (or a start there) is accepted by the configuration, the rest-state search,
``simulate`` and ``linearize``; only a command beyond the stroke is refused (one line, exit 2).
The rest state on the stop is checked against the force balance written out here from the
public fields: hydraulic force ``(p1 - pa) A1 - (p2 - pa) A2``, the stop's spring
``K_stop (-stroke/2 - x)`` and the external force sum to zero, and the piston is pressed into
the stop by ``F / K_stop`` at most.
"""

from __future__ import annotations

import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.config import read_config
from hydroact.errors import UserError

HALF = 0.05  # half the default stroke [m]
FREE = ["load.stiffness=0 N/m"]  # the default load spring would need 25 kN to hold the piston at an end


def _load(*overrides: str) -> tuple[h.Actuator, dict]:
    return h.load_config("default", [*FREE, *overrides])


def test_a_start_on_the_stop_and_a_step_off_it_are_accepted_and_reach_the_command() -> None:
    act, exps = _load("piston.initial_position=-50 mm", "experiment.step.amplitude=10 mm")
    r = h.simulate(act, exps["step"])
    assert r["x"][0] == pytest.approx(-HALF, abs=1e-9) and r["v"][0] == pytest.approx(0.0, abs=1e-9)
    assert r["x"][-1] == pytest.approx(-HALF + 0.010, abs=1e-5)
    assert r["x"].min() >= -HALF - 1e-6  # it leaves the stop, it is not pushed into it
    assert r.metrics()["rise_time"] > 0


def test_a_step_onto_the_far_end_is_accepted_and_the_piston_rests_there() -> None:
    act, exps = _load("piston.initial_position=40 mm", "experiment.step.amplitude=10 mm")
    r = h.simulate(act, exps["step"])
    assert r["x"][-1] == pytest.approx(HALF, abs=1e-5)


def test_the_rest_state_pressed_onto_the_stop_balances_the_forces() -> None:
    f_ext = -2000.0  # pushes the piston onto its lower stop
    act, exps = _load("piston.initial_position=-50 mm", f"piston.external_force={f_ext} N")
    r = h.simulate(act, exps["step"])
    x, p1, p2 = r["x"][0], r["p1"][0], r["p2"][0]
    pi, pa = act.piston, act.fluid.ambient_pressure
    f_hyd = (p1 - pa) * pi.area_1 - (p2 - pa) * pi.area_2
    f_stop = pi.end_stop_stiffness * (-HALF - x)
    assert x < -HALF  # on the stop
    assert -HALF - x <= abs(f_ext) / pi.end_stop_stiffness * (1 + 1e-9)  # the valve does not push it further
    assert abs(f_hyd + f_stop + f_ext) <= 1e-6 * abs(f_ext)


def test_given_start_on_the_stop_is_accepted() -> None:
    act, exps = _load("initial.mode=given", "initial.position=-50 mm", "piston.initial_position=-50 mm",
                      "experiment.step.amplitude=5 mm")
    r = h.simulate(act, exps["step"])
    assert r["x"][0] == -HALF


def test_linearize_on_the_stop(capsys: pytest.CaptureFixture[str]) -> None:
    # a valid start, but no linear verdict there: small motions alternate between free travel and the stop
    from hydroact.linear import UndeterminedError

    act, _ = _load("piston.initial_position=-50 mm")
    with pytest.raises(UndeterminedError, match="end stop"):
        h.closed_loop_stability(act)
    assert main(["linearize", "--preset", "default", "--set", FREE[0], "--set", "piston.initial_position=-50 mm"]) == 0
    out = capsys.readouterr().out
    assert "x = -50.000 mm" in out and "on its end stop" in out and "free to leave it" in out
    assert "undetermined" in out and "pole [1/s]" not in out


def test_the_linear_model_pressed_onto_the_stop_says_it_holds_the_contact_stiffness() -> None:
    from hydroact.linear import linear_model

    act, _ = _load("piston.initial_position=-50 mm", "piston.external_force=-2 kN")
    notes = " ".join(linear_model(act).notes)
    assert "pressed" in notes and f"{act.piston.end_stop_stiffness:.3g} N/m" in notes
    mid, _ = _load()
    assert not any("end stop" in n for n in linear_model(mid).notes)


@pytest.mark.parametrize(("x0", "amplitude"), [("-50 mm", "-1 um"), ("40 mm", "10.001 mm"), ("0 mm", "-51 mm")])
def test_only_a_command_beyond_the_stroke_is_refused(x0: str, amplitude: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    overrides = [*FREE, f"piston.initial_position={x0}", f"experiment.step.amplitude={amplitude}"]
    with pytest.raises(UserError, match="beyond the end of the stroke"):
        read_config("default", overrides).experiment("step")  # checked for the experiment that runs
    argv = ["simulate", *(a for o in overrides for a in ("--set", o))]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --set experiment.step.amplitude") and err.count("\n") == 1, err


def test_a_fit_starts_on_the_stop(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    """A recording that starts on the stop (here simulated, so the start is exactly -stroke/2) is
    fitted from there: the servovalve time constant it was made with comes back."""
    import json

    out = tmp_path / "run"
    sets = [*FREE, "piston.initial_position=-50 mm", "experiment.step.amplitude=10 mm",
            "experiment.step.start_time=10 ms", "experiment.step.duration=120 ms", "servovalve.time_constant=4 ms"]
    assert main(["simulate", *(a for s in sets for a in ("--set", s)), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["fit", "--set", FREE[0], "--data", str(out / "timeseries.csv"), "--channels", "x,p1,p2",
                 "--free", "servovalve.time_constant=0.5 ms:2 ms:20 ms:log", "--json"]) == 0
    (par,) = json.loads(capsys.readouterr().out)["parameters"]
    assert par["value"] == pytest.approx(4e-3, rel=1e-4)


def test_a_measured_start_beyond_the_stop_by_the_noise_is_on_the_stop() -> None:
    import numpy as np

    from hydroact.fit.data import DataError, MeasuredData
    from hydroact.fit.initial import start_at_rest

    act, _ = _load()
    t = np.arange(200) * 1e-3
    noise = np.random.default_rng(3).normal(0.0, 5e-6, t.size)  # a 5 um position sensor
    on_stop = MeasuredData("rig", t, {"x": -HALF - 2e-6 + noise, "x_command": np.full(t.size, -HALF)})
    assert start_at_rest(act, on_stop).piston.initial_position == -HALF
    inside = MeasuredData("rig", t, {"x": -HALF + 1e-4 + noise, "x_command": np.full(t.size, -HALF)})
    assert start_at_rest(act, inside).piston.initial_position == pytest.approx(-HALF + 1e-4, abs=1e-5)
    beyond = MeasuredData("rig", t, {"x": -HALF - 3e-4 + noise, "x_command": np.full(t.size, -HALF)})
    with pytest.raises(DataError, match="lies outside the stroke"):
        start_at_rest(act, beyond)
