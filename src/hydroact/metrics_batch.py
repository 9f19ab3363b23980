"""The metrics of :func:`hydroact.metrics.summary` in compiled code, for batches of runs.

:func:`batch_summaries` reads the state arrays of many runs on one time grid under one
experiment (shape ``(n_runs, n_times, n_states)``) and returns the same dict of arrays as
:func:`hydroact.metrics.summaries`: the same definitions and, operation for operation, the
same floating-point arithmetic, without per-run :class:`~hydroact.result.Result` objects.
The outputs the metrics read (position command, actuator and rod forces) are evaluated
from the states with the model's own compiled expressions (:mod:`hydroact.model.rhs`).

:func:`integrate_and_measure` is the integrator's batch loop
(:func:`hydroact.solver.rodas.integrate_batch`) with the metrics of each run computed right
after its integration, while its states are still in the core's cache; it releases the
GIL, so Python can prepare the next batch meanwhile. :func:`hydroact.simulate_batch` runs
it for ``output="metrics"`` and ``"both"``.

The runs are measured on their metric grid (:func:`hydroact.metrics.metric_times`), as
:func:`hydroact.metrics.summary` measures a :class:`~hydroact.result.Result`. Time grids the
compiled metrics do not cover (a disturbance pulse with no sample inside it) get ``None``
from :func:`grid_plan`; callers then use :mod:`hydroact.metrics`.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit, prange

from .experiments import Disturbance, Experiment, SquareWave, Step
from .metrics import (
    _BAND,
    _HIGH,
    _LOW,
    CAVITATION_MARGIN,
    HARDWARE_ENERGIES,
    NOISE_FACTOR,
    SETTLING_BAND,
    SETTLING_DECAY,
    SETTLING_WINDOW,
)
from .model import layout as L
from .model.layout import E_SUPPLY, P1, P2, U0, XA1, XA2, V, X
from .model.rhs import commands, mechanics
from .solver import rodas

__all__ = ["N_COLUMNS", "batch_summaries", "grid_plan", "integrate_and_measure", "measure_run", "metric_names",
           "segment_midpoints", "to_dict"]

_STEP_KEYS = ("rise_time", "overshoot", "settling_time", "steady_state_error", "peak_time")
_DISTURBANCE_KEYS = ("max_disturbance_force", "max_disturbance_force_load", "max_force_change_after_start")
_COMMON_KEYS = ("peak_pressure_1", "peak_pressure_2", "energy_supply", "energy_throttle_s1", "energy_throttle_r1",
                "energy_throttle_s2", "energy_throttle_r2", "energy_throttle_total", "accumulator_travel_1",
                "accumulator_travel_fraction_1", "accumulator_travel_2", "accumulator_travel_fraction_2",
                "accumulator_stop_time_1", "accumulator_stop_time_2", "piston_stop_time", "min_pressure_1",
                "min_pressure_2", "cavitation_time", "settled")
_HEAD = len(_STEP_KEYS)
#: The optional hardware's energies (:data:`hydroact.metrics.HARDWARE_ENERGIES`), in columns after the common ones
_HW_KEYS = tuple(k for k, _ in HARDWARE_ENERGIES)
_HW0 = _HEAD + len(_COMMON_KEYS)
#: where each hardware energy's quadrature is found: (block slot, offset of the state index in the block)
_HW_SLOTS = ((L.K_RELIEF1, L.R_E_STATE), (L.K_RELIEF2, L.R_E_STATE), (L.K_RELIEFS, L.R_E_STATE),
             (L.K_PUMP, L.PU_E_STATE))
#: Columns of the compiled metrics table: the experiment's own metrics (5 slots), the common ones, the hardware's.
N_COLUMNS = _HW0 + len(_HW_KEYS)

# the grid plan: constants of one time grid and experiment, shared by every run
_G_KIND, _G_NKEEP, _G_K0, _G_TSTEP, _G_TAIL0, _G_J0, _G_TD, _G_EXACT0, _G_IA, _G_IB = range(10)
_G_LOW, _G_HIGH, _G_BAND, _G_SBAND, _G_PRIOR0, _G_DECAY = range(10, 16)
_N_GRID = 16
_KIND_STEP, _KIND_DISTURBANCE = 0.0, 1.0

_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


def metric_names(experiment: Experiment, hardware: Sequence[str] = ()) -> tuple[str, ...]:
    """The keys of :func:`hydroact.metrics.summary` for ``experiment``, in its order.

    Parameters
    ----------
    experiment : Experiment
        The experiment of the runs.
    hardware : sequence of str
        The hardware energies the runs carry (:func:`hydroact.metrics.hardware_energy_keys`).

    Returns
    -------
    tuple of str
    """
    return tuple(k for k, _ in _keyed_columns(experiment, hardware))


def _keyed_columns(experiment: Experiment, hardware: Sequence[str]) -> list[tuple[str, int]]:
    """(key, table column) in the order of :func:`hydroact.metrics.summary`: the hardware energies follow
    ``energy_throttle_total``, as :func:`hydroact.metrics.energy` puts them."""
    head = _DISTURBANCE_KEYS if isinstance(experiment, Disturbance) else _STEP_KEYS
    out = [(k, c) for c, k in enumerate(head)]
    for c, k in enumerate(_COMMON_KEYS, start=_HEAD):
        out.append((k, c))
        if k == "energy_throttle_total":
            out.extend((h, _HW0 + _HW_KEYS.index(h)) for h in _HW_KEYS if h in hardware)
    return out


def grid_plan(experiment: Experiment, times: np.ndarray) -> np.ndarray | None:
    """Constants of the metrics for one experiment and output grid, as :mod:`hydroact.metrics` derives them.

    Parameters
    ----------
    experiment : Experiment
        The experiment.
    times : ndarray
        Its output grid [s], increasing.

    Returns
    -------
    ndarray or None
        The plan the compiled metrics read; ``None`` where they do not apply (a
        disturbance pulse without an output sample inside it).
    """
    t = np.asarray(times, dtype=float)
    g = np.zeros(_N_GRID)
    keep = np.ones(t.size, dtype=bool)
    if isinstance(experiment, SquareWave):
        keep = t < 0.5 / experiment.frequency  # the first half period, as metrics.step_info and settling
    n_keep = int(keep.sum())
    if n_keep == 0 or not keep[:n_keep].all():
        return None
    t_end = float(t[keep][-1])
    span = SETTLING_WINDOW * (t_end - float(t[0]))
    tail = keep & (t >= t_end - span)
    g[_G_NKEEP] = n_keep
    g[_G_TAIL0] = int(np.argmax(tail))
    g[_G_PRIOR0] = int(np.argmax(keep & (t >= t_end - 2.0 * span)))  # W1 runs from here to the tail
    g[_G_DECAY] = SETTLING_DECAY
    g[_G_LOW], g[_G_HIGH], g[_G_BAND], g[_G_SBAND] = _LOW, _HIGH, _BAND, SETTLING_BAND
    if isinstance(experiment, Disturbance):
        t0 = experiment.start_time
        g[_G_KIND], g[_G_TD] = _KIND_DISTURBANCE, t0
        # np.interp(t0, t, f): f[j] at a node (or beyond the ends), else the slope form
        j = int(np.searchsorted(t, t0, side="right")) - 1
        exact = j < 0 or j >= t.size - 1 or t[j] == t0
        g[_G_J0], g[_G_EXACT0] = min(max(j, 0), t.size - 1), float(exact)
        g[_G_IA] = int(np.searchsorted(t, t0, side="left"))  # first sample with t >= t0
        g[_G_IB] = int(np.searchsorted(t, t0 + experiment.pulse_duration, side="right"))  # last with t <= end, +1
        if g[_G_IB] <= g[_G_IA]:
            return None
    else:
        g[_G_KIND] = _KIND_STEP
        g[_G_TSTEP] = float(experiment.start_time) if isinstance(experiment, Step) else 0.0
        g[_G_K0] = int(np.searchsorted(t[:n_keep], g[_G_TSTEP]))
        if g[_G_K0] >= n_keep:
            return None
    return g


@njit(**_JIT)
def _colmax(y, c, lo, hi):
    """``np.max(y[lo:hi, c])`` (NaN if any is NaN)."""
    m = y[lo, c]
    for i in range(lo + 1, hi):
        v = y[i, c]
        if v > m or v != v:
            m = v
            if v != v:
                break
    return m


@njit(**_JIT)
def _ptp(y, c, lo, hi):
    """``np.ptp(y[lo:hi, c])`` (NaN if any is NaN)."""
    mx = y[lo, c]
    mn = mx
    for i in range(lo + 1, hi):
        v = y[i, c]
        if v != v:
            return v
        if v > mx:
            mx = v
        if v < mn:
            mn = v
    return mx - mn


@njit(**_JIT)
def _crossing(y, t, x0, s, size, level, start, stop):
    """:func:`hydroact.metrics._crossing` of the normalised progress ``s (x - x0) / size``."""
    for i in range(start, stop):
        yi = s * (y[i, X] - x0) / size
        if yi >= level:
            if i == 0:
                return t[0]
            prev = i - 1
            y0 = s * (y[prev, X] - x0) / size
            w = 0.0 if yi == y0 else (level - y0) / (yi - y0)
            return t[prev] + w * (t[i] - t[prev])
    return math.nan


@njit(**_JIT)
def _step(y, t, xd, g, out):
    """:class:`~hydroact.metrics.StepInfo` fields into ``out[0:5]``; ``xd`` is the last kept position command."""
    n_keep = int(g[_G_NKEEP])
    k0 = int(g[_G_K0])
    t_step = g[_G_TSTEP]
    x0 = y[0, X]
    step = xd - x0
    out[3] = xd - y[n_keep - 1, X]
    if step == 0.0:
        return
    s = np.sign(step)
    size = abs(step)
    out[0] = (_crossing(y, t, x0, s, size, g[_G_HIGH], k0, n_keep)
              - _crossing(y, t, x0, s, size, g[_G_LOW], k0, n_keep))
    ipk = k0  # first maximum (first NaN), as np.argmax
    best = s * (y[k0, X] - x0) / size
    if best == best:
        for i in range(k0 + 1, n_keep):
            v = s * (y[i, X] - x0) / size
            if v != v:
                ipk = i
                break
            if v > best:
                best = v
                ipk = i
    over = s * (y[ipk, X] - x0) / size - 1.0
    out[1] = (over if over > 0.0 else 0.0) * 100.0  # np.fmax(0, over): NaN gives 0
    last = -1  # last sample outside the band
    for i in range(n_keep - 1, k0 - 1, -1):
        if abs(s * (y[i, X] - x0) / size - 1.0) > g[_G_BAND]:
            last = i
            break
    if last < 0:
        out[2] = 0.0
    elif last == n_keep - 1:
        out[2] = math.nan
    else:  # where it enters the band for good, as metrics._step_arrays
        d0 = abs(s * (y[last, X] - x0) / size - 1.0) - g[_G_BAND]
        d1 = abs(s * (y[last + 1, X] - x0) / size - 1.0) - g[_G_BAND]
        w = d0 / (d0 - d1) if d0 > d1 else 0.0
        out[2] = t[last] + w * (t[last + 1] - t[last]) - t_step
    if out[1] > 0.0:
        out[4] = t[ipk] - t_step


@njit(**_JIT)
def _turning(y, c, lo, hi, limit):
    """:func:`hydroact.metrics._extrema` and :func:`~hydroact.metrics._swing` of ``y[lo:hi, c]``: (count, swing)."""
    count = 0
    swing = 0.0
    last = 0.0
    ext = 0.0
    direction = 0
    anchor = y[lo, c]
    for i in range(lo + 1, hi):
        v = y[i, c]
        d = v - anchor
        turned = False
        if direction >= 0 and d < -limit:
            turned = direction > 0
            ext = anchor
            direction = -1
            anchor = v
        elif direction <= 0 and d > limit:
            turned = direction < 0
            ext = anchor
            direction = 1
            anchor = v
        elif (direction > 0 and v > anchor) or (direction < 0 and v < anchor):
            anchor = v
        if turned:
            if count > 0 and abs(ext - last) > swing:
                swing = abs(ext - last)
            last = ext
            count += 1
    return count, swing


@njit(**_JIT)
def _unsettled(y, c, g, lim, floor):
    """:func:`hydroact.metrics.settling`'s two rules on state column ``c`` (band ``lim``, noise floor ``floor``)."""
    n_keep = int(g[_G_NKEEP])
    tail0 = int(g[_G_TAIL0])
    ptp = _ptp(y, c, tail0, n_keep)
    if ptp > lim:
        return True
    if not ptp > min(lim, floor):
        return False
    count, a2 = _turning(y, c, tail0, n_keep, floor)
    if count < 3:
        return False
    prior0 = int(g[_G_PRIOR0])
    a1 = _ptp(y, c, prior0, tail0) if tail0 > prior0 else 0.0
    return a2 >= g[_G_DECAY] * a1


