"""The analytic Jacobian of the actuator model equals central finite differences of the RHS."""

from __future__ import annotations

import numpy as np
import pytest

import hydroact as h
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.jacobian import actuator_jacobian
from hydroact.model.rhs import rhs

EPS = np.finfo(float).eps


def _richardson(asm, y, t, tseg):  # type: ignore[no-untyped-def]
    """Per-entry derivative estimates by Richardson-extrapolated differences.

    Steps h = 2e-5 of each state's scale (20 Pa, 0.2 um, ...). With D(h) the central
    difference of step h, R = (4 D(h/2) - D(h)) / 3 cancels the h^2 term,
    and E = |D(h/2) - D(h)| / 3 estimates the error of D(h/2), a bound on R's far smaller one.
    One-sided differences F(h), B(h) give 2 F(h/2) - F(h) and 2 B(h/2) - B(h) (error
    |F(h/2) - F(h)|): where the state sits exactly on a kink (a closed valve, a saturated
    command) the model takes the derivative of one branch, which only they can confirm.
    Roundoff adds ~eps |f| / h, returned as ``noise``. Returns (central, one-sided) pairs
    of (estimate, error) and the noise.
    """
    n = y.size
    f0 = np.empty(n)
    rhs(t, y, asm.params, asm.table, tseg, f0)
    fp = np.zeros((2, n, n))
    fm = np.zeros((2, n, n))
    f1 = np.empty(n)
    noise = np.zeros((n, n))
    for j in range(n):
        h = 2e-5 * asm.scale[j]
        for k, hk in enumerate((h, h / 2)):
            for sign, store in ((1.0, fp), (-1.0, fm)):
                yy = y.copy()
                yy[j] += sign * hk
                rhs(t, yy, asm.params, asm.table, tseg, f1)
                store[k, :, j] = f1
                noise[:, j] = np.maximum(noise[:, j], 64 * EPS * (np.abs(f0) + np.abs(f1)) / hk)
    steps = np.array([2e-5, 2e-5 / 2])[:, None, None] * asm.scale[None, None, :]
    central = (fp - fm) / (2 * steps)
    fwd = (fp - f0[None, :, None]) / steps
    bwd = (f0[None, :, None] - fm) / steps
    est = ((4 * central[1] - central[0]) / 3, np.abs(central[1] - central[0]) / 3)
    sided = [(2 * d[1] - d[0], np.abs(d[1] - d[0])) for d in (fwd, bwd)]
    return est, sided, noise


#: entries far below the global scale of the scaled Jacobian (a global tolerance missed them)
SMALL_ENTRIES = [(L.P1, L.X), (L.P2, L.X), (L.P1, L.XA1)]

