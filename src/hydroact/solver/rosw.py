"""Compiled ROS34PW2: a Rosenbrock-W method that keeps its Jacobian over several steps.

J. Rang and L. Angermann, "New Rosenbrock W-methods of order 3 for partial
differential algebraic equations of index 1", BIT Numerical Mathematics 45 (2005)
761-787: four stages, order 3 with an embedded order-2 estimate, L-stable and
stiffly accurate. As a W-method its order conditions hold for any matrix in place of
the Jacobian, so the integrator may keep the Jacobian (and, while the step size stays
the same, the inverted iteration matrix) from an earlier step: only the stability and
the size of the error constants depend on how close it is. The error estimate stays a
valid estimate with a stale matrix, so the step control and the physical-domain checks
of :mod:`hydroact.solver.rodas` apply unchanged.

Reuse policy: a fresh Jacobian at each segment start, after any rejected step and
after ``reuse`` steps on the same one; the iteration matrix is inverted again only
when ``h`` changes, and the step size is held when the controller would grow it by
less than :data:`HOLD_GROWTH` (so that the inverse can be kept).

Transformed form (Hairer & Wanner, *Solving ODEs II*, Sec. IV.7), as in Rodas4:
``(I/(h gamma) - W) u_i = f(t + alpha_i h, y + sum_j a_ij u_j) + sum_j (c_ij/h) u_j
+ h gamma_i f_t``, ``y_new = y + sum_i m_i u_i``, with ``W`` and ``f_t`` possibly from
an earlier step. Outputs between steps come from the method's cubic continuous extension
(the coefficients PETSc registers for ROS34PW2), controlled like Rodas4's.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..linalg import invert_scaled
from .domain import N_LIMITS
from .problems import (
    problem_atol,
    problem_in_domain,
    problem_jacobian,
    problem_limits,
    problem_near_floor,
    problem_rhs,
    problem_time_derivative,
)
from .rodas import (
    _FAST,
    _SAFETY,
    _SQRT_EPS,
    MAX_STEPS,
    N_STATS,
    OUT_OF_DOMAIN,
    SINGULAR,
    STEP_TOO_SMALL,
    SUCCESS,
    _start_step,
)

GAMMA = 4.3586652150845900e-01
# standard form: alpha_ij, gamma_ij (gamma on the diagonal), b, b_hat (Rang & Angermann 2005)
ALPHA_STD = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [8.7173304301691801e-01, 0.0, 0.0, 0.0],
    [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])
GAMMA_STD = np.array([
    [GAMMA, 0.0, 0.0, 0.0],
    [-8.7173304301691801e-01, GAMMA, 0.0, 0.0],
    [-9.0338057013044082e-01, 5.4180672388095326e-02, GAMMA, 0.0],
    [2.4212380706095346e-01, -1.2232505839045147e+00, 5.4526025533510214e-01, GAMMA],
])
B_STD = np.array([2.4212380706095346e-01, -1.2232505839045147e+00, 1.5452602553351020e+00, GAMMA])
BHAT_STD = np.array([3.7810903145819369e-01, -9.6042292212423178e-02, 0.5, 2.1793326075422950e-01])
# continuous extension in the standard stages: y(t0 + s h) = y0 + sum_i (sum_k D_STD[i, k] s^(k+1)) k_i
D_STD = np.array([
    [1.0564298455794094, -1.3864882699759573, 0.5721822314575016],
    [2.296429974281067, -8.262611700275677, 4.742931142090097],
    [-1.307599564525376, 7.250979895056055, -4.398120075195578],
    [-1.045260255335102, 2.398120075195581, -0.9169932983520199],
])


def _transformed() -> tuple[np.ndarray, ...]:
    """The transformed-form coefficients ``a``, ``c`` (row-wise below the diagonal), ``alpha_i``,
    ``gamma_i``, ``m``, ``m - m_hat`` and the extension's weights on the ``u`` (shape (3, 4))."""
    ginv = np.linalg.inv(GAMMA_STD)
    a_t = ALPHA_STD @ ginv
    c_t = np.diag(np.full(4, 1.0 / GAMMA)) - ginv
    a_rows = np.array([a_t[i, j] for i in range(4) for j in range(i)])
    c_rows = np.array([c_t[i, j] for i in range(4) for j in range(i)])
    return (a_rows, c_rows, ALPHA_STD.sum(axis=1), GAMMA_STD.sum(axis=1), B_STD @ ginv,
            (B_STD - BHAT_STD) @ ginv, (D_STD.T @ ginv))