@njit(**_JIT)
def _forces(y, p, t, i):
    f_hyd, _, _, _, f_load = mechanics(t[i], y[i, X], y[i, V], y[i, P1], y[i, P2], p)
    return f_hyd, f_load


@njit(**_JIT)
def _disturbance(y, p, t, g, out):
    """:func:`hydroact.metrics.max_disturbance_force` (pulse, rod force, whole run) into ``out[0:3]``."""
    j = int(g[_G_J0])
    fa0, fl0 = _forces(y, p, t, j)
    if g[_G_EXACT0] == 0.0:  # np.interp's slope form between nodes j and j + 1
        fa1, fl1 = _forces(y, p, t, j + 1)
        dt = t[j + 1] - t[j]
        fa0 = (fa1 - fa0) / dt * (g[_G_TD] - t[j]) + fa0
        fl0 = (fl1 - fl0) / dt * (g[_G_TD] - t[j]) + fl0
    ib = int(g[_G_IB])
    ma = ml = mall = -1.0
    nan_a = nan_l = nan_all = False
    for i in range(int(g[_G_IA]), t.size):
        fa, fl = _forces(y, p, t, i)
        da = abs(fa - fa0)
        if da != da:
            nan_all = True
        elif da > mall:
            mall = da
        if i < ib:
            dl = abs(fl - fl0)
            if da != da:
                nan_a = True
            elif da > ma:
                ma = da
            if dl != dl:
                nan_l = True
            elif dl > ml:
                ml = dl
    out[0] = math.nan if nan_a else ma
    out[1] = math.nan if nan_l else ml
    out[2] = math.nan if nan_all else mall


