"""``hydroact linearize`` and ``hydroact stability``: outputs, JSON, and one-line errors (in process)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hydroact.cli import main


def test_linearize_json_and_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linearize", "--preset", "robot_joint", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    f = rep["frequency"]
    assert rep["stability"]["stable"] and f["omega_h"] > 0 and 0 < f["bandwidth_3db"] and f["phase_margin"] > 0
    assert rep["stability"]["unstable_poles"] == [] and rep["friction"]["verdict"] == "stable without friction"
    assert rep["undetermined"] == [] and any(n.startswith("Coulomb/Stribeck friction excluded") for n in rep["notes"])
    assert rep["valve"]["kp"] == pytest.approx(rep["valve"]["kq"] / rep["valve"]["kc"])
    assert any(p["imag"] > 0 for p in rep["poles"])
    out = tmp_path / "lin"
    assert main(["linearize", "--preset", "default", "--set", "piston.external_force=1 kN", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "hydraulic natural frequency" in text and "wrote" in text
    for name in ("bode.png", "impedance.png", "poles.csv", "summary.json", "matrices.npz", "A.csv", "D.csv"):
        assert (out / name).stat().st_size > 0
    mats = np.load(out / "matrices.npz")
    assert mats["closed_A"].shape == (mats["states"].size,) * 2
    assert list(mats["plant_inputs"]) == ["valve_command", "external_force"]
    # the poles written are the eigenvalues of the matrices written
    ev = np.linalg.eigvals(mats["closed_A"])
    assert max(ev.real) == pytest.approx(json.loads((out / "summary.json").read_text())["stability"]["max_real_part"])


def test_unstable_loop_prints_its_poles_not_margins(capsys: pytest.CaptureFixture[str]) -> None:
    # no dry friction, position feedback alone at 400 1/m, lightly damped accumulators: the piston mode grows
    args = ["linearize", "--preset", "default", "--set", "piston.coulomb_friction=0 N", "--set", "controller.kp=400",
            "--set", "controller.pressure_gain=0", "--set", "controller.ki=0", "--set", "accumulators.damping=40"]
    assert main(args + ["--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    st, f = rep["stability"], rep["frequency"]
    assert not st["stable"] and st["unstable_poles"]
    for key in ("bandwidth_3db", "bandwidth_90deg", "gain_margin", "phase_margin", "static_stiffness"):
        assert f[key] is None, key
    u = st["unstable_poles"][0]
    assert u["growth_rate"] == pytest.approx(st["max_real_part"])
    assert u["doubling_time"] == pytest.approx(math.log(2) / u["growth_rate"])
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "UNSTABLE" in text and "doubles every" in text and "unstable pole" in text
    assert "gain margin" not in text and "bandwidth" not in text.replace("bandwidths", "")
    assert "friction" in text and "no Coulomb friction" in text
    # the same along a trajectory of that loop (a 1 um step, which leaves the valve unsaturated)
    assert main(args + ["--set", "experiment.step.amplitude=1 um", "--at-time", "20 ms"]) == 0
    text = capsys.readouterr().out
    assert "simulation at t = 0.02 s" in text and "UNSTABLE" in text
    assert "gain margin" not in text and "doubles every" in text


def test_undetermined_point_gives_no_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    # near stall the open supply->2 edge works at a few Pa: within the laminar band
    # (position feedback alone: load-pressure feedback would give way before the load is held there)
    args = ["linearize", "--preset", "default", "--set", "piston.external_force=7.8 kN", "--set", "controller.ki=0",
            "--set", "controller.pressure_gain=0", "--set", "controller.kp=200"]
    assert main(args + ["--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["undetermined"] and rep["poles"] is None and rep["frequency"] is None
    assert rep["stability"]["stable"] is None
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "undetermined" in text and "laminar_pressure" in text and "pole [1/s]" not in text


def test_linearize_at_time(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["linearize", "--preset", "default", "--at-time", "20 ms", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["operating_point"]["source"] == "simulation at t = 0.02 s"
    assert rep["operating_point"]["x"] > 1e-4


def test_stability_map_json_and_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["stability", "--preset", "default", "--x", "controller.kp=log:100 1/m:2000 1/m:6",
            "--y", "accumulators.stiffness=[1e5 N/m, 1e7 N/m]", "--controllers", "fixed_area,proportional"]
    assert main(args + ["--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    fr = rep["stable_fraction"]
    assert 0 < fr["fixed_area"] < fr["proportional"] < 1
    assert rep["friction"]["verdict"]  # the configuration's own describing-function verdict
    out = tmp_path / "st"
    assert main(args + ["--out", str(out)]) == 0
    import pandas as pd

    df = pd.read_csv(out / "stability.csv")
    assert len(df) == 2 * 6 * 2 and (out / "stability_map.png").stat().st_size > 0
    assert df.groupby("controller")["stable"].mean()["fixed_area"] == pytest.approx(fr["fixed_area"])


def test_no_steady_state_is_reported_not_a_number(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stability", "--preset", "default", "--x", "piston.external_force=[0 N, 20 kN]",
                 "--y", "controller.kp=[100, 200]", "--controllers", "fixed_area", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "points without a steady state" in text
    import pandas as pd

    df = pd.read_csv(tmp_path / "stability.csv")
    bad = df[df["piston.external_force"] > 1e4]
    assert bad["max_real_part"].isna().all() and bad["reason"].str.contains("steady").all()
    assert not math.isnan(df[df["piston.external_force"] == 0]["max_real_part"].iloc[0])


@pytest.mark.parametrize("args, message", [
    (["linearize", "--preset", "default", "--at-time", "5 s"], "--at-time"),
    (["linearize", "--preset", "default", "--set", "piston.mas=1"], "piston.mas"),
    (["stability", "--preset", "default", "--x", "controller.kp=bogus", "--y", "load.mass=[1, 2]"], "--x"),
    (["stability", "--preset", "default", "--x", "controller.kp=[1, 2]", "--y", "load.mass=[1, 2]",
      "--controllers", "spool"], "--controllers"),
    (["stability", "--preset", "default", "--x", "controller.kp=[1, 2]",
      "--y", "experiment.step.amplitude=[1 mm, 2 mm]"],
     "experiments"),
])
def test_errors_are_one_line_exit_2(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], lines


def test_cli_controller_names_are_the_library_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from hydroact.cli.stability import CONTROLLER_CHOICES as CLI_NAMES
    from hydroact.linear.stability import CONTROLLER_CHOICES

    assert CLI_NAMES == CONTROLLER_CHOICES
    (tmp_path / "keep.txt").write_text("x")
    with pytest.raises(SystemExit):  # the one --out policy: a non-empty folder needs --overwrite
        main(["linearize", "--preset", "default", "--out", str(tmp_path)])
    assert "--overwrite" in capsys.readouterr().err
