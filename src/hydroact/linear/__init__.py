"""Linear analysis of the actuator: operating points, state-space models, modes,
frequency responses, output impedance and stability maps (see ``docs/linear.md``)."""

from __future__ import annotations

from .frequency import FrequencyAnalysis, frequency_analysis, frequency_response
from .friction import FrictionVerdict, friction_verdict
from .modes import Mode, hydraulic_mode, modes
from .operating import OperatingPoint, operating_point, point_at, state_at
from .stability import (
    Stability,
    StabilityMap,
    StabilityScan,
    closed_loop_stability,
    controller_variant,
    stability_map,
    stability_scan,
)
from .statespace import LinearModel, UndeterminedError, linear_model, linearize
from .valve import ValveCoefficients, valve_coefficients

__all__ = [
    "FrequencyAnalysis", "FrictionVerdict", "LinearModel", "Mode", "OperatingPoint", "Stability", "StabilityMap",
    "StabilityScan", "UndeterminedError", "ValveCoefficients", "closed_loop_stability", "controller_variant",
    "frequency_analysis", "frequency_response", "friction_verdict", "hydraulic_mode", "linear_model", "linearize",
    "modes", "operating_point", "point_at", "stability_map", "stability_scan", "state_at", "valve_coefficients",
]
