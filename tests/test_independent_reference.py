"""hydroact against an independent plain-Python/SciPy-LSODA implementation of the model.

The reference (bench/reference_numpy.py) re-implements every equation without
importing hydroact.model.rhs or hydroact.physics; it only uses hydroact's
assembly (packed parameters, command table, breakpoints, steady initial state).
Metrics from both must agree to 0.1 %.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import reference_numpy as ref

import hydroact as h
from hydroact import metrics
from hydroact.model import layout as L

REL = 1e-3  # 0.1 %

ACTUATORS = {
    "fixed_area": h.Actuator(),
    "independent_area": h.Actuator(controller=h.IndependentAreaController()),
}


def _close(a: float, b: float, rel: float = REL) -> bool:
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= rel * max(abs(a), abs(b))


@pytest.fixture(scope="module", params=list(ACTUATORS))
def actuator(request: pytest.FixtureRequest) -> h.Actuator:
    return ACTUATORS[request.param]


@pytest.mark.parametrize("experiment", [h.Step(), h.Step(start_time=0.01)], ids=["step_t0", "step_t10ms"])
def test_step_metrics_agree(actuator: h.Actuator, experiment: h.Step) -> None:
    hy = h.simulate(actuator, experiment)
    rf = ref.simulate_reference(actuator, experiment)
    a, b = metrics.step_info(hy).rise_time, metrics.step_info(rf).rise_time
    assert _close(a, b), f"rise time hydroact {a} vs reference {b}"
    assert 1e-3 < a < 0.2
    for pa, pb in zip(metrics.peak_pressures(hy), metrics.peak_pressures(rf)):
        assert _close(pa, pb), f"peak pressure hydroact {pa} vs reference {pb}"


def test_disturbance_metrics_agree(actuator: h.Actuator) -> None:
    exp = h.Disturbance()
    hy = h.simulate(actuator, exp)
    rf = ref.simulate_reference(actuator, exp)
    for sig in ("force_actuator", "force_load"):
        a, b = metrics.max_disturbance_force(hy, sig), metrics.max_disturbance_force(rf, sig)
        assert _close(a, b), f"max disturbance {sig}: hydroact {a} vs reference {b}"
    for pa, pb in zip(metrics.peak_pressures(hy), metrics.peak_pressures(rf)):
        assert _close(pa, pb), f"peak pressure hydroact {pa} vs reference {pb}"
    # the reference's own force from its states, not hydroact's outputs_of
    model, _ = ref.reference_rhs(actuator, exp)
    f_own = model.force_actuator(rf.states)
    assert np.allclose(f_own, rf["force_actuator"], rtol=1e-12, atol=1e-6)


def test_rhs_agrees_pointwise() -> None:
    """The two right-hand sides agree to rounding at random states (all model branches)."""
    from hydroact.model.rhs import rhs  # only here, to compare against

    rng = np.random.default_rng(0)
    configs = [
        h.Actuator(),
        h.Actuator(controller=h.IndependentAreaController(ki=5.0, kd=0.01, force_gain=1e-5)),
        h.Actuator(controller=h.IndependentAreaController(law="flow_matched")),
        h.Actuator(controller=h.IndependentAreaController(law="proportional"), servovalve=h.Servovalve(order=2)),
        h.Actuator(servovalve=h.Servovalve(order=2), piston=h.Piston(stribeck_friction=40.0, leakage_coefficient=1e-13)),
        h.Actuator(accumulator_1=None, chamber_2=h.Chamber(capacitance=1e-13),
                   accumulator_2=h.Accumulator(travel_min=-1e-4, travel_max=1e-4)),
    ]
    for act in configs:
        for exp in (h.Step(start_time=0.01), h.Disturbance()):
            model, asm = ref.reference_rhs(act, exp)
            for k in range(100):
                y = asm.y0 + rng.normal(size=L.N_STATES) * asm.scale * rng.choice([0.1, 1.0, 5.0])
                if k % 3 == 0:
                    y[L.X] = rng.choice([-1.0, 1.0]) * 0.0502  # on an end stop
                t = rng.uniform(0.0, exp.duration)
                b = asm.bounds
                s = min(max(int(np.searchsorted(b, t, side="right")) - 1, 0), b.size - 2)
                mid = 0.5 * (b[s] + b[s + 1])
                d_hy = np.empty(L.N_STATES)
                rhs(t, y, asm.params, asm.table, mid, d_hy)
                d_rf = np.array(model.rhs(t, y, mid))
                np.testing.assert_allclose(d_rf, d_hy, rtol=1e-12, atol=1e-300)
