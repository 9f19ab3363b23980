"""What Coulomb friction does to a linear verdict: a describing-function analysis.

The small-signal model contains no slope of the dry friction (its smoothed sign is a
numerical device, see :mod:`hydroact.linear.statespace`). Its effect on an oscillation is
given here instead. A Coulomb force ``Fc`` on a sinusoidal velocity of amplitude ``V`` has
the first harmonic ``4 Fc / pi``: it acts as a viscous damper (Gelb & Vander Velde 1968)::

    c_eq(V) = 4 Fc / (pi V)

If the friction-free loop is unstable, let ``dc`` be the least extra viscous damping on the
piston that brings its least stable mode to the stability boundary, at frequency ``w``.
Oscillations whose velocity amplitude stays below ``V* = 4 Fc / (pi dc)`` (position
amplitude ``V* / w``) see more than ``dc`` and decay: friction holds them. Larger ones see
less and grow in the small-signal loop. That is "stable only through friction". Whether they
grow in the actuator depends on what the linear model leaves out: an opening valve's
flow-pressure coefficient rises with the amplitude and may damp them (the tests simulate
both sides). Stribeck friction (breakaway above ``Fc``) adds damping at low speed; it is left
out, so the amplitude is a conservative one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..model import layout as L
from .statespace import LinearModel

__all__ = ["FrictionVerdict", "coulomb_equivalent_damping", "damping_to_boundary", "friction_verdict"]

#: The largest extra damping searched [N s/m]; beyond it no piston damping stabilises the loop.
MAX_DAMPING = 1e9


def coulomb_equivalent_damping(force: float, velocity_amplitude: float) -> float:
    """Describing-function damper of a Coulomb force on a sinusoidal velocity.

    Parameters
    ----------
    force : float
        Coulomb friction force [N], >= 0.
    velocity_amplitude : float
        Amplitude of the sinusoidal velocity [m/s], > 0.

    Returns
    -------
    float
        ``4 force / (pi velocity_amplitude)`` [N s/m].

    Examples
    --------
    >>> round(coulomb_equivalent_damping(20.0, 0.01), 1)
    2546.5
    """
    if not velocity_amplitude > 0.0:
        raise ValueError(f"velocity_amplitude must be > 0, got {velocity_amplitude!r}")
    return 4.0 * force / (math.pi * velocity_amplitude)


def _least_stable(a: np.ndarray) -> complex:
    ev = np.linalg.eigvals(a)
    return complex(ev[int(np.argmax(ev.real))])


def damping_to_boundary(system: Callable[[float], np.ndarray], *, max_damping: float = MAX_DAMPING,
                        rtol: float = 1e-9) -> tuple[float, float]:
    """Least extra damping that makes ``system(dc)`` stable, and the frequency of its least stable mode there.

    Parameters
    ----------
    system : callable
        ``dc [N s/m] -> A``: the state matrix with ``dc`` of extra viscous damping.
    max_damping : float
        Search limit [N s/m].
    rtol : float
        Relative tolerance on ``dc`` of the bisection.

    Returns
    -------
    (float, float)
        ``(dc, w)``: 0 and the least stable mode's frequency if ``system(0)`` is stable
        already; ``(nan, nan)`` when no damping up to ``max_damping`` makes it stable.
        ``w`` is ``|Im lambda|`` [rad/s] of the mode that crosses (0 for a real one).

    Examples
    --------
    A mass-spring with negative damping ``-c0`` needs exactly ``c0``:

    >>> m, k, c0 = 2.0, 800.0, 5.0
    >>> dc, w = damping_to_boundary(lambda dc: np.array([[0.0, 1.0], [-k / m, (c0 - dc) / m]]))
    >>> round(dc, 6), round(w, 6)
    (5.0, 20.0)
    """
    lam0 = _least_stable(system(0.0))
    if lam0.real < 0.0:
        return 0.0, abs(lam0.imag)
    # geometric search for a stable bracket, then bisection on the stability of the matrix
    lo, hi = 0.0, math.nan
    for dc in np.geomspace(1e-6, max_damping, 91):
        if _least_stable(system(float(dc))).real < 0.0:
            hi = float(dc)
            break
        lo = float(dc)
    if math.isnan(hi):
        return math.nan, math.nan
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if _least_stable(system(mid)).real < 0.0:
            hi = mid
        else:
            lo = mid
    return hi, abs(_least_stable(system(hi)).imag)


@dataclass(frozen=True)
class FrictionVerdict:
    """Whether the rest state is stable without dry friction, or only through it.

    Attributes
    ----------
    stable_without_friction : bool
        The friction-free linear model (:func:`hydroact.linear.linear_model`) is stable.
    coulomb_force : float
        The configuration's Coulomb force ``Fc`` [N].
    damping_needed : float
        Least extra viscous damping on the piston that makes the friction-free loop
        stable [N s/m] (0 when it is; NaN when none up to :data:`MAX_DAMPING` does).
    frequency : float
        Frequency of the least stable mode at that damping [rad/s].
    velocity_amplitude, position_amplitude : float
        ``V* = 4 Fc / (pi dc)`` [m/s] and ``V* / w`` [m]: smaller oscillations are held by
        friction, larger ones grow in the small-signal loop (NaN where this does not apply).
    text : str
        The verdict in words.
    """

    stable_without_friction: bool
    coulomb_force: float
    damping_needed: float
    frequency: float
    velocity_amplitude: float
    position_amplitude: float
    text: str

    def to_json(self) -> dict[str, object]:
        """The verdict with non-finite values as ``None`` (SI units)."""
        def f(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {"stable_without_friction": self.stable_without_friction, "coulomb_force": self.coulomb_force,
                "damping_needed": f(self.damping_needed), "frequency": f(self.frequency),
                "velocity_amplitude": f(self.velocity_amplitude), "position_amplitude": f(self.position_amplitude),
                "verdict": self.text}


def friction_verdict(model: LinearModel) -> FrictionVerdict:
    """Is the rest state stable without dry friction, or only through it (and up to which amplitude)?

    Parameters
    ----------
    model : LinearModel
        A friction-free model (``friction="exclude"``, the default of
        :func:`hydroact.linear.linear_model`) about an equilibrium.

    Returns
    -------
    FrictionVerdict

    Raises
    ------
    ValueError
        For a model with the regularised friction slope in it.
    hydroact.linear.UndeterminedError
        When the model gives no verdict at its point (:attr:`LinearModel.undetermined`).
    """
    if model.friction != "exclude":
        raise ValueError("friction_verdict needs the friction-free model (friction='exclude')")
    model.require_verdict()
    fc = float(model.point.params[L.K_FC])

    def closed(dc: float) -> np.ndarray:
        return model.with_damping(dc).matrices("closed")[0]

    dc, w = damping_to_boundary(closed)
    nan = math.nan
    if dc == 0.0:
        return FrictionVerdict(True, fc, 0.0, w, nan, nan, "stable without friction")
    if math.isnan(dc):
        return FrictionVerdict(False, fc, nan, nan, nan, nan,
                               "unstable: no piston damping stabilises the loop, friction cannot hold it")
    if fc <= 0.0:
        return FrictionVerdict(False, fc, dc, w, nan, nan,
                               f"unstable (no Coulomb friction; {dc:.3g} N s/m more piston damping would hold it)")
    if not w > 0.0:
        return FrictionVerdict(False, fc, dc, w, nan, nan,
                               "unstable: a real (non-oscillating) mode crosses, the describing-function "
                               "amplitude does not apply")
    vs = 4.0 * fc / (math.pi * dc)
    xs = vs / w
    return FrictionVerdict(False, fc, dc, w, vs, xs,
                           f"stable only through friction (it holds oscillations below {xs * 1e3:.3g} mm amplitude "
                           f"at {w / (2 * math.pi):.3g} Hz; above, {fc:.3g} N of Coulomb friction no longer makes up "
                           f"the {dc:.3g} N s/m of damping the small-signal loop lacks, and they grow unless the "
                           "valve's nonlinearity damps them)")
