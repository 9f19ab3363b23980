"""Fixed-area (4-way spool) vs independent area control (Wells et al. 1990, Figs. 6-9).

The fixed-area valve is best suited to one load pressure; the paper finds independent
area control faster (active performance) and gentler to disturbances (passive
performance) once the load moves the actuator off that state. We compare, at several
load conditions, the actuator's own feedback gains driving

* the 4-way spool (:class:`~hydroact.FixedAreaController`), and
* four independent valves (:class:`~hydroact.IndependentAreaController`) under each
  law reading (``pressure_compensated``, ``flow_matched``, ``proportional``),

with the same hardware limits: the independent valves' maximum areas default to the
spool's full-open edge areas and are left so. Nothing is tuned per condition.

Load conditions are a constant external force on the load as a fraction of the stall
force (negative = opposing the positive step) and a lower supply pressure on side 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..actuator import Actuator
from ..controllers import FixedAreaController, IndependentAreaController, IndependentLaw
from ..experiments import Disturbance, Step
from ..metrics import energy, max_disturbance_force, step_info
from ..plotting import place_subplots
from ..simulate import simulate_batch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..result import Result

__all__ = [
    "LAWS",
    "ControlComparison",
    "LoadCondition",
    "control_comparison",
    "controllers_for",
    "default_conditions",
    "plot_control_responses",
    "plot_improvements",
]

#: Law variants compared, in display order.
LAWS = tuple(law.value for law in IndependentLaw)
FIXED = "fixed_area"
_LABEL = {FIXED: "fixed area (4-way spool)", "pressure_compensated": "independent: pressure compensated",
          "flow_matched": "independent: flow matched", "proportional": "independent: proportional"}
_COLOR = {FIXED: "k", "pressure_compensated": "C3", "flow_matched": "C0", "proportional": "C2"}
_STYLE = {FIXED: "-", "pressure_compensated": "-", "flow_matched": "--", "proportional": ":"}


@dataclass(frozen=True)
class LoadCondition:
    """An operating condition: parameter changes (dotted keys, SI) and the step to command.

    ``label`` is short (table rows), ``description`` says what it is.
    """

    label: str
    overrides: dict[str, float] = field(default_factory=dict)
    step_amplitude: float = 0.01
    description: str = ""

    def apply(self, actuator: Actuator) -> Actuator:
        return actuator.with_values(**self.overrides) if self.overrides else actuator


def default_conditions(actuator: Actuator, step_amplitude: float = 0.01) -> list[LoadCondition]:
    """The comparison's load conditions for ``actuator``.

    External forces of +0.5, +0.25 (assisting), 0, -0.15 and -0.3 (opposing) times the
    stall force, and side-2 supply at half the side-1 supply (gauge) for a positive step and
    a negative step of half the amplitude. -0.3 is about the largest opposing force the
    default actuator can still hold at the end of a 10 mm step against its load spring
    (-0.5 would exceed the stall force: the step would never reach 90 %).

    Parameters
    ----------
    actuator : Actuator
        Gives the stall force [N] (:attr:`~hydroact.Actuator.stall_force`) and the supply
        and return pressures [Pa] the conditions are scaled from.
    step_amplitude : float
        Commanded step [m] of every condition (default 0.01); the negative-step condition
        uses ``-0.5 * step_amplitude``.

    Returns
    -------
    list of LoadCondition
        Seven conditions: five external forces, then the two reduced side-2 supply cases.
    """
    fs = actuator.stall_force
    s = actuator.supply
    ps2 = s.return_pressure_2 + 0.5 * (s.supply_pressure_1 - s.return_pressure_2)
    out = []
    for frac in (0.5, 0.25, 0.0, -0.15, -0.3):
        if frac == 0.0:
            out.append(LoadCondition("F = 0", {}, step_amplitude, "no external force"))
            continue
        kind = "assisting" if frac > 0 else "opposing"
        note = f"constant {kind} force {abs(frac) * fs / 1e3:.3g} kN ({abs(frac):.2f} x stall force)"
        out.append(LoadCondition(f"F = {frac:+.2f} F_stall", {"piston.external_force": frac * fs},
                                 step_amplitude, note))
    # the negative step is driven by the weaker side-2 supply: half as large, so that the load
    # spring stays within its (lower) stall force
    for amp in (step_amplitude, -0.5 * step_amplitude):
        out.append(LoadCondition(f"Ps2 = {ps2 / 1e6:.3g} MPa, step {amp * 1e3:+.3g} mm",
                                 {"supply.supply_pressure_2": ps2}, amp,
                                 f"side-2 supply {ps2 / 1e6:.3g} MPa (side 1 {s.supply_pressure_1 / 1e6:.3g} MPa), "
                                 f"step {amp * 1e3:+.3g} mm"))
    return out


def controllers_for(actuator: Actuator, laws: Sequence[str] = LAWS) -> dict[str, Any]:
    """The fixed-area controller and one independent controller per law, all with the actuator's gains.

    Parameters
    ----------
    actuator : Actuator
        Its controller supplies the gains (``kp``, ``ki``, ``kd``, ``force_gain``,
        ``pressure_gain``, ``integral_limit``); an independent-area controller also passes
        on ``ratio_limit`` and ``nominal_drop_fraction``.
    laws : sequence of str
        Independent-area law readings, values of :class:`~hydroact.controllers.IndependentLaw`
        (default :data:`LAWS`: all of them).

    Returns
    -------
    dict
        ``"fixed_area"`` -> :class:`~hydroact.FixedAreaController`, then each law name ->
        :class:`~hydroact.IndependentAreaController`.
    """
    c = actuator.controller
    gains = dict(kp=c.kp, ki=c.ki, kd=c.kd, force_gain=c.force_gain, pressure_gain=c.pressure_gain,
                 integral_limit=c.integral_limit)
    extra = {}
    if isinstance(c, IndependentAreaController):
        extra = dict(ratio_limit=c.ratio_limit, nominal_drop_fraction=c.nominal_drop_fraction)
    out: dict[str, Any] = {FIXED: FixedAreaController(**gains)}
    for law in laws:
        out[str(IndependentLaw(law).value)] = IndependentAreaController(law=law, **gains, **extra)
    return out


@dataclass
class ControlComparison:
    """Result of :func:`control_comparison`.

    ``table``: one row per (condition, controller) with ``rise_time`` [s], ``overshoot``
    [%], ``steady_state_error`` [m], ``max_disturbance_force`` [N], ``energy_supply``
    [J] (step experiment), ``energy_throttled`` [J] (step), ``error``.
    ``improvements``: one row per (condition, law) with the relative improvement over
    the fixed-area valve in percent (positive = independent control is better, i.e.
    shorter rise time, smaller force, less supply energy) and the raw differences.
    ``results[(condition, controller)] = (step result, disturbance result)``.
    """

    conditions: list[LoadCondition]
    table: pd.DataFrame
    improvements: pd.DataFrame
    results: dict[tuple[str, str], tuple[Result | None, Result | None]]
    step: Step
    disturbance: Disturbance


def _pct(fixed: float, ind: float) -> float:
    if not (math.isfinite(fixed) and math.isfinite(ind)) or fixed == 0.0:
        return math.nan
    return 100.0 * (fixed - ind) / abs(fixed)


def control_comparison(actuator: Actuator, conditions: Sequence[LoadCondition] | None = None,
                       laws: Sequence[str] = LAWS, step: Step | None = None,
                       disturbance: Disturbance | None = None) -> ControlComparison:
    """Simulate step and disturbance at each condition for the fixed spool and every law.

    One :func:`~hydroact.simulate_batch` per step amplitude and one for all disturbances.
    The step's amplitude is taken from each condition (the rest of ``step`` is kept).

    Parameters
    ----------
    actuator : Actuator
        The base actuator; each condition is applied to it and its controller replaced
        by each of :func:`controllers_for`.
    conditions : sequence of LoadCondition, optional
        Operating conditions (default :func:`default_conditions` with ``step.amplitude``).
    laws : sequence of str
        Independent-area law readings compared with the fixed-area valve
        (default :data:`LAWS`: all of them).
    step : Step, optional
        Step experiment; its amplitude [m] is replaced by each condition's (default ``Step()``).
    disturbance : Disturbance, optional
        Disturbance experiment, the same for every condition (default ``Disturbance()``).

    Returns
    -------
    ControlComparison
        Tables of metrics and improvements, and the results of every run.
    """
    import dataclasses

    import pandas as pd

    step = Step() if step is None else step
    disturbance = Disturbance() if disturbance is None else disturbance
    conds = list(default_conditions(actuator, step.amplitude) if conditions is None else conditions)
    ctrls = controllers_for(actuator, laws)
    keys = [(c.label, name) for c in conds for name in ctrls]
    acts = {(c.label, name): c.apply(actuator).replace(controller=ctrl) for c in conds for name, ctrl in ctrls.items()}

    step_res: dict[tuple[str, str], Any] = {}
    step_err: dict[tuple[str, str], str | None] = {}
    exps: dict[tuple[str, str], Step] = {}
    for amp in sorted({c.step_amplitude for c in conds}):
        exp = dataclasses.replace(step, amplitude=amp)
        ks = [(c.label, n) for c in conds if c.step_amplitude == amp for n in ctrls]
        b = simulate_batch([acts[k] for k in ks], exp)
        for k, r, e in zip(ks, b.results, b.errors):
            step_res[k], step_err[k], exps[k] = r, e, exp
    bd = simulate_batch([acts[k] for k in keys], disturbance)
    dist_res = dict(zip(keys, bd.results))
    dist_err = dict(zip(keys, bd.errors))

    rows = []
    for c in conds:
        for name in ctrls:
            k = (c.label, name)
            rs, rd = step_res[k], dist_res[k]
            row: dict[str, Any] = {"condition": c.label, "controller": name}
            if rs is not None:
                si = step_info(rs)
                en = energy(rs)
                row.update(rise_time=si.rise_time, overshoot=si.overshoot, steady_state_error=si.steady_state_error,
                           energy_supply=en["energy_supply"], energy_throttled=en["energy_throttle_total"])
            else:
                row.update(rise_time=math.nan, overshoot=math.nan, steady_state_error=math.nan,
                           energy_supply=math.nan, energy_throttled=math.nan)
            row["max_disturbance_force"] = max_disturbance_force(rd) if rd is not None else math.nan
            row["error"] = "; ".join(e for e in (step_err[k], dist_err[k]) if e) or ""
            rows.append(row)
    table = pd.DataFrame(rows)

    imp = []
    for c in conds:
        fx = table[(table.condition == c.label) & (table.controller == FIXED)].iloc[0]
        for law in ctrls:
            if law == FIXED:
                continue
            ind = table[(table.condition == c.label) & (table.controller == law)].iloc[0]
            imp.append({
                "condition": c.label, "law": law,
                "rise_time_fixed": fx.rise_time, "rise_time_independent": ind.rise_time,
                "rise_time_improvement_pct": _pct(fx.rise_time, ind.rise_time),
                "force_fixed": fx.max_disturbance_force, "force_independent": ind.max_disturbance_force,
                "force_improvement_pct": _pct(fx.max_disturbance_force, ind.max_disturbance_force),
                "energy_fixed": fx.energy_supply, "energy_independent": ind.energy_supply,
                "energy_improvement_pct": _pct(fx.energy_supply, ind.energy_supply),
            })
    results = {k: (step_res[k], dist_res[k]) for k in keys}
    return ControlComparison(conds, table, pd.DataFrame(imp), results, step, disturbance)


def plot_control_responses(comp: ControlComparison, condition: str, path: str | Path | None = None,
                           dpi: int = 110) -> Figure:
    """Figs. 6-9 analogue at one condition: step and disturbance responses of every controller overlaid.

    Top: step position (Figs. 6-7) and disturbance force change (Figs. 8-9). Bottom: the
    chamber pressures of the same runs (p1 solid, p2 dashed) with the supply pressures.

    Parameters
    ----------
    comp : ControlComparison
        The output of :func:`control_comparison`.
    condition : str
        The ``label`` of one of ``comp.conditions``; an unknown label raises ``ValueError``.
    path : str or Path, optional
        Where to save the figure as PNG (default: not saved).
    dpi : int
        Resolution of the saved PNG [dots per inch] (default 110).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas, not shown).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = [n for (c, n) in comp.results if c == condition]
    if not names:
        raise ValueError(f"unknown condition {condition!r}")
    fig = Figure(figsize=(11.5, 7.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    sup = None
    for n in names:
        rs, rd = comp.results[(condition, n)]
        col, ls = _COLOR.get(n, None), _STYLE.get(n, "-")
        lw = 2.2 if n == FIXED else 1.6
        if rs is not None:
            si = step_info(rs)
            lab = f"{_LABEL.get(n, n)}: rise {si.rise_time * 1e3:.1f} ms" if math.isfinite(si.rise_time) \
                else f"{_LABEL.get(n, n)}: never reaches 90 %"
            axes[0, 0].plot(rs.t * 1e3, (rs["x"] - rs["x"][0]) * 1e3, color=col, ls=ls, lw=lw, label=lab)
            axes[1, 0].plot(rs.t * 1e3, rs["p1"] * 1e-6, color=col, ls="-", lw=1.1)
            axes[1, 0].plot(rs.t * 1e3, rs["p2"] * 1e-6, color=col, ls="--", lw=1.1)
            sup = rs.actuator.supply
            if n == FIXED:
                axes[0, 0].plot(rs.t * 1e3, (rs["x_command"] - rs["x"][0]) * 1e3, color="0.6", ls="-.", lw=1.0,
                                label="command")
        if rd is not None:
            exp = rd.experiment
            f = rd["force_actuator"]
            f0 = float(np.interp(exp.start_time, rd.t, f))
            fm = max_disturbance_force(rd)
            axes[0, 1].plot(rd.t * 1e3, (f - f0) * 1e-3, color=col, ls=ls, lw=lw,
                            label=f"{_LABEL.get(n, n)}: max {fm / 1e3:.2f} kN")
            axes[1, 1].plot(rd.t * 1e3, rd["p1"] * 1e-6, color=col, ls="-", lw=1.1)
            axes[1, 1].plot(rd.t * 1e3, rd["p2"] * 1e-6, color=col, ls="--", lw=1.1)
    d = comp.disturbance
    axes[0, 1].axvspan(d.start_time * 1e3, (d.start_time + d.pulse_duration) * 1e3, color="0.85", alpha=0.5,
                       label="sin² velocity pulse")
    if sup is not None:
        for ax in axes[1]:
            for val in {sup.supply_pressure_1, sup.supply_pressure_2}:
                ax.axhline(val * 1e-6, color="0.5", ls="-.", lw=0.9)
            ax.text(0.02, sup.supply_pressure_1 * 1e-6, f" supply {sup.supply_pressure_1 * 1e-6:.3g} MPa",
                    transform=ax.get_yaxis_transform(), ha="left", va="bottom", fontsize=8, color="0.3",
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7, "pad": 1.0}, clip_on=False)
    axes[0, 0].set_title("Step response (Figs. 6-7 analogue)", fontsize=10)
    axes[0, 0].set_ylabel("position change [mm]")
    axes[0, 1].set_title("Disturbance force (Figs. 8-9 analogue)", fontsize=10)
    axes[0, 1].set_ylabel("actuator force change F - F(t0) [kN]")
    axes[1, 0].set_title("Chamber pressures during the step (p1 solid, p2 dashed)", fontsize=10)
    axes[1, 1].set_title("Chamber pressures during the disturbance (p1 solid, p2 dashed)", fontsize=10)
    for ax in axes[1]:
        ax.set_ylabel("pressure [MPa]")
    for ax in axes.flat:
        ax.set_xlabel("time [ms]")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7.5, loc="lower right", framealpha=0.9)
    axes[0, 1].legend(fontsize=7.5, loc="best", framealpha=0.9)
    cond = next((c for c in comp.conditions if c.label == condition), None)
    fig.suptitle(f"Fixed vs independent area control: {condition}"
                 + (f" ({cond.description})" if cond and cond.description else ""), fontsize=11, fontweight="bold")
    place_subplots(fig, left=0.7, right=0.2, bottom=0.62, top=0.7, wspace=0.85, hspace=0.82)
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig


def plot_improvements(comp: ControlComparison, path: str | Path | None = None, dpi: int = 110) -> Figure:
    """Grouped bars: relative improvement over the fixed-area valve, per condition and law.

    Parameters
    ----------
    comp : ControlComparison
        The output of :func:`control_comparison`; its ``improvements`` table is drawn.
    path : str or Path, optional
        Where to save the figure as PNG (default: not saved).
    dpi : int
        Resolution of the saved PNG [dots per inch] (default 110).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas, not shown).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    imp = comp.improvements
    conds = [c.label for c in comp.conditions]
    laws = list(dict.fromkeys(imp["law"]))
    fig = Figure(figsize=(11.5, 4.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3, sharey=False)
    w = 0.8 / max(1, len(laws))
    y = np.arange(len(conds))
    for ax, col, ttl in zip(axes, ("rise_time_improvement_pct", "force_improvement_pct", "energy_improvement_pct"),
                            ("rise time (step)", "max disturbance force", "supply energy (step)")):
        for j, law in enumerate(laws):
            vals = [float(imp[(imp.condition == c) & (imp.law == law)][col].iloc[0]) for c in conds]
            pos = y - 0.4 + w * (j + 0.5)
            ax.barh(pos, np.nan_to_num(vals), height=w, color=_COLOR.get(law), label=_LABEL.get(law, law))
            for p_, v in zip(pos, vals):
                if not math.isfinite(v):
                    ax.text(0, p_, " n/a", va="center", fontsize=7)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_yticks(y)
        ax.set_yticklabels(conds if ax is axes[0] else [], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(f"{ttl}: improvement [%]", fontsize=10)
        ax.set_xlabel("better than fixed area →")
        ax.grid(True, axis="x", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8.5, framealpha=0.9)
    fig.suptitle("Independent area control vs the fixed-area valve with the same maximum areas", fontsize=11,
                 fontweight="bold")
    place_subplots(fig, left=2.05, right=0.2, bottom=0.92, top=0.7, wspace=0.3)  # the legend below the panels
    if path is not None:
        fig.savefig(str(path), dpi=dpi, format="png")
    return fig
