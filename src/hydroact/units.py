"""Units at the edge: turn user values such as ``"21 MPa"`` into SI floats, and back.

Inside hydroact every number is SI; the unit of each parameter is in its field's
``metadata["unit"]`` (pint syntax, ``""`` for dimensionless). This module is the
only place where user units are interpreted:

* a plain number (``int`` or ``float``) is taken as SI;
* a string is ``"<number> <unit>"`` (``"3000 psi"``, ``"5 cm^2"``, ``"12 L/min"``,
  ``"2e5 N/m"``) or a bare number (SI); the unit is parsed by pint, the number by
  a regular expression (nothing is ever evaluated);
* booleans, NaN and infinities are rejected, as is a unit of the wrong dimension;
* input is bounded: at most :data:`MAX_NUMBER_CHARS` characters in the number,
  :data:`MAX_UNIT_CHARS` in the unit, and no number in the unit (an exponent or a
  factor) above :data:`MAX_UNIT_NUMBER`, so that no value takes long to parse.

Conversions pint has made are remembered in a small JSON file in the user's cache folder
(``unit-conversions-*.json`` under ``platformdirs.user_cache_dir("hydroact")``): the exact
rational factor of each (unit text, SI unit) pair that converted without error, so that a
later process converts the same units without importing pint (most of a command's start-up).
The file's name is a fingerprint of this module's source and of the installed pint (its
folder, the size and time of its definition files), so a change to either starts a new file;
a file that does not read back exactly (checksum) is ignored, and an unwritable folder only
means no cache. Errors are never cached: every rejected value goes through the checks below
and pint each time.

Frequencies: ``Hz`` means cycles per second. A field in ``rad/s`` given in ``Hz``
is converted with the factor 2 pi (pint alone would treat 1 Hz as 1 rad/s), and
a field in ``Hz`` given in ``rad/s`` is divided by 2 pi. A bare ``1/s`` for such
a field is ambiguous and rejected.

>>> parse_value("21 MPa", "Pa", "supply.supply_pressure_1")
21000000.0
>>> format_value(2.1e7, "Pa")
'21 MPa'
"""

from __future__ import annotations

import functools
import json
import math
import numbers
import os
import re
import sys
from fractions import Fraction
from pathlib import Path
from typing import Any

from .errors import UnitError, shorten

__all__ = ["UnitError", "parse_value", "format_value", "display_unit", "MAX_NUMBER_CHARS", "MAX_UNIT_CHARS",
           "MAX_UNIT_NUMBER"]

#: Longest number accepted in a value string [characters] (a double has 17 significant digits).
MAX_NUMBER_CHARS = 100
#: Longest unit expression accepted [characters].
MAX_UNIT_CHARS = 100
#: Largest number accepted inside a unit expression (exponents such as ``m^3``, factors such as ``1000 L``).
MAX_UNIT_NUMBER = 1000
_NESTED_POWER = re.compile(r"(\^|\*\*)[\s()+\-\d.eE]*(\^|\*\*)")  # a power of a power: 10^10^10
_UNIT_NUMBER = re.compile(r"\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?")

@functools.cache
def _registry() -> Any:
    """The one unit registry of hydroact (``hydroact.units.ureg``), made on first use.

    Exact rational conversion factors make "5 cm^3" exactly the float nearest to 5e-6, so
    written values read back identically. Importing pint and building the registry is most
    of a command's start-up, hence the laziness and pint's on-disk cache of its definitions.
    """
    blocked = "dask" not in sys.modules
    if blocked:  # pint.compat imports dask (about 1 s) for dask-array support hydroact never uses
        sys.modules["dask"] = None  # type: ignore[assignment]
    try:
        import pint
    finally:
        if blocked:
            del sys.modules["dask"]
    try:
        return pint.UnitRegistry(non_int_type=Fraction, cache_folder=":auto:")
    except OSError:  # no writable cache folder: build it from the definitions every time
        return pint.UnitRegistry(non_int_type=Fraction)


def __getattr__(name: str) -> Any:
    if name == "ureg":
        return _registry()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

_NUMBER = re.compile(
    r"^\s*(?P<num>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf|infinity))(?P<unit>.*?)\s*$",
    re.IGNORECASE,
)
_ANGULAR_NAMES = ("radian", "revolution", "turn", "cycle", "degree")


