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

from numba import njit

from ..physics import cavitation_factor, orifice_flow
from .control_laws import KIND_FIXED_AREA, independent_areas
from .layout import (
    A_AREA, A_BSTOP, A_DAMP, A_KSTOP, A_MASS, A_MAX, A_MIN, A_PRESENT, A_STIFF,
    E_SUPPLY, E_THR0, K_A1, K_A2, K_ACC1, K_ACC2, K_ALEAK, K_AMAX0, K_BETA, K_BL, K_BSTOP,
    K_BVISC, K_CD, K_CMD_MODE, K_DIST_T, K_DIST_T0, K_DIST_V, K_CF1, K_CF2, K_CLEAK, K_CTRL, K_CTRL_KIND,
    K_FC, K_FS, K_KL, K_KSTOP,
    K_ML, K_MP, K_PAMB, K_PCAVW, K_PLAM, K_PR1, K_PR2, K_PRESCRIBED, K_PS1, K_PS2,
    K_PVAP, K_RHO, K_STROKE, K_SVORDER, K_SVTAU, K_SVWN, K_SVZETA, K_V01, K_V02, K_VFRIC,
    K_VS, K_W1, K_W2, K_XSMAX, P1, P2, U0, UD0, V, VA1, VA2, VOL_IN1, VOL_IN2, VOL_LEAK, X,
    XA1, XA2, Z,
)
from .rhs import accumulator_states, commands, mechanics, net_inflows, valve_areas, write_rates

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


