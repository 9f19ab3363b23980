"""The reference's own steady initial state: a SciPy root solve from its own guess.

The actuator starts at rest holding its load under the initial commands (a
disturbance's imposed motion only starts at t = 0). Unknowns are the dynamic states
the configuration uses; the quadratures start at zero.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from .model import IX, QUADRATURES, STATE_NAMES, ReferenceModel


class ReferenceSteadyStateError(RuntimeError):
    """No physical steady initial state."""


def _guess(model: ReferenceModel) -> list[float]:
    """Pressures midway between supply and return, shifted so that they hold the load."""
    act, s1, s2 = model.act, model.s1, model.s2
    x0, _ = model.inputs.initial()
    y = [0.0] * len(STATE_NAMES)
    y[IX["x"]] = x0
    f_need = act.load.stiffness * x0 - act.piston.external_force  # (p1-pa) A1 - (p2-pa) A2 must equal this
    pm1, pm2 = 0.5 * (s1.supply + s1.ret), 0.5 * (s2.supply + s2.ret)
    f_mid = (pm1 - model.pa) * s1.piston_area - (pm2 - model.pa) * s2.piston_area
    y[IX["p1"]] = pm1 + 0.5 * (f_need - f_mid) / s1.piston_area
    y[IX["p2"]] = pm2 - 0.5 * (f_need - f_mid) / s2.piston_area
    for k, side in ((1, model.s1), (2, model.s2)):
        if side.acc_area > 0.0:
            xa = ((y[IX[f"p{k}"]] - model.pa) * side.acc_area - side.acc_preload) / side.acc_stiffness
            y[IX[f"xa{k}"]] = min(max(xa, side.acc_lo), side.acc_hi)
    return y


def _free(model: ReferenceModel) -> list[int]:
    """States solved for: the active dynamic ones; the integrator state only with integral action."""
    skip = set(QUADRATURES)
    if model.act.controller.ki <= 0.0:
        skip.add("integral_error")  # then it is a plain running integral of the error, from 0
    return [IX[n] for n in model.active if n not in skip]


def steady_state(model: ReferenceModel, tol: float = 1e-10) -> list[float]:
    """Steady state ``f(y) = 0`` under the initial commands, with the load motion free.

    MINPACK's hybrid method on the scaled free states; if it does not converge from
    the guess, the actuator is first let settle for a second (SciPy Radau) and the
    result polished. Raises :class:`ReferenceSteadyStateError` when no physical
    equilibrium (pressures above the vapour pressure) exists.
    """
    free = _free(model)
    sc = model.scales()
    scale = np.array([sc[STATE_NAMES[i]] for i in free])
    rate = scale / 1e-3  # each state's change over a millisecond
    cmd = model.inputs.initial()

    def resid_at(base: list[float]):  # type: ignore[no-untyped-def]
        def resid(z: np.ndarray) -> np.ndarray:
            y = list(base)
            for j, i in enumerate(free):
                y[i] = base[i] + z[j] * scale[j]
            dy, _ = model.evaluate(-1.0, y, 0, prescribed=False, commands=cmd)
            return np.array([dy[i] for i in free]) / rate
        return resid

    base = _guess(model)
    y = _solve(resid_at(base), base, free, scale, tol)
    if y is None:
        base = _settle(model, base, cmd, sc)
        y = _solve(resid_at(base), base, free, scale, tol)
    if y is None:
        raise ReferenceSteadyStateError("reference: no steady initial state found")
    for name in ("p1", "p2"):
        if y[IX[name]] < model.p_vap:
            raise ReferenceSteadyStateError(
                f"reference: the steady initial state would need {name} = {y[IX[name]]:.4g} Pa, "
                "below the vapour pressure")
    return y


def _solve(resid, base: list[float], free: list[int], scale: np.ndarray, tol: float) -> list[float] | None:  # type: ignore[no-untyped-def]
    sol = optimize.root(resid, np.zeros(len(free)), method="hybr", options={"xtol": 1e-13})
    r = resid(sol.x)
    if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > tol:
        return None
    y = list(base)
    for j, i in enumerate(free):
        y[i] = base[i] + sol.x[j] * scale[j]
    return y


def _settle(model: ReferenceModel, y0: list[float], cmd: tuple[float, float], sc: dict[str, float]) -> list[float]:
    act_ix = [IX[n] for n in model.active]

    def f(t: float, ya: np.ndarray) -> np.ndarray:
        y = list(y0)
        for j, i in enumerate(act_ix):
            y[i] = ya[j]
        dy, _ = model.evaluate(t, y, 0, prescribed=False, commands=cmd)
        return np.array([dy[i] for i in act_ix])

    atol = np.array([1e-8 * sc[n] for n in model.active])
    sol = solve_ivp(f, (0.0, 1.0), np.array([y0[i] for i in act_ix]), method="Radau", rtol=1e-8, atol=atol)
    if sol.status != 0 or not np.all(np.isfinite(sol.y[:, -1])):
        raise ReferenceSteadyStateError(f"reference: settling towards the steady state failed ({sol.message})")
    y = list(y0)
    for j, i in enumerate(act_ix):
        y[i] = float(sol.y[j, -1])
    for n in QUADRATURES:
        y[IX[n]] = 0.0
    if math.isfinite(y[IX["integral_error"]]) and model.act.controller.ki <= 0.0:
        y[IX["integral_error"]] = 0.0
    return y
