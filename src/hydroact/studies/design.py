"""Behaviour-based design (Wells et al. 1990, Discussion): choose the intrinsic compliance.

The designer states the performance needed, a maximum rise time (speed) and a maximum
disturbance force (passive performance), and reads from the compliance curves
(Figs. 4 and 5) the accumulator stiffnesses that meet both. Of those, the optimum is
the stiffest one when speed has priority (fastest while the force limit holds, given
that the rise time falls with stiffness) or the softest one when compliance has
priority (best disturbance rejection while the speed limit holds).

:func:`design_compliance` does this on a logarithmic stiffness grid, then refines each
boundary of the feasible range by a few rounds of batched n-section (each round
simulates a few stiffnesses inside every bracket at once), so the boundaries are much
finer than the grid. When no stiffness meets both limits it says so and reports the
closest design: the one with the smallest normalised violation
``max(rise/max_rise - 1, force/max_force - 1)``.

The metrics can come from simulations of an :class:`~hydroact.Actuator` or from
callables / precomputed curves, which is how the selection logic is tested against
analytic answers.

:func:`pareto_front` and :func:`pareto_study` give the (rise time, disturbance force)
trade-off over two or more design parameters.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..actuator import Actuator
from ..experiments import Disturbance, Step
from ..metrics import max_disturbance_force, step_info
from ..simulate import STUDY_RTOL, Rodas4, simulate_batch
from .compliance import RIGID, evaluate_stiffnesses, stiffness_grid, with_stiffness

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "DesignPoint",
    "DesignResult",
    "curve_evaluator",
    "design_compliance",
    "pareto_front",
    "pareto_study",
    "plot_pareto",
]

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class DesignPoint:
    """One evaluated stiffness: ``rise_time`` [s], ``max_disturbance_force`` [N]."""

    stiffness: float
    rise_time: float
    max_disturbance_force: float
    violation: float  #: max(rise/limit - 1, force/limit - 1); <= 0 means both limits hold

    def to_dict(self) -> dict[str, float | None]:
        return {k: (None if not math.isfinite(v) else float(v)) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class DesignResult:
    """Outcome of :func:`design_compliance` (SI units).

    ``intervals`` are the feasible stiffness ranges ``(k_low, k_high)`` with their
    boundaries refined; a bound at the grid edge is flagged in ``open_ends`` (the
    range may continue beyond the grid). ``optimum`` is a verified feasible point at
    the chosen end (``None`` when infeasible); ``closest`` is the smallest-violation
    point (always set). ``rigid`` is the no-accumulator limit when it was evaluated.
    """

    feasible: bool
    priority: str
    max_rise_time: float
    max_disturbance_force: float
    intervals: list[tuple[float, float]]
    open_ends: list[tuple[bool, bool]]
    optimum: DesignPoint | None
    closest: DesignPoint
    rigid: DesignPoint | None
    grid: np.ndarray
    rise: np.ndarray
    force: np.ndarray
    evaluations: int
    monotone: bool
    refined: list[DesignPoint] = field(default_factory=list)

    @property
    def feasible_range(self) -> tuple[float, float] | None:
        """The overall feasible range (softest low bound, stiffest high bound), or ``None``."""
        if not self.intervals:
            return None
        return (min(a for a, _ in self.intervals), max(b for _, b in self.intervals))

    def message(self) -> str:
        """A readable summary, a few lines."""
        lim = (f"rise time <= {self.max_rise_time * 1e3:.4g} ms, "
               f"disturbance force <= {self.max_disturbance_force / 1e3:.4g} kN")
        c = self.closest
        if not self.feasible:
            parts = []
            if c.rise_time > self.max_rise_time or not math.isfinite(c.rise_time):
                by = f" by {100 * (c.rise_time / self.max_rise_time - 1):.1f} %" if math.isfinite(c.rise_time) else ""
                parts.append(f"rise time {_ms(c.rise_time)} exceeds {self.max_rise_time * 1e3:.4g} ms" + by)
            if c.max_disturbance_force > self.max_disturbance_force:
                parts.append(f"force {c.max_disturbance_force / 1e3:.4g} kN exceeds "
                             f"{self.max_disturbance_force / 1e3:.4g} kN by "
                             f"{100 * (c.max_disturbance_force / self.max_disturbance_force - 1):.1f} %")
            lines = [(f"no design meets both constraints; closest: k = {c.stiffness:.4g} N/m with "
                      f"rise time {_ms(c.rise_time)} and force {c.max_disturbance_force / 1e3:.4g} kN "
                      f"(normalised violation {c.violation:.3g}: {'; '.join(parts)}; limits: {lim})")]
        else:
            lines = [f"feasible ({lim}):"]
            for (a, b), (oa, ob) in zip(self.intervals, self.open_ends):
                lo = f"{a:.4g}" + (" (grid edge)" if oa else "")
                hi = f"{b:.4g}" + (" (grid edge)" if ob else "")
                lines.append(f"  stiffness {lo} .. {hi} N/m")
            o = self.optimum
            assert o is not None
            which = "stiffest feasible (fastest within the force limit)" if self.priority == "speed" else \
                "softest feasible (most compliant within the speed limit)"
            lines.append(f"optimum for priority {self.priority!r}, the {which}: k = {o.stiffness:.4g} N/m, "
                         f"rise time {_ms(o.rise_time)}, force {o.max_disturbance_force / 1e3:.4g} kN")
        if self.rigid is not None:
            r = self.rigid
            ok = "meets" if r.violation <= 0 else "does not meet"
            lines.append(f"no accumulator (rigid): rise time {_ms(r.rise_time)}, force "
                         f"{r.max_disturbance_force / 1e3:.4g} kN; {ok} both limits")
        if not self.monotone:
            lines.append("note: the curves are not monotone in stiffness on this grid; the boundaries are where "
                         "feasibility changes")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (SI units; non-finite numbers become ``None``)."""
        def f(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "feasible": self.feasible,
            "priority": self.priority,
            "max_rise_time": f(self.max_rise_time),
            "max_disturbance_force": f(self.max_disturbance_force),
            "feasible_range": None if self.feasible_range is None else [f(v) for v in self.feasible_range],
            "intervals": [{"low": f(a), "high": f(b), "low_at_grid_edge": oa, "high_at_grid_edge": ob}
                          for (a, b), (oa, ob) in zip(self.intervals, self.open_ends)],
            "optimum": None if self.optimum is None else self.optimum.to_dict(),
            "closest": self.closest.to_dict(),
            "no_accumulator": None if self.rigid is None else self.rigid.to_dict(),
            "monotone": self.monotone,
            "evaluations": self.evaluations,
            "grid": {"stiffness": [f(v) for v in self.grid], "rise_time": [f(v) for v in self.rise],
                     "max_disturbance_force": [f(v) for v in self.force]},
            "message": self.message(),
        }


