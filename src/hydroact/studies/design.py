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

:mod:`hydroact.studies.pareto` gives the (rise time, disturbance force) trade-off over
two or more design parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..actuator import Actuator
from ..experiments import Disturbance, Step
from ..simulate import STUDY_RTOL
from .compliance import RIGID, evaluate_stiffnesses, stiffness_grid

__all__ = [
    "DesignPoint",
    "DesignResult",
    "StiffnessSimulations",
    "curve_evaluator",
    "design_compliance",
]

Evaluator = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
#: evaluated stiffness -> (rise time [s], force [N], behaviour of the point)
_Store = dict[float, tuple[float, float, dict[str, Any]]]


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
            shown = f"{z:.3g}" if math.isfinite(z) else "unknown (no steady state, or no linear verdict there)"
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


class StiffnessSimulations:
    """An actuator's simulated rise time, force and behaviour at accumulator stiffnesses, each simulated once.

    A design source for :func:`design_compliance` (the same as passing the actuator) that
    keeps every stiffness it has simulated: several designs on one grid (other limits or
    priorities) then simulate the grid and any refinement point they share only once.
    The numbers are those each design would simulate on its own (every point is an
    independent simulation of the same actuator, experiments and tolerance).

    Parameters
    ----------
    actuator : Actuator
        The base actuator (both accumulators set to each stiffness).
    step, disturbance : experiments, optional
        Defaults: ``Step()``, ``Disturbance()``.
    rtol : float, optional
        Solver tolerance; default ``hydroact.simulate.STUDY_RTOL``.
    """

    def __init__(self, actuator: Actuator, step: Step | None = None, disturbance: Disturbance | None = None,
                 rtol: float | None = None) -> None:
        self.actuator, self.step, self.disturbance = actuator, step, disturbance
        self.rtol = STUDY_RTOL if rtol is None else rtol
        self._done: _Store = {}
        self._simulated = 0

    @property
    def simulated(self) -> int:
        """How many stiffnesses were simulated so far."""
        return self._simulated

    def __call__(self, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Rise times [s], forces [N] and per-point behaviour at ``ks`` [N/m], simulating the new ones in one batch.

        Parameters
        ----------
        ks : ndarray
            Stiffnesses [N/m] (``inf``: no accumulators).

        Returns
        -------
        rise, force : ndarray
        behaviour : list of dict
            ``settled``, ``reason``, ``on_stop``, ``overshoot``, ``settling_time``, ``damping_ratio``.
        """
        keys = [float(k) for k in ks]
        new = list(dict.fromkeys(k for k in keys if k not in self._done))
        if new:
            r, f, extra = evaluate_stiffnesses(self.actuator, new, self.step, self.disturbance, rtol=self.rtol)
            self._simulated += len(new)
            for i, k in enumerate(new):
                self._done[k] = (float(r[i]), float(f[i]), {
                    "settled": bool(extra["settled"][i]), "reason": extra["reasons"][i],
                    "on_stop": bool(extra["step_rows"][i].get("rest_on_stop", False)),
                    "overshoot": extra["step_rows"][i].get("overshoot", math.nan),
                    "settling_time": extra["step_rows"][i].get("settling_time", math.nan),
                    "damping_ratio": float(extra["stability"].min_damping_ratio[i])})
        got = [self._done[k] for k in keys]
        return (np.array([g[0] for g in got], dtype=float), np.array([g[1] for g in got], dtype=float),
                [dict(g[2]) for g in got])


def _as_evaluator(source: Any, step: Step | None, disturbance: Disturbance | None,
                  rtol: float) -> tuple[Evaluator, bool]:
    """(evaluator, is_simulation)."""
    if isinstance(source, StiffnessSimulations):
        return source, True
    if isinstance(source, Actuator):
        return StiffnessSimulations(source, step, disturbance, rtol), True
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
            rounds: int, per_round: int, store: _Store) -> list[tuple[float, float]]:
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


def _cross(store: _Store, a: float, b: float, metric: int, limit: float) -> float:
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
    source : Actuator, StiffnessSimulations, callable or curves
        An :class:`~hydroact.Actuator` (both accumulators set to each stiffness and
        simulated), a :class:`StiffnessSimulations` of one (the same, sharing its
        simulations with other designs; it holds the experiments and tolerance), a
        callable ``k -> (rise_time, force)``, a pair of callables ``(rise(k), force(k))``,
        or precomputed curves ``(stiffness, rise, force)`` (interpolated linearly in log k).
        Analytic sources carry no dynamics: only the rise-time and force limits apply to them.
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
    _check_limits(priority, max_rise_time=max_rise_time, max_disturbance_force=max_disturbance_force,
                  max_overshoot=max_overshoot, max_settling_time=max_settling_time,
                  min_damping_ratio=min_damping_ratio)
    ks = np.sort(np.asarray(stiffness_grid() if grid is None else grid, dtype=float))
    if ks.size < 2 or not np.all(np.isfinite(ks)) or np.any(ks <= 0) or np.any(np.diff(ks) <= 0):
        raise ValueError("grid must hold at least 2 distinct positive finite stiffnesses")
    if isinstance(source, StiffnessSimulations) and not (step is disturbance is rtol is None):
        raise ValueError("step, disturbance and rtol belong to the StiffnessSimulations source, not to "
                         "design_compliance")
    ev, is_sim = _as_evaluator(source, step, disturbance, STUDY_RTOL if rtol is None else rtol)
    if not is_sim and (max_overshoot is not None or max_settling_time is not None or min_damping_ratio is not None):
        raise ValueError("max_overshoot, max_settling_time and min_damping_ratio need an Actuator source "
                         "(simulated responses)")
    lim = Limits(float(max_rise_time), float(max_disturbance_force), max_overshoot, max_settling_time,
                 require_settled, min_damping_ratio)
    store: _Store = {}
    r, f, aux, rigid_pt = _evaluate_grid(ev, ks, lim, store, with_rigid=is_sim and include_rigid)
    ok = np.array([lim.violation(a, b, c) <= 0.0 for a, b, c in zip(r, f, aux)])
    runs = _feasible_runs(ok)
    intervals, feas_pts = _refine_boundaries(ev, ks, runs, lim, store, refine_rounds, per_round)
    optimum = None
    if runs:
        k_opt = max(khi for _, khi in feas_pts) if priority == "speed" else min(klo for klo, _ in feas_pts)
        optimum = _point(store, lim, k_opt)
        closest = optimum
    else:
        _refine_closest(ev, ks, (r, f, aux), lim, store, refine_rounds, per_round)
        closest = min((_point(store, lim, k) for k in sorted(store)), key=lambda pt: _rank(pt, lim, priority))
    fin = np.isfinite(r) & np.isfinite(f)
    grid_set = set(ks.tolist())
    return DesignResult(
        feasible=bool(runs), priority=priority, max_rise_time=lim.rise_time, max_disturbance_force=lim.force,
        intervals=intervals, open_ends=[(a == 0, b == ks.size - 1) for a, b in runs], optimum=optimum,
        closest=closest, rigid=rigid_pt, grid=ks, rise=r, force=f,
        evaluations=len(store) + (rigid_pt is not None),
        monotone=bool(np.all(fin) and np.all(np.diff(r) <= 1e-9 * np.abs(r[:-1]))
                      and np.all(np.diff(f) >= -1e-9 * np.abs(f[:-1]))),
        refined=[_point(store, lim, k) for k in sorted(store) if k not in grid_set],
        settled=np.array([bool(c.get("settled", True)) for c in aux], dtype=bool),
        reasons=[lim.failed(a, b, c) for a, b, c in zip(r, f, aux)],
        max_overshoot=max_overshoot, max_settling_time=max_settling_time, min_damping_ratio=min_damping_ratio,
    )


def _check_limits(priority: str, **limits: float | None) -> None:
    """Refuse a priority or limit that cannot mean anything (the two main limits are required)."""
    if priority not in ("speed", "compliance"):
        raise ValueError(f"priority must be 'speed' or 'compliance', got {priority!r}")
    for name, v in limits.items():
        required = name in ("max_rise_time", "max_disturbance_force")
        if v is None and not required:
            continue
        if not (isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 if required else v >= 0)):
            kind = "a positive finite number" if required else "a non-negative finite number or None"
            raise ValueError(f"{name} must be {kind}, got {v!r}")


def _point(store: _Store, lim: Limits, k: float) -> DesignPoint:
    """The design point of an evaluated stiffness, judged against the limits."""
    rr, ff, aux = store[k]
    return DesignPoint(k, rr, ff, lim.violation(rr, ff, aux), aux.get("overshoot", math.nan),
                       aux.get("settling_time", math.nan), bool(aux.get("settled", True)),
                       lim.failed(rr, ff, aux), bool(aux.get("on_stop", False)))


def _evaluate_grid(ev: Evaluator, ks: np.ndarray, lim: Limits, store: _Store, with_rigid: bool
                   ) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]], DesignPoint | None]:
    """Evaluate the grid (and the rigid limit in the same batch) into ``store``; the rigid point apart."""
    rigid_pt = None
    if with_rigid:
        r_all, f_all, aux_all = _evaluate(ev, np.append(ks, RIGID))
        r, f, aux = r_all[:-1], f_all[:-1], aux_all[:-1]
        rigid_pt = _point({RIGID: (float(r_all[-1]), float(f_all[-1]), aux_all[-1])}, lim, RIGID)
    else:
        r, f, aux = _evaluate(ev, ks)
    store.update({float(k): (float(a), float(b), c) for k, a, b, c in zip(ks, r, f, aux)})
    return r, f, aux, rigid_pt


def _feasible_runs(ok: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges (first, last) of the consecutive feasible grid points."""
    runs: list[tuple[int, int]] = []
    i = 0
    while i < ok.size:
        if ok[i]:
            j = i
            while j + 1 < ok.size and ok[j + 1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    return runs


def _refine_boundaries(ev: Evaluator, ks: np.ndarray, runs: list[tuple[int, int]], lim: Limits, store: _Store,
                       rounds: int, per_round: int
                       ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """Each feasible run's interval with refined inner ends, and the verified feasible stiffness at each end."""
    def feas(ri: float, fi: float, ai: dict[str, Any]) -> float:
        return 1.0 if lim.violation(ri, fi, ai) <= 0.0 else -1.0

    brackets: list[tuple[float, float]] = []   # (feasible end, infeasible end)
    for a, b in runs:
        if a > 0:
            brackets.append((float(ks[a]), float(ks[a - 1])))
        if b < ks.size - 1:
            brackets.append((float(ks[b]), float(ks[b + 1])))
    ends = dict(zip(brackets, _refine(ev, brackets, feas, rounds, per_round, store)))

    def boundary(br: tuple[float, float]) -> tuple[float, float]:
        """(boundary estimate, verified feasible stiffness) of a refined bracket."""
        kf, ki = ends[br]
        ri_, fi_, ai_ = store[ki]
        if lim.failed(ri_, fi_, ai_):  # a behaviour limit: no metric to interpolate, keep the feasible end
            return kf, kf
        metric, limit = (0, lim.rise_time) if not (ri_ <= lim.rise_time) else (1, lim.force)
        return _cross(store, min(kf, ki), max(kf, ki), metric, limit), kf

    intervals, feas_pts = [], []
    for a, b in runs:
        lo, klo = boundary((float(ks[a]), float(ks[a - 1]))) if a > 0 else (float(ks[0]), float(ks[0]))
        hi, khi = (boundary((float(ks[b]), float(ks[b + 1]))) if b < ks.size - 1
                   else (float(ks[-1]), float(ks[-1])))
        intervals.append((lo, hi))
        feas_pts.append((klo, khi))
    return intervals, feas_pts


def _refine_closest(ev: Evaluator, ks: np.ndarray, curves: tuple[np.ndarray, np.ndarray, list[dict[str, Any]]],
                    lim: Limits, store: _Store, rounds: int, per_round: int) -> None:
    """No design is feasible: refine where the normalised rise and force curves cross next to the best point."""
    r, f, aux = curves
    v = np.array([lim.violation(a, b, c) for a, b, c in zip(r, f, aux)])
    j = int(np.argmin(v))
    if not np.isfinite(v[j]):
        return

    def bal(ri: float, fi: float, ai: dict[str, Any]) -> float:
        return (ri / lim.rise_time) - (fi / lim.force) if math.isfinite(ri) else math.inf

    cands = [(float(ks[j]), float(ks[nb])) for nb in (j - 1, j + 1)
             if 0 <= nb < ks.size and np.sign(bal(r[j], f[j], aux[j])) != np.sign(bal(r[nb], f[nb], aux[nb]))]
    _refine(ev, cands, bal, rounds, per_round, store)


def _rank(pt: DesignPoint, lim: Limits, priority: str) -> tuple[float, float, float]:
    """Order of closeness: settled designs first; among unsettled ones (none settles) the rise/force violation."""
    raw = max(pt.rise_time / lim.rise_time - 1, pt.max_disturbance_force / lim.force - 1)
    raw = raw if math.isfinite(raw) else math.inf
    return (pt.violation, raw, -pt.stiffness if priority == "speed" else pt.stiffness)
