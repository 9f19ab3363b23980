"""The compiled accumulator law, spring-loaded or gas-charged (one law for both).

A gas accumulator is packed (:mod:`hydroact.model.blocks`) as area 1, mass = the port's
inertance ``L``, damping = the inlet resistance ``R`` and no spring, with its stops in
volume units, so that its states are the fluid volume ``Vf`` and the inflow ``q`` and the
spring law's back pressure is the gas's::

    spring:  M dv/dt = (p - p_a) A - K x - B v - F_pre + F_stop
    gas:     L dq/dt =  p - p_gas(Vf) - R q + p_seat

A spring accumulator's stops are Kelvin-Voigt (:func:`hydroact.physics.end_stop_force`); a gas
accumulator's seat and upper stop Hunt-Crossley (:func:`hydroact.physics.seat_force`, no force
jump at contact), with the block's ``A_BSTOP`` holding its damping factor.
"""

from __future__ import annotations

from numba import njit

from ..physics import accumulator_force, end_stop_force, gas_pressure, seat_force
from .layout import (
    A_AREA,
    A_BSTOP,
    A_DAMP,
    A_GAS,
    A_KSTOP,
    A_MASS,
    A_MAX,
    A_MIN,
    A_N,
    A_P0,
    A_PRE,
    A_STIFF,
    A_THETA,
    A_V0,
    K_PAMB,
)

_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(inline="never", **_JIT)
def gas_back_pressure(k, xa, y, p):
    """Gas pressure of gas accumulator block ``k`` holding ``xa`` of fluid.

    Never inlined: LLVM would otherwise speculate its power function into every spring
    accumulator's rate (measured: 57 ns of a 140 ns right-hand side).
    """
    it = int(p[k + A_THETA])
    return gas_pressure(xa, p[k + A_V0], p[k + A_P0], p[k + A_N], y[it] if it >= 0 else 1.0, it >= 0)


@njit(inline="always", **_JIT)
def back_pressure(k, xa, y, p):
    """Pressure behind accumulator ``k``'s piston: ambient for a spring, the gas for a gas charge."""
    if p[k + A_GAS] > 0.5:
        return gas_back_pressure(k, xa, y, p)
    return p[K_PAMB]


@njit(inline="always", **_JIT)
def accumulator_rate(k, pres, xa, va, y, p, gas_possible):
    """``dv/dt`` of accumulator block ``k`` (a gas accumulator: ``dq/dt``) at node pressure ``pres``.

    ``gas_possible`` (a constant where inlined) is False in the core's specialisation, where every
    accumulator is a spring one.
    """
    back = back_pressure(k, xa, y, p) if gas_possible else p[K_PAMB]
    f = accumulator_force(pres, back, p[k + A_AREA], xa, va, p[k + A_STIFF], p[k + A_DAMP], p[k + A_PRE])
    if gas_possible and p[k + A_GAS] > 0.5:  # a poppet seat: no force jump at contact
        f += seat_force(xa, va, p[k + A_MIN], p[k + A_MAX], p[k + A_KSTOP], p[k + A_BSTOP])
    else:
        f += end_stop_force(xa, va, p[k + A_MIN], p[k + A_MAX], p[k + A_KSTOP], p[k + A_BSTOP])
    return f / p[k + A_MASS]
