"""Section: the Pareto front over accumulator stiffness x accumulator area."""

from __future__ import annotations

import math

import numpy as np

from ..metrics import max_disturbance_force as _mdf
from ..metrics import step_info
from ..simulate import simulate_batch
from ..studies.compliance import stiffness_grid, with_stiffness
from ..studies.pareto import pareto_study, plot_pareto
from . import figures
from .compliance import ComplianceCurve
from .context import PaperContext
from .html import figure, fmt, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build"]

#: The section's heading (the assembler numbers it).
TITLE = 'Pareto front over accumulator stiffness x accumulator area'
#: The progress line printed when the section starts.
PROGRESS = "Pareto front ..."


def build(ctx: PaperContext) -> str:
    """Compute the front, draw it, and test whether area and stiffness act only through A²/k.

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
    curve: ComplianceCurve = ctx.parts["compliance"]
    g, rise_mono_all, force_mono_all = curve.table[~curve.table.rigid], curve.rise_monotone, curve.force_monotone
    base_area = (act.accumulator_1.area if act.accumulator_1 is not None else 1e-4)
    areas = [base_area * f for f in ((0.5, 1.0, 2.0) if quick else (0.5, 1.0, 2.0, 4.0))]
    pk = stiffness_grid(1e4, 1e8, 6 if quick else 13)
    pdf = pareto_study(with_stiffness(act, 2e5), {"stiffness": pk, "accumulators.area": areas}, step, dist)
    p = out / "pareto.csv"
    pdf.to_csv(p, index=False)
    files.append(p)
    p_par = out / "pareto_front.png"
    figures.draw(p_par, plot_pareto, pdf.assign(area_cm2=pdf["accumulators.area"] * 1e4), "stiffness", "area_cm2",
                 p_par,
                 labels={"area_cm2": "accumulator area [cm²]", "stiffness": "stiffness", "stiffness_unit": "N/m"},
                 title="Rise time vs disturbance force over accumulator stiffness x accumulator area")
    files.append(p_par)
    front = pdf[pdf.pareto].sort_values("rise_time")
    # does the second parameter buy anything? compare with the base-area curve alone
    okp = pdf[np.isfinite(pdf.rise_time) & np.isfinite(pdf.max_disturbance_force) & pdf.settled]
    # reference: the finer compliance curve of section 2 (same actuator, same base area)
    basec = g[np.isfinite(g.rise_time) & np.isfinite(g.max_disturbance_force) & g.settled].sort_values("rise_time")
    gain = math.nan
    dev_r = dev_f = math.nan
    eq_check: dict[str, tuple[float, float]] = {}
    eq_info = (math.nan,) * 5
    if len(basec) >= 2:
        rb, fb = basec.rise_time.to_numpy(), basec.max_disturbance_force.to_numpy()
        inside = front[(front.rise_time >= rb[0]) & (front.rise_time <= rb[-1])]
        if len(inside) and rise_mono_all and force_mono_all:
            fref = np.interp(inside.rise_time.to_numpy(), rb, fb)
            gain = float(np.max((fref - inside.max_disturbance_force.to_numpy()) / fref) * 100)
        # collapse on the hydraulic compliance A^2/k
        cb = np.log(base_area ** 2 / basec.stiffness.to_numpy())
        o = np.argsort(cb)
        others = okp[~np.isclose(okp["accumulators.area"], base_area)]
        co = np.log(others["accumulators.area"].to_numpy() ** 2 / others.stiffness.to_numpy())
        m = (co >= cb.min()) & (co <= cb.max())
        if m.any():
            r_at = np.interp(co[m], cb[o], basec.rise_time.to_numpy()[o])
            f_at = np.interp(co[m], cb[o], basec.max_disturbance_force.to_numpy()[o])
            dev_r = float(np.max(np.abs(others.rise_time.to_numpy()[m] / r_at - 1)) * 100)
            dev_f = float(np.max(np.abs(others.max_disturbance_force.to_numpy()[m] / f_at - 1)) * 100)
            # what separates designs of equal A^2/k? rerun the most different one with the base area and
            # the accumulator damping (or mass) scaled with A^2 (equal hydraulic resistance B/A^2, inertance m/A^2)
            jm = int(np.argmax(np.abs(others.rise_time.to_numpy()[m] / r_at - 1)))
            worst = others[m].iloc[jm]
            a_w, k_w = float(worst["accumulators.area"]), float(worst.stiffness)
            sq = (a_w / base_area) ** 2
            acc0 = with_stiffness(act, 2e5).accumulator_1
            variants = {
                "equivalent": {"accumulators.area": base_area, "accumulators.stiffness": k_w / sq},
                "damping": {"accumulators.area": a_w, "accumulators.stiffness": k_w,
                            "accumulators.damping": acc0.damping * sq},
                "mass": {"accumulators.area": a_w, "accumulators.stiffness": k_w, "accumulators.mass": acc0.mass * sq},
            }
            vacts = [with_stiffness(act, 2e5).with_values(**v) for v in variants.values()]
            vs_, vd_ = simulate_batch(vacts, step), simulate_batch(vacts, dist)
            eq_check = {n: ((step_info(a).rise_time if a is not None else math.nan),
                            (_mdf(b) if b is not None else math.nan))
                        for n, a, b in zip(variants, vs_.results, vd_.results)}
            eq_check["design"] = (float(worst.rise_time), float(worst.max_disturbance_force))
            eq_info = (a_w, k_w, k_w / sq, acc0.damping, acc0.mass)
    eq_text = ""
    if eq_check:
        (rd_, fd_), (re_, fe_) = eq_check["design"], eq_check["equivalent"]
        (rb_, fb_), (rm_, fm_) = eq_check["damping"], eq_check["mass"]
        a_w, k_w, k_e, b0, _ = eq_info
        eq_text = (f"Why: take the design furthest from the curve, {a_w * 1e4:.3g} cm² at {k_w:.3g} N/m "
                   f"({rd_ * 1e3:.1f} ms, {fd_ / 1e3:.2f} kN), and its equal-A²/k twin, {base_area * 1e4:.3g} cm² at "
                   f"{k_e:.3g} N/m ({re_ * 1e3:.1f} ms, {fe_ / 1e3:.2f} kN). Giving the {a_w * 1e4:.3g} cm² "
                   f"accumulator a damper scaled with A² ({b0:g} → {b0 * (a_w / base_area) ** 2:g} N·s/m, "
                   f"the same hydraulic resistance B/A²) gives "
                   f"{rb_ * 1e3:.1f} ms and {fb_ / 1e3:.2f} kN; scaling its mass instead gives {rm_ * 1e3:.1f} ms and "
                   f"{fm_ / 1e3:.2f} kN. So at equal A²/k the designs differ through the accumulator damper: the same "
                   f"damper on a piston of another area is another hydraulic resistance B/A², and here that makes the "
                   f"{a_w * 1e4:.3g} cm² design {'faster' if rd_ < re_ else 'slower'} and "
                   f"{'gentler' if fd_ < fe_ else 'harsher'} than its twin. A designer choosing the compliance "
                   f"should state the damper with it.")
    unsettled = pdf[~pdf.settled]
    unsettled_html = unsettled_note(
        [f"k = {r['stiffness']:.3g} N/m, area {r['accumulators.area'] * 1e4:.3g} cm²" for _, r in unsettled.iterrows()],
        list(unsettled.unsettled_reason), "are excluded from the front")
    n_nan = int((~np.isfinite(pdf.rise_time) | ~np.isfinite(pdf.max_disturbance_force)).sum())
    nan_txt = (f"; {n_nan} design{'s' if n_nan > 1 else ''} never reach{'' if n_nan > 1 else 'es'} 90 % of the step "
               f"within {step.duration * 1e3:g} ms and {'are' if n_nan > 1 else 'is'} left out" if n_nan else "")
    gain_note = ("" if math.isfinite(gain) else "(The compliance curves are not monotone here, so designs cannot "
                 "be compared with them at equal rise time; the numbers below that need it are n/a.) ")
    if math.isfinite(dev_r) and math.isfinite(dev_f):
        collapse_text = (f"Against the {len(basec)} settled points of the compliance curve of section 2 "
                         f"({base_area * 1e4:.3g} cm²), interpolated at equal A²/k, the other areas differ by up to "
                         f"{dev_r:.1f} % in rise time and {dev_f:.1f} % in force")
        if math.isfinite(gain):
            collapse_text += (f", and at equal rise time the best combination lowers the disturbance force by up "
                              f"to {gain:.1f} % below that curve. "
                              + ("So the second parameter buys little here: one compliance number is the design "
                                 "freedom." if gain < 5 else "So the second parameter does matter in our model: the "
                                 "trade-off is not set by A²/k alone."))
        else:
            collapse_text += "."
    else:
        collapse_text = ("Too few settled designs share a range of A²/k with the compliance curve to compare them "
                         "at equal compliance.")
    numbers["pareto"] = {"designs": len(pdf), "non_dominated": len(front), "max_force_gain_pct": gain,
                         "collapse_dev_rise_pct": dev_r, "collapse_dev_force_pct": dev_f}
    return f"""{figure(p_par, "Pareto front")}
