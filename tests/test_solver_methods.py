"""The explicit method and the stiffness switching of the compiled integrator.

Tsitouras 5(4) is checked against what its coefficients must satisfy (the order
conditions up to order 5, its stability interval on the negative real axis) and for its
measured order on problems with known exact solutions; the automatic switching
(:class:`hydroact.Tsit5Rodas4`) for going implicit on a stiff problem, staying explicit
on a non-stiff one, for the tolerance-implied accuracy at every tolerance, and for the
physical-domain rejection in its explicit phases. Expected values are closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import Actuator, Rodas4, SquareWave, Step, Tsit5Rodas4, simulate, simulate_batch
from hydroact.model import layout as L
from hydroact.solver import rodas, tsit5
from hydroact.solver.rodas import _spectral_radius
from tests.test_solver import observed_orders, oscillator_exact
from tests.test_solver_domain import cavitating_servo

TAB = np.zeros((3, 1))


def run(prob, y0, t_end, method, h=None, rtol=1e3, t_out=None, max_steps=1_000_000):
    """Integrate a reference problem with ``method``; fixed step h if given, else adaptive."""
    y0 = np.asarray(y0, dtype=float)
    n = y0.size
    t_out = np.array([t_end]) if t_out is None else np.asarray(t_out, dtype=float)
    y_out = np.full((t_out.size, n), np.nan)
    tol, h0, hmax = (1e3, h, h) if h is not None else (rtol, 1e-6, math.inf)
    status, _, y_last, stats = rodas.integrate(
        np.asarray(prob, dtype=float), TAB, y0, t_out, np.array([0.0, t_end]), np.arange(n, dtype=np.int64),
        np.zeros(0, dtype=np.int64), tol, np.full(n, tol), np.ones(n), h0, hmax, max_steps, y_out, True, method)
    assert status == rodas.SUCCESS
    return np.asarray(y_last), np.asarray(stats), y_out


def _full_tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.zeros((7, 7))
    for st in range(1, 7):
        base = st * (st - 1) // 2
        a[st, :st] = tsit5.A[base:base + st] if st < 6 else tsit5.B[:6]
    return a, tsit5.B, tsit5.C


def test_tsit5_order_conditions() -> None:
    """The 17 conditions of order <= 5 hold for b (order 5); the embedded weights b - E meet those of order <= 4."""
    a, b, c = _full_tableau()
    assert np.allclose(a.sum(axis=1), c, atol=1e-14)

    def conditions(w: np.ndarray, order: int) -> list[float]:
        ac, ac2, ac3 = a @ c, a @ c**2, a @ c**3
        res = [w.sum() - 1, w @ c - 1 / 2]
        if order >= 3:
            res += [w @ c**2 - 1 / 3, w @ ac - 1 / 6]
        if order >= 4:
            res += [w @ c**3 - 1 / 4, w @ (c * ac) - 1 / 8, w @ ac2 - 1 / 12, w @ (a @ ac) - 1 / 24]
        if order >= 5:
            res += [w @ c**4 - 1 / 5, w @ (c**2 * ac) - 1 / 10, w @ (c * ac2) - 1 / 15, w @ (c * (a @ ac)) - 1 / 30,
                    w @ ac**2 - 1 / 20, w @ ac3 - 1 / 20, w @ (a @ (c * ac)) - 1 / 40, w @ (a @ ac2) - 1 / 60,
                    w @ (a @ (a @ ac)) - 1 / 120]
        return res

    assert np.max(np.abs(conditions(b, 5))) < 1e-12
    assert np.max(np.abs(conditions(b - tsit5.E, 4))) < 1e-12
    assert np.max(np.abs(conditions(b - tsit5.E, 5))) > 1e-4  # the embedded pair is really of order 4


def test_tsit5_stability_interval() -> None:
    """|R(z)| <= 1 on the negative real axis up to about -3.5 (the declared radius lies inside)."""
    a, b, _ = _full_tableau()

    def amplification(z: float) -> float:
        return abs(1.0 + z * b @ np.linalg.solve(np.eye(7) - z * a, np.ones(7)))

    xs = -np.linspace(0.0, 4.0, 4001)
    r = np.array([amplification(x) for x in xs])
    edge = -xs[np.argmax(r > 1.0 + 1e-12)]
    assert 3.4 < edge < 3.6
    assert tsit5.STABILITY_RADIUS < edge


def test_tsit5_continuous_extension_is_c1_and_matches_the_step() -> None:
    """b_i(1) = b_i, b_i'(0) = [i = 1], b_i'(1) = [i = 7] (the extension's slopes are f at the ends)."""
    d = tsit5.DENSE
    powers = np.arange(1, 5)
    np.testing.assert_allclose(d.sum(axis=0), tsit5.B, atol=1e-13)
    np.testing.assert_allclose(d[0], [1, 0, 0, 0, 0, 0, 0], atol=1e-13)
    np.testing.assert_allclose(powers @ d, [0, 0, 0, 0, 0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("problem, y0, exact", [
    ([1.0, -1.0], [0.0], np.sin),
    ([2.0, 1.0, 0.1], [1.0, 0.0], lambda t: oscillator_exact(t, 1.0, 0.1)),
], ids=["prothero-robinson", "oscillator"])
def test_tsit5_measured_order(problem, y0, exact) -> None:
    """Fixed steps halving from h = 0.4 over 8 s: the largest error at the step ends t = 0.8 k falls
    by 2^5 per halving (order 5; measured 5.1-5.4)."""
    t_out = 0.8 * np.arange(1, 11)
    errs = []
    for h in (0.4, 0.2, 0.1, 0.05):
        _, stats, y = run(problem, y0, 8.0, rodas.TSIT5, h=h, t_out=t_out)
        assert stats[1] == 0 and stats[6] == stats[0] == round(8.0 / h) and stats[3] == 0  # explicit, no Jacobian
        errs.append(np.max(np.abs(y[:, 0] - exact(t_out))))
    orders = observed_orders(errs)
    assert np.all((orders > 4.7) & (orders < 5.8)), f"observed orders {orders}, errors {errs}"


def test_tsit5_dense_output_order() -> None:
    """Outputs between steps from the extension (order 4): error O(h^5) at fixed steps."""
    errs = []
    for h in (0.1, 0.05, 0.025):
        t_out = np.arange(0.0, 2.0, h) + 0.37 * h
        _, _, y_out = run([1.0, -1.0], [0.0], 2.0, rodas.TSIT5, h=h, t_out=t_out)
        errs.append(np.max(np.abs(y_out[:, 0] - np.sin(t_out))))
    orders = observed_orders(errs)
    assert np.all((orders > 4.5) & (orders < 5.6)), orders


def test_auto_goes_implicit_on_a_stiff_problem_and_stays_explicit_on_a_smooth_one() -> None:
    y, stats, _ = run([1.0, -1e4], [0.0], 2.0, rodas.AUTO, rtol=1e-6)
    assert stats[7] >= 1 and stats[6] <= 20 < stats[0]  # switched after a few explicit steps
    assert abs(y[0] - math.sin(2.0)) < 1e-5
    explicit_only = run([1.0, -1e4], [0.0], 2.0, rodas.TSIT5, rtol=1e-6)[1]
    assert stats[0] + stats[1] < 0.1 * (explicit_only[0] + explicit_only[1])  # explicit alone: stability-bound
    _, stats, _ = run([2.0, 1.0, 0.1], [1.0, 0.0], 5.0, rodas.AUTO, rtol=1e-6)
    assert stats[7] == 0 and stats[6] == stats[0] and stats[3] == 0


@pytest.mark.parametrize("rtol", [10.0 ** -k for k in range(2, 11)])
def test_auto_no_tolerance_is_far_from_the_exact_solution(rtol: float) -> None:
    """As for Rodas4 (test_solver_domain): every output within 10x atol + rtol |y| of the exact solution."""
    t_out = np.linspace(0.0, 5.0, 101)
    for problem, y0, t_end, scale, exact in (
            ([2.0, 1.0, 0.1], [1.0, 0.0], 5.0, 1.0, oscillator_exact(t_out, 1.0, 0.1)),
            ([1.0, -1e4], [0.0], 2.0, 0.4, np.sin(t_out * 0.4))):
        _, _, y = run(problem, y0, t_end, rodas.AUTO, rtol=rtol, t_out=t_out * scale)
        assert np.max(np.abs(y[:, 0] - exact) / (rtol + rtol * np.abs(exact))) <= 10.0


@pytest.fixture(scope="module")
def servo_reference():
    act, exp = cavitating_servo()
    return act, exp, simulate(act, exp, Rodas4(rtol=1e-10))


@pytest.mark.parametrize("rtol", [1e-2, 1e-3, 1e-5])
def test_auto_cavitating_servo_within_implied_error(servo_reference, rtol: float) -> None:
    """Explicit phases on the cavitating servo (a few at loose tolerances, where Rodas4's steps lie
    beyond Tsit5's stability limit; most steps at 1e-5, the cavitation episodes on Rodas4): within
    10x rtol x 1 cm of the converged run. (All explicit at 1e-5, one cavitation episode put the
    piston 18x that far off.)"""
    act, exp, ref = servo_reference
    r = simulate(act, exp, Tsit5Rodas4(rtol=rtol))
    assert r.stats.explicit_steps > (0.5 * r.stats.accepted_steps if rtol <= 1e-5 else 0)
    assert r.stats.switches >= 2
    assert np.max(np.abs(r["x"] - ref["x"])) <= 10.0 * rtol * 0.01
    assert min(r.states[:, L.P1].min(), r.states[:, L.P2].min()) > act.fluid.vapour_pressure


def test_explicit_phases_reject_steps_outside_the_domain(servo_reference) -> None:
    """Tsit5 alone (no switching) on the servo at a loose tolerance: its stages cross the
    cavitation floor, are rejected, and the run still ends near the converged one."""
    act, exp, ref = servo_reference
    from hydroact.model.assembly import assemble

    asm = assemble(act, exp)
    y_out = np.empty((asm.times.size, L.N_STATES))
    status, _, _, stats = rodas.integrate(asm.params, asm.table, asm.y0, asm.times, asm.bounds, asm.implicit,
                                          asm.explicit, 1e-3, 1e-3 * asm.scale, asm.scale, 1e-6, math.inf, 10**6,
                                          y_out, True, rodas.TSIT5)
    assert status == rodas.SUCCESS and stats[5] > 0 and stats[6] == stats[0]
    assert np.max(np.abs(y_out[:, L.X] - ref["x"])) <= 10.0 * 1e-3 * 0.01


def test_spectral_radius_estimate() -> None:
    """The power iteration converges to max |lambda|: a dominant real eigenvalue (-5), and a
    dominant complex pair (-0.5 +- 3i, |lambda| = 3.04) where |J v| / |v| alone oscillates."""
    q = np.linalg.qr(np.random.default_rng(3).normal(size=(4, 4)))[0]
    real = np.diag([-5.0, -1.0, 0.5, -0.1])
    pair = np.array([[-0.5, 3.0, 0, 0], [-3.0, -0.5, 0, 0], [0, 0, -0.2, 0], [0, 0, 0, 0.1]])
    imp = np.arange(4, dtype=np.int64)
    for block, expected in ((real, 5.0), (pair, math.hypot(0.5, 3.0))):
        jac = q @ block @ q.T
        v, w = np.full(4, 0.5), np.empty(4)
        for _ in range(40):
            est = _spectral_radius(jac, imp, np.ones(4), np.ones(4), v, w)
        assert est == pytest.approx(expected, rel=0.02)


def test_auto_batch_rows_equal_single_runs_bit_for_bit() -> None:
    exp = SquareWave(duration=0.3, frequency=5.0, amplitude=0.01, sample_time=1e-3)
    acts = [Actuator().with_values(**{"accumulators.stiffness": float(k)}) for k in (1e4, 1e6, 1e8)]
    acts.append(Actuator().replace(accumulator_1=None, accumulator_2=None))
    solver = Tsit5Rodas4(rtol=1e-6)
    batch = simulate_batch(acts, exp, solver)
    for act, row in zip(acts, batch.results, strict=True):
        single = simulate(act, exp, solver)
        assert row is not None
        np.testing.assert_array_equal(row.states, single.states)
        assert row.stats.explicit_steps == single.stats.explicit_steps


def test_auto_step_metrics_agree_with_rodas4() -> None:
    """Same physics: the default step's metrics agree with Rodas4 at a tight tolerance to 1e-5."""
    a = simulate(Actuator(), Step(duration=0.1), Rodas4(rtol=1e-9)).metrics()
    b = simulate(Actuator(), Step(duration=0.1), Tsit5Rodas4(rtol=1e-7)).metrics()
    for k, v in a.items():
        if isinstance(v, float) and math.isfinite(v) and abs(v) > 1e-12:
            assert b[k] == pytest.approx(v, rel=1e-5, abs=1e-9), k
