"""Commands of a CommandSeries, and the cheap output path, against independent computations.

- With ``interpolation="linear"`` the position and force commands the model reads are the
  piecewise-linear interpolant of the samples at the current time (computed here with
  ``numpy.interp``), held at the last sample after it; with ``"hold"`` they are the last
  sample at or before the time. Checked where the outputs report them and where the
  right-hand side uses them: under pure position feedback the first-order spool moves as
  ``dx_s/dt = (clip(kp (x_d(t) - x), -1, 1) x_s,max - x_s) / tau`` (the controllers'
  documented law; the command is normalised by the spool's maximum stroke).
- The light outputs (what ``Result[...]`` returns before the full outputs are computed,
  and what the metrics read) are the full outputs' numbers, with the commands equal to the
  interpolant and ``force_actuator = (p1 - pa) A1 - (p2 - pa) A2`` from the public fields.
"""

from __future__ import annotations

import numpy as np
import pytest

import hydroact as h
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.rhs import rhs
from hydroact.simulate import light_outputs_of, outputs_of

# uneven samples, none on the 1 ms output grid, last one before the end (held after it)
T_CMD = (0.0, 0.0123, 0.0257, 0.0401, 0.0555)
X_CMD = (0.0, 0.004, -0.003, 0.0065, 0.002)
F_CMD = (0.0, 1500.0, -800.0, 2400.0, 300.0)
A1, A2 = 8.04e-4, 4.9e-4  # single rod: unequal areas tell the two pressures' terms apart


def _series(interpolation: str) -> h.CommandSeries:
    return h.CommandSeries(time=T_CMD, position=X_CMD, force=F_CMD, interpolation=interpolation,
                           duration=0.07, sample_time=1e-3)


def _actuator() -> h.Actuator:
    return h.Actuator(piston=h.Piston(area_1=A1, area_2=A2), spool=h.Spool(side2_gradient_ratio=A2 / A1),
                      controller=h.FixedAreaController(kp=200.0))


def _expected(t: np.ndarray, interpolation: str) -> tuple[np.ndarray, np.ndarray]:
    if interpolation == "linear":
        return np.interp(t, T_CMD, X_CMD), np.interp(t, T_CMD, F_CMD)
    k = np.searchsorted(T_CMD, t, side="right") - 1
    return np.asarray(X_CMD)[k], np.asarray(F_CMD)[k]


def _random_states(asm, n: int, seed: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    ys = asm.y0 + rng.normal(size=(n, L.N_STATES)) * asm.scale
    ys[:, [L.P1, L.P2]] = np.abs(ys[:, [L.P1, L.P2]])
    return ys


@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_series_commands_in_the_outputs_are_the_interpolant(interpolation: str) -> None:
    asm = assemble(_actuator(), _series(interpolation))
    t = asm.times
    out = outputs_of(asm, _random_states(asm, t.size, 1))
    x_d, f_d = _expected(t, interpolation)
    assert np.abs(out[:, L.O_XD] - x_d).max() <= 1e-15
    assert np.abs(out[:, L.O_FD] - f_d).max() <= 1e-11
    inside = (t > T_CMD[1]) & (t < T_CMD[-1])
    assert inside.sum() > 30 and np.ptp(x_d[inside]) > 0.009  # samples between non-zero neighbours


@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_series_command_drives_the_valve(interpolation: str) -> None:
    """The valve's rate at random times and states is the documented law of the
    interpolated (or held) command."""
    act = _actuator()
    exp = _series(interpolation)
    asm = assemble(act, exp)
    rng = np.random.default_rng(2)
    n = 400
    ts = rng.uniform(0.0, exp.duration, n)
    ys = _random_states(asm, n, 3)
    ys[:, L.X] = rng.uniform(-0.004, 0.004, n)  # |kp e| below 1 mostly, saturated sometimes
    seg = np.clip(np.searchsorted(asm.bounds, ts, side="right") - 1, 0, asm.bounds.size - 2)
    mids = 0.5 * (asm.bounds[seg] + asm.bounds[seg + 1])
    x_d, _ = _expected(ts, interpolation)
    u = np.clip(200.0 * (x_d - ys[:, L.X]), -1.0, 1.0)
    want = (u * act.spool.max_stroke - ys[:, L.U0]) / act.servovalve.time_constant
    dy = np.empty(L.N_STATES)
    got = np.empty(n)
    for i in range(n):
        rhs(float(ts[i]), ys[i], asm.params, asm.table, float(mids[i]), dy)
        got[i] = dy[L.U0]
    assert np.abs(got - want).max() <= 1e-9 * np.abs(want).max()
    assert 0 < np.sum(np.abs(200.0 * (x_d - ys[:, L.X])) > 1.0) < n // 2  # both branches seen


def test_light_outputs_are_the_full_outputs_and_the_closed_forms() -> None:
    act = _actuator()
    asm = assemble(act, _series("linear"))
    ys = _random_states(asm, asm.times.size, 4)
    light = light_outputs_of(asm, ys)
    full = outputs_of(asm, ys)
    x_d, f_d = _expected(asm.times, "linear")
    pa = act.fluid.ambient_pressure
    f_hyd = (ys[:, L.P1] - pa) * A1 - (ys[:, L.P2] - pa) * A2
    assert np.abs(light["x_command"] - x_d).max() <= 1e-15
    assert np.abs(light["force_command"] - f_d).max() <= 1e-11
    assert np.abs(light["force_actuator"] - f_hyd).max() <= 1e-9 * np.abs(f_hyd).max()
    for name in ("x_command", "force_command", "force_actuator", "force_load"):  # documented: identical
        np.testing.assert_array_equal(light[name], full[:, L.OUTPUT_NAMES.index(name)], err_msg=name)


def test_result_reads_the_light_outputs_first() -> None:
    """Through the public entry: the commands and forces a Result gives before its full
    outputs exist (the path the metrics take) are the right ones."""
    act = _actuator()
    r = h.simulate(act, _series("linear"))
    x_d, f_d = _expected(r.t, "linear")
    light = {n: r[n].copy() for n in ("x_command", "force_command", "force_actuator")}
    assert r._outputs is None  # still the light path above
    assert np.abs(light["x_command"] - x_d).max() <= 1e-15
    assert np.abs(light["force_command"] - f_d).max() <= 1e-11
    pa = act.fluid.ambient_pressure
    np.testing.assert_allclose(light["force_actuator"], (r["p1"] - pa) * A1 - (r["p2"] - pa) * A2, rtol=0,
                               atol=1e-9 * np.abs(light["force_actuator"]).max())
    for n, v in light.items():
        np.testing.assert_array_equal(v, r.outputs[:, L.OUTPUT_NAMES.index(n)], err_msg=n)
