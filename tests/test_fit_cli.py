"""``hydroact fit``: outputs that load back, JSON on stdout, one-line errors with exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import hydroact
from hydroact.cli import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fit"
RIGID = ["--set-for", "1", "accumulator_1.present=false", "--set-for", "1", "accumulator_2.present=false"]
# the documented truth of the example data (examples/fit/make_rig_data.py) for what is not fitted here
TRUTH = ["--set", "fluid.bulk_modulus=0.9 GPa", "--set", "piston.viscous_friction=250 N*s/m",
         "--set", "valves.discharge_coefficient=0.62"]
BASE = ["fit", "--preset", "default", *TRUTH, "--data", str(EXAMPLES / "rig_step_rigid.csv"),
        "--data", str(EXAMPLES / "rig_step_acc.csv"), *RIGID,
        "--free", "servovalve.time_constant=0.5 ms:3 ms:20 ms:log", "--free", "lag.x=0.1 ms:0.5 ms:5 ms:log"]


def test_fit_writes_every_output_and_the_fitted_toml_loads_back(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                                                ) -> None:
    out = tmp_path / "out"
    code = main(BASE + ["--free", "accumulators.stiffness=1e4:2e5:1e7:log:per-set", "--set-for", "2",
                        "piston.mass=0.5 kg", "--like", "2", "--validate", str(EXAMPLES / "rig_step_acc_8mm.csv"),
                        "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "servovalve.time_constant" in text and "validation on held-out data" in text
    for name in ("fit.json", "fitted_1.toml", "fitted_2.toml", "overlay_1.png", "residuals_2.png",
                 "overlay_3.png", "report.html"):
        assert (out / name).stat().st_size > 0, name
    report = json.loads((out / "fit.json").read_text())
    tau = next(p for p in report["parameters"] if p["name"] == "servovalve.time_constant")
    assert tau["ci_low"] < 4e-3 < tau["ci_high"]  # the documented truth of the example data
    act, _ = hydroact.load_config(out / "fitted_2.toml")
    assert act.servovalve.time_constant == tau["value"]
    assert act.accumulator_1.stiffness == next(p["value"] for p in report["parameters"]
                                               if p["name"].startswith("accumulators.stiffness@2:"))
    rigid, _ = hydroact.load_config(out / "fitted_1.toml")
    assert rigid.accumulator_1 is None
    assert "Parameter identification" in (out / "report.html").read_text()
    assert len(report["validation"]) == 3
    assert all(q["fit_percent"] > 97 for q in report["validation"])


def test_fit_json_prints_only_json(capsys: pytest.CaptureFixture[str]) -> None:
    # the rig is at rest at t = 0: the start measured in the first samples differs from the rest state by the
    # noise only, so the fit (the truth given for what is not fitted) still covers the truth
    assert main(BASE + ["--set", "accumulators.stiffness=3e5 N/m", "--json", "--initial", "data",
                        "--initial-samples", "8"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert {p["name"] for p in doc["parameters"]} == {"servovalve.time_constant", "lag.x"}
    assert doc["options"]["initial"] == "data" and doc["options"]["initial_samples"] == 8
    for p, true in zip(sorted(doc["parameters"], key=lambda p: p["name"]), (1e-3, 4e-3)):  # the documented truth
        assert p["ci_low"] < true < p["ci_high"], p
    assert captured.err == ""


@pytest.mark.parametrize("extra, pattern", [
    (["--free", "fluid.bulk_modulu=1:2:3"], "unknown parameter 'bulk_modulu' of fluid"),
    (["--set-for", "5", "piston.mass=1"], "--set-for 5: no such data set"),
    (["--noise", "x=5 bar"], "--noise x: wrong dimension"),
    (["--noise", "q=5"], "unknown channel 'q'"),
    (["--channels", "x,force_load"], "rig_step_rigid.csv: column 'force_load': missing"),
    (["--data", "nope.csv"], "cannot read 'nope.csv'"),
    (["--experiment", "step"], r"the data end at 0.25 s, before the end of the experiment \(0.3 s\)"),
    (["--initial-samples", "0"], "initial_samples must be positive, got 0"),
])
def test_bad_input_is_one_line_with_exit_code_2(extra: list[str], pattern: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(BASE + extra)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error: ")
    assert __import__("re").search(pattern, err), err