def _check_unit_text(text: str, key: str) -> None:
    """Reject unit text that is too long or would take long to evaluate, before pint sees it."""
    if len(text) > MAX_UNIT_CHARS:
        raise UnitError(key, f"unit {shorten(text)!r} is too long ({len(text)} characters; at most {MAX_UNIT_CHARS})")
    for num in _UNIT_NUMBER.findall(text):
        if float(num) > MAX_UNIT_NUMBER:  # e.g. (km/m)^1000000000: exact arithmetic would take minutes
            raise UnitError(key, f"unit {shorten(text)!r}: the number {shorten(num, 20)} is too large for a unit "
                                 f"expression (at most {MAX_UNIT_NUMBER})")
    if _NESTED_POWER.search(text):
        raise UnitError(key, f"unit {shorten(text)!r}: a power of a power is not accepted; write one exponent")


def _units(text: str, key: str) -> Any:
    _check_unit_text(text, key)
    ureg = _registry()
    from pint.errors import UndefinedUnitError

    try:
        return ureg.parse_units(text)
    except UndefinedUnitError as exc:
        raise UnitError(key, f"unknown unit {shorten(text)!r} ({shorten(exc, 120)})") from None
    except Exception as exc:  # pint raises assorted errors on malformed unit text
        raise UnitError(key, f"cannot parse unit {shorten(text)!r} ({type(exc).__name__})") from None


def _is_frequency(u: Any) -> bool:
    return dict(u.dimensionality) == {"[time]": -1}


def _dims(u: Any) -> str:
    d = dict(u.dimensionality)
    if not d:
        return "dimensionless"
    return "*".join(f"{k.strip('[]')}" + ("" if v == 1 else f"^{int(v) if v == int(v) else float(v)}")
                    for k, v in d.items())


def _name(u: Any) -> str:
    d = dict(u._units)
    if not d:
        return "dimensionless"
    return "*".join(k + ("" if v == 1 else f"^{int(v) if v == int(v) else float(v)}") for k, v in d.items())


def _factor(src: Any, tgt: Any, key: str) -> Fraction:
    from pint.errors import DimensionalityError

    try:
        return Fraction(_registry().Quantity(Fraction(1), src).to(tgt).magnitude)
    except DimensionalityError:
        raise UnitError(
            key, f"wrong dimension: {_name(src)} ({_dims(src)}) cannot be converted to {_name(tgt)} ({_dims(tgt)})"
        ) from None


#: A conversion to an SI unit, as exact factors: ("mul", F): x F; ("hz", F): 2 pi x F (cycles to
#: radians); ("rad", F, G): x F / (2 pi) x G (radians to cycles).
_Recipe = tuple[Any, ...]


def _recipe(src: Any, target: str, key: str) -> _Recipe:
    """How a value in pint units ``src`` converts to the SI unit ``target`` (see :data:`_Recipe`)."""
    tgt = _units(target, key)
    if src == tgt:
        return ("mul", Fraction(1))
    if _is_frequency(tgt) and _is_frequency(src):
        s_src, s_tgt = str(src), str(tgt)
        tgt_angular = any(n in s_tgt for n in _ANGULAR_NAMES)
        src_angular = any(n in s_src for n in _ANGULAR_NAMES)
        if "hertz" in s_src and tgt_angular:
            return ("hz", _factor(src, _registry().parse_units("Hz"), key))
        if src_angular and not tgt_angular:
            return ("rad", _factor(src, _registry().parse_units("rad/s"), key),
                    _factor(_registry().parse_units("Hz"), tgt, key))
        if not ("hertz" in s_src or src_angular):
            raise UnitError(key, f"{_name(src)} is ambiguous for a frequency; write Hz (cycles/s) or rad/s")
    return ("mul", _factor(src, tgt, key))


def _apply(recipe: _Recipe, mag: Fraction) -> float:
    if recipe[0] == "hz":
        return 2.0 * math.pi * float(mag * recipe[1])
    if recipe[0] == "rad":
        return float(mag * recipe[1]) / (2.0 * math.pi) * float(recipe[2])
    return float(mag * recipe[1])


#: Layout of the conversion cache file; part of its fingerprint.
_CACHE_LAYOUT = 1
#: Most conversions the cache holds (a configuration uses a few dozen); beyond, pint is asked each time.
MAX_CACHED_CONVERSIONS = 1000
#: An exact factor as the cache writes it: an integer or a ratio of integers, not too long to parse.
_FRACTION = re.compile(r"-?\d{1,2000}(?:/\d{1,2000})?")


