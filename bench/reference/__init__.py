"""An independent reference implementation of hydroact's actuator model (plain Python + SciPy).

Public entry (small and stable; other tools, e.g. synthetic rig data, build on it)::

    from reference import simulate_reference
    run = simulate_reference(actuator, experiment, rtol=1e-8)
    run.t                      # output times [s] (the experiment's grid)
    run["x"], run["p1"]        # any state or output by its hydroact name, SI units
    run.states, run.outputs    # dicts name -> array
    run.metrics()              # dict keyed as hydroact's Result.metrics()

``simulate_reference(actuator, experiment, rtol=1e-6, method="LSODA") -> ReferenceRun``
and the :class:`ReferenceRun` attributes above are the stable API; everything else
in this package may change.

Independent end to end: it reads only the public fields of
:class:`hydroact.Actuator` (components and controller) and of the experiment
objects (``Step``, ``SquareWave``, ``Disturbance``, ``CommandSeries``), builds its own
parameter set (:mod:`reference.model`), finds its own steady initial state with
SciPy's root finder (:mod:`reference.steady`), integrates with SciPy's ``solve_ivp``
segment by segment between the times at which commands or the imposed motion switch,
and computes its own outputs and metrics (:mod:`reference.metrics`, which lists the
definitions it implements). It imports nothing from ``hydroact.model``,
``hydroact.physics``, ``hydroact.metrics``, ``hydroact.simulate`` or
``hydroact.solver`` (a test runs it with those modules made unimportable). The
equations are written from docs/model.md and the documented component laws.

The hardware components (gas accumulators, relief valves, a pump-fed supply, a tank
line, hoses in segments, valve dead band / hysteresis / flow saturation, entrained air)
are read from the actuator's fields by name where present (:mod:`reference.hardware`);
their states and outputs follow the paper's 25 states and 18 outputs under the names a
hydroact result gives them (:func:`state_names`, :func:`output_names`).

Absolute tolerances are ``rtol`` times each state's typical magnitude (1 cm, 0.1 m/s,
1 MPa, an accumulator's deflection range, a valve's maximum opening, a valve's full
flow, ...).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from hydroact.experiments import Experiment

from .metrics import metrics as _metrics
from .model import OUTPUT_NAMES, STATE_NAMES, ReferenceModel, output_names, state_names
from .steady import ReferenceSteadyStateError, steady_state

__all__ = ["ReferenceRun", "ReferenceStats", "ReferenceModel", "ReferenceSteadyStateError", "ReferenceError",
           "simulate_reference", "STATE_NAMES", "OUTPUT_NAMES", "state_names", "output_names"]


class ReferenceError(RuntimeError):
    """The reference integration failed (time and reason in the message)."""


@dataclass(frozen=True)
class ReferenceStats:
    """What SciPy did: right-hand-side evaluations, Jacobians, wall time [s], method."""

    rhs_evaluations: int
    jacobians: int
    wall_time: float
    method: str


@dataclass
class ReferenceRun:
    """One reference simulation: states and outputs by hydroact name on the experiment's grid.

    ``states`` holds every state name of the configuration (the paper's 25, then those of
    its hardware components; the ones it does not use stay at their initial value:
    :attr:`active` lists the evolving ones); ``outputs`` are computed from the states
    when first asked for.
    """

    t: np.ndarray
    states: dict[str, np.ndarray]
    actuator: Any
    experiment: Experiment
    stats: ReferenceStats
    active: tuple[str, ...]
    _output_fn: Callable[[], dict[str, np.ndarray]] = field(repr=False)
    _outputs: dict[str, np.ndarray] | None = field(default=None, repr=False)

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        """Outputs (commands, valve areas and flows, forces, ...) by name."""
        if self._outputs is None:
            self._outputs = self._output_fn()
        return self._outputs

    @property
    def names(self) -> tuple[str, ...]:
        """Every signal name: states, then outputs (the configuration's own)."""
        return tuple(self.states) + output_names(self.actuator)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self.states:
            return self.states[name]
        if name in output_names(self.actuator):
            return self.outputs[name]
        raise KeyError(f"unknown signal {name!r}")

    def metrics(self) -> dict[str, float]:
        """The reference's own metrics (definitions in :mod:`reference.metrics`)."""
        return _metrics(self)


def simulate_reference(actuator: Any, experiment: Experiment, rtol: float = 1e-6,
                       method: str = "LSODA") -> ReferenceRun:
    """Simulate ``actuator`` under ``experiment`` from its steady state, independently of hydroact's core.

    Parameters
    ----------
    actuator : hydroact.Actuator
        What to simulate (fixed-area or independent-area controller), with any of the
        hardware components; any object with an actuator's fields will do.
    experiment : hydroact experiment
        ``Step``, ``SquareWave``, ``Disturbance`` or ``CommandSeries``.
    rtol : float
        Relative tolerance of ``solve_ivp``; absolute tolerances are ``rtol`` times the
        states' typical magnitudes.
    method : str
        ``solve_ivp`` method: ``"LSODA"`` (default), ``"Radau"`` or ``"BDF"``.

    Returns
    -------
    ReferenceRun
    """
    model = ReferenceModel(actuator, experiment)
    t0 = time.perf_counter()
    y0 = steady_state(model)
    act_ix = [model.ix[n] for n in model.active]
    sc = model.scales()
    atol = rtol * np.array([sc[n] for n in model.active])
    times = experiment.times()
    bounds = model.inputs.bounds
    out = np.empty((times.size, len(act_ix)))
    y = np.array([y0[i] for i in act_ix])
    nfev = njev = 0
    for k in range(len(bounds) - 1):
        a, b = bounds[k], bounds[k + 1]
        last = k == len(bounds) - 2
        sel = np.flatnonzero((times >= a) & ((times <= b) if last else (times < b)))
        t_eval = np.append(times[sel], b) if (sel.size == 0 or times[sel[-1]] != b) else times[sel]

        def f(t: float, ya: np.ndarray, k: int = k) -> np.ndarray:
            yy = list(y0)
            for j, i in enumerate(act_ix):
                yy[i] = ya[j]
            dy, _ = model.evaluate(t, yy, k, model.inputs.prescribed)
            return np.array([dy[i] for i in act_ix])

        sol = solve_ivp(f, (a, b), y, method=method, rtol=rtol, atol=atol, t_eval=t_eval)
        if sol.status != 0:
            raise ReferenceError(f"reference {method} failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        out[sel] = sol.y.T[: sel.size]
        y = sol.y[:, -1].copy()
        nfev += sol.nfev
        njev += sol.njev
    wall = time.perf_counter() - t0
    states = {n: np.full(times.size, y0[i]) for i, n in enumerate(model.names)}
    for j, n in enumerate(model.active):
        states[n] = out[:, j].copy()

    def outputs() -> dict[str, np.ndarray]:
        cols: dict[str, list[float]] = {n: [] for n in model.output_names}
        for r, t in enumerate(times):
            yy = [float(states[n][r]) for n in model.names]
            _, o = model.evaluate(float(t), yy, model.inputs.segment(float(t)), model.inputs.prescribed)
            for n in model.output_names:
                cols[n].append(o[n])
        return {n: np.array(v) for n, v in cols.items()}

    return ReferenceRun(t=times.copy(), states=states, actuator=actuator, experiment=experiment,
                        stats=ReferenceStats(nfev, njev, wall, method), active=tuple(model.active),
                        _output_fn=outputs)
