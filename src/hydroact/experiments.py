"""Experiments: what is commanded and what is imposed, over what time.

An experiment produces a command table (time, position command, force command),
the breakpoints where commands switch, and optionally a prescribed load motion.
Wells et al. (1990): a position step measures active performance (rise time), a
sin^2 velocity disturbance at the load measures passive performance (maximum
actuator force); their validation used a 0.1 Hz square wave.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields

import numpy as np

from .components import ParameterError, _Checked
from .model import layout as L

__all__ = ["Experiment", "Step", "SquareWave", "Disturbance", "CommandSeries", "EXPERIMENTS", "MAX_ROWS"]


#: Default largest output grid (rows) of an experiment: a 1000 s run sampled every 1 ms fits.
MAX_ROWS = 2_000_000
#: Memory of one output row with every state and output, float64 [bytes].
ROW_BYTES = (L.N_STATES + L.N_OUTPUTS) * 8
#: Largest share of the machine's memory an output grid may take, however far max_rows is raised
#: (the result is copied on its way to a table or a file).
MEMORY_SHARE = 0.25


def physical_memory() -> float:
    """This machine's physical memory [bytes] (infinite where the platform does not tell)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return math.inf


def _e(default: float, unit: str, doc: str) -> float:
    return field(default=default, metadata={"unit": unit, "doc": doc})  # type: ignore[no-any-return]


@dataclass(frozen=True)
class Experiment(_Checked):
    """Base class: duration and output sampling shared by all experiments."""

    duration: float = _e(0.3, "s", "simulated time")
    sample_time: float = _e(2.0e-4, "s", "spacing of the output grid")
    max_rows: int = field(default=MAX_ROWS, kw_only=True, metadata={
        "unit": "", "doc": "largest output grid accepted (rows): a guard against grids that cannot fit in memory; "
                           "raise it on purpose"})
    _section = "experiment"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("duration", "sample_time", "max_rows")
        if self.sample_time > self.duration:
            raise ParameterError(self._key("sample_time"), "must not exceed duration")
        default = {f.name: f.default for f in fields(self)}["sample_time"]
        culprit = "sample_time" if self.sample_time != default else "duration"  # name what was changed
        mb = self.rows * ROW_BYTES / 1e6
        if self.rows > self.max_rows:
            raise ParameterError(self._key(culprit), (
                f"{self.duration:g} s sampled every {self.sample_time:g} s gives {self.rows:.4g} output rows "
                f"(about {mb:.3g} MB), above the limit of {self.max_rows} rows; use a larger sample_time or a "
                f"shorter duration, or raise max_rows on purpose"))
        memory = physical_memory()
        if self.rows * ROW_BYTES > MEMORY_SHARE * memory:
            raise ParameterError(self._key(culprit), (
                f"{self.duration:g} s sampled every {self.sample_time:g} s gives {self.rows:.4g} output rows "
                f"(about {mb:.3g} MB), more than {MEMORY_SHARE:.0%} of this machine's memory "
                f"({memory / 1e9:.3g} GB), whatever max_rows allows; use a larger sample_time or a shorter duration"),
                (self._key("max_rows"),))

    @property
    def rows(self) -> int:
        """Number of output times (rows of the result), known before anything is allocated."""
        return int(math.floor(self.duration / self.sample_time + 1e-9)) + 1

    name = "experiment"
    prescribed_motion = False

    def times(self) -> np.ndarray:
        """The output grid [s]."""
        n = int(math.floor(self.duration / self.sample_time + 1e-9))
        t = np.arange(n + 2, dtype=np.float64)
        t *= self.sample_time
        # rounding can put the last sample a hair past the end; the grid ends at the end
        m = int(np.searchsorted(t, self.duration * (1.0 - 1e-12)))
        t[m] = self.duration
        return t[: m + 1]

    def command_table(self, x0: float) -> tuple[np.ndarray, bool]:
        """Rows (time, position command, force command) and whether to interpolate linearly."""
        return np.array([[0.0], [x0], [0.0]]), False

    def check_reachable(self, x0: float, stroke: float) -> None:
        """Refuse position commands outside the stroke: the piston could never reach them.

        Configuration files are checked with it; the API leaves it to the caller (a command
        beyond the stroke is a way to hold the valve saturated).

        Parameters
        ----------
        x0 : float
            Initial position, from mid-stroke [m].
        stroke : float
            The piston's stroke [m]; positions lie within ``±stroke/2``.

        Raises
        ------
        ParameterError
            A commanded position beyond an end of the stroke (one at an end is valid: a piston
            resting on its stop, the usual start of a retracted cylinder).
        """
        xs = self.command_table(x0)[0][1]
        far = float(xs[np.argmax(np.abs(xs))])
        if abs(far) > 0.5 * stroke * (1.0 + 1e-12):  # the tolerance: x0 + amplitude rounded at the end
            field_name = "amplitude" if hasattr(self, "amplitude") else "position"
            raise ParameterError(f"experiment.{self.name}.{field_name}", (
                f"the position command reaches {far:g} m from mid-stroke (initial position {x0:g} m), beyond "
                f"the end of the stroke (±{0.5 * stroke:g} m): the piston cannot get there"))

    def breakpoints(self) -> list[float]:
        """Times at which commands or imposed motions switch [s]."""
        return []


