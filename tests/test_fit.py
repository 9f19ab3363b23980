"""Identification: recovery of a known truth, interval coverage, consistency, identifiability, validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import hydroact
from hydroact.fit import (
    FitError,
    FitOptions,
    FitSet,
    FreeParameter,
    MeasuredData,
    fit,
    parse_free,
    read_data,
    validate,
)
from hydroact.fit.problem import sensor_lag

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fit"
# the truth documented in examples/fit/make_rig_data.py (data from the independent SciPy reference)
EXAMPLE_TRUTH = {"fluid.bulk_modulus": 0.9e9, "piston.viscous_friction": 250.0,
                 "valves.discharge_coefficient": 0.62, "servovalve.time_constant": 4e-3,
                 "accumulators.stiffness": 3e5, "lag.x": 1e-3}
RIGID = hydroact.Actuator().replace(accumulator_1=None, accumulator_2=None)
SMALL_STEP = hydroact.Step(amplitude=2e-3, start_time=0.01, duration=0.08, sample_time=1e-3)
SIGMA = {"x": 5e-6, "p1": 2e4, "p2": 2e4}


def _synthetic(act: hydroact.Actuator, seed: int, exp: hydroact.Step = SMALL_STEP,
               name: str = "synthetic") -> MeasuredData:
    """White-noise measurements of a known actuator (the truth is known by construction)."""
    r = hydroact.simulate(act, exp, hydroact.Rodas4(rtol=1e-9))
    rng = np.random.default_rng(seed)
    ch = {"x_command": r["x_command"].copy()} | {c: r[c] + rng.normal(0.0, s, r.t.size) for c, s in SIGMA.items()}
    return MeasuredData(name, r.t.copy(), ch)


def test_sensor_lag_matches_the_closed_form_ramp_response() -> None:
    # tau y' = u - y, u = t, y(0) = 0: y = t - tau (1 - exp(-t / tau))
    t = np.linspace(0.0, 0.01, 101)
    tau = 1.3e-3
    np.testing.assert_allclose(sensor_lag(t, t, tau), t - tau * (1 - np.exp(-t / tau)), atol=1e-15)
    np.testing.assert_array_equal(sensor_lag(t, np.full_like(t, 2.0), tau), 2.0)  # starts settled


def test_example_rig_data_recover_the_documented_truth() -> None:
    """Data from the independent reference with unmodelled sensor effects, fitted from the preset."""
    base, _ = hydroact.load_config("default")
    sets = [FitSet(read_data(EXAMPLES / "rig_step_rigid.csv"), base.replace(accumulator_1=None, accumulator_2=None),
                   name="rigid"),
            FitSet(read_data(EXAMPLES / "rig_step_acc.csv"), base, name="accumulators")]
    specs = ["fluid.bulk_modulus=0.3 GPa:1.2 GPa:3 GPa:log", "piston.viscous_friction=10:100:2000:log",
             "valves.discharge_coefficient=0.3:0.67:0.9", "servovalve.time_constant=0.5 ms:3 ms:20 ms:log",
             "accumulators.stiffness=1e4:2e5:1e7:log", "lag.x=0.05 ms:0.5 ms:5 ms:log"]
    res = fit(sets, [parse_free(s, base) for s in specs])
    for key, true in EXAMPLE_TRUTH.items():
        p = res.parameter(key)
        assert p.ci_low <= true <= p.ci_high, (key, p.value, p.ci_low, p.ci_high)
        assert abs(p.value / true - 1) < 0.05
    assert res.warnings == [] and not res.intervals_in_doubt
    assert 0.5 < res.residual_variance < 1.5  # the residuals are the noise
    assert all(q.fit_percent > 95 for q in res.quality)
    # the held-out 8 mm step is predicted to within the noise as well
    val = validate(res, [FitSet(read_data(EXAMPLES / "rig_step_acc_8mm.csv"), base, name="8 mm")])
    for q in val.quality:
        assert q.rms < 1.3 * q.sigma, q


def test_without_the_sensor_lag_the_misfit_is_reported() -> None:
    base, _ = hydroact.load_config("default")
    fs = FitSet(read_data(EXAMPLES / "rig_step_rigid.csv"), base.replace(accumulator_1=None, accumulator_2=None))
    res = fit([fs], [parse_free("servovalve.time_constant=0.5 ms:3 ms:20 ms:log", base)])
    assert res.residual_variance > 4
    assert any("residuals of x are correlated" in w for w in res.warnings)
    assert any("times the noise level" in w for w in res.warnings)
    assert res.intervals_in_doubt


def test_intervals_cover_the_truth_over_20_noise_seeds() -> None:
    """Mahalanobis distances of 20 independent fits sum to a chi-square with 20 p degrees of freedom.

    Too narrow intervals make the sum too large, too wide ones too small; the coverage of
    each parameter's 95 % interval is checked as well (19 of 20 expected; >= 16 accepted).
    """
    truth = {"fluid.bulk_modulus": 0.9e9, "piston.viscous_friction": 250.0, "servovalve.time_constant": 4e-3}
    true = RIGID.with_values(**truth)
    free = [FreeParameter(k, v / 3, v * 3, v * (1.3 if i % 2 == 0 else 0.7), log=True)
            for i, (k, v) in enumerate(truth.items())]
    tv = np.array(list(truth.values()))
    seeds = 20
    d2 = 0.0
    covered = np.zeros(len(truth))
    for seed in range(seeds):
        res = fit([FitSet(_synthetic(true, seed), RIGID, noise=SIGMA)], free)
        est = np.array([p.value for p in res.parameters])
        covered += [p.ci_low <= v <= p.ci_high for p, v in zip(res.parameters, tv)]
        z = np.log(est / tv) / np.array([p.stderr / p.value for p in res.parameters])
        d2 += float(z @ np.linalg.solve(res.correlation, z))
    lo, hi = stats.chi2.ppf([0.001, 0.999], seeds * len(truth))
    assert lo < d2 < hi, d2
    assert np.all(covered >= 16), covered


def test_consistency_check_consistent_and_inconsistent() -> None:
    free = [FreeParameter("fluid.bulk_modulus", 0.3e9, 3e9, 1.2e9, log=True, shared=False),
            FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 3e-3, log=True)]
    one = RIGID.with_values(**{"fluid.bulk_modulus": 0.9e9, "servovalve.time_constant": 4e-3})
    other = one.with_values(**{"fluid.bulk_modulus": 1.1e9})  # differs far beyond the intervals (~1 %)
    same = fit([FitSet(_synthetic(one, 1), RIGID, noise=SIGMA, name="a"),
                FitSet(_synthetic(one, 2), RIGID, noise=SIGMA, name="b")], free)
    (row,) = same.consistency
    assert row.key == "fluid.bulk_modulus" and (row.set_a, row.set_b) == ("a", "b")
    assert row.consistent, row
    differ = fit([FitSet(_synthetic(one, 1), RIGID, noise=SIGMA, name="a"),
                  FitSet(_synthetic(other, 2), RIGID, noise=SIGMA, name="b")], free)
    (row,) = differ.consistency
    assert not row.consistent and row.z > 5, row
    assert row.value_a == pytest.approx(0.9e9, rel=0.03) and row.value_b == pytest.approx(1.1e9, rel=0.03)


def test_parameters_that_enter_only_as_a_product_are_flagged() -> None:
    # the metering flow is Cd * (area gradient * spool opening + leakage area): only Cd * w counts
    true = RIGID
    free = [FreeParameter("valves.discharge_coefficient", 0.3, 0.9, 0.6, log=True),
            FreeParameter("spool.area_gradient", 2e-3, 2e-2, 6e-3, log=True),
            FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 3.5e-3, log=True)]
    res = fit([FitSet(_synthetic(true, 4), RIGID, noise=SIGMA)], free)
    flagged = [w for w in res.warnings if w.startswith("not identifiable")]
    assert len(flagged) == 1, res.warnings
    assert "ln(valves.discharge_coefficient)" in flagged[0] and "ln(spool.area_gradient)" in flagged[0]
    assert "product" in flagged[0]
    assert "servovalve" not in flagged[0]
    assert res.parameter("valves.discharge_coefficient").stderr is None
    tau = res.parameter("servovalve.time_constant")  # still determined
    assert tau.ci_low <= 3e-3 <= tau.ci_high
    product = res.parameter("valves.discharge_coefficient").value * res.parameter("spool.area_gradient").value
    assert product == pytest.approx(0.67 * 5.4e-3, rel=0.01)


def test_batch_and_serial_jacobians_agree_and_multistart_finds_the_minimum() -> None:
    true = RIGID.with_values(**{"servovalve.time_constant": 4e-3})
    free = [FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 2e-3, log=True)]
    fs = FitSet(_synthetic(true, 5), RIGID, noise=SIGMA)
    serial = fit([fs], free)
    batch = fit([fs], free, FitOptions(jacobian="batch"))
    assert batch.values == serial.values
    multi = fit([fs], free, FitOptions(starts=3, seed=1))
    assert len(multi.start_costs) == 3
    assert multi.cost == pytest.approx(serial.cost, rel=1e-6)


def test_robust_loss_resists_outliers() -> None:
    true = RIGID.with_values(**{"servovalve.time_constant": 4e-3})
    data = _synthetic(true, 6)
    p1 = data.channels["p1"].copy()
    p1[30:34] += 2e6  # a burst of spikes
    spiky = MeasuredData("spiky", data.time, data.channels | {"p1": p1})
    free = [FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 3e-3, log=True)]
    plain = fit([FitSet(spiky, RIGID, noise=SIGMA)], free).values["servovalve.time_constant"]
    robust = fit([FitSet(spiky, RIGID, noise=SIGMA)], free,
                 FitOptions(loss="soft_l1", f_scale=3.0)).values["servovalve.time_constant"]
    assert abs(robust / 4e-3 - 1) < 0.01 < abs(plain / 4e-3 - 1)


def test_parameter_at_a_bound_is_flagged_without_an_interval() -> None:
    true = RIGID.with_values(**{"servovalve.time_constant": 4e-3})
    free = [FreeParameter("servovalve.time_constant", 1e-3, 3e-3, 2e-3, log=True)]
    res = fit([FitSet(_synthetic(true, 7), RIGID, noise=SIGMA)], free)
    p = res.parameter("servovalve.time_constant")
    assert p.at_bound == "upper" and p.stderr is None and p.ci_low is None
    assert any("at its upper bound" in w for w in res.warnings)


def test_interval_reaching_past_a_bound_is_warned_about() -> None:
    true = RIGID.with_values(**{"servovalve.time_constant": 4e-3})
    data = _synthetic(true, 7)
    wide = fit([FitSet(data, RIGID, noise=SIGMA)], [FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 3e-3)])
    est = wide.parameter("servovalve.time_constant")
    assert est.at_bound is None and not any("bound" in w for w in wide.warnings)
    # an upper bound one standard error above the estimate: the estimate stays inside, its interval does not
    near = FreeParameter("servovalve.time_constant", 1e-3, est.value + est.stderr, 3e-3)
    res = fit([FitSet(data, RIGID, noise=SIGMA)], [near])
    p = res.parameter("servovalve.time_constant")
    assert p.at_bound is None and p.ci_high > near.upper
    assert any("interval reaches past the upper bound" in w for w in res.warnings), res.warnings


def test_setup_errors() -> None:
    fs = FitSet(_synthetic(RIGID, 8), RIGID, noise=SIGMA)
    with pytest.raises(FitError, match="no free parameter"):
        fit([fs], [])
    tau = FreeParameter("servovalve.time_constant", 1e-3, 1e-2, 3e-3)
    with pytest.raises(FitError, match="given twice"):
        fit([fs], [tau, tau])
    with pytest.raises(FitError, match="is a command"):
        fit([FitSet(fs.data, RIGID, channels=("x_command",))], [tau])
    with pytest.raises(FitError, match="log scaling needs a positive lower bound"):
        FreeParameter("piston.external_force", -10.0, 10.0, 0.0, log=True)
    assert math.isfinite(fit([fs], [tau]).cost)


def test_public_functions_document_every_argument() -> None:
    import inspect

    import hydroact.fit

    for name in hydroact.fit.__all__:
        fn = getattr(hydroact.fit, name)
        if not inspect.isfunction(fn):
            continue
        doc = inspect.getdoc(fn) or ""
        params = list(inspect.signature(fn).parameters)
        assert "Parameters" in doc, name
        section = doc.split("Parameters", 1)[1]
        for p in params:
            assert p in section, (name, p)
        assert inspect.Parameter.VAR_KEYWORD not in {p.kind for p in inspect.signature(fn).parameters.values()}
