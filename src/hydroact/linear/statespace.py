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
corners the ordinary derivative is used. Closed valves keep their leakage area, so a
closed valve contributes a small, exact flow-pressure coefficient.

Regularisations. The model smooths four nonsmooth laws for the integrator: the sign of
the dry friction (``piston.friction_velocity``), the orifice law near zero drop
(``valves.laminar_pressure``), the cavitation floor (``fluid.cavitation_width``) and the
end-stop contacts (their stiffness). None of these widths is physics, so the small-signal
model contains none of their slopes (:func:`~hydroact.linear.kernels.small_signal_params`):
dry friction has no slope at rest (excluded: the conservative model; its effect is given
separately by :func:`hydroact.linear.friction.friction_verdict`), chambers far from the
vapour pressure are liquid, and an accumulator pressed against a stop is the rigid wall a
stiff contact tends to (its states leave the model). Where the point lies inside a band
whose limit is not meaningful (the piston on an end stop, an open orifice within a few
laminar pressures, a fluid node at the cavitation floor) the model says so in
:attr:`LinearModel.undetermined`, and the verdicts refuse (:class:`UndeterminedError`).

Hardware. The model has every state of the actuator's layout
(:func:`hydroact.model.blocks.layout_of`). A gas accumulator pressed on its seat is a rigid
wall as a spring accumulator on its stop; the points where a part's law has a corner or a
play (a relief valve at its cracking pressure or inside its hysteresis band, a valve play not
engaged, a command inside the dead band, a clipped valve flow, a gas accumulator exactly at its
precharge) are undetermined too (:mod:`hydroact.linear.hardware_notes` says why, and what the
model holds of each part).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..model import layout as L
from ..model.blocks import layout_of
from ..model.control_laws import KIND_FIXED_AREA
from ..model.hardware import node_pressures
from ..model.rhs import valve_areas
from . import kernels as K
from .hardware_notes import hardware_contents, hardware_reasons
from .kernels import CORNER_INDEPENDENT, CORNER_SPOOL, NULL_BAND_LEAKS, corner_partials
from .operating import OperatingPoint, operating_point

if TYPE_CHECKING:  # python-control (and scipy.signal behind it) only when a StateSpace is asked for
    import control

    from ..actuator import Actuator

__all__ = [
    "CLOSED_INPUTS",
    "FRICTION_CHOICES",
    "LOADS",
    "LOOPS",
    "NULL_BAND_LEAKS",
    "OUTPUT_CHANNELS",
    "PLANT_INPUTS",
    "LinearModel",
    "UndeterminedError",
    "linear_model",
    "linearize",
]

LOOPS = ("closed", "plant")
LOADS = ("free", "imposed")
CLOSED_INPUTS = {"free": ("x_command", "force_command", "external_force"),
                 "imposed": ("x_command", "force_command", "load_acceleration")}
PLANT_INPUTS = {"free": ("valve_command", "external_force"), "imposed": ("valve_command", "load_acceleration")}
OUTPUT_CHANNELS = ("x", "v", "p1", "p2", "force_load", "area_s1", "area_r1", "area_s2", "area_r2")
#: How dry friction enters the linear model: ``"exclude"`` (no slope: the nonsmooth law, the default)
#: or ``"regularised"`` (the smoothed sign's slope Fc / friction_velocity, what the model does at
#: velocities below the friction velocity; it moves with that width).
FRICTION_CHOICES = {"exclude": K.FRICTION_EXCLUDE, "regularised": K.FRICTION_REGULARISED}


class UndeterminedError(ValueError):
    """A linear verdict refused: the operating point lies in a band where it depends on a regularisation width."""


def friction_code(friction: str) -> int:
    """The kernels' code for a :data:`FRICTION_CHOICES` name (``ValueError`` for another)."""
    if friction not in FRICTION_CHOICES:
        raise ValueError(f"friction must be one of {', '.join(FRICTION_CHOICES)}, got {friction!r}")
    return FRICTION_CHOICES[friction]


