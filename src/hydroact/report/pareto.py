"""Section: the Pareto front over accumulator stiffness x accumulator area."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..metrics import accumulator_travel, step_info
from ..metrics import max_disturbance_force as _mdf
from ..simulate import simulate_batch
from ..studies.compliance import STOP_FRACTION, stiffness_grid, with_stiffness
from ..studies.pareto import pareto_study, plot_pareto
from . import figures
from .claims import Claim
from .compliance import ComplianceCurve
from .context import PaperContext
from .html import figure, fmt, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build", "collapse_deviation"]

#: The section's heading (the assembler numbers it).
TITLE = 'Pareto front over accumulator stiffness x accumulator area'
#: The progress line printed when the section starts.
PROGRESS = "Pareto front ..."
#: A variant explains the gap between a design and its equal-A²/k twin when it closes at least this share of it.
CLOSES = 0.5
#: Designs of equal A²/k within this relative deviation [%] count as acting through A²/k alone.
COLLAPSE_PCT = 2.0


def collapse_deviation(base: pd.DataFrame, others: pd.DataFrame, base_area: float) -> dict:
    """How far designs of other areas lie from the base-area curve at equal hydraulic compliance A²/k.

    Parameters
    ----------
    base : pandas.DataFrame
        The base-area curve (``stiffness``, ``rise_time``, ``max_disturbance_force``), settled finite rows.
    others : pandas.DataFrame
        Designs of other areas (``stiffness``, ``accumulators.area`` and the two metrics), settled finite rows.
    base_area : float
        The base curve's accumulator area [m²].

    Returns
    -------
    dict
        ``rise_pct`` and ``force_pct`` (largest relative deviations [%]), ``worst`` (index in ``others`` of the
        largest rise-time deviation) and ``compared`` (how many designs lie inside the curve's A²/k range);
        empty when none does.
    """
    cb = np.log(base_area ** 2 / base.stiffness.to_numpy())
    o = np.argsort(cb)
    co = np.log(others["accumulators.area"].to_numpy() ** 2 / others.stiffness.to_numpy())
    m = (co >= cb.min()) & (co <= cb.max())
    if not m.any():
        return {}
    r_at = np.interp(co[m], cb[o], base.rise_time.to_numpy()[o])
    f_at = np.interp(co[m], cb[o], base.max_disturbance_force.to_numpy()[o])
    dr = np.abs(others.rise_time.to_numpy()[m] / r_at - 1)
    df = np.abs(others.max_disturbance_force.to_numpy()[m] / f_at - 1)
    return {"rise_pct": float(dr.max() * 100), "force_pct": float(df.max() * 100),
            "worst": others.index[np.nonzero(m)[0][int(np.argmax(dr))]], "compared": int(m.sum())}


def _off_stops(df: pd.DataFrame) -> pd.Series:
    """The designs whose accumulators stay off their upper stops in both runs (their springs compared)."""
    return ~((df.accumulator_travel_step >= STOP_FRACTION) | (df.accumulator_travel_disturbance >= STOP_FRACTION))


def _twin_runs(ctx: PaperContext, base_area: float, area: float, k: float) -> pd.DataFrame:
    """The design, its equal-A²/k twin at the base area, and the design with its damper or mass scaled with A².

    One row per variant (index ``design``, ``twin``, ``damper_scaled``, ``mass_scaled``): the accumulator's area,
    stiffness, damping and mass, the rise time, the disturbance force and the larger travel share of either
    accumulator in each run (>= :data:`~hydroact.studies.compliance.STOP_FRACTION`: on its upper stop).
    """
    sq = (area / base_area) ** 2
    base = with_stiffness(ctx.actuator, 2e5)
    acc0 = base.accumulator_1
    variants = {
        "design": {"accumulators.area": area, "accumulators.stiffness": k},
        "twin": {"accumulators.area": base_area, "accumulators.stiffness": k / sq},
        "damper_scaled": {"accumulators.area": area, "accumulators.stiffness": k,
                          "accumulators.damping": acc0.damping * sq},
        "mass_scaled": {"accumulators.area": area, "accumulators.stiffness": k, "accumulators.mass": acc0.mass * sq},
    }
    acts = [base.with_values(**v) for v in variants.values()]
    bs, bd = simulate_batch(acts, ctx.step), simulate_batch(acts, ctx.disturbance)

    def travel(res) -> float:
        if res is None:
            return math.nan
        fr = [v for n, v in accumulator_travel(res).items() if n.startswith("accumulator_travel_fraction")]
        return max(fr)

    rows = []
    for name, a, rs, rd in zip(variants, acts, bs.results, bd.results):
        rows.append({"variant": name, "area": a.accumulator_1.area, "stiffness": a.accumulator_1.stiffness,
                     "damping": a.accumulator_1.damping, "mass": a.accumulator_1.mass,
                     "rise_time": step_info(rs).rise_time if rs is not None else math.nan,
                     "max_disturbance_force": _mdf(rd) if rd is not None else math.nan,
                     "travel_step": travel(rs), "travel_disturbance": travel(rd)})
    return pd.DataFrame(rows).set_index("variant")


def _closes(t: pd.DataFrame, variant: str) -> float:
    """The smaller share of the design-to-twin gap (rise time, force) that ``variant`` closes [-]."""
    d, w, v = (t.loc[n] for n in ("design", "twin", variant))
    shares = [1.0 - abs(v[c] - w[c]) / abs(d[c] - w[c]) if d[c] != w[c] else 1.0
              for c in ("rise_time", "max_disturbance_force")]
    return min(shares)


def _twin_reading(d: dict) -> str:
    """Which explanation the twin runs support: "stop", "damper", "mass", "neither" (or "n/a")."""
    t = pd.DataFrame(d["runs"]).set_index("variant")
    if not np.all(np.isfinite(t[["rise_time", "max_disturbance_force"]].to_numpy(dtype=float))):
        return "n/a"
    if np.nanmax(t.loc[["design", "twin"], ["travel_step", "travel_disturbance"]].to_numpy(dtype=float)) >= d["stop"]:
        return "stop"
    for variant, name in (("damper_scaled", "damper"), ("mass_scaled", "mass")):
        if _closes(t, variant) >= d["closes"]:
            return name
    return "neither"


def _twin_claim(ctx: PaperContext, t: pd.DataFrame, base_area: float) -> str:
    """The counterfactual test of why designs of equal A²/k differ, and only the cause it supports."""
    d = {"table": "pareto_twin.csv", "runs": t.reset_index().to_dict("records"), "stop": STOP_FRACTION,
         "closes": CLOSES}
    des, twin, dmp, mas = (t.loc[n] for n in ("design", "twin", "damper_scaled", "mass_scaled"))

    def rf(r: pd.Series) -> str:
        return f"{r.rise_time * 1e3:.1f} ms, {r.max_disturbance_force / 1e3:.2f} kN"

    lead = (f"The design furthest from the curve, {des.area * 1e4:.3g} cm² at {des.stiffness:.3g} N/m ({rf(des)}), "
            f"against its equal-A²/k twin, {base_area * 1e4:.3g} cm² at {twin.stiffness:.3g} N/m ({rf(twin)}); "
            f"with its damper scaled with A² ({des.damping:g} → {dmp.damping:g} N·s/m, the same hydraulic "
            f"resistance B/A²) it gives {rf(dmp)}, with its mass scaled instead {rf(mas)}")
    if _twin_reading(d) == "n/a":
        return ""
    travel = max(float(t.loc[n, c]) for n in ("design", "twin") for c in ("travel_step", "travel_disturbance"))
    shares = {n: _closes(t, n) for n in ("damper_scaled", "mass_scaled")}
    rule = (f"stop: the design or its twin uses >= {STOP_FRACTION} of an accumulator's travel; damper / mass: that "
            f"variant closes >= {CLOSES:.0%} of the design-to-twin gap in both rise time and force; else neither")
    return ctx.claim(*(Claim("pareto.twin_cause", lead + text, d, lambda d, w=which: _twin_reading(d) == w, rule)
                       for which, text in (
        ("stop", f": the pair reaches an accumulator stop (up to {travel * 100:.0f} % of the travel), so it does not "
                 f"compare equal compliances, and no cause is given for the difference."),
        ("damper", f": the scaled damper closes {shares['damper_scaled']:.0%} of the gap, so at equal A²/k the designs "
                   f"differ through the accumulator damper; a designer choosing the compliance should state the "
                   f"damper with it."),
        ("mass", f": the scaled mass closes {shares['mass_scaled']:.0%} of the gap, so at equal A²/k the designs "
                 f"differ through the accumulator mass."),
        ("neither", f": neither closes half of the gap (damper {shares['damper_scaled']:.0%}, mass "
                    f"{shares['mass_scaled']:.0%}), so neither explains the difference."))))


def _front_gain(front: pd.DataFrame, base: pd.DataFrame) -> float:
    """The largest force reduction [%] of a front design below the base curve at equal rise time (NaN: none)."""
    b = base.sort_values("rise_time")
    rb, fb = b.rise_time.to_numpy(), b.max_disturbance_force.to_numpy()
    inside = front[(front.rise_time >= rb[0]) & (front.rise_time <= rb[-1])]
    if not len(inside):
        return math.nan
    fref = np.interp(inside.rise_time.to_numpy(), rb, fb)
    return float(np.max((fref - inside.max_disturbance_force.to_numpy()) / fref) * 100)


def _collapse_claims(ctx: PaperContext, basec: pd.DataFrame, okp: pd.DataFrame, front: pd.DataFrame,
                     base_area: float, curves_monotone: bool) -> tuple[str, dict]:
    """How far the other areas lie from the base curve at equal A²/k, and what a second parameter buys."""
    others = okp[~np.isclose(okp["accumulators.area"], base_area)]
    cols = ["stiffness", "rise_time", "max_disturbance_force"]
    dev = collapse_deviation(basec, others, base_area) if len(basec) >= 2 else {}
    if not dev:
        return ("Too few settled designs share a range of A²/k with the compliance curve to compare them at equal "
                "compliance."), dev
    d = {"tables": ["compliance.csv", "pareto.csv"], "base": basec[cols].to_dict("list"),
         "others": others[cols + ["accumulators.area"]].to_dict("list"), "base_area": base_area, **dev}
    d.pop("worst")

    def same(d: dict) -> bool:
        got = collapse_deviation(pd.DataFrame(d["base"]), pd.DataFrame(d["others"]), d["base_area"])
        return all(math.isclose(got[c], d[c], rel_tol=1e-9) for c in ("rise_pct", "force_pct"))

    lead = (f"Against the {len(basec)} settled points of the compliance curve of section 2 "
        f"({base_area * 1e4:.3g} cm²) whose accumulators stay off their stops, interpolated at equal A²/k, the "
        f"{dev['compared']} such designs of other areas inside its range differ by up to {dev['rise_pct']:.1f} % in "
        f"rise time and {dev['force_pct']:.1f} % in force")
    rule = ("largest |design / base curve at equal log(A²/k) - 1| over the settled, off-stop designs of other areas "
            f"inside the curve's range, by linear interpolation in log(A²/k); alone: both below {COLLAPSE_PCT:g} %")
    said = [ctx.claim(
        Claim("pareto.collapse", lead + f": off their stops, area and stiffness act through A²/k alone (within "
              f"{COLLAPSE_PCT:g} %).", d, lambda d: same(d) and max(d["rise_pct"], d["force_pct"]) < COLLAPSE_PCT,
              rule),
        Claim("pareto.collapse", lead + ": area and stiffness do not act through A²/k alone.", d,
              lambda d: same(d) and max(d["rise_pct"], d["force_pct"]) >= COLLAPSE_PCT, rule))]
    if curves_monotone:
        gain = _front_gain(front, basec)
        dg = {"tables": ["compliance.csv", "pareto.csv"], "base": basec[cols].to_dict("list"),
              "front": front[cols].to_dict("list"), "gain_pct": gain}
        rule = "largest (F_curve - F_design) / F_curve at equal rise time over the front inside the curve's range"

        def gain_is(d: dict, small: bool) -> bool:
            g = _front_gain(pd.DataFrame(d["front"]), pd.DataFrame(d["base"]))
            return math.isclose(g, d["gain_pct"], rel_tol=1e-9) and (g < 5.0) == small

        if math.isfinite(gain):
            said.append(ctx.claim(
                Claim("pareto.gain", f"At equal rise time the best combination lowers the disturbance force by up to "
                      f"{gain:.1f} % below that curve: the second parameter buys little here.", dg,
                      lambda d: gain_is(d, True), rule + "; little: below 5 %"),
                Claim("pareto.gain", f"At equal rise time the best combination lowers the disturbance force by up to "
                      f"{gain:.1f} % below that curve: the trade-off is not set by A²/k alone.", dg,
                      lambda d: gain_is(d, False), rule + "; not A²/k alone: 5 % or more")))
    return " ".join(t for t in said if t), dev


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
    act, step, out, files, numbers = ctx.actuator, ctx.step, ctx.out, ctx.files, ctx.numbers
    curve: ComplianceCurve = ctx.parts["compliance"]
    g = curve.table[~curve.table.rigid]
    base_area = (act.accumulator_1.area if act.accumulator_1 is not None else 1e-4)
    areas = [base_area * f for f in ((0.5, 1.0, 2.0) if ctx.quick else (0.5, 1.0, 2.0, 4.0))]
    pk = stiffness_grid(1e4, 1e8, 6 if ctx.quick else 13)
    pdf = pareto_study(with_stiffness(act, 2e5), {"stiffness": pk, "accumulators.area": areas}, step, ctx.disturbance)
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
    okp = pdf[np.isfinite(pdf.rise_time) & np.isfinite(pdf.max_disturbance_force) & pdf.settled & _off_stops(pdf)]
    # reference: the finer compliance curve of section 2 (same actuator, same base area)
    basec = g[np.isfinite(g.rise_time) & np.isfinite(g.max_disturbance_force) & g.settled & _off_stops(g)]
    collapse_text, dev = _collapse_claims(ctx, basec, okp, front, base_area,
                                          curve.rise_monotone and curve.force_monotone)
    twin_text = ""
    if dev and max(dev["rise_pct"], dev["force_pct"]) >= COLLAPSE_PCT:  # a difference worth explaining
        worst = okp.loc[dev["worst"]]
        twins = _twin_runs(ctx, base_area, float(worst["accumulators.area"]), float(worst.stiffness))
        p = out / "pareto_twin.csv"
        twins.to_csv(p)
        files.append(p)
        twin_text = _twin_claim(ctx, twins, base_area)
    unsettled = pdf[~pdf.settled]
    unsettled_html = unsettled_note(
        [f"k = {r['stiffness']:.3g} N/m, area {r['accumulators.area'] * 1e4:.3g} cm²" for _, r in unsettled.iterrows()],
        list(unsettled.unsettled_reason), "are excluded from the front")
    n_nan = int((~np.isfinite(pdf.rise_time) | ~np.isfinite(pdf.max_disturbance_force)).sum())
    nan_txt = (f"; {n_nan} design{'s' if n_nan > 1 else ''} never reach{'' if n_nan > 1 else 'es'} 90 % of the step "
               f"within {step.duration * 1e3:g} ms and {'are' if n_nan > 1 else 'is'} left out" if n_nan else "")
    front_txt = ("no design is on the front (none of them is settled)" if not len(front) else
                 f"the black staircase bounds the {len(front)} non-dominated designs (no other settled design is both "
                 f"faster and gentler), numbered by rise time as in the table below")
    numbers["pareto"] = {"designs": len(pdf), "non_dominated": len(front),
                         "collapse_dev_rise_pct": dev.get("rise_pct", math.nan),
                         "collapse_dev_force_pct": dev.get("force_pct", math.nan)}
    return f"""{figure(p_par, "Pareto front")}
<p>{len(pdf)} designs: {len(pk)} stiffnesses ({pk[0]:.3g} .. {pk[-1]:.3g} N/m) times {len(areas)} accumulator
piston areas ({', '.join(f'{a * 1e4:.3g}' for a in areas)} cm²), each simulated in both experiments. Each coloured
line is one area swept over stiffness; {front_txt}{nan_txt}.</p>
{unsettled_html}
<div class="verdict partly">If area and stiffness acted only through the accumulator's hydraulic compliance A²/k,
all coloured curves would coincide. {collapse_text} {twin_text}
The paper varied only the stiffness, so it has no counterpart to compare with.</div>
{table(front[["stiffness", "accumulators.area", "rise_time", "max_disturbance_force"]].assign(
    **{"#": range(1, len(front) + 1)})[["#", "stiffness", "accumulators.area", "rise_time", "max_disturbance_force"]],
        {"stiffness": fmt(1, 4), "accumulators.area": fmt(1e4, 3), "rise_time": fmt(1e3),
         "max_disturbance_force": fmt(1e-3)},
        {"stiffness": "stiffness [N/m]", "accumulators.area": "area [cm²]", "rise_time": "rise time [ms]",
         "max_disturbance_force": "max force [kN]"})}
"""