CASES = {
    "fixed-area step": (h.Actuator(), h.Step()),
    "fixed-area disturbance": (h.Actuator(), h.Disturbance()),
    "2nd-order valve, PI, force and pressure feedback, Stribeck": (
        h.Actuator().with_values(**{
            "servovalve.order": 2, "controller.ki": 5.0, "controller.force_gain": 1e-5,
            "controller.pressure_gain": 1e-8, "piston.stribeck_friction": 40.0,
        }),
        h.Step(),
    ),
    "independent pressure-compensated, single rod, unequal supplies, 2nd-order valve": (
        h.Actuator(controller=h.IndependentAreaController(), servovalve=h.Servovalve(order=2)).with_values(**{
            "piston.area_1": 8.04e-4, "spool.side2_gradient_ratio": 0.61, "supply.supply_pressure_2": 12e6,
            "supply.return_pressure_2": 0.8e6}),
        h.Step(amplitude=-0.008),
    ),
    "one rigid wall, paper capacitance on side 2, leakage": (
        h.Actuator(accumulator_1=None, chamber_2=h.Chamber(capacitance=1e-14)).with_values(
            **{"piston.leakage_coefficient": 1e-12}),
        h.Step(),
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_analytic_jacobian_matches_differences(name: str) -> None:
    check_jacobian(*CASES[name])


def check_jacobian(act: h.Actuator, exp: h.Experiment, min_small: int = 5) -> None:
    """The analytic Jacobian of ``act`` against Richardson differences at ten points of a run of ``exp``."""
    asm = assemble(act, exp)
    names = asm.layout.state_names
    n = asm.y0.size
    res = h.simulate(act, exp)
    mids = 0.5 * (asm.bounds[:-1] + asm.bounds[1:])
    checked = {"nonzero": 0, "tight": 0, "small": 0}
    loose: set[tuple[str, str]] = set()
    for k in range(3, res.t.size, res.t.size // 9):
        t = res.t[k]
        tseg = mids[min(np.searchsorted(asm.bounds, t, side="right") - 1, mids.size - 1)]
        y = res.states[k].copy()
        jac = np.zeros((n, n))
        dy = np.full(n, np.nan)
        assert actuator_jacobian(t, y, asm.params, asm.table, tseg, jac, np.zeros(32), dy)
        # the derivative it returns alongside is the RHS itself, to the last bit (the
        # integrator uses it as the first stage of the next step)
        dy_rhs = np.empty(n)
        rhs(t, y, asm.params, asm.table, tseg, dy_rhs)
        np.testing.assert_array_equal(dy, dy_rhs)
        (est, err), sided, noise = _richardson(asm, y, t, tseg)
        # every entry against its own estimate: relative 1e-6 plus the estimate's error and
        # roundoff, so that small entries (dp1/dt by x or by xa1) are checked as tightly as big ones
        bound = 1e-6 * np.abs(est) + 4 * err + noise
        bad = np.abs(jac - est) > bound
        for one, one_err in sided:  # exactly on a kink: one branch's derivative
            bad &= np.abs(jac - one) > 1e-6 * np.abs(one) + 4 * one_err + noise
        assert not bad.any(), (f"t = {t}: " + "; ".join(
            f"d{names[i]}/d{names[j]} analytic {jac[i, j]:.6g} vs {est[i, j]:.6g} +- {bound[i, j]:.2g}"
            for i, j in zip(*np.nonzero(bad))))
        # and not vacuously: nearly every non-zero entry is checked to 1e-5 of itself or better
        nonzero = np.abs(est) > noise
        tight = nonzero & (bound <= 1e-5 * np.abs(est))
        checked["nonzero"] += int(nonzero.sum())
        checked["tight"] += int(tight.sum())
        loose.update((names[i], names[j]) for i, j in zip(*np.nonzero(nonzero & ~tight)))
        for i, j in SMALL_ENTRIES:
            if act.accumulator_1 is not None or j != L.XA1:
                checked["small"] += int(tight[i, j])
    assert checked["tight"] >= 0.9 * checked["nonzero"], (checked, loose)
    assert checked["small"] >= min_small, checked


def test_analytic_time_derivative_matches_differences() -> None:
    from hydroact.model.jacobian import actuator_time_derivative

    act = h.Actuator()
    for exp in (h.Step(start_time=0.01), h.Disturbance()):
        asm = assemble(act, exp)
        res = h.simulate(act, exp)
        mids = 0.5 * (asm.bounds[:-1] + asm.bounds[1:])
        checked = 0
        for k in range(5, res.t.size, 37):
            t = res.t[k]
            tseg = mids[min(np.searchsorted(asm.bounds, t, side="right") - 1, mids.size - 1)]
            if np.min(np.abs(asm.bounds - t)) < 1e-6:
                continue  # central differences straddling a breakpoint are meaningless
            y = res.states[k].copy()
            ft = np.zeros(L.N_STATES)
            assert actuator_time_derivative(t, y, asm.params, asm.table, tseg, ft)
            d = 1e-7
            f1, f2 = np.empty(L.N_STATES), np.empty(L.N_STATES)
            rhs(t + d, y, asm.params, asm.table, tseg, f1)
            rhs(t - d, y, asm.params, asm.table, tseg, f2)
            ref = (f1 - f2) / (2 * d)
            np.testing.assert_allclose(ft, ref, rtol=0, atol=1e-6 * max(np.abs(ref).max(), 1.0))
            checked += 1
        assert checked > 10
    # linear command interpolation is left to finite differences
    series = h.CommandSeries(time=(0.0, 0.1), position=(0.0, 0.01), duration=0.1)
    asm = assemble(act, series)
    assert not actuator_time_derivative(0.05, asm.y0.copy(), asm.params, asm.table, 0.05, np.zeros(L.N_STATES))
