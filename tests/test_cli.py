"""The ``hydroact`` command, run for real in subprocesses (``python -m hydroact``).

Subprocesses cost about 1-2 s each (imports and the compiled-code cache), so the
bad-input catalogue runs them concurrently once, in a module fixture, and the
parametrized tests check each outcome.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import pandas as pd
import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.config import load_config
from hydroact.model import layout


class Run(NamedTuple):
    code: int
    out: str
    err: str


def _run(args: list[str], cwd: Path) -> Run:
    proc = subprocess.run([sys.executable, "-m", "hydroact", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    return Run(proc.returncode, proc.stdout, proc.stderr)


# Each entry: id -> (files to write {name: text}, command-line arguments, fragments the error line must contain).
_SIM = ["simulate", "cfg.toml"]
CATALOGUE: dict[str, tuple[dict[str, str], list[str], list[str]]] = {
    "unknown_key": ({"cfg.toml": "[piston]\nmas = 2\n"}, _SIM, ["piston.mas", "did you mean 'mass'"]),
    "unknown_section": ({"cfg.toml": "[pistn]\nmass = 2\n"}, _SIM, ["pistn", "did you mean 'piston'"]),
    "unknown_top_key": ({"cfg.toml": 'nmae = "x"\n'}, _SIM, ["nmae", "did you mean 'name'"]),
    "section_not_table": ({"cfg.toml": "piston = 3\n"}, _SIM, ["piston", "table"]),
    "wrong_dimension": ({"cfg.toml": '[piston]\narea_1 = "5 kg"\n'}, _SIM, ["piston.area_1", "wrong dimension"]),
    "unknown_unit": ({"cfg.toml": '[piston]\nmass = "5 klogram"\n'}, _SIM, ["piston.mass", "unknown unit"]),
    "negative_mass": ({"cfg.toml": "[load]\nmass = -1\n"}, _SIM, ["load.mass", ">= 0"]),
    "zero_area": ({"cfg.toml": "[piston]\narea_2 = 0\n"}, _SIM, ["piston.area_2", "> 0"]),
    "supply_below_return": ({"cfg.toml": '[supply]\nsupply_pressure_2 = "0.2 MPa"\n'}, _SIM,
                            ["supply.supply_pressure_2", "above return"]),
    "time_constant_zero": ({"cfg.toml": '[servovalve]\ntime_constant = "0 ms"\n'}, _SIM,
                           ["servovalve.time_constant", "> 0"]),
    "servovalve_order": ({"cfg.toml": "[servovalve]\norder = 3\n"}, _SIM, ["servovalve.order", "1 or 2"]),
    "nan_value": ({"cfg.toml": "[piston]\nmass = nan\n"}, _SIM, ["piston.mass", "NaN"]),
    "inf_value": ({"cfg.toml": "[piston]\nstroke = inf\n"}, _SIM, ["piston.stroke", "finite"]),
    "nan_string": ({"cfg.toml": '[fluid]\ndensity = "nan kg/m^3"\n'}, _SIM, ["fluid.density", "NaN"]),
    "boolean_number": ({"cfg.toml": "[piston]\nmass = true\n"}, _SIM, ["piston.mass", "boolean"]),
    "string_number": ({"cfg.toml": '[piston]\nmass = "heavy"\n'}, _SIM, ["piston.mass", "expected a number"]),
    "malformed_toml": ({"cfg.toml": 'name = "x"\n\n[piston\nmass = 2\n'}, _SIM, ["cfg.toml", "line 3"]),
    "duplicate_key": ({"cfg.toml": "[piston]\nmass = 2\nmass = 3\n"}, ["config", "show", "cfg.toml"],
                      ["cfg.toml", "line 3"]),
    "missing_file": ({}, ["simulate", "missing.toml"], ["missing.toml", "No such file"]),
    "unknown_preset": ({}, ["simulate", "--preset", "robot_jiont"], ["robot_jiont", "did you mean 'robot_joint'"]),
    "config_show_unknown_preset": ({}, ["config", "show", "nonesuch"], ["nonesuch", "unknown preset"]),
    "set_no_equals": ({}, ["simulate", "--set", "piston.mass"], ["--set", "piston.mass", "KEY=VALUE"]),
    "set_unknown_key": ({}, ["simulate", "--set", "piston.mas=2"], ["--set piston.mas", "did you mean 'mass'"]),
    "set_unknown_section": ({}, ["config", "show", "--set", "pistn.mass=2"], ["pistn", "did you mean 'piston'"]),
    "set_wrong_unit": ({}, ["simulate", "--set", "supply.supply_pressure_1=16 kg"],
                       ["supply.supply_pressure_1", "wrong dimension"]),
    "set_negative_gain": ({}, ["simulate", "--set", "controller.kp=-5"], ["controller.kp", ">= 0"]),
    "set_bad_experiment_key": ({}, ["simulate", "--set", "experiment.amplitude=3 mm"], ["experiment.amplitude"]),
    "unknown_experiment": ({}, ["simulate", "--experiment", "ramp"], ["--experiment", "ramp"]),
    "unknown_option": ({}, ["simulate", "--colour"], ["--colour"]),
    "file_and_preset": ({"cfg.toml": ""}, ["simulate", "cfg.toml", "--preset", "default"], ["--preset"]),
    "unknown_controller": ({"cfg.toml": '[controller]\ntype = "fixed"\n'}, _SIM,
                           ["controller.type", "did you mean 'fixed_area'"]),
    "unknown_law": ({"cfg.toml": '[controller]\ntype = "independent_area"\nlaw = "flow"\n'}, _SIM,
                    ["controller.law", "flow_matched"]),
    "law_for_fixed_area": ({"cfg.toml": '[controller]\nlaw = "flow_matched"\n'}, _SIM, ["controller.law"]),
    "absent_accumulator_extra_keys": ({"cfg.toml": "[accumulator_1]\npresent = false\nstiffness = 3\n"}, _SIM,
                                      ["accumulator_1", "present = false", "stiffness"]),
    "present_not_boolean": ({"cfg.toml": '[accumulator_2]\npresent = "no"\n'}, _SIM, ["accumulator_2.present"]),
    "lap_exceeds_stroke": ({"cfg.toml": '[spool]\nlap_supply_1 = "0.6 mm"\n'}, _SIM, ["spool.lap_supply_1"]),
    "discharge_above_one": ({"cfg.toml": "[valves]\ndischarge_coefficient = 1.2\n"}, _SIM,
                            ["valves.discharge_coefficient", "<= 1"]),
    "negative_stiffness": ({"cfg.toml": '[accumulator_2]\nstiffness = "-2e5 N/m"\n'}, _SIM,
                           ["accumulator_2.stiffness", "> 0"]),
    "dead_volume_zero": ({"cfg.toml": "[chamber_2]\ndead_volume = 0\n"}, _SIM, ["chamber_2.dead_volume"]),
    "initial_position_outside": ({"cfg.toml": '[piston]\ninitial_position = "60 mm"\n'}, _SIM,
                                 ["piston.initial_position", "outside the stroke"]),
    "duration_negative": ({"cfg.toml": '[experiment.step]\nduration = "-1 s"\n'}, _SIM,
                          ["experiment.step.duration", "> 0"]),
    "sample_time_above_duration": ({"cfg.toml": '[experiment.step]\nsample_time = "1 s"\n'}, _SIM,
                                   ["experiment.step.sample_time", "duration"]),
    "pulse_too_long": ({"cfg.toml": '[experiment.disturbance]\npulse_duration = "1 s"\n'},
                       [*_SIM, "--experiment", "disturbance"], ["experiment.disturbance.pulse_duration"]),
    "unknown_experiment_table": ({"cfg.toml": "[experiment.stepp]\n"}, _SIM, ["experiment.stepp", "'step'"]),
    "out_is_a_file": ({"taken": "x"}, ["simulate", "--out", "taken"], ["cannot write output", "taken"]),
    "unknown_solver": ({}, ["simulate", "--solver", "rodas6"], ["--solver", "rodas6"]),
}


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("cli")


@pytest.fixture(scope="module")
def json_runs(work: Path) -> dict[str, Run]:
    """Successful --json runs (also warms the compiled-code cache for the catalogue)."""
    cases = {"default_step": ["simulate", "--json"],
             "robot_joint_disturbance": ["simulate", "--preset", "robot_joint", "--experiment", "disturbance",
                                         "--json", "--set", "load.mass=5 kg"]}
    first = next(iter(cases))
    runs = {first: _run(cases[first], work)}
    with ThreadPoolExecutor(max_workers=2) as pool:
        futs = {k: pool.submit(_run, a, work) for k, a in cases.items() if k != first}
        runs.update({k: f.result() for k, f in futs.items()})
    return runs


@pytest.fixture(scope="module")
def catalogue(work: Path, json_runs: dict[str, Run]) -> dict[str, Run]:
    dirs = {}
    for key, (files, _, _) in CATALOGUE.items():
        d = work / key
        d.mkdir()
        for name, text in files.items():
            (d / name).write_text(text, encoding="utf-8")
        dirs[key] = d
    with ThreadPoolExecutor(max_workers=4) as pool:
        futs = {k: pool.submit(_run, CATALOGUE[k][1], dirs[k]) for k in CATALOGUE}
        return {k: f.result() for k, f in futs.items()}


def test_catalogue_is_large_enough() -> None:
    assert len(CATALOGUE) >= 25


@pytest.mark.parametrize("key", list(CATALOGUE))
def test_bad_input_gives_one_error_line(key: str, catalogue: dict[str, Run]) -> None:
    run = catalogue[key]
    assert run.code == 2, run
    assert "Traceback" not in run.err
    lines = [ln for ln in run.err.splitlines() if ln.strip()]
    assert len(lines) == 1, run.err
    assert run.err.endswith("\n") and len(run.err.splitlines()) == 1
    line = lines[0]
    assert line.startswith("error: ") and len(line) > len("error: ") + 5
    for fragment in CATALOGUE[key][2]:
        assert fragment in line, (fragment, line)
    assert run.out == ""


def _close(a: float | None, b: float) -> bool:
    if a is None:
        return math.isnan(b)
    return a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))


@pytest.mark.parametrize(
    ("case", "preset", "experiment", "overrides"),
    [("default_step", "default", "step", []),
     ("robot_joint_disturbance", "robot_joint", "disturbance", ["load.mass=5 kg"])],
)
def test_json_matches_python_api(case: str, preset: str, experiment: str, overrides: list[str],
                                 json_runs: dict[str, Run]) -> None:
    run = json_runs[case]
    assert run.code == 0, run.err
    lines = [ln for ln in run.out.splitlines() if ln.strip()]
    assert len(lines) == 1
    report = json.loads(run.out)
    assert report["preset"] == preset
    assert report["experiment"] == experiment
    act, exps = load_config(preset, overrides)
    expected = h.simulate(act, exps[experiment]).metrics()
    assert report["metrics"].keys() == expected.keys()
    for k, v in expected.items():
        assert _close(report["metrics"][k], v), (k, report["metrics"][k], v)
    assert report["units"]["peak_pressure_1"] == "Pa"


def test_out_writes_five_files(work: Path) -> None:
    out = work / "out" / "robot"
    run = _run(["simulate", "--preset", "robot_joint", "--experiment", "step", "--out", str(out)], work)
    assert run.code == 0, run.err
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "timeseries.csv.toml", "metrics.json", "config.toml",
                                               "figure.png"}
    df = pd.read_csv(out / "timeseries.csv")
    act, exps = load_config("robot_joint")
    assert list(df.columns) == ["t", *layout.STATE_NAMES, *layout.OUTPUT_NAMES]
    for col in ("t", "x", "p1", "p2", "x_command", "area_s1", "area_r2", "force_actuator", "force_load"):
        assert col in df.columns
    assert df["t"].iloc[-1] == pytest.approx(exps["step"].duration)
    assert json.loads((out / "metrics.json").read_text())["experiment"] == "step"
    again, _ = load_config(out / "config.toml")
    assert again == act
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the table: one line per metric with readable units
    assert "rise time" in run.out and " ms" in run.out and " MPa" in run.out and " J" in run.out
    assert "wrote" in run.out


# ---- in-process checks of the parser (no subprocess needed) --------------------------------

@pytest.mark.parametrize("argv", [["--help"], ["presets", "--help"], ["config", "--help"], ["config", "show", "--help"],
                                  ["simulate", "--help"]])
def test_help(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: hydroact")
    if argv[0] == "simulate":
        for opt in ("--preset", "--experiment", "--set", "--out", "--json"):
            assert opt in out


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"hydroact {h.__version__}"


def test_presets_and_config_show(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("default ") and "robot_joint" in out and "not a datasheet" in out
    assert main(["config", "show", "robot_joint", "--set", "accumulator_1.present=true"]) == 0
    text = capsys.readouterr().out
    path = tmp_path / "shown.toml"
    path.write_text(text, encoding="utf-8")
    act, _ = load_config(path)
    assert act == load_config("robot_joint", ["accumulator_1.present=true"])[0]
    assert 'supply_pressure_1 = "16 MPa"' in text and 'natural_frequency = "250 Hz"' in text


def test_no_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.splitlines()) == 1


def test_metrics_table_shows_every_summary_metric_with_its_unit() -> None:
    """Each metric the library returns has a label and a unit in the table (none falls back to a bare number)."""
    from hydroact.cli.simulate import METRIC_UNITS, metrics_table

    act = h.Actuator()
    for experiment in (h.Step(duration=0.05), h.Disturbance()):
        metrics = h.simulate(act, experiment).metrics()
        assert set(metrics) <= set(METRIC_UNITS), set(metrics) - set(METRIC_UNITS)
        table = metrics_table(metrics)
        rows = [line.rsplit(None, 2) for line in table.splitlines()]
        travel = next(r for r in rows if r[0].startswith("accumulator 1 travel"))
        assert travel[2] == "mm"
        assert float(travel[1]) == pytest.approx(metrics["accumulator_travel_1"] * 1e3, rel=1e-3)
        assert any(r[-1] in ("yes", "no") and r[0].startswith("at rest") for r in
                   (line.rsplit(None, 1) for line in table.splitlines()))


@pytest.mark.parametrize(("argv", "kind"), [
    ([], h.Rodas4), (["--rtol", "1e-8"], h.Rodas5P), (["--rtol", "1e-7"], h.Rodas5P),
    (["--rtol", "1e-8", "--solver", "rodas4"], h.Rodas4), (["--solver", "tsit5rodas4"], h.Tsit5Rodas4),
])
def test_solver_choice(argv: list[str], kind: type, capsys: pytest.CaptureFixture[str]) -> None:
    """``--solver auto`` takes Rodas5P at rtol 1e-7 and tighter; the report names what ran and its metrics
    are that solver's (bit for bit the API's) and the converged ones (rtol 1e-10) to within 1e-5."""
    assert main(["simulate", "--json", *argv]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["solver"] == kind.__name__
    act, exps = load_config("default")
    got = h.simulate(act, exps["step"], kind(rtol=report["rtol"])).metrics()
    converged = h.simulate(act, exps["step"], h.Rodas4(rtol=1e-10)).metrics()
    for k in ("rise_time", "overshoot", "peak_pressure_1", "energy_supply"):
        assert _close(report["metrics"][k], got[k]), k
        assert report["metrics"][k] == pytest.approx(converged[k], rel=1e-5, abs=1e-9), k
