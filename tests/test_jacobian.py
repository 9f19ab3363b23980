"""The analytic Jacobian of the actuator model equals central finite differences of the RHS."""

from __future__ import annotations

import numpy as np
import pytest

import hydroact as h
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.jacobian import actuator_jacobian
from hydroact.model.rhs import rhs


def _central_fd(asm, y, t, tseg):
    n = y.size
    jac = np.zeros((n, n))
    f1, f2 = np.empty(n), np.empty(n)
    for j in range(n):
        d = 1e-6 * max(abs(y[j]), asm.scale[j])
        yp, ym = y.copy(), y.copy()
        yp[j] += d
        ym[j] -= d
        rhs(t, yp, asm.params, asm.table, tseg, f1)
        rhs(t, ym, asm.params, asm.table, tseg, f2)
        jac[:, j] = (f1 - f2) / (2 * d)
    return jac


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
    "one rigid wall, paper capacitance on side 2, leakage": (
        h.Actuator(accumulator_1=None, chamber_2=h.Chamber(capacitance=1e-14)).with_values(
            **{"piston.leakage_coefficient": 1e-12}),
        h.Step(),
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_analytic_jacobian_matches_differences(name: str) -> None:
    act, exp = CASES[name]
    asm = assemble(act, exp)
    res = h.simulate(act, exp)
    mids = 0.5 * (asm.bounds[:-1] + asm.bounds[1:])
    for k in range(3, res.t.size, res.t.size // 9):
        t = res.t[k]
        tseg = mids[min(np.searchsorted(asm.bounds, t, side="right") - 1, mids.size - 1)]
        y = res.states[k].copy()
        jac = np.zeros((L.N_STATES, L.N_STATES))
        dy = np.full(L.N_STATES, np.nan)
        assert actuator_jacobian(t, y, asm.params, asm.table, tseg, jac, np.zeros(32), dy)
        # the derivative it returns alongside is the RHS itself, to the last bit (the
        # integrator uses it as the first stage of the next step)
        dy_rhs = np.empty(L.N_STATES)
        rhs(t, y, asm.params, asm.table, tseg, dy_rhs)
        np.testing.assert_array_equal(dy, dy_rhs)
        ref = _central_fd(asm, y, t, tseg)
        # compare in scaled units so that Pa and m entries weigh alike
        a = jac * asm.scale[None, :] / asm.scale[:, None]
        b = ref * asm.scale[None, :] / asm.scale[:, None]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5 * np.abs(b).max(), err_msg=f"t = {t}")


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
