"""Section: catalogue hardware -- gas against spring accumulators of equal stiffness, a pump-fed supply."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..studies.hardware import (
    RELIEF_BAND,
    VOLUMETRIC_EFFICIENCY,
    HardwareStudy,
    plot_accumulators,
    plot_amplitudes,
    plot_supply,
    run_study,
)
from . import figures
from .claims import Claim
from .context import PaperContext
from .html import esc, figure, fmt, table

__all__ = ["PROGRESS", "TITLE", "build"]

#: The section's heading (the assembler numbers it).
TITLE = "Real hardware: gas vs spring accumulators of equal stiffness, and a pump-fed supply"
#: The progress line printed when the section starts.
PROGRESS = "hardware study (gas accumulators, pump-fed supply) ..."

#: A gas accumulator transmitting more than this share above the spring's force counts as "more" [-].
MORE = 1e-3
#: Above this excess force a poppet closing is offered as the cause [-].
SEAT_EXCESS = 0.05
#: A pump-fed rise time within this share of the ideal supply's "survives" [-].
WITHIN = 0.10
#: The small-signal agreement claimed at the smallest pulse [-].
SMALL = 0.01
_LPM = 1e-3 / 60.0


def _e(x: float) -> str:
    """A stiffness with three significant digits, exponent without its plus sign (``1e12``, ``1.84e11``)."""
    return f"{x:.3g}".replace("e+", "e")


def _volume_text(v: float) -> str:
    return "without a supply accumulator" if v == 0 else f"with a {v * 1e3:g} L supply accumulator"


def _finite(df: pd.DataFrame, *cols: str) -> pd.DataFrame:
    ok = np.ones(len(df), dtype=bool)
    for c in cols:
        ok &= np.isfinite(df[c].to_numpy(dtype=float))
    return df[ok]


def _rise_holds(d: dict) -> bool:
    s, g = np.asarray(d["spring"]), np.asarray(d["gas"])
    diff = np.abs(g / s - 1.0)
    i = int(np.argmax(diff))
    return bool(d["k"][i] == d["k_max"] and diff[i] == d["diff"])


def _rise_claims(ctx: PaperContext, a: pd.DataFrame) -> str:
    f = _finite(a, "spring_rise_time", "gas_rise_time")
    if f.empty:
        return ""
    k, s, g = (f[c].to_numpy(dtype=float) for c in ("stiffness", "spring_rise_time", "gas_rise_time"))
    diff = np.abs(g / s - 1.0)
    i = int(np.argmax(diff))
    d = {"table": "hardware_accumulators.csv", "k": k, "spring": s, "gas": g, "k_max": float(k[i]),
         "diff": float(diff[i])}
    return ctx.claim(Claim(
        "hardware.rise_compare", f"Over k_h = {_e(k[0])} .. {_e(k[-1])} Pa/m³ the gas accumulators' rise time differs "
        f"from the springs' by at most {diff[i] * 100:.3g} % (at k_h = {_e(k[i])} Pa/m³: {g[i] * 1e3:.4g} ms against "
        f"{s[i] * 1e3:.4g} ms).", d, _rise_holds,
        "the largest |gas/spring - 1| of the rise time over the rows where both are finite, and where it is"))


def _force_counts(d: dict) -> tuple[int, float, float]:
    s, g, k = np.asarray(d["spring"]), np.asarray(d["gas"]), np.asarray(d["k"])
    excess = g / s - 1.0
    i = int(np.argmax(excess))
    return int(np.sum(excess > MORE)), float(excess[i]), float(k[i])


def _force_claims(ctx: PaperContext, a: pd.DataFrame) -> str:
    f = _finite(a, "spring_max_disturbance_force", "gas_max_disturbance_force")
    if f.empty:
        return ""
    k, s, g = (f[c].to_numpy(dtype=float)
               for c in ("stiffness", "spring_max_disturbance_force", "gas_max_disturbance_force"))
    seat = f.gas_min_fluid_share_disturbance.to_numpy(dtype=float)
    d = {"table": "hardware_accumulators.csv", "k": k, "spring": s, "gas": g, "seat": seat}
    n, top, k_top = _force_counts(d)
    d.update(count=n, top=top, k_top=k_top)
    rule = f"count of rows with gas/spring - 1 > {MORE} of the disturbance force, and the largest excess"
    said = [ctx.claim(
        Claim("hardware.force_compare", f"The gas accumulators transmit the larger disturbance force at {n} of "
              f"{k.size} stiffnesses, by up to {top * 100:.3g} % (at k_h = {_e(k_top)} Pa/m³).", d,
              lambda d: d["count"] > 0 and _force_counts(d) == (d["count"], d["top"], d["k_top"]), rule),
        Claim("hardware.force_compare", f"At no stiffness do the gas accumulators transmit more than "
              f"{MORE * 100:g} % above the springs' disturbance force.", d,
              lambda d: _force_counts(d)[0] == 0, rule))]
    big = (g / s - 1.0) > SEAT_EXCESS
    if big.any():
        ds = dict(d, threshold=SEAT_EXCESS)
        said.append(ctx.claim(Claim(
            "hardware.seat_cause", f"At each stiffness where the gas accumulators' force exceeds the springs' by more "
            f"than {SEAT_EXCESS * 100:g} %, a poppet closes while the pulse acts: the accumulator of the decompressed "
            f"chamber empties onto its seat and stops giving way, which its spring twin (no seat) never does.", ds,
            lambda d: bool(np.all(np.asarray(d["seat"])[np.asarray(d["gas"]) / np.asarray(d["spring"]) - 1.0
                                                        > d["threshold"]] <= 0.0)),
            "every row with gas/spring - 1 > threshold has gas_min_fluid_share_disturbance <= 0")))
    return " ".join(t for t in said if t)


def _amplitude_claims(ctx: PaperContext, m: pd.DataFrame, k_own: float) -> str:
    f = _finite(m, "spring_max_disturbance_force", "gas_max_disturbance_force", "gas_peak_pressure_1",
                "gas_peak_pressure_2")
    if f.empty:
        return ""
    v, r = f.peak_velocity.to_numpy(dtype=float), f.force_ratio.to_numpy(dtype=float)
    seat, stiff = f.gas_min_fluid_share.to_numpy(dtype=float), f.gas_stiffening.to_numpy(dtype=float)
    d = {"table": "hardware_amplitude.csv", "v": v, "ratio": r, "seat": seat, "stiffening": stiff,
         "small": SMALL, "k_h": k_own}
    rule = "force_ratio of the first (smallest-pulse) row against 1 +- small"
    said = [ctx.claim(
        Claim("hardware.amplitude_small", f"At the smallest pulse (v = {v[0]:.3g} m/s) the spring and the gas "
              f"accumulators of k_h = {_e(k_own)} Pa/m³ transmit the same force within {abs(r[0] - 1) * 100:.2g} %: "
              f"small motions see only the common linearisation.", d,
              lambda d: abs(d["ratio"][0] - 1.0) <= d["small"] and d["v"][0] == min(d["v"]), rule),
        Claim("hardware.amplitude_small", f"Even at the smallest pulse (v = {v[0]:.3g} m/s) the spring and the gas "
              f"accumulators of k_h = {_e(k_own)} Pa/m³ differ by {abs(r[0] - 1) * 100:.2g} % in force: no pulse of "
              f"this grid stays in the small-signal range of this actuator.", d,
              lambda d: abs(d["ratio"][0] - 1.0) > d["small"] and d["v"][0] == min(d["v"]), rule))]
    j = int(np.argmax(v))
    g_f, s_f = float(f.gas_max_disturbance_force.iloc[j]), float(f.spring_max_disturbance_force.iloc[j])
    c = int(f.gas_peak_chamber.iloc[j])
    p_peak = float(f[f"gas_peak_pressure_{c}"].iloc[j])
    dl = dict(d, j=j, gas_force=g_f, spring_force=s_f, peak=p_peak, seat_closed=bool(seat[j] <= 0))
    more = r[j] > 1.0 + MORE
    said.append(ctx.claim(Claim(
        "hardware.amplitude_largest", f"At the largest pulse (v = {v[j]:.3g} m/s) the gas accumulators transmit "
        f"{r[j]:.3f} times the springs' force ({g_f / 1e3:.3g} against {s_f / 1e3:.3g} kN){';' if more else ','} "
        f"chamber {c} reaches {p_peak / 1e6:.3g} MPa, where the gas is {stiff[j]:.3g} times as stiff as at rest "
        f"(k_h grows as p^(1+1/n) along the charge curve){'' if seat[j] > 0 else ', and a poppet closes'}.", dl,
        lambda d: (d["j"] == int(np.argmax(d["v"])) and d["ratio"][d["j"]] == d["gas_force"] / d["spring_force"]
                   and bool(d["seat"][d["j"]] <= 0) == d["seat_closed"]),
        "the row of the largest peak velocity: force_ratio, the forces, the peak pressure of gas_peak_chamber, "
        "gas_stiffening, seat")))
    return " ".join(t for t in said if t)


def _from_flow(q: np.ndarray, ratio: np.ndarray, within: float) -> float:
    """The smallest grid flow from which on every rise-time ratio is within ``1 + within``; NaN if none."""
    ok = ratio <= 1.0 + within
    bad = np.nonzero(~ok)[0]
    if not bad.size:
        return float(q[0])
    return float(q[bad[-1] + 1]) if bad[-1] + 1 < q.size else math.nan


def _supply_map(s: pd.DataFrame, within: float) -> dict[float, float]:
    out = {}
    for v, g in s.groupby("supply_gas_volume", sort=True):
        g = g.sort_values("pump_flow")
        out[float(v)] = _from_flow(g.pump_flow.to_numpy(dtype=float), g.rise_ratio.to_numpy(dtype=float), within)
    return out


def _supply_claims(ctx: PaperContext, s: pd.DataFrame) -> str:
    f = _finite(s, "rise_time", "ideal_rise_time", "supply_sag")
    if f.empty:
        return ""
    said = []
    i = int(np.argmax(f.rise_ratio.to_numpy(dtype=float)))
    w = f.iloc[i]
    d = {"table": "hardware_supply.csv", "flow": f.pump_flow.to_numpy(dtype=float),
         "volume": f.supply_gas_volume.to_numpy(dtype=float), "ratio": f.rise_ratio.to_numpy(dtype=float),
         "worst_flow": float(w.pump_flow), "worst_volume": float(w.supply_gas_volume)}
    said.append(ctx.claim(Claim(
        "hardware.supply_worst", f"The slowest pump-fed configuration, {w.pump_flow / _LPM:.3g} L/min "
        f"{_volume_text(float(w.supply_gas_volume))}, rises in {w.rise_time * 1e3:.4g} ms: {w.rise_ratio:.3g} times "
        f"the ideal supply's {w.ideal_rise_time * 1e3:.4g} ms, with the supply sagging by {w.supply_sag / 1e6:.3g} MPa.",
        d, lambda d: (d["flow"][int(np.argmax(d["ratio"]))] == d["worst_flow"]
                      and d["volume"][int(np.argmax(d["ratio"]))] == d["worst_volume"]),
        "the row with the largest rise_ratio")))
    if len(f) == len(s):  # every run finished: where the ideal rise time survives, per supply accumulator
        found = _supply_map(f, WITHIN)
        parts = [(f"from {q / _LPM:.3g} L/min on" if math.isfinite(q) else "at no pump flow of the grid")
                 + f" {_volume_text(v)}" for v, q in found.items()]
        dm = {"table": "hardware_supply.csv", "within": WITHIN, "found": {str(k): v for k, v in found.items()}}
        said.append(ctx.claim(Claim(
            "hardware.supply_within", f"The rise time stays within {WITHIN * 100:g} % of the ideal supply's "
            + "; ".join(parts) + ".", dm,
            lambda d: {str(k): v for k, v in _supply_map(f, d["within"]).items()} == d["found"],
            "per supply accumulator size, the smallest pump flow from which every rise_ratio <= 1 + within")))
    sag = {}
    for q, g in f.groupby("pump_flow", sort=True):
        g = g.sort_values("supply_gas_volume")
        sag[float(q)] = g.supply_sag.to_numpy(dtype=float)
    ds = {"table": "hardware_supply.csv", "sag": {str(k): v for k, v in sag.items()}}
    rule = "per pump flow, supply_sag strictly decreasing with supply_gas_volume"

    def falls(d: dict) -> bool:
        return all(bool(np.all(np.diff(np.asarray(y)) < 0)) for y in d["sag"].values())

    said.append(ctx.claim(
        Claim("hardware.sag_trend", "At every pump flow the supply sag falls as the supply accumulator grows.", ds,
              falls, rule),
        Claim("hardware.sag_trend", "The supply sag does not fall with the supply accumulator's size at every pump "
              "flow.", ds, lambda d: not falls(d), rule)))
    return " ".join(t for t in said if t)


def _tables(st: HardwareStudy) -> tuple[str, str, str]:
    a = st.accumulators
    acc = table(a[["stiffness", "spring_rate", "gas_volume_1", "precharge_1", "spring_rise_time", "gas_rise_time",
                   "spring_max_disturbance_force", "gas_max_disturbance_force", "gas_min_fluid_share_disturbance"]],
                {"stiffness": fmt(1, 3), "spring_rate": fmt(1, 3), "gas_volume_1": fmt(1e6, 3),
                 "precharge_1": fmt(1e-6, 3), "spring_rise_time": fmt(1e3), "gas_rise_time": fmt(1e3),
                 "spring_max_disturbance_force": fmt(1e-3), "gas_max_disturbance_force": fmt(1e-3),
                 "gas_min_fluid_share_disturbance": fmt(1, 3)},
                {"stiffness": "k_h [Pa/m³]", "spring_rate": "spring on 1 cm² [N/m]", "gas_volume_1": "gas V0 [cm³]",
                 "precharge_1": "precharge [MPa]", "spring_rise_time": "rise, spring [ms]",
                 "gas_rise_time": "rise, gas [ms]", "spring_max_disturbance_force": "force, spring [kN]",
                 "gas_max_disturbance_force": "force, gas [kN]",
                 "gas_min_fluid_share_disturbance": "least gas fluid / Vmax in the pulse"})
    amp = table(st.amplitudes[["peak_velocity", "spring_max_disturbance_force", "gas_max_disturbance_force",
                               "force_ratio", "gas_peak_pressure", "gas_stiffening", "gas_min_fluid_share"]],
                {"peak_velocity": fmt(1, 3), "spring_max_disturbance_force": fmt(1e-3),
                 "gas_max_disturbance_force": fmt(1e-3), "force_ratio": fmt(1, 4), "gas_peak_pressure": fmt(1e-6),
                 "gas_stiffening": fmt(1, 3), "gas_min_fluid_share": fmt(1, 3)},
                {"peak_velocity": "peak velocity [m/s]", "spring_max_disturbance_force": "force, spring [kN]",
                 "gas_max_disturbance_force": "force, gas [kN]", "force_ratio": "gas / spring",
                 "gas_peak_pressure": "peak pressure, gas [MPa]", "gas_stiffening": "gas k_h at peak / at rest",
                 "gas_min_fluid_share": "least gas fluid / Vmax"})
    sup = table(st.supply[["pump_flow", "supply_gas_volume", "rise_time", "ideal_rise_time", "rise_ratio",
                           "supply_sag", "min_relief_opening", "settled"]],
                {"pump_flow": fmt(1 / _LPM, 3), "supply_gas_volume": fmt(1e3, 3), "rise_time": fmt(1e3),
                 "ideal_rise_time": fmt(1e3), "rise_ratio": fmt(1, 4), "supply_sag": fmt(1e-6, 3),
                 "min_relief_opening": fmt(1, 2), "settled": lambda v: "yes" if v else "no"},
                {"pump_flow": "pump flow [L/min]", "supply_gas_volume": "supply accumulator [L]",
                 "rise_time": "rise [ms]", "ideal_rise_time": "ideal supply [ms]", "rise_ratio": "ratio",
                 "supply_sag": "supply sag [MPa]", "min_relief_opening": "least relief opening",
                 "settled": "at rest by the end"})
    return acc, amp, sup


def build(ctx: PaperContext) -> str:
    """Run the hardware study on the report's actuator, draw it, and say what its numbers show.

    Parameters
    ----------
    ctx : PaperContext
        The report run.

    Returns
    -------
    str
        The section's HTML after its heading.
    """
    from ..errors import ParameterError, SteadyStateError

    act, out = ctx.actuator, ctx.out
    try:
        st = run_study(act, ctx.step, ctx.disturbance, quick=ctx.quick)
    except (SteadyStateError, ParameterError) as exc:  # the study's pairs and pumps are built about the rest state
        ctx.numbers["hardware"] = {"refused": str(exc)}
        return f"<p>The hardware study was not run on this actuator: {esc(exc)}</p>"
    for name, df in (("hardware_accumulators", st.accumulators), ("hardware_amplitude", st.amplitudes),
                     ("hardware_supply", st.supply)):
        p = out / f"{name}.csv"
        df.to_csv(p, index=False)
        ctx.written(p)
    pics = {}
    for name, df, plot, what in (
            ("hardware_accumulators", st.accumulators, plot_accumulators, "spring vs gas, equal stiffness"),
            ("hardware_amplitude", st.amplitudes, plot_amplitudes, "disturbance amplitude"),
            ("hardware_supply", st.supply, plot_supply, "pump-fed supply vs ideal")):
        p = out / f"fig_{name}.png"
        figures.draw(p, plot, df, p, title=f"{act.name}: {what}")
        ctx.written(p)
        pics[name] = p
    acc_html, amp_html, sup_html = _tables(st)
    a, s = st.accumulators, st.supply
    ctx.numbers["hardware"] = {
        "amplitude_stiffness": st.amplitude_stiffness,
        "largest_force_ratio": float(np.nanmax(st.amplitudes.force_ratio)) if len(st.amplitudes) else math.nan,
        "largest_rise_ratio": float(np.nanmax(s.rise_ratio)) if len(s) else math.nan,
        "largest_supply_sag": float(np.nanmax(s.supply_sag)) if len(s) else math.nan,
    }
    errors = [e for e in list(a.error) + list(st.amplitudes.error) + list(s.error) if isinstance(e, str) and e]
    err_html = f"<p class=\"note\">Failed runs (n/a in the tables): {esc('; '.join(errors))}.</p>" if errors else ""
    return f"""<p>The paper's accumulators are ideal springs and its supply an ideal pressure source. Here each spring