@njit(**_JIT)
def _travel(y, p, k, c, n, out, j):
    """Accumulator travel and its fraction (block ``k`` of ``p``, state column ``c``) into ``out[j:j+2]``."""
    if p[k + L.A_PRESENT] == 0.0:
        return
    tmin = p[k + L.A_MIN]
    tmax = p[k + L.A_MAX]
    used = _colmax(y, c, 0, n) - (0.0 if tmin == -np.inf else tmin)
    out[j] = used
    if tmin != -np.inf and tmax != np.inf:
        out[j + 1] = used / (tmax - tmin)


@njit(**_JIT)
def _colmin(y, c, lo, hi):
    """``np.min(y[lo:hi, c])`` (NaN if any is NaN)."""
    m = y[lo, c]
    for i in range(lo + 1, hi):
        v = y[i, c]
        if v < m or v != v:
            m = v
            if v != v:
                break
    return m


@njit(**_JIT)
def _time_above(y, c, t, sign, level):
    """:func:`hydroact.metrics.time_above` of ``sign * y[:, c]`` over ``level`` (the same running sum)."""
    total = 0.0
    a = sign * y[0, c] - level
    for i in range(t.size - 1):
        b = sign * y[i + 1, c] - level
        up = a > 0.0
        down = b > 0.0
        share = 0.0
        if up and down:
            share = 1.0
        elif up:
            share = a / (a - b)
        elif down:
            share = b / (b - a)
        total += share * (t[i + 1] - t[i])
        a = b
    return total


