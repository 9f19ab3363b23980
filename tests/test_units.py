"""Unit parsing at the configuration edge (hydroact.units)."""

from __future__ import annotations

import math

import pytest

from hydroact.units import UnitError, format_value, parse_value

PSI = 0.45359237 * 9.80665 / 0.0254**2  # lbf/in^2 from the definitions of pound, g_n and inch
BAR = 1e5
LPM = 1e-3 / 60.0


@pytest.mark.parametrize(
    ("text", "unit", "expected"),
    [
        ("21 MPa", "Pa", 21e6),
        ("3000 psi", "Pa", 3000 * PSI),
        ("210 bar", "Pa", 210 * BAR),
        ("5 cm^2", "m^2", 5e-4),
        ("2 mm^2", "m^2", 2e-6),
        ("5 ms", "s", 5e-3),
        ("12 L/min", "m^3/s", 12 * LPM),
        ("1.4 GPa", "Pa", 1.4e9),
        ("2e5 N/m", "N/m", 2e5),
        ("2e5N/m", "N/m", 2e5),
        ("  0.3 MPa  ", "Pa", 3e5),
        ("-2 um", "m", -2e-6),
        ("5 cm^3", "m^3", 5e-6),
        ("100 N*s/m", "N*s/m", 100.0),
        ("200 1/m", "1/m", 200.0),
        ("0.67", "", 0.67),
        ("50 %", "", 0.5),
        ("7", "Pa", 7.0),
        ("0.1 Hz", "Hz", 0.1),
    ],
)
def test_parse_units(text: str, unit: str, expected: float) -> None:
    assert parse_value(text, unit, "k") == pytest.approx(expected, rel=1e-15, abs=0.0)


def test_psi_matches_the_rounded_definition() -> None:
    assert parse_value("1 psi", "Pa", "k") == pytest.approx(6894.757, rel=1e-7)


def test_decimal_units_are_exact() -> None:
    # exact rational conversion: the result is the float nearest to the decimal value
    assert parse_value("12 L/min", "m^3/s", "k") == 0.0002
    assert parse_value("5 cm^3", "m^3", "k") == 5e-6
    assert parse_value("1e-5 mm^2", "m^2", "k") == 1e-11


@pytest.mark.parametrize("value", [3, 3.0, 2.5e-4, -1.0, 0])
def test_plain_numbers_are_si(value: float) -> None:
    out = parse_value(value, "m^2", "piston.area_1")
    assert out == float(value) and isinstance(out, float)


def test_hertz_to_angular_frequency() -> None:
    assert parse_value("250 Hz", "rad/s", "k") == pytest.approx(2 * math.pi * 250, rel=1e-15)
    assert parse_value("1570 rad/s", "rad/s", "k") == 1570.0
    assert parse_value("2 rad/s", "Hz", "k") == pytest.approx(1 / math.pi, rel=1e-15)
    assert parse_value("60 rpm", "rad/s", "k") == pytest.approx(2 * math.pi, rel=1e-15)


@pytest.mark.parametrize(
    ("value", "unit", "fragment"),
    [
        ("5 kg", "m^2", "wrong dimension"),
        ("5 mm", "", "wrong dimension"),
        ("3 m/s", "N", "wrong dimension"),
        ("5 furlongz", "m", "unknown unit"),
        ("5 m)(", "m", "cannot parse unit"),
        ("abc", "m", "expected a number"),
        ("", "m", "expected a number"),
        ("nan", "m", "NaN"),
        ("nan mm", "m", "NaN"),
        ("inf Pa", "Pa", "finite"),
        ("-inf", "Pa", "finite"),
        (float("nan"), "m", "NaN"),
        (float("inf"), "m", "finite"),
        (True, "m", "boolean"),
        (False, "", "boolean"),
        ([1, 2], "m", "expected a number"),
        (None, "m", "expected a number"),
        ("10 1/s", "rad/s", "ambiguous"),
        ("1e400 Pa", "Pa", "too large"),
        ("5 __import__('os')", "m", "unit"),
    ],
)
def test_rejects(value: object, unit: str, fragment: str) -> None:
    with pytest.raises(UnitError) as info:
        parse_value(value, unit, "piston.area_1")
    msg = str(info.value)
    assert msg.startswith("piston.area_1: ")
    assert fragment in msg
    assert "\n" not in msg
    assert info.value.key == "piston.area_1"


@pytest.mark.parametrize(
    ("value", "unit", "shown"),
    [
        (16e6, "Pa", "16 MPa"),
        (1.2e9, "Pa", "1.2 GPa"),
        (3e3, "Pa", "3 kPa"),
        (4.901e-4, "m^2", "4.901 cm^2"),
        (6.9e-7, "m^2", "0.69 mm^2"),
        (3e-3, "s", "3 ms"),
        (0.1, "m", "100 mm"),
        (-2e-6, "m", "-2 um"),
        (2 * math.pi * 100, "rad/s", "100 Hz"),
        (0.0, "N", "0 N"),
        (1e8, "N/m", "1e8 N/m"),
    ],
)
def test_format_readable(value: float, unit: str, shown: str) -> None:
    assert format_value(value, unit) == shown


@pytest.mark.parametrize(
    ("value", "unit"),
    [
        (101325.0, "Pa"), (1e-11, "m^2"), (5e-6, "m^3"), (2.5e-4, "m^3/s"), (1 / 3, "m"), (0.1 + 0.2, "s"),
        (2 * math.pi * 250.0, "rad/s"), (3.3e-12, "m^3/(s*Pa)"), (123456.789, "Pa"), (2.0106192982974676e-4, "m^2"),
        (0.015, "Hz"), (7.0e-3, "1/N"),
    ],
)
def test_format_round_trips_exactly(value: float, unit: str) -> None:
    text = format_value(value, unit)
    assert parse_value(text, unit, "k") == value
