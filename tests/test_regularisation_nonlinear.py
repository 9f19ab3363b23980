"""The nonlinear verdicts: settled and limit cycles judged by whether an oscillation dies out, the same
over a decade of every regularisation width, and metrics that do not depend on the output spacing."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace

import numpy as np
import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.experiments import Experiment
from hydroact.metrics import NOISE_FACTOR, settling, step_info
from hydroact.metrics_batch import batch_summaries
from hydroact.model import layout as L
from hydroact.model.assembly import pack, state_scales
from hydroact.solver.tolerances import SIMULATION_RTOL

#: The default actuator with lightly damped accumulators (40 N s/m) under position feedback alone (its
#: earlier tuning): its hydraulic mode is then damped only by Coulomb friction; stated here so that the
#: variants do not hang on the preset's own tuning.
POSITION_ONLY = ["accumulators.damping=40 N*s/m", "controller.kp=200 1/m", "controller.ki=0 1/(m*s)",
                 "controller.pressure_gain=0 1/Pa"]
#: ... and without Coulomb friction it is linearly unstable and grows into a limit cycle.
NO_COULOMB = [*POSITION_ONLY, "piston.coulomb_friction=0 N"]
#: Each regularisation width of the model (presets/default.toml, config.py).
WIDTHS = ("piston.friction_velocity", "valves.laminar_pressure", "fluid.cavitation_width",
          "piston.end_stop_stiffness", "accumulators.end_stop_stiffness")
VARIANTS = {"default": ("default", []), "robot_joint": ("robot_joint", []), "limit_cycle": ("default", NO_COULOMB)}
#: A decade each way around each width's value.
FACTORS = (0.1, 10**-0.5, 10**0.5, 10.0)


# ----------------------------------------------------------------------------- the rule on synthetic signals

@dataclass
class _Signals:
    """A signal set with the shape the metrics read; ``atol`` as a simulation at the default tolerance has."""

    t: np.ndarray
    signals: dict[str, np.ndarray]
    actuator: h.Actuator = field(default_factory=h.Actuator)
    experiment: Experiment = field(default_factory=lambda: h.Step(amplitude=0.01, duration=0.3))

    def __post_init__(self) -> None:
        self.atol = SIMULATION_RTOL * state_scales(self.actuator)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


T = np.linspace(0.0, 0.3, 6001)
RISE = 0.01 * (1.0 - np.exp(-T / 0.01))


def _fake(x: np.ndarray) -> _Signals:
    n = x.size
    return _Signals(T, {"x": x, "x_command": np.full(n, 0.01), "p1": np.full(n, 8e6), "p2": np.full(n, 8e6),
                        "valve_s1": np.zeros(n)})


def _compiled_settled(sig: _Signals) -> bool:
    """The compiled twin's verdict on the same signals (states on the same grid)."""
    act, exp = sig.actuator, sig.experiment
    y = np.zeros((T.size, L.N_STATES))
    y[:, L.X], y[:, L.P1], y[:, L.P2], y[:, L.U0] = sig["x"], sig["p1"], sig["p2"], sig["valve_s1"]
    p = pack(act, exp)
    tab, linear = exp.command_table(act.piston.initial_position)
    p[L.K_CMD_MODE] = 1.0 if linear else 0.0
    out = batch_summaries(y[None], p[None], tab, T, np.array([0.0, exp.duration]), exp, [True], sig.atol[None])
    return bool(out["settled"][0])


# a 40 Hz oscillation around the target, 16 um peak to peak at t = 0.26 s (well inside the 0.2 mm band)
@pytest.mark.parametrize("rate, settled, word", [
    (2.0, False, "growing"),  # grows by exp(2 x 0.075) = 1.16 per 75 ms window: a limit cycle building up
    (0.0, False, "sustained"),  # a limit cycle
    (-10.0, True, ""),  # dies out: keeps exp(-0.75) = 47 % of its swing per window
])
def test_an_oscillation_inside_the_band_is_judged_by_whether_it_dies_out(rate: float, settled: bool,
                                                                          word: str) -> None:
    x = RISE + 8e-6 * np.exp(rate * (T - 0.26)) * np.sin(2 * math.pi * 40 * T)
    s = settling(_fake(x))
    assert (s.settled, s.oscillating) == (settled, not settled)
    assert word in s.reason and (settled or "position oscillates" in s.reason)
    assert _compiled_settled(_fake(x)) == settled


def test_an_oscillation_below_the_noise_floor_is_not_motion() -> None:
    """The position's noise floor is NOISE_FACTOR x rtol x 1 cm = 1 um: a sustained 0.5 um ripple is
    numerical noise; 3 um is not."""
    floor = NOISE_FACTOR * SIMULATION_RTOL * 0.01
    assert floor == pytest.approx(1e-6)
    small = RISE + 0.25 * floor * np.sin(2 * math.pi * 40 * T)
    assert settling(_fake(small)).settled and _compiled_settled(_fake(small))
    big = RISE + 1.5 * floor * np.sin(2 * math.pi * 40 * T)
    assert not settling(_fake(big)).settled and not _compiled_settled(_fake(big))


