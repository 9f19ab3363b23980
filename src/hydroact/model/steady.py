"""Compiled search for the actuator's rest state: every rate zero at the initial commands.

Why not Newton on ``dy/dt = 0`` as it stands: near the cavitation floor a chamber's
capacitance grows without bound, so ``dp/dt`` vanishes there whatever the flows do,
and a root finder can settle on such a false "equilibrium" at a negative pressure.
The residual here is written in the units of the balances themselves, each row
divided by a typical size of its terms:

- chamber rows: the net inflow ``C dp/dt`` [m^3/s] over the valve's full flow,
- the piston row: the net force ``(M_p + M_L) dv/dt`` [N] over the stall force,
- accumulator rows: velocity, and net force over the full-pressure force,
- valve rows: ``command - opening`` over the valve's range,
- the integrator row: the position error over the stroke,

and the search stays inside the physical box (chamber pressures between the lowest
return and the highest supply pressure, the piston inside its stroke, valves inside
their range). Newton's method with a backtracking line search comes first; when it
stalls, a Newton homotopy ``r(y) - (1 - lam) r(y_0) = 0`` follows the root from the
start point as ``lam`` runs from 0 to 1.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..linalg import lu_factor, lu_solve
from .hardware import rest_flow_factors, rest_flow_rows, rest_sync
from .hardware_jacobian import rest_chain
from .jacobian import actuator_jacobian
from .layout import (
    K_ML,
    K_MP,
    K_PR1,
    K_PR2,
    K_PS1,
    K_PS2,
    K_SVORDER,
    K_SVTAU,
    K_SVWN,
    N_OUTPUTS_MAX,
    P1,
    P2,
    U0,
    UD0,
    V,
    Z,
)
from .rhs import chamber_capacitances, evaluate, rhs

# error_model "numpy": a division by zero gives inf/nan, caught by the finiteness checks.
# Only non-inlined model functions are called from here: inlining rhs.py's
# inline="always" helpers into this module changed how numba later compiled the
# analytic Jacobian (its derivative then differed from rhs() in the last bit).
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

CONVERGED = 0
STALLED = 1
SINGULAR = 2
NOT_FINITE = 3


@njit(**_JIT)
def rest_residual(y, p, tab, free, row, dy, r):
    """Balance residuals of the free states at ``y``; returns the largest magnitude.

    ``row[a]`` turns the rate of state ``free[a]`` into its dimensionless balance
    residual; chamber rows are first multiplied by the chamber's capacitance at
    ``y``, so they measure net flow whatever the cavitation factor (the hardware's node
    pressures likewise: :func:`hydroact.model.hardware.rest_flow_factors`).
    """
    rest_sync(y, p)
    rhs(-1.0, y, p, tab, -1.0, dy)
    rest_flow_factors(y, p, dy)
    c1, c2 = chamber_capacitances(y, p)
    worst = 0.0
    for a in range(free.size):
        k = free[a]
        v = dy[k]
        if k == P1:
            v *= c1
        elif k == P2:
            v *= c2
        r[a] = v * row[a]
        if not np.isfinite(r[a]):
            return np.inf
        worst = max(worst, abs(r[a]))
    return worst


@njit(**_JIT)
def _project(y, free, lo, hi):
    for a in range(free.size):
        k = free[a]
        y[k] = min(max(y[k], lo[a]), hi[a])


@njit(**_JIT)
def _shifted_norm(r, shift, lam_rest):
    s = 0.0
    for a in range(r.size):
        d = r[a] - lam_rest * shift[a]
        s += d * d
    return s


@njit(**_JIT)
def _jacobian(y, p, tab, free, row, scale, jac, work, dy, js):
    """Jacobian of the scaled residual in the scaled free states, from the analytic model Jacobian.

    Chamber rows carry the capacitance factor of :func:`rest_residual`; the term from
    the capacitance's own change, ``dC/dy dp/dt``, vanishes at the root and is left out.
    """
    rest_sync(y, p)
    actuator_jacobian(-1.0, y, p, tab, -1.0, jac, work, dy)
    rest_chain(y, p, jac)
    rest_flow_rows(y, p, jac)
    c1, c2 = chamber_capacitances(y, p)
    m = free.size
    for a in range(m):
        k = free[a]
        f = row[a] * (c1 if k == P1 else (c2 if k == P2 else 1.0))
        for b in range(m):
            js[a, b] = f * jac[k, free[b]] * scale[free[b]]


@njit(**_JIT)
def newton(y, p, tab, free, row, scale, lo, hi, shift, lam_rest, tol, max_iter):
    """Damped, projected Newton on ``r(y) - lam_rest * shift = 0``; ``y`` is updated in place.

    Returns ``(status, largest |r - lam_rest shift|, iterations)``.
    """
    n = y.size
    m = free.size
    dy = np.empty(n)
    r = np.empty(m)
    r_try = np.empty(m)
    y_try = y.copy()
    js = np.empty((m, m))
    jac = np.zeros((n, n))
    work = np.zeros(max(64, 2 * n))
    dyj = np.empty(n)
    piv = np.zeros(m, dtype=np.int64)
    dinv = np.empty(m)
    dz = np.empty(m)
    if rest_residual(y, p, tab, free, row, dy, r) == np.inf:
        return NOT_FINITE, np.inf, 0
    merit = _shifted_norm(r, shift, lam_rest)
    for it in range(max_iter):
        worst = 0.0
        for a in range(m):
            worst = max(worst, abs(r[a] - lam_rest * shift[a]))
        if worst <= tol:
            return CONVERGED, worst, it
        _jacobian(y, p, tab, free, row, scale, jac, work, dyj, js)
        # small dense system: our own LU, no BLAS call (its thread pool would then
        # spin beside a parallel sweep)
        if not lu_factor(js, piv, dinv):
            return SINGULAR, worst, it
        for a in range(m):
            dz[a] = -(r[a] - lam_rest * shift[a])
        lu_solve(js, piv, dinv, dz)
        # fraction to the boundary: a step that would leave the box is shortened to stop
        # short of it, so iterates stay inside (on a bound the valve laws degenerate)
        lam = 1.0
        for a in range(m):
            k = free[a]
            step = dz[a] * scale[k]
            if step > 0.0 and y[k] + step > hi[a]:
                lam = min(lam, 0.995 * (hi[a] - y[k]) / step)
            elif step < 0.0 and y[k] + step < lo[a]:
                lam = min(lam, 0.995 * (lo[a] - y[k]) / step)
        lam = max(lam, 1e-12)
        improved = False
        for _ls in range(40):
            for i in range(n):
                y_try[i] = y[i]
            for a in range(m):
                y_try[free[a]] = y[free[a]] + lam * dz[a] * scale[free[a]]
            _project(y_try, free, lo, hi)
            res_try = rest_residual(y_try, p, tab, free, row, dy, r_try)
            if res_try < np.inf:
                merit_try = _shifted_norm(r_try, shift, lam_rest)
                if merit_try < merit:
                    improved = True
                    break
            lam *= 0.5
        if not improved:
            return STALLED, worst, it
        for i in range(n):
            y[i] = y_try[i]
        for a in range(m):
            r[a] = r_try[a]
        merit = merit_try
    worst = 0.0
    for a in range(m):
        worst = max(worst, abs(r[a] - lam_rest * shift[a]))
    return (CONVERGED if worst <= tol else STALLED), worst, max_iter


@njit(**_JIT)
def solve_rest(p, tab, guess, free, row, scale, lo, hi, tol):
    """Rest state from ``guess`` (valve channels set to their commands first): Newton, then
    a Newton homotopy if Newton stalls.

    Returns ``(status, y, largest scaled residual, method)`` with ``method`` 0 for
    Newton, 1 for the homotopy.
    """
    m = free.size
    zero = np.zeros(m)
    y = guess.copy()
    _project(y, free, lo, hi)
    # valve channels at their commands (a body at rest has reached them)
    _at_rest(y, p, tab, np.empty(y.size), np.empty(N_OUTPUTS_MAX))
    guess = y.copy()
    status, worst, _ = newton(y, p, tab, free, row, scale, lo, hi, zero, 0.0, tol, 60)
    if status == CONVERGED:
        return status, y, worst, 0
    # homotopy from the guess: at lam = 0 the guess itself is the root
    y = guess.copy()
    _project(y, free, lo, hi)
    dy = np.empty(y.size)
    shift = np.empty(m)
    if rest_residual(y, p, tab, free, row, dy, shift) == np.inf:
        return NOT_FINITE, y, np.inf, 1
    lam = 0.0
    dlam = 0.05
    y_keep = y.copy()
    while lam < 1.0:
        target = min(1.0, lam + dlam)
        for i in range(y.size):
            y_keep[i] = y[i]
        st, _, iters = newton(y, p, tab, free, row, scale, lo, hi, shift, 1.0 - target, 1e-9, 12)
        if st == CONVERGED:
            lam = target
            if iters <= 4:
                dlam = min(2.0 * dlam, 0.25)
        else:
            for i in range(y.size):
                y[i] = y_keep[i]
            dlam *= 0.25
            if dlam < 1e-6:
                return STALLED, y, np.inf, 1
    status, worst, _ = newton(y, p, tab, free, row, scale, lo, hi, zero, 0.0, tol, 60)
    return status, y, worst, 1


# --- bracketing search -----------------------------------------------------------------
# Newton's method can stall where the flow balances are nearly flat (a closed valve
# with tiny leakage, a flow-matched law whose outflow ignores its own pressure) or
# have kinks (edges, saturation). At rest every balance is monotone in its own
# variable, so nested bracketed root finding always converges:
#   inner:  p1 from chamber 1's flow balance for given p2 (net inflow falls as p1 rises),
#   middle: p2 from chamber 2's balance with p1 = p1(p2),
#   outer:  the piston position x (or, with integral action, the integrator state z)
#           from the force balance, which falls as x rises (the controller opens the
#           valve the other way).


@njit(**_JIT)
def _at_rest(y, p, tab, dy, out):
    """Valve channels at their commands for the state ``y``; returns ``(n1, n2, net force)``."""
    for i in range(4):
        y[U0 + i] = 0.0
        y[UD0 + i] = 0.0
    evaluate(-1.0, y, p, tab, -1.0, dy, out, False)
    if p[K_SVORDER] > 1.5:
        wn2 = p[K_SVWN] * p[K_SVWN]
        for i in range(4):
            y[U0 + i] = dy[UD0 + i] / wn2
    else:
        for i in range(4):
            y[U0 + i] = dy[U0 + i] * p[K_SVTAU]
    rest_sync(y, p)
    evaluate(-1.0, y, p, tab, -1.0, dy, out, False)
    c1, c2 = chamber_capacitances(y, p)
    # at rest (v = 0, accumulators still) each chamber's capacitance times its rate is its net inflow
    return c1 * dy[P1], c2 * dy[P2], dy[V] * (p[K_MP] + p[K_ML])


@njit(inline="always", **_JIT)
def _illinois_next(a, b, fa, fb, it):
    """Next trial point on ``[a, b]``: false position, every fourth step a bisection."""
    x = (a * fb - b * fa) / (fb - fa) if fa != fb else 0.5 * (a + b)
    if not (a < x < b) or it % 4 == 3:
        x = 0.5 * (a + b)
    return x


@njit(inline="always", **_JIT)
def _illinois_keep(x, fx, a, b, fa, fb, side):
    """Bracket update for a decreasing function (``fa >= 0 >= fb``) after ``fx = f(x)``.

    Illinois rule: an end kept twice in a row has its value halved, so false position
    does not creep from one side.
    """
    if fx > 0.0:
        return x, b, fx, (0.5 * fb if side == 1 else fb), 1
    return a, x, (0.5 * fa if side == -1 else fa), fx, -1


@njit(**_JIT)
def _n1_at(v, y, p, tab, dy, out):
    y[P1] = v
    n1, _, _ = _at_rest(y, p, tab, dy, out)
    return n1


@njit(**_JIT)
def _p1_of(y, p, tab, dy, out, ptol):
    """Chamber 1's rest pressure for the other states of ``y`` (sets ``y[P1]``)."""
    a = min(p[K_PR1], y[P2]) - 1.0
    b = max(p[K_PS1], y[P2]) + 1.0
    fa = _n1_at(a, y, p, tab, dy, out)
    fb = _n1_at(b, y, p, tab, dy, out)
    side = 0
    it = 0
    while b - a > ptol and fa > 0.0 > fb and it < 300:
        x = _illinois_next(a, b, fa, fb, it)
        it += 1
        a, b, fa, fb, side = _illinois_keep(x, _n1_at(x, y, p, tab, dy, out), a, b, fa, fb, side)
    y[P1] = a if fa <= 0.0 else (b if fb >= 0.0 else 0.5 * (a + b))
    return y[P1]


