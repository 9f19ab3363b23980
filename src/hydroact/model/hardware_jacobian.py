"""Analytic Jacobian terms of the optional hardware (:mod:`hydroact.model.hardware`).

Each function differentiates the equation of the same name in :mod:`hydroact.model.hardware`
term by term; :func:`hydroact.model.jacobian.actuator_jacobian` calls them for the rows of the
hardware's states and for the columns they add to the core's rows (a line's first node in
place of a chamber, the pump's supply node and the tank line's node in place of constant
pressures). Kinks (the relief's opening band, the play's engagement, clipped flows) take the
one-sided derivative of the branch in force. ``tests/test_jacobian_hardware.py`` compares
the result with finite differences of the right-hand side.
"""

from __future__ import annotations

import math

from numba import njit

from ..physics import air_volume_ratio, cavitation_factor, orifice_flow
from .accumulator import back_pressure
from .control_laws import KIND_FIXED_AREA
from .hardware import fluid_modulus, line_last_flow, node_capacitance
from .layout import (
    A_AREA,
    A_BSTOP,
    A_DAMP,
    A_GAS,
    A_IX,
    A_KSTOP,
    A_MASS,
    A_MAX,
    A_MIN,
    A_N,
    A_PRESENT,
    A_STIFF,
    A_TAU,
    A_THETA,
    A_V0,
    K_ACC1,
    K_ACC2,
    K_ACCS,
    K_AIR_N,
    K_AIR_X,
    K_CD,
    K_CTRL_KIND,
    K_EXT,
    K_LINE1,
    K_LINE2,
    K_PAMB,
    K_PCAVW,
    K_PLAM,
    K_PLAY_STATE,
    K_PLAY_W0,
    K_PUMP,
    K_PVAP,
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
    P1,
    P2,
    PU_E_STATE,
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
    TK_R,
    TK_STATE,
    TK_V,
    U0,
)

_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(inline="always", **_JIT)
def compliance_partials(pres, p):
    """``(g, dg/dp)`` of the fluid's compliance ``g = 1 / beta_e(p)`` (:func:`hydroact.model.hardware.fluid_modulus`)."""
    g = 1.0 / fluid_modulus(pres, p)
    x = p[K_AIR_X]
    if not x > 0.0 or pres <= p[K_PVAP]:
        return g, 0.0
    n = p[K_AIR_N]
    r = air_volume_ratio(pres, x, n, p[K_PAMB])
    # g = (1/beta + r/(n p)) / (1 + r) with dr/dp = -r/(n p)
    num = g * (1.0 + r)
    dnum = -r * (1.0 + 1.0 / n) / (n * pres * pres)
    dden = -r / (n * pres)
    return g, (dnum * (1.0 + r) - num * dden) / ((1.0 + r) * (1.0 + r))


@njit(inline="always", **_JIT)
def _cavitation_slope(pres, p):
    """``(f, df/dp)`` of the cavitation factor."""
    f = cavitation_factor(pres, p[K_PVAP], p[K_PCAVW])
    w = p[K_PCAVW]
    z = (pres - p[K_PVAP]) / w
    if z > 6.5 or z <= 0.0 or f <= 1e-9:
        return f, 0.0
    return f, 2.0 * z * math.exp(-z * z) / w


@njit(inline="always", **_JIT)
def capacitance_slope(vol, inv_wall, pres, p):
    """``(C, dC/dp)`` of :func:`hydroact.model.hardware.node_capacitance`."""
    g, dg = compliance_partials(pres, p)
    f, df = _cavitation_slope(pres, p)
    cb = vol * (g + inv_wall)
    return cb / f, vol * dg / f - cb * df / (f * f)


