"""Parameter specs of a sweep (``KEY=SPEC``) and the points they generate.

A spec is one of

- ``lin:START:STOP:N``  -- N values evenly spaced from START to STOP (inclusive);
- ``log:START:STOP:N``  -- N values evenly spaced in log from START to STOP (both > 0);
- ``[V1, V2, ...]`` or ``V1,V2,...`` (or a single ``V``) -- an explicit list;
- ``uniform:LO:HI`` / ``normal:MEAN:SD`` -- a distribution, sampled ``--samples N``
  times (independent random draws or a Latin hypercube).

Every value may carry a unit (``"log:1e4 N/m:1e8 N/m:50"``); it is converted to SI
with the unit of the parameter, exactly as in a configuration file. Grid specs
(lin, log, list) span a full grid (all combinations, the first parameter varying
slowest); distributions are sampled jointly; with both, every grid point is combined
with every sample.

Keys are the dotted keys of configuration files and ``--set`` (``piston.mass``,
``experiment.step.amplitude``), plus ``accumulators.FIELD`` for both accumulators.
Keys and values are validated by the configuration layer itself: the first value of
each spec is applied to the configuration as an override, so unknown keys (with a
did-you-mean), wrong units and non-physical values give the same one-line errors.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import re
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from ..actuator import OPTIONAL_SECTIONS
from ..components import ParameterError
from ..config import Config, ConfigError, read_config
from ..errors import SweepError
from ..units import UnitError, parse_value
from .options import MAX_POINTS, SAMPLING_METHODS

__all__ = ["SweepError", "ParamSpec", "parse_param", "resolve_params", "generate_points", "apply_point",
           "count_points", "GRID_KINDS", "DISTRIBUTION_KINDS", "SAMPLING_METHODS", "MAX_POINTS"]

GRID_KINDS = ("lin", "log", "list")
DISTRIBUTION_KINDS = ("uniform", "normal")
_PREFIXED = ("lin", "log", "uniform", "normal")
_NARGS = {"lin": 3, "log": 3, "uniform": 2, "normal": 2}
_FORMS = {"lin": "lin:START:STOP:N", "log": "log:START:STOP:N", "uniform": "uniform:LO:HI",
          "normal": "normal:MEAN:SD"}


@dataclass(frozen=True)
class ParamSpec:
    """One swept parameter: its key, the spec text and, once resolved, SI numbers.

    ``kind`` is lin, log, list, uniform or normal. ``items`` are the raw texts of
    the values (START, STOP for lin/log; the list items; LO, HI or MEAN, SD),
    ``count`` is N for lin/log. After :func:`resolve_params`, ``numbers`` holds the
    SI values of ``items`` and ``values`` the grid values (None for distributions).
    """

    key: str
    spec: str
    kind: str
    items: tuple[str, ...]
    count: int | None = None
    unit: str = ""
    integer: bool = False
    numbers: tuple[float, ...] = ()
    values: tuple[float, ...] | None = None

    @property
    def text(self) -> str:
        return f"{self.key}={self.spec}"

    @property
    def is_grid(self) -> bool:
        return self.kind in GRID_KINDS

    def to_json(self) -> dict[str, Any]:
        return {"key": self.key, "spec": self.spec, "kind": self.kind, "unit": self.unit, "integer": self.integer,
                "numbers": list(self.numbers), "values": None if self.values is None else list(self.values)}


def _where(text: str) -> str:
    return f"--param {text!r}"


def parse_param(text: str) -> ParamSpec:
    """Split and check the syntax of ``KEY=SPEC`` (values are converted by :func:`resolve_params`).

    Parameters
    ----------
    text : str
        ``KEY=SPEC``: a dotted configuration key (or ``accumulators.FIELD``) and a spec
        (``lin:START:STOP:N``, ``log:START:STOP:N``, a list, ``uniform:LO:HI`` or
        ``normal:MEAN:SD``); values may carry units.

    Returns
    -------
    ParamSpec
        The unresolved spec: ``key``, ``spec``, ``kind``, the raw ``items`` and ``count``
        (N for lin/log); no unit or SI numbers yet.

    Raises
    ------
    SweepError
        For a malformed ``KEY=SPEC`` (unknown spec kind, wrong number of fields, N not a
        whole number >= 1, empty list item, unbalanced brackets).

    Examples
    --------
    >>> parse_param("accumulators.stiffness=log:1e4 N/m:1e8 N/m:5").items
    ('1e4 N/m', '1e8 N/m')
    >>> parse_param("piston.mass=[0.1, 0.2]").items
    ('0.1', '0.2')
    """
    key, eq, spec = str(text).partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not key or not spec:
        raise SweepError(f"{_where(text)}: expected KEY=SPEC, e.g. accumulators.stiffness=log:1e4:1e8:20 "
                         f"(SPEC: {', '.join(_FORMS.values())}, or a list [V1, V2, ...])")
    m = re.match(r"^([A-Za-z_]+)\s*:", spec)
    if m and not re.match(r"^[+-]?(inf|nan)", m.group(1), re.I):
        kind = m.group(1).lower()
        if kind not in _PREFIXED:
            close = difflib.get_close_matches(kind, _PREFIXED, n=1, cutoff=0.5)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SweepError(f"{_where(text)}: unknown spec {kind!r}{hint} (use {', '.join(_FORMS.values())}, "
                             f"or a list [V1, V2, ...])")
        parts = [p.strip() for p in spec[m.end():].split(":")]
        if len(parts) != _NARGS[kind] or any(p == "" for p in parts):
            raise SweepError(f"{_where(text)}: expected {_FORMS[kind]}")
        count = None
        if kind in ("lin", "log"):
            raw_n = parts.pop()
            try:
                count = int(raw_n)
            except ValueError:
                raise SweepError(f"{_where(text)}: N must be a whole number >= 1, got {raw_n!r}") from None
            if count < 1:
                raise SweepError(f"{_where(text)}: N must be >= 1, got {count}")
        return ParamSpec(key=key, spec=spec, kind=kind, items=tuple(parts), count=count)
    body = spec
    if ":" in body and not body.startswith("["):  # e.g. 1:8, a range without its kind
        raise SweepError(f"{_where(text)}: a range needs its kind and count, e.g. lin:START:STOP:N "
                         f"(lin:1:8:8 gives 1, 2, ..., 8), or list the values [V1, V2, ...]")
    if body.startswith("[") or body.endswith("]"):
        if not (body.startswith("[") and body.endswith("]")):
            raise SweepError(f"{_where(text)}: unbalanced brackets in the list")
        body = body[1:-1]
    items = tuple(i.strip().strip("'\"").strip() for i in body.split(","))
    if body.strip() == "" or any(i == "" for i in items):
        raise SweepError(f"{_where(text)}: empty value in the list")
    return ParamSpec(key=key, spec=spec, kind="list", items=items)


# --------------------------------------------------------------------------- resolution

def _sections(key: str) -> list[str]:
    """The configuration keys that ``key`` sets (``accumulators.X`` sets both accumulators)."""
    sec, _, name = key.partition(".")
    if sec == "accumulators":
        return [f"accumulator_1.{name}", f"accumulator_2.{name}"]
    return [key]


def _field_of(cfg: Config, key: str) -> dataclasses.Field:  # type: ignore[type-arg]
    """The dataclass field behind a (valid) configuration key."""
    parts = key.split(".")
    if parts[0] == "experiment":
        obj: Any = cfg.experiments[parts[1]]
    else:
        obj = getattr(cfg.actuator, parts[0])
    return next(f for f in dataclasses.fields(obj) if f.name == parts[-1])


def _with_swept_parts(source: str, cfg: Config, overrides: Sequence[str], spec: ParamSpec
                      ) -> tuple[Config, list[str]]:
    """The base configuration with the optional hardware ``spec`` sweeps added (with its defaults), as a
    ``--set`` on an absent table adds it; an accumulator written absent (``present = false``) is refused."""
    overrides = list(overrides)
    for key in _sections(spec.key):
        sec = key.split(".")[0]
        if sec == "experiment" or getattr(cfg.actuator, sec, True) is not None:
            continue
        if sec not in OPTIONAL_SECTIONS:
            raise SweepError(f"{_where(spec.text)}: {sec} is absent (a rigid chamber wall); add it first, e.g. "
                             f"--set {sec}.present=true")
        overrides.append(f"{sec}.present=true")
        cfg = read_config(source, overrides)
    return cfg, overrides


def _unsweepable(key: str) -> str | None:
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in ("name", "source"):
        return f"{key} is text, not a number"
    if parts[-1] in ("present", "type"):
        return f"{key} switches a component; sweep its numeric parameters instead (give it with --set)"
    return None


def _check_value(cfg: Config, key: str, si: float, integer: bool) -> None:
    """Raise ParameterError if the SI value ``si`` is not allowed for ``key``."""
    parts = key.split(".")
    apply_point(cfg, (key,), (si,), {key} if integer else (), parts[1:2] if parts[0] == "experiment" else ())


def apply_point(cfg: Config, keys: Sequence[str], values: Sequence[float],
                integer_keys: Iterable[str] = (), run: Iterable[str] | None = None) -> tuple[Any, dict[str, Any]]:
    """The actuator and experiments of ``cfg`` with ``keys`` set to the SI ``values``.

    Keys in ``integer_keys`` get ``int`` values. The position commands of the experiments in
    ``run`` (default: all) must lie within the stroke. Raises
    :class:`~hydroact.components.ParameterError` for a non-physical value.
    """
    act_values: dict[str, Any] = {}
    exp_values: dict[str, dict[str, Any]] = {}
    ints = set(integer_keys)
    for key, v in zip(keys, values):
        v = int(round(float(v))) if key in ints else float(v)
        parts = key.split(".")
        if parts[0] == "experiment":
            exp_values.setdefault(parts[1], {})[parts[2]] = v
        else:
            act_values[key] = v
    act = cfg.actuator.with_values(**act_values) if act_values else cfg.actuator
    exps = dict(cfg.experiments)
    for name, changes in exp_values.items():
        exps[name] = dataclasses.replace(exps[name], **changes)
    if exp_values or _MOVES_COMMAND_LIMITS.intersection(act_values):
        # as when a configuration is loaded: a point whose position command lies beyond its own
        # stroke fails (jointly swept stroke and amplitude can make a combination that no single
        # swept value shows)
        for name in exps if run is None else run:
            exps[name].check_reachable(act.start_position, act.piston.stroke)
    return act, exps


_MOVES_COMMAND_LIMITS = frozenset({"piston.stroke", "piston.initial_position", "initial.position"})


def _to_si(spec: ParamSpec, item: str, unit: str, is_int: bool) -> float:
    try:
        v = parse_value(item, unit, spec.key)
    except UnitError as exc:
        raise SweepError(f"{_where(spec.text)}: {exc}") from None
    if is_int and v != int(v):
        raise SweepError(f"{_where(spec.text)}: {spec.key} must be an integer, got {item!r}")
    return v


def resolve_params(source: str, overrides: Sequence[str], specs: Iterable[ParamSpec | str],
                   cfg: Config | None = None, max_points: int = MAX_POINTS) -> tuple[Config, list[ParamSpec]]:
    """Validate the specs against the configuration and convert their values to SI.

    Parameters
    ----------
    source : str
        A preset name or TOML file, as for :func:`hydroact.config.read_config`.
    overrides : list of str
        ``--set`` style ``KEY=VALUE`` strings applied to the base configuration.
    specs : list of ParamSpec or str
        The swept parameters (``KEY=SPEC`` strings are parsed).
    cfg : Config, optional
        The base configuration already read from ``source`` and ``overrides``, to avoid
        reading it again (default: read here). Keys and first values are still validated
        by reading ``source`` with the overrides.
    max_points : int
        Refuse grids of more points, counted from the specs before any value is converted
        (default :data:`MAX_POINTS`).

    Returns
    -------
    (Config, list of ParamSpec)
        The base configuration and the resolved specs.

    Raises
    ------
    SweepError
        For an unknown or unsweepable key, a key swept twice, a wrong unit, a non-physical
        or non-integer value, invalid bounds, too many points, or no specs at all.
    """
    parsed = [parse_param(s) if isinstance(s, str) else s for s in specs]
    check_point_count(parsed, None, max_points)
    if cfg is None:
        cfg = read_config(source, list(overrides))
    out: list[ParamSpec] = []
    seen: dict[str, str] = {}
    for spec in parsed:
        why = _unsweepable(spec.key)
        if why:
            raise SweepError(f"{_where(spec.text)}: {why}")
        for k in _sections(spec.key):
            if k in seen:
                raise SweepError(f"{_where(spec.text)}: {k} is already swept by --param {seen[k]!r}")
            seen[k] = spec.text
        # the configuration layer validates the key (did-you-mean), unit and value
        first = spec.items[0]
        try:
            read_config(source, list(overrides) + [f"{k}={first}" for k in _sections(spec.key)])
        except ConfigError as exc:
            raise SweepError(f"{_where(spec.text)}: {exc}") from None
        cfg, overrides = _with_swept_parts(source, cfg, overrides, spec)
        f = _field_of(cfg, _sections(spec.key)[0])
        unit = f.metadata.get("unit")
        if unit is None:
            raise SweepError(f"{_where(spec.text)}: {spec.key} is a choice, not a number; give it with --set")
        is_int = str(f.type) == "int"
        numbers = tuple(_to_si(spec, it, unit, is_int) for it in spec.items)
        values: tuple[float, ...] | None = None
        if spec.kind == "lin":
            assert spec.count is not None
            values = tuple(float(v) for v in np.linspace(numbers[0], numbers[1], spec.count))
        elif spec.kind == "log":
            assert spec.count is not None
            if numbers[0] <= 0 or numbers[1] <= 0:
                raise SweepError(f"{_where(spec.text)}: log spacing needs START and STOP > 0")
            values = tuple(float(v) for v in np.geomspace(numbers[0], numbers[1], spec.count))
        elif spec.kind == "list":
            values = numbers
        elif spec.kind == "uniform":
            if not numbers[1] > numbers[0]:
                raise SweepError(f"{_where(spec.text)}: uniform:LO:HI needs HI > LO")
        elif spec.kind == "normal":
            if not numbers[1] > 0:
                raise SweepError(f"{_where(spec.text)}: normal:MEAN:SD needs SD > 0")
        if is_int and values is not None:
            if any(v != round(v) for v in values):
                raise SweepError(f"{_where(spec.text)}: {spec.key} must be an integer; these values are not")
        if values is not None:
            for v in values:
                try:
                    _check_value(cfg, spec.key, v, is_int)
                except ParameterError as exc:
                    raise SweepError(f"{_where(spec.text)}: value {v:.6g}: {exc}") from None
        out.append(dataclasses.replace(spec, unit=unit, integer=is_int, numbers=numbers, values=values))
    if not out:
        raise SweepError("give at least one --param KEY=SPEC")
    return cfg, out


# --------------------------------------------------------------------------- points

def count_points(specs: Sequence[ParamSpec], samples: int | None = None) -> int:
    """Number of points the specs give, from their counts alone (no value is converted or built).

    Parameters
    ----------
    specs : sequence of ParamSpec
        Parsed (:func:`parse_param`) or resolved specs.
    samples : int, optional
        Joint draws of the distribution specs (counted only if there is one).

    Returns
    -------
    int
        The product of the grid sizes (N of lin/log, the length of a list) times
        ``samples`` if there is a distribution.
    """
    n = 1
    for s in specs:
        if s.is_grid:
            n *= len(s.values) if s.values is not None else (s.count if s.count is not None else len(s.items))
    if samples is not None and any(not s.is_grid for s in specs):
        n *= samples
    return n


def check_point_count(specs: Sequence[ParamSpec], samples: int | None, max_points: int) -> None:
    """Raise :class:`SweepError` if the specs give more than ``max_points`` points."""
    n = count_points(specs, samples)
    if n > max_points:
        sizes = " x ".join(str(count_points([s], samples)) for s in specs)
        raise SweepError(f"the sweep has {n} points ({sizes}), more than the limit of {max_points}; "
                         f"give fewer values, or raise the limit on purpose with --max-points N")


def generate_points(specs: Sequence[ParamSpec], samples: int | None = None, sampling: str = "lhs",
                    seed: int = 0, max_points: int = MAX_POINTS) -> np.ndarray:
    """All points of the sweep, one row per point, one column per spec (SI values).

    Grid specs give the full grid (first spec slowest). Distributions are sampled
    ``samples`` times: independent uniform draws (``random``) or a Latin hypercube
    (``lhs``, :class:`scipy.stats.qmc.LatinHypercube`), mapped through the inverse
    CDF of each distribution. With both, each grid point is paired with each sample.
    The result depends only on the specs, ``samples``, ``sampling`` and ``seed``.

    Parameters
    ----------
    specs : sequence of ParamSpec
        Specs resolved by :func:`resolve_params`.
    samples : int, optional
        Number of joint draws of the distribution specs, >= 1; required when there is a
        distribution and not allowed without one (default None).
    sampling : {"lhs", "random"}
        Latin hypercube or independent random draws (default ``"lhs"``).
    seed : int
        Seed of the random generator (default 0).
    max_points : int
        Refuse sweeps with more points (default :data:`MAX_POINTS`).

    Returns
    -------
    ndarray, shape (n_points, len(specs))
        SI values, columns in the order of ``specs``; ``n_points`` is the product of the
        grid sizes times ``samples`` (1 when there are no distributions).

    Raises
    ------
    SweepError
        For a missing or misplaced ``samples``, an unknown ``sampling`` or more than
        ``max_points`` points.
    """
    grid = [s for s in specs if s.is_grid]
    dist = [s for s in specs if not s.is_grid]
    if dist and samples is None:
        raise SweepError(f"{_where(dist[0].text)}: a distribution needs --samples N")
    if samples is not None and not dist:
        raise SweepError("--samples applies to distributions (uniform:LO:HI, normal:MEAN:SD); "
                         "lin, log and list specs are full grids")
    if samples is not None and samples < 1:
        raise SweepError(f"--samples must be >= 1, got {samples}")
    if sampling not in SAMPLING_METHODS:
        raise SweepError(f"--sampling must be one of {', '.join(SAMPLING_METHODS)}, got {sampling!r}")
    check_point_count(specs, samples, max_points)
    if grid:
        combos = np.array(list(itertools.product(*[s.values for s in grid])), dtype=float)
    else:
        combos = np.zeros((1, 0))
    if dist:
        assert samples is not None
        u = _unit_samples(len(dist), samples, sampling, seed)
        draws = np.empty_like(u)
        for j, s in enumerate(dist):
            a, b = s.numbers
            if s.kind == "uniform":
                draws[:, j] = a + u[:, j] * (b - a)
            else:
                from scipy.stats import norm

                draws[:, j] = norm.ppf(u[:, j], loc=a, scale=b)
    else:
        draws = np.zeros((1, 0))
    rows = np.hstack([np.repeat(combos, len(draws), axis=0), np.tile(draws, (len(combos), 1))])
    # back to the order of the specs
    order = [s for s in specs]
    cols = grid + dist
    perm = [cols.index(s) for s in order]
    return np.ascontiguousarray(rows[:, perm])


def _unit_samples(d: int, n: int, sampling: str, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if sampling == "lhs":
        from scipy.stats import qmc

        return qmc.LatinHypercube(d=d, rng=rng).random(n)
    u = rng.random((n, d))
    return np.clip(u, np.finfo(float).tiny, None)  # keep the normal's inverse CDF finite
