"""Wrong answers with exit 0 that fuzzing found, one test per case: each one now right or refused.

Refused means the contract of ``tests/test_fuzz_cli.py``: exit status 2 and exactly one line on
stderr, starting ``error:``, naming the key, file or line at fault; never a traceback. The
command line runs in-process (``hydroact.cli.main``). The ahead-of-time core's manifest
cases live in ``tests/test_aot.py`` (they reuse its one build of the core).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.config import load_config, read_config
from hydroact.errors import ConfigError, ParameterError
from hydroact.experiments import Experiment
from hydroact.fit import FitOptions, FitSet, FreeParameter, fit, read_data
from hydroact.fit.params import FitError

Runner = Callable[[list[str]], tuple[int, str, str]]  # the ``cli`` fixture of conftest.py
RIG = Path(__file__).resolve().parent.parent / "examples" / "fit" / "rig_step_rigid.csv"
RIGID = ["--set", "accumulator_1.present=false", "--set", "accumulator_2.present=false"]
BULK = ["--free", "fluid.bulk_modulus=0.3 GPa:1.2 GPa:3 GPa:log"]


@pytest.fixture(autouse=True)
def _guarded(no_hang: None) -> None:
    """Every test with the solver loaded and under the alarm of conftest.py."""


def _refused(args: list[str], cli: Runner, *fragments: str) -> str:
    """Run ``args``; assert one ``error:`` line with exit 2 holding every fragment; return the line."""
    code, _, err = cli(args)
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("fit: evaluation")]
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for frag in fragments:
        assert frag in lines[0], (frag, lines[0])
    return lines[0]


def _rig_copy(tmp_path: Path, name: str, edit: object = None) -> Path:
    """The rigid rig's data copied to ``tmp_path/name``; ``edit(rows)`` may change the data rows (lists of cells)."""
    lines = RIG.read_text(encoding="utf-8").splitlines()
    head, rows = lines[:2], [ln.split(",") for ln in lines[2:]]
    if edit is not None:
        edit(rows)  # type: ignore[operator]
    path = tmp_path / name
    path.write_text("\n".join(head + [",".join(r) for r in rows]) + "\n", encoding="utf-8")
    return path


def _fit_args(data: Path, *extra: str) -> list[str]:
    return ["fit", "--preset", "default", "--data", str(data), *RIGID, *BULK, "--json", *extra]


# ----------------------------------------------------------------------------- 1. a failed fit is no result

def test_a_sample_beyond_any_actuator_is_refused_naming_its_line(tmp_path: Path,
                                                                 cli: Runner) -> None:
    def huge(rows: list[list[str]]) -> None:
        rows[100][2] = "1e300"  # data row 101 = line 103 (a comment line, then the header)

    data = _rig_copy(tmp_path, "huge.csv", huge)
    _refused(_fit_args(data), cli, "huge.csv", "column 'x [mm]'", "row 101 (line 103)", "1e+300",
             "beyond any actuator")


def test_a_fit_that_stops_before_converging_gives_no_estimate(tmp_path: Path,
                                                              cli: Runner) -> None:
    _refused(_fit_args(RIG, "--max-evaluations", "1"), cli, "did not converge",
             "maximum number of function evaluations", "no estimate")
    data = read_data(RIG)
    act = read_config("default", ["accumulator_1.present=false", "accumulator_2.present=false"]).actuator
    free = [FreeParameter("fluid.bulk_modulus", 0.3e9, 3e9, 1.2e9, log=True)]
    with pytest.raises(FitError, match="did not converge"):
        fit([FitSet(data, act)], free, FitOptions(max_evaluations=2))
    done = fit([FitSet(data, act)], free)  # the same fit allowed its evaluations converges (the check can pass)
    assert done.parameter("fluid.bulk_modulus").stderr is not None


def test_data_sampled_too_slowly_to_see_the_response_determine_nothing(tmp_path: Path,
                                                                       cli: Runner) -> None:
    def slow(rows: list[list[str]]) -> None:
        for i, r in enumerate(rows):
            r[0] = str(1000 * i)  # 1000 s between samples: the response is over within one interval

    data = _rig_copy(tmp_path, "slow.csv", slow)
    _refused(_fit_args(data), cli, "determine none of the free parameters", "fluid.bulk_modulus", "1000 s")


# ----------------------------------------------------------------------------- 2. a given start is the step's reference