@dataclass(frozen=True)
class _Raw:
    """Full-size partials (every state of the layout) at one point, from :func:`~hydroact.linear.kernels.corner_partials`."""

    jac: np.ndarray
    bu: np.ndarray
    kfb: np.ndarray
    dfl: np.ndarray
    darea: np.ndarray
    dfl_dfext: float
    dz_dxd: float
    corner: int


def _partials(op: OperatingPoint, prescribed: bool, friction: int, extra_damping: float = 0.0) -> _Raw:
    """Partials at ``op`` (averaged over the two sides of a valve corner at the null; regularisations at their
    limits; ``extra_damping`` [N s/m] added to the viscous friction)."""
    p = K.small_signal_params(op.state, op.params, friction)
    p[L.K_PRESCRIBED] = 1.0 if prescribed else 0.0
    p[L.K_DIST_V] = 0.0  # an imposed motion about the operating point: no pulse of its own
    p[L.K_BVISC] += extra_damping
    n = op.state.size
    jac = np.zeros((n, n))
    bu, kfb, dfl, darea = np.empty(n), np.empty(n), np.empty(n), np.empty(4)
    dfe, dz, code = corner_partials(op.time, op.state, p, op.table, op.segment_time, jac, bu, kfb, dfl, darea)
    for i, j in _engaged_play(op):  # an engaged play's output moves with its input: the areas follow the servovalve
        jac[:, L.U0 + i] += jac[:, j]
        jac[:, j] = 0.0
    return _Raw(jac, bu, kfb, dfl, darea, float(dfe), float(dz), int(code))