@njit(**_JIT)
def _n2_at(v, y, p, tab, dy, out, ptol):
    y[P2] = v
    _p1_of(y, p, tab, dy, out, ptol)
    _, n2, _ = _at_rest(y, p, tab, dy, out)
    return n2


@njit(**_JIT)
def _p2_of(y, p, tab, dy, out, ptol):
    """Both rest pressures for the other states of ``y`` (sets ``y[P1]``, ``y[P2]``)."""
    a = min(p[K_PR1], p[K_PR2]) - 1.0
    b = max(p[K_PS1], p[K_PS2]) + 1.0
    fa = _n2_at(a, y, p, tab, dy, out, ptol)
    fb = _n2_at(b, y, p, tab, dy, out, ptol)
    side = 0
    it = 0
    while b - a > ptol and fa > 0.0 > fb and it < 300:
        x = _illinois_next(a, b, fa, fb, it)
        it += 1
        a, b, fa, fb, side = _illinois_keep(x, _n2_at(x, y, p, tab, dy, out, ptol), a, b, fa, fb, side)
    _n2_at(a if fa <= 0.0 else (b if fb >= 0.0 else 0.5 * (a + b)), y, p, tab, dy, out, ptol)


@njit(**_JIT)
def _force_at(v, k, sign, y, p, tab, dy, out, ptol):
    y[k] = v
    _p2_of(y, p, tab, dy, out, ptol)
    _, _, f = _at_rest(y, p, tab, dy, out)
    return sign * f


