"""Verification of the component physics in :mod:`hydroact.physics`.

Every expected value below is either a closed-form formula evaluated here with
NumPy/math, or a published number (Hopsan's 4/3-valve component test; Merritt's
valve coefficients). None of them is
hydroact output pasted back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydroact.physics import (
    accumulator_force,
    cavitation_factor,
    end_stop_force,
    friction_force,
    orifice_flow,
    spool_edge_areas,
)

CD = 0.67
RHO = 890.0
P_LAM = 1.0e4


def turbulent(area: float, dp: float, cd: float = CD, rho: float = RHO) -> float:
    """Textbook sharp-edged orifice: q = cd a sqrt(2|dp|/rho) sign(dp)."""
    return cd * area * math.sqrt(2.0 * abs(dp) / rho) * math.copysign(1.0, dp)


# ----------------------------------------------------------------------------- orifice law


@pytest.mark.parametrize("dp", [1e5, 1e6, 1e7, 3e7, -1e5, -2e6, -2e7])
def test_orifice_turbulent_limit(dp: float) -> None:
    """For |dp| >> p_lam the regularised law tends to the turbulent law.

    Exact ratio of the regularised to the turbulent law is (1 + (p_lam/dp)^2)^(-1/4),
    i.e. a relative error ~ (p_lam/dp)^2 / 4 < (p_lam/dp)^2.
    """
    a = 2.7e-6
    q = orifice_flow(a, dp, CD, RHO, P_LAM)
    q_t = turbulent(a, dp)
    rel = abs(q - q_t) / abs(q_t)
    assert rel < (P_LAM / dp) ** 2
    # and it is not trivially exact either: the deficit is the predicted one
    assert rel == pytest.approx(0.25 * (P_LAM / dp) ** 2, rel=0.02, abs=1e-15)


def test_orifice_laminar_slope_at_zero() -> None:
    """dq/d(dp) at dp = 0 equals cd a sqrt(2/rho) / sqrt(p_lam) (finite)."""
    a = 2.7e-6
    h = 1e-3  # Pa, << p_lam
    slope = (orifice_flow(a, h, CD, RHO, P_LAM) - orifice_flow(a, -h, CD, RHO, P_LAM)) / (2 * h)
    expected = CD * a * math.sqrt(2.0 / RHO) / math.sqrt(P_LAM)
    assert slope == pytest.approx(expected, rel=1e-9)
    assert orifice_flow(a, 0.0, CD, RHO, P_LAM) == 0.0


@pytest.mark.parametrize("dp", [1.0, 3e3, 1e4, 5e5, 2e7])
def test_orifice_odd_symmetry_and_sign(dp: float) -> None:
    a = 1e-6
    qp = orifice_flow(a, dp, CD, RHO, P_LAM)
    qm = orifice_flow(a, -dp, CD, RHO, P_LAM)
    assert qp > 0.0 > qm
    assert qm == -qp
    assert orifice_flow(0.0, dp, CD, RHO, P_LAM) == 0.0


@settings(max_examples=200, deadline=None)
@given(
    area=st.floats(1e-10, 1e-3),
    dp=st.floats(-5e7, 5e7, allow_nan=False),
    cd=st.floats(0.5, 0.8),
    rho=st.floats(800.0, 1000.0),
    p_lam=st.floats(1e2, 1e5),
)
def test_orifice_flow_has_sign_of_dp(area: float, dp: float, cd: float, rho: float, p_lam: float) -> None:
    q = orifice_flow(area, dp, cd, rho, p_lam)
    assert math.isfinite(q)
    # never the wrong sign; for |dp| near the subnormal range the (laminar, ~1e-14 dp) flow
    # may underflow to exactly zero, which is a floating-point limit, not physics
    assert np.sign(q) in (np.sign(dp), 0.0)
    if abs(dp) > 1e-250:
        assert np.sign(q) == np.sign(dp)


@settings(max_examples=200, deadline=None)
@given(
    area=st.floats(1e-10, 1e-3),
    factor=st.floats(1.0001, 10.0),
    dp=st.floats(-5e7, 5e7, allow_nan=False),
)
def test_orifice_monotone_in_area(area: float, factor: float, dp: float) -> None:
    """|q| grows with the open area at any fixed drop (linearly, in fact)."""
    q1 = abs(orifice_flow(area, dp, CD, RHO, P_LAM))
    q2 = abs(orifice_flow(area * factor, dp, CD, RHO, P_LAM))
    assert q2 >= q1
    if dp != 0.0:
        assert q2 == pytest.approx(factor * q1, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(dp1=st.floats(-5e7, 5e7, allow_nan=False), dp2=st.floats(-5e7, 5e7, allow_nan=False))
def test_orifice_monotone_in_dp(dp1: float, dp2: float) -> None:
    """q is a non-decreasing function of dp (strictly increasing in exact arithmetic; in
    floating point two drops a few ulps apart may round the other way by an ulp)."""
    lo, hi = min(dp1, dp2), max(dp1, dp2)
    a = 2.7e-6
    q_lo = orifice_flow(a, lo, CD, RHO, P_LAM)
    assert orifice_flow(a, hi, CD, RHO, P_LAM) >= q_lo - 4.0 * np.finfo(float).eps * abs(q_lo)


# ----------------------------------------------------------------------------- Hopsan 4/3 valve

# Hopsan's 4/3 valve component test (engineering-facts.md): all four edges underlapped
# by 0.1 mm, spool d = 0.01 m (area gradient pi d), Cq 0.67, rho 890, pP = 20 MPa,
# pA = pB = 10 MPa, pT = 0.1 MPa, spool stroke +-1 mm.
HOP_W = math.pi * 0.01
HOP_U = 0.1e-3
HOP_XMAX = 1.0e-3
HOP_PP, HOP_PA, HOP_PB, HOP_PT = 20e6, 10e6, 10e6, 0.1e6


def _hopsan_flows(x_spool: float) -> tuple[float, float, float, float]:
    a_s1, a_r1, a_s2, a_r2 = spool_edge_areas(x_spool, HOP_XMAX, HOP_W, HOP_W, -HOP_U, -HOP_U, -HOP_U, -HOP_U)
    q_pa = orifice_flow(a_s1, HOP_PP - HOP_PA, CD, RHO, P_LAM)
    q_at = orifice_flow(a_r1, HOP_PA - HOP_PT, CD, RHO, P_LAM)
    q_pb = orifice_flow(a_s2, HOP_PP - HOP_PB, CD, RHO, P_LAM)
    q_bt = orifice_flow(a_r2, HOP_PB - HOP_PT, CD, RHO, P_LAM)
    return q_pa, q_at, q_pb, q_bt


def test_hopsan_valve_full_opening() -> None:
    """3.47e-3 m^3/s P->A at full opening (x = +1 mm); A->T and P->B shut."""
    q_pa, q_at, q_pb, q_bt = _hopsan_flows(HOP_XMAX)
    assert q_pa == pytest.approx(3.47e-3, rel=0.01)
    assert q_at == 0.0 and q_pb == 0.0
    # beyond the stroke the spool is limited: same flow
    assert _hopsan_flows(2 * HOP_XMAX)[0] == q_pa


def test_hopsan_valve_null_leakage() -> None:
    """6.31e-4 m^3/s drawn from P at null: both underlapped P edges pass flow."""
    q_pa, q_at, q_pb, q_bt = _hopsan_flows(0.0)
    q_from_p = q_pa + q_pb
    assert q_from_p == pytest.approx(6.31e-4, rel=0.01)
    assert q_pa == pytest.approx(q_pb, rel=1e-12)
    assert q_at == pytest.approx(q_bt, rel=1e-12) and q_at > 0.0


def test_spool_edge_areas_laps() -> None:
    """Edge opening rules: overlap = dead band, underlap = open at null, stroke limit."""
    w1, w2, xm = 5e-3, 2.5e-3, 5e-4
    # overlapped by 1e-4: all closed at null and inside the dead band
    for x in (0.0, 0.9e-4, -0.9e-4):
        assert spool_edge_areas(x, xm, w1, w2, 1e-4, 1e-4, 1e-4, 1e-4) == (0.0, 0.0, 0.0, 0.0)
    a = spool_edge_areas(3e-4, xm, w1, w2, 1e-4, 1e-4, 1e-4, 1e-4)
    assert a == pytest.approx((w1 * 2e-4, 0.0, 0.0, w2 * 2e-4), rel=1e-12)
    a = spool_edge_areas(-3e-4, xm, w1, w2, 1e-4, 1e-4, 1e-4, 1e-4)
    assert a == pytest.approx((0.0, w1 * 2e-4, w2 * 2e-4, 0.0), rel=1e-12)
    # clipped at the stroke
    a = spool_edge_areas(1.0, xm, w1, w2, 0.0, 0.0, 0.0, 0.0)
    assert a == pytest.approx((w1 * xm, 0.0, 0.0, w2 * xm), rel=1e-12)


# ----------------------------------------------------------------------------- Merritt coefficients

# Merritt (1967) valve coefficients at null for a matched, symmetric, 4-way valve with
# area gradient w, supply Ps = 19.9 MPa across the valve (return 0).
M_PS = 19.9e6
M_W = math.pi * 0.01
M_XMAX = 1e-3


def load_flow(x: float, p_l: float, lap: float) -> float:
    """Load flow Q_L(x, p_L) of a symmetric valve built from spool_edge_areas + orifice_flow.

    For a matched, symmetric valve feeding a symmetric load, the flow into chamber 1
    equals the flow out of chamber 2, so the two series paths see equal drops and the
    chamber pressures sit symmetrically about Ps/2: with return pressure 0,
    P1 + P2 = Ps and P1 - P2 = P_L give P1 = (Ps + P_L)/2, P2 = (Ps - P_L)/2 (Merritt's
    standing assumption, exact at null). Then Q1 = q_s1 - q_r1 (into 1),
    Q2 = q_r2 - q_s2 (out of 2) and Q_L = (Q1 + Q2)/2.
    """
    a_s1, a_r1, a_s2, a_r2 = spool_edge_areas(x, M_XMAX, M_W, M_W, lap, lap, lap, lap)
    p1 = 0.5 * (M_PS + p_l)
    p2 = 0.5 * (M_PS - p_l)
    q1 = orifice_flow(a_s1, M_PS - p1, CD, RHO, P_LAM) - orifice_flow(a_r1, p1 - 0.0, CD, RHO, P_LAM)
    q2 = orifice_flow(a_r2, p2 - 0.0, CD, RHO, P_LAM) - orifice_flow(a_s2, M_PS - p2, CD, RHO, P_LAM)
    return 0.5 * (q1 + q2)


def _kq(lap: float) -> float:
    dx = 1e-6  # well inside the +-0.1 mm underlap and the stroke
    return (load_flow(dx, 0.0, lap) - load_flow(-dx, 0.0, lap)) / (2 * dx)


def _kc(lap: float) -> float:
    dp = 1e4  # Pa: << Ps, >> roundoff
    return -(load_flow(0.0, dp, lap) - load_flow(0.0, -dp, lap)) / (2 * dp)


def test_merritt_kq0_critically_lapped() -> None:
    """Kq0 = Cd w sqrt(Ps/rho) = 3.147 m^2/s (critical lap)."""
    kq = _kq(0.0)
    assert kq == pytest.approx(3.147, rel=0.01)
    assert kq == pytest.approx(CD * M_W * math.sqrt(M_PS / RHO), rel=1e-6)


def test_merritt_underlapped() -> None:
    """0.1 mm underlap: Kq0 = 6.295 m^2/s, Kc0 = 1.58e-11 m^3/(s Pa), Kp0 = 3.98e11 Pa/m."""
    lap = -0.1e-3
    kq = _kq(lap)
    kc = _kc(lap)
    kp = kq / kc
    assert kq == pytest.approx(6.295, rel=0.01)
    assert kc == pytest.approx(1.58e-11, rel=0.01)
    assert kp == pytest.approx(3.98e11, rel=0.01)
    # and the closed forms themselves
    u = 0.1e-3
    assert kc == pytest.approx(CD * M_W * u * math.sqrt(M_PS / RHO) / M_PS, rel=1e-4)
    assert kp == pytest.approx(2 * M_PS / u, rel=1e-4)


def test_merritt_critically_lapped_no_pressure_sensitivity_at_null() -> None:
    """A critically lapped valve at null passes no flow: Kc0 = 0 (without leakage)."""
    assert _kc(0.0) == 0.0
    assert load_flow(0.0, 0.0, 0.0) == 0.0


# ----------------------------------------------------------------------------- cavitation


def test_cavitation_factor_limits() -> None:
    pv, w = 3e3, 1e4
    assert cavitation_factor(1e6, pv, w) == 1.0
    assert cavitation_factor(pv + 3 * w, pv, w) == pytest.approx(1.0, abs=2e-4)  # 1 - exp(-9)
    assert cavitation_factor(pv + 40 * w, pv, w) == pytest.approx(1.0, abs=1e-15)
    # quadratic approach to zero at the vapour pressure: f ~ z^2 for small z
    z = 1e-3
    assert cavitation_factor(pv + z * w, pv, w) == pytest.approx(z * z, rel=1e-3)
    assert cavitation_factor(pv + w, pv, w) == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)
    # at and below the floor (only trial stages go there) a tiny positive floor
    below = [cavitation_factor(pv - k * w, pv, w) for k in (0.0, 0.5, 1, 10)]
    assert all(f == 1e-9 for f in below)


@settings(max_examples=200, deadline=None)
@given(p=st.floats(-1e6, 5e7))
def test_cavitation_factor_bounded_and_monotone(p: float) -> None:
    pv, w = 3e3, 1e4
    f = cavitation_factor(p, pv, w)
    assert 0.0 < f <= 1.0
    assert cavitation_factor(p + 1e3, pv, w) >= f


# ----------------------------------------------------------------------------- accumulator, friction, end stop


def test_accumulator_force_closed_form() -> None:
    p, pa, a, x, v, k, b, pre = 5e6, 1e5, 1e-4, 2e-3, 0.1, 2e5, 40.0, 30.0
    assert accumulator_force(p, pa, a, x, v, k, b, pre) == pytest.approx((p - pa) * a - k * x - b * v - pre, rel=1e-14)
    # static deflection zeroes the force
    xs = ((p - pa) * a - pre) / k
    assert accumulator_force(p, pa, a, xs, 0.0, k, b, pre) == pytest.approx(0.0, abs=1e-9)


def test_friction_viscous_coulomb() -> None:
    b, fc, vs = 100.0, 20.0, 1e-3
    assert friction_force(0.0, b, fc, 0.0, 0.01, vs) == 0.0
    # far above the regularisation velocity: B v + Fc sign(v)
    for v in (0.05, 0.3, -0.2):
        assert friction_force(v, b, fc, 0.0, 0.01, vs) == pytest.approx(b * v + fc * math.copysign(1, v), rel=1e-12)
    # odd, and opposing motion (positive for positive v)
    for v in (1e-5, 1e-3, 0.1):
        f = friction_force(v, b, fc, 0.0, 0.01, vs)
        assert f > 0.0
        assert friction_force(-v, b, fc, 0.0, 0.01, vs) == -f
    # regularisation: tanh(1) Fc at v = v_scale (no viscous)
    assert friction_force(vs, 0.0, fc, 0.0, 0.01, vs) == pytest.approx(fc * math.tanh(1.0), rel=1e-12)


def test_friction_stribeck() -> None:
    fc, fs, vst, vs = 20.0, 50.0, 0.01, 1e-5
    # just past the regularisation, well below the Stribeck velocity: the breakaway force
    assert friction_force(1e-3, 0.0, fc, fs, vst, vs) == pytest.approx(
        fc + (fs - fc) * math.exp(-(1e-3 / vst) ** 2), rel=1e-9)
    assert friction_force(1e-3, 0.0, fc, fs, vst, vs) > 0.95 * fs
    # far above: back to Coulomb
    assert friction_force(0.2, 0.0, fc, fs, vst, vs) == pytest.approx(fc, rel=1e-9)
    # Stribeck term is off when the peak does not exceed Coulomb
    assert friction_force(1e-3, 0.0, fc, fc * 0.5, vst, vs) == pytest.approx(fc, rel=1e-9)


def test_end_stop_force() -> None:
    k, b = 1e8, 1e4
    assert end_stop_force(0.0, 1.0, -0.05, 0.05, k, b) == 0.0
    assert end_stop_force(0.0499, -5.0, -0.05, 0.05, k, b) == 0.0
    # penetration at the upper stop pushes back (negative), spring + damper
    assert end_stop_force(0.0501, 0.0, -0.05, 0.05, k, b) == pytest.approx(-k * 1e-4, rel=1e-6)
    assert end_stop_force(0.0501, 0.5, -0.05, 0.05, k, b) == pytest.approx(-(k * 1e-4 + b * 0.5), rel=1e-6)
    # leaving the stop fast: the damper would pull; the stop never pulls
    assert end_stop_force(0.0501, -10.0, -0.05, 0.05, k, b) == 0.0
    # lower stop pushes in +x
    assert end_stop_force(-0.0502, 0.0, -0.05, 0.05, k, b) == pytest.approx(k * 2e-4, rel=1e-6)
    assert end_stop_force(-0.0502, 10.0, -0.05, 0.05, k, b) == 0.0
    # no stops with infinite limits
    assert end_stop_force(1e3, 1.0, -math.inf, math.inf, k, b) == 0.0
