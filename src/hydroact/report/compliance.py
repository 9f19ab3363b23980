"""Section: rise time and disturbance force vs accumulator stiffness (Figs. 4-5 analogue)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..actuator import Actuator
from ..studies.compliance import STOP_FRACTION, compliance_study, plot_compliance, stiffness_grid
from . import figures
from .claims import FLAT_RTOL, TREND_RTOL, Claim, monotone, trend
from .context import PaperContext
from .html import figure, fmt, plural, table, unsettled_note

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


def _spans_text(k: np.ndarray, on: np.ndarray) -> str:
    """The grid stiffnesses where ``on`` holds, as contiguous runs "a .. b" (or "a")."""
    runs, start = [], None
    for i, flag in enumerate(on):
        if flag and start is None:
            start = i
        if start is not None and (not flag or i == on.size - 1):
            end = i if flag else i - 1
            runs.append(f"{k[start]:.3g}" if end == start else f"{k[start]:.3g} .. {k[end]:.3g}")
            start = None
    return ", ".join(runs)


def _on_stop_holds(d: dict) -> bool:
    on = np.asarray(d["travel"], dtype=float) >= d["threshold"]
    return int(on.sum()) == d["count"] and _spans_text(np.asarray(d["k"]), on) == d["spans"]


def _stop_contact_claims(ctx: PaperContext, g: pd.DataFrame) -> str:
    """Where an accumulator reaches its upper stop in each run, from the travel columns of the table."""
    out = []
    k = g.stiffness.to_numpy()
    for run, name in (("step", "step"), ("disturbance", "disturbance")):
        col = f"accumulator_travel_{run}"
        travel = g[col].to_numpy(dtype=float)
        on = travel >= STOP_FRACTION
        d = {"table": "compliance.csv", "column": col, "k": k, "travel": travel, "threshold": STOP_FRACTION,
             "count": int(on.sum()), "spans": _spans_text(k, on)}
        rule = f"the listed stiffnesses are exactly the grid rows with {col} >= {STOP_FRACTION}"
        out.append(ctx.claim(
            Claim(f"compliance.on_stop_{run}", f"In the {name} runs an accumulator reaches its upper stop at "
                  f"{plural(d['count'], 'stiffness', 'stiffnesses')} of the grid (k = {d['spans']} N/m; hatched "
                  f"in the figure).", d, lambda d: d["count"] > 0 and _on_stop_holds(d), rule),
            Claim(f"compliance.on_stop_{run}", f"In no {name} run does an accumulator reach its upper stop.", d,
                  lambda d: d["count"] == 0 and _on_stop_holds(d), rule)))
    return " ".join(t for t in out if t)


def _stop_at_rest(ctx: PaperContext, with_acc: Actuator, g: pd.DataFrame) -> tuple[str, float]:
    """Where the accumulators already rest on their upper stops at rest, from the rest pressures.

    Returns the sentence (checked against the table's ``rest_on_stop``) and that stiffness [N/m]
    (0 when the stops play no part on the grid).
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
    k = g.stiffness.to_numpy()
    if not k[0] < k_stop:
        return "", 0.0
    d = {"table": "compliance.csv", "k": k, "rest_on_stop": g.rest_on_stop.to_numpy(dtype=bool), "k_stop": k_stop,
         "travel_max": acc.travel_max, "area": acc.area, "rest_pressure": max(y0[2], y0[3]) - pa}
    text = (f"Below k ≈ {k_stop:.3g} N/m (the chamber's rest pressure above ambient, {d['rest_pressure'] / 1e6:.3g} "
            f"MPa, times the accumulator area, {acc.area * 1e4:.3g} cm², over its travel, {acc.travel_max * 1e3:g} "
            f"mm) an accumulator rests on its upper stop already before the step: its spring takes no part there, "
            f"and the softest points of the curves describe the stop, not a soft spring.")
    said = ctx.claim(Claim("compliance.stop_at_rest", text, d, lambda d: bool(np.all(
        np.asarray(d["rest_on_stop"]) == (np.asarray(d["k"]) < d["k_stop"]))),
        "rest_on_stop is true exactly for the grid rows with k < k_stop"))
    return said, float(k_stop)


def _levels_off(k: np.ndarray, y: np.ndarray) -> float:
    """The smallest grid stiffness from which on ``y`` stays within 10 % of its first-to-last change of the end."""
    near = np.abs(y - y[-1]) <= 0.1 * abs(y[0] - y[-1])
    bad = np.nonzero(~near)[0]
    return float(k[bad[-1] + 1]) if bad.size else float(k[0])


def _knee_claims(ctx: PaperContext, k: np.ndarray, rise: np.ndarray, a_acc: float, judged: bool) -> str:
    """Where the rise time levels off, and the charge-volume explanation only where it matches that."""
    act, step = ctx.actuator, ctx.step
    if not (monotone(rise, rise[-1] > rise[0]) and abs(rise[0] - rise[-1]) > FLAT_RTOL * np.max(rise)):
        return ""
    k90 = _levels_off(k, rise)
    d = {"table": "compliance.csv", "column": "rise_time", "k": k, "y": rise, "k_levels_off": k90, "judged": judged}
    said = [ctx.claim(Claim(
        "compliance.rise_levels_off", f"From k = {k90:.3g} N/m on the rise time{' of these designs' if judged else ''} "
        f"stays within 10 % of its change ({rise[0] * 1e3:.4g} to {rise[-1] * 1e3:.4g} ms) of its stiffest value.", d,
        lambda d: _levels_off(np.asarray(d["k"]), np.asarray(d["y"])) == d["k_levels_off"],
        "k_levels_off is the smallest grid k from which every |y - y_last| <= 0.1 |y_first - y_last|"))]
    dp_load = (act.load.stiffness * abs(step.amplitude) + abs(act.piston.external_force)) / act.piston.area_1
    v_swept = act.piston.area_1 * abs(step.amplitude)
    k_charge = a_acc ** 2 * dp_load / (0.1 * v_swept)  # accumulator charge volume = 10 % of the swept volume
    dk = dict(d, k_charge=k_charge, dp_load=dp_load, v_swept=v_swept, area=a_acc)
    said.append(ctx.claim(Claim(
        "compliance.rise_knee_cause",
        f"That matches where the volume an accumulator takes up as the load pressure builds, about A²Δp/k, "
        f"becomes small next to the volume the piston sweeps: with A = {a_acc * 1e4:.3g} cm², Δp ≈ "
        f"{dp_load / 1e6:.3g} MPa (load spring at the end of the step"
        f"{' plus the external force' if act.piston.external_force else ''}) and {v_swept * 1e6:.3g} cm³ swept, "
        f"it is 10 % of the swept volume at k ≈ {k_charge:.2g} N/m.", dk,
        lambda d: abs(math.log10(d["k_levels_off"] / d["k_charge"])) <= math.log10(3.0),
        "the stiffness where the curve levels off is within a factor of 3 of the charge-volume estimate k_charge")))
    return " ".join(t for t in said if t)


def _compliance_cause(ctx: PaperContext, k: np.ndarray, force: np.ndarray, f_rigid: float, k_eq: float) -> str:
    """'Only well above A²/k = V/beta does the accumulator stop mattering', where the curve says so."""
    d = {"table": "compliance.csv", "column": "max_disturbance_force", "k": k, "y": force, "rigid": f_rigid,
         "k_eq": k_eq}

    def holds(d: dict) -> bool:
        kk, y = np.asarray(d["k"]), np.asarray(d["y"])
        far = np.abs(y / d["rigid"] - 1.0)
        above, below = kk >= 10 * d["k_eq"], kk <= d["k_eq"] / 10
        return bool(above.any() and below.any() and np.all(far[above] <= 0.1) and np.all(far[below] > 0.1))

    return ctx.claim(Claim(
        "compliance.force_compliance_cause",
        f"It follows the total compliance the trapped oil sees: the accumulator's A²/k equals the oil's own V/β "
        f"(mid-stroke chamber) at k ≈ {k_eq:.2g} N/m; a decade above that the force is within 10 % of the rigid "
        f"actuator's, a decade below it differs by more.", d, holds,
        "every grid point with k >= 10 k_eq has |F/F_rigid - 1| <= 0.1 and every one with k <= k_eq/10 more "
        "(both sets non-empty)"))


def _kink_claims(ctx: PaperContext, g: pd.DataFrame) -> str:
    """Where the compressed chamber first passes the supply pressure in the disturbance, and whether the curve bends."""
    act = ctx.actuator
    ps = max(act.supply.supply_pressure_1, act.supply.supply_pressure_2)
    gg = g[np.isfinite(g.peak_pressure_disturbance) & np.isfinite(g.max_disturbance_force)]
    k, f, pk = (gg[c].to_numpy(dtype=float) for c in ("stiffness", "max_disturbance_force",
                                                       "peak_pressure_disturbance"))
    if k.size < 2:
        return ""
    above = pk > ps
    i = int(np.argmax(above))
    d = {"table": "compliance.csv", "column": "peak_pressure_disturbance", "k": k, "peak": pk, "supply": ps,
         "first": float(k[i])}
    rule = "peak_pressure_disturbance compared with the larger supply pressure, row by row"
    said = [ctx.claim(
        Claim("compliance.supply_passed", f"In every disturbance run the compressed chamber passes the supply "
              f"pressure ({ps / 1e6:.3g} MPa).", d,
              lambda d: bool(np.all(np.asarray(d["peak"]) > d["supply"])), rule),
        Claim("compliance.supply_passed", f"In no disturbance run does the compressed chamber pass the supply "
              f"pressure ({ps / 1e6:.3g} MPa).", d, lambda d: bool(np.all(np.asarray(d["peak"]) <= d["supply"])),
              rule),
        Claim("compliance.supply_passed", f"From k ≈ {k[i]:.3g} N/m on the compressed chamber passes the supply "
              f"pressure in the disturbance ({ps / 1e6:.3g} MPa; {pk[i] / 1e6:.3g} MPa there).", d,
              lambda d: bool(np.all((np.asarray(d["peak"]) > d["supply"]) == (np.asarray(d["k"]) >= d["first"]))),
              rule),
        Claim("compliance.supply_passed", f"At some stiffnesses, first at k ≈ {k[i]:.3g} N/m, the compressed chamber "
              f"passes the supply pressure in the disturbance ({ps / 1e6:.3g} MPa; {pk[i] / 1e6:.3g} MPa there).", d,
              lambda d: bool(np.any(np.asarray(d["peak"]) > d["supply"]) and np.asarray(d["k"])[
                  np.asarray(d["peak"]) > d["supply"]].min() == d["first"]), rule))]
    if 1 <= i <= k.size - 2 and above[i:].all() and not above.all():
        lo = float(np.log(f[i] / f[i - 1]) / np.log(k[i] / k[i - 1]))
        hi = float(np.log(f[i + 1] / f[i]) / np.log(k[i + 1] / k[i]))
        db = dict(d, force=f, i=i, slope_below=lo, slope_above=hi)

        def bends(d: dict) -> bool:
            kk, ff, j = np.log(np.asarray(d["k"])), np.log(np.asarray(d["force"])), d["i"]
            a = (ff[j] - ff[j - 1]) / (kk[j] - kk[j - 1])
            b = (ff[j + 1] - ff[j]) / (kk[j + 1] - kk[j])
            return bool(abs(b - a) >= 0.05 and math.isclose(a, d["slope_below"], rel_tol=1e-9, abs_tol=1e-12)
                        and math.isclose(b, d["slope_above"], rel_tol=1e-9, abs_tol=1e-12))

        said.append(ctx.claim(Claim(
            "compliance.force_bends", f"The force curve bends there: its slope d log F / d log k is {lo:.2f} just "
            f"below and {hi:.2f} just above.", db, bends,
            "the log-log slopes of the force on the two grid intervals beside that stiffness differ by >= 0.05")))
    return " ".join(t for t in said if t)


def _window_claims(ctx: PaperContext, g: pd.DataFrame) -> str:
    """Which window the disturbance force is measured in, and how much the other window would give."""
    dist = ctx.disturbance
    t0, t1 = dist.start_time * 1e3, (dist.start_time + dist.pulse_duration) * 1e3
    text = (f"The disturbance force is max |F(t) − F(t0)| while the pulse acts ({t0:g} .. {t1:g} ms; "
            f"<code>max_disturbance_force(window=\"pulse\")</code>).")
    gg = g[np.isfinite(g.max_disturbance_force) & np.isfinite(g.max_disturbance_force_all)]
    if not len(gg):
        return text
    ratio = gg.max_disturbance_force_all.to_numpy() / gg.max_disturbance_force.to_numpy()
    j = int(np.argmax(ratio))
    r = gg.iloc[j]
    d = {"table": "compliance.csv", "k": gg.stiffness.to_numpy(), "pulse": gg.max_disturbance_force.to_numpy(),
         "all": gg.max_disturbance_force_all.to_numpy(), "k_largest": float(r.stiffness)}

    def largest_at(d: dict) -> bool:
        q = np.asarray(d["all"]) / np.asarray(d["pulse"])
        return bool(q.max() > 1.01 and np.asarray(d["k"])[int(np.argmax(q))] == d["k_largest"])

    rule = "ratio max_disturbance_force_all / max_disturbance_force per grid row"
    return text + " " + ctx.claim(
        Claim("compliance.window", f"Measured to the end of the run instead (window=\"all\", which adds the "
              f"controller pushing the load back afterwards), the largest difference is at k = {r.stiffness:.3g} N/m: "
              f"{r.max_disturbance_force_all / 1e3:.3g} kN instead of {r.max_disturbance_force / 1e3:.3g} kN.", d,
              largest_at, rule),
        Claim("compliance.window", "Measured to the end of the run instead, no design's force changes by more than "
              "1 %.", d, lambda d: bool(np.all(np.asarray(d["all"]) <= 1.01 * np.asarray(d["pulse"]))), rule))


def _paper_checks(k: np.ndarray, rise: np.ndarray, force: np.ndarray, r_rigid: float, f_rigid: float
                  ) -> dict[str, bool]:
    """The paper's four trend checks on the judged points (each needs three or more of them)."""
    judged = k.size >= 3
    return {"judged": judged,
            "rise_monotone": judged and monotone(rise, increasing=False),
            "force_monotone": judged and monotone(force, increasing=True),
            "rigid_fastest": judged and bool(math.isfinite(r_rigid) and r_rigid <= np.min(rise) * (1 + TREND_RTOL)),
            "rigid_stiffest": judged and bool(math.isfinite(f_rigid) and f_rigid >= np.max(force) * (1 - TREND_RTOL))}


_MISSES = (("judged", "fewer than three settled points to judge it by"),
           ("rise_monotone", "the rise time does not fall monotonically with stiffness"),
           ("force_monotone", "the force does not rise monotonically with stiffness"),
           ("rigid_fastest", "the rigid actuator is not the fastest"),
           ("rigid_stiffest", "the rigid actuator does not transmit the largest force"))


def _verdict(ctx: PaperContext, k: np.ndarray, rise: np.ndarray, force: np.ndarray, rg: pd.Series,
             judged_on: str) -> tuple[str, bool]:
    """The paper's compliance finding on the judged points: holds, holds in part (which checks fail), or not."""
    checks = _paper_checks(k, rise, force, float(rg.rise_time), float(rg.max_disturbance_force))
    holds = all(checks.values())
    misses = [text for name, text in _MISSES if not checks[name]]
    none_holds = not checks["judged"] or not any(v for n, v in checks.items() if n != "judged")
    where = f"on the {k.size} {judged_on}" + (f" (k = {k[0]:.3g} .. {k[-1]:.3g} N/m)" if k.size else "")
    if not checks["judged"]:
        text = (f"With {k.size} {judged_on} ({_MISSES[0][1]}), the paper's finding cannot be judged on this "
                f"actuator.")
    elif holds:
        text = (f"The paper's finding holds in our model {where}: stiffer is faster but transmits larger disturbance "
                f"forces, and the rigid actuator is the fastest and the stiffest.")
    else:
        text = (f"The paper's finding {'does not hold' if none_holds else 'holds only in part'} {where}: "
                + "; ".join(misses) + ".")
    d = {"table": "compliance.csv", "k": k, "rise": rise, "force": force, "rigid_rise": float(rg.rise_time),
         "rigid_force": float(rg.max_disturbance_force), "checks": checks}
    said = ctx.claim(Claim("compliance.verdict", text, d, lambda d: _paper_checks(
        np.asarray(d["k"]), np.asarray(d["rise"]), np.asarray(d["force"]), d["rigid_rise"], d["rigid_force"]
    ) == d["checks"], "the four checks recomputed on the judged rows: rise time non-increasing, force "
                      "non-decreasing (1e-4 relative), the rigid row the fastest and the largest force"))
    return said, holds


def build(ctx: PaperContext) -> str:
    """Compute the compliance curves, draw them, and say what their numbers say about the paper's trends.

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
    with_acc, _ = ctx.with_accumulators()
    grid = stiffness_grid(1e4, 1e8, 10 if ctx.quick else 30)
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
    stop_text, _ = _stop_at_rest(ctx, with_acc, g)
    # the paper's trend is about a spring-loaded accumulator: judge it on settled designs whose accumulators stay
    # off their stops in both runs (at a stop the spring takes no part)
    on_stop = ((g.accumulator_travel_step.to_numpy(dtype=float) >= STOP_FRACTION)
               | (g.accumulator_travel_disturbance.to_numpy(dtype=float) >= STOP_FRACTION) | g.rest_on_stop.to_numpy())
    sel = fin & ~on_stop & g.settled.to_numpy()
    acc = with_acc.accumulator_1
    a_acc = acc.area if acc is not None else 1e-4
    v_mid = act.chamber_1.dead_volume + act.piston.area_1 * act.piston.stroke / 2
    k_eq = a_acc ** 2 * act.fluid.bulk_modulus / v_mid  # accumulator compliance A^2/k = oil compliance V/beta
    ctx.parts["compliance"] = ComplianceCurve(grid, cdf, rg, monotone(rise[fin], increasing=False),
                                              monotone(force[fin], increasing=True))
    trend_of = {"table": "compliance.csv", "rows": "grid rows with finite rise_time and max_disturbance_force"}
    text = []
    if fin.sum() >= 2:
        text.append(ctx.claim(trend("compliance.rise_trend", "rise time", k[fin], rise[fin], 1e3, "ms",
                                  context=dict(trend_of, column="rise_time")))
                    + f" ({rg.rise_time * 1e3:.4g} ms without accumulators).")
        text.append(ctx.claim(trend("compliance.force_trend", "disturbance force", k[fin], force[fin], 1e-3, "kN",
                                  context=dict(trend_of, column="max_disturbance_force")))
                    + f" ({rg.max_disturbance_force / 1e3:.4g} kN without accumulators).")
        text.append(_compliance_cause(ctx, k[fin], force[fin], float(rg.max_disturbance_force), k_eq))
    judged_on = "settled designs whose accumulators stay off their stops" if on_stop.any() else "settled designs"
    part = 2 <= sel.sum() < fin.sum()
    if part:
        judged = {"table": "compliance.csv", "rows": f"{judged_on}: settled, accumulator_travel_step and "
                                                     f"_disturbance < {STOP_FRACTION}, finite"}
        text.append(f"On the {sel.sum()} {judged_on} in both runs alone:")
        text.append(ctx.claim(trend("compliance.rise_trend_judged", "rise time", k[sel], rise[sel], 1e3, "ms",
                                  context=dict(judged, column="rise_time"))) + ".")
        text.append(ctx.claim(trend("compliance.force_trend_judged", "disturbance force", k[sel], force[sel], 1e-3,
                                  "kN", context=dict(judged, column="max_disturbance_force"))) + ".")
    if fin.sum() >= 2:  # where the rise time levels off: on the judged designs when they are a part of the grid
        scope = sel if part else fin
        text.append(_knee_claims(ctx, k[scope], rise[scope], a_acc, part))
    text += [stop_text, _stop_contact_claims(ctx, g), _kink_claims(ctx, g), _window_claims(ctx, g)]
    verdict, holds = _verdict(ctx, k[sel], rise[sel], force[sel], rg, judged_on)
    numbers["compliance"] = {
        "rise_time_softest": float(rise[fin][0]) if fin.any() else math.nan,
        "rise_time_stiffest": float(rise[fin][-1]) if fin.any() else math.nan,
        "rise_time_rigid": float(rg.rise_time), "force_rigid": float(rg.max_disturbance_force),
        "force_softest": float(force[fin][0]) if fin.any() else math.nan,
        "force_stiffest": float(force[fin][-1]) if fin.any() else math.nan,
        "trend_judged_on": [float(v) for v in k[sel]], "paper_finding_holds": holds,
    }
    unsettled = cdf[~cdf.settled]
    unsettled_html = unsettled_note(
        [("no accumulator" if r.rigid else f"k = {r.stiffness:.3g} N/m") for r in unsettled.itertuples()],
        list(unsettled.unsettled_reason), "are excluded from the paper's trend checks and the design example")
    return f"""{figure(p_comp, "compliance curves")}
<p>Both accumulators set to each of {len(k)} stiffnesses from {k[0]:.3g} to {k[-1]:.3g} N/m (log grid), plus the
no-accumulator limit (the diamond at the right edge). Left: 10-90 % rise time of a {step.amplitude * 1e3:g} mm
position step; right: maximum change of the actuator force during a sin² velocity pulse of
{dist.peak_velocity:g} m/s peak over {dist.pulse_duration * 1e3:g} ms. Hatched: stiffnesses at which an
accumulator reaches its upper stop in that run.</p>
<p>{' '.join(t for t in text if t)}</p>
{unsettled_html}
<div class="verdict {'holds' if holds else 'partly'}">{verdict} The paper's explanation: a soft accumulator is
another place for the fluid to go, so a disturbance does not compress trapped oil (smaller force), but the
valve flow must first fill it before the piston moves against the load spring (slower rise).</div>
{table(cdf[["stiffness", "rise_time", "overshoot", "settling_time", "max_disturbance_force", "energy_supply_step",
            "accumulator_travel_step", "accumulator_travel_disturbance", "settled"]],
        {"stiffness": fmt(1, 4), "rise_time": fmt(1e3), "settling_time": fmt(1e3), "overshoot": fmt(1, 3),
         "max_disturbance_force": fmt(1e-3), "energy_supply_step": fmt(1, 4),
         "accumulator_travel_step": fmt(100, 3), "accumulator_travel_disturbance": fmt(100, 3),
         "settled": lambda v: "yes" if v else "no"},
        {"stiffness": "stiffness [N/m]", "rise_time": "rise time [ms]", "overshoot": "overshoot [%]",
         "settling_time": "settling (2 %) [ms]", "max_disturbance_force": "max dist. force [kN]",
         "energy_supply_step": "step supply energy [J]", "accumulator_travel_step": "acc. travel, step [%]",
         "accumulator_travel_disturbance": "acc. travel, disturbance [%]", "settled": "at rest by the end"})}
"""
