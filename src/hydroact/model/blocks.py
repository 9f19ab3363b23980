"""The model's optional parts as blocks: each declares its states, parameters and outputs.

The core (piston, chambers, four valves, servovalves, controller, the paper's elements)
has the fixed layout of :mod:`hydroact.model.layout`. Every optional part an actuator
uses (a line, a relief valve, a pump-fed supply, ...) appends a block: its states after
the core's, its parameters after the core vector (where the block starts goes into the
part's slot, ``-1`` when absent), its outputs after the core's. The compiled equations
of each part are in :mod:`hydroact.model.hardware`; this module is the one place that
says which states, parameters and outputs a part has, in which order, with what units
and typical sizes, so that nothing is numbered by hand.

:func:`build` turns an actuator into its :class:`Layout` and the tail of its parameter
vector; a configuration that uses none of the parts gets exactly the core layout (and
``p[K_EXT] = 0``, so the compiled model takes none of their branches).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..actuator import Actuator
from . import layout as L

__all__ = ["CORE_STATE_UNITS", "Layout", "StateSpec", "build"]

#: typical magnitude of a pressure state [Pa]: finite-difference steps and absolute tolerances
PRESSURE_SCALE = 1e6
CORE_STATE_UNITS = L.STATE_UNITS


@dataclass(frozen=True)
class StateSpec:
    """One state of a block: its name and unit, typical size, how it is integrated and held at rest.

    ``kind``: ``"implicit"`` (feeds back: in the implicit solve), ``"quadrature"`` (an
    integral nothing reads) or ``"synced"`` (implicit, but at rest a function of the
    others, e.g. a play element's output: the rest-state search sets it instead of
    solving for it, since any point of its band is a rest). ``rest_row`` turns its rate
    into a dimensionless balance residual (``1/rate scale``); ``lo``/``hi`` bound the
    rest-state search; ``pressure`` marks a node pressure the domain check guards.
    """

    name: str
    unit: str
    scale: float
    kind: str = "implicit"
    rest_row: float = 1.0
    lo: float = -math.inf
    hi: float = math.inf
    pressure: bool = False


@dataclass(frozen=True)
class Layout:
    """Where everything of one actuator's model lives.

    Attributes
    ----------
    state_names, state_units : tuple of str
        Every state (the core's 25, then the blocks').
    output_names, output_units : tuple of str
        Every output (the core's, then the blocks').
    extra : tuple of StateSpec
        The blocks' states, in order from index :data:`hydroact.model.layout.N_STATES`.
    tail : ndarray
        The blocks' parameters, appended to the core parameter vector.
    slots : dict
        Core parameter index -> value (block offsets, flags) to write into the core vector.
    """

    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    extra: tuple[StateSpec, ...] = ()
    tail: np.ndarray = field(default_factory=lambda: np.zeros(0))
    slots: dict[int, float] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        """Length of the state vector."""
        return len(self.state_names)

    @property
    def n_outputs(self) -> int:
        """Length of the output vector."""
        return len(self.output_names)

    def indices(self, kind: str) -> list[int]:
        """Indices of the blocks' states of ``kind`` (``"implicit"``, ``"synced"``, ``"quadrature"``)."""
        return [L.N_STATES + i for i, s in enumerate(self.extra) if s.kind == kind]


CORE = Layout(L.STATE_NAMES, L.STATE_UNITS, L.OUTPUT_NAMES, L.OUTPUT_UNITS)


def is_gas(acc: object) -> bool:
    """Whether an accumulator component is gas-charged."""
    return acc is not None and hasattr(acc, "precharge_pressure")


class _Builder:
    """Appends blocks: states, parameters and outputs, each in declaration order."""

    def __init__(self, act: Actuator, n_core_params: int) -> None:
        self.act = act
        self.states: list[StateSpec] = []
        self.params: list[float] = []
        self.outputs: list[tuple[str, str]] = []
        self.slots: dict[int, float] = {}
        self.quads: list[tuple[str, str]] = []
        self.n_core = n_core_params

    def state(self, spec: StateSpec) -> int:
        self.states.append(spec)
        return L.N_STATES + len(self.states) - 1

    def block(self, values: list[float]) -> int:
        """Append a parameter block; returns its offset in the full parameter vector."""
        k = self.n_core + len(self.params)
        self.params.extend(float(v) for v in values)
        return k

    def output(self, name: str, unit: str) -> None:
        self.outputs.append((name, unit))