@njit(**_JIT)
def bracket_rest(p, tab, guess, outer, lo, hi):
    """Rest state by nested bracketing; ``outer`` is the state the force balance fixes
    (``X``, or ``Z`` with integral action, ``x`` then held at ``guess[X]``).

    Returns ``(found, y)``; ``found`` is False when the force balance has no sign change
    on ``[lo, hi]`` (no rest state there).
    """
    y = guess.copy()
    y[V] = 0.0
    dy = np.empty(y.size)
    out = np.empty(N_OUTPUTS_MAX)
    ptol = 1e-7
    # the net force falls as x rises (the controller opens the valve the other way) and
    # rises with the integrator state
    sign = -1.0 if outer == Z else 1.0
    a, b = lo, hi
    fa = _force_at(a, outer, sign, y, p, tab, dy, out, ptol)
    fb = _force_at(b, outer, sign, y, p, tab, dy, out, ptol)
    if not (fa >= 0.0 >= fb):
        return False, y
    xtol = 1e-15 * max(abs(lo), abs(hi), 1e-3)
    side = 0
    it = 0
    while b - a > xtol and fa > 0.0 > fb and it < 300:
        x = _illinois_next(a, b, fa, fb, it)
        it += 1
        a, b, fa, fb, side = _illinois_keep(x, _force_at(x, outer, sign, y, p, tab, dy, out, ptol),
                                            a, b, fa, fb, side)
    _force_at(a if fa <= 0.0 else (b if fb >= 0.0 else 0.5 * (a + b)), outer, sign, y, p, tab, dy, out, ptol)
    return True, y
