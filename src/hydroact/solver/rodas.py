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
(:func:`hydroact.linalg.invert_scaled`): at these sizes the six stage solves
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

from ..linalg import invert_scaled
from . import tsit5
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

# error_model "numpy": no zero-division check on every division (inf/nan instead,
# caught by the error test)
# fastmath explicit (False): numba lets a callee without its own setting inherit the caller's
# (the integrator's FMA contraction), so its compiled code, and what the cache keeps, would
# depend on which caller compiled it first
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}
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
N_STATS = 8

RODAS4 = 0  # every step Rodas4
AUTO = 1    # Tsit5 where the problem is not stiff, Rodas4 where it is
TSIT5 = 2   # every step Tsit5 (tests)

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
# after repeated rejections at one time, the order at which their errors actually fell with h
# (a kink or contact inside the step: often 1-2, not the method's 4) sets the next cut, down to
# this factor; the classical cut assumes order 4 and takes several more rejections there
_FAC_MIN_OBSERVED = 0.05
_FAC_DOMAIN = 0.25  # step cut after a step left the physical domain (no error estimate to go by)
_FAC_MAX = 6.0
_FAC_MAX_EXPLICIT = 10.0
# Stiffness switching (AUTO), with hysteresis. Tsit5 -> Rodas4 after _TO_IMPLICIT accepted
# explicit steps (without _CALM_RESET calm ones in between) that were limited by stability
# (h rho above _STIFF_HRHO, near tsit5.STABILITY_RADIUS) or shorter than the Rodas4 step
# before the phase over _COST_RATIO (Rodas4 was cheaper per unit time); Rodas4 -> Tsit5
# after need_calm accepted steps whose next step has h rho < _CALM_HRHO (Tsit5 stable at
# about that step), entering at h rho <= _SWITCH_HRHO; need_calm starts at _TO_EXPLICIT and
# doubles after each explicit phase that did not last. A chamber near its cavitation floor
# (solver.domain.near_floor) runs on Rodas4: at once from Tsit5, and no calm steps count
# there. Thresholds chosen on the workloads of bench/work_precision.py.
_STIFF_HRHO = 0.95 * tsit5.STABILITY_RADIUS
_CALM_RESET = 6
_TO_IMPLICIT = 8
_COST_RATIO = 1.0
_CALM_HRHO = 1.1 * tsit5.STABILITY_RADIUS
_TO_EXPLICIT = 5
_SWITCH_HRHO = 0.8 * tsit5.STABILITY_RADIUS
# Tsit5 phases run at this fraction of the tolerances: Rodas4's error estimate (order 3
# against 4, plus the control of its continuous extension) is conservative, Tsit5's (4
# against 5) is not; without the factor the explicit phases of the cavitating servo ended
# 13-80x the tolerance-implied error off (Rodas4: about 1x), with it 1-8x
EXPLICIT_TOL_FACTOR = 0.1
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
def _spectral_radius(jfull, imp, dsc, rdsc, v, w):
    """Power-iteration estimate of the spectral radius of the implicit states' Jacobian.

    Two products with the equilibrated matrix ``D^-1 J D`` from the vector ``v`` kept
    from step to step (so it converges over the steps while ``J`` changes slowly):
    ``sqrt(|J^2 v| / |v|)``, which also settles for a dominant complex pair (a lightly
    damped mode), where ``|J v| / |v|`` oscillates. ``v`` is left normalised.
    """
    ni = imp.size
    norm2 = 0.0
    for _ in range(2):
        for a in range(ni):
            ia = imp[a]
            acc = 0.0
            for b in range(ni):
                acc += jfull[ia, imp[b]] * dsc[b] * v[b]
            w[a] = acc * rdsc[a]
        norm2 = 0.0
        for a in range(ni):
            v[a] = w[a]
            norm2 += w[a] * w[a]
    norm2 = math.sqrt(norm2)
    if not (norm2 > 0.0 and math.isfinite(norm2)):
        for a in range(ni):
            v[a] = 1.0 / math.sqrt(max(ni, 1))
        return 0.0
    for a in range(ni):
        v[a] /= norm2
    return math.sqrt(norm2)


