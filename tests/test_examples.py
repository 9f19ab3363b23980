"""The shipped examples run and print what they promise (in-process, from the repository root).

The compliance example is checked against the paper's trend (softer accumulators: slower
and gentler, Wells et al. 1990, Figs. 4-5), the others against the library called directly.
"""

from __future__ import annotations

import math
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.linear import frequency_analysis, linear_model

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _run(script: str, args: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> str:
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", [script, *args])
    runpy.run_path(str(EXAMPLES / script), run_name="__main__")
    return capsys.readouterr().out


def test_my_joint_is_the_readme_tour_file_and_simulates(capsys: pytest.CaptureFixture[str]) -> None:
    text = (EXAMPLES / "my_joint.toml").read_text(encoding="utf-8")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    body = text.split("\n", 1)[1]  # after the comment line naming the file
    assert body in readme, "examples/my_joint.toml differs from the README's tour"
    assert main(["simulate", str(EXAMPLES / "my_joint.toml"), "--json"]) == 0
    assert '"actuator": "my joint"' in capsys.readouterr().out


def test_my_joint_is_a_sound_design() -> None:
    """The tour's flagship is a design one could build: stable with margins without relying on
    Coulomb friction (its smoothed sign acts as a large damper at rest), no accumulator on a stop,
    and chamber pressures within their supplies, in the step and the disturbance experiments."""
    act, exps = h.load_config(str(EXAMPLES / "my_joint.toml"))
    frictionless = act.with_values(**{"piston.coulomb_friction": 0.0})
    stable, max_real, _ = h.closed_loop_stability(frictionless)
    assert stable and max_real < 0
    fa = frequency_analysis(linear_model(frictionless))
    assert 20 * math.log10(fa.gain_margin) >= 6.0 and fa.phase_margin >= 45.0, (fa.gain_margin, fa.phase_margin)
    supply = {1: act.supply.supply_pressure_1, 2: act.supply.supply_pressure_2}
    for a in (act, frictionless):
        for name in ("step", "disturbance"):
            m = h.simulate(a, exps[name]).metrics()
            for i in (1, 2):
                assert m[f"accumulator_travel_fraction_{i}"] < 0.9, (name, i, m)  # off its stops
                assert m[f"peak_pressure_{i}"] <= supply[i], (name, i, m)
            assert m["settled"], (name, m)
            if name == "step":
                assert m["overshoot"] < 5.0 and m["rise_time"] < 0.1, m


def test_step_response_prints_the_metrics_of_simulate(monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = _run("step_response.py", [], monkeypatch, capsys)
    act, exps = h.load_config(str(EXAMPLES / "my_joint.toml"))
    m = h.simulate(act, exps["step"]).metrics()
    assert out.startswith("my joint: 5 mm step, 200 ms simulated")
    assert f"rise time (10-90 %): {m['rise_time'] * 1e3:.3f} ms" in out
    assert f"peak pressure, chamber 1: {m['peak_pressure_1'] / 1e6:.3f} MPa" in out


def test_compliance_tradeoff_shows_the_papers_trend(monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = _run("compliance_tradeoff.py", [], monkeypatch, capsys)
    rows = [[float(v) for v in line.split()] for line in out.strip().splitlines()[1:]]
    k, rise, force = zip(*rows)
    assert list(k) == sorted(k) and len(k) == 4
    assert all(b < a for a, b in zip(rise, rise[1:])), rise      # stiffer: faster
    assert all(b > a for a, b in zip(force, force[1:])), force   # stiffer: harsher


def test_stiffness_sweep_writes_a_resumable_sweep(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = _run("stiffness_sweep.py", [str(tmp_path / "sweep")], monkeypatch, capsys)
    assert out.startswith("6 points: 6 ok, 0 failed")
    assert (tmp_path / "sweep" / "results.csv").is_file()
    assert out.count(" ok ") == 6


def test_hardware_study_writes_its_tables_and_figures(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    out = _run("hardware_study.py", ["--preset", "default", "--out", str(tmp_path), "--quick"], monkeypatch, capsys)
    names = ("hardware_accumulators", "hardware_amplitude", "hardware_supply")
    assert out.split() == [str(tmp_path / f"{n}.{ext}") for n in names for ext in ("csv", "png")]
    a = pd.read_csv(tmp_path / "hardware_accumulators.csv")
    # the script's table is the library's: the gas volume of each stiffness from the gas law at the rest pressure
    p = 8.15e6  # the default actuator's rest pressure
    assert np.allclose(a.gas_volume_1, 1.4 * p / (a.stiffness * 0.75 ** (1 / 1.4)), rtol=1e-3)
    assert (tmp_path / "hardware_supply.png").stat().st_size > 10_000
