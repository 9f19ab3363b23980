"""Closed-loop stability about the steady operating point: one actuator, many, or a 2-D map.

The test is the linear one: the equilibrium holding the initial set point is
asymptotically stable when every eigenvalue of the closed-loop Jacobian has a
negative real part. The Jacobian is the small-signal model of
:mod:`hydroact.linear.statespace`: no regularisation slope, dry friction excluded by
default (the conservative answer; :func:`hydroact.linear.friction.friction_verdict` says
whether friction alone holds an unstable loop), and a point whose answer would depend on
a regularisation width is refused (a reason, never a number). Many actuators are scanned in one compiled parallel loop
(steady-state Newton, corner-aware analytic Jacobian, eigenvalues); a point whose
compiled Newton fails falls back to the full steady-state solver, and a point without
a physical steady state is reported with the reason, never as a number.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd

from ..actuator import Actuator
from ..components import ParameterError
from ..controllers import FixedAreaController, IndependentAreaController, IndependentLaw
from ..model import layout as L
from ..model.assembly import SteadyStateError
from ..simulate import _padded
from . import kernels
from .statespace import friction_code, linear_model, undetermined_reasons

__all__ = [
    "CONTROLLER_CHOICES",
    "Stability",
    "StabilityMap",
    "StabilityScan",
    "closed_loop_stability",
    "controller_variant",
    "stability_map",
    "stability_scan",
    "unstable_poles",
]

#: Controller names accepted by :func:`controller_variant` and :func:`stability_map`.
CONTROLLER_CHOICES = ("fixed_area",) + tuple(law.value for law in IndependentLaw)


class Stability(NamedTuple):
    """Closed-loop stability of one actuator about its steady operating point.

    Attributes
    ----------
    stable : bool
        Every closed-loop eigenvalue has a negative real part.
    max_real_part : float
        Largest real part of the eigenvalues [1/s] (negative: stable).
    min_damping_ratio : float
        Smallest damping ratio ``-Re(lambda)/|lambda|`` over the modes (1 for real
        stable poles; negative when unstable).
    """

    stable: bool
    max_real_part: float
    min_damping_ratio: float


def _summary(ev: np.ndarray) -> Stability:
    mr = float(np.max(ev.real))
    mag = np.abs(ev)
    mz = float(np.min(-ev.real[mag > 1e-12] / mag[mag > 1e-12])) if np.any(mag > 1e-12) else math.nan
    return Stability(bool(mr < 0.0), mr, mz)


def unstable_poles(eigenvalues: np.ndarray) -> list[dict[str, float]]:
    """Growth rate, frequency and doubling time of each unstable pole (a complex pair once).

    Parameters
    ----------
    eigenvalues : ndarray of complex
        Closed-loop eigenvalues [1/s].

    Returns
    -------
    list of dict
        ``growth_rate`` [1/s], ``frequency`` [rad/s] and ``doubling_time`` [s] (``inf`` on the
        boundary), the fastest-growing first; empty for a stable loop.
    """
    out = []
    for lam in sorted(np.asarray(eigenvalues, dtype=complex), key=lambda z: -z.real):
        if lam.real >= 0.0 and lam.imag >= 0.0:
            out.append({"growth_rate": float(lam.real), "frequency": float(lam.imag),
                        "doubling_time": math.log(2.0) / lam.real if lam.real > 0.0 else math.inf})
    return out


def closed_loop_stability(actuator: Actuator, *, friction: str = "exclude") -> Stability:
    """Is the actuator's steady operating point (its initial set point) stable in closed loop?

    Cheap (a steady-state solve and one eigenvalue problem of at most 17 core states and those of
    the hardware, well under a millisecond once compiled): fit for a constraint in design loops. For many
    actuators use :func:`stability_scan`, which runs them in parallel.

    Parameters
    ----------
    actuator : Actuator
        The actuator, at its initial position, external force and supply pressures.
    friction : {"exclude", "regularised"}
        Dry friction without small-signal slope (default, conservative) or with its
        smoothed sign's slope (see :func:`~hydroact.linear.linear_model`).

    Returns
    -------
    Stability
        ``(stable, max_real_part, min_damping_ratio)``; a design constraint reads
        ``s.stable and s.min_damping_ratio >= zeta_min``.

    Raises
    ------
    hydroact.model.assembly.SteadyStateError
        When the actuator has no physical steady state to be stable about.
    hydroact.linear.UndeterminedError
        When the answer would depend on a regularisation width (the piston on an end
        stop, an open orifice near zero drop, a chamber at the cavitation floor).

    Examples
    --------
    >>> import hydroact as h
    >>> s = closed_loop_stability(h.load_config("robot_joint")[0])
    >>> s.stable, round(s.min_damping_ratio, 2)
    (True, 0.04)
    """
    model = linear_model(actuator, friction=friction)
    model.require_verdict()
    return _summary(np.linalg.eigvals(model.matrices("closed")[0]))


@dataclass(frozen=True)
class StabilityScan:
    """Stability of many actuators (one entry per actuator, failures kept).

    Attributes
    ----------
    stable : ndarray of bool
        False also where no steady state was found (see ``reason``).
    max_real_part, min_damping_ratio : ndarray
        As in :class:`Stability`; NaN where no steady state was found.
    reason : list of str or None
        Why a point has no result (no physical steady state, invalid parameters, or
        "undetermined: ...": the answer would depend on a regularisation width).
    corner : ndarray of int
        1 where the spool sat at a lap point, 2 where the independent-area law sat
        at its null (the linear model took the mean of both sides there), else 0.
    """

    stable: np.ndarray
    max_real_part: np.ndarray
    min_damping_ratio: np.ndarray
    reason: list[str | None]
    corner: np.ndarray

    def __len__(self) -> int:
        return int(self.stable.size)

    def __getitem__(self, i: int) -> Stability:
        return Stability(bool(self.stable[i]), float(self.max_real_part[i]), float(self.min_damping_ratio[i]))


def stability_scan(actuators: Sequence[Actuator | None], parallel: bool = True, *,
                   friction: str = "exclude") -> StabilityScan:
    """Closed-loop stability of many actuators, compiled and in parallel over all cores.

    Parameters
    ----------
    actuators : sequence of Actuator or None
        The actuators (``None`` entries are skipped and reported as invalid).
    parallel : bool
        On all cores (default); ``False``: on one thread with no thread pool, so that a
        forked process may scan while its parent works on (the same numbers).
    friction : {"exclude", "regularised"}
        How dry friction enters (see :func:`closed_loop_stability`).

    Returns
    -------
    StabilityScan
        One entry per actuator.
    """
    code = friction_code(friction)
    m = len(actuators)
    from .operating import steady_inputs

    inputs: list[tuple | None] = [None if act is None else steady_inputs(act) for act in actuators]
    reason: list[str | None] = ["invalid parameters" if i is None else None for i in inputs]
    # actuators of different parts have vectors of different lengths: padded at the end (as simulate_batch
    # does), where a row's model never reads; the free and model states are listed up to their counts
    sized = [i for i in inputs if i is not None]
    n = max([i[2].size for i in sized], default=L.N_STATES)
    n_par = max([i[0].size for i in sized], default=L.N_PARAMS)
    params = np.zeros((m, n_par))
    x0s = np.zeros(m)
    guesses = np.zeros((m, n))
    frees = np.zeros((m, n), dtype=np.int64)
    n_free = np.zeros(m, dtype=np.int64)
    scales = np.ones((m, n))
    rowf, los, his = np.ones((m, n)), np.full((m, n), -np.inf), np.full((m, n), np.inf)
    idxs = np.zeros((m, n), dtype=np.int64)
    n_idx = np.zeros(m, dtype=np.int64)
    valid = np.zeros(m, dtype=bool)
    for r, inp in enumerate(inputs):
        if inp is None:
            continue
        p, x0, g, free, sc, row, lo, hi, implicit = inp
        params[r], x0s[r] = _padded(p, n_par, 0.0), x0
        guesses[r], scales[r] = _padded(g, n, 0.0), _padded(sc, n, 1.0)
        frees[r, :free.size] = free
        rowf[r, :free.size], los[r, :free.size], his[r, :free.size] = row, lo, hi
        n_free[r] = free.size
        idxs[r, :implicit.size] = np.sort(implicit)
        n_idx[r] = implicit.size
        valid[r] = True
    status = np.full(m, -1, dtype=np.int64)
    states = np.zeros((m, n))
    max_real = np.full(m, np.nan)
    min_zeta = np.full(m, np.nan)
    corner = np.zeros(m, dtype=np.int64)
    bands = np.zeros(m, dtype=np.int64)
    rows = np.nonzero(valid)[0]
    if rows.size:
        st, sy, mr, mz, co, bd = (np.full(rows.size, -1, dtype=np.int64), np.zeros((rows.size, n)),
                                  np.full(rows.size, np.nan), np.full(rows.size, np.nan),
                                  np.zeros(rows.size, dtype=np.int64), np.zeros(rows.size, dtype=np.int64))
        kernel = kernels.stability_batch if parallel else kernels.stability_batch_serial
        kernel(params[rows], x0s[rows], guesses[rows], frees[rows], n_free[rows], scales[rows], rowf[rows], los[rows],
               his[rows], idxs[rows], n_idx[rows], code, st, sy, mr, mz, co, bd)
        status[rows], states[rows], max_real[rows], min_zeta[rows], corner[rows], bands[rows] = st, sy, mr, mz, co, bd
    for r in np.nonzero(valid & (status == kernels.UNDETERMINED))[0]:
        p_r, _, y_r = inputs[r][:3]  # type: ignore[index]
        tab = np.array([[0.0], [x0s[r]], [0.0]])
        why = undetermined_reasons(states[r, :y_r.size], params[r, :p_r.size], int(bands[r]), tab)
        reason[r] = "undetermined: " + "; ".join(why)
    for r in np.nonzero(valid & (status != kernels.OK) & (status != kernels.UNDETERMINED))[0]:
        act = actuators[r]
        assert act is not None
        try:  # the full rest-state search (bracketing, continuation, settling) where Newton gave up
            model = linear_model(act, friction=friction)
        except SteadyStateError as exc:
            reason[r] = str(exc)
            continue
        if model.undetermined:
            reason[r] = "undetermined: " + "; ".join(model.undetermined)
            continue
        s = _summary(np.linalg.eigvals(model.matrices("closed")[0]))
        max_real[r], min_zeta[r] = s.max_real_part, s.min_damping_ratio
        corner[r] = model._free.corner
    stable = np.isfinite(max_real) & (max_real < 0.0)
    return StabilityScan(stable=stable, max_real_part=max_real, min_damping_ratio=min_zeta, reason=reason,
                         corner=corner)


def controller_variant(actuator: Actuator, name: str) -> Actuator:
    """The actuator with another controller type or independent-area law, same gains.

    Parameters
    ----------
    actuator : Actuator
        The base actuator; its feedback gains (and, if it has independent area control,
        its ratio limit and nominal drop fraction) are kept.
    name : str
        ``"fixed_area"`` or an independent-area law (``"pressure_compensated"``,
        ``"flow_matched"``, ``"proportional"``).

    Returns
    -------
    Actuator

    Raises
    ------
    ValueError
        For an unknown name.
    """
    if name not in CONTROLLER_CHOICES:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(CONTROLLER_CHOICES)}")
    c = actuator.controller
    gains = {f: getattr(c, f) for f in ("kp", "ki", "kd", "force_gain", "pressure_gain", "integral_limit")}
    if name == "fixed_area":
        return actuator.replace(controller=FixedAreaController(**gains))
    extra = {}
    if isinstance(c, IndependentAreaController):
        extra = {"ratio_limit": c.ratio_limit, "nominal_drop_fraction": c.nominal_drop_fraction}
    return actuator.replace(controller=IndependentAreaController(law=IndependentLaw(name), **gains, **extra))


def _targets(key: str) -> tuple[tuple[str, str], ...]:
    sec, _, fld = key.partition(".")
    if sec == "accumulators":
        return (("accumulator_1", fld), ("accumulator_2", fld))
    return ((sec, fld),)


def _grid_actuators(base: Actuator, kx: str, vx: Sequence[float], ky: str, vy: Sequence[float]
                    ) -> tuple[list[Actuator | None], list[str | None]]:
    """Actuators for every (x, y) pair, x slowest, built by replacing components (validated)."""
    tx, ty = _targets(kx), _targets(ky)
    shared = {s for s, _ in tx} & {s for s, _ in ty}
    acts: list[Actuator | None] = []
    errs: list[str | None] = []

    def comps(targets: tuple[tuple[str, str], ...], v: float, start: dict) -> dict:
        out = dict(start)
        for sec, fld in targets:
            out[sec] = dataclasses.replace(out.get(sec, getattr(base, sec)), **{fld: v})
        return out

    cache_y: dict[int, dict | str] = {}
    for xv in vx:
        try:
            cx: dict | str = comps(tx, xv, {})
        except ParameterError as exc:
            cx = str(exc)
        for j, yv in enumerate(vy):
            try:
                if isinstance(cx, str):
                    raise ParameterError(kx, cx)
                if shared:
                    c = comps(ty, yv, cx)
                else:
                    if j not in cache_y:
                        try:
                            cache_y[j] = comps(ty, yv, {})
                        except ParameterError as exc:
                            cache_y[j] = str(exc)
                    cy = cache_y[j]
                    if isinstance(cy, str):
                        raise ParameterError(ky, cy)
                    c = {**cx, **cy}
                acts.append(dataclasses.replace(base, **c))
                errs.append(None)
            except (ParameterError, TypeError, ValueError) as exc:
                acts.append(None)
                errs.append(f"invalid parameters: {exc}")
    return acts, errs


@dataclass(frozen=True)
class StabilityMap:
    """Closed-loop stability over a 2-D grid of two configuration keys, for several controllers.

    Attributes
    ----------
    x_key, y_key : str
        The dotted configuration keys.
    x, y : ndarray
        Their SI values.
    controllers : tuple of str
        Controller names (:data:`CONTROLLER_CHOICES`).
    max_real_part, min_damping_ratio : ndarray, shape (n_controllers, len(x), len(y))
        NaN where there is no steady state.
    reason : ndarray of object, same shape
        Why a point has no result (None where it has one).
    x_unit, y_unit : str
        Units of the keys (SI).
    """

    x_key: str
    y_key: str
    x: np.ndarray
    y: np.ndarray
    controllers: tuple[str, ...]
    max_real_part: np.ndarray
    min_damping_ratio: np.ndarray
    reason: np.ndarray
    x_unit: str = ""
    y_unit: str = ""

    @property
    def stable(self) -> np.ndarray:
        """True where every closed-loop eigenvalue has a negative real part."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.max_real_part) & (self.max_real_part < 0.0)

    def stable_fraction(self) -> dict[str, float]:
        """Fraction of the grid points with a verdict (a steady state, not undetermined) that are stable."""
        out = {}
        for c, name in enumerate(self.controllers):
            ok = np.isfinite(self.max_real_part[c])
            out[name] = float(self.stable[c][ok].mean()) if ok.any() else math.nan
        return out

    def to_dataframe(self) -> pd.DataFrame:
        """One row per controller and grid point: keys, max real part, min damping, stable, reason."""
        nc, nx, ny = self.max_real_part.shape
        ci, xi, yi = np.meshgrid(np.arange(nc), np.arange(nx), np.arange(ny), indexing="ij")
        return pd.DataFrame({
            "controller": np.array(self.controllers, dtype=object)[ci.ravel()],
            self.x_key: self.x[xi.ravel()], self.y_key: self.y[yi.ravel()],
            "max_real_part": self.max_real_part.ravel(), "min_damping_ratio": self.min_damping_ratio.ravel(),
            "stable": self.stable.ravel(), "reason": self.reason.ravel(),
        })


