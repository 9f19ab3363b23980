"""Tsitouras 5(4): the explicit pair the integrator uses where the problem is not stiff.

Ch. Tsitouras, "Runge-Kutta pairs of order 5(4) satisfying only the first column
simplifying assumption", Computers & Mathematics with Applications 62 (2011) 770-775.
Seven stages, the last one at the new point (first same as last: it is the next
step's first), an embedded order-4 solution for the error estimate and a continuous
extension of order 4 from the same stages, with the slopes ``f(y0)`` and ``f(y1)`` at its
ends (C1 across steps).

Its stability region reaches 3.5 along the negative real axis (:data:`STABILITY_RADIUS`
3.2 is used, a little inside it to cover complex eigenvalues up to about 15 degrees
from the imaginary axis). A step whose ``h rho(J)`` lies beyond it is limited by
stability, not accuracy: the integrator then switches to Rodas4
(:mod:`hydroact.solver.rodas`). The estimate of ``rho`` comes free from the two
stages at ``t + h`` (Hairer, Norsett & Wanner, *Solving ODEs I*, Sec. IV.10 of vol. II:
``|f(y7) - f(y6)| / |y7 - y6|``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .problems import problem_atol, problem_in_domain, problem_rhs

_FAST = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}

STABILITY_RADIUS = 3.2

# Butcher tableau, rows of A below the diagonal (the seventh row is b: first same as last)
C = np.array([0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0])
A = np.array([
    0.161,
    -0.008480655492356989, 0.335480655492357,
    2.8971530571054935, -6.359448489975075, 4.3622954328695815,
    5.325864828439257, -11.748883564062828, 7.4955393428898365, -0.09249506636175525,
    5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401, -0.028269050394068383,
])
B = np.array([0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742, -3.290069515436081,
              2.324710524099774, 0.0])
# b - b_hat: the error estimate (order 5 minus the embedded order 4)
E = B - np.array([0.09468075576583945807, 0.009183565540343253097, 0.4877705284247615708, 1.234297566930478986,
                  -2.707712349983525455, 1.866628418170587036, 1.0 / 66.0])


def _dense_polynomials() -> np.ndarray:
    """Coefficients of theta^1..theta^4 of the extension's weights b_i(theta), shape (4, 7).

    From the factored forms of Tsitouras (2011); b_i(1) = b_i, b_i'(0) = [i = 1] and
    b_i'(1) = [i = 7] (checked in tests/test_solver_methods.py).
    """
    roots = [
        (-1.0530884977290216, [0.0, 1.3299890189751412], [1.4364028541716351, 0.7139816917074209]),
        (0.1017, [0.0, 0.0], [2.1966568338249754, 1.2949852507374631]),
        (2.490627285651252793, [0.0, 0.0], [2.38535645472061657, 1.57803468208092486]),
        (-16.54810288924490272, [0.0, 0.0, 1.21712927295533244, 0.61620406037800089], None),
        (47.37952196281928122, [0.0, 0.0, 1.203071208372362603, 0.658047292653547382], None),
        (-34.87065786149660974, [0.0, 0.0, 1.2, 2.0 / 3.0], None),
        (2.5, [0.0, 0.0, 1.0, 0.6], None),
    ]
    out = np.zeros((4, 7))
    for i, (lead, rts, quad) in enumerate(roots):
        poly = np.polynomial.Polynomial([lead])
        for r in rts:
            poly = poly * np.polynomial.Polynomial([-r, 1.0])
        if quad is not None:  # t^2 - q0 t + q1
            poly = poly * np.polynomial.Polynomial([quad[1], -quad[0], 1.0])
        coef = np.zeros(5)
        coef[: poly.coef.size] = poly.coef
        out[:, i] = coef[1:]
    return out


DENSE = _dense_polynomials()


@njit(inline="always", **_FAST)
def attempt(t, h, y, k, ytmp, ynew, p, lim, tab, t_seg, frz, stats):
    """One Tsit5 step ``t -> t + h`` from ``y`` with ``k[0] = f(t, y)``; False if it left the domain.

    Fills ``k[1..6]`` (``k[6] = f(t + h, ynew)``, the next step's ``k[0]``) and ``ynew``.
    The stage sums run densely over all states (contiguous rows, vectorised); the
    frozen states ``frz`` get ``k = 0``, so they stay at their values. ``ytmp`` is
    left holding the argument of stage 6 (at ``t + h``), for the stiffness estimate.
    A stage or result outside the physical domain stops the step at once (False).
    """
    n = y.size
    for st in range(1, 7):
        base = st * (st - 1) // 2
        last = st == 6
        target = ynew if last else ytmp
        for i in range(n):
            target[i] = 0.0
        for j in range(st):
            aj = h * (B[j] if last else A[base + j])
            for i in range(n):
                target[i] += aj * k[j, i]
        for i in range(n):
            target[i] += y[i]
        if not problem_in_domain(target, p, lim, not last):
            return False
        problem_rhs(t + C[st] * h, target, p, tab, t_seg, k[st])
        for i in frz:
            k[st, i] = 0.0
        stats[2] += 1
    return True


@njit(inline="always", **_FAST)
def error_and_stiffness(h, y, ynew, k, ytmp, act, imp, atol_s, rtol, slope, n_err):
    """Error norm of the step (with the extension's start-slope check) and ``h rho`` estimate.

    ``slope`` is the end slope of the previous step's continuous extension; this
    step's extension starts along ``k[0]``, so a mismatch (after a switch from
    Rodas4) moves the middle of the step by about ``h |k0 - slope| / 8``.
    """
    err = 0.0
    err_d = 0.0
    for a in range(act.size):
        i = act[a]
        sc = atol_s[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        acc = 0.0
        for j in range(7):
            acc += E[j] * k[j, i]
        e = h * acc / sc
        err += e * e
        e = h * (k[0, i] - slope[i]) / (8.0 * sc)
        err_d += e * e
    err = math.sqrt(max(err, err_d) / n_err)
    num = 0.0
    den = 0.0
    for a in range(imp.size):
        i = imp[a]
        sc = atol_s[i] + rtol * abs(ynew[i])
        dk = (k[6, i] - k[5, i]) / sc
        dy = (ynew[i] - ytmp[i]) / sc
        num += dk * dk
        den += dy * dy
    hrho = h * math.sqrt(num / den) if den > 0.0 else 0.0
    return err, hrho


@njit(**_FAST)
def dense_coefficients(k, act, cf):
    """``cf[m, i] = sum_j DENSE[m, j] k[j, i]`` (m = 0..3: theta^1..theta^4) over the active states."""
    for a in range(act.size):
        i = act[a]
        for m in range(4):
            acc = 0.0
            for j in range(7):
                acc += DENSE[m, j] * k[j, i]
            cf[m, i] = acc


@njit(**_FAST)
def emit(io, t_out, t0, h, y0, cf, act, t_end, y_out):
    """Write the outputs in ``(t0, t_end]`` of the step from its continuous extension; next output index.

    ``y(t0 + s h) = y0 + h s (c0 + s (c1 + s (c2 + s c3)))`` (:func:`dense_coefficients`);
    frozen states keep ``y0``.
    """
    n_out = t_out.size
    n = y0.size
    while io < n_out and t_out[io] <= t_end:
        s = (t_out[io] - t0) / h
        hs = h * s
        row = y_out[io]
        for i in range(n):
            row[i] = y0[i]
        for a in range(act.size):
            i = act[a]
            row[i] = y0[i] + hs * (cf[0, i] + s * (cf[1, i] + s * (cf[2, i] + s * cf[3, i])))
        io += 1
    return io


@njit(**_FAST)
def step(t, h, y, f0, k, ytmp, ynew, p, lim, tab, t_seg, act, frz, imp, atol, rtol, atol_s, slope, n_err, stats):
    """One Tsit5 step with its error norm: ``(err, h rho, inside)``.

    ``err`` is inf when the step left the physical domain (``inside`` False) or
    produced a non-finite value; ``atol_s`` receives the step's absolute tolerances
    (:func:`hydroact.solver.problems.problem_atol`).
    """
    for i in range(y.size):
        k[0, i] = f0[i]
    for i in frz:
        k[0, i] = 0.0
    if not attempt(t, h, y, k, ytmp, ynew, p, lim, tab, t_seg, frz, stats):
        return math.inf, 0.0, False
    problem_atol(y, ynew, p, atol, rtol, True, atol_s)
    err, hrho = error_and_stiffness(h, y, ynew, k, ytmp, act, imp, atol_s, rtol, slope, n_err)
    return (err if math.isfinite(err) else math.inf), hrho, True
