"""Fuzzing the command line: mutated configurations and arguments keep the contract.

Contract: exit 0 with finite metrics (or ``null`` for a metric that could not be measured,
e.g. a rise time when the position never reaches 90 % of the step), or exit 2 with exactly
one line on stderr, starting ``error:``; never a traceback, never a hang. The command line
runs in-process (``hydroact.cli.main``); hypothesis is derandomized, so CI sees the same
examples every run. An alarm turns a hang into a failure (it is not a timing assertion).
"""

from __future__ import annotations

import dataclasses
import json
import math
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hydroact import Actuator, InitialState, Step, simulate
from hydroact.cli import main
from hydroact.actuator import OPTIONAL_SECTIONS
from hydroact.components import GasAccumulator
from hydroact.config import COMPONENTS, CONFIG_EXPERIMENTS
from hydroact.controllers import FixedAreaController

HANG_S = 30
EXAMPLES = 120

def _fields() -> dict[str, object]:
    """Every configuration key with its default value (numbers only: the ones worth scaling)."""
    out: dict[str, object] = {}
    tables = [(sec, cls) for sec, cls in COMPONENTS.items()] + [("controller", FixedAreaController)]
    # the optional hardware (a key of an absent table adds it) and the gas accumulator's own keys
    tables += list(OPTIONAL_SECTIONS.items()) + [("accumulator_1", GasAccumulator), ("accumulator_2", GasAccumulator)]
    tables += [(f"experiment.{name}", cls) for name, cls in CONFIG_EXPERIMENTS.items()]
    for sec, cls in tables:
        for f in dataclasses.fields(cls):
            if f.init:
                out.setdefault(f"{sec}.{f.name}", f.default)
    return out


_DEFAULTS = _fields()
_KEYS = sorted([*_DEFAULTS, "accumulators.stiffness", "accumulators.area", "accumulator_1.present",
                "accumulator_2.present", "name", "controller.type", "controller.law", "initial.mode",
                "accumulator_1.type", "accumulator_2.type", "pump.feeds", "line_1.present", "pump.present"])
_NUMERIC = sorted(k for k, v in _DEFAULTS.items() if isinstance(v, float) and not isinstance(v, bool))
_UNITS = ["", " kg", " g", " MPa", " bar", " psi", " mm", " um", " m", " cm^2", " N/m", " kN", " s", " ms",
          " Hz", " rad/s", " L/min", " kg/m^3", " klogram", " (km/m)^99999", " m^(2^3)", " 1/s", " degC"]
_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1, 1e-300, 1e300, 1e-9, 1e9, 0.5, 2, 1e6, -1e6, 3]),
    st.integers(min_value=-10**30, max_value=10**30),
)
_HOSTILE = st.one_of(
    st.builds(lambda n, u: f"{n}{u}", _NUMBERS, st.sampled_from(_UNITS)),
    _NUMBERS.map(str),
    st.sampled_from(["true", "false", "none", "unset", '"fixed_area"', '"independent_area"', "flow_matched", "given",
                     '"gas"', '"spring"', '"both"', "2", '"3"',
                     "1" * 5000, "x" * 3000, "[1, 2]", "{a = 1}", "nan", "inf", "-inf", ""]),
    st.text(max_size=12),
)
_MISSPELT = st.builds(lambda k, i: k[:i] + k[i + 1:], st.sampled_from(_KEYS), st.integers(0, 8))
# plausible: a numeric parameter scaled from its default (SI), so that many runs get simulated
_PLAUSIBLE = st.builds(lambda k, f: f"{k}={_DEFAULTS[k] * f!r}" if _DEFAULTS[k] else f"{k}={f - 1.0!r}",
                       st.sampled_from(_NUMERIC), st.sampled_from([0.1, 0.5, 0.9, 1.0, 1.1, 1.5, 2.0, 10.0]))
_OVERRIDE = st.one_of(
    _PLAUSIBLE, _PLAUSIBLE,
    st.builds(lambda k, v: f"{k}={v}", st.one_of(st.sampled_from(_KEYS), _MISSPELT), _HOSTILE),
)


@st.composite
def _command(draw: st.DrawFn) -> list[str]:
    sets = draw(st.lists(_OVERRIDE, min_size=1, max_size=3))
    args = ["simulate", "--json"] if draw(st.integers(0, 4)) else ["config", "show"]
    if args[0] == "simulate":
        exps = ["step", "step", "disturbance", "disturbance", "square", "ramp"]
        args += ["--experiment", draw(st.sampled_from(exps))]
        if draw(st.integers(0, 9)) == 0:
            args += ["--max-steps", draw(st.sampled_from(["0", "1", "50", "1e3", "-3", "x", "100000"]))]
        if draw(st.integers(0, 9)) == 0:
            args += ["--preset", draw(st.sampled_from(["default", "robot_joint", "robot_jiont"]))]
    for s in sets:
        args += ["--set", s]
    return args


@pytest.fixture(scope="module")
def _compiled() -> None:
    """Load (or compile, about a minute on a cold cache) the solver before any alarm is set."""
    simulate(Actuator(), Step(duration=2e-3, sample_time=1e-3))


