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
class Limits:
    """Every limit a design must meet (SI; ``None`` = not constrained)."""

    rise_time: float
    force: float
    overshoot: float | None = None
    settling_time: float | None = None
    require_settled: bool = True
    damping_ratio: float | None = None

    def violation(self, r: float, f: float, aux: dict[str, Any]) -> float:
        if not (math.isfinite(r) and math.isfinite(f)):
            return math.inf
        if self.require_settled and not aux.get("settled", True):
            return math.inf
        v = max(r / self.rise_time - 1.0, f / self.force - 1.0)
        if self.overshoot is not None:
            os_ = aux.get("overshoot", math.nan)
            v = max(v, (os_ - self.overshoot) / max(self.overshoot, 1.0)) if math.isfinite(os_) else math.inf
        if self.settling_time is not None:
            ts = aux.get("settling_time", math.nan)
            v = max(v, ts / self.settling_time - 1.0) if math.isfinite(ts) else math.inf
        if self.damping_ratio is not None:
            z = aux.get("damping_ratio", math.nan)
            v = max(v, (self.damping_ratio - z) / self.damping_ratio) if math.isfinite(z) else math.inf
        return v

    def failed(self, r: float, f: float, aux: dict[str, Any]) -> str:
        """Which behaviour limit (not rise/force) a point misses, in words ("" if none)."""
        out = []
        if self.require_settled and not aux.get("settled", True):
            out.append(aux.get("reason", "") or "does not settle")
        os_, ts = aux.get("overshoot", math.nan), aux.get("settling_time", math.nan)
        if self.overshoot is not None and not (os_ <= self.overshoot):
            out.append(f"overshoot {os_:.3g} % exceeds {self.overshoot:.3g} %")
        if self.settling_time is not None and not (ts <= self.settling_time):
            shown = "never (within the run)" if not math.isfinite(ts) else f"{ts * 1e3:.4g} ms"
            out.append(f"settling time {shown} exceeds {self.settling_time * 1e3:.4g} ms")
        z = aux.get("damping_ratio", math.nan)
        if self.damping_ratio is not None and not (z >= self.damping_ratio):
            shown = f"{z:.3g}" if math.isfinite(z) else "unknown (no steady state)"
            out.append(f"closed-loop damping ratio at rest {shown} is below {self.damping_ratio:.3g}")
        return "; ".join(out)


@dataclass(frozen=True)
class DesignPoint:
    """One evaluated stiffness.

    ``rise_time`` [s], ``max_disturbance_force`` [N], ``overshoot`` [%], ``settling_time``
    [s] (NaN where unknown), ``settled`` (at rest by the end of both experiments and stable
    at rest; always True for analytic sources, which carry no dynamics), ``reason`` (why
    not settled, or which behaviour limit failed) and ``violation``: the largest of
    ``rise/limit - 1``, ``force/limit - 1`` and the same for the overshoot and settling-time
    limits when given; ``inf`` for an unsettled design. ``<= 0`` means every limit holds.
    """

    stiffness: float
    rise_time: float
    max_disturbance_force: float
    violation: float
    overshoot: float = math.nan
    settling_time: float = math.nan
    settled: bool = True
    reason: str = ""
    on_stop: bool = False  #: an accumulator rests on its upper travel stop (its spring takes no part)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in asdict(self).items():
            out[k] = v if isinstance(v, (bool, str)) else (None if not math.isfinite(v) else float(v))
        return out


