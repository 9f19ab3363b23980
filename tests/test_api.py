"""Meta-tests of the public API: documented arguments, no silently swallowed keywords."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import pickle
from pathlib import Path

import pytest

import hydroact
import hydroact.cli
import hydroact.cli.common
import hydroact.errors
import hydroact.linear
import hydroact.metrics
import hydroact.physics
import hydroact.plotting
import hydroact.report
import hydroact.studies
from hydroact.errors import ConfigError, ParameterError, SimulationError, SweepError, UnitError, UserError

SRC = Path(hydroact.__file__).parent

ALLOWED_VAR_KEYWORD = {"Actuator.with_values", "Actuator.replace"}  # dotted keys / component names, all validated


def _public_functions():
    mods = (hydroact, hydroact.metrics, hydroact.physics, hydroact.studies, hydroact.errors, hydroact.plotting,
            hydroact.linear,
            hydroact.report, hydroact.cli, hydroact.cli.common, *hydroact.cli.COMMANDS, *hydroact.report.SECTIONS)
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
             hydroact.Disturbance, hydroact.SquareWave, hydroact.GasAccumulator, hydroact.ReliefValve,
             hydroact.Pump, hydroact.Tank, hydroact.Line]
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


def _imports(path: Path) -> set[str]:
    """Absolute names of the hydroact modules that ``path`` imports (relative imports resolved)."""
    package = ["hydroact", *path.relative_to(SRC).with_suffix("").parts][:-1]  # the package holding the module
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, *([node.module] if node.module else [])])
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)
    return {n for n in names if n == "hydroact" or n.startswith("hydroact.")}


def test_no_library_module_imports_the_command_line() -> None:
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        if rel.parts[0] in ("cli", "__main__.py"):
            continue
        bad = {n for n in _imports(path) if n == "hydroact.cli" or n.startswith("hydroact.cli.")}
        assert not bad, f"{rel} imports {sorted(bad)}"


def test_errors_module_imports_nothing_from_hydroact() -> None:
    assert _imports(SRC / "errors.py") == set()


def test_result_metrics_plotting_form_no_circle() -> None:
    for name in ("metrics.py", "plotting.py"):
        assert "hydroact.result" not in _imports(SRC / name), name


def test_user_errors_share_one_base_and_survive_pickling() -> None:
    for cls in (ConfigError, ParameterError, SweepError, UnitError):
        assert issubclass(cls, UserError) and issubclass(cls, ValueError)
    assert hydroact.ParameterError is ParameterError and hydroact.SimulationError is SimulationError
    err = pickle.loads(pickle.dumps(SimulationError("step size too small", 0.25, {"x": 1e-3})))
    assert (err.reason, err.t, err.state, str(err)) == ("step size too small", 0.25, {"x": 1e-3},
                                                         "simulation failed at t = 0.25 s: step size too small "
                                                         "(state: x=0.001)")
    err2 = pickle.loads(pickle.dumps(ParameterError("piston.mass", "must be > 0")))
    assert (err2.key, str(err2)) == ("piston.mass", "piston.mass: must be > 0")


def test_report_sections_have_the_section_interface() -> None:
    for section in hydroact.report.SECTIONS:
        assert isinstance(section.TITLE, str) and isinstance(section.PROGRESS, str) and callable(section.build)