@dataclass(frozen=True)
class Step(Experiment):
    """Position step of ``amplitude`` at ``start_time`` from the initial position.

    The initial position is where the piston starts (:attr:`Actuator.start_position`: ``initial.position``
    of a given start, else ``piston.initial_position``): the command holds it until ``start_time`` and
    then asks for it plus ``amplitude``.
    """

    amplitude: float = _e(0.01, "m", "step size")
    start_time: float = _e(0.0, "s", "time of the step")
    name = "step"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.amplitude == 0.0:
            raise ParameterError(self._key("amplitude"), "must not be zero")
        self._nonnegative("start_time")
        if self.start_time >= self.duration:
            raise ParameterError(self._key("start_time"), "must be before the end of the experiment")

    def command_table(self, x0: float) -> tuple[np.ndarray, bool]:
        return np.array([[0.0, self.start_time], [x0, x0 + self.amplitude], [0.0, 0.0]]), False

    def breakpoints(self) -> list[float]:
        return [self.start_time] if self.start_time > 0.0 else []


@dataclass(frozen=True)
class SquareWave(Experiment):
    """Square wave between the initial position and ``amplitude`` above it, starting high.

    The paper's validation input: 0.1 Hz, "effectively a step input".
    """

    duration: float = _e(10.0, "s", "simulated time")
    sample_time: float = _e(1.0e-3, "s", "spacing of the output grid")
    amplitude: float = _e(0.01, "m", "height of the wave")
    frequency: float = _e(0.1, "Hz", "frequency")
    name = "square"

    def __post_init__(self) -> None:
        super().__post_init__()
        self._positive("frequency")
        if self.amplitude == 0.0:
            raise ParameterError(self._key("amplitude"), "must not be zero")
        if self.duration * self.frequency * 2 > 10000:
            raise ParameterError(self._key("frequency"), "too many switches (> 10000) for the duration")

    def _switches(self) -> np.ndarray:
        half = 0.5 / self.frequency
        n = int(math.floor(self.duration / half - 1e-12))
        return np.arange(n + 1) * half

    def command_table(self, x0: float) -> tuple[np.ndarray, bool]:
        ts = self._switches()
        xs = np.where(np.arange(ts.size) % 2 == 0, x0 + self.amplitude, x0)
        # a leading node holds the initial position before t = 0 (the steady start)
        ts = np.concatenate([[0.0], ts])
        xs = np.concatenate([[x0], xs])
        return np.vstack([ts, xs, np.zeros_like(ts)]), False

    def breakpoints(self) -> list[float]:
        return [float(t) for t in self._switches()[1:]]


