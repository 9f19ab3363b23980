"""The fitting problem: data sets, their simulated counterparts and the weighted residuals.

Each :class:`FitSet` pairs measured data with the actuator configuration of that run
(its own config differences, e.g. accumulators present or absent) and the experiment
that drove it (from the data's command column, or a given one). :class:`Problem`
maps a vector of internal parameter coordinates to the residual vector
``(simulated - measured) / sigma`` of every fitted channel of every set.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..actuator import Actuator
from ..errors import RunError
from ..experiments import CommandSeries, Experiment
from ..result import Result
from ..simulate import Rodas4, simulate, simulate_batch
from .data import COMMANDS, DataError, MeasuredData, noise_level
from .initial import INITIAL_MODES, MeasuredStart, measured_start, start_at_rest, start_from
from .params import FitError, FreeParameter, applies, set_values

__all__ = ["FitSet", "PreparedSet", "Problem", "prepare", "sensor_lag"]


@dataclass(frozen=True)
class FitSet:
    """One measured response and the configuration it was measured with.

    Parameters
    ----------
    data : MeasuredData
        The measurements.
    actuator : Actuator
        The configuration of this run (fitted keys are overwritten).
    experiment : Experiment, optional
        What drove the run; ``None`` builds a command series from the data's
        ``x_command`` column.
    channels : tuple of str, optional
        Channels to fit; default every measured channel.
    noise : mapping, optional
        Noise standard deviation per channel [SI]; channels not given are estimated
        from the data (:func:`~hydroact.fit.data.noise_level`).
    lags : mapping, optional
        Known first-order sensor time constant per channel [s]: the simulated signal
        is filtered by ``1 / (lag s + 1)`` before it is compared (a free ``lag.CHANNEL``
        key estimates it instead).
    name : str
        Label; default the data's name.
    """

    data: MeasuredData
    actuator: Actuator
    experiment: Experiment | None = None
    channels: tuple[str, ...] | None = None
    noise: Mapping[str, float] | None = None
    lags: Mapping[str, float] | None = None
    name: str = ""

    @property
    def label(self) -> str:
        """The name, or the data's name."""
        return self.name or self.data.name


@dataclass(frozen=True)
class PreparedSet:
    """A fit set ready to simulate: grid, selected samples, weights, base actuator, start."""

    label: str
    actuator: Actuator
    experiment: Experiment
    t: np.ndarray
    channels: tuple[str, ...]
    measured: dict[str, np.ndarray]
    sigma: dict[str, float]
    lags: dict[str, float]
    data: MeasuredData | None = None
    initial: str = "steady"
    start: MeasuredStart | None = None

    def configured(self, actuator: Actuator, lags: Mapping[str, float] | None = None,
                   offsets: Mapping[str, float] | None = None) -> Actuator:
        """``actuator`` (the set's, with trial values) given this set's initial state.

        Parameters
        ----------
        actuator : Actuator
            The set's actuator with the trial parameter values.
        lags : mapping, optional
            Sensor time constants by channel [s]; default the set's own.
        offsets : mapping, optional
            Corrections to the measured start by state (``x``, ``v``, ``p1``, ``p2``) [SI].
        """
        if self.start is None or self.data is None:
            return actuator
        lags = self.lags if lags is None else lags
        return start_from(actuator, self.experiment, self.start, self.data, dict(lags), dict(offsets or {}))

    def simulated(self, result: Result, lags: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """Simulated channels at the measured sample times, through the sensor lags.

        A sensor starts settled at the simulated start, or, when the run starts from
        the measured state, behind it by its time constant times the start rate.

        Parameters
        ----------
        result : Result
            A simulation of this set's experiment.
        lags : mapping, optional
            Sensor time constants by channel [s]; default the set's own.
        """
        lags = self.lags if lags is None else lags
        out = {}
        for c in self.channels:
            y = result[c]
            tau = lags.get(c, 0.0)
            if tau > 0.0:
                reading = None
                if self.start is not None and c in self.start.values:  # as MeasuredStart.state advanced it
                    reading = float(y[0]) - tau * (float(result["v"][0]) if c == "x" else self.start.slopes[c])
                y = sensor_lag(result.t, y, tau, reading)
            out[c] = np.interp(self.t, result.t, y)
        return out

    def residuals(self, result: Result, lags: Mapping[str, float] | None = None) -> np.ndarray:
        """``(simulated - measured) / sigma`` over all channels, concatenated.

        Parameters
        ----------
        result : Result
            A simulation of this set's experiment.
        lags : mapping, optional
            Sensor time constants by channel [s]; default the set's own.
        """
        sim = self.simulated(result, lags)
        return np.concatenate([(sim[c] - self.measured[c]) / self.sigma[c] for c in self.channels])


def sensor_lag(t: np.ndarray, y: np.ndarray, tau: float, start: float | None = None) -> np.ndarray:
    """A first-order sensor ``tau dy_s/dt = y - y_s``, started settled (``y_s(0) = y(0)``) or at ``start``.

    Exact for ``y`` linear between samples (first-order-hold discretisation), on a
    uniform grid.

    Parameters
    ----------
    t : ndarray
        Uniform sample times [s].
    y : ndarray
        The true signal.
    tau : float
        Time constant [s].
    start : float, optional
        The reading at ``t[0]``; default ``y[0]`` (settled).

    Returns
    -------
    ndarray
        What the sensor reads.
    """
    from scipy.signal import lfilter

    h = float(t[1] - t[0])
    a = math.exp(-h / tau)
    c = tau / h * (1.0 - a)
    b0, b1 = 1.0 - c, c - a
    # y_s[k] = a y_s[k-1] + b0 y[k] + b1 y[k-1]; the filter state fixes y_s[0] = b0 y[0] + zi
    s0 = y[0] if start is None else start
    zi = np.array([s0 - b0 * y[0]])
    out, _ = lfilter([b0, b1], [1.0, -a], y, zi=zi)
    return np.asarray(out)


def _uniform(t: np.ndarray) -> bool:
    dt = np.diff(t)
    return bool(np.max(np.abs(dt - np.median(dt))) <= 1e-3 * np.median(dt))


def _experiment(fs: FitSet, interpolation: str, oversample: int) -> Experiment:
    data = fs.data
    dt = data.sample_time if _uniform(data.time) else float(np.min(np.diff(data.time))) / 2
    dt /= oversample
    if fs.experiment is None:
        return dataclasses.replace(data.command_experiment(interpolation), sample_time=dt)
    exp = fs.experiment
    if isinstance(exp, CommandSeries):
        return exp
    dt = min(dt, exp.duration)
    if data.duration < exp.duration - 0.5 * dt:
        raise DataError(f"{data.name}: column 't', row {data.time.size}: the data end at {data.duration:.6g} s, "
                        f"before the end of the experiment ({exp.duration:.6g} s)")
    return dataclasses.replace(exp, sample_time=dt)


def prepare(fs: FitSet, weighting: str, initial: str, interpolation: str, lag_keys: tuple[str, ...] = (),
            oversample: int = 10, initial_samples: int = 5) -> PreparedSet:
    """Check a fit set against its experiment and fix its weights and its start.

    Parameters
    ----------
    fs : FitSet
        The set.
    weighting : {"noise", "range"}
        Residuals divided by each channel's noise level, or by its range.
    initial : {"steady", "data", "config"}
        Start at rest at the measured first position, from the state measured in
        the first samples, or as the configuration says
        (:mod:`hydroact.fit.initial`).
    interpolation : {"hold", "linear"}
        Of a command series built from the data.
    lag_keys : tuple of str
        Channels whose sensor lag is a free parameter.
    oversample : int
        Simulation samples per data sample when a sensor lag is modelled.
    initial_samples : int
        First samples that give the measured start.
    """
    data = fs.data
    lags = {c: float(v) for c, v in (fs.lags or {}).items()}
    for c, v in lags.items():
        if c not in data.measured:
            raise FitError(f"{fs.label}: lag of {c!r}: not a measured channel of {data.name}")
        if not (v >= 0.0 and math.isfinite(v)):
            raise FitError(f"{fs.label}: lag of {c!r}: must be a time constant >= 0 s, got {v!r}")
    exp = _experiment(fs, interpolation, oversample if (lags or lag_keys) else 1)
    keep = data.time <= exp.duration * (1 + 1e-12)
    channels = fs.channels if fs.channels is not None else data.measured
    if not channels:
        raise FitError(f"{fs.label}: no channel to fit")
    for c in channels:
        if c in COMMANDS:
            raise FitError(f"{fs.label}: channel {c!r} is a command (an input), not a measured response")
        if c not in data.channels:
            raise DataError(f"{data.name}: column {c!r}: missing (asked to fit it; the data have "
                            f"{', '.join(data.channels)})")
    if initial not in INITIAL_MODES:
        raise FitError(f"initial must be one of {', '.join(INITIAL_MODES)}, got {initial!r}")
    act = fs.actuator
    start = None
    if initial == "steady":
        act = start_at_rest(act, data, initial_samples)
    elif initial == "data":
        start = measured_start(data, initial_samples)
    measured = {c: data.channels[c][keep] for c in channels}
    sigma: dict[str, float] = {}
    for c in channels:
        y = measured[c]
        given = (fs.noise or {}).get(c)
        if weighting == "range":
            s = float(np.ptp(y))
        elif weighting == "noise":
            s = float(given) if given is not None else noise_level(y)
        else:
            raise FitError(f"weighting must be 'noise' or 'range', got {weighting!r}")
        if not s > 0.0:
            what = "is constant" if weighting == "range" else "shows no noise to weight by"
            raise DataError(f"{data.name}: column {c!r}: the channel {what}; give its noise level "
                            "(CLI --noise CHANNEL=VALUE) or weight by range")
        sigma[c] = s
    for c in lag_keys:
        if c not in channels:
            raise FitError(f"--free lag.{c}: channel {c!r} is not fitted in {fs.label}")
    return PreparedSet(label=fs.label, actuator=act, experiment=exp, t=data.time[keep], channels=tuple(channels),
                       measured=measured, sigma=sigma, lags=lags, data=data, initial=initial, start=start)


class Problem:
    """Residuals and finite-difference Jacobian of a multi-set fit in internal coordinates.

    Parameters
    ----------
    sets : list of PreparedSet
        The data sets.
    free : list of FreeParameter
        The free parameters; a non-shared one gets one coordinate per set.
    solver : Rodas4
        Integrator options.
    jacobian : {"serial", "batch"}
        Finite-difference runs one after another, or in parallel with
        :func:`~hydroact.simulate_batch`.
    fd_step : float
        Forward-difference step in internal coordinates (relative for linear
        parameters, in the logarithm for log-scaled ones).
    progress : callable, optional
        Called as ``progress(evaluations, cost)`` after every residual evaluation.
    starts : list of (FreeParameter, int), optional
        Corrections to measured starts (keys ``start.STATE``, see
        :func:`~hydroact.fit.initial.start_coordinates`) and the set each belongs to;
        coordinates after the parameters'.
    """

    def __init__(self, sets: list[PreparedSet], free: list[FreeParameter], solver: Rodas4, jacobian: str,
                 fd_step: float, progress: Callable[[int, float], None] | None,
                 starts: list[tuple[FreeParameter, int]] | None = None) -> None:
        if jacobian not in ("serial", "batch"):
            raise FitError(f"jacobian must be 'serial' or 'batch', got {jacobian!r}")
        self.sets, self.free, self.solver = sets, free, solver
        self.jacobian_mode, self.fd_step, self.progress = jacobian, fd_step, progress
        # coordinate i -> (free parameter, set index or None when shared)
        self.coords: list[tuple[FreeParameter, int | None]] = []
        for fp in free:
            if fp.shared:
                self.coords.append((fp, None))
            else:  # one value per set the key applies to (no accumulator stiffness for rigid chambers)
                self.coords.extend((fp, s) for s in range(len(sets)) if applies(fp.key, sets[s].actuator))
        self.coords.extend(starts or [])
        self.names = [fp.key if s is None else f"{fp.key}@{sets[s].label}" for fp, s in self.coords]
        self.evaluations = 0
        self.failures: list[str] = []
        self._cache: tuple[np.ndarray, np.ndarray, list[Result]] | None = None
        sizes = [sum(ps.measured[c].size for c in ps.channels) for ps in sets]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)

    @property
    def n(self) -> int:
        """Number of internal coordinates."""
        return len(self.coords)

    def start(self) -> np.ndarray:
        """Internal coordinates of the start values."""
        return np.array([fp.to_internal(fp.start) for fp, _ in self.coords])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Internal bounds."""
        lo = np.array([fp.to_internal(fp.lower) for fp, _ in self.coords])
        hi = np.array([fp.to_internal(fp.upper) for fp, _ in self.coords])
        return lo, hi

    def values(self, z: np.ndarray) -> np.ndarray:
        """Parameter values [SI] of internal coordinates ``z``.

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        """
        return np.array([fp.from_internal(float(zi)) for (fp, _), zi in zip(self.coords, z)])

    def actuator(self, z: np.ndarray, s: int) -> Actuator:
        """The actuator of set ``s`` at internal coordinates ``z``.

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        s : int
            Set index.
        """
        vals, offsets = {}, {}
        for (fp, owner), v in zip(self.coords, self.values(z)):
            if owner in (None, s) and fp.key.startswith("start."):
                offsets[fp.key[6:]] = float(v)
            elif owner in (None, s) and not fp.key.startswith("lag."):
                vals[fp.key] = v
        ps = self.sets[s]
        return ps.configured(set_values(ps.actuator, vals), self.lags(z, s), offsets)

    def is_start(self, i: int) -> bool:
        """Whether coordinate ``i`` corrects a measured start (not a parameter).

        Parameters
        ----------
        i : int
            Coordinate index.
        """
        return self.coords[i][0].key.startswith("start.")

    def lags(self, z: np.ndarray, s: int) -> dict[str, float]:
        """Sensor lags of set ``s`` at ``z``: the set's fixed ones, then the free ones [s].

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        s : int
            Set index.
        """
        out = dict(self.sets[s].lags)
        for (fp, owner), v in zip(self.coords, self.values(z)):
            if fp.key.startswith("lag.") and owner in (None, s):
                out[fp.key[4:]] = float(v)
        return out

    def affects(self, i: int, s: int) -> bool:
        """Whether coordinate ``i`` can change set ``s``.

        Parameters
        ----------
        i : int
            Coordinate index.
        s : int
            Set index.
        """
        return self.coords[i][1] in (None, s)

    def simulate_all(self, z: np.ndarray) -> list[Result]:
        """Simulate every set at ``z`` (raises :class:`~hydroact.errors.RunError`).

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        """
        return [simulate(self.actuator(z, s), ps.experiment, self.solver, metric_grid=False)
                for s, ps in enumerate(self.sets)]

    def residuals(self, z: np.ndarray) -> np.ndarray:
        """Weighted residuals at ``z``; all NaN where a simulation failed (the optimiser backs off).

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        """
        z = np.asarray(z, dtype=float)
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[1]
        self.evaluations += 1
        try:
            results = self.simulate_all(z)
        except (RunError, FitError) as exc:
            self.failures.append(f"at {dict(zip(self.names, self.values(z).round(12)))}: {exc}")
            r = np.full(self.offsets[-1], np.nan)
            if self.progress:
                self.progress(self.evaluations, float("nan"))
            return r
        r = np.concatenate([ps.residuals(res, self.lags(z, s)) for s, (ps, res) in enumerate(zip(self.sets, results))])
        self._cache = (z.copy(), r, results)
        if self.progress:
            self.progress(self.evaluations, 0.5 * float(r @ r))
        return r

    def results_at(self, z: np.ndarray) -> list[Result]:
        """Simulations of every set at ``z`` (from the cache when possible).

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        """
        if self._cache is not None and np.array_equal(self._cache[0], z):
            return self._cache[2]
        return self.simulate_all(z)

    def _runs(self, acts: list[Actuator], s: int) -> list[Result | None]:
        exp = self.sets[s].experiment
        if self.jacobian_mode == "batch" and len(acts) > 1:
            return simulate_batch(acts, exp, self.solver, metric_grid=False).results
        out: list[Result | None] = []
        for a in acts:
            try:
                out.append(simulate(a, exp, self.solver, metric_grid=False))
            except RunError:
                out.append(None)
        return out

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        """Forward-difference Jacobian of :meth:`residuals` (backward where forward fails).

        Parameters
        ----------
        z : ndarray
            Internal coordinates.
        """
        z = np.asarray(z, dtype=float)
        r0 = self.residuals(z)
        if not np.all(np.isfinite(r0)):
            raise FitError(f"cannot differentiate: the simulation fails at the point itself ({self.failures[-1]})")
        hi = self.bounds()[1]
        jac = np.zeros((r0.size, self.n))
        for s, ps in enumerate(self.sets):
            cols = [i for i in range(self.n) if self.affects(i, s)]
            steps = {i: self.fd_step if z[i] + self.fd_step <= hi[i] else -self.fd_step for i in cols}
            a, b = self.offsets[s], self.offsets[s + 1]
            base = self.results_at(z)[s]
            # a sensor lag needs no new simulation, unless the run starts from the measured
            # state: the lag then moves the start (the sensor reads behind the state)
            filtered = [i for i in cols if self.coords[i][0].key.startswith("lag.") and ps.start is None]
            for i in filtered:
                zi = z.copy()
                zi[i] += steps[i]
                jac[a:b, i] = (ps.residuals(base, self.lags(zi, s)) - r0[a:b]) / steps[i]
            cols = [i for i in cols if i not in filtered]
            shifted = []
            for i in cols:
                zi = z.copy()
                zi[i] += steps[i]
                shifted.append(zi)
            for i, zi, res in zip(cols, shifted, self._runs([self.actuator(zi, s) for zi in shifted], s)):
                h = steps[i]
                if res is None:  # the forward run failed: try the other side once
                    zi = z.copy()
                    h = -h
                    zi[i] += h
                    try:
                        res = simulate(self.actuator(zi, s), ps.experiment, self.solver, metric_grid=False)
                    except RunError as exc:
                        raise FitError(f"{self.names[i]}: the simulation fails on both sides of "
                                       f"{self.values(z)[i]:.6g} ({exc})") from None
                jac[a:b, i] = (ps.residuals(res, self.lags(zi, s)) - r0[a:b]) / h
        return jac
