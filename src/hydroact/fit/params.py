"""Free parameters of a fit: dotted configuration keys with bounds, a start and a scaling."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..actuator import OPTIONAL_SECTIONS, SECTIONS, Actuator
from ..components import Accumulator, ParameterError
from ..errors import UserError
from ..units import UnitError, parse_value

__all__ = ["FitError", "FreeParameter", "applies", "parameter_unit", "parse_free", "set_values"]


class FitError(UserError):
    """A fit cannot be set up or run; the message is one line naming the key or data set."""


@dataclass(frozen=True)
class FreeParameter:
    """One parameter to estimate.

    Parameters
    ----------
    key : str
        Dotted configuration key, e.g. ``"fluid.bulk_modulus"``; ``"accumulators.FIELD"``
        sets the field of both accumulators; ``"lag.CHANNEL"`` is the time constant of
        a first-order sensor on that measured channel (e.g. ``"lag.x"``).
    lower, upper : float
        Bounds in SI units.
    start : float
        Starting value in SI units, within the bounds.
    log : bool
        Search in the logarithm of the value (for positive parameters spanning decades).
    shared : bool
        One value for all data sets (True) or one value per data set (False).
    """

    key: str
    lower: float
    upper: float
    start: float
    log: bool = False
    shared: bool = True

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "start"):
            if not math.isfinite(getattr(self, name)):
                raise FitError(f"--free {self.key}: {name} must be finite")
        if not self.lower < self.upper:
            raise FitError(f"--free {self.key}: lower bound {self.lower:g} must be below the upper {self.upper:g}")
        if not self.lower <= self.start <= self.upper:
            raise FitError(f"--free {self.key}: start {self.start:g} lies outside [{self.lower:g}, {self.upper:g}]")
        if self.log and self.lower <= 0.0:
            raise FitError(f"--free {self.key}: log scaling needs a positive lower bound")

    @property
    def scale(self) -> float:
        """Unit of the internal linear variable: the start's magnitude, else the range."""
        return abs(self.start) if self.start != 0.0 else self.upper - self.lower

    def to_internal(self, value: float) -> float:
        """Internal (optimiser) coordinate of ``value``.

        Parameters
        ----------
        value : float
            Parameter value in SI units.
        """
        if self.log:
            return math.log(value / self.start)
        return (value - self.start) / self.scale

    def from_internal(self, z: float) -> float:
        """Parameter value of the internal coordinate ``z``.

        Parameters
        ----------
        z : float
            Internal coordinate.
        """
        if self.log:
            return self.start * math.exp(z)
        return self.start + z * self.scale

    def with_start(self, start: float) -> FreeParameter:
        """A copy starting from ``start`` (clipped to the bounds).

        Parameters
        ----------
        start : float
            New starting value [SI].
        """
        return dataclasses.replace(self, start=min(max(start, self.lower), self.upper))


def _component_class(actuator: Actuator, section: str, key: str) -> type:
    if section == "accumulators":  # both accumulators: their class (a spring one's when they differ or are absent)
        kinds = {type(a) for a in (actuator.accumulator_1, actuator.accumulator_2) if a is not None}
        return kinds.pop() if len(kinds) == 1 else Accumulator
    if section not in SECTIONS:
        raise FitError(f"--free {key}: unknown section {section!r} (known: {', '.join(SECTIONS)}, accumulators)")
    comp = getattr(actuator, section)
    if comp is None:  # absent: a rigid wall (spring accumulator keys) or optional hardware not fitted
        return OPTIONAL_SECTIONS.get(section, Accumulator)
    return type(comp)


def parameter_unit(actuator: Actuator, key: str) -> str:
    """SI unit of the configuration parameter ``key``.

    Parameters
    ----------
    actuator : Actuator
        Decides the controller class (its parameters differ by type).
    key : str
        Dotted key ``SECTION.FIELD`` (or ``lag.CHANNEL``).

    Returns
    -------
    str
        Unit in pint syntax, ``""`` for dimensionless.
    """
    section, _, name = key.partition(".")
    if section == "lag":
        from .data import CHANNELS, COMMANDS

        if name not in CHANNELS or name in COMMANDS or name == "t":
            raise FitError(f"--free {key}: a sensor lag needs a measured channel, e.g. lag.x")
        return "s"
    cls = _component_class(actuator, section, key)
    for f in dataclasses.fields(cls):
        if f.init and f.name == name:
            unit = f.metadata.get("unit")
            if unit is None or str(f.type) in ("int", "bool"):
                raise FitError(f"--free {key}: not a continuous parameter (a choice or an integer)")
            return str(unit)
    known = ", ".join(f.name for f in dataclasses.fields(cls) if f.init)
    raise FitError(f"--free {key}: unknown parameter {name!r} of {section} (known: {known})")


def parse_free(spec: str, actuator: Actuator) -> FreeParameter:
    """Parse ``"KEY=LOWER:START:UPPER[:log][:per-set]"`` with units, e.g.
    ``"fluid.bulk_modulus=0.5 GPa:1 GPa:2 GPa:log"``.

    Parameters
    ----------
    spec : str
        The specification; values without a unit are SI.
    actuator : Actuator
        Used to check the key and find its unit.

    Returns
    -------
    FreeParameter
    """
    key, eq, rest = spec.partition("=")
    key = key.strip()
    if not eq or not key or "." not in key:
        raise FitError(f"--free {spec!r}: expected KEY=LOWER:START:UPPER, e.g. fluid.bulk_modulus=0.5 GPa:1 GPa:2 GPa")
    parts = [p.strip() for p in rest.split(":")]
    flags = []
    while parts and parts[-1] in ("log", "per-set", "shared"):
        flags.append(parts.pop())
    if len(parts) != 3:
        raise FitError(f"--free {key}: expected LOWER:START:UPPER (three values), got {rest!r}")
    unit = parameter_unit(actuator, key)
    try:
        lo, start, hi = (parse_value(p, unit, key) for p in parts)
    except UnitError as exc:
        raise FitError(f"--free {exc}") from None
    return FreeParameter(key, lo, hi, start, log="log" in flags, shared="per-set" not in flags)


def applies(key: str, actuator: Actuator) -> bool:
    """Whether ``key`` exists on ``actuator`` (False for a field of an absent accumulator or optional part).

    Parameters
    ----------
    key : str
        Dotted key.
    actuator : Actuator
        The configuration.
    """
    section = key.partition(".")[0]
    if section == "accumulators":
        return actuator.accumulator_1 is not None or actuator.accumulator_2 is not None
    if section.startswith("accumulator_") or section in OPTIONAL_SECTIONS:
        return getattr(actuator, section, None) is not None
    return True


def set_values(actuator: Actuator, values: dict[str, float]) -> Actuator:
    """``actuator`` with the given dotted keys set; keys of an absent accumulator or optional part are skipped.

    Parameters
    ----------
    actuator : Actuator
        The base actuator.
    values : dict of str to float
        Dotted key to SI value.

    Returns
    -------
    Actuator
    """
    dotted: dict[str, float] = {}
    for key, v in values.items():
        section, _, name = key.partition(".")
        if section == "accumulators":
            for sec in ("accumulator_1", "accumulator_2"):
                if getattr(actuator, sec) is not None:
                    dotted[f"{sec}.{name}"] = v
        elif not applies(key, actuator):  # an absent accumulator or optional part
            continue
        else:
            dotted[key] = v
    try:
        return actuator.with_values(**dotted)
    except ParameterError as exc:
        raise FitError(f"{exc}") from None
