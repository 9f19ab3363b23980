"""Performance metrics as pure functions of a :class:`~hydroact.result.Result`.

A :class:`~hydroact.result.Result` from :func:`hydroact.simulate` carries, besides the
user's output grid, the solution on an internal metric grid (:func:`metric_times`: a fixed
spacing and the experiment's breakpoints, independent of ``sample_time``); every metric is
read there (:func:`on_metric_grid`), so the output spacing does not change a metric. Times
come from linear interpolation between the metric grid's samples.

Every metric is computed by one array function that works on a batch of runs at
once: signals of shape ``(n_runs, n_times)`` sharing one time grid and one
experiment (a sweep's chunk). A single result is the batch of one, so the
single-result functions (:func:`step_info`, :func:`summary`, ...) and the batch
function :func:`summaries` go through the same code and give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Sequence

import numpy as np

from .experiments import Disturbance, Experiment, SquareWave, Step
from .model import layout as L
from .signals import Signals

__all__ = [
    "StepInfo",
    "step_info",
    "rise_time",
    "max_disturbance_force",
    "peak_pressures",
    "energy",
    "HARDWARE_ENERGIES",
    "hardware_energy_keys",
    "SettlingInfo",
    "settling",
    "accumulator_travel",
    "stop_contact",
    "pressure_extremes",
    "time_above",
    "summary",
    "summaries",
    "SETTLING_BAND",
    "SETTLING_WINDOW",
    "CAVITATION_MARGIN",
    "SETTLING_DECAY",
    "NOISE_FACTOR",
    "METRIC_SPACING",
    "METRIC_MAX_ROWS",
    "metric_times",
    "on_metric_grid",
    "noise_floors",
]

#: Settling band: a fraction of the commanded change (position), of the supply-return
#: pressure range (pressures) and of each valve's full range (openings) [-].
SETTLING_BAND = 0.02
#: The final part of the run inspected for residual motion and sustained oscillation [-, of the duration];
#: the equally long part before it is the reference a sustained or growing oscillation is told by.
SETTLING_WINDOW = 0.25
#: A chamber counts as cavitating below the fluid's vapour pressure plus this margin [Pa]: 0.1 MPa puts the
#: threshold near atmospheric pressure, where the air dissolved in oil at the reservoir's pressure comes out of
#: solution and the oil loses its stiffness. It is a physical level, far above the model's smooth cavitation
#: floor (``fluid.cavitation_width``, 10 kPa by default), so the verdict does not hang on that width.
CAVITATION_MARGIN = 1.0e5
#: An oscillation whose largest swing in the final window is at least this share of the signal's peak-to-peak
#: in the window before does not die out: sustained (about 1) or growing (> 1) [-].
SETTLING_DECAY = 0.9
#: Swings up to this many times a signal's absolute solver tolerance are numerical noise, not oscillation [-].
NOISE_FACTOR = 100.0
#: Spacing of the metric grid [s]: read with linear interpolation, the default step's rise time, peak pressures
#: and disturbance force lie within 4e-6 relative of their values on a 2 us grid (measured).
METRIC_SPACING = 5e-5
#: Most samples of the uniform part of the metric grid: longer runs get a coarser spacing.
METRIC_MAX_ROWS = 200_000


def metric_times(experiment: Experiment) -> np.ndarray:
    """The metric grid of ``experiment``: where the solution is sampled for the metrics [s].

    A uniform grid from 0 to the duration, spaced :data:`METRIC_SPACING` (or
    ``duration / METRIC_MAX_ROWS`` when that is coarser), joined with the
    experiment's breakpoints (step, switch, pulse start and end). It depends on
    the experiment's timing only, never on its ``sample_time``.

    Parameters
    ----------
    experiment : Experiment
        The experiment.

    Returns
    -------
    ndarray
        Increasing times [s].
    """
    if not isinstance(experiment, Experiment):
        raise TypeError(f"experiment must be an Experiment, got {type(experiment).__name__}")
    end = float(experiment.duration)
    n = max(1, min(int(math.ceil(end / METRIC_SPACING - 1e-9)), METRIC_MAX_ROWS))
    t = np.linspace(0.0, end, n + 1)
    inner = [b for b in experiment.breakpoints() if 0.0 < b < end]
    return np.union1d(t, np.asarray(inner, dtype=float)) if inner else t


def on_metric_grid(result: Signals) -> Signals:
    """The signals the metrics read: ``result``'s metric grid when it carries one, else ``result`` itself.

    Parameters
    ----------
    result : Signals
        A :class:`~hydroact.result.Result` or any signal set.

    Returns
    -------
    Signals
    """
    grid = getattr(result, "metric_signals", None)
    return result if grid is None else grid


def noise_floors(result: Signals) -> np.ndarray:
    """Per run and state: :data:`NOISE_FACTOR` times the absolute solver tolerance [SI units of each state].

    From the result's ``atol`` (one row per run, or one shared row) when it carries one, else
    the default simulation tolerance on the states' typical magnitudes.

    Parameters
    ----------
    result : Signals
        Any result.

    Returns
    -------
    ndarray, shape (n_runs, n_states)
    """
    n = _rows(result, "x").shape[0]
    atol = getattr(result, "atol", None)
    if atol is None:
        from .model.assembly import state_scales
        from .solver.tolerances import SIMULATION_RTOL

        atol = np.array([SIMULATION_RTOL * state_scales(a) for a in _actuators(result, n)])
    atol = np.atleast_2d(np.asarray(atol, dtype=float))
    return NOISE_FACTOR * np.broadcast_to(atol, (n, atol.shape[1]))


def _rows(result: Signals, name: str) -> np.ndarray:
    """Signal ``name`` as a 2-D array, one row per run (a single result is one row)."""
    return np.atleast_2d(np.asarray(result[name], dtype=float))


def _actuators(result: Signals, n: int) -> list:
    """The actuator of each run: a batch may carry ``actuators`` (one per row); else all share ``actuator``."""
    acts = getattr(result, "actuators", None)
    return list(acts) if acts is not None else [result.actuator] * n


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> np.ndarray:
    """Per row of ``y``: first time after index ``start`` at which it reaches ``level`` (linear interpolation).

    ``nan`` for rows that never reach it.
    """
    above = y[:, start:] >= level
    hit = above.any(axis=1)
    i = np.argmax(above, axis=1) + start
    prev = np.maximum(i - 1, 0)
    rows = np.arange(y.shape[0])
    y0, y1 = y[rows, prev], y[rows, i]
    flat = y1 == y0
    w = np.where(flat, 0.0, (level - y0) / np.where(flat, 1.0, y1 - y0))
    at = t[prev] + w * (t[i] - t[prev])
    return np.where(hit, np.where(i == 0, t[0], at), math.nan)


@dataclass(frozen=True)
class StepInfo:
    """Step response characteristics (times in s, overshoot in %, error in m)."""

    rise_time: float
    overshoot: float
    settling_time: float
    steady_state_error: float
    peak_time: float


#: Rise between 10 % and 90 % of the commanded change, settling into a 2 % band (the defaults).
_LOW, _HIGH, _BAND = 0.1, 0.9, 0.02


def step_info(result: Signals, low: float = _LOW, high: float = _HIGH, band: float = _BAND) -> StepInfo:
    """Rise time (``low``-``high`` of the commanded change), overshoot, settling time, error.

    Parameters
    ----------
    result : Result
        A step (or any) response; the commanded change is the final position
        command minus the initial position. For a square wave, the first half
        period is used.
    low, high : float
        Fractions of the commanded change that bound the rise (default 10 %-90 %).
    band : float
        Settling band as a fraction of the commanded change (default 2 %).

    Returns
    -------
    StepInfo
        ``nan`` where the response never reaches a level (e.g. no rise). The settling
        time is where the response last enters the band (interpolated); ``peak_time``
        is ``nan`` without overshoot (a response that never passes its command has no peak).
    """
    return StepInfo(*(float(v[0]) for v in _step_arrays(on_metric_grid(result), low, high, band)))


def _step_arrays(result: Signals, low: float, high: float, band: float) -> tuple[np.ndarray, ...]:
    """:class:`StepInfo` fields, one array each with one entry per run."""
    t = result.t
    x = _rows(result, "x")
    xd = _rows(result, "x_command")
    if isinstance(result.experiment, SquareWave):
        # the first half period is the step the paper's validation looked at
        keep = t < 0.5 / result.experiment.frequency
        t, x, xd = t[keep], x[:, keep], xd[:, keep]
    x0 = x[:, :1]
    # the change asked for, from where the actuator started (the command at t = 0 may
    # already be the stepped value when the step is at t = 0)
    step = xd[:, -1:] - x0
    error = xd[:, -1] - x[:, -1]
    t_step = float(result.experiment.start_time) if isinstance(result.experiment, Step) else 0.0
    moves = step[:, 0] != 0.0
    size = np.where(step == 0.0, 1.0, np.abs(step))
    y = np.sign(step) * (x - x0) / size  # normalised progress, 0 -> 1
    k0 = int(np.searchsorted(t, t_step))
    rise = _crossing(t, y, high, k0) - _crossing(t, y, low, k0)
    ipk = np.argmax(y[:, k0:], axis=1) + k0
    rows = np.arange(y.shape[0])
    overshoot = np.fmax(0.0, y[rows, ipk] - 1.0) * 100.0
    outside = np.abs(y[:, k0:] - 1.0) > band
    last = outside.shape[1] - 1 - np.argmax(outside[:, ::-1], axis=1) + k0  # last sample outside the band
    nxt = np.minimum(last + 1, t.size - 1)
    d0 = np.abs(y[rows, last] - 1.0) - band  # > 0: outside
    d1 = np.abs(y[rows, nxt] - 1.0) - band  # <= 0: inside
    w = np.where(d0 > d1, d0 / np.where(d0 > d1, d0 - d1, 1.0), 0.0)
    after = t[last] + w * (t[nxt] - t[last]) - t_step  # where it enters the band for good
    # inside the band throughout: 0; still outside at the end: nan
    settling = np.where(~outside.any(axis=1), 0.0, np.where(last == y.shape[1] - 1, math.nan, after))
    nan = np.full(y.shape[0], math.nan)
    return (np.where(moves, rise, nan), np.where(moves, overshoot, nan), np.where(moves, settling, nan), error,
            np.where(moves & (overshoot > 0.0), t[ipk] - t_step, nan))


def rise_time(result: Signals) -> float:
    """10-90 % rise time of the position response [s] (Wells et al. 1990: active performance).

    Parameters
    ----------
    result : Result
        A step (or square-wave) response.

    Returns
    -------
    float
        Rise time [s]; ``nan`` if the response never reaches 90 %.
    """
    return step_info(result).rise_time


def max_disturbance_force(result: Signals, signal: str = "force_actuator", window: str = "pulse") -> float:
    """Largest change of the actuator force caused by the disturbance [N].

    Wells et al. (1990), passive performance: the maximum force generated at the
    actuator by the sin^2 velocity disturbance, measured as ``max |F(t) - F(t_0)|``
    with ``t_0`` the start of the pulse. Over ``window="pulse"`` (default) the
    maximum is taken while the pulse acts, which is the passive response; with
    ``"all"`` it runs to the end, which also counts the controller pushing back
    against the load's new position (up to the stall force).

    Parameters
    ----------
    result : Result
        A :class:`~hydroact.experiments.Disturbance` result.
    signal : str
        ``"force_actuator"`` (hydraulic force on the piston) or ``"force_load"``
        (rod force on the load).
    window : {"pulse", "all"}
        Where to look for the maximum.

    Returns
    -------
    float
        Force [N].
    """
    return float(_disturbance_array(on_metric_grid(result), signal, window)[0])


def _disturbance_array(result: Signals, signal: str, window: str) -> np.ndarray:
    """:func:`max_disturbance_force` of each run."""
    exp = result.experiment
    if not isinstance(exp, Disturbance):
        raise ValueError("max_disturbance_force needs a Disturbance result")
    t = result.t
    f = _rows(result, signal)
    if window not in ("pulse", "all"):
        raise ValueError(f"window must be 'pulse' or 'all', got {window!r}")
    f0 = np.array([np.interp(exp.start_time, t, row) for row in f])
    sel = t >= exp.start_time
    if window == "pulse":
        sel &= t <= exp.start_time + exp.pulse_duration
    if not sel.any():  # a grid coarser than the pulse (a result without its metric grid): refuse, not guess
        raise ValueError(f"no sample of the result lies inside the disturbance pulse ({exp.start_time:g} s .. "
                         f"{exp.start_time + exp.pulse_duration:g} s): simulate with its metric grid")
    return np.max(np.abs(f[:, sel] - f0[:, None]), axis=1)


def peak_pressures(result: Signals) -> tuple[float, float]:
    """Highest absolute pressure in chamber 1 and chamber 2 [Pa].

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    tuple of float
        ``(max p1, max p2)`` [Pa].
    """
    p1, p2 = _peak_arrays(on_metric_grid(result))
    return float(p1[0]), float(p2[0])


def _peak_arrays(result: Signals) -> tuple[np.ndarray, np.ndarray]:
    return np.max(_rows(result, "p1"), axis=1), np.max(_rows(result, "p2"), axis=1)


#: Energy quadratures of the optional hardware, with the component each needs: the losses of the relief
#: valves (pressure drop times relief flow, integrated) and the pump's hydraulic work ((p_pump - ambient) times
#: its displacement flow, integrated) [J].
HARDWARE_ENERGIES = (("energy_relief_1", "relief_1"), ("energy_relief_2", "relief_2"),
                     ("energy_relief_supply", "supply_relief"), ("energy_pump", "pump"))


def hardware_energy_keys(actuators: Sequence[Any]) -> tuple[str, ...]:
    """The keys of :data:`HARDWARE_ENERGIES` whose component any of ``actuators`` has, in that order.

    Parameters
    ----------
    actuators : sequence of Actuator
        The runs' actuators.

    Returns
    -------
    tuple of str
    """
    return tuple(k for k, part in HARDWARE_ENERGIES if any(getattr(a, part, None) is not None for a in actuators))


def energy(result: Signals) -> dict[str, float]:
    """Energy drawn from the supplies and throttled in each valve over the run [J].

    Supply energy is the gauge supply pressure times supply flow, integrated; the
    throttled energy of a valve is its pressure drop times its flow, integrated.
    With relief valves or a pump (:data:`HARDWARE_ENERGIES`) their energies follow
    (``energy_relief_1``, ``_2``, ``_supply``: relief losses; ``energy_pump``: the
    pump's hydraulic work), and ``energy_throttle_total`` includes the relief losses:
    a relief valve throttles its flow as a metering valve does.

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        ``energy_supply``, ``energy_throttle_s1`` .. ``_r2`` and ``energy_throttle_total`` [J],
        then those of :data:`HARDWARE_ENERGIES` the actuator has.
    """
    return {k: float(v[0]) for k, v in _energy_arrays(on_metric_grid(result)).items()}


def _energy_arrays(result: Signals) -> dict[str, np.ndarray]:
    out = {}
    for key in ("energy_supply", "energy_throttle_s1", "energy_throttle_r1", "energy_throttle_s2",
                "energy_throttle_r2"):
        e = _rows(result, key)
        out[key] = e[:, -1] - e[:, 0]
    total = sum(out[f"energy_throttle_{v}"] for v in ("s1", "r1", "s2", "r2"))
    acts = _actuators(result, out["energy_supply"].size)
    extra = {}
    for key in hardware_energy_keys(acts):
        part = dict(HARDWARE_ENERGIES)[key]
        has = np.array([getattr(a, part, None) is not None for a in acts])
        e = _rows(result, key) if has.all() else _mixed_rows(result, key, has)
        extra[key] = np.where(has, e[:, -1] - e[:, 0], math.nan)
        if key.startswith("energy_relief_"):  # a run without this relief adds nothing
            total = total + np.where(has, extra[key], 0.0)
    out["energy_throttle_total"] = total
    out.update(extra)
    return out


def _mixed_rows(result: Signals, key: str, has: np.ndarray) -> np.ndarray:
    """Rows of ``key`` in a batch where only the runs ``has`` carry it (NaN in the others)."""
    try:
        return _rows(result, key)
    except KeyError:
        return np.full((has.size, 2), math.nan)


@dataclass(frozen=True)
class SettlingInfo:
    """Whether a response has come to rest by the end of its experiment.

    ``settled`` is True when, in the final window, nothing still moves beyond its band
    and no signal keeps oscillating (:func:`settling`); ``oscillating`` when a signal
    swings back and forth there (beyond its band, or within it without dying out: a
    limit cycle) rather than drifting one way; ``reason`` says which signal failed and
    what was seen ("" when settled).
    """

    settled: bool
    oscillating: bool
    reason: str


def _extrema(y: np.ndarray, limit: float) -> list[float]:
    """Turning points of ``y``: the values where it reverses by more than ``limit`` (smaller moves are noise)."""
    # a turn needs a fall and a rise of more than the limit: a signal without one of them (a drift) has none
    if y.size and min(np.max(np.maximum.accumulate(y) - y), np.max(y - np.minimum.accumulate(y))) <= limit:
        return []
    out: list[float] = []
    direction, anchor = 0, float(y[0])
    for v in y[1:]:
        d = float(v) - anchor
        if direction >= 0 and d < -limit:
            if direction > 0:
                out.append(anchor)
            direction, anchor = -1, float(v)
        elif direction <= 0 and d > limit:
            if direction < 0:
                out.append(anchor)
            direction, anchor = 1, float(v)
        elif (direction > 0 and v > anchor) or (direction < 0 and v < anchor):
            anchor = float(v)
    return out


def _swing(ext: list[float]) -> float:
    """Largest peak-to-peak swing between successive turning points (0 with fewer than two)."""
    return max((abs(b - a) for a, b in zip(ext, ext[1:])), default=0.0)


def settling(result: Signals, band: float = SETTLING_BAND, window: float = SETTLING_WINDOW) -> SettlingInfo:
    """Settled or not by the end of the run: residual motion, sustained or growing oscillation.

    Two rules, over the final ``window`` of the run (W2) and the equally long part before
    it (W1), on each signal: the position (not for a disturbance, whose load is moved from
    outside), both chamber pressures and every valve channel's opening.

    1. Residual motion: the signal's peak-to-peak in W2 must stay within its band: the
       position within ``band`` of the commanded change (at rest, not necessarily at the
       command: the steady-state error and the settling time of :func:`step_info` measure
       that), the pressures within ``band`` of the supply-return range, each opening within
       ``band`` of its full range. Beyond it, a signal that reverses by more than its band
       three or more times oscillates, else it still moves.
    2. No oscillation that does not die out, however small: a signal that reverses three or
       more times in W2 by more than its noise floor (:data:`NOISE_FACTOR` times its
       absolute solver tolerance, :func:`noise_floors`), with a largest swing there of at
       least :data:`SETTLING_DECAY` times its peak-to-peak in W1, is a sustained or growing
       oscillation (a limit cycle still building up inside the band is caught here). A
       monotone drift has no reversals; a decaying ring-down loses more than 10 % per window.

    A square wave is judged on its first half period, like :func:`step_info`. An oscillation
    with fewer than three reversals in W2 (a period longer than about W2 / 1.5) is not seen:
    give the run the time.

    Parameters
    ----------
    result : Result
        Any result.
    band : float
        Settling band [-] (default 2 %).
    window : float
        Fraction of the run in each of the two windows [-] (default 25 %).

    Returns
    -------
    SettlingInfo
    """
    settled, oscillating, reasons = _settling_arrays(on_metric_grid(result), band, window)
    return SettlingInfo(bool(settled[0]), bool(oscillating[0]), reasons[0])


def _settling_checks(result: Signals, keep: np.ndarray, band: float) -> list[tuple[str, str, np.ndarray, int, str,
                                                                                      float]]:
    """(name, signal, band per run, state column, unit, display factor) of each signal :func:`settling` reads."""
    exp = result.experiment
    x = _rows(result, "x")
    n = x.shape[0]
    acts = _actuators(result, n)
    checks: list[tuple[str, str, np.ndarray, int, str, float]] = []
    if not isinstance(exp, Disturbance):
        change = np.abs(_rows(result, "x_command")[:, keep][:, -1] - x[:, 0])
        checks.append(("position", "x", np.where(change > 0.0, band * change, np.inf), L.X, "mm", 1e3))
    dp = np.array([max(a.supply.supply_pressure_1, a.supply.supply_pressure_2)
                   - min(a.supply.return_pressure_1, a.supply.return_pressure_2) for a in acts])
    checks.append(("p1", "p1", band * dp, L.P1, "MPa", 1e-6))
    checks.append(("p2", "p2", band * dp, L.P2, "MPa", 1e-6))
    spool = np.array([a.controller.uses_spool for a in acts])
    if spool.any():  # one spool position sets all four edges
        stroke = np.array([a.spool.max_stroke for a in acts])
        checks.append(("spool", "valve_s1", np.where(spool, band * stroke, np.inf), L.U0, "mm", 1e3))
    if not spool.all():
        amax = np.array([a.independent_valves.resolved(a.spool) for a in acts])
        for i, v in enumerate(("s1", "r1", "s2", "r2")):
            checks.append((f"valve {v}", f"valve_{v}", np.where(spool, np.inf, band * amax[:, i]), L.U0 + i, "mm^2",
                           1e6))
    return checks


def _settling_arrays(result: Signals, band: float, window: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """:func:`settling` of each run: (settled, oscillating, reason)."""
    exp = result.experiment
    t = result.t
    keep = np.ones(t.size, dtype=bool)
    if isinstance(exp, SquareWave):
        keep = t < 0.5 / exp.frequency  # the first half period, as in step_info
    t_end = float(t[keep][-1])
    span = window * (t_end - float(t[0]))
    tail = keep & (t >= t_end - span)
    prior = keep & (t >= t_end - 2.0 * span) & ~tail
    floors = noise_floors(result)
    n = floors.shape[0]
    ms = f"{span * 1e3:.3g} ms"
    reasons: list[list[str]] = [[] for _ in range(n)]
    oscillating = np.zeros(n, dtype=bool)
    for name, sig, lim, col, unit, fac in _settling_checks(result, keep, band):
        rows = _rows(result, sig)
        y, y1 = rows[:, tail], rows[:, prior]
        ptp = np.ptp(y, axis=1) if y.shape[1] else np.zeros(n)
        floor = floors[:, col]
        for r in np.nonzero(ptp > np.minimum(lim, floor))[0]:  # only the runs that move: a per-sample scan there
            if ptp[r] > lim[r]:
                osc = len(_extrema(y[r], float(lim[r]))) >= 3
                oscillating[r] |= osc
                reasons[r].append(f"{name} {'oscillates' if osc else 'still moves'} by {ptp[r] * fac:.3g} {unit} "
                                  f"peak to peak in the last {100 * window:.0f} % of the run (band "
                                  f"{lim[r] * fac:.3g} {unit})")
                continue
            ext = _extrema(y[r], float(floor[r]))
            if len(ext) < 3:
                continue
            a2 = _swing(ext)
            a1 = float(np.ptp(y1[r])) if y1.shape[1] else 0.0  # all W1's motion: a transient there is no growth
            if a2 >= SETTLING_DECAY * a1:
                oscillating[r] = True
                # the words for the ratio: within 5 % either way the swing holds (a limit cycle)
                trend = ("growing from" if a2 > 1.05 * a1 else "sustained against") + f" {a1 * fac:.3g} {unit}"
                reasons[r].append(f"{name} oscillates by {a2 * fac:.3g} {unit} peak to peak ({len(ext)} reversals) in "
                                  f"the last {ms}, {trend} in the {ms} before: not dying out (inside its band of "
                                  f"{lim[r] * fac:.3g} {unit}; noise floor {floor[r] * fac:.2g} {unit})")
    settled = np.array([not r for r in reasons], dtype=bool)
    return settled, oscillating, ["; ".join(r) for r in reasons]


def accumulator_travel(result: Signals) -> dict[str, float]:
    """Largest accumulator displacement over the run and the share of its travel used.

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        ``accumulator_travel_1``, ``accumulator_travel_2`` [m]: the largest displacement
        from the lower travel limit (from 0 without one); ``accumulator_travel_fraction_1``,
        ``_2`` [-]: that over the full travel (> 1 means pressed into the upper stop;
        NaN without travel limits). NaN for an absent accumulator. For a gas accumulator
        the travel is its largest fluid volume [m^3] and the fraction is over its
        ``max_fluid_volume`` (:func:`travel_limits`).
    """
    return {k: float(v[0]) for k, v in _travel_arrays(on_metric_grid(result)).items()}


def travel_limits(acc: Any) -> tuple[float | None, float | None]:
    """Travel limits of an accumulator in the units of its state ``xa``: a spring one's
    ``(travel_min, travel_max)`` [m], a gas one's fluid volume from its seat to its largest [m^3]."""
    if hasattr(acc, "precharge_pressure"):
        return 0.0, acc.resolved_max_fluid_volume()
    return acc.travel_min, acc.travel_max


def _travel_arrays(result: Signals) -> dict[str, np.ndarray]:
    n = _rows(result, "x").shape[0]
    acts = _actuators(result, n)
    out: dict[str, np.ndarray] = {}
    for i in (1, 2):
        accs = [getattr(a, f"accumulator_{i}") for a in acts]
        used = np.full(n, math.nan)
        frac = np.full(n, math.nan)
        if any(acc is not None for acc in accs):
            peak = np.max(_rows(result, f"xa{i}"), axis=1)
            for r, acc in enumerate(accs):
                if acc is None:
                    continue
                lo, hi = travel_limits(acc)
                used[r] = peak[r] - (0.0 if lo is None else lo)
                if lo is not None and hi is not None:
                    frac[r] = used[r] / (hi - lo)
        out[f"accumulator_travel_{i}"] = used
        out[f"accumulator_travel_fraction_{i}"] = frac
    return out


def time_above(t: np.ndarray, y: np.ndarray, level: float | np.ndarray) -> np.ndarray:
    """Per row of ``y``: the time it spends above ``level``, linear between samples [s].

    Each output interval counts in full when both ends lie above the level, in the
    share up to the interpolated crossing when one does, else not at all; so the time
    does not grow or shrink with the output spacing beyond the interpolation error.

    Parameters
    ----------
    t : ndarray, shape (n_times,)
        Output times [s], increasing.
    y : ndarray, shape (n_runs, n_times) or (n_times,)
        Signal of each run.
    level : float or ndarray, shape (n_runs,)
        Level per run (``inf``: never above).

    Returns
    -------
    ndarray, shape (n_runs,)
        Time above the level [s].
    """
    y2 = np.atleast_2d(np.asarray(y, dtype=float))
    lev = np.broadcast_to(np.asarray(level, dtype=float), (y2.shape[0],))[:, None]
    dt = np.diff(np.asarray(t, dtype=float))
    with np.errstate(invalid="ignore"):  # an infinite level (no stop) gives inf - inf where nothing is above
        a, b = y2[:, :-1] - lev, y2[:, 1:] - lev
        up, down = a > 0.0, b > 0.0
        share = np.where(up & down, 1.0, np.where(up, a / np.where(up & ~down, a - b, 1.0),
                                                  np.where(down, b / np.where(down & ~up, b - a, 1.0), 0.0)))
    # a running sum, left to right, so that the compiled metrics (a plain loop) give the same bits
    inc = share * dt
    return np.cumsum(inc, axis=1)[:, -1] if inc.shape[1] else np.zeros(y2.shape[0])


def stop_contact(result: Signals) -> dict[str, float]:
    """Time each accumulator presses on its upper travel stop and the piston on an end stop [s].

    Contact is position beyond the limit (the stop's stiffness only sets how far it goes
    in). The accumulators' share of travel used is :func:`accumulator_travel`. A run that
    starts resting on a stop counts that time too.

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        ``accumulator_stop_time_1``, ``accumulator_stop_time_2`` [s] (NaN for an absent
        accumulator, 0 without an upper stop; for a gas accumulator the time above its
        ``max_fluid_volume``) and ``piston_stop_time`` [s] (either end stop).
    """
    return {k: float(v[0]) for k, v in _stop_arrays(on_metric_grid(result)).items()}


def _stop_arrays(result: Signals) -> dict[str, np.ndarray]:
    x = _rows(result, "x")
    n = x.shape[0]
    acts = _actuators(result, n)
    out: dict[str, np.ndarray] = {}
    for i in (1, 2):
        accs = [getattr(a, f"accumulator_{i}") for a in acts]
        if all(acc is None for acc in accs):
            out[f"accumulator_stop_time_{i}"] = np.full(n, math.nan)
            continue
        tops = [None if acc is None else travel_limits(acc)[1] for acc in accs]
        top = np.array([math.inf if t is None else t for t in tops])
        on = time_above(result.t, _rows(result, f"xa{i}"), top)
        out[f"accumulator_stop_time_{i}"] = np.where([acc is None for acc in accs], math.nan, on)
    half = np.array([0.5 * a.piston.stroke for a in acts])
    out["piston_stop_time"] = time_above(result.t, x, half) + time_above(result.t, -x, half)
    return out


def pressure_extremes(result: Signals) -> dict[str, float]:
    """Lowest chamber pressures and the time a chamber cavitates.

    A chamber cavitates while its pressure is below the fluid's vapour pressure plus
    :data:`CAVITATION_MARGIN`; the highest pressures are :func:`peak_pressures`.

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        ``min_pressure_1``, ``min_pressure_2`` [Pa] (absolute) and ``cavitation_time`` [s]:
        the time either chamber spends below the threshold (the sum over both chambers).
    """
    return {k: float(v[0]) for k, v in _low_pressure_arrays(on_metric_grid(result)).items()}


def _low_pressure_arrays(result: Signals) -> dict[str, np.ndarray]:
    p1, p2 = _rows(result, "p1"), _rows(result, "p2")
    acts = _actuators(result, p1.shape[0])
    floor = np.array([a.fluid.vapour_pressure + CAVITATION_MARGIN for a in acts])
    cav = time_above(result.t, -p1, -floor) + time_above(result.t, -p2, -floor)
    return {"min_pressure_1": np.min(p1, axis=1), "min_pressure_2": np.min(p2, axis=1), "cavitation_time": cav}


def summary(result: Signals) -> dict[str, float]:
    """All metrics that apply to the result's experiment, as one flat dict (SI units).

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        Step metrics (:class:`StepInfo` fields) or disturbance forces, plus peak
        pressures, energies, accumulator travel (:func:`accumulator_travel`), stop
        contact (:func:`stop_contact`), low pressures and cavitation (:func:`pressure_extremes`) and
        ``settled`` (1.0 if :func:`settling` finds the response at rest by the end, else 0.0:
        a number, so that it sits in the same arrays and tables as the other metrics).
    """
    return {k: float(v[0]) for k, v in summaries(result).items()}


def summaries(batch: Signals) -> dict[str, np.ndarray]:
    """:func:`summary` of many runs at once: the same metrics, one array entry per run.

    Parameters
    ----------
    batch : Signals
        Runs on one time grid under one experiment: ``batch.t`` of shape ``(n_times,)``,
        ``batch[name]`` of shape ``(n_runs, n_times)`` (or ``(n_times,)`` for one run,
        e.g. a :class:`~hydroact.result.Result`), ``batch.experiment`` shared, and either
        ``batch.actuators`` (one per run) or one shared ``batch.actuator``.

    Returns
    -------
    dict of ndarray
        The keys of :func:`summary`, each with shape ``(n_runs,)``, in SI units.
    """
    batch = on_metric_grid(batch)
    out: dict[str, np.ndarray] = {}
    if isinstance(batch.experiment, Disturbance):
        out["max_disturbance_force"] = _disturbance_array(batch, "force_actuator", "pulse")
        out["max_disturbance_force_load"] = _disturbance_array(batch, "force_load", "pulse")
        out["max_force_change_after_start"] = _disturbance_array(batch, "force_actuator", "all")
    else:
        out.update(zip((f.name for f in fields(StepInfo)), _step_arrays(batch, _LOW, _HIGH, _BAND)))
    out["peak_pressure_1"], out["peak_pressure_2"] = _peak_arrays(batch)
    out.update(_energy_arrays(batch))
    out.update(_travel_arrays(batch))
    out.update(_stop_arrays(batch))
    out.update(_low_pressure_arrays(batch))
    out["settled"] = _settling_arrays(batch, SETTLING_BAND, SETTLING_WINDOW)[0].astype(float)
    return out
