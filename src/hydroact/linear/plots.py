"""Figures of the linear analysis: Bode plots, output impedance, stability maps."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..plotting import compact_log_ticks, place_subplots
from .frequency import FrequencyAnalysis
from .stability import StabilityMap

__all__ = ["plot_bode", "plot_impedance", "plot_stability_map"]

_HZ = 1.0 / (2.0 * math.pi)


def _figure(nrows: int, ncols: int, size: tuple[float, float]) -> tuple[Any, Any]:
    # the object-oriented API on an Agg canvas: no pyplot (its import and global figure list), no GUI backend
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _save(fig: Any, path: str | Path | None) -> Any:
    compact_log_ticks(fig)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def _mark(ax: Any, w: float, label: str, color: str) -> None:
    if np.isfinite(w):
        ax.axvline(w * _HZ, color=color, lw=0.9, ls="--", label=label)


def plot_bode(fa: FrequencyAnalysis, path: str | Path | None = None, title: str = "") -> Any:
    """Bode plots of the closed loop, the plant and the loop gain, omega_h and the bandwidths marked.

    Parameters
    ----------
    fa : FrequencyAnalysis
        From :func:`hydroact.linear.frequency_analysis`.
    path : str or Path, optional
        Write the figure there (PNG).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure(2, 2, (11, 7))
    f = fa.omega * _HZ
    for col, (g, name, unit) in enumerate(((fa.closed_loop, "closed loop x / x_command", "dB"),
                                           (fa.loop_gain, "loop gain L (at the valve command)", "dB"))):
        ax[0, col].semilogx(f, 20 * np.log10(np.abs(g)), color="C0")
        ax[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(g))), color="C0")
        ax[0, col].set_title(name)
        ax[0, col].set_ylabel(f"magnitude [{unit}]")
        ax[1, col].set_ylabel("phase [deg]")
        ax[1, col].set_xlabel("frequency [Hz]")
        for r in (0, 1):
            _mark(ax[r, col], fa.omega_h, f"omega_h {fa.omega_h * _HZ:.1f} Hz (zeta_h {fa.zeta_h:.2f})", "C3")
            ax[r, col].grid(True, which="both", alpha=0.3)
    for r in (0, 1):
        _mark(ax[r, 0], fa.bandwidth_3db, f"-3 dB: {fa.bandwidth_3db * _HZ:.1f} Hz", "C2")
        _mark(ax[r, 0], fa.bandwidth_90deg, f"-90 deg: {fa.bandwidth_90deg * _HZ:.1f} Hz", "C1")
        _mark(ax[r, 1], fa.gain_crossover, f"crossover, PM {fa.phase_margin:.0f} deg", "C2")
        _mark(ax[r, 1], fa.phase_crossover, f"-180 deg, GM {20 * np.log10(fa.gain_margin):.1f} dB", "C1")
    ax[0, 0].axhline(20 * np.log10(abs(fa.dc_gain)) - 3.0, color="0.6", lw=0.7)
    ax[0, 1].axhline(0.0, color="0.6", lw=0.7)
    ax[1, 1].axhline(-180.0, color="0.6", lw=0.7)
    ax[1, 0].axhline(-90.0, color="0.6", lw=0.7)
    ax[0, 0].legend(fontsize=8, loc="lower left")
    ax[0, 1].legend(fontsize=8, loc="lower left")
    fig.suptitle(title or "linear model about the steady operating point")
    place_subplots(fig, left=0.9, right=0.2, bottom=0.62, top=0.72, wspace=0.9, hspace=0.45)
    return _save(fig, path)


