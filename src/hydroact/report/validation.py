"""Section: validation-style square-wave responses without and with accumulators (Figs. 2-3 analogue)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..metrics import settling, step_info
from ..plotting import place_subplots
from ..result import Result
from ..simulate import simulate_batch
from . import figures
from .claims import Claim
from .context import PaperContext
from .html import esc, figure, fmt, ms_text, table, unsettled_note

__all__ = ["TITLE", "PROGRESS", "build"]

#: The section's heading (the assembler numbers it).
TITLE = 'Validation-style responses (Figs. 2-3 analogue)'
#: The progress line printed when the section starts.
PROGRESS = "validation-style square-wave responses ..."


#: trajectories closer than this share of the step count as the same response
_SAME_SHAPE = 0.02


def _shape_difference(rigid: Result, with_acc: Result, amplitude: float) -> float:
    """Largest distance between the two position responses (same output grid) over the step [-]."""
    a = rigid["x"] - rigid["x"][0]
    b = with_acc["x"] - with_acc["x"][0]
    return float(np.max(np.abs(a - b)) / abs(amplitude))


def _final_motion(res: Result, amplitude: float) -> float:
    """Peak-to-peak position over the last quarter of the run, over the step [-] (what the figure shows there)."""
    last = res.t >= res.t[0] + 0.75 * (res.t[-1] - res.t[0])
    return float(np.ptp(res["x"][last]) / abs(amplitude))


#: the two runs, in the order of the batch
_CASES = ("no accumulator", "with accumulators")


def _plot_responses(results: list[Result | None], rise_times: list[float], frequency: float, half: float,
                    zoom: float, path: Path) -> None:
    """One period of both runs and zooms on the rising and falling edges, written to ``path`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.5, 4.3))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.3, 1, 1]})
    for res, rise, lab, col, ls in zip(results, rise_times, _CASES, ("k", "C3"), ("-", "--")):
        if res is None:
            continue
        x0 = res["x"][0]
        axes[0].plot(res.t, (res["x"] - x0) * 1e3, color=col, ls=ls, lw=1.5, label=lab)
        for ax, t0 in ((axes[1], 0.0), (axes[2], half)):
            sel = (res.t >= t0) & (res.t <= t0 + zoom)
            ax.plot((res.t[sel] - t0) * 1e3, (res["x"][sel] - x0) * 1e3, color=col, ls=ls, lw=1.6,
                    label=f"{lab}" + (f" (rise {rise * 1e3:.1f} ms)" if ax is axes[1] else ""))
    r0 = results[0] or results[1]
    if r0 is not None:
        axes[0].plot(r0.t, (r0["x_command"] - r0["x"][0]) * 1e3, color="0.6", lw=1.0, ls="-.", label="command")
        for ax, t0 in ((axes[1], 0.0), (axes[2], half)):
            sel = (r0.t >= t0) & (r0.t <= t0 + zoom)
            ax.plot((r0.t[sel] - t0) * 1e3, (r0["x_command"][sel] - r0["x"][0]) * 1e3, color="0.6", lw=1.0, ls="-.")
    axes[0].set_xlabel("time [s]")
    axes[0].set_title(f"{frequency:g} Hz square wave, one period", fontsize=10)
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
    place_subplots(fig, left=0.7, right=0.2, bottom=0.62, top=0.7, wspace=0.7)
    fig.savefig(path, dpi=110)


def _paper_pattern(d: dict) -> str:
    """Which reading of the two runs holds: "same", "paper" (slower, less damped, at rest), "moving", "other"."""
    if not (math.isfinite(d["rise_rigid"]) and math.isfinite(d["rise_acc"]) and math.isfinite(d["departure"])):
        return "none"
    if d["departure"] < _SAME_SHAPE:
        return "same"
    moving = max(d["final_motion_rigid"], d["final_motion_acc"]) > _SAME_SHAPE
    if moving or not (d["settled_rigid"] and d["settled_acc"]):
        return "moving"
    if d["rise_acc"] > d["rise_rigid"] * 1.01:
        return "paper, less damped" if d["overshoot_acc"] > d["overshoot_rigid"] + 0.1 else "paper, slower"
    return "other"


def _compare(ctx: PaperContext, rows: list[dict]) -> str:
    """The one checked sentence comparing the two runs (from the validation table's two rows)."""
    rig, acc = rows
    d = {"table": "validation_responses.csv", "rise_rigid": rig["rise_time"], "rise_acc": acc["rise_time"],
         "overshoot_rigid": rig["overshoot"], "overshoot_acc": acc["overshoot"], "settled_rigid": rig["settled"],
         "settled_acc": acc["settled"], "departure": acc["departure"], "final_motion_rigid": rig["final_motion"],
         "final_motion_acc": acc["final_motion"]}
    if _paper_pattern(d) == "none":
        return ""
    rate = (f"{abs(d['rise_acc'] / d['rise_rigid'] - 1) * 100:.1f} % "
            f"{'longer' if d['rise_acc'] > d['rise_rigid'] else 'shorter'}")
    dev = f"{d['departure'] * 100:.1f} % of the step"
    osc = f"overshoot {d['overshoot_acc']:.2f} % against {d['overshoot_rigid']:.2f} %"
    rule = ("same: the trajectories within 2 % of the step; moving: a run not settled or moving by more than 2 % of "
            "the step peak to peak in its last quarter; paper: both at rest, rise time > 1 % longer with accumulators "
            "(less damped: overshoot more than 0.1 point larger); other: the rest")
    return ctx.claim(*(Claim("validation.compare", text, d, lambda d, w=which: _paper_pattern(d) == w, rule)
                       for which, text in (
        ("same", f"Here the preset's accumulators barely change the response (the trajectories within {dev} of each "
                 f"other; 10-90 % rise time {rate}), so this actuator does not show the paper's contrast."),
        ("paper, less damped", f"Here, with accumulators, the 10-90 % rise time is {rate} ({osc}; both at rest, the "
                               f"trajectories up to {dev} apart): slower and less damped, as the paper reports for "
                               f"added compliance."),
        ("paper, slower", f"Here, with accumulators, the 10-90 % rise time is {rate} ({osc}; both at rest, the "
                          f"trajectories up to {dev} apart): slower, as the paper reports for added compliance, but "
                          f"not less damped."),
        ("moving", f"Here a run is still moving in the last quarter of the period (peak to peak "
                   f"{d['final_motion_rigid'] * 100:.2f} % of the step without, {d['final_motion_acc'] * 100:.2f} % "
                   f"with accumulators; the trajectories up to {dev} apart), so the difference is not the paper's "
                   f"slower, less damped step response."),
        ("other", f"Here, with accumulators, the 10-90 % rise time is {rate} ({osc}; the trajectories up to {dev} "
                  f"apart): not the paper's pattern (slower and less damped)."))))


def build(ctx: PaperContext) -> str:
    """Simulate one period of the square wave without and with accumulators, draw it, describe it.

    Parameters
    ----------
    ctx : PaperContext
        The report run: configuration, output folder, files and numbers so far.

    Returns
    -------
    str
        The section's HTML after its heading.
    """
    act, square, out, files = ctx.actuator, ctx.square, ctx.out, ctx.files
    with_acc, acc_note = ctx.with_accumulators()
    rigid = act.replace(accumulator_1=None, accumulator_2=None)
    period = 1.0 / square.frequency
    sq = dataclasses.replace(square, duration=min(square.duration, period))
    bsq = simulate_batch([rigid, with_acc], sq)
    half = 0.5 * period
    zoom = min(0.25 * half, max(6 * step_info(bsq.results[0]).rise_time if bsq.results[0] else 0.15, 0.08))
    dev = (_shape_difference(bsq.results[0], bsq.results[1], square.amplitude)
           if all(r is not None for r in bsq.results) else math.nan)
    val_rows = []
    for res, err, lab in zip(bsq.results, bsq.errors, _CASES):
        if res is None:
            val_rows.append({"case": lab, "rise_time": math.nan, "overshoot": math.nan, "settling_time": math.nan,
                             "settled": False, "final_motion": math.nan, "departure": math.nan, "error": err})
            continue
        si = step_info(res)
        val_rows.append({"case": lab, "rise_time": si.rise_time, "overshoot": si.overshoot,
                         "settling_time": si.settling_time, "settled": settling(res).settled,
                         "final_motion": _final_motion(res, square.amplitude),
                         "departure": 0.0 if lab == _CASES[0] else dev, "error": ""})
    p_val = out / "fig2_3_validation_responses.png"
    figures.draw(p_val, _plot_responses, bsq.results, [r["rise_time"] for r in val_rows], square.frequency, half,
                 zoom, p_val)
    files.append(p_val)
    val_df = pd.DataFrame(val_rows)
    p = out / "validation_responses.csv"
    val_df.to_csv(p, index=False)
    files.append(p)
    not_at_rest = [(lab, settling(res).reason) for res, lab in zip(bsq.results, _CASES)
                   if res is not None and not settling(res).settled]
    unsettled_html = unsettled_note([a for a, _ in not_at_rest], [b for _, b in not_at_rest],
                                    "are drawn all the same; their numbers describe responses still moving")
    r_rig = val_rows[0].get("rise_time", math.nan)
    r_acc = val_rows[1].get("rise_time", math.nan)
    fail_txt = "".join(f" The run {esc(r['case'])} failed: {esc(r['error'])}." for r in val_rows if r.get("error"))
    val_note = _compare(ctx, val_rows) or ("One of the two runs failed or never reached 90 % of the command, so "
                                           "there is nothing to compare.")
    return f"""{figure(p_val, "square-wave responses")}
<p>The paper validated its model against measurements with and without accumulators, using a
{square.frequency:g} Hz square wave ("effectively a step input"). We have no measurements, so this figure is
only the model's side of that two-point validation: the position response to the preset's square wave
({square.amplitude * 1e3:g} mm) of the actuator without accumulators (rigid chamber walls) and with
{esc(acc_note)}. The 10-90 % rise time of the first edge is {ms_text(r_rig)} without and
{ms_text(r_acc)} with accumulators.{fail_txt} This figure cannot confirm or refute the paper's validation (that
needs test data). {val_note}</p>
{unsettled_html}
{table(val_df.drop(columns=["error"]), {"rise_time": fmt(1e3), "settling_time": fmt(1e3), "overshoot": fmt(1, 3),
                                        "departure": fmt(100, 3), "final_motion": fmt(100, 3),
                                        "settled": lambda v: "yes" if v else "no"},
        {"rise_time": "rise time [ms]", "settling_time": "settling time (2 %) [ms]", "overshoot": "overshoot [%]",
         "departure": "largest distance to the rigid response [% of step]", "settled": "at rest by the end",
         "final_motion": "peak to peak, last quarter [% of step]"})}
"""
