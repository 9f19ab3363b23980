"""Model assembly: an :class:`~hydroact.actuator.Actuator` plus an experiment becomes
the packed parameter vector, command table, implicit-state set, state scales and
the steady initial state that the compiled solver consumes."""

from __future__ import annotations

import copy
import functools
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .. import aot
from ..actuator import Actuator
from ..errors import SteadyStateError
from ..experiments import Experiment
from . import blocks
from . import layout as L
from .equilibrium import RestState, given_state, rest_state

__all__ = ["Assembled", "SteadyStateError", "assemble", "pack"]

_laws = aot.lazy("model.control_laws")  # its constants without numba when the ahead-of-time core runs


def pack(act: Actuator, exp: Experiment | None = None) -> np.ndarray:
    """Lay an actuator (and experiment) out as the compiled model's parameter vector.

    Parameters
    ----------
    act : Actuator
        The actuator.
    exp : Experiment, optional
        Sets the prescribed-motion entries; ``None`` means free motion.

    Returns
    -------
    ndarray
        The core vector (:data:`hydroact.model.layout.N_PARAMS` long), then the blocks of the
        optional parts the actuator uses (:func:`hydroact.model.blocks.build`).
    """
    lay = layout_of(act)
    p = np.zeros(L.N_PARAMS + lay.tail.size)
    f, s, pi = act.fluid, act.supply, act.piston
    p[L.K_PROBLEM] = 0.0
    p[L.K_RHO], p[L.K_BETA], p[L.K_PAMB] = f.density, f.bulk_modulus, f.ambient_pressure
    p[L.K_PVAP], p[L.K_PCAVW] = f.vapour_pressure, f.cavitation_width
    p[L.K_PS1], p[L.K_PS2] = s.supply_pressure_1, s.supply_pressure_2
    p[L.K_PR1], p[L.K_PR2] = s.return_pressure_1, s.return_pressure_2
    p[L.K_A1], p[L.K_A2], p[L.K_STROKE], p[L.K_MP] = pi.area_1, pi.area_2, pi.stroke, pi.mass
    p[L.K_BVISC], p[L.K_FC], p[L.K_FS] = pi.viscous_friction, pi.coulomb_friction, pi.stribeck_friction
    p[L.K_VS], p[L.K_VFRIC], p[L.K_CLEAK] = pi.stribeck_velocity, pi.friction_velocity, pi.leakage_coefficient
    p[L.K_KSTOP], p[L.K_BSTOP], p[L.K_FEXT] = pi.end_stop_stiffness, pi.end_stop_damping, pi.external_force
    p[L.K_V01], p[L.K_V02] = act.chamber_1.dead_volume, act.chamber_2.dead_volume
    p[L.K_CF1] = act.chamber_1.capacitance or 0.0
    p[L.K_CF2] = act.chamber_2.capacitance or 0.0
    v, sp = act.valves, act.spool
    p[L.K_CD], p[L.K_PLAM], p[L.K_ALEAK] = v.discharge_coefficient, v.laminar_pressure, v.leakage_area
    p[L.K_W1] = sp.area_gradient
    p[L.K_W2] = sp.area_gradient * sp.side2_gradient_ratio
    p[L.K_XSMAX] = sp.max_stroke
    p[L.K_LAP0:L.K_LAP0 + 4] = [sp.lap_supply_1, sp.lap_return_1, sp.lap_supply_2, sp.lap_return_2]
    p[L.K_AMAX0:L.K_AMAX0 + 4] = act.independent_valves.resolved(sp)
    sv = act.servovalve
    p[L.K_SVORDER], p[L.K_SVTAU] = sv.order, sv.time_constant
    p[L.K_SVWN], p[L.K_SVZETA] = sv.natural_frequency, sv.damping_ratio
    p[L.K_ML], p[L.K_BL], p[L.K_KL] = act.load.mass, act.load.damping, act.load.stiffness
    p[L.K_CTRL_KIND] = act.controller.kind
    p[L.K_CTRL:L.K_CTRL + 16] = act.controller.pack()
    for k, v in lay.slots.items():
        p[k] = v
    p[L.N_PARAMS:] = lay.tail
    if exp is not None and exp.prescribed_motion:
        p[L.K_PRESCRIBED] = 1.0
        p[L.K_DIST_T0] = exp.start_time  # type: ignore[attr-defined]
        p[L.K_DIST_T] = exp.pulse_duration  # type: ignore[attr-defined]
        p[L.K_DIST_V] = exp.peak_velocity  # type: ignore[attr-defined]
    return p


