"""The one result object of a simulation."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import SimulationError

if TYPE_CHECKING:
    import pandas as pd

    from .actuator import Actuator
    from .experiments import Experiment
    from .model.blocks import Layout

__all__ = ["Result", "SolverStats", "SimulationError"]


@dataclass(frozen=True)
class SolverStats:
    """What the integrator did."""

    accepted_steps: int
    rejected_steps: int
    rhs_evaluations: int
    jacobians: int
    termination: str
    wall_time: float
    domain_rejections: int = 0  # steps rejected for leaving the physical domain (among rejected_steps)
    explicit_steps: int = 0  # accepted steps taken by the explicit method (Tsit5Rodas4)
    switches: int = 0  # switches between the explicit and the implicit method


class Result:
    """Time series of one simulation: states and outputs by name, plus solver stats.

    Access a signal as ``result["p1"]`` or ``result["force_actuator"]``; see
    :attr:`names`. Units are SI (:attr:`units`). The outputs (flows, areas,
    forces) are computed from the states when first asked for, so runs whose
    metrics need only a few signals (sweeps) do not pay for all of them.

    Parameters
    ----------
    t : ndarray
        Output times [s].
    states : ndarray, shape (len(t), n_states)
        States at those times.
    outputs : ndarray or callable
        Outputs, shape (len(t), n_outputs), or a function of no arguments that
        computes them.
    stats : SolverStats
        What the integrator did.
    actuator : Actuator
        The simulated actuator.
    experiment : Experiment
        The experiment.
    light : callable, optional
        Returns ``{name: array}`` for a few outputs that are cheap to compute
        (commands, actuator force), used before the full outputs are needed.
    meta : dict, optional
        Free-form information.
    metric : Result, optional
        The same run on its metric grid (:func:`hydroact.metrics.metric_times`), where
        the metrics read it; without one they read this result's own grid.
    atol : ndarray, optional
        The solver's absolute tolerance of each state [SI]: sets the noise floor of the
        settling check (:func:`hydroact.metrics.noise_floors`).
    """

    def __init__(self, t: np.ndarray, states: np.ndarray, outputs: "np.ndarray | Callable[[], np.ndarray]",
                 stats: SolverStats, actuator: "Actuator", experiment: "Experiment",
                 light: "Callable[[], dict[str, np.ndarray]] | None" = None,
                 meta: dict[str, Any] | None = None, metric: "Result | None" = None,
                 atol: np.ndarray | None = None) -> None:
        self._t = t
        self._states = states
        self._outputs = None if callable(outputs) else outputs
        self._output_fn = outputs if callable(outputs) else None
        self._light_fn = light
        self._light: dict[str, np.ndarray] | None = None
        self._stats = stats
        self._actuator = actuator
        self._experiment = experiment
        self._meta = dict(meta or {})
        self._metric = metric
        self._atol = atol

    t = property(lambda self: self._t, doc="Output times [s].")
    states = property(lambda self: self._states, doc="States, one row per output time.")
    stats = property(lambda self: self._stats, doc="Solver statistics.")
    actuator = property(lambda self: self._actuator, doc="The simulated actuator.")
    experiment = property(lambda self: self._experiment, doc="The experiment.")
    meta = property(lambda self: self._meta, doc="Free-form information.")
    metric_signals = property(lambda self: self._metric, doc="The run on its metric grid (None: read this grid).")
    atol = property(lambda self: self._atol, doc="Absolute solver tolerance of each state (None: unknown).")

    @property
    def outputs(self) -> np.ndarray:
        """All outputs, one row per output time (computed on first access)."""
        if self._outputs is None:
            assert self._output_fn is not None
            self._outputs = self._output_fn()
            self._output_fn = None
        return self._outputs

    def __repr__(self) -> str:
        return (f"Result({self._experiment.name}, {self._t.size} samples, "
                f"{self._stats.accepted_steps} steps, {self._stats.termination!r})")

    @property
    def layout(self) -> "Layout":
        """Where each state and output of this actuator's model lives (:mod:`hydroact.model.blocks`)."""
        from .model.blocks import layout_of

        return layout_of(self._actuator)

    @property
    def names(self) -> tuple[str, ...]:
        """All signal names: states, then outputs."""
        lay = self.layout
        return lay.state_names + lay.output_names

    @property
    def units(self) -> dict[str, str]:
        """SI unit of each signal."""
        lay = self.layout
        return dict(zip(self.names, lay.state_units + lay.output_units))

    def __getitem__(self, name: str) -> np.ndarray:
        lay = self.layout
        if name in lay.state_names:
            return self.states[:, lay.state_names.index(name)]
        if name in lay.output_names:
            if self._outputs is None and self._light_fn is not None:
                if self._light is None:
                    self._light = self._light_fn()
                if name in self._light:
                    return self._light[name]
            return self.outputs[:, lay.output_names.index(name)]
        raise KeyError(f"unknown signal {name!r}; known: {', '.join(self.names)}")

    def to_dataframe(self) -> "pd.DataFrame":
        """All signals as columns of a DataFrame indexed by time ``t`` [s]."""
        import pandas as pd

        data = np.hstack([self.states, self.outputs])
        df = pd.DataFrame(data, columns=list(self.names))
        df.insert(0, "t", self.t)
        return df

    def metrics(self) -> dict[str, float]:
        """The metrics that apply to this experiment (see :mod:`hydroact.metrics`)."""
        from .metrics import summary

        return summary(self)

    def plot(self, path: str | None = None) -> Any:
        """Figure of position, pressures, valve areas and forces (see :mod:`hydroact.plotting`)."""
        from .plotting import plot_result

        return plot_result(self, path)
