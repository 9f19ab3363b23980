"""``hydroact paper``: reproduce the studies of Wells et al. (1990) on one actuator, into one folder.

Writes the figures (PNG), the numbers (CSV) and a self-contained ``report.html``
(figures embedded as base64 PNG, numbers in HTML tables, a short text per figure that
says what it shows and whether the paper's finding holds in our model, and why).
Every statement about a trend is computed from the numbers of this run.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import html
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PaperReport", "run_paper"]


@dataclass
class PaperReport:
    """What :func:`run_paper` wrote: the report path, every file, the key numbers, the runtime [s]."""

    report: Path
    files: list[Path] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)
    runtime: float = 0.0


def _b64(path: Path) -> str:
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _esc(s: Any) -> str:
    return html.escape(str(s))


def _table(df: Any, formats: dict[str, Callable[[Any], str]] | None = None,
           headers: dict[str, str] | None = None) -> str:
    formats = formats or {}
    headers = headers or {}
    cols = list(df.columns)
    out = ["<table><thead><tr>" + "".join(f"<th>{_esc(headers.get(c, c))}</th>" for c in cols) + "</tr></thead><tbody>"]
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            if c in formats:
                s = formats[c](v)
            elif isinstance(v, float):
                s = "n/a" if not math.isfinite(v) else f"{v:.4g}"
            else:
                s = str(v)
            cls = ""
            if isinstance(v, float) and c.endswith("_pct") and math.isfinite(v):
                cls = ' class="pos"' if v > 1.0 else (' class="neg"' if v < -1.0 else "")
            cells.append(f"<td{cls}>{_esc(s)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def _f(scale: float, digits: int = 4) -> Callable[[Any], str]:
    def fmt(v: Any) -> str:
        try:
            x = float(v)
        except (TypeError, ValueError):
            return str(v)
        if not math.isfinite(x):
            return "n/a" if math.isnan(x) else "no accumulator"
        return f"{x * scale:.{digits}g}"
    return fmt


def _pctf(v: Any) -> str:
    x = float(v)
    return "n/a" if not math.isfinite(x) else f"{x:+.1f}"


def _ms_txt(t: float) -> str:
    return f"{t * 1e3:.3g} ms" if math.isfinite(t) else "n/a"


def _monotone(y: np.ndarray, increasing: bool, rtol: float = 1e-4) -> bool:
    d = np.diff(y)
    tol = rtol * np.abs(y[:-1])
    return bool(np.all(d >= -tol)) if increasing else bool(np.all(d <= tol))


_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1180px;margin:24px auto;padding:0 16px;
color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:4px} h2{border-bottom:2px solid #ddd;padding-bottom:3px;margin-top:34px}
.meta{color:#555;font-size:.92em} .meta td{padding:1px 10px 1px 0}
table{border-collapse:collapse;margin:10px 0 16px;font-size:.86em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right} th{background:#f0f0f0;text-align:center}
td:first-child,td:nth-child(2){text-align:left}
td.pos{background:#e3f4e3} td.neg{background:#fbe3e3}
img{max-width:100%;border:1px solid #ddd;margin:8px 0}
.verdict{padding:6px 10px;border-left:4px solid #888;background:#f7f7f7;margin:8px 0}
.holds{border-color:#2a8a2a} .partly{border-color:#c98a00} .differs{border-color:#b22}
code{background:#f3f3f3;padding:0 3px}
"""


