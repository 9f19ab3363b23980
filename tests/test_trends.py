"""The paper's trade-off trends (Wells et al. 1990) on the default actuator.

Softer accumulators (intrinsic compliance) make the actuator slower to a position step
(rise time up) and gentler to a bump (maximum disturbance force down); a rigid
actuator (no accumulators) is the fastest and the stiffest. These are monotonicity
assertions over a stiffness sweep, not pasted numbers.

The paper's accumulators are spring-mass-dampers without travel limits, so the trend
tests use unlimited travel; with hydroact's default 20 mm travel a soft spring rests on
its upper stop and the accumulator turns stiff again (tested at the end).
"""

from __future__ import annotations

import numpy as np
import pytest

from hydroact import Actuator, Disturbance, Step, simulate
from hydroact.metrics import max_disturbance_force, rise_time

STIFFNESSES = (1e7, 1e6, 1e5, 3e4)  # falling


@pytest.fixture(scope="module")
def sweep() -> dict[str, list]:  # type: ignore[type-arg]
    base = Actuator().with_values(**{"accumulators.travel_min": None, "accumulators.travel_max": None})
    acts = [base.replace(accumulator_1=None, accumulator_2=None)]
    acts += [base.with_values(**{"accumulator_1.stiffness": k, "accumulator_2.stiffness": k}) for k in STIFFNESSES]
    step, dist = Step(), Disturbance()
    rises, forces, pulse_forces = [], [], []
    for act in acts:
        rises.append(rise_time(simulate(act, step)))
        rd = simulate(act, dist)
        forces.append(max_disturbance_force(rd))
        # the same measure restricted to the pulse itself (the passive response)
        f = rd["force_actuator"]
        f0 = np.interp(dist.start_time, rd.t, f)
        sel = (rd.t >= dist.start_time) & (rd.t <= dist.start_time + dist.pulse_duration)
        pulse_forces.append(float(np.max(np.abs(f[sel] - f0))))
    return {"rise": rises, "force": forces, "pulse_force": pulse_forces}


def _strictly_increasing(v: list[float]) -> bool:
    return all(b > a for a, b in zip(v, v[1:]))


def test_rise_time_rises_as_accumulators_soften(sweep) -> None:  # type: ignore[no-untyped-def]
    r = sweep["rise"]
    assert all(np.isfinite(r))
    # [rigid, 1e7, 1e6, 1e5, 3e4]: rigid is the fastest, then slower and slower
    assert _strictly_increasing(r), r


def test_disturbance_force_falls_as_accumulators_soften(sweep) -> None:  # type: ignore[no-untyped-def]
    f = sweep["force"]
    assert all(np.isfinite(f))
    # rigid gives the largest force, then smaller and smaller
    assert _strictly_increasing(f[::-1]), f


def test_pulse_force_falls_as_accumulators_soften(sweep) -> None:  # type: ignore[no-untyped-def]
    f = sweep["pulse_force"]
    assert _strictly_increasing(f[::-1]), f


def test_an_accumulator_on_its_stop_is_stiff_again() -> None:
    """With finite travel, a spring too soft to hold the rest pressure within its travel
    sits on the upper stop: the stop's contact spring, not the soft spring, then sets the
    compliance, and the disturbance force climbs back towards the rigid actuator's.
    The threshold is closed form: k* = (p_rest - p_a) A_acc / travel."""
    base = Actuator()
    acc = base.accumulator_1
    assert acc is not None and acc.travel_max is not None
    res = simulate(base, Disturbance())
    p_rest = float(res["p1"][0])
    k_star = (p_rest - base.fluid.ambient_pressure) * acc.area / acc.travel_max
    inside, on_stop = 3.0 * k_star, 0.3 * k_star
    f = {}
    for name, k in (("inside", inside), ("on_stop", on_stop)):
        act = base.with_values(**{"accumulators.stiffness": k})
        r = simulate(act, Disturbance())
        xa = r["xa1"][0]
        assert (xa > acc.travel_max) == (name == "on_stop"), (name, xa)
        f[name] = max_disturbance_force(r)
    rigid = max_disturbance_force(simulate(base.replace(accumulator_1=None, accumulator_2=None), Disturbance()))
    assert f["inside"] < f["on_stop"] <= rigid * 1.05
