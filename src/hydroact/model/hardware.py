"""Compiled equations of the optional hardware (docs/components.md).

Lines between the valves and the chambers, relief valves, a pump-fed supply with its
relief and gas accumulator, a tank line, valve play, dead band and flow saturation,
oil with entrained air, and the temperature of a thermal gas accumulator. Each part's
states and parameters are laid out by :mod:`hydroact.model.blocks`, which writes where
its block starts into a slot of the core parameter vector (``-1``: absent); a
configuration without any of them has ``p[K_EXT] = 0`` and takes none of these branches.
The entry points the core calls are never inlined into it: LLVM would speculate their
power functions and loads into every configuration's right-hand side (measured: a 140 ns
right-hand side took 260 ns with them inlined behind untaken branches).

The hydraulic nodes the valves connect: supply ``ps`` (a constant, or the pump's supply
node), the valve port ``pv`` of each side (the chamber, or the line's first node) and
the return ``pr`` (a constant, or the tank line's node).
"""

from __future__ import annotations

from numba import njit

from ..physics import (
    cavitation_factor,
    effective_bulk_modulus,
    gas_temperature_rate,
    orifice_flow,
    play_engagement,
    relief_opening_rate,
)
from .accumulator import accumulator_rate, back_pressure
from .control_laws import KIND_FIXED_AREA
from .layout import (
    A_GAS,
    A_IX,
    A_N,
    A_PRESENT,
    A_TAU,
    A_THETA,
    A_V0,
    K_ACC1,
    K_ACC2,
    K_ACCS,
    K_AIR_N,
    K_AIR_X,
    K_BETA,
    K_CD,
    K_CTRL_KIND,
    K_EXT,
    K_LINE1,
    K_LINE2,
    K_N_PRESS,
    K_PAMB,
    K_PCAVW,
    K_PLAM,
    K_PLAY_STATE,
    K_PLAY_W0,
    K_PR1,
    K_PR2,
    K_PRESS_STATES,
    K_PS1,
    K_PS2,
    K_PUMP,
    K_PVAP,
    K_QMAX,
    K_RELIEF1,
    K_RELIEF2,
    K_RELIEFS,
    K_RHO,
    K_TANK,
    LN_L,
    LN_N,
    LN_R,
    LN_STATE,
    LN_VOL,
    LN_WALL,
    N_OUTPUTS,
    P1,
    P2,
    PU_E_STATE,
    PU_FEED1,
    PU_FEED2,
    PU_FLOW,
    PU_LEAK,
    PU_RLINE,
    PU_STATE,
    PU_VP,
    PU_VS,
    R_AREA,
    R_E_STATE,
    R_HYS,
    R_PC,
    R_PF,
    R_STATE,
    R_TAU,
    TK_P,
    TK_R,
    TK_STATE,
    TK_V,
    U0,
)

_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(inline="never", **_JIT)
def _aerated_modulus(pres, p):
    return effective_bulk_modulus(pres, p[K_BETA], p[K_AIR_X], p[K_AIR_N], p[K_PAMB], p[K_PVAP])


@njit(inline="always", **_JIT)
def fluid_modulus(pres, p):
    """Bulk modulus of the fluid at ``pres``: the oil's, or with entrained air Merritt's mixture [Pa]."""
    if p[K_AIR_X] > 0.0:
        return _aerated_modulus(pres, p)
    return p[K_BETA]


@njit(inline="always", **_JIT)
def node_capacitance(vol, inv_wall, pres, p):
    """Capacitance of a fluid volume ``vol`` in walls of compliance ``inv_wall`` [1/Pa], cavitation included."""
    return vol * (1.0 / fluid_modulus(pres, p) + inv_wall) / cavitation_factor(pres, p[K_PVAP], p[K_PCAVW])


@njit(inline="always", **_JIT)
def node_columns(p):
    """State indices of the nodes the valves join, ``-1`` for a constant pressure:
    ``(supply 1, supply 2, return 1, return 2, port 1, port 2)``."""
    cs1 = cs2 = cr1 = cr2 = -1
    cv1 = P1
    cv2 = P2
    k = int(p[K_PUMP])
    if k >= 0:
        s = int(p[k + PU_STATE]) + 1
        if p[k + PU_FEED1] > 0.5:
            cs1 = s
        if p[k + PU_FEED2] > 0.5:
            cs2 = s
    k = int(p[K_TANK])
    if k >= 0:
        cr1 = cr2 = int(p[k + TK_STATE])
    k = int(p[K_LINE1])
    if k >= 0:
        cv1 = int(p[k + LN_STATE])
    k = int(p[K_LINE2])
    if k >= 0:
        cv2 = int(p[k + LN_STATE])
    return cs1, cs2, cr1, cr2, cv1, cv2


