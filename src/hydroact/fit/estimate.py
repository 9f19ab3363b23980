"""Weighted nonlinear least squares over one or several measured responses.

:func:`fit` minimises ``sum (simulated - measured)^2 / sigma^2`` over the free
parameters with SciPy's trust-region-reflective ``least_squares`` (bounded), from the
given start and optionally from more starts spread over the bounds. The statistics
are the usual linearised ones (Bates & Watts, *Nonlinear Regression Analysis*, 1988,
ch. 2): covariance ``s^2 (J^T J)^-1`` with ``s^2`` the residual variance per degree of
freedom, Student-t 95 % intervals in the fitted coordinate (the logarithm for
log-scaled parameters, so their intervals are multiplicative). Identifiability is
judged from the singular values of the column-normalised Jacobian: a near-zero one
means a combination of parameters the data do not determine, and that combination
is named.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import optimize, stats

from ..actuator import Actuator
from ..errors import RunError
from ..result import Result
from ..simulate import Rodas4
from .initial import INITIAL_MODES, START_RANGE, start_coordinates, start_warnings
from .params import FitError, FreeParameter, applies
from .problem import FitSet, PreparedSet, Problem, prepare
from .quality import (
    STRONG_CORRELATION,
    ChannelQuality,
    Consistency,
    channel_quality,
    consistency_rows,
    correlated_pairs,
)

__all__ = ["FitOptions", "FitResult", "ParameterEstimate", "Validation", "fit", "validate"]

#: Column-normalised Jacobian singular value below which a direction counts as not determined.
UNIDENTIFIABLE = 1e-3
#: ... and below which it is determined only poorly (correlations above ~0.99995 or so).
POORLY_IDENTIFIED = 1e-2
#: Most starts of one fit: each costs a full optimisation (tens to hundreds of simulations).
MAX_STARTS = 1000
#: Most residual evaluations per start.
MAX_EVALUATIONS = 100_000
#: Largest half-width of a 95 % interval in a log coordinate (a factor e^50 ~ 5e21 either way): wider
#: is no interval, the data do not determine the parameter.
MAX_LOG_HALF_WIDTH = 50.0
#: ... and in a linear coordinate, in ranges of the bounds.
MAX_LINEAR_HALF_WIDTH = 1e6


@dataclass(frozen=True)
class FitOptions:
    """How to fit.

    Parameters
    ----------
    weighting : {"noise", "range"}
        Divide each channel's residuals by its noise level (given per set, else
        estimated from the data) or by its measured range.
    loss : str
        ``least_squares`` loss: ``"linear"`` (plain least squares), or a robust one
        (``"soft_l1"``, ``"huber"``, ``"cauchy"``, ``"arctan"``).
    f_scale : float
        Residual size (in weights) where a robust loss starts to discount [-].
    starts : int
        Number of starts: the given one plus ``starts - 1`` spread over the bounds
        (Latin hypercube in the fitted coordinates).
    seed : int
        Seed of the extra starts.
    initial : {"steady", "data", "config"}
        Where every simulation starts (:mod:`hydroact.fit.initial`): at rest at the
        measured first position (``"steady"``, the default: right for responses
        recorded from rest, and free of the sensors' noise and offsets), from the
        state measured in the first samples (``"data"``: for data that do not start
        at rest), or as the configuration says (``"config"``).
    initial_samples : int
        First samples that give the measured start (position, and with ``"data"``
        velocity and pressures).
    interpolation : {"hold", "linear"}
        Between the samples of a measured position command.
    jacobian : {"serial", "batch"}
        Finite-difference runs in sequence or in parallel (``simulate_batch``).
    fd_step : float
        Forward-difference step in the fitted coordinates (relative, or in the log).
    solver : Rodas4
        Integrator options (tighter than the default so differences are clean).
    max_evaluations : int
        Residual evaluations per start.
    progress : callable, optional
        ``progress(evaluations, cost)`` after each evaluation.
    """

    weighting: str = "noise"
    loss: str = "linear"
    f_scale: float = 1.0
    starts: int = 1
    seed: int = 0
    initial: str = "steady"
    initial_samples: int = 5
    interpolation: str = "hold"
    jacobian: str = "serial"
    fd_step: float = 1e-4
    solver: Rodas4 = field(default_factory=lambda: Rodas4(rtol=1e-7))
    max_evaluations: int = 200
    progress: Callable[[int, float], None] | None = None

    def __post_init__(self) -> None:
        if self.loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
            raise FitError(f"loss must be linear, soft_l1, huber, cauchy or arctan, got {self.loss!r}")
        for name in ("starts", "max_evaluations", "initial_samples", "f_scale", "fd_step"):
            if not getattr(self, name) > 0:
                raise FitError(f"{name} must be positive, got {getattr(self, name)!r}")
        for name, most in (("starts", MAX_STARTS), ("max_evaluations", MAX_EVALUATIONS)):
            if getattr(self, name) > most:
                raise FitError(f"{name}: at most {most} (each one costs simulations), got {getattr(self, name)!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**63:
            raise FitError(f"seed must be an integer from 0 to 2^63 - 1, got {self.seed!r}")
        if self.initial not in INITIAL_MODES:
            raise FitError(f"initial must be one of {', '.join(INITIAL_MODES)}, got {self.initial!r}")


@dataclass(frozen=True)
class ParameterEstimate:
    """One estimated parameter (SI units); ``None`` statistics when it is not identifiable."""

    name: str
    key: str
    set: str | None
    value: float
    start: float
    lower_bound: float
    upper_bound: float
    stderr: float | None
    ci_low: float | None
    ci_high: float | None
    log: bool
    at_bound: str | None


@dataclass
class FitResult:
    """Everything a fit found: estimates, their uncertainty, quality, warnings, simulations."""

    parameters: list[ParameterEstimate]
    correlation: np.ndarray
    quality: list[ChannelQuality]
    consistency: list[Consistency]
    warnings: list[str]
    cost: float
    residual_variance: float
    degrees_of_freedom: int
    evaluations: int
    message: str
    start_costs: list[float]
    actuators: list[Actuator]
    lags: list[dict[str, float]]
    results: list[Result]
    sets: list[PreparedSet]
    singular_values: np.ndarray
    wall_time: float = math.nan
    intervals_in_doubt: bool = False
    #: With ``initial="data"``: the fitted corrections to each set's measured start
    #: (``start.x@SET`` ... [SI], offsets from the line through the first samples;
    #: the fitted start itself is in ``actuators[i].initial``).
    start: list[ParameterEstimate] = field(default_factory=list)

    @property
    def values(self) -> dict[str, float]:
        """Estimates by name [SI]."""
        return {p.name: p.value for p in self.parameters}

    def parameter(self, name: str) -> ParameterEstimate:
        """The estimate called ``name`` (``key`` or ``key@set``).

        Parameters
        ----------
        name : str
            Name of the estimate.
        """
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"no estimate {name!r}; have {', '.join(p.name for p in self.parameters)}")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (SI units)."""
        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else float(v)

        return {
            "parameters": [{k: (num(v) if isinstance(v, float) else v) for k, v in p.__dict__.items()}
                           for p in self.parameters],
            "correlation": {"names": [p.name for p in self.parameters],
                            "matrix": [[num(v) for v in row] for row in self.correlation]},
            "quality": [{k: (num(v) if isinstance(v, float) else v) for k, v in q.__dict__.items()}
                        for q in self.quality],
            "consistency": [c.__dict__ | {"z": num(c.z)} for c in self.consistency],
            "warnings": list(self.warnings),
            "cost": self.cost, "residual_variance": self.residual_variance,
            "degrees_of_freedom": self.degrees_of_freedom, "evaluations": self.evaluations,
            "message": self.message, "start_costs": self.start_costs,
            "singular_values": [float(s) for s in self.singular_values], "wall_time": num(self.wall_time),
            "intervals_in_doubt": self.intervals_in_doubt,
            "start": [{k: (num(v) if isinstance(v, float) else v) for k, v in p.__dict__.items()}
                      for p in self.start],
        }


def _starts(problem: Problem, options: FitOptions) -> list[np.ndarray]:
    z0 = problem.start()
    if options.starts == 1:
        return [z0]
    lo, hi = problem.bounds()
    sample = stats.qmc.LatinHypercube(d=problem.n, seed=options.seed).random(options.starts - 1)
    starts = [lo + (hi - lo) * row for row in sample]
    for i in range(problem.n):
        if problem.is_start(i):  # a measured start is not spread over its bounds
            for z in starts:
                z[i] = z0[i]
    return [z0] + starts


def _check_effect(problem: Problem, jac: np.ndarray) -> None:
    for i, name in enumerate(problem.names):
        if problem.is_start(i):
            continue
        col = jac[:, i]
        if not np.any(col != 0.0) or np.linalg.norm(col) <= 1e-9 * max(1.0, float(np.linalg.norm(jac))):
            fp, owner = problem.coords[i]
            where = "" if owner is None else f" on data set {problem.sets[owner].label!r}"
            raise FitError(f"--free {fp.key}: has no effect on the fitted channels{where} "
                           "(check the configuration: an absent accumulator, a disabled term, ...)")


def _combination(v: np.ndarray, names: list[str], log: list[bool]) -> str:
    idx = [i for i in np.argsort(-np.abs(v)) if abs(v[i]) >= 0.1 * np.max(np.abs(v))]
    vmax = abs(v[idx[0]])
    terms = []
    for i in idx:
        c = v[i] / vmax * np.sign(v[idx[0]])
        var = f"ln({names[i]})" if log[i] else f"{names[i]}/start"
        terms.append(f"{'+' if c >= 0 else '-'}{abs(c):.2f} {var}")
    text = " ".join(terms)
    if len(idx) == 2 and all(log[i] for i in idx):
        ca = v[idx[0]] * v[idx[1]]
        if abs(abs(v[idx[0]]) - abs(v[idx[1]])) < 0.1 * vmax:
            text += (" (the data fix only their " + ("ratio" if ca > 0 else "product") + ")")
    return text


def _identifiability(jac: np.ndarray, names: list[str], log: list[bool]) -> tuple[np.ndarray, list[str], set[int]]:
    norms = np.linalg.norm(jac, axis=0)
    jn = jac / np.where(norms > 0, norms, 1.0)
    _, s, vt = np.linalg.svd(jn, full_matrices=False)
    warnings: list[str] = []
    unidentified: set[int] = set()
    for k in range(s.size):
        if s[k] >= POORLY_IDENTIFIED * s[0]:
            continue
        combo = _combination(vt[k], names, log)
        if s[k] < UNIDENTIFIABLE * s[0]:
            warnings.append(f"not identifiable: {combo} is not determined by the data "
                            f"(singular value {s[k] / s[0]:.1e} of the normalised Jacobian)")
            unidentified |= {i for i in range(len(names)) if abs(vt[k, i]) >= 0.1 * np.max(np.abs(vt[k]))}
        else:
            warnings.append(f"poorly identifiable: {combo} is only weakly determined "
                            f"(singular value {s[k] / s[0]:.1e} of the normalised Jacobian)")
    return s / s[0], warnings, unidentified


def _covariance(jac: np.ndarray, s2: float, drop: set[int]) -> np.ndarray:
    """``s^2 (J^T J)^-1`` in internal coordinates; rows of unidentified coordinates are NaN."""
    n = jac.shape[1]
    keep = [i for i in range(n) if i not in drop]
    cov = np.full((n, n), np.nan)
    if keep:
        jk = jac[:, keep]
        _, sv, vt = np.linalg.svd(jk, full_matrices=False)
        inv = (vt.T / sv**2) @ vt
        cov[np.ix_(keep, keep)] = s2 * inv
    return cov


def fit(sets: list[FitSet], free: list[FreeParameter], options: FitOptions | None = None) -> FitResult:
    """Estimate the free parameters from one or more measured responses.

    Parameters
    ----------
    sets : list of FitSet
        The measured responses with their configurations.
    free : list of FreeParameter
        Parameters to estimate (dotted keys, bounds, start, shared or per set).
    options : FitOptions, optional
        Weighting, loss, starts, initial state, Jacobian mode, solver.

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        Bad setup (duplicate or ineffective keys), or the simulation fails at the start.
    DataError
        Data that do not fit their experiment (too short, missing channels).
    """
    import time

    options = FitOptions() if options is None else options
    if not sets:
        raise FitError("no data set to fit")
    if not free:
        raise FitError("no free parameter (give at least one --free KEY=LOWER:START:UPPER)")
    keys = [fp.key for fp in free]
    sets_by: dict[str, str] = {}
    for k in keys:
        if keys.count(k) > 1:
            raise FitError(f"--free {k}: given twice")
        section = k.partition(".")[0]
        if section not in ("lag", "start") and not any(applies(k, fs.actuator) for fs in sets):
            if section == "accumulators":
                raise FitError(f"--free {k}: has no effect on the fitted channels: accumulator_1 and accumulator_2 "
                               "are absent (rigid walls) in every data set's configuration")
            raise FitError(f"--free {k}: {section} is absent from every data set's configuration; add it first "
                           f"(a [{section}] table or --set {section}.present=true)")
        name = k.partition(".")[2]  # accumulators.FIELD frees both accumulators' field (as in sweeps)
        for target in ([f"accumulator_1.{name}", f"accumulator_2.{name}"] if k.startswith("accumulators.") else [k]):
            if target in sets_by:
                raise FitError(f"--free {k}: frees {target}, which --free {sets_by[target]} frees already; "
                               "free each parameter once")
            sets_by[target] = k
    t_start = time.perf_counter()
    lag_keys = tuple(fp.key[4:] for fp in free if fp.key.startswith("lag."))
    prepared = [prepare(fs, options.weighting, options.initial, options.interpolation, lag_keys,
                        initial_samples=options.initial_samples) for fs in sets]
    labels = [p.label for p in prepared]
    for lab in labels:
        if labels.count(lab) > 1:
            raise FitError(f"data set name {lab!r} used twice; name the sets apart")
    # a start measured in a few noisy samples is corrected with the parameters, not trusted
    starts = [(fp, s) for s, ps in enumerate(prepared) if ps.start is not None for fp in start_coordinates(ps.start)]
    problem = Problem(prepared, free, options.solver, options.jacobian, options.fd_step, options.progress, starts)
    z0 = problem.start()
    if not np.all(np.isfinite(problem.residuals(z0))):
        raise FitError(f"the simulation fails at the start values: {problem.failures[-1]}")
    _check_effect(problem, problem.jacobian(z0))
    lo, hi = problem.bounds()
    best = None
    start_costs: list[float] = []
    for zs in _starts(problem, options):
        if not np.all(np.isfinite(problem.residuals(zs))):
            start_costs.append(math.nan)
            continue
        sol = optimize.least_squares(problem.residuals, zs, jac=problem.jacobian, bounds=(lo, hi), method="trf",
                                     loss=options.loss, f_scale=options.f_scale, x_scale=1.0,
                                     max_nfev=options.max_evaluations)
        start_costs.append(float(sol.cost))
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    _check_converged(problem, best, len(start_costs))
    return _summarise(problem, best, start_costs, options, time.perf_counter() - t_start)


def _check_converged(problem: Problem, sol: Any, n_starts: int) -> None:
    """Refuse a best start that stopped before converging: its point is no estimate."""
    if sol.status > 0 and math.isfinite(sol.cost):
        return
    where = "" if n_starts == 1 else f" (the best of {n_starts} starts)"
    last = f"; last failure: {problem.failures[-1]}" if problem.failures else ""
    raise FitError(f"the fit did not converge{where}: {sol.message} (cost {sol.cost:.6g} after {sol.nfev} "
                   f"evaluation(s)); no estimate is given: allow more evaluations (--max-evaluations), narrow the "
                   f"bounds or check the data{last}")


def _summarise(problem: Problem, sol: Any, start_costs: list[float], options: FitOptions,
               wall: float) -> FitResult:
    z = sol.x
    r = problem.residuals(z)
    jac = problem.jacobian(z)
    n_obs, n_par = jac.shape
    dof = max(n_obs - n_par, 1)
    s2 = float(r @ r) / dof
    log = [fp.log for fp, _ in problem.coords]
    sv, warnings, unidentified = _identifiability(jac, problem.names, log)
    lo, hi = problem.bounds()
    rng = hi - lo
    # pinned: within 1e-6 of the range, or held there by the solver (TRF stays strictly inside the box)
    active = np.asarray(getattr(sol, "active_mask", np.zeros(n_par)), dtype=int)
    bound_of = {}
    for i in range(n_par):
        if z[i] - lo[i] <= 1e-6 * rng[i] or active[i] < 0:
            bound_of[i] = "lower"
        elif hi[i] - z[i] <= 1e-6 * rng[i] or active[i] > 0:
            bound_of[i] = "upper"
    cov = _covariance(jac if options.loss == "linear" else sol.jac, s2, unidentified | set(bound_of))
    t_crit = float(stats.t.ppf(0.975, dof))
    values = problem.values(z)
    params: list[ParameterEstimate] = []
    unbounded: set[int] = set()
    for i, (fp, owner) in enumerate(problem.coords):
        var = cov[i, i]
        se = ci_lo = ci_hi = None
        half = t_crit * math.sqrt(max(var, 0.0)) if math.isfinite(var) else 0.0
        if half > (MAX_LOG_HALF_WIDTH if fp.log else MAX_LINEAR_HALF_WIDTH * (hi[i] - lo[i])):
            span = f"a factor of e^{half:.3g}" if fp.log else f"{half / (hi[i] - lo[i]):.3g} times the bounds' range"
            warnings.append(f"not identifiable: {problem.names[i]} is not determined by the data (its 95 % interval "
                            f"would span {span} either way)")
            unbounded.add(i)
            var = math.nan
        if math.isfinite(var):
            sez = math.sqrt(max(var, 0.0))
            ci_lo, ci_hi = fp.from_internal(z[i] - t_crit * sez), fp.from_internal(z[i] + t_crit * sez)
            se = sez * (values[i] if fp.log else fp.scale)
        params.append(ParameterEstimate(
            name=problem.names[i], key=fp.key, set=None if owner is None else problem.sets[owner].label,
            value=float(values[i]), start=fp.start, lower_bound=fp.lower, upper_bound=fp.upper, stderr=se,
            ci_low=ci_lo, ci_high=ci_hi, log=fp.log, at_bound=bound_of.get(i)))
        if i in bound_of and problem.is_start(i):
            warnings.append(f"{problem.names[i]}: the fitted start lies {START_RANGE:g} standard errors from the "
                            "line through the first samples, the most allowed: the data do not start as the line "
                            "says (use fewer --initial-samples) or the model misses the start")
        elif i in bound_of:
            warnings.append(f"{problem.names[i]}: at its {bound_of[i]} bound ({values[i]:.6g}); the data pull it "
                            "further: widen the bounds or check the model (no interval is given)")
        elif ci_lo is not None and not problem.is_start(i) and (
                z[i] - t_crit * sez < lo[i] or z[i] + t_crit * sez > hi[i]):
            side = "lower" if z[i] - t_crit * sez < lo[i] else "upper"
            warnings.append(f"{problem.names[i]}: its 95 % interval reaches past the {side} bound; the bound, "
                            "not only the data, limits the estimate: widen the bounds to trust the interval")
    phys = [i for i in range(n_par) if not problem.is_start(i)]
    if phys and unbounded.issuperset(phys):
        spacing = ", ".join(f"{ps.label}: {ps.data.sample_time:.4g} s" for ps in problem.sets if ps.data is not None)
        raise FitError(f"the data determine none of the free parameters ({', '.join(problem.names[i] for i in phys)}): "
                       "every 95 % interval is unbounded, the measured response does not depend on them; are the "
                       f"data sampled fast enough to see the response (sample spacing {spacing or 'unknown'})?")
    start_params = [params[i] for i in range(n_par) if problem.is_start(i)]
    params = [params[i] for i in phys]
    cov = cov[np.ix_(phys, phys)]
    sd = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    for a, b, r in correlated_pairs([p.name for p in params], corr):
        warnings.append(f"strongly correlated: {a} and {b} (r = {r:+.3f}, |r| > {STRONG_CORRELATION:g}): the data "
                        "fix mainly a combination of the two; either one known from elsewhere would narrow the "
                        "other's interval")
    results = problem.results_at(z)
    quality = []
    for s, (ps, res) in enumerate(zip(problem.sets, results)):
        sim = ps.simulated(res, problem.lags(z, s))
        quality += [channel_quality(ps.label, c, ps.measured[c], sim[c], ps.sigma[c]) for c in ps.channels]
    if options.initial == "steady":  # the rest start is an assumption: check it against the first samples
        for s, (ps, res) in enumerate(zip(problem.sets, results)):
            if ps.data is not None:
                at_rest = {c: float(v[0]) for c, v in ps.simulated(res, problem.lags(z, s)).items()}
                warnings += start_warnings(ps.label, ps.data, options.initial_samples, at_rest)
    for q in quality:
        if q.autocorrelation > 0.5:
            warnings.append(f"{q.set}: the residuals of {q.channel} are correlated (lag-1 autocorrelation "
                            f"{q.autocorrelation:.2f}): the model misses a systematic effect there (sensor dynamics, "
                            "an unmodelled element); the intervals assume independent errors and may be too narrow")
    if options.weighting == "noise" and s2 > 4.0:
        warnings.append(f"the residuals are {math.sqrt(s2):.1f} times the noise level: the model misses part of "
                        "the response (or the noise is underestimated); the intervals include this factor")
    # the intervals assume the model right and the errors independent: say when the residuals deny it
    in_doubt = any(q.autocorrelation > 0.5 for q in quality) or (options.weighting == "noise" and s2 > 4.0)
    good = [c for c in start_costs if math.isfinite(c)]
    if len(good) > 1 and max(good) > 1.01 * min(good) + 1e-12:
        n_best = sum(1 for c in good if c <= 1.01 * min(good) + 1e-12)
        warnings.append(f"multi-start: {n_best} of {len(good)} starts reached the best cost; the others stopped "
                        "in other minima")
    consistency = consistency_rows([problem.names[i] for i in phys], [problem.coords[i][0].key for i in phys],
                                   [problem.coords[i][1] for i in phys], [ps.label for ps in problem.sets],
                                   values[phys], z[phys], cov, t_crit)
    acts = [problem.actuator(z, s) for s in range(len(problem.sets))]
    lags = [problem.lags(z, s) for s in range(len(problem.sets))]
    return FitResult(parameters=params, correlation=corr, quality=quality, consistency=consistency,
                     warnings=warnings, cost=float(sol.cost), residual_variance=s2, degrees_of_freedom=dof,
                     evaluations=problem.evaluations, message=str(sol.message), start_costs=start_costs,
                     actuators=acts, lags=lags, results=results, sets=problem.sets, singular_values=sv,
                     wall_time=wall, intervals_in_doubt=in_doubt, start=start_params)


@dataclass(frozen=True)
class Validation:
    """The fitted model run against held-out data: quality per channel and the simulations."""

    quality: list[ChannelQuality]
    results: list[Result]
    sets: list[PreparedSet]
    lags: list[dict[str, float]]


def validate(result: FitResult, sets: list[FitSet], like: int | None = None,
             options: FitOptions | None = None) -> Validation:
    """Run the fitted parameters against data sets that were not fitted.

    Parameters
    ----------
    result : FitResult
        A fit.
    sets : list of FitSet
        Held-out data with their configurations.
    like : int, optional
        Index of the fitted set whose per-set values to use; required when the fit
        has per-set parameters.
    options : FitOptions, optional
        Initial state, interpolation, weighting and solver (as in the fit).

    Returns
    -------
    Validation
    """
    from ..simulate import simulate
    from .params import applies, set_values

    options = FitOptions() if options is None else options
    per_set = [p for p in result.parameters if p.set is not None]
    if per_set and like is None:
        raise FitError("the fit has per-set parameters; say which fitted set the held-out data are like")
    like_label = None if like is None else result.sets[like].label
    chosen = [p for p in result.parameters if p.set is None or p.set == like_label]
    for key in {p.key for p in per_set} - {p.key for p in chosen}:
        needs = [fs.label for fs in sets if applies(key, fs.actuator)]
        if needs:
            raise FitError(f"{key} has no fitted value for {like_label!r} (it does not apply there), but the "
                           f"held-out {needs[0]!r} needs one; validate like another fitted set")
    values = {p.key: p.value for p in chosen if not p.key.startswith("lag.")}
    fitted_lags = {p.key[4:]: p.value for p in chosen if p.key.startswith("lag.")}
    quality: list[ChannelQuality] = []
    results: list[Result] = []
    prepared = [prepare(fs, options.weighting, options.initial, options.interpolation, tuple(fitted_lags),
                        initial_samples=options.initial_samples) for fs in sets]
    lags = [ps.lags | fitted_lags for ps in prepared]
    for ps, lag in zip(prepared, lags):
        try:
            res = simulate(ps.configured(set_values(ps.actuator, values), lag), ps.experiment, options.solver,
                           metric_grid=False)
        except RunError as exc:
            raise FitError(f"validation on {ps.label}: {exc}") from None
        sim = ps.simulated(res, lag)
        quality += [channel_quality(ps.label, c, ps.measured[c], sim[c], ps.sigma[c]) for c in ps.channels]
        results.append(res)
    return Validation(quality=quality, results=results, sets=prepared, lags=lags)