@njit(**_JIT)
def _stops_and_cavitation(y, p, t, out, j):
    """:func:`hydroact.metrics.stop_contact` and :func:`~hydroact.metrics.pressure_extremes` into ``out[j:j+6]``."""
    if p[L.K_ACC1 + L.A_PRESENT] != 0.0:
        out[j] = _time_above(y, XA1, t, 1.0, p[L.K_ACC1 + L.A_MAX])
    if p[L.K_ACC2 + L.A_PRESENT] != 0.0:
        out[j + 1] = _time_above(y, XA2, t, 1.0, p[L.K_ACC2 + L.A_MAX])
    half = 0.5 * p[L.K_STROKE]
    out[j + 2] = _time_above(y, X, t, 1.0, half) + _time_above(y, X, t, -1.0, half)
    n = t.size
    out[j + 3] = _colmin(y, P1, 0, n)
    out[j + 4] = _colmin(y, P2, 0, n)
    floor = -(p[L.K_PVAP] + CAVITATION_MARGIN)
    out[j + 5] = _time_above(y, P1, t, -1.0, floor) + _time_above(y, P2, t, -1.0, floor)


@njit(**_JIT)
def measure_run(y, p, tab, t, mids, spool, g, floors, out):
    """The metrics of one run into ``out`` (:data:`N_COLUMNS` entries; unused ones NaN).

    ``y`` holds the run's states on the grid ``t`` (segment midpoints ``mids``), ``p`` its
    packed parameters, ``tab`` the command table, ``spool`` whether its controller moves
    a spool, ``g`` the :func:`grid_plan`, ``floors`` the noise floor of each state
    (:func:`hydroact.metrics.noise_floors`).
    """
    n = t.size
    for c in range(out.size):
        out[c] = math.nan
    n_keep = int(g[_G_NKEEP])
    band = g[_G_SBAND]
    unsettled = False
    if g[_G_KIND] == _KIND_DISTURBANCE:
        _disturbance(y, p, t, g, out)
    else:
        xd, _ = commands(t[n_keep - 1], mids[n_keep - 1], p, tab)
        _step(y, t, xd, g, out)
        change = abs(xd - y[0, X])
        unsettled |= _unsettled(y, X, g, band * change if change > 0.0 else np.inf, floors[X])
    h = _HEAD
    out[h] = _colmax(y, P1, 0, n)
    out[h + 1] = _colmax(y, P2, 0, n)
    total = 0.0
    for i in range(5):
        e = y[n - 1, E_SUPPLY + i] - y[0, E_SUPPLY + i]
        out[h + 2 + i] = e
        if i > 0:
            total += e
    for j in range(len(_HW_SLOTS)):  # the hardware's energies; the relief losses are throttling too
        k = p[_HW_SLOTS[j][0]]
        if k >= 0.0:
            c = int(p[int(k) + _HW_SLOTS[j][1]])
            e = y[n - 1, c] - y[0, c]
            out[_HW0 + j] = e
            if j < 3:
                total += e
    out[h + 7] = total
    _travel(y, p, L.K_ACC1, XA1, n, out, h + 8)
    _travel(y, p, L.K_ACC2, XA2, n, out, h + 10)
    _stops_and_cavitation(y, p, t, out, h + 12)
    dp = max(p[L.K_PS1], p[L.K_PS2]) - min(p[L.K_PR1], p[L.K_PR2])
    unsettled |= _unsettled(y, P1, g, band * dp, floors[P1])
    unsettled |= _unsettled(y, P2, g, band * dp, floors[P2])
    if spool:
        unsettled |= _unsettled(y, U0, g, band * p[L.K_XSMAX], floors[U0])
    else:
        for i in range(4):
            unsettled |= _unsettled(y, U0 + i, g, band * p[L.K_AMAX0 + i], floors[U0 + i])
    out[h + 18] = 0.0 if unsettled else 1.0


