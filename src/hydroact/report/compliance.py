"""Section: rise time and disturbance force vs accumulator stiffness (Figs. 4-5 analogue)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..actuator import Actuator
from ..experiments import Disturbance
from ..studies.compliance import compliance_study, plot_compliance, stiffness_grid
from . import figures
from .context import PaperContext
from .html import esc, figure, fmt, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build", "ComplianceCurve"]

#: The section's heading (the assembler numbers it).
TITLE = 'Compliance: rise time and disturbance force vs accumulator stiffness (Figs. 4-5 analogue)'
#: The progress line printed when the section starts.
PROGRESS = "compliance study (Figs. 4-5) ..."


@dataclass(frozen=True)
class ComplianceCurve:
    """What this section leaves for the design example and the Pareto front (``ctx.parts["compliance"]``).

    Parameters
    ----------
    grid : ndarray
        The stiffness grid [N/m].
    table : pandas.DataFrame
        One row per stiffness plus the rigid row (``rigid`` column), as from
        :func:`~hydroact.studies.compliance.compliance_study`.
    rigid : pandas.Series
        The no-accumulator row.
    rise_monotone : bool
        The rise time falls with stiffness over the whole grid.
    force_monotone : bool
        The disturbance force rises with stiffness over the whole grid.
    """

    grid: np.ndarray
    table: pd.DataFrame
    rigid: pd.Series
    rise_monotone: bool
    force_monotone: bool


def _monotone(y: np.ndarray, increasing: bool, rtol: float = 1e-4) -> bool:
    d = np.diff(y)
    tol = rtol * np.abs(y[:-1])
    return bool(np.all(d >= -tol)) if increasing else bool(np.all(d <= tol))


def _change(name: str, first: float, last: float, scale: float, unit: str, k0: float, k1: float) -> str:
    """"The NAME falls/rises from A at k0 to B at k1", both numbers shown alike; "stays at" when within 0.1 %."""
    if abs(last - first) <= 1e-3 * max(abs(first), abs(last)):
        return f"The {name} stays at about {first * scale:.4g} {unit} from {k0:.3g} to {k1:.3g} N/m"
    verb = "rises" if last > first else "falls"
    return (f"The {name} {verb} from {first * scale:.4g} {unit} at {k0:.3g} N/m "
            f"to {last * scale:.4g} {unit} at {k1:.3g} N/m")


def _non_monotone(k: np.ndarray, y: np.ndarray, increasing: bool, rtol: float = 1e-4) -> tuple[float, float] | None:
    """The stiffness span over which ``y`` breaks the expected direction, or ``None`` if it never does."""
    d = np.diff(y)
    tol = rtol * np.abs(y[:-1])
    bad = np.nonzero(d < -tol if increasing else d > tol)[0]
    if bad.size == 0:
        return None
    return float(k[bad[0]]), float(k[bad[-1] + 1])


def _stop_text(ctx: PaperContext, with_acc: Actuator, cdf: pd.DataFrame) -> tuple[str, float]:
    """Where the accumulators already rest on their upper stops at rest, from the rest pressures.

    Returns the sentence and that stiffness [N/m] (0 when the stops play no part on the grid).
    """
    from ..model.assembly import assemble

    acc = with_acc.accumulator_1
    if acc is None or acc.travel_max is None:
        return "", 0.0
    try:
        y0 = assemble(with_acc, ctx.step).y0
    except Exception:  # no rest state: the table's error column says why
        return "", 0.0
    pa = with_acc.fluid.ambient_pressure
    k_stop = max((y0[2] - pa) * acc.area, (y0[3] - pa) * acc.area) / acc.travel_max
    k = cdf[~cdf.rigid].stiffness.to_numpy()
    if not k[0] < k_stop:
        return "", 0.0
    return (f"Below k ≈ {k_stop:.3g} N/m an accumulator (travel {acc.travel_max * 1e3:g} mm, {acc.area * 1e4:.3g} cm²) "
            f"rests on its upper stop already at rest, pressed there by the chamber pressure "
            f"({max(y0[2], y0[3]) / 1e6:.3g} MPa): its spring then takes no part, the stop contact and the oil in "
            f"the accumulator set the compliance, and the softest points of the curves describe that, not a soft "
            f"spring."), float(k_stop)


def _kink_text(act: Actuator, g: pd.DataFrame) -> str:
    """Where the compressed chamber first passes the supply pressure in the disturbance, and what the curve does."""
    ps = max(act.supply.supply_pressure_1, act.supply.supply_pressure_2)
    gg = g[np.isfinite(g.peak_pressure_disturbance) & np.isfinite(g.max_disturbance_force)]
    above = gg.peak_pressure_disturbance.to_numpy() > ps
    if not above.any() or above.all():
        if above.all():
            return (f"In every disturbance run the compressed chamber passes the supply pressure ({ps / 1e6:.3g} MPa), "
                    f"so its supply valve passes oil back into the supply at every stiffness.")
        return f"In every disturbance run the compressed chamber stays below the supply pressure ({ps / 1e6:.3g} MPa)."
    i = int(np.argmax(above))
    k, f = gg.stiffness.to_numpy(), gg.max_disturbance_force.to_numpy()
    lead = f"From k ≈ {k[i]:.3g} N/m on" if above[i:].all() else f"At some stiffnesses, first at k ≈ {k[i]:.3g} N/m"
    text = (f"{lead}, the compressed chamber passes the supply pressure ({ps / 1e6:.3g} MPa; "
            f"{gg.peak_pressure_disturbance.iloc[i] / 1e6:.3g} MPa at that stiffness): its supply valve then passes "
            f"oil back into the supply instead of feeding the chamber, which is where the force curve bends")
    if 1 <= i <= k.size - 2:
        lo = np.log(f[i] / f[i - 1]) / np.log(k[i] / k[i - 1])
        hi = np.log(f[i + 1] / f[i]) / np.log(k[i + 1] / k[i])
        text += (f" (its slope d log F / d log k is {lo:.2f} just below and {hi:.2f} just above, so the force "
                 f"rises {'more slowly' if hi < lo else 'faster'} from there)")
    return text + "."


def _window_text(dist: Disturbance, g: pd.DataFrame) -> str:
    """Which window the disturbance force is measured in, and how much the other window would give."""
    t0, t1 = dist.start_time * 1e3, (dist.start_time + dist.pulse_duration) * 1e3
    text = (f"The disturbance force is max |F(t) − F(t0)| while the pulse acts ({t0:g} .. {t1:g} ms; "
            f"<code>max_disturbance_force(window=\"pulse\")</code>).")
    gg = g[np.isfinite(g.max_disturbance_force) & np.isfinite(g.max_disturbance_force_all)]
    if len(gg):
        ratio = gg.max_disturbance_force_all.to_numpy() / gg.max_disturbance_force.to_numpy()
        j = int(np.argmax(ratio))
        if ratio[j] > 1.01:
            r = gg.iloc[j]
            text += (f" Measured to the end of the run instead (<code>window=\"all\"</code>, which adds the "
                     f"controller pushing the load back afterwards), the largest difference is at k = "
                     f"{r.stiffness:.3g} N/m: {r.max_disturbance_force_all / 1e3:.3g} kN instead of "
                     f"{r.max_disturbance_force / 1e3:.3g} kN.")
        else:
            text += " Measured to the end of the run instead, no design's force changes by more than 1 %."
    return text


def build(ctx: PaperContext) -> str:
    """Compute the compliance curves, draw them, check the paper's trends and explain the knees.

    Parameters
    ----------
    ctx : PaperContext
        The report run: configuration, output folder, files and numbers so far.

    Returns
    -------
    str
        The section's HTML after its heading.
    """
    act, step, dist, out, files, numbers = ctx.actuator, ctx.step, ctx.disturbance, ctx.out, ctx.files, ctx.numbers
    quick = ctx.quick
    with_acc, _ = ctx.with_accumulators()
    grid = stiffness_grid(1e4, 1e8, 10 if quick else 30)
    cdf = compliance_study(act, grid, step, dist)
    p = out / "compliance.csv"
    cdf.to_csv(p, index=False)
    files.append(p)
    p_comp = out / "fig4_5_compliance.png"
    figures.draw(p_comp, plot_compliance, cdf, p_comp, title=f"{act.name}: performance vs accumulator stiffness")
    files.append(p_comp)
    g = cdf[~cdf.rigid]
    rg = cdf[cdf.rigid].iloc[0]
    k = g.stiffness.to_numpy()
    rise = g.rise_time.to_numpy()
    force = g.max_disturbance_force.to_numpy()
    fin = np.isfinite(rise) & np.isfinite(force)
    stop_text, k_stop = _stop_text(ctx, with_acc, cdf)
    # the paper's trend is about a spring-loaded accumulator: check it above the stops, on settled designs
    k_from = max(float(k[0]), k_stop)
    sel = fin & (k >= k_from) & g.settled.to_numpy()
    rise_mono = _monotone(rise[sel], increasing=False)
    force_mono = _monotone(force[sel], increasing=True)
    rise_mono_all = _monotone(rise[fin], increasing=False)
    force_mono_all = _monotone(force[fin], increasing=True)
    judged = int(sel.sum()) >= 3
    rigid_fastest = judged and bool(np.isfinite(rg.rise_time) and rg.rise_time <= np.min(rise[sel]) * (1 + 1e-4))
    rigid_stiffest = judged and bool(np.isfinite(rg.max_disturbance_force)
                                     and rg.max_disturbance_force >= np.max(force[sel]) * (1 - 1e-4))
    # the stiffness above which less than 10 % of the rise-time change is left
    def change90(y: np.ndarray) -> float:
        yy, kk = y[fin], k[fin]
        left = np.abs(yy - yy[-1]) <= 0.1 * abs(yy[0] - yy[-1])
        return float(kk[int(np.argmax(left))])

    # the physics scales behind the two knees
    acc = with_acc.accumulator_1
    a_acc = acc.area if acc is not None else 1e-4
    dp_load = (act.load.stiffness * abs(step.amplitude) + abs(act.piston.external_force)) / act.piston.area_1
    v_swept = act.piston.area_1 * abs(step.amplitude)
    k_charge = a_acc ** 2 * dp_load / (0.1 * v_swept)       # accumulator charge volume = 10 % of the swept volume
    v_mid = act.chamber_1.dead_volume + act.piston.area_1 * act.piston.stroke / 2
    k_eq = a_acc ** 2 * act.fluid.bulk_modulus / v_mid        # accumulator compliance A^2/k = oil compliance V/beta
    if dp_load > 0.05 * (act.supply.supply_pressure_1 - act.supply.return_pressure_1):
        knee_text = (f"That knee is where the volume an accumulator takes up when the load pressure builds, about "
                     f"A²Δp/k, becomes small next to the volume the piston sweeps: with A = {a_acc * 1e4:.3g} cm², "
                     f"Δp ≈ {dp_load / 1e6:.3g} MPa (load spring at the end of the step"
                     f"{' plus the external force' if act.piston.external_force else ''}) and {v_swept * 1e6:.3g} cm³ "
                     f"swept, it is 10 % of the swept volume at k ≈ {k_charge:.2g} N/m. Above it the valve flow alone "
                     f"sets the speed.")
    else:
        knee_text = ("This load needs little pressure change at the end of the step (no spring or external force), "
                     "so the accumulators hardly need charging and the rise time barely depends on them; its trend "
                     "then follows the dynamics, not the paper's explanation.")
    ctx.parts["compliance"] = ComplianceCurve(grid, cdf, rg, rise_mono_all, force_mono_all)
    numbers["compliance"] = {
        "rise_time_softest": float(rise[fin][0]), "rise_time_stiffest": float(rise[fin][-1]),
        "rise_time_rigid": float(rg.rise_time), "force_softest": float(force[fin][0]),
        "force_stiffest": float(force[fin][-1]), "force_rigid": float(rg.max_disturbance_force),
        "trend_checked_from": k_from, "rise_monotone": rise_mono, "force_monotone": force_mono,
    }
    holds = judged and rise_mono and force_mono and rigid_fastest and rigid_stiffest
    cls = "holds" if holds else "partly"
    misses = [m for m, ok in (("fewer than three settled points to judge it by", judged),
                              ("the rise time does not fall monotonically with stiffness", rise_mono),
                              ("the force does not rise monotonically with stiffness", force_mono),
                              ("the rigid actuator is not the fastest", rigid_fastest),
                              ("the rigid actuator does not transmit the largest force", rigid_stiffest)) if not ok]
    none_holds = not judged or not (rise_mono or force_mono or rigid_fastest or rigid_stiffest)
    verdict = ("The paper's finding holds in our model: stiffer is faster but transmits larger disturbance "
               "forces, and the rigid actuator is the fastest and the stiffest." if holds else
               f"The paper's finding {'does not hold' if none_holds else 'holds only in part'} here: "
               + "; ".join(misses) + ".")
    mono_note = []
    for name, y, inc in (("rise time", rise, False), ("force", force, True)):
        where = _non_monotone(k[sel], y[sel], increasing=inc)
        if where is not None:
            mono_note.append(f"the {name} is not monotone between {where[0]:.3g} and {where[1]:.3g} N/m")
    kink_text = _kink_text(act, g)
    window_text = _window_text(dist, g)
    unsettled = cdf[~cdf.settled]
    unsettled_html = unsettled_note(
        [("no accumulator" if r.rigid else f"k = {r.stiffness:.3g} N/m") for r in unsettled.itertuples()],
        list(unsettled.unsettled_reason), "are excluded from the paper's trend checks and the design example")
    rise_change = _change("rise time", rise[fin][0], rise[fin][-1], 1e3, "ms", k[fin][0], k[fin][-1])
    force_change = _change("disturbance force", force[fin][0], force[fin][-1], 1e-3, "kN", k[fin][0], k[fin][-1])
    force_trend = "keeps rising" if force_mono else "changes"
    judged_on = "settled designs, above the stops" if k_stop else "settled designs"
    mono_text = ("; " + "; ".join(mono_note)) if mono_note else ""
    return f"""{figure(p_comp, "compliance curves")}
<p>Both accumulators set to each of {len(k)} stiffnesses from {k[0]:.3g} to {k[-1]:.3g} N/m (log grid), plus the
no-accumulator limit (the diamond at the right edge). Left: 10-90 % rise time of a {step.amplitude * 1e3:g} mm
position step; right: maximum change of the actuator force during a sin² velocity pulse of
{dist.peak_velocity:g} m/s peak over {dist.pulse_duration * 1e3:g} ms.</p>
<p>{rise_change} ({rg.rise_time * 1e3:.4g} ms
without accumulators); less than 10 % of that change is left above {change90(rise):.2g} N/m. {knee_text}
{force_change} ({rg.max_disturbance_force / 1e3:.4g} kN without accumulators) and {force_trend} towards the
stiffest designs, because it depends on the total compliance the trapped oil sees: the accumulator's A²/k
equals the oil's own V/β (mid-stroke chamber) at k ≈ {k_eq:.2g} N/m, and only well above that does the
accumulator stop mattering. Monotone from {k_from:.3g} N/m up ({judged_on}): rise time
{'yes' if rise_mono else 'no'}, force {'yes' if force_mono else 'no'}{mono_text}. {stop_text}
{kink_text} {window_text}</p>
{unsettled_html}
<div class="verdict {cls}">{esc(verdict)} The paper's explanation: a soft accumulator is
another place for the fluid to go, so a disturbance does not compress trapped oil (smaller force), but the
valve flow must first fill it before the piston moves against the load spring (slower rise). The trend of
the rise time needs that load pressure: with a purely inertial load our model can give a
<em>shorter</em> 10-90 % rise with soft accumulators (docs/model.md).</div>
{table(cdf[["stiffness", "rise_time", "overshoot", "settling_time", "max_disturbance_force", "energy_supply_step",
            "settled"]],
        {"stiffness": fmt(1, 4), "rise_time": fmt(1e3), "settling_time": fmt(1e3), "overshoot": fmt(1, 3),
         "max_disturbance_force": fmt(1e-3), "energy_supply_step": fmt(1, 4),
         "settled": lambda v: "yes" if v else "no"},
        {"stiffness": "stiffness [N/m]", "rise_time": "rise time [ms]", "overshoot": "overshoot [%]",
         "settling_time": "settling (2 %) [ms]", "max_disturbance_force": "max dist. force [kN]",
         "energy_supply_step": "step supply energy [J]", "settled": "at rest by the end"})}
"""
