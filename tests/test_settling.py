"""Settling checks, and the design tools never recommending an actuator that does not come to rest."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

import hydroact as h
from hydroact.experiments import Experiment
from hydroact.metrics import settling, step_info
from hydroact.studies.compliance import compliance_study, stiffness_grid
from hydroact.studies.design import design_compliance
from hydroact.studies.pareto import pareto_study


@dataclass
class FakeResult:
    """A minimal signal set with the shape the metrics read (no simulation)."""

    t: np.ndarray
    signals: dict[str, np.ndarray]
    actuator: h.Actuator = field(default_factory=h.Actuator)
    experiment: Experiment = field(default_factory=lambda: h.Step(amplitude=0.01, duration=0.3))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


def _fake(x: np.ndarray, p1: np.ndarray | None = None, spool: np.ndarray | None = None) -> FakeResult:
    t = np.linspace(0.0, 0.3, x.size)
    n = x.size
    return FakeResult(t, {"x": x, "x_command": np.full(n, 0.01), "p1": np.full(n, 8e6) if p1 is None else p1,
                          "p2": np.full(n, 8e6), "valve_s1": np.zeros(n) if spool is None else spool})


T = np.linspace(0.0, 0.3, 3001)


def test_a_well_damped_step_is_settled() -> None:
    x = 0.01 * (1 - np.exp(-T / 0.01))
    s = settling(_fake(x))
    assert s.settled and not s.oscillating and s.reason == ""


def test_a_sustained_oscillation_is_neither_settled_nor_a_drift() -> None:
    # a limit cycle: +-0.5 mm (5 % of the step) at 40 Hz around the target, to the end
    x = 0.01 * (1 - np.exp(-T / 0.01)) + 5e-4 * np.sin(2 * math.pi * 40 * T)
    s = settling(_fake(x))
    assert not s.settled and s.oscillating and "position oscillates" in s.reason


def test_a_slow_creep_is_not_settled_but_not_oscillating() -> None:
    x = 0.01 * (1 - np.exp(-T / 0.01)) + 0.003 * (T / 0.3)  # still creeping 3 mm at the end
    s = settling(_fake(x))
    assert not s.settled and not s.oscillating and "position still moves" in s.reason


def test_a_steady_error_at_rest_is_settled() -> None:
    """A proportional loop that stops 0.5 mm short of its command has come to rest."""
    x = 0.0095 * (1 - np.exp(-T / 0.01))
    assert settling(_fake(x)).settled


def test_a_valve_limit_cycle_inside_the_position_band_is_caught() -> None:
    """The position sits within its band, but the spool swings between its limits."""
    x = 0.01 * (1 - np.exp(-T / 0.01))
    spool = 0.5e-3 * np.sign(np.sin(2 * math.pi * 30 * T))
    s = settling(_fake(x, spool=spool))
    assert not s.settled and s.oscillating and "spool" in s.reason


def test_pressure_ripple_within_the_band_is_settled_only_when_it_dies_out() -> None:
    """2 % of the 15.7 MPa supply-return range is 0.314 MPa: a 0.2 MPa ripple is inside; dying out (time
    constant 50 ms: it loses 1 - exp(-75/50) = 78 % of its swing per 75 ms window) it is settled;
    sustained it is a limit cycle, not at rest; a 1 MPa ripple is beyond the band."""
    x = 0.01 * (1 - np.exp(-T / 0.01))
    p1 = 8e6 + 0.1e6 * np.sin(2 * math.pi * 50 * T) * np.exp(-T / 0.05)
    assert settling(_fake(x, p1=p1)).settled
    p1 = 8e6 + 0.1e6 * np.sin(2 * math.pi * 50 * T)
    s = settling(_fake(x, p1=p1))
    assert not s.settled and s.oscillating and "p1 oscillates" in s.reason and "sustained" in s.reason
    p1 = 8e6 + 0.5e6 * np.sin(2 * math.pi * 50 * T)
    assert not settling(_fake(x, p1=p1)).settled


# ------------------------------------------------------------------ the design tools

@pytest.fixture(scope="module")
def soft_joint() -> tuple[h.Actuator, h.Step, h.Disturbance]:
    """robot_joint with the 1 cm^2 default accumulators of unlimited travel: the issue's reproducer,
    where the controller tuned for the stiff joint limit-cycles for soft springs. The dampers are the
    40 N s/m the default accumulator had then (the default's 1000 N s/m damps that limit cycle away)."""
    act, exps = h.load_config("robot_joint")
    acc = h.Accumulator(damping=40.0, travel_min=None, travel_max=None)
    return act.replace(accumulator_1=acc, accumulator_2=acc), exps["step"], exps["disturbance"]


def test_design_never_recommends_an_unsettled_actuator(soft_joint) -> None:  # type: ignore[no-untyped-def]
    act, step, dist = soft_joint
    d = design_compliance(act, 0.0126, 2500.0, "compliance", stiffness_grid(1e4, 1e8, 30), step=step,
                          disturbance=dist)
    assert not d.settled.all(), "the reproducer must contain unsettled designs"
    chosen = d.optimum if d.feasible else d.closest
    assert chosen is not None and chosen.settled
    # checked independently: simulate the chosen design and look at its response directly
    r = h.simulate(act.with_values(**{"accumulators.stiffness": chosen.stiffness}), step)
    assert settling(r).settled
    assert step_info(r).overshoot < 20.0
    # no feasible interval contains an unsettled grid point
    for lo, hi in d.intervals:
        inside = (d.grid >= lo) & (d.grid <= hi)
        assert d.settled[inside].all()
    # the bad answer (k = 1.1e4 N/m, 81 % overshoot, sustained oscillation) is excluded
    r_bad = h.simulate(act.with_values(**{"accumulators.stiffness": 1.1e4}), step)
    assert not settling(r_bad).settled
    assert not any(lo <= 1.1e4 <= hi for lo, hi in d.intervals)


def test_allow_unsettled_restores_the_raw_answer(soft_joint) -> None:  # type: ignore[no-untyped-def]
    act, step, dist = soft_joint
    grid = stiffness_grid(1e4, 1e8, 12)
    strict = design_compliance(act, 0.0126, 2500.0, "compliance", grid, step=step, disturbance=dist)
    loose = design_compliance(act, 0.0126, 2500.0, "compliance", grid, step=step, disturbance=dist,
                              require_settled=False)
    n_strict = sum(b - a for a, b in strict.intervals) if strict.intervals else 0.0
    n_loose = sum(b - a for a, b in loose.intervals) if loose.intervals else 0.0
    assert n_loose >= n_strict


def test_overshoot_and_settling_time_limits(soft_joint) -> None:  # type: ignore[no-untyped-def]
    act, step, dist = soft_joint
    grid = stiffness_grid(1e5, 1e8, 10)
    d = design_compliance(act, 1.0, 1e6, "compliance", grid, step=step, disturbance=dist, max_overshoot=1.0,
                          max_settling_time=0.03)
    o = d.optimum if d.feasible else d.closest
    assert o is not None
    if d.feasible:
        assert o.overshoot <= 1.0 and o.settling_time <= 0.03
    with pytest.raises(ValueError, match="max_overshoot"):
        design_compliance(lambda k: (0.01, 1000.0), 0.02, 2000.0, max_overshoot=5.0)


def test_compliance_study_and_pareto_mark_unsettled_points(soft_joint) -> None:  # type: ignore[no-untyped-def]
    act, step, dist = soft_joint
    df = compliance_study(act, stiffness_grid(1e4, 1e8, 9), step, dist)
    assert {"settled", "stable", "unsettled_reason", "min_damping_ratio"} <= set(df.columns)
    bad = df[~df.settled]
    assert len(bad) and (bad.unsettled_reason != "").all()
    pf = pareto_study(act, {"stiffness": stiffness_grid(1e4, 1e8, 5), "accumulators.area": [5e-5, 1e-4]}, step, dist)
    assert not (pf.pareto & ~pf.settled).any()


def test_damping_ratio_constraint_holds_at_the_optimum() -> None:
    """The chosen design's least damped closed-loop mode (checked by linearising it directly)
    is at least as damped as asked, and the constraint removes designs the plain limits accept."""
    # friction-free, the default's least damped closed-loop mode has zeta 0.224 at 1.6e5 N/m falling to 0.195 at
    # 4e5 N/m (stiffer accumulators move less, so their dampers damp less); with a 12 kN force limit the plain
    # interval reaches 4e5 N/m, and a 0.215 limit cuts its stiff end
    act = h.Actuator()
    grid = stiffness_grid(2e4, 4e5, 14)
    # the damping constraint alone on top of the two limits (no pressure limit, stops allowed)
    zmin = 0.215
    plain = design_compliance(act, 0.03, 12000.0, "speed", grid, max_pressure=math.inf, allow_stops=True)
    damped = design_compliance(act, 0.03, 12000.0, "speed", grid, min_damping_ratio=zmin, max_pressure=math.inf,
                               allow_stops=True)
    assert damped.optimum is not None
    k_opt = damped.optimum.stiffness
    zeta = h.closed_loop_stability(act.with_values(**{"accumulators.stiffness": k_opt})).min_damping_ratio
    assert zeta >= zmin
    width = lambda d: sum(math.log(b / a) for a, b in d.intervals)  # noqa: E731
    assert width(damped) < width(plain)
    with pytest.raises(ValueError, match="min_damping_ratio"):
        design_compliance(lambda k: (0.01, 1000.0), 0.02, 2000.0, min_damping_ratio=0.1)
