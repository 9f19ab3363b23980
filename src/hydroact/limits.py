"""Operating limits a run can break: stop contact, chamber pressure above the supply, cavitation.

The metrics themselves (:func:`hydroact.metrics.stop_contact`,
:func:`~hydroact.metrics.peak_pressures`, :func:`~hydroact.metrics.pressure_extremes`)
are measured on every run; this module turns them into warnings for one run
(``hydroact simulate``) and holds the default pressure limit of the design tools.
"""

from __future__ import annotations

import math
from typing import Any

from .actuator import Actuator
from .hardware_checks import supply_ceiling
from .metrics import CAVITATION_MARGIN

__all__ = ["PRESSURE_MARGIN", "default_max_pressure", "run_warnings"]

#: The default pressure limit is the higher supply pressure times (1 + this) [-]: a relief valve is set about
#: 10 % above the working pressure, so a chamber above that would open it on hardware, which the model does
#: not contain (its forces there are not what the hardware would give), and components are rated for it.
PRESSURE_MARGIN = 0.10


def default_max_pressure(actuator: Actuator) -> float:
    """The default limit of the peak chamber pressure [Pa] (absolute): the higher supply plus 10 %.

    Parameters
    ----------
    actuator : Actuator
        Its supply pressures set the limit.

    Returns
    -------
    float
        ``(1 + PRESSURE_MARGIN) * max(supply_pressure_1, supply_pressure_2)`` [Pa].
    """
    return (1.0 + PRESSURE_MARGIN) * max(actuator.supply.supply_pressure_1, actuator.supply.supply_pressure_2)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def run_warnings(metrics: dict[str, float], actuator: Actuator, *, max_pressure: float | None = None
                 ) -> list[dict[str, Any]]:
    """What in one run's metrics breaks an operating limit, one entry per finding.

    Parameters
    ----------
    metrics : dict
        :func:`hydroact.metrics.summary` of the run (SI units).
    actuator : Actuator
        The simulated actuator (its supply pressures and the fluid's vapour pressure).
    max_pressure : float, optional
        Pressure limit [Pa]; default: the supply pressure of each chamber's own side
        (a warning says the chamber went above its supply).

    Returns
    -------
    list of dict
        Each with ``kind`` (``"stop"``, ``"pressure"`` or ``"cavitation"``), ``message``
        (one sentence with the numbers) and the numbers in SI units.
    """
    out: list[dict[str, Any]] = []
    for i in (1, 2):
        t = metrics.get(f"accumulator_stop_time_{i}", math.nan)
        if _finite(t) and t > 0.0:
            frac = metrics.get(f"accumulator_travel_fraction_{i}", math.nan)
            used = f" ({100 * frac:.0f} % of its travel)" if _finite(frac) else ""
            if hasattr(getattr(actuator, f"accumulator_{i}"), "precharge_pressure"):  # a fluid volume, not travel
                used = f" ({100 * frac:.0f} % of it)" if _finite(frac) else ""
                text = f"accumulator {i} is at its largest fluid volume for {t * 1e3:.3g} ms{used}: its gas takes " \
                       f"no part there"
            else:
                text = f"accumulator {i} presses on its upper travel stop for {t * 1e3:.3g} ms{used}: its spring " \
                       f"takes no part there"
            out.append({"kind": "stop", "where": f"accumulator_{i}", "time": t, "message": text})
    t = metrics.get("piston_stop_time", math.nan)
    if _finite(t) and t > 0.0:
        out.append({"kind": "stop", "where": "piston", "time": t,
                    "message": f"the piston is on an end stop for {t * 1e3:.3g} ms"})
    for i in (1, 2):
        # a pump with a supply relief feeding the side: its supply can rise to the relief's full-flow pressure
        ps, by = supply_ceiling(actuator, i)
        limit = ps if max_pressure is None else max_pressure
        p = metrics.get(f"peak_pressure_{i}", math.nan)
        if _finite(p) and p > limit:
            whose = "its supply" if by.startswith("supply.") else "its supply relief's full-flow pressure"
            what = f"{whose} ({ps / 1e6:.4g} MPa)" if max_pressure is None else f"{limit / 1e6:.4g} MPa"
            out.append({"kind": "pressure", "where": f"chamber_{i}", "peak_pressure": p, "limit": limit,
                        "message": f"chamber {i} reaches {p / 1e6:.4g} MPa, above {what} by "
                                   f"{100 * (p / limit - 1):.0f} %"})
    t = metrics.get("cavitation_time", math.nan)
    if _finite(t) and t > 0.0:
        floor = actuator.fluid.vapour_pressure + CAVITATION_MARGIN
        low = min(metrics.get("min_pressure_1", math.inf), metrics.get("min_pressure_2", math.inf))
        out.append({"kind": "cavitation", "time": t, "min_pressure": low, "threshold": floor,
                    "message": f"a chamber cavitates for {t * 1e3:.3g} ms (below {floor / 1e6:.3g} MPa, the vapour "
                               f"pressure plus {CAVITATION_MARGIN / 1e6:.2g} MPa; lowest {low / 1e6:.3g} MPa)"})
    return out