def plot_impedance(fa: FrequencyAnalysis, path: str | Path | None = None, title: str = "") -> Any:
    """Output impedance ``|F_load / v|`` and dynamic stiffness ``|F_load / x|`` against frequency.

    Parameters
    ----------
    fa : FrequencyAnalysis
        From :func:`hydroact.linear.frequency_analysis`.
    path : str or Path, optional
        Write the figure there (PNG).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _figure(1, 2, (11, 4))
    f = fa.omega * _HZ
    ax[0, 0].loglog(f, np.abs(fa.impedance), color="C0")
    ax[0, 0].set_ylabel("|F_load / v| [N s/m]")
    ax[0, 0].set_title("output impedance (load motion imposed)")
    ax[0, 1].loglog(f, fa.stiffness, color="C0")
    if np.isfinite(fa.static_stiffness):
        ax[0, 1].axhline(fa.static_stiffness, color="0.5", lw=0.8, ls=":",
                         label=f"static {fa.static_stiffness:.3g} N/m")
    ax[0, 1].set_ylabel("|F_load / x| [N/m]")
    ax[0, 1].set_title("dynamic stiffness")
    for a in ax[0]:
        _mark(a, fa.omega_h, f"omega_h {fa.omega_h * _HZ:.1f} Hz", "C3")
        a.set_xlabel("frequency [Hz]")
        a.grid(True, which="both", alpha=0.3)
    if ax[0, 1].get_legend_handles_labels()[0]:  # no static stiffness and no omega_h (e.g. no steady state): none
        ax[0, 1].legend(fontsize=8)
    fig.suptitle(title or "passive behaviour in the frequency domain")
    place_subplots(fig, left=0.8, right=0.2, bottom=0.62, top=0.72, wspace=0.8)
    return _save(fig, path)


def dotted_value(actuator: Any, key: str) -> float | None:
    """The actuator's value of a dotted key (``accumulators.X``: accumulator 1's), or ``None`` if it has none.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    key : str
        A dotted configuration key, e.g. ``controller.kp``.

    Returns
    -------
    float or None
    """
    section, _, name = key.partition(".")
    comp = getattr(actuator, "accumulator_1" if section == "accumulators" else section, None)
    value = getattr(comp, name, None) if comp is not None else None
    try:
        return float(value) if value is not None else None
    except (TypeError, ValueError):
        return None


def plot_stability_map(smap: StabilityMap, path: str | Path | None = None, title: str = "",
                       log_x: bool | None = None, log_y: bool | None = None,
                       mark: tuple[float, float] | None = None, mark_label: str = "operating point") -> Any:
    """One panel per controller: damping ratio of the least damped mode, the stability boundary in black.

    The colour is the smallest damping ratio of the closed-loop poles (negative: unstable);
    the black line is where the largest real part crosses zero; hatched points have no
    steady state or no linear verdict (their answer would follow a regularisation width); a star marks
    ``mark`` (e.g. the preset's own values of the two keys).

    Parameters
    ----------
    smap : StabilityMap
        From :func:`hydroact.linear.stability_map`.
    path : str or Path, optional
        Write the figure there (PNG).
    title : str
        Figure title.
    log_x, log_y : bool, optional
        Logarithmic axes (default: when the values span more than a factor 20 and are positive).
    mark : (float, float), optional
        A point (x, y) to mark with a star on every panel (default: none).
    mark_label : str
        Its legend entry.

    Returns
    -------
    matplotlib.figure.Figure
    """
    nc = len(smap.controllers)
    ncols = min(nc, 2)
    nrows = (nc + ncols - 1) // ncols
    fig, ax = _figure(nrows, ncols, (5.4 * ncols + 1.0, 4.4 * nrows))
    # fixed geometry (panels, then the colour bar in the right margin); no constrained-layout pass
    left, right, bottom, top = 0.75, 1.45, 0.55, 0.85
    place_subplots(fig, left=left, right=right, bottom=bottom, top=top, wspace=0.8, hspace=0.85)
    w, h = fig.get_size_inches()
    cax = fig.add_axes((1.0 - (right - 0.25) / w, bottom / h, 0.18 / w, 1.0 - (bottom + top) / h))

    def wants_log(v: np.ndarray, flag: bool | None) -> bool:
        if flag is not None:
            return flag
        return bool(np.all(v > 0) and v.max() / v.min() > 20)

    lx, ly = wants_log(smap.x, log_x), wants_log(smap.y, log_y)
    frac = smap.stable_fraction()
    im = None
    for c, name in enumerate(smap.controllers):
        a = ax[c // ncols, c % ncols]
        mr = smap.max_real_part[c].T
        im = a.pcolormesh(smap.x, smap.y, smap.min_damping_ratio[c].T, cmap="RdBu", vmin=-0.3, vmax=0.3,
                          shading="nearest")
        if np.isfinite(mr).any() and np.nanmin(mr) < 0 < np.nanmax(mr):
            a.contour(smap.x, smap.y, mr, levels=[0.0], colors="k", linewidths=1.4)
        nan = ~np.isfinite(mr)
        if nan.any():
            a.contourf(smap.x, smap.y, nan.astype(float), levels=[0.5, 1.5], colors="none", hatches=["xx"])
        if mark is not None and all(v is not None and math.isfinite(v) for v in mark):
            a.plot([mark[0]], [mark[1]], marker="*", ms=14, mfc="gold", mec="k", mew=1.0, ls="none",
                   label=mark_label, zorder=5)
            a.legend(loc="upper left", fontsize=8, framealpha=0.85)
        a.set_title(f"{name}: {100 * frac[name]:.0f} % stable")
        a.set_xlabel(f"{smap.x_key} [{smap.x_unit}]" if smap.x_unit else smap.x_key)
        a.set_ylabel(f"{smap.y_key} [{smap.y_unit}]" if smap.y_unit else smap.y_key)
        if lx:
            a.set_xscale("log")
        if ly:
            a.set_yscale("log")
    for c in range(nc, nrows * ncols):
        ax[c // ncols, c % ncols].set_visible(False)
    fig.colorbar(im, cax=cax, label="least damping ratio ζ")  # short: it must fit a one-row figure's height
    fig.suptitle((title + "\n" if title else "closed-loop stability about the steady operating point\n")
                 + "colour: damping ratio of the least damped mode; black line: stability boundary"
                 + ("; hatched: no steady state or no linear verdict" if any((~np.isfinite(m)).any() for m in smap.max_real_part) else ""),
                 fontsize=10)
    return _save(fig, path)