@dataclass(frozen=True)
class Disturbance(Experiment):
    """sin^2 velocity pulse imposed on the load while the controller holds its set point.

    ``v(t) = peak_velocity sin^2(pi (t - start_time) / pulse_duration)`` for
    ``start_time <= t <= start_time + pulse_duration``; the load is displaced by
    ``peak_velocity * pulse_duration / 2``. Defaults: 0.1 m/s for 50 ms (2.5 mm),
    a brisk bump by a person or an obstacle.
    """

    duration: float = _e(0.2, "s", "simulated time")
    peak_velocity: float = _e(0.1, "m/s", "peak of the velocity pulse")
    pulse_duration: float = _e(0.05, "s", "length of the pulse")
    start_time: float = _e(0.02, "s", "start of the pulse")
    name = "disturbance"
    prescribed_motion = True

    def __post_init__(self) -> None:
        super().__post_init__()
        self._positive("pulse_duration")
        self._nonnegative("start_time")
        if self.peak_velocity == 0.0:
            raise ParameterError(self._key("peak_velocity"), "must not be zero")
        if self.start_time + self.pulse_duration > self.duration:
            raise ParameterError(self._key("pulse_duration"), "pulse must end before the experiment ends")

    def breakpoints(self) -> list[float]:
        b = [self.start_time + self.pulse_duration]
        return ([self.start_time] if self.start_time > 0.0 else []) + b


@dataclass(frozen=True)
class CommandSeries(Experiment):
    """Arbitrary position (and force) commands given as arrays.

    Parameters
    ----------
    time : tuple of float
        Sample times, strictly increasing, starting at 0 [s].
    position : tuple of float
        Position commands at those times [m].
    force : tuple of float, optional
        Force commands [N]; zeros if omitted.
    interpolation : {"linear", "hold"}
        Between samples.
    """

    time: tuple[float, ...] = field(default=(0.0,), metadata={"unit": None, "doc": "sample times [s]"})
    position: tuple[float, ...] = field(default=(0.0,), metadata={"unit": None, "doc": "position commands [m]"})
    force: tuple[float, ...] | None = field(default=None, metadata={"unit": None, "doc": "force commands [N]"})
    interpolation: str = field(default="linear", metadata={"unit": None, "doc": "linear or hold"})
    name = "series"

    def __post_init__(self) -> None:
        super().__post_init__()
        t = np.asarray(self.time, dtype=float)
        x = np.asarray(self.position, dtype=float)
        if t.ndim != 1 or t.size < 1 or x.shape != t.shape:
            raise ParameterError(self._key("position"), "time and position must be 1-D arrays of equal length")
        if self.force is not None and np.asarray(self.force, dtype=float).shape != t.shape:
            raise ParameterError(self._key("force"), "must have the same length as time")
        for key, arr in (("time", t), ("position", x), ("force", np.asarray(self.force or [0.0], float))):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(self._key(key), "contains NaN or infinite values")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ParameterError(self._key("time"), "must start at 0 and increase strictly")
        if self.interpolation not in ("linear", "hold"):
            raise ParameterError(self._key("interpolation"), "must be 'linear' or 'hold'")

    def command_table(self, x0: float) -> tuple[np.ndarray, bool]:
        t = np.asarray(self.time, dtype=float)
        f = np.zeros_like(t) if self.force is None else np.asarray(self.force, dtype=float)
        return np.vstack([t, np.asarray(self.position, dtype=float), f]), self.interpolation == "linear"

    def breakpoints(self) -> list[float]:
        if self.interpolation == "hold":
            return [float(v) for v in self.time[1:]]
        return []


EXPERIMENTS: dict[str, type[Experiment]] = {
    "step": Step,
    "square": SquareWave,
    "disturbance": Disturbance,
    "series": CommandSeries,
}
