"""Compiled Rodas4 against an independent integrator: SciPy's Radau (rtol 1e-8) on the same
equations. The metrics users read must agree to 0.1 %.

Settling time is quantised to the output grid by its definition (first sample after
the last one outside the band), so it is compared to within one sample time as well.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hydroact import (
    Actuator,
    Disturbance,
    IndependentAreaController,
    Rodas4,
    ScipyReference,
    Servovalve,
    Step,
    simulate,
)

REL = 1e-3
REFERENCE = ScipyReference(method="Radau", rtol=1e-8)


def compare(act: Actuator, exp) -> None:  # type: ignore[no-untyped-def]
    a = simulate(act, exp, Rodas4()).metrics()
    b = simulate(act, exp, REFERENCE).metrics()
    keys = ["peak_pressure_1", "peak_pressure_2", "energy_supply"]
    if isinstance(exp, Disturbance):
        keys.append("max_disturbance_force")
    else:
        keys.append("rise_time")
        if b["overshoot"] > 1.0:
            keys.append("overshoot")
        assert math.isfinite(b["settling_time"]), "reference run did not settle: lengthen the experiment"
        assert a["settling_time"] == pytest.approx(b["settling_time"], rel=REL, abs=exp.sample_time * 1.0001)
    for k in keys:
        assert math.isfinite(b[k]), k
        assert a[k] == pytest.approx(b[k], rel=REL), f"{k}: Rodas4 {a[k]!r} vs Radau {b[k]!r}"


BASE = Actuator()
CONFIGS = {
    "default": BASE,
    "no accumulators": BASE.replace(accumulator_1=None, accumulator_2=None),
    "independent area": BASE.replace(controller=IndependentAreaController()),
    "2nd-order servovalve": BASE.replace(servovalve=Servovalve(order=2)),
}


@pytest.mark.parametrize("exp", [Step(), Disturbance()], ids=["step", "disturbance"])
@pytest.mark.parametrize("name", list(CONFIGS))
def test_rodas_matches_radau(name: str, exp) -> None:  # type: ignore[no-untyped-def]
    compare(CONFIGS[name], exp)


@pytest.mark.parametrize("exp", [Step(), Disturbance()], ids=["step", "disturbance"])
@pytest.mark.parametrize("k", list(np.logspace(4.0, 7.0, 5)), ids=lambda k: f"K={k:.3g}")
def test_rodas_matches_radau_stiffness_sweep(k: float, exp) -> None:  # type: ignore[no-untyped-def]
    act = BASE.with_values(**{"accumulator_1.stiffness": k, "accumulator_2.stiffness": k})
    compare(act, exp)


def test_rodas_matches_radau_presets() -> None:
    config = pytest.importorskip("hydroact.config", reason="no preset loader (hydroact.config) yet")
    names = config.preset_names()
    assert names, "no bundled presets"
    n_checked = 0
    for name in names:
        act, exps = config.load_config(name)
        for exp in exps.values():
            if isinstance(exp, (Step, Disturbance)):
                compare(act, exp)
                n_checked += 1
    assert n_checked >= len(names)
