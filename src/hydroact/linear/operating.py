"""Operating points: the state (and parameters) a linear model is taken about.

Two kinds: the steady state of an actuator holding its initial set point
(:func:`operating_point`, through the model's steady-state solver), and the state of a
simulation at a time ``t`` (:func:`state_at`), which need not be an equilibrium.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..actuator import Actuator
from ..experiments import Experiment
from ..model import assembly, blocks, equilibrium
from ..model import layout as L
from ..model.rhs import evaluate
from ..result import Result

__all__ = ["OperatingPoint", "operating_point", "point_at", "state_at", "steady_inputs"]


@dataclass(frozen=True)
class OperatingPoint:
    """A state of an actuator and everything needed to evaluate the model there.

    Attributes
    ----------
    actuator : Actuator
        The actuator.
    state : ndarray
        Full state vector (:attr:`state_names`: the 25 core states, then the hardware's).
    params : ndarray
        Packed parameters, free load motion (:func:`hydroact.model.assembly.pack`).
    table : ndarray
        Command table (rows time, position command, force command).
    time, segment_time : float
        Time at which commands are read [s], and the segment mid-time that holds
        piecewise-constant commands (as in the integrator).
    implicit : ndarray of int
        Indices of the dynamic states this configuration uses.
    scale : ndarray
        Typical magnitude of each state.
    source : str
        ``"steady state"`` or ``"simulation at t = ..."``.
    """

    actuator: Actuator
    state: np.ndarray
    params: np.ndarray
    table: np.ndarray
    time: float
    segment_time: float
    implicit: np.ndarray
    scale: np.ndarray
    source: str

    def derivative(self) -> np.ndarray:
        """The state derivative at this point (zero at an equilibrium) [state units / s]."""
        dy = np.empty(self.state.size)
        out = np.empty(L.N_OUTPUTS_MAX)
        evaluate(self.time, self.state, self.params, self.table, self.segment_time, dy, out, False)
        return dy

    def outputs(self) -> dict[str, float]:
        """The model's named outputs at this point (SI units; the hardware's after the core's)."""
        dy = np.empty(self.state.size)
        out = np.empty(L.N_OUTPUTS_MAX)
        evaluate(self.time, self.state, self.params, self.table, self.segment_time, dy, out, True)
        names = blocks.layout_of(self.actuator).output_names
        return dict(zip(names, out[:len(names)].tolist()))

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the full state (the core's, then the hardware's: :func:`hydroact.model.blocks.layout_of`)."""
        return blocks.layout_of(self.actuator).state_names

    @property
    def equilibrium_residual(self) -> float:
        """Largest state rate over the used states, each relative to its state's scale per ms."""
        dy = self.derivative()
        idx = self.implicit
        return float(np.max(np.abs(dy[idx]) / (self.scale[idx] / 1e-3)))


def steady_state_vector(actuator: Actuator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The steady state holding the initial set point: ``(state, params, table)``.

    The one place this package reaches the model's steady-state solver.

    Parameters
    ----------
    actuator : Actuator
        The actuator, at its initial position, external force and supply pressures.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        State vector, packed parameters and command table.

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When no physical steady state exists (e.g. the load cannot be held).
    """
    asm = assembly.assemble(actuator, Experiment(duration=1.0, sample_time=1.0))
    return asm.y0, asm.params, asm.table


def operating_point(actuator: Actuator) -> OperatingPoint:
    """The steady operating point of ``actuator`` at its initial set point.

    Set point, external load and supply pressures are parameters of the actuator
    (``piston.initial_position``, ``piston.external_force``, ``supply.*``); change
    them with :meth:`~hydroact.Actuator.with_values`.

    Parameters
    ----------
    actuator : Actuator
        The actuator.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When no physical steady state exists.
    """
    y, p, tab = steady_state_vector(actuator)
    return OperatingPoint(actuator=actuator, state=y, params=p, table=tab, time=-1.0, segment_time=-1.0,
                          implicit=assembly.implicit_states(actuator), scale=assembly.state_scales(actuator),
                          source="steady state")


def point_at(actuator: Actuator, values: Mapping[str, float]) -> OperatingPoint:
    """An operating point at chosen state values (not necessarily an equilibrium).

    Parameters
    ----------
    actuator : Actuator
        The actuator; commands hold its initial position.
    values : mapping of str to float
        State values by name (``x``, ``v``, ``p1``, ``p2``, ``xa1``, ``valve_s1``, ...; SI).
        States left out take the steady-state solver's initial guess (pressures that
        balance the external force, accumulators at rest), zero for the others.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    KeyError
        For an unknown state name.
    """
    x0 = actuator.piston.initial_position
    p = assembly.pack(actuator)
    tab = np.array([[0.0], [x0], [0.0]])
    y = equilibrium.start_point(actuator, p, tab, float(values.get("x", x0)))
    names = blocks.layout_of(actuator).state_names
    for name, v in values.items():
        if name not in names:
            raise KeyError(f"unknown state {name!r}; known: {', '.join(names)}")
        y[names.index(name)] = float(v)
    return OperatingPoint(actuator=actuator, state=y, params=p, table=tab, time=-1.0, segment_time=-1.0,
                          implicit=assembly.implicit_states(actuator), scale=assembly.state_scales(actuator),
                          source="chosen state")


def state_at(result: Result, t: float) -> OperatingPoint:
    """The state of a simulation at time ``t``, as an operating point.

    States between output samples are interpolated linearly (choose ``t`` on the
    output grid for the exact state). Commands are those of the experiment at ``t``.
    The load moves freely in the linear model even if the experiment imposed its
    motion (ask for ``load="imposed"`` in :func:`hydroact.linear.linearize` to impose it).

    Parameters
    ----------
    result : Result
        A simulation.
    t : float
        Time within the simulation [s].

    Returns
    -------
    OperatingPoint
        Usually not an equilibrium (see :attr:`OperatingPoint.equilibrium_residual`).

    Raises
    ------
    ValueError
        If ``t`` lies outside the simulated time.
    """
    times = result.t
    if not times[0] <= t <= times[-1]:
        raise ValueError(f"t = {t:g} s lies outside the simulation ({times[0]:g} .. {times[-1]:g} s)")
    act, exp = result.actuator, result.experiment
    y = np.array([np.interp(t, times, result.states[:, j]) for j in range(result.states.shape[1])])
    p = assembly.pack(act, None)
    tab, linear = exp.command_table(act.start_position)  # the simulation's own command table
    p[L.K_CMD_MODE] = 1.0 if linear else 0.0
    bounds = [0.0] + sorted(b for b in set(exp.breakpoints()) if 0.0 < b < exp.duration) + [exp.duration]
    k = int(np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(bounds) - 2))
    t_seg = 0.5 * (bounds[k] + bounds[k + 1])
    return OperatingPoint(actuator=act, state=y, params=p, table=np.ascontiguousarray(tab, dtype=float), time=float(t),
                          segment_time=t_seg, implicit=assembly.implicit_states(act),
                          scale=assembly.state_scales(act), source=f"simulation at t = {t:g} s")


def steady_inputs(actuator: Actuator) -> tuple[np.ndarray, ...]:
    """What the compiled rest-state search needs: ``(params, x0, guess, free, scale, row, lo, hi, implicit)``.

    Used by the batched stability scan, which solves many steady states in one compiled
    loop; a point where that Newton fails falls back to :func:`operating_point`.

    Parameters
    ----------
    actuator : Actuator
        The actuator.

    Returns
    -------
    tuple
        Packed parameters (free load), initial position [m], initial guess, indices of
        the free states (the implicit ones but those a rest fixes by the others:
        :func:`hydroact.model.blocks.rest_free`), state scales, the residual row factors and
        physical box of the free states (:func:`hydroact.model.equilibrium.residual_scales`),
        and the implicit states (those of the linear model).
    """
    x0 = actuator.piston.initial_position
    p = assembly.pack(actuator)
    tab = np.array([[0.0], [x0], [0.0]])
    implicit = assembly.implicit_states(actuator)
    free = blocks.rest_free(actuator, implicit)
    scale = assembly.state_scales(actuator)
    row, lo, hi = equilibrium.residual_scales(actuator, p, free, scale)
    return p, x0, equilibrium.start_point(actuator, p, tab, x0), free, scale, row, lo, hi, implicit
