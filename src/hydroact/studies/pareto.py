"""Pareto fronts of the (rise time, disturbance force) trade-off over two or more design parameters.

:func:`pareto_study` simulates every combination of the given parameter values in both
experiments (batched), marks which designs come to rest and are stable at rest, and
:func:`pareto_front` picks the non-dominated ones among them; :func:`plot_pareto` draws
the result with each front point labelled.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..actuator import Actuator
from ..experiments import Disturbance, Step
from ..plotting import place_subplots
from ..simulate import STUDY_RTOL, Rodas4, simulate_batch
from .compliance import with_stiffness

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = ["pareto_front", "pareto_study", "plot_pareto"]


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Boolean mask of the non-dominated rows of ``points`` (every column minimised).

    A row is dominated when another row is no worse in every column and better in at
    least one. Rows with NaN are never on the front. Exact duplicates of a front point
    are all kept.

    Parameters
    ----------
    points : array_like, shape (n, m)
        One row per design, one column per objective (any units; smaller is better).

    Returns
    -------
    ndarray of bool, shape (n,)
        True for the non-dominated rows.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2:
        raise ValueError("points must be a 2-D array (rows = designs, columns = objectives)")
    good = np.all(np.isfinite(p), axis=1)
    mask = np.zeros(p.shape[0], dtype=bool)
    idx = np.nonzero(good)[0]
    q = p[idx]
    for n, i in enumerate(idx):
        le = np.all(q <= q[n], axis=1)
        lt = np.any(q < q[n], axis=1)
        mask[i] = not np.any(le & lt)
    return mask


def pareto_study(actuator: Actuator, parameters: Mapping[str, Sequence[float]], step: Step | None = None,
                 disturbance: Disturbance | None = None, require_settled: bool = True,
                 min_damping_ratio: float | None = None, rtol: float | None = None) -> pd.DataFrame:
    """Rise time and disturbance force over the full grid of two or more design parameters.

    ``parameters`` maps a dotted key (``"accumulators.area"``, ``"controller.kp"``, ...,
    or ``"stiffness"`` for both accumulator springs) to its values. Returns one row per
    combination with the parameter values, ``rise_time`` [s], ``max_disturbance_force``
    [N], ``accumulator_travel_step`` and ``accumulator_travel_disturbance`` (the larger share of
    its travel either accumulator uses in that run; >= 1 on its upper stop), ``settled`` (at rest
    by the end of both experiments and stable at rest, see
    :func:`hydroact.studies.compliance.behaviour`), ``unsettled_reason``, ``pareto``
    (non-dominated among the settled designs, unless ``require_settled`` is False) and ``error``.

    Parameters
    ----------
    actuator : Actuator
        The base actuator the parameter values are applied to.
    parameters : mapping of str to sequence of float
        Two or more design parameters: dotted key (or ``"stiffness"`` [N/m]) -> values in
        the SI unit of that key; all combinations are simulated (first key varying slowest).
    step : Step, optional
        Step experiment for the rise time (default ``Step()``).
    disturbance : Disturbance, optional
        Disturbance experiment for the maximum force (default ``Disturbance()``).
    require_settled : bool
        Keep unsettled designs off the front (default True).
    min_damping_ratio : float, optional
        Keep designs whose least damped closed-loop mode at rest has a smaller damping
        ratio off the front too (column ``min_damping_ratio``).
    rtol : float, optional
        Solver tolerance; default ``hydroact.simulate.STUDY_RTOL``.

    Returns
    -------
    pandas.DataFrame
        One row per combination, with the columns above.
    """
    import pandas as pd

    from ..linear import stability_scan
    from .compliance import _metrics_of, behaviour

    if len(parameters) < 2:
        raise ValueError("a Pareto study needs two or more design parameters")
    keys = list(parameters)
    combos = list(itertools.product(*[list(map(float, parameters[k])) for k in keys]))
    acts = []
    for c in combos:
        act = actuator
        vals = dict(zip(keys, c))
        if "stiffness" in vals:
            act = with_stiffness(act, vals.pop("stiffness"))
        if vals:
            act = act.with_values(**vals)
        acts.append(act)
    solver = Rodas4(rtol=STUDY_RTOL if rtol is None else rtol)
    bs = simulate_batch(acts, Step() if step is None else step, solver)
    bd = simulate_batch(acts, Disturbance() if disturbance is None else disturbance, solver)
    srows = _metrics_of(bs.results, bs.errors, "step")
    drows = _metrics_of(bd.results, bd.errors, "disturbance")
    scan = stability_scan(acts)
    rows = []
    for i, (c, es, ed) in enumerate(zip(combos, bs.errors, bd.errors)):
        row: dict[str, Any] = dict(zip(keys, c))
        row["rise_time"] = srows[i].get("rise_time", math.nan)
        row["max_disturbance_force"] = drows[i].get("max_disturbance_force", math.nan)
        row["accumulator_travel_step"] = srows[i].get("accumulator_travel", math.nan)
        row["accumulator_travel_disturbance"] = drows[i].get("accumulator_travel", math.nan)
        ok, why = behaviour(srows[i], drows[i], bool(scan.stable[i]), float(scan.max_real_part[i]))
        zeta = float(scan.min_damping_ratio[i])
        if ok and min_damping_ratio is not None and not zeta >= min_damping_ratio:
            ok, why = False, f"closed-loop damping ratio at rest {zeta:.3g} is below {min_damping_ratio:.3g}"
        row["settled"] = ok
        row["unsettled_reason"] = why
        row["min_damping_ratio"] = zeta
        row["error"] = "; ".join(e for e in (es, ed) if e) or ""
        rows.append(row)
    df = pd.DataFrame(rows)
    pts = df[["rise_time", "max_disturbance_force"]].to_numpy(dtype=float)
    if require_settled:
        pts = np.where(df["settled"].to_numpy()[:, None], pts, np.nan)  # NaN rows are never on the front
    df["pareto"] = pareto_front(pts)
    return df


def _number_front(ax: Any, xs: np.ndarray, ys: np.ndarray, min_px: float = 16.0) -> int:
    """Number the front points 1..n beside them, skipping a label that would sit on one already placed; how many."""
    fig = ax.figure
    fig.canvas.draw()  # the data-to-pixel transform of the final axes
    placed: list[np.ndarray] = []
    shown = 0
    for n, (x, y) in enumerate(zip(xs, ys), start=1):
        at = ax.transData.transform((x, y))
        if any(np.hypot(*(at - q)) < min_px for q in placed):
            continue
        placed.append(at)
        ax.annotate(str(n), (x, y), xytext=(5, 5), textcoords="offset points", fontsize=8, color="0.1")
        shown += 1
    return shown


def _rise_axis(ax: Any, lo: float, hi: float) -> None:
    """A linear rise-time axis for a span under a factor 3, else a log axis with plain numbers at 1-2-5 ticks."""
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

    if hi <= 3.0 * lo:
        ax.xaxis.set_major_locator(MaxNLocator(nbins=8))
        return
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def plot_pareto(df: pd.DataFrame, x_key: str, color_key: str, path: str | Path | None = None,
                labels: Mapping[str, str] | None = None, title: str = "", dpi: int = 110) -> Figure:
    """Rise time vs disturbance force of every design, coloured by ``color_key``; the front as a black staircase.

    ``x_key`` is the parameter that varies along each coloured line (e.g. stiffness). The
    non-dominated designs keep their line's colour (larger, black-edged markers) and are
    numbered 1..n in order of rise time, as in the front's table (a number that would sit
    on another is left out; the legend says how many are shown).

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`pareto_study` (columns ``rise_time``, ``max_disturbance_force``,
        ``pareto`` and the parameter keys).
    x_key : str
        Column that varies along each line (points joined in its order).
    color_key : str
        Column with numeric values that groups the designs into lines, one colour per value.
    path : str or Path, optional
        Where to save the figure as PNG (default: not saved).
    labels : mapping of str to str, optional
        Display names of ``x_key`` and ``color_key`` in the legend and title (default: the keys).
    title : str
        Axes title (default: "Trade-off over X x Y" from the two keys' labels).
    dpi : int
        Resolution of the saved PNG [dots per inch] (default 110).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas, not shown).
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    labels = dict(labels or {})
    fig = Figure(figsize=(10.5, 5.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    groups = sorted(df[color_key].unique())
    cmap = colormaps["viridis"]
    colour = {g: cmap(0.85 * n / max(1, len(groups) - 1)) for n, g in enumerate(groups)}  # no pale yellow
    for g in groups:
        sub = df[df[color_key] == g].sort_values(x_key)
        ax.plot(sub["rise_time"] * 1e3, sub["max_disturbance_force"] * 1e-3, "o-", color=colour[g], ms=4, lw=1.0,
                alpha=0.9, label=labels.get(color_key, color_key) + f" = {g:.3g} (line: {labels.get(x_key, x_key)})")
    if "settled" in df.columns and not df["settled"].all():
        bad = df[~df["settled"]]
        ax.plot(bad["rise_time"] * 1e3, bad["max_disturbance_force"] * 1e-3, "x", color="C3", ms=7, zorder=5,
                label=f"not at rest by the end ({len(bad)}, excluded from the front)")
    front = df[df["pareto"]].sort_values("rise_time")
    fx, fy = front["rise_time"].to_numpy() * 1e3, front["max_disturbance_force"].to_numpy() * 1e-3
    # the front bounds the region it dominates: a staircase, not a line through the points
    ax.plot(fx, fy, "-", color="k", lw=1.3, drawstyle="steps-post", zorder=2)
    ax.scatter(fx, fy, s=55, c=[colour[g] for g in front[color_key]], edgecolors="k", linewidths=1.2, zorder=4)
    finite = df[np.isfinite(df["rise_time"]) & (df["rise_time"] > 0)]["rise_time"].to_numpy() * 1e3
    if finite.size:
        _rise_axis(ax, float(finite.min()), float(finite.max()))
    ax.set_xlabel("rise time 10-90 % [ms]  (faster ←)")
    ax.set_ylabel("max disturbance force [kN]  (gentler ↓)")
    ax.set_title(title or f"Trade-off over {labels.get(x_key, x_key)} x {labels.get(color_key, color_key)}",
                 fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    place_subplots(fig, left=0.8, right=3.6, bottom=0.62, top=0.4)  # the legend beside the axes
    shown = _number_front(ax, fx, fy)
    ax.plot([], [], "o-", color="k", mfc="w", mec="k", lw=1.3,
            label=f"Pareto front: {len(front)} non-dominated design{'' if len(front) == 1 else 's'},\nnumbered by "
                  f"rise time ({shown} of {len(front)} numbers shown)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.85, borderaxespad=0.0)
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig
