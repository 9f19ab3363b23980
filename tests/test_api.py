"""Meta-tests of the public API: documented arguments, no silently swallowed keywords."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import hydroact
import hydroact.metrics
import hydroact.physics
import hydroact.studies

ALLOWED_VAR_KEYWORD = {"Actuator.with_values", "Actuator.replace"}  # dotted keys / component names, all validated


def _public_functions():
    mods = (hydroact, hydroact.metrics, hydroact.physics, hydroact.studies)
    seen = set()
    for mod in mods:
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            fn = getattr(obj, "py_func", obj)  # numba dispatchers wrap the Python function
            if inspect.isfunction(fn) and fn not in seen:
                seen.add(fn)
                yield f"{mod.__name__}.{name}", fn


@pytest.mark.parametrize("name, fn", list(_public_functions()), ids=lambda v: v if isinstance(v, str) else "")
def test_every_argument_is_documented(name: str, fn) -> None:
    doc = inspect.getdoc(fn) or ""
    assert doc, f"{name} has no docstring"
    params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
    if not params:
        return
    assert "Parameters" in doc, f"{name}: no Parameters section"
    section = doc.split("Parameters", 1)[1]
    for p in params:
        assert p in section, f"{name}: argument {p!r} is not documented"


@pytest.mark.parametrize("name, fn", list(_public_functions()), ids=lambda v: v if isinstance(v, str) else "")
def test_no_catch_all_keywords(name: str, fn) -> None:
    kinds = {p.kind for p in inspect.signature(fn).parameters.values()}
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{name} accepts **kwargs"


def test_unknown_keywords_rejected() -> None:
    with pytest.raises(TypeError):
        hydroact.simulate(hydroact.Actuator(), hydroact.Step(), sover=hydroact.Rodas4())  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        hydroact.Step(amplitud=0.01)  # type: ignore[call-arg]
    with pytest.raises(hydroact.ParameterError, match="unknown parameter"):
        hydroact.Actuator().with_values(**{"piston.mas": 1.0})


def test_components_document_every_field_with_a_unit() -> None:
    comps = [hydroact.Fluid, hydroact.Supply, hydroact.Piston, hydroact.Chamber, hydroact.Accumulator,
             hydroact.Valves, hydroact.Spool, hydroact.IndependentValves, hydroact.Servovalve, hydroact.Load,
             hydroact.FixedAreaController, hydroact.IndependentAreaController, hydroact.Step,
             hydroact.Disturbance, hydroact.SquareWave]
    for cls in comps:
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            assert "doc" in f.metadata and f.metadata["doc"], f"{cls.__name__}.{f.name} lacks a description"
            assert "unit" in f.metadata, f"{cls.__name__}.{f.name} lacks a unit"


def test_components_are_frozen() -> None:
    act = hydroact.Actuator()
    with pytest.raises(dataclasses.FrozenInstanceError):
        act.piston.mass = 2.0  # type: ignore[misc]
