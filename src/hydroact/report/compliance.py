"""Section: rise time and disturbance force vs accumulator stiffness (Figs. 4-5 analogue)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..studies.compliance import compliance_study, plot_compliance, stiffness_grid
from .context import PaperContext
from .html import esc, figure, fmt, table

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
    plot_compliance(cdf, p_comp, title=f"{act.name}: performance vs accumulator stiffness")
    files.append(p_comp)
    g = cdf[~cdf.rigid]
    rg = cdf[cdf.rigid].iloc[0]
    k = g.stiffness.to_numpy()
    rise = g.rise_time.to_numpy()
    force = g.max_disturbance_force.to_numpy()
    fin = np.isfinite(rise) & np.isfinite(force)
    sel = fin & (k >= 3e4)
    rise_mono = _monotone(rise[sel], increasing=False)
    force_mono = _monotone(force[sel], increasing=True)
    rise_mono_all = _monotone(rise[fin], increasing=False)
    force_mono_all = _monotone(force[fin], increasing=True)
    rigid_fastest = bool(np.isfinite(rg.rise_time) and rg.rise_time <= np.nanmin(rise) * (1 + 1e-4))
    rigid_stiffest = bool(np.isfinite(rg.max_disturbance_force)
                          and rg.max_disturbance_force >= np.nanmax(force) * (1 - 1e-4))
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
        "rise_monotone_from_3e4": rise_mono, "force_monotone_from_3e4": force_mono,
    }
    holds = rise_mono and force_mono and rigid_fastest and rigid_stiffest
    cls = "holds" if holds else "partly"
    verdict = ("The paper's finding holds in our model: stiffer is faster but transmits larger disturbance "
               "forces, and the rigid actuator is the fastest and the stiffest." if holds else
               "The paper's finding holds only in part here (see the monotonicity notes).")
    mono_note = []
    if not rise_mono_all:
        mono_note.append("the rise time is not monotone below 3e4 N/m")
    if not force_mono_all:
        mono_note.append("the force is not monotone below 3e4 N/m")
    return f"""{figure(p_comp, "compliance curves")}
<p>Both accumulators set to each of {len(k)} stiffnesses from {k[0]:.3g} to {k[-1]:.3g} N/m (log grid), plus the
no-accumulator limit (the diamond at the right edge). Left: 10-90 % rise time of a {step.amplitude * 1e3:g} mm
position step; right: maximum change of the actuator force during a sin² velocity pulse of
{dist.peak_velocity:g} m/s peak over {dist.pulse_duration * 1e3:g} ms.</p>
<p>The rise time {'falls' if rise[fin][0] > rise[fin][-1] else 'changes'} from {rise[fin][0] * 1e3:.3g} ms at {k[fin][0]:.3g} N/m to {rise[fin][-1] * 1e3:.4g} ms at
{k[fin][-1]:.3g} N/m ({rg.rise_time * 1e3:.4g} ms without accumulators); less than 10 % of that change is
left above {change90(rise):.2g} N/m. {knee_text} The disturbance force rises from {force[fin][0] / 1e3:.3g} kN to {force[fin][-1] / 1e3:.4g} kN
({rg.max_disturbance_force / 1e3:.4g} kN without accumulators) and keeps rising to higher stiffnesses, because
it depends on the total compliance the trapped oil sees: the accumulator's A²/k equals the oil's own V/β
(mid-stroke chamber) at k ≈ {k_eq:.2g} N/m, and only well above that does the accumulator stop mattering. Monotone from 3e4 N/m up: rise time
{'yes' if rise_mono else 'no'}, force {'yes' if force_mono else 'no'}{('; ' + '; '.join(mono_note)) if mono_note else ''}.</p>
<div class="verdict {cls}">{esc(verdict)} The mechanism is the one the paper gives: a soft accumulator is
another place for the fluid to go, so a disturbance does not compress trapped oil (smaller force), but the
valve flow must first fill it before the piston moves against the load spring (slower rise). The trend of
the rise time needs that load pressure: with a purely inertial load our model can give a
<em>shorter</em> 10-90 % rise with soft accumulators (docs/model.md).</div>
{table(cdf[["stiffness", "rise_time", "overshoot", "settling_time", "max_disturbance_force", "energy_supply_step"]],
        {"stiffness": fmt(1, 4), "rise_time": fmt(1e3), "settling_time": fmt(1e3), "overshoot": fmt(1, 3),
         "max_disturbance_force": fmt(1e-3), "energy_supply_step": fmt(1, 4)},
        {"stiffness": "stiffness [N/m]", "rise_time": "rise time [ms]", "overshoot": "overshoot [%]",
         "settling_time": "settling (2 %) [ms]", "max_disturbance_force": "max dist. force [kN]",
         "energy_supply_step": "step supply energy [J]"})}
"""