def test_a_step_from_a_given_start_moves_from_there_by_its_amplitude() -> None:
    # no load spring: with proportional control the piston comes to rest at its command
    ov = ["initial.mode=given", "initial.position=10 mm", "piston.initial_position=-10 mm", "load.stiffness=0",
          "experiment.step.amplitude=10 mm"]
    cfg = read_config("default", ov)
    r = h.simulate(cfg.actuator, cfg.experiment("step"))
    x, xc = r["x"], r["x_command"]
    assert x[0] == pytest.approx(0.010, abs=1e-12)
    assert np.allclose(xc, 0.020)  # the step starts at t = 0, from the given 10 mm
    assert x[-1] == pytest.approx(0.020, abs=1e-4)
    assert x.min() > 0.010 - 1e-4  # it never heads for piston.initial_position's -10 + 10 = 0 mm
    m = r.metrics()
    assert m["steady_state_error"] == pytest.approx(0.0, abs=1e-4)
    assert m["rise_time"] is not None and 0.0 < m["rise_time"] < 0.1


def test_a_linearisation_along_a_given_start_sees_the_commands_of_the_run() -> None:
    from hydroact.linear.operating import state_at

    cfg = read_config("default", ["initial.mode=given", "initial.position=10 mm", "piston.initial_position=-10 mm"])
    r = h.simulate(cfg.actuator, cfg.experiment("step"))
    op = state_at(r, 0.1)
    assert op.table[1][0] == pytest.approx(0.010) and op.table[1][-1] == pytest.approx(r["x_command"][-1])


def test_a_given_start_near_the_stroke_end_bounds_the_step(cli: Runner) -> None:
    # 45 mm + 10 mm lies beyond the 50 mm end of the 100 mm stroke: refused, blaming what the command line set
    _refused(["simulate", "--set", "initial.mode=given", "--set", "initial.position=45 mm"], cli,
             "--set initial.position", "0.055 m", "stroke")
    code, _, err = cli(["simulate", "--json", "--set", "initial.mode=given", "--set", "initial.position=40 mm",
                        "--set", "load.stiffness=0 N/m"])
    assert code == 0, err  # to the end of the stroke exactly: a valid command


# ----------------------------------------------------------------------------- 4. only what runs is validated

SMALL = ["--set", "piston.stroke=20 mm", "--set", "piston.initial_position=5 mm", "--set",
         "experiment.step.amplitude=2 mm"]


def test_an_experiment_that_does_not_run_is_not_checked(cli: Runner) -> None:
    code, out, err = cli(["simulate", "--json", *SMALL])
    assert code == 0, err
    code, out, err = cli(["stability", "--x", "controller.kp=[100, 300]", "--y", "load.mass=[10, 20]", "--json",
                           "--set", "piston.stroke=15 mm"])  # the 10 mm step would not fit: not run
    assert code == 0, err


def test_a_sweep_checks_the_experiments_it_runs_only(tmp_path: Path, cli: Runner) -> None:
    import pandas as pd

    code, out, err = cli(["sweep", "--param", "piston.stroke=[8 mm, 100 mm]", "--experiment", "step", "--set",
                          "experiment.step.amplitude=5 mm", "--set", "experiment.square.amplitude=60 mm",
                          "--out", str(tmp_path / "s"), "--quiet"])
    assert code == 0, err
    rows = pd.read_csv(tmp_path / "s" / "results.csv").set_index("piston.stroke")
    assert rows.loc[0.1, "status"] == "ok"  # the square wave, not run, beyond even the 100 mm stroke: no matter
    assert rows.loc[0.008, "status"] == "failed" and "experiment.step.amplitude" in rows.loc[0.008, "reason"]


def test_the_error_names_the_keys_the_user_set(cli: Runner) -> None:
    line = _refused(["simulate", "-e", "square", *SMALL], cli, "--set piston.stroke, --set piston.initial_position",
                    "with experiment.square.amplitude as default.toml gives it")
    assert "--set experiment.square.amplitude" not in line
    _refused(["simulate", "--set", "supply.return_pressure_2=17 MPa"], cli,
             "error: --set supply.return_pressure_2:", "with supply.supply_pressure_2 as default.toml gives it")
    _refused(["simulate", "--set", "supply.return_pressure_2=17 MPa", "--set", "supply.supply_pressure_2=16 MPa"],
             cli, "--set supply.supply_pressure_2, --set supply.return_pressure_2")


# ----------------------------------------------------------------------------- 5. tracebacks that are one line now

@pytest.mark.parametrize("sidecar, fragments", [
    ('[columns]\n"x [mm]" = { channel = "x", unit = 5 }\n', ["unit must be a string", "int 5"]),
    (bytes(range(256)), ["not UTF-8 text"]),
    ("[columns]\n".encode("utf-16"), ["not UTF-8 text"]),
], ids=["unit-5", "binary", "utf-16"])
def test_a_bad_sidecar_is_one_line(sidecar: str | bytes, fragments: list[str], tmp_path: Path,
                                   cli: Runner) -> None:
    data = _rig_copy(tmp_path, "rig.csv")
    side = tmp_path / "rig.csv.toml"
    side.write_bytes(sidecar if isinstance(sidecar, bytes) else sidecar.encode())
    _refused(_fit_args(data), cli, "rig.csv", *fragments)


