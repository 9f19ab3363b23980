"""Section: the paper's behaviour-based design procedure on the compliance curve."""

from __future__ import annotations

import math

import pandas as pd

from ..studies.compliance import plot_compliance
from ..studies.design import CLIFF_CHANGE, PERTURBATION, RESOLUTION, StiffnessSimulations, design_compliance
from ..studies.design_result import DesignResult, limit_words as _words
from . import figures
from .compliance import ComplianceCurve
from .context import PaperContext
from .html import esc, figure, fmt, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build", "set_text"]

#: The section's heading (the assembler numbers it).
TITLE = 'Behaviour-based design example'
#: The progress line printed when the section starts.
PROGRESS = "behaviour-based design example ..."


def set_text(d: DesignResult) -> str:
    """The feasible set of a design as one line: its intervals [N/m], or "none".

    Parameters
    ----------
    d : DesignResult
        A design.

    Returns
    -------
    str
        ``"a .. b; c .. d"`` with four significant digits, or ``"none"``.
    """
    return "; ".join(f"{lo:.4g} .. {hi:.4g}" for lo, hi in d.intervals) or "none"


def _ends_html(d: DesignResult) -> str:
    """Each interval of the feasible set with the limits the stiffnesses just outside it miss."""
    out = []
    for (lo, hi), (below, above), (blo, bhi) in zip(d.intervals, d.binding, d.outside):
        soft = "the grid edge" if blo is None else f"{_words(below)} at {blo:.4g}"
        stiff = "the grid edge" if bhi is None else f"{_words(above)} at {bhi:.4g}"
        out.append(f"{lo:.4g} .. {hi:.4g} N/m (softer: {esc(soft)}; stiffer: {esc(stiff)})")
    return "; ".join(out)


def _choice_html(prio: str, d: DesignResult) -> str:
    o = d.optimum
    if o is None:
        c = d.closest
        return (f"no design for priority {prio}; closest k = {c.stiffness:.4g} N/m "
                f"({esc(c.reason or 'misses ' + _words(list(c.failures)))})")
    rb = d.robustness
    rob = "" if rb is None else (" — robust to ±{:.0f} % stiffness".format(100 * rb["perturbation"]) if rb["robust"]
                                 else " — <b>at a cliff</b>: " + esc("; ".join(rb["reasons"])))
    return (f"priority {prio}: k = {o.stiffness:.4g} N/m, rise {o.rise_time * 1e3:.4g} ms, force "
            f"{o.max_disturbance_force / 1e3:.4g} kN{rob}")