@functools.cache
def _cache_file() -> Path | None:
    """The conversion cache file of this hydroact and pint, or None when it cannot be named."""
    try:
        import hashlib
        import importlib.util

        from platformdirs import user_cache_dir

        spec = importlib.util.find_spec("pint")  # finds, does not import
        pint_dir = Path(spec.origin).parent  # type: ignore[union-attr, arg-type]
        parts = [str(_CACHE_LAYOUT), hashlib.sha256(Path(__file__).read_bytes()).hexdigest(), str(pint_dir)]
        for name in ("__init__.py", "default_en.txt", "constants_en.txt"):  # any (re)install rewrites them
            st = (pint_dir / name).stat()
            parts += [name, str(st.st_size), str(st.st_mtime_ns)]
        folder = Path(user_cache_dir("hydroact", appauthor=False))
    except Exception:  # no pint, no source file (zipped), no home folder: no cache
        return None
    return folder / f"unit-conversions-{hashlib.sha256(chr(0).join(parts).encode()).hexdigest()[:20]}.json"


def _encode(recipe: _Recipe) -> list[str] | None:
    """The recipe as the cache stores it, or None when a factor is too long to store."""
    try:
        out = [recipe[0], *(str(f) for f in recipe[1:])]
    except ValueError:  # more digits than Python converts to text
        return None
    return out if all(_FRACTION.fullmatch(f) for f in out[1:]) else None


def _decode(raw: Any) -> _Recipe | None:
    """The recipe the cache stored, or None when it is not one."""
    if not (isinstance(raw, list) and raw and raw[0] in ("mul", "hz", "rad")
            and len(raw) == (3 if raw[0] == "rad" else 2)
            and all(isinstance(f, str) and _FRACTION.fullmatch(f) for f in raw[1:])):
        return None
    try:
        return (raw[0], *(Fraction(f) for f in raw[1:]))
    except (ValueError, ZeroDivisionError):
        return None


def _checksum(entries: Any) -> str:
    import hashlib

    return hashlib.sha256(json.dumps(entries, sort_keys=True).encode()).hexdigest()


def _read_cache(path: Path | None) -> dict[str, dict[str, list[str]]]:
    """The cached conversions (SI unit -> unit text -> stored recipe); empty when absent or damaged."""
    if path is None:
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        entries = data["entries"]
        if data["sha256"] != _checksum(entries):
            return {}
        if all(_decode(raw) is not None for table in entries.values() for raw in table.values()):
            return entries
    except Exception:  # missing, unreadable, not JSON, another layout: start afresh
        pass
    return {}


@functools.cache
def _conversions() -> dict[str, dict[str, list[str]]]:
    """This process's conversion cache: the file's, plus what this process added."""
    return _read_cache(_cache_file())


def _remember(text: str, target: str, recipe: _Recipe) -> None:
    """Add a conversion to the cache and write the file (atomically; silently not, where it cannot)."""
    raw = _encode(recipe)
    path = _cache_file()
    entries = _conversions()
    if raw is None or path is None or sum(map(len, entries.values())) >= MAX_CACHED_CONVERSIONS:
        return
    entries.setdefault(target, {})[text] = raw
    import tempfile

    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump({"entries": entries, "sha256": _checksum(entries)}, f)
        os.replace(tmp, path)
    except OSError:  # read-only or full: the next process asks pint again
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _convert(mag: Fraction, text: str, target: str, key: str) -> float:
    """``mag`` in the unit ``text`` converted to the SI unit ``target``: from the cache, else by pint."""
    _check_unit_text(text, key)
    known = _decode(_conversions().get(target, {}).get(text))
    if known is None:
        known = _recipe(_units(text, key), target, key)
        _remember(text, target, known)
    return _apply(known, mag)