@njit(parallel=True, **_JIT)
def _measure_batch(states, rows, ps, tab, t, mids, spool, g, floors, out):
    for ii in prange(rows.size):
        r = rows[ii]
        measure_run(states[r], ps[r], tab, t, mids, spool[r], g, floors[r], out[r])


@njit(parallel=True, **_JIT)
def integrate_and_measure(ps, tab, y0s, t_out, bounds, imps, n_imp, exls, n_exl, rtol, atols, scales, h_init,
                          h_max, max_steps, order, keep, y_outs, statuses, t_lasts, y_lasts, stats, method,
                          t_metric, metric_rows, mids, spool, g, floors, metrics):
    """:func:`hydroact.solver.rodas.integrate_batch`, and :func:`measure_run` on each successful run.

    With ``keep`` the states go to ``y_outs[b]`` as there; without, each run integrates
    into a buffer of its own that is dropped after its metrics (``y_outs`` unused).
    The metrics read rows ``metric_rows`` of ``t_out``: the metric grid ``t_metric``
    (segment midpoints ``mids``). ``metrics[b]`` is NaN for a failed run.
    """
    nb = ps.shape[0]
    for ii in prange(nb):
        b = order[ii]
        if keep:
            y_out = y_outs[b]
        else:
            y_out = np.empty((t_out.size, y0s.shape[1]))
        st, tl, yl, sts = rodas.integrate(
            ps[b], tab, y0s[b], t_out, bounds, imps[b, : n_imp[b]], exls[b, : n_exl[b]], rtol, atols[b], scales[b],
            h_init, h_max, max_steps, y_out, True, method,
        )
        statuses[b] = st
        t_lasts[b] = tl
        y_lasts[b, :] = yl
        stats[b, :] = sts
        if st == rodas.SUCCESS:
            ym = np.empty((metric_rows.size, y0s.shape[1]))
            for i in range(metric_rows.size):
                ym[i, :] = y_out[metric_rows[i], :]
            measure_run(ym, ps[b], tab, t_metric, mids, spool[b], g, floors[b], metrics[b])
        else:
            metrics[b, :] = math.nan


