"""The problems the compiled integrator knows, dispatched on ``p[0]``.

numba cannot cache a function that takes another compiled function as an
argument, so the integrator calls this one dispatcher instead. Problem 0 is the
actuator model; the others are reference problems with known solutions, used to
measure the integrator's convergence order in the tests.
"""

from __future__ import annotations

import math

from numba import njit

from ..model.jacobian import actuator_jacobian, actuator_time_derivative
from ..model.layout import PROBLEM_ACTUATOR, PROBLEM_ACTUATOR_HARDWARE
from ..model.rhs import rhs as actuator_rhs
from .domain import actuator_atol, actuator_limits, hardware_within, near_floor, within_limits

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
# fastmath explicit (False): numba lets a callee without its own setting inherit the caller's
# (the integrator's FMA contraction), so its compiled code, and what the cache keeps, would
# depend on which caller compiled it first
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

ACTUATOR = PROBLEM_ACTUATOR
# the actuator with optional hardware: the same model; the domain check also guards the hardware's nodes
# (a code of its own, so that the core's stages do not pay for that check: 6 % of an integration)
ACTUATOR_HARDWARE = PROBLEM_ACTUATOR_HARDWARE
PROTHERO_ROBINSON = 1   # y' = lam (y - sin t) + cos t, exact y = sin t;  p[1] = lam
DAMPED_OSCILLATOR = 2   # y'' + 2 zeta w y' + w^2 y = 0;  p[1] = w, p[2] = zeta
# y' = lam (y^2 - s^2) + s', s = 1 + sin(t)/2, exact y = s; p[1] = lam < 0. Its Jacobian 2 lam y changes
# along the run, so a Jacobian kept from an earlier step is really stale (the W-method's tests)
NONLINEAR_PR = 3


@njit(inline="always", **_JIT)
def problem_rhs(t, y, p, tab, t_seg, dy):
    """Right-hand side of problem ``int(p[0])``."""
    k = int(p[0])
    if k == ACTUATOR or k == ACTUATOR_HARDWARE:
        actuator_rhs(t, y, p, tab, t_seg, dy)
    elif k == PROTHERO_ROBINSON:
        dy[0] = p[1] * (y[0] - math.sin(t)) + math.cos(t)
    elif k == DAMPED_OSCILLATOR:
        dy[0] = y[1]
        dy[1] = -p[1] * p[1] * y[0] - 2.0 * p[2] * p[1] * y[1]
    elif k == NONLINEAR_PR:
        s = 1.0 + 0.5 * math.sin(t)
        dy[0] = p[1] * (y[0] * y[0] - s * s) + 0.5 * math.cos(t)
    else:
        for i in range(dy.size):
            dy[i] = math.nan


@njit(**_JIT)
def problem_jacobian(t, y, p, tab, t_seg, jac, work, dy):
    """Analytic Jacobian of problem ``int(p[0])`` into ``jac`` and its right-hand side
    at the same point into ``dy``; False (nothing written) if it has none."""
    k = int(p[0])
    if k == ACTUATOR or k == ACTUATOR_HARDWARE:
        return actuator_jacobian(t, y, p, tab, t_seg, jac, work, dy)
    return False


@njit(**_JIT)
def problem_time_derivative(t, y, p, tab, t_seg, ft):
    """Analytic explicit time derivative of problem ``int(p[0])``; False if none."""
    k = int(p[0])
    if k == ACTUATOR or k == ACTUATOR_HARDWARE:
        return actuator_time_derivative(t, y, p, tab, t_seg, ft)
    return False


@njit(**_JIT)
def problem_limits(p, lim):
    """Bounds of the physical domain of problem ``int(p[0])`` into ``lim`` (length :data:`N_LIMITS`,
    computed once per run); the reference problems have none."""
    if int(p[0]) == ACTUATOR or int(p[0]) == ACTUATOR_HARDWARE:
        actuator_limits(p, lim)
    else:
        for i in range(lim.size):
            lim[i] = math.nan


@njit(inline="always", **_JIT)
def problem_in_domain(y, p, lim, stage):
    """Whether ``y`` lies in the physical domain of problem ``int(p[0])`` (a trial stage if
    ``stage``, else a step's result), ``lim`` from :func:`problem_limits`."""
    k = int(p[0])
    if k == ACTUATOR:
        return within_limits(y, lim, stage)
    if k == ACTUATOR_HARDWARE:
        return within_limits(y, lim, stage) and hardware_within(y, p, lim, stage)
    return True


@njit(inline="always", **_JIT)
def problem_near_floor(y, p, lim):
    """Whether ``y`` is in a phase problem ``int(p[0])`` wants run implicitly (an actuator chamber
    near its cavitation floor), ``lim`` from :func:`problem_limits`."""
    if int(p[0]) == ACTUATOR or int(p[0]) == ACTUATOR_HARDWARE:
        return near_floor(y, lim)
    return False


@njit(**_JIT)
def problem_atol(y, ynew, p, atol, rtol, floor_relative, out):
    """Absolute tolerances of the error test of step ``y -> ynew`` of problem ``int(p[0])``
    into ``out``: ``atol``, tightened where the problem says its states need it."""
    if int(p[0]) == ACTUATOR or int(p[0]) == ACTUATOR_HARDWARE:
        actuator_atol(y, ynew, p, atol, rtol, floor_relative, out)
    else:
        for i in range(atol.size):
            out[i] = atol[i]
