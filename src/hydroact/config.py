"""TOML configuration files: read them into an :class:`~hydroact.actuator.Actuator` and
experiments, and write them back.

A configuration has one table per component, named exactly like the
:class:`~hydroact.actuator.Actuator` fields, plus optional experiment tables::

    name = "my actuator"
    source = "where the numbers come from"

    [supply]
    supply_pressure_1 = "21 MPa"      # strings carry units; plain numbers are SI
    return_pressure_1 = 3e5

    [accumulator_2]
    present = false                   # no accumulator: a rigid chamber wall

    [accumulator_1]
    type = "gas"                      # a gas-charged accumulator ("spring", the default, otherwise)
    precharge_pressure = "40 bar"

    [relief_1]                        # optional hardware: absent unless its table is written
    cracking_pressure = "210 bar"

    [controller]
    type = "independent_area"         # or "fixed_area" (the default)
    law = "flow_matched"
    kp = "300 1/m"

    [experiment.step]
    amplitude = "5 mm"

Anything not given takes the dataclass default. Validation is strict: unknown
tables and keys (with a did-you-mean), wrong dimensions, non-physical values
all raise :class:`ConfigError`, whose message is one line naming the key.

Overrides use the same dotted keys, e.g. ``"accumulator_1.stiffness=2e5 N/m"``
or ``"experiment.step.amplitude=2 mm"``. An override of an optional table the file does not
have (``"relief_1.cracking_pressure=20 MPa"``) adds that component with its defaults for the
other keys; ``"relief_1.present=false"`` removes it, ``"accumulator_1.type=gas"`` swaps the
accumulator for a gas one with its defaults (give the type before its other keys).
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Iterable, Mapping

import tomli_w

from .actuator import OPTIONAL_SECTIONS, SECTIONS, Actuator
from .components import (
    Accumulator,
    Chamber,
    Fluid,
    GasAccumulator,
    IndependentValves,
    InitialState,
    Load,
    ParameterError,
    Piston,
    Servovalve,
    Spool,
    Supply,
    Valves,
)
from .controllers import CONTROLLER_KINDS, Controller
from .experiments import Disturbance, Experiment, SquareWave, Step
from .errors import ConfigError, shorten
from .presets import preset_names, preset_path, preset_source  # re-exported; no NumPy there
from .units import UnitError, format_value, parse_value

__all__ = [
    "ConfigError",
    "Config",
    "load_config",
    "read_config",
    "config_from_dict",
    "to_toml",
    "parse_override",
    "apply_overrides",
    "preset_names",
    "preset_path",
    "preset_source",
    "CONFIG_EXPERIMENTS",
    "ACCUMULATOR_TYPES",
]

#: Component class of each section (controllers are chosen by ``type``).
COMPONENTS: dict[str, type] = {
    "fluid": Fluid, "supply": Supply, "piston": Piston, "chamber_1": Chamber, "chamber_2": Chamber,
    "accumulator_1": Accumulator, "accumulator_2": Accumulator, "valves": Valves, "spool": Spool,
    "independent_valves": IndependentValves, "servovalve": Servovalve, "load": Load, "initial": InitialState,
    **OPTIONAL_SECTIONS,
}

#: ``[accumulator_i] type``: the component class of each kind of chamber accumulator (the first is the default).
ACCUMULATOR_TYPES: dict[str, type] = {"spring": Accumulator, "gas": GasAccumulator}

#: Experiments that a configuration file can parametrise, by table name.
CONFIG_EXPERIMENTS: dict[str, type[Experiment]] = {"step": Step, "disturbance": Disturbance, "square": SquareWave}

_TOP_KEYS = ("name", "source", "experiment")
_UNSET = ("none", "unset")


@dataclass(frozen=True)
class Config:
    """A resolved configuration: the actuator, its experiments and where it came from."""

    actuator: Actuator
    experiments: dict[str, Experiment]
    source: str = ""
    origin: str = ""
    overrides: tuple[str, ...] = field(default=())
    #: The user's own text of each value given with a unit ("3000 psi"), by dotted key.
    spelled: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def to_toml(self) -> str:
        """The complete configuration as TOML text: each value as the user wrote it, or in a readable unit.

        Returns
        -------
        str
            TOML that reloads to the same actuator and experiments.
        """
        return to_toml(self.actuator, self.experiments, self.source, self.spelled)

    def experiment(self, name: str) -> Experiment:
        """The experiment ``name``, checked for a run of this actuator: its position command within the stroke.

        Only the experiment a command runs is checked (a table it does not run is no reason to refuse it);
        the error leads with the keys the command line set.

        Parameters
        ----------
        name : str
            ``"step"``, ``"disturbance"`` or ``"square"``.

        Returns
        -------
        Experiment

        Raises
        ------
        ConfigError
            A position command beyond an end of the stroke.
        """
        exp = self.experiments[name]
        act = self.actuator
        try:  # a configured command the piston cannot reach is a mistake (the API allows it, e.g. to saturate)
            exp.check_reachable(act.start_position, act.piston.stroke)
        except ParameterError as exc:
            key = f"experiment.{name}.{exc.key.rsplit('.', 1)[-1]}"
            err = ConfigError(f"{key}: {exc.message}")
            err.keys = (key, "piston.stroke", "piston.initial_position", "initial.position")
            raise _blamed(err, _set_keys(self.overrides), self.origin) from None
        return exp


# --------------------------------------------------------------------------- internals

def _suggest(word: str, options: Iterable[str]) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _init_fields(cls: type) -> list[dataclasses.Field]:  # type: ignore[type-arg]
    return [f for f in fields(cls) if f.init]


def _is_optional(f: dataclasses.Field) -> bool:  # type: ignore[type-arg]
    return "None" in str(f.type)


def _is_int(f: dataclasses.Field) -> bool:  # type: ignore[type-arg]
    return str(f.type) == "int"


def _convert_field(cls: type, f: dataclasses.Field, value: Any, key: str) -> Any:  # type: ignore[type-arg]
    unit = f.metadata.get("unit")
    if unit is None:  # a choice, e.g. the independent law
        choices = f.metadata.get("choices", ())
        if choices and type(value) is int:  # pump.feeds = 1
            if str(value) in choices:
                return str(value)
            raise ConfigError(f"{key}: must be one of {', '.join(choices)}, got {value!r}")
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {type(value).__name__} {value!r}")
        return value
    if isinstance(value, str) and value.strip().lower() in _UNSET:
        if _is_optional(f):
            return None
        raise ConfigError(f"{key}: cannot be unset; it needs a value in {unit or 'dimensionless'}")
    try:
        out = parse_value(value, unit, key)
    except UnitError as exc:
        raise ConfigError(str(exc)) from None
    if _is_int(f):
        if out != int(out):
            raise ConfigError(f"{key}: must be an integer, got {value!r}")
        return int(out)
    return out


def _table(value: Any, key: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{key}: must be a table [{key}], got {type(value).__name__} {value!r}")
    return value


def _param_error(exc: ParameterError, section: str) -> ConfigError:
    name = exc.key.split(".")[-1]
    err = ConfigError(f"{section}.{name}: {exc.message}")
    err.keys = (f"{section}.{name}", *(f"{section}.{o.split('.')[-1]}" for o in exc.others))
    return err


def _set_keys(overrides: Iterable[str]) -> set[str]:
    """The configuration keys that ``KEY=VALUE`` overrides set (``accumulators.X`` sets both)."""
    return {k for k, _ in _both_accumulators(parse_override(s) for s in overrides)}


def _blamed(exc: ConfigError, set_keys: set[str], origin: str) -> ConfigError:
    """``exc`` said where its values came from: led by the keys the command line set, naming the others.

    ``exc.keys`` (if present) lists every key the problem involves, the one it is reported under
    first and the one it conflicts with second: the error leads with the keys the command line
    set and names the other of the pair beside them, with the file it came from.
    """
    text = str(exc)
    keys = getattr(exc, "keys", (text.split(":", 1)[0],))
    given = [k for k in keys if k in set_keys or any(s.startswith(k + ".") for s in set_keys)]
    file = Path(origin).name if origin else ""
    if not given:
        return ConfigError(f"{file}: {text}" if file else text)
    body = text[len(keys[0]) + 2:] if text.startswith(keys[0] + ": ") else text
    others = [k for k in keys[:2] if k not in given]  # the pair that conflicts: the other one, from the file
    beside = "" if not others else f" (with {others[0]}" + (f" as {file} gives it)" if file else ")")
    return ConfigError(f"{', '.join(given)}: {body}{beside}",  # the API names overrides by their keys
                       command_line=f"--set {', --set '.join(given)}: {body}{beside}")


def _build(cls: type, section: str, table: Mapping[str, Any]) -> Any:
    names = {f.name: f for f in _init_fields(cls)}
    kwargs: dict[str, Any] = {}
    for k, v in table.items():
        if k not in names:
            raise ConfigError(f"{section}.{k}: unknown key{_suggest(k, names)} (known: {', '.join(names)})")
        kwargs[k] = _convert_field(cls, names[k], v, f"{section}.{k}")
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise _param_error(exc, section) from None


def _build_controller(table: Mapping[str, Any]) -> Controller:
    table = dict(table)
    kind = table.pop("type", "fixed_area")
    if not isinstance(kind, str) or kind not in CONTROLLER_KINDS:
        hint = _suggest(kind, CONTROLLER_KINDS) if isinstance(kind, str) else ""
        raise ConfigError(
            f"controller.type: unknown controller {kind!r}{hint} (choose one of {', '.join(CONTROLLER_KINDS)})"
        )
    return _build(CONTROLLER_KINDS[kind], "controller", table)  # type: ignore[no-any-return]


def _present(section: str, table: dict[str, Any]) -> bool:
    """Pop and check ``present`` (true unless written false); ``present = false`` allows no other key."""
    present = table.pop("present", True)
    if not isinstance(present, bool):
        raise ConfigError(f"{section}.present: must be true or false, got {present!r}")
    if not present and table:
        raise ConfigError(f"{section}: present = false takes no other keys (got {', '.join(sorted(table))})")
    return present


def _build_accumulator(section: str, table: Mapping[str, Any]) -> Accumulator | GasAccumulator | None:
    table = dict(table)
    if not _present(section, table):
        return None
    kind = table.pop("type", next(iter(ACCUMULATOR_TYPES)))
    if not isinstance(kind, str) or kind not in ACCUMULATOR_TYPES:
        hint = _suggest(kind, ACCUMULATOR_TYPES) if isinstance(kind, str) else ""
        raise ConfigError(f"{section}.type: unknown accumulator type {shorten(repr(kind))}{hint} "
                          f"(choose one of {', '.join(ACCUMULATOR_TYPES)})")
    return _build(ACCUMULATOR_TYPES[kind], section, table)  # type: ignore[no-any-return]


def _build_optional(section: str, table: Mapping[str, Any]) -> Any:
    table = dict(table)
    return _build(OPTIONAL_SECTIONS[section], section, table) if _present(section, table) else None


# --------------------------------------------------------------------------- reading

def config_from_dict(doc: Mapping[str, Any], origin: str = "") -> Config:
    """Build a :class:`Config` from a parsed TOML document (a nested dict).

    Raises
    ------
    ConfigError
        On any invalid table, key or value; the message names the key.
    """
    for k in doc:
        if k not in SECTIONS and k not in _TOP_KEYS:
            raise ConfigError(f"{k}: unknown section or key{_suggest(k, list(SECTIONS) + list(_TOP_KEYS))}")
    name = doc.get("name", "actuator")
    source = doc.get("source", "")
    for key, val in (("name", name), ("source", source)):
        if not isinstance(val, str):
            raise ConfigError(f"{key}: must be a string, got {type(val).__name__} {val!r}")
    comps: dict[str, Any] = {}
    for sec in SECTIONS:
        if sec not in doc:
            continue
        table = _table(doc[sec], sec)
        if sec == "controller":
            comps[sec] = _build_controller(table)
        elif sec.startswith("accumulator_"):
            comps[sec] = _build_accumulator(sec, table)
        elif sec in OPTIONAL_SECTIONS:
            comps[sec] = _build_optional(sec, table)
        else:
            comps[sec] = _build(COMPONENTS[sec], sec, table)
    try:
        actuator = Actuator(name=name, **comps)
    except ParameterError as exc:  # between components: the key at fault first, the key of its limit second
        err = ConfigError(str(exc))
        err.keys = (exc.key, *exc.others)
        raise err from None
    exp_doc = _table(doc.get("experiment", {}), "experiment")
    experiments: dict[str, Experiment] = {}
    for k in exp_doc:
        if k not in CONFIG_EXPERIMENTS:
            raise ConfigError(f"experiment.{k}: unknown experiment{_suggest(k, CONFIG_EXPERIMENTS)} "
                              f"(known: {', '.join(CONFIG_EXPERIMENTS)})")
    for k, cls in CONFIG_EXPERIMENTS.items():
        sec = f"experiment.{k}"
        experiments[k] = _build(cls, sec, _table(exp_doc.get(k, {}), sec))  # reachability: Config.experiment
    return Config(actuator=actuator, experiments=experiments, source=source, origin=origin,
                  spelled=_spelled(doc))


def _spelled(doc: Mapping[str, Any]) -> dict[str, str]:
    """Every value the document gives as a string (e.g. ``"3000 psi"``), by dotted key."""
    out: dict[str, str] = {}
    tables = [(sec, tab) for sec, tab in doc.items() if sec in SECTIONS and isinstance(tab, dict)]
    exp = doc.get("experiment")
    if isinstance(exp, dict):
        tables += [(f"experiment.{k}", tab) for k, tab in exp.items() if isinstance(tab, dict)]
    for sec, tab in tables:
        out.update({f"{sec}.{k}": v for k, v in tab.items() if isinstance(v, str)})
    return out


def _read_doc(path_or_name: str | Path) -> tuple[dict[str, Any], str]:
    p = Path(path_or_name)
    if isinstance(path_or_name, str) and not p.exists() and p.suffix != ".toml" and "/" not in path_or_name:
        p = preset_path(path_or_name)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read {str(p)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark, as some editors write
    try:
        return tomllib.loads(text), str(p)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: malformed TOML: {exc}") from None
    except ValueError as exc:  # an integer of thousands of digits (Python's int conversion limit)
        raise ConfigError(f"{p}: a number has too many digits to read ({shorten(exc, 60)})") from None


def parse_override(item: str) -> tuple[str, Any]:
    """Split ``"KEY=VALUE"``; VALUE is read as a TOML value if it is one, else as a string.

    ``piston.mass=2`` gives ``("piston.mass", 2)``, ``accumulator_1.present=false``
    gives ``False``, ``supply.supply_pressure_1=21 MPa`` gives the string.
    """
    key, eq, raw = item.partition("=")
    key = key.strip()
    if not eq or not key:
        text = f"{shorten(item)!r}: expected KEY=VALUE, e.g. accumulator_1.stiffness=2e5 N/m"
        raise ConfigError(f"override {text}", command_line=f"--set {text}")
    raw = raw.strip()
    if raw == "":
        raise ConfigError(f"{key}: empty value in --set {shorten(item)!r}")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
        if isinstance(value, (dict, list)):
            value = raw
    except (tomllib.TOMLDecodeError, ValueError):  # ValueError: an integer beyond Python's digit limit
        value = raw
    return key, value


def _both_accumulators(items: Iterable[tuple[str, Any]]) -> Iterable[tuple[str, Any]]:
    for key, value in items:
        sec, dot, name = key.partition(".")
        if sec == "accumulators" and dot:
            yield f"accumulator_1.{name}", value
            yield f"accumulator_2.{name}", value
        else:
            yield key, value


def apply_overrides(doc: Mapping[str, Any], overrides: Iterable[str] | Mapping[str, Any]) -> dict[str, Any]:
    """A copy of the TOML document ``doc`` with dotted overrides applied.

    ``overrides`` is a list of ``"KEY=VALUE"`` strings or a mapping of dotted keys
    to values. Keys are validated when the document is built. ``accumulators.FIELD``
    sets the field on both accumulators (as in sweeps).
    """
    out: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in doc.items()}
    exp = out.get("experiment")
    if isinstance(exp, dict):
        out["experiment"] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in exp.items()}
    items = overrides.items() if isinstance(overrides, Mapping) else (parse_override(s) for s in overrides)
    for key, value in _both_accumulators(items):
        parts = key.split(".")
        if len(parts) == 1 and parts[0] in ("name", "source"):
            out[parts[0]] = value
            continue
        if parts[0] == "experiment":
            if len(parts) != 3:
                raise ConfigError(f"{key}: experiment overrides look like experiment.step.amplitude")
            tables = out.setdefault("experiment", {})
            tables = _table(tables, "experiment")
            tab = _table(tables.setdefault(parts[1], {}), f"experiment.{parts[1]}")
            tab[parts[2]] = value
            continue
        if len(parts) != 2:
            raise ConfigError(f"{key}: expected SECTION.KEY, e.g. piston.mass")
        sec, name = parts
        if sec not in SECTIONS:
            raise ConfigError(f"{key}: unknown section {sec!r}{_suggest(sec, SECTIONS)}")
        tab = _table(out.setdefault(sec, {}), sec)  # an optional table the file lacks: added, with defaults
        if sec.startswith("accumulator_") or sec in OPTIONAL_SECTIONS:
            if name == "present" and isinstance(value, bool) and value != tab.get("present", True):
                tab.clear()  # switching a component off drops its keys; on gives the defaults
            elif name != "present" and tab.get("present", True) is False:
                raise ConfigError(f"{key}: {sec} is absent (present = false); set {sec}.present=true first")
            elif name == "type" and value != tab.get("type", next(iter(ACCUMULATOR_TYPES))):
                tab.clear()  # another kind of accumulator: its own keys and defaults
        tab[name] = value
    return out


def _in_override(message: str) -> ConfigError:
    """An error in an override: named by its key as the caller wrote it, on the command line as ``--set``."""
    return ConfigError(message, command_line=f"--set {message}")


def read_config(path_or_name: str | Path = "default", overrides: Iterable[str] | Mapping[str, Any] = ()) -> Config:
    """Read a configuration file or bundled preset, apply overrides, validate everything.

    Parameters
    ----------
    path_or_name : str or Path
        A TOML file, or the name of a bundled preset (see :func:`preset_names`).
    overrides : list of str or mapping
        ``"KEY=VALUE"`` strings or ``{dotted key: value}``.

    Raises
    ------
    ConfigError
        Unreadable or malformed file, unknown preset, invalid key or value.
    """
    if isinstance(overrides, (str, bytes)):
        raise ConfigError(f"overrides: expected a list of 'KEY=VALUE' strings or a mapping, got the string "
                          f"{shorten(overrides)!r} (write [{shorten(overrides)!r}])")
    ov = tuple(f"{k}={v}" for k, v in overrides.items()) if isinstance(overrides, Mapping) else tuple(overrides)
    for i, item in enumerate(ov):
        if not isinstance(item, str):
            raise ConfigError(f"overrides[{i}]: expected a 'KEY=VALUE' string such as 'piston.mass=2 kg', got "
                              f"{type(item).__name__} {shorten(repr(item))}")
    doc, origin = _read_doc(path_or_name)
    try:
        doc = apply_overrides(doc, overrides)
    except ConfigError as exc:
        raise exc if exc.command_line else _in_override(str(exc)) from None
    try:
        cfg = config_from_dict(doc, origin)
    except ConfigError as exc:
        raise _blamed(exc, _set_keys(ov), origin) from None
    return dataclasses.replace(cfg, overrides=ov)


def load_config(
    path_or_name: str | Path = "default", overrides: Iterable[str] | Mapping[str, Any] = ()
) -> tuple[Actuator, dict[str, Experiment]]:
    """The actuator and experiments ({"step", "disturbance", "square"}) of a file or preset.

    Parameters
    ----------
    path_or_name : str or Path
        A TOML file, or the name of a bundled preset (``hydroact presets``).
    overrides : iterable of str or mapping
        Dotted-key overrides such as ``"accumulator_1.stiffness=1e5 N/m"``.

    Returns
    -------
    tuple
        ``(Actuator, {name: Experiment})``.

    Raises
    ------
    ConfigError
        On any bad input; the message is one line naming the key or line.

    Examples
    --------
    >>> act, experiments = load_config("default", ["accumulator_1.stiffness=1e5 N/m"])
    >>> act.accumulator_1.stiffness
    100000.0
    """
    cfg = read_config(path_or_name, overrides)
    return cfg.actuator, cfg.experiments


# --------------------------------------------------------------------------- writing

def _toml_value(v: Any) -> str:
    if isinstance(v, enum.Enum):
        v = v.value
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float, str)):
        return tomli_w.dumps({"v": v})[4:].strip()
    raise TypeError(f"cannot write {v!r}")


def _field_lines(obj: Any, section: str, spelled: Mapping[str, str]) -> list[str]:
    lines = []
    for f in _init_fields(type(obj)):
        v = getattr(obj, f.name)
        unit = f.metadata.get("unit")
        doc = f.metadata.get("doc", "")
        if v is None:
            lines.append(f"# {f.name} = (unset)  # {doc}")
            continue
        if unit is None or isinstance(v, (bool, enum.Enum, str)) or _is_int(f):
            shown: Any = v
        else:
            shown = _as_spelled(spelled.get(f"{section}.{f.name}"), float(v), unit, f"{section}.{f.name}")
        lines.append(f"{f.name} = {_toml_value(shown)}  # {doc}")
    return lines


def _as_spelled(text: str | None, value: float, unit: str, key: str) -> str | float:
    """The user's text for ``value`` if it reads back to exactly ``value``, else the shortest readable form."""
    if text is not None:
        try:
            if parse_value(text, unit, key) == value:
                return " ".join(text.split())
        except UnitError:
            pass
    return format_value(value, unit, key)


def _doc_line(cls: type) -> str:
    return _plain((cls.__doc__ or "").strip().splitlines()[0])


def to_toml(actuator: Actuator, experiments: Mapping[str, Experiment] | None = None, source: str = "",
            spelled: Mapping[str, str] | None = None) -> str:
    """The complete configuration as TOML with readable units; it reloads to an equal actuator.

    Every parameter is written (unset optional ones as comments), so the output
    documents the whole resolved actuator.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    experiments : mapping, optional
        Experiments by table name (``step``, ``disturbance``, ``square``).
    source : str
        The source note.
    spelled : mapping, optional
        The user's text per dotted key (``"3000 psi"``): used where it reads back exactly;
        other values are written in the shortest form that reads back exactly, in a readable unit.

    Returns
    -------
    str
        The TOML text.
    """
    spelled = spelled or {}
    out = [
        "# hydroact configuration (complete, resolved). Strings carry units; plain numbers are SI.",
        f"name = {_toml_value(actuator.name)}",
        f"source = {_toml_value(source)}",
    ]
    for sec in SECTIONS:
        comp = getattr(actuator, sec)
        out.append("")
        if comp is None and sec in OPTIONAL_SECTIONS:  # absent hardware: a hint, no table
            out.append(f"# [{sec}] not fitted: {_doc_line(OPTIONAL_SECTIONS[sec])} Write the table to add one.")
            continue
        out.append(f"[{sec}]")
        if comp is None:
            out.append("# " + _doc_line(Accumulator))
            out.append("present = false  # no accumulator: a rigid chamber wall")
            continue
        out.append("# " + _doc_line(type(comp)))
        if sec == "controller":
            kind = next(k for k, c in CONTROLLER_KINDS.items() if type(comp) is c)
            out.append(f"type = {_toml_value(kind)}  # {', '.join(CONTROLLER_KINDS)}")
        elif sec.startswith("accumulator_"):
            kind = next(k for k, c in ACCUMULATOR_TYPES.items() if type(comp) is c)
            out.append(f"type = {_toml_value(kind)}  # {', '.join(ACCUMULATOR_TYPES)}")
        out.extend(_field_lines(comp, sec, spelled))
    for name, exp in (experiments or {}).items():
        if name not in CONFIG_EXPERIMENTS:
            continue
        out.append("")
        out.append(f"[experiment.{name}]")
        out.append("# " + _doc_line(type(exp)))
        out.extend(_field_lines(exp, f"experiment.{name}", spelled))
    return "\n".join(out) + "\n"


def _source_note(cls: type) -> str:
    """Where the defaults of ``cls`` come from: the 'Default...' paragraph of its docstring."""
    import inspect

    doc = inspect.getdoc(cls) or ""
    if "Default" not in doc and issubclass(cls, Controller):
        doc = inspect.getdoc(Controller) or ""
    paras = [" ".join(p.split()) for p in doc.split("\n\n")]
    for p in paras:
        i = p.find("Default")
        if i >= 0:
            note = p[i:].split(":", 1)[1].strip() if p[i:].split(" ")[0].endswith(":") else p[i:]
            return _plain(note)
    if issubclass(cls, Experiment) or len(paras) < 2:
        return "the defaults of hydroact.experiments"
    return _plain(paras[-1])


def _plain(text: str) -> str:
    """Docstring text without reStructuredText markup."""
    import re

    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?([^`]+)`", r"\1", text)
    return text.replace("``", "")


def _wrap_comment(text: str, width: int = 88) -> list[str]:
    import textwrap

    return ["# " + line for line in textwrap.wrap(text, width - 2, break_on_hyphens=False)]


def default_preset_text() -> str:
    """The text of the bundled ``default`` preset, generated from the dataclass defaults.

    Each table carries a comment saying where its numbers come from (taken from the
    component's docstring). Regenerate the file after changing a default::

        python -c "from hydroact.config import default_preset_text as t; print(t(), end='')" \\
            > src/hydroact/presets/default.toml
    """
    act = Actuator(name="default")
    exps = {k: c() for k, c in CONFIG_EXPERIMENTS.items()}
    text = to_toml(act, exps, DEFAULT_SOURCE)
    lines = text.splitlines()
    out = [
        '# hydroact bundled preset "default": exactly the defaults of the Python dataclasses',
        "# (hydroact.components, hydroact.controllers, hydroact.experiments). Strings carry",
        '# units ("16 MPa", "5 cm^3"); plain numbers are SI. Leave a key out to take its default.',
    ]
    header = None
    for line in lines[1:]:
        if line.startswith("# [") and " not fitted: " in line:  # absent optional hardware: wrapped like the rest
            out.extend(_wrap_comment(line[2:]))
            continue
        out.append(line)
        if line.startswith("[") and line.endswith("]"):
            header = line
            continue
        if header is not None:  # the line after the header is the component's doc line
            sec, header = header[1:-1], None
            if sec.startswith("experiment."):
                cls: type = type(exps[sec.split(".", 1)[1]])
            else:
                comp = getattr(act, sec)
                cls = type(comp) if comp is not None else Accumulator
            out.extend(_wrap_comment("Source of the values: " + _source_note(cls)))
            if sec.startswith("accumulator_"):
                out.append('# Write present = false (and nothing else) for a rigid chamber wall, type = "gas" for a')
                out.append("# gas-charged accumulator (its keys: see docs/configuration.md).")
    return "\n".join(out) + "\n"


DEFAULT_SOURCE = ("hydroact defaults: a generic robot/teleoperator actuator with typical catalogue values "
                  "(Hopsan component defaults, common practice); see the comment of each table")