def to_dict(table: np.ndarray, experiment: Experiment, hardware: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The compiled metrics table as :func:`hydroact.metrics.summaries` returns it (same keys, same order).

    Parameters
    ----------
    table : ndarray, shape (n_runs, N_COLUMNS)
        Rows written by :func:`measure_run`.
    experiment : Experiment
        The experiment of the runs.
    hardware : sequence of str
        The hardware energies to include (:func:`hydroact.metrics.hardware_energy_keys` of the runs).

    Returns
    -------
    dict of ndarray
    """
    return {k: np.ascontiguousarray(table[:, c]) for k, c in _keyed_columns(experiment, hardware)}


def segment_midpoints(times: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Midpoint of the segment that holds each output time (the commands' hold time) [s].

    Parameters
    ----------
    times : ndarray
        Output times [s].
    bounds : ndarray
        Segment bounds [s], from 0 to the end.

    Returns
    -------
    ndarray
    """
    seg = np.clip(np.searchsorted(bounds, times, side="right") - 1, 0, bounds.size - 2)
    return 0.5 * (bounds[seg] + bounds[seg + 1])


def batch_summaries(states: np.ndarray, params: np.ndarray, table: np.ndarray, times: np.ndarray,
                    bounds: np.ndarray, experiment: Experiment, uses_spool: Sequence[bool], atols: np.ndarray,
                    rows: Sequence[int] | None = None, hardware: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """:func:`hydroact.metrics.summaries` of runs given by their state arrays, in compiled code.

    Parameters
    ----------
    states : ndarray, shape (n_runs, n_times, n_states)
        States of each run on ``times``.
    params : ndarray, shape (n_runs, n_params)
        Packed parameters of each run (:func:`hydroact.model.assembly.pack`, with the experiment).
    table : ndarray
        The command table shared by the runs.
    times : ndarray
        Output grid [s].
    bounds : ndarray
        Segment bounds of the experiment [s].
    experiment : Experiment
        Shared by the runs.
    uses_spool : sequence of bool
        Per run: the controller moves a spool (fixed area relationships).
    atols : ndarray, shape (n_runs, n_states)
        Absolute solver tolerance of each run's states [SI]: the settling check's noise
        floors are :data:`hydroact.metrics.NOISE_FACTOR` times it.
    rows : sequence of int, optional
        Runs to measure (default all); the others get NaN.
    hardware : sequence of str
        The hardware energies to return (:func:`hydroact.metrics.hardware_energy_keys` of the runs' actuators).

    Returns
    -------
    dict of ndarray
        The keys of :func:`hydroact.metrics.summary`, each of shape ``(n_runs,)``.

    Raises
    ------
    ValueError
        Where :func:`grid_plan` finds the compiled metrics do not apply.
    """
    t = np.ascontiguousarray(times, dtype=float)
    g = grid_plan(experiment, t)
    if g is None:
        raise ValueError("the compiled metrics do not apply to this grid (use hydroact.metrics.summaries)")
    states = np.ascontiguousarray(states, dtype=float)
    nb = states.shape[0]
    idx = np.arange(nb, dtype=np.int64) if rows is None else np.asarray(rows, dtype=np.int64)
    out = np.full((nb, N_COLUMNS), math.nan)
    _measure_batch(states, idx, np.ascontiguousarray(params, dtype=float), np.ascontiguousarray(table, dtype=float),
                   t, segment_midpoints(t, np.asarray(bounds, dtype=float)), np.asarray(uses_spool, dtype=np.bool_),
                   g, NOISE_FACTOR * np.ascontiguousarray(atols, dtype=float), out)
    return to_dict(out, experiment, hardware)