@dataclass(frozen=True)
class DesignResult:
    """Outcome of :func:`design_compliance` (SI units).

    ``intervals`` are the feasible stiffness ranges ``(k_low, k_high)`` with their
    boundaries refined; a bound at the grid edge is flagged in ``open_ends`` (the
    range may continue beyond the grid). ``optimum`` is a verified feasible point at
    the chosen end (``None`` when infeasible); ``closest`` is the smallest-violation
    point (always set; a settled one whenever any grid point settles). ``rigid`` is the
    no-accumulator limit when it was evaluated. ``settled[i]`` says whether grid point
    ``i`` came to rest and was stable at rest, ``reasons[i]`` which behaviour limit it
    missed ("" if none).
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
    settled: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    reasons: list[str] = field(default_factory=list)
    max_overshoot: float | None = None
    max_settling_time: float | None = None
    min_damping_ratio: float | None = None

    @property
    def feasible_range(self) -> tuple[float, float] | None:
        """The overall feasible range (softest low bound, stiffest high bound), or ``None``."""
        if not self.intervals:
            return None
        return (min(a for a, _ in self.intervals), max(b for _, b in self.intervals))

    def _limits_text(self) -> str:
        parts = [f"rise time <= {self.max_rise_time * 1e3:.4g} ms",
                 f"disturbance force <= {self.max_disturbance_force / 1e3:.4g} kN"]
        if self.max_overshoot is not None:
            parts.append(f"overshoot <= {self.max_overshoot:.4g} %")
        if self.max_settling_time is not None:
            parts.append(f"settling time <= {self.max_settling_time * 1e3:.4g} ms")
        if self.min_damping_ratio is not None:
            parts.append(f"closed-loop damping ratio >= {self.min_damping_ratio:.3g}")
        return ", ".join(parts)

    def message(self) -> str:
        """A readable summary, a few lines."""
        lim = self._limits_text()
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
            if c.reason:
                parts.append(c.reason)
            head = "no design meets every constraint" if c.settled else "no design settles"
            viol = f"normalised violation {c.violation:.3g}" if math.isfinite(c.violation) else "does not settle"
            lines = [(f"{head}; closest: k = {c.stiffness:.4g} N/m with "
                      f"rise time {_ms(c.rise_time)} and force {c.max_disturbance_force / 1e3:.4g} kN "
                      f"({viol}: {'; '.join(parts)}; limits: {lim})")]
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
                         f"rise time {_ms(o.rise_time)}, force {o.max_disturbance_force / 1e3:.4g} kN"
                         + (f", overshoot {o.overshoot:.3g} %" if math.isfinite(o.overshoot) else "")
                         + (f", settling time {o.settling_time * 1e3:.4g} ms" if math.isfinite(o.settling_time)
                            else ""))
        o = self.optimum if self.feasible else self.closest
        if o is not None and o.on_stop:
            lines.append(f"note: at k = {o.stiffness:.4g} N/m the accumulators rest on their upper travel stops, so "
                         f"their springs take no part; the compliance there comes from the stop contact and the "
                         f"oil in the accumulators (give them more travel or a preload to use the spring)")
        unsettled = [(k, why) for k, ok, why in zip(self.grid, self.settled, self.reasons) if not ok]
        if unsettled:
            k_lo, k_hi = min(k for k, _ in unsettled), max(k for k, _ in unsettled)
            n = len(unsettled)
            lines.append(f"excluded: {n} of {self.grid.size} grid {'point does' if n == 1 else 'points do'} not "
                         f"settle (k = {k_lo:.3g} .. {k_hi:.3g} N/m), e.g. k = {unsettled[0][0]:.3g} N/m: "
                         f"{unsettled[0][1]}")
        if self.rigid is not None:
            r = self.rigid
            ok = "meets" if r.violation <= 0 else "does not meet"
            lines.append(f"no accumulator (rigid): rise time {_ms(r.rise_time)}, force "
                         f"{r.max_disturbance_force / 1e3:.4g} kN; {ok} every limit"
                         + (f" ({r.reason})" if r.reason else ""))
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
            "max_overshoot": None if self.max_overshoot is None else f(self.max_overshoot),
            "max_settling_time": None if self.max_settling_time is None else f(self.max_settling_time),
            "min_damping_ratio": None if self.min_damping_ratio is None else f(self.min_damping_ratio),
            "monotone": self.monotone,
            "evaluations": self.evaluations,
            "grid": {"stiffness": [f(v) for v in self.grid], "rise_time": [f(v) for v in self.rise],
                     "max_disturbance_force": [f(v) for v in self.force],
                     "settled": [bool(v) for v in self.settled], "unsettled_reason": list(self.reasons)},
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
        def ev(ks: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
            r, f, extra = evaluate_stiffnesses(source, list(ks), step, disturbance, rtol=rtol)
            aux = [{"settled": bool(extra["settled"][i]), "reason": extra["reasons"][i],
                    "on_stop": bool(extra["step_rows"][i].get("rest_on_stop", False)),
                    "overshoot": extra["step_rows"][i].get("overshoot", math.nan),
                    "settling_time": extra["step_rows"][i].get("settling_time", math.nan),
                    "damping_ratio": float(extra["stability"].min_damping_ratio[i])}
                   for i in range(len(ks))]
            return r, f, aux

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

def _evaluate(ev: Callable[[np.ndarray], Any], ks: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """Rise times, forces and per-point behaviour (empty for analytic sources) at ``ks``."""
    out = ev(ks)
    r, f = np.asarray(out[0], float), np.asarray(out[1], float)
    aux = list(out[2]) if len(out) > 2 else [{} for _ in range(len(ks))]
    return r, f, aux


def _refine(ev: Evaluator, brackets: list[tuple[float, float]], pred: Callable[..., float],
            rounds: int, per_round: int, store: dict[float, tuple[float, float, dict[str, Any]]]
            ) -> list[tuple[float, float]]:
    """Shrink each bracket (k_a, k_b), across which ``pred(r, f, aux) > 0`` changes, by batched n-section.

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
        r, f, aux = _evaluate(ev, np.array(pts))
        for k, ri, fi, ai in zip(pts, r, f, aux):
            store[float(k)] = (float(ri), float(fi), ai)
        new = []
        for (a, b), x in zip(br, inner):
            seq = [a, *x.tolist(), b]
            sig = [pred(*store[k]) > 0 for k in seq]
            j = next((i for i in range(len(seq) - 1) if sig[i] != sig[i + 1]), None)
            new.append((a, b) if j is None else (seq[j], seq[j + 1]))
        br = new
    return br


