"""Measured responses: read a CSV file or a pandas DataFrame into SI arrays, with checks.

A column header carries its unit in brackets (``t [ms]``, ``x [mm]``, ``p1 [bar]``), or
the units come from a sidecar TOML file next to the data (``rig.csv.toml`` or
``rig.toml``)::

    [columns]
    t = "ms"                                   # unit of a column named like a channel
    "Position (mm)" = { channel = "x", unit = "mm" }   # a column with another name
    temperature = "ignore"                     # a column that is not used

    [calibration.p1]                           # physical = gain * reading + offset
    gain = 1.002
    offset = "1.013 bar"                       # gauge transducer -> absolute pressure

Channels are the signals of a :class:`~hydroact.result.Result` that a rig measures:
``x``, ``v``, ``p1``, ``p2``, ``force_actuator``, ``force_load``, ``valve_command``, and
the commands ``x_command``, ``force_command`` (aliases: ``time``, ``position``,
``velocity``, ``force``, ``u``). Pressures are absolute, as everywhere in hydroact.

Every problem is a :class:`DataError` whose message is one line naming the file, the
column and the row (data rows count from 1; for a CSV file the line number is given too).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UserError
from ..experiments import CommandSeries
from ..units import UnitError, parse_value

__all__ = [
    "CHANNELS",
    "COMMANDS",
    "DataError",
    "MeasuredData",
    "data_from_dataframe",
    "noise_level",
    "read_data",
]

#: SI unit of every channel a data set may hold ("" = dimensionless).
CHANNELS: dict[str, str] = {
    "t": "s", "x": "m", "v": "m/s", "p1": "Pa", "p2": "Pa", "force_actuator": "N", "force_load": "N",
    "valve_command": "", "x_command": "m", "force_command": "N",
}
#: Channels that are inputs of the experiment, never fitted.
COMMANDS = ("x_command", "force_command")
_ALIASES = {"time": "t", "position": "x", "velocity": "v", "force": "force_actuator", "u": "valve_command"}
#: Largest magnitude of a sample by SI unit, far beyond any hydraulic actuator (1 km, 10 km/s, 10 GPa,
#: 10 GN, a valve command of 1e6, 30 years): past it a sample is corrupt or its unit wrong, and its
#: square would overflow the fit's sums.
MAX_MAGNITUDE = {"m": 1e3, "m/s": 1e4, "Pa": 1e10, "N": 1e10, "": 1e6, "s": 1e9}
_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*$")
_DIMENSIONLESS = ("", "-", "1")


class DataError(UserError):
    """Measured data are unusable; the message is one line naming file, column and row."""


@dataclass(frozen=True)
class MeasuredData:
    """One measured response in SI units.

    Parameters
    ----------
    name : str
        Where the data came from (a file name), used in messages.
    time : ndarray
        Sample times from the first sample, strictly increasing, starting at 0 [s].
    channels : dict of str to ndarray
        Measured signals by channel name (see :data:`CHANNELS`), SI units, calibrated.
    time_offset : float
        Time of the first sample in the source, subtracted from ``time`` [s].
    units : dict of str to str
        The unit each channel was given in (for reports).
    """

    name: str
    time: np.ndarray
    channels: dict[str, np.ndarray]
    time_offset: float = 0.0
    units: dict[str, str] = field(default_factory=dict)

    @property
    def measured(self) -> tuple[str, ...]:
        """Channels that can be fitted (everything but the commands)."""
        return tuple(c for c in self.channels if c not in COMMANDS)

    @property
    def duration(self) -> float:
        """Time of the last sample [s]."""
        return float(self.time[-1])

    @property
    def sample_time(self) -> float:
        """Median sample spacing [s]."""
        return float(np.median(np.diff(self.time)))

    def command_experiment(self, interpolation: str = "hold") -> CommandSeries:
        """A command-series experiment driven by the data's ``x_command`` (and ``force_command``).

        Parameters
        ----------
        interpolation : {"hold", "linear"}
            Between samples: a digital controller holds its set point (``"hold"``).

        Returns
        -------
        CommandSeries
            Samples where the commands do not change are dropped (fewer solver restarts).
        """
        if "x_command" not in self.channels:
            raise DataError(f"{self.name}: column 'x_command': missing; the data cannot drive the experiment "
                            "(give an experiment instead, e.g. the configuration's [experiment.step])")
        t, x = self.time, self.channels["x_command"]
        f = self.channels.get("force_command")
        keep = np.ones(t.size, dtype=bool)
        if interpolation == "hold":
            change = np.diff(x) != 0.0
            if f is not None:
                change |= np.diff(f) != 0.0
            keep[1:] = change
        exp = CommandSeries(duration=self.duration, sample_time=self.sample_time, time=tuple(t[keep].tolist()),
                            position=tuple(x[keep].tolist()),
                            force=None if f is None else tuple(f[keep].tolist()), interpolation=interpolation)
        return exp

    def initial_position(self, samples: int = 5) -> float:
        """Mean measured position over the first samples, before the command moves [m].

        Parameters
        ----------
        samples : int
            At most this many samples are averaged.
        """
        if "x" not in self.channels:
            raise DataError(f"{self.name}: column 'x': missing; needed for the initial state from the data")
        n = samples
        if "x_command" in self.channels:
            moved = np.nonzero(self.channels["x_command"] != self.channels["x_command"][0])[0]
            if moved.size:
                n = max(1, min(n, int(moved[0])))
        return float(np.mean(self.channels["x"][:n]))


def noise_level(y: np.ndarray) -> float:
    """Standard deviation of white measurement noise estimated from the data alone.

    Second differences of a smooth signal sampled fast are nearly zero; of white
    noise with standard deviation s they have standard deviation s sqrt(6). The
    median absolute deviation makes the estimate ignore the few samples where the
    signal itself bends sharply (a step edge).

    Parameters
    ----------
    y : ndarray
        Uniformly sampled signal (any unit).

    Returns
    -------
    float
        Noise standard deviation, in the unit of ``y``; 0 for a noise-free signal.
    """
    d2 = np.diff(np.asarray(y, dtype=float), 2)
    if d2.size < 3:
        return 0.0
    return float(1.482602218505602 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


# --------------------------------------------------------------------------- parsing

def _where(name: str, row: int | None, line_offset: int | None) -> str:
    if row is None:
        return ""
    return f", row {row}" + ("" if line_offset is None else f" (line {row + line_offset})")


def _channel_name(raw: str) -> str:
    name = raw.strip()
    return _ALIASES.get(name, name)


def _factor(unit: str, si: str, key: str) -> float:
    if si == "" and unit.strip() in _DIMENSIONLESS:
        return 1.0
    try:
        return parse_value(f"1 {unit}", si, key)
    except UnitError as exc:
        raise DataError(str(exc)) from None


def _read_sidecar(path: Path) -> tuple[dict[str, Any], Path | None]:
    for side in (path.with_name(path.name + ".toml"), path.with_suffix(".toml")):
        if side.exists() and side != path:
            try:  # utf-8-sig: a byte order mark is accepted, as in configuration files
                return tomllib.loads(side.read_text(encoding="utf-8-sig")), side
            except OSError as exc:
                raise DataError(f"cannot read {str(side)!r}: {exc.strerror or exc}") from None
            except UnicodeDecodeError as exc:
                raise DataError(f"{side.name}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the sidecar as "
                                "UTF-8") from None
            except tomllib.TOMLDecodeError as exc:
                raise DataError(f"{side.name}: malformed TOML: {exc}") from None
    return {}, None


def _column_specs(columns: list[str], sidecar: Mapping[str, Any], src: str) -> dict[str, tuple[str, str]]:
    """Column -> (channel, unit) for every used column; unknown or unit-less columns raise."""
    declared = sidecar.get("columns", {})
    if not isinstance(declared, dict):
        raise DataError(f"{src}: sidecar [columns] must be a table")
    for k in sidecar:
        if k not in ("columns", "calibration"):
            raise DataError(f"{src}: sidecar: unknown table {k!r} (known: columns, calibration)")
    specs: dict[str, tuple[str, str]] = {}
    for col in columns:
        m = _HEADER.match(str(col))
        head, unit = (m.group("name"), m.group("unit")) if m else (str(col), None)
        decl = declared.get(str(col), declared.get(head))
        if decl == "ignore":
            continue
        channel = _channel_name(head)
        side_unit = None
        if isinstance(decl, dict):
            extra = sorted(set(decl) - {"channel", "unit"})
            if extra:
                raise DataError(f"{src}: sidecar [columns] {col!r}: unknown key {extra[0]!r} (known: channel, unit)")
            if not isinstance(decl.get("channel", head), str):
                raise DataError(f"{src}: sidecar [columns] {col!r}: channel must be a string, got "
                                f"{decl['channel']!r}")
            channel = _channel_name(decl.get("channel", head))
            side_unit = decl.get("unit")
        elif isinstance(decl, str):
            side_unit = decl
        elif decl is not None:
            raise DataError(f"{src}: sidecar [columns] {col!r}: expected a unit string, 'ignore' or a table")
        if side_unit is not None:
            if not isinstance(side_unit, str):
                raise DataError(f"{src}: sidecar [columns] {col!r}: unit must be a string such as \"mm\", got "
                                f"{type(side_unit).__name__} {side_unit!r}")
            if unit is not None and unit.strip() != side_unit.strip():
                raise DataError(f"{src}: column {str(col)!r}: the header says [{unit.strip()}], the sidecar unit "
                                f"{side_unit.strip()!r}; give the unit in one place")
            unit = side_unit
        if channel not in CHANNELS:
            raise DataError(f"{src}: column {str(col)!r}: unknown channel {channel!r} (known: "
                            f"{', '.join(CHANNELS)}; declare it as \"ignore\" in the sidecar to skip it)")
        if unit is None or (unit.strip() == "" and CHANNELS[channel] != ""):
            raise DataError(f"{src}: column {str(col)!r}: no unit; write it in the header ('{channel} [unit]') "
                            "or in the sidecar TOML's [columns] table")
        if channel in (c for c, _ in specs.values()):
            raise DataError(f"{src}: column {str(col)!r}: channel {channel!r} appears twice")
        specs[str(col)] = (channel, unit.strip())
    names = set(columns) | {(m.group("name") if (m := _HEADER.match(c)) else c) for c in columns}
    for k in declared:
        if k not in names:
            raise DataError(f"{src}: sidecar [columns] names {k!r}, which is not a column of the data")
    if "t" not in (c for c, _ in specs.values()):
        raise DataError(f"{src}: column 't': missing (a time column such as 't [s]' is required)")
    return specs


def _calibration(sidecar: Mapping[str, Any], calibration: Mapping[str, Any] | None,
                 src: str) -> dict[str, tuple[float, float]]:
    table = dict(sidecar.get("calibration", {}))
    table.update(calibration or {})
    out: dict[str, tuple[float, float]] = {}
    for ch, spec in table.items():
        if ch not in CHANNELS or ch == "t":
            raise DataError(f"{src}: calibration {ch!r}: not a calibratable channel (known: "
                            f"{', '.join(c for c in CHANNELS if c != 't')})")
        if not isinstance(spec, Mapping) or set(spec) - {"gain", "offset"}:
            raise DataError(f"{src}: calibration {ch!r}: expected a table with gain and/or offset")
        try:
            gain = parse_value(spec.get("gain", 1.0), "", f"calibration.{ch}.gain")
            offset = parse_value(spec.get("offset", 0.0), CHANNELS[ch], f"calibration.{ch}.offset")
        except UnitError as exc:
            raise DataError(f"{src}: {exc}") from None
        if gain == 0.0:
            raise DataError(f"{src}: calibration.{ch}.gain: must not be zero")
        out[ch] = (gain, offset)
    return out


def _numeric(raw: Any, col: str, src: str, line_offset: int | None) -> np.ndarray:
    import pandas as pd

    ser = pd.Series(raw).reset_index(drop=True)
    num = pd.to_numeric(ser, errors="coerce").astype(float)
    bad = num.isna() & ser.notna() & (ser.astype(str).str.strip() != "")
    if bad.any():
        i = int(np.nonzero(bad.to_numpy())[0][0])
        raise DataError(f"{src}: column {col!r}{_where(src, i + 1, line_offset)}: not a number: {ser.iloc[i]!r}")
    arr = num.to_numpy(dtype=float)
    if np.isinf(arr).any():
        i = int(np.nonzero(np.isinf(arr))[0][0])
        raise DataError(f"{src}: column {col!r}{_where(src, i + 1, line_offset)}: infinite value")
    return arr


def _check_magnitude(arr: np.ndarray, raw: np.ndarray, col: str, channel: str, src: str,
                     line_offset: int | None) -> None:
    """Refuse a sample beyond :data:`MAX_MAGNITUDE` for its channel, naming its row and line."""
    si = CHANNELS[channel]
    with np.errstate(invalid="ignore"):
        far = np.abs(arr) > MAX_MAGNITUDE[si]
    if far.any():
        i = int(np.nonzero(far)[0][0])
        unit = f" {si}" if si else ""
        raise DataError(f"{src}: column {col!r}{_where(src, i + 1, line_offset)}: {float(raw[i])!r} is "
                        f"{arr[i]:.4g}{unit}, beyond any actuator (|{channel}| <= {MAX_MAGNITUDE[si]:g}{unit}): a corrupt sample or a "
                        "wrong unit")


def _fill_gaps(arr: np.ndarray, t: np.ndarray, col: str, src: str, nan: str, line_offset: int | None) -> np.ndarray:
    gaps = np.isnan(arr)
    if not gaps.any():
        return arr
    idx = np.nonzero(gaps)[0]
    first, last = int(idx[0]), int(idx[-1])
    if nan != "interpolate":
        run = first
        while run + 1 < arr.size and gaps[run + 1]:
            run += 1
        span = f"rows {first + 1}-{run + 1}" if run > first else f"row {first + 1}"
        line = "" if line_offset is None else f" (line {first + 1 + line_offset})"
        raise DataError(f"{src}: column {col!r}, {span}{line}: missing value (NaN gap, {idx.size} samples in all); "
                        "fill it or interpolate it (option nan='interpolate', CLI --nan interpolate)")
    if first == 0 or last == arr.size - 1:
        row = 1 if first == 0 else last + 1
        raise DataError(f"{src}: column {col!r}{_where(src, row, line_offset)}: missing value at the "
                        "start or end of the data cannot be interpolated")
    out = arr.copy()
    out[gaps] = np.interp(t[gaps], t[~gaps], arr[~gaps])
    return out


def _build(frame: Any, src: str, sidecar: Mapping[str, Any], calibration: Mapping[str, Any] | None,
           nan: str, line_offset: int | None) -> MeasuredData:
    if nan not in ("refuse", "interpolate"):
        raise DataError(f"{src}: nan must be 'refuse' or 'interpolate', got {nan!r}")
    columns = [str(c) for c in frame.columns]
    specs = _column_specs(columns, sidecar, src)
    cal = _calibration(sidecar, calibration, src)
    if len(frame) < 3:
        raise DataError(f"{src}: only {len(frame)} data rows; need at least 3")
    tcol = next(c for c, (ch, _) in specs.items() if ch == "t")
    t_raw = _numeric(frame[tcol].to_numpy(), tcol, src, line_offset)
    if np.isnan(t_raw).any():
        i = int(np.nonzero(np.isnan(t_raw))[0][0])
        raise DataError(f"{src}: column {tcol!r}{_where(src, i + 1, line_offset)}: missing time")
    t = t_raw * _factor(specs[tcol][1], "s", f"{src}: column {tcol!r}")
    _check_magnitude(t, t_raw, tcol, "t", src, line_offset)
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.nonzero(dt <= 0)[0][0]) + 1
        what = "duplicate time" if dt[i - 1] == 0 else "time goes backwards (not increasing)"
        raise DataError(f"{src}: column {tcol!r}{_where(src, i + 1, line_offset)}: {what}: "
                        f"{t_raw[i]!r} after {t_raw[i - 1]!r}")
    t0 = float(t[0])
    t = t - t0
    channels: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for col, (ch, unit) in specs.items():
        if ch == "t":
            continue
        raw = _numeric(frame[col].to_numpy(), col, src, line_offset)
        arr = _fill_gaps(raw, t, col, src, nan, line_offset) * _factor(unit, CHANNELS[ch], f"{src}: column {col!r}")
        gain, offset = cal.get(ch, (1.0, 0.0))
        with np.errstate(over="ignore", invalid="ignore"):
            channels[ch] = gain * arr + offset
        _check_magnitude(channels[ch], raw, col, ch, src, line_offset)
        units[ch] = unit
    for ch in cal:
        if ch not in channels:
            raise DataError(f"{src}: calibration {ch!r}: the data have no such column")
    if not any(c not in COMMANDS for c in channels):
        raise DataError(f"{src}: no measured channel (only {', '.join(channels) or 'time'}); "
                        "need at least one of x, v, p1, p2, force_actuator, force_load, valve_command")
    return MeasuredData(name=src, time=t, channels=channels, time_offset=t0, units=units)


def read_data(path: str | Path, calibration: Mapping[str, Any] | None = None, nan: str = "refuse") -> MeasuredData:
    """Read a measured response from a CSV file (units in the header or a sidecar TOML).

    Parameters
    ----------
    path : str or Path
        CSV file with a header row; ``#`` starts a comment line.
    calibration : mapping, optional
        ``{channel: {"gain": g, "offset": o}}``, applied as ``g * reading + o`` after
        the unit conversion (an offset string carries its unit); overrides the sidecar's.
    nan : {"refuse", "interpolate"}
        What to do with empty cells inside a column: refuse them (default), or
        interpolate them linearly in time.

    Returns
    -------
    MeasuredData

    Raises
    ------
    DataError
        Unreadable file, missing or unknown columns, unknown units, non-numeric
        values, duplicate or decreasing times, NaN gaps (unless interpolated).
    """
    import pandas as pd

    p = Path(path)
    src = p.name
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"cannot read {str(p)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise DataError(f"{src}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    lines = text.splitlines()
    skipped = 0
    while skipped < len(lines) and (lines[skipped].lstrip().startswith("#") or not lines[skipped].strip()):
        skipped += 1
    if skipped == len(lines):
        raise DataError(f"{src}: empty file (no header row)")
    sidecar, _ = _read_sidecar(p)
    import io

    try:
        frame = pd.read_csv(io.StringIO(text), comment="#", dtype=str, skip_blank_lines=True,
                            keep_default_na=False, na_values=[""])
    except pd.errors.ParserError as exc:
        raise DataError(f"{src}: malformed CSV: {str(exc).strip().splitlines()[-1]}") from None
    header_line = skipped + 1
    if any(ln.lstrip().startswith("#") or not ln.strip() for ln in lines[skipped + 1:]):
        line_offset = None  # comments between rows: row numbers only
    else:
        line_offset = header_line
    return _build(frame, src, sidecar, calibration, nan, line_offset)


def data_from_dataframe(frame: Any, name: str = "dataframe", units: Mapping[str, str] | None = None,
                        calibration: Mapping[str, Any] | None = None, nan: str = "refuse") -> MeasuredData:
    """Measured data from a pandas DataFrame whose columns carry units (``"x [mm]"``).

    Parameters
    ----------
    frame : pandas.DataFrame
        One column per channel, one row per sample.
    name : str
        Used in messages in place of a file name.
    units : mapping, optional
        ``{column: unit}`` for columns without a unit in their name (as a sidecar's
        ``[columns]`` table; ``"ignore"`` skips a column).
    calibration : mapping, optional
        As for :func:`read_data`.
    nan : {"refuse", "interpolate"}
        As for :func:`read_data`.

    Returns
    -------
    MeasuredData
    """
    sidecar = {"columns": dict(units)} if units else {}
    return _build(frame, name, sidecar, calibration, nan, None)
