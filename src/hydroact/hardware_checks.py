"""Checks between the hardware components of one actuator (each component checks itself on construction).

Every check raises :class:`~hydroact.errors.ParameterError` with the key of the value at fault
and, in the message, the limit it breaks and the key that sets the limit. The actuator is
taken as an argument (this module does not import :mod:`hydroact.actuator`).
"""

from __future__ import annotations

from typing import Any

from .components import GasAccumulator, ReliefValve
from .errors import ParameterError

__all__ = ["check", "drain_pressure", "supply_ceiling"]

_RELIEF_SIDE = {"relief_1": 1, "relief_2": 2, "supply_relief": 1}


def drain_pressure(act: Any, relief: str) -> float:
    """Nominal absolute pressure ``relief`` drains to [Pa]: the tank's, else its side's return pressure.

    Parameters
    ----------
    act : Actuator
        The actuator.
    relief : str
        ``"relief_1"``, ``"relief_2"`` or ``"supply_relief"`` (drains to return side 1).
    """
    if relief not in _RELIEF_SIDE:
        raise KeyError(relief)
    return _drain(act, relief)[0]


def _drain(act: Any, relief: str) -> tuple[float, str]:
    """(pressure, key that sets it) of the node ``relief`` drains to."""
    if act.tank is not None:
        return act.tank.pressure, "tank.pressure"
    key = f"supply.return_pressure_{_RELIEF_SIDE[relief]}"
    return getattr(act.supply, key.split(".")[1]), key


def supply_ceiling(act: Any, side: int) -> tuple[float, str]:
    """The highest supply pressure side ``side``'s valves can see [Pa], with the key that sets it.

    Its nominal ``supply.supply_pressure_i``; when a pump with a supply relief feeds the side,
    the relief's full-flow pressure if that is higher (the pump node can rise to it).

    Parameters
    ----------
    act : Actuator
        The actuator.
    side : int
        1 or 2.
    """
    key = f"supply.supply_pressure_{side}"
    best = (getattr(act.supply, f"supply_pressure_{side}"), key)
    if act.pump is not None and side in act.pump.fed_sides() and act.supply_relief is not None:
        pf = act.supply_relief.resolved_full_flow_pressure(act.fluid.ambient_pressure)
        if pf > best[0]:
            best = (pf, "supply_relief.full_flow_pressure")
    return best


def check(act: Any) -> None:
    """Every check between components of ``act``; raises :class:`ParameterError` on the first failure.

    Parameters
    ----------
    act : Actuator
        The actuator (its components already valid one by one).
    """
    _check_supply_hardware(act)
    for relief in ("relief_1", "relief_2", "supply_relief"):
        if getattr(act, relief) is not None:
            _check_relief(act, relief)
    for side in (1, 2):
        acc = getattr(act, f"accumulator_{side}")
        if isinstance(acc, GasAccumulator):
            limit, by = supply_ceiling(act, side)
            _check_precharge(act, acc, f"accumulator_{side}", limit, by, "the highest supply pressure it sees")
    if act.supply_accumulator is not None:
        _check_supply_accumulator(act)
    if act.tank is not None:
        for side in (1, 2):
            ps = getattr(act.supply, f"supply_pressure_{side}")
            if not act.tank.pressure < ps:
                raise ParameterError("tank.pressure", f"must be below the supply pressure (supply.supply_pressure_"
                                     f"{side} = {ps:g} Pa), got {act.tank.pressure:g} Pa",
                                     (f"supply.supply_pressure_{side}",))


def _check_supply_hardware(act: Any) -> None:
    for key in ("supply_relief", "supply_accumulator"):
        if getattr(act, key) is not None and act.pump is None:
            raise ParameterError(key, "needs a [pump]: it sits on the pump-fed supply (add a pump or remove it)",
                                 ("pump",))


def _check_relief(act: Any, relief: str) -> None:
    valve: ReliefValve = getattr(act, relief)
    p_t, by = _drain(act, relief)
    if not valve.cracking_pressure > p_t:
        raise ParameterError(f"{relief}.cracking_pressure", f"must be above the pressure it drains to "
                             f"({by} = {p_t:g} Pa), got {valve.cracking_pressure:g} Pa", (by,))
    if valve.hysteresis > 0.0 and not valve.closing_pressure() > p_t:
        raise ParameterError(f"{relief}.hysteresis", f"closes the valve only at {valve.closing_pressure():g} Pa, "
                             f"not above the pressure it drains to ({by} = {p_t:g} Pa): it would never close",
                             (f"{relief}.cracking_pressure", by))
    pa = act.fluid.ambient_pressure
    if valve.full_flow_pressure is None and not valve.resolved_full_flow_pressure(pa) > valve.cracking_pressure:
        raise ParameterError(f"{relief}.cracking_pressure", f"must be above the ambient pressure (fluid.ambient_"
                             f"pressure = {pa:g} Pa) for the default full_flow_pressure (a 10 % override); "
                             f"got {valve.cracking_pressure:g} Pa", ("fluid.ambient_pressure",))


def _check_precharge(act: Any, acc: GasAccumulator, key: str, limit: float, by: str, what: str) -> None:
    pa = act.fluid.ambient_pressure
    p0 = acc.precharge_pressure
    if not p0 > pa:
        raise ParameterError(f"{key}.precharge_pressure", f"must be above the ambient pressure "
                             f"(fluid.ambient_pressure = {pa:g} Pa; precharges are absolute), got {p0:g} Pa",
                             ("fluid.ambient_pressure",))
    if not p0 < limit:
        raise ParameterError(f"{key}.precharge_pressure", f"must be below {what} ({by} = {limit:g} Pa), got "
                             f"{p0:g} Pa: the poppet would never open", (by,))


def _check_supply_accumulator(act: Any) -> None:
    if act.supply_relief is not None:
        limit, by = act.supply_relief.cracking_pressure, "supply_relief.cracking_pressure"
        what = "the supply relief's cracking pressure"
    else:
        limit, by = max(((getattr(act.supply, f"supply_pressure_{i}"), f"supply.supply_pressure_{i}")
                         for i in act.pump.fed_sides()), key=lambda pk: pk[0])  # the first side on a tie
        what = "the nominal supply pressure"
    _check_precharge(act, act.supply_accumulator, "supply_accumulator", limit, by, what)
