"""Analytic Jacobian ``d(dy/dt)/dy`` of the actuator model (:mod:`hydroact.model.rhs`).

Derived term by term from the equations in :mod:`hydroact.model.rhs`; the
independent-area law's gain modulation (clipped square roots of pressure-drop
ratios) is the one piece differentiated numerically, by finite differences of
that small function alone. Kinks (valve edges, saturation, end-stop contact) take
the one-sided derivative of the branch in force. ``tests`` compare the result with
finite differences of the right-hand side.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import cavitation_factor, dead_band, orifice_flow
from .control_laws import KIND_FIXED_AREA, independent_areas
from .hardware import (
    fluid_modulus,
    hardware_rates,
    node_columns,
    node_pressures,
    play_openings,
    port_inflows,
    saturated,
)
from .hardware_jacobian import (
    accumulator_partials,
    chamber_extra_partials,
    compliance_partials,
    hardware_jacobian,
    node_capacitance_at,
    port_capacitance,
)
from .layout import (
    A_PRESENT,
    E_SUPPLY,
    E_THR0,
    K_A1,
    K_A2,
    K_ACC1,
    K_ACC2,
    K_ALEAK,
    K_AMAX0,
    K_BETA,
    K_BL,
    K_BSTOP,
    K_BVISC,
    K_CD,
    K_CF1,
    K_CF2,
    K_CLEAK,
    K_CMD_MODE,
    K_CTRL,
    K_CTRL_KIND,
    K_DEAD_BAND,
    K_DIST_T,
    K_DIST_T0,
    K_DIST_V,
    K_EXT,
    K_FC,
    K_FS,
    K_KL,
    K_KSTOP,
    K_LINE1,
    K_LINE2,
    K_ML,
    K_MP,
    K_PAMB,
    K_PCAVW,
    K_PLAM,
    K_PLAY_STATE,
    K_PR1,
    K_PR2,
    K_PRESCRIBED,
    K_PS1,
    K_PS2,
    K_PUMP,
    K_PVAP,
    K_QMAX,
    K_RHO,
    K_STROKE,
    K_SVORDER,
    K_SVTAU,
    K_SVWN,
    K_SVZETA,
    K_TANK,
    K_V01,
    K_V02,
    K_VFRIC,
    K_VS,
    K_W1,
    K_W2,
    K_XSMAX,
    N_OUTPUTS_MAX,
    O_U,
    P1,
    P2,
    PU_VS,
    TK_V,
    U0,
    UD0,
    VA1,
    VA2,
    VOL_IN1,
    VOL_IN2,
    VOL_LEAK,
    XA1,
    XA2,
    V,
    X,
    Z,
)
from .rhs import accumulator_states, areas_of, commands, evaluate, mechanics, net_inflows, write_rates

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(inline="always", **_JIT)
def _orifice_partials(area, dp, cd, rho, plam):
    """(q, dq/da, dq/d(dp)) of the regularised orifice law (q exactly as in the RHS)."""
    k = cd * math.sqrt(2.0 / rho)
    s = dp * dp + plam * plam
    r4 = 1.0 / math.sqrt(math.sqrt(s))
    q = orifice_flow(area, dp, cd, rho, plam)
    return q, k * dp * r4, k * area * r4 * (1.0 - 0.5 * dp * dp / s)


@njit(inline="always", **_JIT)
def _cavitation_partials(pres, pv, w):
    """(f, df/dp) of :func:`hydroact.physics.cavitation_factor`."""
    f = cavitation_factor(pres, pv, w)
    z = (pres - pv) / w
    if z > 6.5 or z <= 0.0 or f <= 1e-9:
        return f, 0.0
    return f, 2.0 * z * math.exp(-z * z) / w


@njit(inline="always", **_JIT)
def _stop_partials(x, v, lo, hi, k, b):
    """(dF/dx, dF/dv) of :func:`hydroact.physics.end_stop_force`."""
    if x > hi:
        if k * (x - hi) + b * v > 0.0:
            return -k, -b
        return 0.0, 0.0
    if x < lo:
        if k * (lo - x) - b * v > 0.0:
            return -k, -b
    return 0.0, 0.0


@njit(inline="always", **_JIT)
def _friction_slope(v, visc, fc, fs, vst, vsc):
    th = math.tanh(v / vsc)
    dry = fc
    ddry = 0.0
    if fs > fc:
        r = v / vst
        e = math.exp(-r * r)
        dry = fc + (fs - fc) * e
        ddry = (fs - fc) * e * (-2.0 * r / vst)
    return visc + ddry * th + dry * (1.0 - th * th) / vsc


@njit(inline="always", **_JIT)
def _mechanics_partials(x, v, p):
    """Partials of the acceleration and of the load force ``f_load`` with respect to (x, v, p1, p2).

    ``f_load = f_hyd - f_fric + f_stop - m_p acc``; under a prescribed motion the
    acceleration is an input, so it depends on no state.
    """
    half = 0.5 * p[K_STROKE]
    a1 = p[K_A1]
    a2 = p[K_A2]
    mtot = p[K_MP] + p[K_ML]
    dfr_dv = _friction_slope(v, p[K_BVISC], p[K_FC], p[K_FS], p[K_VS], p[K_VFRIC])
    dst_dx, dst_dv = _stop_partials(x, v, -half, half, p[K_KSTOP], p[K_BSTOP])
    if p[K_PRESCRIBED] > 0.5:
        dacc_dx = dacc_dv = dacc_dp1 = dacc_dp2 = 0.0
    else:
        dacc_dx = (dst_dx - p[K_KL]) / mtot
        dacc_dv = (-dfr_dv + dst_dv - p[K_BL]) / mtot
        dacc_dp1 = a1 / mtot
        dacc_dp2 = -a2 / mtot
    dfl_dx = dst_dx - p[K_MP] * dacc_dx
    dfl_dv = -dfr_dv + dst_dv - p[K_MP] * dacc_dv
    dfl_dp1 = a1 - p[K_MP] * dacc_dp1
    dfl_dp2 = -a2 - p[K_MP] * dacc_dp2
    return dacc_dx, dacc_dv, dacc_dp1, dacc_dp2, dfl_dx, dfl_dv, dfl_dp1, dfl_dp2


@njit(inline="always", **_JIT)
def _flow(jac, row, inv_c, sign, col_up, col_down, col_u, qp, qu):
    """Add ``sign * d q / d y`` over ``C`` to ``jac[row]`` for a flow ``q(a(u), p_up - p_down)``
    (``row`` or a column ``-1``: not a state, nothing added)."""
    if row < 0:
        return
    f = sign * inv_c
    if col_up >= 0:
        jac[row, col_up] += f * qp
    if col_down >= 0:
        jac[row, col_down] -= f * qp
    if col_u >= 0:
        jac[row, col_u] += f * qu


@njit(inline="always", **_JIT)
def _saturation(q, qa, qp, p):
    """Flow partials after the flow saturation: none while the flow is clipped."""
    if p[K_EXT] > 0.5 and abs(q) > p[K_QMAX]:
        return 0.0, 0.0
    return qa, qp


@njit(inline="always", **_JIT)
def actuator_jacobian(t, y, p, tab, t_seg, jac, work, dy):
    """Fill ``jac[i, j] = d(dy_i/dt)/dy_j`` for all states, and ``dy`` with the derivative itself.

    ``dy`` is exactly what :func:`hydroact.model.rhs.rhs` gives at the same point
    (the same intermediate quantities feed :func:`hydroact.model.rhs.write_rates`),
    at a fraction of the cost of a separate evaluation. ``work`` is scratch of >= 25 floats.
    The optional hardware's rows and the columns of its states come from
    :func:`hydroact.model.hardware_jacobian.hardware_jacobian`. Two compiled specialisations of
    one body, as :func:`hydroact.model.rhs.evaluate` (and, like it, inlined where it is called):
    without and with the optional hardware.
    """
    if p[K_EXT] > 0.5:
        return _jacobian_hardware(t, y, p, tab, t_seg, jac, work, dy)
    return _jacobian_core(t, y, p, tab, t_seg, jac, work, dy)


@njit(**_JIT)
def _jacobian_core(t, y, p, tab, t_seg, jac, work, dy):
    return _jacobian(t, y, p, tab, t_seg, jac, work, dy, False)


@njit(**_JIT)
def _jacobian_hardware(t, y, p, tab, t_seg, jac, work, dy):
    return _jacobian(t, y, p, tab, t_seg, jac, work, dy, True)


@njit(inline="always", **_JIT)
def _jacobian(t, y, p, tab, t_seg, jac, work, dy, ext):
    """The body of :func:`actuator_jacobian`; ``ext`` is a constant in each specialisation."""
    n = y.size
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.0
    x = y[X]
    v = y[V]
    p1 = y[P1]
    p2 = y[P2]
    pamb = p[K_PAMB]
    a1 = p[K_A1]
    a2 = p[K_A2]
    half = 0.5 * p[K_STROKE]
    cd = p[K_CD]
    rho = p[K_RHO]
    plam = p[K_PLAM]
    has1 = p[K_ACC1 + A_PRESENT] > 0.5
    has2 = p[K_ACC2 + A_PRESENT] > 0.5
    xa1, va1, xa2, va2, aa1, aa2 = accumulator_states(y, p)
    kind = int(p[K_CTRL_KIND])
    fixed = kind == KIND_FIXED_AREA
    leak = p[K_ALEAK]

    # where the valves connect: supply, port and return of each side (state index or -1), and
    # the columns of the valve openings (the play outputs where the valves have hysteresis)
    ps1, ps2, pr1, pr2, pv1, pv2 = p[K_PS1], p[K_PS2], p[K_PR1], p[K_PR2], p1, p2
    cs1, cs2, cr1, cr2, cv1, cv2 = -1, -1, -1, -1, P1, P2
    u0, u1, u2, u3 = y[U0], y[U0 + 1], y[U0 + 2], y[U0 + 3]
    uc = U0
    if ext:
        ps1, ps2, pr1, pr2, pv1, pv2 = node_pressures(y, p)
        cs1, cs2, cr1, cr2, cv1, cv2 = node_columns(p)
        u0, u1, u2, u3 = play_openings(y, p, u0, u1, u2, u3)
        if int(p[K_PLAY_STATE]) >= 0:
            uc = int(p[K_PLAY_STATE])

    # areas (as in the RHS) and their slopes with respect to the valve openings
    a_s1, a_r1, a_s2, a_r2 = areas_of(y, p, ext)
    da = work[:4]  # d area_i / d opening_(channel of i)
    if fixed:
        xm = p[K_XSMAX]
        inside = -xm < u0 < xm
        da[0] = p[K_W1] if (inside and a_s1 > leak) else 0.0
        da[1] = -p[K_W1] if (inside and a_r1 > leak) else 0.0
        da[2] = -p[K_W2] if (inside and a_s2 > leak) else 0.0
        da[3] = p[K_W2] if (inside and a_r2 > leak) else 0.0
    else:
        ui = (u0, u1, u2, u3)
        for i in range(4):
            da[i] = 1.0 if 0.0 < ui[i] < p[K_AMAX0 + i] else 0.0

    dp_s1 = ps1 - pv1
    dp_r1 = pv1 - pr1
    dp_s2 = ps2 - pv2
    dp_r2 = pv2 - pr2
    q_s1, qa_s1, qp_s1 = _orifice_partials(a_s1, dp_s1, cd, rho, plam)
    q_r1, qa_r1, qp_r1 = _orifice_partials(a_r1, dp_r1, cd, rho, plam)
    q_s2, qa_s2, qp_s2 = _orifice_partials(a_s2, dp_s2, cd, rho, plam)
    q_r2, qa_r2, qp_r2 = _orifice_partials(a_r2, dp_r2, cd, rho, plam)
    qin1 = q_s1 - q_r1
    qin2 = q_s2 - q_r2
    if ext:
        qa_s1, qp_s1 = _saturation(q_s1, qa_s1, qp_s1, p)
        qa_r1, qp_r1 = _saturation(q_r1, qa_r1, qp_r1, p)
        qa_s2, qp_s2 = _saturation(q_s2, qa_s2, qp_s2, p)
        qa_r2, qp_r2 = _saturation(q_r2, qa_r2, qp_r2, p)
        q_s1, q_r1, q_s2, q_r2 = saturated(q_s1, q_r1, q_s2, q_r2, p)
        qin1, qin2 = port_inflows(q_s1, q_r1, q_s2, q_r2, pr1, pr2, y, p)
    cl = p[K_CLEAK]
    ch = (0, 0, 0, 0) if fixed else (0, 1, 2, 3)  # channel driving each valve
    qu_s1 = qa_s1 * da[0]
    qu_r1 = qa_r1 * da[1]
    qu_s2 = qa_s2 * da[2]
    qu_r2 = qa_r2 * da[3]

    # mechanics
    dacc_dx, dacc_dv, dacc_dp1, dacc_dp2, dfl_dx, dfl_dv, dfl_dp1, dfl_dp2 = _mechanics_partials(x, v, p)
    jac[X, V] = 1.0
    jac[V, X] = dacc_dx
    jac[V, V] = dacc_dv
    jac[V, P1] = dacc_dp1
    jac[V, P2] = dacc_dp2

    # chambers: C dp/dt = n with C = (V g(p) + extras) / f(p), g = 1/beta_e
    f1, df1 = _cavitation_partials(p1, p[K_PVAP], p[K_PCAVW])
    f2, df2 = _cavitation_partials(p2, p[K_PVAP], p[K_PCAVW])
    g1, dg1 = compliance_partials(p1, p) if ext else (1.0 / p[K_BETA], 0.0)
    g2, dg2 = compliance_partials(p2, p) if ext else (1.0 / p[K_BETA], 0.0)
    phys1 = not p[K_CF1] > 0.0
    phys2 = not p[K_CF2] > 0.0
    vol1 = p[K_V01] + a1 * (half + x) + aa1 * xa1
    vol2 = p[K_V02] + a2 * (half - x) + aa2 * xa2
    b1 = fluid_modulus(p1, p) if ext else p[K_BETA]  # as the RHS writes it, to the last bit
    b2 = fluid_modulus(p2, p) if ext else p[K_BETA]
    cb1 = vol1 / b1 if phys1 else p[K_CF1]
    cb2 = vol2 / b2 if phys2 else p[K_CF2]
    dcb1 = vol1 * dg1 if phys1 else 0.0
    dcb2 = vol2 * dg2 if phys2 else 0.0
    if ext:
        e1, de1, e2, de2 = chamber_extra_partials(p1, p2, p)
        cb1 += e1
        cb2 += e2
        dcb1 += de1
        dcb2 += de2
    c1 = cb1 / f1
    c2 = cb2 / f2
    q_leak = cl * (p1 - p2)
    n1, n2 = net_inflows(qin1, qin2, q_leak, v, va1, va2, aa1, aa2, p)
    r1 = n1 / (c1 * c1)  # d(n/c)/dc = -n/c^2
    r2 = n2 / (c2 * c2)
    dc1_dp1 = dcb1 / f1 - cb1 * df1 / (f1 * f1)
    dc2_dp2 = dcb2 / f2 - cb2 * df2 / (f2 * f2)
    # chamber 1
    jac[P1, P1] = -cl / c1 - r1 * dc1_dp1
    jac[P1, P2] = cl / c1
    jac[P1, V] = -a1 / c1
    jac[P1, VA1] = -aa1 / c1
    if phys1:
        jac[P1, X] = -r1 * a1 * g1 / f1
        jac[P1, XA1] = -r1 * aa1 * g1 / f1
    # chamber 2
    jac[P2, P2] = -cl / c2 - r2 * dc2_dp2
    jac[P2, P1] = cl / c2
    jac[P2, V] = a2 / c2
    jac[P2, VA2] = -aa2 / c2
    if phys2:
        jac[P2, X] = r2 * a2 * g2 / f2
        jac[P2, XA2] = -r2 * aa2 * g2 / f2
    # the valve flows into and out of the nodes they join (the chamber, or the line's first node)
    rv1, iv1, rv2, iv2 = P1, 1.0 / c1, P2, 1.0 / c2
    is1 = is2 = ir1 = ir2 = 0.0
    if ext:
        if cv1 != P1:
            rv1, iv1 = cv1, 1.0 / port_capacitance(K_LINE1, y, p)
        if cv2 != P2:
            rv2, iv2 = cv2, 1.0 / port_capacitance(K_LINE2, y, p)
        is1 = 1.0 / node_capacitance_at(cs1, K_PUMP, PU_VS, y, p) if cs1 >= 0 else 0.0
        is2 = 1.0 / node_capacitance_at(cs2, K_PUMP, PU_VS, y, p) if cs2 >= 0 else 0.0
        ir1 = 1.0 / node_capacitance_at(cr1, K_TANK, TK_V, y, p) if cr1 >= 0 else 0.0
        ir2 = 1.0 / node_capacitance_at(cr2, K_TANK, TK_V, y, p) if cr2 >= 0 else 0.0
    ucs1, ucr1, ucs2, ucr2 = uc + ch[0], uc + ch[1], uc + ch[2], uc + ch[3]
    _flow(jac, rv1, iv1, 1.0, cs1, cv1, ucs1, qp_s1, qu_s1)
    _flow(jac, cs1, is1, -1.0, cs1, cv1, ucs1, qp_s1, qu_s1)
    _flow(jac, rv1, iv1, -1.0, cv1, cr1, ucr1, qp_r1, qu_r1)
    _flow(jac, cr1, ir1, 1.0, cv1, cr1, ucr1, qp_r1, qu_r1)
    _flow(jac, rv2, iv2, 1.0, cs2, cv2, ucs2, qp_s2, qu_s2)
    _flow(jac, cs2, is2, -1.0, cs2, cv2, ucs2, qp_s2, qu_s2)
    _flow(jac, rv2, iv2, -1.0, cv2, cr2, ucr2, qp_r2, qu_r2)
    _flow(jac, cr2, ir2, 1.0, cv2, cr2, ucr2, qp_r2, qu_r2)

    # accumulators (a gas one: its back pressure falls with the fluid volume it holds)
    for has, k, ix, iv, ip in ((has1, K_ACC1, XA1, VA1, P1), (has2, K_ACC2, XA2, VA2, P2)):
        if has:
            accumulator_partials(k, ix, iv, ip, y, p, jac, ext)

    # controller: u_raw = kp e + ki z - kd v + kf (f_d - f_load) - kpp f_hyd / a1
    kp, ki, kd, kf, kpp = p[K_CTRL], p[K_CTRL + 1], p[K_CTRL + 2], p[K_CTRL + 3], p[K_CTRL + 4]
    ilim = p[K_CTRL + 5]
    x_d, f_d = commands(t, t_seg, p, tab)
    e = x_d - x
    f_hyd, _, _, acc, f_load = mechanics(t, x, v, p1, p2, p)
    u_raw = kp * e + ki * y[Z] - kd * v + kf * (f_d - f_load) - kpp * f_hyd / a1
    zz = y[Z]
    held = ((u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0)
            or (zz >= ilim and e > 0.0) or (zz <= -ilim and e < 0.0))  # as in control_laws.feedback
    du = work[8:13]  # du/d(x, v, p1, p2, z)
    du[0] = -kp - kf * dfl_dx
    du[1] = -kd - kf * dfl_dv
    du[2] = -kf * dfl_dp1 - kpp
    du[3] = -kf * dfl_dp2 + kpp * a2 / a1
    du[4] = ki
    if u_raw >= 1.0 or u_raw <= -1.0:
        for i in range(5):
            du[i] = 0.0
    if not held:
        jac[Z, X] = -1.0
    u = min(max(u_raw, -1.0), 1.0)
    db = p[K_DEAD_BAND]
    ud = u
    s_db = 1.0
    if ext and db > 0.0:  # the valve's dead band between u and the channel commands
        ud = dead_band(u, db)
        s_db = 1.0 / (1.0 - 0.5 * db) if abs(u) > 0.5 * db else 0.0
    cols = (X, V, P1, P2, Z)
    order2 = p[K_SVORDER] > 1.5
    if fixed:
        xm = p[K_XSMAX]
        for jj in range(5):
            dcmd = xm * s_db * du[jj]
            if order2:
                wn = p[K_SVWN]
                jac[UD0, cols[jj]] += wn * wn * dcmd
            else:
                jac[U0, cols[jj]] += dcmd / p[K_SVTAU]
        nch = 1
    else:
        # d(area commands)/d(u, pv1, pv2) by finite differences of the law alone (it meters on the
        # valves' port pressures: the chambers', or a line's first nodes)
        base = independent_areas(ud, pv1, pv2, p)
        dcmd = work[13:25]  # [channel, (u, pv1, pv2)]
        hu = 1e-7
        hp = 1.0e-7 * max(abs(pv1), abs(pv2), 1e5)
        if ud + hu > 1.0:
            hu = -hu
        pu = independent_areas(ud + hu, pv1, pv2, p)
        pp1 = independent_areas(ud, pv1 + hp, pv2, p)
        pp2 = independent_areas(ud, pv1, pv2 + hp, p)
        for i in range(4):
            dcmd[3 * i] = (pu[i] - base[i]) / hu * s_db
            dcmd[3 * i + 1] = (pp1[i] - base[i]) / hp
            dcmd[3 * i + 2] = (pp2[i] - base[i]) / hp
        f = p[K_SVWN] * p[K_SVWN] if order2 else 1.0 / p[K_SVTAU]
        for i in range(4):
            row = UD0 + i if order2 else U0 + i
            for jj in range(5):
                jac[row, cols[jj]] += f * dcmd[3 * i] * du[jj]
            jac[row, cv1] += f * dcmd[3 * i + 1]
            jac[row, cv2] += f * dcmd[3 * i + 2]
        nch = 4
    for i in range(nch):
        if order2:
            wn = p[K_SVWN]
            jac[U0 + i, UD0 + i] = 1.0
            jac[UD0 + i, U0 + i] += -wn * wn
            jac[UD0 + i, UD0 + i] = -2.0 * p[K_SVZETA] * wn
        else:
            jac[U0 + i, U0 + i] += -1.0 / p[K_SVTAU]

    # quadratures: volumes, throttling energies (dp q), energy drawn from the supplies ((ps - pa) q_s)
    ups = (cs1, cv1, cs2, cv2)
    downs = (cv1, cr1, cv2, cr2)
    qps = (qp_s1, qp_r1, qp_s2, qp_r2)
    qus = (qu_s1, qu_r1, qu_s2, qu_r2)
    ucols = (ucs1, ucr1, ucs2, ucr2)
    qs = (q_s1, q_r1, q_s2, q_r2)
    dps = (dp_s1, dp_r1, dp_s2, dp_r2)
    sign_in = (1.0, -1.0, 1.0, -1.0)
    vol_row = (VOL_IN1, VOL_IN1, VOL_IN2, VOL_IN2)
    for i in range(4):
        _flow(jac, vol_row[i], 1.0, sign_in[i], ups[i], downs[i], ucols[i], qps[i], qus[i])
        # d(dp q) = q d(dp) + dp dq
        _flow(jac, E_THR0 + i, 1.0, dps[i], ups[i], downs[i], ucols[i], qps[i], qus[i])
        if ups[i] >= 0:
            jac[E_THR0 + i, ups[i]] += qs[i]
        if downs[i] >= 0:
            jac[E_THR0 + i, downs[i]] -= qs[i]
    jac[VOL_LEAK, P1] = cl
    jac[VOL_LEAK, P2] = -cl
    _flow(jac, E_SUPPLY, 1.0, ps1 - pamb, cs1, cv1, ucs1, qp_s1, qu_s1)
    _flow(jac, E_SUPPLY, 1.0, ps2 - pamb, cs2, cv2, ucs2, qp_s2, qu_s2)
    if cs1 >= 0:
        jac[E_SUPPLY, cs1] += q_s1
    if cs2 >= 0:
        jac[E_SUPPLY, cs2] += q_s2

    write_rates(t, y, p, tab, t_seg, acc, n1, n2, c1, c2, f_hyd, f_load,
                q_s1, q_r1, q_s2, q_r2, q_leak, dp_s1, dp_r1, dp_s2, dp_r2, ps1, ps2, pv1, pv2, dy, ext)
    if ext:
        hardware_rates(y, p, dy, q_s1, q_r1, q_s2, q_r2, ps1, ps2, pr1, pr2)
        hardware_jacobian(y, p, jac, dy, c1, c2, pr1, pr2, cr1, q_s1, q_s2, cs1, cv1, cs2, cv2,
                          qp_s1, qu_s1, qp_s2, qu_s2, ucs1, ucs2)
    return True


@njit(**_JIT)
def actuator_time_derivative(t, y, p, tab, t_seg, ft):
    """Explicit time derivative ``d(dy/dt)/dt`` into ``ft``; False where it is not analytic here.

    With piecewise-constant commands the only explicit time dependence is the
    prescribed acceleration of the disturbance pulse. Linear command interpolation,
    or force feedback seeing the imposed acceleration, are left to finite differences.
    """
    if p[K_CMD_MODE] > 0.5 and tab.shape[1] > 1:
        return False
    prescribed = p[K_PRESCRIBED] > 0.5
    if prescribed and p[K_CTRL + 3] != 0.0:
        return False
    for i in range(ft.size):
        ft[i] = 0.0
    if prescribed:
        t0 = p[K_DIST_T0]
        dur = p[K_DIST_T]
        if t0 < t < t0 + dur:
            w = 2.0 * math.pi / dur
            ft[V] = p[K_DIST_V] * (math.pi / dur) * w * math.cos(w * (t - t0))
    return True


@njit(**_JIT)
def linear_partials(t, y, p, tab, t_seg, jac, work, dy, bu, kfb, dfl):
    """The Jacobian (as :func:`actuator_jacobian`) and the partials a linear model needs beside it.

    Fills ``jac`` and ``dy`` exactly as :func:`actuator_jacobian`, and

    - ``bu[i] = d(dy_i/dt)/du``: how the normalised valve command ``u`` (after the
      feedback law, before the dead band and the servovalve dynamics) drives each state rate;
    - ``kfb[j] = du/dy_j``: the gradient of the feedback law (zero while ``u`` is
      saturated), so that ``jac = J_plant + outer(bu, kfb)``;
    - ``dfl[j] = d f_load/dy_j``: the load force's state partials.

    Returns ``d f_load / d F_ext``. ``work[:4]`` is left holding ``d area_i / d U_ch(i)``
    (the slope of each valve's open area in its channel state). Both are read from
    what :func:`actuator_jacobian` computed on the way (``work[8:13]``: du/d(x, v, p1,
    p2, z); ``work[13:25]``: the independent-area law's slopes).
    """
    actuator_jacobian(t, y, p, tab, t_seg, jac, work, dy)
    n = y.size
    for i in range(n):
        bu[i] = 0.0
        kfb[i] = 0.0
        dfl[i] = 0.0
    kfb[X] = work[8]
    kfb[V] = work[9]
    kfb[P1] = work[10]
    kfb[P2] = work[11]
    kfb[Z] = work[12]
    fixed = int(p[K_CTRL_KIND]) == KIND_FIXED_AREA
    nch = 1 if fixed else 4
    order2 = p[K_SVORDER] > 1.5
    wn = p[K_SVWN]
    # the spool's slope through the dead band (the independent-area slopes in work[13:] hold it already)
    s_db = 1.0
    if fixed and p[K_DEAD_BAND] > 0.0:
        out = np.empty(N_OUTPUTS_MAX)
        evaluate(t, y, p, tab, t_seg, np.empty(n), out, True)
        s_db = 1.0 / (1.0 - 0.5 * p[K_DEAD_BAND]) if abs(out[O_U]) > 0.5 * p[K_DEAD_BAND] else 0.0
    for i in range(nch):
        dc = p[K_XSMAX] * s_db if fixed else work[13 + 3 * i]
        if order2:
            bu[UD0 + i] = wn * wn * dc
        else:
            bu[U0 + i] = dc / p[K_SVTAU]
    _, _, _, _, dfl_dx, dfl_dv, dfl_dp1, dfl_dp2 = _mechanics_partials(y[X], y[V], p)
    dfl[X] = dfl_dx
    dfl[V] = dfl_dv
    dfl[P1] = dfl_dp1
    dfl[P2] = dfl_dp2
    if p[K_PRESCRIBED] > 0.5:
        return 0.0
    return -p[K_MP] / (p[K_MP] + p[K_ML])
