"""What the metrics and the standard figure read from a simulation: times, named signals, the setup.

:class:`~hydroact.result.Result` has this shape; the metric and plotting functions are
written against it, so that they do not import the result module (and the result object
can offer ``metrics()`` and ``plot()`` without an import circle).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from .actuator import Actuator
    from .experiments import Experiment

__all__ = ["Signals"]


class Signals(Protocol):
    """A simulated time series: output times, signals by name (SI units), the actuator and the experiment."""

    @property
    def t(self) -> np.ndarray:
        """Output times [s]."""

    @property
    def actuator(self) -> Actuator:
        """The simulated actuator."""

    @property
    def experiment(self) -> Experiment:
        """The experiment."""

    def __getitem__(self, name: str) -> np.ndarray:
        """One signal by name (a state such as ``"x"`` or an output such as ``"force_actuator"``)."""
