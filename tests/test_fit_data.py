"""Measured data: units, sidecars, calibration, and every bad-data case with its one-line error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hydroact
from hydroact.fit import DataError, FitError, FitSet, data_from_dataframe, fit, noise_level, parse_free, read_data

GOOD = """# a comment line
t [ms],x_command [mm],x [mm],p1 [bar],p2 [MPa]
0,0,0.01,80,8.0
1,0,0.02,81,8.1
2,5,0.03,82,8.2
3,5,0.50,83,8.3
"""


def _csv(tmp_path: Path, text: str, name: str = "rig.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_units_in_the_header_are_converted_to_si(tmp_path: Path) -> None:
    d = read_data(_csv(tmp_path, GOOD))
    np.testing.assert_allclose(d.time, [0.0, 1e-3, 2e-3, 3e-3])
    np.testing.assert_allclose(d.channels["x"], [1e-5, 2e-5, 3e-5, 5e-4])
    np.testing.assert_allclose(d.channels["p1"], [8.0e6, 8.1e6, 8.2e6, 8.3e6])
    np.testing.assert_allclose(d.channels["p2"], [8.0e6, 8.1e6, 8.2e6, 8.3e6])
    assert d.measured == ("x", "p1", "p2")


def test_sidecar_units_renames_and_calibration(tmp_path: Path) -> None:
    _csv(tmp_path, "time,pos,p1 [bar],temp\n0,1,1,20\n2,2,2,20\n4,3,3,21\n")
    (tmp_path / "rig.csv.toml").write_text(
        '[columns]\ntime = { channel = "t", unit = "ms" }\npos = { channel = "x", unit = "mm" }\n'
        'temp = "ignore"\n[calibration.p1]\ngain = 2.0\noffset = "1 bar"\n', encoding="utf-8")
    d = read_data(tmp_path / "rig.csv")
    np.testing.assert_allclose(d.time, [0.0, 2e-3, 4e-3])
    np.testing.assert_allclose(d.channels["x"], [1e-3, 2e-3, 3e-3])
    np.testing.assert_allclose(d.channels["p1"], [3e5, 5e5, 7e5])  # 2 * reading + 1 bar
    assert "temp" not in d.channels


def test_time_offset_is_removed(tmp_path: Path) -> None:
    d = read_data(_csv(tmp_path, "t [s],x [m]\n5.0,0\n5.5,1\n6.0,2\n"))
    np.testing.assert_allclose(d.time, [0.0, 0.5, 1.0])
    assert d.time_offset == 5.0


def test_dataframe_with_units() -> None:
    df = pd.DataFrame({"t [ms]": [0.0, 1.0, 2.0], "position": [1.0, 2.0, 3.0]})
    d = data_from_dataframe(df, name="frame", units={"position": "mm"})
    np.testing.assert_allclose(d.channels["x"], [1e-3, 2e-3, 3e-3])


@pytest.mark.parametrize("text, pattern", [
    ("x [mm],p1 [bar]\n1,2\n2,3\n3,4\n", r"rig.csv: column 't': missing"),
    ("t [s],x [mm],temperature [K]\n0,1,2\n1,2,3\n2,3,4\n", r"rig.csv: column 'temperature \[K\]': unknown channel"),
    ("t [s],x\n0,1\n1,2\n2,3\n", r"rig.csv: column 'x': no unit"),
    ("t [s],x [furlongz]\n0,1\n1,2\n2,3\n", r"rig.csv: column 'x \[furlongz\]'.*unknown unit"),
    ("t [s],x [bar]\n0,1\n1,2\n2,3\n", r"rig.csv: column 'x \[bar\]'.*wrong dimension"),
    ("t [s],x [mm],position [mm]\n0,1,1\n1,2,2\n2,3,3\n", r"channel 'x' appears twice"),
    ("t [s],x [mm]\n0,1\n1,2\n1,3\n2,4\n", r"column 't \[s\]', row 3 \(line 4\): duplicate time"),
    ("t [s],x [mm]\n0,1\n2,2\n1,3\n3,4\n", r"column 't \[s\]', row 3 \(line 4\): time goes backwards"),
    ("t [s],x [mm]\n0,1\n1,abc\n2,3\n", r"column 'x \[mm\]', row 2 \(line 3\): not a number: 'abc'"),
    ("t [s],x [mm]\n0,1\n1,\n2,\n3,4\n", r"column 'x \[mm\]', rows 2-3 \(line 3\): missing value \(NaN gap"),
    ("t [s],x [mm]\n0,1\n,2\n2,3\n", r"column 't \[s\]', row 2 \(line 3\): missing time"),
    ("t [s],x_command [mm]\n0,1\n1,2\n2,3\n", r"no measured channel"),
    ("t [s],x [mm]\n0,1\n", r"only 1 data rows"),
    ("", r"empty file"),
])
def test_bad_csv_is_refused_naming_file_column_and_row(tmp_path: Path, text: str, pattern: str) -> None:
    with pytest.raises(DataError, match=pattern) as info:
        read_data(_csv(tmp_path, text))
    assert "\n" not in str(info.value)


def test_unreadable_file() -> None:
    with pytest.raises(DataError, match="cannot read"):
        read_data("no/such/file.csv")


def test_nan_gaps_can_be_interpolated_but_not_at_the_ends(tmp_path: Path) -> None:
    d = read_data(_csv(tmp_path, "t [s],x [mm]\n0,1\n1,\n2,\n3,4\n"), nan="interpolate")
    np.testing.assert_allclose(d.channels["x"], [1e-3, 2e-3, 3e-3, 4e-3])
    with pytest.raises(DataError, match=r"row 1 \(line 2\): missing value at the start or end"):
        read_data(_csv(tmp_path, "t [s],x [mm]\n0,\n1,2\n2,3\n"), nan="interpolate")


def test_bad_sidecar_and_calibration(tmp_path: Path) -> None:
    _csv(tmp_path, "t [s],x [mm]\n0,1\n1,2\n2,3\n")
    side = tmp_path / "rig.csv.toml"
    side.write_text('[columns]\ny = "mm"\n', encoding="utf-8")
    with pytest.raises(DataError, match="sidecar \\[columns\\] names 'y', which is not a column"):
        read_data(tmp_path / "rig.csv")
    side.write_text('[calibration.p1]\noffset = "1 bar"\n', encoding="utf-8")
    with pytest.raises(DataError, match="calibration 'p1': the data have no such column"):
        read_data(tmp_path / "rig.csv")
    side.write_text('[calibration.x]\noffset = "1 bar"\n', encoding="utf-8")
    with pytest.raises(DataError, match="calibration.x.offset: wrong dimension"):
        read_data(tmp_path / "rig.csv")
    side.write_text('[columns\n', encoding="utf-8")
    with pytest.raises(DataError, match="malformed TOML"):
        read_data(tmp_path / "rig.csv")


def test_noise_level_of_white_noise_on_a_smooth_signal() -> None:
    t = np.linspace(0.0, 1.0, 4001)
    rng = np.random.default_rng(3)
    y = np.sin(2 * np.pi * 2 * t) + np.where(t > 0.5, 1.0, 0.0) + rng.normal(0.0, 0.01, t.size)
    assert noise_level(y) == pytest.approx(0.01, rel=0.05)


def _rig_set(tmp_path: Path, duration_ms: int = 50, accumulators: bool = False) -> FitSet:
    rows = ["t [ms],x_command [mm],x [mm],p1 [bar],p2 [bar]"]
    rng = np.random.default_rng(0)
    for k in range(duration_ms + 1):
        rows.append(f"{k},{0 if k < 5 else 1},{rng.normal(0, 0.005)},{80 + rng.normal()},{80 + rng.normal()}")
    d = read_data(_csv(tmp_path, "\n".join(rows) + "\n", "short.csv"))
    act = hydroact.Actuator()
    return FitSet(d, act if accumulators else act.replace(accumulator_1=None, accumulator_2=None))


def test_data_shorter_than_the_experiment(tmp_path: Path) -> None:
    fs = _rig_set(tmp_path)
    fs = FitSet(fs.data, fs.actuator, experiment=hydroact.Step(amplitude=1e-3, duration=0.1))
    free = [parse_free("fluid.bulk_modulus=0.5 GPa:1 GPa:2 GPa", fs.actuator)]
    with pytest.raises(DataError, match=r"short.csv: column 't', row 51: the data end at 0.05 s, before the end "
                                        r"of the experiment \(0.1 s\)"):
        fit([fs], free)


def test_fitted_channel_missing_from_the_data(tmp_path: Path) -> None:
    fs = _rig_set(tmp_path)
    fs = FitSet(fs.data, fs.actuator, channels=("x", "force_load"))
    with pytest.raises(DataError, match="short.csv: column 'force_load': missing"):
        fit([fs], [parse_free("fluid.bulk_modulus=0.5 GPa:1 GPa:2 GPa", fs.actuator)])


@pytest.mark.parametrize("spec, pattern", [
    ("flud.bulk_modulus=1:2:3", "unknown section 'flud'"),
    ("fluid.bulk_modulu=1:2:3", "unknown parameter 'bulk_modulu' of fluid"),
    ("fluid.bulk_modulus=1 GPa:2 GPa", "expected LOWER:START:UPPER"),
    ("fluid.bulk_modulus=1 m:2 m:3 m", "wrong dimension"),
    ("fluid.bulk_modulus=2 GPa:1 GPa:3 GPa", "start 1e\\+09 lies outside"),
    ("servovalve.order=1:1:2", "not a continuous parameter"),
    ("lag.x_command=1 ms:2 ms:3 ms", "a sensor lag needs a measured channel"),
])
def test_bad_free_keys(spec: str, pattern: str) -> None:
    with pytest.raises(FitError, match=pattern):
        parse_free(spec, hydroact.Actuator())


def test_free_key_without_effect_is_refused(tmp_path: Path) -> None:
    fs = _rig_set(tmp_path)  # rigid chambers: no accumulator to be stiff
    free = [parse_free("accumulators.stiffness=1e4:2e5:1e7:log", fs.actuator)]
    with pytest.raises(FitError, match="accumulators.stiffness: has no effect on the fitted channels"):
        fit([fs], free)
    # the Stribeck term is off (breakaway force <= Coulomb force): its velocity changes nothing
    free = [parse_free("piston.stribeck_velocity=1 mm/s:10 mm/s:100 mm/s", fs.actuator)]
    with pytest.raises(FitError, match="piston.stribeck_velocity: has no effect"):
        fit([fs], free)
