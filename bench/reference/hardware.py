"""The hardware components' parameters and signal names, read from an actuator's public fields.

Optional components are read with ``getattr`` (absent = ``None``), so that an actuator
without them, or an object that only carries the documented field names, works alike:
a gas accumulator is one with a ``precharge_pressure``. Every derived value (a relief's
flow area, a line segment's resistance) is computed here from the documented
definitions. Units SI, pressures absolute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: the 25 states of the paper's actuator (the first ones of every state vector)
CORE_STATES = (
    "x", "v", "p1", "p2", "xa1", "va1", "xa2", "va2",
    "valve_s1", "valve_r1", "valve_s2", "valve_r2",
    "valve_rate_s1", "valve_rate_r1", "valve_rate_s2", "valve_rate_r2",
    "integral_error", "volume_in_1", "volume_in_2", "volume_leak",
    "energy_supply", "energy_throttle_s1", "energy_throttle_r1", "energy_throttle_s2", "energy_throttle_r2",
)
#: the 18 outputs of the paper's actuator
CORE_OUTPUTS = (
    "x_command", "force_command", "valve_command", "area_s1", "area_r1", "area_s2", "area_r2",
    "flow_s1", "flow_r1", "flow_s2", "flow_r2", "flow_leak", "force_actuator", "force_load",
    "force_friction", "acceleration", "load_pressure", "power_supply",
)
#: quadratures among the extra states (integrated, never solved for at rest)
EXTRA_QUADRATURES = ("energy_relief_1", "energy_relief_2", "energy_relief_supply", "energy_pump")
CHANNELS = ("s1", "r1", "s2", "r2")


@dataclass(frozen=True)
class Gas:
    """A gas-charged accumulator: precharge ``p0`` and gas volume ``v0`` at it, port ``R``, ``L``."""

    p0: float
    v0: float
    n: float                 # polytropic exponent (the heat-capacity ratio in the thermal model)
    tau: float | None        # thermal time constant; None = polytropic
    gamma: float
    resistance: float
    inertance: float
    v_max: float
    k_stop: float            # seat / full stop stiffness [Pa/m^3]
    alpha_stop: float        # Hunt-Crossley factor: critical damping at the precharge's penetration [s/m^3]

    @property
    def thermal(self) -> bool:
        return self.tau is not None


def is_gas(acc: Any) -> bool:
    """Whether an accumulator object is gas-charged (it has a precharge)."""
    return acc is not None and hasattr(acc, "precharge_pressure")


def gas(acc: Any) -> Gas:
    """Parameters of a gas accumulator, defaults resolved as documented."""
    p0, v0 = acc.precharge_pressure, acc.gas_volume
    tau = getattr(acc, "thermal_time_constant", None)
    gamma = getattr(acc, "heat_capacity_ratio", 1.4)
    n = gamma if tau is not None else acc.polytropic_exponent
    vmax = getattr(acc, "max_fluid_volume", None)
    k_stop = 1000.0 * n * p0 / v0
    return Gas(p0=p0, v0=v0, n=n, tau=tau, gamma=gamma, resistance=acc.inlet_resistance,
               inertance=acc.inlet_inertance, v_max=0.75 * v0 if vmax is None else vmax, k_stop=k_stop,
               alpha_stop=2.0 * math.sqrt(k_stop * acc.inlet_inertance) / p0)


@dataclass(frozen=True)
class Relief:
    """A relief valve: cracking and full-flow pressures, flow area at full opening, lag and play."""

    p_crack: float
    p_full: float
    area: float
    hysteresis: float
    tau: float


def relief(rv: Any, p_drain_nominal: float, p_amb: float, cd: float, rho: float) -> Relief:
    """Relief parameters; the full-open area passes ``rated_flow`` at ``full_flow_pressure`` into the nominal drain."""
    pc = rv.cracking_pressure
    pf = rv.full_flow_pressure
    if pf is None:
        pf = pc + 0.1 * (pc - p_amb)
    area = rv.rated_flow / (cd * math.sqrt(2.0 * (pf - p_drain_nominal) / rho))
    return Relief(p_crack=pc, p_full=pf, area=area, hysteresis=getattr(rv, "hysteresis", 0.0),
                  tau=rv.time_constant)


@dataclass(frozen=True)
class LineSegments:
    """A hose in ``n`` equal segments: laminar resistance, inertance and volume of one segment."""

    n: int
    resistance: float
    inertance: float
    volume: float
    wall: float              # wall bulk modulus [Pa], inf = rigid

    def capacitance(self, beta_fluid: float) -> float:
        """One segment's capacitance at the fluid's effective bulk modulus (cavitation not included)."""
        return self.volume * (1.0 / beta_fluid + 1.0 / self.wall)


def line(ln: Any, rho: float, nu: float) -> LineSegments:
    """``R_s = 128 mu ls / (pi d^4)``, ``L_s = rho ls / A``, volume ``A ls``, ``ls = length / segments``."""
    d, n = ln.inner_diameter, int(ln.segments)
    area = math.pi * d * d / 4.0
    ls = ln.length / n
    wall = getattr(ln, "wall_bulk_modulus", None)
    return LineSegments(n=n, resistance=128.0 * rho * nu * ls / (math.pi * d**4), inertance=rho * ls / area,
                        volume=area * ls, wall=math.inf if wall is None else wall)


@dataclass(frozen=True)
class PumpSupply:
    """A fixed-displacement pump feeding sides ``fed`` (0-based) through a laminar line into a supply node."""

    fed: tuple[int, ...]
    flow: float
    leakage: float
    volume_pump: float
    resistance: float
    volume_supply: float


def pump(pm: Any) -> PumpSupply:
    """Pump parameters (``feeds`` "both", "1" or "2")."""
    feeds = str(getattr(pm, "feeds", "both"))
    fed = {"both": (0, 1), "1": (0,), "2": (1,)}.get(feeds)
    if fed is None:
        raise ValueError(f"pump.feeds must be 'both', '1' or '2', got {feeds!r}")
    return PumpSupply(fed=fed, flow=pm.flow, leakage=pm.leakage_coefficient, volume_pump=pm.pump_volume,
                      resistance=pm.line_resistance, volume_supply=pm.supply_volume)


@dataclass(frozen=True)
class TankLine:
    """The return line to a tank at ``pressure``: its volume and laminar resistance."""

    pressure: float
    resistance: float
    volume: float


def tank(tk: Any) -> TankLine:
    return TankLine(pressure=tk.pressure, resistance=tk.line_resistance, volume=tk.line_volume)


# ----------------------------------------------------------------------------- names


def hysteresis_channels(act: Any, uses_spool: bool) -> tuple[str, ...]:
    """Valve channels with a play operator: none without hysteresis, ``s1`` for a spool, else all four."""
    if not getattr(act.servovalve, "hysteresis", 0.0) > 0.0:
        return ()
    return ("s1",) if uses_spool else CHANNELS


def extra_state_names(act: Any, uses_spool: bool) -> tuple[str, ...]:
    """The states the present hardware components add, in the documented order."""
    names: list[str] = []
    for i in (1, 2):
        acc = getattr(act, f"accumulator_{i}")
        if is_gas(acc) and getattr(acc, "thermal_time_constant", None) is not None:
            names.append(f"theta_accumulator_{i}")
    names += [f"valve_play_{c}" for c in hysteresis_channels(act, uses_spool)]
    names += [f"relief_{i}" for i in (1, 2) if getattr(act, f"relief_{i}", None) is not None]
    for i in (1, 2):
        ln = getattr(act, f"line_{i}", None)
        if ln is not None:
            n = int(ln.segments)
            names += [f"line_{i}_p{j}" for j in range(n)] + [f"line_{i}_q{j}" for j in range(n)]
    pm, sacc = getattr(act, "pump", None), getattr(act, "supply_accumulator", None)
    if pm is not None:
        names += ["p_pump", "p_supply"]
        if getattr(act, "supply_relief", None) is not None:
            names.append("relief_supply")
        if sacc is not None:
            names += ["volume_supply_accumulator", "flow_supply_accumulator"]
            if getattr(sacc, "thermal_time_constant", None) is not None:
                names.append("theta_supply_accumulator")
    if getattr(act, "tank", None) is not None:
        names.append("p_return")
    names += [n for n in EXTRA_QUADRATURES if _has_quadrature(act, n)]
    return tuple(names)


def _has_quadrature(act: Any, name: str) -> bool:
    if name == "energy_pump":
        return getattr(act, "pump", None) is not None
    if name == "energy_relief_supply":
        return getattr(act, "pump", None) is not None and getattr(act, "supply_relief", None) is not None
    return getattr(act, name.replace("energy_", ""), None) is not None


def extra_output_names(act: Any) -> tuple[str, ...]:
    """The outputs the present hardware components add, in the documented order."""
    names = [f"gas_pressure_{i}" for i in (1, 2) if is_gas(getattr(act, f"accumulator_{i}"))]
    pm = getattr(act, "pump", None)
    if pm is not None and getattr(act, "supply_accumulator", None) is not None:
        names.append("gas_pressure_supply")
    names += [f"flow_relief_{i}" for i in (1, 2) if getattr(act, f"relief_{i}", None) is not None]
    if pm is not None and getattr(act, "supply_relief", None) is not None:
        names.append("flow_relief_supply")
    if pm is not None:
        names.append("flow_pump")
    lines = [i for i in (1, 2) if getattr(act, f"line_{i}", None) is not None]
    names += [f"flow_line_{i}" for i in lines] + [f"pressure_port_{i}" for i in lines]
    return tuple(names)
