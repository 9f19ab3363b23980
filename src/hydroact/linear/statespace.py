"""Linear state-space models of the actuator about an operating point.

The matrices come from the model's exact analytic Jacobian
(:func:`hydroact.model.jacobian.linear_partials`), never from finite differences of
the whole model. Input channels and their partial derivatives (analytic, each a
line of the chain rule through the feedback law)::

    x_command      du/dx_d = kp,   dz/dt gains 1 (integrator)
    force_command  du/dF_d = kf
    external_force dv/dt gains 1/M,  du/dF_ext = kf m_p / M (the sensed load force)
    valve_command  the plant's input u (the feedback law removed)
    load_acceleration  imposed load motion: v is the integral of the input, and the
                   load force carries -m_p times it (so F_load/v = s F_load/a exactly)

Kinks. The valve openings are piecewise linear in the valve states: a spool edge
opens at its lap point, and the independent-area law opens one pair of valves for
``u > 0`` and the other for ``u < 0``. At such a corner the derivative does not
exist. When the operating point sits at a corner (the metering opening within
:data:`NULL_BAND_LEAKS` leakage areas of closed: the valve null), the model takes the
mean of the two one-sided Jacobians, which is the small-amplitude describing-function
gain of the corner (a sine through the corner sees the mean slope). Independent valves
at the null are taken as open-able on both sides: their channel state is a lag of a
non-negative command, so it never enters the clipped region below closed. Away from
corners the ordinary derivative is used. The orifice law is regularised near zero
drop (laminar below ``valves.laminar_pressure``): its slope there is finite, a model
property rather than a linearisation artefact; closed valves keep their leakage area,
so a closed valve contributes a small, exact flow-pressure coefficient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..model import layout as L
from ..model.control_laws import KIND_FIXED_AREA
from .kernels import CORNER_INDEPENDENT, CORNER_SPOOL, NULL_BAND_LEAKS, corner_partials
from .operating import OperatingPoint, operating_point

if TYPE_CHECKING:  # python-control (and scipy.signal behind it) only when a StateSpace is asked for
    import control

    from ..actuator import Actuator

__all__ = [
    "CLOSED_INPUTS",
    "LOADS",
    "LOOPS",
    "NULL_BAND_LEAKS",
    "OUTPUT_CHANNELS",
    "PLANT_INPUTS",
    "LinearModel",
    "linear_model",
    "linearize",
]

LOOPS = ("closed", "plant")
LOADS = ("free", "imposed")
CLOSED_INPUTS = {"free": ("x_command", "force_command", "external_force"),
                 "imposed": ("x_command", "force_command", "load_acceleration")}
PLANT_INPUTS = {"free": ("valve_command", "external_force"), "imposed": ("valve_command", "load_acceleration")}
OUTPUT_CHANNELS = ("x", "v", "p1", "p2", "force_load", "area_s1", "area_r1", "area_s2", "area_r2")


@dataclass(frozen=True)
class _Raw:
    """Full-size (25-state) partials at one point, from :func:`~hydroact.linear.kernels.corner_partials`."""

    jac: np.ndarray
    bu: np.ndarray
    kfb: np.ndarray
    dfl: np.ndarray
    darea: np.ndarray
    dfl_dfext: float
    dz_dxd: float
    corner: int


def _partials(op: OperatingPoint, prescribed: bool) -> _Raw:
    """Partials at ``op`` (averaged over the two sides of a valve corner at the null)."""
    p = op.params.copy()
    p[L.K_PRESCRIBED] = 1.0 if prescribed else 0.0
    p[L.K_DIST_V] = 0.0  # an imposed motion about the operating point: no pulse of its own
    n = L.N_STATES
    jac = np.zeros((n, n))
    bu, kfb, dfl, darea = np.empty(n), np.empty(n), np.empty(n), np.empty(4)
    dfe, dz, code = corner_partials(op.time, op.state, p, op.table, op.segment_time, jac, bu, kfb, dfl, darea)
    return _Raw(jac, bu, kfb, dfl, darea, float(dfe), float(dz), int(code))


_CORNER_NOTES = {
    CORNER_SPOOL: "spool at a lap point: mean of the one-sided slopes of the edge(s) opening there",
    CORNER_INDEPENDENT: "valve command at the null of the independent-area law: mean of the two metering pairs",
}


@dataclass(frozen=True)
class LinearModel:
    """Everything linear about one operating point: state-space systems and their ingredients.

    Build it with :func:`linear_model`; :meth:`system` gives python-control systems.

    Attributes
    ----------
    point : OperatingPoint
        Where the model was taken.
    state_index : tuple of int
        Indices (into the full state) of the model's states: the dynamic states the
        configuration uses.
    state_names : tuple of str
        Their names.
    notes : tuple of str
        How corners of the valve characteristics were treated, saturation, non-equilibrium.
    saturated : bool
        The valve command is saturated: the feedback loop is open in the linear model.
    """

    point: OperatingPoint
    state_index: tuple[int, ...]
    state_names: tuple[str, ...]
    notes: tuple[str, ...]
    saturated: bool
    _free: _Raw = field(repr=False)
    _imposed: _Raw = field(repr=False)

    @property
    def n_states(self) -> int:
        """Number of states of the model."""
        return len(self.state_index)

    def matrices(self, loop: str = "closed", load: str = "free"
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
        """``(A, B, C, D, input names, output names)`` of the linear model.

        Parameters
        ----------
        loop : {"closed", "plant"}
            With the controller, or the plant driven by the valve command.
        load : {"free", "imposed"}
            Free load motion, or the load's motion imposed (input ``load_acceleration``).

        Returns
        -------
        tuple
            Matrices in SI units (states as :attr:`state_names`) and the channel names.
        """
        if loop not in LOOPS:
            raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
        if load not in LOADS:
            raise ValueError(f"load must be one of {', '.join(LOADS)}, got {load!r}")
        r = self._free if load == "free" else self._imposed
        p = self.point.params
        idx = np.array(self.state_index)
        n = L.N_STATES
        mp, mtot = p[L.K_MP], p[L.K_MP] + p[L.K_ML]
        kp = 0.0 if self.saturated else p[L.K_CTRL]
        kf = 0.0 if self.saturated else p[L.K_CTRL + 3]
        e_v = np.zeros(n)
        e_v[L.V] = 1.0
        e_z = np.zeros(n)
        e_z[L.Z] = 1.0
        if load == "free":
            last_b = e_v / mtot
            du_last = -kf * r.dfl_dfext
            dfl_last = r.dfl_dfext
        else:
            last_b = e_v
            du_last = kf * mp  # the sensed load force carries -m_p a
            dfl_last = -mp
        if loop == "closed":
            a = r.jac
            cols = [r.bu * kp + e_z * r.dz_dxd, r.bu * kf, last_b + r.bu * du_last]
            inputs = CLOSED_INPUTS[load]
            du = (kp, kf, du_last)
        else:
            a = r.jac - np.outer(r.bu, r.kfb)
            cols = [r.bu, last_b]
            inputs = PLANT_INPUTS[load]
            du = (1.0, 0.0)
        b = np.column_stack(cols)
        rows, drows = [], []
        m = len(inputs)
        for name in ("x", "v", "p1", "p2"):
            c = np.zeros(n)
            c[L.STATE_NAMES.index(name)] = 1.0
            rows.append(c)
            drows.append(np.zeros(m))
        rows.append(r.dfl)
        d = np.zeros(m)
        d[-1] = dfl_last
        drows.append(d)
        ch = (0, 0, 0, 0) if int(p[L.K_CTRL_KIND]) == KIND_FIXED_AREA else (0, 1, 2, 3)
        for i in range(4):
            c = np.zeros(n)
            c[L.U0 + ch[i]] = r.darea[i]
            rows.append(c)
            drows.append(np.zeros(m))
        outputs = OUTPUT_CHANNELS
        if loop == "closed":
            rows.append(r.kfb)
            drows.append(np.array(du))
            outputs = outputs + ("valve_command",)
        c_full = np.array(rows)
        return (a[np.ix_(idx, idx)].copy(), b[idx].copy(), c_full[:, idx].copy(), np.array(drows),
                tuple(inputs), tuple(outputs))

    def system(self, loop: str = "closed", load: str = "free") -> control.StateSpace:
        """The linear model as a python-control ``StateSpace`` with named signals.

        Parameters
        ----------
        loop : {"closed", "plant"}
            With the controller (inputs ``x_command``, ``force_command``,
            ``external_force``; output ``valve_command`` added), or the plant driven by
            ``valve_command`` (and ``external_force``).
        load : {"free", "imposed"}
            Free load, or imposed load motion: input ``load_acceleration`` replaces
            ``external_force``.

        Returns
        -------
        control.StateSpace
            Deviations from the operating point, SI units; outputs ``x``, ``v``, ``p1``,
            ``p2``, ``force_load``, ``area_s1`` ... ``area_r2`` [, ``valve_command``].
        """
        import control

        a, b, c, d, ins, outs = self.matrices(loop, load)
        return control.ss(a, b, c, d, states=list(self.state_names), inputs=list(ins), outputs=list(outs),
                          name=f"{self.point.actuator.name} ({loop}, {load} load)")


def linear_model(actuator, at: OperatingPoint | None = None) -> LinearModel:
    """Linearise ``actuator`` about an operating point (all loops and load cases at once).

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    at : OperatingPoint, optional
        Where: default the steady state at the actuator's initial set point
        (:func:`~hydroact.linear.operating_point`); or a simulation state
        (:func:`~hydroact.linear.state_at`).

    Returns
    -------
    LinearModel

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When ``at`` is omitted and no physical steady state exists.
    ValueError
        When ``at`` belongs to another actuator.
    """
    op = operating_point(actuator) if at is None else at
    if op.actuator != actuator:
        raise ValueError("the operating point belongs to another actuator")
    free = _partials(op, prescribed=False)
    imposed = _partials(op, prescribed=True)
    out = op.outputs()
    saturated = abs(out["valve_command"]) >= 1.0
    notes = [_CORNER_NOTES[free.corner]] if free.corner in _CORNER_NOTES else []
    if saturated:
        notes.append("valve command saturated: the feedback loop is open in the linear model")
    notes += _end_stop_notes(actuator, float(op.state[L.X]))
    if op.source != "steady state":
        res = op.equilibrium_residual
        if res > 1e-6:
            notes.append(f"not an equilibrium (largest scaled rate {res:.3g} per ms): "
                         "the model describes deviations along the trajectory")
    idx = tuple(sorted(int(i) for i in op.implicit))
    return LinearModel(point=op, state_index=idx, state_names=tuple(L.STATE_NAMES[i] for i in idx),
                       notes=tuple(notes), saturated=saturated, _free=free, _imposed=imposed)


def _end_stop_notes(actuator: Actuator, x: float) -> list[str]:
    """What a linear model about a piston at a stroke end describes (the stop acts one way only)."""
    half = 0.5 * actuator.piston.stroke
    if abs(x) < half:
        return []
    where = f"the piston is on its end stop (x = {x * 1e3:.3f} mm, the end at {math.copysign(half, x) * 1e3:g} mm)"
    if abs(x) == half:
        return [f"{where}: the model is that of the piston free to leave it; motion into the stop meets the "
                "stop's contact stiffness instead"]
    return [f"{where}, pressed {(abs(x) - half) * 1e6:.3g} um into it: the model holds the stop's contact "
            f"stiffness ({actuator.piston.end_stop_stiffness:.3g} N/m) and holds only while the piston stays "
            "pressed on it"]


def linearize(actuator, at: OperatingPoint | None = None, loop: str = "closed",
              load: str = "free") -> control.StateSpace:
    """The actuator's linear model about an operating point, as a python-control ``StateSpace``.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    at : OperatingPoint, optional
        Default: the steady state at the initial set point (external force and supply
        pressures as in the actuator). A simulation state: ``state_at(result, t)``.
    loop : {"closed", "plant"}
        Controller included (inputs ``x_command``, ``force_command``,
        ``external_force``) or excluded (input ``valve_command``).
    load : {"free", "imposed"}
        Free load, or the load's motion imposed (input ``load_acceleration``; the
        output impedance is ``force_load / v = s force_load / a``).

    Returns
    -------
    control.StateSpace
        Named states (``x``, ``v``, ``p1``, ``p2``, accumulators, valve channels,
        integrator), inputs and outputs; deviations from the operating point, SI units.

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When no physical steady state exists.

    Examples
    --------
    >>> import hydroact as h
    >>> sys = h.linearize(h.Actuator())
    >>> sys.input_labels
    ['x_command', 'force_command', 'external_force']
    """
    return linear_model(actuator, at).system(loop, load)
