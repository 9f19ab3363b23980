"""Small dense linear algebra for the compiled core: the integrators and the rest-state Newton
(a few to a few tens of unknowns).

LAPACK's call overhead exceeds the work at these sizes, so the loops are written
out and compiled with the integrator.
"""

from __future__ import annotations

import math

from numba import njit

from .jitcache import ensure_consistent

# before any compiled function loads from numba's cache: a cache written from other sources goes
ensure_consistent()

# no "reassoc": sums are then evaluated in source order in every compiled
# specialisation, so a run inside simulate_batch gives bit-for-bit what simulate()
# gives (sweeps compare and resume tables exactly); no "nnan"/"ninf", so the
# non-finite checks stay
_FAST = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract", "arcp", "nsz"}}


@njit(**_FAST)
def lu_factor(a, piv, dinv):
    """In-place LU factorisation with partial pivoting; False if singular.

    ``dinv`` receives the reciprocals of the pivots, so that the solves multiply
    instead of divide.
    """
    n = a.shape[0]
    for k in range(n):
        m = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                m = i
        piv[k] = m
        if big == 0.0 or not math.isfinite(big):
            return False
        if m != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[m, j]
                a[m, j] = tmp
        inv = 1.0 / a[k, k]
        dinv[k] = inv
        for i in range(k + 1, n):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True


@njit(**_FAST)
def lu_solve(a, piv, dinv, b):
    """Solve ``a x = b`` in place in ``b`` from the factors of :func:`lu_factor`."""
    n = a.shape[0]
    for k in range(n):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s * dinv[i]


@njit(**_FAST)
def invert_scaled(g, d, rd, inv, piv, dinv):
    """``inv = g^-1`` from the LU factors of the equilibrated matrix; False if singular.

    The factorisation (:func:`lu_factor`, partial pivoting) runs on ``D^-1 g D``
    (``d``: typical size of each unknown, ``rd = 1/d``), so that pivots are chosen
    among commensurate numbers although the rows mix pascals, metres and square
    metres. The inverse then follows by forward and backward substitution applied
    to all columns at once, as whole-row updates that skip the zero entries of the
    (sparse) factors. ``g`` is overwritten by the factors; ``piv`` and ``dinv`` are
    scratch of length n.
    """
    n = g.shape[0]
    for a in range(n):
        ra = rd[a]
        for b in range(n):
            g[a, b] *= d[b] * ra
            inv[a, b] = 0.0
        inv[a, a] = 1.0
    if not lu_factor(g, piv, dinv):
        return False
    for k in range(n):
        m = piv[k]
        if m != k:
            for c in range(n):
                tmp = inv[k, c]
                inv[k, c] = inv[m, c]
                inv[m, c] = tmp
    for i in range(1, n):
        for j in range(i):
            f = g[i, j]
            if f != 0.0:
                for c in range(n):
                    inv[i, c] -= f * inv[j, c]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            f = g[i, j]
            if f != 0.0:
                for c in range(n):
                    inv[i, c] -= f * inv[j, c]
        di = dinv[i]
        for c in range(n):
            inv[i, c] *= di
    for a in range(n):
        da = d[a]
        for b in range(n):
            inv[a, b] *= da * rd[b]
    return True
