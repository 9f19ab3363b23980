"""Where each fitted run starts: the model's rest state, or the state measured in the data's first samples.

Three modes (:data:`INITIAL_MODES`):

``"steady"``
    At rest, holding the initial commands (``[initial] mode = "steady"``), with the
    piston's configured position replaced by the mean measured position of the first
    samples. Right for a response recorded from rest, and noise-free: the rest state
    comes from the model at every trial point, so no start transient appears that the
    parameters would have to explain. :func:`start_warnings` says when the data
    contradict it.
``"data"``
    From the state measured in the first samples (``[initial] mode = "given"``):
    position, and where measured velocity and chamber pressures (each the value at
    ``t = 0`` of a straight line fitted to the first samples, so a start in steady
    motion is not biased); an unmeasured velocity is the slope of that position
    line, unmeasured pressures those of the model's rest state at the measured
    position. The remaining states take their value at rest given these:
    accumulators where their springs balance the start pressures, each valve at the
    opening its controller commands in that state, the integrator at zero. The
    measured values are only the first guess: the fit refines them together with
    the parameters (one offset per measured state and data set, :func:`start_coordinates`),
    so the noise of the first samples is not mistaken for dynamics and the
    intervals include the uncertainty of the start.
``"config"``
    Whatever the configuration says (its ``[initial]`` table and
    ``piston.initial_position``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..actuator import Actuator
from ..components import InitialState
from ..errors import SteadyStateError
from ..experiments import Experiment
from .data import DataError, MeasuredData, noise_level
from .params import FitError, FreeParameter

__all__ = ["INITIAL_MODES", "MeasuredStart", "measured_start", "start_coordinates", "start_from", "start_at_rest",
           "start_warnings"]

INITIAL_MODES = ("steady", "data", "config")
#: Channels whose measured start value sets a state of the model.
STATE_CHANNELS = ("x", "v", "p1", "p2")
#: A measured start further than this many standard errors from the model's rest
#: state is reported (5: about one false alarm in 1.7 million per channel for white noise).
START_TOLERANCE = 5.0
#: The fitted start may move this many standard errors from the line through the first samples.
START_RANGE = 20.0
#: Smallest standard error of a start state (noise-free data) [m, m/s, Pa].
START_ERROR_FLOOR = {"x": 1e-9, "v": 1e-6, "p1": 1.0, "p2": 1.0}


@dataclass(frozen=True)
class MeasuredStart:
    """The state at ``t = 0`` estimated from a data set's first samples [SI].

    Attributes
    ----------
    values : dict of str to float
        Value at ``t = 0`` of each measured state channel (``x``, ``v``, ``p1``, ``p2``).
    slopes : dict of str to float
        Their rate of change over the first samples [unit/s].
    samples : int
        Samples the estimates use.
    errors : dict of str to float
        Standard error of each start state (``x``, ``v``, ``p1``, ``p2`` when measured;
        ``v`` from the position's slope when velocity is not measured), from the
        channels' noise levels.
    """

    values: dict[str, float]
    slopes: dict[str, float]
    samples: int
    errors: dict[str, float] = field(default_factory=dict)

    def state(self, lags: dict[str, float], offsets: dict[str, float] | None = None) -> dict[str, float]:
        """The model state at ``t = 0``: each sensor reading advanced by its lag.

        A first-order sensor of time constant ``tau`` following a signal that changes
        at rate ``r`` reads ``tau r`` behind it (for the position, ``r`` is the start
        velocity).

        Parameters
        ----------
        lags : dict
            Sensor time constants by channel [s].
        offsets : dict, optional
            Added to the readings at ``t = 0`` (to the velocity for ``"v"``), e.g. the
            fitted corrections of :func:`start_coordinates` [SI].
        """
        d = offsets or {}
        if "v" in self.values:
            v = self.values["v"] + lags.get("v", 0.0) * self.slopes["v"]
        else:
            v = self.slopes["x"]
        out = {"v": v + d.get("v", 0.0)}
        for c, val in self.values.items():
            if c != "v":
                out[c] = val + d.get(c, 0.0) + lags.get(c, 0.0) * (out["v"] if c == "x" else self.slopes[c])
        return out


def _window(data: MeasuredData, samples: int) -> int:
    """The first samples that describe the start: not past a command change after the second sample."""
    n = min(samples, data.time.size)
    cmd = data.channels.get("x_command")
    if cmd is not None:
        moved = np.nonzero(cmd != cmd[0])[0]
        if moved.size and moved[0] >= 2:  # a command that changes from the first sample on does not cut it
            n = min(n, int(moved[0]))
    return n


def measured_start(data: MeasuredData, samples: int = 5) -> MeasuredStart:
    """Value at ``t = 0`` and slope of each measured state channel, by a line through the first samples.

    Parameters
    ----------
    data : MeasuredData
        The measurements (calibrated, SI).
    samples : int
        Use at most this many samples; fewer when the position command changes
        within them (after the second sample), as the response then bends.

    Returns
    -------
    MeasuredStart

    Raises
    ------
    DataError
        No position channel, or a start pressure that is not an absolute pressure.
    """
    if "x" not in data.channels:
        raise DataError(f"{data.name}: column 'x': missing; needed for the initial state from the data")
    if samples < 1:
        raise FitError(f"initial samples must be >= 1, got {samples}")
    n = _window(data, samples)
    t = data.time[:n]
    values: dict[str, float] = {}
    slopes: dict[str, float] = {}
    errors: dict[str, float] = {}
    # standard errors of a straight line's value at t = 0 and slope, for white noise
    sxx = float(np.sum((t - t.mean()) ** 2))
    h = float(data.time[1] - data.time[0]) if data.time.size > 1 else 1.0
    for c in STATE_CHANNELS:
        if c not in data.channels:
            continue
        y = data.channels[c][:n]
        sigma = noise_level(data.channels[c])
        if n >= 2:
            slope, icpt = np.polyfit(t, y, 1)
            se_value = sigma * math.sqrt(1.0 / n + t.mean() ** 2 / sxx)
            se_slope = sigma / math.sqrt(sxx)
        else:  # one sample: no slope; a velocity of one noise level per sample is plausible
            slope, icpt = 0.0, y[0]
            se_value, se_slope = sigma, sigma / h
        values[c], slopes[c] = float(icpt), float(slope)
        errors[c] = max(se_value, START_ERROR_FLOOR[c])
        if c == "x" and "v" not in data.channels:
            errors["v"] = max(se_slope, START_ERROR_FLOOR["v"])
    for c in ("p1", "p2"):
        if c in values and not values[c] > 0.0:
            raise DataError(f"{data.name}: column {c!r}, row 1: the pressure at t = 0 is {values[c]:.6g} Pa, not an "
                            "absolute pressure (> 0); give gauge readings an offset (sidecar [calibration])")
    return MeasuredStart(values=values, slopes=slopes, samples=n, errors=errors)


def start_coordinates(start: MeasuredStart) -> list[FreeParameter]:
    """Corrections to a measured start that a fit estimates with the parameters.

    One offset per start state (key ``start.x``, ``start.v``, ``start.p1``,
    ``start.p2``), starting at 0 and bounded by :data:`START_RANGE` standard errors
    of the line through the first samples.

    Parameters
    ----------
    start : MeasuredStart
        The measured start of one data set.

    Returns
    -------
    list of FreeParameter
        Not shared (one data set's own start).
    """
    return [FreeParameter(f"start.{c}", -START_RANGE * se, START_RANGE * se, 0.0, shared=False)
            for c, se in start.errors.items()]


def start_at_rest(act: Actuator, data: MeasuredData, samples: int = 5) -> Actuator:
    """The actuator starting at rest at the measured first position (mode ``"steady"``).

    Parameters
    ----------
    act : Actuator
        The configuration.
    data : MeasuredData
        The measurements.
    samples : int
        The position is the mean of at most this many first samples, before the
        position command moves.
    """
    x0 = _inside_stroke(act, data, data.initial_position(samples))
    return act.replace(initial=InitialState()).with_values(**{"piston.initial_position": x0})


#: A measured start beyond a stroke end by at most this many noise levels of ``x`` is taken as on the end.
STOP_NOISE = 3.0


def _inside_stroke(act: Actuator, data: MeasuredData, x0: float) -> float:
    """``x0``, or the stroke end it lies beyond by no more than the position noise (a cylinder resting on
    its stop, read with noise); further out it is refused."""
    half = 0.5 * act.piston.stroke
    if -half <= x0 <= half:
        return x0
    slack = STOP_NOISE * noise_level(data.channels["x"])
    if abs(x0) - half <= slack:
        return math.copysign(half, x0)
    raise DataError(f"{data.name}: column 'x', row 1: initial position {x0:.6g} m lies outside the stroke "
                    f"(±{half:.6g} m, by more than {STOP_NOISE:g} noise levels of x, {slack:.3g} m)")


def _rest_pressures(act: Actuator, exp: Experiment) -> tuple[float, float]:
    from ..model import layout as L
    from ..model.assembly import assemble

    try:
        y = assemble(act.replace(initial=InitialState()), exp).y0
    except SteadyStateError as exc:
        raise SteadyStateError(f"the start pressures are not measured and come from the rest state: {exc}") from None
    return float(y[L.P1]), float(y[L.P2])


def _valve_targets(act: Actuator, exp: Experiment) -> InitialState:
    """``act.initial`` with each valve at the opening its controller commands in that state."""
    from ..model import layout as L
    from ..model.assembly import assemble
    from ..model.rhs import evaluate

    asm = assemble(act, exp)
    y = asm.y0.copy()
    dy = np.zeros_like(y)
    evaluate(0.0, y, asm.params, asm.table, 0.0, dy, np.zeros(L.N_OUTPUTS_MAX), False)
    sv = act.servovalve
    # first order: dy = (target - y) / tau; second order at zero rate: dy' = wn^2 (target - y)
    if sv.order == 1:
        target = y[L.U0:L.U0 + 4] + sv.time_constant * dy[L.U0:L.U0 + 4]
    else:
        target = y[L.U0:L.U0 + 4] + dy[L.UD0:L.UD0 + 4] / sv.natural_frequency**2
    ini = act.initial
    if act.controller.uses_spool:
        return dataclasses.replace(ini, spool_position=float(target[0]))
    a = [max(float(v), 0.0) for v in target]
    return dataclasses.replace(ini, area_s1=a[0], area_r1=a[1], area_s2=a[2], area_r2=a[3])


def start_from(act: Actuator, exp: Experiment, start: MeasuredStart, data: MeasuredData,
               lags: dict[str, float], offsets: dict[str, float] | None = None) -> Actuator:
    """The actuator starting from the measured state (mode ``"data"``), the rest completed at rest.

    Parameters
    ----------
    act : Actuator
        The configuration (with the trial parameter values).
    exp : Experiment
        The experiment of the run.
    start : MeasuredStart
        The measured start.
    data : MeasuredData
        The measurements (for messages).
    lags : dict
        Sensor time constants by channel [s] (a lagging sensor reads behind the state).
    offsets : dict, optional
        Corrections to the measured start (:meth:`MeasuredStart.state`) [SI].

    Returns
    -------
    Actuator
        With ``[initial] mode = "given"`` and ``piston.initial_position`` at the start position.
    """
    s = start.state(lags, offsets)
    x0 = _inside_stroke(act, data, s["x"])
    act = act.with_values(**{"piston.initial_position": x0})
    p1, p2 = s.get("p1"), s.get("p2")
    if p1 is None or p2 is None:
        r1, r2 = _rest_pressures(act, exp)
        p1, p2 = (r1 if p1 is None else p1), (r2 if p2 is None else p2)
    for c, p in (("p1", p1), ("p2", p2)):
        if not p > 0.0:
            raise DataError(f"{data.name}: column {c!r}, row 1: the start pressure corrected for the sensor lag is "
                            f"{p:.6g} Pa, not an absolute pressure")
    act = act.replace(initial=InitialState(mode="given", position=x0, velocity=s["v"], p1=p1, p2=p2))
    return act.replace(initial=_valve_targets(act, exp))


def start_warnings(label: str, data: MeasuredData, samples: int, simulated: dict[str, float]) -> list[str]:
    """Where the data contradict a start at rest: the first samples against the model's rest state.

    Parameters
    ----------
    label : str
        The data set.
    data : MeasuredData
        The measurements.
    samples : int
        First samples compared (fewer when the position command changes within them).
    simulated : dict
        The fitted model's values at ``t = 0`` by channel (as its sensors read them).

    Returns
    -------
    list of str
        One warning per kind of contradiction (none when the data agree with a start at rest).
    """
    n = _window(data, samples)
    out: list[str] = []
    far: list[str] = []
    for c, sim in simulated.items():
        if c not in STATE_CHANNELS:
            continue
        mean = float(np.mean(data.channels[c][:n]))
        se = noise_level(data.channels[c]) / math.sqrt(n)
        if se > 0 and abs(mean - sim) > START_TOLERANCE * se:
            far.append(f"{c} {mean:.6g} measured, {sim:.6g} at rest ({abs(mean - sim) / se:.0f} standard errors)")
    if far:
        out.append(f"{label}: the data do not start at the fitted model's rest state (mean of the first {n} "
                   f"samples, SI units: {'; '.join(far)}): if the rig was not at rest, start from the measured "
                   "state (--initial data)")
    if n >= 3 and "x" in data.channels:
        t = data.time[:n]
        slope = float(np.polyfit(t, data.channels["x"][:n], 1)[0])
        se = noise_level(data.channels["x"]) / math.sqrt(float(np.sum((t - t.mean()) ** 2)))
        if se > 0 and abs(slope) > START_TOLERANCE * se:
            out.append(f"{label}: the position moves during the first {n} samples ({slope:.4g} m/s, "
                       f"{abs(slope) / se:.0f} standard errors): the rig was not at rest; start from the measured "
                       "state (--initial data)")
    return out