def _engaged_play(op: OperatingPoint) -> list[tuple[int, int]]:
    """``(channel, play state)`` of every valve play at ``op`` when all are engaged (the output dragged by the
    servovalve, ``dy/dt = du/dt``: the play's offset is held and the openings follow the servovalve); empty
    when there is no play or one is not engaged (then the point has no verdict)."""
    kp = int(op.params[L.K_PLAY_STATE])
    if kp < 0 or K.regularisation_bands(op.time, op.state, op.params, op.table, op.segment_time) & K.BAND_PLAY:
        return []
    nch = 1 if int(op.params[L.K_CTRL_KIND]) == KIND_FIXED_AREA else 4
    return [(i, kp + i) for i in range(nch)]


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
        What the model contains (friction, regularisations at their limits, locked
        accumulators) and how corners of the valve characteristics were treated,
        saturation, non-equilibrium.
    saturated : bool
        The valve command is saturated: the feedback loop is open in the linear model.
    friction : str
        How dry friction entered (:data:`FRICTION_CHOICES`).
    undetermined : tuple of str
        Why no linear verdict is given here (empty when it is): the point lies in a band
        where the answer depends on a regularisation width.
    """

    point: OperatingPoint
    state_index: tuple[int, ...]
    state_names: tuple[str, ...]
    notes: tuple[str, ...]
    saturated: bool
    _free: _Raw = field(repr=False)
    _imposed: _Raw = field(repr=False)
    friction: str = "exclude"
    undetermined: tuple[str, ...] = ()

    def require_verdict(self) -> None:
        """Raise :class:`UndeterminedError` when the model gives no verdict (:attr:`undetermined`)."""
        if self.undetermined:
            raise UndeterminedError("undetermined: " + "; ".join(self.undetermined))

    def with_damping(self, extra: float) -> LinearModel:
        """The same model with ``extra`` [N s/m] of viscous damping added on the piston.

        Parameters
        ----------
        extra : float
            Added viscous friction coefficient [N s/m] (e.g. the describing-function
            damper of Coulomb friction, :mod:`hydroact.linear.friction`).

        Returns
        -------
        LinearModel
        """
        code = friction_code(self.friction)
        return dataclasses.replace(self, _free=_partials(self.point, False, code, extra),
                                   _imposed=_partials(self.point, True, code, extra))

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
        n = self.point.state.size
        names = layout_of(self.point.actuator).state_names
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
            c[names.index(name)] = 1.0
            rows.append(c)
            drows.append(np.zeros(m))
        rows.append(r.dfl)
        d = np.zeros(m)
        d[-1] = dfl_last
        drows.append(d)
        ch = (0, 0, 0, 0) if int(p[L.K_CTRL_KIND]) == KIND_FIXED_AREA else (0, 1, 2, 3)
        first = int(p[L.K_PLAY_STATE])  # the play outputs set the areas, unless engaged (folded onto the valves)
        first = L.U0 if first < 0 or first not in self.state_index else first
        for i in range(4):
            c = np.zeros(n)
            c[first + ch[i]] = r.darea[i]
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


def linear_model(actuator, at: OperatingPoint | None = None, *, friction: str = "exclude") -> LinearModel:
    """Linearise ``actuator`` about an operating point (all loops and load cases at once).

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    at : OperatingPoint, optional
        Where: default the steady state at the actuator's initial set point
        (:func:`~hydroact.linear.operating_point`); or a simulation state
        (:func:`~hydroact.linear.state_at`).
    friction : {"exclude", "regularised"}
        Dry friction without a small-signal slope (default: the conservative model; its
        effect is :func:`hydroact.linear.friction.friction_verdict`), or with the slope of
        its smoothed sign (``Fc / piston.friction_velocity`` at rest: what a simulation
        of the model does at velocities below the friction velocity, not physics).

    Returns
    -------
    LinearModel

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When ``at`` is omitted and no physical steady state exists.
    ValueError
        When ``at`` belongs to another actuator, or for an unknown ``friction``.
    """
    code = friction_code(friction)
    op = operating_point(actuator) if at is None else at
    if op.actuator != actuator:
        raise ValueError("the operating point belongs to another actuator")
    free = _partials(op, False, code)
    imposed = _partials(op, True, code)
    out = op.outputs()
    saturated = abs(out["valve_command"]) >= 1.0
    bands = int(K.regularisation_bands(op.time, op.state, op.params, op.table, op.segment_time))
    locked = [i for i in (1, 2, 0) if K.accumulator_locked(op.state, op.params, i)]
    notes = list(_contents(op, friction, bands, locked))
    notes += hardware_contents(actuator, op.state, op.params, bands)
    if free.corner in _CORNER_NOTES:
        notes.append(_CORNER_NOTES[free.corner])
    if saturated:
        notes.append("valve command saturated: the feedback loop is open in the linear model")
    notes += _end_stop_notes(actuator, float(op.state[L.X]))
    if op.source != "steady state":
        res = op.equilibrium_residual
        if res > 1e-6:
            notes.append(f"not an equilibrium (largest scaled rate {res:.3g} per ms): "
                         "the model describes deviations along the trajectory")
    keep = np.ones(op.state.size, dtype=bool)
    K.dropped_states(op.state, op.params, keep)
    for _, j in _engaged_play(op):
        keep[j] = False
    idx = tuple(sorted(int(i) for i in op.implicit if keep[int(i)]))
    names = layout_of(actuator).state_names
    why = undetermined_reasons(op.state, op.params, bands, op.table, op.time, op.segment_time)
    return LinearModel(point=op, state_index=idx, state_names=tuple(names[i] for i in idx),
                       notes=tuple(notes), saturated=saturated, _free=free, _imposed=imposed, friction=friction,
                       undetermined=tuple(why))


def undetermined_reasons(y: np.ndarray, p: np.ndarray, bands: int, table: np.ndarray, t: float = -1.0,
                         t_seg: float = -1.0) -> list[str]:
    """Why a point in the regularisation ``bands`` (:func:`~hydroact.linear.kernels.regularisation_bands`) has no
    linear verdict, one sentence per band; empty when it has one.

    Parameters
    ----------
    y : ndarray
        Full state (SI).
    p : ndarray
        Packed parameters.
    bands : int
        Band flags.
    table : ndarray
        Command table (the commands at the point).
    t, t_seg : float
        Time of the point and its segment mid-time [s] (``-1``: at rest).

    Returns
    -------
    list of str
    """
    out = []
    if bands & K.BAND_PISTON_STOP:
        half = 0.5 * p[L.K_STROKE]
        where = f"the piston rests on its end stop (x = {y[L.X] * 1e3:.4g} mm of +-{half * 1e3:.4g} mm)"
        if abs(y[L.X]) > half:
            out.append(f"{where}, pressed into it: the answer would follow piston.end_stop_stiffness")
        else:
            out.append(f"{where}: small motions alternate between free travel and the stop's contact, which no "
                       "linear model describes")
    if bands & K.BAND_LAMINAR:
        drops = K.valve_drops(y, p)
        areas = valve_areas(y, p)
        names = ("supply->1", "1->return", "supply->2", "2->return")
        for name, a, d in zip(names, areas, drops):
            if a > NULL_BAND_LEAKS * p[L.K_ALEAK] and abs(d) < K.LAMINAR_BAND * p[L.K_PLAM]:
                out.append(f"the open {name} orifice works at a {abs(d) / 1e3:.3g} kPa drop, within "
                           f"{K.LAMINAR_BAND:g} laminar pressures: the answer would follow valves.laminar_pressure")
        nodes = node_pressures(y, p)
        for slot, node in K.RELIEF_SLOTS:
            k = int(p[slot])
            if k >= 0 and y[int(p[k + L.R_STATE])] > 0.0:
                d = y[K.relief_node(p, node)] - nodes[K.relief_drain(p, node)]
                if abs(d) < K.LAMINAR_BAND * p[L.K_PLAM]:
                    out.append(f"an open relief valve works at a {abs(d) / 1e3:.3g} kPa drop, within "
                               f"{K.LAMINAR_BAND:g} laminar pressures: the answer would follow valves.laminar_pressure")
    if bands & K.BAND_CAVITATION:
        pmin = K.lowest_pressure(y, p)
        out.append(f"a fluid node is at the cavitation floor ({pmin / 1e3:.4g} kPa, within {K.CAVITATION_BAND:g} "
                   "widths of the vapour pressure): the answer would follow fluid.cavitation_width")
    return out + hardware_reasons(t, y, p, table, t_seg, bands)


def _contents(op: OperatingPoint, friction: str, bands: int, locked: list[int]) -> list[str]:
    """What the linear model contains, in words (friction, regularisations, locked accumulators)."""
    p, v = op.params, float(op.state[L.V])
    b = p[L.K_BVISC]
    dry = p[L.K_FC] > 0.0 or p[L.K_FS] > 0.0
    out = []
    if friction == "regularised" and dry:
        out.append(f"dry friction with its smoothed sign's slope (up to Fc/v_s = {p[L.K_FC] / p[L.K_VFRIC]:.4g} N s/m "
                   "at rest): follows piston.friction_velocity, not a physical damper; viscous friction "
                   f"b = {b:.4g} N s/m included")
    elif not dry:
        out.append(f"no dry friction in the configuration; viscous friction b = {b:.4g} N s/m included")
    elif abs(v) < K.FRICTION_BAND * p[L.K_VFRIC]:
        out.append(f"Coulomb/Stribeck friction excluded (no small-signal slope at rest); viscous friction "
                   f"b = {b:.4g} N s/m included")
    else:
        stribeck = " and the Stribeck slope at v" if p[L.K_FS] > p[L.K_FC] else ""
        out.append(f"dry friction sliding (v = {v:.4g} m/s): its exact sign, no smoothing slope; viscous friction "
                   f"b = {b:.4g} N s/m{stribeck} included")
    if not bands & K.BAND_LAMINAR:
        out.append(f"every open orifice beyond {K.LAMINAR_BAND:g} laminar pressures (turbulent law within 1 %)")
    if not bands & K.BAND_CAVITATION:
        out.append(f"every fluid node liquid (more than {K.CAVITATION_BAND:g} cavitation widths above the vapour "
                   "pressure)")
    for i in locked:
        name = f"accumulator {i}" if i else "the supply accumulator"
        out.append(f"{name} pressed against its travel limit (a gas accumulator: on its seat, below the precharge): "
                   "a rigid wall (the limit of a stiff contact), its states left out")
    return out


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
              load: str = "free", *, friction: str = "exclude") -> control.StateSpace:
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
    friction : {"exclude", "regularised"}
        How dry friction enters (see :func:`linear_model`).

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
    return linear_model(actuator, at, friction=friction).system(loop, load)
