"""Checked claims: every sentence of the report that states a comparison, a trend or a cause.

A :class:`Claim` carries its sentence, the numbers it rests on (``data``) and the predicate
that makes it true on those numbers. A section offers one or more candidate wordings to
:meth:`Claims.say`, which renders the first whose predicate holds (or nothing) and records
every candidate, held or not; :meth:`Claims.write` puts them with their data into
``claims.json`` and ``claims.csv`` beside the report, so that a reader (and the tests) can
check each rendered sentence against the report's own tables.

The predicates are small named functions of the claim's data (:func:`monotone`, ...), so
that the rule is stated next to the sentence (``rule``) and can be re-derived independently.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Claim", "Claims", "monotone", "trend", "TREND_RTOL", "FLAT_RTOL"]

#: A step against the claimed direction smaller than this share of the value still counts as monotone.
TREND_RTOL = 1e-4
#: A curve whose values all lie within this share of its largest value "stays at about" one value.
FLAT_RTOL = 1e-3


@dataclass(frozen=True)
class Claim:
    """One sentence of the report with the numbers it rests on and the rule that makes it true.

    Parameters
    ----------
    key : str
        Stable name, ``"section.what"`` (the tests check each key against the CSV tables).
    text : str
        The sentence as the report shows it (plain text; escaped when rendered).
    data : mapping
        The numbers and names the sentence rests on (JSON-serialisable values).
    predicate : callable
        ``predicate(data) -> bool``: whether the sentence is true on ``data``.
    rule : str
        The predicate in words (written to the claims file).
    """

    key: str
    text: str
    data: Mapping[str, Any]
    predicate: Callable[[Mapping[str, Any]], bool]
    rule: str

    def holds(self) -> bool:
        """Whether the predicate holds on the claim's data (an error in it counts as not holding).

        Returns
        -------
        bool
        """
        try:
            return bool(self.predicate(self.data))
        except (ValueError, TypeError, KeyError, IndexError, ZeroDivisionError):
            return False


@dataclass
class Claims:
    """The claims of one report: what each section offered and which wording it rendered."""

    records: list[dict[str, Any]] = field(default_factory=list)

    def say(self, *candidates: Claim) -> str:
        """The text of the first candidate whose predicate holds ("" if none); every candidate is recorded.

        Parameters
        ----------
        *candidates : Claim
            Alternative wordings, most specific first.

        Returns
        -------
        str
            The sentence to render (plain text), or "" when no candidate holds.
        """
        chosen = ""
        for c in candidates:
            ok = c.holds()
            rendered = ok and not chosen
            if rendered:
                chosen = c.text
            self.records.append({"key": c.key, "text": c.text, "holds": ok, "rendered": rendered, "rule": c.rule,
                                 "data": _jsonable(c.data)})
        return chosen

    def rendered(self) -> list[dict[str, Any]]:
        """The records of the sentences the report shows.

        Returns
        -------
        list of dict
        """
        return [r for r in self.records if r["rendered"]]

    def write(self, out: Path) -> list[Path]:
        """Write ``claims.json`` (everything) and ``claims.csv`` (key, rendered, holds, rule, text) into ``out``.

        Parameters
        ----------
        out : Path
            The report's folder.

        Returns
        -------
        list of Path
            The two files.
        """
        import pandas as pd

        pj, pc = out / "claims.json", out / "claims.csv"
        pj.write_text(json.dumps(self.records, indent=1, allow_nan=False), encoding="utf-8")
        cols = ["key", "rendered", "holds", "rule", "text"]
        pd.DataFrame(self.records, columns=cols + ["data"])[cols].to_csv(pc, index=False)
        return [pj, pc]


def _jsonable(v: Any) -> Any:
    """``v`` with numpy values made plain and non-finite floats written as strings ("nan", "inf")."""
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return x if math.isfinite(x) else str(x)
    return v


def monotone(y: Sequence[float], increasing: bool, rtol: float = TREND_RTOL) -> bool:
    """Whether ``y`` never moves against the given direction by more than ``rtol`` of its value.

    Parameters
    ----------
    y : sequence of float
        Values in the order of the swept parameter (at least two).
    increasing : bool
        The direction.
    rtol : float
        Tolerated relative step the other way [-].

    Returns
    -------
    bool
    """
    a = np.asarray(y, dtype=float)
    if a.size < 2 or not np.all(np.isfinite(a)):
        return False
    d = np.diff(a) * (1.0 if increasing else -1.0)
    return bool(np.all(d >= -rtol * np.abs(a[:-1])))


def _flat(y: Sequence[float]) -> bool:
    a = np.asarray(y, dtype=float)
    return a.size >= 2 and bool(np.all(np.isfinite(a))) and float(np.ptp(a)) <= FLAT_RTOL * float(np.max(np.abs(a)))


def _against(y: np.ndarray) -> int:
    """The first step of ``y`` against its overall direction (first to last) beyond :data:`TREND_RTOL`; -1 if none."""
    d = np.diff(y) * (1.0 if y[-1] >= y[0] else -1.0)
    bad = np.nonzero(d < -TREND_RTOL * np.abs(y[:-1]))[0]
    return int(bad[0]) if bad.size else -1


def _trend_holds(d: Mapping[str, Any]) -> bool:
    """The predicate of :func:`trend`'s sentences, by the shape they name."""
    y, shape = np.asarray(d["y"], dtype=float), d["shape"]
    if not (y.size >= 2 and y[0] == d["first"] and y[-1] == d["last"]):  # the values the sentence quotes
        return False
    if shape == "flat":
        return _flat(y)
    if _flat(y):
        return False
    if shape in ("rises", "falls"):
        return monotone(y, shape == "rises") and bool(y[-1] > y[0]) == (shape == "rises")
    if monotone(y, True) or monotone(y, False):
        return False
    x, n = list(d["x"]), y.size
    i, j = int(np.argmax(y)), int(np.argmin(y))
    ok = ("peak" in d) == (0 < i < n - 1) and ("dip" in d) == (0 < j < n - 1)
    ok = ok and ("peak" not in d or (d["peak"] == y[i] and d["x_peak"] == x[i]))
    ok = ok and ("dip" not in d or (d["dip"] == y[j] and d["x_dip"] == x[j]))
    if "peak" not in d and "dip" not in d:
        ok = ok and d.get("x_against") == x[_against(y)]
    return bool(ok)