@njit(inline="always", **_JIT)
def chamber_extra_partials(p1, p2, p):
    """``(e1, de1/dp1, e2, de2/dp2)`` of :func:`hydroact.model.hardware.chamber_extras`."""
    e1 = de1 = e2 = de2 = 0.0
    k = int(p[K_LINE1])
    if k >= 0:
        g, dg = compliance_partials(p1, p)
        e1 = 0.5 * p[k + LN_VOL] * (g + p[k + LN_WALL])
        de1 = 0.5 * p[k + LN_VOL] * dg
    k = int(p[K_LINE2])
    if k >= 0:
        g, dg = compliance_partials(p2, p)
        e2 = 0.5 * p[k + LN_VOL] * (g + p[k + LN_WALL])
        de2 = 0.5 * p[k + LN_VOL] * dg
    return e1, de1, e2, de2


@njit(inline="always", **_JIT)
def port_capacitance(slot, y, p):
    """Capacitance of the first node of the line in ``slot`` (half a segment)."""
    k = int(p[slot])
    return node_capacitance(0.5 * p[k + LN_VOL], p[k + LN_WALL], y[int(p[k + LN_STATE])], p)


@njit(inline="always", **_JIT)
def node_capacitance_at(col, slot, off, y, p):
    """Capacitance of the node held in state ``col``, its volume at ``p[block + off]``."""
    k = int(p[slot])
    return node_capacitance(p[k + off], 0.0, y[col], p)


@njit(inline="always", **_JIT)
def accumulator_partials(k, ix, iv, ip, y, p, jac, gas_possible):
    """Rows ``ix`` (position / fluid volume) and ``iv`` of accumulator block ``k`` on the node in ``ip``."""
    m = p[k + A_MASS]
    xa = y[ix]
    va = y[iv]
    sx = sv = 0.0
    lo, hi, ks, bs = p[k + A_MIN], p[k + A_MAX], p[k + A_KSTOP], p[k + A_BSTOP]
    if xa > hi and ks * (xa - hi) + bs * va > 0.0 or xa < lo and ks * (lo - xa) - bs * va > 0.0:
        sx, sv = -ks, -bs
    area = p[k + A_AREA]
    dback = 0.0
    if gas_possible and p[k + A_GAS] > 0.5:
        pg = back_pressure(k, xa, y, p)
        vg = p[k + A_V0] - xa
        it = int(p[k + A_THETA])
        if it >= 0:
            dback = pg / vg
            jac[iv, it] = -area * pg / y[it] / m
        else:
            dback = p[k + A_N] * pg / vg
    jac[ix, iv] = 1.0
    jac[iv, ip] = area / m
    jac[iv, ix] = (-p[k + A_STIFF] - area * dback + sx) / m
    jac[iv, iv] = (-p[k + A_DAMP] + sv) / m


@njit(inline="always", **_JIT)
def _thermal_partials(k, y, p, jac):
    """Row of gas accumulator block ``k``'s temperature state."""
    it = int(p[k + A_THETA])
    if it < 0 or p[k + A_PRESENT] < 0.5 or p[k + A_GAS] < 0.5:
        return
    ix = int(p[k + A_IX])
    vg = p[k + A_V0] - y[ix]
    th = y[it]
    q = y[ix + 1]
    gm1 = p[k + A_N] - 1.0
    jac[it, it] = -1.0 / p[k + A_TAU] + gm1 * q / vg
    jac[it, ix + 1] = gm1 * th / vg
    jac[it, ix] = gm1 * th * q / (vg * vg)