@njit(inline="never", **_JIT)
def node_pressures(y, p):
    """Pressures the valves see: ``(ps1, ps2, pr1, pr2, pv1, pv2)``, from the nodes of :func:`node_columns`."""
    cs1, cs2, cr1, cr2, cv1, cv2 = node_columns(p)
    return (y[cs1] if cs1 >= 0 else p[K_PS1], y[cs2] if cs2 >= 0 else p[K_PS2],
            y[cr1] if cr1 >= 0 else p[K_PR1], y[cr2] if cr2 >= 0 else p[K_PR2], y[cv1], y[cv2])


@njit(inline="never", **_JIT)
def play_openings(y, p, u0, u1, u2, u3):
    """The valve openings that set the areas: the play outputs where the valves have hysteresis."""
    k = int(p[K_PLAY_STATE])
    if k < 0:
        return u0, u1, u2, u3
    if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA:
        return y[k], u1, u2, u3
    return y[k], y[k + 1], y[k + 2], y[k + 3]


@njit(inline="always", **_JIT)
def _clip(q, qm):
    return min(max(q, -qm), qm)


@njit(inline="never", **_JIT)
def saturated(q_s1, q_r1, q_s2, q_r2, p):
    """Valve flows limited to the rated flow (flow saturation), if one is set."""
    qm = p[K_QMAX]
    if not qm < 1e300:
        return q_s1, q_r1, q_s2, q_r2
    return _clip(q_s1, qm), _clip(q_r1, qm), _clip(q_s2, qm), _clip(q_r2, qm)


@njit(inline="always", **_JIT)
def relief_flow(k, pres, drain, y, p):
    """Flow through relief valve block ``k`` from a node at ``pres`` to one at ``drain`` [m^3/s]."""
    s = y[int(p[k + R_STATE])]
    return orifice_flow(max(s, 0.0) * p[k + R_AREA], pres - drain, p[K_CD], p[K_RHO], p[K_PLAM])


@njit(inline="always", **_JIT)
def line_last_flow(k, y, p):
    """Index of the flow state of line block ``k``'s last segment (into the chamber)."""
    return int(p[k + LN_STATE]) + 2 * int(p[k + LN_N]) - 1


@njit(inline="never", **_JIT)
def port_inflows(q_s1, q_r1, q_s2, q_r2, pr1, pr2, y, p):
    """What each chamber's port delivers: the valves' net flow or the line's, less the relief flow."""
    qin1 = q_s1 - q_r1
    qin2 = q_s2 - q_r2
    k = int(p[K_LINE1])
    if k >= 0:
        qin1 = y[line_last_flow(k, y, p)]
    k = int(p[K_LINE2])
    if k >= 0:
        qin2 = y[line_last_flow(k, y, p)]
    k = int(p[K_RELIEF1])
    if k >= 0:
        qin1 -= relief_flow(k, y[P1], pr1, y, p)
    k = int(p[K_RELIEF2])
    if k >= 0:
        qin2 -= relief_flow(k, y[P2], pr2, y, p)
    return qin1, qin2


@njit(inline="never", **_JIT)
def chamber_extras(p1, p2, p):
    """Capacitance each chamber holds of its line (the last half segment), before cavitation [m^3/Pa]."""
    e1 = 0.0
    e2 = 0.0
    k = int(p[K_LINE1])
    if k >= 0:
        e1 = 0.5 * p[k + LN_VOL] * (1.0 / fluid_modulus(p1, p) + p[k + LN_WALL])
    k = int(p[K_LINE2])
    if k >= 0:
        e2 = 0.5 * p[k + LN_VOL] * (1.0 / fluid_modulus(p2, p) + p[k + LN_WALL])
    return e1, e2


@njit(inline="always", **_JIT)
def _thermal(k, y, p, dy):
    """Temperature rate of gas accumulator block ``k`` (thermal model only)."""
    it = int(p[k + A_THETA])
    if it >= 0 and p[k + A_PRESENT] > 0.5 and p[k + A_GAS] > 0.5:
        ix = int(p[k + A_IX])
        dy[it] = gas_temperature_rate(y[it], y[ix + 1], p[k + A_V0] - y[ix], p[k + A_N], p[k + A_TAU])