layout_of = blocks.layout_of


def implicit_states(act: Actuator) -> np.ndarray:
    """Indices of the states that need the implicit solve for this configuration.

    Ordered from the most weakly coupled (accumulators, valves: each touches one or
    two others) to the densely coupled piston states, so that the LU factorisation
    of the iteration matrix meets mostly zero multipliers, which it skips.
    """
    idx: list[int] = []
    if act.accumulator_1 is not None:
        idx += [L.XA1, L.VA1]
    if act.accumulator_2 is not None:
        idx += [L.XA2, L.VA2]
    nch = 1 if act.controller.kind == _laws.KIND_FIXED_AREA else 4
    idx += [L.U0 + i for i in range(nch)]
    if act.servovalve.order == 2:
        idx += [L.UD0 + i for i in range(nch)]
    if act.controller.ki > 0.0:
        idx.append(L.Z)
    lay = layout_of(act)
    idx += lay.indices("synced") + lay.indices("implicit")
    idx += [L.X, L.V, L.P1, L.P2]
    return np.array(idx, dtype=np.int64)


def explicit_states(act: Actuator) -> np.ndarray:
    """Indices of the states that evolve but feed back into nothing (quadratures).

    Every state in neither this set nor :func:`implicit_states` is unused by the
    configuration and stays constant.
    """
    idx = list(range(L.N_DYNAMIC, L.N_STATES)) + layout_of(act).indices("quadrature")
    if act.controller.ki <= 0.0:
        idx.insert(0, L.Z)
    return np.array(idx, dtype=np.int64)


def state_scales(act: Actuator) -> np.ndarray:
    """Typical magnitude of each state: sets finite-difference steps and absolute tolerances."""
    lay = layout_of(act)
    sc = np.ones(lay.n_states)
    sc[L.N_STATES:] = [spec.scale for spec in lay.extra]
    sc[L.X] = 0.01
    sc[L.V] = 0.1
    sc[L.P1] = sc[L.P2] = 1e6
    # accumulators: their own range (deflection at full supply pressure), so a stiff
    # accumulator's micrometre motion is resolved relative to its size, not to 1 mm
    ps = max(act.supply.supply_pressure_1, act.supply.supply_pressure_2) - act.fluid.ambient_pressure
    for acc, ix, iv in ((act.accumulator_1, L.XA1, L.VA1), (act.accumulator_2, L.XA2, L.VA2)):
        if acc is None:
            continue
        if blocks.is_gas(acc):  # its fluid volume and inflow
            sc[ix] = blocks.gas_max_volume(acc)
            sc[iv] = blocks.full_flow(act)
            continue
        xs = ps * acc.area / acc.stiffness
        sc[ix] = xs
        sc[iv] = xs * math.sqrt(acc.stiffness / acc.mass)
    if act.controller.kind == _laws.KIND_FIXED_AREA:
        u = act.spool.max_stroke
    else:
        u = max(act.independent_valves.resolved(act.spool))
    sc[L.U0:L.U0 + 4] = u
    sc[L.UD0:L.UD0 + 4] = u * 1e3
    sc[L.Z] = 1e-3
    sc[L.VOL_IN1:L.VOL_LEAK + 1] = 1e-6
    sc[L.E_SUPPLY:L.N_STATES] = 1.0
    return sc


