"""What a fit writes: terminal tables, overlay and residual figures, the fitted TOML, ``report.html``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..actuator import Actuator
from ..config import to_toml
from ..experiments import Experiment
from ..units import display_unit, format_value, parse_value
from .data import CHANNELS
from .estimate import FitResult, Validation
from .params import parameter_unit, set_values
from .problem import PreparedSet
from .quality import ChannelQuality

__all__ = [
    "consistency_table",
    "fitted_actuator",
    "fitted_toml",
    "parameter_table",
    "plot_set",
    "quality_table",
    "show",
    "write_report",
]

_CHANNEL_SHOW = {"x": ("position", "mm", 1e3), "v": ("velocity", "m/s", 1.0), "p1": ("p1", "MPa", 1e-6),
                 "p2": ("p2", "MPa", 1e-6), "force_actuator": ("actuator force", "N", 1.0),
                 "force_load": ("load force", "N", 1.0), "valve_command": ("valve command", "-", 1.0)}


def show(value: float | None, unit: str) -> str:
    """``value`` [SI] with 4 significant digits in a readable unit (``"0.9 GPa"``).

    Parameters
    ----------
    value : float or None
        The value in ``unit``; None shows as ``-``.
    unit : str
        Its SI unit (``""`` dimensionless).

    Returns
    -------
    str
        The text.
    """
    if value is None or not math.isfinite(value):
        return "-"
    if unit == "":
        return f"{value:.4g}"
    shown = display_unit(value, unit)
    factor = parse_value(f"1 {shown}", unit, "value")
    return f"{value / factor:.4g} {shown}"


def _unit(actuator: Actuator, key: str) -> str:
    return parameter_unit(actuator, key)


def _aligned(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths).rstrip())
    return "\n".join(lines)


def parameter_table(result: FitResult, actuator: Actuator) -> str:
    """The estimates as an aligned text table: value, standard error, 95 % interval, start, remark.

    Parameters
    ----------
    result : FitResult
        A fit.
    actuator : Actuator
        Any of the fitted actuators (for the units).

    Returns
    -------
    str
        The table.
    """
    rows = [["parameter", "estimate", "std. error", "95 % interval", "start", ""]]
    for p in result.parameters:
        u = _unit(actuator, p.key)
        remark = {"lower": "at lower bound", "upper": "at upper bound"}.get(p.at_bound or "", "")
        if p.stderr is None and not remark:
            remark = "not identifiable"
        interval = "-" if p.ci_low is None else f"{show(p.ci_low, u)} .. {show(p.ci_high, u)}"
        rows.append([p.name, show(p.value, u), show(p.stderr, u), interval, show(p.start, u), remark])
    for p in result.start:  # --initial data: the fit's corrections to the start measured in the first samples
        u = {"start.x": "m", "start.v": "m/s"}.get(p.key, "Pa")
        interval = "-" if p.ci_low is None else f"{show(p.ci_low, u)} .. {show(p.ci_high, u)}"
        rows.append([p.name, show(p.value, u), show(p.stderr, u), interval, show(p.start, u),
                     "correction to the measured start"])
    return _aligned(rows)


def quality_table(quality: Sequence[ChannelQuality]) -> str:
    """Fit quality per set and channel: RMS error, NRMSE, fit %, residual autocorrelation, weight.

    Parameters
    ----------
    quality : sequence of ChannelQuality
        From a fit or a validation.

    Returns
    -------
    str
        The table.
    """
    rows = [["set", "channel", "samples", "RMS error", "NRMSE %", "fit %", "autocorr.", "sigma"]]
    for q in quality:
        u = CHANNELS.get(q.channel, "")
        rows.append([q.set, q.channel, str(q.samples), show(q.rms, u), f"{100 * q.nrmse:.3g}",
                     f"{q.fit_percent:.2f}", f"{q.autocorrelation:+.2f}", show(q.sigma, u)])
    return _aligned(rows)


def consistency_table(result: FitResult, actuator: Actuator) -> str:
    """The two-data-set consistency check as a table ("" when no parameter is per set).

    Parameters
    ----------
    result : FitResult
        A fit with per-set parameters.
    actuator : Actuator
        For the units.

    Returns
    -------
    str
        The table.
    """
    if not result.consistency:
        return ""
    rows = [["parameter", "set A", "value A", "set B", "value B", "|diff|/sd", "verdict"]]
    for c in result.consistency:
        u = _unit(actuator, c.key)
        verdict = ("undetermined" if not math.isfinite(c.z) else "consistent" if c.consistent else "INCONSISTENT")
        rows.append([c.key, c.set_a, show(c.value_a, u), c.set_b, show(c.value_b, u),
                     "-" if not math.isfinite(c.z) else f"{c.z:.2f}", verdict])
    return _aligned(rows)


def _figure(n: int) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    height = 2.3 * n + 0.8
    fig = Figure(figsize=(8.0, height))
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True))
    # fixed margins: tight_layout costs more than drawing the figure
    fig.subplots_adjust(left=0.12, right=0.97, top=1 - 0.45 / height, bottom=0.55 / height, hspace=0.15)
    return fig, axes


def plot_set(ps: PreparedSet, result: Any, lags: dict[str, float], path: str | Path, title: str,
             kind: str = "overlay") -> Path:
    """One panel per channel of a data set: measured (dots) and simulated (line), or the residuals.

    Parameters
    ----------
    ps : PreparedSet
        The data set.
    result : Result
        The simulation with the fitted parameters.
    lags : dict
        Sensor lags applied to the simulation [s].
    path : str or Path
        PNG file to write.
    title : str
        Figure title.
    kind : {"overlay", "residuals"}
        Signals over each other, or ``(simulated - measured) / sigma`` with the +-2 band.

    Returns
    -------
    Path
        The file written.
    """
    sim = ps.simulated(result, lags)
    fig, axes = _figure(len(ps.channels))
    t = ps.t * 1e3
    for ax, c in zip(axes, ps.channels):
        if kind == "overlay":
            label, unit, f = _CHANNEL_SHOW.get(c, (c, CHANNELS.get(c, ""), 1.0))
            ax.plot(t, ps.measured[c] * f, ".", ms=2.5, color="0.35", label="measured")
            ax.plot(t, sim[c] * f, color="C3", lw=1.4, label="simulated, fitted")
            ax.set_ylabel(f"{label} [{unit}]")
        else:
            ax.plot(t, (sim[c] - ps.measured[c]) / ps.sigma[c], lw=0.8, color="C0")
            ax.axhspan(-2, 2, color="0.85", zorder=0)
            ax.axhline(0.0, color="0.4", lw=0.8)
            ax.set_ylabel(f"{c} / sigma")
        ax.grid(alpha=0.3)
    if kind == "overlay":
        axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [ms]")
    fig.savefig(path, dpi=110)
    return Path(path)


def fitted_actuator(result: FitResult, base: Actuator, like: int | None = None) -> Actuator:
    """``base`` with the fitted configuration values (sensor lags are not configuration).

    Parameters
    ----------
    result : FitResult
        A fit.
    base : Actuator
        The configuration to write the values into.
    like : int, optional
        The set whose per-set values to use.

    Returns
    -------
    Actuator
    """
    label = None if like is None else result.sets[like].label
    values = {p.key: p.value for p in result.parameters
              if (p.set is None or p.set == label) and not p.key.startswith("lag.")}
    return set_values(base, values)


def fitted_toml(actuator: Actuator, experiments: dict[str, Experiment], result: FitResult, label: str) -> str:
    """The fitted configuration of one data set as complete TOML that loads back.

    Parameters
    ----------
    actuator : Actuator
        The fitted actuator.
    experiments : dict
        The configuration's experiment tables.
    result : FitResult
        The fit (its estimates are listed in the header comment).
    label : str
        The data set.

    Returns
    -------
    str
        TOML text.
    """
    lines = [f"# fitted by 'hydroact fit' to {label} on {datetime.now(UTC):%Y-%m-%d %H:%M} UTC"]
    for p in result.parameters:
        if p.set is not None and p.set != label:
            continue
        u = "s" if p.key.startswith("lag.") else _unit(actuator, p.key)
        ci = "" if p.ci_low is None else f", 95 % interval {show(p.ci_low, u)} .. {show(p.ci_high, u)}"
        note = " (sensor model: not part of the configuration)" if p.key.startswith("lag.") else ""
        lines.append(f"#   {p.key} = {format_value(p.value, u, p.key)}{ci}{note}")
    return "\n".join(lines) + "\n" + to_toml(actuator, experiments, f"fitted to {label}")


def _html_table(text: str) -> str:
    from ..report.html import esc

    rows = [ln for i, ln in enumerate(text.splitlines()) if i != 1]
    return "<pre>" + esc("\n".join(rows)) + "</pre>"


def write_report(path: str | Path, result: FitResult, actuator: Actuator, validation: Validation | None,
                 figures: Sequence[tuple[str, Path]], command: str) -> Path:
    """``report.html``: estimates, correlations, quality, consistency, warnings, validation, figures.

    Parameters
    ----------
    path : str or Path
        The HTML file to write.
    result : FitResult
        The fit.
    actuator : Actuator
        A fitted actuator (for the units).
    validation : Validation, optional
        Held-out data results.
    figures : sequence of (str, Path)
        Captions and PNG files, embedded.
    command : str
        The command line, shown for reproduction.

    Returns
    -------
    Path
        The file written.
    """
    from ..report.html import CSS, esc, figure
    from .quality import STRONG_CORRELATION

    names = [p.name for p in result.parameters]
    corr = ["<table><thead><tr><th></th>" + "".join(f"<th>{esc(n)}</th>" for n in names) + "</tr></thead><tbody>"]
    for n, row in zip(names, result.correlation):
        cells = "".join(f"<td>{'-' if not math.isfinite(v) else f'{v:+.2f}'}</td>" for v in row)
        corr.append(f"<tr><td>{esc(n)}</td>{cells}</tr>")
    corr.append("</tbody></table>")
    warn = ("<ul>" + "".join(f"<li>{esc(w)}</li>" for w in result.warnings) + "</ul>") if result.warnings \
        else ("<p>None: no parameter at a bound, every combination identifiable, no two estimates correlated "
              f"beyond |r| = {STRONG_CORRELATION:g}, residuals like the noise.</p>")
    parts = [
        (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>hydroact fit</title><style>{CSS}</style>"
        "</head><body>"),
        "<h1>Parameter identification</h1>",
        f"<p class='meta'><code>{esc(command)}</code><br>{len(result.sets)} data set(s), "
        f"{result.degrees_of_freedom} degrees of freedom, {result.evaluations} model evaluations, "
        f"{result.wall_time:.1f} s. Residual variance per degree of freedom {result.residual_variance:.3g} "
        "(1 when the residuals are the noise). Optimiser: " + esc(result.message) + "</p>",
        "<h2>Estimates</h2>",
        ("<p class='verdict differs'>The intervals are in doubt: the residuals are not like the noise "
         "(see the warnings).</p>" if result.intervals_in_doubt else ""),
        _html_table(parameter_table(result, actuator)),
        ("<p>Intervals are linearised 95 % intervals (Student t) in the fitted coordinate: multiplicative for "
        "log-scaled parameters. They assume the model is right and the residuals independent; the warnings "
        "below say when that is in doubt.</p>"),
        "<h2>Warnings</h2>", warn,
        "<h2>Correlation of the estimates</h2>", "\n".join(corr),
        "<h2>Fit quality</h2>", _html_table(quality_table(result.quality)),
    ]
    cons = consistency_table(result, actuator)
    if cons:
        parts += ["<h2>Consistency between data sets</h2>",
                  ("<p>Each per-set parameter fitted on two data sets: the values agree when their difference "
                  "lies within the 95 % interval of the difference.</p>"), _html_table(cons)]
    if validation is not None:
        parts += ["<h2>Validation on held-out data</h2>", _html_table(quality_table(validation.quality))]
    parts.append("<h2>Figures</h2>")
    for caption, fig in figures:
        parts.append(f"<h3>{esc(caption)}</h3>{figure(fig, caption)}")
    parts.append("</body></html>")
    p = Path(path)
    p.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return p
