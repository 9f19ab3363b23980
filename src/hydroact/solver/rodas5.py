"""Compiled Rodas5P: an L-stable, stiffly accurate Rosenbrock method of order 5 for tight tolerances.

G. Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and numerical
benchmarks within the Julia Differential Equations package", BIT Numerical Mathematics
63, 27 (2023): eight stages, order 5 with an embedded order-4 solution, L-stable and
stiffly accurate, with a continuous extension of order 4 built from the stages. The
coefficients below (transformed form, as Steinebach gives them and as OrdinaryDiffEq.jl
tabulates them in ``Rodas5PTableau``) are published data; tests/test_solver_rodas5.py
checks the order conditions they must satisfy.

Why: Rodas4 (order 4) needs many more steps than LSODA (which goes to order 5) for
position errors of 1e-5 mm and below on long runs; an order-5 method with an order-4
error estimate takes fewer, each one with two stages more.

Same transformed form as Rodas4 (Hairer & Wanner, *Solving ODEs II*, Sec. IV.7)::

    (I/(h gamma) - J) k_i = f(t + alpha_i h, y + sum_j a_ij k_j) + sum_j (c_ij/h) k_j + h gamma_i f_t
    y_new = y + sum_i m_i k_i,     error = k_8

Stiffly accurate: the arguments of stages 7 and 8 are those of the stage before plus its
``k``, and ``y_new`` is stage 8's argument plus ``k_8`` (so ``k_8`` is the difference to
the embedded solution). Outputs between steps come from the extension
``y(t0 + s h) = (1-s) y0 + s (y1 + (1-s) (w1 + s (w2 + s w3)))``, ``w_r = sum_i H[r, i] k_i``.
The segment loop, the physical-domain checks of every stage and of the result, the error
norm, the control of the extension between steps and the step control are those of
:func:`hydroact.solver.rodas.integrate` with the exponents of an order-4 estimate; every
step takes a fresh Jacobian, as Rodas4 does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..linalg import invert_scaled
from .domain import N_LIMITS
from .problems import (
    problem_atol,
    problem_in_domain,
    problem_jacobian,
    problem_limits,
    problem_rhs,
    problem_time_derivative,
)
from .rodas import (
    _DENSE_CONTROL,
    _FAC_DOMAIN,
    _FAC_MAX,
    _FAC_MIN,
    _FAC_MIN_OBSERVED,
    _FAST,
    _H_MIN,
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

N_STAGES = 8
GAMMA = 0.21193756319429014
# stage times alpha_i and the f_t weights gamma_i (stages 6-8 sit at t + h with gamma_i = 0)
ALPHA = np.array([0.0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716, 0.4288403609558664,
                  1.0, 1.0, 1.0])
GAMMAI = np.array([0.21193756319429014, -0.42387512638858027, -0.3384627126235924, 1.8046452872882734,
                   2.325825639765069, 0.0, 0.0, 0.0])
# a_ij of stages 2-6 row-wise below the diagonal (stages 7 and 8: the row of stage 6, then 1s)
_A6 = np.array([-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
                0.030198172008377946])
A = np.concatenate((np.array([
    3.0,
    2.849394379747939, 0.45842242204463923,
    -6.954028509809101, 2.489845061869568, -10.358996098473584,
    2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641,
]), _A6, _A6, [1.0], _A6, [1.0, 1.0]))
# c_ij row-wise below the diagonal
C = np.array([
    -14.155112264123755,
    -17.97296035885952, -2.859693295451294,
    147.12150275711716, -1.41221402718213, 71.68940251302358,
    165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306,
    24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125, -0.6610691825249471,
    30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783, -19.097331116725623,
    -28.087943162872662,
    37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047, -40.06618937091002,
    -54.66780262877968, -9.48861652309627,
])
M = np.concatenate((_A6, [1.0, 1.0, 1.0]))
# the continuous extension's w_r = sum_i H[r, i] k_i
H = np.array([
    [25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204, 0.524948541321073,
     1.1241088310450404, 0.4272876194431874, -0.17202221070155493],
    [-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796, 20.176138334709044,
     15.98066361424651, -6.789040303419874, -6.710236069923372],
    [11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643, -52.072871366152654,
     -59.78993625266729, -0.15582684282751913, 4.883087185713722],
])
# error ~ h^5 (order-4 estimate)
_EXPONENT = 0.2


@njit(**_FAST)
def _emit5(io, t_out, t0, h, y0, y1, cf, t_end, y_out):
    """Write the outputs in ``(t0, t_end]`` of the step ``t0 -> t0 + h``; next output index.

    The extension ``(1-s) y0 + s (y1 + (1-s) (w1 + s (w2 + s w3)))`` with ``w`` in ``cf``
    (shape (3, n)); like Rodas4's it uses no derivative at the step's ends.
    """
    n_out = t_out.size
    n = y0.size
    while io < n_out and t_out[io] <= t_end:
        s = (t_out[io] - t0) / h
        s1 = 1.0 - s
        row = y_out[io]
        for i in range(n):
            row[i] = s1 * y0[i] + s * (y1[i] + s1 * (cf[0, i] + s * (cf[1, i] + s * cf[2, i])))
        io += 1
    return io


@njit(**_FAST)
def integrate5(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
               use_analytic=True):
    """Integrate problem ``p[0]`` from ``bounds[0]`` to ``bounds[-1]`` with Rodas5P.

    Parameters
    ----------
    p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out, use_analytic
        As for :func:`hydroact.solver.rodas.integrate`.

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
    cf = np.zeros((3, n))
    slope = np.zeros(n)  # derivative of the previous step's extension at its end
    f0 = np.zeros(n)
    fs = np.zeros(n)
    fdt = np.zeros(n)
    rv = np.zeros(n)
    atol_s = atol.copy()
    k = np.zeros((N_STAGES, n))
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
        h_rej = 0.0
        err_rej = 0.0
        restart = s > 0
        seg_start = True
        while t < tb:
            if stats[0] + stats[1] >= max_steps:
                status = MAX_STEPS
                break
            h = min(h, h_max)
            if t + 1.05 * h >= tb:
                h = tb - t
            stats[2] += 1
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
                inside = True
                err = math.inf
                inv_hg = 1.0 / (h * GAMMA)
                hg = h * GAMMA
                for a in range(ni):
                    ia = imp[a]
                    for b in range(ni):
                        g[a, b] = -jfull[ia, imp[b]]
                    g[a, a] += inv_hg
                ok = invert_scaled(g, dsc, rdsc, ginv, piv, dinv)
                if ok:
                    inv_h = 1.0 / h
                    for st in range(N_STAGES):
                        base = st * (st - 1) // 2
                        if st == 0:
                            for i in range(n):
                                fs[i] = f0[i]
                        else:
                            if st <= 5:
                                for i in range(n):
                                    ytmp[i] = y[i]
                                for j in range(st):
                                    aj = A[base + j]
                                    for i in range(n):
                                        ytmp[i] += aj * k[j, i]
                            else:
                                # stiffly accurate: the argument of the stage before plus its k
                                for i in range(n):
                                    ytmp[i] += k[st - 1, i]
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
                                rv[i] += cj * k[j, i]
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
                            k[st, imp[a]] = ki[a]
                        for c in range(n_dep):
                            ka = ki[dep[c]]
                            for e in range(ne):
                                ke[e] += jeit[c, e] * ka
                        for e in range(ne):
                            k[st, exl[e]] = ke[e] * hg
                if ok and inside:
                    for i in range(n):
                        ynew[i] = ytmp[i] + k[N_STAGES - 1, i]
                        ytmp[i] = y[i]
                    inside = problem_in_domain(ynew, p, lim, False)
                if ok and inside:
                    problem_atol(y, ynew, p, atol, rtol, False, atol_s)
                    err = 0.0
                    err_d = 0.0
                    for i in range(n):
                        w0 = 0.0
                        w1 = 0.0
                        w2 = 0.0
                        for st in range(N_STAGES):
                            kv = k[st, i]
                            w0 += H[0, st] * kv
                            w1 += H[1, st] * kv
                            w2 += H[2, st] * kv
                        cf[0, i] = w0
                        cf[1, i] = w1
                        cf[2, i] = w2
                        sc = atol_s[i] + rtol * max(abs(y[i]), abs(ynew[i]))
                        e = k[N_STAGES - 1, i] / sc
                        err += e * e
                        # the extension's start slope (ynew - y + w1) / h against the end slope of
                        # the step before: a mismatch d moves the middle of the step by about h d / 8
                        e = (ynew[i] - y[i] + w0 - h * slope[i]) / (8.0 * sc)
                        err_d += e * e
                    if _DENSE_CONTROL:
                        err = max(err, err_d)
                    err = math.sqrt(err / n_err)
                    if not math.isfinite(err):
                        err = math.inf
                if not inside:
                    for i in range(n):
                        ytmp[i] = y[i]
                    err = math.inf
                if err <= 1.0:
                    accepted = True
                    tnew = t + h if t + h < tb else tb
                    io = _emit5(io, t_out, t, h, y, ynew, cf, tnew, y_out)
                    inv_h = 1.0 / h
                    for i in range(n):
                        slope[i] = (ynew[i] - y[i] - cf[0, i] - cf[1, i] - cf[2, i]) * inv_h
                        y[i] = ynew[i]
                        ytmp[i] = ynew[i]
                    t = tnew
                    stats[0] += 1
                    e_c = max(err, 1e-10)
                    # Gustafsson's predictive controller for an order-4 estimate
                    q = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, e_c ** _EXPONENT / _SAFETY))
                    if h_prev > 0.0:
                        qg = (h_prev / h) * (e_c * e_c / err_prev) ** _EXPONENT / _SAFETY
                        qg = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, qg))
                        q = max(q, qg)
                    h_prev = h
                    err_prev = max(e_c, 1e-2)
                    fac = 1.0 / q
                    if last_rejected:
                        fac = min(fac, 1.0)
                    h *= fac
                    last_rejected = False
                    h_rej = 0.0
                else:
                    stats[1] += 1
                    if not inside:
                        stats[5] += 1
                        fac = _FAC_DOMAIN
                    elif ok and math.isfinite(err):
                        fac = max(_FAC_MIN, _SAFETY * err ** -_EXPONENT)
                        # repeated rejections at one time: cut by the order the errors really fell at
                        if 0.0 < h < h_rej and 1.0 < err < err_rej:
                            q_obs = math.log(err_rej / err) / math.log(h_rej / h)
                            q_obs = min(5.0, max(1.0, q_obs))
                            fac = min(fac, max(_FAC_MIN_OBSERVED, _SAFETY * err ** (-1.0 / q_obs)))
                        h_rej = h
                        err_rej = err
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
            if status != SUCCESS:
                break
        if status != SUCCESS:
            break
    stats[4] = io
    return status, t, y, stats


@njit(parallel=True, cache=True, fastmath=False)
def integrate5_batch(ps, tab, y0s, t_out, bounds, imps, n_imp, exls, n_exl, rtol, atols, scales, h_init,
                     h_max, max_steps, order, y_outs, statuses, t_lasts, y_lasts, stats):
    """Run :func:`integrate5` for each row of ``ps`` in parallel (arguments as for
    :func:`hydroact.solver.rodas.integrate_batch`, without ``method``)."""
    nb = ps.shape[0]
    for ii in prange(nb):
        b = order[ii]
        st, tl, yl, sts = integrate5(
            ps[b], tab, y0s[b], t_out, bounds, imps[b, : n_imp[b]], exls[b, : n_exl[b]], rtol, atols[b], scales[b],
            h_init, h_max, max_steps, y_outs[b], True,
        )
        statuses[b] = st
        t_lasts[b] = tl
        y_lasts[b, :] = yl
        stats[b, :] = sts
