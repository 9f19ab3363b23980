"""Designs away from stops, pressure limits, cavitation and cliffs; a feasible set that does not hang on the grid.

The expected answers come from closed forms (synthetic sources) or from simulating the chosen
stiffness directly and reading its time series here, not from the design code's own numbers.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import hydroact as h
from hydroact.cli import main
from hydroact.studies import design_compliance, evaluate_stiffnesses, stiffness_grid
from hydroact.studies.design import RESOLUTION, StiffnessSimulations

# ----------------------------------------------------------------------------- synthetic sources

# rise falls as A/k + B except for a bump that lifts it above the limit between K1 and K2 (a non-monotone
# curve, as the accumulator stops make it on the default preset); force C sqrt(k) rises.
A, B, C = 30.0, 0.02, 10.0
RMAX, FMAX = 0.025, 4000.0                       # closed form: rise <= RMAX for k >= 6000, force <= FMAX below 1.6e5
K1, K2 = 2.0e4, 4.5e4                            # the bump: infeasible in (K1, K2)


def bumpy_rise(k: float) -> float:
    return A / k + B + (0.01 if K1 < k < K2 else 0.0)


def force(k: float) -> float:
    return C * math.sqrt(k)


def _in_set(d, k: float) -> bool:  # type: ignore[no-untyped-def]
    return any(lo <= k <= hi for lo, hi in d.intervals)


@pytest.mark.parametrize("points", [3, 5, 6, 7, 10, 30])
def test_feasible_set_and_optimum_do_not_depend_on_the_grid(points: int) -> None:
    """Two feasible intervals, [6000, K1] and [K2, 1.6e5] N/m: found at any grid density, each end bracketed
    to the stated resolution around the closed-form boundary; so the optimum of either priority agrees
    between grids within that resolution."""
    truth = [(A / (RMAX - B), K1), (K2, (FMAX / C) ** 2)]
    for prio, k_true in (("speed", truth[1][1]), ("compliance", truth[0][0])):
        d = design_compliance((bumpy_rise, force), RMAX, FMAX, prio, stiffness_grid(1e3, 1e7, points))
        assert d.feasible and len(d.intervals) == 2
        for (lo, hi), (below, above), (t_lo, t_hi) in zip(d.intervals, d.outside, truth):
            assert below < t_lo <= lo and hi <= t_hi < above
            assert lo / below <= 1 + RESOLUTION and above / hi <= 1 + RESOLUTION
        assert d.optimum is not None
        assert abs(math.log(d.optimum.stiffness / k_true)) <= math.log(1 + RESOLUTION)
        assert d.optimum_bracket is not None and d.optimum_bracket[0] <= k_true <= d.optimum_bracket[1]


def test_a_feasible_point_anywhere_makes_the_result_feasible() -> None:
    """Normalised rise and force 1.01 (k*/k)^0.3 and 1.01 (k/k*)^0.3 miss the limits by 1 % at best, at k*,
    except in a pocket of +-1 % around k* (off the scanned points, far narrower than their spacing) where
    both are 2 % lower. The refinement around the smallest violation lands in the pocket; the result is
    then feasible with that pocket as its set: never "infeasible" beside a point that meets every limit."""
    k_star = 1.17e5

    def dip(k: float) -> float:
        return 0.98 if abs(math.log(k / k_star)) < math.log(1.01) else 1.0

    rise = lambda k: 0.025 * 1.01 * (k_star / k) ** 0.3 * dip(k)  # noqa: E731
    force_ = lambda k: 2000.0 * 1.01 * (k / k_star) ** 0.3 * dip(k)  # noqa: E731
    d = design_compliance((rise, force_), 0.025, 2000.0, "speed", stiffness_grid(1e3, 1e7, 6))
    assert all(abs(math.log(k / k_star)) > math.log(1.01) for k in d.grid)  # the scan alone misses the pocket
    assert d.feasible and len(d.intervals) == 1
    lo, hi = d.intervals[0]
    assert k_star / 1.01 <= lo <= hi <= k_star * 1.01
    assert d.outside[0][0] < k_star / 1.01 and d.outside[0][1] > k_star * 1.01
    for pt in [*d.refined, d.closest]:
        assert (pt.violation <= 0) == _in_set(d, pt.stiffness)


def test_the_figure_shades_exactly_the_set_it_is_given(tmp_path: Path) -> None:
    """Two intervals are two bands, as drawn (read back from the axes and from the PNG), nothing between."""
    import pandas as pd
    from PIL import Image

    from hydroact.studies.compliance import plot_compliance, shaded_spans

    df = pd.DataFrame({"stiffness": [1e4, 1e5, 1e6], "rigid": [False] * 3, "rise_time": [0.03, 0.029, 0.028],
                       "max_disturbance_force": [8e3, 9e3, 1e4]})
    spans = [(2.5e4, 3.5e4), (1.2e5, 2.5e5)]
    fig = plot_compliance(df, tmp_path / "f.png", feasible=spans)
    assert all(shaded_spans(ax) == spans for ax in fig.axes)
    desc = Image.open(tmp_path / "f.png").text["Description"]
    assert [tuple(map(float, m)) for m in re.findall(r"([\d.e+-]+) \.\. ([\d.e+-]+)", desc)] == spans


def test_a_cliff_at_the_optimum_is_flagged_with_its_numbers() -> None:
    """The force jumps from 2.08 to 3.06 kN (+47 %) just below the softest feasible stiffness (the
    robot_joint cliff of the issue): with the stiffness 10 % lower the force changes by +47 %, beyond
    the 10 % that marks a cliff. A smooth source is robust."""
    kc = 3.0e4

    def jump(k: float) -> float:
        return 2080.0 if k >= kc else 3060.0

    d = design_compliance((lambda k: 0.01, jump), 0.02, 2500.0, "compliance", stiffness_grid(1e4, 1e6, 9))
    assert d.optimum is not None and abs(math.log(d.optimum.stiffness / kc)) <= math.log(1 + RESOLUTION)
    rb = d.robustness
    assert rb is not None and not rb["robust"]
    soft = rb["points"][0]
    assert soft["stiffness"] == pytest.approx(0.9 * d.optimum.stiffness)
    assert soft["change"]["max_disturbance_force"] == pytest.approx(3060.0 / 2080.0 - 1)
    assert "cliff" in d.message() and "+47 %" in d.message()
    smooth = design_compliance((lambda k: A / k + B, force), RMAX, FMAX, "compliance", stiffness_grid(1e3, 1e7, 9))
    assert smooth.robustness is not None and smooth.robustness["robust"]


# ----------------------------------------------------------------------------- the presets


def _checked(act: h.Actuator, exps: dict, k: float) -> dict[str, float]:
    """Simulate stiffness k in both experiments and read the limits off the time series here."""
    a = act.with_values(**{"accumulators.stiffness": k})
    out = {"travel": 0.0, "p_max": 0.0, "p_min_step": math.inf, "x_max": 0.0}
    for name in ("step", "disturbance"):
        r = h.simulate(a, exps[name])
        for i in (1, 2):
            acc = getattr(a, f"accumulator_{i}")
            out["travel"] = max(out["travel"], float(np.max(r[f"xa{i}"])) / acc.travel_max)
        out["p_max"] = max(out["p_max"], float(np.max(r["p1"])), float(np.max(r["p2"])))
        out["x_max"] = max(out["x_max"], float(np.max(np.abs(r["x"]))) / (0.5 * a.piston.stroke))
        if name == "step":
            out["p_min_step"] = min(float(np.min(r["p1"])), float(np.min(r["p2"])))
            out["rise"] = h.metrics.rise_time(r)
        else:
            out["force"] = h.metrics.max_disturbance_force(r)
    return out


def _sound(act: h.Actuator, exps: dict, k: float, rmax: float, fmax: float) -> tuple[bool, dict[str, float]]:
    c = _checked(act, exps, k)
    supply = max(act.supply.supply_pressure_1, act.supply.supply_pressure_2)
    ok = (c["rise"] <= rmax and c["force"] <= fmax and c["travel"] <= 1.0 and c["x_max"] <= 1.0
          and c["p_max"] <= 1.1 * supply and c["p_min_step"] >= act.fluid.vapour_pressure + 1e5)
    return ok, c


@pytest.mark.parametrize("preset", ["default", "robot_joint"])
def test_the_issue_command_picks_a_design_off_the_stops_within_the_pressure_limit(preset: str) -> None:
    """`design --max-rise-time "30 ms" --max-force "9 kN" --priority compliance`: the chosen stiffness, simulated
    here, keeps both accumulators below 100 % of their travel and the chambers within the supply + 10 % in
    both experiments, and does not cavitate in the step; the infeasible stiffness just outside it fails one
    of those checks or a limit."""
    act, exps = h.load_config(preset)
    d = design_compliance(act, 0.030, 9000.0, "compliance", stiffness_grid(1e4, 1e8, 12),
                          step=exps["step"], disturbance=exps["disturbance"])
    if not d.feasible:
        pytest.fail(f"{preset}: no feasible design under these limits (a retuned preset needs new limits here)")
    ok, c = _sound(act, exps, d.optimum.stiffness, 0.030, 9000.0)
    assert ok, c
    below = d.optimum_bracket[0] if d.optimum_bracket is not None else None
    if below is not None and below != d.optimum.stiffness:
        assert not _sound(act, exps, below, 0.030, 9000.0)[0]


def test_the_default_optimum_agrees_between_grids_and_a_feasible_grid_point_is_never_ignored() -> None:
    """The issue: 6 points said infeasible beside a closest design meeting both limits, and the optimum jumped
    from 5.9e4 (7 points) to 1.887e5 (30). Every grid gives one optimum within twice the resolution (each
    brackets the same boundary), and every scanned point without a failed limit lies in the feasible set."""
    act, exps = h.load_config("default")
    sims = StiffnessSimulations(act, exps["step"], exps["disturbance"])
    optima = []
    for points in (6, 7, 10, 30):
        d = design_compliance(sims, 0.030, 9000.0, "speed", stiffness_grid(1e4, 1e8, points), perturbation=0.0)
        clean = [k for k, fl in zip(d.grid, d.failures) if not fl]
        assert d.feasible == bool(clean or d.refined and any(p.violation <= 0 for p in d.refined))
        assert all(_in_set(d, k) for k in clean)
        assert (d.closest.violation <= 0) == d.feasible
        optima.append(None if d.optimum is None else d.optimum.stiffness)
    if optima == [None] * len(optima):
        pytest.fail("no feasible design on the default preset under these limits (a retune needs new limits here)")
    assert None not in optima, optima  # feasible on one grid and not on another: grid dependence
    spread = max(optima) / min(optima) - 1
    assert spread <= 2 * RESOLUTION, optima


@pytest.mark.parametrize("key", ["piston.friction_velocity", "valves.laminar_pressure", "fluid.cavitation_width",
                                 "piston.end_stop_stiffness", "accumulators.end_stop_stiffness"])
def test_the_design_optimum_does_not_hang_on_a_regularisation_width(key: str) -> None:
    """Each smoothing width a factor sqrt(10) below and above its default (a decade around it) moves the
    optimum of either priority by at most 2 % (four times the bracket resolution)."""
    act, exps = h.load_config("default")
    grid = stiffness_grid(1e4, 1e8, 6)

    def optimum(a: h.Actuator, prio: str) -> float | None:
        d = design_compliance(a, 0.030, 9000.0, prio, grid, step=exps["step"], disturbance=exps["disturbance"],
                              perturbation=0.0)
        return None if d.optimum is None else d.optimum.stiffness

    sec, name = key.split(".")
    v0 = getattr(act.accumulator_1 if sec == "accumulators" else getattr(act, sec), name)
    for prio in ("speed", "compliance"):
        k0 = optimum(act, prio)
        if k0 is None:
            pytest.fail("no feasible design on the default preset under these limits (a retune needs new limits here)")
        for fac in (10 ** -0.5, 10 ** 0.5):
            k = optimum(act.with_values(**{key: v0 * fac}), prio)
            assert k is not None and abs(k / k0 - 1) <= 0.02, (prio, fac, k, k0)


# ----------------------------------------------------------------------------- the command line


def test_design_cli_options_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    """--max-pressure, --allow-stops and --cavitation-in reach the design; the JSON carries the set, the
    bracket of the optimum, its robustness and the limits used."""
    base = ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--points", "6", "--json"]
    assert main(base) == 0
    doc = json.loads(capsys.readouterr().out)
    act = h.Actuator()
    assert doc["max_pressure"] == pytest.approx(1.1 * act.supply.supply_pressure_1)
    assert doc["allow_stops"] is False and doc["cavitation_forbidden_in"] == ["step"]
    if doc["feasible"]:
        assert doc["intervals"] and doc["optimum_bracket"] is not None
        assert doc["optimum_robustness"]["perturbation"] == 0.1
        lo, hi = doc["optimum_bracket"]
        assert hi / lo <= 1 + doc["resolution"] + 1e-12
    else:
        assert doc["intervals"] == [] and doc["optimum"] is None
    assert main(base + ["--max-pressure", "none", "--allow-stops", "--cavitation-in", "none"]) == 0
    loose = json.loads(capsys.readouterr().out)
    assert loose["max_pressure"] is None and loose["allow_stops"] is True and loose["cavitation_forbidden_in"] == []
    # fewer constraints: at least the same set (each strict interval inside a loose one)
    for i in doc["intervals"]:
        assert any(j["low"] <= i["low"] * (1 + doc["resolution"]) and i["high"] <= j["high"] * (1 + doc["resolution"])
                   for j in loose["intervals"]), (i, loose["intervals"])
    with pytest.raises(SystemExit) as exc:
        main(base[:-1] + ["--max-pressure", "3 kg"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --max-pressure") and err.count("\n") == 1


@pytest.mark.parametrize("k, experiment", [(4.588e4, "step"), (4.588e4, "disturbance"), (2e5, "step"),
                                           (1e6, "disturbance")])
def test_simulate_warns_about_stops_pressure_and_cavitation(k: float, experiment: str,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """The JSON's warnings are there exactly when the time series, read here, shows a stop contact, a chamber
    above its supply or a chamber below the vapour pressure + 0.1 MPa; the table prints them too."""
    act, exps = h.load_config("default")
    a = act.with_values(**{"accumulators.stiffness": k})
    r = h.simulate(a, exps[experiment])
    expect = set()
    if any(np.max(r[f"xa{i}"]) > getattr(a, f"accumulator_{i}").travel_max for i in (1, 2)) or \
            np.max(np.abs(r["x"])) > 0.5 * a.piston.stroke:
        expect.add("stop")
    if np.max(r["p1"]) > a.supply.supply_pressure_1 or np.max(r["p2"]) > a.supply.supply_pressure_2:
        expect.add("pressure")
    if min(np.min(r["p1"]), np.min(r["p2"])) < a.fluid.vapour_pressure + 1e5:
        expect.add("cavitation")
    args = ["simulate", "--experiment", experiment, "--set", f"accumulators.stiffness={k} N/m"]
    assert main(args + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {w["kind"] for w in doc["warnings"]} == expect
    assert main(args) == 0
    table = capsys.readouterr().out
    assert table.count("warning: ") == len(doc["warnings"])


# ----------------------------------------------------------------------------- the report


def _num(s: str) -> float:
    return float(s)


def test_report_design_example_text_table_and_figure_show_one_set(tmp_path: Path) -> None:
    """The design section's list, its table, its set CSV and the figure's shaded bands (read back from the
    PNG) name the same intervals; and simulating the ends here meets both limits and every constraint
    while the infeasible neighbours outside them do not."""
    import pandas as pd
    from PIL import Image

    from hydroact.report import run_paper

    out = tmp_path / "rep"
    run_paper(out, "default", quick=True)
    html = (out / "report.html").read_text(encoding="utf-8")
    section = html[html.index("Behaviour-based design example"):]
    section = section[:section.index("</ul>")]
    table = pd.read_csv(out / "design_example.csv")
    sets = pd.read_csv(out / "design_example_set.csv")
    first = table.requirement.iloc[0]
    # the figure: the shaded intervals as drawn, stored in the PNG's text
    desc = Image.open(out / "design_example.png").text["Description"]
    drawn = [tuple(map(_num, m)) for m in re.findall(r"([\d.e+-]+) \.\. ([\d.e+-]+)", desc)]
    act, exps = h.load_config("default")
    for req, rows in sets.groupby("requirement", sort=False):
        csv_set = [(float(r["low [N/m]"]), float(r["high [N/m]"])) for _, r in rows.iterrows()]
        shown = "; ".join(f"{a:.4g} .. {b:.4g}" for a, b in csv_set)
        assert set(table[table.requirement == req]["feasible set [N/m]"]) == {shown}
        item = section[section.index(req):]
        item = item[:item.index("</li>")]
        assert re.findall(r"([\d.e+-]+) \.\. ([\d.e+-]+) N/m", item) == [(f"{a:.4g}", f"{b:.4g}") for a, b in csv_set]
        if req == first:
            assert drawn == csv_set
        rmax = float(table[table.requirement == req]["max rise [ms]"].iloc[0]) / 1e3
        fmax = float(table[table.requirement == req]["max force [kN]"].iloc[0]) * 1e3
        for _, r in rows.iterrows():
            for k in (r["low [N/m]"], r["high [N/m]"]):
                assert _sound(act, exps, float(k), rmax, fmax)[0], (req, k)
            for k in (r["infeasible below [N/m]"], r["infeasible above [N/m]"]):
                if np.isfinite(k):
                    assert not _sound(act, exps, float(k), rmax, fmax)[0], (req, k)
    for req in table.requirement.unique():
        if req not in set(sets.requirement):
            assert set(table[table.requirement == req]["feasible set [N/m]"]) == {"none"}


def test_stability_limits_leave_out_dry_friction_unless_asked() -> None:
    """The design's stability verdict is the conservative one: an actuator stable only through its smoothed
    Coulomb friction (the earlier default, 40 N s/m accumulator dampers: its piston mode at 85 Hz has zeta -0.009
    without friction) is unsettled for the design by default, and settled when the smoothed friction is asked for.
    The simulations are the same; only the verdict at rest changes."""
    act = h.Actuator().with_values(**{"accumulators.damping": 40.0})
    out = {}
    for friction in ("exclude", "regularised"):
        _, _, extra = evaluate_stiffnesses(act, [2e5], friction=friction)
        out[friction] = (bool(extra["stability"].stable[0]), bool(extra["settled"][0]), extra["reasons"][0])
    assert out["exclude"][:2] == (False, False) and "without dry friction" in out["exclude"][2], out
    assert out["regularised"][:2] == (True, True), out
    sims = StiffnessSimulations(act, friction="regularised")
    with pytest.raises(ValueError, match="friction"):
        design_compliance(sims, 0.03, 9000.0, friction="exclude")
    with pytest.raises(ValueError, match="friction"):
        StiffnessSimulations(act, friction="smoothed")


def test_design_cli_names_how_stability_was_judged(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--points", "5", "--json"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["stability_friction"] == "exclude"
    assert main(argv + ["--stability-friction", "regularised"]) == 0
    assert json.loads(capsys.readouterr().out)["stability_friction"] == "regularised"