def test_a_monotone_drift_inside_the_band_is_at_rest() -> None:
    """A 0.1 mm creep (half the band) that never reverses is not an oscillation, however far above the floor."""
    x = RISE + 1e-4 * T / 0.3
    assert settling(_fake(x)).settled and _compiled_settled(_fake(x))


# ----------------------------------------------------------------------------- the limit cycle of the issue

def test_without_coulomb_friction_it_limit_cycles_and_is_not_at_rest() -> None:
    """The 300 ms step is judged not at rest; a 1.5 s run shows the limit cycle it is building up: over
    40 um peak to peak in its last half second, where the same loop with Coulomb friction is still."""
    act, exps = h.load_config("default", NO_COULOMB)
    s = settling(h.simulate(act, exps["step"]))
    assert not s.settled and s.oscillating
    assert "position oscillates" in s.reason and "growing" in s.reason
    long = replace(exps["step"], duration=1.5)
    r = h.simulate(act, long)
    last = r.t >= 1.0
    assert np.ptp(r["x"][last]) > 40e-6
    act0, _ = h.load_config("default", POSITION_ONLY)
    r0 = h.simulate(act0, long)
    assert np.ptp(r0["x"][last]) < 1e-7


# ----------------------------------------------------------------------------- invariance to the widths

def _verdicts(act: h.Actuator, exp: h.Step) -> tuple[bool, bool, float]:
    r = h.simulate(act, exp)
    s = settling(r)
    return s.settled, s.oscillating, step_info(r).rise_time


def _width(act: h.Actuator, key: str) -> float:
    section, name = key.split(".")
    return float(getattr(getattr(act, "accumulator_1" if section == "accumulators" else section), name))


@pytest.fixture(scope="module")
def bases() -> dict[str, tuple[h.Actuator, h.Step, tuple[bool, bool, float]]]:
    out = {}
    for name, (preset, sets) in VARIANTS.items():
        act, exps = h.load_config(preset, sets)
        out[name] = (act, exps["step"], _verdicts(act, exps["step"]))
    return out


def test_the_variants_verdicts() -> None:
    """The presets come to rest, the variant without Coulomb friction does not (checked above from a long run)."""
    for name, (preset, sets) in VARIANTS.items():
        act, exps = h.load_config(preset, sets)
        settled, oscillating, _ = _verdicts(act, exps["step"])
        assert (settled, oscillating) == ((False, True) if name == "limit_cycle" else (True, False)), name


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("key", WIDTHS)
def test_verdicts_hold_over_a_decade_of_each_width(bases, variant: str,  # type: ignore[no-untyped-def]
                                                   key: str) -> None:
    """settled, the limit-cycle verdict and the rise time (within 0.1 %) at x0.1 .. x10 each width."""
    act, exp, (settled, oscillating, rise) = bases[variant]
    for factor in FACTORS:
        moved = act.with_values(**{key: _width(act, key) * factor})
        got = _verdicts(moved, exp)
        assert got[:2] == (settled, oscillating), (key, factor, got)
        assert got[2] == pytest.approx(rise, rel=1e-3), (key, factor)


def test_the_compiled_metrics_give_the_same_verdicts(bases) -> None:  # type: ignore[no-untyped-def]
    """simulate_batch's compiled settled column (what sweeps and design studies read) agrees."""
    for variant, (act, exp, (settled, _, _)) in bases.items():
        acts = [act] + [act.with_values(**{k: _width(act, k) * f}) for k in WIDTHS for f in FACTORS]
        m = h.simulate_batch(acts, exp, output="metrics").metrics
        assert m is not None and (m["settled"] == float(settled)).all(), variant


# ----------------------------------------------------------------------------- the output spacing

SPACINGS = (1e-4, 1e-3, 1e-2, 1e-1)
STEP_KEYS = ("rise_time", "overshoot", "settling_time", "peak_pressure_1", "peak_pressure_2", "settled")
DIST_KEYS = ("max_disturbance_force", "max_disturbance_force_load", "peak_pressure_1", "peak_pressure_2", "settled")


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    i = int(np.argmax(y >= level))
    return float(t[i - 1] + (level - y[i - 1]) / (y[i] - y[i - 1]) * (t[i] - t[i - 1]))


@pytest.fixture(scope="module")
def fine() -> dict[str, h.Result]:
    """The default's runs sampled every 2 us: the reference the metrics are checked against."""
    act, exps = h.load_config("default")
    return {e: h.simulate(act, replace(exps[e], sample_time=2e-6)) for e in ("step", "disturbance")}


