"""Compiled controller laws, dispatched on the controller ``kind`` code.

Each law reads the measured signals and writes the commands of the four valve
channels (spool position [m] for fixed-area control, areas [m^2] for independent
control) and returns the integrator rate. See :mod:`hydroact.controllers` for the
equations; adding a controller means adding a branch to :func:`control_law`.
"""

from __future__ import annotations

import math

from numba import njit

from ..physics import dead_band
from .layout import K_A1, K_A2, K_AMAX0, K_CTRL, K_DEAD_BAND, K_PR1, K_PR2, K_PS1, K_PS2, K_XSMAX

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

KIND_FIXED_AREA = 0
KIND_INDEPENDENT_AREA = 1


@njit(inline="always", **_JIT)
def feedback(c, k, e, z, v, f_error, p_load):
    """Shared feedback law: saturated command ``u`` and integrator rate ``dz/dt``.

    ``c[k:]`` holds kp, ki, kd, force_gain, pressure_gain, integral_limit (an
    offset rather than a slice: no array view is made in the hot loop).
    """
    u_raw = c[k] * e + c[k + 1] * z - c[k + 2] * v + c[k + 3] * f_error - c[k + 4] * p_load
    u = min(max(u_raw, -1.0), 1.0)
    dz = e
    if (u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0):
        dz = 0.0  # conditional integration (anti-windup)
    if (z >= c[k + 5] and e > 0.0) or (z <= -c[k + 5] and e < 0.0):
        dz = 0.0
    return u, dz


@njit(inline="always", **_JIT)
def _gain(q, limit):
    """Bounded modulation factor ``min(sqrt(q), limit)`` for a drop ratio ``q``."""
    if not q > 0.0:
        return 0.0
    return min(math.sqrt(q), limit)


@njit(inline="always", **_JIT)
def _ratio(num, den, limit):
    """Drop ratio num/den with the denominator kept at or above ``num / limit^2``.

    So the gain reaches its bound continuously as ``den`` falls to zero and stays there
    for a reversed drop. (No floor in pascals: the ratio must not depend on units.)
    """
    if not num > 0.0:
        return 0.0
    return num / max(den, num / (limit * limit))


@njit(inline="always", **_JIT)
def independent_areas(u, p1, p2, p):
    """Area commands (s1, r1, s2, r2) of the four valves under independent area control."""
    law = int(p[K_CTRL + 6])
    limit = p[K_CTRL + 7]
    frac = p[K_CTRL + 8]
    amax_s1 = p[K_AMAX0]
    amax_r1 = p[K_AMAX0 + 1]
    amax_s2 = p[K_AMAX0 + 2]
    amax_r2 = p[K_AMAX0 + 3]
    mag = abs(u)
    if u >= 0.0:
        # extend: supply 1 in, return 2 out
        dp_s = p[K_PS1] - p1
        dp_r = p2 - p[K_PR2]
        r = p[K_A2] / p[K_A1]
        dp0 = frac * (p[K_PS1] - p[K_PR2])
        amax_s, amax_r = amax_s1, amax_r2
    else:
        dp_s = p[K_PS2] - p2
        dp_r = p1 - p[K_PR1]
        r = p[K_A1] / p[K_A2]
        dp0 = frac * (p[K_PS2] - p[K_PR1])
        amax_s, amax_r = amax_s2, amax_r1
    if law == 0:  # pressure compensated
        a_s = mag * amax_s * _gain(_ratio(dp0, dp_s, limit), limit)
        a_r = mag * amax_s * r * _gain(_ratio(dp0, dp_r, limit), limit)
    elif law == 1:  # flow matched
        a_s = mag * amax_s
        a_r = a_s * r * _gain(_ratio(dp_s, dp_r, limit), limit)
    else:  # proportional
        a_s = mag * amax_s
        a_r = mag * amax_r
    a_s = min(a_s, amax_s)
    a_r = min(a_r, amax_r)
    if u >= 0.0:
        return a_s, 0.0, 0.0, a_r
    return 0.0, a_r, a_s, 0.0


@njit(inline="always", **_JIT)
def control_law(kind, x_d, f_d, x, v, p1, p2, f_load, f_hyd, z, p, ext):
    """Commands for controller ``kind``: ``(u, dz/dt, c_s1, c_r1, c_s2, c_r2)``.

    Channel commands are the spool position [m] (the same for all four channels)
    under fixed-area control, and the four areas [m^2] under independent control; a
    valve dead band (:func:`hydroact.physics.dead_band`) acts between ``u`` and them (``ext``, a
    constant where inlined: whether the configuration may have one, see :mod:`hydroact.model.blocks`).
    """
    e = x_d - x
    p_load = f_hyd / p[K_A1]
    u, dz = feedback(p, K_CTRL, e, z, v, f_d - f_load, p_load)
    ud = dead_band(u, p[K_DEAD_BAND]) if ext and p[K_DEAD_BAND] > 0.0 else u  # the valve's, after the law
    if kind == KIND_FIXED_AREA:
        xs = ud * p[K_XSMAX]
        return u, dz, xs, xs, xs, xs
    if kind == KIND_INDEPENDENT_AREA:
        c0, c1, c2, c3 = independent_areas(ud, p1, p2, p)
        return u, dz, c0, c1, c2, c3
    return u, dz, math.nan, math.nan, math.nan, math.nan  # unknown controller: fail loudly
