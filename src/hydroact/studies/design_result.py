"""What :func:`hydroact.studies.design.design_compliance` returns: evaluated points and the design result."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

__all__ = ["DesignPoint", "DesignResult", "limit_words", "true_runs"]

#: How each limit name of :meth:`hydroact.studies.design.Limits.failures` reads in a sentence.
LIMIT_WORDS = {"rise_time": "the rise time", "force": "the disturbance force", "pressure": "the pressure limit",
               "stops": "stop contact", "cavitation": "cavitation", "settled": "not settling",
               "overshoot": "the overshoot", "settling_time": "the settling time",
               "damping_ratio": "the damping ratio"}


@dataclass(frozen=True)
class DesignPoint:
    """One evaluated stiffness.

    ``rise_time`` [s], ``max_disturbance_force`` [N], ``overshoot`` [%], ``settling_time``
    [s] (NaN where unknown), ``settled`` (at rest by the end of both experiments and stable
    at rest; always True for analytic sources, which carry no dynamics), ``reason`` (why
    not settled, or which behaviour limit failed), ``peak_pressure`` [Pa] (highest chamber
    pressure of both experiments), ``failures`` (names of the limits missed) and
    ``violation``: the largest of ``rise/limit - 1``, ``force/limit - 1``, ``pressure/limit - 1``
    and the same for the overshoot and settling-time limits when given; ``inf`` for a
    design that fails a hard constraint (settling, stops, cavitation). ``<= 0`` means every
    limit holds.
    """

    stiffness: float
    rise_time: float
    max_disturbance_force: float
    violation: float
    overshoot: float = math.nan
    settling_time: float = math.nan
    settled: bool = True
    reason: str = ""
    on_stop: bool = False  #: an accumulator rests on its upper travel stop at t = 0 (its spring takes no part)
    peak_pressure: float = math.nan
    failures: tuple[str, ...] = ()
    cavitation_time_step: float = math.nan  #: time a chamber cavitates in the step [s]
    cavitation_time_disturbance: float = math.nan  #: the same in the disturbance [s]
    stops: tuple[str, ...] = ()  #: which stop is touched, for how long, in which experiment

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in asdict(self).items():
            if isinstance(v, tuple):
                out[k] = list(v)
            else:
                out[k] = v if isinstance(v, (bool, str)) else (None if not math.isfinite(v) else float(v))
        return out


def _f(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


@dataclass(frozen=True)
class DesignResult:
    """Outcome of :func:`~hydroact.studies.design.design_compliance` (SI units).

    ``intervals`` is the feasible set: ranges ``(k_low, k_high)`` whose ends are verified
    feasible stiffnesses. ``outside[i]`` holds the infeasible stiffnesses next to each end
    (``None`` at the grid edge, also flagged in ``open_ends``: the range may continue
    beyond the grid), at most ``resolution`` away; ``binding[i]`` the limits those miss.
    ``optimum`` is the chosen end (``None`` when infeasible) and ``robustness`` its
    perturbation check; ``closest`` is the smallest-violation point (always set). ``rigid``
    is the no-accumulator limit when it was evaluated. ``grid`` holds the scanned
    stiffnesses (the grid, subdivided where coarse), with ``rise``, ``force``,
    ``settled[i]`` (came to rest and was stable at rest), ``reasons[i]`` (which behaviour
    limit it missed, "" if none) and ``failures[i]`` (the names of every limit it misses).
    """

    feasible: bool
    priority: str
    max_rise_time: float
    max_disturbance_force: float
    intervals: list[tuple[float, float]]
    open_ends: list[tuple[bool, bool]]
    optimum: DesignPoint | None
    closest: DesignPoint
    rigid: DesignPoint | None
    grid: np.ndarray
    rise: np.ndarray
    force: np.ndarray
    evaluations: int
    monotone: bool
    refined: list[DesignPoint] = field(default_factory=list)
    settled: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    reasons: list[str] = field(default_factory=list)
    max_overshoot: float | None = None
    max_settling_time: float | None = None
    min_damping_ratio: float | None = None
    outside: list[tuple[float | None, float | None]] = field(default_factory=list)
    binding: list[tuple[list[str], list[str]]] = field(default_factory=list)
    resolution: float = math.nan
    robustness: dict[str, Any] | None = None
    max_pressure: float | None = None
    allow_stops: bool = False
    cavitation_in: tuple[str, ...] = ()
    failures: list[list[str]] = field(default_factory=list)
    simulated: bool = False

    @property
    def feasible_range(self) -> tuple[float, float] | None:
        """The overall span of the feasible set (softest low end, stiffest high end), or ``None``.

        Only a summary: between two intervals the designs are infeasible; :attr:`intervals` is the set.
        """
        if not self.intervals:
            return None
        return (min(a for a, _ in self.intervals), max(b for _, b in self.intervals))

    @property
    def optimum_bracket(self) -> tuple[float, float] | None:
        """The optimum and the infeasible stiffness next to it on the outer side (``None``: a grid edge)."""
        if self.optimum is None:
            return None
        for (a, b), (lo, hi) in zip(self.intervals, self.outside):
            k = self.optimum.stiffness
            if self.priority == "speed" and b == k and hi is not None:
                return (k, hi)
            if self.priority == "compliance" and a == k and lo is not None:
                return (lo, k)
        return None

    def limits_text(self, *, main: bool = True) -> str:
        """The limits of the design in words; without the rise-time and force limits for ``main=False``.

        Parameters
        ----------
        main : bool
            Include the rise-time and force limits (default True).

        Returns
        -------
        str
        """
        parts = [f"rise time <= {self.max_rise_time * 1e3:.4g} ms",
                 f"disturbance force <= {self.max_disturbance_force / 1e3:.4g} kN"] if main else []
        if self.max_pressure is not None:
            parts.append(f"chamber pressure <= {self.max_pressure / 1e6:.4g} MPa")
        elif self.simulated:
            parts.append("no pressure limit")
        if self.simulated:
            parts.append("no stop contact" if not self.allow_stops else "stop contact allowed")
            parts.append("no cavitation in the " + " or ".join(self.cavitation_in) if self.cavitation_in else
                         "cavitation allowed")
        if self.max_overshoot is not None:
            parts.append(f"overshoot <= {self.max_overshoot:.4g} %")
        if self.max_settling_time is not None:
            parts.append(f"settling time <= {self.max_settling_time * 1e3:.4g} ms")
        if self.min_damping_ratio is not None:
            parts.append(f"closed-loop damping ratio >= {self.min_damping_ratio:.3g}")
        return ", ".join(parts) or "nothing else"

    def _interval_lines(self) -> list[str]:
        lines = []
        for (a, b), (oa, ob), (ba, bb) in zip(self.intervals, self.open_ends, self.binding or
                                              [([], [])] * len(self.intervals)):
            lo = f"{a:.4g}" + (" (grid edge)" if oa else f" (softer: {limit_words(ba)})")
            hi = f"{b:.4g}" + (" (grid edge)" if ob else f" (stiffer: {limit_words(bb)})")
            lines.append(f"  stiffness {lo} .. {hi} N/m")
        return lines

    def _infeasible_line(self, lim: str) -> str:
        c = self.closest
        parts = []
        if c.rise_time > self.max_rise_time or not math.isfinite(c.rise_time):
            by = f" by {100 * (c.rise_time / self.max_rise_time - 1):.1f} %" if math.isfinite(c.rise_time) else ""
            parts.append(f"rise time {_ms(c.rise_time)} exceeds {self.max_rise_time * 1e3:.4g} ms" + by)
        if c.max_disturbance_force > self.max_disturbance_force:
            parts.append(f"force {c.max_disturbance_force / 1e3:.4g} kN exceeds "
                         f"{self.max_disturbance_force / 1e3:.4g} kN by "
                         f"{100 * (c.max_disturbance_force / self.max_disturbance_force - 1):.1f} %")
        if c.reason:
            parts.append(c.reason)
        head = "no design meets every constraint" if c.settled else "no design settles"
        viol = (f"normalised violation {c.violation:.3g}" if math.isfinite(c.violation) else
                "fails " + limit_words([x for x in c.failures if x not in ("rise_time", "force")]))
        return (f"{head}; closest: k = {c.stiffness:.4g} N/m with rise time {_ms(c.rise_time)} and force "
                f"{c.max_disturbance_force / 1e3:.4g} kN ({viol}: {'; '.join(parts)}; limits: {lim})")

    def _optimum_lines(self) -> list[str]:
        o = self.optimum
        assert o is not None
        which = "stiffest feasible design (the fastest)" if self.priority == "speed" else \
            "softest feasible design (the most compliant)"
        br = self.optimum_bracket
        res = ("at the grid edge" if br is None else
               f"resolution {100 * (br[1] / br[0] - 1):.2g} %: {_other(br, o.stiffness):.4g} N/m is infeasible")
        lines = [f"optimum for priority {self.priority!r}, the {which}: k = {o.stiffness:.4g} N/m ({res}), "
                 f"rise time {_ms(o.rise_time)}, force {o.max_disturbance_force / 1e3:.4g} kN"
                 + (f", peak pressure {o.peak_pressure / 1e6:.4g} MPa" if math.isfinite(o.peak_pressure) else "")
                 + (f", overshoot {o.overshoot:.3g} %" if math.isfinite(o.overshoot) else "")
                 + (f", settling time {o.settling_time * 1e3:.4g} ms" if math.isfinite(o.settling_time) else "")]
        rb = self.robustness
        if rb is not None:
            pct = f"{100 * rb['perturbation']:.0f} %"
            worst = max((abs(c) for p in rb["points"] for c in p["change"].values() if math.isfinite(c)),
                        default=math.nan)
            if rb["robust"]:
                lines.append(f"robust: with the stiffness {pct} softer or stiffer, the rise time, force and peak "
                             f"pressure change by at most {100 * worst:.2g} % and no stop, cavitation or settling "
                             f"limit fails")
            else:
                lines.append(f"warning: the optimum is at a cliff (stiffness -+{pct}): " + "; ".join(rb["reasons"]))
        return lines

    def message(self) -> str:
        """A readable summary, a few lines."""
        lim = self.limits_text()
        if not self.feasible:
            lines = [self._infeasible_line(lim)]
        else:
            lines = [f"feasible set ({lim}), each end bracketed to {100 * self.resolution:.2g} % by the infeasible "
                     f"stiffness next to it:", *self._interval_lines(), *self._optimum_lines()]
        o = self.optimum if self.feasible else self.closest
        allowed = [(e, getattr(o, f"cavitation_time_{e}")) for e in ("step", "disturbance")
                   if o is not None and e not in self.cavitation_in and getattr(o, f"cavitation_time_{e}") > 0]
        if self.simulated and allowed:
            lines.append(f"note: at k = {o.stiffness:.4g} N/m a chamber cavitates for "  # type: ignore[union-attr]
                         + " and ".join(f"{t * 1e3:.3g} ms in the {e}" for e, t in allowed)
                         + " (tolerated: --cavitation-in both excludes it)")
        if o is not None and o.stops and self.allow_stops:
            lines.append(f"note: at k = {o.stiffness:.4g} N/m (stops allowed): " + "; ".join(o.stops))
        if o is not None and o.on_stop:
            lines.append(f"note: at k = {o.stiffness:.4g} N/m the accumulators rest on their upper travel stops, so "
                         f"their springs take no part; the compliance there comes from the stop contact and the "
                         f"oil in the accumulators (give them more travel or a preload to use the spring)")
        unsettled = [(k, why) for k, ok, why in zip(self.grid, self.settled, self.reasons) if not ok]
        if unsettled:
            k_lo, k_hi = min(k for k, _ in unsettled), max(k for k, _ in unsettled)
            n = len(unsettled)
            lines.append(f"excluded: {n} of {self.grid.size} scanned {'point does' if n == 1 else 'points do'} not "
                         f"settle (k = {k_lo:.3g} .. {k_hi:.3g} N/m), e.g. k = {unsettled[0][0]:.3g} N/m: "
                         f"{unsettled[0][1]}")
        for name, what in (("stops", "touch a stop"), ("pressure", "exceed the pressure limit"),
                           ("cavitation", "cavitate")):
            hit = [name in fl for fl in self.failures]
            if any(hit):
                spans = ", ".join(f"{self.grid[a]:.3g} .. {self.grid[b]:.3g}" if b > a else f"{self.grid[a]:.3g}"
                                  for a, b in true_runs(hit))
                lines.append(f"excluded: {sum(hit)} of {self.grid.size} scanned points {what} (k = {spans} N/m)")
        if self.rigid is not None:
            r = self.rigid
            ok = "meets" if r.violation <= 0 else "does not meet"
            lines.append(f"no accumulator (rigid): rise time {_ms(r.rise_time)}, force "
                         f"{r.max_disturbance_force / 1e3:.4g} kN; {ok} every limit"
                         + (f" ({r.reason})" if r.reason else ""))
        if not self.monotone:
            lines.append("note: the curves are not monotone in stiffness on this grid; the boundaries are where "
                         "feasibility changes")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (SI units; non-finite numbers become ``None``)."""
        f = _f
        br = self.optimum_bracket
        return {
            "feasible": self.feasible,
            "priority": self.priority,
            "max_rise_time": f(self.max_rise_time),
            "max_disturbance_force": f(self.max_disturbance_force),
            "max_pressure": f(self.max_pressure),
            "allow_stops": self.allow_stops,
            "cavitation_forbidden_in": list(self.cavitation_in),
            "resolution": f(self.resolution),
            # the span from the softest to the stiffest feasible end; between intervals the designs are infeasible
            "feasible_span": None if self.feasible_range is None else [f(v) for v in self.feasible_range],
            "intervals": [{"low": f(a), "high": f(b), "low_at_grid_edge": oa, "high_at_grid_edge": ob,
                           "infeasible_below": f(lo), "infeasible_above": f(hi),
                           "limits_below": list(ba), "limits_above": list(bb)}
                          for (a, b), (oa, ob), (lo, hi), (ba, bb)
                          in zip(self.intervals, self.open_ends, self.outside, self.binding)],
            "optimum": None if self.optimum is None else self.optimum.to_dict(),
            "optimum_bracket": None if br is None else [f(v) for v in br],
            "optimum_robustness": _jsonable(self.robustness),
            "closest": self.closest.to_dict(),
            "no_accumulator": None if self.rigid is None else self.rigid.to_dict(),
            "max_overshoot": None if self.max_overshoot is None else f(self.max_overshoot),
            "max_settling_time": None if self.max_settling_time is None else f(self.max_settling_time),
            "min_damping_ratio": None if self.min_damping_ratio is None else f(self.min_damping_ratio),
            "monotone": self.monotone,
            "evaluations": self.evaluations,
            "grid": {"stiffness": [f(v) for v in self.grid], "rise_time": [f(v) for v in self.rise],
                     "max_disturbance_force": [f(v) for v in self.force],
                     "settled": [bool(v) for v in self.settled], "unsettled_reason": list(self.reasons),
                     "fails": [list(x) for x in self.failures]},
            "message": self.message(),
        }


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, float):
        return _f(v)
    return v


def true_runs(flags: list[bool]) -> list[tuple[int, int]]:
    """Index ranges (first, last) of the runs of consecutive true entries of ``flags``.

    Parameters
    ----------
    flags : list of bool

    Returns
    -------
    list of tuple of int
    """
    out: list[tuple[int, int]] = []
    for i, v in enumerate(flags):
        if v and out and out[-1][1] == i - 1:
            out[-1] = (out[-1][0], i)
        elif v:
            out.append((i, i))
    return out


def _other(br: tuple[float, float], k: float) -> float:
    return br[1] if br[0] == k else br[0]


def limit_words(names: list[str]) -> str:
    """Limit names of :meth:`hydroact.studies.design.Limits.failures` as words joined by "and".

    Parameters
    ----------
    names : list of str

    Returns
    -------
    str
    """
    return " and ".join(LIMIT_WORDS.get(n, n) for n in names) or "nothing"


def _ms(t: float) -> str:
    return "n/a (never reaches 90 %)" if not math.isfinite(t) else f"{t * 1e3:.4g} ms"
