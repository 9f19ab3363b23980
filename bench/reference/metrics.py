"""The reference's own metrics, from its own trajectories.

Definitions, as documented by hydroact (``hydroact.metrics`` docstrings, README):

- **step** (``Step``; a ``SquareWave``'s first half period): the commanded change is
  the final position command minus the initial position ``x(0)``; progress
  ``y = (x - x(0)) / change`` (so a negative step counts the same way). Rise time:
  from the first time ``y`` reaches 10 % to the first time it reaches 90 %, both
  searched from the step time on and located by linear interpolation between
  samples. Overshoot: ``max(y) - 1`` after the step, in %, 0 if none. Peak time: the
  time of that maximum after the step time. Settling time: 2 % band, the first
  output sample after the last one outside the band, from the step time (0 if never
  outside, NaN if still outside at the end). Steady-state error: final command minus
  final position. NaN where a level is never reached.
- **disturbance** (``Disturbance``): ``max |F(t) - F(t0)|`` over the pulse
  ``t0 <= t <= t0 + T`` (``F(t0)`` by linear interpolation), for the hydraulic force on
  the piston (``max_disturbance_force``) and the rod force on the load
  (``..._load``), and over ``t >= t0`` to the end (``max_force_change_after_start``).
- **peak pressures**: the largest absolute pressure in each chamber.
- **energies**: gauge supply pressure times supply flow, and each valve's drop times
  its flow, integrated over the run (final minus initial value of the quadrature).
- **accumulator travel**: the largest displacement from the lower travel limit (0 without
  one), and that over the full travel (NaN without both limits); NaN when absent. A gas
  accumulator: the largest fluid volume taken in (from its seat, m^3) and that over its
  fluid volume limit.
- **stops**: the time each accumulator spends above its upper travel limit (NaN when
  absent, 0 without the limit; a gas accumulator's: its fluid volume limit) and the piston beyond either end of its stroke; each
  output interval counts up to the crossing, located by linear interpolation.
- **low pressures**: the lowest pressure in each chamber, and the time the chambers
  spend below the vapour pressure + 0.1 MPa (both chambers' times added), as above.
- **settled** (1.0 / 0.0): in the last quarter of the run (a square wave: of its first
  half period) the peak-to-peak of the position stays within 2 % of the commanded change,
  of each chamber pressure within 2 % of the supply-return range, of the spool within 2 %
  of its stroke (fixed area) or of each valve within 2 % of its maximum area (independent).
"""

from __future__ import annotations

import math

import numpy as np

from hydroact.experiments import Disturbance, SquareWave, Step

from .hardware import gas, is_gas


