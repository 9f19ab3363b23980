"""The one result object of a simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .model import layout as L

if TYPE_CHECKING:
    import pandas as pd

    from .actuator import Actuator
    from .experiments import Experiment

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


class SimulationError(RuntimeError):
    """The integrator failed; carries the time and named state where it stopped."""

    def __init__(self, reason: str, t: float, state: dict[str, float]) -> None:
        worst = ", ".join(f"{k}={v:.6g}" for k, v in list(state.items())[:8])
        super().__init__(f"simulation failed at t = {t:.6g} s: {reason} (state: {worst})")
        self.reason = reason
        self.t = t
        self.state = state


@dataclass(frozen=True)
class Result:
    """Time series of one simulation: states and outputs by name, plus solver stats.

    Access a signal as ``result["p1"]`` or ``result["force_actuator"]``; see
    :attr:`names`. Units are SI (:attr:`units`).
    """

    t: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    stats: SolverStats
    actuator: "Actuator"
    experiment: "Experiment"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """All signal names: states, then outputs."""
        return L.STATE_NAMES + L.OUTPUT_NAMES

    @property
    def units(self) -> dict[str, str]:
        """SI unit of each signal."""
        return dict(zip(self.names, L.STATE_UNITS + L.OUTPUT_UNITS))

    def __getitem__(self, name: str) -> np.ndarray:
        if name in L.STATE_NAMES:
            return self.states[:, L.STATE_NAMES.index(name)]
        if name in L.OUTPUT_NAMES:
            return self.outputs[:, L.OUTPUT_NAMES.index(name)]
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
