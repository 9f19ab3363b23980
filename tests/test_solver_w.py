"""The Rosenbrock-W method ROS34PW2 (:class:`hydroact.simulate.Ros34PW2`, opt-in).

Checked against what its coefficients must satisfy (order conditions up to 3,
L-stability, its continuous extension's end value), for its measured order on a
nonlinear problem with a known exact solution whose Jacobian changes along the run,
with a fresh Jacobian every step and with the one of the first step kept to the end
(a W-method keeps its order with any matrix), for the 10x tolerance-implied error on
the reference problems at rtol 1e-2..1e-10, and on the cavitating servo against an
rtol 1e-10 Rodas4 run. Expected values are closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import Actuator, Rodas4, Step, simulate, simulate_batch
from hydroact.errors import ParameterError
from hydroact.simulate import Ros34PW2
from hydroact.solver import problems, rosw
from tests.test_solver import oscillator_exact
from tests.test_solver_domain import cavitating_servo

TAB = np.zeros((3, 1))
NEVER = 10**9  # reuse: the first step's Jacobian to the end


def run(prob, y0, t_end, reuse, h=None, rtol=1e3, t_out=None):
    """Integrate a reference problem with ROS34PW2; fixed step h if given, else adaptive."""
    y0 = np.asarray(y0, dtype=float)
    n = y0.size
    t_out = np.array([t_end]) if t_out is None else np.asarray(t_out, dtype=float)
    y_out = np.full((t_out.size, n), np.nan)
    tol, h0, hmax = (1e3, h, h) if h is not None else (rtol, 1e-6, math.inf)
    status, _, y_last, stats = rosw.integrate_w(
        np.asarray(prob, dtype=float), TAB, y0, t_out, np.array([0.0, t_end]), np.arange(n, dtype=np.int64),
        np.zeros(0, dtype=np.int64), tol, np.full(n, tol), np.ones(n), h0, hmax, 1_000_000, y_out, True, reuse)
    assert status == 0
    return np.asarray(y_last), np.asarray(stats), y_out


def nonlinear_exact(t):
    return 1.0 + 0.5 * np.sin(t)


def test_coefficients() -> None:
    """Order conditions of order <= 3 (b) and <= 2 (b_hat), R(inf) = 0, the extension ends at y_new."""
    al, gm, b, bh = rosw.ALPHA_STD, rosw.GAMMA_STD, rosw.B_STD, rosw.BHAT_STD
    g = rosw.GAMMA
    a_i = al.sum(axis=1)
    beta = al + gm - np.diag(np.diag(gm))  # alpha_ij + gamma_ij below the diagonal
    b_i = beta.sum(axis=1)
    for w in (b, bh):
        assert abs(w.sum() - 1.0) < 1e-14
        assert abs(w @ b_i - (0.5 - g)) < 1e-14
    assert abs(b @ a_i**2 - 1.0 / 3.0) < 1e-14
    assert abs(b @ (beta @ b_i) - (1.0 / 6.0 - g + g * g)) < 1e-14
    assert abs(bh @ a_i**2 - 1.0 / 3.0) > 1e-3  # the embedded solution is really of order 2
    big = al + gm
    assert abs(1.0 - b @ np.linalg.solve(big, np.ones(4))) < 1e-13  # L-stable: R(z) -> 0
    assert np.allclose(rosw.DENSE.sum(axis=0), rosw.M, atol=1e-13)


@pytest.mark.parametrize("reuse", [1, NEVER])
def test_order_three_with_fresh_and_stale_jacobian(reuse: int) -> None:
    """Fixed steps on y' = -10 (y^2 - s^2) + s': the error at t = 1 falls as h^3 either way
    (approaching 3 from below: 2.7-2.95 over these steps)."""
    errs = []
    for n_steps in (80, 160, 320, 640):
        y, stats, _ = run([problems.NONLINEAR_PR, -10.0], [1.0], 1.0, reuse, h=1.0 / n_steps)
        errs.append(abs(y[0] - nonlinear_exact(1.0)))
        assert stats[3] == (n_steps if reuse == 1 else 1)
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.6) and np.all(orders < 3.4) and orders[-1] > 2.85, orders


def test_order_three_on_the_oscillator() -> None:
    errs = []
    for n_steps in (100, 200, 400):
        y, _, _ = run([problems.DAMPED_OSCILLATOR, 10.0, 0.1], [1.0, 0.0], 1.0, 1, h=1.0 / n_steps)
        errs.append(abs(y[0] - float(oscillator_exact(1.0, 10.0, 0.1))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.7), orders


@pytest.mark.parametrize("reuse", [1, NEVER])
def test_dense_output_order(reuse: int) -> None:
    """Outputs between the steps (a 1001-point grid) converge at about order 3 too."""
    t_out = np.linspace(0.0, 2.0, 1001)
    errs = []
    for n_steps in (40, 80, 160):
        _, _, y_out = run([problems.NONLINEAR_PR, -10.0], [1.0], 2.0, reuse, h=2.0 / n_steps, t_out=t_out)
        errs.append(np.max(np.abs(y_out[:, 0] - nonlinear_exact(t_out))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2.4), orders


@pytest.mark.parametrize("reuse", [1, rosw.DEFAULT_REUSE, NEVER])
@pytest.mark.parametrize("lam", [-10.0, -1e4])
def test_within_ten_times_the_implied_error(reuse: int, lam: float) -> None:
    """Adaptive, rtol = atol 1e-2..1e-10: every output within 10 (atol + rtol |y|) of the exact solution
    (stiff, lam = -1e4, with a Jacobian kept: the order is reduced there, the error control must hold)."""
    t_out = np.linspace(0.0, 10.0, 2001)
    exact = nonlinear_exact(t_out)
    for rtol in 10.0 ** -np.arange(2, 11):
        _, _, y_out = run([problems.NONLINEAR_PR, lam], [1.0], 10.0, reuse, rtol=rtol, t_out=t_out)
        ratio = np.max(np.abs(y_out[:, 0] - exact) / (rtol + rtol * np.abs(exact)))
        assert ratio < 10.0, (rtol, ratio)


@pytest.mark.parametrize("reuse", [1, rosw.DEFAULT_REUSE])
def test_oscillator_and_prothero_robinson_within_ten_times(reuse: int) -> None:
    t_out = np.linspace(0.0, 3.0, 601)
    x_ex = oscillator_exact(t_out, 10.0, 0.1)
    for rtol in 10.0 ** -np.arange(2, 11):
        _, _, y_out = run([problems.DAMPED_OSCILLATOR, 10.0, 0.1], [1.0, 0.0], 3.0, reuse, rtol=rtol, t_out=t_out)
        assert np.max(np.abs(y_out[:, 0] - x_ex) / (rtol + rtol * np.abs(x_ex))) < 10.0, rtol
        _, _, y_out = run([problems.PROTHERO_ROBINSON, -1e4], [0.0], 3.0, reuse, rtol=rtol, t_out=t_out)
        s = np.sin(t_out)
        assert np.max(np.abs(y_out[:, 0] - s) / (rtol + rtol * np.abs(s))) < 10.0, rtol


@pytest.fixture(scope="module")
def servo_reference():
    act, exp = cavitating_servo()
    return act, exp, simulate(act, exp, Rodas4(rtol=1e-10))


@pytest.mark.parametrize("reuse", [1, rosw.DEFAULT_REUSE])
@pytest.mark.parametrize("rtol", [1e-2, 1e-3, 1e-4, 1e-6])
def test_cavitating_servo_within_implied_error(servo_reference, rtol: float, reuse: int) -> None:
    """Max position error within 10x rtol x the 1 cm position scale of the rtol 1e-10 Rodas4 run."""
    act, exp, ref = servo_reference
    r = simulate(act, exp, Ros34PW2(rtol=rtol, jacobian_reuse=reuse))
    assert np.max(np.abs(r["x"] - ref["x"])) < 10.0 * rtol * 0.01
    if reuse > 1:
        assert r.stats.jacobians < 0.8 * r.stats.accepted_steps  # the Jacobian is really reused


def test_default_step_matches_rodas4() -> None:
    act, exp = Actuator(), Step()
    ref = simulate(act, exp, Rodas4(rtol=1e-10))
    r = simulate(act, exp, Ros34PW2(rtol=1e-6))
    assert np.max(np.abs(r["x"] - ref["x"])) < 10.0 * 1e-6 * 0.01


@pytest.mark.parametrize("value", [0, rosw.MAX_REUSE + 1, 2.5, True])
def test_bad_reuse_refused(value) -> None:
    with pytest.raises(ParameterError, match="jacobian_reuse"):
        Ros34PW2(jacobian_reuse=value)


def test_batch_refuses_it() -> None:
    with pytest.raises(TypeError, match="Rodas4"):
        simulate_batch([Actuator()], Step(), Ros34PW2())