@pytest.mark.parametrize("experiment, keys", [("step", STEP_KEYS), ("disturbance", DIST_KEYS)])
def test_the_output_spacing_does_not_change_a_metric(fine, experiment: str,  # type: ignore[no-untyped-def]
                                                     keys: tuple[str, ...]) -> None:
    """At 0.1 ms, 1 ms, 10 ms and 100 ms (before: rise time 28.01, 28.04, 32.09, 80.05 ms; disturbance force
    9064, 9063, 9055 N and 5488 N at 60 ms), in simulate and in simulate_batch's compiled metrics."""
    act, exps = h.load_config("default")
    ref = fine[experiment].metrics()
    for dt in SPACINGS:
        exp = replace(exps[experiment], sample_time=dt)
        m = h.simulate(act, exp).metrics()
        b = h.simulate_batch([act], exp, output="metrics").metrics
        assert b is not None
        for k in keys:
            assert m[k] == pytest.approx(ref[k], rel=1e-9, abs=1e-12), (dt, k)
            assert b[k][0] == pytest.approx(ref[k], rel=1e-9, abs=1e-12), (dt, k)


def test_the_metrics_agree_with_a_2_us_grid_read_directly(fine) -> None:  # type: ignore[no-untyped-def]
    """The metric grid's resolution: rise time, peak pressures and the disturbance force against the 2 us
    output grid read here with plain interpolation and maxima: within 1e-5 relative (measured 3.6e-6 on the rise)."""
    st, di = fine["step"], fine["disturbance"]
    x = st["x"] / 0.01
    rise = _first_crossing(st.t, x, 0.9) - _first_crossing(st.t, x, 0.1)
    m = st.metrics()
    assert m["rise_time"] == pytest.approx(rise, rel=1e-5)
    assert m["peak_pressure_1"] == pytest.approx(float(np.max(st["p1"])), rel=1e-6)
    exp = di.experiment
    f = di["force_actuator"]
    f0 = float(np.interp(exp.start_time, di.t, f))
    pulse = (di.t >= exp.start_time) & (di.t <= exp.start_time + exp.pulse_duration)
    assert di.metrics()["max_disturbance_force"] == pytest.approx(float(np.max(np.abs(f[pulse] - f0))), rel=1e-6)


def _sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def test_no_peak_time_without_overshoot_and_settled_a_boolean(capsys: pytest.CaptureFixture[str]) -> None:
    """Position feedback alone against the load spring stops short of the command (never passes it): no
    overshoot, so no peak time in the table, and null in the JSON; ``settled`` is true/false there, not 1.0.
    Without Coulomb friction the table says it is not at rest (it said "yes")."""
    act, exps = h.load_config("default", POSITION_ONLY)
    r = h.simulate(act, exps["step"])
    assert np.max(r.metric_signals["x"]) < exps["step"].amplitude  # never passes the command
    assert main(["simulate", "--json", *_sets(POSITION_ONLY)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["metrics"]["settled"] is True and report["metrics"]["overshoot"] == 0.0
    assert report["metrics"]["peak_time"] is None
    assert main(["simulate", *_sets(POSITION_ONLY)]) == 0
    table = capsys.readouterr().out
    assert "peak time" not in table and "overshoot" in table
    assert main(["simulate", *_sets(NO_COULOMB)]) == 0
    out = capsys.readouterr().out
    rest = [line.split()[-1] for line in out.splitlines() if line.startswith("at rest")]
    assert rest == ["no"] and "not at rest: position oscillates" in out and "growing" in out
    assert report["unsettled_reason"] == ""
    assert main(["simulate", "--json", *_sets([*POSITION_ONLY, "controller.kp=2000 1/m"])]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert m["overshoot"] > 0.0 and m["peak_time"] > 0.0


def test_without_the_metric_grid_the_metrics_read_the_output_grid() -> None:
    """metric_grid=False (what the fit uses) keeps no metric grid: the metrics read the 10 ms output grid
    and its rise time is off by the grid's resolution; simulate_batch refuses it where it must measure."""
    act, exps = h.load_config("default")
    exp = replace(exps["step"], sample_time=1e-2)
    bare = h.simulate(act, exp, metric_grid=False)
    assert bare.metric_signals is None and bare.t.size == exp.rows
    x = (bare["x"] - bare["x"][0]) / (bare["x_command"][-1] - bare["x"][0])
    rise = _first_crossing(bare.t, x, 0.9) - _first_crossing(bare.t, x, 0.1)
    assert bare.metrics()["rise_time"] == pytest.approx(rise, rel=1e-12)
    assert abs(rise - h.simulate(act, exp).metrics()["rise_time"]) > 1e-4  # 10 ms samples: not resolved
    with pytest.raises(ValueError, match="metric_grid"):
        h.simulate_batch([act], exp, output="metrics", metric_grid=False)