def stability_map(actuator: Actuator, x_key: str, x_values: Sequence[float], y_key: str,
                  y_values: Sequence[float], controllers: Sequence[str] = ("fixed_area", "pressure_compensated"),
                  parallel: bool = True, *, friction: str = "exclude") -> StabilityMap:
    """Largest closed-loop real part and smallest damping ratio over a 2-D parameter grid.

    Parameters
    ----------
    actuator : Actuator
        The base actuator (its controller's gains are kept for every controller).
    x_key, y_key : str
        Dotted configuration keys (``controller.kp``, ``accumulators.stiffness``,
        ``piston.external_force``, ``piston.initial_position``, ``load.mass``, ...).
    x_values, y_values : sequence of float
        SI values of each key (e.g. from :func:`hydroact.studies.grid.resolve_params`,
        which converts units and validates).
    controllers : sequence of str
        From :data:`CONTROLLER_CHOICES`.
    parallel : bool
        On all cores (default) or on one thread (see :func:`stability_scan`).
    friction : {"exclude", "regularised"}
        How dry friction enters (see :func:`closed_loop_stability`).

    Returns
    -------
    StabilityMap

    Raises
    ------
    ValueError
        For an unknown controller, or the same key twice.
    """
    if x_key == y_key:
        raise ValueError(f"x and y must be different keys, both are {x_key!r}")
    vx, vy = np.asarray(x_values, dtype=float), np.asarray(y_values, dtype=float)
    names = tuple(controllers)
    shape = (len(names), vx.size, vy.size)
    mr, mz = np.full(shape, np.nan), np.full(shape, np.nan)
    why = np.empty(shape, dtype=object)
    for c, name in enumerate(names):
        base = controller_variant(actuator, name)
        acts, errs = _grid_actuators(base, x_key, vx.tolist(), y_key, vy.tolist())
        scan = stability_scan(acts, parallel, friction=friction)
        mr[c] = scan.max_real_part.reshape(vx.size, vy.size)
        mz[c] = scan.min_damping_ratio.reshape(vx.size, vy.size)
        why[c] = np.array([e or r for e, r in zip(errs, scan.reason)], dtype=object).reshape(vx.size, vy.size)
    return StabilityMap(x_key=x_key, y_key=y_key, x=vx, y=vy, controllers=names, max_real_part=mr,
                        min_damping_ratio=mz, reason=why)
