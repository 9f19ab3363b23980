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
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..actuator import Actuator
from ..experiments import Disturbance, Step
from ..simulate import STUDY_RTOL
from ..limits import default_max_pressure
from .compliance import RIGID, evaluate_stiffnesses, stiffness_grid
from .design_result import DesignPoint, DesignResult, true_runs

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


#: Experiments in which a cavitating design is infeasible by default: the step (the actuator's own duty). In the
#: disturbance the load is driven into the actuator at a prescribed velocity; the chamber it expands then empties
#: to the cavitation floor for 24-54 ms on both presets at every stiffness that keeps the accumulators off their
#: stops, so requiring no cavitation there too would leave no design at all (``cavitation_in=("step",
#: "disturbance")`` asks for it). The time is reported either way.
CAVITATION_IN = ("step",)
#: Relative width to which each end of a feasible interval is bracketed [-]: the verified feasible end and the
#: nearest infeasible stiffness outside it differ by at most this factor (and the optimum is such an end).
RESOLUTION = 0.005
#: Largest spacing of the stiffnesses scanned before refinement [decades]: a coarser grid is subdivided, so the
#: feasible set does not depend on ``--points`` (feasible intervals narrower than this can be missed).
MAX_SCAN_STEP = 0.15
#: The robustness check simulates the optimum's stiffness times (1 -+ this) [-].
PERTURBATION = 0.10
#: A metric (rise time, force, peak pressure) that changes by more than this share under the perturbation marks
#: the optimum as a cliff [-]: a smooth metric with an elasticity below 1 in k changes by less.
CLIFF_CHANGE = 0.10
#: Hard constraints (a design failing one is never feasible) and the limits with a graded violation.
HARD = ("settled", "stops", "cavitation")


