"""Studies over many actuators: compliance curves, behaviour-based design, parameter sweeps.

- :mod:`hydroact.studies.compliance` -- metrics over accumulator stiffness (Figs. 4 and 5);
- :mod:`hydroact.studies.control` -- fixed vs independent area control at several loads (Figs. 6-9);
- :mod:`hydroact.studies.design` -- choose the compliance from performance limits;
- :mod:`hydroact.studies.pareto` -- Pareto fronts of rise time against disturbance force;
- :mod:`hydroact.studies.hardware` -- spring vs gas accumulators of equal stiffness, a pump-fed
  supply against the ideal one;
- :mod:`hydroact.studies.sweep` -- the sweep engine: grids and random / Latin-hypercube samples
  of configuration keys, run in chunks locally or on a Dask cluster, stored as they finish
  (specs in :mod:`hydroact.studies.grid`, execution in :mod:`hydroact.studies.executors`,
  the output folder in :mod:`hydroact.studies.store`).

Names are imported from their submodule on first use, so importing one submodule
(e.g. the command line's) does not load the others.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "compliance": ("RIGID", "compliance_study", "evaluate_stiffnesses", "plot_compliance", "stiffness_grid",
                   "with_stiffness"),
    "control": ("LAWS", "ControlComparison", "LoadCondition", "control_comparison", "controllers_for",
                "default_conditions", "plot_control_responses", "plot_improvements"),
    "design": ("DesignPoint", "DesignResult", "curve_evaluator", "design_compliance"),
    "pareto": ("pareto_front", "pareto_study", "plot_pareto"),
    "hardware": ("HardwareStudy", "accumulator_comparison", "amplitude_sweep", "run_study", "supply_sizing"),
    "grid": ("ParamSpec", "SweepError", "generate_points", "parse_param", "resolve_params"),
    "sweep": ("SweepPlan", "SweepSummary", "plan_sweep", "run_sweep"),
}
_WHERE = {name: mod for mod, names in _EXPORTS.items() for name in names}

__all__ = [name for names in _EXPORTS.values() for name in names]


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'hydroact.studies' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
