"""The actuator's initial rest state: found inside the physical region, or refused with the reason.

:func:`rest_state` is what :func:`hydroact.model.assembly.assemble` calls. The search
itself is compiled (:mod:`hydroact.model.steady`); this module sets it up (start
point, residual scales, the physical box), checks what it returns (no cavitation,
no saturated valve, residuals at rounding level) and, when no rest state exists,
says which physical limit is violated, with the numbers.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import aot
from ..actuator import Actuator
from ..errors import ParameterError, SteadyStateError
from . import blocks
from . import layout as L

__all__ = ["SteadyStateError", "RestState", "rest_state", "given_state", "rest_eigenvalues", "holding_range",
           "start_point", "residual_scales", "TOLERANCE"]

#: Largest scaled balance residual accepted as a rest state (flows relative to the
#: valve's full flow, forces relative to the stall force): rounding level.
TOLERANCE = 1e-12
#: Accepted for a bracketed rest state that Newton cannot polish (a kink at the root):
#: the brackets end at 1e-7 Pa and 1e-15 of the stroke, far below anything that drifts.
BRACKET_TOLERANCE = 1e-9

# the compiled functions: the ahead-of-time core's when one matches the sources, else numba's (hydroact.aot)
_physics = aot.lazy("physics")
_laws = aot.lazy("model.control_laws")
_rhs = aot.lazy("model.rhs")
_steady = aot.lazy("model.steady")
_rodas = aot.lazy("solver.rodas")


@dataclass(frozen=True)
class RestState:
    """A rest state and how it was found.

    Attributes
    ----------
    y : ndarray
        The full state vector.
    residual : float
        Largest scaled balance residual [-] (net flows over the valve's full flow,
        forces over the stall force).
    method : str
        ``"newton"``, ``"homotopy"``, ``"continuation"`` (from underlapped, leakier valves to the
        actual ones) or ``"settle"`` (simulated settling, then Newton).
    """

    y: np.ndarray
    residual: float
    method: str


def holding_range(act: Actuator) -> tuple[float, float]:
    """Largest retracting and extending hydraulic force at rest, valves fully open [N].

    With no cross-piston leakage these are the stall forces
    ``(P_R1 - p_a) A1 - (P_S2 - p_a) A2`` and ``(P_S1 - p_a) A1 - (P_R2 - p_a) A2``;
    leakage lowers them, since the open valves must then also pass the leak flow.
    The valves' own closed-position leakage is included.

    Parameters
    ----------
    act : Actuator
        The actuator.

    Returns
    -------
    tuple of float
        ``(F_min, F_max)`` [N].
    """
    from scipy.optimize import brentq

    s, pi, f, v = act.supply, act.piston, act.fluid, act.valves
    pa = f.ambient_pressure
    if act.controller.kind == _laws.KIND_FIXED_AREA:
        amax = act.spool.max_areas()
    else:
        amax = act.independent_valves.resolved(act.spool)
    leak = v.leakage_area
    cl = pi.leakage_coefficient

    def q(area: float, dp: float) -> float:
        return _physics.orifice_flow(area, dp, v.discharge_coefficient, f.density, v.laminar_pressure)

    def force(extend: bool) -> float:
        # extending: s1 and r2 fully open, r1 and s2 closed; retracting the mirror
        a_s1, a_r1, a_s2, a_r2 = (
            (amax[0], 0.0, 0.0, amax[3]) if extend else (0.0, amax[1], amax[2], 0.0)
        )

        def p1_of(p2: float) -> float:
            def n1(x: float) -> float:
                return (q(a_s1 + leak, s.supply_pressure_1 - x) - q(a_r1 + leak, x - s.return_pressure_1)
                        - cl * (x - p2))
            lo = min(s.return_pressure_1, p2) - 1.0
            hi = max(s.supply_pressure_1, p2) + 1.0
            return brentq(n1, lo, hi, xtol=1e-6, rtol=1e-14)

        def n2(x: float) -> float:
            p1 = p1_of(x)
            return q(a_s2 + leak, s.supply_pressure_2 - x) - q(a_r2 + leak, x - s.return_pressure_2) + cl * (p1 - x)

        lo = min(s.return_pressure_1, s.return_pressure_2) - 1.0
        hi = max(s.supply_pressure_1, s.supply_pressure_2) + 1.0
        p2 = brentq(n2, lo, hi, xtol=1e-6, rtol=1e-14)
        p1 = p1_of(p2)
        return (p1 - pa) * pi.area_1 - (p2 - pa) * pi.area_2

    return force(False), force(True)


def _static_accumulator(acc: object, pres: float, pamb: float) -> float:
    """Accumulator displacement at rest under chamber pressure ``pres`` (stops included);
    for a gas accumulator the fluid volume it holds."""
    if blocks.is_gas(acc):
        return _static_gas(acc, pres)
    f = (pres - pamb) * acc.area - acc.preload  # type: ignore[attr-defined]
    k = acc.stiffness  # type: ignore[attr-defined]
    x = f / k
    hi = math.inf if acc.travel_max is None else acc.travel_max  # type: ignore[attr-defined]
    lo = -math.inf if acc.travel_min is None else acc.travel_min  # type: ignore[attr-defined]
    ks = acc.end_stop_stiffness  # type: ignore[attr-defined]
    if x > hi:
        x = (f + ks * hi) / (k + ks)
    elif x < lo:
        x = (f + ks * lo) / (k + ks)
    return x


def _static_gas(acc: object, pres: float) -> float:
    """Fluid volume of a gas accumulator at rest at ``pres``: the gas law (isothermal at rest for the
    thermal model), on its seat below the precharge, against its upper stop past its largest volume."""
    blk = blocks.accumulator_block(acc)
    p0, v0 = blk[L.A_P0], blk[L.A_V0]
    n = 1.0 if blk[L.A_TAU] > 0.0 else blk[L.A_N]
    ks, vmax = blk[L.A_KSTOP], blk[L.A_MAX]
    if pres <= p0:
        return (pres - p0) / ks  # pressed onto the seat: the stop's deflection
    vf = v0 * (1.0 - (p0 / pres) ** (1.0 / n))
    if vf <= vmax:
        return vf
    from scipy.optimize import brentq

    def net(x: float) -> float:  # chamber pressure against the gas and the upper stop
        return pres - p0 * (v0 / (v0 - x)) ** n - ks * (x - vmax)

    return float(brentq(net, vmax, min(vf, 0.5 * (vmax + v0)), xtol=1e-18, rtol=1e-15))


def start_point(act: Actuator, p: np.ndarray, tab: np.ndarray, x0: float, split: float = 0.5) -> np.ndarray:
    """A start point for the rest-state search at ``x0``.

    Pressures that balance the load with their mean at ``split`` of each side's
    supply-return range, accumulators where their springs balance those pressures,
    bodies at rest (the valve channels are set to their commands by the search).

    Parameters
    ----------
    act : Actuator
        The actuator.
    p, tab : ndarray
        Packed parameters and command table (unused; kept so that callers pass the
        same arguments as to the search).
    x0 : float
        Piston position [m].
    split : float
        Where the mean chamber pressure lies in the supply-return range [-].

    Returns
    -------
    ndarray
        Full state vector.
    """
    y = np.zeros(blocks.layout_of(act).n_states)
    s, pi, pamb = act.supply, act.piston, act.fluid.ambient_pressure
    y[L.X] = x0
    pm1 = s.return_pressure_1 + split * (s.supply_pressure_1 - s.return_pressure_1)
    pm2 = s.return_pressure_2 + (1.0 - split) * (s.supply_pressure_2 - s.return_pressure_2)
    f_req = act.load.stiffness * x0 - pi.external_force  # hydraulic force needed at rest
    # p1 A1 - p2 A2 = f_req + (A1 - A2) pa, spread evenly over the two sides
    gap = (f_req - ((pm1 - pamb) * pi.area_1 - (pm2 - pamb) * pi.area_2)) / (pi.area_1 + pi.area_2)
    lo = min(s.return_pressure_1, s.return_pressure_2)
    hi = max(s.supply_pressure_1, s.supply_pressure_2)
    y[L.P1] = min(max(pm1 + gap, lo), hi)
    y[L.P2] = min(max(pm2 - gap, lo), hi)
    for acc, k, pres in ((act.accumulator_1, L.XA1, y[L.P1]), (act.accumulator_2, L.XA2, y[L.P2])):
        if acc is not None:
            y[k] = _static_accumulator(acc, pres, pamb)
    _hardware_start(act, y)
    return y


def _hardware_start(act: Actuator, y: np.ndarray) -> None:
    """Start values of the optional hardware's states beside the core's in ``y``: line nodes at their
    chamber's pressure with no flow, the pump's nodes at the supply's nominal pressure (or the relief's
    cracking pressure), the tank line at the tank's, gas temperatures at the wall's, and the supply
    accumulator where its gas balances the supply node (openings and play follow at rest)."""
    lay = blocks.layout_of(act)
    if not lay.extra:
        return
    names = lay.state_names
    s = act.supply
    p_sup = max(s.supply_pressure_1, s.supply_pressure_2)
    relief = getattr(act, "supply_relief", None)
    if relief is not None:
        p_sup = min(p_sup, float(relief.cracking_pressure))
    for k in range(L.N_STATES, lay.n_states):
        name = names[k]
        if name.startswith("line_") and "_p" in name:
            y[k] = y[L.P1] if name.startswith("line_1") else y[L.P2]
        elif name in ("p_pump", "p_supply"):
            y[k] = p_sup
        elif name == "p_return":
            y[k] = float(act.tank.pressure)  # type: ignore[attr-defined]
        elif name.startswith("theta_"):
            y[k] = 1.0
        elif name == "volume_supply_accumulator":
            y[k] = _static_gas(act.supply_accumulator, p_sup)  # type: ignore[attr-defined]


def residual_scales(act: Actuator, p: np.ndarray, free: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, ...]:
    """Row factors of the balance residuals and the physical box of each free state.

    Parameters
    ----------
    act : Actuator
        The actuator.
    p : ndarray
        Packed parameters.
    free : ndarray
        Indices of the free states.
    scale : ndarray
        Typical magnitude of every state.

    Returns
    -------
    tuple of ndarray
        ``(row, lo, hi)`` for the free states, as :func:`hydroact.model.steady.solve_rest` takes them.
    """
    s, pi, f, sv = act.supply, act.piston, act.fluid, act.servovalve
    ps_max = max(s.supply_pressure_1, s.supply_pressure_2)
    pr_min = min(s.return_pressure_1, s.return_pressure_2)
    dp = ps_max - pr_min
    amax = max(p[L.K_AMAX0:L.K_AMAX0 + 4]) if act.controller.kind != _laws.KIND_FIXED_AREA else max(
        act.spool.max_areas())
    q_full = act.valves.discharge_coefficient * amax * math.sqrt(2.0 * dp / f.density)
    f_full = dp * max(pi.area_1, pi.area_2)
    lay = blocks.layout_of(act)
    ps_max = max(ps_max, blocks.pressure_ceiling(act))
    row = np.ones(lay.n_states)
    lo = np.full(lay.n_states, -np.inf)
    hi = np.full(lay.n_states, np.inf)
    for k, spec in enumerate(lay.extra, start=L.N_STATES):
        row[k], lo[k], hi[k] = spec.rest_row, spec.lo, spec.hi
    row[L.X] = 1.0 / scale[L.V]
    # a piston may rest on an end stop, pressed into the contact spring
    reach = 0.5 * pi.stroke + (2.0 * f_full / pi.end_stop_stiffness if pi.end_stop_stiffness > 0 else math.inf)
    lo[L.X], hi[L.X] = -reach, reach
    row[L.V] = (pi.mass + act.load.mass) / f_full
    row[L.P1] = row[L.P2] = 1.0 / q_full
    lo[L.P1] = lo[L.P2] = pr_min
    hi[L.P1] = hi[L.P2] = ps_max
    for acc, ix in ((act.accumulator_1, L.XA1), (act.accumulator_2, L.XA2)):
        if acc is None:
            continue
        row[ix] = 1.0 / scale[ix + 1]
        if blocks.is_gas(acc):  # L dq/dt over the full pressure
            row[ix + 1] = float(acc.inlet_inertance) / ps_max  # type: ignore[attr-defined]
        else:
            row[ix + 1] = acc.mass / max((ps_max - f.ambient_pressure) * acc.area, 1e-300)
    u = slice(L.U0, L.U0 + 4)
    # (command - opening) / range, from the first- or second-order rate
    if sv.order == 2:
        row[u] = 1.0 / (scale[u] * sv.natural_frequency)
        row[L.UD0:L.UD0 + 4] = 1.0 / (sv.natural_frequency ** 2 * scale[u])
    else:
        row[u] = sv.time_constant / scale[u]
    row[L.Z] = 1.0 / pi.stroke
    return row[free], lo[free], hi[free]


def _check(act: Actuator, p: np.ndarray, tab: np.ndarray, y: np.ndarray) -> None:
    """Refuse a rest state that is not physical or that the valves cannot hold."""
    f = act.fluid
    floor = f.vapour_pressure + 3.0 * f.cavitation_width
    for k, name in ((L.P1, "p1"), (L.P2, "p2")):
        if y[k] < floor:
            raise SteadyStateError(
                f"no physical steady state: {name} would be {y[k] / 1e6:.4g} MPa, at the cavitation floor "
                f"({f.vapour_pressure:.4g} Pa + 3 transition widths)"
            )
    # a hardware node (line, pump, tank line) within one width of the vapour pressure is vapour, not oil
    lay = blocks.layout_of(act)
    for k, spec in enumerate(lay.extra, start=L.N_STATES):
        if spec.pressure and y[k] < f.vapour_pressure + f.cavitation_width:
            raise SteadyStateError(
                f"no physical steady state: {spec.name} would be {y[k] / 1e6:.4g} MPa, at the cavitation floor "
                f"({f.vapour_pressure:.4g} Pa + 1 transition width)"
            )
    dy = np.empty(y.size)
    out = np.empty(blocks.layout_of(act).n_outputs)
    _rhs.evaluate(-1.0, y, p, tab, -1.0, dy, out, True)
    if abs(out[L.O_U]) >= 1.0:
        need = act.load.stiffness * out[L.O_XD] - act.piston.external_force
        raise SteadyStateError(
            f"no steady state: the actuator cannot hold its initial command: even with the valve command saturated "
            f"(u = {out[L.O_U]:+.3g}) it comes to rest at x = {y[L.X] * 1e3:.4g} mm, not at the commanded "
            f"{out[L.O_XD] * 1e3:.4g} mm (hydraulic force at rest {out[L.O_FHYD]:.5g} N; the load at the "
            f"commanded position needs {need:.5g} N)"
        )


def rest_eigenvalues(p: np.ndarray, tab: np.ndarray, y: np.ndarray, imp: np.ndarray) -> np.ndarray:
    """Eigenvalues of the model linearised at the rest state ``y``, implicit states only [1/s].

    Parameters
    ----------
    p, tab : ndarray
        Packed parameters (no prescribed motion) and command table.
    y : ndarray
        A rest state.
    imp : ndarray
        Indices of the states that evolve and feed back (the implicit states).

    Returns
    -------
    ndarray of complex
    """
    from .jacobian import actuator_jacobian

    jac = np.zeros((y.size, y.size))
    actuator_jacobian(-1.0, y, p, tab, -1.0, jac, np.zeros(64), np.empty(y.size))
    return np.linalg.eigvals(jac[np.ix_(imp, imp)])


def _no_rest_state(act: Actuator, x0: float, detail: str) -> SteadyStateError:
    """The error for a failed search: the violated limit when one is, else what the search saw."""
    need = act.load.stiffness * x0 - act.piston.external_force
    pump_short = _pump_short(act, need)
    if pump_short:
        return SteadyStateError(pump_short)
    lo_f, hi_f = holding_range(act)
    if not lo_f < need < hi_f:
        side = "extending" if need > 0 else "retracting"
        return SteadyStateError(
            f"no steady state: the load needs {need:.5g} N from the actuator at x = {x0 * 1e3:.4g} mm "
            f"(load spring {act.load.stiffness:.4g} N/m, external force {act.piston.external_force:.5g} N), "
            f"more than its {side} holding force ({hi_f if need > 0 else lo_f:.5g} N with the valves fully open)"
        )
    return SteadyStateError(f"no steady state found ({detail}); the load ({need:.5g} N) is within the holding "
                            f"range {lo_f:.5g} .. {hi_f:.5g} N")


def _pump_short(act: Actuator, need: float) -> str:
    """Why a pump-fed supply cannot hold the load at rest, or ``""``.

    The pump's outlet can rise at most to its dead-head pressure ``p_a + flow / leakage``,
    where its leakage takes the whole displacement flow (the valves' draw only lowers it):
    below the return pressure nothing flows to the piston; else the holding force with the fed
    supplies at that pressure bounds what the actuator can hold.
    """
    pump = getattr(act, "pump", None)
    if pump is None or not pump.leakage_coefficient > 0.0:
        return ""
    pa = act.fluid.ambient_pressure
    top = pump.deadhead_pressure(pa)
    what = (f"the pump ({pump.flow:.4g} m^3/s, leakage {pump.leakage_coefficient:.4g} m^3/(s*Pa)) raises its "
            f"supply to at most {top / 1e6:.3g} MPa, where its leakage takes its whole flow")
    s = act.supply
    fed = pump.fed_sides()
    tank = getattr(act, "tank", None)
    for i in fed:
        pr, key = ((tank.pressure, "tank.pressure") if tank is not None
                   else (getattr(s, f"return_pressure_{i}"), f"supply.return_pressure_{i}"))
        if top <= pr:
            return (f"no steady state: {what}, not above the return pressure ({key} = {pr / 1e6:.3g} MPa): "
                    "the supply valves cannot feed the chambers")
    bound = {f"supply_pressure_{i}": top for i in fed}
    if tank is not None:  # the return node sits at or above the tank's pressure
        bound.update(return_pressure_1=tank.pressure, return_pressure_2=tank.pressure)
    try:  # the fed supplies at the dead head (an upper bound: a supply relief or the valves hold them lower)
        capped = act.replace(supply=dataclasses.replace(s, **bound))
    except ParameterError:  # e.g. a precharge above the dead head: no bound from here
        return ""
    lo_f, hi_f = holding_range(capped)
    if lo_f < need < hi_f:
        return ""
    return (f"no steady state: {what}; there the actuator holds {lo_f:.5g} .. {hi_f:.5g} N, and the load needs "
            f"{need:.5g} N")


def _settled(p: np.ndarray, tab: np.ndarray, y0: np.ndarray, imp: np.ndarray, scale: np.ndarray,
             duration: float) -> np.ndarray | None:
    """State after ``duration`` seconds of holding the initial commands (``None`` if that fails)."""
    bounds = np.array([-duration, 0.0])
    y_out = np.zeros((1, y0.size))
    expl = np.array([i for i in range(y0.size) if i not in set(imp.tolist()) and i >= L.Z], dtype=np.int64)
    status, _, y_last, _ = _rodas.integrate(p, tab, y0, np.array([0.0]), bounds, imp, expl, 1e-7,
                                           1e-9 * scale, scale, 1e-6, np.inf, 500_000, y_out)
    return np.asarray(y_last) if status == _rodas.SUCCESS else None


def _easy(act: Actuator, p: np.ndarray) -> np.ndarray:
    """Parameters of a well-conditioned neighbour of ``p``: underlapped edges, ample valve leakage.

    Overlapped edges (a dead band) and tiny leakage make the rest-state Jacobian singular
    or nearly so at a closed valve; in the neighbour every chamber pressure depends
    smoothly on every valve opening.
    """
    q = p.copy()
    xs = act.spool.max_stroke
    for i in range(4):
        q[L.K_LAP0 + i] = min(p[L.K_LAP0 + i], -0.02 * xs)
    q[L.K_ALEAK] = max(p[L.K_ALEAK], 1e-4 * max(act.spool.max_areas()))
    return q


def _between(p_easy: np.ndarray, p: np.ndarray, lam: float) -> np.ndarray:
    """Parameters a fraction ``lam`` of the way from ``p_easy`` to ``p`` (leakage on a log scale)."""
    q = p.copy()
    laps = slice(L.K_LAP0, L.K_LAP0 + 4)
    q[laps] = p_easy[laps] + lam * (p[laps] - p_easy[laps])
    a0, a1 = p_easy[L.K_ALEAK], p[L.K_ALEAK]
    q[L.K_ALEAK] = a0 * (a1 / a0) ** lam if a1 > 0.0 else (1.0 - lam) * a0
    return q


def _continued(act: Actuator, p: np.ndarray, tab: np.ndarray, start: np.ndarray, free: np.ndarray,
               row: np.ndarray, scale: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[int, np.ndarray, float]:
    """Continuation from the well-conditioned neighbour (:func:`_easy`) to the actual valves."""
    p_easy = _easy(act, p)
    status, y, worst, _ = _steady.solve_rest(p_easy, tab, start, free, row, scale, lo, hi, 1e-10)
    if status != _steady.CONVERGED:
        return status, y, worst
    zero = np.zeros(free.size)
    lam, dlam = 0.0, 0.1
    while lam < 1.0:
        target = min(1.0, lam + dlam)
        y_try = np.array(y)
        st, _, iters = _steady.newton(y_try, _between(p_easy, p, target), tab, free, row, scale, lo, hi, zero,
                                      0.0, 1e-10, 15)
        if st == _steady.CONVERGED:
            y, lam = y_try, target
            if iters <= 5:
                dlam = min(2.0 * dlam, 0.5)
        else:
            dlam *= 0.3
            if dlam < 1e-5:
                return st, y, np.inf
    status, y, worst, _ = _steady.solve_rest(p, tab, y, free, row, scale, lo, hi, TOLERANCE)
    return status, y, worst


def _bracketed(act: Actuator, p: np.ndarray, tab: np.ndarray, start: np.ndarray, free: np.ndarray,
               row: np.ndarray, scale: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> RestState | None:
    """Rest state by nested bracketing (:func:`hydroact.model.steady.bracket_rest`), polished by Newton."""
    pamb = act.fluid.ambient_pressure
    tries = []
    if act.controller.ki > 0.0:
        z_lim = act.controller.integral_limit
        y = start.copy()
        y[L.X] = tab[1, 0]
        tries.append((y, L.Z, -z_lim, z_lim))
    a = int(np.nonzero(free == L.X)[0][0])
    tries.append((start, L.X, lo[a], hi[a]))
    for guess, outer, a_lo, a_hi in tries:
        ok, y = _steady.bracket_rest(p, tab, guess, outer, a_lo, a_hi)
        if not ok:
            continue
        y = np.array(y)
        for acc, k, pres in ((act.accumulator_1, L.XA1, y[L.P1]), (act.accumulator_2, L.XA2, y[L.P2])):
            if acc is not None:
                y[k] = _static_accumulator(acc, pres, pamb)
        status, y_pol, worst, _ = _steady.solve_rest(p, tab, y, free, row, scale, lo, hi, TOLERANCE)
        if status == _steady.CONVERGED:
            return RestState(np.asarray(y_pol), float(worst), "bracketing")
        r = np.empty(free.size)
        worst = _steady.rest_residual(y, p, tab, free, row, np.empty(y.size), r)
        if worst <= BRACKET_TOLERANCE:
            return RestState(y, float(worst), "bracketing")
    return None


def rest_state(act: Actuator, p: np.ndarray, tab: np.ndarray, free: np.ndarray, scale: np.ndarray) -> RestState:
    """The rest state of ``act`` at the initial commands of ``tab``, or :class:`SteadyStateError`.

    Parameters
    ----------
    act : Actuator
        The actuator (for the physical limits and the diagnostics).
    p : ndarray
        Packed parameters, with no prescribed motion.
    tab : ndarray
        Command table; its first row values are the commands held at rest.
    free : ndarray
        Indices of the states to solve for (the implicit states).
    scale : ndarray
        Typical magnitude of every state.

    Returns
    -------
    RestState
    """
    x0 = act.piston.initial_position
    implicit = free
    free = blocks.rest_free(act, free)
    row, lo, hi = residual_scales(act, p, free, scale)
    last = "no start point converged"
    start = start_point(act, p, tab, x0, 0.5)
    if _steady.rest_residual(start, p, tab, free, row, np.empty(start.size), np.empty(free.size)) == np.inf:
        raise SteadyStateError("no steady state: the model's rates overflow (are not finite) at the start point; "
                               "check for extreme parameter values")
    status, y, worst, _ = _steady.solve_rest(p, tab, start, free, row, scale, lo, hi, TOLERANCE)
    if status == _steady.CONVERGED:
        _check(act, p, tab, y)
        return RestState(np.asarray(y), float(worst), "newton")
    # the nested brackets solve the core's balances; lines, a pump or a tank line add nodes they do not
    found = _bracketed(act, p, tab, start, free, row, scale, lo, hi) if not blocks.layout_of(act).indices(
        "implicit") else None
    if found is not None:
        _check(act, p, tab, found.y)
        return found
    for split in (0.5, 0.25, 0.75):
        start = start_point(act, p, tab, x0, split)
        status, y, worst, method = _steady.solve_rest(p, tab, start, free, row, scale, lo, hi, TOLERANCE)
        if status == _steady.CONVERGED:
            _check(act, p, tab, y)
            return RestState(np.asarray(y), float(worst), "newton" if method == 0 else "homotopy")
        status, y, worst = _continued(act, p, tab, start, free, row, scale, lo, hi)
        if status == _steady.CONVERGED:
            _check(act, p, tab, y)
            return RestState(np.asarray(y), float(worst), "continuation")
        last = f"largest scaled residual {worst:.3g}"
    # last resort: let the actuator settle under its commands, then polish to a root;
    # a settled state that is not a root (a drift, a limit cycle) is never returned
    y_set = _settled(p, tab, start_point(act, p, tab, x0, 0.5), implicit, scale, 2.0)
    if y_set is not None:
        status, y, worst, _ = _steady.solve_rest(p, tab, y_set, free, row, scale, lo, hi, TOLERANCE)
        if status == _steady.CONVERGED:
            _check(act, p, tab, y)
            return RestState(np.asarray(y), float(worst), "settle")
        dy = np.empty(y_set.size)
        r = np.empty(free.size)
        drift = _steady.rest_residual(y_set, p, tab, free, row, dy, r)
        last += f"; after 2 s of settling the state still moves (largest scaled residual {drift:.3g})"
    raise _no_rest_state(act, x0, last)


def given_state(act: Actuator) -> np.ndarray:
    """The state vector of ``act.initial`` in mode ``"given"``, defaults filled in.

    Unset fields (see :class:`~hydroact.components.InitialState`): the piston at
    ``piston.initial_position``, each chamber at its return pressure, each accumulator
    at rest where its spring balances the chamber pressure.

    Parameters
    ----------
    act : Actuator
        The actuator.

    Returns
    -------
    ndarray
        Full state vector (quadratures zero).
    """
    ini, s = act.initial, act.supply
    y = np.zeros(blocks.layout_of(act).n_states)
    y[L.X] = act.start_position
    y[L.V] = ini.velocity
    y[L.P1] = s.return_pressure_1 if ini.p1 is None else ini.p1
    y[L.P2] = s.return_pressure_2 if ini.p2 is None else ini.p2
    for i, acc, k, pres in ((1, act.accumulator_1, L.XA1, y[L.P1]), (2, act.accumulator_2, L.XA2, y[L.P2])):
        if acc is None:
            continue
        given = getattr(ini, f"accumulator_{i}_position")
        y[k] = _static_accumulator(acc, pres, act.fluid.ambient_pressure) if given is None else given
        y[k + 1] = getattr(ini, f"accumulator_{i}_velocity")
    if act.controller.kind == _laws.KIND_FIXED_AREA:
        y[L.U0:L.U0 + 4] = ini.spool_position
    else:
        y[L.U0:L.U0 + 4] = (ini.area_s1, ini.area_r1, ini.area_s2, ini.area_r2)
    y[L.Z] = ini.integral_error
    _hardware_start(act, y)
    return y
