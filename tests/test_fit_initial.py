"""Where fitted runs start: from the state measured in the data's first samples, or at rest.

The data come from the independent SciPy reference (bench/reference/), which finds its
own rest state: a start reconstructed from its samples is compared with its states.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import hydroact
from hydroact.components import InitialState
from hydroact.controllers import IndependentAreaController
from hydroact.fit import DataError, FitOptions, FitSet, FreeParameter, MeasuredData, fit
from hydroact.fit.initial import measured_start
from hydroact.fit.problem import prepare, sensor_lag

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from reference import simulate_reference  # noqa: E402

RIGID = hydroact.Actuator().replace(accumulator_1=None, accumulator_2=None)
TRUTH = {"fluid.bulk_modulus": 0.9e9, "servovalve.time_constant": 4e-3}
SIGMA = {"x": 5e-6, "p1": 2e4, "p2": 2e4}
# a ramp to 6 mm in 0.1 s; the recording starts 60 ms in, in steady motion at ~58 mm/s
RAMP = hydroact.CommandSeries(time=(0.0, 0.1), position=(0.0, 6e-3), interpolation="linear", duration=0.16,
                              sample_time=1e-3)
CUT = 60


def _recording(run: object, cut: int, lag: float = 0.0, seed: int | None = None) -> tuple[MeasuredData, dict]:
    """Samples of a reference run from sample ``cut`` on, position through a first-order sensor."""
    t = np.asarray(run.t)
    clean = {c: np.asarray(run[c]) for c in ("x_command", "x", "p1", "p2")}
    if lag > 0:
        clean["x"] = sensor_lag(t, clean["x"], lag)  # settled at t = 0, where the reference is at rest
    clean = {c: v[cut:] for c, v in clean.items()}
    rng = np.random.default_rng(seed)
    ch = {c: v + (0.0 if seed is None or c == "x_command" else rng.normal(0.0, SIGMA[c], v.size))
          for c, v in clean.items()}
    return MeasuredData("recording", t[cut:] - t[cut], ch), clean


def _sim(ps: object, lags: dict | None = None) -> dict[str, np.ndarray]:
    act = ps.configured(ps.actuator, lags)
    return ps.simulated(hydroact.simulate(act, ps.experiment, hydroact.Rodas4(rtol=1e-9)), lags)


@pytest.fixture(scope="module")
def ramp_run() -> object:
    return simulate_reference(RIGID.with_values(**TRUTH), RAMP, rtol=1e-9)


def test_measured_start_is_a_line_through_the_first_samples() -> None:
    t = np.arange(8) * 1e-3
    cmd = np.where(t < 3.5e-3, 0.0, 1e-3)  # a command step after the fourth sample cuts the window there
    x = 2e-3 + 0.05 * t + np.where(t > 3.5e-3, 1e-3, 0.0)
    d = MeasuredData("lin", t, {"x_command": cmd, "x": x, "p1": 5e6 - 1e8 * t})
    s = measured_start(d, samples=6)
    assert s.samples == 4
    assert s.values["x"] == pytest.approx(2e-3, abs=1e-15) and s.slopes["x"] == pytest.approx(0.05)
    assert s.values["p1"] == pytest.approx(5e6) and s.slopes["p1"] == pytest.approx(-1e8)
    assert s.state({})["v"] == pytest.approx(0.05)  # velocity not measured: the position's slope
    assert s.state({"x": 1e-3})["x"] == pytest.approx(2e-3 + 0.05 * 1e-3)  # a lagging sensor reads behind
    with pytest.raises(DataError, match=r"lin: column 'p2', row 1: the pressure at t = 0 is -1e\+06 Pa, not an "
                                        r"absolute pressure"):
        measured_start(MeasuredData("lin", t, {"x": x, "p2": np.full(8, -1e6)}))
    with pytest.raises(DataError, match="lin: column 'x': missing; needed for the initial state from the data"):
        measured_start(MeasuredData("lin", t, {"p1": np.full(8, 1e6)}))
    given = RIGID.replace(initial=InitialState(mode="given", p1=3e6, p2=4e6))
    ps = prepare(FitSet(d, given, channels=("x",), noise=SIGMA), "noise", "config", "hold")
    assert ps.configured(ps.actuator).initial == given.initial  # "config": the configuration's own start
    far = MeasuredData("far", t, {"x_command": np.zeros(8), "x": np.full(8, 0.3), "p1": np.full(8, 5e6)})
    for mode in ("data", "steady"):
        with pytest.raises(DataError, match=r"far: column 'x', row 1: initial position 0.3 m lies outside the stroke"):
            fit([FitSet(far, RIGID, noise=SIGMA)], [FreeParameter("fluid.bulk_modulus", 1e8, 1e10, 1e9)],
                FitOptions(initial=mode))


@pytest.mark.parametrize("act", [
    pytest.param(hydroact.Actuator().with_values(**{"piston.external_force": 800.0}), id="fixed-accumulators"),
    pytest.param(RIGID.replace(controller=IndependentAreaController()).with_values(
        **{"servovalve.order": 2, "piston.external_force": -500.0}), id="independent-2nd-order"),
])
def test_start_from_data_at_rest_is_the_reference_rest_state(act: hydroact.Actuator) -> None:
    """From noise-free samples of a rig at rest, the measured start completes to the rest state.

    Position and pressures come from the samples; accumulators, valve openings (the
    controller's command in that state) from the model: all must equal the reference's own
    rest state (a SciPy root solve).
    """
    exp = hydroact.Step(amplitude=2e-3, start_time=0.01, duration=0.03, sample_time=1e-3)
    run = simulate_reference(act, exp, rtol=1e-10)
    data, _ = _recording(run, 0)
    ps = prepare(FitSet(data, act, noise=SIGMA), "noise", "data", "hold")
    ini = ps.configured(ps.actuator).initial
    assert ini.mode == "given"
    ref = {n: float(v[0]) for n, v in run.states.items()}
    assert ini.position == pytest.approx(ref["x"], abs=1e-12) and ini.velocity == pytest.approx(0.0, abs=1e-9)
    assert ini.p1 == pytest.approx(ref["p1"], rel=1e-9) and ini.p2 == pytest.approx(ref["p2"], rel=1e-9)
    asm_y0 = hydroact.model.assembly.assemble(ps.configured(ps.actuator), ps.experiment).y0
    names = hydroact.model.layout.STATE_NAMES
    for n in run.active:
        if n.startswith(("xa", "valve_")):
            scale = 1e-3 if n.startswith("xa") else max(abs(ref[n]), 1e-12)
            assert abs(asm_y0[names.index(n)] - ref[n]) <= 1e-6 * scale, (n, asm_y0[names.index(n)], ref[n])
    sim = _sim(ps)
    for c in ("x", "p1", "p2"):  # and the response from there is the reference's
        scale = 1e-3 if c == "x" else 1e6
        assert np.max(np.abs(sim[c] - run[c])) < 1e-6 * scale, c
    # pressures not measured: those of the rest state at the measured position, the reference's own
    xonly = MeasuredData("x only", data.time, {c: data.channels[c] for c in ("x_command", "x")})
    ps = prepare(FitSet(xonly, act, noise=SIGMA), "noise", "data", "hold")
    ini = ps.configured(ps.actuator).initial
    assert ini.p1 == pytest.approx(ref["p1"], rel=1e-6) and ini.p2 == pytest.approx(ref["p2"], rel=1e-6)


@pytest.mark.parametrize("lag", [0.0, 1e-3])
def test_data_that_start_in_motion(ramp_run: object, lag: float) -> None:
    """A recording that starts mid-ramp: from the measured state the model follows the truth to
    within the noise; started at rest it is hundreds of noise levels off."""
    data, clean = _recording(ramp_run, CUT, lag)
    fs = FitSet(data, RIGID.with_values(**TRUTH), noise=SIGMA, lags={"x": lag} if lag else None)
    sim = _sim(prepare(fs, "noise", "data", "linear"))
    for c in ("x", "p1", "p2"):
        assert np.max(np.abs(sim[c] - clean[c])) < 0.7 * SIGMA[c], c
    rest = _sim(prepare(fs, "noise", "steady", "linear"))
    assert np.max(np.abs(rest["x"] - clean["x"])) > 50 * SIGMA["x"]


def test_fit_from_data_that_start_in_motion(ramp_run: object) -> None:
    free = [FreeParameter("fluid.bulk_modulus", 0.3e9, 3e9, 0.9e9 * 1.3, log=True),
            FreeParameter("servovalve.time_constant", 1e-3, 2e-2, 4e-3 * 0.7, log=True)]
    data, _ = _recording(ramp_run, CUT, seed=3)
    fs = FitSet(data, RIGID, noise=SIGMA)
    res = fit([fs], free, FitOptions(initial="data", interpolation="linear"))
    for p in res.parameters:
        assert p.ci_low <= TRUTH[p.key] <= p.ci_high, p
    assert res.warnings == [] and 0.6 < res.residual_variance < 1.4
    ini = res.actuators[0].initial
    assert ini.mode == "given"
    # the fitted start (the first samples' line, refined with the parameters) is the reference's state there
    se = {p.key: p.stderr for p in res.start}
    for key, fitted, name in (("start.x", ini.position, "x"), ("start.v", ini.velocity, "v"),
                              ("start.p1", ini.p1, "p1"), ("start.p2", ini.p2, "p2")):
        assert abs(fitted - ramp_run[name][CUT]) < 4 * se[key], (name, fitted, ramp_run[name][CUT], se[key])
    # started at rest, the same data are misfitted, and the start is named as the reason
    rest = fit([fs], free, FitOptions(initial="steady", interpolation="linear"))
    assert rest.residual_variance > 20
    assert any("do not start at the fitted model's rest state" in w and "--initial data" in w
               for w in rest.warnings), rest.warnings
    assert any("the position moves during the first 5 samples" in w for w in rest.warnings), rest.warnings


def test_intervals_from_a_start_in_motion_hold_over_noise_seeds(ramp_run: object) -> None:
    """The start measured in the first noisy samples is refined with the parameters: the intervals then hold.

    With a start from only two samples, trusting it would put the bulk modulus (fixed by the
    pressure transient the start error excites) 6-8 reported standard errors off the truth on
    average (sum of squares 350-600 over these seeds); the sum of squared standard scores over
    10 seeds x 2 parameters must lie within the 0.1-99.9 % quantiles of chi-square(20).
    """
    free = [FreeParameter("fluid.bulk_modulus", 0.3e9, 3e9, 0.9e9, log=True),
            FreeParameter("servovalve.time_constant", 1e-3, 2e-2, 4e-3, log=True)]
    z2 = 0.0
    for seed in range(10):
        data, _ = _recording(ramp_run, CUT, seed=100 + seed)
        res = fit([FitSet(data, RIGID, noise=SIGMA)], free,
                  FitOptions(initial="data", initial_samples=2, interpolation="linear"))
        for p in res.parameters:
            z2 += ((np.log(p.value) - np.log(TRUTH[p.key])) / (p.stderr / p.value)) ** 2
    assert 5.92 < z2 < 45.3, z2
