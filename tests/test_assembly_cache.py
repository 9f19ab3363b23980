"""Assembly reuses what does not depend on the experiment: one rest-state search per actuator and initial command."""

from __future__ import annotations

import numpy as np
import pytest

import hydroact as h
from hydroact.errors import SteadyStateError
from hydroact.model import assembly, equilibrium


@pytest.fixture
def searches(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """Initial positions of the rest-state searches that run (caches emptied first)."""
    assembly._REST_CACHE.clear()
    assembly._PARTS_CACHE.clear()
    seen: list[float] = []

    def counted(act, p, tab, free, scale):  # type: ignore[no-untyped-def]
        seen.append(act.piston.initial_position)
        return equilibrium.rest_state(act, p, tab, free, scale)

    monkeypatch.setattr(assembly, "rest_state", counted)
    return seen


def _uncached(act: h.Actuator, exp: h.experiments.Experiment) -> np.ndarray:
    """The rest state searched directly (no cache), from the parts assemble gives the search."""
    a = assembly.assemble(act, exp)
    p = a.params.copy()
    p[assembly.L.K_PRESCRIBED] = 0.0
    return np.asarray(equilibrium.rest_state(act, p, a.table, a.implicit, a.scale).y)


def test_the_experiments_of_a_point_share_one_search(searches: list[float]) -> None:
    act = h.Actuator().with_values(**{"accumulators.stiffness": 3e4, "piston.initial_position": 4e-3})
    step, dist = h.Step(duration=0.05), h.Disturbance(duration=0.1)
    a_step, a_dist = assembly.assemble(act, step), assembly.assemble(act, dist)
    assert searches == [4e-3]
    assert np.array_equal(a_step.y0, a_dist.y0) and np.array_equal(a_step.y0, _uncached(act, dist))
    # an equal actuator built again (a sweep's repeated point): the same parameters, no new search
    assembly.assemble(h.Actuator().with_values(**{"accumulators.stiffness": 3e4, "piston.initial_position": 4e-3}),
                      dist)
    assert len(searches) == 1
    # the prescribed pulse is not part of the rest state; the packed parameters still carry it
    assert a_dist.params[assembly.L.K_PRESCRIBED] == 1.0 and a_step.params[assembly.L.K_PRESCRIBED] == 0.0


def test_what_the_rest_state_depends_on_gets_its_own_search(searches: list[float]) -> None:
    base = h.Actuator()
    step = h.Step(duration=0.05)
    assembly.assemble(base, step)
    moved = base.with_values(**{"piston.initial_position": 2e-3})  # another initial command and position
    assert not np.array_equal(assembly.assemble(moved, step).y0, assembly.assemble(base, step).y0)
    stiffer = base.with_values(**{"accumulator_1.stiffness": 5e5})  # another parameter vector
    assembly.assemble(stiffer, step)
    assert searches == [0.0, 2e-3, 0.0]
    # a command series starting elsewhere holds another initial command at rest
    series = h.CommandSeries(time=(0.0, 0.01), position=(1e-3, 2e-3), duration=0.02, interpolation="hold")
    y = assembly.assemble(base, series).y0
    assert len(searches) == 4 and y[assembly.L.X] == pytest.approx(1e-3, abs=1e-5)
    # the same initial command from another initial position: the search starts elsewhere
    assembly.assemble(moved, series)
    assert searches[4:] == [2e-3]


def test_a_missing_rest_state_is_refused_alike_for_every_experiment(searches: list[float]) -> None:
    act = h.Actuator().with_values(**{"piston.external_force": 2e4})  # beyond the holding force
    messages = []
    for exp in (h.Step(duration=0.05), h.Disturbance(duration=0.1)):
        with pytest.raises(SteadyStateError) as err:
            assembly.assemble(act, exp)
        messages.append(str(err.value))
    assert len(searches) == 1 and messages[0] == messages[1] and "cannot hold" in messages[0]
