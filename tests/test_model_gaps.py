"""Parts of the model a mutation sample found untested, against their documented laws.

- The integrator of the shared feedback law (:mod:`hydroact.controllers`): ``dz/dt = e``,
  held while the command is saturated in the direction of ``e`` (anti-windup), and
  ``integral_limit`` bounds ``z``: beyond the bound ``z`` may move back, not further out.
  Checked on both sides, where the random states of the reference cross-check never go.
- The ``load_pressure`` output is the hydraulic force over the side-1 area,
  ``((p1 - pa) A1 - (p2 - pa) A2) / A1`` (docs/model.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import hydroact as h
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.rhs import rhs
from hydroact.simulate import outputs_of

A1, A2 = 8.04e-4, 4.9e-4
LIMIT, KP, KI = 0.05, 200.0, 1.0


def _actuator() -> h.Actuator:
    return h.Actuator(piston=h.Piston(area_1=A1, area_2=A2), spool=h.Spool(side2_gradient_ratio=A2 / A1),
                      controller=h.FixedAreaController(kp=KP, ki=KI, integral_limit=LIMIT))


# (z, e): inside the bound, beyond it moving out (held), beyond it moving back (free); both signs
CASES = [(0.04, 1e-4, True), (0.06, 1e-4, False), (0.06, -1e-4, True),
         (-0.04, -1e-4, True), (-0.06, -1e-4, False), (-0.06, 1e-4, True)]


@pytest.mark.parametrize("z, e, integrates", CASES)
def test_integral_limit_bounds_the_integrator_on_both_sides(z: float, e: float, integrates: bool) -> None:
    asm = assemble(_actuator(), h.Step(start_time=0.01))  # before the step the command is x0 = 0
    y = asm.y0.copy()
    y[L.X], y[L.V], y[L.Z] = -e, 0.0, z
    assert abs(KP * e + KI * z) < 1.0  # not saturated: only the bound can hold the integrator
    dy = np.empty(L.N_STATES)
    rhs(0.0, y, asm.params, asm.table, 0.5 * (asm.bounds[0] + asm.bounds[1]), dy)
    assert dy[L.Z] == (pytest.approx(e, rel=1e-12) if integrates else 0.0)


@pytest.mark.parametrize("e", [0.01, -0.01])
def test_saturated_command_holds_the_integrator(e: float) -> None:
    """|kp e| = 2: the command is saturated towards e, so z is held; the opposite error integrates."""
    asm = assemble(_actuator(), h.Step(start_time=0.01))
    dy = np.empty(L.N_STATES)
    for z, want in ((0.0, 0.0), (-np.sign(e) * 0.04, 0.0)):
        y = asm.y0.copy()
        y[L.X], y[L.V], y[L.Z] = -e, 0.0, z
        rhs(0.0, y, asm.params, asm.table, 0.5 * (asm.bounds[0] + asm.bounds[1]), dy)
        assert dy[L.Z] == want
    y[L.X] = e * 1e-3  # small error of the other sign: not saturated that way
    rhs(0.0, y, asm.params, asm.table, 0.5 * (asm.bounds[0] + asm.bounds[1]), dy)
    assert dy[L.Z] == pytest.approx(-e * 1e-3, rel=1e-12)


def test_load_pressure_is_the_hydraulic_force_over_a1() -> None:
    act = _actuator()
    asm = assemble(act, h.Step())
    rng = np.random.default_rng(5)
    ys = asm.y0 + rng.normal(size=(asm.times.size, L.N_STATES)) * asm.scale
    ys[:, [L.P1, L.P2]] = np.abs(ys[:, [L.P1, L.P2]])
    out = outputs_of(asm, ys)
    pa = act.fluid.ambient_pressure
    want = ((ys[:, L.P1] - pa) * A1 - (ys[:, L.P2] - pa) * A2) / A1
    np.testing.assert_allclose(out[:, L.OUTPUT_NAMES.index("load_pressure")], want, rtol=1e-12,
                               atol=1e-9 * np.abs(want).max())
