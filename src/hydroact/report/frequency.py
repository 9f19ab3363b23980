"""Section: the frequency-domain view (Bode, output impedance vs stiffness, stability map)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..errors import ParameterError, SteadyStateError
from ..linear import frequency_analysis, linear_model, stability_map
from ..linear.plots import plot_bode, plot_impedance, plot_stability_map
from ..linear.stability import unstable_poles
from ..plotting import compact_log_ticks, place_subplots
from ..studies.compliance import with_stiffness
from . import figures
from .context import PaperContext
from .claims import Claim
from .html import esc, figure, fmt, table

__all__ = ["PROGRESS", "TITLE", "build", "impedance_vs_stiffness", "prepare"]

#: The section's heading (the assembler numbers it).
TITLE = "Frequency domain: bandwidth, output impedance, stability"
#: The progress line printed when the section starts.
PROGRESS = "linear analysis: Bode, impedance, stability map ..."

_HZ = 1.0 / (2.0 * math.pi)


def impedance_vs_stiffness(ctx: PaperContext, grid: np.ndarray) -> pd.DataFrame:
    """Linear output impedance at the disturbance pulse's frequency for each accumulator stiffness.

    Parameters
    ----------
    ctx : PaperContext
        The report run.
    grid : ndarray
        Accumulator stiffnesses [N/m].

    Returns
    -------
    pandas.DataFrame
        ``stiffness``, ``impedance`` (``|F_load / v|`` at ``omega_d = 2 pi / T_pulse`` [N s/m]),
        ``linear_force`` (that times the pulse's peak velocity [N]) and ``static_stiffness``.
    """
    dist = ctx.disturbance
    wd = 2.0 * math.pi / dist.pulse_duration
    rows = []
    for k in grid:
        try:
            fa = frequency_analysis(linear_model(with_stiffness(ctx.actuator, float(k))), np.array([wd]))
            z = float(abs(fa.impedance[0]))
            rows.append({"stiffness": float(k), "impedance": z, "linear_force": z * abs(dist.peak_velocity),
                         "static_stiffness": fa.static_stiffness})
        except (SteadyStateError, ParameterError) as exc:  # a point without a steady state stays, empty
            rows.append({"stiffness": float(k), "impedance": math.nan, "linear_force": math.nan,
                         "static_stiffness": math.nan, "error": str(exc)})
    return pd.DataFrame(rows)


def _plot_force(df: pd.DataFrame, sim: pd.DataFrame, path, title: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.loglog(df["stiffness"], df["linear_force"] / 1e3, "o-", ms=3, label="linear: |Z(j omega_d)| v_peak")
    ax.loglog(sim["stiffness"], sim["max_disturbance_force"] / 1e3, "s--", ms=3,
              label="simulated max disturbance force")
    ax.set_xlabel("accumulator stiffness [N/m]")
    ax.set_ylabel("force [kN]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    place_subplots(fig, left=0.95, right=0.2, bottom=0.62, top=0.4)
    compact_log_ticks(fig)
    fig.savefig(path, dpi=120)


def _write_map(smap, p_csv, p_png, title: str, mark: tuple[float, float], mark_label: str) -> None:
    """The stability map's table and figure (in a drawing child: its 4 n^2 rows are formatted off the main path)."""
    smap.to_dataframe().to_csv(p_csv, index=False)
    plot_stability_map(smap, p_png, title=title, mark=mark, mark_label=mark_label)


def _linear_over_simulated(idf: pd.DataFrame, sim: pd.DataFrame) -> np.ndarray:
    """The linear force estimate over the simulated force, interpolated in log k onto the estimate's grid."""
    merged = np.interp(np.log(idf["stiffness"]), np.log(sim["stiffness"]), sim["max_disturbance_force"])
    return idf["linear_force"].to_numpy() / merged


def _log_correlation(d: dict) -> float:
    """Correlation of log(linear estimate) and log(simulated force) where both are finite (NaN: < 3 points)."""
    idf, sim = pd.DataFrame(d["linear"]), pd.DataFrame(d["simulated"])
    ratio = _linear_over_simulated(idf, sim)
    ok = np.isfinite(ratio)
    if ok.sum() <= 2:
        return math.nan
    lin = idf["linear_force"].to_numpy()[ok]
    return float(np.corrcoef(np.log(lin), np.log(lin / ratio[ok]))[0, 1])


def _impedance_claim(ctx: PaperContext, idf: pd.DataFrame, sim: pd.DataFrame) -> str:
    """How the linear estimate compares with the simulated force over the stiffness grid."""
    d = {"tables": ["impedance_vs_stiffness.csv", "compliance.csv"],
         "linear": idf[["stiffness", "linear_force"]].to_dict("list"),
         "simulated": sim[["stiffness", "max_disturbance_force"]].to_dict("list")}
    ratio = _linear_over_simulated(idf, sim)
    corr = _log_correlation(d)
    if not math.isfinite(corr):
        return ""
    d.update(correlation=corr, ratio_min=float(np.nanmin(ratio)), ratio_max=float(np.nanmax(ratio)))
    lead = (f"Over the stiffness grid it is {d['ratio_min']:.2f} to {d['ratio_max']:.2f} times the simulated maximum "
            f"force, and the log-log correlation of the two curves is {corr:.2f}")

    def same(d: dict) -> bool:
        r = _linear_over_simulated(pd.DataFrame(d["linear"]), pd.DataFrame(d["simulated"]))
        return (math.isclose(_log_correlation(d), d["correlation"], rel_tol=1e-9)
                and math.isclose(np.nanmin(r), d["ratio_min"]) and math.isclose(np.nanmax(r), d["ratio_max"]))

    rule = "ratio: linear estimate / simulated force (interpolated in log k); follows: correlation of the logs > 0.9"
    return ctx.claim(
        Claim("frequency.impedance", lead + ": the linear estimate follows the simulated trend with stiffness.", d,
              lambda d: same(d) and d["correlation"] > 0.9, rule),
        Claim("frequency.impedance", lead + ": the linear estimate does not follow the simulated trend closely; the "
              "simulation is the reference.", d, lambda d: same(d) and not d["correlation"] > 0.9, rule))


def _map_claims(ctx: PaperContext, frac: dict, best: str, lim_fixed: np.ndarray, lim_best: np.ndarray,
                kps: np.ndarray, kq: dict) -> str:
    """Whether independent control grows the stable region, and whether the null flow gains account for it."""
    d = {"table": "stability_map.csv", "stable_fraction": frac, "best": best}
    rule = "stable fraction: stable points over the points with a steady state, per controller (stability_map.csv)"
    grow = ctx.claim(
        Claim("frequency.map_grows", f"Independent area control ({best.replace('_', ' ')}) grows the stable region "
              f"of this map: {100 * frac[best]:.0f} % of the points against {100 * frac['fixed_area']:.0f} % for the "
              f"fixed-area spool.", d, lambda d: d["stable_fraction"][d["best"]] > d["stable_fraction"]["fixed_area"],
              rule),
        Claim("frequency.map_grows", f"No independent-area law grows the stable region of this map: the best, "
              f"{best.replace('_', ' ')}, has {100 * frac[best]:.0f} % of the points stable against "
              f"{100 * frac['fixed_area']:.0f} % for the fixed-area spool.", d,
              lambda d: d["stable_fraction"][d["best"]] <= d["stable_fraction"]["fixed_area"], rule))
    both = np.isfinite(lim_fixed) & np.isfinite(lim_best) & (lim_fixed < kps[-1]) & (lim_best < kps[-1])
    if not both.any():
        return grow
    lim_ratio = float(np.median(lim_best[both] / lim_fixed[both]))
    kq_ratio = kq["fixed_area"] / kq[best]
    dk = {"table": "stability_map.csv", "best": best, "kq_fixed": kq["fixed_area"], "kq_best": kq[best],
          "kp_limit_ratio": lim_ratio, "stiffnesses_compared": int(both.sum())}
    lead = (f"At the unloaded set point the valves' flow gain at null is Kq = {kq['fixed_area']:.3g} m²/s for the "
            f"spool against {kq[best]:.3g} m²/s for the independent valves (ratio {kq_ratio:.2f}); the median ratio "
            f"of the largest stable kp (independent over spool, at the {both.sum()} stiffnesses where both lie inside "
            f"the map) is {lim_ratio:.2f}")
    rule = "the null flow-gain ratio accounts for the kp limits when the two ratios agree within 20 %"
    why = ctx.claim(
        Claim("frequency.map_cause", lead + ": the loop gain at null, set by that flow gain, accounts for the "
              "difference.", dk, lambda d: abs(d["kp_limit_ratio"] / (d["kq_fixed"] / d["kq_best"]) - 1) <= 0.2,
              rule),
        Claim("frequency.map_cause", lead + ": the flow gain at null does not account for the difference alone.", dk,
              lambda d: abs(d["kp_limit_ratio"] / (d["kq_fixed"] / d["kq_best"]) - 1) > 0.2, rule))
    return f"{grow} {why}"


def _or_na(v: float, spec: str, unit: str = "") -> str:
    """``v`` formatted with ``spec`` and its unit, or "n/a" when it is not finite."""
    return f"{v:{spec}}{unit}" if math.isfinite(v) else "n/a"


def _hz(w: float) -> str:
    """A frequency [rad/s] in Hz, or why there is none."""
    return f"{w * _HZ:.1f} Hz" if math.isfinite(w) else "none (no crossing in the frequency range)"


def _db(g: float) -> str:
    """A gain margin [-] in dB, or why there is none."""
    return f"{20 * math.log10(g):.1f} dB" if math.isfinite(g) and g > 0 else "unbounded (no -180 deg crossing)"


def _deg(ph: float) -> str:
    """A phase margin [deg], or why there is none."""
    return f"{ph:.0f} deg" if math.isfinite(ph) else "unbounded (no 0 dB crossing)"


#: The controllers of the stability map.
_LAWS = ("fixed_area", "pressure_compensated", "flow_matched", "proportional")


def _map_grid(ctx: PaperContext) -> tuple[np.ndarray, np.ndarray]:
    """The stability map's grid: kp over two decades about the preset's, accumulator stiffness 1e4..1e8 N/m."""
    n = 24 if ctx.quick else 60
    kp0 = ctx.with_accumulators()[0].controller.kp
    return np.geomspace(kp0 / 10.0, kp0 * 10.0, n), np.geomspace(1e4, 1e8, n)


def prepare(ctx: PaperContext) -> None:
    """Start the stability map in a forked child (on one thread), before any section computes.

    Parameters
    ----------
    ctx : PaperContext
        The report run.
    """
    kps, ks = _map_grid(ctx)
    ctx.parts["frequency_map"] = figures.compute(stability_map, ctx.with_accumulators()[0], "controller.kp", kps,
                                                 "accumulators.stiffness", ks, _LAWS, parallel=False)


def _static_words(k: float) -> str:
    """The static stiffness in words: infinite under integral action, else the valve's pressure gain behind the loop."""
    if math.isinf(k):
        return "infinite (the integral action holds the position against any constant load)"
    if not math.isfinite(k):
        return "n/a"
    return f"{k:.3g} N/m (the valve's pressure gain behind the position loop)"


def build(ctx: PaperContext) -> str:
    """Linearise the configuration's actuator, draw its Bode and impedance, its impedance against
    accumulator stiffness and its stability map (fixed vs independent area control), and describe them.

    Parameters
    ----------
    ctx : PaperContext
        The report run: configuration, output folder, files and numbers so far.

    Returns
    -------
    str
        The section's HTML after its heading.
    """
    out, files = ctx.out, ctx.files
    act, note = ctx.with_accumulators()
    model = linear_model(act)
    fa = frequency_analysis(model)
    p_bode, p_imp = out / "bode.png", out / "impedance.png"
    figures.draw(p_bode, plot_bode, fa, p_bode, title=f"{act.name}: linear model about the set point")
    figures.draw(p_imp, plot_impedance, fa, p_imp, title=f"{act.name}: output impedance")
    files += [p_bode, p_imp]
    summ = fa.summary()
    poles = unstable_poles(np.linalg.eigvals(model.matrices("closed")[0]))
    ctx.numbers["unstable_poles"] = poles
    # impedance against stiffness, next to the simulated disturbance force of the compliance study
    curve = ctx.parts.get("compliance")
    imp_html = ""
    if curve is not None:
        grid = curve.grid[:: max(1, curve.grid.size // (10 if ctx.quick else 30))]
        idf = impedance_vs_stiffness(ctx, grid)
        sim = curve.table[~curve.table["rigid"]]
        p_f = out / "impedance_vs_stiffness.png"
        figures.draw(p_f, _plot_force, idf, sim, p_f, "disturbance force: linear impedance vs simulation")
        p_csv = out / "impedance_vs_stiffness.csv"
        idf.to_csv(p_csv, index=False)
        files += [p_f, p_csv]
        ratio = _linear_over_simulated(idf, sim)
        ctx.numbers["impedance_ratio_range"] = [float(np.nanmin(ratio)), float(np.nanmax(ratio))]
        imp_html = f"""{figure(p_f, "impedance vs stiffness")}
<p>The output impedance |F_load / v| of the linear model at the disturbance pulse's frequency
(omega_d = 2 pi / T_pulse = {2 * math.pi / ctx.disturbance.pulse_duration * _HZ:.1f} Hz) times the pulse's peak
velocity is a frequency-domain estimate of the maximum disturbance force. {_impedance_claim(ctx, idf, sim)}
The sin² pulse is not a single frequency and the valve is not linear over the pulse, so this is a check of
orders and trends, not a replacement for the simulation.</p>"""
    # stability map: controller gain x accumulator stiffness, fixed vs independent area control
    kps, ks = _map_grid(ctx)
    n, laws = kps.size, _LAWS
    pending = ctx.parts.pop("frequency_map", None)
    smap = (stability_map(act, "controller.kp", kps, "accumulators.stiffness", ks, laws) if pending is None
            else pending.result())
    import dataclasses

    smap = dataclasses.replace(smap, x_unit="1/m", y_unit="N/m")
    p_map, p_mcsv = out / "stability_map.png", out / "stability_map.csv"
    mark = (act.controller.kp, act.accumulator_1.stiffness)
    figures.draw(p_map, _write_map, smap, p_mcsv, p_map,
                 f"{act.name}: closed-loop stability, kp x accumulator stiffness", mark,
                 f"this actuator: kp = {mark[0]:.3g} 1/m, k = {mark[1]:.3g} N/m")
    files += [p_map, p_mcsv]
    frac = smap.stable_fraction()
    ctx.numbers["stable_fraction"] = frac

    def kp_limit(c: int) -> np.ndarray:
        """Largest stable kp at each stiffness (the first unstable one bounds it)."""
        st = smap.stable[c]
        lim = np.full(ks.size, np.nan)
        for j in range(ks.size):
            bad = np.nonzero(~st[:, j])[0]
            lim[j] = kps[bad[0] - 1] if bad.size and bad[0] > 0 else (kps[-1] if not bad.size else np.nan)
        return lim

    rows = []
    limits = np.array([kp_limit(c) for c in range(len(laws))])
    for j in (0, ks.size // 2, ks.size - 1):
        row = {"accumulator stiffness [N/m]": f"{ks[j]:.3g}"}
        for c, name in enumerate(laws):
            v = limits[c, j]
            row[f"{name}: largest stable kp [1/m]"] = (f"> {kps[-1]:.4g}" if v >= kps[-1] else
                                                       "none" if not np.isfinite(v) else f"{v:.4g}")
        rows.append(row)
    kdf = pd.DataFrame(rows)
    best = max(laws[1:], key=lambda n: frac[n])
    # the loop gain at the null is the valves' flow gain; compare the two hardware readings
    from ..linear import controller_variant, valve_coefficients

    op = model.point
    kq = {name: valve_coefficients(controller_variant(act, name), 0.0, float(op.state[2]), float(op.state[3])).kq
          for name in ("fixed_area", best)}
    verdict = _map_claims(ctx, frac, best, limits[0], limits[laws.index(best)], kps, kq)
    grows = frac[best] > frac["fixed_area"]
    ctx.numbers["null_flow_gain"] = kq
    loop_rows = [
        {"quantity": "bandwidth at -3 dB [Hz]", "value": summ["bandwidth_3db"] * _HZ},
        {"quantity": "bandwidth at -90 deg [Hz]", "value": summ["bandwidth_90deg"] * _HZ},
        {"quantity": "gain margin [dB] (n/a: no -180 deg crossing)",
         "value": 20 * math.log10(summ["gain_margin"]) if 0 < summ["gain_margin"] < math.inf else math.nan},
        {"quantity": "phase margin [deg]", "value": summ["phase_margin"]},
        {"quantity": "static stiffness [N/m]", "value": summ["static_stiffness"]},
    ]
    # an unstable loop has no usable response: its poles say what it does, not margins or bandwidths
    pole_rows = [{"quantity": f"unstable pole {i + 1}: growth rate [1/s] at {u['frequency'] * _HZ:.4g} Hz",
                  "value": u["growth_rate"]} for i, u in enumerate(poles)]
    rows_fa = pd.DataFrame([
        {"quantity": "hydraulic natural frequency omega_h [Hz]", "value": summ["omega_h"] * _HZ},
        {"quantity": "hydraulic damping ratio zeta_h", "value": summ["zeta_h"]},
    ] + (pole_rows if poles else loop_rows))
    plant = (f"""The actuator ({esc(note)}) linearised on its exact analytic Jacobian about the steady state
that holds its set point (dry friction left out: it adds no small-signal damping). Hydraulic natural frequency
omega_h = {_or_na(summ['omega_h'] * _HZ, '.1f', ' Hz')} with damping ratio {_or_na(summ['zeta_h'], '.2f')} (plant,
valve command held);""")
    if poles:
        u = poles[0]
        loop = (f""" the closed loop is unstable about that set point: {len(poles)} unstable
mode{'s' if len(poles) > 1 else ''}, the fastest growing at {u['growth_rate']:.3g} 1/s at {u['frequency'] * _HZ:.3g} Hz (the amplitude doubles every
{u['doubling_time'] * 1e3:.3g} ms). Bandwidths, margins and a static stiffness describe no usable response of an
unstable loop and are not given.""")
    else:
        loop = (f""" closed-loop bandwidth {_hz(summ['bandwidth_3db'])} at -3 dB and {_hz(summ['bandwidth_90deg'])} at
-90 deg; gain margin {_db(summ['gain_margin'])} and phase margin {_deg(summ['phase_margin'])} with the loop broken
at the valve command; static stiffness {_static_words(summ['static_stiffness'])}.""")
    return f"""<p>{plant}{loop}</p>
{figure(p_bode, "Bode")}
{figure(p_imp, "output impedance")}
{table(rows_fa, {"value": fmt(1, 4)})}
{imp_html}
{figure(p_map, "stability map")}
<p>Damping ratio of the least damped closed-loop mode over the proportional gain kp and the stiffness of
both accumulators, for the fixed-area spool and each independent-area law with the same gains and valve limits
({n} x {n} points; black line: the stability boundary; star: this actuator's kp and accumulator stiffness).
Stable fractions: {", ".join(
    f"{esc(k)} {100 * v:.0f} %" if math.isfinite(v) else f"{esc(k)} n/a (no steady state anywhere)"
    for k, v in frac.items())}. The largest stable kp at three stiffnesses:</p>
{table(kdf)}
<div class="verdict {'holds' if grows else 'partly'}">{verdict} See docs/linear.md.</div>
"""