@njit(**_JIT)
def actuator_jacobian(t, y, p, tab, t_seg, jac, work, dy):
    """Fill ``jac[i, j] = d(dy_i/dt)/dy_j`` for all states, and ``dy`` with the derivative itself.

    ``dy`` is exactly what :func:`hydroact.model.rhs.rhs` gives at the same point
    (the same intermediate quantities feed :func:`hydroact.model.rhs.write_rates`),
    at a fraction of the cost of a separate evaluation. ``work`` is scratch of >= 25 floats.
    """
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

    # areas (as in the RHS) and their slopes with respect to the valve channel states
    a_s1, a_r1, a_s2, a_r2 = valve_areas(y, p)
    da = work[:4]  # d area_i / d U_(channel of i)
    if fixed:
        us = y[U0]
        xm = p[K_XSMAX]
        inside = -xm < us < xm
        da[0] = p[K_W1] if (inside and a_s1 > leak) else 0.0
        da[1] = -p[K_W1] if (inside and a_r1 > leak) else 0.0
        da[2] = -p[K_W2] if (inside and a_s2 > leak) else 0.0
        da[3] = p[K_W2] if (inside and a_r2 > leak) else 0.0
    else:
        for i in range(4):
            da[i] = 1.0 if 0.0 < y[U0 + i] < p[K_AMAX0 + i] else 0.0

    dp_s1 = p[K_PS1] - p1
    dp_r1 = p1 - p[K_PR1]
    dp_s2 = p[K_PS2] - p2
    dp_r2 = p2 - p[K_PR2]
    q_s1, qa_s1, qp_s1 = _orifice_partials(a_s1, dp_s1, cd, rho, plam)
    q_r1, qa_r1, qp_r1 = _orifice_partials(a_r1, dp_r1, cd, rho, plam)
    q_s2, qa_s2, qp_s2 = _orifice_partials(a_s2, dp_s2, cd, rho, plam)
    q_r2, qa_r2, qp_r2 = _orifice_partials(a_r2, dp_r2, cd, rho, plam)
    cl = p[K_CLEAK]
    ch = (0, 0, 0, 0) if fixed else (0, 1, 2, 3)  # channel driving each valve
    # flow partials: d q_i / d p_own  (dp_s = Ps - p: -1; dp_r = p - Pr: +1)
    dqs1_p1 = -qp_s1
    dqr1_p1 = qp_r1
    dqs2_p2 = -qp_s2
    dqr2_p2 = qp_r2
    dqs1_u = qa_s1 * da[0]
    dqr1_u = qa_r1 * da[1]
    dqs2_u = qa_s2 * da[2]
    dqr2_u = qa_r2 * da[3]

    # mechanics
    dacc_dx, dacc_dv, dacc_dp1, dacc_dp2, dfl_dx, dfl_dv, dfl_dp1, dfl_dp2 = _mechanics_partials(x, v, p)
    jac[X, V] = 1.0
    jac[V, X] = dacc_dx
    jac[V, V] = dacc_dv
    jac[V, P1] = dacc_dp1
    jac[V, P2] = dacc_dp2

    # chambers
    f1, df1 = _cavitation_partials(p1, p[K_PVAP], p[K_PCAVW])
    f2, df2 = _cavitation_partials(p2, p[K_PVAP], p[K_PCAVW])
    beta = p[K_BETA]
    phys1 = not p[K_CF1] > 0.0
    phys2 = not p[K_CF2] > 0.0
    vol1 = p[K_V01] + a1 * (half + x) + aa1 * xa1
    vol2 = p[K_V02] + a2 * (half - x) + aa2 * xa2
    cb1 = vol1 / beta if phys1 else p[K_CF1]
    cb2 = vol2 / beta if phys2 else p[K_CF2]
    c1 = cb1 / f1
    c2 = cb2 / f2
    q_leak = cl * (p1 - p2)
    n1, n2 = net_inflows(q_s1, q_r1, q_s2, q_r2, q_leak, v, va1, va2, aa1, aa2, p)
    r1 = n1 / (c1 * c1)  # d(n/c)/dc = -n/c^2
    r2 = n2 / (c2 * c2)
    dc1_dp1 = -cb1 * df1 / (f1 * f1)
    dc2_dp2 = -cb2 * df2 / (f2 * f2)
    # chamber 1
    jac[P1, P1] = (dqs1_p1 - dqr1_p1 - cl) / c1 - r1 * dc1_dp1
    jac[P1, P2] = cl / c1
    jac[P1, V] = -a1 / c1
    jac[P1, VA1] = -aa1 / c1
    if phys1:
        jac[P1, X] = -r1 * a1 / (beta * f1)
        jac[P1, XA1] = -r1 * aa1 / (beta * f1)
    # chamber 2
    jac[P2, P2] = (dqs2_p2 - dqr2_p2 - cl) / c2 - r2 * dc2_dp2
    jac[P2, P1] = cl / c2
    jac[P2, V] = a2 / c2
    jac[P2, VA2] = -aa2 / c2
    if phys2:
        jac[P2, X] = r2 * a2 / (beta * f2)
        jac[P2, XA2] = -r2 * aa2 / (beta * f2)
    # valve channels into the chambers
    jac[P1, U0 + ch[0]] += dqs1_u / c1
    jac[P1, U0 + ch[1]] -= dqr1_u / c1
    jac[P2, U0 + ch[2]] += dqs2_u / c2
    jac[P2, U0 + ch[3]] -= dqr2_u / c2

    # accumulators
    for has, k, ix, iv, ip in ((has1, K_ACC1, XA1, VA1, P1), (has2, K_ACC2, XA2, VA2, P2)):
        if has:
            m = p[k + A_MASS]
            sx, sv = _stop_partials(y[ix], y[iv], p[k + A_MIN], p[k + A_MAX], p[k + A_KSTOP], p[k + A_BSTOP])
            jac[ix, iv] = 1.0
            jac[iv, ip] = p[k + A_AREA] / m
            jac[iv, ix] = (-p[k + A_STIFF] + sx) / m
            jac[iv, iv] = (-p[k + A_DAMP] + sv) / m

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
    cols = (X, V, P1, P2, Z)
    order2 = p[K_SVORDER] > 1.5
    if fixed:
        xm = p[K_XSMAX]
        for jj in range(5):
            dcmd = xm * du[jj]
            if order2:
                wn = p[K_SVWN]
                jac[UD0, cols[jj]] += wn * wn * dcmd
            else:
                jac[U0, cols[jj]] += dcmd / p[K_SVTAU]
        nch = 1
    else:
        # d(area commands)/d(u, p1, p2) by finite differences of the law alone
        u = min(max(u_raw, -1.0), 1.0)
        base = independent_areas(u, p1, p2, p)
        dcmd = work[13:25]  # [channel, (u, p1, p2)]
        hu = 1e-7
        hp = 1.0e-7 * max(abs(p1), abs(p2), 1e5)
        if u + hu > 1.0:
            hu = -hu
        pu = independent_areas(u + hu, p1, p2, p)
        pp1 = independent_areas(u, p1 + hp, p2, p)
        pp2 = independent_areas(u, p1, p2 + hp, p)
        for i in range(4):
            dcmd[3 * i] = (pu[i] - base[i]) / hu
            dcmd[3 * i + 1] = (pp1[i] - base[i]) / hp
            dcmd[3 * i + 2] = (pp2[i] - base[i]) / hp
        for i in range(4):
            for jj in range(5):
                dci = dcmd[3 * i] * du[jj]
                if cols[jj] == P1:
                    dci += dcmd[3 * i + 1]
                elif cols[jj] == P2:
                    dci += dcmd[3 * i + 2]
                if order2:
                    wn = p[K_SVWN]
                    jac[UD0 + i, cols[jj]] += wn * wn * dci
                else:
                    jac[U0 + i, cols[jj]] += dci / p[K_SVTAU]
        nch = 4
    for i in range(nch):
        if order2:
            wn = p[K_SVWN]
            jac[U0 + i, UD0 + i] = 1.0
            jac[UD0 + i, U0 + i] += -wn * wn
            jac[UD0 + i, UD0 + i] = -2.0 * p[K_SVZETA] * wn
        else:
            jac[U0 + i, U0 + i] += -1.0 / p[K_SVTAU]

    # quadratures
    qp = (dqs1_p1, dqr1_p1, dqs2_p2, dqr2_p2)
    qu = (dqs1_u, dqr1_u, dqs2_u, dqr2_u)
    prs = (P1, P1, P2, P2)
    qs = (q_s1, q_r1, q_s2, q_r2)
    dps = (dp_s1, dp_r1, dp_s2, dp_r2)
    ddp = (-1.0, 1.0, -1.0, 1.0)
    sign_in = (1.0, -1.0, 1.0, -1.0)
    vol_row = (VOL_IN1, VOL_IN1, VOL_IN2, VOL_IN2)
    for i in range(4):
        jac[vol_row[i], prs[i]] += sign_in[i] * qp[i]
        jac[vol_row[i], U0 + ch[i]] += sign_in[i] * qu[i]
        jac[E_THR0 + i, prs[i]] += qs[i] * ddp[i] + dps[i] * qp[i]
        jac[E_THR0 + i, U0 + ch[i]] += dps[i] * qu[i]
    jac[VOL_LEAK, P1] = cl
    jac[VOL_LEAK, P2] = -cl
    jac[E_SUPPLY, P1] += (p[K_PS1] - pamb) * dqs1_p1
    jac[E_SUPPLY, P2] += (p[K_PS2] - pamb) * dqs2_p2
    jac[E_SUPPLY, U0 + ch[0]] += (p[K_PS1] - pamb) * dqs1_u
    jac[E_SUPPLY, U0 + ch[2]] += (p[K_PS2] - pamb) * dqs2_u

    write_rates(t, y, p, tab, t_seg, acc, n1, n2, c1, c2, f_hyd, f_load,
                q_s1, q_r1, q_s2, q_r2, q_leak, dp_s1, dp_r1, dp_s2, dp_r2, dy)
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
      feedback law, before the servovalve dynamics) drives each state rate;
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
    for i in range(nch):
        dc = p[K_XSMAX] if fixed else work[13 + 3 * i]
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
