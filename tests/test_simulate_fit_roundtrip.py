"""``hydroact fit`` reads ``hydroact simulate --out``'s own time series, and recovers a parameter from it.

The simulated response is made with a known servovalve time constant (4 ms, not the preset's
3 ms); the fit starts from 2 ms and must land on 4 ms within its standard error. The data are
noise-free, so the only error left is the solver's (rtol 1e-6): the estimate must also agree
to 1e-5 relative, far inside the distance from the start.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pandas as pd
import pytest

from hydroact.cli import main
from hydroact.fit.data import CHANNELS, read_data

TRUE_TAU = 4e-3  # [s]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "run"
    code = main(["simulate", "--preset", "default", "--set", f"servovalve.time_constant={TRUE_TAU} s",
                 "--set", "experiment.step.start_time=10 ms", "--set", "experiment.step.duration=150 ms",
                 "--out", str(out)])
    assert code == 0
    return out


def test_the_time_series_carries_its_units_in_a_sidecar(simulated: Path) -> None:
    side = tomllib.loads((simulated / "timeseries.csv.toml").read_text(encoding="utf-8"))["columns"]
    columns = list(pd.read_csv(simulated / "timeseries.csv", nrows=1).columns)
    assert list(side) == columns  # every column declared, in order
    for col in columns:
        assert side[col] == (CHANNELS[col] or "-" if col in CHANNELS else "ignore"), col
    data = read_data(simulated / "timeseries.csv")
    assert set(data.channels) == {c for c in CHANNELS if c != "t"}  # every channel the simulation has
    df = pd.read_csv(simulated / "timeseries.csv")
    assert data.channels["p1"] == pytest.approx(df["p1"].to_numpy(), rel=0, abs=0)  # SI in, SI out
    assert data.duration == pytest.approx(0.15)


def test_fitting_the_simulated_response_recovers_the_parameter(simulated: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    code = main(["fit", "--preset", "default", "--data", str(simulated / "timeseries.csv"),
                 "--free", "servovalve.time_constant=0.5 ms:2 ms:20 ms:log", "--json"])
    assert code == 0
    (par,) = json.loads(capsys.readouterr().out)["parameters"]
    assert par["start"] == pytest.approx(2e-3)
    # noise-free data: what is left is the solver's error (about 1e-7 relative), not noise, so the standard
    # error (from those residuals) is no yardstick for it; both must be tiny
    assert par["value"] == pytest.approx(TRUE_TAU, rel=1e-5), par
    assert 0.0 < par["stderr"] < 1e-5 * TRUE_TAU, par