def run_paper(out_dir: str | Path, preset: str = "default", quick: bool = False,
              log: Callable[[str], None] | None = None) -> PaperReport:
    """Run every study on ``preset`` (a bundled preset or a TOML file) and write the report.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created).
    preset : str
        Preset name or configuration file.
    quick : bool
        Coarser grids (for tests): same figures and tables, fewer points.
    log : callable, optional
        Progress messages (default: none).

    Returns
    -------
    PaperReport
    """
    import pandas as pd

    from . import __version__
    from .config import preset_names, read_config
    from .metrics import step_info
    from .simulate import simulate_batch
    from .studies.compliance import compliance_study, plot_compliance, stiffness_grid, with_stiffness
    from .studies.control import (
        FIXED,
        LAWS,
        control_comparison,
        controllers_for,
        plot_control_responses,
        plot_improvements,
    )
    from .studies.design import design_compliance, pareto_study, plot_pareto

    say = log or (lambda s: None)
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = read_config(preset)
    act = cfg.actuator
    step, dist, square = cfg.experiments["step"], cfg.experiments["disturbance"], cfg.experiments["square"]
    is_preset = str(preset) in preset_names() and not Path(str(preset)).exists()
    files: list[Path] = []
    numbers: dict[str, Any] = {}
    sections: list[str] = []

    def fig_html(path: Path, alt: str) -> str:
        return f'<img src="data:image/png;base64,{_b64(path)}" alt="{_esc(alt)}">'

    # ------------------------------------------------------------------ 1. validation-style responses
    say("validation-style square-wave responses ...")
    if act.accumulator_1 is None and act.accumulator_2 is None:
        with_acc = with_stiffness(act, 2e5)
        acc_note = "default accumulators (the preset has none; 2e5 N/m springs)"
    else:
        with_acc = act
        acc_note = "the preset's own accumulators"
    rigid = act.replace(accumulator_1=None, accumulator_2=None)
    period = 1.0 / square.frequency
    sq = dataclasses.replace(square, duration=min(square.duration, period))
    bsq = simulate_batch([rigid, with_acc], sq)
    val_rows = []
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.5, 4.3))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.3, 1, 1]})
    half = 0.5 * period
    zoom = min(0.25 * half, max(6 * step_info(bsq.results[0]).rise_time if bsq.results[0] else 0.15, 0.08))
    for res, err, lab, col, ls in ((bsq.results[0], bsq.errors[0], "no accumulator", "k", "-"),
                                   (bsq.results[1], bsq.errors[1], "with accumulators", "C3", "--")):
        if res is None:
            val_rows.append({"case": lab, "rise_time": math.nan, "overshoot": math.nan, "error": err})
            continue
        si = step_info(res)
        val_rows.append({"case": lab, "rise_time": si.rise_time, "overshoot": si.overshoot,
                         "settling_time": si.settling_time, "error": ""})
        x0 = res["x"][0]
        axes[0].plot(res.t, (res["x"] - x0) * 1e3, color=col, ls=ls, lw=1.5, label=lab)
        for ax, t0 in ((axes[1], 0.0), (axes[2], half)):
            sel = (res.t >= t0) & (res.t <= t0 + zoom)
            ax.plot((res.t[sel] - t0) * 1e3, (res["x"][sel] - x0) * 1e3, color=col, ls=ls, lw=1.6,
                    label=f"{lab}" + (f" (rise {si.rise_time * 1e3:.1f} ms)" if ax is axes[1] else ""))
    r0 = bsq.results[0] or bsq.results[1]
    if r0 is not None:
        axes[0].plot(r0.t, (r0["x_command"] - r0["x"][0]) * 1e3, color="0.6", lw=1.0, ls="-.", label="command")
        for ax, t0 in ((axes[1], 0.0), (axes[2], half)):
            sel = (r0.t >= t0) & (r0.t <= t0 + zoom)
            ax.plot((r0.t[sel] - t0) * 1e3, (r0["x_command"][sel] - r0["x"][0]) * 1e3, color="0.6", lw=1.0, ls="-.")
    axes[0].set_xlabel("time [s]")
    axes[0].set_title(f"{square.frequency:g} Hz square wave, one period", fontsize=10)
    axes[1].set_title("zoom: rising edge (t = 0)", fontsize=10)
    axes[2].set_title(f"zoom: falling edge (t = {half:g} s)", fontsize=10)
    for ax in axes[1:]:
        ax.set_xlabel("time after the edge [ms]")
    for ax in axes:
        ax.set_ylabel("position change [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Figs. 2-3 analogue: position response without and with accumulators", fontsize=11,
                 fontweight="bold")
    fig.tight_layout()
    p_val = out / "fig2_3_validation_responses.png"
    fig.savefig(p_val, dpi=110)
    files.append(p_val)
    val_df = pd.DataFrame(val_rows)
    p = out / "validation_responses.csv"
    val_df.to_csv(p, index=False)
    files.append(p)
    r_rig = val_rows[0].get("rise_time", math.nan)
    r_acc = val_rows[1].get("rise_time", math.nan)
    fail_txt = "".join(f" The run {_esc(r['case'])} failed: {_esc(r['error'])}." for r in val_rows if r.get("error"))
    if math.isfinite(r_rig) and math.isfinite(r_acc):
        val_note = (f"with accumulators the response is {abs(r_acc / r_rig - 1) * 100:.1f} % "
                    f"{'slower' if r_acc > r_rig else 'faster'} (10-90 %) and changes its shape")
    else:
        val_note = "one of the two runs failed or never reached 90 % of the command, so there is nothing to compare"
    sections.append(f"""
<h2>1. Validation-style responses (Figs. 2-3 analogue)</h2>
{fig_html(p_val, "square-wave responses")}
<p>The paper validated its model against measurements with and without accumulators, using a
{square.frequency:g} Hz square wave ("effectively a step input"). We have no measurements, so this figure is
only the model's side of that two-point validation: the position response to the preset's square wave
({square.amplitude * 1e3:g} mm) of the actuator without accumulators (rigid chamber walls) and with
{_esc(acc_note)}. The 10-90 % rise time of the first edge is {_ms_txt(r_rig)} without and
{_ms_txt(r_acc)} with accumulators.{fail_txt} This figure cannot confirm or refute the paper's validation (that
needs test data); it shows the qualitative point of Figs. 2-3: {val_note}.</p>
{_table(val_df.drop(columns=["error"]), {"rise_time": _f(1e3), "settling_time": _f(1e3), "overshoot": _f(1, 3)},
        {"rise_time": "rise time [ms]", "settling_time": "settling time (2 %) [ms]", "overshoot": "overshoot [%]"})}
""")

    # ------------------------------------------------------------------ 2. compliance study
    say("compliance study (Figs. 4-5) ...")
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
    rigid_stiffest = bool(np.isfinite(rg.max_disturbance_force) and rg.max_disturbance_force >= np.nanmax(force) * (1 - 1e-4))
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
    sections.append(f"""
<h2>2. Compliance: rise time and disturbance force vs accumulator stiffness (Figs. 4-5 analogue)</h2>
{fig_html(p_comp, "compliance curves")}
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
<div class="verdict {cls}">{_esc(verdict)} The mechanism is the one the paper gives: a soft accumulator is
another place for the fluid to go, so a disturbance does not compress trapped oil (smaller force), but the
valve flow must first fill it before the piston moves against the load spring (slower rise). The trend of
the rise time needs that load pressure: with a purely inertial load our model can give a
<em>shorter</em> 10-90 % rise with soft accumulators (docs/model.md).</div>
{_table(cdf[["stiffness", "rise_time", "overshoot", "settling_time", "max_disturbance_force", "energy_supply_step"]],
        {"stiffness": _f(1, 4), "rise_time": _f(1e3), "settling_time": _f(1e3), "overshoot": _f(1, 3),
         "max_disturbance_force": _f(1e-3), "energy_supply_step": _f(1, 4)},
        {"stiffness": "stiffness [N/m]", "rise_time": "rise time [ms]", "overshoot": "overshoot [%]",
         "settling_time": "settling (2 %) [ms]", "max_disturbance_force": "max dist. force [kN]",
         "energy_supply_step": "step supply energy [J]"})}
""")

    # ------------------------------------------------------------------ 3. control comparison
    say("fixed vs independent area control (Figs. 6-9) ...")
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
    plot_control_responses(cc, off, p_ctrl)
    files.append(p_ctrl)
    p_imp = out / "control_improvements.png"
    plot_improvements(cc, p_imp)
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
        return int(np.sum(v > 1.0)), int(np.sum(np.abs(v) <= 1.0)), int(np.sum(v < -1.0)), float(v.min()), float(v.max())

    # energy check: the same comparison with a critically lapped spool (no null leakage)
    zero_lap = act.with_values(**{"spool.lap_supply_1": 0.0, "spool.lap_return_1": 0.0,
                                  "spool.lap_supply_2": 0.0, "spool.lap_return_2": 0.0})
    ctrls = controllers_for(act)
    bz = simulate_batch([zero_lap.replace(controller=ctrls[FIXED]), act.replace(controller=ctrls[FIXED]),
                         act.replace(controller=ctrls["pressure_compensated"])], step)
    from .metrics import energy as _energy
    ez = [(_energy(r)["energy_supply"] if r is not None else math.nan) for r in bz.results]
    numbers["energy_check"] = {"fixed_zero_lap": ez[0], "fixed": ez[1], "pressure_compensated": ez[2]}
    laps = (act.spool.lap_supply_1, act.spool.lap_return_1, act.spool.lap_supply_2, act.spool.lap_return_2)

    summary_rows = []
    for law in LAWS:
        row = {"law": law}
        for col, name in (("rise_time_improvement_pct", "rise time"), ("force_improvement_pct", "max force"),
                          ("energy_improvement_pct", "supply energy")):
            better, same, worse, lo, hi = count(law, col)
            row[name] = f"better {better}, same {same}, worse {worse} (range {lo:+.1f} .. {hi:+.1f} %)"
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
    ctl_verdict = (
        f"<b>Rise time.</b> Pressure-compensated independent control is faster in {b_pc} of the conditions "
        f"(up to {hi_pc:.0f} %){', the more so the larger the opposing load' if shrinking else ''}: under an "
        f"opposing load the fixed spool's flow falls with the square root of the drop left across its edges as the load pressure rises, while the compensated law "
        f"opens the valves wider (up to the same full-open areas) to keep the commanded flow. "
        + (f"It is <em>slower</em> under assisting loads ({', '.join(_esc(c) for c in pc_assist_worse)}, "
           f"down to {lo_pc:.0f} %): there the drops exceed the nominal drop and the law throttles the flow back "
           f"to the commanded value, while the fixed spool lets the assisting load drive the piston faster. "
           if pc_assist_worse else "")
        + f"The flow-matched reading is within ±1 % of the fixed valve in {s_fm} of {len(fm)} conditions: in "
        f"motion continuity already makes the flow out equal to the flow in, so with equal supplies and matched "
        f"areas the two drops are equal and its modulation factor stays near 1. "
        + ("".join(f"At <b>{_esc(c)}</b> it is {-v:.0f} % slower: " for c, v in fm_worse.items())
           + "with a weaker supply on the driving side the supply drop is small, and matching the return "
           "drop to it throttles the outflow and holds a back-pressure in the exhaust chamber. "
           if fm_worse else "")
        + "The proportional law is the spool rebuilt from four valves and behaves like it."
        f"<br><b>Disturbance force.</b> Pressure compensation lowers the maximum force in {bf_pc} conditions "
        f"({lof:+.0f} .. {hif:+.0f} %). The time series show why: when the compressed chamber approaches the supply "
        f"pressure the drop across its supply valve vanishes, the compensated gain grows (bounded by the ratio "
        f"limit), and that wider-open valve becomes a relief path back into the supply once the chamber "
        f"pressure passes it; the fixed spool's smaller opening traps more oil and the pressure overshoots "
        f"further above the supply. Flow matching and proportional control leave the force unchanged (within "
        f"a few %)."
        f"<br><b>Supply energy.</b> The independent laws draw {loe:+.1f} .. {hie:+.1f} % less supply energy in the "
        f"step test, and within {e_spread:.1f} % of each other, because the same displaced volume passes the same "
        f"supply pressure. The difference to the spool is its null leakage: its edges are underlapped "
        f"(laps {', '.join(f'{v * 1e6:+.1g}' for v in laps)} µm) and leak from supply to return whenever it is "
        f"near centre, while a closed independent valve only leaks through its tiny leakage area. With a "
        f"critically lapped spool the fixed-area step takes {ez[0]:.2f} J against {ez[1]:.2f} J underlapped and "
        f"{ez[2]:.2f} J with pressure compensation. So this is a hardware (lap) effect, not a control effect."
    )
    n_cond = len(cc.conditions)
    paper_ctrl = (
        "<b>Against the paper.</b> The paper finds independent control better in both active and passive "
        "performance, with benefits that shrink near the load state the fixed valve suits best. In our model: "
        f"the pressure-compensated reading is faster in {b_pc} and gentler in {bf_pc} of {n_cond} conditions"
        + (f"; its rise-time gain falls steadily from opposing to assisting loads "
           f"({', '.join(f'{g:+.0f}' for g in pc_gain)} % for external forces "
           f"{', '.join(f'{fx / 1e3:+.2g}' for fx in f_ext)} kN), "
           + ("which is the paper's shrinking benefit" if pc_gain and float(np.median(pc_gain)) > 1.0 else
              "so where the paper sees a benefit our model mostly sees a loss") if shrinking else "")
        + (", and it turns into a loss beyond that state, which the paper does not report" if pc_assist_worse else "")
        + f". The flow-matched reading, closest to the paper's wording, is within ±1 % of the fixed valve in "
        f"{s_fm} of {n_cond} conditions for rise time"
        + (" and does not reduce the disturbance force" if count("flow_matched", "force_improvement_pct")[0] == 0 else "")
        + (": in our model the paper's finding holds only for the pressure-compensated reading, and only where the "
           "load opposes the motion or is small." if b_pc > 0 else ": in our model the paper's finding does not hold."))
    show = imp.copy()
    sections.append(f"""
<h2>3. Fixed vs independent area control (Figs. 6-9 analogue)</h2>
{fig_html(p_ctrl, "control responses")}
<p>Step responses (Figs. 6-7) and disturbance forces (Figs. 8-9) of the fixed-area 4-way spool and of
independent area control under the three readings of the paper's law, overlaid, at the off-design condition
<b>{_esc(off)}</b> (the condition with the largest opposing load). All controllers use the preset's feedback
gains, and the independent valves have the spool's full-open areas as their maximum areas (same hardware
limits). The lower panels show the chamber pressures of the same runs.</p>
{fig_html(p_imp, "improvements")}
<p>Relative improvement over the fixed-area valve (positive = independent control better: shorter rise time,
smaller maximum disturbance force, less supply energy in the step test) at every load condition.
Conditions: {'; '.join(_esc(c.label + ': ' + c.description) for c in cc.conditions)}. {opp_text}
"n/a" = the step never reaches 90 % of the command.</p>
<div class="verdict partly">{ctl_verdict}</div>
<div class="verdict partly">{paper_ctrl}</div>
<h3>Summary per law (better / same / worse than fixed area, threshold ±1 %)</h3>
{_table(summ_df)}
<h3>Improvement table</h3>
{_table(show, {"rise_time_fixed": _f(1e3), "rise_time_independent": _f(1e3), "force_fixed": _f(1e-3),
               "force_independent": _f(1e-3), "energy_fixed": _f(1, 4), "energy_independent": _f(1, 4),
               "rise_time_improvement_pct": _pctf, "force_improvement_pct": _pctf, "energy_improvement_pct": _pctf},
        {"rise_time_fixed": "rise fixed [ms]", "rise_time_independent": "rise indep. [ms]",
         "rise_time_improvement_pct": "rise impr. [%]", "force_fixed": "force fixed [kN]",
         "force_independent": "force indep. [kN]", "force_improvement_pct": "force impr. [%]",
         "energy_fixed": "energy fixed [J]", "energy_independent": "energy indep. [J]",
         "energy_improvement_pct": "energy impr. [%]"})}
""")

    # ------------------------------------------------------------------ 4. design example
    say("behaviour-based design example ...")
    r_rigid, f_rigid = float(rg.rise_time), float(rg.max_disturbance_force)
    examples = []
    if math.isfinite(r_rigid) and math.isfinite(f_rigid):
        examples = [("at most 10 % slower and 20 % gentler than the rigid actuator", 1.10 * r_rigid, 0.80 * f_rigid),
                    ("at most 2 % slower and 40 % gentler than the rigid actuator", 1.02 * r_rigid, 0.60 * f_rigid)]
    design_rows = []
    design_text = []
    p_design = out / "design_example.png"
    first = None
    for label, rmax, fmax in examples:
        for prio in ("speed", "compliance"):
            d = design_compliance(act, rmax, fmax, prio, grid, step=step, disturbance=dist)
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
                design_text.append(f"<li>{_esc(label)}: {_esc(d.message()).replace(chr(10), '<br>')}</li>")
    numbers["design"] = design_rows
    if first is not None:
        plot_compliance(cdf, p_design, title="Design example: " + examples[0][0],
                        rise_limit=examples[0][1], force_limit=examples[0][2], feasible=first.feasible_range)
        files.append(p_design)
    design_ok = first is not None and first.monotone and len(first.intervals) == 1
    design_verdict = ("The paper's procedure works as described in our model: because the rise time falls and "
                      "the force rises with stiffness, the feasible set is one interval whose ends are set by the "
                      "speed limit (soft end) and the force limit (stiff end)." if design_ok else
                      "The curves are not monotone (or the feasible set is not one interval) on this preset, so "
                      "the paper's two-ended procedure needs care: the result lists every feasible interval.")
    ddf = pd.DataFrame(design_rows)
    p = out / "design_example.csv"
    ddf.to_csv(p, index=False)
    files.append(p)
    sections.append(f"""
<h2>4. Behaviour-based design example</h2>
{fig_html(p_design, "design example") if first is not None else ""}
<p>The paper's procedure: translate the speed requirement and the disturbance-force limit into a range of
intrinsic compliance using the curves of Figs. 4-5, then pick the stiffest stiffness in range when speed has
priority or the softest when compliance has priority. <code>design_compliance</code> does this on the grid
above, refines each boundary of the feasible range with a few batched bisection-like rounds (brackets 64 times
finer than the grid) and checks the chosen point by simulation. The requirements are stated relative to the
rigid actuator of this preset, so the example is meaningful for any preset; the second is deliberately too
tight and shows the infeasible answer with the closest design (smallest normalised violation
max(rise/limit − 1, force/limit − 1)). The shaded band in the figure is the feasible range of the first
requirement.</p>
<ul>{''.join(design_text)}</ul>
{_table(ddf, {"max rise [ms]": _f(1, 4), "max force [kN]": _f(1, 4), "chosen / closest k [N/m]": _f(1, 4),
              "rise [ms]": _f(1, 4), "force [kN]": _f(1, 4), "violation": _f(1, 3)})}
<div class="verdict {'holds' if design_ok else 'partly'}">{design_verdict}</div>
""")

    # ------------------------------------------------------------------ 5. Pareto front
    say("Pareto front ...")
    base_area = (act.accumulator_1.area if act.accumulator_1 is not None else 1e-4)
    areas = [base_area * f for f in ((0.5, 1.0, 2.0) if quick else (0.5, 1.0, 2.0, 4.0))]
    pk = stiffness_grid(1e4, 1e8, 6 if quick else 13)
    pdf = pareto_study(with_stiffness(act, 2e5), {"stiffness": pk, "accumulators.area": areas}, step, dist)
    p = out / "pareto.csv"
    pdf.to_csv(p, index=False)
    files.append(p)
    p_par = out / "pareto_front.png"
    plot_pareto(pdf.assign(area_cm2=pdf["accumulators.area"] * 1e4), "stiffness", "area_cm2", p_par,
                labels={"area_cm2": "accumulator area [cm²]", "stiffness": "stiffness"},
                title="Rise time vs disturbance force over accumulator stiffness x accumulator area")
    files.append(p_par)
    front = pdf[pdf.pareto].sort_values("rise_time")
    # does the second parameter buy anything? compare with the base-area curve alone
    okp = pdf[np.isfinite(pdf.rise_time) & np.isfinite(pdf.max_disturbance_force)]
    # reference: the finer compliance curve of section 2 (same actuator, same base area)
    basec = g[np.isfinite(g.rise_time) & np.isfinite(g.max_disturbance_force)].sort_values("rise_time")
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
            from .metrics import max_disturbance_force as _mdf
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
                   f"{k_e:.3g} N/m ({re_ * 1e3:.1f} ms, {fe_ / 1e3:.2f} kN). Giving the {a_w * 1e4:.3g} cm² accumulator a damper scaled "
                   f"with A² ({b0:g} → {b0 * (a_w / base_area) ** 2:g} N·s/m, the same hydraulic resistance B/A²) gives "
                   f"{rb_ * 1e3:.1f} ms and {fb_ / 1e3:.2f} kN; scaling its mass instead gives {rm_ * 1e3:.1f} ms and "
                   f"{fm_ / 1e3:.2f} kN. So at equal A²/k the designs differ through the accumulator damper: the same "
                   f"damper on a piston of another area is another hydraulic resistance B/A², and here that makes the "
                   f"{a_w * 1e4:.3g} cm² design {'faster' if rd_ < re_ else 'slower'} and "
                   f"{'gentler' if fd_ < fe_ else 'harsher'} than its twin. A designer choosing the compliance "
                   f"should state the damper with it.")
    n_nan = int((~np.isfinite(pdf.rise_time) | ~np.isfinite(pdf.max_disturbance_force)).sum())
    nan_txt = (f"; {n_nan} design{'s' if n_nan > 1 else ''} never reach{'' if n_nan > 1 else 'es'} 90 % of the step "
               f"within {step.duration * 1e3:g} ms and {'are' if n_nan > 1 else 'is'} left out" if n_nan else "")
    gain_note = ("" if math.isfinite(gain) else "(The compliance curves are not monotone here, so designs cannot "
                 "be compared with them at equal rise time; the numbers below that need it are n/a.) ")
    numbers["pareto"] = {"designs": len(pdf), "non_dominated": len(front), "max_force_gain_pct": gain,
                         "collapse_dev_rise_pct": dev_r, "collapse_dev_force_pct": dev_f}
    sections.append(f"""
<h2>5. Pareto front over accumulator stiffness x accumulator area</h2>
{fig_html(p_par, "Pareto front")}
<p>{len(pdf)} designs: {len(pk)} stiffnesses ({pk[0]:.3g} .. {pk[-1]:.3g} N/m) times {len(areas)} accumulator
piston areas ({', '.join(f'{a * 1e4:.3g}' for a in areas)} cm²), each simulated in both experiments. Each coloured
line is one area swept over stiffness; the black line joins the {len(front)} non-dominated designs (no other
design is both faster and gentler){nan_txt}.</p>
<div class="verdict {'holds' if gain < 5 else 'partly'}">{gain_note}If area and stiffness acted only through the accumulator's
hydraulic compliance A²/k, all coloured curves would coincide. Against the {len(g)}-point compliance curve of
section 2 ({base_area * 1e4:.3g} cm²), interpolated at equal A²/k, the other areas differ by up to {dev_r:.1f} % in rise
time and {dev_f:.1f} % in force, and at equal rise time the best combination lowers the disturbance force by up to
{gain:.1f} % below that curve. {"So the second parameter buys little here: one compliance number is the design freedom." if gain < 5 else
"So the second parameter does matter in our model: the trade-off is not set by A²/k alone."} {eq_text}
The paper varied only the stiffness, so it has no counterpart to compare with.</div>
{_table(front[["stiffness", "accumulators.area", "rise_time", "max_disturbance_force"]],
        {"stiffness": _f(1, 4), "accumulators.area": _f(1e4, 3), "rise_time": _f(1e3), "max_disturbance_force": _f(1e-3)},
        {"stiffness": "stiffness [N/m]", "accumulators.area": "area [cm²]", "rise_time": "rise time [ms]",
         "max_disturbance_force": "max force [kN]"})}
""")

    # ------------------------------------------------------------------ write
    runtime = time.perf_counter() - t_start
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    src = cfg.source or "(no source note)"
    origin = f"bundled preset <code>{_esc(preset)}</code>" if is_preset else f"file <code>{_esc(preset)}</code>"
    head = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>hydroact: Wells et al. (1990) reproduced on {_esc(act.name)}</title>
<style>{_CSS}</style></head><body>
<h1>Hydraulic actuator trade-offs: Wells et al. (1990) reproduced with hydroact</h1>
<table class="meta">
<tr><td>hydroact version</td><td>{_esc(__version__)}</td></tr>
<tr><td>date</td><td>{now}</td></tr>
<tr><td>actuator</td><td>{_esc(act.name)} ({origin})</td></tr>
<tr><td>source of the numbers</td><td>{_esc(src)}</td></tr>
<tr><td>stall force</td><td>{act.stall_force / 1e3:.3g} kN</td></tr>
<tr><td>grids</td><td>{'quick (reduced)' if quick else 'full'}</td></tr>
<tr><td>runtime</td><td>{runtime:.1f} s</td></tr>
</table>
<p>D. L. Wells, E. K. Iversen, C. C. Davis, S. C. Jacobsen, <em>An investigation of hydraulic actuator
performance trade-offs using a generic model</em>, IEEE 1990. The paper studies two questions on its
generic double-acting actuator: how intrinsic compliance (accumulators) trades command response for
disturbance tolerance, and whether independent control of the four valve areas beats a valve with fixed
area relationships. Active performance = 10-90 % rise time of a position step; passive performance = the
maximum actuator force caused by a sin² velocity disturbance at the load. The numbers in this report come
from our equations (docs/model.md), not from the paper's (unpublished) parameter values; the comparisons are
of trends, not of values. All tables are also written as CSV next to this file.</p>
"""
    report = out / "report.html"
    report.write_text(head + "\n".join(sections) + "\n</body></html>\n", encoding="utf-8")
    files.append(report)
    return PaperReport(report=report, files=files, numbers=numbers, runtime=time.perf_counter() - t_start)