A, C, ALPHA, GAMMAI, M, E, DENSE = _transformed()
N_STAGES = 4
HOLD_GROWTH = 1.2  # a growth below this keeps h (and the inverted matrix)
DEFAULT_REUSE = 8
# longer reuse is refused: on the cavitating servo of bench/work_precision.py 30 steps per Jacobian
# ended 18x the tolerance-implied position error off at rtol 1e-2 (8: at most 5x at rtol 1e-2..1e-8)
MAX_REUSE = 8
_FAC_MIN = 0.2
_FAC_MAX = 6.0
_FAC_DOMAIN = 0.25
_H_MIN = 1e-13


@njit(**_FAST)
def _emit_w(io, t_out, t0, h, y0, u, t_end, y_out):
    """Write the outputs in ``(t0, t_end]`` of the step ``t0 -> t0 + h`` from its stages ``u``."""
    n_out = t_out.size
    n = y0.size
    while io < n_out and t_out[io] <= t_end:
        s = (t_out[io] - t0) / h
        w0 = s * (DENSE[0, 0] + s * (DENSE[1, 0] + s * DENSE[2, 0]))
        w1 = s * (DENSE[0, 1] + s * (DENSE[1, 1] + s * DENSE[2, 1]))
        w2 = s * (DENSE[0, 2] + s * (DENSE[1, 2] + s * DENSE[2, 2]))
        w3 = s * (DENSE[0, 3] + s * (DENSE[1, 3] + s * DENSE[2, 3]))
        row = y_out[io]
        for i in range(n):
            row[i] = y0[i] + w0 * u[0, i] + w1 * u[1, i] + w2 * u[2, i] + w3 * u[3, i]
        io += 1
    return io