def full_flow(act: Actuator) -> float:
    """A valve's full-open flow at the largest supply-to-return drop [m^3/s] (the flow scale)."""
    s, f = act.supply, act.fluid
    dp = max(s.supply_pressure_1, s.supply_pressure_2) - min(s.return_pressure_1, s.return_pressure_2)
    amax = max(max(act.spool.max_areas()), max(act.independent_valves.resolved(act.spool)))
    return act.valves.discharge_coefficient * amax * math.sqrt(2.0 * dp / f.density)


def pressure_ceiling(act: Actuator) -> float:
    """Highest pressure the actuator's nodes can reach at rest [Pa]: the supply, or the pump's relief."""
    s = act.supply
    top = max(s.supply_pressure_1, s.supply_pressure_2)
    pump, relief = getattr(act, "pump", None), getattr(act, "supply_relief", None)
    if pump is not None:
        if relief is not None:  # fully open, the relief passes the whole pump flow above its full-flow pressure
            pf = relief_full_flow(relief, act)
            drain = act.supply.return_pressure_1 if getattr(act, "tank", None) is None else float(act.tank.pressure)
            over = max(1.0, float(pump.flow) / float(relief.rated_flow)) ** 2
            top = max(top, 1.05 * (drain + (pf - drain) * over))
        else:  # a pump without relief: the pressure its leakage alone balances
            top = max(top, act.fluid.ambient_pressure + pump.flow / max(pump.leakage_coefficient, 1e-300))
    return top


def relief_full_flow(r: object, act: Actuator) -> float:
    """Full-flow pressure of a relief valve (its default: cracking + 10 % of cracking above ambient)."""
    pf = getattr(r, "full_flow_pressure", None)
    if pf is not None:
        return float(pf)
    pc = float(r.cracking_pressure)  # type: ignore[attr-defined]
    return pc + 0.1 * (pc - act.fluid.ambient_pressure)


def _relief(b: _Builder, r: object, name: str, drain: float, q_full: float) -> int:
    act = b.act
    pc = float(r.cracking_pressure)  # type: ignore[attr-defined]
    pf = relief_full_flow(r, act)
    cd, rho = act.valves.discharge_coefficient, act.fluid.density
    area = float(r.rated_flow) / (cd * math.sqrt(2.0 * max(pf - drain, 1.0) / rho))  # type: ignore[attr-defined]
    tau = float(r.time_constant)  # type: ignore[attr-defined]
    i = b.state(StateSpec(name, "", 1.0, kind="synced", rest_row=tau))
    e = _later_quadrature(b, f"energy_{name}", "J")
    return b.block([i, pc, pf, float(getattr(r, "hysteresis", 0.0)), tau, area, e])


def _later_quadrature(b: _Builder, name: str, unit: str) -> int:
    """Reserve a quadrature; quadratures are moved behind every other state in :func:`build`."""
    b.quads.append((name, unit))
    return -len(b.quads)  # negative: the n-th quadrature; build() writes its state index once all states are placed


def _accumulator_block(acc: object, act: Actuator, ix: int, theta: int) -> list[float]:
    """The 17 entries of an accumulator block (:data:`hydroact.model.layout.ACC_BLOCK`)."""
    blk = [0.0] * L.ACC_BLOCK
    if acc is None:
        blk[L.A_MASS] = blk[L.A_STIFF] = 1.0
        blk[L.A_MIN], blk[L.A_MAX] = -math.inf, math.inf
        blk[L.A_THETA] = -1.0
        blk[L.A_IX] = ix
        return blk
    blk[L.A_PRESENT] = 1.0
    blk[L.A_IX] = ix
    blk[L.A_THETA] = theta
    if not is_gas(acc):
        blk[L.A_AREA] = acc.area  # type: ignore[attr-defined]
        blk[L.A_MASS] = acc.mass  # type: ignore[attr-defined]
        blk[L.A_DAMP] = acc.damping  # type: ignore[attr-defined]
        blk[L.A_STIFF] = acc.stiffness  # type: ignore[attr-defined]
        blk[L.A_PRE] = acc.preload  # type: ignore[attr-defined]
        lo, hi = acc.travel_min, acc.travel_max  # type: ignore[attr-defined]
        blk[L.A_MIN] = -math.inf if lo is None else lo
        blk[L.A_MAX] = math.inf if hi is None else hi
        blk[L.A_KSTOP] = acc.end_stop_stiffness  # type: ignore[attr-defined]
        blk[L.A_BSTOP] = acc.end_stop_damping  # type: ignore[attr-defined]
        return blk
    p0, v0 = float(acc.precharge_pressure), float(acc.gas_volume)  # type: ignore[attr-defined]
    thermal = getattr(acc, "thermal_time_constant", None) is not None
    n = float(acc.heat_capacity_ratio if thermal else acc.polytropic_exponent)  # type: ignore[attr-defined]
    inertance = float(acc.inlet_inertance)  # type: ignore[attr-defined]
    vmax = getattr(acc, "max_fluid_volume", None)
    vmax = 0.75 * v0 if vmax is None else float(vmax)
    k_seat = 1000.0 * n * p0 / v0
    blk[L.A_AREA] = 1.0
    blk[L.A_MASS] = inertance
    blk[L.A_DAMP] = float(acc.inlet_resistance)  # type: ignore[attr-defined]
    blk[L.A_MIN], blk[L.A_MAX] = 0.0, vmax
    blk[L.A_KSTOP] = k_seat
    # Hunt-Crossley factor: the critical damping 2 sqrt(k_s L) on the inertance at the penetration the
    # precharge alone presses into the seat (p0 / k_s)
    blk[L.A_BSTOP] = 2.0 * math.sqrt(k_seat * inertance) / p0
    blk[L.A_GAS] = 1.0
    blk[L.A_P0], blk[L.A_V0], blk[L.A_N] = p0, v0, n
    blk[L.A_TAU] = float(acc.thermal_time_constant) if thermal else 0.0  # type: ignore[attr-defined]
    return blk


