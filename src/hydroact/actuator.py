"""The complete description of one actuator: every component, one frozen object."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from . import hardware_checks
from .components import (
    Accumulator,
    Chamber,
    Fluid,
    GasAccumulator,
    IndependentValves,
    InitialState,
    Line,
    Load,
    ParameterError,
    Piston,
    Pump,
    ReliefValve,
    Servovalve,
    Spool,
    Supply,
    Tank,
    Valves,
)
from .controllers import Controller, FixedAreaController

__all__ = ["Actuator", "SECTIONS", "OPTIONAL_SECTIONS"]

#: Component sections of an :class:`Actuator`, in the order a config file lists them.
SECTIONS = (
    "fluid", "supply", "pump", "supply_relief", "supply_accumulator", "tank", "piston", "chamber_1", "chamber_2",
    "accumulator_1", "accumulator_2", "relief_1", "relief_2", "line_1", "line_2",
    "valves", "spool", "independent_valves", "servovalve", "load", "controller", "initial",
)

#: The hardware sections that are absent (``None``) unless given, with their component class.
OPTIONAL_SECTIONS: dict[str, type] = {
    "pump": Pump, "supply_relief": ReliefValve, "supply_accumulator": GasAccumulator, "tank": Tank,
    "relief_1": ReliefValve, "relief_2": ReliefValve, "line_1": Line, "line_2": Line,
}

#: What a given start (``[initial] mode = "given"``) does not cover: it sets no state of these.
_NOT_GIVEN = ("pump", "tank", "line_1", "line_2")


@dataclass(frozen=True)
class Actuator:
    """A double-acting hydraulic actuator as in Wells et al. (1990), Fig. 1.

    Parameters
    ----------
    fluid, supply, piston : component
        Fluid properties, supply/return pressures, the piston.
    chamber_1, chamber_2 : Chamber
        Fluid capacitance of each side.
    accumulator_1, accumulator_2 : Accumulator, GasAccumulator or None
        The intrinsic compliance on each chamber: a spring accumulator, a gas-charged one,
        or ``None`` for a rigid wall.
    relief_1, relief_2 : ReliefValve or None
        Relief valve from each chamber to the return (absent by default).
    line_1, line_2 : Line or None
        Hose between each side's valves and its chamber (absent: the valves sit on the chamber).
    pump : Pump or None
        A pump-fed supply in place of the ideal supply pressures of the side(s) it feeds.
    supply_relief : ReliefValve or None
        Relief valve on the pump's outlet (needs ``pump``).
    supply_accumulator : GasAccumulator or None
        Gas accumulator on the pump-fed supply node (needs ``pump``).
    tank : Tank or None
        A return line into a tank, in place of the ideal return pressures.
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
    accumulator_1: Accumulator | GasAccumulator | None = field(default_factory=Accumulator)
    accumulator_2: Accumulator | GasAccumulator | None = field(default_factory=Accumulator)
    relief_1: ReliefValve | None = None
    relief_2: ReliefValve | None = None
    line_1: Line | None = None
    line_2: Line | None = None
    pump: Pump | None = None
    supply_relief: ReliefValve | None = None
    supply_accumulator: GasAccumulator | None = None
    tank: Tank | None = None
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
            if acc is not None and not isinstance(acc, (Accumulator, GasAccumulator)):
                raise ParameterError(key, f"must be an Accumulator, a GasAccumulator or None, got {type(acc).__name__}")
        for key, cls in OPTIONAL_SECTIONS.items():
            comp = getattr(self, key)
            if comp is not None and not isinstance(comp, cls):
                raise ParameterError(key, f"must be a {cls.__name__} or None, got {type(comp).__name__}")
        if not isinstance(self.name, str):
            raise ParameterError("name", f"must be a string, got {type(self.name).__name__}")
        p_amb = self.fluid.ambient_pressure
        for side in ("supply_pressure_1", "supply_pressure_2"):
            p_s = getattr(self.supply, side)
            if not p_amb < p_s:  # the supply could not push the rod out against the atmosphere
                raise ParameterError("fluid.ambient_pressure", f"must be below the supply pressure "
                                     f"(supply.{side} = {p_s:g} Pa), got {p_amb:g} Pa")
        hardware_checks.check(self)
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
            if isinstance(acc, GasAccumulator) and given:
                raise ParameterError(f"initial.accumulator_{i}_position", f"accumulator_{i} is a gas accumulator: "
                                     "a given start puts it at rest at the chamber's pressure (leave this unset)")
        uncovered = [k for k in _NOT_GIVEN if getattr(self, k) is not None]
        if self.servovalve.hysteresis > 0.0:
            uncovered.append("servovalve.hysteresis")
        if uncovered:
            raise ParameterError("initial.mode", f"a given start does not cover {', '.join(uncovered)} "
                                 "(their states have no given values): use mode = 'steady'")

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
                    what = "absent (rigid wall)" if sec.startswith("accumulator_") else "absent"
                    raise ParameterError(key, f"{sec} is {what}; add it first (a [{sec}] table, "
                                              f"--set {sec}.present=true, or Actuator.replace)")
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

    def drain_pressure(self, relief: str) -> float:
        """Nominal absolute pressure a relief valve drains to, ``p_t0`` [Pa].

        ``tank.pressure`` with a [tank]; else the return pressure of its side
        (``supply.return_pressure_1`` for ``supply_relief``).

        Parameters
        ----------
        relief : str
            ``"relief_1"``, ``"relief_2"`` or ``"supply_relief"``.
        """
        return hardware_checks.drain_pressure(self, relief)

    @property
    def stall_force(self) -> float:
        """Force at zero velocity with full supply on side 1 and return on side 2 [N]."""
        p, s, a = self.fluid.ambient_pressure, self.supply, self.piston
        return (s.supply_pressure_1 - p) * a.area_1 - (s.return_pressure_2 - p) * a.area_2
