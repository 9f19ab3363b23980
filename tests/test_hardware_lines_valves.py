"""Lines (hoses) and valve imperfections of the compiled model against closed forms and limiting cases.

Through hydroact's own model (rest states, the analytic Jacobian, :func:`hydroact.simulate`); the
expected values are written here (the lumped ladder, the orifice law, the play and dead band
definitions of the contract), never read from hydroact.physics / hydroact.model.
"""

from __future__ import annotations

import math
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.model.assembly import assemble
from hydroact.model.jacobian import actuator_jacobian
from hydroact.model.rhs import rhs

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the tests' helpers, under --import-mode=importlib
from hw_closed_forms import dead_band, turbulent_flow

RHO, BETA = 870.0, 1.2e9
AT_REST = h.Step(amplitude=1e-3, start_time=2e-3, duration=3e-3, sample_time=1e-3)
#: a zero-lap spool: at null only the leakage area, so the valve end of a line is closed (an underlapped
#: spool's conductance there moves the line's frequency by 4e-4)
ZERO_LAP = h.Spool(lap_supply_1=0.0, lap_return_1=0.0, lap_supply_2=0.0, lap_return_2=0.0)


# --------------------------------------------------------------------------- 5. lines
def line_block_frequency(act: h.Actuator, side: int) -> tuple[float, float]:
    """Lowest natural frequency [Hz] of line ``side``'s own states, the chamber end held at its rest
    pressure: from the analytic Jacobian's line block at rest, and from central differences of the RHS."""
    asm = assemble(act, AT_REST)
    y = asm.y0.copy()
    jac = np.zeros((y.size, y.size))
    actuator_jacobian(-1.0, y, asm.params, asm.table, -1.0, jac, np.zeros(64), np.empty(y.size))
    idx = [i for i, n in enumerate(asm.layout.state_names) if n.startswith(f"line_{side}_")]
    dif = np.zeros((len(idx), len(idx)))
    fp, fm = np.empty(y.size), np.empty(y.size)
    for c, j in enumerate(idx):
        step = 10.0 if asm.layout.state_names[j].startswith(f"line_{side}_p") else 1e-9  # Pa, m^3/s
        yp, ym = y.copy(), y.copy()
        yp[j] += step
        ym[j] -= step
        rhs(-1.0, yp, asm.params, asm.table, -1.0, fp)
        rhs(-1.0, ym, asm.params, asm.table, -1.0, fm)
        dif[:, c] = ((fp - fm) / (2 * step))[idx]
    return tuple(float(np.min(np.abs(np.linalg.eigvals(m)))) / (2 * math.pi)  # type: ignore[return-value]
                 for m in (jac[np.ix_(idx, idx)], dif))


def test_long_line_quarter_wave_and_its_convergence() -> None:
    """A 10 m, 6 mm line, closed at the valve end (spool at null, zero lap: only the leakage area) and held at
    the chamber: c / (4 length) with c = sqrt(beta / rho). N lumped segments (half a segment's capacitance at
    each end) give the ladder's 2 / sqrt(L_s C_s) sin(pi / (4 N)) / (2 pi) (|lambda|: R_s / L_s is the same in
    every segment, so the damping does not move it), within 1e-5; the error to c / (4 length), 0.16 % at N = 8
    and 0.01 % at N = 32, falls as 1/N^2."""
    length, d = 10.0, 6e-3
    area = math.pi * d * d / 4
    f_wave = math.sqrt(BETA / RHO) / (4 * length)
    errors = []
    for n in (2, 4, 8, 16, 32):
        act = h.Actuator(spool=ZERO_LAP, line_1=h.Line(length=length, inner_diameter=d, segments=n))
        f, f_rhs = line_block_frequency(act, 1)
        ls = length / n
        f_ladder = 2 / math.sqrt((RHO * ls / area) * (area * ls / BETA)) * math.sin(math.pi / (4 * n)) / (2 * math.pi)
        assert f == pytest.approx(f_ladder, rel=1e-5, abs=0.0), n
        assert f_rhs == pytest.approx(f_ladder, rel=1e-5, abs=0.0), n
        errors.append(abs(f / f_wave - 1))
    assert errors[2] < 2e-3 and errors[-1] < 1.5e-4  # N = 8: within 0.2 %; N = 32: within 0.015 %
    for coarse, fine in pairwise(errors):
        assert fine == pytest.approx(coarse / 4, rel=0.05, abs=0.0)  # second order in 1/N


