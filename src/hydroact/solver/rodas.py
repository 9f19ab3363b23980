"""Compiled Rodas4: an L-stable, stiffly accurate Rosenbrock method with error control.

Why this method: the actuator is stiff (fluid springs of 1e3-1e5 rad/s beside a
slow load) and has lightly damped modes (accumulator mass on the fluid spring)
on which BDF methods of order > 2 lose stability and take thousands of steps.
Rodas4 (Hairer & Wanner, *Solving ODEs II*, 2nd ed., Sec. IV.7; coefficients as
in their RODAS code) is L-stable of order 4 with an embedded order-3 estimate and
needs only linear solves, no Newton iterations.

Stage equations (the non-autonomous form)::

    (I/(h gamma) - J) k_i = f(t + alpha_i h, y + sum_j a_ij k_j) + sum_j (c_ij/h) k_j + h gamma_i f_t
    y_new = y + sum_i m_i k_i,     error = k_6

Only the "implicit" states (``imp``) enter the linear solve. Every other state
(quadratures such as energy, and states a configuration leaves unused) has a zero
column block in the Jacobian, so its stage value follows explicitly from the same
equation. The Jacobian is the problem's analytic one where it has it
(:mod:`hydroact.model.jacobian` for the actuator), else one-sided finite
differences of the compiled right-hand side; ``f_t`` likewise (analytic where the
problem provides it). The iteration matrix is inverted once per step attempt
(:func:`hydroact.solver.linalg.invert_scaled`): at these sizes the six stage solves
are then six matrix-vector products (measured in isolation for 9 unknowns: about
20 ns each, against about 110 ns for a forward and a backward substitution).

Integration runs segment by segment between breakpoints (command switches, the
start and end of a disturbance pulse), so no step straddles a discontinuity.
Outputs on the requested grid come from the method's own continuous extension
(order 3, from the stages; no derivative at the step ends, which stiff states make
unreliable).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .linalg import invert_scaled
from .problems import problem_atol, problem_in_domain, problem_jacobian, problem_rhs, problem_time_derivative

# error_model "numpy": no zero-division check on every division (inf/nan instead,
# caught by the error test)
_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
# no "reassoc": sums are then evaluated in source order in every compiled
# specialisation, so a run inside simulate_batch gives bit-for-bit what simulate()
# gives (sweeps compare and resume tables exactly); no "nnan"/"ninf", so the
# non-finite checks stay
_FAST = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}

SUCCESS = 0
MAX_STEPS = 1
STEP_TOO_SMALL = 2
SINGULAR = 3
OUT_OF_DOMAIN = 4
STATUS_TEXT = {
    SUCCESS: "reached the end time",
    MAX_STEPS: "maximum number of steps reached",
    STEP_TOO_SMALL: "step size fell below the minimum (error test kept failing or the state became non-finite)",
    SINGULAR: "iteration matrix singular at every step size tried",
    OUT_OF_DOMAIN: ("every step size tried left the physical domain (a pressure below the cavitation floor, "
                    "or the piston or an accumulator far past its stops)"),
}
N_STATS = 6

# Rodas4 coefficients (Hairer & Wanner), A and C stored row-wise below the diagonal
_GAMMA = 0.25
_ALPHA = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
_GAMMAI = np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0])
_A = np.array([
    0.1544e01, 0.9466785280815826, 0.2557011698983284, 0.3314825187068521e01,
    0.2896124015972201e01, 0.9986419139977817, 0.1221224509226641e01, 0.6019134481288629e01,
    0.1253708332932087e02, -0.6878860361058950, 0.1221224509226641e01, 0.6019134481288629e01,
    0.1253708332932087e02, -0.6878860361058950, 1.0,
])
_C = np.array([
    -0.56688e01, -0.2430093356833875e01, -0.2063599157091915, -0.1073529058151375,
    -0.9594562251023355e01, -0.2047028614809616e02, 0.7496443313967647e01,
    -0.1024680431464352e02, -0.3399990352819905e02, 0.1170890893206160e02,
    0.8083246795921522e01, -0.7981132988064893e01, -0.3152159432874371e02,
    0.1631930543123136e02, -0.6058818238834054e01,
])
# continuous extension (dense output) of Hairer & Wanner's RODAS
_D2 = np.array([0.1012623508344586e02, -0.7487995877610167e01, -0.3480091861555747e02,
                -0.7992771707568823e01, 0.1025137723295662e01])
_D3 = np.array([-0.6762803392801253, 0.6087714651680015e01, 0.1643084320892478e02,
                0.2476722511418386e02, -0.6594389125716872e01])
_M = np.array([0.1221224509226641e01, 0.6019134481288629e01, 0.1253708332932087e02,
               -0.6878860361058950, 1.0, 1.0])

_DENSE_CONTROL = True
_FAC_MIN = 0.2
_FAC_DOMAIN = 0.25  # step cut after a step left the physical domain (no error estimate to go by)
_FAC_MAX = 6.0
_SAFETY = 0.9
_H_MIN = 1e-13
_SQRT_EPS = math.sqrt(np.finfo(np.float64).eps)


@njit(**_JIT)
def _emit(io, t_out, t0, h, y0, y1, cf, t_end, y_out):
    """Write the outputs in ``(t0, t_end]`` of the step ``t0 -> t0 + h``; next output index.

    Rodas4's own continuous extension (Hairer & Wanner's RODAS, order 3, built from
    the stages): ``y(t0 + s h) = (1-s) y0 + s (y1 + (1-s) (w2 + s w3))`` with ``w2``,
    ``w3`` fixed combinations of the first five stages (``cf``, scratch of shape (2,
    n)). Unlike a cubic Hermite interpolant it uses no derivative at the step's ends:
    for a stiff state a tolerance-sized error in ``y`` makes ``f`` wrong by ``|lambda|``
    times as much, which a Hermite interpolant carries into the middle of the step
    multiplied by ``h |lambda|`` (measured: 600x the tolerance on a stiff
    Prothero-Robinson problem, chamber pressures far below the vapour pressure).
    """
    n_out = t_out.size
    n = y0.size
    while io < n_out and t_out[io] <= t_end:
        s = (t_out[io] - t0) / h
        s1 = 1.0 - s
        row = y_out[io]
        for i in range(n):
            row[i] = s1 * y0[i] + s * (y1[i] + s1 * (cf[0, i] + s * cf[1, i]))
        io += 1
    return io


@njit(**_FAST)
def _start_step(t, y, f0, p, tab, t_seg, atol, rtol, n_err, ytmp, fs):
    """A starting step from the sizes of y, f and the change of f over a trial Euler step.

    The estimate of Hairer, Norsett & Wanner (*Solving ODEs I*, Sec. II.4) for a
    method of order 4; ``ytmp`` is left equal to ``y``, ``fs`` is scratch.
    """
    n = y.size
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / n_err)
    d1 = math.sqrt(d1 / n_err)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    for i in range(n):
        ytmp[i] = y[i] + h0 * f0[i]
    problem_rhs(t + h0, ytmp, p, tab, t_seg, fs)
    d2 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d2 += ((fs[i] - f0[i]) / sc) ** 2
        ytmp[i] = y[i]
    d2 = math.sqrt(d2 / n_err) / h0
    big = max(d1, d2)
    h1 = max(1e-6, 1e-3 * h0) if big <= 1e-15 else (0.01 / big) ** 0.2
    return min(100.0 * h0, h1)


@njit(**_FAST)
def integrate(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
              use_analytic=True):
    """Integrate problem ``p[0]`` from ``bounds[0]`` to ``bounds[-1]``.

    Parameters
    ----------
    p : ndarray
        Packed parameters.
    tab : ndarray, shape (3, n)
        Command table.
    y0 : ndarray
        Initial state.
    t_out : ndarray
        Output times, sorted, within ``[bounds[0], bounds[-1]]`` [s].
    bounds : ndarray
        Segment boundaries: start, breakpoints, end [s].
    imp : ndarray of int
        Indices of the states solved implicitly.
    exl : ndarray of int
        Indices of the states that evolve but that no state depends on
        (quadratures); all other states stay frozen at their initial values.
    rtol : float
        Relative tolerance.
    atol, scale : ndarray
        Absolute tolerance and typical magnitude of each state.
    h_init, h_max : float
        First and largest step [s].
    max_steps : int
        Step budget.
    y_out : ndarray, shape (len(t_out), n_states)
        Filled with the states at ``t_out``.
    use_analytic : bool
        Use the problem's analytic Jacobian when it has one (else finite differences).

    Returns
    -------
    status : int
    t_last : float
        Time reached.
    y_last : ndarray
        State at ``t_last``.
    stats : ndarray of int, length :data:`N_STATS`
        accepted steps, rejected steps, RHS evaluations, Jacobians, outputs written,
        steps rejected because a stage or the result left the physical domain
        (:func:`hydroact.solver.domain.actuator_in_domain`; counted among the rejected).
    """
    n = y0.size
    ni = imp.size
    ne = exl.size
    n_err = max(ni + ne, 1)
    # Stage arithmetic runs densely over all n states (contiguous, vectorised): a
    # state that is neither implicit nor explicit has k = 0 in every stage, so it
    # stays frozen and adds nothing to the error norm.
    y = y0.copy()
    ynew = y0.copy()
    ytmp = y0.copy()
    cf = np.zeros((2, n))
    slope = np.zeros(n)  # derivative of the previous step's continuous extension at its end
    f0 = np.zeros(n)
    fs = np.zeros(n)
    fdt = np.zeros(n)
    rv = np.zeros(n)
    atol_s = atol.copy()  # the step's absolute tolerances (problem_atol)
    k = np.zeros((6, n))
    jfull = np.zeros((n, n))
    # d f_explicit / d y_implicit, transposed so that the stage update runs down
    # contiguous rows (vectorised, each sum still in a fixed order)
    jeit = np.zeros((max(ni, 1), max(ne, 1)))
    g = np.empty((ni, ni))
    ginv = np.empty((ni, ni))
    piv = np.zeros(ni, dtype=np.int64)
    dinv = np.empty(ni)
    bi = np.empty(ni)
    ke = np.empty(max(ne, 1))
    dep = np.zeros(max(ni, 1), dtype=np.int64)
    dsc = np.empty(ni)
    rdsc = np.empty(ni)
    for a in range(ni):
        dsc[a] = scale[imp[a]]
        rdsc[a] = 1.0 / dsc[a]
    ki = np.empty(ni)
    stats = np.zeros(N_STATS, dtype=np.int64)
    work = np.zeros(max(32, 2 * n))

    n_out = t_out.size
    io = 0
    t = bounds[0]
    while io < n_out and t_out[io] <= t:
        y_out[io, :] = y
        io += 1
    h = min(h_init, h_max)
    h_prev = 0.0  # last accepted step and its error, for the predictive controller
    err_prev = 1.0
    status = SUCCESS
    tseg = 0.0
    nseg = bounds.size - 1
    for s in range(nseg):
        ta = bounds[s]
        tb = bounds[s + 1]
        if tb <= ta:
            continue
        tseg = 0.5 * (ta + tb)
        t = ta
        last_rejected = False
        restart = s > 0
        seg_start = True
        while t < tb:
            if stats[0] + stats[1] >= max_steps:
                status = MAX_STEPS
                break
            h = min(h, h_max)
            if t + 1.05 * h >= tb:
                h = tb - t
            # f and the Jacobian columns of the implicit states at (t, y): analytic
            # where the problem has it, else forward differences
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
            # quadratures depend on a few implicit states only: keep those columns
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
                # no step before in this segment: the extension must start along f
                for i in range(n):
                    slope[i] = f0[i]
                seg_start = False
            if restart:
                # past a breakpoint the step carried over from before it is no guide to
                # the new dynamics: estimate one rather than reject down from it
                h = min(h, _start_step(t, y, f0, p, tab, tseg, atol, rtol, n_err, ytmp, fs))
                if t + 1.05 * h >= tb:
                    h = tb - t
                stats[2] += 1
                restart = False

            accepted = False
            while not accepted:
                inv_hg = 1.0 / (h * _GAMMA)
                hg = h * _GAMMA
                for a in range(ni):
                    ia = imp[a]
                    for b in range(ni):
                        g[a, b] = -jfull[ia, imp[b]]
                    g[a, a] += inv_hg
                ok = invert_scaled(g, dsc, rdsc, ginv, piv, dinv)
                err = math.inf
                inside = True
                if ok:
                    inv_h = 1.0 / h
                    for st in range(6):
                        base = st * (st - 1) // 2
                        if st == 0:
                            for i in range(n):
                                fs[i] = f0[i]
                        else:
                            for i in range(n):
                                ytmp[i] = y[i]
                            for j in range(st):
                                aj = _A[base + j]
                                for i in range(n):
                                    ytmp[i] += aj * k[j, i]
                            if not problem_in_domain(ytmp, p, True):
                                inside = False
                                break
                            problem_rhs(t + _ALPHA[st] * h, ytmp, p, tab, tseg, fs)
                            stats[2] += 1
                        hgi = h * _GAMMAI[st]
                        for i in range(n):
                            rv[i] = fs[i] + hgi * fdt[i]
                        for j in range(st):
                            cj = _C[base + j] * inv_h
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
                        ytmp[i] = y[i]
                        ynew[i] = y[i]
                    for st in range(6):
                        mst = _M[st]
                        for i in range(n):
                            ynew[i] += mst * k[st, i]
                    inside = problem_in_domain(ynew, p, False)
                if ok and inside:
                    problem_atol(y, ynew, p, atol, atol_s)
                    err = 0.0
                    err_d = 0.0
                    for i in range(n):
                        cf[0, i] = (_D2[0] * k[0, i] + _D2[1] * k[1, i] + _D2[2] * k[2, i] + _D2[3] * k[3, i]
                                    + _D2[4] * k[4, i])
                        cf[1, i] = (_D3[0] * k[0, i] + _D3[1] * k[1, i] + _D3[2] * k[2, i] + _D3[3] * k[3, i]
                                    + _D3[4] * k[4, i])
                        sc = atol_s[i] + rtol * max(abs(y[i]), abs(ynew[i]))
                        e = k[5, i] / sc
                        err += e * e
                        # the continuous extension's start slope against the one the step
                        # before ended with: a mismatch d moves the middle of the cubic by h d / 8
                        e = (ynew[i] - y[i] + cf[0, i] - h * slope[i]) / (8.0 * sc)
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
                    io = _emit(io, t_out, t, h, y, ynew, cf, tnew, y_out)
                    inv_h = 1.0 / h
                    for i in range(n):
                        slope[i] = (ynew[i] - y[i] - cf[0, i] - cf[1, i]) * inv_h
                    for i in range(n):
                        y[i] = ynew[i]
                        ytmp[i] = ynew[i]
                    t = tnew
                    stats[0] += 1
                    # step control with Gustafsson's predictive correction, as in Hairer's RODAS
                    e_c = max(err, 1e-10)
                    q = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, e_c ** 0.25 / _SAFETY))
                    if h_prev > 0.0:
                        qg = (h_prev / h) * (e_c * e_c / err_prev) ** 0.25 / _SAFETY
                        qg = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, qg))
                        q = max(q, qg)
                    h_prev = h
                    err_prev = max(e_c, 1e-2)
                    fac = 1.0 / q
                    if last_rejected:
                        fac = min(fac, 1.0)
                    h *= fac
                    last_rejected = False
                else:
                    stats[1] += 1
                    if not inside:
                        stats[5] += 1
                        fac = _FAC_DOMAIN
                    elif ok and math.isfinite(err):
                        fac = max(_FAC_MIN, _SAFETY * err ** -0.25)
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


@njit(parallel=True, cache=True)
def integrate_batch(ps, tab, y0s, t_out, bounds, imps, n_imp, exls, n_exl, rtol, atols, scales, h_init,
                    h_max, max_steps, order, y_outs, statuses, t_lasts, y_lasts, stats):
    """Run :func:`integrate` for each row of ``ps`` in parallel.

    ``order`` is a permutation of the rows: the parallel loop walks it in chunks,
    so a shuffled order spreads expensive points (stiff accumulators) over the
    threads. ``imps[b, :n_imp[b]]`` are the implicit states of row ``b``, ``exls``
    likewise its explicit ones.
    """
    nb = ps.shape[0]
    for ii in prange(nb):
        b = order[ii]
        st, tl, yl, sts = integrate(
            ps[b], tab, y0s[b], t_out, bounds, imps[b, : n_imp[b]], exls[b, : n_exl[b]], rtol, atols[b], scales[b],
            h_init, h_max, max_steps, y_outs[b],
        )
        statuses[b] = st
        t_lasts[b] = tl
        y_lasts[b, :] = yl
        stats[b, :] = sts
