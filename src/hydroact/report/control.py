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
from .claims import Claim, trend
from .context import PaperContext
from .html import esc, figure, fmt, pct, plural, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build"]

#: The section's heading (the assembler numbers it).
TITLE = 'Fixed vs independent area control (Figs. 6-9 analogue)'
#: The progress line printed when the section starts.
PROGRESS = "fixed vs independent area control (Figs. 6-9) ..."


#: An independent law counts as better (worse) than the fixed valve beyond this improvement [%].
THRESHOLD = 1.0


def _where(d: dict, above: bool) -> list[str]:
    """The conditions of ``d`` whose value is beyond +THRESHOLD (``above``) or below -THRESHOLD."""
    return [c for c, v in zip(d["conditions"], d["values"])
            if math.isfinite(v) and (v > THRESHOLD if above else v < -THRESHOLD)]


def _column(imp: pd.DataFrame, law: str, col: str) -> dict:
    """One law's improvement column, by condition, as claim data (table and column named for the check)."""
    sub = imp[imp.law == law]
    return {"table": "control_improvements.csv", "law": law, "column": col,
            "conditions": list(sub.condition), "values": [float(v) for v in sub[col]]}


def _listed(labels: list[str]) -> str:
    return "; ".join(labels) if labels else "none"


def _better_worse(ctx: PaperContext, key: str, d: dict, who: str, better: str, worse: str) -> str:
    """"WHO is BETTER (beyond 1 %) at: ...; WORSE at: ..." over exactly the conditions where each holds."""
    up, down = _where(d, True), _where(d, False)
    v = [x for x in d["values"] if math.isfinite(x)]
    d = dict(d, better=up, worse=down, n_finite=len(v))
    n = plural(len(d["values"]), "condition")
    if not up:
        parts = [f"{who} is {better} by more than {THRESHOLD:g} % in none of the {n}"]
    elif len(up) == len(d["values"]):
        parts = [f"{who} is {better} by more than {THRESHOLD:g} % in all {n} (by up to {max(v):.1f} %)"]
    else:
        parts = [f"{who} is {better} by more than {THRESHOLD:g} % in {len(up)} of {n} ({_listed(up)}; by up to "
                 f"{max(v):.1f} %)"]
    if down:
        parts.append(f"{worse} in {len(down)} ({_listed(down)}; by up to {-min(v):.1f} %)")
    same = len(v) - len(up) - len(down)
    if same:
        parts.append(f"within ±{THRESHOLD:g} % in {same}")
    n_na = len(d["values"]) - len(v)
    if n_na:
        parts.append(f"n/a in {n_na}")
    return ctx.claim(Claim(key, "; ".join(parts) + ".", d,
                           lambda d: _where(d, True) == d["better"] and _where(d, False) == d["worse"],
                           f"the conditions listed are exactly those with improvement > +{THRESHOLD:g} % (better) "
                           f"and < -{THRESHOLD:g} % (worse) in the table"))


def _energy_claims(ctx: PaperContext, imp: pd.DataFrame, ez: list[float], laps: tuple[float, ...]) -> str:
    """The supply-energy comparison and the counterfactual that tests the lap explanation."""
    ev = imp["energy_improvement_pct"].to_numpy(float)
    spread = imp.groupby("condition")["energy_independent"].agg(lambda v: (v.max() - v.min()) / v.mean() * 100)
    d = {"table": "control_improvements.csv", "values": ev, "spread": spread.to_dict()}
    said = []
    if np.isfinite(ev).any():
        lo, hi, e_spread = float(np.nanmin(ev)), float(np.nanmax(ev)), float(spread.max())
        d.update(lo=lo, hi=hi, largest_spread=e_spread)
        said.append(ctx.claim(Claim(
            "control.energy_range", f"In the step tests the independent laws' supply energy is {lo:+.1f} .. "
            f"{hi:+.1f} % below the fixed valve's (negative: above it), and the laws are within {e_spread:.1f} % of "
            f"each other at every condition.", d,
            lambda d: math.isclose(np.nanmin(d["values"]), d["lo"]) and math.isclose(np.nanmax(d["values"]), d["hi"])
            and math.isclose(max(d["spread"].values()), d["largest_spread"]),
            "lo, hi: the extremes of energy_improvement_pct; the spread: (max - min) / mean of energy_independent "
            "per condition, its largest value")))
    de = {"table": "energy_check.csv", "fixed_zero_lap": ez[0], "fixed": ez[1], "pressure_compensated": ez[2]}
    lap = (f"The spool's edges are lapped {', '.join(f'{v * 1e6:+.1g}' for v in laps)} µm. Rerun with a critically "
           f"lapped spool, the fixed-area step takes {ez[0]:.2f} J against {ez[1]:.2f} J as built and {ez[2]:.2f} J "
           f"with pressure compensation")
    rule = "|E(zero lap) - E(pressure compensated)| against half of |E(fixed) - E(pressure compensated)|"
    said.append(ctx.claim(
        Claim("control.energy_lap_cause", lap + ": the lap (the spool's null leakage) accounts for most of the "
              "difference, a hardware effect rather than a control effect.", de,
              lambda d: abs(d["fixed_zero_lap"] - d["pressure_compensated"])
              <= 0.5 * abs(d["fixed"] - d["pressure_compensated"]), rule),
        Claim("control.energy_lap_cause", lap + ": the lap accounts for less than half of the difference.", de,
              lambda d: abs(d["fixed_zero_lap"] - d["pressure_compensated"])
              > 0.5 * abs(d["fixed"] - d["pressure_compensated"]), rule)))
    return " ".join(t for t in said if t)