def test_a_negative_seed_is_one_line(tmp_path: Path, cli: Runner) -> None:
    _refused(["sweep", "--param", "controller.kp=[100, 200]", "--seed", "-5", "--out", str(tmp_path / "s")], cli,
             "--seed", "-5")
    _refused(_fit_args(RIG, "--starts", "2", "--seed", "-5"), cli, "seed", "-5")


def test_a_grid_beyond_memory_is_refused_whatever_max_rows_says(cli: Runner) -> None:
    _refused(["simulate", "--set", "experiment.step.max_rows=10000000000", "--set",
              "experiment.step.sample_time=1e-10 s"], cli, "--set experiment.step.sample_time",
             "3e+09 output rows", "of this machine's memory")
    with pytest.raises(ParameterError, match="this machine's memory"):
        h.Step(duration=1e4, sample_time=1e-6, max_rows=10**30)


def test_api_misuse_raises_a_clear_error() -> None:
    with pytest.raises(ParameterError, match="1 .. 10") as info:
        h.Rodas4(max_steps=2**70)
    assert info.value.key == "Rodas4.max_steps"
    assert h.Rodas4(max_steps=10**12).max_steps == 10**12
    with pytest.raises(ConfigError, match=r"overrides\[0\]: expected a 'KEY=VALUE' string .* got int 5"):
        load_config("default", [5])  # type: ignore[list-item]
    assert isinstance(ConfigError("x"), ValueError)
    with pytest.raises(TypeError, match="base class Experiment commands nothing"):
        h.simulate(h.Actuator(), Experiment())
    with pytest.raises(TypeError, match="base class Experiment commands nothing"):
        h.simulate_batch([h.Actuator()], Experiment())
    m = h.simulate(h.Actuator(), h.Step()).metrics()  # a real experiment: every metric measured
    assert all(math.isfinite(v) for k, v in m.items() if k != "peak_time")  # no overshoot, no peak time
    assert math.isfinite(m["peak_time"]) == (m["overshoot"] > 0.0)


# ----------------------------------------------------------------------------- 6. bounded, and saying what is true

def test_the_number_of_starts_is_bounded(cli: Runner) -> None:
    _refused(_fit_args(RIG, "--starts", "100000"), cli, "starts", "at most 1000")
    with pytest.raises(FitError, match="at most 100000"):
        FitOptions(max_evaluations=10**6)


def test_a_stability_map_is_bounded_by_the_option_it_names(cli: Runner) -> None:
    big = ["stability", "--x", "controller.kp=lin:50:2000:1000", "--y", "accumulators.stiffness=log:1e4:1e8:1000"]
    _refused(big, cli, "the map has 1000000 points (1000 x 1000)", "limit of 100000", "--max-points")
    small = ["stability", "--x", "controller.kp=[100, 200, 300]", "--y", "load.mass=[10, 20, 30]", "--json"]
    _refused([*small, "--max-points", "8"], cli, "9 points", "limit of 8")
    code, _, err = cli([*small, "--max-points", "9"])  # the option exists and raises the limit
    assert code == 0, err


def test_fit_refuses_a_parameter_freed_twice_through_accumulators(cli: Runner) -> None:
    args = ["fit", "--preset", "default", "--data", str(RIG.parent / "rig_step_acc.csv"),
            "--free", "accumulators.stiffness=1e4:2e5:1e7:log", "--free", "accumulator_1.stiffness=1e4:2e5:1e7:log"]
    _refused(args, cli, "--free accumulator_1.stiffness", "--free accumulators.stiffness", "once")


def test_a_sidecar_unit_that_contradicts_the_header_is_refused(tmp_path: Path,
                                                               cli: Runner) -> None:
    data = _rig_copy(tmp_path, "rig.csv")
    (tmp_path / "rig.csv.toml").write_text('[columns]\n"x [mm]" = "m"\n', encoding="utf-8")
    _refused(_fit_args(data), cli, "column 'x [mm]'", "the header says [mm]", "the sidecar unit 'm'")
    (tmp_path / "rig.csv.toml").write_text('[columns]\n"x [mm]" = "mm"\n', encoding="utf-8")  # the same: fine
    assert read_data(data).channels["x"][5] == pytest.approx(read_data(RIG).channels["x"][5])


def test_a_byte_order_mark_in_a_sidecar_is_accepted(tmp_path: Path) -> None:
    data = _rig_copy(tmp_path, "rig.csv")
    plain = read_data(data)
    (tmp_path / "rig.csv.toml").write_bytes('\ufeff[calibration.p1]\noffset = "1 bar"\n'.encode())
    marked = read_data(data)  # read, not skipped: the offset is applied
    np.testing.assert_allclose(marked.channels["p1"], plain.channels["p1"] + 1e5, rtol=0, atol=1e-6)