def test_a_wall_modulus_lowers_the_wave_speed() -> None:
    """1/beta_l = 1/beta + 1/wall: a 0.5 GPa hose wall at N = 16 gives the ladder of the softer modulus."""
    wall, n, length = 5e8, 16, 10.0
    beta_l = 1 / (1 / BETA + 1 / wall)
    act = h.Actuator(spool=ZERO_LAP, line_2=h.Line(length=length, segments=n, wall_bulk_modulus=wall))
    f_wave = math.sqrt(beta_l / RHO) / (4 * length)
    for f in line_block_frequency(act, 2):
        assert f == pytest.approx(f_wave * math.sin(math.pi / (4 * n)) * 4 * n / math.pi, rel=1e-5, abs=0.0)


@pytest.mark.parametrize("exp", [h.Step(), h.Disturbance()], ids=["step", "disturbance"])
def test_a_short_stiff_line_reduces_to_no_line(exp: h.Experiment) -> None:
    """1 mm of 6 mm bore on both sides (C_s 2e-17 m^3/Pa, R_s 1e4 Pa s/m^3): the same metrics as without,
    within 1e-3 (measured: 3e-5 on the step, 3e-4 on the disturbance's supply energy)."""
    base = h.Actuator()
    short = base.replace(line_1=h.Line(length=1e-3, segments=1), line_2=h.Line(length=1e-3, segments=1))
    m0, m1 = h.simulate(base, exp).metrics(), h.simulate(short, exp).metrics()
    keys = ["peak_pressure_1", "peak_pressure_2", "min_pressure_1", "min_pressure_2", "energy_supply",
            "accumulator_travel_1", "accumulator_travel_2"]
    keys += ["rise_time", "settling_time"] if isinstance(exp, h.Step) else ["max_disturbance_force"]
    for k in keys:
        assert m1[k] == pytest.approx(m0[k], rel=1e-3, abs=0.0), k


# --------------------------------------------------------------------------- 6. valve imperfections
@pytest.mark.parametrize("independent", [False, True], ids=["fixed-area", "independent"])
def test_observed_hysteresis_width_is_the_configured_one(independent: bool) -> None:
    """A fast triangle (10 mm in 0.1 s, back, twice) reverses every valve far beyond the play: u - y spans
    exactly the band's full width w = h x_smax (or h amax_i), within its 1 % engagement ramp each side."""
    hys = 0.02
    ctrl = {"controller": h.IndependentAreaController()} if independent else {}
    act = h.Actuator(servovalve=h.Servovalve(hysteresis=hys), **ctrl)
    tri = h.CommandSeries(time=(0.0, 0.1, 0.2, 0.3, 0.4), position=(0.0, 0.01, 0.0, 0.01, 0.0), duration=0.5,
                          sample_time=1e-4)
    res = h.simulate(act, tri)
    chans = ("s1", "r1", "s2", "r2") if independent else ("s1",)
    full = act.independent_valves.resolved(act.spool) if independent else (act.spool.max_stroke,)
    for ch, rng in zip(chans, full):
        w = hys * rng
        gap = res[f"valve_{ch}"] - res[f"valve_play_{ch}"]
        assert np.ptp(res[f"valve_{ch}"]) > 4 * w, ch  # reversed far beyond the band
        width = np.max(gap) - np.min(gap)
        assert w * (1 - 0.021) < width <= w * (1 + 2e-4), (ch, width, w)  # (+2e-4: integration error, 6e-5 seen)
    assert res["valve_play_s1"][0] == res["valve_s1"][0]  # at rest the play is centred


