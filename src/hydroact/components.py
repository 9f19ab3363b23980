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
    "GasAccumulator",
    "ReliefValve",
    "Pump",
    "Tank",
    "Line",
    "PUMP_FEEDS",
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

    def _within(self, name: str, lo: float, hi: float, *, open_lo: bool = False) -> None:
        """``lo <= value <= hi`` (``lo < value`` with ``open_lo``), else an error naming both limits."""
        v = getattr(self, name)
        ok = (v > lo if open_lo else v >= lo) and v <= hi
        if not ok:
            raise ParameterError(self._key(name), f"must lie in {'(' if open_lo else '['}{lo:g}, {hi:g}], got {v!r}")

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

    The effective bulk modulus at pressure ``p`` counts free entrained air (Merritt 1967,
    section 2.5): with ``r = x/(1-x) (p_a/p)^(1/n)`` the air volume over the liquid volume,
    ``beta_e = beta (1 + r) / (1 + r beta / (n p))`` (``= beta`` without air).

    Defaults: mineral oil ISO VG 32 at 40 C, density 870 kg/m^3 (Hopsan default);
    effective bulk modulus 1.2 GPa (1.0-1.5 GPa with a little entrained air); kinematic
    viscosity 32 mm^2/s (the VG 32 grade's nominal value at 40 C, used by hoses only); no
    free air (the bulk modulus then applies at every pressure), and air that compresses
    adiabatically (n = 1.4) when there is some.
    """

    density: float = _f(870.0, "kg/m^3", "fluid density")
    bulk_modulus: float = _f(1.2e9, "Pa", "effective bulk modulus of the fluid")
    ambient_pressure: float = _f(101325.0, "Pa", "absolute pressure outside the actuator")
    vapour_pressure: float = _f(3.0e3, "Pa", "absolute gas-release / vapour pressure: the cavitation floor")
    cavitation_width: float = _f(1.0e4, "Pa", "width of the smooth transition to the cavitation floor")
    kinematic_viscosity: float = _f(32.0e-6, "m^2/s", "kinematic viscosity (hose resistance)")
    air_fraction: float = _f(0.0, "", "volume fraction of free air at ambient pressure, 0 <= x < 1")
    air_polytropic_exponent: float = _f(1.4, "", "polytropic exponent of the free air, 1 (isothermal) .. 1.4")
    _section = "fluid"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("density", "bulk_modulus", "cavitation_width", "kinematic_viscosity")
        self._nonnegative("ambient_pressure", "vapour_pressure", "air_fraction")
        if not self.air_fraction < 1.0:
            raise ParameterError(self._key("air_fraction"),
                                 f"must be < 1 (a volume fraction), got {self.air_fraction!r}")
        self._within("air_polytropic_exponent", 1.0, 1.4)

    @property
    def dynamic_viscosity(self) -> float:
        """Dynamic viscosity ``mu = rho nu`` [Pa s]."""
        return self.density * self.kinematic_viscosity


@dataclass(frozen=True)
class Supply(_Checked):
    """Constant supply and return pressures for each side (Table 1: Ps1, Ps2, PR1, PR2).

    All pressures are absolute. With a [pump] the supply pressures of the side(s) it
    feeds, and with a [tank] the return pressures, are nominal values (the start guess of
    the rest state and the control laws' value); the pump and tank nodes have their own.

    Defaults: 16 MPa supply (robot actuators run at 7-21 MPa) and 0.3 MPa return
    (0.1-0.5 MPa typical).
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
    preload: float = _f(0.0, "N", "spring force at zero displacement (< 0, tension: only without a seat)")
    travel_min: float | None = _f(0.0, "m", "lower travel limit: the seat (unset = none)")
    travel_max: float | None = _f(0.02, "m", "upper travel limit (unset = none)")
    end_stop_stiffness: float = _f(1.0e8, "N/m", "contact stiffness at the travel limits")
    end_stop_damping: float = _f(1.0e3, "N*s/m", "contact damping at the travel limits")
    _section = "accumulator"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("area", "mass", "stiffness")
        self._nonnegative("damping", "end_stop_stiffness", "end_stop_damping")
        if self.preload < 0.0 and self.travel_min is not None:  # tension at x = 0 would pull it off its seat
            raise ParameterError(self._key("preload"), f"must be >= 0 with a seat (travel_min set), got "
                                 f"{self.preload!r}; a spring in tension needs travel_min unset",
                                 (self._key("travel_min"),))
        if self.travel_min is not None and self.travel_max is not None:
            if not self.travel_max > self.travel_min:
                raise ParameterError(self._key("travel_max"), "must be above travel_min")


@dataclass(frozen=True)
class GasAccumulator(_Checked):
    """Gas-charged (bladder, diaphragm or piston) accumulator: a nitrogen precharge behind a poppet.

    Fluid volume ``Vf`` enters through an inlet of laminar resistance ``R`` and inertance
    ``L``; the gas of volume ``Vg = V0 - Vf`` follows ``p_g = p0 (V0/Vg)^n`` (polytropic), or
    with ``thermal_time_constant`` tau set, ``p_g = p0 (V0/Vg) theta`` with the gas
    temperature ratio ``theta`` relaxing to the wall's in tau (``gamma`` the heat capacity
    ratio): isothermal for slow motions, adiabatic for fast ones. The port obeys
    ``L dq/dt = p - p_g - R q + p_stop``: below the precharge the poppet closes (a stiff,
    critically damped seat at ``Vf = 0``, no flow out, no chattering) and ``max_fluid_volume``
    is the upper stop (the bladder fully squeezed). At rest ``p_g`` equals the node pressure.
    All pressures are absolute.

    Defaults: a 0.075 L diaphragm accumulator (catalogue sizes 0.075-0.16 L) precharged with
    nitrogen to 4 MPa, a quarter of the 16 MPa supply (the 4:1 ratio of highest working
    pressure to precharge that makers allow), compressing adiabatically (n = 1.4, the
    conservative choice for fast actuator motions), up to 75 % of the gas volume in fluid
    (that 4:1 ratio, isothermally); a 1e9 Pa s/m^3 inlet restrictor and 5e5 kg/m^4 of port
    inertance (870 kg/m^3 over 3 mm of 5.3 mm^2 bore).
    """

    precharge_pressure: float = _f(4.0e6, "Pa", "gas precharge pressure p0, absolute (at zero fluid)")
    gas_volume: float = _f(7.5e-5, "m^3", "gas volume V0 at the precharge (the accumulator's size)")
    polytropic_exponent: float = _f(1.4, "", "n of p V^n = const, 1 (isothermal) .. 1.4 (adiabatic)")
    thermal_time_constant: float | None = _f(None, "s", "gas thermal time constant (unset = polytropic)")
    heat_capacity_ratio: float = _f(1.4, "", "gamma of the gas (thermal model only), 1 < gamma <= 1.67")
    inlet_resistance: float = _f(1.0e9, "Pa*s/m^3", "laminar resistance of the inlet restrictor")
    inlet_inertance: float = _f(5.0e5, "kg/m^4", "fluid inertance of the port (rho length / area)")
    max_fluid_volume: float | None = _f(None, "m^3", "largest fluid volume, below gas_volume (unset = 0.75 V0)")
    _section = "accumulator"

    #: Seat stiffness over the gas stiffness at the precharge (``k_s = 1000 n p0 / V0``).
    SEAT_STIFFNESS_RATIO = 1000.0

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("precharge_pressure", "gas_volume", "inlet_inertance")
        self._nonnegative("inlet_resistance")
        self._within("polytropic_exponent", 1.0, 1.4)
        self._within("heat_capacity_ratio", 1.0, 1.67, open_lo=True)
        if self.thermal_time_constant is not None:
            self._positive("thermal_time_constant")
        if self.max_fluid_volume is not None:
            self._positive("max_fluid_volume")
            if not self.max_fluid_volume < self.gas_volume:
                raise ParameterError(self._key("max_fluid_volume"), f"must be below gas_volume "
                                     f"({self.gas_volume:g} m^3), got {self.max_fluid_volume:g} m^3",
                                     (self._key("gas_volume"),))

    @property
    def thermal(self) -> bool:
        """Whether the gas follows the thermal (time-constant) model instead of a fixed exponent."""
        return self.thermal_time_constant is not None

    def resolved_max_fluid_volume(self) -> float:
        """Upper fluid-volume limit ``Vmax`` [m^3]: ``max_fluid_volume``, or 0.75 ``gas_volume`` when unset."""
        return 0.75 * self.gas_volume if self.max_fluid_volume is None else self.max_fluid_volume

    def rest_exponent(self) -> float:
        """Exponent of the charge curve at rest [-]: ``polytropic_exponent``, or 1 for the thermal model
        (at rest the gas is at the wall temperature, ``theta = 1``: isothermal)."""
        return 1.0 if self.thermal else self.polytropic_exponent

    def gas_volume_at(self, pressure: float) -> float:
        """Gas volume at rest under ``pressure`` [m^3]: ``V0 (p0/p)^(1/n)`` (``n`` of :meth:`rest_exponent`).

        Below the precharge the poppet is closed and the gas keeps ``V0`` (the seat's small
        deflection, 1/1000 of the gas compliance, is left out). Not limited by ``Vmax``: above
        the pressure of :meth:`gas_pressure` at ``Vmax`` the fluid sits on the upper stop.

        Parameters
        ----------
        pressure : float
            Absolute pressure at the accumulator's port [Pa], > 0.

        Returns
        -------
        float
            The gas volume [m^3].
        """
        if not pressure > 0.0:
            raise ValueError(f"pressure must be > 0 (absolute), got {pressure!r}")
        if pressure <= self.precharge_pressure:
            return self.gas_volume
        return self.gas_volume * (self.precharge_pressure / pressure) ** (1.0 / self.rest_exponent())

    def gas_pressure(self, fluid_volume: float) -> float:
        """Gas pressure on the charge curve ``p0 (V0 / (V0 - Vf))^n`` [Pa] (``n`` of :meth:`rest_exponent`).

        Parameters
        ----------
        fluid_volume : float
            Fluid volume in the accumulator ``Vf`` [m^3], below ``gas_volume``.

        Returns
        -------
        float
            The absolute gas pressure [Pa].
        """
        if not fluid_volume < self.gas_volume:
            raise ValueError(f"fluid_volume must be below gas_volume ({self.gas_volume:g} m^3), got {fluid_volume!r}")
        return self.precharge_pressure * (self.gas_volume / (self.gas_volume - fluid_volume)) ** self.rest_exponent()

    def hydraulic_stiffness(self, pressure: float, *, fast: bool = False) -> float:
        """Small-signal hydraulic stiffness at rest under ``pressure``: ``k_h = dp_g/dVf = n p / Vg(p)`` [Pa/m^3].

        Its inverse is the accumulator's compliance ``C_acc`` [m^3/Pa]. Polytropic gas: ``n``
        is ``polytropic_exponent``. Thermal gas: isothermal (``n = 1``) for motions slow
        against ``thermal_time_constant``, adiabatic (``n = gamma``, with ``fast=True``) for
        fast ones; the rest volume is the isothermal one either way.

        Parameters
        ----------
        pressure : float
            Absolute rest pressure [Pa], at or above the precharge (below it the poppet is
            closed: only the seat's stiffness remains, and this raises ``ValueError``).
        fast : bool
            Thermal model only: the adiabatic stiffness (``n = heat_capacity_ratio``).

        Returns
        -------
        float
            The stiffness [Pa/m^3].
        """
        if not pressure >= self.precharge_pressure:
            raise ValueError(f"pressure {pressure!r} Pa is below the precharge ({self.precharge_pressure:g} Pa): "
                             "the poppet is closed and the accumulator takes no fluid")
        n = self.heat_capacity_ratio if (fast and self.thermal) else self.rest_exponent()
        return n * pressure / self.gas_volume_at(pressure)

    def seat_stiffness(self) -> float:
        """Stiffness ``k_s = 1000 n p0 / V0`` of the seat and the upper stop, in volume units [Pa/m^3]
        (``n = heat_capacity_ratio`` for the thermal model, else ``polytropic_exponent``)."""
        n = self.heat_capacity_ratio if self.thermal else self.polytropic_exponent
        return self.SEAT_STIFFNESS_RATIO * n * self.precharge_pressure / self.gas_volume

    def seat_damping(self) -> float:
        """Damping factor ``alpha = 2 sqrt(k_s L) / p0`` of the seat and the upper stop [s/m^3].

        The seat is a Hunt-Crossley contact, ``k_s pen (1 + alpha d(pen)/dt)`` (no force jump at
        contact); at the penetration the precharge alone presses in (``p0 / k_s``) its damping
        ``k_s pen alpha`` is ``2 sqrt(k_s L)``, critical on the port inertance, so the poppet closes
        without bouncing.
        """
        return 2.0 * math.sqrt(self.seat_stiffness() * self.inlet_inertance) / self.precharge_pressure

    def equivalent_spring(self, area: float, pressure: float, ambient_pressure: float = 101325.0) -> "Accumulator":
        """The spring accumulator of piston ``area`` whose dynamics linearised at ``pressure`` equal this one's.

        In volume units a spring accumulator (displacement ``x``, fluid ``A x``) obeys
        ``(m/A^2) dq/dt = (p - p_a) - F_pre/A - (k/A^2) A x - (b/A^2) q``, this one
        ``L dq/dt = p - p_g(Vf) - R q``. They agree to first order about the rest state at
        ``pressure`` with stiffness ``A^2 k_h``, mass ``A^2 L``, damping ``A^2 R`` and the preload
        that puts the spring's rest displacement at ``Vf(p) / A``, the same fluid volume as the
        gas accumulator holds at rest (so a chamber counting either in its volume has the same
        capacitance): ``F_pre = A ((p - p_a) - k_h Vf(p))``, negative (a spring in tension at
        ``x = 0``) at a high ratio ``p/p0``. No seat or stops (``travel_min``/``travel_max``
        unset): the equivalence is small-signal; large motions differ through the gas law's
        stiffening and the poppet.

        Parameters
        ----------
        area : float
            Piston area of the spring accumulator [m^2], > 0.
        pressure : float
            Absolute rest pressure [Pa], at or above the precharge.
        ambient_pressure : float
            Absolute ambient pressure behind the spring's piston [Pa]: pass ``fluid.ambient_pressure``
            (the default is :class:`Fluid`'s). It sets only the preload, not the linearised dynamics.

        Returns
        -------
        Accumulator
        """
        if not area > 0.0:
            raise ValueError(f"area must be > 0, got {area!r}")
        k_h = self.hydraulic_stiffness(pressure)
        vf = self.gas_volume - self.gas_volume_at(pressure)
        a2 = area * area
        return Accumulator(area=area, mass=a2 * self.inlet_inertance, damping=a2 * self.inlet_resistance,
                           stiffness=a2 * k_h, preload=area * ((pressure - ambient_pressure) - k_h * vf),
                           travel_min=None, travel_max=None)


@dataclass(frozen=True)
class ReliefValve(_Checked):
    """Pressure relief valve: opens above ``cracking_pressure``, fully at ``full_flow_pressure``.

    Its opening ``s`` follows the static target ``clip((p - p_c)/(p_f - p_c), 0, 1)`` with a
    first-order lag ``time_constant`` and, when ``hysteresis`` h > 0, a play: it closes only
    ``h`` below where it opened. Its port area passes ``rated_flow`` at ``full_flow_pressure``
    against its nominal drain pressure, so the static characteristic is
    ``q = rated_flow clip((p - p_c)/(p_f - p_c), 0, 1) sqrt((p - p_t)/(p_f - p_t0))``. Flow
    goes from its node to the return (the tank line when there is a [tank]). Pressures absolute.

    Defaults: a direct-acting cartridge relief cracking at 20 MPa (above the 16 MPa supply),
    a 10 % pressure override at its rated 12 L/min, opening in 2 ms and no hysteresis (the
    catalogue figures of a small direct-acting valve).
    """

    cracking_pressure: float = _f(20.0e6, "Pa", "pressure at which the valve starts to open, absolute")
    full_flow_pressure: float | None = _f(None, "Pa", "pressure at which it is fully open (unset = 10 % override)")
    rated_flow: float = _f(2.0e-4, "m^3/s", "flow at full_flow_pressure")
    time_constant: float = _f(2.0e-3, "s", "first-order opening time constant")
    hysteresis: float = _f(0.0, "Pa", "closes this far below where it opened")
    _section = "relief"

    #: Pressure override of the default full-flow pressure, a fraction of the cracking pressure above ambient.
    DEFAULT_OVERRIDE = 0.1

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("cracking_pressure", "rated_flow", "time_constant")
        self._nonnegative("hysteresis")
        if self.full_flow_pressure is not None and not self.full_flow_pressure > self.cracking_pressure:
            raise ParameterError(self._key("full_flow_pressure"), f"must be above cracking_pressure "
                                 f"({self.cracking_pressure:g} Pa), got {self.full_flow_pressure!r}",
                                 (self._key("cracking_pressure"),))

    def resolved_full_flow_pressure(self, ambient_pressure: float) -> float:
        """``full_flow_pressure``, or ``p_c + 0.1 (p_c - p_a)`` when unset [Pa].

        Parameters
        ----------
        ambient_pressure : float
            Absolute ambient pressure [Pa] (``fluid.ambient_pressure``).
        """
        if self.full_flow_pressure is not None:
            return self.full_flow_pressure
        return self.cracking_pressure + self.DEFAULT_OVERRIDE * (self.cracking_pressure - ambient_pressure)

    def closing_pressure(self) -> float:
        """Pressure below which an opened valve closes fully, ``p_c - hysteresis`` [Pa]."""
        return self.cracking_pressure - self.hysteresis

    def port_area(self, ambient_pressure: float, drain_pressure: float, density: float,
                  discharge_coefficient: float) -> float:
        """Fully open area ``A_r = rated_flow / (Cd sqrt(2 (p_f - p_t0) / rho))`` [m^2].

        Parameters
        ----------
        ambient_pressure : float
            Absolute ambient pressure [Pa] (resolves an unset full-flow pressure).
        drain_pressure : float
            Nominal absolute pressure it drains to, ``p_t0`` [Pa], below the full-flow pressure.
        density : float
            Fluid density [kg/m^3].
        discharge_coefficient : float
            Orifice discharge coefficient [-] (``valves.discharge_coefficient``).
        """
        dp = self.resolved_full_flow_pressure(ambient_pressure) - drain_pressure
        if not dp > 0.0:
            raise ValueError(f"drain_pressure {drain_pressure!r} Pa is not below the full-flow pressure")
        return self.rated_flow / (discharge_coefficient * math.sqrt(2.0 * dp / density))


#: Values of :attr:`Pump.feeds`: one shared supply for both sides, or the supply of side 1 or 2 only.
PUMP_FEEDS = ("both", "1", "2")


@dataclass(frozen=True)
class Pump(_Checked):
    """Fixed-displacement pump feeding the supply valves through a line (a pump-fed supply).

    It delivers ``Q = flow - leakage_coefficient (p_pump - p_a)`` into the pump volume; a
    laminar ``line_resistance`` leads to the supply volume at the valves, from which the
    supply valves of the fed side(s) draw. ``supply.supply_pressure_i`` of a fed side is
    then the nominal pressure (start guess, control laws). A [supply_relief] on the pump
    node and a [supply_accumulator] on the supply node are optional.

    Defaults: a 12 L/min fixed-displacement pump (a small gear or piston unit for one
    actuator) with 5 % volumetric loss at 16 MPa, 0.05 L of outlet and hose, 0.5 MPa of line
    loss at full flow and 0.1 L of manifold and hose at the valves.
    """

    feeds: str = field(default="both", metadata={"unit": None, "doc": "sides it feeds: both, 1 or 2",
                                                 "choices": PUMP_FEEDS})
    flow: float = _f(2.0e-4, "m^3/s", "theoretical displacement flow")
    leakage_coefficient: float = _f(6.25e-13, "m^3/(s*Pa)", "volumetric loss per Pa of outlet pressure")
    pump_volume: float = _f(5.0e-5, "m^3", "fluid volume of the pump outlet and its line")
    line_resistance: float = _f(2.5e9, "Pa*s/m^3", "laminar resistance from the pump to the supply node")
    supply_volume: float = _f(1.0e-4, "m^3", "fluid volume of the supply node at the valves")
    _section = "pump"

    def __post_init__(self) -> None:
        if isinstance(self.feeds, int) and not isinstance(self.feeds, bool) and str(self.feeds) in PUMP_FEEDS:
            object.__setattr__(self, "feeds", str(self.feeds))  # feeds = 1 in a file means side 1
        if self.feeds not in PUMP_FEEDS:
            raise ParameterError(self._key("feeds"), f"must be one of {', '.join(PUMP_FEEDS)}, "
                                 f"got {shorten(repr(self.feeds))}")
        self._check_all_finite()
        self._positive("flow", "pump_volume", "line_resistance", "supply_volume")
        self._nonnegative("leakage_coefficient")

    def fed_sides(self) -> tuple[int, ...]:
        """The sides whose supply valves draw from the pump's supply node: ``(1, 2)``, ``(1,)`` or ``(2,)``."""
        return (1, 2) if self.feeds == "both" else (int(self.feeds),)

    def delivered_flow(self, pump_pressure: float, ambient_pressure: float) -> float:
        """``Q = flow - leakage_coefficient (p_pump - p_a)`` [m^3/s].

        Parameters
        ----------
        pump_pressure : float
            Absolute pressure at the pump outlet [Pa].
        ambient_pressure : float
            Absolute ambient pressure [Pa].
        """
        return self.flow - self.leakage_coefficient * (pump_pressure - ambient_pressure)

    def deadhead_pressure(self, ambient_pressure: float) -> float:
        """Outlet pressure at which the leakage takes the whole displacement flow [Pa] (``inf`` without leakage).

        Parameters
        ----------
        ambient_pressure : float
            Absolute ambient pressure [Pa].
        """
        if self.leakage_coefficient == 0.0:
            return math.inf
        return ambient_pressure + self.flow / self.leakage_coefficient


@dataclass(frozen=True)
class Tank(_Checked):
    """Tank and return line: the return valves and every relief drain into a return node.

    The return node (volume ``line_volume``) empties through ``line_resistance`` into the
    tank at ``pressure``; ``supply.return_pressure_i`` are then nominal values.

    Defaults: a vented tank at atmospheric pressure, a return line of 1e9 Pa s/m^3 (0.2 MPa
    at 12 L/min) and 0.1 L of return hose.
    """

    pressure: float = _f(101325.0, "Pa", "tank pressure, absolute")
    line_resistance: float = _f(1.0e9, "Pa*s/m^3", "laminar resistance of the return line")
    line_volume: float = _f(1.0e-4, "m^3", "fluid volume of the return node")
    _section = "tank"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._nonnegative("pressure")
        self._positive("line_resistance", "line_volume")


@dataclass(frozen=True)
class Line(_Checked):
    """Hose or tube between one side's valve port and its chamber, as N (``segments``) lumped segments.

    Each segment of length ``ls = length/segments`` has the laminar (Hagen-Poiseuille)
    resistance ``R_s = 128 mu ls / (pi d^4)``, the inertance ``L_s = rho ls / A`` and the
    capacitance ``C_s = A ls / beta_l`` with ``1/beta_l = 1/beta_e + 1/wall_bulk_modulus``
    (hose expansion). The laminar law holds below a Reynolds number ``4 q / (pi d nu)`` of
    about 2300; above it, it underestimates the loss.

    Defaults: 0.5 m of 6 mm bore hose (a short hose from a valve manifold to a cylinder), a
    rigid wall (a steel tube; a rubber hose's effective wall modulus is of order 0.1-1 GPa)
    and 4 segments (a closed line's quarter-wave frequency then comes out 0.6 % low: the
    lumped ladder gives ``sin(pi/(4N)) / (pi/(4N))`` of it).
    """

    length: float = _f(0.5, "m", "line length")
    inner_diameter: float = _f(6.0e-3, "m", "bore")
    segments: int = _f(4, "", "number of lumped segments")
    wall_bulk_modulus: float | None = _f(None, "Pa", "effective bulk modulus of the wall's expansion (unset = rigid)")
    _section = "line"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("length", "inner_diameter")
        if not self.segments >= 1:
            raise ParameterError(self._key("segments"), f"must be >= 1, got {self.segments!r}")
        if self.wall_bulk_modulus is not None:
            self._positive("wall_bulk_modulus")

    @property
    def area(self) -> float:
        """Bore area ``pi d^2 / 4`` [m^2]."""
        return 0.25 * math.pi * self.inner_diameter ** 2

    @property
    def segment_length(self) -> float:
        """``length / segments`` [m]."""
        return self.length / self.segments

    @property
    def volume(self) -> float:
        """Fluid volume of the whole line [m^3]."""
        return self.area * self.length

    def reynolds(self, flow: float, kinematic_viscosity: float) -> float:
        """Reynolds number ``4 |q| / (pi d nu)`` of ``flow`` in the bore [-].

        Parameters
        ----------
        flow : float
            Volume flow [m^3/s].
        kinematic_viscosity : float
            Kinematic viscosity [m^2/s] (``fluid.kinematic_viscosity``).
        """
        return 4.0 * abs(flow) / (math.pi * self.inner_diameter * kinematic_viscosity)

    def segment_resistance(self, dynamic_viscosity: float) -> float:
        """Laminar resistance of one segment ``128 mu ls / (pi d^4)`` [Pa s/m^3].

        Parameters
        ----------
        dynamic_viscosity : float
            ``mu = rho nu`` [Pa s] (``fluid.dynamic_viscosity``).
        """
        return 128.0 * dynamic_viscosity * self.segment_length / (math.pi * self.inner_diameter ** 4)

    def segment_inertance(self, density: float) -> float:
        """Inertance of one segment ``rho ls / A`` [kg/m^4].

        Parameters
        ----------
        density : float
            Fluid density [kg/m^3].
        """
        return density * self.segment_length / self.area

    def line_bulk_modulus(self, fluid_bulk_modulus: float) -> float:
        """``beta_l`` with ``1/beta_l = 1/beta_e + 1/wall_bulk_modulus`` [Pa] (``beta_e`` for a rigid wall).

        Parameters
        ----------
        fluid_bulk_modulus : float
            Effective bulk modulus of the fluid ``beta_e`` at the line's pressure [Pa].
        """
        if self.wall_bulk_modulus is None:
            return fluid_bulk_modulus
        return 1.0 / (1.0 / fluid_bulk_modulus + 1.0 / self.wall_bulk_modulus)

    def segment_capacitance(self, fluid_bulk_modulus: float) -> float:
        """Capacitance of one segment ``A ls / beta_l`` [m^3/Pa] (without the cavitation factor).

        Parameters
        ----------
        fluid_bulk_modulus : float
            Effective bulk modulus of the fluid ``beta_e`` [Pa].
        """
        return self.area * self.segment_length / self.line_bulk_modulus(fluid_bulk_modulus)

    def quarter_wave_frequency(self, fluid_bulk_modulus: float, density: float) -> float:
        """First resonance ``c / (4 length)`` of the line closed at one end and held at the other [Hz],
        ``c = sqrt(beta_l / rho)`` (the continuous line; N lumped segments approach it as N grows).

        Parameters
        ----------
        fluid_bulk_modulus : float
            Effective bulk modulus of the fluid ``beta_e`` [Pa].
        density : float
            Fluid density [kg/m^3].
        """
        return math.sqrt(self.line_bulk_modulus(fluid_bulk_modulus) / density) / (4.0 * self.length)


@dataclass(frozen=True)
class Valves(_Checked):
    """Properties shared by the four metering orifices (supply 1, return 1, supply 2, return 2).

    ``max_flow`` (optional) clips each valve's flow to +-max_flow (flow saturation of a
    real servovalve's internal passages).
    Defaults: Cd 0.67 (Hopsan), laminar transition 1e4 Pa (Hopsan p_lam), closed
    leakage area 1e-11 m^2 so no chamber is ever hydraulically isolated; no flow
    saturation (the orifice law alone limits the flow).
    """

    discharge_coefficient: float = _f(0.67, "", "orifice discharge coefficient")
    laminar_pressure: float = _f(1.0e4, "Pa", "pressure drop below which the orifice law turns laminar")
    leakage_area: float = _f(1.0e-11, "m^2", "area left open when a valve is closed")
    max_flow: float | None = _f(None, "m^3/s", "flow saturation of each valve, either way (unset = none)")
    _section = "valves"

    def __post_init__(self) -> None:
        self._check_all_finite()
        self._positive("discharge_coefficient", "laminar_pressure")
        self._nonnegative("leakage_area")
        if self.max_flow is not None:
            self._positive("max_flow")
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
    Imperfections, as fractions of the full command (the spool's ``max_stroke``, or each
    independent valve's maximum area): ``dead_band`` d sets the command to zero for
    ``|u| <= d/2`` and rescales the rest, ``sign(u) (|u| - d/2) / (1 - d/2)``, so that a
    full command still opens fully; ``hysteresis`` h is a play operator of full width
    ``h`` between the servovalve's output and the opening that sets the areas.
    Default: 1st order, 3 ms (a ~50 Hz servovalve; 2-5 ms is typical); an ideal valve
    (no dead band, no hysteresis).
    """

    order: int = _f(1, "", "1 = first-order lag, 2 = second-order")
    time_constant: float = _f(3.0e-3, "s", "first-order time constant")
    natural_frequency: float = _f(2 * math.pi * 100.0, "rad/s", "second-order natural frequency")
    damping_ratio: float = _f(0.7, "", "second-order damping ratio")
    dead_band: float = _f(0.0, "", "command dead band, fraction of the full command, 0 <= d < 1")
    hysteresis: float = _f(0.0, "", "full width of the play band, fraction of the full opening, 0 <= h < 1")
    _section = "servovalve"

    def __post_init__(self) -> None:
        if isinstance(self.order, bool) or self.order not in (1, 2):
            raise ParameterError(self._key("order"), f"must be 1 or 2, got {shorten(repr(self.order))}")
        self._finite("order", "time_constant", "natural_frequency", "damping_ratio", "dead_band", "hysteresis")
        self._positive("time_constant", "natural_frequency", "damping_ratio")
        for n in ("dead_band", "hysteresis"):
            v = getattr(self, n)
            if not 0.0 <= v < 1.0:
                raise ParameterError(self._key(n), f"must lie in [0, 1) (a fraction of the full command), got {v!r}")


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
    the integrator state zero; a gas accumulator at rest at its chamber's pressure (no
    flow, gas at wall temperature) and every relief valve closed. A given start refuses
    hoses, a pump, a tank and valve hysteresis (their states have no given values). The
    experiments command from the given position: a step of amplitude A goes from
    ``position`` to ``position + A`` (the position command holds ``position`` until the
    step), so the move reported is the move commanded.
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
