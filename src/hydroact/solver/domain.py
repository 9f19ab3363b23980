"""The physical domain of the actuator's states, checked by the integrator at every stage.

An error estimate only sees how much two embedded solutions differ; it cannot see a
stage that left the region where the model means anything. At loose tolerances a
Rosenbrock stage can put a chamber pressure below the cavitation floor, where the
fluid is all compliance (:func:`hydroact.physics.cavitation_factor` holds the bulk
modulus at 1e-9 of its value) and the pressure then barely moves: the step looks
smooth to the error test and the run continues on a wrong branch (a piston that ends
at the stroke end, exit 0). The integrator therefore rejects and retries smaller any
step whose stages or result fail :func:`actuator_in_domain`, whatever its error
estimate says.

The domain (``y`` finite everywhere is checked separately by the error test):

- a stage may reach at most :data:`STAGE_WIDTHS` transition widths below the
  vapour pressure (the exact solution never crosses it; a stage is a trial point
  whose derivative the method only samples), an accepted state not at all: at or
  below the floor the chamber is a frozen vapour cavity in the model, from which no
  error estimate brings it back;
- the optional hardware's node pressures (line nodes, the pump's nodes, the tank line)
  likewise stay above the floor;
- the piston may be past an end stop by at most ``max(STOP_FORCE_FACTOR *
  F_max / K_stop, STOP_TRAVEL_FRACTION * stroke)``, with ``F_max`` the largest
  hydraulic force the supplies can produce (both chambers between the vapour
  pressure and the higher supply); an accumulator likewise past its travel limits,
  with its own contact stiffness, its pressure force and its travel range (no check
  where a limit is unset). Penetrations allowed are about ten times what the
  contact model reaches under the largest static force, plus the fraction of the
  travel a heavy load's impact needs (a 1000 kg load hitting a 1e8 N/m stop at 1 m/s
  penetrates 3 mm); beyond it the state is not a contact but a solver excursion.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.layout import (
    A_AREA,
    A_KSTOP,
    A_MAX,
    A_MIN,
    A_PRESENT,
    K_A1,
    K_A2,
    K_ACC1,
    K_ACC2,
    K_KSTOP,
    K_N_PRESS,
    K_PAMB,
    K_PCAVW,
    K_PRESS_STATES,
    K_PS1,
    K_PS2,
    K_PVAP,
    K_STROKE,
    P1,
    P2,
    XA1,
    XA2,
    X,
)

# fastmath explicit (False): numba lets a callee without its own setting inherit the caller's
# (the integrator's FMA contraction), so its compiled code, and what the cache keeps, would
# depend on which caller compiled it first
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

STAGE_WIDTHS = 3.0           # a stage may dip this many cavitation widths below the vapour pressure
STOP_FORCE_FACTOR = 10.0     # penetration allowed: this many times the largest static one ...
STOP_TRAVEL_FRACTION = 0.05  # ... or this fraction of the travel, whichever is larger
FLOOR_ZONE_WIDTHS = 3.0     # within this many widths of the floor a pressure's tolerance follows its distance


# stage floor, result floor, piston low/high, accumulator 1 low/high, accumulator 2 low/high,
# top of the near-floor zone
N_LIMITS = 9


@njit(**_JIT)
def actuator_limits(p, lim):
    """The bounds of the physical domain of the actuator with parameters ``p`` into ``lim``.

    Computed once per run (:func:`within_limits` then only compares): ``lim[0]`` the
    lowest pressure a trial stage may reach (:data:`STAGE_WIDTHS` widths below the
    vapour pressure), ``lim[1]`` the vapour pressure (a step's result must stay above
    it), ``lim[2:4]`` the piston's, ``lim[4:6]`` and ``lim[6:8]`` the accumulators'
    positions allowed (``-inf, inf`` where no limit applies), ``lim[8]`` the top of the
    near-floor zone (:data:`FLOOR_ZONE_WIDTHS` widths above the vapour pressure).
    """
    pv = p[K_PVAP]
    lim[0] = pv - STAGE_WIDTHS * p[K_PCAVW]
    lim[1] = pv
    pamb = p[K_PAMB]
    dp_max = max(p[K_PS1], p[K_PS2]) - min(pv, pamb)
    half = 0.5 * p[K_STROKE]
    f_max = dp_max * (p[K_A1] + p[K_A2])
    allowed = max(STOP_FORCE_FACTOR * f_max / p[K_KSTOP], STOP_TRAVEL_FRACTION * p[K_STROKE])
    lim[2] = -half - allowed
    lim[3] = half + allowed
    for m, k in enumerate((K_ACC1, K_ACC2)):
        lo = -math.inf
        hi = math.inf
        if p[k + A_PRESENT] > 0.5:
            a_lo = p[k + A_MIN]
            a_hi = p[k + A_MAX]
            if math.isfinite(a_lo) or math.isfinite(a_hi):
                span = a_hi - a_lo if (math.isfinite(a_lo) and math.isfinite(a_hi)) else 0.0
                allowed = max(STOP_FORCE_FACTOR * dp_max * p[k + A_AREA] / p[k + A_KSTOP],
                              STOP_TRAVEL_FRACTION * span)
                lo = a_lo - allowed
                hi = a_hi + allowed
        lim[4 + 2 * m] = lo
        lim[5 + 2 * m] = hi
    lim[8] = pv + FLOOR_ZONE_WIDTHS * p[K_PCAVW]


@njit(inline="always", **_JIT)
def within_limits(y, lim, stage):
    """Whether ``y`` lies within the bounds ``lim`` of :func:`actuator_limits` (a NaN does not)."""
    floor = lim[0] if stage else lim[1]
    # "not >" so that a NaN is out of the domain too
    if not (y[P1] > floor and y[P2] > floor):
        return False
    return ((lim[2] <= y[X] <= lim[3]) and (lim[4] <= y[XA1] <= lim[5])
            and (lim[6] <= y[XA2] <= lim[7]))


@njit(inline="always", **_JIT)
def hardware_within(y, p, lim, stage):
    """Whether the optional hardware's node pressures (lines, pump, tank line) lie above the floor
    of :func:`within_limits` (a NaN does not)."""
    n = int(p[K_N_PRESS])
    if n == 0:
        return True
    floor = lim[0] if stage else lim[1]
    k0 = int(p[K_PRESS_STATES])
    for j in range(n):
        if not y[int(p[k0 + j])] > floor:
            return False
    return True


@njit(inline="always", **_JIT)
def near_floor(y, lim):
    """Whether a chamber pressure of ``y`` lies in the near-floor zone of :func:`actuator_limits`.

    There a chamber is cavitating or about to: its pressure's effect on the motion goes
    as one over its distance from the floor (:func:`actuator_atol`), which the explicit
    method's error estimate does not follow (the cavitating servo at rtol 1e-5, all
    explicit: 18x the tolerance-implied position error, from one cavitation episode).
    """
    return y[P1] < lim[8] or y[P2] < lim[8]


@njit(**_JIT)
def actuator_in_domain(y, p, stage):
    """Whether state ``y`` lies in the physical domain of the actuator model.

    Parameters
    ----------
    y : ndarray
        State vector (:mod:`hydroact.model.layout`).
    p : ndarray
        Packed parameters.
    stage : bool
        True for a trial stage (pressures may dip :data:`STAGE_WIDTHS` widths below
        the vapour pressure), False for a step's result (they must stay above it).

    Returns
    -------
    bool
        False if a pressure is below the cavitation floor or the piston or an
        accumulator is past its stops by more than the contact model allows.
    """
    lim = np.empty(N_LIMITS)
    actuator_limits(p, lim)
    return within_limits(y, lim, stage) and hardware_within(y, p, lim, stage)


@njit(**_JIT)
def actuator_atol(y, ynew, p, atol, rtol, floor_relative, out):
    """Absolute tolerances for the error test of the step ``y -> ynew`` into ``out``.

    ``atol`` except for a chamber pressure within :data:`FLOOR_ZONE_WIDTHS`
    cavitation widths of the vapour pressure, whose tolerance shrinks in proportion
    to its distance ``d`` from the floor. There the bulk modulus factor goes as
    ``(d/w)^2`` and the time the chamber takes to refill goes as ``1/d``: an error of
    a fixed number of pascals, harmless at 1 MPa, changes how long the chamber stays
    cavitated (and so the energies and forces that follow) by an amount that grows
    without bound as ``d -> 0``. Relative to ``d`` it does not.

    With ``floor_relative`` the relative part of the tolerance there refers to ``d``
    as well (the integrator adds ``rtol |p|``; this subtracts ``rtol (|p| - d)``): the
    explicit method's error estimate needs it (the cavitating servo's explicit phases
    ended 2x closer to the converged run), Rodas4's does not (2-9 % more steps at rtol
    1e-3..1e-5, no closer).
    """
    for i in range(atol.size):
        out[i] = atol[i]
    pv = p[K_PVAP]
    zone = FLOOR_ZONE_WIDTHS * p[K_PCAVW]
    for k in (P1, P2):
        d = min(y[k], ynew[k]) - pv
        if d < zone:
            out[k] = atol[k] * max(d, 0.0) / zone
            if floor_relative:
                # the relative part too refers to the distance d, not the absolute pressure
                out[k] += rtol * (max(d, 0.0) - max(abs(y[k]), abs(ynew[k])))