def accumulator_block(acc: object) -> list[float]:
    """The packed block of an accumulator component alone (no state indices)."""
    return _accumulator_block(acc, None, -1, -1)  # type: ignore[arg-type]


def gas_max_volume(acc: object) -> float:
    """Largest fluid volume of a gas accumulator [m^3] (default three quarters of the gas volume)."""
    vmax = getattr(acc, "max_fluid_volume", None)
    return 0.75 * float(acc.gas_volume) if vmax is None else float(vmax)  # type: ignore[attr-defined]


_LAYOUTS: OrderedDict[int, tuple[Actuator, Layout]] = OrderedDict()
_LOCK = threading.Lock()


def layout_of(act: Actuator) -> Layout:
    """The layout of ``act`` (:func:`build`), kept for the 2048 actuators seen last (by identity)."""
    with _LOCK:
        hit = _LAYOUTS.get(id(act))
        if hit is not None and hit[0] is act:
            _LAYOUTS.move_to_end(id(act))
            return hit[1]
    lay = build(act)
    with _LOCK:
        _LAYOUTS[id(act)] = (act, lay)
        while len(_LAYOUTS) > 2048:
            _LAYOUTS.popitem(last=False)
    return lay


def rest_free(act: Actuator, implicit: np.ndarray) -> np.ndarray:
    """The implicit states the rest-state search solves for: all but the ``synced`` ones
    (a play element's output, a relief valve's opening), which a rest fixes by the others."""
    synced = set(layout_of(act).indices("synced"))
    if not synced:
        return implicit
    return np.array([i for i in implicit.tolist() if i not in synced], dtype=np.int64)


