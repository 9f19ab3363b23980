"""hydroact: the generic hydraulic actuator model of Wells et al. (1990), and beyond.

Names are imported from their submodule on first use (``hydroact.simulate`` loads the
compiled solver, ``hydroact.load_config`` the unit registry), so that ``import hydroact``
and the command line's start-up stay fast.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Public name -> the submodule that defines it.
_EXPORTS = {
    "Actuator": "actuator",
    "Accumulator": "components", "Chamber": "components", "Fluid": "components", "IndependentValves": "components",
    "Load": "components", "Piston": "components", "Servovalve": "components", "Spool": "components",
    "Supply": "components", "Valves": "components", "InitialState": "components",
    "GasAccumulator": "components", "ReliefValve": "components", "Pump": "components", "Tank": "components",
    "Line": "components",
    "FixedAreaController": "controllers", "IndependentAreaController": "controllers", "IndependentLaw": "controllers",
    "CommandSeries": "experiments", "Disturbance": "experiments", "SquareWave": "experiments", "Step": "experiments",
    "Result": "result", "SolverStats": "result",
    "BatchResult": "simulate", "Rodas4": "simulate", "ScipyReference": "simulate", "Tsit5Rodas4": "simulate",
    "Ros34PW2": "simulate", "Rodas5P": "simulate", "simulate": "simulate",
    "simulate_batch": "simulate", "Convergence": "simulate", "check_convergence": "simulate",
    "load_config": "config",
    "closed_loop_stability": "linear", "linearize": "linear",
    "ConfigError": "errors", "ParameterError": "errors", "SimulationError": "errors", "UserError": "errors",
    "RunError": "errors", "UnitError": "errors", "SteadyStateError": "errors", "SweepError": "errors",
}

__all__ = [
    "Accumulator", "Actuator", "BatchResult", "Chamber", "CommandSeries", "ConfigError", "Convergence",
    "Disturbance", "FixedAreaController", "Fluid", "GasAccumulator", "IndependentAreaController", "IndependentLaw",
    "IndependentValves", "InitialState", "Line", "Load", "ParameterError", "Piston", "Pump", "ReliefValve", "Result",
    "Rodas4", "Rodas5P", "Ros34PW2", "RunError", "ScipyReference", "Servovalve", "SimulationError", "SolverStats",
    "Spool", "SquareWave", "SteadyStateError", "Step", "Supply", "SweepError", "Tank", "Tsit5Rodas4", "UnitError",
    "UserError", "Valves",
    "check_convergence", "closed_loop_stability", "linearize", "load_config", "simulate", "simulate_batch",
    "__version__",
]

if TYPE_CHECKING:
    from .actuator import Actuator
    from .components import (
        Accumulator,
        Chamber,
        Fluid,
        GasAccumulator,
        IndependentValves,
        InitialState,
        Line,
        Load,
        Piston,
        Pump,
        ReliefValve,
        Servovalve,
        Spool,
        Supply,
        Tank,
        Valves,
    )
    from .config import load_config
    from .controllers import FixedAreaController, IndependentAreaController, IndependentLaw
    from .errors import (
        ConfigError,
        ParameterError,
        RunError,
        SimulationError,
        SteadyStateError,
        SweepError,
        UnitError,
        UserError,
    )
    from .experiments import CommandSeries, Disturbance, SquareWave, Step
    from .linear import closed_loop_stability, linearize
    from .result import Result, SolverStats
    from .simulate import (
        BatchResult,
        Convergence,
        Rodas4,
        Rodas5P,
        Ros34PW2,
        ScipyReference,
        Tsit5Rodas4,
        check_convergence,
        simulate,
        simulate_batch,
    )


def __getattr__(name: str) -> Any:
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'hydroact' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)


class _Package(types.ModuleType):
    """The package module: importing the submodule ``hydroact.simulate`` must not hide the function."""

    def __setattr__(self, name: str, value: Any) -> None:
        # the import system binds each imported submodule on its package; where a public name
        # is also a submodule's name (``simulate``), keep the public object, as an eager import did
        own = isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.{name}"
        if own and _EXPORTS.get(name) == name:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