def parse_value(value: Any, unit: str, key: str) -> float:
    """Convert ``value`` to a float in the SI unit ``unit``.

    Parameters
    ----------
    value : int, float or str
        A plain number (already SI; numpy scalars too) or a string ``"<number> [<unit>]"``.
    unit : str
        Target SI unit in pint syntax; ``""`` means dimensionless.
    key : str
        Dotted parameter name, used in error messages.

    Returns
    -------
    float
        The value in ``unit``.

    Raises
    ------
    UnitError
        Booleans, non-numeric strings, NaN/inf, unknown units, wrong dimension.
    """
    if isinstance(value, bool):
        raise UnitError(key, f"expected a number, got the boolean {str(value).lower()}")
    if isinstance(value, numbers.Real):  # int, float and the numpy scalars
        try:
            out = float(value)
        except OverflowError:
            raise UnitError(key, f"{shorten(value)} is too large") from None
        if math.isnan(out):
            raise UnitError(key, "is NaN")
        if math.isinf(out):
            raise UnitError(key, "must be finite")
        return out
    elif isinstance(value, str):
        m = _NUMBER.match(value)
        if m is None:
            raise UnitError(key, f"expected a number with an optional unit (e.g. '5 {unit or '1'}'), "
                                 f"got {shorten(value)!r}")
        if len(m.group("num")) > MAX_NUMBER_CHARS:
            raise UnitError(key, f"the number in {shorten(value)!r} is too long ({len(m.group('num'))} characters; "
                                 f"at most {MAX_NUMBER_CHARS})")
        num = m.group("num").lower().lstrip("+-")
        if num == "nan":
            raise UnitError(key, "is NaN")
        if num.startswith("inf"):
            raise UnitError(key, "must be finite")
        mag = Fraction(m.group("num"))
        text = m.group("unit").strip()
        try:
            out = float(mag) if not text else _convert(mag, text, unit, key)
        except OverflowError:
            raise UnitError(key, f"{shorten(value)!r} is too large") from None
    else:
        raise UnitError(key, f"expected a number, got {type(value).__name__} {shorten(repr(value))}")
    if not math.isfinite(out):
        raise UnitError(key, f"{shorten(value)!r} overflows in {unit or 'dimensionless'}")
    return out


#: Readable units per SI unit: (threshold, display unit), largest first; the first
#: threshold not above |value| wins, the last entry is the fallback.
_DISPLAY: dict[str, list[tuple[float, str]]] = {
    "Pa": [(1e9, "GPa"), (1e5, "MPa"), (1e3, "kPa"), (0.0, "Pa")],
    "m": [(1.0, "m"), (1e-4, "mm"), (0.0, "um")],
    "m^2": [(1e-4, "cm^2"), (0.0, "mm^2")],
    "m^3": [(1e-3, "L"), (0.0, "cm^3")],
    "s": [(1.0, "s"), (0.0, "ms")],
    "rad/s": [(0.0, "Hz")],
    "m^3/s": [(0.0, "L/min")],
    "m^2/s": [(0.0, "mm^2/s")],
    "m/s": [(0.0, "m/s")],
}


def display_unit(value: float, unit: str) -> str:
    """The readable unit in which :func:`format_value` writes ``value`` given in ``unit``."""
    choices = _DISPLAY.get(unit)
    if not choices or value == 0.0:
        return unit
    for thr, u in choices:
        if abs(value) >= thr:
            return u
    return choices[-1][1]


def _shortest(value: float, unit: str, shown: str, key: str) -> str | None:
    approx = value / parse_value(f"1 {shown}", unit, key)
    for p in range(1, 18):
        c = f"{approx:.{p}g}"
        if 1e-3 <= abs(float(c)) < 1e6:
            c = repr(float(c))
            c = c[:-2] if c.endswith(".0") else c
        elif "e" in c:
            mant, exp = c.split("e")
            c = f"{mant}e{int(exp)}"
        if parse_value(f"{c} {shown}", unit, key) == value:
            return c
    return None


def format_value(value: float, unit: str, key: str = "value") -> str | float:
    """Write an SI ``value`` as a short string in a readable unit that parses back exactly.

    Dimensionless values stay plain floats. The shortest decimal that
    :func:`parse_value` turns back into exactly ``value`` is used; if the readable
    unit needs more digits than SI, SI is used.
    """
    if unit == "":
        return float(value)
    si = _shortest(value, unit, unit, key)
    shown = display_unit(value, unit)
    nice = _shortest(value, unit, shown, key) if shown != unit else None
    if nice is not None and (si is None or len(nice.lstrip("-")) <= len(si.lstrip("-")) + 2):
        return f"{nice} {shown}"
    return f"{si} {unit}" if si is not None else f"{value!r} {unit}"