def build(act: Actuator, n_core_params: int = L.N_PARAMS) -> Layout:
    """The layout of ``act``'s model: the core, then a block for each optional part it uses.

    Parameters
    ----------
    act : Actuator
        The actuator.
    n_core_params : int
        Length of the core parameter vector.

    Returns
    -------
    Layout
    """
    b = _Builder(act, n_core_params)
    q_full = full_flow(act)
    ceiling = pressure_ceiling(act)
    floor = act.fluid.vapour_pressure
    ext = False

    def node(name: str, volume: float) -> StateSpec:
        beta = act.fluid.bulk_modulus
        return StateSpec(name, "Pa", PRESSURE_SCALE, rest_row=volume / beta / q_full, lo=floor, hi=ceiling,
                         pressure=True)

    # thermal gas accumulators on the chambers
    thetas = [-1, -1]
    for i, acc in enumerate((act.accumulator_1, act.accumulator_2)):
        if is_gas(acc):
            ext = True
            b.output(f"gas_pressure_{i + 1}", "Pa")
            if acc.thermal_time_constant is not None:  # type: ignore[union-attr]
                tau = float(acc.thermal_time_constant)  # type: ignore[union-attr]
                thetas[i] = b.state(StateSpec(f"theta_accumulator_{i + 1}", "", 1.0, kind="synced", rest_row=tau))
    # valve play (hysteresis)
    sv = act.servovalve
    hyst = float(getattr(sv, "hysteresis", 0.0) or 0.0)
    fixed = act.controller.kind == 0
    if fixed:
        ranges = [act.spool.max_stroke] * 4
    else:
        ranges = list(act.independent_valves.resolved(act.spool))
    if hyst > 0.0:
        ext = True
        first = -1
        for i, ch in enumerate(("s1", "r1", "s2", "r2")[: 1 if fixed else 4]):
            k = b.state(StateSpec(f"valve_play_{ch}", "m" if fixed else "m^2", ranges[i], kind="synced"))
            first = k if i == 0 else first
        b.slots[L.K_PLAY_STATE] = first
        for i in range(4):
            b.slots[L.K_PLAY_W0 + i] = hyst * ranges[i]
    db = float(getattr(sv, "dead_band", 0.0) or 0.0)
    if db > 0.0:
        ext = True
        b.slots[L.K_DEAD_BAND] = db
    qmax = getattr(act.valves, "max_flow", None)
    if qmax is not None:
        ext = True
        b.slots[L.K_QMAX] = float(qmax)
    if float(getattr(act.fluid, "air_fraction", 0.0) or 0.0) > 0.0:
        ext = True
        b.slots[L.K_AIR_X] = float(act.fluid.air_fraction)
        b.slots[L.K_AIR_N] = float(act.fluid.air_polytropic_exponent)
    # the return nodes the reliefs drain to (nominal: the side's return pressure, or the tank's)
    tank = getattr(act, "tank", None)
    drains = (act.supply.return_pressure_1, act.supply.return_pressure_2)
    if tank is not None:
        drains = (float(tank.pressure), float(tank.pressure))
    for i, slot in ((1, L.K_RELIEF1), (2, L.K_RELIEF2)):
        r = getattr(act, f"relief_{i}", None)
        if r is not None:
            ext = True
            b.slots[slot] = _relief(b, r, f"relief_{i}", drains[i - 1], q_full)
            b.output(f"flow_relief_{i}", "m^3/s")
    # lines
    mu = act.fluid.density * float(getattr(act.fluid, "kinematic_viscosity", 32e-6))
    for i, slot in ((1, L.K_LINE1), (2, L.K_LINE2)):
        ln = getattr(act, f"line_{i}", None)
        if ln is None:
            continue
        ext = True
        n, d = int(ln.segments), float(ln.inner_diameter)
        seg = float(ln.length) / n
        area = math.pi * d * d / 4.0
        wall = getattr(ln, "wall_bulk_modulus", None)
        first = -1
        for j in range(n):
            k = b.state(node(f"line_{i}_p{j}", area * seg * (0.5 if j == 0 else 1.0)))
            first = k if j == 0 else first
        inertance = act.fluid.density * seg / area
        for j in range(n):
            b.state(StateSpec(f"line_{i}_q{j}", "m^3/s", q_full, rest_row=inertance * q_full / ceiling / q_full))
        b.slots[slot] = b.block([first, n, 128.0 * mu * seg / (math.pi * d ** 4), inertance, area * seg,
                                 0.0 if wall is None else 1.0 / float(wall)])
    for i in (1, 2):
        if getattr(act, f"line_{i}", None) is not None:
            b.output(f"flow_line_{i}", "m^3/s")
    for i in (1, 2):
        if getattr(act, f"line_{i}", None) is not None:
            b.output(f"pressure_port_{i}", "Pa")
    # pump-fed supply, its relief and accumulator
    pump = getattr(act, "pump", None)
    if pump is not None:
        ext = True
        ipp = b.state(node("p_pump", float(pump.pump_volume)))
        b.state(node("p_supply", float(pump.supply_volume)))
        b.output("flow_pump", "m^3/s")
        sr = getattr(act, "supply_relief", None)
        if sr is not None:
            b.slots[L.K_RELIEFS] = _relief(b, sr, "relief_supply", drains[0], q_full)
            b.output("flow_relief_supply", "m^3/s")
        feeds = str(pump.feeds)
        b.slots[L.K_PUMP] = b.block([ipp, feeds in ("both", "1"), feeds in ("both", "2"), float(pump.flow),
                                     float(pump.leakage_coefficient), float(pump.pump_volume),
                                     float(pump.line_resistance), float(pump.supply_volume),
                                     _later_quadrature(b, "energy_pump", "J")])
        sa = getattr(act, "supply_accumulator", None)
        if sa is not None:
            vmax = gas_max_volume(sa)
            ix = b.state(StateSpec("volume_supply_accumulator", "m^3", vmax, lo=-0.01 * vmax, hi=1.01 * vmax))
            inert = float(sa.inlet_inertance)
            b.state(StateSpec("flow_supply_accumulator", "m^3/s", q_full,
                              rest_row=inert * q_full / ceiling / q_full))
            theta = -1
            if sa.thermal_time_constant is not None:
                theta = b.state(StateSpec("theta_supply_accumulator", "", 1.0, kind="synced",
                                          rest_row=float(sa.thermal_time_constant)))
            b.slots[L.K_ACCS] = b.block(_accumulator_block(sa, act, ix, theta))
            b.output("gas_pressure_supply", "Pa")
    if tank is not None:
        ext = True
        it = b.state(node("p_return", float(tank.line_volume)))
        b.slots[L.K_TANK] = b.block([it, float(tank.pressure), float(tank.line_resistance),
                                     float(tank.line_volume)])
    if not ext:
        return Layout(L.STATE_NAMES, L.STATE_UNITS, L.OUTPUT_NAMES, L.OUTPUT_UNITS,
                      slots=_absent_slots(act, thetas))
    # quadratures go behind every other state; write their state indices into the blocks that name them
    quad_index = {}
    for j, (name, unit) in enumerate(b.quads):
        quad_index[-(j + 1)] = b.state(StateSpec(name, unit, 1.0, kind="quadrature"))
    params = np.array(b.params)
    _resolve(params, n_core_params, b.slots, quad_index)
    slots = _absent_slots(act, thetas)
    slots.update(b.slots)
    slots[L.K_EXT] = 1.0
    slots[L.K_PROBLEM] = float(L.PROBLEM_ACTUATOR_HARDWARE)
    press = [L.N_STATES + i for i, s in enumerate(b.states) if s.pressure]
    if press:
        slots[L.K_PRESS_STATES] = float(n_core_params + params.size)
        slots[L.K_N_PRESS] = float(len(press))
        params = np.concatenate([params, np.array(press, dtype=float)])
    names = L.STATE_NAMES + tuple(s.name for s in b.states)
    units = _core_units(act) + tuple(s.unit for s in b.states)
    return Layout(names, units, L.OUTPUT_NAMES + tuple(n for n, _ in b.outputs),
                  L.OUTPUT_UNITS + tuple(u for _, u in b.outputs), extra=tuple(b.states), tail=params, slots=slots)


