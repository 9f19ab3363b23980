"""Closed forms the hardware tests compare the compiled model with, written here from the textbooks.

Nothing in this module imports hydroact's physics or model: each expected value in
tests/test_hardware_*.py comes from these formulas (or from one written in the test itself).
"""

from __future__ import annotations

import math

import numpy as np


def turbulent_flow(area: float, dp: float, cd: float, rho: float) -> float:
    """Sharp-edged orifice ``Cd A sqrt(2 |dp| / rho) sign(dp)`` [m^3/s]."""
    return math.copysign(cd * area * math.sqrt(2.0 * abs(dp) / rho), dp)


def gas_fluid_volume(p: float, p0: float, v0: float, n: float) -> float:
    """Fluid in a gas accumulator at rest under ``p`` above its precharge: ``V0 (1 - (p0/p)^(1/n))`` [m^3]."""
    return v0 * (1.0 - (p0 / p) ** (1.0 / n))


def gas_law_pressure(vf: float | np.ndarray, p0: float, v0: float, n: float) -> float | np.ndarray:
    """Gas pressure ``p0 (V0 / (V0 - Vf))^n`` [Pa] holding fluid ``vf``."""
    return p0 * (v0 / (v0 - vf)) ** n


def merritt_modulus(p: float, beta: float, x: float, n: float, pa: float) -> float:
    """Effective bulk modulus of oil with free air (Merritt 1967, sec. 2.5) [Pa].

    Liquid of volume ``Vl`` and modulus ``beta`` with free air ``Va`` (a fraction ``x`` of the
    mixture at ``pa``) compressed as ``Va p^(1/n) = const``:
    ``beta_e = -V dp/dV = (Vl + Va) / (Vl / beta + Va / (n p))``.
    """
    va_over_vl = x / (1.0 - x) * (pa / p) ** (1.0 / n)
    return (1.0 + va_over_vl) / (1.0 / beta + va_over_vl / (n * p))


def dead_band(u: float, d: float) -> float:
    """Command after a dead band of full width ``d``: 0 inside, shifted and rescaled outside."""
    if abs(u) <= d / 2:
        return 0.0
    return math.copysign((abs(u) - d / 2) / (1.0 - d / 2), u)


def relief_static_flow(p: float, pc: float, pf: float, rated: float, pt: float, pt0: float) -> float:
    """A relief valve's static characteristic ``rated clip((p-pc)/(pf-pc), 0, 1) sqrt((p-pt)/(pf-pt0))``."""
    s = min(max((p - pc) / (pf - pc), 0.0), 1.0)
    return rated * s * math.sqrt(max(p - pt, 0.0) / (pf - pt0))


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """``integral y dt`` by the trapezoid rule."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))
