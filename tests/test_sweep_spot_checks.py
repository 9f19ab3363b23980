"""Convergence spot checks of sweeps: the sampled points rerun at a tenth of the tolerance.

The expected changes are computed independently of the sweep machinery: the actuator is
built from the configuration with ``with_values`` and simulated at both tolerances.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import hydroact
from hydroact.cli import main
from hydroact.config import read_config
from hydroact.simulate import metric_changes
from hydroact.studies import plan_sweep
from hydroact.studies.spot_checks import CONVERGENCE_FILE, spot_check

SHORT = ("experiment.step.duration=50 ms", "experiment.disturbance.duration=80 ms")
SPEC = "accumulators.stiffness=log:1e4 N/m:1e8 N/m:5"


def test_spot_check_reruns_the_chosen_points_at_a_tenth_of_the_tolerance() -> None:
    plan = plan_sweep("default", [SPEC], overrides=list(SHORT), rtol=1e-3)
    df = spot_check(plan, 2, seed=4)
    assert len(df) == 4 and df["point"].nunique() == 2 and (df["error"] == "").all()
    assert set(df["experiment"]) == {"step", "disturbance"}
    cfg = read_config("default", list(SHORT))
    for _, row in df.iterrows():
        k = plan.points[int(row["point"]), 0]
        assert row["accumulators.stiffness"] == k
        act = cfg.actuator.with_values(**{"accumulators.stiffness": k})
        exp = cfg.experiments[row["experiment"]]
        loose = hydroact.simulate(act, exp, hydroact.Rodas4(rtol=1e-3))
        tight = hydroact.simulate(act, exp, hydroact.Rodas4(rtol=1e-4))
        changes = metric_changes(loose.metrics(), tight.metrics(), tight)
        assert row["max_change"] == pytest.approx(max(changes.values()), rel=1e-12)
        assert changes[row["worst_metric"]] == max(changes.values())


def test_spot_check_takes_every_point_of_a_small_sweep_and_refuses_zero() -> None:
    plan = plan_sweep("default", [SPEC], overrides=list(SHORT), experiments="step")
    df = spot_check(plan, 50)
    assert sorted(df["point"]) == list(range(5))
    with pytest.raises(ValueError, match="n must be >= 1"):
        spot_check(plan, 0)


def test_cli_check_convergence_writes_the_table_and_warns_when_too_loose(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "o"
    argv = ["sweep", "--preset", "default", "--param", SPEC, "--experiment", "step", "--quiet",
            "--set", SHORT[0], "--out", str(out), "--check-convergence", "3"]
    assert main(argv + ["--rtol", "1e-2"]) == 0
    captured = capsys.readouterr()
    df = pd.read_csv(out / CONVERGENCE_FILE, keep_default_na=False)
    assert len(df) == 3 and "convergence check, 3 runs (3 points) at rtol 0.001" in captured.out
    worst = df["max_change"].astype(float).max()
    assert f"{worst:.2g}" in captured.out
    assert ("warning: a metric changed by" in captured.err) == (worst > 1e-3)
    assert worst > 1e-3  # rtol 1e-2 is far looser than the study tolerance
    # a sweep folder holding the check's table can be overwritten
    assert main(argv + ["--rtol", "3e-5", "--overwrite", "--check-convergence", "1"]) == 0
    assert len(pd.read_csv(out / CONVERGENCE_FILE)) == 1