@dataclass(frozen=True)
class Assembled:
    """Everything the solver needs for one run (arrays owned by this object)."""

    params: np.ndarray
    table: np.ndarray
    y0: np.ndarray
    times: np.ndarray
    bounds: np.ndarray
    implicit: np.ndarray
    explicit: np.ndarray
    scale: np.ndarray
    layout: blocks.Layout = blocks.CORE


#: Rest states found recently (or the reason there is none), keyed by everything they depend on:
#: the experiments of a sweep point share one actuator and initial command, so the second
#: experiment reuses the first one's search. Least recently used entries go first.
_REST_CACHE: OrderedDict[bytes, RestState | SteadyStateError] = OrderedDict()
#: What assembly derives from an actuator alone, for the actuators assembled last (by identity).
_PARTS_CACHE: OrderedDict[int, _Parts] = OrderedDict()
_CACHE_SIZE = 2048
_LOCK = threading.Lock()


def _rest_prefix(x0: float, p: np.ndarray, free: np.ndarray, scale: np.ndarray) -> bytes:
    """The actuator's part of a rest-state key: ``p`` without its experiment entries, ``x0``, free states, scales.

    The pulse entries of ``p`` are read only under a prescribed motion, which the rest
    state does not have; the command mode goes into :func:`_rest_suffix`.
    """
    q = p.copy()
    q[L.K_DIST_T0] = q[L.K_DIST_T] = q[L.K_DIST_V] = q[L.K_CMD_MODE] = 0.0
    return b"".join((q.tobytes(), np.float64(x0).tobytes(), free.tobytes(), scale.tobytes()))


def _rest_suffix(p: np.ndarray, tab: np.ndarray) -> bytes | None:
    """The commands' part of a rest-state key (``None``: do not cache).

    At rest (t <= 0) the commands are the table's first column, provided the table starts
    at t >= 0; a linear table of several nodes changes how the settling fallback
    differentiates in time.
    """
    if tab.shape[1] == 0 or not tab[0, 0] >= 0.0 or p[L.K_PRESCRIBED] != 0.0:
        return None
    flags = np.array([p[L.K_CMD_MODE], float(p[L.K_CMD_MODE] > 0.5 and tab.shape[1] > 1)])
    return np.ascontiguousarray(tab[:, 0]).tobytes() + flags.tobytes()


def _cached_rest(key: bytes | None, act: Actuator, p: np.ndarray, tab: np.ndarray, free: np.ndarray,
                 scale: np.ndarray) -> RestState:
    if key is None:
        return rest_state(act, p, tab, free, scale)
    with _LOCK:
        hit = _REST_CACHE.get(key)
        if hit is not None:
            _REST_CACHE.move_to_end(key)
    if hit is None:
        try:
            hit = rest_state(act, p, tab, free, scale)
        except SteadyStateError as exc:
            hit = exc
        with _LOCK:
            _REST_CACHE[key] = hit
            while len(_REST_CACHE) > _CACHE_SIZE:
                _REST_CACHE.popitem(last=False)
    if isinstance(hit, SteadyStateError):
        raise copy.copy(hit)  # a fresh exception: the cached one keeps no traceback
    return RestState(hit.y.copy(), hit.residual, hit.method)


def steady_state(act: Actuator, p: np.ndarray, tab: np.ndarray, free: np.ndarray, scale: np.ndarray) -> RestState:
    """The rest state at the initial commands (:func:`hydroact.model.equilibrium.rest_state`).

    Cached: a second call with the same parameters (experiment entries aside), initial
    position, initial commands, free states and scales returns the same rest state (a
    copy) or raises the same error without searching again.

    Parameters
    ----------
    act : Actuator
        The actuator.
    p : ndarray
        Packed parameters, with no prescribed motion.
    tab : ndarray
        Command table.
    free : ndarray
        Indices of the states to solve for.
    scale : ndarray
        Typical magnitude of every state.

    Returns
    -------
    RestState
    """
    suffix = _rest_suffix(p, tab)
    key = None if suffix is None else _rest_prefix(act.piston.initial_position, p, free, scale) + suffix
    return _cached_rest(key, act, p, tab, free, scale)


