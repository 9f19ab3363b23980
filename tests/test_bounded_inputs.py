"""Every input is bounded: huge numbers, grids, unit expressions and nonsense get one ``error:`` line.

The command line runs in-process (``hydroact.cli.main``); each bad input must end with exit
status 2 and exactly one line on stderr, starting ``error:``, naming the key and the limit,
with no traceback and no RuntimeWarning. An alarm guards against hangs (it is not a timing
assertion: the fixed code answers in well under a second, the unfixed one took minutes).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.config import load_config, read_config
from hydroact.errors import ConfigError, ParameterError, UnitError

DIGITS = "1" * 5000
Runner = Callable[[list[str]], tuple[int, str, str]]  # the ``cli`` fixture of conftest.py


@pytest.fixture(autouse=True)
def _guarded(no_hang: None) -> None:
    """Every test with the solver loaded and under the alarm of conftest.py."""


# id -> (files {name: text}, arguments, fragments the one error line must contain)
BAD: dict[str, tuple[dict[str, str], list[str], list[str]]] = {
    "thousands_of_digits_set": ({}, ["simulate", "--set", f"piston.mass={DIGITS} kg"],
                                ["--set piston.mass", "too long", "5000 characters", "at most 100"]),
    "thousands_of_digits_toml_int": ({"c.toml": f"[piston]\nmass = {DIGITS}\n"}, ["simulate", "c.toml"],
                                     ["c.toml", "too many digits"]),
    "thousands_of_digits_toml_str": ({"c.toml": f'[piston]\nmass = "{DIGITS} kg"\n'}, ["simulate", "c.toml"],
                                     ["piston.mass", "too long"]),
    "thousands_of_digits_design": ({}, ["design", "--max-rise-time", f"{DIGITS} ms", "--max-force", "9 kN"],
                                   ["--max-rise-time", "too long"]),
    "grid_duration": ({}, ["simulate", "--set", "experiment.step.duration=1e6 s"],
                      ["experiment.step.duration", "5e+09 output rows", "limit of 2000000 rows", "max_rows"]),
    "grid_sample_time": ({}, ["simulate", "--set", "experiment.step.sample_time=1e-9 s"],
                         ["experiment.step.sample_time", "limit of 2000000 rows"]),
    "exploding_unit": ({}, ["simulate", "--set", "servovalve.damping_ratio=0.5 (km/m)^1000000000"],
                       ["servovalve.damping_ratio", "too large for a unit expression", "at most 1000"]),
    "power_of_power": ({}, ["simulate", "--set", "piston.mass=1 kg*(km/m)^10^10"],
                       ["piston.mass", "power of a power"]),
    "overflowing_area": ({}, ["simulate", "--set", "accumulator_1.area=1e300"], ["overflow"]),
    "step_beyond_stroke": ({}, ["simulate", "--set", "experiment.step.amplitude=5 m"],
                           ["experiment.step.amplitude", "stroke", "0.05 m"]),
    "tiny_stroke": ({}, ["simulate", "--set", "piston.stroke=1 um"], ["--set piston.stroke", "stroke",
                                                                     "with experiment.step.amplitude"]),
    "square_beyond_stroke": ({}, ["simulate", "-e", "square", "--set", "experiment.square.amplitude=-60 mm"],
                             ["experiment.square.amplitude", "stroke"]),
    "ambient_above_supply": ({}, ["simulate", "--set", "fluid.ambient_pressure=30 MPa"],
                             ["fluid.ambient_pressure", "below the supply pressure"]),
    "step_budget": ({}, ["simulate", "--max-steps", "10"], ["maximum number of steps", "t = "]),
    "step_budget_zero": ({}, ["simulate", "--max-steps", "0"], ["--max-steps", "1 .. 10^12"]),
    "set_without_value": ({}, ["simulate", "--set", "piston.mass"], ["--set", "KEY=VALUE"]),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_gives_one_bounded_error_line(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                cli: Runner) -> None:
    files, args, fragments = BAD[case]
    for name, text in files.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(args)
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and "RuntimeWarning" not in err
    assert len(lines[0]) < 400, f"{len(lines[0])} characters"  # long values are cut
    for frag in fragments:
        assert frag in lines[0], (frag, lines[0])


def test_long_bad_values_are_cut_in_the_message(cli: Runner) -> None:
    code, _, err = cli(["simulate", "--set", "piston.mass=" + "x" * 5000])
    assert code == 2 and "piston.mass" in err and "(5000 characters)" in err and len(err) < 400


def test_a_byte_order_mark_is_accepted(tmp_path: Path, cli: Runner) -> None:
    path = tmp_path / "bom.toml"
    path.write_bytes("\ufeff[piston]\nmass = 2.5\n".encode())
    assert read_config(str(path)).actuator.piston.mass == 2.5
    code, out, _ = cli(["config", "show", str(path)])
    assert code == 0 and 'mass = "2.5 kg"' in out


def test_the_row_limit_can_be_raised_on_purpose(cli: Runner) -> None:
    small = ["--set", "experiment.step.sample_time=1e-7 s"]  # 0.3 s / 1e-7 s = 3e6 rows
    assert cli(["config", "show", *small])[0] == 2
    code, out, _ = cli(["config", "show", *small, "--set", "experiment.step.max_rows=4000000"])
    assert code == 0 and "max_rows = 4000000" in out
    assert h.Step(duration=0.3, sample_time=1e-7, max_rows=4_000_000).rows == 3_000_001
    with pytest.raises(ParameterError, match="limit of 2000000 rows"):
        h.Step(duration=0.3, sample_time=1e-7)


def test_accumulators_key_sets_both_everywhere(cli: Runner) -> None:
    cfg = read_config("default", ["accumulators.stiffness=3e5 N/m"])
    assert cfg.actuator.accumulator_1.stiffness == cfg.actuator.accumulator_2.stiffness == 3e5


# ----------------------------------------------------------------------------- the Python API

@pytest.mark.parametrize("make, key", [
    (lambda: h.Piston(mass=None), "piston.mass"),
    (lambda: h.Fluid(density=None), "fluid.density"),
    (lambda: h.Step(amplitude=None), "experiment.amplitude"),
    (lambda: h.FixedAreaController(kp=None), "controller.kp"),
    (lambda: h.Servovalve(order=True), "servovalve.order"),
    (lambda: h.Servovalve(order=2.5), "servovalve.order"),
    (lambda: h.Actuator(name=None), "name"),
    (lambda: h.Piston(mass="heavy"), "piston.mass"),
    (lambda: h.Piston(mass=10**400), "piston.mass"),
], ids=["none-mass", "none-density", "none-amplitude", "none-gain", "order-bool", "order-fraction", "name-none",
        "string-mass", "huge-int"])
def test_api_refuses_bad_fields_naming_them(make: object, key: str) -> None:
    with pytest.raises(ParameterError) as info:
        make()  # type: ignore[operator]
    assert info.value.key == key


def test_api_accepts_numpy_scalars_as_plain_numbers() -> None:
    p = h.Piston(mass=np.float32(2.5), stroke=np.int64(1))
    assert (p.mass, p.stroke) == (2.5, 1.0) and type(p.mass) is float and type(p.stroke) is float
    s = h.Servovalve(order=np.int64(2))
    assert s.order == 2 and type(s.order) is int
    assert h.Step(amplitude=np.float64(0.005)).amplitude == 0.005


@pytest.mark.parametrize("kwargs, key", [
    ({"atol_factor": math.inf}, "Rodas4.atol_factor"),
    ({"rtol": math.nan}, "Rodas4.rtol"),
    ({"rtol": "1e-6"}, "Rodas4.rtol"),
    ({"first_step": math.inf}, "Rodas4.first_step"),
    ({"max_steps": 1.5}, "Rodas4.max_steps"),
    ({"max_steps": 0}, "Rodas4.max_steps"),
])
def test_solver_options_are_checked(kwargs: dict[str, object], key: str) -> None:
    with pytest.raises(ParameterError) as info:
        h.Rodas4(**kwargs)  # type: ignore[arg-type]
    assert info.value.key == key
    assert h.Rodas4(max_step=math.inf, max_steps=np.int64(10)).max_steps == 10  # inf max_step is "no limit"


def test_overrides_must_be_a_list_not_a_string() -> None:
    with pytest.raises(ConfigError, match=r"expected a list .* got the string 'piston.mass=1'"):
        load_config("default", "piston.mass=1")  # type: ignore[arg-type]


def test_simulate_batch_rejects_wrong_types_like_simulate() -> None:
    with pytest.raises(TypeError, match="experiment must be an Experiment"):
        h.simulate_batch([h.Actuator()], "step")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="list of Actuator"):
        h.simulate_batch(h.Actuator(), h.Step())  # type: ignore[arg-type]


def test_ambient_above_supply_is_refused() -> None:
    with pytest.raises(ParameterError, match="below the supply pressure") as info:
        h.Actuator(fluid=h.Fluid(ambient_pressure=30e6))
    assert info.value.key == "fluid.ambient_pressure"


def test_unit_parsing_is_bounded() -> None:
    from hydroact.units import parse_value

    for text in ("0.5 (km/m)^1000000000", "1 m^(2^(3))", "1 " + "m*" * 60 + "m", f"{DIGITS} Pa"):
        with pytest.raises(UnitError):
            parse_value(text, "", "k")
    assert parse_value("5 cm^2", "m^2", "k") == 5e-4 and parse_value("12 L/min", "m^3/s", "k") == 2e-4
