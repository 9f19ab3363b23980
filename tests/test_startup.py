"""What makes the command start fast: the unit-conversion cache, and numba loading without all of scipy.linalg.

Both must give exactly what the slow path gives: values from the cache equal pint's, bit for
bit, and no error is ever served from it; after the command, ``scipy.linalg`` imports and works
as usual.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hydroact import units
from hydroact.config import read_config
from hydroact.units import UnitError, parse_value

PSI = 0.45359237 * 9.80665 / 0.0254**2  # lbf/in^2 from the definitions of pound, g_n and inch

#: (value, SI unit) pairs: every kind of conversion (factor, identity, dimensionless, cycles <-> radians).
CASES = [
    ("21 MPa", "Pa"), ("3000 psi", "Pa"), ("210 bar", "Pa"), ("5 cm^2", "m^2"), ("5 ms", "s"),
    ("12 L/min", "m^3/s"), ("2e5 N/m", "N/m"), ("-2 um", "m"), ("5 cm^3", "m^3"), ("100 N*s/m", "N*s/m"),
    ("50 %", ""), ("0.1 Hz", "Hz"), ("250 Hz", "rad/s"), ("1570 rad/s", "rad/s"), ("2 rad/s", "Hz"),
    ("60 rpm", "rad/s"), ("3.3e-12 m^3/(s*Pa)", "m^3/(s*Pa)"), ("7 1/N", "1/N"), ("1 (km/m)^100", ""),
    ("1e-5 mm^2", "m^2"),
]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh, empty conversion cache in ``tmp_path`` for this test."""
    path = tmp_path / "cache" / "unit-conversions-test.json"
    monkeypatch.setattr(units, "_cache_file", lambda: path)
    units._conversions.cache_clear()
    yield path
    units._conversions.cache_clear()


