"""Compliance study (Wells et al. 1990, Figs. 4 and 5).

Rise time of a position step (active performance) and maximum disturbance force of a
sin^2 velocity pulse (passive performance) against the stiffness of both accumulators,
on a logarithmic grid, plus the no-accumulator (rigid chamber) limit. All runs of one
experiment go through :func:`hydroact.simulate_batch` in one parallel call.

>>> from hydroact import Actuator
>>> df = compliance_study(Actuator(), stiffness_grid(1e5, 1e7, 3))   # doctest: +SKIP
>>> list(df.columns)[:3]                                             # doctest: +SKIP
['stiffness', 'rise_time', 'overshoot']
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..actuator import Actuator
from ..experiments import Disturbance, Step
from ..metrics import (
    accumulator_travel,
    energy,
    max_disturbance_force,
    peak_pressures,
    pressure_extremes,
    settling,
    step_info,
    stop_contact,
)
from ..plotting import compact_log_ticks, place_subplots
from ..simulate import Rodas4, simulate_batch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "RIGID",
    "STOP_FRACTION",
    "compliance_study",
    "evaluate_stiffnesses",
    "plot_compliance",
    "stiffness_grid",
    "with_stiffness",
    "behaviour",
    "require_spring_accumulators",
]

#: Stiffness value standing for "no accumulator" (rigid chamber walls).
RIGID = math.inf
#: An accumulator using this share of its travel or more counts as on its upper stop.
STOP_FRACTION = 0.999


def stiffness_grid(k_min: float = 1e4, k_max: float = 1e8, points: int = 30) -> np.ndarray:
    """Logarithmically spaced accumulator stiffnesses [N/m], ``k_min`` to ``k_max`` inclusive.

    Parameters
    ----------
    k_min : float
        Softest stiffness of the grid [N/m], > 0 (default 1e4).
    k_max : float
        Stiffest stiffness of the grid [N/m], finite and > ``k_min`` (default 1e8).
    points : int
        Number of grid points, >= 2 (default 30); converted with ``int``.

    Returns
    -------
    ndarray
        ``points`` stiffnesses [N/m], evenly spaced in log10 from ``k_min`` to ``k_max``.

    Raises
    ------
    ValueError
        For bounds outside ``0 < k_min < k_max < inf`` or fewer than 2 points.
    """
    if not (k_min > 0 and k_max > k_min and math.isfinite(k_max)):
        raise ValueError(f"need 0 < k_min < k_max < inf, got {k_min!r}, {k_max!r}")
    if int(points) < 2:
        raise ValueError(f"need at least 2 grid points, got {points!r}")
    return np.logspace(math.log10(k_min), math.log10(k_max), int(points))


def require_spring_accumulators(actuator: Actuator) -> None:
    """Refuse an actuator with a gas-charged accumulator: the compliance studies vary spring stiffness.

    A gas accumulator has no spring: its stiffness follows from its gas volume, precharge and
    pressure (:meth:`~hydroact.components.GasAccumulator.hydraulic_stiffness`), so a stiffness grid
    does not say what to build. Sweep its ``gas_volume`` or ``precharge_pressure`` instead.

    Parameters
    ----------
    actuator : Actuator
        The base actuator of the study.

    Raises
    ------
    ParameterError
        Naming the gas accumulator and what to sweep instead.
    """
    from ..components import ParameterError

    for i in (1, 2):
        if hasattr(getattr(actuator, f"accumulator_{i}"), "precharge_pressure"):
            raise ParameterError(f"accumulator_{i}.type", "a gas accumulator has no spring stiffness to design; "
                                 f"sweep its gas volume or precharge instead (hydroact sweep --param "
                                 f"accumulator_{i}.gas_volume=log:0.02L:0.5L:10), or study spring accumulators "
                                 f"(--set accumulator_{i}.type=spring)")


def with_stiffness(actuator: Actuator, k: float) -> Actuator:
    """``actuator`` with both accumulators at stiffness ``k``; ``k = inf`` removes both.

    An actuator without accumulators gets default :class:`~hydroact.components.Accumulator`
    objects first (so that a rigid preset can be studied too).

    Parameters
    ----------
    actuator : Actuator
        The base actuator; it is not modified.
    k : float
        Spring stiffness given to both accumulators [N/m]; ``inf`` (:data:`RIGID`)
        removes both accumulators (rigid chamber walls).

    Returns
    -------
    Actuator
        A copy of ``actuator`` with the new accumulators.
    """
    require_spring_accumulators(actuator)
    if math.isinf(k):
        return actuator.replace(accumulator_1=None, accumulator_2=None)
    from ..components import Accumulator

    act = actuator
    if act.accumulator_1 is None or act.accumulator_2 is None:
        act = act.replace(accumulator_1=act.accumulator_1 or Accumulator(),
                          accumulator_2=act.accumulator_2 or Accumulator())
    return act.with_values(**{"accumulators.stiffness": float(k)})


def _metrics_of(results: list, errors: list, kind: str) -> list[dict[str, float]]:
    rows = []
    for res, err in zip(results, errors):
        if res is None:
            rows.append({"error": err or "failed", "settled": False, "oscillating": False,
                         "settle_reason": f"{kind} run failed"})
            continue
        st = settling(res)
        row = {"settled": st.settled, "oscillating": st.oscillating,
               "settle_reason": f"{kind}: {st.reason}" if st.reason else "",
               "rest_on_stop": _rests_on_stop(res), "accumulator_travel": _travel_fraction(res)}
        row.update(_limit_metrics(res))
        if kind == "step":
            si = step_info(res)
            row.update({"rise_time": si.rise_time, "overshoot": si.overshoot, "settling_time": si.settling_time,
                        "steady_state_error": si.steady_state_error,
                        "energy_supply_step": energy(res)["energy_supply"]})
        else:
            row.update({"max_disturbance_force": max_disturbance_force(res),
                        "max_disturbance_force_all": max_disturbance_force(res, window="all"),
                        "peak_pressure_disturbance": float(max(np.max(res["p1"]), np.max(res["p2"])))})
        rows.append(row)
    return rows


def _limit_metrics(res: object) -> dict[str, float]:
    """Stop contact, peak and lowest pressures, cavitation time and travel used of one run (SI)."""
    out: dict[str, float] = {}
    out.update(stop_contact(res))  # type: ignore[arg-type]
    out.update(pressure_extremes(res))  # type: ignore[arg-type]
    out.update(accumulator_travel(res))  # type: ignore[arg-type]
    out["peak_pressure"] = max(peak_pressures(res))  # type: ignore[arg-type]
    return out


def _travel_fraction(res: object) -> float:
    """The larger share of its travel either accumulator uses in the run (>= 1: on its upper stop; NaN: none)."""
    tr = accumulator_travel(res)  # type: ignore[arg-type]
    fr = [tr[f"accumulator_travel_fraction_{i}"] for i in (1, 2)]
    fr = [f for f in fr if math.isfinite(f)]
    return max(fr) if fr else math.nan


def _rests_on_stop(res: object) -> bool:
    """Whether an accumulator sits on its upper travel stop at rest (t = 0): its spring then takes no part."""
    act = res.actuator  # type: ignore[attr-defined]
    for i, acc in ((1, act.accumulator_1), (2, act.accumulator_2)):
        if acc is not None and acc.travel_max is not None and res[f"xa{i}"][0] > acc.travel_max:  # type: ignore[index]
            return True
    return False


def behaviour(step_row: dict, dist_row: dict, stable: bool, max_real_part: float) -> tuple[bool, str]:
    """Whether a design comes to rest in both experiments and is stable at rest, and if not, why.

    Parameters
    ----------
    step_row, dist_row : dict
        Per-point rows of :func:`evaluate_stiffnesses` (``settled``, ``settle_reason``).
    stable : bool
        Closed-loop stability at the initial operating point (:func:`hydroact.linear.stability_scan`).
    max_real_part : float
        Largest real part of the closed-loop eigenvalues there [1/s].

    Returns
    -------
    tuple
        ``(settled, reason)``; ``reason`` is "" for a settled, stable design.
    """
    reasons = [r for r in (step_row.get("settle_reason", ""), dist_row.get("settle_reason", "")) if r]
    if not stable:
        # the linear verdict is the conservative one: dry friction, which may hold a loop, is not counted
        reasons.insert(0, "unstable at rest without dry friction (largest closed-loop eigenvalue real part "
                          f"{max_real_part:+.3g} 1/s)" if math.isfinite(max_real_part) else
                          "no stable steady state at rest (none, or no linear verdict there)")
    ok = stable and bool(step_row.get("settled")) and bool(dist_row.get("settled"))
    return ok, "; ".join(reasons)


def evaluate_stiffnesses(actuator: Actuator, stiffnesses: Sequence[float], step: Step | None = None,
                         disturbance: Disturbance | None = None, keep_results: bool = False,
                         rtol: float | None = None, friction: str = "exclude") -> tuple[np.ndarray, np.ndarray, dict]:
    """Rise time [s] and maximum disturbance force [N] at each stiffness (``inf`` = rigid).

    Two :func:`~hydroact.simulate_batch` calls (one per experiment). Failed runs give NaN.

    Parameters
    ----------
    actuator : Actuator
        The base actuator; both accumulators are set to each stiffness with :func:`with_stiffness`.
    stiffnesses : sequence of float
        Accumulator spring stiffnesses [N/m]; ``inf`` (:data:`RIGID`) means no accumulators.
    step : Step, optional
        Step experiment for the rise time (default ``Step()``).
    disturbance : Disturbance, optional
        Disturbance experiment for the maximum force (default ``Disturbance()``).
    keep_results : bool
        Also return the simulation results in ``extra`` (default False).
    rtol : float, optional
        Relative tolerance of the solver (default: that of :class:`~hydroact.Rodas4`).

    friction : {"exclude", "regularised"}
        How dry friction enters the stability verdict (:func:`hydroact.linear.stability_scan`):
        left out at rest, the conservative default, or as the simulated model's smoothed friction.

    Returns
    -------
    rise, force : ndarray
        10-90 % rise time [s] and maximum disturbance force [N], one per stiffness;
        NaN for a failed run (rise time also NaN when the response never reaches 90 %).
    extra : dict
        ``"step_rows"``, ``"dist_rows"`` (per-point metric dicts, with the
        :func:`~hydroact.metrics.settling` verdict), ``"stability"`` (a
        :class:`~hydroact.linear.StabilityScan` of the initial operating points),
        ``"settled"`` (bool per point: at rest in both experiments and stable, see
        :func:`behaviour`), ``"reasons"`` (why not, per point) and, with ``keep_results``,
        ``"step_results"`` and ``"dist_results"``.
    """
    from ..linear import stability_scan

    step = Step() if step is None else step
    disturbance = Disturbance() if disturbance is None else disturbance
    acts = [with_stiffness(actuator, float(k)) for k in stiffnesses]
    solver = Rodas4() if rtol is None else Rodas4(rtol=rtol)
    bs = simulate_batch(acts, step, solver)
    bd = simulate_batch(acts, disturbance, solver)
    srows = _metrics_of(bs.results, bs.errors, "step")
    drows = _metrics_of(bd.results, bd.errors, "disturbance")
    rise = np.array([r.get("rise_time", math.nan) for r in srows], dtype=float)
    force = np.array([r.get("max_disturbance_force", math.nan) for r in drows], dtype=float)
    scan = stability_scan(acts, friction=friction)
    verdicts = [behaviour(a, b, bool(scan.stable[i]), float(scan.max_real_part[i]))
                for i, (a, b) in enumerate(zip(srows, drows))]
    extra: dict = {"step_rows": srows, "dist_rows": drows, "stability": scan,
                   "settled": np.array([v[0] for v in verdicts], dtype=bool), "reasons": [v[1] for v in verdicts]}
    if keep_results:
        extra["step_results"] = bs.results
        extra["dist_results"] = bd.results
    return rise, force, extra


def compliance_study(actuator: Actuator, stiffnesses: Sequence[float] | None = None, step: Step | None = None,
                     disturbance: Disturbance | None = None, include_rigid: bool = True) -> pd.DataFrame:
    """The compliance curves as a table, one row per stiffness (the rigid limit last).

    Columns: ``stiffness`` [N/m] (``inf`` for no accumulator), ``rigid`` (bool),
    ``rise_time`` [s], ``overshoot`` [%], ``settling_time`` [s], ``steady_state_error`` [m],
    ``energy_supply_step`` [J], ``max_disturbance_force`` [N] (during the pulse),
    ``max_disturbance_force_all`` [N] (from the pulse start to the end of the run),
    ``peak_pressure_disturbance``, ``peak_pressure_step`` [Pa], ``stop_time_step``,
    ``stop_time_disturbance`` [s] (time on the accumulators' upper stops plus the piston's end
    stops, :func:`~hydroact.metrics.stop_contact`), ``cavitation_time_step``,
    ``cavitation_time_disturbance`` [s] (:func:`~hydroact.metrics.pressure_extremes`),
    ``accumulator_travel_step``, ``accumulator_travel_disturbance`` (the larger share of its travel
    either accumulator uses in that run [-]; >= 1 on its upper stop, NaN without accumulators or
    travel limits), ``rest_on_stop`` (an accumulator on its upper stop already at the start of the
    step), ``stable`` (closed loop at rest),
    ``min_damping_ratio`` [-], ``settled`` (at rest by the end of both experiments and
    stable: :func:`behaviour`), ``unsettled_reason``, ``error`` (empty unless a run failed).

    Parameters
    ----------
    actuator : Actuator
        The base actuator; both accumulators are set to each stiffness with :func:`with_stiffness`.
    stiffnesses : sequence of float, optional
        Accumulator spring stiffnesses [N/m] (default :func:`stiffness_grid`: 30 points
        from 1e4 to 1e8, logarithmic).
    step : Step, optional
        Step experiment for the active-performance metrics (default ``Step()``).
    disturbance : Disturbance, optional
        Disturbance experiment for the passive-performance metrics (default ``Disturbance()``).
    include_rigid : bool
        Append the no-accumulator limit (stiffness ``inf``) as the last row (default True).

    Returns
    -------
    pandas.DataFrame
        One row per stiffness, with the columns above.
    """
    import pandas as pd

    ks = list(stiffness_grid() if stiffnesses is None else np.asarray(stiffnesses, dtype=float))
    if include_rigid:
        ks.append(RIGID)
    _, _, extra = evaluate_stiffnesses(actuator, ks, step, disturbance)
    scan = extra["stability"]
    rows = []
    for i, (k, s, d) in enumerate(zip(ks, extra["step_rows"], extra["dist_rows"])):
        row = {"stiffness": float(k), "rigid": math.isinf(k)}
        row.update({c: s.get(c, math.nan) for c in ("rise_time", "overshoot", "settling_time",
                                                   "steady_state_error", "energy_supply_step")})
        row.update({c: d.get(c, math.nan) for c in ("max_disturbance_force", "max_disturbance_force_all",
                                                   "peak_pressure_disturbance")})
        for name, m in (("step", s), ("disturbance", d)):  # the operating limits of each experiment
            row[f"stop_time_{name}"] = sum(m.get(c, math.nan) for c in ("accumulator_stop_time_1",
                                                                         "accumulator_stop_time_2",
                                                                         "piston_stop_time")
                                           if not (k == RIGID and c.startswith("accumulator")))
            row[f"cavitation_time_{name}"] = m.get("cavitation_time", math.nan)
        row["peak_pressure_step"] = s.get("peak_pressure", math.nan)
        row["accumulator_travel_step"] = s.get("accumulator_travel", math.nan)
        row["accumulator_travel_disturbance"] = d.get("accumulator_travel", math.nan)
        row["rest_on_stop"] = bool(s.get("rest_on_stop", False))
        row["stable"] = bool(scan.stable[i])
        row["min_damping_ratio"] = float(scan.min_damping_ratio[i])
        row["settled"] = bool(extra["settled"][i])
        row["unsettled_reason"] = extra["reasons"][i]
        row["error"] = "; ".join(e for e in (s.get("error"), d.get("error")) if e) or ""
        rows.append(row)
    return pd.DataFrame(rows)


def _stop_spans(k: np.ndarray, on_stop: np.ndarray) -> list[tuple[float, float]]:
    """Stiffness spans (between geometric midpoints to the neighbours) of the grid points on a stop."""
    edges = np.sqrt(k[1:] * k[:-1])
    lo = np.concatenate([[k[0] / 1.25], edges])
    hi = np.concatenate([edges, [k[-1] * 1.25]])
    spans: list[tuple[float, float]] = []
    for i in np.nonzero(on_stop)[0]:
        if spans and math.isclose(spans[-1][1], lo[i]):
            spans[-1] = (spans[-1][0], float(hi[i]))
        else:
            spans.append((float(lo[i]), float(hi[i])))
    return spans


def _rigid_x(kmax: float) -> float:
    """Where the no-accumulator marker sits: one third of a decade right of the grid."""
    return kmax * 10 ** 0.45


def plot_compliance(df: pd.DataFrame, path: str | Path | None = None, title: str = "",
                    rise_limit: float | None = None, force_limit: float | None = None,
                    feasible: tuple[float, float] | Sequence[tuple[float, float]] | None = None, dpi: int = 110,
                    feasible_label: str = "meets both limits") -> Figure:
    """Figs. 4 and 5 side by side: rise time and maximum disturbance force vs stiffness.

    The no-accumulator limit is drawn as a separate marker (with a dotted level line)
    right of the grid, labelled "no accumulator". The stiffnesses at which an accumulator
    reaches its upper stop (column ``accumulator_travel_step`` on the left panel,
    ``accumulator_travel_disturbance`` on the right, >= :data:`STOP_FRACTION`) are hatched.
    Optional design limits and a feasible stiffness range are shaded.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`compliance_study` (columns ``stiffness``, ``rigid``,
        ``rise_time``, ``max_disturbance_force``, optionally ``settled``: unsettled points
        get a red cross); the rigid row, if any, gives the marker.
    path : str or Path, optional
        Where to save the figure as PNG (default: not saved).
    title : str
        Figure title (default: none).
    rise_limit : float, optional
        Rise time limit [s], drawn as a dashed line on the left panel (default: none).
    force_limit : float, optional
        Disturbance force limit [N], drawn as a dashed line on the right panel (default: none).
    feasible : (float, float) or sequence of them, optional
        Stiffness range [N/m] meeting the limits, or a list of such intervals (a feasible
        set), each shaded on both panels; an interval is ignored unless both ends are
        finite (default: none).
    dpi : int
        Resolution of the saved PNG [dots per inch] (default 110).
    feasible_label : str
        Legend label of the shaded intervals (default "meets both limits").

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas, not shown).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    grid = df[~df["rigid"]]
    rigid = df[df["rigid"]]
    # one (low, high) pair or a list of them (a feasible set, possibly empty)
    pairs = [] if feasible is None or len(feasible) == 0 else (feasible if np.ndim(feasible) == 2 else [feasible])
    spans = [(float(lo), float(hi)) for lo, hi in pairs if math.isfinite(lo) and math.isfinite(hi)]
    fig = Figure(figsize=(11.0, 5.6))  # the legends below the panels: they must not hide the curves
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    k = grid["stiffness"].to_numpy()
    xr = _rigid_x(float(k.max()))
    panels = (
        (axes[0], "rise_time", 1e3, "rise time 10-90 % [ms]", "Fig. 4 analogue: active performance (step)",
         rise_limit, "C0", "step"),
        (axes[1], "max_disturbance_force", 1e-3, "max disturbance force [kN]",
         "Fig. 5 analogue: passive performance (disturbance)", force_limit, "C3", "disturbance"),
    )
    for ax, col, fac, ylab, ttl, limit, color, run in panels:
        y = grid[col].to_numpy() * fac
        unit = "ms" if col == "rise_time" else "kN"
        ax.semilogx(k, y, "o-", color=color, ms=3.5, lw=1.5, label="both accumulators at stiffness k")
        if "settled" in grid.columns and not grid["settled"].all():
            bad = ~grid["settled"].to_numpy(dtype=bool)
            ax.plot(k[bad], y[bad], "x", color="C3", ms=8, mew=1.6, zorder=5,
                    label=f"not at rest by the end ({int(bad.sum())})")
        if len(rigid):
            yr = float(rigid[col].iloc[0]) * fac
            ax.axhline(yr, color="0.35", ls=":", lw=1.0)
            ax.plot([xr], [yr], "D", color="k", ms=7, label=f"no accumulator: {yr:.3g} {unit}")
            ax.annotate("no\naccumulator", (xr, yr), xytext=(0, 12 if col == "rise_time" else -30),
                        textcoords="offset points", ha="center", fontsize=8)
        if limit is not None:
            ax.axhline(limit * fac, color="C2", ls="--", lw=1.2, label=f"limit {limit * fac:.3g} {unit}")
        travel = f"accumulator_travel_{run}"
        if travel in grid.columns:
            on_stop = grid[travel].to_numpy(dtype=float) >= STOP_FRACTION
            for n, (a, b) in enumerate(_stop_spans(k, on_stop)):
                ax.axvspan(a, b, facecolor="0.5", alpha=0.18, hatch="//", edgecolor="0.45", lw=0.0,
                           label=f"an accumulator reaches its stop in the {run} ({int(on_stop.sum())} of "
                                 f"{k.size} stiffnesses)"
                           if n == 0 else None)
        for i, (lo, hi) in enumerate(spans):
            ax.axvspan(lo, hi, color="C2", alpha=0.12, label=None if i else feasible_label, gid="feasible")
        ax.set_xlim(float(k.min()) / 1.6, xr * 1.8)
        ax.set_xlabel("accumulator stiffness k [N/m]")
        ax.set_ylabel(ylab)
        ax.set_title(ttl, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.15), framealpha=0.85)
    if title:
        fig.suptitle(title, fontsize=11, fontweight="bold")
    place_subplots(fig, left=0.9, right=0.3, bottom=1.75, top=0.72 if title else 0.4, wspace=0.95)
    compact_log_ticks(fig)
    if path is not None:
        # the shaded set, read back from the drawing, in the PNG's text so a reader can check it
        fig.savefig(str(path), dpi=dpi, format="png", metadata={"Description": "feasible set [N/m]: " + "; ".join(
            f"{lo!r} .. {hi!r}" for lo, hi in shaded_spans(axes[0]))})
    return fig


def shaded_spans(ax: object) -> list[tuple[float, float]]:
    """The stiffness intervals shaded as feasible on a :func:`plot_compliance` panel [N/m], as drawn.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        One panel of the figure.

    Returns
    -------
    list of (float, float)
        Each shaded interval's ends in data coordinates, in drawing order.
    """
    out = []
    for patch in ax.patches:  # type: ignore[attr-defined]
        if patch.get_gid() == "feasible":
            x = np.asarray(patch.get_path().transformed(patch.get_patch_transform()).vertices[:, 0]
                           if hasattr(patch, "get_width") else patch.get_xy()[:, 0], dtype=float)
            out.append((float(x.min()), float(x.max())))
    return out