def _hung(signum: int, frame: object) -> None:
    raise TimeoutError(f"no answer within {HANG_S} s")


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    old = signal.signal(signal.SIGALRM, _hung)
    signal.alarm(HANG_S)
    try:
        try:
            code = main(args)
        except SystemExit as exc:
            code = int(exc.code or 0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    out, err = capsys.readouterr()
    return code, out, err


@settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(args=_command())
def test_cli_contract_under_fuzzing(args: list[str], capsys: pytest.CaptureFixture[str], _compiled: None) -> None:
    code, out, err = _run(args, capsys)
    assert "Traceback" not in err, (args, err)
    if code == 0:
        notes = ("warning: ", "compiling the model")
        assert all(line.startswith(notes) for line in err.strip().splitlines()), (args, err)
        if args[0] == "simulate":
            metrics = json.loads(out)["metrics"]
            assert metrics, args
            for k, v in metrics.items():
                assert v is None or math.isfinite(v), (args, k, v)
        else:
            assert out.startswith("#") or "[piston]" in out, (args, out[:200])
    else:
        lines = err.strip().splitlines()
        assert code == 2, (args, code, err)
        assert len(lines) == 1 and lines[0].startswith("error: "), (args, err)
        assert len(lines[0]) < 1200, (args, len(lines[0]))


@pytest.mark.parametrize("points", ["5", "6", "10"])
def test_design_feasibility_agrees_with_its_own_closest_design(points: str, capsys: pytest.CaptureFixture[str],
                                                               _compiled: None) -> None:
    """Found by fuzzing: `design --max-rise-time "30 ms" --max-force "9 kN" --points 6 --json` said
    `"feasible": false` beside its own closest design meeting both limits (violation -0.039); the same at 5
    and 10 points. Feasible exactly when the closest design meets every limit, and then its numbers do."""
    assert main(["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--points", points, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    c = doc["closest"]
    assert doc["feasible"] is (c["violation"] is not None and c["violation"] <= 0)
    if doc["feasible"]:
        assert doc["optimum"] == c and c["rise_time"] <= 0.030 and c["max_disturbance_force"] <= 9000.0


# ----------------------------------------------------------------------------- measured data and fits

_RIG = Path(__file__).resolve().parent.parent / "examples" / "fit" / "rig_step_rigid.csv"
_CELLS = st.one_of(_NUMBERS.map(str), st.sampled_from(["", " ", "x", "1e300", "-1e300", "1e-300", "nan", "inf",
                                                       "1,5", '"2"', "0x10", "1e309"]))
_SIDECAR_UNITS = st.one_of(st.sampled_from(['"mm"', '"m"', '"um"', '"bar"', '"s"', '"ms"', "5", "true", "[1]",
                                            '"kg"', '""', '"(km/m)^99999"', "{ a = 1 }"]), _HOSTILE.map(repr))
_SIDECAR_TEXT = st.one_of(
    st.builds(lambda col, unit: f'[columns]\n"{col}" = {unit}\n',
              st.sampled_from(["x [mm]", "t [s]", "p1 [bar]", "x_command [mm]", "nope"]), _SIDECAR_UNITS),
    st.builds(lambda col, unit: f'[columns]\n"{col}" = {{ channel = "x", unit = {unit} }}\n',
              st.sampled_from(["x [mm]", "p2 [bar]"]), _SIDECAR_UNITS),
    st.builds(lambda ch, v: f"[calibration.{ch}]\noffset = {v}\n", st.sampled_from(["p1", "x", "t", "zz"]),
              _SIDECAR_UNITS),
    st.text(max_size=40),
)
_SIDECAR = st.one_of(
    _SIDECAR_TEXT.map(lambda s: s.encode("utf-8", "surrogatepass")),
    _SIDECAR_TEXT.map(lambda s: ("\ufeff" + s).encode("utf-8", "surrogatepass")),  # a byte order mark
    _SIDECAR_TEXT.map(lambda s: s.encode("utf-16", "surrogatepass")),
    st.binary(max_size=64),
)


@st.composite
def _rig_files(draw: st.DrawFn) -> tuple[str, bytes | None]:
    """The rigid rig's CSV with a few cells, the time spacing or the header mutated, and maybe a sidecar."""
    lines = _RIG.read_text(encoding="utf-8").splitlines()
    head, rows = lines[:2], [ln.split(",") for ln in lines[2:]]
    for _ in range(draw(st.integers(0, 3))):
        rows[draw(st.integers(0, len(rows) - 1))][draw(st.integers(0, 4))] = draw(_CELLS)
    scale = draw(st.sampled_from([1.0, 1.0, 1e-9, 1e3, 1e6, 1e12]))
    if scale != 1.0:
        for i, r in enumerate(rows):
            r[0] = repr(i * 1e-3 * scale)
    if draw(st.integers(0, 3)) == 0:
        head[1] = head[1].replace("[mm]", draw(st.sampled_from(["[m]", "", "[km]", "[bar]", "[mm] [mm]"])), 1)
    sidecar = draw(_SIDECAR) if draw(st.integers(0, 2)) == 0 else None  # most have none: so that many fits run
    return "\n".join(head + [",".join(r) for r in rows]) + "\n", sidecar


@settings(max_examples=200, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(files=_rig_files())
def test_reading_mutated_data_is_right_or_refused(files: tuple[str, bytes | None], tmp_path: Path) -> None:
    """Data with hostile cells, times and sidecars: a DataError of one line, or every sample finite and bounded.

    Bounded: below 1e12 in SI, far past any actuator (a km, a TPa) yet far below where a fit's sums of
    squares overflow, which is what a sample of 1e300 did.
    """
    from hydroact.fit.data import DataError, read_data

    text, sidecar = files
    path = tmp_path / "rig.csv"
    path.write_text(text, encoding="utf-8")
    side = tmp_path / "rig.csv.toml"
    side.unlink(missing_ok=True)
    if sidecar is not None:
        side.write_bytes(sidecar)
    try:
        data = read_data(path)
    except DataError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(("rig.csv", "cannot read")), str(exc)
        return
    assert np.all(np.diff(data.time) > 0) and data.time[-1] <= 1e12
    for ch, v in data.channels.items():
        assert np.all(np.isfinite(v)) and np.all(np.abs(v) <= 1e12), ch


_FIT_OPTIONS = st.lists(st.sampled_from([
    ["--starts", "0"], ["--starts", "2"], ["--starts", "100000"], ["--seed", "-5"], ["--seed", "3"],
    ["--max-evaluations", "1"], ["--max-evaluations", "0"], ["--max-evaluations", "10000000"],
    ["--free", "accumulators.stiffness=1e4:2e5:1e7:log"], ["--free", "accumulator_1.stiffness=1e4:2e5:1e7:log"],
    ["--free", "piston.viscous_friction=10:100:2000:log"], ["--initial", "data"],
]), max_size=2)


@settings(max_examples=16, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(files=_rig_files(), options=_FIT_OPTIONS)
def test_fitting_mutated_data_keeps_the_contract(files: tuple[str, bytes | None], options: list[list[str]],
                                                  tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                  _compiled: None) -> None:
    """``fit`` on hostile data and options: exit 0 with finite, converged estimates, or one ``error:`` line."""
    text, sidecar = files
    path = tmp_path / "rig.csv"
    path.write_text(text, encoding="utf-8")
    (tmp_path / "rig.csv.toml").unlink(missing_ok=True)
    if sidecar is not None:
        (tmp_path / "rig.csv.toml").write_bytes(sidecar)
    args = ["fit", "--preset", "default", "--data", str(path), "--json", "--free",
            "fluid.bulk_modulus=0.3 GPa:1.2 GPa:3 GPa:log", *[a for o in options for a in o]]
    code, out, err = _run(args, capsys)
    assert "Traceback" not in err, (args, err)
    event(f"exit {code}" + ("" if code == 0 else f": {err.strip().splitlines()[-1][:60]}"))
    if code == 0:
        report = json.loads(out)
        assert "function evaluations is exceeded" not in report["message"], report["message"]
        for p in report["parameters"]:
            assert math.isfinite(p["value"]) and p["lower_bound"] <= p["value"] <= p["upper_bound"], p
    else:
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith("fit: evaluation")]
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (args, code, err)


# ----------------------------------------------------------------------------- commands and their references

_OTHER_TABLES = st.builds(lambda t, a: f"experiment.{t}.amplitude={a}", st.sampled_from(["square"]),
                          st.sampled_from(["60 mm", "-60 mm", "50.1 mm", "1 m"]))  # beyond the 50 mm end


@settings(max_examples=12, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(other=_OTHER_TABLES, command=st.sampled_from(["simulate", "stability", "config"]))
def test_a_table_the_command_does_not_run_never_refuses_it(other: str, command: str,
                                                           capsys: pytest.CaptureFixture[str], _compiled: None) -> None:
    """A square wave beyond the stroke refuses ``simulate -e square`` only, never a command that does not run it."""
    args = {"simulate": ["simulate", "--json", "-e", "step"],
            "stability": ["stability", "--x", "controller.kp=[100, 300]", "--y", "load.mass=[10, 20]", "--json"],
            "config": ["config", "show"]}[command]
    code, _, err = _run([*args, "--set", other], capsys)
    assert code == 0, (args, other, err)
    code, _, err = _run(["simulate", "--json", "-e", "square", "--set", other], capsys)
    assert code == 2 and err.startswith(f"error: --set experiment.square.amplitude:"), err


@settings(max_examples=12, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(start=st.floats(-0.04, 0.04), piston=st.floats(-0.04, 0.04), step=st.floats(-0.009, 0.009).filter(bool))
def test_a_given_start_is_the_reference_of_the_step(start: float, piston: float, step: float,
                                                    _compiled: None) -> None:
    """``initial.mode = given``: the command holds the given start, then asks for it plus the amplitude."""
    act = Actuator(piston=dataclasses.replace(Actuator().piston, initial_position=piston),
                   initial=InitialState(mode="given", position=start))
    res = simulate(act, Step(amplitude=step, start_time=0.01, duration=0.02, sample_time=1e-3))
    x, xc = res["x"], res["x_command"]
    assert x[0] == start
    before = res.t < 0.01
    assert np.all(xc[before] == start) and xc[-1] == pytest.approx(start + step, abs=1e-15)