@pytest.mark.parametrize("force", [-2000.0, -500.0, -100.0, 0.0, 100.0, 500.0, 2000.0])
def test_dead_band_at_rest_is_the_configured_one(force: float) -> None:
    """At rest the spool sits at x_smax * dead_band(u): shut for |u| <= d/2, rescaled beyond."""
    d = 0.1
    act = h.Actuator(servovalve=h.Servovalve(dead_band=d)).with_values(**{"piston.external_force": force})
    res = h.simulate(act, AT_REST)
    u = res["valve_command"][0]
    assert res["valve_s1"][0] == pytest.approx(act.spool.max_stroke * dead_band(u, d), rel=1e-9, abs=1e-15)
    if abs(force) <= 100.0:
        assert abs(u) <= d / 2 and res["valve_s1"][0] == 0.0  # the load spring holds a small force in the band
    else:
        assert abs(u) > d / 2 and res["valve_s1"][0] != 0.0


def test_dead_band_through_a_run() -> None:
    """A slow ramp of the command through the dead band: the spool stays shut while |u| < d/2 (after its own
    3 ms lag) and follows the rescaled command beyond."""
    d = 0.1
    act = h.Actuator(servovalve=h.Servovalve(dead_band=d))
    ramp = h.CommandSeries(time=(0.0, 0.5), position=(0.0, 0.01), duration=0.5, sample_time=1e-4)
    res = h.simulate(act, ramp)
    u, xs = res["valve_command"], res["valve_s1"] / act.spool.max_stroke
    tau = act.servovalve.time_constant
    lagged = np.zeros_like(u)  # the servovalve's first-order lag of the dead-band command, integrated here
    cmd = np.array([dead_band(v, d) for v in u])
    for k in range(1, u.size):
        dt = res.t[k] - res.t[k - 1]
        a = math.exp(-dt / tau)
        lagged[k] = a * lagged[k - 1] + (1 - a) * 0.5 * (cmd[k] + cmd[k - 1])
    assert np.max(np.abs(u)) > d  # the ramp takes the command out of the band
    first_out = int(np.argmax(np.abs(u) > d / 2))
    assert first_out > 50  # 5 ms in the band first: the spool has not moved at all
    assert np.max(np.abs(xs[:first_out])) < 1e-12
    np.testing.assert_allclose(xs, lagged, atol=2e-3)  # and beyond it follows the rescaled command


def test_flow_saturation_caps_each_valve() -> None:
    """max_flow clips each valve's orifice flow; below it the flow is the orifice law of its area."""
    qmax = 1e-4
    act = h.Actuator(valves=h.Valves(max_flow=qmax))
    res = h.simulate(act, h.Step(sample_time=1e-4))
    cd = act.valves.discharge_coefficient
    sup, ret = act.supply.supply_pressure_1, act.supply.return_pressure_2
    q_s1 = np.array([turbulent_flow(a, sup - p, cd, RHO) for a, p in zip(res["area_s1"], res["p1"])])
    q_r2 = np.array([turbulent_flow(a, p - ret, cd, RHO) for a, p in zip(res["area_r2"], res["p2"])])
    for free, model in ((q_s1, res["flow_s1"]), (q_r2, res["flow_r2"])):
        assert np.max(np.abs(model)) <= qmax * (1 + 1e-12)
        over = np.abs(free) > qmax
        assert over.sum() > 50  # the step saturates the valves for a while
        np.testing.assert_allclose(model[over], np.sign(free[over]) * qmax, rtol=1e-12)
        ok = ~over & (np.abs(free) > 1e-6)
        np.testing.assert_allclose(model[ok], free[ok], rtol=1e-4)
    free_run = h.simulate(h.Actuator(), h.Step(sample_time=1e-4))
    assert np.max(free_run["flow_s1"]) > 1.5 * qmax  # without the cap the valve passes more
