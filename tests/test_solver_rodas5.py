"""The order-5 Rosenbrock method Rodas5P (:class:`hydroact.Rodas5P`, opt-in).

Checked against what its coefficients must satisfy (the 17 order conditions of order
<= 5 for the solution, those of order <= 4 for the embedded solution and for the
continuous extension at several points of the step, L-stability of both), for its
measured order on problems with known exact solutions (the reference problems of
tests/test_solver.py), for the 10x tolerance-implied error at rtol 1e-2..1e-10, for the
physical-domain rejection on the cavitating servo, and against Rodas4 at tight tolerance
on the default step and disturbance. Expected values are closed forms or an rtol 1e-10
Rodas4 run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import Actuator, Disturbance, Rodas4, Rodas5P, SquareWave, Step, simulate, simulate_batch
from hydroact.errors import ParameterError
from hydroact.model import layout as L
from hydroact.solver import problems, rodas, rodas5
from hydroact.solver.domain import STAGE_WIDTHS
from tests.test_solver import observed_orders, oscillator_exact
from tests.test_solver_domain import cavitating_servo

TAB = np.zeros((3, 1))


def run(prob, y0, t_end, h=None, rtol=1e3, t_out=None):
    """Integrate a reference problem with Rodas5P; fixed step h if given, else adaptive."""
    y0 = np.asarray(y0, dtype=float)
    n = y0.size
    t_out = np.array([t_end]) if t_out is None else np.asarray(t_out, dtype=float)
    y_out = np.full((t_out.size, n), np.nan)
    tol, h0, hmax = (1e3, h, h) if h is not None else (rtol, 1e-6, math.inf)
    status, _, y_last, stats = rodas5.integrate5(
        np.asarray(prob, dtype=float), TAB, y0, t_out, np.array([0.0, t_end]), np.arange(n, dtype=np.int64),
        np.zeros(0, dtype=np.int64), tol, np.full(n, tol), np.ones(n), h0, hmax, 1_000_000, y_out, True)
    assert status == rodas.SUCCESS
    return np.asarray(y_last), np.asarray(stats), y_out


# ---- the coefficients ------------------------------------------------------------------------------


def _trees(order: int) -> list[tuple]:
    """Rooted trees with ``order`` vertices, each a tuple of its subtrees (sorted, so each tree once)."""
    if order == 1:
        return [()]
    out: set[tuple] = set()

    def grow(rem: int, kids: tuple) -> None:
        if rem == 0:
            out.add(tuple(sorted(kids)))
            return
        for o in range(1, rem + 1):
            for t in _trees(o):
                grow(rem - o, kids + (t,))

    grow(order - 1, ())
    return sorted(out)


def _size(t: tuple) -> int:
    return 1 + sum(_size(c) for c in t)


def _density(t: tuple) -> int:
    return _size(t) * math.prod(_density(c) for c in t)


def _standard_form() -> tuple[np.ndarray, np.ndarray]:
    """alpha_ij and gamma_ij (Hairer & Wanner IV.7) from the transformed a_ij, c_ij:
    Gamma^-1 = diag(1/gamma) - C, alpha = A Gamma."""
    a = np.zeros((8, 8))
    c = np.zeros((8, 8))
    for st in range(1, 8):
        base = st * (st - 1) // 2
        a[st, :st] = rodas5.A[base:base + st]
        c[st, :st] = rodas5.C[base:base + st]
    gam = np.linalg.inv(np.eye(8) / rodas5.GAMMA - c)
    return a @ gam, gam


def _residuals(w: np.ndarray, max_order: int, theta: float = 1.0) -> np.ndarray:
    """sum_j w_j Phi_j(t) - theta^|t| / gamma(t) over the trees of order <= max_order (Rosenbrock
    elementary weights: beta = alpha + Gamma where a vertex has one child, alpha where it has more)."""
    alpha, gam = _standard_form()
    beta = alpha + gam

    def phi(t: tuple) -> np.ndarray:
        if not t:
            return np.ones(8)
        if len(t) == 1:
            return beta @ phi(t[0])
        return np.prod([alpha @ phi(c) for c in t], axis=0)

    return np.array([w @ phi(t) - theta ** _size(t) / _density(t)
                     for o in range(1, max_order + 1) for t in _trees(o)])


def test_order_conditions() -> None:
    """17 conditions of order <= 5 hold for the solution, the 8 of order <= 4 for the embedded one
    (which misses order 5: a real order-4 estimate); stage times and f_t weights are the row sums."""
    assert [len(_trees(o)) for o in range(1, 6)] == [1, 1, 2, 4, 9]
    alpha, gam = _standard_form()
    b = rodas5.M @ gam
    b_hat = (rodas5.M - np.eye(8)[7]) @ gam  # the embedded solution: the argument of stage 8
    assert np.max(np.abs(_residuals(b, 5))) < 1e-12
    assert np.max(np.abs(_residuals(b_hat, 4))) < 1e-12
    assert np.max(np.abs(_residuals(b_hat, 5))) > 1e-3
    np.testing.assert_allclose(alpha.sum(axis=1), rodas5.ALPHA, atol=1e-13)
    np.testing.assert_allclose(gam.sum(axis=1), rodas5.GAMMAI, atol=1e-13)


def test_l_stable_and_stiffly_accurate() -> None:
    """R(z) -> 0 as z -> -inf for the solution and the embedded one; |R(z)| <= 1 on the negative axis
    and the imaginary axis (A-stable on both)."""
    alpha, gam = _standard_form()
    beta = alpha + gam
    for w in (rodas5.M @ gam, (rodas5.M - np.eye(8)[7]) @ gam):
        assert abs(1.0 - w @ np.linalg.solve(beta, np.ones(8))) < 1e-12
        for z in np.concatenate((-np.logspace(-3, 6, 200), 1j * np.logspace(-3, 6, 200))):
            assert abs(1.0 + z * w @ np.linalg.solve(np.eye(8) - z * beta, np.ones(8))) <= 1.0 + 1e-12


@pytest.mark.parametrize("theta", [0.2, 0.5, 0.9])
def test_continuous_extension_order_conditions(theta: float) -> None:
    """The extension at s = theta: the 8 conditions of order <= 4 (its order), not those of order 5."""
    _, gam = _standard_form()
    h = rodas5.H
    w = (theta * rodas5.M + theta * (1.0 - theta) * (h[0] + theta * (h[1] + theta * h[2]))) @ gam
    assert np.max(np.abs(_residuals(w, 4, theta))) < 1e-12
    assert np.max(np.abs(_residuals(w, 5, theta))) > 1e-4


# ---- measured order -------------------------------------------------------------------------------


def test_order_five_on_the_nonlinear_problem() -> None:
    """Fixed steps on y' = -2 (y^2 - s^2) + s', exact y = s: the error at t = 1 falls as h^5
    (measured 4.85-4.92; its Jacobian changes along the run)."""
    errs = []
    for n_steps in (10, 20, 40, 80):
        y, stats, _ = run([problems.NONLINEAR_PR, -2.0], [1.0], 1.0, h=1.0 / n_steps)
        assert stats[0] == n_steps and stats[1] == 0
        errs.append(abs(y[0] - (1.0 + 0.5 * math.sin(1.0))))
    orders = observed_orders(errs)
    assert np.all((orders > 4.6) & (orders < 5.4)), (orders, errs)


def test_order_at_least_five_on_the_oscillator() -> None:
    """A linear problem sees only the stability function R(z), which matches e^z beyond order 5:
    measured 6.0-6.1 at the step ends."""
    errs = []
    for n_steps in (25, 50, 100):
        y, _, _ = run([problems.DAMPED_OSCILLATOR, 10.0, 0.1], [1.0, 0.0], 1.0, h=1.0 / n_steps)
        errs.append(abs(y[0] - float(oscillator_exact(1.0, 10.0, 0.1))))
    orders = observed_orders(errs)
    assert np.all(orders > 4.6), (orders, errs)


def test_dense_output_order() -> None:
    """Outputs between steps from the order-4 extension: error O(h^5) at fixed steps on the
    oscillator (measured 5.02-5.05), above the step ends' O(h^6) there. (Not on a problem with an
    explicit time dependence from t = 0: its f_t by finite differences over 1.5e-11 s is too
    inexact for errors of 1e-11.)"""
    errs = []
    for h in (0.4, 0.2, 0.1, 0.05):
        t_out = np.arange(0.0, 2.0, h) + 0.37 * h  # never on a step
        _, _, y_out = run([problems.DAMPED_OSCILLATOR, 1.0, 0.1], [1.0, 0.0], 2.0, h=h, t_out=t_out)
        errs.append(np.max(np.abs(y_out[:, 0] - oscillator_exact(t_out, 1.0, 0.1))))
    orders = observed_orders(errs)
    assert np.all((orders > 4.6) & (orders < 5.5)), (orders, errs)


# ---- tolerance-implied accuracy -------------------------------------------------------------------


@pytest.mark.parametrize("rtol", [10.0 ** -k for k in range(2, 11)])
def test_no_tolerance_is_far_from_the_exact_solution(rtol: float) -> None:
    """As for Rodas4 (test_solver_domain): rtol = atol 1e-2..1e-10, every output within 10x
    atol + rtol |y| of the exact solution (the oscillator, stiff Prothero-Robinson, and the
    stiff nonlinear problem whose Jacobian changes along the run)."""
    t_out = np.linspace(0.0, 5.0, 101)
    for problem, y0, t_end, scale, exact in (
            ([problems.DAMPED_OSCILLATOR, 1.0, 0.1], [1.0, 0.0], 5.0, 1.0, oscillator_exact(t_out, 1.0, 0.1)),
            ([problems.PROTHERO_ROBINSON, -1e4], [0.0], 2.0, 0.4, np.sin(t_out * 0.4)),
            ([problems.NONLINEAR_PR, -1e4], [1.0], 5.0, 1.0, 1.0 + 0.5 * np.sin(t_out))):
        _, _, y = run(problem, y0, t_end, rtol=rtol, t_out=t_out * scale)
        ratio = np.max(np.abs(y[:, 0] - exact) / (rtol + rtol * np.abs(exact)))
        assert ratio <= 10.0, (problem, ratio)


@pytest.fixture(scope="module")
def servo_reference():
    act, exp = cavitating_servo()
    return act, exp, simulate(act, exp, Rodas4(rtol=1e-10))


@pytest.mark.parametrize("rtol", [1e-2, 1e-3, 1e-4, 1e-7])
def test_cavitating_servo_within_implied_error(servo_reference, rtol: float) -> None:
    """Stages that cross the cavitation floor are rejected (counted), and the run stays within
    10x rtol x the 1 cm position scale of the converged one, its accepted pressures above the floor."""
    act, exp, ref = servo_reference
    r = simulate(act, exp, Rodas5P(rtol=rtol))
    assert np.max(np.abs(r["x"] - ref["x"])) <= 10.0 * rtol * 0.01
    assert min(r.states[:, L.P1].min(), r.states[:, L.P2].min()) > act.fluid.vapour_pressure - STAGE_WIDTHS * 1e4
    if rtol >= 1e-3:
        assert r.stats.domain_rejections > 0


@pytest.mark.parametrize("experiment", [Step(duration=0.1), Disturbance()], ids=["step", "disturbance"])
def test_agrees_with_rodas4_at_tight_tolerance(experiment) -> None:
    """The default actuator: position within 10x rtol x 1 cm of Rodas4 at rtol 1e-10, every metric
    within 1e-5 relative (in fewer steps: the higher order)."""
    ref = simulate(Actuator(), experiment, Rodas4(rtol=1e-10))
    r = simulate(Actuator(), experiment, Rodas5P(rtol=1e-8))
    assert np.max(np.abs(r["x"] - ref["x"])) <= 10.0 * 1e-8 * 0.01
    assert r.stats.accepted_steps < 0.5 * ref.stats.accepted_steps
    a, b = ref.metrics(), r.metrics()
    for k, v in a.items():
        if isinstance(v, float) and math.isfinite(v) and abs(v) > 1e-12:
            assert b[k] == pytest.approx(v, rel=1e-5, abs=1e-9), k


# ---- the API --------------------------------------------------------------------------------------


def test_batch_rows_equal_single_runs_bit_for_bit() -> None:
    exp = SquareWave(duration=0.2, frequency=5.0, amplitude=0.01, sample_time=1e-3)
    acts = [Actuator().with_values(**{"accumulators.stiffness": float(k)}) for k in (1e4, 1e8)]
    solver = Rodas5P(rtol=1e-7)
    batch = simulate_batch(acts, exp, solver, output="both")
    for i, (act, row) in enumerate(zip(acts, batch.results, strict=True)):
        single = simulate(act, exp, solver)
        assert row is not None and batch.metrics is not None
        np.testing.assert_array_equal(row.states, single.states)
        assert row.stats.accepted_steps == single.stats.accepted_steps
        assert batch.metrics["rise_time"][i] == single.metrics()["rise_time"]


@pytest.mark.parametrize("field, value", [("rtol", 0.0), ("rtol", 1.0), ("max_steps", 0), ("first_step", -1.0),
                                          ("atol_factor", math.nan)])
def test_bad_options_refused(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"Rodas5P.{field}"):
        Rodas5P(**{field: value})
