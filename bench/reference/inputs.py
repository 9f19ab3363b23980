"""Position and force commands and the prescribed load motion of an experiment (read from its public fields)."""

from __future__ import annotations

import bisect
import math

from hydroact.experiments import CommandSeries, Disturbance, Experiment, SquareWave, Step


class Inputs:
    """Position and force commands and the prescribed load motion of an experiment.

    ``bounds`` are the integration segments' edges: every time at which a command
    or the imposed motion switches. Inside a segment piecewise-constant commands are
    constant; an output at a switching time belongs to the segment that starts there.
    """

    def __init__(self, exp: Experiment, x0: float) -> None:
        self.exp = exp
        self.x0 = x0
        dur = exp.duration
        self.linear = isinstance(exp, CommandSeries) and exp.interpolation == "linear"
        self.prescribed = isinstance(exp, Disturbance)
        if isinstance(exp, Step):
            switches = [exp.start_time]
        elif isinstance(exp, SquareWave):
            half = 0.5 / exp.frequency
            switches = [k * half for k in range(1, int(dur / half) + 2)]
        elif isinstance(exp, Disturbance):
            switches = [exp.start_time, exp.start_time + exp.pulse_duration]
        elif isinstance(exp, CommandSeries):
            switches = list(exp.time[1:])  # kinks of a linear series too: integrate across them exactly
        elif type(exp) is Experiment:
            switches = []
        else:
            raise TypeError(f"the reference does not know the experiment {type(exp).__name__}")
        self.bounds = [0.0] + sorted({b for b in switches if 0.0 < b < dur}) + [dur]

    def initial(self) -> tuple[float, float]:
        """Commands held before t = 0 (the steady start)."""
        exp = self.exp
        if isinstance(exp, CommandSeries):
            return float(exp.position[0]), float(exp.force[0]) if exp.force is not None else 0.0
        return self.x0, 0.0

    def segment(self, t: float) -> int:
        """Index of the segment ``bounds[k] <= t < bounds[k + 1]`` (the last one includes its end)."""
        return min(max(bisect.bisect_right(self.bounds, t) - 1, 0), len(self.bounds) - 2)

    def commands(self, t: float, k: int) -> tuple[float, float]:
        """Position and force commands at ``t`` inside segment ``k`` [m, N]."""
        exp = self.exp
        tk = self.bounds[k]  # piecewise-constant commands: the value from the segment's start on
        if isinstance(exp, Step):
            return (self.x0 + exp.amplitude if tk >= exp.start_time else self.x0), 0.0
        if isinstance(exp, SquareWave):
            n = int(math.floor(tk * 2.0 * exp.frequency + 1e-9))
            return (self.x0 + exp.amplitude if n % 2 == 0 else self.x0), 0.0
        if isinstance(exp, CommandSeries):
            ts, xs = exp.time, exp.position
            fs = exp.force if exp.force is not None else (0.0,) * len(ts)
            tq = t if self.linear else tk
            if tq <= ts[0]:
                return float(xs[0]), float(fs[0])
            if tq >= ts[-1]:
                return float(xs[-1]), float(fs[-1])
            i = bisect.bisect_right(ts, tq) - 1
            if not self.linear:
                return float(xs[i]), float(fs[i])
            w = (tq - ts[i]) / (ts[i + 1] - ts[i])
            return xs[i] + w * (xs[i + 1] - xs[i]), fs[i] + w * (fs[i + 1] - fs[i])
        return self.x0, 0.0

    def acceleration(self, t: float) -> float:
        """d/dt of the imposed ``v = V sin^2(pi (t - t0)/T)`` on ``[t0, t0 + T]`` [m/s^2]."""
        exp = self.exp
        t0, dur = exp.start_time, exp.pulse_duration
        if t <= t0 or t >= t0 + dur:
            return 0.0
        return exp.peak_velocity * math.pi / dur * math.sin(2.0 * math.pi * (t - t0) / dur)