def first_crossing(t: np.ndarray, y: np.ndarray, level: float, k0: int) -> float:
    """First time at or after sample ``k0`` at which ``y`` reaches ``level`` (interpolated); NaN if never."""
    hits = np.flatnonzero(y[k0:] >= level)
    if hits.size == 0:
        return math.nan
    i = k0 + int(hits[0])
    if i == 0 or y[i] == y[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


def step_metrics(t: np.ndarray, x: np.ndarray, x_cmd: np.ndarray, t_step: float,
                 low: float = 0.1, high: float = 0.9, band: float = 0.02) -> dict[str, float]:
    """Rise time, overshoot, settling time, steady-state error and peak time of a step response."""
    change = float(x_cmd[-1] - x[0])
    sse = float(x_cmd[-1] - x[-1])
    if change == 0.0:
        return dict(rise_time=math.nan, overshoot=math.nan, settling_time=math.nan, steady_state_error=sse,
                    peak_time=math.nan)
    y = (x - x[0]) / change
    k0 = int(np.searchsorted(t, t_step, side="left"))
    rise = first_crossing(t, y, high, k0) - first_crossing(t, y, low, k0)
    k_peak = k0 + int(np.argmax(y[k0:]))
    overshoot = 100.0 * max(float(y[k_peak]) - 1.0, 0.0)
    out = np.flatnonzero(np.abs(y[k0:] - 1.0) > band)
    if out.size == 0:
        settling = 0.0
    elif k0 + out[-1] == y.size - 1:
        settling = math.nan
    else:
        settling = float(t[k0 + out[-1] + 1] - t_step)
    return dict(rise_time=float(rise), overshoot=overshoot, settling_time=settling, steady_state_error=sse,
                peak_time=float(t[k_peak] - t_step))


def force_change(t: np.ndarray, f: np.ndarray, t0: float, t1: float) -> float:
    """``max |f(t) - f(t0)|`` over ``t0 <= t <= t1``."""
    f0 = float(np.interp(t0, t, f))
    sel = (t >= t0) & (t <= t1)
    return float(np.max(np.abs(f[sel] - f0)))


def settled(run) -> float:  # type: ignore[no-untyped-def]
    """1.0 when nothing moves beyond its 2 % band in the last quarter of the run, else 0.0."""
    act, exp, t = run.actuator, run.experiment, run.t
    end = t < 0.5 / exp.frequency if isinstance(exp, SquareWave) else np.ones(t.size, bool)
    t_end = float(t[end][-1])
    tail = end & (t >= t_end - 0.25 * (t_end - float(t[0])))
    s = act.supply
    dp = max(s.supply_pressure_1, s.supply_pressure_2) - min(s.return_pressure_1, s.return_pressure_2)
    pairs = [(run["p1"], 0.02 * dp), (run["p2"], 0.02 * dp)]
    if not isinstance(exp, Disturbance):
        change = abs(float(run["x_command"][end][-1] - run["x"][0]))
        if change > 0.0:
            pairs.append((run["x"], 0.02 * change))
    if act.controller.uses_spool:
        pairs.append((run["valve_s1"], 0.02 * act.spool.max_stroke))
    else:
        amax = act.independent_valves.resolved(act.spool)
        pairs += [(run[f"valve_{v}"], 0.02 * a) for v, a in zip(("s1", "r1", "s2", "r2"), amax)]
    return 1.0 if all(float(np.ptp(y[tail])) <= lim for y, lim in pairs) else 0.0


def travel(run) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Accumulator travel used, in metres and as a fraction of the travel."""
    out = {}
    for i in (1, 2):
        acc = getattr(run.actuator, f"accumulator_{i}")
        if acc is None:
            out[f"accumulator_travel_{i}"] = out[f"accumulator_travel_fraction_{i}"] = math.nan
            continue
        if is_gas(acc):  # fluid volume taken in from the seat [m^3], and over the fluid volume limit
            used = float(np.max(run[f"xa{i}"]))
            out[f"accumulator_travel_{i}"] = used
            out[f"accumulator_travel_fraction_{i}"] = used / gas(acc).v_max
            continue
        lo = 0.0 if acc.travel_min is None else acc.travel_min
        used = float(np.max(run[f"xa{i}"])) - lo
        out[f"accumulator_travel_{i}"] = used
        both = acc.travel_min is not None and acc.travel_max is not None
        out[f"accumulator_travel_fraction_{i}"] = used / (acc.travel_max - acc.travel_min) if both else math.nan
    return out


def time_beyond(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """Time during which ``y > level``, the crossings between samples located linearly."""
    total = 0.0
    for i in range(len(t) - 1):
        y0, y1, dt = float(y[i]), float(y[i + 1]), float(t[i + 1] - t[i])
        if y0 > level and y1 > level:
            total += dt
        elif y0 > level or y1 > level:
            tc = (level - y0) / (y1 - y0) * dt  # from t[i] to the crossing
            total += dt - tc if y1 > level else tc
    return total


def limits(run) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Stop contact, lowest pressures and cavitation time."""
    act, t = run.actuator, run.t
    out = {}
    for i in (1, 2):
        acc = getattr(act, f"accumulator_{i}")
        top = None if acc is None else gas(acc).v_max if is_gas(acc) else acc.travel_max
        out[f"accumulator_stop_time_{i}"] = (math.nan if acc is None else 0.0 if top is None
                                             else time_beyond(t, run[f"xa{i}"], top))
    half = act.piston.stroke / 2
    out["piston_stop_time"] = time_beyond(t, run["x"], half) + time_beyond(t, -run["x"], half)
    out["min_pressure_1"] = float(np.min(run["p1"]))
    out["min_pressure_2"] = float(np.min(run["p2"]))
    floor = act.fluid.vapour_pressure + 1e5
    out["cavitation_time"] = time_beyond(t, -run["p1"], -floor) + time_beyond(t, -run["p2"], -floor)
    return out


def metrics(run) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """All metrics that apply to ``run``'s experiment, keyed as hydroact's ``Result.metrics()``."""
    exp, t = run.experiment, run.t
    out: dict[str, float] = {}
    if isinstance(exp, Disturbance):
        t0, t1 = exp.start_time, exp.start_time + exp.pulse_duration
        out["max_disturbance_force"] = force_change(t, run["force_actuator"], t0, t1)
        out["max_disturbance_force_load"] = force_change(t, run["force_load"], t0, t1)
        out["max_force_change_after_start"] = force_change(t, run["force_actuator"], t0, math.inf)
    else:
        keep = t < 0.5 / exp.frequency if isinstance(exp, SquareWave) else slice(None)
        t_step = exp.start_time if isinstance(exp, Step) else 0.0
        out.update(step_metrics(t[keep], run["x"][keep], run["x_command"][keep], t_step))
    out["peak_pressure_1"] = float(np.max(run["p1"]))
    out["peak_pressure_2"] = float(np.max(run["p2"]))
    q = run["energy_supply"]
    out["energy_supply"] = float(q[-1] - q[0])
    for v in ("s1", "r1", "s2", "r2"):
        q = run[f"energy_throttle_{v}"]
        out[f"energy_throttle_{v}"] = float(q[-1] - q[0])
    reliefs = [n for n in ("energy_relief_1", "energy_relief_2", "energy_relief_supply") if n in run.states]
    for n in (*reliefs, "energy_pump"):
        if n in run.states:
            q = run[n]
            out[n] = float(q[-1] - q[0])
    # a relief throttles its flow as a metering valve does: its loss counts in the throttling total
    out["energy_throttle_total"] = sum(out[f"energy_throttle_{v}"] for v in ("s1", "r1", "s2", "r2")) + sum(
        out[n] for n in reliefs)
    out.update(travel(run))
    out.update(limits(run))
    out["settled"] = settled(run)
    return out