@njit(inline="always", **_JIT)
def _relief(k, pres, drain, y, p, dy):
    """Opening and energy rates of relief block ``k``; returns its flow."""
    i = int(p[k + R_STATE])
    dy[i] = relief_opening_rate(pres, y[i], p[k + R_PC], p[k + R_PF], p[k + R_HYS], p[k + R_TAU])
    q = relief_flow(k, pres, drain, y, p)
    dy[int(p[k + R_E_STATE])] = (pres - drain) * q
    return q


@njit(inline="always", **_JIT)
def _line(k, q_in, p_chamber, y, p, dy):
    """Node pressure and segment flow rates of line block ``k`` fed ``q_in`` by the valves."""
    s = int(p[k + LN_STATE])
    n = int(p[k + LN_N])
    r = p[k + LN_R]
    ind = p[k + LN_L]
    vol = p[k + LN_VOL]
    wall = p[k + LN_WALL]
    for j in range(n):
        pj = y[s + j]
        q_prev = q_in if j == 0 else y[s + n + j - 1]
        qj = y[s + n + j]
        vj = 0.5 * vol if j == 0 else vol
        dy[s + j] = (q_prev - qj) / node_capacitance(vj, wall, pj, p)
        p_next = p_chamber if j == n - 1 else y[s + j + 1]
        dy[s + n + j] = (pj - p_next - r * qj) / ind


@njit(inline="always", **_JIT)
def pump_delivery(k, y, p):
    """Pump block ``k``'s delivered flow: displacement flow less leakage [m^3/s]."""
    return p[k + PU_FLOW] - p[k + PU_LEAK] * (y[int(p[k + PU_STATE])] - p[K_PAMB])


@njit(inline="always", **_JIT)
def _pump(k, q_s1, q_s2, drain, y, p, dy):
    """Rates of the pump node, the supply node, the supply relief and accumulator; returns the relief flow."""
    ipp = int(p[k + PU_STATE])
    ips = ipp + 1
    pp = y[ipp]
    psup = y[ips]
    q_line = (pp - psup) / p[k + PU_RLINE]
    q_rel = 0.0
    kr = int(p[K_RELIEFS])
    if kr >= 0:
        q_rel = _relief(kr, pp, drain, y, p, dy)
    draw = 0.0
    if p[k + PU_FEED1] > 0.5:
        draw += q_s1
    if p[k + PU_FEED2] > 0.5:
        draw += q_s2
    q_acc = 0.0
    ka = int(p[K_ACCS])
    if ka >= 0:
        ix = int(p[ka + A_IX])
        q_acc = y[ix + 1]
        dy[ix] = q_acc
        dy[ix + 1] = accumulator_rate(ka, psup, y[ix], q_acc, y, p, True)
        _thermal(ka, y, p, dy)
    dy[ipp] = (pump_delivery(k, y, p) - q_rel - q_line) / node_capacitance(p[k + PU_VP], 0.0, pp, p)
    dy[ips] = (q_line - draw - q_acc) / node_capacitance(p[k + PU_VS], 0.0, psup, p)
    dy[int(p[k + PU_E_STATE])] = (pp - p[K_PAMB]) * p[k + PU_FLOW]
    return q_rel


@njit(inline="never", **_JIT)
def hardware_rates(y, p, dy, q_s1, q_r1, q_s2, q_r2, ps1, ps2, pr1, pr2):
    """Rates of every optional-hardware state into ``dy`` (after the core's, whose valve rates it reads)."""
    _thermal(K_ACC1, y, p, dy)
    _thermal(K_ACC2, y, p, dy)
    kp = int(p[K_PLAY_STATE])
    if kp >= 0:
        nch = 1 if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA else 4
        for i in range(nch):
            r = dy[U0 + i]
            dy[kp + i] = r * play_engagement(y[U0 + i] - y[kp + i], r, p[K_PLAY_W0 + i])
    drained = 0.0
    k = int(p[K_RELIEF1])
    if k >= 0:
        drained += _relief(k, y[P1], pr1, y, p, dy)
    k = int(p[K_RELIEF2])
    if k >= 0:
        drained += _relief(k, y[P2], pr2, y, p, dy)
    k = int(p[K_LINE1])
    if k >= 0:
        _line(k, q_s1 - q_r1, y[P1], y, p, dy)
    k = int(p[K_LINE2])
    if k >= 0:
        _line(k, q_s2 - q_r2, y[P2], y, p, dy)
    k = int(p[K_PUMP])
    if k >= 0:
        drained += _pump(k, q_s1, q_s2, pr1, y, p, dy)
    k = int(p[K_TANK])
    if k >= 0:
        i = int(p[k + TK_STATE])
        out = (y[i] - p[k + TK_P]) / p[k + TK_R]
        dy[i] = (q_r1 + q_r2 + drained - out) / node_capacitance(p[k + TK_V], 0.0, y[i], p)