@njit(inline="always", **_JIT)
def _relief_partials(k, pres, col, inv_c, drain, col_d, inv_cd, y, p, jac):
    """Rows of relief block ``k`` (opening, energy) and its flow's terms in the rows of its two nodes."""
    i = int(p[k + R_STATE])
    s = y[i]
    span = p[k + R_PF] - p[k + R_PC]
    zu = (pres - p[k + R_PC]) / span
    zd = (pres - p[k + R_PC] + p[k + R_HYS]) / span
    s_up = min(max(zu, 0.0), 1.0)
    s_dn = min(max(zd, 0.0), 1.0)
    tau = p[k + R_TAU]
    # on the rising or the falling line (or at either, one-sided): a first-order lag towards it
    if s_up >= s:
        jac[i, i] = -1.0 / tau
        if 0.0 < zu < 1.0:
            jac[i, col] += 1.0 / (span * tau)
    elif s_dn <= s:
        jac[i, i] = -1.0 / tau
        if 0.0 < zd < 1.0:
            jac[i, col] += 1.0 / (span * tau)
    area = p[k + R_AREA]
    dp = pres - drain
    kk = p[K_CD] * math.sqrt(2.0 / p[K_RHO])
    den = dp * dp + p[K_PLAM] * p[K_PLAM]
    r4 = 1.0 / math.sqrt(math.sqrt(den))
    a = max(s, 0.0) * area
    q = orifice_flow(a, dp, p[K_CD], p[K_RHO], p[K_PLAM])
    qs = kk * dp * r4 * area if s > 0.0 else 0.0
    qp = kk * a * r4 * (1.0 - 0.5 * dp * dp / den)
    # out of its node, into the drain's (when that is a state)
    jac[col, col] -= qp * inv_c
    jac[col, i] -= qs * inv_c
    if col_d >= 0:
        jac[col, col_d] += qp * inv_c
        jac[col_d, col] += qp * inv_cd
        jac[col_d, i] += qs * inv_cd
        jac[col_d, col_d] -= qp * inv_cd
    e = int(p[k + R_E_STATE])
    jac[e, col] += q + dp * qp
    jac[e, i] += dp * qs
    if col_d >= 0:
        jac[e, col_d] -= q + dp * qp


@njit(inline="always", **_JIT)
def _line_partials(k, col_ch, inv_c_ch, y, p, jac, dy):
    """Rows of line block ``k``'s nodes and segments, and its last flow's term in the chamber's row."""
    s = int(p[k + LN_STATE])
    n = int(p[k + LN_N])
    r = p[k + LN_R]
    ind = p[k + LN_L]
    vol = p[k + LN_VOL]
    wall = p[k + LN_WALL]
    for j in range(n):
        ip = s + j
        iq = s + n + j
        cj, dcj = capacitance_slope(0.5 * vol if j == 0 else vol, wall, y[ip], p)
        if j > 0:
            jac[ip, iq - 1] += 1.0 / cj
        jac[ip, iq] -= 1.0 / cj
        jac[ip, ip] -= dy[ip] * dcj / cj
        jac[iq, ip] = 1.0 / ind
        jac[iq, col_ch if j == n - 1 else ip + 1] = -1.0 / ind
        jac[iq, iq] = -r / ind
    jac[col_ch, line_last_flow(k, y, p)] += inv_c_ch


@njit(**_JIT)
def hardware_jacobian(y, p, jac, dy, c1, c2, pr1, pr2, cr1, q_s1, q_s2, cs1, cv1, cs2, cv2,
                      qp_s1, qu_s1, qp_s2, qu_s2, ucs1, ucs2):
    """The optional hardware's rows, and its columns in the core's rows, into ``jac``.

    Called by :func:`hydroact.model.jacobian.actuator_jacobian` after the core's rows (and
    with ``dy`` complete), which has already added every valve flow's terms to the rows of
    the nodes it joins.
    """
    _thermal_partials(K_ACC1, y, p, jac)
    _thermal_partials(K_ACC2, y, p, jac)
    _play_rows(y, p, jac, dy)
    it = -1
    inv_t = 0.0
    k = int(p[K_TANK])
    if k >= 0:
        it = int(p[k + TK_STATE])
        ct, dct = capacitance_slope(p[k + TK_V], 0.0, y[it], p)
        inv_t = 1.0 / ct
        jac[it, it] += -inv_t / p[k + TK_R] - dy[it] * dct / ct
    k = int(p[K_RELIEF1])
    if k >= 0:
        _relief_partials(k, y[P1], P1, 1.0 / c1, pr1, it, inv_t, y, p, jac)
    k = int(p[K_RELIEF2])
    if k >= 0:
        _relief_partials(k, y[P2], P2, 1.0 / c2, pr2, it, inv_t, y, p, jac)
    k = int(p[K_LINE1])
    if k >= 0:
        _line_partials(k, P1, 1.0 / c1, y, p, jac, dy)
    k = int(p[K_LINE2])
    if k >= 0:
        _line_partials(k, P2, 1.0 / c2, y, p, jac, dy)
    k = int(p[K_PUMP])
    if k >= 0:
        ipp = int(p[k + PU_STATE])
        ips = ipp + 1
        cp, dcp = capacitance_slope(p[k + PU_VP], 0.0, y[ipp], p)
        csup, dcs = capacitance_slope(p[k + PU_VS], 0.0, y[ips], p)
        g_line = 1.0 / p[k + PU_RLINE]
        jac[ipp, ipp] += (-p[k + PU_LEAK] - g_line) / cp - dy[ipp] * dcp / cp
        jac[ipp, ips] += g_line / cp
        jac[ips, ipp] += g_line / csup
        jac[ips, ips] += -g_line / csup - dy[ips] * dcs / csup
        jac[int(p[k + PU_E_STATE]), ipp] += p[k + PU_FLOW]
        kr = int(p[K_RELIEFS])
        if kr >= 0:
            _relief_partials(kr, y[ipp], ipp, 1.0 / cp, pr1, it, inv_t, y, p, jac)
        ka = int(p[K_ACCS])
        if ka >= 0:
            ix = int(p[ka + A_IX])
            jac[ips, ix + 1] -= 1.0 / csup
            accumulator_partials(ka, ix, ix + 1, ips, y, p, jac, True)
            _thermal_partials(ka, y, p, jac)