<p>{len(pdf)} designs: {len(pk)} stiffnesses ({pk[0]:.3g} .. {pk[-1]:.3g} N/m) times {len(areas)} accumulator
piston areas ({', '.join(f'{a * 1e4:.3g}' for a in areas)} cm²), each simulated in both experiments. Each coloured
line is one area swept over stiffness; the black line joins the {len(front)} non-dominated designs (no other
settled design is both faster and gentler), each labelled with its stiffness{nan_txt}.</p>
{unsettled_html}
<div class="verdict {'holds' if math.isfinite(gain) and gain < 5 else 'partly'}">{gain_note}If area and stiffness acted only through the accumulator's
hydraulic compliance A²/k, all coloured curves would coincide. {collapse_text} {eq_text}
The paper varied only the stiffness, so it has no counterpart to compare with.</div>
{table(front[["stiffness", "accumulators.area", "rise_time", "max_disturbance_force"]],
        {"stiffness": fmt(1, 4), "accumulators.area": fmt(1e4, 3), "rise_time": fmt(1e3),
         "max_disturbance_force": fmt(1e-3)},
        {"stiffness": "stiffness [N/m]", "accumulators.area": "area [cm²]", "rise_time": "rise time [ms]",
         "max_disturbance_force": "max force [kN]"})}
"""
