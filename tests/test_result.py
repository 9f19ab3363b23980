"""The result object: light signals equal the full outputs; DataFrame; names."""

from __future__ import annotations

import numpy as np

import hydroact as h
from hydroact.model import layout as L


def test_light_signals_equal_full_outputs() -> None:
    for exp in (h.Step(start_time=0.01), h.Disturbance(), h.SquareWave(duration=12.0)):
        r = h.simulate(h.Actuator(), exp)
        light = {k: r[k].copy() for k in ("x_command", "force_command", "force_actuator", "force_load")}
        full = r.outputs  # forces the full computation
        for k, v in light.items():
            np.testing.assert_array_equal(v, full[:, L.OUTPUT_NAMES.index(k)], err_msg=k)


def test_dataframe_has_every_signal() -> None:
    r = h.simulate(h.Actuator(), h.Step(duration=0.05))
    df = r.to_dataframe()
    assert list(df.columns) == ["t", *r.names]
    assert len(df) == r.t.size
    np.testing.assert_array_equal(df["p1"].to_numpy(), r["p1"])
    assert "Result(step" in repr(r)
