"""Component laws of the generic actuator, in plain Python floats.

Written from the documented equations (docs/model.md and the docstrings of
``hydroact.physics`` and ``hydroact.controllers``), not from hydroact's code, and
importing nothing from hydroact. Units are SI; pressures absolute.
"""

from __future__ import annotations

import math

#: lower bound of the cavitation factor below the vapour pressure (documented: "Factor in
#: [1e-9, 1]"); only trial stages of an integrator go there
CAVITATION_FLOOR = 1e-9


def orifice(area: float, dp: float, cd: float, rho: float, p_lam: float) -> float:
    """Regularised turbulent orifice: ``q = cd a sqrt(2/rho) dp / (dp^2 + p_lam^2)^(1/4)`` [m^3/s]."""
    return cd * area * math.sqrt(2.0 / rho) * dp / (dp * dp + p_lam * p_lam) ** 0.25


def spool_areas(xs: float, xmax: float, w1: float, w2: float, laps: tuple[float, float, float, float]
                ) -> tuple[float, float, float, float]:
    """Edges (s1, r1, s2, r2) of a 4-way spool: ``w (+-x - lap)`` opened past the lap, stroke-limited."""
    x = max(-xmax, min(xmax, xs))
    return (w1 * max(x - laps[0], 0.0), w1 * max(-x - laps[1], 0.0),
            w2 * max(-x - laps[2], 0.0), w2 * max(x - laps[3], 0.0))


def cavitation(p: float, p_vap: float, width: float) -> float:
    """Bulk-modulus fraction ``1 - exp(-z^2)``, ``z = (p - p_vap)/width``, floored below the vapour pressure."""
    z = (p - p_vap) / width
    if z <= 0.0:
        return CAVITATION_FLOOR
    return max(-math.expm1(-z * z), CAVITATION_FLOOR)


def friction(v: float, viscous: float, coulomb: float, stribeck: float, v_stribeck: float, v_reg: float) -> float:
    """``B v + tanh(v/v_reg) (Fc + (Fs - Fc) exp(-(v/v_st)^2))``; the Stribeck term only if ``Fs > Fc``."""
    dry = coulomb
    if stribeck > coulomb:
        dry += (stribeck - coulomb) * math.exp(-(v / v_stribeck) ** 2)
    return viscous * v + dry * math.tanh(v / v_reg)


def end_stop(x: float, v: float, lo: float, hi: float, k: float, b: float) -> float:
    """Spring-damper stop beyond ``[lo, hi]`` that only pushes back (never pulls) [N, +x]."""
    if x > hi:
        return -max(k * (x - hi) + b * v, 0.0)
    if x < lo:
        return max(k * (lo - x) - b * v, 0.0)
    return 0.0


def modulation(num: float, den: float, limit: float) -> float:
    """Gain factor ``g(num/den) = min(sqrt(num/den), limit)`` of the independent-area laws.

    A non-positive numerator (no drop to drive the flow) gives 0; a denominator at or
    below ``num / limit^2`` (including a reversed drop) gives the bound itself.
    """
    if not num > 0.0:
        return 0.0
    if den <= num / (limit * limit):
        return limit
    return min(math.sqrt(num / den), limit)


def clip(u: float, lo: float, hi: float) -> float:
    """``u`` limited to ``[lo, hi]``."""
    return lo if u < lo else (hi if u > hi else u)
