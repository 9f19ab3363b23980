"""Section: the paper's behaviour-based design procedure on the compliance curve."""

from __future__ import annotations

import math

import pandas as pd

from ..studies.compliance import plot_compliance
from ..studies.design import StiffnessSimulations, design_compliance
from . import figures
from .compliance import ComplianceCurve
from .context import PaperContext
from .html import esc, figure, fmt, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build"]

#: The section's heading (the assembler numbers it).
TITLE = 'Behaviour-based design example'
#: The progress line printed when the section starts.
PROGRESS = "behaviour-based design example ..."


def build(ctx: PaperContext) -> str:
    """Run the design procedure for two requirements relative to the rigid actuator, draw and tabulate it.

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
    curve: ComplianceCurve = ctx.parts["compliance"]
    grid, cdf, rg = curve.grid, curve.table, curve.rigid
    r_rigid, f_rigid = float(rg.rise_time), float(rg.max_disturbance_force)
    examples = []
    if math.isfinite(r_rigid) and math.isfinite(f_rigid):
        examples = [("at most 10 % slower and 20 % gentler than the rigid actuator", 1.10 * r_rigid, 0.80 * f_rigid),
                    ("at most 2 % slower and 40 % gentler than the rigid actuator", 1.02 * r_rigid, 0.60 * f_rigid)]
    design_rows = []
    design_text = []
    p_design = out / "design_example.png"
    first = None
    sims = StiffnessSimulations(act, step, dist)  # the four designs share the grid's simulations
    for label, rmax, fmax in examples:
        for prio in ("speed", "compliance"):
            d = design_compliance(sims, rmax, fmax, prio, grid)
            first = first or d
            o = d.optimum or d.closest
            design_rows.append({"requirement": label, "max rise [ms]": rmax * 1e3, "max force [kN]": fmax / 1e3,
                                "priority": prio, "feasible": d.feasible,
                                "feasible range [N/m]": ("—" if d.feasible_range is None else
                                                         f"{d.feasible_range[0]:.4g} .. {d.feasible_range[1]:.4g}"),
                                "chosen / closest k [N/m]": o.stiffness, "rise [ms]": o.rise_time * 1e3,
                                "force [kN]": o.max_disturbance_force / 1e3, "violation": o.violation,
                                "simulations": d.evaluations})
            if prio == "speed":
                design_text.append(f"<li>{esc(label)}: {esc(d.message()).replace(chr(10), '<br>')}</li>")
    numbers["design"] = design_rows
    if first is not None:
        figures.draw(p_design, plot_compliance, cdf, p_design, title="Design example: " + examples[0][0],
                     rise_limit=examples[0][1], force_limit=examples[0][2], feasible=first.feasible_range)
        files.append(p_design)
    design_ok = first is not None and first.monotone and len(first.intervals) == 1
    design_verdict = ("The paper's procedure works as described in our model: because the rise time falls and "
                      "the force rises with stiffness, the feasible set is one interval whose ends are set by the "
                      "speed limit (soft end) and the force limit (stiff end)." if design_ok else
                      "The curves are not monotone (or the feasible set is not one interval) on this preset, so "
                      "the paper's two-ended procedure needs care: the result lists every feasible interval.")
    unsettled_html = ""
    if first is not None:
        bad = [(k, why) for k, ok, why in zip(first.grid, first.settled, first.reasons) if not ok]
        unsettled_html = unsettled_note([f"k = {k:.3g} N/m" for k, _ in bad], [w for _, w in bad],
                                        "are excluded from the feasible ranges, the optima and the closest designs")
    ddf = pd.DataFrame(design_rows)
    p = out / "design_example.csv"
    ddf.to_csv(p, index=False)
    files.append(p)
    return f"""{figure(p_design, "design example") if first is not None else ""}
<p>The paper's procedure: translate the speed requirement and the disturbance-force limit into a range of
intrinsic compliance using the curves of Figs. 4-5, then pick the stiffest stiffness in range when speed has
priority or the softest when compliance has priority. <code>design_compliance</code> does this on the grid
above, refines each boundary of the feasible range with a few batched bisection-like rounds (brackets 64 times
finer than the grid) and checks the chosen point by simulation. The requirements are stated relative to the
rigid actuator of this preset, so the example is meaningful for any preset; the second is deliberately too
tight and shows the infeasible answer with the closest design (smallest normalised violation
max(rise/limit − 1, force/limit − 1)). A design counts only if it comes to rest: in the last quarter of both experiments nothing may still
move by more than 2 % of the commanded change (position), of the supply-return range (pressures) or of the
valve's range (openings), and its closed loop must be stable at rest. The shaded band in the figure is the feasible range of the first
requirement.</p>
{unsettled_html}
<ul>{''.join(design_text)}</ul>
{table(ddf, {"max rise [ms]": fmt(1, 4), "max force [kN]": fmt(1, 4), "chosen / closest k [N/m]": fmt(1, 4),
              "rise [ms]": fmt(1, 4), "force [kN]": fmt(1, 4), "violation": fmt(1, 3)})}
<div class="verdict {'holds' if design_ok else 'partly'}">{design_verdict}</div>
"""
