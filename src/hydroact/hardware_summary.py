"""What the optional hardware did in a run and what its configuration implies, for the run's summary.

:func:`hardware_summary` reads a :class:`~hydroact.result.Result` of an actuator with a pump-fed
supply, relief valves or lines: how far the supply pressure sagged, how much each relief valve
passed and lost, the peak line flows and their Reynolds numbers. :func:`hardware_notes` checks the
configuration alone: a line whose Reynolds number at the valve's full-open flow exceeds the laminar
limit (its laminar loss then underestimates the drop), a supply relief rated for less than the pump
delivers (the pump node then rises far above the relief's setting). ``hydroact simulate`` prints both.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .metrics import time_above

__all__ = ["LAMINAR_REYNOLDS", "hardware_lines", "hardware_notes", "hardware_summary"]

#: Reynolds number ``4 q / (pi d nu)`` above which pipe flow is no longer laminar [-].
LAMINAR_REYNOLDS = 2300.0


def hardware_summary(result: Any) -> dict[str, float]:
    """The optional hardware's figures of one run (SI units); empty without such hardware.

    Parameters
    ----------
    result : Result
        A simulated run.

    Returns
    -------
    dict of str to float
        With a pump: ``supply_pressure_start``, ``supply_pressure_min`` (``p_supply``) and
        ``supply_sag`` (their difference) [Pa], ``pump_pressure_max`` [Pa]; per relief valve
        (``relief_1``, ``relief_2``, ``relief_supply``): ``<name>_peak_flow`` [m^3/s] and
        ``<name>_open_time`` [s] (flow above 1e-3 of its rated flow); per line ``i``:
        ``line_i_peak_flow`` [m^3/s] (into the chamber) and ``line_i_peak_reynolds`` [-].
    """
    act, names, t = result.actuator, set(result.names), np.asarray(result.t, dtype=float)
    out: dict[str, float] = {}
    if "p_supply" in names:
        ps = np.asarray(result["p_supply"], dtype=float)
        out["supply_pressure_start"] = float(ps[0])
        out["supply_pressure_min"] = float(ps.min())
        out["supply_sag"] = float(ps[0] - ps.min())
        out["pump_pressure_max"] = float(np.max(result["p_pump"]))
    for name, part in (("relief_1", "relief_1"), ("relief_2", "relief_2"), ("relief_supply", "supply_relief")):
        if f"flow_{name}" not in names:
            continue
        q = np.asarray(result[f"flow_{name}"], dtype=float)
        out[f"{name}_peak_flow"] = float(q.max())
        out[f"{name}_open_time"] = float(time_above(t, q, 1e-3 * getattr(act, part).rated_flow)[0])
    for i in (1, 2):
        line = getattr(act, f"line_{i}", None)
        if line is None:
            continue
        q = float(np.max(np.abs(result[f"flow_line_{i}"])))
        out[f"line_{i}_peak_flow"] = q
        out[f"line_{i}_peak_reynolds"] = line.reynolds(q, act.fluid.kinematic_viscosity)
    return out


def hardware_notes(actuator: Any) -> list[dict[str, Any]]:
    """Warnings about the configuration of the optional hardware (nothing simulated), one per finding.

    Parameters
    ----------
    actuator : Actuator
        The actuator.

    Returns
    -------
    list of dict
        Each with ``kind`` (``"reynolds"`` or ``"relief_capacity"``), ``where`` (the section),
        ``message`` (one sentence with the numbers) and the numbers in SI units.
    """
    from .model.blocks import full_flow

    out: list[dict[str, Any]] = []
    q_full = full_flow(actuator)
    for i in (1, 2):
        line = getattr(actuator, f"line_{i}", None)
        if line is None:
            continue
        re = line.reynolds(q_full, actuator.fluid.kinematic_viscosity)
        if re > LAMINAR_REYNOLDS:
            out.append({"kind": "reynolds", "where": f"line_{i}", "reynolds": re, "flow": q_full,
                        "message": f"line {i}: Reynolds number {re:.0f} at the valve's full-open flow "
                                   f"({q_full * 6e4:.3g} L/min) is above {LAMINAR_REYNOLDS:.0f}: the flow is not "
                                   f"laminar there and the line's laminar resistance underestimates its loss"})
    pump, relief = getattr(actuator, "pump", None), getattr(actuator, "supply_relief", None)
    if pump is not None and relief is not None and pump.flow > relief.rated_flow:
        p_open = _fully_open_pressure(actuator)
        out.append({"kind": "relief_capacity", "where": "supply_relief", "pressure": p_open,
                    "message": f"the pump delivers {pump.flow * 6e4:.3g} L/min, more than the supply relief's rated "
                               f"{relief.rated_flow * 6e4:.3g} L/min: with the valves closed the pump node rises to "
                               f"about {p_open * 1e-6:.3g} MPa, above the relief's setting "
                               f"({relief.cracking_pressure * 1e-6:.3g} MPa); raise supply_relief.rated_flow"})
    return out


def _fully_open_pressure(actuator: Any) -> float:
    """Pump node pressure [Pa] where the fully open supply relief passes the pump's delivery (valves closed):
    ``rated (p - p_t)^(1/2) / (p_f - p_t)^(1/2) = flow - leakage (p - p_a)``, solved by bisection (the left
    side rises with p, the right falls)."""
    from .model.blocks import relief_full_flow

    pump, relief, pa = actuator.pump, actuator.supply_relief, actuator.fluid.ambient_pressure
    drain = actuator.drain_pressure("supply_relief")
    pf = relief_full_flow(relief, actuator)

    def excess(p: float) -> float:
        delivered = pump.flow - pump.leakage_coefficient * (p - pa)
        return relief.rated_flow * ((p - drain) / (pf - drain)) ** 0.5 - delivered

    lo, hi = pf, drain + (pf - drain) * (pump.flow / relief.rated_flow) ** 2  # no leakage: the upper end
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def hardware_lines(summary: dict[str, float]) -> list[str]:
    """The figures of :func:`hardware_summary` as readable lines (MPa, L/min, ms).

    Parameters
    ----------
    summary : dict
        :func:`hardware_summary` of a run.

    Returns
    -------
    list of str
    """
    lines = []
    if "supply_pressure_min" in summary:
        lines.append(f"pump-fed supply: {summary['supply_pressure_start'] * 1e-6:.4g} MPa at the start, lowest "
                     f"{summary['supply_pressure_min'] * 1e-6:.4g} MPa (sag {summary['supply_sag'] * 1e-6:.3g} MPa); "
                     f"pump node up to {summary['pump_pressure_max'] * 1e-6:.4g} MPa")
    for name, label in (("relief_1", "relief valve 1"), ("relief_2", "relief valve 2"),
                        ("relief_supply", "supply relief")):
        if f"{name}_peak_flow" not in summary:
            continue
        q, t_open = summary[f"{name}_peak_flow"], summary[f"{name}_open_time"]
        if t_open > 0.0:
            lines.append(f"{label}: open for {t_open * 1e3:.4g} ms, peak flow {q * 6e4:.3g} L/min")
        else:
            lines.append(f"{label}: stayed closed")
    for i in (1, 2):
        if f"line_{i}_peak_flow" in summary:
            re = summary[f"line_{i}_peak_reynolds"]
            lines.append(f"line {i}: peak flow {summary[f'line_{i}_peak_flow'] * 6e4:.3g} L/min, Reynolds number "
                         f"{re:.0f} ({'laminar' if re <= LAMINAR_REYNOLDS else 'above the laminar limit'})")
    return lines
