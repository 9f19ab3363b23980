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

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hydroact import Actuator, Step, simulate
from hydroact.cli import main
from hydroact.config import COMPONENTS, CONFIG_EXPERIMENTS
from hydroact.controllers import FixedAreaController

HANG_S = 30
EXAMPLES = 120

def _fields() -> dict[str, object]:
    """Every configuration key with its default value (numbers only: the ones worth scaling)."""
    out: dict[str, object] = {}
    tables = [(sec, cls) for sec, cls in COMPONENTS.items()] + [("controller", FixedAreaController)]
    tables += [(f"experiment.{name}", cls) for name, cls in CONFIG_EXPERIMENTS.items()]
    for sec, cls in tables:
        for f in dataclasses.fields(cls):
            if f.init:
                out[f"{sec}.{f.name}"] = f.default
    return out


_DEFAULTS = _fields()
_KEYS = sorted([*_DEFAULTS, "accumulators.stiffness", "accumulators.area", "accumulator_1.present",
                "accumulator_2.present", "name", "controller.type", "controller.law"])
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
    st.sampled_from(["true", "false", "none", "unset", '"fixed_area"', '"independent_area"', "flow_matched",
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
        args += ["--experiment", draw(st.sampled_from(["step", "step", "disturbance", "disturbance", "ramp"]))]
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


@settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(args=_command())
def test_cli_contract_under_fuzzing(args: list[str], capsys: pytest.CaptureFixture[str], _compiled: None) -> None:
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
