"""One standard figure of a simulation (position, pressures, valve areas, forces), and the fixed subplot
geometry every hydroact figure uses instead of matplotlib's tight or constrained layout."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .signals import Signals

__all__ = ["compact_log_ticks", "hardware_pressures", "place_subplots", "plot_result"]

_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")
_MATH_DECADE = re.compile(r"^\$\\mathdefault\{(\u2212|-)?10\^\{(-?\d+)\}\}\$$")


def place_subplots(fig: "Figure", left: float, right: float, bottom: float, top: float, wspace: float = 0.0,
                   hspace: float = 0.0) -> None:
    """Place a figure's subplot grid with its margins and gaps given in inches.

    A fixed geometry instead of ``tight_layout`` or ``layout="constrained"``: those measure
    every tick label and title with an extra rendering pass, which cost 30-60 % of the
    drawing time of hydroact's figures. The margins are chosen per figure to hold its
    tick labels, axis labels, titles and outside legends.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure whose axes come from one ``subplots`` grid.
    left, right, bottom, top : float
        Space between the grid and the figure's edges [in].
    wspace, hspace : float
        Gaps between columns and between rows [in].
    """
    w, h = fig.get_size_inches()
    ncols, nrows = 1, 1
    for ax in fig.axes:
        spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
        if spec is not None:
            nrows, ncols = spec.get_gridspec().get_geometry()
            break
    inner_w, inner_h = w - left - right, h - bottom - top
    # matplotlib's wspace/hspace are fractions of the mean axes width/height
    ax_w, ax_h = (inner_w - (ncols - 1) * wspace) / ncols, (inner_h - (nrows - 1) * hspace) / nrows
    fig.subplots_adjust(left=left / w, right=1.0 - right / w, bottom=bottom / h, top=1.0 - top / h,
                        wspace=wspace / ax_w if ncols > 1 else None, hspace=hspace / ax_h if nrows > 1 else None)


def _decade_text(label: str) -> str:
    """``$\\mathdefault{10^{-2}}$`` as plain text with superscript digits (no mathtext layout); others as they are."""
    m = _MATH_DECADE.match(label)
    if m is None:
        return label
    return ("\u2212" if m.group(1) else "") + "10" + m.group(2).translate(_SUPERSCRIPT)


def _plain_decades(inner: Any) -> Any:
    """A tick formatter that writes what ``inner`` writes, its decades ``10^n`` as plain text."""
    from matplotlib.ticker import Formatter

    class PlainDecades(Formatter):
        def set_locs(self, locs: Any) -> None:
            inner.set_locs(locs)

        def __call__(self, x: float, pos: int | None = None) -> str:
            return _decade_text(inner(x, pos))

    return PlainDecades()


def compact_log_ticks(fig: "Figure") -> None:
    """Draw the unlabelled minor ticks of every log axis as one artist each, and label decades in plain text.

    matplotlib makes one ``Tick`` (two marks, a gridline, two labels) per minor tick:
    about 56 per log axis of five decades, most of a log figure's drawing time. For each
    log axis whose minor ticks carry no labels, their marks and (if shown) gridlines are
    drawn instead as one line of markers and one line collection, styled from the axis's
    own minor tick, at the same places. Decade labels become the same text without
    mathtext (``10`` and superscript digits). Call it after the last change of the
    axes' limits, scales and grids, before saving.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, its axes' limits final.
    """
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.ticker import LogFormatter, NullLocator

    for ax in fig.axes:
        for axis, along_x in ((ax.xaxis, True), (ax.yaxis, False)):
            if axis.get_scale() != "log":
                continue
            if isinstance(axis.get_major_formatter(), LogFormatter):
                axis.set_major_formatter(_plain_decades(axis.get_major_formatter()))
            if isinstance(axis.get_minor_locator(), NullLocator):
                continue
            locs = np.asarray(axis.get_minorticklocs(), dtype=float)
            lo, hi = sorted(axis.get_view_interval())
            locs = locs[(locs > 0) & (locs >= lo * (1 - 1e-10)) & (locs <= hi * (1 + 1e-10))]
            if any(axis.get_minor_formatter().format_ticks(locs)):
                continue  # labelled minor ticks (an axis of less than a decade or so): matplotlib's own
            proto = axis.get_minor_ticks(1)[0]  # the axis's minor style (rc, tick_params, grid(which=...))
            axis.set_minor_locator(NullLocator())
            if not locs.size:
                continue
            z = axis.get_zorder()
            for line, at in ((proto.tick1line, 0.0), (proto.tick2line, 1.0)):
                if line.get_visible():
                    marks = Line2D(*((locs, np.full(locs.size, at)) if along_x else (np.full(locs.size, at), locs)))
                    marks.update_from(line)
                    marks.set_zorder(z)
                    ax.add_artist(marks)
                    marks.set_clip_on(False)  # outside the axes, as the ticks (add_artist clips to the axes)
            g = proto.gridline
            if g.get_visible():
                seg = [((v, 0.0), (v, 1.0)) if along_x else ((0.0, v), (1.0, v)) for v in locs]
                grid = LineCollection(seg, colors=[g.get_color()], linewidths=g.get_linewidth(),
                                      linestyles=g.get_linestyle(), alpha=g.get_alpha(), zorder=z,
                                      transform=g.get_transform())
                ax.add_collection(grid, autolim=False)


#: The optional hardware's node pressures drawn on the pressure panel: (signal, colour, line style, label).
_HARDWARE_PRESSURES = (
    ("pressure_port_1", "C3", (0, (4, 2)), "valve port 1 (line 1's valve end)"),
    ("pressure_port_2", "C2", (0, (4, 2)), "valve port 2 (line 2's valve end)"),
    ("p_supply", "C1", "-", "supply node (pump-fed)"),
    ("p_pump", "C1", (0, (1, 1.5)), "pump node"),
    ("p_return", "C0", (0, (1, 1.5)), "return node (tank line)"),
)


def hardware_pressures(ax: Any, result: "Signals", t: Any) -> str:
    """Draw the optional hardware's node pressures of ``result`` on ``ax`` [MPa] over ``t`` [ms].

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The pressure panel.
    result : Signals
        A result (any object with ``names`` and signals by name).
    t : ndarray
        Times to plot against [ms].

    Returns
    -------
    str
        ``"nominal "`` when a pump or a tank line sets the supply or return pressure (the
        configured levels are then nominal), else ``""``.
    """
    names = set(getattr(result, "names", ()))
    for name, color, ls, label in _HARDWARE_PRESSURES:
        if name in names:
            ax.plot(t, result[name] * 1e-6, color=color, ls=ls, lw=1.0, label=label)
    return "nominal " if names & {"p_supply", "p_return"} else ""


def plot_result(result: "Signals", path: str | Path | None = None, dpi: int = 130) -> "Figure":
    """Four stacked panels over time [ms]: position, chamber pressures, valve areas, forces.

    Parameters
    ----------
    result : Result
        A simulation result.
    path : str or Path, optional
        Write the figure there as PNG (``dpi`` dots per inch).
    dpi : int
        Resolution of the written file.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (never shown; close it with ``matplotlib.pyplot.close`` when done).
    """
    # The object-oriented API with an explicit Agg canvas: no GUI backend, no global state.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    act = result.actuator
    exp = result.experiment
    t = result.t * 1e3
    fig = Figure(figsize=(10.0, 9.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)

    ax = axes[0]
    ax.plot(t, result["x_command"] * 1e3, color="0.45", ls="--", lw=1.2, label="command $x_d$")
    ax.plot(t, result["x"] * 1e3, color="C0", lw=1.6, label="position $x$")
    ax.set_ylabel("position [mm]")
    ax.set_title("Piston position and command")

    ax = axes[1]
    s = act.supply
    ax.plot(t, result["p1"] * 1e-6, color="C3", lw=1.4, label="$p_1$ (chamber 1)")
    ax.plot(t, result["p2"] * 1e-6, color="C2", lw=1.4, label="$p_2$ (chamber 2)")
    nominal = hardware_pressures(ax, result, t)
    levels: dict[float, str] = {}
    for val, lab in ((s.supply_pressure_1, f"{nominal}supply"), (s.supply_pressure_2, f"{nominal}supply 2"),
                     (s.return_pressure_1, f"{nominal}return"), (s.return_pressure_2, f"{nominal}return 2")):
        levels.setdefault(val, lab.replace(" 2", ""))
    for val, lab in levels.items():
        ax.axhline(val * 1e-6, color="0.5", ls=":" if "return" in lab else "-.", lw=1.0,
                   label=f"{lab} {val * 1e-6:.3g} MPa")
    ax.set_ylabel("pressure [MPa]")
    ax.set_title("Chamber pressures (absolute) with supply and return levels")

    ax = axes[2]
    # Four distinct dash patterns and markers, thick lines under thin ones, so that edges with equal
    # areas (a spool opens s1 and r2 together) stay visible on top of each other.
    every = max(1, t.size // 12)
    for name, color, ls, lw, mk, label in (
            ("area_s1", "C3", "-", 3.0, None, "supply→1 (s1)"),
            ("area_r1", "C1", (0, (6, 3)), 2.0, "s", "1→return (r1)"),
            ("area_s2", "C2", "-.", 2.2, None, "supply→2 (s2)"),
            ("area_r2", "C0", (0, (1.5, 1.5)), 1.4, "o", "2→return (r2)")):
        ax.plot(t, result[name] * 1e6, color=color, ls=ls, lw=lw, marker=mk, markevery=(every // 2, every),
                ms=4, mfc="none", label=label)
    ax.set_ylabel("open area [mm$^2$]")
    ax.set_title("Valve areas")

    ax = axes[3]
    ax.plot(t, result["force_actuator"], color="C4", lw=1.4, label="actuator (hydraulic) force")
    ax.plot(t, result["force_load"], color="C5", lw=1.2, ls="--", label="force on the load")
    ax.set_ylabel("force [N]")
    ax.set_title("Forces")
    ax.set_xlabel("time [ms]")

    for ax in axes:
        ax.grid(True, alpha=0.3)
        # legends beside the panels, never over the transient
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.85, borderaxespad=0.0)
        ax.set_xlim(t[0], t[-1])
    fig.suptitle(f"{act.name}: {exp.name} experiment", fontsize=13, fontweight="bold")
    fig.tight_layout()
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig

