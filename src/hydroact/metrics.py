"""Performance metrics as pure functions of a :class:`~hydroact.result.Result`.

Times come from linear interpolation between output samples, so their resolution
is well below the output spacing for smooth responses.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .experiments import Disturbance, SquareWave, Step
from .signals import Signals

__all__ = [
    "StepInfo",
    "step_info",
    "rise_time",
    "max_disturbance_force",
    "peak_pressures",
    "energy",
    "SettlingInfo",
    "settling",
    "accumulator_travel",
    "summary",
]

#: Settling band: a fraction of the commanded change (step) or of the supply-return
#: pressure range (disturbance) within which the response must end [-].
SETTLING_BAND = 0.02
#: The final part of the run inspected for a sustained oscillation [-, of the duration].
SETTLING_WINDOW = 0.25


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> float:
    """First time after index ``start`` at which ``y`` reaches ``level`` (linear interpolation)."""
    above = y[start:] >= level
    if not above.any():
        return math.nan
    i = int(np.argmax(above)) + start
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    w = 0.0 if y1 == y0 else (level - y0) / (y1 - y0)
    return float(t[i - 1] + w * (t[i] - t[i - 1]))


@dataclass(frozen=True)
class StepInfo:
    """Step response characteristics (times in s, overshoot in %, error in m)."""

    rise_time: float
    overshoot: float
    settling_time: float
    steady_state_error: float
    peak_time: float


def step_info(result: Signals, low: float = 0.1, high: float = 0.9, band: float = 0.02) -> StepInfo:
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
        ``nan`` where the response never reaches a level (e.g. no rise).
    """
    t = result.t
    x = result["x"]
    xd = result["x_command"]
    if isinstance(result.experiment, SquareWave):
        # the first half period is the step the paper's validation looked at
        keep = t < 0.5 / result.experiment.frequency
        t, x, xd = t[keep], x[keep], xd[keep]
    x0 = x[0]
    # the change asked for, from where the actuator started (the command at t = 0 may
    # already be the stepped value when the step is at t = 0)
    step = float(xd[-1] - x0)
    t_step = float(result.experiment.start_time) if isinstance(result.experiment, Step) else 0.0
    if step == 0.0:
        return StepInfo(math.nan, math.nan, math.nan, float(xd[-1] - x[-1]), math.nan)
    s = np.sign(step)
    y = s * (x - x0) / abs(step)  # normalised progress, 0 -> 1
    k0 = int(np.searchsorted(t, t_step))
    t_lo = _crossing(t, y, low, k0)
    t_hi = _crossing(t, y, high, k0)
    rise = t_hi - t_lo
    ipk = int(np.argmax(y[k0:])) + k0
    overshoot = max(0.0, float(y[ipk] - 1.0)) * 100.0
    outside = np.nonzero(np.abs(y[k0:] - 1.0) > band)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] + k0 == y.size - 1:
        settling = math.nan  # still outside the band at the end
    else:
        settling = float(t[outside[-1] + k0 + 1] - t_step)
    return StepInfo(float(rise), overshoot, settling, float(xd[-1] - x[-1]), float(t[ipk] - t_step))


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
    exp = result.experiment
    if not isinstance(exp, Disturbance):
        raise ValueError("max_disturbance_force needs a Disturbance result")
    t = result.t
    f = result[signal]
    if window not in ("pulse", "all"):
        raise ValueError(f"window must be 'pulse' or 'all', got {window!r}")
    f0 = float(np.interp(exp.start_time, t, f))
    sel = t >= exp.start_time
    if window == "pulse":
        sel &= t <= exp.start_time + exp.pulse_duration
    return float(np.max(np.abs(f[sel] - f0)))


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
    return float(np.max(result["p1"])), float(np.max(result["p2"]))


def energy(result: Signals) -> dict[str, float]:
    """Energy drawn from the supplies and throttled in each valve over the run [J].

    Supply energy is the gauge supply pressure times supply flow, integrated; the
    throttled energy of a valve is its pressure drop times its flow, integrated.

    Parameters
    ----------
    result : Result
        Any result.

    Returns
    -------
    dict
        ``energy_supply``, ``energy_throttle_s1`` .. ``_r2`` and ``energy_throttle_total`` [J].
    """
    out = {"energy_supply": float(result["energy_supply"][-1] - result["energy_supply"][0])}
    for v in ("s1", "r1", "s2", "r2"):
        key = f"energy_throttle_{v}"
        out[key] = float(result[key][-1] - result[key][0])
    out["energy_throttle_total"] = sum(out[f"energy_throttle_{v}"] for v in ("s1", "r1", "s2", "r2"))
    return out


@dataclass(frozen=True)
class SettlingInfo:
    """Whether a response has come to rest by the end of its experiment.

    ``settled`` is True when nothing still moves beyond its band in the final window; ``oscillating`` when, in that window, a signal swings beyond
    its band back and forth (a limit cycle, e.g. at the valve limits) rather than
    drifting one way; ``reason`` says which signal failed and by how much ("" when settled).
    """

    settled: bool
    oscillating: bool
    reason: str


