"""Model assembly: an :class:`~hydroact.actuator.Actuator` plus an experiment becomes
the packed parameter vector, command table, implicit-state set, state scales and
the steady initial state that the compiled solver consumes."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..actuator import Actuator
from ..components import Accumulator
from ..errors import SteadyStateError
from ..experiments import Experiment
from . import layout as L
from .control_laws import KIND_FIXED_AREA
from .rhs import evaluate
from .steady import newton_steady

__all__ = ["Assembled", "assemble", "pack", "SteadyStateError"]


def _pack_accumulator(p: np.ndarray, k: int, acc: Accumulator | None) -> None:
    if acc is None:
        p[k:k + 10] = [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -np.inf, np.inf, 0.0, 0.0]
        return
    p[k + L.A_PRESENT] = 1.0
    p[k + L.A_AREA] = acc.area
    p[k + L.A_MASS] = acc.mass
    p[k + L.A_DAMP] = acc.damping
    p[k + L.A_STIFF] = acc.stiffness
    p[k + L.A_PRE] = acc.preload
    p[k + L.A_MIN] = -np.inf if acc.travel_min is None else acc.travel_min
    p[k + L.A_MAX] = np.inf if acc.travel_max is None else acc.travel_max
    p[k + L.A_KSTOP] = acc.end_stop_stiffness
    p[k + L.A_BSTOP] = acc.end_stop_damping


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
        Vector of length :data:`hydroact.model.layout.N_PARAMS`.
    """
    p = np.zeros(L.N_PARAMS)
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
    _pack_accumulator(p, L.K_ACC1, act.accumulator_1)
    _pack_accumulator(p, L.K_ACC2, act.accumulator_2)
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
    if exp is not None and exp.prescribed_motion:
        p[L.K_PRESCRIBED] = 1.0
        p[L.K_DIST_T0] = exp.start_time  # type: ignore[attr-defined]
        p[L.K_DIST_T] = exp.pulse_duration  # type: ignore[attr-defined]
        p[L.K_DIST_V] = exp.peak_velocity  # type: ignore[attr-defined]
    return p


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
    nch = 1 if act.controller.kind == KIND_FIXED_AREA else 4
    idx += [L.U0 + i for i in range(nch)]
    if act.servovalve.order == 2:
        idx += [L.UD0 + i for i in range(nch)]
    if act.controller.ki > 0.0:
        idx.append(L.Z)
    idx += [L.X, L.V, L.P1, L.P2]
    return np.array(idx, dtype=np.int64)


def explicit_states(act: Actuator) -> np.ndarray:
    """Indices of the states that evolve but feed back into nothing (quadratures).

    Every state in neither this set nor :func:`implicit_states` is unused by the
    configuration and stays constant.
    """
    idx = list(range(L.N_DYNAMIC, L.N_STATES))
    if act.controller.ki <= 0.0:
        idx.insert(0, L.Z)
    return np.array(idx, dtype=np.int64)


def state_scales(act: Actuator) -> np.ndarray:
    """Typical magnitude of each state: sets finite-difference steps and absolute tolerances."""
    sc = np.ones(L.N_STATES)
    sc[L.X] = 0.01
    sc[L.V] = 0.1
    sc[L.P1] = sc[L.P2] = 1e6
    # accumulators: their own range (deflection at full supply pressure), so a stiff
    # accumulator's micrometre motion is resolved relative to its size, not to 1 mm
    ps = max(act.supply.supply_pressure_1, act.supply.supply_pressure_2) - act.fluid.ambient_pressure
    for acc, ix, iv in ((act.accumulator_1, L.XA1, L.VA1), (act.accumulator_2, L.XA2, L.VA2)):
        if acc is None:
            continue
        xs = ps * acc.area / acc.stiffness
        sc[ix] = xs
        sc[iv] = xs * math.sqrt(acc.stiffness / acc.mass)
    if act.controller.kind == KIND_FIXED_AREA:
        u = act.spool.max_stroke
    else:
        u = max(act.independent_valves.resolved(act.spool))
    sc[L.U0:L.U0 + 4] = u
    sc[L.UD0:L.UD0 + 4] = u * 1e3
    sc[L.Z] = 1e-3
    sc[L.VOL_IN1:L.VOL_LEAK + 1] = 1e-6
    sc[L.E_SUPPLY:] = 1.0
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


def _guess(act: Actuator, x0: float) -> np.ndarray:
    y = np.zeros(L.N_STATES)
    s, pi, pamb = act.supply, act.piston, act.fluid.ambient_pressure
    y[L.X] = x0
    pm1 = 0.5 * (s.supply_pressure_1 + s.return_pressure_1)
    pm2 = 0.5 * (s.supply_pressure_2 + s.return_pressure_2)
    # pressures that balance the external force and equal the mid pressures on average
    fext = pi.external_force - act.load.stiffness * x0
    y[L.P1] = pm1 - 0.5 * fext / pi.area_1
    y[L.P2] = pm2 + 0.5 * fext / pi.area_2
    for acc, k, pres in ((act.accumulator_1, L.XA1, y[L.P1]), (act.accumulator_2, L.XA2, y[L.P2])):
        if acc is not None:
            xa = ((pres - pamb) * acc.area - acc.preload) / acc.stiffness
            lo = -np.inf if acc.travel_min is None else acc.travel_min
            hi = np.inf if acc.travel_max is None else acc.travel_max
            y[k] = min(max(xa, lo), hi)
    return y