@njit(**_FAST)
def integrate_w(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
                use_analytic=True, reuse=DEFAULT_REUSE):
    """Integrate problem ``p[0]`` with ROS34PW2, reusing the Jacobian over up to ``reuse`` steps.

    Parameters
    ----------
    p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out, use_analytic
        As for :func:`hydroact.solver.rodas.integrate`.
    reuse : int
        Most accepted steps taken on one Jacobian (1: a fresh one every step).

    Returns
    -------
    status, t_last, y_last, stats
        As for :func:`hydroact.solver.rodas.integrate` (``stats[6:8]`` stay 0).
    """
    n = y0.size
    ni = imp.size
    ne = exl.size
    n_err = max(ni + ne, 1)
    y = y0.copy()
    ynew = y0.copy()
    ytmp = y0.copy()
    slope = np.zeros(n)
    f0 = np.zeros(n)
    fs = np.zeros(n)
    fdt = np.zeros(n)
    rv = np.zeros(n)
    atol_s = atol.copy()
    u = np.zeros((N_STAGES, n))
    jfull = np.zeros((n, n))
    jeit = np.zeros((max(ni, 1), max(ne, 1)))
    g = np.empty((ni, ni))
    ginv = np.empty((ni, ni))
    piv = np.zeros(ni, dtype=np.int64)
    dinv = np.empty(ni)
    bi = np.empty(ni)
    ki = np.empty(ni)
    ke = np.empty(max(ne, 1))
    dep = np.zeros(max(ni, 1), dtype=np.int64)
    dsc = np.empty(ni)
    rdsc = np.empty(ni)
    for a in range(ni):
        dsc[a] = scale[imp[a]]
        rdsc[a] = 1.0 / dsc[a]
    stats = np.zeros(N_STATS, dtype=np.int64)
    work = np.zeros(max(32, 2 * n))
    lim = np.empty(N_LIMITS)
    problem_limits(p, lim)

    n_out = t_out.size
    io = 0
    t = bounds[0]
    while io < n_out and t_out[io] <= t:
        y_out[io, :] = y
        io += 1
    h = min(h_init, h_max)
    h_prev = 0.0
    err_prev = 1.0
    status = SUCCESS
    n_dep = 0
    for s in range(bounds.size - 1):
        ta = bounds[s]
        tb = bounds[s + 1]
        if tb <= ta:
            continue
        tseg = 0.5 * (ta + tb)
        t = ta
        last_rejected = False
        restart = s > 0
        seg_start = True
        fresh_jac = True  # a new segment's dynamics: new Jacobian
        h_inv = -1.0  # step size the inverse in ginv belongs to (none yet)
        n_on_jac = 0
        while t < tb:
            if stats[0] + stats[1] >= max_steps:
                status = MAX_STEPS
                break
            h = min(h, h_max)
            if t + 1.05 * h >= tb:
                h = tb - t
            stats[2] += 1
            if fresh_jac or n_on_jac >= reuse or problem_near_floor(y, p, lim):
                if not (use_analytic and problem_jacobian(t, y, p, tab, tseg, jfull, work, f0)):
                    problem_rhs(t, y, p, tab, tseg, f0)
                    for jj in range(ni):
                        j = imp[jj]
                        delta = _SQRT_EPS * max(abs(y[j]), scale[j])
                        ytmp[j] = y[j] + delta
                        problem_rhs(t, ytmp, p, tab, tseg, fs)
                        ytmp[j] = y[j]
                        inv_d = 1.0 / delta
                        for i in range(n):
                            jfull[i, j] = (fs[i] - f0[i]) * inv_d
                    stats[2] += ni
                n_dep = 0
                for a in range(ni):
                    ia = imp[a]
                    nonzero = False
                    for e in range(ne):
                        v = jfull[exl[e], ia]
                        jeit[n_dep, e] = v
                        nonzero = nonzero or v != 0.0
                    if nonzero:
                        dep[n_dep] = a
                        n_dep += 1
                if not (use_analytic and problem_time_derivative(t, y, p, tab, tseg, fdt)):
                    dt = _SQRT_EPS * max(abs(t), 1e-3)
                    problem_rhs(t + dt, y, p, tab, tseg, fs)
                    inv_dt = 1.0 / dt
                    for i in range(n):
                        fdt[i] = (fs[i] - f0[i]) * inv_dt
                    stats[2] += 1
                stats[3] += 1
                fresh_jac = False
                n_on_jac = 0
                h_inv = -1.0
            else:
                problem_rhs(t, y, p, tab, tseg, f0)
            if seg_start:
                for i in range(n):
                    slope[i] = f0[i]
                seg_start = False
            if restart:
                h = min(h, _start_step(t, y, f0, p, tab, tseg, atol, rtol, n_err, ytmp, fs))
                if t + 1.05 * h >= tb:
                    h = tb - t
                stats[2] += 1
                restart = False

            accepted = False
            while not accepted:
                ok = True
                inside = True
                err = math.inf
                if h != h_inv:
                    inv_hg = 1.0 / (h * GAMMA)
                    for a in range(ni):
                        ia = imp[a]
                        for b in range(ni):
                            g[a, b] = -jfull[ia, imp[b]]
                        g[a, a] += inv_hg
                    ok = invert_scaled(g, dsc, rdsc, ginv, piv, dinv)
                    h_inv = h if ok else -1.0
                if ok:
                    hg = h * GAMMA
                    inv_h = 1.0 / h
                    for st in range(N_STAGES):
                        base = st * (st - 1) // 2
                        if st == 0:
                            for i in range(n):
                                fs[i] = f0[i]
                        else:
                            for i in range(n):
                                ytmp[i] = y[i]
                            for j in range(st):
                                aj = A[base + j]
                                for i in range(n):
                                    ytmp[i] += aj * u[j, i]
                            if not problem_in_domain(ytmp, p, lim, True):
                                inside = False
                                break
                            problem_rhs(t + ALPHA[st] * h, ytmp, p, tab, tseg, fs)
                            stats[2] += 1
                        hgi = h * GAMMAI[st]
                        for i in range(n):
                            rv[i] = fs[i] + hgi * fdt[i]
                        for j in range(st):
                            cj = C[base + j] * inv_h
                            for i in range(n):
                                rv[i] += cj * u[j, i]
                        for b in range(ni):
                            bi[b] = rv[imp[b]]
                        for a in range(ni):
                            acc = 0.0
                            for b in range(ni):
                                acc += ginv[a, b] * bi[b]
                            ki[a] = acc
                        for e in range(ne):
                            ke[e] = rv[exl[e]]
                        for a in range(ni):
                            u[st, imp[a]] = ki[a]
                        for c in range(n_dep):
                            ka = ki[dep[c]]
                            for e in range(ne):
                                ke[e] += jeit[c, e] * ka
                        for e in range(ne):
                            u[st, exl[e]] = ke[e] * hg
                if ok and inside:
                    for i in range(n):
                        ytmp[i] = y[i]
                        ynew[i] = y[i] + M[0] * u[0, i] + M[1] * u[1, i] + M[2] * u[2, i] + M[3] * u[3, i]
                    inside = problem_in_domain(ynew, p, lim, False)
                if ok and inside:
                    problem_atol(y, ynew, p, atol, rtol, False, atol_s)
                    err = 0.0
                    err_d = 0.0
                    for i in range(n):
                        sc = atol_s[i] + rtol * max(abs(y[i]), abs(ynew[i]))
                        e = (E[0] * u[0, i] + E[1] * u[1, i] + E[2] * u[2, i] + E[3] * u[3, i]) / sc
                        err += e * e
                        # the extension's start slope against the end slope of the step before
                        # (a mismatch d moves the middle of the cubic by about h d / 8)
                        d0 = (DENSE[0, 0] * u[0, i] + DENSE[0, 1] * u[1, i] + DENSE[0, 2] * u[2, i]
                              + DENSE[0, 3] * u[3, i])
                        e = (d0 - h * slope[i]) / (8.0 * sc)
                        err_d += e * e
                    err = math.sqrt(max(err, err_d) / n_err)
                    if not math.isfinite(err):
                        err = math.inf
                if not inside:
                    for i in range(n):
                        ytmp[i] = y[i]
                    err = math.inf
                if err <= 1.0:
                    accepted = True
                    tnew = min(tb, t + h)
                    io = _emit_w(io, t_out, t, h, y, u, tnew, y_out)
                    inv_h = 1.0 / h
                    for i in range(n):
                        d1 = 0.0
                        for st in range(N_STAGES):
                            d1 += (DENSE[0, st] + 2.0 * DENSE[1, st] + 3.0 * DENSE[2, st]) * u[st, i]
                        slope[i] = d1 * inv_h
                        y[i] = ynew[i]
                        ytmp[i] = ynew[i]
                    t = tnew
                    stats[0] += 1
                    n_on_jac += 1
                    e_c = max(err, 1e-10)
                    # Gustafsson's predictive controller for an order-2 estimate
                    q = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, e_c ** (1.0 / 3.0) / _SAFETY))
                    if h_prev > 0.0:
                        qg = (h_prev / h) * (e_c * e_c / err_prev) ** (1.0 / 3.0) / _SAFETY
                        qg = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, qg))
                        q = max(q, qg)
                    h_prev = h
                    err_prev = max(e_c, 1e-2)
                    fac = 1.0 / q
                    if last_rejected:
                        fac = min(fac, 1.0)
                    if 1.0 <= fac < HOLD_GROWTH:
                        fac = 1.0  # keep h and the inverted matrix
                    h *= fac
                    last_rejected = False
                else:
                    stats[1] += 1
                    if not inside:
                        stats[5] += 1
                        fac = _FAC_DOMAIN
                    elif ok and math.isfinite(err):
                        fac = max(_FAC_MIN, _SAFETY * err ** (-1.0 / 3.0))
                    else:
                        fac = 0.1
                    h *= fac
                    last_rejected = True
                    if h < _H_MIN:
                        status = SINGULAR if not ok else (OUT_OF_DOMAIN if not inside else STEP_TOO_SMALL)
                        break
                    if stats[0] + stats[1] >= max_steps:
                        status = MAX_STEPS
                        break
                    if n_on_jac > 0:
                        fresh_jac = True  # a stale Jacobian may be why: retry on a fresh one
                        break
            if status != SUCCESS:
                break
        if status != SUCCESS:
            break
    stats[4] = io
    return status, t, y, stats
