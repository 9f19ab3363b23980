"""Errors name a key the way the caller wrote it: ``--set KEY`` on the command line, the key itself
(or ``override '...'``) in the Python API, and the file for a key of a file."""

from __future__ import annotations

from pathlib import Path

import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.config import read_config
from hydroact.errors import ConfigError

CASES = [  # (override, the API's message starts with)
    ("load.mas=5 kg", "load.mas: unknown key; did you mean 'mass'?"),
    ("load.mass=-5 kg", "load.mass: must be >= 0"),
    ("piston.stroke=1 kg", "piston.stroke: wrong dimension"),
    ("loadmass", "override 'loadmass': expected KEY=VALUE"),
]


@pytest.mark.parametrize(("override", "api"), CASES)
def test_the_api_names_the_key_and_the_cli_names_the_option(override: str, api: str,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError) as exc:
        h.load_config("robot_joint", [override])
    assert str(exc.value).startswith(api) and "--set" not in str(exc.value), str(exc.value)
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--preset", "robot_joint", "--set", override])
    assert stop.value.code == 2
    cli = api.replace("override ", "", 1) if api.startswith("override ") else api
    assert capsys.readouterr().err.startswith(f"error: --set {cli}")


def test_a_command_beyond_the_stroke_is_named_by_its_key_when_the_experiment_runs(
        capsys: pytest.CaptureFixture[str]) -> None:
    override = "experiment.step.amplitude=1 m"
    with pytest.raises(ConfigError) as exc:
        read_config("robot_joint", [override]).experiment("step")
    api = "experiment.step.amplitude: the position command reaches 1 m"
    assert str(exc.value).startswith(api) and "--set" not in str(exc.value), str(exc.value)
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--preset", "robot_joint", "--set", override])
    assert stop.value.code == 2
    assert capsys.readouterr().err.startswith(f"error: --set {api}")


def test_a_mapping_of_overrides_is_named_by_its_keys() -> None:
    with pytest.raises(ConfigError, match=r"^load\.mas: unknown key"):
        h.load_config("robot_joint", {"load.mas": "5 kg"})


def test_a_key_of_a_file_is_named_with_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[load]\nmas = 5\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"^cfg\.toml: load\.mas: unknown key"):
        h.load_config(cfg)
    with pytest.raises(SystemExit):
        main(["simulate", str(cfg)])
    assert capsys.readouterr().err.startswith("error: cfg.toml: load.mas: unknown key")