def steady_state(p: np.ndarray, tab: np.ndarray, guess: np.ndarray, free: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Solve ``f(y) = 0`` for the states ``free`` at the initial commands.

    A compiled damped Newton iteration with the analytic Jacobian comes first;
    MINPACK's hybrid Powell method (SciPy) is the fallback. States are scaled by
    their typical size. Raises :class:`SteadyStateError` if neither converges or
    the result is unphysical.
    """
    rate_scale = scale[free] / 1e-3
    ok, y_newton, _ = newton_steady(p, tab, guess, free, scale, rate_scale, 1e-9, 60)
    if ok:
        return _physical(p, np.asarray(y_newton))
    dy = np.empty(L.N_STATES)
    out = np.empty(L.N_OUTPUTS)
    y = guess.copy()

    def resid(z: np.ndarray) -> np.ndarray:
        y[free] = guess[free] + z * scale[free]
        evaluate(-1.0, y, p, tab, -1.0, dy, out, False)
        return dy[free] / rate_scale

    from scipy import optimize  # only when the compiled Newton fails: keeps scipy out of start-up

    sol = optimize.root(resid, np.zeros(free.size), method="hybr", options={"xtol": 1e-12})
    r = resid(sol.x)
    if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > 1e-6:
        worst = int(np.argmax(np.abs(r)))
        raise SteadyStateError(
            f"no steady initial state found ({sol.message.strip()}); largest residual "
            f"{r[worst]:.3g} in d{L.STATE_NAMES[free[worst]]}/dt"
        )
    y[free] = guess[free] + sol.x * scale[free]
    return _physical(p, y.copy())


def _physical(p: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y`` if its pressures are physical, else :class:`SteadyStateError`."""
    # below the vapour pressure the fluid is all compliance and dp/dt ~ 0, so the root
    # finder can land on an unphysical "equilibrium": refuse it
    pv = p[L.K_PVAP]
    for k, name in ((L.P1, "p1"), (L.P2, "p2")):
        if y[k] < pv:
            raise SteadyStateError(
                f"no physical steady initial state: it would need {name} = {y[k] / 1e6:.3g} MPa, below the "
                f"vapour pressure ({pv:.3g} Pa); the loads cannot be held at the initial position"
            )
    return y


def _settle(p: np.ndarray, tab: np.ndarray, guess: np.ndarray, imp: np.ndarray, scale: np.ndarray,
            duration: float = 1.0) -> np.ndarray:
    """State after ``duration`` seconds of holding the initial commands (t < 0)."""
    from ..solver import rodas

    bounds = np.array([-duration, 0.0])
    y_out = np.zeros((1, L.N_STATES))
    expl = np.array([i for i in range(L.N_STATES) if i not in set(imp.tolist()) and i >= L.Z], dtype=np.int64)
    status, _, y_last, _ = rodas.integrate(p, tab, guess, np.array([0.0]), bounds, imp, expl, 1e-6,
                                           1e-8 * scale, scale, 1e-6, np.inf, 200_000, y_out)
    if status != rodas.SUCCESS:
        raise SteadyStateError("no steady initial state: settling from the initial guess failed "
                               f"({rodas.STATUS_TEXT[int(status)]})")
    return np.asarray(y_last)


def assemble(act: Actuator, exp: Experiment) -> Assembled:
    """Build the solver inputs for ``act`` under ``exp``, starting from steady state."""
    x0 = act.piston.initial_position
    p = pack(act, exp)
    tab, linear = exp.command_table(x0)
    p[L.K_CMD_MODE] = 1.0 if linear else 0.0
    tab = np.ascontiguousarray(tab, dtype=np.float64)
    imp = implicit_states(act)
    scale = state_scales(act)
    guess = _guess(act, x0)
    # the actuator starts at rest holding its load; under a prescribed motion the
    # environment takes over the load's motion only from t = 0 on
    p_rest = p.copy()
    p_rest[L.K_PRESCRIBED] = 0.0
    free = imp.copy()
    try:
        y0 = steady_state(p_rest, tab, guess, free, scale)
    except SteadyStateError as exc:
        if "vapour pressure" in str(exc):
            raise
        # let the actuator settle under its initial commands, then polish the result
        y0 = steady_state(p_rest, tab, _settle(p_rest, tab, guess, imp, scale), free, scale)
    times = exp.times()
    bounds = np.array([0.0] + sorted(b for b in set(exp.breakpoints()) if 0.0 < b < exp.duration) + [exp.duration])
    return Assembled(params=p, table=tab, y0=y0, times=times, bounds=bounds, implicit=imp,
                     explicit=explicit_states(act), scale=scale)