@dataclass(frozen=True)
class Limits:
    """Every limit a design must meet (SI; ``None`` = not constrained)."""

    rise_time: float
    force: float
    overshoot: float | None = None
    settling_time: float | None = None
    require_settled: bool = True
    damping_ratio: float | None = None
    max_pressure: float | None = None
    allow_stops: bool = False
    cavitation_in: tuple[str, ...] = CAVITATION_IN

    def failures(self, r: float, f: float, aux: dict[str, Any]) -> list[str]:
        """Names of the limits a point misses (``rise_time``, ``force``, ``pressure``, ``stops``, ...)."""
        out = []
        if not r <= self.rise_time:
            out.append("rise_time")
        if not f <= self.force:
            out.append("force")
        if self.require_settled and not aux.get("settled", True):
            out.append("settled")
        p = aux.get("peak_pressure", math.nan)
        if self.max_pressure is not None and p > self.max_pressure:
            out.append("pressure")
        if not self.allow_stops and aux.get("stops"):
            out.append("stops")
        if any(aux.get(f"cavitation_time_{e}", 0.0) > 0.0 for e in self.cavitation_in):
            out.append("cavitation")
        os_, ts, z = (aux.get(k, math.nan) for k in ("overshoot", "settling_time", "damping_ratio"))
        if self.overshoot is not None and not os_ <= self.overshoot:
            out.append("overshoot")
        if self.settling_time is not None and not ts <= self.settling_time:
            out.append("settling_time")
        if self.damping_ratio is not None and not z >= self.damping_ratio:
            out.append("damping_ratio")
        return out

    def violation(self, r: float, f: float, aux: dict[str, Any]) -> float:
        if not (math.isfinite(r) and math.isfinite(f)):
            return math.inf
        if any(h in self.failures(r, f, aux) for h in HARD):
            return math.inf
        v = max(r / self.rise_time - 1.0, f / self.force - 1.0)
        if self.max_pressure is not None:
            p = aux.get("peak_pressure", math.nan)
            v = max(v, p / self.max_pressure - 1.0) if math.isfinite(p) else math.inf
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
        fails = self.failures(r, f, aux)
        out = []
        if "settled" in fails:
            out.append(aux.get("reason", "") or "does not settle")
        if "stops" in fails:
            out.append("; ".join(aux["stops"]))
        if "pressure" in fails:
            out.append(f"peak chamber pressure {aux['peak_pressure'] / 1e6:.4g} MPa ({aux.get('peak_where', '')}) "
                       f"exceeds {self.max_pressure / 1e6:.4g} MPa")  # type: ignore[operator]
        if "cavitation" in fails:
            out.append("; ".join(f"cavitates for {aux[f'cavitation_time_{e}'] * 1e3:.3g} ms in the {e}"
                                 for e in self.cavitation_in if aux.get(f"cavitation_time_{e}", 0.0) > 0.0))
        os_, ts = aux.get("overshoot", math.nan), aux.get("settling_time", math.nan)
        if "overshoot" in fails:
            out.append(f"overshoot {os_:.3g} % exceeds {self.overshoot:.3g} %")
        if "settling_time" in fails:
            shown = "never (within the run)" if not math.isfinite(ts) else f"{ts * 1e3:.4g} ms"
            out.append(f"settling time {shown} exceeds {self.settling_time * 1e3:.4g} ms")  # type: ignore[operator]
        z = aux.get("damping_ratio", math.nan)
        if "damping_ratio" in fails:
            shown = f"{z:.3g}" if math.isfinite(z) else "unknown (no steady state, or no linear verdict there)"
            out.append(f"closed-loop damping ratio at rest {shown} is below {self.damping_ratio:.3g}")
        return "; ".join(out)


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
    friction : {"exclude", "regularised"}
        How dry friction enters the stability verdict at rest: ``"exclude"`` (default, the
        conservative answer: Coulomb friction gives no small-signal damping) or
        ``"regularised"`` (the simulated model's smoothed friction, on purpose).
    """

    def __init__(self, actuator: Actuator, step: Step | None = None, disturbance: Disturbance | None = None,
                 rtol: float | None = None, friction: str = "exclude") -> None:
        from ..linear.statespace import friction_code

        friction_code(friction)  # a ValueError naming the choices for another
        self.actuator, self.step, self.disturbance = actuator, step, disturbance
        self.rtol = STUDY_RTOL if rtol is None else rtol
        self.friction = friction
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
            r, f, extra = evaluate_stiffnesses(self.actuator, new, self.step, self.disturbance, rtol=self.rtol,
                                               friction=self.friction)
            self._simulated += len(new)
            for i, k in enumerate(new):
                srow, drow = extra["step_rows"][i], extra["dist_rows"][i]
                aux = {"settled": bool(extra["settled"][i]), "reason": extra["reasons"][i],
                       "on_stop": bool(srow.get("rest_on_stop", False)),
                       "overshoot": srow.get("overshoot", math.nan),
                       "settling_time": srow.get("settling_time", math.nan),
                       "damping_ratio": float(extra["stability"].min_damping_ratio[i])}
                aux.update(_limit_aux(srow, drow))
                self._done[k] = (float(r[i]), float(f[i]), aux)
        got = [self._done[k] for k in keys]
        return (np.array([g[0] for g in got], dtype=float), np.array([g[1] for g in got], dtype=float),
                [dict(g[2]) for g in got])


def _limit_aux(srow: dict[str, Any], drow: dict[str, Any]) -> dict[str, Any]:
    """Stop contact, peak pressure and cavitation of one stiffness over both experiments (``aux`` entries)."""
    aux: dict[str, Any] = {"stops": []}
    peaks = {e: row.get("peak_pressure", math.nan) for e, row in (("step", srow), ("disturbance", drow))}
    where = max(peaks, key=lambda e: peaks[e] if math.isfinite(peaks[e]) else -math.inf)
    aux["peak_pressure"], aux["peak_where"] = peaks[where], where
    for e, row in (("step", srow), ("disturbance", drow)):
        aux[f"cavitation_time_{e}"] = row.get("cavitation_time", math.nan)
        aux[f"min_pressure_{e}"] = min(row.get("min_pressure_1", math.nan), row.get("min_pressure_2", math.nan))
        for i in (1, 2):
            t = row.get(f"accumulator_stop_time_{i}", math.nan)
            if t > 0.0:
                aux["stops"].append(f"accumulator {i} on its upper stop for {t * 1e3:.3g} ms in the {e}")
        if row.get("piston_stop_time", math.nan) > 0.0:
            aux["stops"].append(f"piston on an end stop for {row['piston_stop_time'] * 1e3:.3g} ms in the {e}")
    return aux


def _as_evaluator(source: Any, step: Step | None, disturbance: Disturbance | None,
                  rtol: float, friction: str = "exclude") -> tuple[Evaluator, bool]:
    """(evaluator, is_simulation)."""
    if isinstance(source, StiffnessSimulations):
        return source, True
    if isinstance(source, Actuator):
        return StiffnessSimulations(source, step, disturbance, rtol, friction), True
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


def _scan_grid(ks: np.ndarray, max_step: float) -> np.ndarray:
    """``ks`` with every interval wider than ``max_step`` decades split evenly in log k (the grid points kept)."""
    out = [float(ks[0])]
    for a, b in zip(ks[:-1], ks[1:]):
        n = max(1, math.ceil(math.log10(b / a) / max_step - 1e-9))
        out.extend(np.exp(np.linspace(math.log(a), math.log(b), n + 1))[1:-1].tolist())
        out.append(float(b))
    return np.array(out)


def design_compliance(source: Any = None, max_rise_time: float = math.nan, max_disturbance_force: float = math.nan,
                      priority: str = "speed", grid: Sequence[float] | None = None, *, step: Step | None = None,
                      disturbance: Disturbance | None = None, refine_rounds: int = 8, per_round: int = 3,
                      include_rigid: bool = True, max_overshoot: float | None = None,
                      max_settling_time: float | None = None, require_settled: bool = True,
                      min_damping_ratio: float | None = None, rtol: float | None = None,
                      max_pressure: float | None = None, allow_stops: bool = False,
                      cavitation_in: Sequence[str] = CAVITATION_IN, resolution: float = RESOLUTION,
                      max_scan_step: float = MAX_SCAN_STEP, perturbation: float = PERTURBATION,
                      friction: str | None = None) -> DesignResult:
    """Choose the accumulator stiffness from speed and disturbance-force requirements.

    A design is feasible when it meets the rise-time and force limits, and, for an
    actuator source, when in both experiments no accumulator presses on its upper stop
    and the piston on no end stop, the peak chamber pressure stays within
    ``max_pressure``, no chamber cavitates in the experiments ``cavitation_in``
    (:func:`hydroact.metrics.pressure_extremes`), and it comes to rest: it ends inside
    its settling band with no sustained oscillation (:func:`hydroact.metrics.settling`)
    and its closed loop is stable at rest (:func:`hydroact.linear.stability_scan`).

    The stiffnesses scanned are the grid, subdivided where it is coarser than
    ``max_scan_step`` decades; every end of a feasible run is then bracketed by
    batched n-section until the feasible end and the infeasible stiffness next to it
    differ by at most ``resolution``. The feasible set is the list of intervals between
    verified feasible ends; the optimum is one of those ends, so it is itself verified.
    When no scanned stiffness is feasible, the normalised rise and force curves are
    refined around the smallest violation (a feasible point found there makes the result
    feasible, with its interval bracketed as above). The optimum is finally simulated at
    its stiffness times ``1 -+ perturbation``: a metric changing by more than
    :data:`CLIFF_CHANGE`, or a hard constraint (settling, stops, cavitation) failing
    there, flags it as a cliff, with the numbers.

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
        At most ``refine_rounds`` rounds of refinement, each evaluating ``per_round``
        points inside every bracket not yet resolved (default 8 x 3).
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
    max_pressure : float, optional
        Largest acceptable chamber pressure in either experiment [Pa] (absolute); default
        for an actuator source :func:`hydroact.limits.default_max_pressure` (the higher
        supply plus 10 %); ``inf`` for no limit. Actuator sources only.
    allow_stops : bool
        Accept designs that touch a stop (default False).
    cavitation_in : sequence of {"step", "disturbance"}
        Experiments in which cavitation makes a design infeasible (default
        :data:`CAVITATION_IN`, the step only); empty to accept it everywhere.
    resolution : float
        Relative bracket width of the ends of the feasible intervals [-] (default 0.5 %).
    max_scan_step : float
        Largest spacing of the scanned stiffnesses [decades] (default 0.15).
    perturbation : float
        Relative change of the stiffness for the robustness check [-] (default 10 %; 0: none).
    friction : {"exclude", "regularised"}, optional
        How dry friction enters the stability and damping limits at rest (actuator sources;
        a :class:`StiffnessSimulations` source carries its own): ``"exclude"`` (default, the
        conservative answer: Coulomb friction adds no small-signal damping) or
        ``"regularised"`` (the simulated model's smoothed friction, on purpose).

    Returns
    -------
    DesignResult
    """
    _check_limits(priority, max_rise_time=max_rise_time, max_disturbance_force=max_disturbance_force,
                  max_overshoot=max_overshoot, max_settling_time=max_settling_time,
                  min_damping_ratio=min_damping_ratio)
    _check_search(resolution=resolution, max_scan_step=max_scan_step, perturbation=perturbation,
                  cavitation_in=cavitation_in, max_pressure=max_pressure)
    ks = np.sort(np.asarray(stiffness_grid() if grid is None else grid, dtype=float))
    if ks.size < 2 or not np.all(np.isfinite(ks)) or np.any(ks <= 0) or np.any(np.diff(ks) <= 0):
        raise ValueError("grid must hold at least 2 distinct positive finite stiffnesses")
    if isinstance(source, StiffnessSimulations) and not (step is disturbance is rtol is friction is None):
        raise ValueError("step, disturbance, rtol and friction belong to the StiffnessSimulations source, not to "
                         "design_compliance")
    ev, is_sim = _as_evaluator(source, step, disturbance, STUDY_RTOL if rtol is None else rtol,
                               "exclude" if friction is None else friction)
    if not is_sim and (max_overshoot is not None or max_settling_time is not None or min_damping_ratio is not None
                       or max_pressure is not None):
        raise ValueError("max_overshoot, max_settling_time, min_damping_ratio and max_pressure need an Actuator "
                         "source (simulated responses)")
    if is_sim and max_pressure is None:
        max_pressure = default_max_pressure(ev.actuator)  # type: ignore[attr-defined]
    lim = Limits(float(max_rise_time), float(max_disturbance_force), max_overshoot, max_settling_time,
                 require_settled, min_damping_ratio,
                 None if max_pressure is None or math.isinf(max_pressure) else float(max_pressure),
                 bool(allow_stops), tuple(cavitation_in) if is_sim else ())
    store: _Store = {}
    scan = _scan_grid(ks, max_scan_step)
    r, f, aux, rigid_pt = _evaluate_grid(ev, scan, lim, store, with_rigid=is_sim and include_rigid)
    pts, runs = _search(ev, lim, store, resolution, refine_rounds, per_round)
    intervals = [(pts[a], pts[b]) for a, b in runs]
    outside = [(pts[a - 1] if a > 0 else None, pts[b + 1] if b < len(pts) - 1 else None) for a, b in runs]
    optimum = robustness = None
    if runs:
        j = max(range(len(runs)), key=lambda i: intervals[i][1]) if priority == "speed" else \
            min(range(len(runs)), key=lambda i: intervals[i][0])
        optimum = _point(store, lim, intervals[j][1] if priority == "speed" else intervals[j][0])
        closest = optimum
        if perturbation > 0:
            robustness = _robustness(ev, lim, store, optimum.stiffness, perturbation)
    else:
        closest = min((_point(store, lim, k) for k in pts), key=lambda pt: _rank(pt, lim, priority))
    fin = np.isfinite(r) & np.isfinite(f)
    grid_set = set(scan.tolist())
    return DesignResult(
        feasible=bool(runs), priority=priority, max_rise_time=lim.rise_time, max_disturbance_force=lim.force,
        intervals=intervals, open_ends=[(o[0] is None, o[1] is None) for o in outside], optimum=optimum,
        closest=closest, rigid=rigid_pt, grid=scan, rise=r, force=f,
        evaluations=len(store) + (rigid_pt is not None) + (0 if robustness is None else 2),
        monotone=bool(np.all(fin) and np.all(np.diff(r) <= 1e-9 * np.abs(r[:-1]))
                      and np.all(np.diff(f) >= -1e-9 * np.abs(f[:-1]))),
        refined=[_point(store, lim, k) for k in pts if k not in grid_set],
        settled=np.array([bool(c.get("settled", True)) for c in aux], dtype=bool),
        reasons=[lim.failed(a, b, c) for a, b, c in zip(r, f, aux)],
        max_overshoot=max_overshoot, max_settling_time=max_settling_time, min_damping_ratio=min_damping_ratio,
        outside=outside, binding=[(_binding(store, lim, lo), _binding(store, lim, hi)) for lo, hi in outside],
        resolution=resolution, robustness=robustness, max_pressure=lim.max_pressure, allow_stops=lim.allow_stops,
        cavitation_in=lim.cavitation_in, failures=[lim.failures(a, b, c) for a, b, c in zip(r, f, aux)],
        simulated=is_sim,
    )


def _check_search(*, resolution: float, max_scan_step: float, perturbation: float, cavitation_in: Sequence[str],
                  max_pressure: float | None) -> None:
    """Refuse search settings that cannot mean anything."""
    for name, v, hi in (("resolution", resolution, 1.0), ("max_scan_step", max_scan_step, 4.0)):
        if not (isinstance(v, (int, float)) and 0 < v <= hi):
            raise ValueError(f"{name} must lie in (0, {hi:g}], got {v!r}")
    if not (isinstance(perturbation, (int, float)) and 0 <= perturbation < 1):
        raise ValueError(f"perturbation must lie in [0, 1), got {perturbation!r}")
    bad = [e for e in cavitation_in if e not in ("step", "disturbance")]
    if isinstance(cavitation_in, str) or bad:
        raise ValueError(f"cavitation_in must be a sequence of 'step' and 'disturbance', got {cavitation_in!r}")
    if max_pressure is not None and not (isinstance(max_pressure, (int, float)) and max_pressure > 0):
        raise ValueError(f"max_pressure must be a positive pressure [Pa] (inf: no limit), got {max_pressure!r}")


def _search(ev: Evaluator, lim: Limits, store: _Store, resolution: float, rounds: int, per_round: int
            ) -> tuple[list[float], list[tuple[int, int]]]:
    """Bracket every end of every feasible run of the evaluated stiffnesses to ``resolution``.

    Returns the evaluated stiffnesses (sorted) and the runs of feasible ones as index pairs.
    A round refines every unresolved bracket at once; a feasible point found anywhere
    (also by the closest-design refinement) starts or extends a run.
    """
    def feas(ri: float, fi: float, ai: dict[str, Any]) -> float:
        return 1.0 if lim.violation(ri, fi, ai) <= 0.0 else -1.0

    tried_closest = False
    for _ in range(rounds + 1):
        pts = sorted(store)
        runs = true_runs([lim.violation(*store[k]) <= 0.0 for k in pts])
        if not runs and not tried_closest:
            tried_closest = True
            curves = ([store[k][0] for k in pts], [store[k][1] for k in pts], [store[k][2] for k in pts])
            _refine_closest(ev, np.array(pts), curves, lim, store, 3, per_round)
            continue
        brackets = [(pts[i], pts[o]) for a, b in runs for i, o in ((a, a - 1), (b, b + 1))
                    if 0 <= o < len(pts) and max(pts[i], pts[o]) / min(pts[i], pts[o]) > 1.0 + resolution]
        if not brackets:
            break
        _refine(ev, brackets, feas, 1, per_round, store)
    pts = sorted(store)
    return pts, true_runs([lim.violation(*store[k]) <= 0.0 for k in pts])


def _binding(store: _Store, lim: Limits, k: float | None) -> list[str]:
    """The limits the infeasible stiffness next to an interval end misses ([] at a grid edge)."""
    return [] if k is None else lim.failures(*store[k])


def _robustness(ev: Evaluator, lim: Limits, store: _Store, k: float, rel: float) -> dict[str, Any]:
    """The optimum's metrics at ``k (1 -+ rel)`` against its own, and whether that makes it a cliff."""
    ks = np.array([k * (1.0 - rel), k * (1.0 + rel)])
    r, f, aux = _evaluate(ev, ks)
    r0, f0, a0 = store[k]
    base = {"rise_time": r0, "max_disturbance_force": f0, "peak_pressure": a0.get("peak_pressure", math.nan)}
    points, reasons = [], []
    for kk, ri, fi, ai in zip(ks, r, f, aux):
        vals = {"rise_time": float(ri), "max_disturbance_force": float(fi),
                "peak_pressure": float(ai.get("peak_pressure", math.nan))}
        change = {m: (v / base[m] - 1.0 if math.isfinite(v) and math.isfinite(base[m]) and base[m] != 0 else
                      (0.0 if not math.isfinite(base[m]) and not math.isfinite(v) else math.inf))
                  for m, v in vals.items()}
        hard = [h for h in lim.failures(float(ri), float(fi), ai) if h in HARD]
        jumps = [m for m, c in change.items() if abs(c) > CLIFF_CHANGE]
        side = f"k {'-' if kk < k else '+'}{100 * rel:.0f} % ({kk:.4g} N/m)"
        reasons += [f"{side}: {m.replace('_', ' ')} changes by {100 * change[m]:+.0f} %" for m in jumps]
        reasons += [f"{side}: {lim.failed(float(ri), float(fi), ai)}"] if hard else []
        points.append({"stiffness": float(kk), **vals, "change": change, "fails": lim.failures(float(ri), float(fi),
                                                                                               ai)})
    return {"perturbation": rel, "cliff_change": CLIFF_CHANGE, "optimum": {"stiffness": k, **base},
            "points": points, "robust": not reasons, "reasons": reasons}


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
                       lim.failed(rr, ff, aux), bool(aux.get("on_stop", False)),
                       float(aux.get("peak_pressure", math.nan)), tuple(lim.failures(rr, ff, aux)),
                       float(aux.get("cavitation_time_step", math.nan)),
                       float(aux.get("cavitation_time_disturbance", math.nan)), tuple(aux.get("stops", ())))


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


def _refine_closest(ev: Evaluator, ks: np.ndarray, curves: tuple[np.ndarray, np.ndarray, list[dict[str, Any]]],
                    lim: Limits, store: _Store, rounds: int, per_round: int) -> None:
    """No design is feasible: minimise the normalised violation between the best point's neighbours.

    The violation is the largest of the limits' normalised excesses; where two of them bind from either
    side (rise time softer, force or the pressure limit stiffer) its minimum is where they cross, often
    between two scanned points that each miss one limit. Batched n-section on the violation: each round
    evaluates ``per_round`` points of the bracket in one call and keeps the cells around the best one.
    """
    r, f, aux = curves
    v = np.array([lim.violation(a, b, c) for a, b, c in zip(r, f, aux)])
    j = int(np.argmin(v))
    if not np.isfinite(v[j]):
        return
    a, b = float(ks[max(j - 1, 0)]), float(ks[min(j + 1, ks.size - 1)])
    for _ in range(rounds):
        if not b / a > 1.0 + 1e-9:
            break
        x = np.exp(np.linspace(math.log(a), math.log(b), per_round + 2))[1:-1]
        rr, ff, aa = _evaluate(ev, x)
        for k, ri, fi, ai in zip(x, rr, ff, aa):
            store[float(k)] = (float(ri), float(fi), ai)
        seq = sorted(k for k in store if a <= k <= b)
        vs = [lim.violation(*store[k]) for k in seq]
        i = int(np.argmin(vs))
        if vs[i] <= 0.0:  # feasible: the search brackets the run it starts
            return
        a, b = seq[max(i - 1, 0)], seq[min(i + 1, len(seq) - 1)]


def _rank(pt: DesignPoint, lim: Limits, priority: str) -> tuple[float, float, float]:
    """Order of closeness: settled designs first; among unsettled ones (none settles) the rise/force violation."""
    raw = max(pt.rise_time / lim.rise_time - 1, pt.max_disturbance_force / lim.force - 1)
    raw = raw if math.isfinite(raw) else math.inf
    return (pt.violation, raw, -pt.stiffness if priority == "speed" else pt.stiffness)