@njit(inline="always", **_JIT)
def _play_rows(y, p, jac, dy):
    """Rows of the valve play outputs, ``dh/dt = r e(u - h, r)``, ``r`` the servovalve's rate ``dy[U0 + i]``.

    ``dr/dy`` is the servovalve's own row ``U0 + i`` (complete when this runs; for a
    second-order valve the unit vector of ``UD0 + i``).
    """
    kp = int(p[K_PLAY_STATE])
    if kp < 0:
        return
    n = y.size
    nch = 1 if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA else 4
    for i in range(nch):
        h = kp + i
        w = p[K_PLAY_W0 + i]
        eps = 0.01 * w
        edge = 0.5 * w - eps
        g = y[U0 + i] - y[h]
        r = dy[U0 + i]
        e = 0.0
        de = 0.0
        if r > 0.0:
            z = (g - edge) / eps
            e = min(max(z, 0.0), 1.0)
            de = 1.0 / eps if 0.0 < z < 1.0 else 0.0
        elif r < 0.0:
            z = (-g - edge) / eps
            e = min(max(z, 0.0), 1.0)
            de = -1.0 / eps if 0.0 < z < 1.0 else 0.0
        if e != 0.0:
            for j in range(n):
                jac[h, j] += e * jac[U0 + i, j]
        jac[h, U0 + i] += r * de
        jac[h, h] -= r * de


@njit(**_JIT)
def rest_chain(y, p, jac):
    """Fold the states a rest fixes by the others (:func:`hydroact.model.hardware.rest_sync`) into
    the columns of what fixes them, so that the rest-state search's Jacobian sees them move:
    a play output with its servovalve output, a relief opening with its node's pressure."""
    if p[K_EXT] < 0.5:
        return
    n = y.size
    kp = int(p[K_PLAY_STATE])
    if kp >= 0:
        nch = 1 if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA else 4
        for i in range(nch):
            for r in range(n):
                jac[r, U0 + i] += jac[r, kp + i]
    for slot, node in ((K_RELIEF1, P1), (K_RELIEF2, P2), (K_RELIEFS, -1)):
        k = int(p[slot])
        if k < 0:
            continue
        col = node if node >= 0 else int(p[int(p[K_PUMP]) + PU_STATE])
        span = p[k + R_PF] - p[k + R_PC]
        z = (y[col] - p[k + R_PC]) / span
        if 0.0 < z < 1.0:
            i = int(p[k + R_STATE])
            for r in range(n):
                jac[r, col] += jac[r, i] / span
