"""The entry points: :func:`simulate` one actuator, :func:`simulate_batch` many.

Solvers are small strategy objects: :class:`Rodas4` (the compiled default),
:class:`Tsit5Rodas4` (the same integrator, explicit where the problem is not stiff),
:class:`Ros34PW2` (opt-in: a Rosenbrock-W method that reuses its Jacobian over steps),
:class:`Rodas5P` (opt-in: an order-5 Rosenbrock method for tight tolerances) and
:class:`ScipyReference` (SciPy's ``solve_ivp`` over the same compiled equations,
kept as an independent check of the integrator).
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass, fields, replace

import numpy as np

from . import aot
from .actuator import Actuator
from .errors import ParameterError
from .experiments import Experiment
from .model import layout as L
from .model.assembly import Assembled, assemble
from .result import Result, SimulationError, SolverStats
from .solver import tolerances

#: Largest step budget of a run (the command line's limit too): the compiled integrator counts in int64.
MAX_STEPS_LIMIT = 10**12

# the compiled entry points: the ahead-of-time core's when one matches the sources, else numba's (hydroact.aot)
rodas = aot.lazy("solver.rodas")
rodas5 = aot.lazy("solver.rodas5")
rosw = aot.lazy("solver.rosw")
_rhs = aot.lazy("model.rhs")

__all__ = [
    "STUDY_RTOL",
    "BatchResult",
    "Convergence",
    "Rodas4",
    "Rodas5P",
    "Ros34PW2",
    "ScipyReference",
    "Tsit5Rodas4",
    "check_convergence",
    "metric_changes",
    "simulate",
    "simulate_batch",
]


def _check_options(opt: object, ints: tuple[str, ...], positive: tuple[str, ...], infinite: tuple[str, ...]) -> None:
    """Every numeric option a real number (numpy scalars accepted), finite unless in ``infinite``; ``ints`` whole."""
    name = type(opt).__name__
    for f in fields(opt):  # type: ignore[arg-type]
        if str(f.type) not in ("float", "int"):
            continue
        v = getattr(opt, f.name)
        key = f"{name}.{f.name}"
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise ParameterError(key, f"must be a number, got {type(v).__name__}")
        if f.name in ints:
            if not (isinstance(v, numbers.Integral) or float(v).is_integer()):
                raise ParameterError(key, f"must be a whole number, got {v!r}")
            object.__setattr__(opt, f.name, int(v))
        else:
            object.__setattr__(opt, f.name, float(v))
            if math.isnan(v) or (math.isinf(v) and f.name not in infinite):
                raise ParameterError(key, f"must be finite, got {v!r}")
        if f.name in positive and not getattr(opt, f.name) > 0:
            raise ParameterError(key, f"must be > 0, got {v!r}")


@dataclass(frozen=True)
class Rodas4:
    """Compiled Rodas4 integrator options.

    Parameters
    ----------
    rtol : float
        Relative tolerance.
    atol_factor : float
        Absolute tolerance of each state is ``atol_factor * rtol`` times its typical
        magnitude (1 cm for the position, 1 MPa for pressures, the deflection range
        of an accumulator, the maximum opening of a valve: see
        :func:`hydroact.model.assembly.state_scales`). With the default 1 and rtol 1e-6,
        on the default actuator across accumulator stiffnesses 1e4-1e8 N/m, the metrics
        (:func:`metric_changes` against an rtol 1e-10 solution) agree to better than
        7e-7 relative on the step, 1.1e-6 for the disturbance's force, travel and peak
        metrics, and 1.3e-5 for its energies (relative to the run's largest energy).
    max_steps : int
        Step budget per simulation.
    first_step : float
        Initial step [s].
    max_step : float
        Largest step [s].
    """

    rtol: float = tolerances.SIMULATION_RTOL
    atol_factor: float = 1.0
    max_steps: int = 200_000
    first_step: float = 1e-6
    max_step: float = math.inf

    def __post_init__(self) -> None:
        # every solver option class shares these checks; its errors name the class itself
        name = type(self).__name__
        _check_options(self, ints=tuple(f.name for f in fields(self) if str(f.type) == "int"),
                       positive=("atol_factor", "first_step", "max_step"), infinite=("max_step",))
        if not (0.0 < self.rtol < 1.0):
            raise ParameterError(f"{name}.rtol", f"must lie in (0, 1), got {self.rtol}")
        if not 1 <= self.max_steps <= MAX_STEPS_LIMIT:  # the compiled integrator counts in int64
            raise ParameterError(f"{name}.max_steps", f"must lie in 1 .. 10^12, got {self.max_steps}")

    @property
    def method(self) -> int:
        """Code of the compiled method (:data:`hydroact.solver.rodas.RODAS4`)."""
        return rodas.RODAS4


@dataclass(frozen=True)
class Tsit5Rodas4(Rodas4):
    """Compiled Tsitouras 5(4) where the problem is not stiff, Rodas4 where it is.

    The integrator switches by itself, with hysteresis: to Rodas4 when the explicit
    steps are held back by stability (``h`` times the spectral radius of the Jacobian,
    estimated from the stages, near Tsit5's stability limit) or are shorter than
    Rodas4's were; back to Tsit5 when Rodas4's steps would be stable for it too (the
    spectral radius from a power iteration on Rodas4's Jacobian). Explicit phases run
    at a tenth of the tolerances, so that a tolerance means about the same accuracy as
    with :class:`Rodas4`; the physical-domain checks and the control of the outputs
    between steps apply to both methods.

    Measured (bench/work_precision.py): faster than :class:`Rodas4` at tight
    tolerances on long runs (rtol 1e-6 and below), slower at loose ones, where Rodas4's
    steps are already beyond Tsit5's stability limit; hence not the default.

    Parameters
    ----------
    rtol : float
        Relative tolerance.
    atol_factor : float
        As for :class:`Rodas4`.
    max_steps : int
        Step budget per simulation (both methods' steps count).
    first_step : float
        Initial step [s].
    max_step : float
        Largest step [s].
    """

    @property
    def method(self) -> int:
        """Code of the compiled method (:data:`hydroact.solver.rodas.AUTO`)."""
        return rodas.AUTO


@dataclass(frozen=True)
class Ros34PW2(Rodas4):
    """Compiled ROS34PW2 (Rang & Angermann 2005), a Rosenbrock-W method of order 3, opt-in.

    Its order does not need the exact Jacobian, so it keeps one Jacobian for up to
    ``jacobian_reuse`` accepted steps (a fresh one at each segment start and after any
    rejected step) and the inverted iteration matrix while the step size does not
    change (a growth of less than 20 % is not taken). Error control, the control of the
    outputs between steps and the physical-domain checks are those of :class:`Rodas4`.
    :func:`simulate_batch` does not run it.

    Measured (bench/work_precision.py, the 3 s cavitating servo and the 5 Hz square wave):
    the reuse makes a step 14-25 % cheaper than with a fresh Jacobian and about 40 % cheaper
    than a Rodas4 step, but at order 3 it needs 3.5-4.3x Rodas4's steps for the same error
    (about 5e-6 mm). It is faster than :class:`Rodas4` only at errors of 0.1 mm and more (0.66-0.97x
    its time) and 1.05-3x slower from 0.01 mm down; hence opt-in.

    Parameters
    ----------
    rtol : float
        Relative tolerance.
    atol_factor : float
        As for :class:`Rodas4`.
    max_steps : int
        Step budget per simulation.
    first_step : float
        Initial step [s].
    max_step : float
        Largest step [s].
    jacobian_reuse : int
        Most accepted steps on one Jacobian, 1 .. 8 (1: a fresh one every step). A chamber
        near its cavitation floor gets a fresh Jacobian every step.
    """

    jacobian_reuse: int = rosw.DEFAULT_REUSE

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 1 <= self.jacobian_reuse <= rosw.MAX_REUSE:
            raise ParameterError("Ros34PW2.jacobian_reuse", f"must lie in 1 .. {rosw.MAX_REUSE} (longer reuse was "
                                 f"measured outside the tolerance-implied error), got {self.jacobian_reuse}")


@dataclass(frozen=True)
class Rodas5P(Rodas4):
    """Compiled Rodas5P (Steinebach 2023), a Rosenbrock method of order 5, opt-in.

    Eight stages (two more than :class:`Rodas4`), an embedded order-4 error estimate,
    L-stable and stiffly accurate, with a continuous extension of order 4 for the outputs
    between steps; a fresh Jacobian every step. Error control, the control of the outputs
    between steps, the step control and the physical-domain checks are those of
    :class:`Rodas4`.

    Measured (bench/work_precision.py, CPU-time medians side by side with :class:`Rodas4`, two
    runs): at the same rtol 1e-6 .. 1e-8 it takes 0.64-0.95x Rodas4's time on all four workloads
    (about half the steps); at 1e-3 .. 1e-5 0.6-1.25x (slower on the cavitating servo). At equal
    position error it is faster than Rodas4 from 1e-4 mm down on the step, the servo and the
    5 Hz square wave (0.48-0.93x; the fastest solver on the square wave there), but 0.9-1.9x
    its time at 0.01-1 mm on the long runs; its position error per tolerance is up to 4.5x
    Rodas4's on the long runs (still within 10x the tolerance-implied error). Hence opt-in, for
    tight tolerances.

    Parameters
    ----------
    rtol : float
        Relative tolerance.
    atol_factor : float
        As for :class:`Rodas4`.
    max_steps : int
        Step budget per simulation.
    first_step : float
        Initial step [s].
    max_step : float
        Largest step [s].
    """


@dataclass(frozen=True)
class ScipyReference:
    """SciPy ``solve_ivp`` on the same compiled equations (a reference backend).

    Parameters
    ----------
    method : str
        ``"Radau"``, ``"BDF"`` or ``"LSODA"``.
    rtol : float
        Relative tolerance.
    atol_factor : float
        As for :class:`Rodas4`.
    """

    method: str = "Radau"
    rtol: float = 1e-6
    atol_factor: float = 1.0

    def __post_init__(self) -> None:
        _check_options(self, ints=(), positive=("rtol", "atol_factor"), infinite=())
        if self.method not in ("Radau", "BDF", "LSODA"):
            raise ValueError(f"method must be Radau, BDF or LSODA, got {self.method!r}")


_DEFAULT_SOLVER = Rodas4()

# the default of sweeps and design studies (its evidence: hydroact.solver.tolerances)
STUDY_RTOL = tolerances.STUDY_RTOL


def _segment_mid(times: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    seg = np.clip(np.searchsorted(bounds, times, side="right") - 1, 0, bounds.size - 2)
    return 0.5 * (bounds[seg] + bounds[seg + 1])


def outputs_of(asm: Assembled, states: np.ndarray, times: np.ndarray | None = None) -> np.ndarray:
    """Outputs at every output time (``times``, default the output grid) from the states there."""
    out = np.empty((states.shape[0], asm.layout.n_outputs))
    times = asm.times[: states.shape[0]] if times is None else times
    _rhs.evaluate_outputs(times, np.ascontiguousarray(states), asm.params, asm.table, _segment_mid(times, asm.bounds),
                          out)
    return out


def light_outputs_of(asm: Assembled, states: np.ndarray, times: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The cheap outputs (commands, actuator force) used by the metrics."""
    times = asm.times[: states.shape[0]] if times is None else times
    out = np.empty((states.shape[0], 4))
    _rhs.evaluate_light(times, np.ascontiguousarray(states), asm.params, asm.table, _segment_mid(times, asm.bounds),
                        out)
    return {"x_command": out[:, 0], "force_command": out[:, 1], "force_actuator": out[:, 2], "force_load": out[:, 3]}


@dataclass(frozen=True)
class _Grids:
    """The times a run is integrated to: the user's output grid joined with the metric grid."""

    times: np.ndarray  # every output time, increasing
    user: np.ndarray  # rows of ``times`` on the output grid
    metric: np.ndarray  # rows of ``times`` on the metric grid
    metric_times: np.ndarray

    @classmethod
    def of(cls, asm: Assembled, exp: Experiment, metric_grid: bool = True) -> "_Grids":
        """The grids of a run; without ``metric_grid`` the output grid alone (the metrics then read it)."""
        from .metrics import metric_times

        if not metric_grid:
            return cls(asm.times, np.arange(asm.times.size), np.zeros(0, dtype=np.int64), np.zeros(0))
        tm = metric_times(exp)
        times = np.union1d(asm.times, tm)
        return cls(times, np.searchsorted(times, asm.times), np.searchsorted(times, tm), tm)


def _result(asm: Assembled, states: np.ndarray, stats: SolverStats, act: Actuator, exp: Experiment,
            grids: _Grids, atol: np.ndarray) -> Result:
    """The run's Result on the output grid, carrying the run on its metric grid (``states`` on ``grids.times``)."""
    ys, ym = states[grids.user], states[grids.metric]
    tm = grids.metric_times
    metric = None if tm.size == 0 else Result(
        t=tm, states=ym, outputs=lambda: outputs_of(asm, ym, tm), stats=stats, actuator=act, experiment=exp,
        light=lambda: light_outputs_of(asm, ym, tm), atol=atol)
    return Result(t=asm.times.copy(), states=ys, outputs=lambda: outputs_of(asm, ys), stats=stats,
                  actuator=act, experiment=exp, light=lambda: light_outputs_of(asm, ys), metric=metric, atol=atol)


def _named(y: np.ndarray, asm: Assembled | None = None) -> dict[str, float]:
    names = L.STATE_NAMES if asm is None else asm.layout.state_names
    return {n: float(v) for n, v in zip(names, y)}


def _solver_stats(st: np.ndarray, wall: float) -> SolverStats:
    """SolverStats of a successful compiled run from its counters."""
    return SolverStats(int(st[0]), int(st[1]), int(st[2]), int(st[3]), rodas.STATUS_TEXT[rodas.SUCCESS], wall,
                       int(st[5]), int(st[6]), int(st[7]))


def _run_rodas(asm: Assembled, opt: Rodas4, times: np.ndarray) -> tuple[np.ndarray, SolverStats]:
    # uninitialised: the run either writes every row or raises below
    y_out = np.empty((times.size, asm.y0.size))
    atol = opt.rtol * opt.atol_factor * asm.scale
    t0 = time.perf_counter()
    if isinstance(opt, Ros34PW2):
        status, t_last, y_last, st = rosw.integrate_w(
            asm.params, asm.table, asm.y0, times, asm.bounds, asm.implicit, asm.explicit, opt.rtol, atol,
            asm.scale, opt.first_step, opt.max_step, opt.max_steps, y_out, True, opt.jacobian_reuse,
        )
    elif isinstance(opt, Rodas5P):
        status, t_last, y_last, st = rodas5.integrate5(
            asm.params, asm.table, asm.y0, times, asm.bounds, asm.implicit, asm.explicit, opt.rtol, atol,
            asm.scale, opt.first_step, opt.max_step, opt.max_steps, y_out, True,
        )
    else:
        status, t_last, y_last, st = rodas.integrate(
            asm.params, asm.table, asm.y0, times, asm.bounds, asm.implicit, asm.explicit, opt.rtol, atol,
            asm.scale, opt.first_step, opt.max_step, opt.max_steps, y_out, True, opt.method,
        )
    wall = time.perf_counter() - t0
    if status != rodas.SUCCESS:
        raise SimulationError(rodas.STATUS_TEXT[status], float(t_last), _named(y_last, asm))
    if int(st[4]) != times.size:
        raise SimulationError(f"only {int(st[4])} of {times.size} output times were reached",
                              float(t_last), _named(y_last, asm))
    return y_out, _solver_stats(st, wall)


def _run_scipy(asm: Assembled, opt: ScipyReference, times: np.ndarray) -> tuple[np.ndarray, SolverStats]:
    from scipy.integrate import solve_ivp

    atol = opt.rtol * opt.atol_factor * asm.scale
    y = asm.y0.copy()
    pieces = []
    nfev = njev = 0
    t0 = time.perf_counter()
    for a, b in zip(asm.bounds[:-1], asm.bounds[1:]):
        mid = 0.5 * (a + b)
        dy = np.empty(asm.y0.size)

        def f(t: float, yy: np.ndarray, mid: float = mid, dy: np.ndarray = dy) -> np.ndarray:
            _rhs.rhs(t, yy, asm.params, asm.table, mid, dy)
            return dy.copy()

        sel = (times >= a) & ((times < b) | (b == asm.bounds[-1]))
        t_eval = times[sel]
        # the segment's end state seeds the next segment: ask for it in the same solve
        with_end = t_eval.size == 0 or t_eval[-1] != b
        if with_end:
            t_eval = np.append(t_eval, b)
        sol = solve_ivp(f, (a, b), y, method=opt.method, rtol=opt.rtol, atol=atol,
                        t_eval=t_eval, first_step=1e-6 if opt.method != "LSODA" else None)
        if sol.status != 0:
            raise SimulationError(sol.message, float(sol.t[-1]), _named(sol.y[:, -1]))
        y = sol.y[:, -1].copy()
        pieces.append(sol.y.T[:-1] if with_end else sol.y.T)
        nfev += sol.nfev
        njev += sol.njev
    wall = time.perf_counter() - t0
    y_out = np.vstack(pieces)
    return y_out, SolverStats(-1, -1, int(nfev), int(njev), f"scipy {opt.method}: reached the end time", wall)


def _check_experiment(experiment: object) -> None:
    """Refuse what is not a runnable experiment: another type, or the bare base class (it commands nothing)."""
    if not isinstance(experiment, Experiment):
        raise TypeError(f"experiment must be an Experiment, got {type(experiment).__name__}")
    if type(experiment) is Experiment:
        raise TypeError("experiment must be a Step, SquareWave, Disturbance or CommandSeries; the base class "
                        "Experiment commands nothing and has no metrics")


def simulate(actuator: Actuator, experiment: Experiment, solver: Rodas4 | ScipyReference | None = None, *,
             metric_grid: bool = True) -> Result:
    """Simulate ``actuator`` under ``experiment``, starting from its steady state.

    Parameters
    ----------
    actuator : Actuator
        What to simulate.
    experiment : Experiment
        A :class:`~hydroact.experiments.Step`, :class:`~hydroact.experiments.Disturbance`, ...
    solver : Rodas4 or ScipyReference, optional
        Integrator and tolerances; default ``Rodas4()``.
    metric_grid : bool
        Also sample the run on its metric grid (:func:`hydroact.metrics.metric_times`),
        where its metrics are then read (default). ``False`` saves that work for a caller
        that needs only the time series (a fit); the metrics then read the output grid.

    Returns
    -------
    Result
        States and outputs on the experiment's time grid, and the run on its metric grid.

    Raises
    ------
    SimulationError
        If the integrator fails; the time and state are in the message.
    """
    if not isinstance(actuator, Actuator):
        raise TypeError(f"actuator must be an Actuator, got {type(actuator).__name__}")
    _check_experiment(experiment)
    solver = _DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, (Rodas4, ScipyReference)):
        raise TypeError(f"solver must be Rodas4 or ScipyReference, got {type(solver).__name__}")
    asm = assemble(actuator, experiment)
    grids = _Grids.of(asm, experiment, bool(metric_grid))
    run = _run_rodas if isinstance(solver, Rodas4) else _run_scipy
    states, stats = run(asm, solver, grids.times)  # type: ignore[arg-type]
    return _result(asm, states, stats, actuator, experiment, grids, solver.rtol * solver.atol_factor * asm.scale)


@dataclass(frozen=True)
class BatchResult:
    """Results of :func:`simulate_batch`: one entry per actuator, failures kept.

    ``errors[i]`` is ``None`` for a run that succeeded and says why run ``i`` failed
    otherwise (time and state included). ``results[i]`` is its :class:`Result` (``None``
    for a failed run, and for every run with ``output="metrics"``). ``metrics`` (with
    ``output="metrics"`` or ``"both"``, else ``None``) holds :func:`hydroact.metrics.summary`
    of every run, one array entry per actuator (NaN for a failed run). ``wall_time`` is
    the time of the compiled parallel loop alone (the integration, and the metrics with
    them) [s].
    """

    results: list[Result | None]
    errors: list[str | None]
    wall_time: float
    metrics: dict[str, np.ndarray] | None = None


_OUTPUTS = ("results", "metrics", "both")


@dataclass
class _Prepared:
    """A batch assembled for the compiled loop (:func:`_prepare_batch`): Python work done, integration not."""

    actuators: list[Actuator]
    experiment: Experiment
    solver: Rodas4
    asms: list[Assembled | None]
    errors: list[str | None]
    ok: list[int]
    arrays: dict[str, np.ndarray]


def _padded(v: np.ndarray, n: int, fill: float) -> np.ndarray:
    """``v`` extended to length ``n`` with ``fill``."""
    if v.size == n:
        return v
    return np.concatenate([v, np.full(n - v.size, fill)])


def _prepare_batch(actuators: list[Actuator], experiment: Experiment, solver: Rodas4 | None) -> _Prepared:
    """Check the arguments, assemble every run (a failing one fails alone) and stack the solver inputs."""
    solver = Rodas4() if solver is None else solver
    if not isinstance(solver, Rodas4) or isinstance(solver, Ros34PW2):
        raise TypeError("simulate_batch runs the compiled Rodas4, Tsit5Rodas4 and Rodas5P solvers only")
    _check_experiment(experiment)  # as simulate(): a wrong type is the caller's error, not a point's
    if isinstance(actuators, Actuator) or not all(isinstance(a, Actuator) for a in actuators):
        raise TypeError("actuators must be a list of Actuator")
    asms: list[Assembled | None] = []
    errors: list[str | None] = []
    for act in actuators:
        try:
            asms.append(assemble(act, experiment))
            errors.append(None)
        except Exception as exc:  # a bad point must not stop the batch
            asms.append(None)
            errors.append(f"{type(exc).__name__}: {exc}")
    ok = [i for i, a in enumerate(asms) if a is not None]
    arrays: dict[str, np.ndarray] = {}
    if ok:
        good: list[Assembled] = [asms[i] for i in ok]  # type: ignore[misc]
        ref = good[0]
        for a in good[1:]:
            if not np.array_equal(a.table, ref.table):
                raise ValueError("simulate_batch: all actuators must share the command table "
                                 "(same initial position); run differing ones separately")
        m = len(ok)
        n_imp = np.array([a.implicit.size for a in good], dtype=np.int64)
        n_exl = np.array([a.explicit.size for a in good], dtype=np.int64)
        # runs whose parts differ (a line of more segments, a pump on one of them) have vectors of
        # different lengths: padded at the end, where a run's model never reads or integrates
        n = max(a.y0.size for a in good)
        imps = np.zeros((m, n), dtype=np.int64)
        exls = np.zeros((m, n), dtype=np.int64)
        for r, a in enumerate(good):
            imps[r, : n_imp[r]] = a.implicit
            exls[r, : n_exl[r]] = a.explicit
        scales = np.stack([_padded(a.scale, n, 1.0) for a in good])
        arrays = dict(ps=np.stack([_padded(a.params, max(b.params.size for b in good), 0.0) for a in good]),
                      y0s=np.stack([_padded(a.y0, n, 0.0) for a in good]), scales=scales,
                      atols=solver.rtol * solver.atol_factor * scales, imps=imps, n_imp=n_imp, exls=exls,
                      n_exl=n_exl)
    return _Prepared(list(actuators), experiment, solver, asms, errors, ok, arrays)


def _run_prepared(prep: _Prepared, seed: int = 0, output: str = "results", metric_grid: bool = True) -> BatchResult:
    """The compiled parallel loop over a prepared batch, then the results and metrics (see :func:`simulate_batch`)."""
    import numba

    from . import metrics_batch
    from .metrics import NOISE_FACTOR, hardware_energy_keys

    nb = len(prep.actuators)
    solver, experiment, errors = prep.solver, prep.experiment, list(prep.errors)
    results: list[Result | None] = [None] * nb
    if not prep.ok:
        empty = {k: np.full(nb, math.nan) for k in metrics_batch.metric_names(
            experiment, hardware_energy_keys(prep.actuators))}
        return BatchResult(results, errors, 0.0, None if output == "results" else empty)
    ok, arr = prep.ok, prep.arrays
    ref = prep.asms[ok[0]]
    assert ref is not None
    m = len(ok)
    grids = _Grids.of(ref, experiment, metric_grid)
    # Rodas5P's runs keep their results and take the metrics from them (the fused loop runs rodas.integrate)
    plan = None if output == "results" or isinstance(solver, Rodas5P) else metrics_batch.grid_plan(
        experiment, grids.metric_times)
    fused = plan is not None
    keep = output != "metrics" or not fused
    # kept runs integrate to the output and the metric grid, the others to the metric grid alone
    times = grids.times if keep else grids.metric_times
    rows = grids.metric if keep else np.arange(times.size)
    # uninitialised on purpose: every row of a successful run is written, and a failed
    # run's rows are never exposed (its result is None); filling 1000 x 1500 x 25 costs 0.4 s
    n = arr["y0s"].shape[1]
    y_outs = np.empty((m, times.size, n) if keep else (1, 1, n))
    statuses = np.zeros(m, dtype=np.int64)
    t_lasts = np.zeros(m)
    y_lasts = np.zeros((m, n))
    stats = np.zeros((m, rodas.N_STATS), dtype=np.int64)
    table = np.full((m, metrics_batch.N_COLUMNS), math.nan)
    order = np.random.default_rng(seed).permutation(m).astype(np.int64)
    common = (arr["ps"], ref.table, arr["y0s"], times, ref.bounds, arr["imps"], arr["n_imp"], arr["exls"],
              arr["n_exl"], solver.rtol, arr["atols"], arr["scales"], solver.first_step, solver.max_step,
              solver.max_steps, order)
    old_chunk = numba.get_parallel_chunksize()
    t_wall = time.perf_counter()
    if fused:
        # one run per chunk: run costs differ several-fold (stiff accumulators take more steps)
        numba.set_parallel_chunksize(1)
        spool = np.array([prep.actuators[i].controller.uses_spool for i in ok], dtype=np.bool_)
        metrics_batch.integrate_and_measure(*common, keep, y_outs, statuses, t_lasts, y_lasts, stats, solver.method,
                                            grids.metric_times, rows,
                                            metrics_batch.segment_midpoints(grids.metric_times, ref.bounds), spool,
                                            plan, NOISE_FACTOR * arr["atols"], table)
    else:
        numba.set_parallel_chunksize(max(1, m // (8 * numba.get_num_threads())))
        if isinstance(solver, Rodas5P):
            rodas5.integrate5_batch(*common, y_outs, statuses, t_lasts, y_lasts, stats)
        else:
            rodas.integrate_batch(*common, y_outs, statuses, t_lasts, y_lasts, stats, solver.method)
    t_wall = time.perf_counter() - t_wall
    numba.set_parallel_chunksize(old_chunk)
    for r, i in enumerate(ok):
        if statuses[r] != rodas.SUCCESS:
            asm_i = prep.asms[i]
            errors[i] = str(SimulationError(rodas.STATUS_TEXT[int(statuses[r])], float(t_lasts[r]),
                                            _named(y_lasts[r], asm_i)))
        elif keep:
            asm_i = prep.asms[i]
            k = asm_i.y0.size  # type: ignore[union-attr]
            results[i] = _result(asm_i, y_outs[r][:, :k], _solver_stats(stats[r], math.nan),  # type: ignore[arg-type]
                                 prep.actuators[i], experiment, grids, arr["atols"][r][:k])
    per_run: dict[str, np.ndarray] | None = None
    if output != "results":
        if fused:
            full = np.full((nb, metrics_batch.N_COLUMNS), math.nan)
            full[ok] = table
            per_run = metrics_batch.to_dict(full, experiment, hardware_energy_keys(prep.actuators))
        else:
            per_run = _python_metrics(results, errors, experiment)
        if output == "metrics":
            results = [None] * nb
    return BatchResult(results=results, errors=errors, wall_time=t_wall, metrics=per_run)


def _python_metrics(results: list[Result | None], errors: list[str | None],
                    experiment: Experiment) -> dict[str, np.ndarray]:
    """:func:`hydroact.metrics.summary` run by run (grids the compiled metrics do not cover); a run whose
    metrics raise fails with the reason."""
    from .metrics import hardware_energy_keys, summary
    from .metrics_batch import metric_names

    out: dict[str, np.ndarray] = {}
    for i, res in enumerate(results):
        if res is None:
            continue
        try:
            m = summary(res)
        except Exception as exc:
            errors[i] = f"metrics: {type(exc).__name__}: {exc}"
            results[i] = None
            continue
        for k, v in m.items():
            out.setdefault(k, np.full(len(results), math.nan))[i] = v
    acts = [r.actuator for r in results if r is not None]
    return out or {k: np.full(len(results), math.nan) for k in metric_names(experiment, hardware_energy_keys(acts))}


def simulate_batch(actuators: list[Actuator], experiment: Experiment, solver: Rodas4 | None = None,
                   seed: int = 0, output: str = "results", *, metric_grid: bool = True) -> BatchResult:
    """Simulate many actuators under one experiment, in parallel over all cores.

    Runs are shuffled before the parallel loop so that expensive ones (stiff
    accumulators) spread over the threads.

    Parameters
    ----------
    actuators : list of Actuator
        Parameter sets to run; they may differ in anything, including which states
        are active.
    experiment : Experiment
        Shared by all runs.
    solver : Rodas4, optional
        Tolerances.
    seed : int
        Seed of the shuffle.
    output : {"results", "metrics", "both"}
        What to return: a :class:`Result` per run (default); only the metrics of every
        run (:func:`hydroact.metrics.summary`, computed in compiled code right after each
        run's integration, so no time series is kept); or both.
    metric_grid : bool
        As for :func:`simulate`; ``False`` only with ``output="results"``.

    Returns
    -------
    BatchResult
    """
    if output not in _OUTPUTS:
        raise ValueError(f"output must be one of {', '.join(_OUTPUTS)}, got {output!r}")
    if not metric_grid and output != "results":
        raise ValueError(f"metric_grid=False keeps no metric grid to measure on: output must be 'results', got "
                         f"{output!r}")
    return _run_prepared(_prepare_batch(actuators, experiment, solver), seed, output, bool(metric_grid))


def metric_changes(metrics: dict[str, float], reference: dict[str, float], result: Result) -> dict[str, float]:
    """Relative change of each metric from its reference value.

    Each change is ``|m - m_ref| / scale`` with a scale that makes it meaningful for
    values near zero: the overshoot (in %) relative to at least 1 %, a lowest pressure
    relative to at least :data:`hydroact.metrics.CAVITATION_MARGIN`, the steady-state
    error relative to the commanded change, every energy of the metering valves relative to
    the largest of them, a relief valve's or pump's energy relative to at least that and itself;
    all others relative to themselves (the settling time is
    interpolated where the response enters its band, so it needs no allowance for
    the grid). The time of the peak is ill-conditioned where the peak is flat (a
    barely passed command: any time on the plateau is "the peak"), so its change is measured by what matters,
    how far below the reference peak the reference response is at the other peak
    time, relative to the commanded change. A metric that is ``nan`` in both agrees
    (0), in one only differs (``inf``).

    Parameters
    ----------
    metrics, reference : dict
        Metrics of the same experiment (:meth:`Result.metrics`), the second the reference.
    result : Result
        The run of ``reference`` (its experiment gives the amplitude).

    Returns
    -------
    dict
        Metric name -> relative change [-].
    """
    exp = result.experiment
    amplitude = abs(float(getattr(exp, "amplitude", 0.0)))
    from .metrics import HARDWARE_ENERGIES

    hardware = {k for k, _ in HARDWARE_ENERGIES}
    # the metering valves' energies against the largest of them; the pump's work (mostly what its relief
    # burns at rest) would hide their errors, so a hardware energy is measured against at least itself
    e_scale = max((abs(v) for k, v in reference.items() if k.startswith("energy_") and k not in hardware),
                  default=0.0)
    out: dict[str, float] = {}
    for name, ref in reference.items():
        val = metrics[name]
        if math.isnan(ref) or math.isnan(val):
            out[name] = 0.0 if (math.isnan(ref) and math.isnan(val)) else math.inf
            continue
        diff = abs(val - ref)
        scale = abs(ref)
        if name == "peak_time" and amplitude > 0.0:
            from .metrics import on_metric_grid

            t0 = float(getattr(exp, "start_time", 0.0))
            grid = on_metric_grid(result)
            x = grid["x"]
            diff = abs(float(np.interp(t0 + ref, grid.t, x) - np.interp(t0 + val, grid.t, x)))
            scale = amplitude
        elif name == "overshoot":
            scale = max(scale, 1.0)
        elif name.startswith("min_pressure"):  # near the vapour pressure: against the cavitation margin
            from .metrics import CAVITATION_MARGIN

            scale = max(scale, CAVITATION_MARGIN)
        elif name == "steady_state_error" and amplitude > 0.0:
            scale = amplitude
        elif name.startswith("energy_"):
            scale = max(e_scale, scale) if name in hardware else e_scale
        out[name] = diff / scale if scale > 0.0 else (0.0 if diff == 0.0 else math.inf)
    return out


@dataclass(frozen=True)
class Convergence:
    """Result of :func:`check_convergence`: metrics at two tolerances and their relative changes.

    Attributes
    ----------
    rtol, reference_rtol : float
        The run's tolerance and the tighter one of the rerun.
    metrics, reference_metrics : dict
        Metrics of the two runs (SI).
    changes : dict
        Relative change of each metric (:func:`metric_changes`).
    """

    rtol: float
    reference_rtol: float
    metrics: dict[str, float]
    reference_metrics: dict[str, float]
    changes: dict[str, float]

    @property
    def max_change(self) -> float:
        """Largest relative change over all metrics [-]."""
        return max(self.changes.values(), default=0.0)

    @property
    def worst(self) -> str:
        """Name of the metric that changed most."""
        return max(self.changes, key=lambda k: self.changes[k]) if self.changes else ""

    def converged(self, threshold: float = 1e-3) -> bool:
        """Whether every metric changed by at most ``threshold`` (relative).

        Parameters
        ----------
        threshold : float
            Largest relative change accepted [-].

        Returns
        -------
        bool
        """
        return self.max_change <= threshold


def check_convergence(actuator: Actuator, experiment: Experiment, solver: Rodas4 | None = None,
                      factor: float = 0.1, result: Result | None = None) -> Convergence:
    """Run at ``solver``'s tolerance and again at ``factor`` times it; compare the metrics.

    A small change says the metrics are converged at the run's tolerance (the tighter
    run's error is about ``factor`` times smaller for a method of the integrator's
    order); a large one says the tolerance is too loose for this configuration.

    Parameters
    ----------
    actuator : Actuator
        What to simulate.
    experiment : Experiment
        The experiment.
    solver : Rodas4, optional
        Tolerances of the run checked; default ``Rodas4()``.
    factor : float
        Tolerance of the rerun relative to the run's, in (0, 1).
    result : Result, optional
        The run at ``solver``'s tolerance if already done (it is not repeated).

    Returns
    -------
    Convergence

    Raises
    ------
    SimulationError
        If either run fails.
    """
    solver = _DEFAULT_SOLVER if solver is None else solver
    if not isinstance(solver, Rodas4):
        raise TypeError(f"check_convergence checks the Rodas4 solver, got {type(solver).__name__}")
    if not 0.0 < factor < 1.0:
        raise ValueError(f"factor must lie in (0, 1), got {factor}")
    tight = replace(solver, rtol=solver.rtol * factor)
    m = (simulate(actuator, experiment, solver) if result is None else result).metrics()
    r_ref = simulate(actuator, experiment, tight)
    m_ref = r_ref.metrics()
    return Convergence(solver.rtol, tight.rtol, m, m_ref, metric_changes(m, m_ref, r_ref))