def _core_units(act: Actuator) -> tuple[str, ...]:
    """Units of the core states: a gas accumulator's ``xa``/``va`` are its fluid volume and inflow."""
    units = list(L.STATE_UNITS)
    for acc, k in ((act.accumulator_1, L.XA1), (act.accumulator_2, L.XA2)):
        if is_gas(acc):
            units[k], units[k + 1] = "m^3", "m^3/s"
    return tuple(units)


# where each quadrature's index sits inside its block
_QUAD_FIELDS = ((L.K_RELIEF1, L.R_E_STATE), (L.K_RELIEF2, L.R_E_STATE), (L.K_RELIEFS, L.R_E_STATE),
                (L.K_PUMP, L.PU_E_STATE))


def _resolve(params: np.ndarray, n_core: int, slots: dict[int, float], quad_index: dict[int, int]) -> None:
    for slot, off in _QUAD_FIELDS:
        k = slots.get(slot, -1.0)
        if k >= 0:
            j = int(k) - n_core + off
            params[j] = quad_index[int(params[j])]


def _absent_slots(act: Actuator, thetas: list[int]) -> dict[int, float]:
    """Slot values of a configuration: every part absent unless set later."""
    slots: dict[int, float] = {
        L.K_EXT: 0.0, L.K_AIR_X: 0.0, L.K_AIR_N: 1.4, L.K_DEAD_BAND: 0.0, L.K_PLAY_STATE: -1.0,
        L.K_QMAX: math.inf, L.K_RELIEF1: -1.0, L.K_RELIEF2: -1.0, L.K_RELIEFS: -1.0, L.K_LINE1: -1.0,
        L.K_LINE2: -1.0, L.K_PUMP: -1.0, L.K_ACCS: -1.0, L.K_TANK: -1.0, L.K_PRESS_STATES: -1.0, L.K_N_PRESS: 0.0,
    }
    for i in range(4):
        slots[L.K_PLAY_W0 + i] = 0.0
    for k, acc, ix, theta in ((L.K_ACC1, act.accumulator_1, L.XA1, thetas[0]),
                              (L.K_ACC2, act.accumulator_2, L.XA2, thetas[1])):
        for j, v in enumerate(_accumulator_block(acc, act, ix, theta)):
            slots[k + j] = v
    return slots
