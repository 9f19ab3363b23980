"""The complete description of one actuator: every component, one frozen object."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from .components import (
    Accumulator,
    Chamber,
    Fluid,
    IndependentValves,
    InitialState,
    Load,
    ParameterError,
    Piston,
    Servovalve,
    Spool,
    Supply,
    Valves,
)
from .controllers import Controller, FixedAreaController

__all__ = ["Actuator", "SECTIONS"]

#: Component sections of an :class:`Actuator`, in the order a config file lists them.
SECTIONS = (
    "fluid", "supply", "piston", "chamber_1", "chamber_2", "accumulator_1", "accumulator_2",
    "valves", "spool", "independent_valves", "servovalve", "load", "controller", "initial",
)


@dataclass(frozen=True)
class Actuator:
    """A double-acting hydraulic actuator as in Wells et al. (1990), Fig. 1.

    Parameters
    ----------
    fluid, supply, piston : component
        Fluid properties, supply/return pressures, the piston.
    chamber_1, chamber_2 : Chamber
        Fluid capacitance of each side.
    accumulator_1, accumulator_2 : Accumulator or None
        The intrinsic compliance on each chamber; ``None`` is a rigid wall.
    valves : Valves
        Orifice properties shared by the four valves.
    spool : Spool
        4-way spool geometry (used by fixed-area control; also sets the default
        maximum areas of the independent valves).
    independent_valves : IndependentValves
        Maximum areas of the four valves under independent area control.
    servovalve : Servovalve
        Valve dynamics.
    load : Load
        Mass-spring-damper load.
    controller : Controller
        The control law.
    initial : InitialState
        Where simulations start: the rest state (default) or a given state.
    name : str
        A label.
    """

    fluid: Fluid = field(default_factory=Fluid)
    supply: Supply = field(default_factory=Supply)
    piston: Piston = field(default_factory=Piston)
    chamber_1: Chamber = field(default_factory=Chamber)
    chamber_2: Chamber = field(default_factory=Chamber)
    accumulator_1: Accumulator | None = field(default_factory=Accumulator)
    accumulator_2: Accumulator | None = field(default_factory=Accumulator)
    valves: Valves = field(default_factory=Valves)
    spool: Spool = field(default_factory=Spool)
    independent_valves: IndependentValves = field(default_factory=IndependentValves)
    servovalve: Servovalve = field(default_factory=Servovalve)
    load: Load = field(default_factory=Load)
    controller: Controller = field(default_factory=FixedAreaController)
    initial: InitialState = field(default_factory=InitialState)
    name: str = "actuator"

    def __post_init__(self) -> None:
        expected = {
            "fluid": Fluid, "supply": Supply, "piston": Piston, "chamber_1": Chamber,
            "chamber_2": Chamber, "valves": Valves, "spool": Spool,
            "independent_valves": IndependentValves, "servovalve": Servovalve,
            "load": Load, "controller": Controller, "initial": InitialState,
        }
        for key, cls in expected.items():
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(key, f"must be a {cls.__name__}, got {type(getattr(self, key)).__name__}")
        for key in ("accumulator_1", "accumulator_2"):
            acc = getattr(self, key)
            if acc is not None and not isinstance(acc, Accumulator):
                raise ParameterError(key, f"must be an Accumulator or None, got {type(acc).__name__}")
        if not isinstance(self.name, str):
            raise ParameterError("name", f"must be a string, got {type(self.name).__name__}")
        p_amb = self.fluid.ambient_pressure
        for side in ("supply_pressure_1", "supply_pressure_2"):
            p_s = getattr(self.supply, side)
            if not p_amb < p_s:  # the supply could not push the rod out against the atmosphere
                raise ParameterError("fluid.ambient_pressure", f"must be below the supply pressure "
                                     f"(supply.{side} = {p_s:g} Pa), got {p_amb:g} Pa")
        self._check_initial()

    def _check_initial(self) -> None:
        ini = self.initial
        if ini.mode != "given":
            return
        half = 0.5 * self.piston.stroke
        if ini.position is not None and abs(ini.position) > half:
            raise ParameterError("initial.position", f"lies outside the stroke (+-{half:g} m)")
        if abs(ini.spool_position) > self.spool.max_stroke:
            raise ParameterError("initial.spool_position", f"exceeds the spool stroke ({self.spool.max_stroke:g} m)")
        for name, amax in zip(("area_s1", "area_r1", "area_s2", "area_r2"),
                              self.independent_valves.resolved(self.spool)):
            if getattr(ini, name) > amax:
                raise ParameterError(f"initial.{name}", f"exceeds the valve's maximum area ({amax:g} m^2)")
        for i, acc in ((1, self.accumulator_1), (2, self.accumulator_2)):
            given = getattr(ini, f"accumulator_{i}_position") is not None or getattr(ini, f"accumulator_{i}_velocity")
            if acc is None and given:
                raise ParameterError(f"initial.accumulator_{i}_position", f"accumulator_{i} is absent (rigid wall)")

    def replace(self, **changes: Any) -> "Actuator":
        """A copy with whole components replaced, e.g. ``replace(accumulator_1=None)``."""
        return dataclasses.replace(self, **changes)

    def with_values(self, **dotted: Any) -> "Actuator":
        """A copy with single parameters changed by dotted key.

        Example: ``act.with_values(**{"accumulator_1.stiffness": 1e5})``. The key
        ``accumulators.FIELD`` sets the field on both accumulators.
        """
        comps: dict[str, Any] = {}
        for key, value in dotted.items():
            section, _, name = key.partition(".")
            targets = ("accumulator_1", "accumulator_2") if section == "accumulators" else (section,)
            for sec in targets:
                if sec not in SECTIONS:
                    raise ParameterError(key, f"unknown section {sec!r}")
                comp = comps.get(sec, getattr(self, sec))
                if comp is None:
                    raise ParameterError(key, f"{sec} is absent (rigid wall); add it first")
                if not name or name not in {f.name for f in dataclasses.fields(comp) if f.init}:
                    raise ParameterError(key, f"unknown parameter {name!r} of {sec}")
                comps[sec] = dataclasses.replace(comp, **{name: value})
        return dataclasses.replace(self, **comps)

    @property
    def start_position(self) -> float:
        """Where the piston is at t = 0 [m, from mid-stroke]: ``initial.position`` when a given start sets it,
        else ``piston.initial_position``. The experiments command from here (a step goes to this plus its
        amplitude), so that the commanded move is the move that starts from the actual position."""
        ini = self.initial
        return ini.position if ini.mode == "given" and ini.position is not None else self.piston.initial_position

    @property
    def stall_force(self) -> float:
        """Force at zero velocity with full supply on side 1 and return on side 2 [N]."""
        p, s, a = self.fluid.ambient_pressure, self.supply, self.piston
        return (s.supply_pressure_1 - p) * a.area_1 - (s.return_pressure_2 - p) * a.area_2
