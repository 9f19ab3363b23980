"""The reference's own steady initial state: a SciPy root solve from its own guess.

The actuator starts at rest holding its load under the initial commands (a
disturbance's imposed motion only starts at t = 0). Unknowns are the dynamic states
the configuration uses; the quadratures start at zero. The hardware components rest
as documented: a relief at the opening its pressure sets (open if above cracking), a
pump-fed supply where the pump's flow balances its leakage, the relief and what the
valves draw, a gas accumulator where its gas balances its node (or on its seat below
precharge), a valve's play centred on the valve, line flows zero and line pressures
equal to their chamber's (:meth:`ReferenceModel.rest_rates`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize
from scipy.integrate import solve_ivp

from .laws import relief_opening
from .model import IX, ReferenceModel


class ReferenceSteadyStateError(RuntimeError):
    """No physical steady initial state."""


def _guess(model: ReferenceModel) -> list[float]:
    """Pressures midway between supply and return, shifted so that they hold the load; the hardware
    at rest around them."""
    act, s1, s2, ix = model.act, model.s1, model.s2, model.ix
    x0, _ = model.inputs.initial()
    y = [0.0] * len(model.names)
    y[IX["x"]] = x0
    f_need = act.load.stiffness * x0 - act.piston.external_force  # (p1-pa) A1 - (p2-pa) A2 must equal this
    pm1, pm2 = 0.5 * (s1.supply + s1.ret), 0.5 * (s2.supply + s2.ret)
    f_mid = (pm1 - model.pa) * s1.piston_area - (pm2 - model.pa) * s2.piston_area
    y[IX["p1"]] = pm1 + 0.5 * (f_need - f_mid) / s1.piston_area
    y[IX["p2"]] = pm2 - 0.5 * (f_need - f_mid) / s2.piston_area
    for k, side in ((1, model.s1), (2, model.s2)):
        p = y[IX[f"p{k}"]]
        if model.gas[k - 1] is not None:
            y[IX[f"xa{k}"]] = _gas_volume(model.gas[k - 1], p)
        elif side.acc_area > 0.0:
            xa = ((p - model.pa) * side.acc_area - side.acc_preload) / side.acc_stiffness
            y[IX[f"xa{k}"]] = min(max(xa, side.acc_lo), side.acc_hi)
        rv = model.relief[k - 1]
        if rv is not None:
            y[ix[f"relief_{k}"]] = relief_opening(p, rv.p_crack, rv.p_full)
        if model.line[k - 1] is not None:
            for j in range(model.line[k - 1].n):
                y[ix[f"line_{k}_p{j}"]] = p
    for n in model.names:
        if n.startswith("theta_"):
            y[ix[n]] = 1.0
    if model.pump is not None:
        p_s = _pump_pressure(model)
        y[ix["p_pump"]] = y[ix["p_supply"]] = p_s
        if model.supply_relief is not None:
            rv = model.supply_relief
            y[ix["relief_supply"]] = relief_opening(p_s, rv.p_crack, rv.p_full)
        if model.supply_gas is not None:
            y[ix["volume_supply_accumulator"]] = _gas_volume(model.supply_gas, p_s)
    if model.tank is not None:
        y[ix["p_return"]] = model.tank.pressure
    if model.dead_band > 0.0 and act.controller.kp > 0.0 and f_need != f_mid:
        _edge_of_dead_band(model, y, math.copysign(1.0, f_need - f_mid))
    return y


def _edge_of_dead_band(model: ReferenceModel, y: list[float], sign: float) -> None:
    """Move the guessed position so that the command sits just past the dead band's edge on the side that
    holds the load: inside the band the valves are shut whatever the position, and only the slow
    leakage would bring the actuator to the edge, where its rest state is."""
    _, out = model.evaluate(-1.0, y, 0, prescribed=False, commands=model.inputs.initial())
    target = sign * (0.5 * model.dead_band + 1e-4)
    y[IX["x"]] -= (target - out["valve_command"]) / model.act.controller.kp


def _gas_volume(g, p: float) -> float:  # type: ignore[no-untyped-def]
    """Fluid volume at which the gas (at wall temperature) balances ``p``; on the seat below precharge."""
    n = 1.0 if g.thermal else g.n
    return min(g.v0 * (1.0 - (g.p0 / p) ** (1.0 / n)), g.v_max) if p > g.p0 else 0.0


def _pump_pressure(model: ReferenceModel) -> float:
    """Start guess of the pump-fed supply: where the relief passes the pump's flow, else where the pump's
    leakage takes all of it (bounded by ten times the nominal supply)."""
    pm, rv = model.pump, model.supply_relief
    nominal = max((model.s1.supply, model.s2.supply)[i] for i in pm.fed)  # type: ignore[union-attr]
    if rv is not None:
        q = pm.flow - pm.leakage * (rv.p_crack - model.pa)  # type: ignore[union-attr]
        rated = rv.area * model.act.valves.discharge_coefficient * math.sqrt(2.0 * (rv.p_full - model.s1.ret)
                                                                               / model.rho)
        return rv.p_crack + (rv.p_full - rv.p_crack) * min(max(q / rated, 0.0), 1.0)
    if pm.leakage > 0.0:  # type: ignore[union-attr]
        return min(model.pa + pm.flow / pm.leakage, 10.0 * nominal)  # type: ignore[union-attr]
    return nominal


def _free(model: ReferenceModel) -> list[int]:
    """States solved for: the active dynamic ones; the integrator state only with integral action."""
    skip = set(model.quadratures)
    if model.act.controller.ki <= 0.0:
        skip.add("integral_error")  # then it is a plain running integral of the error, from 0
    return [model.ix[n] for n in model.active if n not in skip]


def steady_state(model: ReferenceModel, tol: float = 1e-10) -> list[float]:
    """Steady state ``f(y) = 0`` under the initial commands, with the load motion free.

    MINPACK's hybrid method on the scaled free states; if it does not converge from
    the guess, the actuator is first let settle for a second (SciPy Radau) and the
    result polished. Raises :class:`ReferenceSteadyStateError` when no physical
    equilibrium (pressures above the vapour pressure) exists, or only one with the valve
    command saturated (the actuator cannot hold its initial command, e.g. a pump too small
    for what the valves leak).
    """
    free = _free(model)
    sc = model.scales()
    scale = np.array([sc[model.names[i]] for i in free])
    rate = scale / 1e-3  # each state's change over a millisecond
    cmd = model.inputs.initial()

    def resid_at(base: list[float]):  # type: ignore[no-untyped-def]
        def resid(z: np.ndarray) -> np.ndarray:
            y = list(base)
            for j, i in enumerate(free):
                y[i] = base[i] + z[j] * scale[j]
            dy = model.rest_rates(y, cmd)
            return np.array([dy[i] for i in free]) / rate
        return resid

    base = _guess(model)
    y = _solve(resid_at(base), base, free, scale, tol)
    if y is None:
        base = _settle(model, base, cmd, sc)
        y = _solve(resid_at(base), base, free, scale, tol)
    if y is None:
        raise ReferenceSteadyStateError("reference: no steady initial state found")
    _, out = model.evaluate(-1.0, y, 0, prescribed=False, commands=cmd)
    if abs(out["valve_command"]) >= 1.0:
        raise ReferenceSteadyStateError(
            f"reference: the rest state would need the valve command saturated (u = {out['valve_command']:+g}, "
            f"piston at {y[IX['x']]:.6g} m for {cmd[0]:.6g} m): the actuator cannot hold its initial command")
    pressures = [n for n in model.names if n in ("p1", "p2", "p_pump", "p_supply", "p_return")
                 or (n.startswith("line_") and "_p" in n)]
    for name in pressures:
        if y[model.ix[name]] < model.p_vap:
            raise ReferenceSteadyStateError(
                f"reference: the steady initial state would need {name} = {y[model.ix[name]]:.4g} Pa, "
                "below the vapour pressure")
    return y


def _solve(resid, base: list[float], free: list[int], scale: np.ndarray, tol: float) -> list[float] | None:  # type: ignore[no-untyped-def]
    sol = optimize.root(resid, np.zeros(len(free)), method="hybr", options={"xtol": 1e-13})
    z = sol.x
    r = resid(z)
    if np.all(np.isfinite(r)) and np.max(np.abs(r)) > tol:
        z = _newton(resid, z)
        r = resid(z)
    if not np.all(np.isfinite(r)) or np.max(np.abs(r)) > tol:
        return None
    y = list(base)
    for j, i in enumerate(free):
        y[i] = base[i] + z[j] * scale[j]
    return y


def _newton(resid, z: np.ndarray, iterations: int = 12) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Newton with a fresh central-difference Jacobian each step, keeping the best point.

    Where a valve is almost shut (a dead band, leakage-sized openings) the scaled balances
    are ill-conditioned (condition ~1e10) and MINPACK's Broyden updates stall short of the
    root; recomputing the Jacobian every step does not.
    """
    best, f_best = z, float(np.max(np.abs(resid(z))))
    h = 1e-7
    for _ in range(iterations):
        f = resid(z)
        jac = np.empty((z.size, z.size))
        for j in range(z.size):
            d = np.zeros(z.size)
            d[j] = h
            jac[:, j] = (resid(z + d) - resid(z - d)) / (2.0 * h)
        try:
            z = z - np.linalg.solve(jac, f)
        except np.linalg.LinAlgError:
            break
        f_new = resid(z)
        if not np.all(np.isfinite(f_new)):
            break
        if float(np.max(np.abs(f_new))) < f_best:
            best, f_best = z, float(np.max(np.abs(f_new)))
    return best


def _settle(model: ReferenceModel, y0: list[float], cmd: tuple[float, float], sc: dict[str, float]) -> list[float]:
    act_ix = [model.ix[n] for n in model.active]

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
    for n in model.quadratures:
        y[model.ix[n]] = 0.0
    if math.isfinite(y[IX["integral_error"]]) and model.act.controller.ki <= 0.0:
        y[IX["integral_error"]] = 0.0
    return y