accumulator is set against a nitrogen-charged one of <em>equal small-signal stiffness</em> at the chamber's rest
pressure: the gas accumulator, precharged to {a.precharge_1.iloc[0] / 1e6:.3g} MPa
({a.precharge_1.iloc[0] / st.rest_pressures[0]:.2g} of the {st.rest_pressures[0] / 1e6:.3g} MPa rest pressure), is sized so that
k_h = n p / V_g(p) takes each value of the grid, and the spring is its
<code>GasAccumulator.equivalent_spring</code> (stiffness A²k_h, mass A²L, damping A²R, no seat or stops), so both
linearise to the same model. Rise time of the step and the largest disturbance force come side by side.</p>
{figure(pics["hardware_accumulators"], "spring vs gas accumulators")}
<p>{_rise_claims(ctx, a)} {_force_claims(ctx, a)}</p>
{acc_html}
<p>The same pair at the actuator's own accumulator stiffness (k_h = {_e(st.amplitude_stiffness)} Pa/m³) under sin²
pulses from {st.amplitudes.peak_velocity.iloc[0]:.3g} to {st.amplitudes.peak_velocity.iloc[-1]:.3g} m/s peak:</p>
{figure(pics["hardware_amplitude"], "disturbance amplitude sweep")}
<p>{_amplitude_claims(ctx, st.amplitudes, st.amplitude_stiffness)}</p>
{amp_html}
<p>The supply: a fixed-displacement pump with a relief valve at the set pressure and a supply accumulator of several
catalogue sizes in place of the ideal source (the actuator's own pump, relief and accumulator scaled, or, for an
ideal-supply actuator, a {100 * VOLUMETRIC_EFFICIENCY:g} % efficient pump with a relief valve cracking
{RELIEF_BAND / 1e6:g} MPa below and fully open {RELIEF_BAND / 1e6:g} MPa above the supply pressure), against the ideal supply at the same rest pressure.</p>
{figure(pics["hardware_supply"], "pump-fed supply")}
<p>{_supply_claims(ctx, s)}</p>
{sup_html}
{err_html}
"""