def _ms(t: float) -> str:
    return "n/a (never reaches 90 %)" if not math.isfinite(t) else f"{t * 1e3:.4g} ms"


# --------------------------------------------------------------------------- evaluators

def curve_evaluator(stiffness: Sequence[float], rise: Sequence[float], force: Sequence[float]) -> Evaluator:
    """Evaluator from precomputed curves: linear interpolation in log stiffness.

    Parameters
    ----------
    stiffness : sequence of float
        Accumulator stiffnesses of the curve points [N/m], > 0, in any order (sorted here).
    rise : sequence of float
        Rise time at each stiffness [s].
    force : sequence of float
        Maximum disturbance force at each stiffness [N].

    Returns
    -------
    callable
        ``ks -> (rise, force)``: arrays of rise time [s] and force [N] at the stiffnesses
        ``ks`` [N/m], interpolated linearly in log k (held at the end values outside the curve).
    """
    lk = np.log(np.asarray(stiffness, dtype=float))
    r = np.asarray(rise, dtype=float)
    fo = np.asarray(force, dtype=float)
    order = np.argsort(lk)
    lk, r, fo = lk[order], r[order], fo[order]

    def ev(ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.log(np.asarray(ks, dtype=float))
        return np.interp(x, lk, r), np.interp(x, lk, fo)

    return ev


def _as_evaluator(source: Any, step: Step | None, disturbance: Disturbance | None,
                  rtol: float) -> tuple[Evaluator, bool]:
    """(evaluator, is_simulation)."""
    if isinstance(source, Actuator):
        def ev(ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            r, f, _ = evaluate_stiffnesses(source, list(ks), step, disturbance, rtol=rtol)
            return r, f

        return ev, True
    if isinstance(source, tuple) and len(source) == 2 and all(callable(s) for s in source):
        rf, ff = source

        def ev2(ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return (np.array([float(rf(k)) for k in ks]), np.array([float(ff(k)) for k in ks]))

        return ev2, False
    if isinstance(source, tuple) and len(source) == 3:
        return curve_evaluator(*source), False
    if callable(source):
        def ev3(ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            out = [source(float(k)) for k in ks]
            return np.array([o[0] for o in out], float), np.array([o[1] for o in out], float)

        return ev3, False
    raise TypeError("source must be an Actuator, a callable k -> (rise, force), a pair of callables "
                    "(rise(k), force(k)) or precomputed curves (stiffness, rise, force)")


# --------------------------------------------------------------------------- design

def _violation(r: np.ndarray, f: np.ndarray, rmax: float, fmax: float) -> np.ndarray:
    r = np.asarray(r, float)
    f = np.asarray(f, float)
    v = np.maximum(r / rmax - 1.0, f / fmax - 1.0)
    return np.where(np.isfinite(r) & np.isfinite(f), v, np.inf)


def _refine(ev: Evaluator, brackets: list[tuple[float, float]], pred: Callable[[float, float], float],
            rounds: int, per_round: int, store: dict[float, tuple[float, float]]) -> list[tuple[float, float]]:
    """Shrink each bracket (k_a, k_b), across which ``pred(r, f) > 0`` changes, by batched n-section.

    Each round evaluates ``per_round`` geometrically spaced interior points of every
    bracket in one call. Returns the final brackets (same orientation as given).
    """
    br = list(brackets)
    for _ in range(rounds):
        pts: list[float] = []
        inner: list[np.ndarray] = []
        for a, b in br:
            x = np.exp(np.linspace(math.log(a), math.log(b), per_round + 2))[1:-1]
            inner.append(x)
            pts.extend(x.tolist())
        if not pts:
            break
        r, f = ev(np.array(pts))
        for k, ri, fi in zip(pts, r, f):
            store[float(k)] = (float(ri), float(fi))
        new = []
        for (a, b), x in zip(br, inner):
            seq = [a, *x.tolist(), b]
            sig = [pred(*store[k]) > 0 for k in seq]
            j = next((i for i in range(len(seq) - 1) if sig[i] != sig[i + 1]), None)
            new.append((a, b) if j is None else (seq[j], seq[j + 1]))
        br = new
    return br


def _cross(store: dict[float, tuple[float, float]], a: float, b: float, metric: int, limit: float) -> float:
    """Where the metric crosses ``limit`` between a and b (linear in log k), clipped to [a, b]."""
    ya, yb = store[a][metric] - limit, store[b][metric] - limit
    if not (math.isfinite(ya) and math.isfinite(yb)) or ya == yb:
        return math.sqrt(a * b)
    w = min(1.0, max(0.0, ya / (ya - yb)))
    return math.exp(math.log(a) + w * (math.log(b) - math.log(a)))


def design_compliance(source: Any = None, max_rise_time: float = math.nan, max_disturbance_force: float = math.nan,
                      priority: str = "speed", grid: Sequence[float] | None = None, *, step: Step | None = None,
                      disturbance: Disturbance | None = None, refine_rounds: int = 3, per_round: int = 3,
                      include_rigid: bool = True, rtol: float | None = None) -> DesignResult:
    """Choose the accumulator stiffness from speed and disturbance-force requirements.

    Parameters
    ----------
    source : Actuator, callable or curves
        An :class:`~hydroact.Actuator` (both accumulators set to each stiffness and
        simulated), a callable ``k -> (rise_time, force)``, a pair of callables
        ``(rise(k), force(k))``, or precomputed curves ``(stiffness, rise, force)``
        (interpolated linearly in log k).
    max_rise_time : float
        Largest acceptable 10-90 % rise time [s].
    max_disturbance_force : float
        Largest acceptable maximum disturbance force [N].
    priority : {"speed", "compliance"}
        ``"speed"``: the stiffest feasible stiffness; ``"compliance"``: the softest.
    grid : sequence of float, optional
        Stiffnesses [N/m] (default 30 points from 1e4 to 1e8, logarithmic).
    step, disturbance : experiments, optional
        For an actuator source (defaults: ``Step()``, ``Disturbance()``).
    refine_rounds, per_round : int
        Boundary refinement: each round evaluates ``per_round`` points per bracket and
        shrinks it by ``per_round + 1`` (default 3 x 3: brackets 64 times finer than the grid).
    include_rigid : bool
        Also evaluate the no-accumulator limit (actuator sources only).
    rtol : float, optional
        Solver tolerance for an actuator source; default ``hydroact.simulate.STUDY_RTOL``,
        the loosest at which every metric stays within 1e-3 of its converged value.

    Returns
    -------
    DesignResult
    """
    if priority not in ("speed", "compliance"):
        raise ValueError(f"priority must be 'speed' or 'compliance', got {priority!r}")
    for name, v in (("max_rise_time", max_rise_time), ("max_disturbance_force", max_disturbance_force)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    ks = np.sort(np.asarray(stiffness_grid() if grid is None else grid, dtype=float))
    if ks.size < 2 or not np.all(np.isfinite(ks)) or np.any(ks <= 0) or np.any(np.diff(ks) <= 0):
        raise ValueError("grid must hold at least 2 distinct positive finite stiffnesses")
    ev, is_sim = _as_evaluator(source, step, disturbance, STUDY_RTOL if rtol is None else rtol)
    rmax, fmax = float(max_rise_time), float(max_disturbance_force)

    rigid_pt = None
    if is_sim and include_rigid:
        r_all, f_all = ev(np.append(ks, RIGID))
        r, f = r_all[:-1], f_all[:-1]
        vr = float(_violation(r_all[-1:], f_all[-1:], rmax, fmax)[0])
        rigid_pt = DesignPoint(RIGID, float(r_all[-1]), float(f_all[-1]), vr)
    else:
        r, f = ev(ks)
    r, f = np.asarray(r, float), np.asarray(f, float)
    store: dict[float, tuple[float, float]] = {float(k): (float(a), float(b)) for k, a, b in zip(ks, r, f)}
    n_eval = ks.size + (1 if rigid_pt is not None else 0)

    def feas(ri: float, fi: float) -> float:
        return 1.0 if (ri <= rmax and fi <= fmax) else -1.0

    ok = np.array([feas(a, b) > 0 for a, b in zip(r, f)])
    fin = np.isfinite(r) & np.isfinite(f)
    monotone = bool(np.all(fin) and np.all(np.diff(r) <= 1e-9 * np.abs(r[:-1]))
                    and np.all(np.diff(f) >= -1e-9 * np.abs(f[:-1])))

    # feasible runs on the grid and the brackets at their ends
    runs: list[tuple[int, int]] = []
    i = 0
    while i < ks.size:
        if ok[i]:
            j = i
            while j + 1 < ks.size and ok[j + 1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    brackets: list[tuple[float, float]] = []   # (feasible end, infeasible end)
    for a, b in runs:
        if a > 0:
            brackets.append((float(ks[a]), float(ks[a - 1])))
        if b < ks.size - 1:
            brackets.append((float(ks[b]), float(ks[b + 1])))
    before = len(store)
    final = _refine(ev, brackets, feas, refine_rounds, per_round, store)
    n_eval += len(store) - before
    ends: dict[tuple[float, float], tuple[float, float]] = dict(zip(brackets, final))

    def boundary(br: tuple[float, float]) -> tuple[float, float]:
        """(boundary estimate, verified feasible stiffness) of a refined bracket."""
        kf, ki = ends[br]
        rf_, _ = store[ki]
        metric, limit = (0, rmax) if not (rf_ <= rmax) else (1, fmax)
        return _cross(store, min(kf, ki), max(kf, ki), metric, limit), kf

    intervals, open_ends, feas_pts = [], [], []
    for a, b in runs:
        if a > 0:
            lo, klo = boundary((float(ks[a]), float(ks[a - 1])))
        else:
            lo = klo = float(ks[0])
        if b < ks.size - 1:
            hi, khi = boundary((float(ks[b]), float(ks[b + 1])))
        else:
            hi = khi = float(ks[-1])
        intervals.append((lo, hi))
        open_ends.append((a == 0, b == ks.size - 1))
        feas_pts.append((klo, khi))

    def point(k: float) -> DesignPoint:
        rr, ff = store[k]
        return DesignPoint(k, rr, ff, float(_violation(np.array([rr]), np.array([ff]), rmax, fmax)[0]))

    refined = [point(k) for k in sorted(store) if k not in set(ks.tolist())]
    optimum = None
    if runs:
        k_opt = max(khi for _, khi in feas_pts) if priority == "speed" else min(klo for klo, _ in feas_pts)
        optimum = point(k_opt)

    # closest design: smallest normalised violation; refine where the two normalised curves cross
    v = _violation(r, f, rmax, fmax)
    j = int(np.argmin(v))
    if not runs and np.isfinite(v[j]):
        def bal(ri: float, fi: float) -> float:
            return (ri / rmax) - (fi / fmax) if math.isfinite(ri) else math.inf

        cands = []
        for nb in (j - 1, j + 1):
            if 0 <= nb < ks.size and np.sign(bal(r[j], f[j])) != np.sign(bal(r[nb], f[nb])):
                cands.append((float(ks[j]), float(ks[nb])))
        before = len(store)
        _refine(ev, cands, bal, refine_rounds, per_round, store)
        n_eval += len(store) - before
        refined = [point(k) for k in sorted(store) if k not in set(ks.tolist())]
    allk = sorted(store)
    closest = min((point(k) for k in allk),
                  key=lambda p: (p.violation, -p.stiffness if priority == "speed" else p.stiffness))
    if runs and optimum is not None:
        closest = optimum
    return DesignResult(
        feasible=bool(runs), priority=priority, max_rise_time=rmax, max_disturbance_force=fmax,
        intervals=intervals, open_ends=open_ends, optimum=optimum, closest=closest, rigid=rigid_pt,
        grid=ks, rise=r, force=f, evaluations=n_eval, monotone=monotone, refined=refined,
    )


# --------------------------------------------------------------------------- Pareto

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
                 disturbance: Disturbance | None = None, rtol: float | None = None) -> pd.DataFrame:
    """Rise time and disturbance force over the full grid of two or more design parameters.

    ``parameters`` maps a dotted key (``"accumulators.area"``, ``"controller.kp"``, ...,
    or ``"stiffness"`` for both accumulator springs) to its values. Returns one row per
    combination with the parameter values, ``rise_time`` [s], ``max_disturbance_force``
    [N], ``pareto`` (non-dominated) and ``error``.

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
    rtol : float, optional
        Solver tolerance; default ``hydroact.simulate.STUDY_RTOL``.

    Returns
    -------
    pandas.DataFrame
        One row per combination, with the columns above.
    """
    import pandas as pd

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
    rows = []
    for c, rs, es, rd, ed in zip(combos, bs.results, bs.errors, bd.results, bd.errors):
        row: dict[str, Any] = dict(zip(keys, c))
        row["rise_time"] = step_info(rs).rise_time if rs is not None else math.nan
        row["max_disturbance_force"] = max_disturbance_force(rd) if rd is not None else math.nan
        row["error"] = "; ".join(e for e in (es, ed) if e) or ""
        rows.append(row)
    df = pd.DataFrame(rows)
    df["pareto"] = pareto_front(df[["rise_time", "max_disturbance_force"]].to_numpy())
    return df


def plot_pareto(df: pd.DataFrame, x_key: str, color_key: str, path: str | Path | None = None,
                labels: Mapping[str, str] | None = None, title: str = "", dpi: int = 110) -> Figure:
    """Rise time vs disturbance force of every design, coloured by ``color_key``; the front in black.

    ``x_key`` is the parameter that varies along each coloured line (e.g. stiffness).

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
    fig = Figure(figsize=(8.0, 5.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    groups = sorted(df[color_key].unique())
    cmap = colormaps["viridis"]
    for n, g in enumerate(groups):
        sub = df[df[color_key] == g].sort_values(x_key)
        col = cmap(n / max(1, len(groups) - 1))
        ax.plot(sub["rise_time"] * 1e3, sub["max_disturbance_force"] * 1e-3, "o-", color=col, ms=3.5, lw=1.0,
                alpha=0.85, label=labels.get(color_key, color_key) + f" = {g:.3g}")
    front = df[df["pareto"]].sort_values("rise_time")
    ax.plot(front["rise_time"] * 1e3, front["max_disturbance_force"] * 1e-3, "-", color="k", lw=2.0, zorder=3,
            label=f"Pareto front ({len(front)} non-dominated designs)")
    ax.plot(front["rise_time"] * 1e3, front["max_disturbance_force"] * 1e-3, "o", mfc="none", mec="k", ms=8,
            zorder=4)
    ax.set_xscale("log")
    from matplotlib.ticker import FuncFormatter

    def _tick(v: float, _pos: int) -> str:
        lead = v / 10 ** math.floor(math.log10(v) + 1e-9)
        return f"{v:g}" if round(lead) in (1, 2, 3, 5) and abs(lead - round(lead)) < 1e-6 else ""

    ax.xaxis.set_major_formatter(FuncFormatter(_tick))
    ax.xaxis.set_minor_formatter(FuncFormatter(_tick))
    ax.set_xlabel("rise time 10-90 % [ms], log scale  (faster ←)")
    ax.set_ylabel("max disturbance force [kN]  (gentler ↓)")
    ax.set_title(title or f"Trade-off over {labels.get(x_key, x_key)} x {labels.get(color_key, color_key)}",
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right", framealpha=0.85)
    fig.tight_layout()
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig
