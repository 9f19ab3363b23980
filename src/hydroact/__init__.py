"""hydroact: the generic hydraulic actuator model of Wells et al. (1990), and beyond."""

from __future__ import annotations

from .actuator import Actuator
from .components import (
    Accumulator,
    Chamber,
    Fluid,
    IndependentValves,
    Load,
    ParameterError,
    Piston,
    Servovalve,
    Spool,
    Supply,
    Valves,
)
from .controllers import FixedAreaController, IndependentAreaController, IndependentLaw
from .experiments import CommandSeries, Disturbance, SquareWave, Step
from .result import Result, SimulationError, SolverStats
from .simulate import BatchResult, Convergence, Rodas4, ScipyReference, check_convergence, simulate, simulate_batch
from .config import ConfigError, load_config
from .linear import closed_loop_stability, linearize

__version__ = "0.1.0"

__all__ = [
    "Accumulator", "Actuator", "BatchResult", "Chamber", "CommandSeries", "Disturbance",
    "FixedAreaController", "Fluid", "IndependentAreaController", "IndependentLaw",
    "IndependentValves", "Load", "ParameterError", "Piston", "Result", "Rodas4",
    "ScipyReference", "Servovalve", "SimulationError", "SolverStats", "Spool", "SquareWave",
    "Step", "Supply", "Valves", "simulate", "simulate_batch", "__version__",
    "ConfigError", "load_config", "closed_loop_stability", "linearize", "Convergence",
    "check_convergence",
]