@njit(**_FAST)
def integrate(p, tab, y0, t_out, bounds, imp, exl, rtol, atol, scale, h_init, h_max, max_steps, y_out,
              use_analytic=True, method=RODAS4):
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
    method : int
        :data:`RODAS4` (every step), :data:`AUTO` (Tsitouras 5(4) where the problem is
        not stiff, Rodas4 where it is, switched with hysteresis) or :data:`TSIT5` (every
        step explicit: for tests).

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
        (:func:`hydroact.solver.domain.actuator_in_domain`; counted among the rejected),
        accepted explicit (Tsit5) steps, switches between the methods.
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
    cf = np.zeros((4, n))
    slope = np.zeros(n)  # derivative of the previous step's continuous extension at its end
    f0 = np.zeros(n)
    fs = np.zeros(n)
    fdt = np.zeros(n)
    rv = np.zeros(n)
    atol_s = atol.copy()  # the step's absolute tolerances (problem_atol)
    k = np.zeros((6, n))
    kx = np.zeros((7, n))  # Tsit5's stages (only the active states' entries are read)
    jfull = np.zeros((n, n))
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
    pv = np.full(ni, 1.0 / math.sqrt(max(ni, 1)))  # power-iteration vector
    pw = np.empty(ni)
    act = np.empty(ni + ne, dtype=np.int64)  # the states that evolve
    for a in range(ni):
        act[a] = imp[a]
    for e in range(ne):
        act[ni + e] = exl[e]
    frozen = np.ones(n, dtype=np.bool_)
    for a in range(ni + ne):
        frozen[act[a]] = False
    frz = np.nonzero(frozen)[0]  # the states that stay at their initial values
    stats = np.zeros(N_STATS, dtype=np.int64)
    work = np.zeros(max(32, 2 * n))
    lim = np.empty(N_LIMITS)
    problem_limits(p, lim)
    rtol_x = rtol * EXPLICIT_TOL_FACTOR
    atol_x = atol * EXPLICIT_TOL_FACTOR
    need_calm = _TO_EXPLICIT  # calm steps asked before the next explicit phase (grows if phases fail)
    n_phase = 0
    h_implicit = 0.0  # Rodas4's step when the explicit phase began
    h_step = 0.0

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
    explicit = method != RODAS4
    n_stiff = 0  # consecutive evidence for a switch (hysteresis)
    n_calm = 0
    rho = 0.0
    n_dep = 0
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
        h_rej = 0.0  # the last rejected step at this time and its error (0: none)
        err_rej = 0.0
        restart = s > 0
        seg_start = True
        fresh_f = True  # Tsit5 needs f(t, y) evaluated: at a segment start, after a Rodas4 step
        while t < tb:
            if stats[0] + stats[1] >= max_steps:
                status = MAX_STEPS
                break
            h = min(h, h_max)
            if t + 1.05 * h >= tb:
                h = tb - t
            if explicit:
                if fresh_f:
                    problem_rhs(t, y, p, tab, tseg, f0)
                    stats[2] += 1
                    fresh_f = False
            else:
                fresh_f = True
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
                if method == AUTO:
                    rho = _spectral_radius(jfull, imp, dsc, rdsc, pv, pw)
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
                ok = True
                inside = True
                err = math.inf
                hrho = 0.0
                if explicit:
                    err, hrho, inside = tsit5.step(t, h, y, f0, kx, ytmp, ynew, p, lim, tab, tseg, act, frz, imp,
                                                   atol_x, rtol_x, atol_s, slope, n_err, stats)
                else:
                    inv_hg = 1.0 / (h * _GAMMA)
                    hg = h * _GAMMA
                    for a in range(ni):
                        ia = imp[a]
                        for b in range(ni):
                            g[a, b] = -jfull[ia, imp[b]]
                        g[a, a] += inv_hg
                    ok = invert_scaled(g, dsc, rdsc, ginv, piv, dinv)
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
                                if not problem_in_domain(ytmp, p, lim, True):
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
                        inside = problem_in_domain(ynew, p, lim, False)
                    if ok and inside:
                        problem_atol(y, ynew, p, atol, rtol, False, atol_s)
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
                    h_step = h
                    tnew = t + h if t + h < tb else tb
                    if explicit:
                        if io < n_out and t_out[io] <= tnew:
                            tsit5.dense_coefficients(kx, act, cf)
                            io = tsit5.emit(io, t_out, t, h, y, cf, act, tnew, y_out)
                        for a in range(act.size):
                            i = act[a]
                            slope[i] = kx[6, i]
                            f0[i] = kx[6, i]  # first same as last
                        stats[6] += 1
                    else:
                        io = _emit(io, t_out, t, h, y, ynew, cf, tnew, y_out)
                        inv_h = 1.0 / h
                        for i in range(n):
                            slope[i] = (ynew[i] - y[i] - cf[0, i] - cf[1, i]) * inv_h
                    for i in range(n):
                        y[i] = ynew[i]
                        ytmp[i] = ynew[i]
                    t = tnew
                    stats[0] += 1
                    e_c = max(err, 1e-10)
                    if explicit:
                        fac = min(_FAC_MAX_EXPLICIT, max(_FAC_MIN, _SAFETY * e_c ** -0.2))
                    else:
                        # step control with Gustafsson's predictive correction, as in Hairer's RODAS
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
                    h_rej = 0.0
                    if method == AUTO:
                        if explicit:
                            # limited by stability rather than accuracy, or steps so short
                            # that Rodas4's were cheaper per unit time, repeatedly: switch
                            n_phase += 1
                            floor = problem_near_floor(y, p, lim)
                            if floor:
                                n_stiff = _TO_IMPLICIT  # a cavitation phase: Rodas4 at once
                                n_calm = 0
                            elif hrho > _STIFF_HRHO or h_step * _COST_RATIO < h_implicit:
                                n_stiff += 1
                                n_calm = 0
                            else:
                                n_calm += 1
                                if n_calm >= _CALM_RESET:
                                    n_stiff = 0
                            if n_stiff >= _TO_IMPLICIT:
                                explicit = False
                                n_stiff = 0
                                n_calm = 0
                                h_prev = 0.0
                                stats[7] += 1
                                # an explicit phase that did not last: ask longer calm next time
                                if floor:
                                    pass  # not a failed guess of stiffness: no longer calm asked
                                elif n_phase < 4 * _TO_IMPLICIT:
                                    need_calm = min(2 * need_calm, 64 * _TO_EXPLICIT)
                                else:
                                    need_calm = _TO_EXPLICIT
                        else:
                            # Rodas4's next step would be within reach of Tsit5's stability
                            # (within a factor its lower cost per step pays for): explicit
                            if h * rho < _CALM_HRHO and not problem_near_floor(y, p, lim):
                                n_calm += 1
                            else:
                                n_calm = 0
                            if n_calm >= need_calm:
                                explicit = True
                                n_calm = 0
                                n_stiff = 0
                                n_phase = 0
                                h_implicit = h
                                if rho > 0.0:
                                    h = min(h, _SWITCH_HRHO / rho)
                                stats[7] += 1
                else:
                    stats[1] += 1
                    if not inside:
                        stats[5] += 1
                        fac = _FAC_DOMAIN
                    elif ok and math.isfinite(err):
                        fac = max(_FAC_MIN, _SAFETY * err ** (-0.2 if explicit else -0.25))
                        if 0.0 < h < h_rej and 1.0 < err < err_rej:
                            q_obs = math.log(err_rej / err) / math.log(h_rej / h)
                            q_obs = min(5.0 if explicit else 4.0, max(1.0, q_obs))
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
def integrate_batch(ps, tab, y0s, t_out, bounds, imps, n_imp, exls, n_exl, rtol, atols, scales, h_init,
                    h_max, max_steps, order, y_outs, statuses, t_lasts, y_lasts, stats, method=RODAS4):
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
            h_init, h_max, max_steps, y_outs[b], True, method,
        )
        statuses[b] = st
        t_lasts[b] = tl
        y_lasts[b, :] = yl
        stats[b, :] = sts