def _swing(y: np.ndarray, limit: float) -> tuple[float, bool]:
    """(peak-to-peak of ``y``, whether it reverses direction by more than ``limit`` at least three times)."""
    ptp = float(np.ptp(y)) if y.size else 0.0
    if ptp <= limit:
        return ptp, False
    # turning points, counting only moves larger than the limit (noise-free hysteresis)
    turns, direction, anchor = 0, 0, float(y[0])
    for v in y[1:]:
        d = float(v) - anchor
        if direction >= 0 and d < -limit:
            turns += direction > 0
            direction, anchor = -1, float(v)
        elif direction <= 0 and d > limit:
            turns += direction < 0
            direction, anchor = 1, float(v)
        elif (direction > 0 and v > anchor) or (direction < 0 and v < anchor):
            anchor = float(v)
    return ptp, turns >= 3


def settling(result: Signals, band: float = SETTLING_BAND, window: float = SETTLING_WINDOW) -> SettlingInfo:
    """Settled or not by the end of the run: residual motion and sustained oscillation.

    Inspected over the final ``window`` of the run, each signal's peak-to-peak must stay
    within its band: the position within ``band`` of the commanded change (at rest, not
    necessarily at the command: the steady-state error and the command-based settling
    time of :func:`step_info` measure that), both chamber pressures within ``band`` of the
    supply-return range, and every valve channel's opening within ``band`` of its full
    range. A square wave is judged on its first half period, like :func:`step_info`.

    Parameters
    ----------
    result : Result
        Any result.
    band : float
        Settling band [-] (default 2 %).
    window : float
        Final fraction of the run inspected [-] (default 25 %).

    Returns
    -------
    SettlingInfo
    """
    act, exp = result.actuator, result.experiment
    t = result.t
    keep = np.ones(t.size, dtype=bool)
    if isinstance(exp, SquareWave):
        keep = t < 0.5 / exp.frequency  # the first half period, as in step_info
    t_end = float(t[keep][-1])
    tail = keep & (t >= t_end - window * (t_end - float(t[0])))
    checks: list[tuple[str, np.ndarray, float, str]] = []
    s = act.supply
    dp = max(s.supply_pressure_1, s.supply_pressure_2) - min(s.return_pressure_1, s.return_pressure_2)
    reasons: list[str] = []
    x = result["x"]
    if not isinstance(exp, Disturbance):
        # at rest, not necessarily at the command: a steady-state error is its own metric
        change = float(result["x_command"][keep][-1] - x[0])
        if change != 0.0:
            checks.append(("position", x[tail], band * abs(change), "mm"))
    checks.append(("p1", result["p1"][tail], band * dp, "MPa"))
    checks.append(("p2", result["p2"][tail], band * dp, "MPa"))
    if act.controller.uses_spool:
        checks.append(("spool", result["valve_s1"][tail], band * act.spool.max_stroke, "mm"))
    else:
        amax = act.independent_valves.resolved(act.spool)
        for i, v in enumerate(("s1", "r1", "s2", "r2")):
            checks.append((f"valve {v}", result[f"valve_{v}"][tail], band * amax[i], "mm^2"))
    oscillating = False
    scale = {"mm": 1e3, "MPa": 1e-6, "mm^2": 1e6}
    for name, y, lim, unit in checks:
        ptp, osc = _swing(np.asarray(y, dtype=float), lim)
        if ptp > lim:
            what = "oscillates" if osc else "still moves"
            reasons.append(f"{name} {what} by {ptp * scale[unit]:.3g} {unit} peak to peak in the last "
                           f"{100 * window:.0f} % of the run (band {lim * scale[unit]:.3g} {unit})")
            oscillating |= osc
    return SettlingInfo(not reasons, oscillating, "; ".join(reasons))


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
        NaN without travel limits). NaN for an absent accumulator.
    """
    out: dict[str, float] = {}
    for i, acc in ((1, result.actuator.accumulator_1), (2, result.actuator.accumulator_2)):
        if acc is None:
            out[f"accumulator_travel_{i}"] = out[f"accumulator_travel_fraction_{i}"] = math.nan
            continue
        xa = result[f"xa{i}"]
        lo = 0.0 if acc.travel_min is None else acc.travel_min
        used = float(np.max(xa)) - lo
        out[f"accumulator_travel_{i}"] = used
        span = None if acc.travel_max is None or acc.travel_min is None else acc.travel_max - acc.travel_min
        out[f"accumulator_travel_fraction_{i}"] = used / span if span else math.nan
    return out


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
        pressures, energies, accumulator travel (:func:`accumulator_travel`) and
        ``settled`` (1.0 if :func:`settling` finds the response at rest by the end, else 0.0).
    """
    out: dict[str, float] = {}
    if isinstance(result.experiment, Disturbance):
        out["max_disturbance_force"] = max_disturbance_force(result)
        out["max_disturbance_force_load"] = max_disturbance_force(result, "force_load")
        out["max_force_change_after_start"] = max_disturbance_force(result, window="all")
    else:
        out.update(asdict(step_info(result)))
    p1, p2 = peak_pressures(result)
    out["peak_pressure_1"] = p1
    out["peak_pressure_2"] = p2
    out.update(energy(result))
    out.update(accumulator_travel(result))
    out["settled"] = 1.0 if settling(result).settled else 0.0
    return out
