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


def seat(x: float, v: float, lo: float, hi: float, k: float, alpha: float) -> float:
    """Hunt-Crossley contact beyond ``[lo, hi]``: ``k pen (1 + alpha d(pen)/dt)``, pushing only (no jump at contact)."""
    if x > hi:
        return -max(k * (x - hi) * (1.0 + alpha * v), 0.0)
    if x < lo:
        return max(k * (lo - x) * (1.0 - alpha * v), 0.0)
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


# ----------------------------------------------------------------------------- hardware components


def effective_bulk_modulus(p: float, beta: float, air: float, n_air: float, p_amb: float, p_vap: float) -> float:
    """Liquid with entrained free air (Merritt 1967, sec. 2.5) [Pa].

    ``r = air/(1-air) (p_amb/p)^(1/n)`` is the air volume over the liquid volume at ``p``
    (``air`` the free-air fraction at ambient pressure, the air polytropic), and
    ``beta_e = beta (1 + r) / (1 + r beta / (n p))``; ``p`` is held at or above ``p_vap``.
    """
    if air <= 0.0:
        return beta
    pc = max(p, p_vap)
    r = air / (1.0 - air) * (p_amb / pc) ** (1.0 / n_air)
    return beta * (1.0 + r) / (1.0 + r * beta / (n_air * pc))


def dead_band(u: float, width: float) -> float:
    """Normalised command with a dead band of full ``width``: 0 inside ``|u| <= width/2``, rescaled outside."""
    if width <= 0.0:
        return u
    half = 0.5 * width
    if abs(u) <= half:
        return 0.0
    return math.copysign((abs(u) - half) / (1.0 - half), u)


def play_rate(u: float, y: float, rate: float, width: float) -> float:
    """Rate of a play operator's output ``y`` driven by ``u`` moving at ``rate`` (full width ``width``).

    ``y`` follows ``u`` once ``u`` is ``width/2`` away from it; a ramp over the last 1 % of the
    half width (``eps = width/100``) makes the switch continuous in the state.
    """
    eps = width / 100.0
    g = u - y
    if rate > 0.0:
        return rate * clip((g - (0.5 * width - eps)) / eps, 0.0, 1.0)
    if rate < 0.0:
        return rate * clip((-g - (0.5 * width - eps)) / eps, 0.0, 1.0)
    return 0.0


def relief_rate(s: float, p: float, p_crack: float, p_full: float, hysteresis: float, tau: float) -> float:
    """Opening rate of a relief valve [1/s]: a first-order lag towards the static opening, with play.

    It opens towards ``clip((p - p_c)/(p_f - p_c), 0, 1)`` and closes towards the same ramp
    moved ``hysteresis`` lower; between the two it holds.
    """
    span = p_full - p_crack
    s_up = clip((p - p_crack) / span, 0.0, 1.0)
    s_dn = clip((p - p_crack + hysteresis) / span, 0.0, 1.0)
    return (max(s_up - s, 0.0) + min(s_dn - s, 0.0)) / tau


def relief_opening(p: float, p_crack: float, p_full: float) -> float:
    """Static opening of a relief valve at ``p`` (the valve opened from below) [-]."""
    return clip((p - p_crack) / (p_full - p_crack), 0.0, 1.0)


def gas_pressure(v_fluid: float, p0: float, v0: float, n: float, theta: float | None) -> float:
    """Gas pressure of an accumulator holding ``v_fluid`` of fluid [Pa].

    Polytropic ``p0 (V0/Vg)^n`` (``theta`` None) or the thermal form ``p0 (V0/Vg) theta``,
    ``Vg = V0 - v_fluid`` the gas volume, ``theta`` the gas over wall temperature.
    """
    vg = v0 - v_fluid
    if theta is None:
        return p0 * (v0 / vg) ** n
    return p0 * v0 / vg * theta
