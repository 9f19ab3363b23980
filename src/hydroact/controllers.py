"""Controllers: what drives the valve openings from position, force and pressures.

A controller is a frozen dataclass with a ``kind`` code and a ``pack()`` method
that lays its parameters out as floats for the compiled model; its law lives in
:mod:`hydroact.model.control_laws`, dispatched on ``kind``. A new controller is a
new class here plus a branch there; the integrator never changes.

Both controllers of the paper share one feedback law that produces a signed,
normalised valve command ``u`` in [-1, 1] (full opening towards +x at +1)::

    e = x_d(t) - x
    u = kp e + ki z - kd v + force_gain (F_d(t) - F_L) - pressure_gain p_L,
    dz/dt = e   (held while u is saturated in the direction of e: anti-windup)

with ``p_L = p1 - (A2/A1) p2`` the load pressure. They differ in how ``u`` sets
the four valve areas.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, fields

import numpy as np

from .components import ParameterError, _Checked

__all__ = [
    "Controller",
    "FixedAreaController",
    "IndependentAreaController",
    "IndependentLaw",
    "CONTROLLER_KINDS",
    "N_CONTROLLER_PARAMS",
]

N_CONTROLLER_PARAMS = 16


def _g(default: float, unit: str, doc: str) -> float:
    return field(default=default, metadata={"unit": unit, "doc": doc})  # type: ignore[no-any-return]


class IndependentLaw(str, enum.Enum):
    """Readings of the paper's independent-area law (see :class:`IndependentAreaController`)."""

    PRESSURE_COMPENSATED = "pressure_compensated"
    FLOW_MATCHED = "flow_matched"
    PROPORTIONAL = "proportional"


_LAW_CODE = {IndependentLaw.PRESSURE_COMPENSATED: 0, IndependentLaw.FLOW_MATCHED: 1, IndependentLaw.PROPORTIONAL: 2}


@dataclass(frozen=True)
class Controller(_Checked):
    """Position / force / pressure feedback shared by every controller.

    Gains are per unit of normalised valve command (1 = fully open).
    Defaults: kp = 200 1/m (full opening at 5 mm error), no integral, small
    velocity feedback; chosen for a well-damped step on the default actuator.
    """

    kp: float = _g(200.0, "1/m", "proportional gain on position error")
    ki: float = _g(0.0, "1/(m*s)", "integral gain on position error")
    kd: float = _g(0.0, "s/m", "derivative gain, applied to the measured velocity")
    force_gain: float = _g(0.0, "1/N", "gain on force error F_d - F_L")
    pressure_gain: float = _g(0.0, "1/Pa", "negative feedback of load pressure p1 - (A2/A1) p2")
    integral_limit: float = _g(1.0, "m*s", "bound on the integrator state")

    kind: int = field(default=-1, init=False, repr=False, compare=False)
    _section = "controller"

    def __post_init__(self) -> None:
        self._finite("kp", "ki", "kd", "force_gain", "pressure_gain", "integral_limit")
        self._nonnegative("kp", "ki", "kd", "force_gain", "pressure_gain")
        self._positive("integral_limit")

    def _gains(self) -> list[float]:
        return [self.kp, self.ki, self.kd, self.force_gain, self.pressure_gain, self.integral_limit]

    def pack(self) -> np.ndarray:
        """Parameters as the float vector read by the compiled law (length 16)."""
        out = np.zeros(N_CONTROLLER_PARAMS)
        vals = self._gains() + self._extra()
        out[: len(vals)] = vals
        return out

    def _extra(self) -> list[float]:
        return []

    @property
    def uses_spool(self) -> bool:
        """True when one spool position sets all four areas."""
        return False


@dataclass(frozen=True)
class FixedAreaController(Controller):
    """Fixed area relationships: ``u`` moves a 4-way spool, ``x_spool = u * max_stroke``.

    The four areas follow from the spool geometry (:class:`~hydroact.components.Spool`).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "kind", 0)

    @property
    def uses_spool(self) -> bool:
        return True


@dataclass(frozen=True)
class IndependentAreaController(Controller):
    """Independent area control (independent metering) with four valves.

    For ``u > 0`` the supply-1 and return-2 valves meter, supply-2 and return-1
    stay closed (mirror image for ``u < 0``). Let ``a_i^max`` be each valve's
    maximum area, ``dp_s`` the drop across the metering supply valve and ``dp_r``
    across the metering return valve, ``r = A_out / A_in`` the piston area ratio,
    and ``dp_0 = nominal_drop_fraction * (Ps - Pr)`` the drop each edge of a
    matched spool sees in unloaded motion. Three readings of the paper's law:

    ``pressure_compensated`` (default): the gains are modulated so each opened
    valve passes the flow the command asks for whatever its own drop::

        a_s = |u| a_s^max g(dp_0 / dp_s),   a_r = |u| a_s^max r g(dp_0 / dp_r)

    ``flow_matched``: the supply valve is proportional, the return valve's gain is
    modulated by the ratio of the two drops so that flow out matches flow in::

        a_s = |u| a_s^max,                  a_r = a_s r g(dp_s / dp_r)

    ``proportional``: no modulation, ``a_s = |u| a_s^max``, ``a_r = |u| a_r^max``
    (a critically lapped spool built from four valves; the baseline).

    ``g(q) = min(sqrt(q), ratio_limit)`` bounds the modulation, and every area is
    limited to its valve's maximum, so no law can exceed the hardware.
    """

    law: IndependentLaw = field(default=IndependentLaw.PRESSURE_COMPENSATED,
                                metadata={"unit": None, "doc": "law variant"})
    ratio_limit: float = _g(4.0, "", "upper bound of the gain modulation factor")
    nominal_drop_fraction: float = _g(0.5, "", "fraction of (Ps - Pr) taken as the nominal valve drop")

    def __post_init__(self) -> None:
        super().__post_init__()
        try:
            law = IndependentLaw(self.law)
        except ValueError:
            options = ", ".join(v.value for v in IndependentLaw)
            raise ParameterError(self._key("law"), f"unknown law {self.law!r}; choose one of {options}") from None
        object.__setattr__(self, "law", law)
        self._finite("ratio_limit", "nominal_drop_fraction")
        if not self.ratio_limit >= 1.0:
            raise ParameterError(self._key("ratio_limit"), "must be >= 1")
        if not 0.0 < self.nominal_drop_fraction < 1.0:
            raise ParameterError(self._key("nominal_drop_fraction"), "must lie in (0, 1)")
        object.__setattr__(self, "kind", 1)

    def _extra(self) -> list[float]:
        return [float(_LAW_CODE[self.law]), self.ratio_limit, self.nominal_drop_fraction]


CONTROLLER_KINDS: dict[str, type[Controller]] = {
    "fixed_area": FixedAreaController,
    "independent_area": IndependentAreaController,
}


def controller_fields(cls: type[Controller]) -> list[str]:
    """Names of the user-settable fields of a controller class."""
    return [f.name for f in fields(cls) if f.init]
