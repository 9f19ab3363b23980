"""Compiled Newton solve of the steady state ``f(y) = 0`` with the analytic Jacobian.

The first choice of :func:`hydroact.model.assembly.steady_state`; MINPACK's hybrid
method through SciPy is the fallback when Newton does not converge.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..solver.linalg import lu_factor, lu_solve
from .jacobian import actuator_jacobian
from .rhs import rhs

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_JIT)
def _residual(y, p, tab, free, rate_scale, dy, r):
    rhs(-1.0, y, p, tab, -1.0, dy)
    worst = 0.0
    for a in range(free.size):
        r[a] = dy[free[a]] / rate_scale[a]
        if not np.isfinite(r[a]):
            return np.inf
        worst = max(worst, abs(r[a]))
    return worst


@njit(**_JIT)
def newton_steady(p, tab, guess, free, scale, rate_scale, tol, max_iter):
    """Damped Newton on the scaled free states; returns ``(converged, y, max scaled residual)``."""
    n = guess.size
    m = free.size
    y = guess.copy()
    dy = np.empty(n)
    r = np.empty(m)
    r_try = np.empty(m)
    jac = np.zeros((n, n))
    work = np.zeros(max(32, 2 * n))
    js = np.empty((m, m))
    piv = np.zeros(m, dtype=np.int64)
    dinv = np.empty(m)
    dz = np.empty(m)
    y_try = y.copy()
    res = _residual(y, p, tab, free, rate_scale, dy, r)
    for _ in range(max_iter):
        if res <= tol:
            return True, y, res
        actuator_jacobian(-1.0, y, p, tab, -1.0, jac, work, dy)
        for a in range(m):
            for b in range(m):
                js[a, b] = jac[free[a], free[b]] * scale[free[b]] / rate_scale[a]
        # small dense system: our own LU, no BLAS call (its thread pool would then
        # spin beside the integrator)
        if not lu_factor(js, piv, dinv):
            return False, y, res  # singular: let the fallback try
        for a in range(m):
            dz[a] = -r[a]
        lu_solve(js, piv, dinv, dz)
        lam = 1.0
        improved = False
        for _ls in range(30):
            for i in range(n):
                y_try[i] = y[i]
            for a in range(m):
                y_try[free[a]] = y[free[a]] + lam * dz[a] * scale[free[a]]
            res_try = _residual(y_try, p, tab, free, rate_scale, dy, r_try)
            if res_try < res:
                improved = True
                break
            lam *= 0.5
        if not improved:
            return False, y, res
        for i in range(n):
            y[i] = y_try[i]
        for a in range(m):
            r[a] = r_try[a]
        res = res_try
    return res <= tol, y, res