@njit(inline="never", **_JIT)
def hardware_outputs(y, p, out, pr1, pr2):
    """The optional hardware's outputs after the core's, in the order :mod:`hydroact.model.blocks` names them."""
    j = N_OUTPUTS
    for k in (K_ACC1, K_ACC2):
        if p[k + A_PRESENT] > 0.5 and p[k + A_GAS] > 0.5:
            out[j] = back_pressure(k, y[int(p[k + A_IX])], y, p)
            j += 1
    k = int(p[K_RELIEF1])
    if k >= 0:
        out[j] = relief_flow(k, y[P1], pr1, y, p)
        j += 1
    k = int(p[K_RELIEF2])
    if k >= 0:
        out[j] = relief_flow(k, y[P2], pr2, y, p)
        j += 1
    for slot in (K_LINE1, K_LINE2):
        k = int(p[slot])
        if k >= 0:
            out[j] = y[line_last_flow(k, y, p)]
            j += 1
    for slot in (K_LINE1, K_LINE2):
        k = int(p[slot])
        if k >= 0:
            out[j] = y[int(p[k + LN_STATE])]
            j += 1
    k = int(p[K_PUMP])
    if k >= 0:
        out[j] = pump_delivery(k, y, p)
        j += 1
        kr = int(p[K_RELIEFS])
        if kr >= 0:
            out[j] = relief_flow(kr, y[int(p[k + PU_STATE])], pr1, y, p)
            j += 1
        ka = int(p[K_ACCS])
        if ka >= 0:
            out[j] = back_pressure(ka, y[int(p[ka + A_IX])], y, p)
            j += 1


@njit(**_JIT)
def rest_sync(y, p):
    """Set the states a rest fixes by the others: play outputs at their inputs (the play centred),
    relief openings on their rising characteristic, gas temperatures at the wall's."""
    if p[K_EXT] < 0.5:
        return
    kp = int(p[K_PLAY_STATE])
    if kp >= 0:
        nch = 1 if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA else 4
        for i in range(nch):
            y[kp + i] = y[U0 + i]
    for slot, node in ((K_RELIEF1, P1), (K_RELIEF2, P2), (K_RELIEFS, -1)):
        k = int(p[slot])
        if k < 0:
            continue
        pres = y[node] if node >= 0 else y[int(p[int(p[K_PUMP]) + PU_STATE])]
        y[int(p[k + R_STATE])] = min(max((pres - p[k + R_PC]) / (p[k + R_PF] - p[k + R_PC]), 0.0), 1.0)
    for k in (K_ACC1, K_ACC2):
        it = int(p[k + A_THETA])
        if it >= 0 and p[k + A_PRESENT] > 0.5:
            y[it] = 1.0
    k = int(p[K_ACCS])
    if k >= 0 and int(p[k + A_THETA]) >= 0:
        y[int(p[k + A_THETA])] = 1.0


@njit(inline="always", **_JIT)
def _node_flow_factor(pres, p):
    return p[K_BETA] / (fluid_modulus(pres, p) * cavitation_factor(pres, p[K_PVAP], p[K_PCAVW]))


@njit(**_JIT)
def rest_flow_factors(y, p, dy):
    """Turn the rates of the hardware's node pressures in ``dy`` into net inflows over their
    nominal capacitance ``V / beta``: multiplied by ``beta / (beta_e(p) f(p))``.

    The rest-state search scales its residual rows by the nominal capacitance; at the
    cavitation floor (or with entrained air at low pressure) the actual one is far larger, so a
    node there would show a vanishing rate whatever flow still enters it (a false rest: a tank
    line at 3 kPa with 0.29 L/s entering it). As the chambers' rows, the rows then measure flow.
    """
    n = int(p[K_N_PRESS])
    k0 = int(p[K_PRESS_STATES])
    for j in range(n):
        i = int(p[k0 + j])
        dy[i] *= _node_flow_factor(y[i], p)


@njit(**_JIT)
def rest_flow_rows(y, p, jac):
    """The rows of :func:`rest_flow_factors`' states in a Jacobian, scaled alike (the capacitance's
    own change, times a rate that vanishes at a root, is left out)."""
    n = int(p[K_N_PRESS])
    k0 = int(p[K_PRESS_STATES])
    for j in range(n):
        i = int(p[k0 + j])
        f = _node_flow_factor(y[i], p)
        for c in range(jac.shape[1]):
            jac[i, c] *= f