def _no_pint(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse() -> None:
        raise AssertionError("pint consulted")

    monkeypatch.setattr(units, "_registry", refuse)


def _new_process() -> None:
    units._conversions.cache_clear()  # as a new process: the cache is read from the file again


def test_cached_conversions_equal_pints_bit_for_bit(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    by_pint = [parse_value(v, u, "k") for v, u in CASES]
    assert cache.is_file()
    _new_process()
    _no_pint(monkeypatch)
    from_cache = [parse_value(v, u, "k") for v, u in CASES]
    assert from_cache == by_pint
    # and the values are the right ones (closed forms), not just the same ones
    expect = {"3000 psi": 3000 * PSI, "250 Hz": 2 * math.pi * 250, "2 rad/s": 1 / math.pi, "60 rpm": 2 * math.pi,
              "1 (km/m)^100": 1e300}
    exact = {"12 L/min": 2e-4, "5 cm^3": 5e-6, "1e-5 mm^2": 1e-11, "50 %": 0.5}  # the float nearest the decimal
    for (value, _), got in zip(CASES, from_cache):
        if value in expect:
            assert got == pytest.approx(expect[value], rel=1e-15, abs=0.0), value
        if value in exact:
            assert got == exact[value], value


def test_a_cached_unit_serves_other_numbers_and_not_other_targets(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    parse_value("1 MPa", "Pa", "k")
    _new_process()
    _no_pint(monkeypatch)
    assert parse_value("16 MPa", "Pa", "k") == 16e6
    with pytest.raises(AssertionError, match="pint consulted"):  # MPa -> kPa is not cached: it asks pint
        parse_value("16 MPa", "kPa", "k")


@pytest.mark.parametrize(("value", "unit", "fragment"), [
    ("5 kg", "m^2", "wrong dimension"), ("5 furlongz", "m", "unknown unit"), ("10 1/s", "rad/s", "ambiguous"),
    ("5 m)(", "m", "cannot parse unit"),
])
def test_errors_are_never_cached(cache: Path, value: str, unit: str, fragment: str) -> None:
    with pytest.raises(UnitError) as first:
        parse_value(value, unit, "piston.area_1")
    _new_process()
    with pytest.raises(UnitError) as again:
        parse_value(value, unit, "piston.area_1")
    assert fragment in str(first.value) and str(again.value) == str(first.value)
    assert value.split(" ", 1)[1] not in units._conversions().get(unit, {})


@pytest.mark.parametrize("damage", ["not json", "checksum", "recipe", "float factor"])
def test_a_damaged_cache_file_is_ignored(cache: Path, damage: str) -> None:
    parse_value("3000 psi", "Pa", "k")
    data = json.loads(cache.read_text())
    if damage == "not json":
        cache.write_text(cache.read_text()[:-5])
    else:
        if damage == "checksum":
            data["entries"]["Pa"]["psi"] = ["mul", "1"]  # a different factor, checksum not updated
        else:
            data["entries"]["Pa"]["psi"] = ["exp", "1"] if damage == "recipe" else ["mul", "6894.757"]
            data["sha256"] = units._checksum(data["entries"])
        cache.write_text(json.dumps(data))
    _new_process()
    assert units._conversions() == {}
    assert parse_value("3000 psi", "Pa", "k") == pytest.approx(3000 * PSI, rel=1e-15)


def test_an_unwritable_cache_folder_means_no_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "file").write_text("a file where the folder should be")
    monkeypatch.setattr(units, "_cache_file", lambda: tmp_path / "file" / "unit-conversions-x.json")
    units._conversions.cache_clear()
    try:
        assert parse_value("210 bar", "Pa", "k") == 210e5
        assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    finally:
        units._conversions.cache_clear()


def test_the_cache_is_bounded(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(units, "MAX_CACHED_CONVERSIONS", 2)
    values = [parse_value(v, "Pa", "k") for v in ("1 MPa", "1 bar", "1 psi")]
    assert values[:2] == [1e6, 1e5]
    assert sum(map(len, json.loads(cache.read_text())["entries"].values())) == 2


def test_the_cache_is_named_for_this_source_and_pint() -> None:
    path = units._cache_file()
    assert path is not None and path.name.startswith("unit-conversions-") and path.suffix == ".json"


def _python(code: str, tmp_path: Path) -> str:
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env,
                          timeout=600).stdout


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the cache folder is moved with XDG_CACHE_HOME")
def test_a_warm_simulate_command_loads_neither_pint_nor_scipy_linalg(tmp_path: Path) -> None:
    code = ("import io, json, sys, contextlib; from hydroact.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out: main(['simulate', '--json'])\n"
            "loaded = sorted(m for m in ('pint', 'scipy.linalg', 'scipy.linalg._basic', 'numpy.testing') "
            "if m in sys.modules)\n"
            "import numpy as np, numba, scipy.linalg\n"  # the ordinary import afterwards, and numba's BLAS
            "a = np.array([[2.0, 1.0], [1.0, 3.0]]); b = np.array([1.0, 2.0])\n"
            "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
            "print(json.dumps({'out': out.getvalue(), 'loaded': loaded, 'solve': scipy.linalg.solve(a, b).tolist(), "
            "'dot': dot(a, b).tolist(), 'capi': len(scipy.linalg.cython_blas.__pyx_capi__)}))")
    cold = json.loads(_python(code, tmp_path))  # fills the unit cache
    warm = json.loads(_python(code, tmp_path))
    assert "pint" in cold["loaded"] and warm["loaded"] == []
    assert warm["out"] == cold["out"] and json.loads(warm["out"])["metrics"]["rise_time"] > 0
    assert warm["solve"] == pytest.approx([0.2, 0.6], rel=1e-14) and warm["dot"] == [4.0, 7.0] and warm["capi"] > 0


def test_the_default_preset_reads_the_same_from_the_cache(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    by_pint = read_config("default", ["accumulator_1.stiffness=2e5 N/m", "experiment.step.amplitude=2 mm"])
    _new_process()
    _no_pint(monkeypatch)
    cached = read_config("default", ["accumulator_1.stiffness=2e5 N/m", "experiment.step.amplitude=2 mm"])
    assert cached.actuator == by_pint.actuator and cached.experiments == by_pint.experiments


def test_scipy_linalg_asked_for_while_numba_loads_is_the_real_one(tmp_path: Path) -> None:
    """A numba extension that uses scipy.linalg while the registries load gets the real module."""
    code = ("import sys, numpy as np, numba.core.cpu as cpu\n"
            "load = cpu.CPUContext.load_additional_registries\n"
            "def extension(self):\n"
            "    import scipy.linalg\n"
            "    extension.solve = scipy.linalg.solve(np.eye(2), np.array([1.0, 2.0])).tolist()\n"
            "    return load(self)\n"
            "cpu.CPUContext.load_additional_registries = extension\n"
            "from hydroact.cli.common import load_numba_registries\n"
            "load_numba_registries()\n"
            "import scipy.linalg\n"
            "print(extension.solve, 'scipy.linalg._basic' in sys.modules, scipy.linalg.lu_factor is not None)")
    assert _python(code, tmp_path).split() == ["[1.0,", "2.0]", "True", "True"]


def test_listing_the_presets_imports_neither_numpy_nor_the_configuration(tmp_path: Path) -> None:
    code = ("import io, json, sys, contextlib; from hydroact.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out: rc = main(['presets'])\n"
            "print(json.dumps({'rc': rc, 'out': out.getvalue(), "
            "'loaded': sorted(m for m in ('numpy', 'hydroact.config', 'pint') if m in sys.modules)}))")
    got = json.loads(_python(code, tmp_path))
    from hydroact.config import preset_names, preset_source  # the configuration's own names, re-exported

    assert got["rc"] == 0 and got["loaded"] == []
    width = max(len(n) for n in preset_names())
    assert got["out"].splitlines() == [f"{n:<{width}}  {preset_source(n)}" for n in preset_names()]
    assert {"default", "robot_joint"} <= set(preset_names())