@dataclass(frozen=True)
class _Parts:
    """What assembly derives from the actuator alone, shared by all its experiments."""

    act: Actuator  # held, so that the id keying the entry stays this actuator's
    params: np.ndarray  # pack(act): no experiment entries
    implicit: np.ndarray
    explicit: np.ndarray
    scale: np.ndarray
    rest_prefix: bytes


def _actuator_parts(act: Actuator) -> _Parts:
    with _LOCK:
        hit = _PARTS_CACHE.get(id(act))
        if hit is not None and hit.act is act:
            _PARTS_CACHE.move_to_end(id(act))
            return hit
    p, imp, scale = pack(act), implicit_states(act), state_scales(act)
    parts = _Parts(act, p, imp, explicit_states(act), scale, _rest_prefix(act.piston.initial_position, p, imp, scale))
    with _LOCK:
        _PARTS_CACHE[id(act)] = parts
        while len(_PARTS_CACHE) > _CACHE_SIZE:
            _PARTS_CACHE.popitem(last=False)
    return parts


def _grid(exp: Experiment) -> tuple[np.ndarray, np.ndarray]:
    """Output times and segment bounds of ``exp``."""
    times = exp.times()
    bounds = np.array([0.0] + sorted(b for b in set(exp.breakpoints()) if 0.0 < b < exp.duration) + [exp.duration])
    return times, bounds


_cached_grid = functools.lru_cache(maxsize=64)(_grid)


def assemble(act: Actuator, exp: Experiment) -> Assembled:
    """Build the solver inputs for ``act`` under ``exp``, starting from steady state.

    What depends on the actuator alone (packed parameters, implicit states, scales) is
    derived once per actuator object and the rest state once per actuator and initial
    command, so the experiments of a sweep point share them.

    Parameters
    ----------
    act : Actuator
        The actuator.
    exp : Experiment
        The experiment.

    Returns
    -------
    Assembled
    """
    parts = _actuator_parts(act)
    x0 = act.start_position  # a given start commands from where the piston is, as a steady one does
    p = parts.params.copy()
    if exp.prescribed_motion:
        p[L.K_PRESCRIBED] = 1.0
        p[L.K_DIST_T0] = exp.start_time  # type: ignore[attr-defined]
        p[L.K_DIST_T] = exp.pulse_duration  # type: ignore[attr-defined]
        p[L.K_DIST_V] = exp.peak_velocity  # type: ignore[attr-defined]
    tab, linear = exp.command_table(x0)
    p[L.K_CMD_MODE] = 1.0 if linear else 0.0
    tab = np.ascontiguousarray(tab, dtype=np.float64)
    imp, scale = parts.implicit.copy(), parts.scale.copy()
    # the actuator starts at rest holding its load; under a prescribed motion the
    # environment takes over the load's motion only from t = 0 on
    p_rest = p.copy()
    p_rest[L.K_PRESCRIBED] = 0.0
    if act.initial.mode == "steady":
        suffix = _rest_suffix(p_rest, tab)
        y0 = _cached_rest(None if suffix is None else parts.rest_prefix + suffix, act, p_rest, tab, imp, scale).y
    else:
        y0 = given_state(act)
    try:
        times, bounds = _cached_grid(exp)  # the points of a sweep share their experiments
        times, bounds = times.copy(), bounds.copy()
    except TypeError:  # an unhashable experiment (e.g. lists in a CommandSeries)
        times, bounds = _grid(exp)
    return Assembled(params=p, table=tab, y0=y0, times=times, bounds=bounds, implicit=imp,
                     explicit=parts.explicit.copy(), scale=scale, layout=layout_of(act))
