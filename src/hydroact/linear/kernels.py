"""Compiled kernels of the linear analysis: corner-aware partials and the batched stability scan.

:func:`corner_partials` is the one implementation of how the linear model treats
corners of the valve characteristics (see :mod:`hydroact.linear.statespace`); both
the single-point models and the batched scan (:func:`stability_batch`) call it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..model.control_laws import KIND_FIXED_AREA
from ..model.jacobian import linear_partials
from ..model.layout import (
    K_ALEAK,
    K_AMAX0,
    K_CTRL,
    K_CTRL_KIND,
    K_LAP0,
    K_PVAP,
    K_W1,
    K_W2,
    K_XSMAX,
    N_OUTPUTS,
    O_U,
    P1,
    P2,
    U0,
    X,
    Z,
)
from ..model.rhs import evaluate
from ..model.steady import CONVERGED, solve_rest

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: A valve is at its null when its metering opening is within this many leakage areas of closed.
NULL_BAND_LEAKS = 10.0
# beyond the Jacobian's own 1e-7 difference of the area law, so each side stays on its branch
DU_SIDE = 2e-7
CORNER_NONE = 0
CORNER_SPOOL = 1
CORNER_INDEPENDENT = 2
# stability_batch status codes
OK = 0
NEWTON_FAILED = 1
BELOW_VAPOUR = 2


@njit(**_JIT)
def _one_side(t, y, p, tab, t_seg, jac, bu, kfb, dfl, darea):
    n = y.size
    work = np.zeros(32)
    dy = np.empty(n)
    dfe = linear_partials(t, y, p, tab, t_seg, jac, work, dy, bu, kfb, dfl)
    for k in range(4):
        darea[k] = work[k]
    return dfe, -jac[Z, X]


@njit(**_JIT)
def corner_partials(t, y, p, tab, t_seg, jac, bu, kfb, dfl, darea):
    """Partials of :func:`hydroact.model.jacobian.linear_partials`, averaged across a valve corner.

    Fills ``jac``, ``bu``, ``kfb``, ``dfl`` (length-25 vectors) and ``darea`` (4).
    Returns ``(dF_load/dF_ext, dz/dx_command, corner code)``.
    """
    leak = p[K_ALEAK]
    n = y.size
    ys = y.copy()
    tab2 = tab.copy()
    code = CORNER_NONE
    d = 0.0
    if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA:
        w = min(p[K_W1], p[K_W2])
        band = max(NULL_BAND_LEAKS * leak / w, 1e-12 * p[K_XSMAX])
        xs = y[U0]
        for k in (p[K_LAP0], -p[K_LAP0 + 1], -p[K_LAP0 + 2], p[K_LAP0 + 3]):
            if abs(xs - k) <= band:
                code = CORNER_SPOOL
                d = 1e-6 * band
                ys[U0] = k + d
                break
    else:
        dyv = np.empty(n)
        out = np.empty(N_OUTPUTS)
        evaluate(t, y, p, tab, t_seg, dyv, out, True)
        u0 = out[O_U]
        amax = max(p[K_AMAX0], p[K_AMAX0 + 1], p[K_AMAX0 + 2], p[K_AMAX0 + 3])
        band = max(NULL_BAND_LEAKS * leak / amax, 1e-9)
        kp = p[K_CTRL]
        kf = p[K_CTRL + 3]
        # a closed independent valve (channel state exactly 0) is open-able: its state is a
        # lag of a non-negative command and never goes below closed, so the slope that counts
        # is the upward one (the analytic Jacobian's one-sided derivative there is the clipped 0)
        for i in range(4):
            ys[U0 + i] = max(ys[U0 + i], 1e-300)
        if abs(u0) <= band and (kp > 0.0 or kf > 0.0):
            code = CORNER_INDEPENDENT
            d = DU_SIDE - u0
            if kp > 0.0:
                for j in range(tab.shape[1]):
                    tab2[1, j] = tab[1, j] + d / kp
            else:
                for j in range(tab.shape[1]):
                    tab2[2, j] = tab[2, j] + d / kf
    dfe, dz = _one_side(t, ys, p, tab2, t_seg, jac, bu, kfb, dfl, darea)
    if code == CORNER_NONE:
        return dfe, dz, code
    # the other side of the corner
    jac2 = np.empty_like(jac)
    bu2 = np.empty(n)
    kfb2 = np.empty(n)
    dfl2 = np.empty(n)
    da2 = np.empty(4)
    if code == CORNER_SPOOL:
        ys[U0] = ys[U0] - 2.0 * d
    else:
        shift = (-DU_SIDE - DU_SIDE)
        kp = p[K_CTRL]
        row = 1 if kp > 0.0 else 2
        gain = kp if kp > 0.0 else p[K_CTRL + 3]
        for j in range(tab.shape[1]):
            tab2[row, j] = tab2[row, j] + shift / gain
    dfe2, dz2 = _one_side(t, ys, p, tab2, t_seg, jac2, bu2, kfb2, dfl2, da2)
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.5 * (jac[i, j] + jac2[i, j])
        bu[i] = 0.5 * (bu[i] + bu2[i])
        kfb[i] = 0.5 * (kfb[i] + kfb2[i])
        dfl[i] = 0.5 * (dfl[i] + dfl2[i])
    for k in range(4):
        darea[k] = 0.5 * (darea[k] + da2[k])
    return 0.5 * (dfe + dfe2), 0.5 * (dz + dz2), code


@njit(**_JIT)
def _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, status, states,
                   max_real, min_zeta, corner):
    """Row ``r`` of :func:`stability_batch`."""
    nst = guesses.shape[1]
    p = params[r]
    tab = np.zeros((3, 1))
    tab[1, 0] = x0s[r]
    free = frees[r, :n_free[r]].copy()
    scale = scales[r]
    nf = n_free[r]
    st, y, _, _ = solve_rest(p, tab, guesses[r], free, rows[r, :nf].copy(), scale, los[r, :nf].copy(),
                             his[r, :nf].copy(), 1e-12)
    if st != CONVERGED:
        status[r] = NEWTON_FAILED
        return
    if y[P1] < p[K_PVAP] or y[P2] < p[K_PVAP]:
        status[r] = BELOW_VAPOUR
        return
    for i in range(nst):
        states[r, i] = y[i]
    jac = np.zeros((nst, nst))
    bu = np.empty(nst)
    kfb = np.empty(nst)
    dfl = np.empty(nst)
    darea = np.empty(4)
    _, _, code = corner_partials(-1.0, y, p, tab, -1.0, jac, bu, kfb, dfl, darea)
    corner[r] = code
    k = n_idx[r]
    a = np.empty((k, k), dtype=np.complex128)  # numba's real eigvals refuses complex eigenvalues
    for i in range(k):
        for j in range(k):
            a[i, j] = jac[idxs[r, i], idxs[r, j]]
    ev = np.linalg.eigvals(a)
    mr = -np.inf
    mz = np.inf
    for e in ev:
        mr = max(mr, e.real)
        mag = abs(e)
        if mag > 1e-12:
            mz = min(mz, -e.real / mag)
    max_real[r] = mr
    min_zeta[r] = mz
    status[r] = OK


@njit(parallel=True, **_JIT)
def stability_batch(params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, status, states,
                    max_real, min_zeta, corner):
    """Steady state, closed-loop Jacobian and eigenvalues of many actuators, in parallel.

    Row ``r``: parameters ``params[r]``, initial position ``x0s[r]``, Newton guess
    ``guesses[r]``, free states ``frees[r, :n_free[r]]``, scales ``scales[r]``, residual row
    factors and physical box ``rows``, ``los``, ``his`` (:func:`hydroact.model.equilibrium.residual_scales`), model
    states ``idxs[r, :n_idx[r]]``. Writes ``status`` (:data:`OK`, :data:`NEWTON_FAILED`,
    :data:`BELOW_VAPOUR`), the steady ``states``, the largest real part of the
    eigenvalues, the smallest damping ratio and the corner code.
    """
    for r in prange(params.shape[0]):
        _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, status, states,
                       max_real, min_zeta, corner)


@njit(**_JIT)
def stability_batch_serial(params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, status,
                           states, max_real, min_zeta, corner):
    """:func:`stability_batch` on one thread, row after row (no thread pool: fit for a forked process)."""
    for r in range(params.shape[0]):
        _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, status, states,
                       max_real, min_zeta, corner)
