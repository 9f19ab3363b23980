"""Typed, frozen parameter objects for each element of the generic actuator model.

Each class holds the parameters of one physical element in SI units and checks
them on construction; none of them contains an algorithm (the physics lives in
:mod:`hydroact.physics`, the assembly in :mod:`hydroact.model`). Every field carries
its SI unit in ``metadata["unit"]``; the configuration layer parses user units
against it.

Element names follow Wells, Iversen, Davis & Jacobsen (1990), Fig. 1 / Table 1.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any

from .errors import ParameterError, shorten

__all__ = [
    "ParameterError",
    "Fluid",
    "Supply",
    "Piston",
    "Chamber",
    "Accumulator",
    "Valves",
    "Spool",
    "IndependentValves",
    "Servovalve",
    "Load",
    "InitialState",
    "unit_of",
]


def _f(default: Any, unit: str, doc: str) -> Any:
    return field(default=default, metadata={"unit": unit, "doc": doc})


def unit_of(cls: type, name: str) -> str:
    """SI unit string of field ``name`` of a component class ("" if dimensionless).

    Parameters
    ----------
    cls : type
        A component dataclass.
    name : str
        Field name.

    Returns
    -------
    str
        The unit, in pint syntax.
    """
    for f in fields(cls):
        if f.name == name:
            return str(f.metadata.get("unit", ""))
    raise KeyError(name)


class _Checked:
    """Validation helpers shared by the components (no physics here)."""

    _section = ""

    def _key(self, name: str) -> str:
        return f"{self._section}.{name}" if self._section else name

    def _finite(self, *names: str) -> None:
        """Each field a finite number (numpy scalars become Python numbers); ``None`` only where optional."""
        types = _field_types(type(self))
        for n in names:
            v = getattr(self, n)
            if type(v) is float and types.get(n) != "int":  # the common case (sweeps build many): no conversion
                if not math.isfinite(v):
                    raise ParameterError(self._key(n), "is NaN" if math.isnan(v) else "must be finite")
                continue
            if v is None:
                if "None" in types.get(n, ""):
                    continue
                raise ParameterError(self._key(n), "is required (got None)")
            if isinstance(v, bool) or not isinstance(v, numbers.Real):
                raise ParameterError(self._key(n), f"must be a number, got {shorten(repr(v))}")
            if types.get(n) == "int":
                if not (isinstance(v, numbers.Integral) or float(v).is_integer()):
                    raise ParameterError(self._key(n), f"must be a whole number, got {v!r}")
                object.__setattr__(self, n, int(v))
            elif type(v) is not float:
                try:
                    object.__setattr__(self, n, float(v))
                except OverflowError:
                    raise ParameterError(self._key(n), f"{shorten(v)} is too large") from None
            v = getattr(self, n)
            if math.isnan(v):
                raise ParameterError(self._key(n), "is NaN")
            if math.isinf(v):
                raise ParameterError(self._key(n), "must be finite")

    def _positive(self, *names: str) -> None:
        for n in names:
            if not getattr(self, n) > 0.0:
                raise ParameterError(self._key(n), f"must be > 0, got {getattr(self, n)!r}")

    def _nonnegative(self, *names: str) -> None:
        for n in names:
            if not getattr(self, n) >= 0.0:
                raise ParameterError(self._key(n), f"must be >= 0, got {getattr(self, n)!r}")

    def _check_all_finite(self) -> None:
        self._finite(*_unit_fields(type(self)))


@functools.lru_cache(maxsize=None)
def _field_types(cls: type) -> dict[str, str]:
    """Field name -> annotation text of a component class (read once per class)."""
    return {f.name: str(f.type) for f in fields(cls)}  # type: ignore[arg-type]


@functools.lru_cache(maxsize=None)
def _unit_fields(cls: type) -> tuple[str, ...]:
    """Names of the fields of a component class that carry a unit (read once per class)."""
    return tuple(f.name for f in fields(cls) if f.metadata.get("unit") is not None)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Fluid(_Checked):
    """Hydraulic fluid properties.

    Defaults: mineral oil ISO VG 32 at 40 C, density 870 kg/m^3 (Hopsan default);
    effective bulk modulus 1.2 GPa (1.0-1.5 GPa with a little entrained air).
    """

    density: float = _f(870.0, "kg/m^3", "fluid density")
    bulk_modulus: float = _f(1.2e9, "Pa", "effective bulk modulus of the fluid")
    ambient_pressure: float = _f(101325.0, "Pa", "absolute pressure outside the actuator")
    vapour_pressure: float = _f(3.0e3, "Pa", "absolute gas-release / vapour pressure: the cavitation floor")
    cavitation_width: float = _f(1.0e4, "Pa", "width of the smooth transition to the cavitation floor")
    _section = "fluid"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("density", "bulk_modulus", "cavitation_width")
        self._nonnegative("ambient_pressure", "vapour_pressure")


@dataclass(frozen=True)
class Supply(_Checked):
    """Constant supply and return pressures for each side (Table 1: Ps1, Ps2, PR1, PR2).

    All pressures are absolute. Defaults: 16 MPa supply (robot actuators run at
    7-21 MPa) and 0.3 MPa return (0.1-0.5 MPa typical).
    """

    supply_pressure_1: float = _f(16.0e6, "Pa", "supply pressure feeding chamber 1 (absolute)")
    supply_pressure_2: float = _f(16.0e6, "Pa", "supply pressure feeding chamber 2 (absolute)")
    return_pressure_1: float = _f(0.3e6, "Pa", "return pressure draining chamber 1 (absolute)")
    return_pressure_2: float = _f(0.3e6, "Pa", "return pressure draining chamber 2 (absolute)")
    _section = "supply"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._nonnegative("return_pressure_1", "return_pressure_2")
        for side in ("1", "2"):
            ps = getattr(self, f"supply_pressure_{side}")
            pr = getattr(self, f"return_pressure_{side}")
            if not ps > pr:
                raise ParameterError(
                    self._key(f"supply_pressure_{side}"),
                    f"supply pressure ({ps:g} Pa) must be above return pressure ({pr:g} Pa)",
                    (self._key(f"return_pressure_{side}"),),
                )


@dataclass(frozen=True)
class Piston(_Checked):
    """Double-acting piston: areas, stroke, mass, friction, leakage and end stops.

    ``area_1`` faces chamber 1 (pushes in +x), ``area_2`` chamber 2; a single-rod
    cylinder has ``area_2 < area_1``. Position is measured from mid-stroke.
    Defaults: 32 mm bore, 20 mm double rod (4.90 cm^2 each side), 100 mm stroke.
    """

    area_1: float = _f(4.901e-4, "m^2", "piston area facing chamber 1")
    area_2: float = _f(4.901e-4, "m^2", "piston area facing chamber 2")
    stroke: float = _f(0.1, "m", "full stroke; travel is -stroke/2 .. +stroke/2")
    mass: float = _f(0.5, "kg", "piston and rod mass")
    viscous_friction: float = _f(100.0, "N*s/m", "viscous friction coefficient")
    coulomb_friction: float = _f(20.0, "N", "Coulomb (sliding) friction force")
    stribeck_friction: float = _f(0.0, "N", "breakaway force; <= coulomb_friction disables the Stribeck term")
    stribeck_velocity: float = _f(0.01, "m/s", "Stribeck velocity")
    friction_velocity: float = _f(1.0e-3, "m/s", "regularisation velocity of the friction sign")
    leakage_coefficient: float = _f(0.0, "m^3/(s*Pa)", "cross-piston leakage from chamber 1 to 2 per Pa")
    end_stop_stiffness: float = _f(1.0e8, "N/m", "contact stiffness of the end stops")
    end_stop_damping: float = _f(1.0e4, "N*s/m", "contact damping of the end stops")
    external_force: float = _f(0.0, "N", "constant external force on the load, positive in +x")
    initial_position: float = _f(0.0, "m", "position at t = 0, from mid-stroke")
    _section = "piston"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("area_1", "area_2", "stroke", "mass", "stribeck_velocity", "friction_velocity")
        self._nonnegative(
            "viscous_friction", "coulomb_friction", "stribeck_friction",
            "leakage_coefficient", "end_stop_stiffness", "end_stop_damping",
        )
        if abs(self.initial_position) > 0.5 * self.stroke:
            raise ParameterError(self._key("initial_position"), "lies outside the stroke")


@dataclass(frozen=True)
class Chamber(_Checked):
    """Fluid chamber between the valves and one piston face (its fluid capacitance).

    Two forms: the physical one (``capacitance`` unset) uses
    ``C = (dead_volume + A (stroke/2 +- x) + A_acc x_acc) / bulk_modulus``, which
    varies with position; the paper's form gives a constant ``capacitance`` C_F.
    Default dead volume 5 cm^3 (valve ports, manifold and short hoses).
    """

    dead_volume: float = _f(5.0e-6, "m^3", "volume not swept by the piston (ports, hoses)")
    capacitance: float | None = _f(None, "m^3/Pa", "constant fluid capacitance C_F; unset = V/beta")
    _section = "chamber"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("dead_volume")
        if self.capacitance is not None:
            self._positive("capacitance")


@dataclass(frozen=True)
class Accumulator(_Checked):
    """Spring-mass-damper accumulator on one chamber: the intrinsic compliance.

    Its piston of ``area`` takes in fluid when the chamber pressure (above ambient)
    exceeds ``preload / area``; travel limits are optional. Use ``None`` in place
    of an accumulator for a rigid chamber wall.
    Defaults: 1 cm^2 piston of 20 g, 2e5 N/m spring, 1000 N s/m of damping (a
    restricted port: 1e11 Pa s/m^3, a 5 ms time constant b/k), and 20 mm of travel from
    its seat (2 cm^3, a compact spring accumulator on a robot-joint manifold; the default
    spring uses 8 mm of it at 16 MPa). The damping is what damps the default actuator's
    hydraulic mode (about 85 Hz): with the lightly damped 40 N s/m of earlier versions the
    closed loop was stable only through the smoothed Coulomb friction (gain margin -1.0 dB
    without it); with 1000 N s/m it keeps 12 dB of gain margin and 61 deg of phase margin
    with Coulomb friction left out. Softer springs reach the upper stop: the end-stop
    contact then makes the accumulator stiff, as on real hardware, and takes that damping
    away.
    """

    area: float = _f(1.0e-4, "m^2", "accumulator piston area")
    mass: float = _f(0.02, "kg", "accumulator piston mass")
    damping: float = _f(1000.0, "N*s/m", "accumulator viscous damping")
    stiffness: float = _f(2.0e5, "N/m", "accumulator spring stiffness")
    preload: float = _f(0.0, "N", "spring force at zero displacement")
    travel_min: float | None = _f(0.0, "m", "lower travel limit: the seat (unset = none)")
    travel_max: float | None = _f(0.02, "m", "upper travel limit (unset = none)")
    end_stop_stiffness: float = _f(1.0e8, "N/m", "contact stiffness at the travel limits")
    end_stop_damping: float = _f(1.0e3, "N*s/m", "contact damping at the travel limits")
    _section = "accumulator"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("area", "mass", "stiffness")
        self._nonnegative("damping", "preload", "end_stop_stiffness", "end_stop_damping")
        if self.travel_min is not None and self.travel_max is not None:
            if not self.travel_max > self.travel_min:
                raise ParameterError(self._key("travel_max"), "must be above travel_min")


@dataclass(frozen=True)
class Valves(_Checked):
    """Properties shared by the four metering orifices (supply 1, return 1, supply 2, return 2).

    Defaults: Cd 0.67 (Hopsan), laminar transition 1e4 Pa (Hopsan p_lam), closed
    leakage area 1e-11 m^2 so no chamber is ever hydraulically isolated.
    """

    discharge_coefficient: float = _f(0.67, "", "orifice discharge coefficient")
    laminar_pressure: float = _f(1.0e4, "Pa", "pressure drop below which the orifice law turns laminar")
    leakage_area: float = _f(1.0e-11, "m^2", "area left open when a valve is closed")
    _section = "valves"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("discharge_coefficient", "laminar_pressure")
        self._nonnegative("leakage_area")
        if self.discharge_coefficient > 1.0:
            raise ParameterError(self._key("discharge_coefficient"), "must be <= 1")


@dataclass(frozen=True)
class Spool(_Checked):
    """4-way spool geometry: the fixed area relationship between the four edges.

    Spool position ``x`` opens supply->1 and 2->return for ``x > 0``. Edge areas are
    ``gradient * (+-x - lap)``; the side-2 edges use ``gradient * side2_gradient_ratio``
    (set it to area_2/area_1 to match an asymmetric cylinder).
    Defaults: 0.5 mm stroke and a 5.4 mm port width give 2.7 mm^2 per edge,
    ~15 L/min at 16 MPa (a Moog G761-size servovalve); 2 um underlap.
    """

    area_gradient: float = _f(5.4e-3, "m", "area gradient (port width) of the side-1 edges, m^2 per m")
    max_stroke: float = _f(0.5e-3, "m", "spool travel from null to either end")
    side2_gradient_ratio: float = _f(1.0, "", "side-2 edge gradient over side-1 edge gradient")
    lap_supply_1: float = _f(-2.0e-6, "m", "lap of the supply->1 edge (>0 overlap, <0 underlap)")
    lap_return_1: float = _f(-2.0e-6, "m", "lap of the 1->return edge")
    lap_supply_2: float = _f(-2.0e-6, "m", "lap of the supply->2 edge")
    lap_return_2: float = _f(-2.0e-6, "m", "lap of the 2->return edge")
    _section = "spool"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("area_gradient", "max_stroke", "side2_gradient_ratio")
        for n in ("lap_supply_1", "lap_return_1", "lap_supply_2", "lap_return_2"):
            if getattr(self, n) >= self.max_stroke:
                raise ParameterError(self._key(n), "overlap must be smaller than max_stroke")

    def max_areas(self) -> tuple[float, float, float, float]:
        """Fully open areas of the four edges (s1, r1, s2, r2) [m^2]."""
        w1 = self.area_gradient
        w2 = w1 * self.side2_gradient_ratio
        xm = self.max_stroke
        return (
            w1 * (xm - self.lap_supply_1),
            w1 * (xm - self.lap_return_1),
            w2 * (xm - self.lap_supply_2),
            w2 * (xm - self.lap_return_2),
        )


@dataclass(frozen=True)
class IndependentValves(_Checked):
    """Four independently commanded valves (independent metering hardware).

    Any maximum area left unset takes the fully open area of the matching
    :class:`Spool` edge, so that fixed and independent control are compared on the
    same hardware limits.
    """

    max_area_supply_1: float | None = _f(None, "m^2", "maximum area of the supply->1 valve")
    max_area_return_1: float | None = _f(None, "m^2", "maximum area of the 1->return valve")
    max_area_supply_2: float | None = _f(None, "m^2", "maximum area of the supply->2 valve")
    max_area_return_2: float | None = _f(None, "m^2", "maximum area of the 2->return valve")
    _section = "independent_valves"

    def __post_init__(self) -> None:
        self._check_all_finite()
        for f in fields(self):
            if getattr(self, f.name) is not None:
                self._positive(f.name)

    def resolved(self, spool: Spool) -> tuple[float, float, float, float]:
        """Maximum areas (s1, r1, s2, r2) [m^2], defaults taken from ``spool``."""
        dflt = spool.max_areas()
        own = (self.max_area_supply_1, self.max_area_return_1, self.max_area_supply_2, self.max_area_return_2)
        return tuple(d if o is None else o for o, d in zip(own, dflt))  # type: ignore[return-value]


@dataclass(frozen=True)
class Servovalve(_Checked):
    """Dynamics from valve command to valve opening, applied to each valve channel.

    ``order = 1``: first-order lag with ``time_constant`` (the paper's assumption).
    ``order = 2``: ``natural_frequency`` and ``damping_ratio`` (Hopsan's servovalve).
    Default: 1st order, 3 ms (a ~50 Hz servovalve; 2-5 ms is typical).
    """

    order: int = _f(1, "", "1 = first-order lag, 2 = second-order")
    time_constant: float = _f(3.0e-3, "s", "first-order time constant")
    natural_frequency: float = _f(2 * math.pi * 100.0, "rad/s", "second-order natural frequency")
    damping_ratio: float = _f(0.7, "", "second-order damping ratio")
    _section = "servovalve"

    def __post_init__(self) -> None:
        if isinstance(self.order, bool) or self.order not in (1, 2):
            raise ParameterError(self._key("order"), f"must be 1 or 2, got {shorten(repr(self.order))}")
        self._finite("order", "time_constant", "natural_frequency", "damping_ratio")
        self._positive("time_constant", "natural_frequency", "damping_ratio")


@dataclass(frozen=True)
class Load(_Checked):
    """Mass-spring-damper load rigidly coupled to the piston rod (Table 1: ML, BL, KL).

    Default: 20 kg effective mass (a robot limb reflected to the actuator),
    200 N s/m damping, and a 5e5 N/m spring (5 kN at 10 mm: a limb working against
    a compliant environment or a balancing spring). The spring matters to the
    paper's rise-time trend: moving against it needs a pressure change, which the
    accumulators must absorb first. With no spring, a 4-way valve's step is
    velocity-limited and softer accumulators make it faster but less damped.
    """

    mass: float = _f(20.0, "kg", "load mass")
    damping: float = _f(200.0, "N*s/m", "load damping")
    stiffness: float = _f(5.0e5, "N/m", "load stiffness (spring to ground, zero force at x = 0)")
    _section = "load"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._nonnegative("mass", "damping", "stiffness")


INITIAL_MODES = ("steady", "given")


@dataclass(frozen=True)
class InitialState(_Checked):
    """Where a simulation starts.

    ``mode = "steady"`` (the default): at rest, holding the initial commands, in the
    rest state found by :mod:`hydroact.model.equilibrium` (every other field unused).
    ``mode = "given"``: from the state given here, e.g. a start-up with both chambers at
    tank pressure. Anything left unset takes the documented default: the piston at
    ``piston.initial_position`` at rest, each chamber at its side's return pressure,
    each accumulator at rest where its spring balances that pressure (seat and stops
    included), the spool at null / every independent valve closed, the valve rates and
    the integrator state zero. The experiments command from the given position: a step
    of amplitude A goes from ``position`` to ``position + A`` (the position command holds
    ``position`` until the step), so the move reported is the move commanded.
    """

    mode: str = field(default="steady", metadata={"unit": None, "doc": "steady (rest state) or given"})
    position: float | None = _f(None, "m", "piston position from mid-stroke (unset = piston.initial_position)")
    velocity: float = _f(0.0, "m/s", "piston and load velocity")
    p1: float | None = _f(None, "Pa", "chamber 1 pressure, absolute (unset = return_pressure_1)")
    p2: float | None = _f(None, "Pa", "chamber 2 pressure, absolute (unset = return_pressure_2)")
    accumulator_1_position: float | None = _f(None, "m", "accumulator 1 displacement (unset = spring balance)")
    accumulator_1_velocity: float = _f(0.0, "m/s", "accumulator 1 velocity")
    accumulator_2_position: float | None = _f(None, "m", "accumulator 2 displacement (unset = spring balance)")
    accumulator_2_velocity: float = _f(0.0, "m/s", "accumulator 2 velocity")
    spool_position: float = _f(0.0, "m", "spool position (fixed-area control)")
    area_s1: float = _f(0.0, "m^2", "open area of the supply->1 valve (independent area control)")
    area_r1: float = _f(0.0, "m^2", "open area of the 1->return valve (independent area control)")
    area_s2: float = _f(0.0, "m^2", "open area of the supply->2 valve (independent area control)")
    area_r2: float = _f(0.0, "m^2", "open area of the 2->return valve (independent area control)")
    integral_error: float = _f(0.0, "m*s", "controller integrator state")
    _section = "initial"

    def __post_init__(self) -> None:
        if self.mode not in INITIAL_MODES:
            raise ParameterError(self._key("mode"), f"must be 'steady' or 'given', got {self.mode!r}")
        self._check_all_finite()
        self._nonnegative("area_s1", "area_r1", "area_s2", "area_r2")
        for n in ("p1", "p2"):
            if getattr(self, n) is not None and not getattr(self, n) > 0.0:
                raise ParameterError(self._key(n), f"must be > 0 (an absolute pressure), got {getattr(self, n)!r}")
        if self.mode == "steady":
            for f in fields(self):
                if f.name != "mode" and getattr(self, f.name) != f.default:
                    raise ParameterError(self._key(f.name), "is only used with mode = 'given' (the steady "
                                                            "start finds the whole state itself)")
