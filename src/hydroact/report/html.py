"""HTML helpers of the report: escaping, embedded figures, number formats, tables, the style sheet."""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import figures

__all__ = ["esc", "figure", "table", "fmt", "pct", "ms_text", "plural", "unsettled_note", "CSS"]


def esc(s: Any) -> str:
    """``str(s)`` escaped for HTML.

    Parameters
    ----------
    s : object
        Any value.

    Returns
    -------
    str
        The escaped text.
    """
    return html.escape(str(s))


def figure(path: Path, alt: str) -> str:
    """An ``<img>`` with the PNG file ``path`` embedded as base64 (the report stays one file).

    Parameters
    ----------
    path : Path
        A PNG file.
    alt : str
        The alternative text.

    Returns
    -------
    str
        The HTML element.
    """
    if figures.pending(path):  # still being drawn: embedded when the page is assembled
        return figures.placeholder(path, esc(alt))
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{esc(alt)}">'


def table(df: Any, formats: dict[str, Callable[[Any], str]] | None = None,
          headers: dict[str, str] | None = None) -> str:
    """A DataFrame as an HTML table; ``*_pct`` columns coloured by sign (beyond ±1 %).

    Parameters
    ----------
    df : pandas.DataFrame
        The rows.
    formats : dict, optional
        Column -> function formatting one value (default: floats with 4 significant digits, n/a for non-finite).
    headers : dict, optional
        Column -> header text (default: the column name).

    Returns
    -------
    str
        The HTML table.
    """
    formats = formats or {}
    headers = headers or {}
    cols = list(df.columns)
    out = ["<table><thead><tr>" + "".join(f"<th>{esc(headers.get(c, c))}</th>" for c in cols) + "</tr></thead><tbody>"]
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            if c in formats:
                s = formats[c](v)
            elif isinstance(v, float):
                s = "n/a" if not math.isfinite(v) else f"{v:.4g}"
            else:
                s = str(v)
            cls = ""
            if isinstance(v, float) and c.endswith("_pct") and math.isfinite(v):
                cls = ' class="pos"' if v > 1.0 else (' class="neg"' if v < -1.0 else "")
            cells.append(f"<td{cls}>{esc(s)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def fmt(scale: float, digits: int = 4) -> Callable[[Any], str]:
    """A formatter of ``value * scale`` with ``digits`` significant digits (n/a for NaN, no accumulator for inf).

    Parameters
    ----------
    scale : float
        Factor from the SI value to the shown unit.
    digits : int
        Significant digits.

    Returns
    -------
    callable
        Value -> text.
    """
    def format_one(v: Any) -> str:
        try:
            x = float(v)
        except (TypeError, ValueError):
            return str(v)
        if not math.isfinite(x):
            return "n/a" if math.isnan(x) else "no accumulator"
        return f"{x * scale:.{digits}g}"
    return format_one


def pct(v: Any) -> str:
    """A signed percentage with one decimal (n/a for non-finite).

    Parameters
    ----------
    v : float
        The percentage.

    Returns
    -------
    str
        E.g. ``+3.2``.
    """
    x = float(v)
    return "n/a" if not math.isfinite(x) else f"{x:+.1f}"


def ms_text(t: float) -> str:
    """A time [s] shown in ms with 3 significant digits (n/a for non-finite).

    Parameters
    ----------
    t : float
        Time [s].

    Returns
    -------
    str
        E.g. ``28 ms``.
    """
    return f"{t * 1e3:.3g} ms" if math.isfinite(t) else "n/a"


def plural(n: int, word: str, many: str | None = None) -> str:
    """``"1 condition"``, ``"3 conditions"``: a count with its noun in the right number.

    Parameters
    ----------
    n : int
        The count.
    word : str
        The noun in the singular.
    many : str, optional
        The plural when it is not ``word + "s"``.

    Returns
    -------
    str
        The count and the noun.
    """
    return f"{n} {word if n == 1 else (many or word + 's')}"


def unsettled_note(labels: list[str], reasons: list[str], consequence: str) -> str:
    """One sentence naming the points that did not come to rest and why they are excluded ("" if none).

    Parameters
    ----------
    labels : list of str
        The unsettled points, e.g. ``"k = 2e+04 N/m"``.
    reasons : list of str
        Why each did not settle (same order).
    consequence : str
        What follows for them, e.g. ``"are excluded from the front"``.

    Returns
    -------
    str
        HTML text.
    """
    if not labels:
        return ""
    shown = "; ".join(f"{esc(lab)}: {esc(why)}" for lab, why in list(zip(labels, reasons))[:3])
    more = f" (and {plural(len(labels) - 3, 'more point')})" if len(labels) > 3 else ""
    return (f"<p class='unsettled'><b>Not at rest:</b> {plural(len(labels), 'point')} did not come to rest by the end "
            f"of the experiments or were unstable at rest, and {esc(consequence)}: {shown}{more}.</p>")


CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1180px;margin:24px auto;padding:0 16px;
color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:4px} h2{border-bottom:2px solid #ddd;padding-bottom:3px;margin-top:34px}
.meta{color:#555;font-size:.92em} .meta td{padding:1px 10px 1px 0}
table{border-collapse:collapse;margin:10px 0 16px;font-size:.86em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right} th{background:#f0f0f0;text-align:center}
td:first-child,td:nth-child(2){text-align:left}
td.pos{background:#e3f4e3} td.neg{background:#fbe3e3}
img{max-width:100%;border:1px solid #ddd;margin:8px 0}
.verdict{padding:6px 10px;border-left:4px solid #888;background:#f7f7f7;margin:8px 0}
.holds{border-color:#2a8a2a} .partly{border-color:#c98a00} .differs{border-color:#b22}
code{background:#f3f3f3;padding:0 3px}
.unsettled{color:#7a4a00;font-size:.92em}
"""
