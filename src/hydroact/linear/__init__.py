"""Linear analysis of the actuator: operating points, state-space models, modes,
frequency responses, output impedance and stability maps (see ``docs/linear.md``)."""

from __future__ import annotations

from .modes import Mode, hydraulic_mode, modes
from .operating import OperatingPoint, operating_point, state_at
from .statespace import LinearModel, linear_model, linearize

__all__ = ["LinearModel", "Mode", "OperatingPoint", "hydraulic_mode", "linear_model", "linearize", "modes",
           "operating_point", "state_at"]