def _verdict(first: DesignResult | None) -> tuple[bool, str]:
    """The paper's two-ended procedure holds when the set is one interval bounded by the speed and force limits."""
    if first is None:
        return False, "No design example: the rigid actuator's metrics are not finite."
    one = len(first.intervals) == 1 and first.binding[0] == (["rise_time"], ["force"])
    if one and first.monotone:
        return True, ("The paper's procedure works as described in our model: the rise time falls and the force "
                      "rises with stiffness over the grid, and the feasible set is one interval whose soft end is "
                      "set by the speed limit and whose stiff end by the force limit.")
    why = ([] if first.monotone else ["the curves are not monotone in stiffness"]) + \
        ([f"the feasible set has {len(first.intervals)} intervals"] if len(first.intervals) != 1 else []) + \
        [f"an end is set by {_words(b)}" for pair in first.binding for b in pair if b not in (["rise_time"],
                                                                                            ["force"], [])]
    return False, ("The paper's two-ended procedure does not describe this preset as it stands (" + "; ".join(why)
                   + "): the result lists every feasible interval and what bounds each end.")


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
    design_rows, set_rows, design_text = [], [], []
    p_design = out / "design_example.png"
    first = None
    sims = StiffnessSimulations(act, step, dist)  # the four designs share the grid's simulations
    for label, rmax, fmax in examples:
        chosen = []
        for prio in ("speed", "compliance"):
            d = design_compliance(sims, rmax, fmax, prio, grid)
            first = first or d
            o = d.optimum or d.closest
            rb = d.robustness
            design_rows.append({"requirement": label, "max rise [ms]": rmax * 1e3, "max force [kN]": fmax / 1e3,
                                "priority": prio, "feasible": d.feasible, "feasible set [N/m]": set_text(d),
                                "chosen / closest k [N/m]": o.stiffness, "rise [ms]": o.rise_time * 1e3,
                                "force [kN]": o.max_disturbance_force / 1e3,
                                "peak pressure [MPa]": o.peak_pressure / 1e6, "violation": o.violation,
                                "robust": "—" if rb is None else ("yes" if rb["robust"] else "no: cliff"),
                                "simulations": d.evaluations})
            chosen.append(_choice_html(prio, d))
        # the feasible set depends on the limits only, not on the priority: d is either design's
        set_rows += [{"requirement": label, "low [N/m]": lo, "high [N/m]": hi,
                      "infeasible below [N/m]": blo, "infeasible above [N/m]": bhi,
                      "limits below": " ".join(below), "limits above": " ".join(above)}
                     for (lo, hi), (blo, bhi), (below, above) in zip(d.intervals, d.outside, d.binding)]
        head = (f"feasible set {_ends_html(d)}" if d.feasible else "no feasible design")
        design_text.append(f"<li>{esc(label)} (rise ≤ {rmax * 1e3:.4g} ms, force ≤ {fmax / 1e3:.4g} kN): {head}; "
                           f"{'; '.join(chosen)}</li>")
    numbers["design"] = design_rows
    if first is not None:
        figures.draw(p_design, plot_compliance, cdf, p_design, title="Design example: " + examples[0][0],
                     rise_limit=examples[0][1], force_limit=examples[0][2], feasible=first.intervals,
                     feasible_label="feasible set (every limit)")
        files.append(p_design)
    design_ok, design_verdict = _verdict(first)
    unsettled_html = ""
    if first is not None:
        bad = [(k, why) for k, ok, why in zip(first.grid, first.settled, first.reasons) if not ok]
        unsettled_html = unsettled_note([f"k = {k:.3g} N/m" for k, _ in bad], [w for _, w in bad],
                                        "are excluded from the feasible ranges, the optima and the closest designs")
    ddf = pd.DataFrame(design_rows)
    for name, frame in (("design_example.csv", ddf), ("design_example_set.csv", pd.DataFrame(
            set_rows, columns=["requirement", "low [N/m]", "high [N/m]", "infeasible below [N/m]",
                               "infeasible above [N/m]", "limits below", "limits above"]))):
        frame.to_csv(out / name, index=False)
        files.append(out / name)
    limits = "" if first is None else esc(first.limits_text(main=False))
    return f"""{figure(p_design, "design example") if first is not None else ""}
<p>The paper's procedure: translate the speed requirement and the disturbance-force limit into a range of
intrinsic compliance using the curves of Figs. 4-5, then pick the stiffest stiffness in range when speed has
priority or the softest when compliance has priority. <code>design_compliance</code> scans the grid above,
brackets every end of every feasible interval to {100 * RESOLUTION:.2g} % between a simulated feasible stiffness
and an infeasible one, and takes the optimum from those ends, so it is itself simulated. Besides the two limits a
design must meet: {limits}, and come to rest (in the last quarter of both experiments nothing may still move by
more than 2 % of its range, no oscillation may keep up against the quarter before, and the closed loop must be
stable at rest without dry friction). The optimum is simulated again at
±{100 * PERTURBATION:.0f} % stiffness; a metric moving by more than {100 * CLIFF_CHANGE:.0f} % or a constraint
failing there marks it as a cliff. The requirements are stated relative to the rigid actuator of this preset;
the second is deliberately tight. The shaded bands in the figure are the feasible set of the first requirement,
the same intervals as in the list and the table.</p>
{unsettled_html}
<ul>{''.join(design_text)}</ul>
{table(ddf, {"max rise [ms]": fmt(1, 4), "max force [kN]": fmt(1, 4), "chosen / closest k [N/m]": fmt(1, 4),
              "rise [ms]": fmt(1, 4), "force [kN]": fmt(1, 4), "peak pressure [MPa]": fmt(1, 4),
              "violation": fmt(1, 3)})}
<div class="verdict {'holds' if design_ok else 'partly'}">{esc(design_verdict)}</div>
"""