def _cross(store: dict[float, tuple[float, float, dict[str, Any]]], a: float, b: float, metric: int,
           limit: float) -> float:
    """Where the metric crosses ``limit`` between a and b (linear in log k), clipped to [a, b]."""
    ya, yb = store[a][metric] - limit, store[b][metric] - limit
    if not (math.isfinite(ya) and math.isfinite(yb)) or ya == yb:
        return math.sqrt(a * b)
    w = min(1.0, max(0.0, ya / (ya - yb)))
    return math.exp(math.log(a) + w * (math.log(b) - math.log(a)))


def design_compliance(source: Any = None, max_rise_time: float = math.nan, max_disturbance_force: float = math.nan,
                      priority: str = "speed", grid: Sequence[float] | None = None, *, step: Step | None = None,
                      disturbance: Disturbance | None = None, refine_rounds: int = 3, per_round: int = 3,
                      include_rigid: bool = True, max_overshoot: float | None = None,
                      max_settling_time: float | None = None, require_settled: bool = True,
                      min_damping_ratio: float | None = None, rtol: float | None = None) -> DesignResult:
    """Choose the accumulator stiffness from speed and disturbance-force requirements.

    A design is feasible when it meets the rise-time and force limits, and, for an
    actuator source, when it comes to rest: in both experiments it ends inside its
    settling band with no sustained oscillation (:func:`hydroact.metrics.settling`) and
    its closed loop is stable at rest (:func:`hydroact.linear.stability_scan`). An
    unsettled design is never feasible, never the optimum and never the closest design
    while a settled one exists (``require_settled=False`` lifts this, on purpose).

    Parameters
    ----------
    source : Actuator, callable or curves
        An :class:`~hydroact.Actuator` (both accumulators set to each stiffness and
        simulated), a callable ``k -> (rise_time, force)``, a pair of callables
        ``(rise(k), force(k))``, or precomputed curves ``(stiffness, rise, force)``
        (interpolated linearly in log k). Analytic sources carry no dynamics: only the
        rise-time and force limits apply to them.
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
    max_overshoot : float, optional
        Largest acceptable step overshoot [%] (actuator sources only).
    max_settling_time : float, optional
        Largest acceptable 2 % settling time of the step [s] (actuator sources only).
    require_settled : bool
        Count only designs that come to rest and are stable at rest (default True).
    min_damping_ratio : float, optional
        Smallest acceptable damping ratio of the least damped closed-loop mode at rest
        (:func:`hydroact.linear.stability_scan`; actuator sources only).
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
    for name, v in (("max_overshoot", max_overshoot), ("max_settling_time", max_settling_time),
                    ("min_damping_ratio", min_damping_ratio)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be a non-negative finite number or None, got {v!r}")
    ks = np.sort(np.asarray(stiffness_grid() if grid is None else grid, dtype=float))
    if ks.size < 2 or not np.all(np.isfinite(ks)) or np.any(ks <= 0) or np.any(np.diff(ks) <= 0):
        raise ValueError("grid must hold at least 2 distinct positive finite stiffnesses")
    ev, is_sim = _as_evaluator(source, step, disturbance, STUDY_RTOL if rtol is None else rtol)
    if not is_sim and (max_overshoot is not None or max_settling_time is not None or min_damping_ratio is not None):
        raise ValueError("max_overshoot, max_settling_time and min_damping_ratio need an Actuator source "
                         "(simulated responses)")
    lim = Limits(float(max_rise_time), float(max_disturbance_force), max_overshoot, max_settling_time,
                 require_settled, min_damping_ratio)
    rmax, fmax = lim.rise_time, lim.force

    def point(k: float) -> DesignPoint:
        rr, ff, aux = store[k]
        return DesignPoint(k, rr, ff, lim.violation(rr, ff, aux), aux.get("overshoot", math.nan),
                           aux.get("settling_time", math.nan), bool(aux.get("settled", True)),
                           lim.failed(rr, ff, aux), bool(aux.get("on_stop", False)))

    rigid_pt = None
    store: dict[float, tuple[float, float, dict[str, Any]]] = {}
    if is_sim and include_rigid:
        r_all, f_all, aux_all = _evaluate(ev, np.append(ks, RIGID))
        r, f, aux = r_all[:-1], f_all[:-1], aux_all[:-1]
        store[RIGID] = (float(r_all[-1]), float(f_all[-1]), aux_all[-1])
        rigid_pt = point(RIGID)
        del store[RIGID]
    else:
        r, f, aux = _evaluate(ev, ks)
    store.update({float(k): (float(a), float(b), c) for k, a, b, c in zip(ks, r, f, aux)})
    n_eval = ks.size + (1 if rigid_pt is not None else 0)

    def feas(ri: float, fi: float, ai: dict[str, Any]) -> float:
        return 1.0 if lim.violation(ri, fi, ai) <= 0.0 else -1.0

    ok = np.array([feas(a, b, c) > 0 for a, b, c in zip(r, f, aux)])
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
        ri_, fi_, ai_ = store[ki]
        if lim.failed(ri_, fi_, ai_):  # a behaviour limit: no metric to interpolate, keep the feasible end
            return kf, kf
        metric, limit = (0, rmax) if not (ri_ <= rmax) else (1, fmax)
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

    grid_set = set(ks.tolist())
    refined = [point(k) for k in sorted(store) if k not in grid_set]
    optimum = None
    if runs:
        k_opt = max(khi for _, khi in feas_pts) if priority == "speed" else min(klo for klo, _ in feas_pts)
        optimum = point(k_opt)

    # closest design: smallest normalised violation; refine where the two normalised curves cross
    v = np.array([lim.violation(a, b, c) for a, b, c in zip(r, f, aux)])
    j = int(np.argmin(v))
    if not runs and np.isfinite(v[j]):
        def bal(ri: float, fi: float, ai: dict[str, Any]) -> float:
            return (ri / rmax) - (fi / fmax) if math.isfinite(ri) else math.inf

        cands = []
        for nb in (j - 1, j + 1):
            if 0 <= nb < ks.size and np.sign(bal(r[j], f[j], aux[j])) != np.sign(bal(r[nb], f[nb], aux[nb])):
                cands.append((float(ks[j]), float(ks[nb])))
        before = len(store)
        _refine(ev, cands, bal, refine_rounds, per_round, store)
        n_eval += len(store) - before
        refined = [point(k) for k in sorted(store) if k not in grid_set]

    def rank(pt: DesignPoint) -> tuple[float, float, float]:
        # settled designs first; among unsettled ones (none settles) the rise/force violation
        raw = max(pt.rise_time / rmax - 1, pt.max_disturbance_force / fmax - 1)
        raw = raw if math.isfinite(raw) else math.inf
        return (pt.violation, raw, -pt.stiffness if priority == "speed" else pt.stiffness)

    closest = min((point(k) for k in sorted(store)), key=rank)
    if runs and optimum is not None:
        closest = optimum
    return DesignResult(
        feasible=bool(runs), priority=priority, max_rise_time=rmax, max_disturbance_force=fmax,
        intervals=intervals, open_ends=open_ends, optimum=optimum, closest=closest, rigid=rigid_pt,
        grid=ks, rise=r, force=f, evaluations=n_eval, monotone=monotone, refined=refined,
        settled=np.array([bool(c.get("settled", True)) for c in aux], dtype=bool),
        reasons=[lim.failed(a, b, c) for a, b, c in zip(r, f, aux)],
        max_overshoot=max_overshoot, max_settling_time=max_settling_time, min_damping_ratio=min_damping_ratio,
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
                 disturbance: Disturbance | None = None, require_settled: bool = True,
                 min_damping_ratio: float | None = None, rtol: float | None = None) -> pd.DataFrame:
    """Rise time and disturbance force over the full grid of two or more design parameters.

    ``parameters`` maps a dotted key (``"accumulators.area"``, ``"controller.kp"``, ...,
    or ``"stiffness"`` for both accumulator springs) to its values. Returns one row per
    combination with the parameter values, ``rise_time`` [s], ``max_disturbance_force``
    [N], ``settled`` (at rest by the end of both experiments and stable at rest, see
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
        Display names of ``x_key`` and ``color_key`` in the legend and title (default: the keys);
        ``labels[x_key + "_unit"]`` is the unit written beside each front point's ``x_key`` value.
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
    for n, g in enumerate(groups):
        sub = df[df[color_key] == g].sort_values(x_key)
        col = cmap(n / max(1, len(groups) - 1))
        ax.plot(sub["rise_time"] * 1e3, sub["max_disturbance_force"] * 1e-3, "o-", color=col, ms=3.5, lw=1.0,
                alpha=0.85, label=labels.get(color_key, color_key) + f" = {g:.3g}")
    if "settled" in df.columns and not df["settled"].all():
        bad = df[~df["settled"]]
        ax.plot(bad["rise_time"] * 1e3, bad["max_disturbance_force"] * 1e-3, "x", color="C3", ms=7, zorder=5,
                label=f"not at rest by the end ({len(bad)}, excluded from the front)")
    front = df[df["pareto"]].sort_values("rise_time")
    ax.plot(front["rise_time"] * 1e3, front["max_disturbance_force"] * 1e-3, "-", color="k", lw=2.0, zorder=3,
            label=f"Pareto front ({len(front)} non-dominated designs)")
    ax.plot(front["rise_time"] * 1e3, front["max_disturbance_force"] * 1e-3, "o", mfc="none", mec="k", ms=8,
            zorder=4)
    # label the front points with their value of the line parameter (e.g. the stiffness)
    unit = labels.get(x_key + "_unit", "")
    for _, row in front.iterrows():
        if math.isfinite(row["rise_time"]) and math.isfinite(row["max_disturbance_force"]):
            ax.annotate(f"{row[x_key]:.2g}{(' ' + unit) if unit else ''}",
                        (row["rise_time"] * 1e3, row["max_disturbance_force"] * 1e-3),
                        xytext=(5, 4), textcoords="offset points", fontsize=7, color="0.2")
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
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.85, borderaxespad=0.0)
    fig.tight_layout()
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig
