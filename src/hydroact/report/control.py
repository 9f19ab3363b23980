"""Section: fixed vs independent area control at several load conditions (Figs. 6-9 analogue)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..metrics import energy as _energy
from ..simulate import simulate_batch
from ..studies.control import (
    FIXED,
    LAWS,
    control_comparison,
    controllers_for,
    plot_control_responses,
    plot_improvements,
)
from . import figures
from .context import PaperContext
from .html import esc, figure, fmt, pct, plural, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build"]

#: The section's heading (the assembler numbers it).
TITLE = 'Fixed vs independent area control (Figs. 6-9 analogue)'
#: The progress line printed when the section starts.
PROGRESS = "fixed vs independent area control (Figs. 6-9) ..."


def build(ctx: PaperContext) -> str:
    """Compare the fixed-area spool with the independent-area laws, draw the responses and improvements.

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
    cc = control_comparison(act, step=step, disturbance=dist)
    p = out / "control_responses_table.csv"
    cc.table.to_csv(p, index=False)
    files.append(p)
    p = out / "control_improvements.csv"
    cc.improvements.to_csv(p, index=False)
    files.append(p)
    # the off-design condition of the figure: the most opposing external force
    forced = [c for c in cc.conditions if "piston.external_force" in c.overrides]
    off = min(forced, key=lambda c: c.overrides["piston.external_force"]).label if forced else cc.conditions[0].label
    p_ctrl = out / "fig6_9_control_responses.png"
    figures.draw(p_ctrl, plot_control_responses, cc, off, p_ctrl)
    files.append(p_ctrl)
    p_imp = out / "control_improvements.png"
    figures.draw(p_imp, plot_improvements, cc, p_imp)
    files.append(p_imp)
    imp = cc.improvements
    max_opp = (act.stall_force - act.load.stiffness * abs(step.amplitude)) / act.stall_force
    opp_text = (f"An opposing force above (F_stall − K_L·step)/F_stall = {max_opp:.2f} x stall force would exceed the "
                f"stall force at the end of the {step.amplitude * 1e3:g} mm step against the load spring, so none "
                f"larger is used; the negative step with the weaker side-2 supply is half as large for the same "
                f"reason." if max_opp < 0.6 else "The negative step with the weaker side-2 supply is half as large, "
                "so that the lower side-2 stall force can reach it.")

    def count(law: str, col: str) -> tuple[int, int, int, float, float]:
        v = imp[imp.law == law][col].to_numpy(float)
        v = v[np.isfinite(v)]
        if v.size == 0:
            return 0, 0, 0, math.nan, math.nan
        better, same, worse = int(np.sum(v > 1.0)), int(np.sum(np.abs(v) <= 1.0)), int(np.sum(v < -1.0))
        return better, same, worse, float(v.min()), float(v.max())

    # energy check: the same comparison with a critically lapped spool (no null leakage)
    zero_lap = act.with_values(**{"spool.lap_supply_1": 0.0, "spool.lap_return_1": 0.0,
                                  "spool.lap_supply_2": 0.0, "spool.lap_return_2": 0.0})
    ctrls = controllers_for(act)
    bz = simulate_batch([zero_lap.replace(controller=ctrls[FIXED]), act.replace(controller=ctrls[FIXED]),
                         act.replace(controller=ctrls["pressure_compensated"])], step)
    ez = [(_energy(r)["energy_supply"] if r is not None else math.nan) for r in bz.results]
    numbers["energy_check"] = {"fixed_zero_lap": ez[0], "fixed": ez[1], "pressure_compensated": ez[2]}
    laps = (act.spool.lap_supply_1, act.spool.lap_return_1, act.spool.lap_supply_2, act.spool.lap_return_2)

    summary_rows = []
    for law in LAWS:
        row = {"law": law}
        for col, name in (("rise_time_improvement_pct", "rise time"), ("force_improvement_pct", "max force"),
                          ("energy_improvement_pct", "supply energy")):
            better, same, worse, lo, hi = count(law, col)
            n_na = int((imp.law == law).sum()) - better - same - worse
            rng = f" (range {lo:+.1f} .. {hi:+.1f} %)" if math.isfinite(lo) else ""
            row[name] = f"better {better}, same {same}, worse {worse}" + (f", n/a {n_na}" if n_na else "") + rng
        summary_rows.append(row)
    summ_df = pd.DataFrame(summary_rows)
    numbers["control"] = {r["law"]: {k2: v for k2, v in r.items() if k2 != "law"} for r in summary_rows}
    pc = imp[imp.law == "pressure_compensated"].set_index("condition")
    fm = imp[imp.law == "flow_matched"].set_index("condition")
    assist = [c.label for c in cc.conditions if c.overrides.get("piston.external_force", 0.0) > 0]
    pc_assist_worse = [c for c in assist if pc.loc[c, "rise_time_improvement_pct"] < -1.0]
    b_pc, _, _, lo_pc, hi_pc = count("pressure_compensated", "rise_time_improvement_pct")
    bf_pc, _, _, lof, hif = count("pressure_compensated", "force_improvement_pct")
    _, s_fm, _, _, _ = count("flow_matched", "rise_time_improvement_pct")
    fm_worse = {c: float(v) for c, v in fm["rise_time_improvement_pct"].items() if math.isfinite(v) and v < -1.0}
    ev_all = imp["energy_improvement_pct"].to_numpy(float)
    ev_all = ev_all[np.isfinite(ev_all)]
    loe, hie = (float(ev_all.min()), float(ev_all.max())) if ev_all.size else (math.nan, math.nan)
    # spread among the laws at each condition (the same flow passes the same supply pressure)
    spread = imp.groupby("condition")["energy_independent"].agg(lambda v: (v.max() - v.min()) / v.mean() * 100)
    e_spread = float(spread.max())
    # the paper: benefits shrink as the load approaches the state the fixed valve suits best
    by_force = sorted(forced + [c for c in cc.conditions if not c.overrides], key=lambda c: c.overrides.get(
        "piston.external_force", 0.0))
    pc_gain = [float(pc.loc[c.label, "rise_time_improvement_pct"]) for c in by_force]
    f_ext = [c.overrides.get("piston.external_force", 0.0) for c in by_force]
    shrinking = len(pc_gain) >= 2 and bool(np.all(np.diff(pc_gain) < 0))
    up_to = f"up to {hi_pc:.0f} %" if math.isfinite(hi_pc) else "no finite rise times"
    force_rng = f"({lof:+.0f} .. {hif:+.0f} %)" if math.isfinite(lof) else "(no finite forces)"
    other = imp[imp.law.isin(["flow_matched", "proportional"])]["force_improvement_pct"].to_numpy(float)
    other = other[np.isfinite(other)]
    if other.size:
        worst_other = float(np.max(np.abs(other)))
        other_force = (f"Flow matching and proportional control change the force by at most {worst_other:.1f} %."
                       if worst_other < 5.0 else
                       f"Flow matching and proportional control change the force by {float(other.min()):+.1f} .. "
                       f"{float(other.max()):+.1f} %.")
    else:
        other_force = ""
    ctl_verdict = (
        f"<b>Rise time.</b> Pressure-compensated independent control is faster in {b_pc} of "
        f"{plural(len(cc.conditions), 'condition')} "
        f"({up_to}){', the more so the larger the opposing load' if shrinking else ''}: under an "
        f"opposing load the fixed spool's flow falls with the square root of the drop left across its edges "
        f"as the load pressure rises, while the compensated law "
        f"opens the valves wider (up to the same full-open areas) to keep the commanded flow. "
        + (f"It is <em>slower</em> under assisting loads ({', '.join(esc(c) for c in pc_assist_worse)}, "
           f"down to {lo_pc:.0f} %): there the drops exceed the nominal drop and the law throttles the flow back "
           f"to the commanded value, while the fixed spool lets the assisting load drive the piston faster. "
           if pc_assist_worse else "")
        + f"The flow-matched reading is within ±1 % of the fixed valve in {s_fm} of {plural(len(fm), 'condition')}: in "
        f"motion continuity already makes the flow out equal to the flow in, so with equal supplies and matched "
        f"areas the two drops are equal and its modulation factor stays near 1. "
        + ("".join(f"At <b>{esc(c)}</b> it is {-v:.0f} % slower: " for c, v in fm_worse.items())
           + "with a weaker supply on the driving side the supply drop is small, and matching the return "
           "drop to it throttles the outflow and holds a back-pressure in the exhaust chamber. "
           if fm_worse else "")
        + "The proportional law is the spool rebuilt from four valves and behaves like it."
        f"<br><b>Disturbance force.</b> Pressure compensation lowers the maximum force in "
        f"{plural(bf_pc, 'condition')} "
        f"{force_rng}. The time series show why: when the compressed chamber approaches the supply "
        f"pressure the drop across its supply valve vanishes, the compensated gain grows (bounded by the ratio "
        f"limit), and that wider-open valve becomes a relief path back into the supply once the chamber "
        f"pressure passes it; the fixed spool's smaller opening traps more oil and the pressure overshoots "
        f"further above the supply. {other_force}"
        f"<br><b>Supply energy.</b> The independent laws save {loe:+.1f} .. {hie:+.1f} % of the fixed valve's supply "
        f"energy in the step test (negative: they use more), and are within {e_spread:.1f} % of each other, "
        f"because the same displaced volume passes the same "
        f"supply pressure. The difference to the spool is its null leakage: its edges are underlapped "
        f"(laps {', '.join(f'{v * 1e6:+.1g}' for v in laps)} µm) and leak from supply to return whenever it is "
        f"near centre, while a closed independent valve only leaks through its tiny leakage area. With a "
        f"critically lapped spool the fixed-area step takes {ez[0]:.2f} J against {ez[1]:.2f} J underlapped and "
        f"{ez[2]:.2f} J with pressure compensation. So this is a hardware (lap) effect, not a control effect."
    )
    n_cond = len(cc.conditions)
    n_gain = sum(g > 1.0 for g in pc_gain)
    n_loss = sum(g < -1.0 for g in pc_gain)
    if shrinking:
        trend = (f"; its rise-time gain falls steadily from opposing to assisting loads "
                 f"({', '.join(f'{g:+.0f}' for g in pc_gain)} % for external forces "
                 f"{', '.join(f'{fx / 1e3:+.2g}' for fx in f_ext)} kN): a benefit in {plural(n_gain, 'condition')} "
                 f"and a loss in {n_loss}")
        if n_gain and pc_gain[0] > 1.0:
            trend += (", which is the paper's shrinking benefit"
                      + (", except that it turns into a loss under assisting loads, which the paper does not report"
                         if n_loss else ""))
    else:
        trend = ""
    fm_force_better = count("flow_matched", "force_improvement_pct")[0]
    paper_ctrl = (
        "<b>Against the paper.</b> The paper finds independent control better in both active and passive "
        "performance, with benefits that shrink near the load state the fixed valve suits best. In our model: "
        f"the pressure-compensated reading is faster in {b_pc} and gentler in {bf_pc} of {plural(n_cond, 'condition')}"
        + trend
        + f". The flow-matched reading, closest to the paper's wording, is within ±1 % of the fixed valve in "
        f"{s_fm} of {plural(n_cond, 'condition')} for rise time"
        + (" and does not reduce the disturbance force" if fm_force_better == 0 else
           f" and reduces the disturbance force in {fm_force_better}")
        + (": in our model the paper's finding holds only for the pressure-compensated reading, and only where the "
           "load opposes the motion or is small." if b_pc > 0 else ": in our model the paper's finding does not hold."))
    from ..metrics import settling

    not_at_rest = [(f"{c}, {n} ({kind})", settling(r).reason)
                   for (c, n), pair in cc.results.items() for kind, r in zip(("step", "disturbance"), pair)
                   if r is not None and not settling(r).settled]
    unsettled_html = unsettled_note([a for a, _ in not_at_rest], [b for _, b in not_at_rest],
                                    "are shown all the same; read their numbers as those of responses still moving")
    show = imp.copy()
    return f"""{figure(p_ctrl, "control responses")}
<p>Step responses (Figs. 6-7) and disturbance forces (Figs. 8-9) of the fixed-area 4-way spool and of
independent area control under the three readings of the paper's law, overlaid, at the off-design condition
<b>{esc(off)}</b> (the condition with the largest opposing load). All controllers use the preset's feedback
gains, and the independent valves have the spool's full-open areas as their maximum areas (same hardware
limits). The lower panels show the chamber pressures of the same runs.</p>
{figure(p_imp, "improvements")}
<p>Relative improvement over the fixed-area valve (positive = independent control better: shorter rise time,
smaller maximum disturbance force, less supply energy in the step test) at every load condition.
Conditions: {'; '.join(esc(c.label + ': ' + c.description) for c in cc.conditions)}. {opp_text}
"n/a" = the step never reaches 90 % of the command.</p>
{unsettled_html}
<div class="verdict partly">{ctl_verdict}</div>
<div class="verdict partly">{paper_ctrl}</div>
<h3>Summary per law (better / same / worse than fixed area, threshold ±1 %)</h3>
{table(summ_df)}
<h3>Improvement table</h3>
{table(show, {"rise_time_fixed": fmt(1e3), "rise_time_independent": fmt(1e3), "force_fixed": fmt(1e-3),
               "force_independent": fmt(1e-3), "energy_fixed": fmt(1, 4), "energy_independent": fmt(1, 4),
               "rise_time_improvement_pct": pct, "force_improvement_pct": pct, "energy_improvement_pct": pct},
        {"rise_time_fixed": "rise fixed [ms]", "rise_time_independent": "rise indep. [ms]",
         "rise_time_improvement_pct": "rise impr. [%]", "force_fixed": "force fixed [kN]",
         "force_independent": "force indep. [kN]", "force_improvement_pct": "force impr. [%]",
         "energy_fixed": "energy fixed [J]", "energy_independent": "energy indep. [J]",
         "energy_improvement_pct": "energy impr. [%]"})}
"""