def _paper_claims(ctx: PaperContext, imp: pd.DataFrame, by_force: list, f_ext: list[float]) -> str:
    """Where each law is both faster and gentler (the paper's finding), and how the gain runs with the load."""
    said = []
    for law, name in (("pressure_compensated", "pressure-compensated"), ("flow_matched", "flow-matched")):
        r, f = _column(imp, law, "rise_time_improvement_pct"), _column(imp, law, "force_improvement_pct")
        both = [c for c in _where(r, True) if c in _where(f, True)]
        d = {"table": "control_improvements.csv", "law": law, "conditions": r["conditions"],
             "rise": r["values"], "force": f["values"], "both": both}
        said.append(ctx.claim(Claim(
            f"control.paper_{law}", f"The {name} reading is both faster and gentler (each by more than "
            f"{THRESHOLD:g} %) in " + (f"{len(both)} of {plural(len(r['conditions']), 'condition')}: "
                                       f"{_listed(both)}." if both else f"none of the {len(r['conditions'])}."), d,
            lambda d: [c for c, a, b in zip(d["conditions"], d["rise"], d["force"])
                       if a > THRESHOLD and b > THRESHOLD] == d["both"],
            f"the conditions listed are exactly those with both improvements > {THRESHOLD:g} %")))
    pc = imp[imp.law == "pressure_compensated"].set_index("condition")
    gain = [float(pc.loc[c.label, "rise_time_improvement_pct"]) for c in by_force]
    ok = [i for i, v in enumerate(gain) if math.isfinite(v)]
    if len(ok) >= 2:
        said.append(ctx.claim(trend(
            "control.pc_gain_trend", "pressure-compensated rise-time gain", [f_ext[i] for i in ok],
            [gain[i] for i in ok], 1.0, "%", x_name="F_ext", x_unit="N",
            context={"table": "control_improvements.csv", "conditions": [by_force[i].label for i in ok],
                     "column": "rise_time_improvement_pct"})
            ) + " (negative F_ext opposes the step).")
    return " ".join(t for t in said if t)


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
        better = int(np.sum(v > THRESHOLD))
        same, worse = int(np.sum(np.abs(v) <= THRESHOLD)), int(np.sum(v < -THRESHOLD))
        return better, same, worse, float(v.min()), float(v.max())

    # energy check: the same comparison with a critically lapped spool (no null leakage)
    zero_lap = act.with_values(**{"spool.lap_supply_1": 0.0, "spool.lap_return_1": 0.0,
                                  "spool.lap_supply_2": 0.0, "spool.lap_return_2": 0.0})
    ctrls = controllers_for(act)
    bz = simulate_batch([zero_lap.replace(controller=ctrls[FIXED]), act.replace(controller=ctrls[FIXED]),
                         act.replace(controller=ctrls["pressure_compensated"])], step)
    ez = [(_energy(r)["energy_supply"] if r is not None else math.nan) for r in bz.results]
    numbers["energy_check"] = {"fixed_zero_lap": ez[0], "fixed": ez[1], "pressure_compensated": ez[2]}
    p = out / "energy_check.csv"
    pd.DataFrame([{"case": "fixed_zero_lap", "energy_supply": ez[0]}, {"case": "fixed", "energy_supply": ez[1]},
                  {"case": "pressure_compensated", "energy_supply": ez[2]}]).to_csv(p, index=False)
    files.append(p)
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
    # the conditions in the order of the external force (the paper: benefits shrink towards the fixed valve's state)
    by_force = sorted(forced + [c for c in cc.conditions if not c.overrides], key=lambda c: c.overrides.get(
        "piston.external_force", 0.0))
    f_ext = [c.overrides.get("piston.external_force", 0.0) for c in by_force]
    rise_text = " ".join(_better_worse(ctx, f"control.rise_{law}", _column(imp, law, "rise_time_improvement_pct"),
                                       f"The {law.replace('_', '-')} law", "faster", "slower")
                         for law in LAWS)
    force_text = " ".join(_better_worse(ctx, f"control.force_{law}", _column(imp, law, "force_improvement_pct"),
                                        f"The {law.replace('_', '-')} law", "gentler", "harsher") for law in LAWS)
    ctl_verdict = (f"<b>Rise time</b> (against the fixed valve). {rise_text}<br><b>Disturbance force.</b> "
                   f"{force_text}<br><b>Supply energy.</b> {_energy_claims(ctx, imp, ez, laps)}")
    paper_ctrl = ("<b>Against the paper.</b> The paper finds independent control better in both active and passive "
                  "performance, with benefits that shrink near the load state the fixed valve suits best. In our "
                  f"model. {_paper_claims(ctx, imp, by_force, f_ext)}")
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