def trend(key: str, name: str, x: Sequence[float], y: Sequence[float], scale: float, unit: str,
          x_name: str = "k", x_unit: str = "N/m", context: Mapping[str, Any] | None = None) -> Claim:
    """The one sentence that is true of ``y`` over the whole of ``x``: flat, rising, falling, or where it turns.

    Parameters
    ----------
    key : str
        The claim's key.
    name : str
        What ``y`` is ("rise time").
    x, y : sequence of float
        The swept parameter (increasing) and the values, all finite, in SI.
    scale : float
        SI to the shown unit.
    unit : str
        The shown unit of ``y``.
    x_name, x_unit : str
        Symbol and unit of ``x``.
    context : mapping, optional
        Further data recorded with the claim (e.g. which rows of which table).

    Returns
    -------
    Claim
    """
    xs, ys = [float(v) for v in x], [float(v) for v in y]
    a = np.asarray(ys)
    d: dict[str, Any] = {"x": xs, "y": ys, "scale": scale, "unit": unit, "first": ys[0], "last": ys[-1],
                         **(context or {})}
    first, last = f"{ys[0] * scale:.4g} {unit}", f"{ys[-1] * scale:.4g} {unit}"
    span = f"{x_name} = {xs[0]:.3g} .. {xs[-1]:.3g} {x_unit}"
    if _flat(ys):
        d["shape"] = "flat"
        text = f"The {name} stays at about {first} over {span}"
    elif monotone(ys, ys[-1] > ys[0]):
        d["shape"] = "rises" if ys[-1] > ys[0] else "falls"
        text = (f"The {name} {d['shape']} from {first} at {x_name} = {xs[0]:.3g} {x_unit} to {last} at "
                f"{x_name} = {xs[-1]:.3g} {x_unit}, monotonically")
    else:
        i, j, n = int(np.argmax(a)), int(np.argmin(a)), a.size
        d["shape"] = "turns"
        turns = []
        if 0 < i < n - 1:
            d.update(peak=ys[i], x_peak=xs[i])
            turns.append(f"peaks at {ys[i] * scale:.4g} {unit} at {x_name} = {xs[i]:.3g} {x_unit}")
        if 0 < j < n - 1:
            d.update(dip=ys[j], x_dip=xs[j])
            turns.append(f"dips to {ys[j] * scale:.4g} {unit} at {x_name} = {xs[j]:.3g} {x_unit}")
        if not turns:
            m = _against(a)
            d["x_against"] = xs[m]
            turns.append(f"moves the other way between {x_name} = {xs[m]:.3g} and {xs[m + 1]:.3g} {x_unit}")
        text = (f"The {name} goes from {first} at {x_name} = {xs[0]:.3g} {x_unit} to {last} at {x_name} = "
                f"{xs[-1]:.3g} {x_unit}, not monotonically: it " + " and ".join(turns))
    return Claim(key, text, d, _trend_holds,
                 "flat: spread <= 1e-3 of the largest value; rises/falls: no step the other way beyond 1e-4 relative "
                 "over every point; turns: neither; a named peak (dip) is the largest (smallest) value, inside the "
                 "range; without either, the first step against the first-to-last direction")
