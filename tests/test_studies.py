"""Studies: compliance curves, control comparison, behaviour-based design, Pareto fronts, the paper report.

The design selection is checked against answers known independently of it: analytic
boundaries of synthetic monotone metrics, and a brute-force fine grid of real
simulations. The Pareto front is checked against the definition of dominance.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hydroact import Actuator
from hydroact.cli import main
from hydroact.metrics import max_disturbance_force, step_info
from hydroact.studies import (
    compliance_study,
    control_comparison,
    design_compliance,
    evaluate_stiffnesses,
    pareto_front,
    pareto_study,
    stiffness_grid,
)

# ----------------------------------------------------------------------------- synthetic design

# rise(k) = A / k + B falls with stiffness, force(k) = C sqrt(k) rises: closed-form boundaries
A, B, C = 30.0, 0.02, 10.0


def rise_fn(k: float) -> float:
    return A / k + B


def force_fn(k: float) -> float:
    return C * math.sqrt(k)


def test_synthetic_boundaries_match_the_closed_form() -> None:
    rmax, fmax = 0.025, 4000.0
    lo, hi = A / (rmax - B), (fmax / C) ** 2          # 6000 .. 160000 N/m
    grid = stiffness_grid(1e3, 1e7, 20)
    for prio in ("speed", "compliance"):
        d = design_compliance((rise_fn, force_fn), rmax, fmax, prio, grid)
        assert d.feasible
        assert len(d.intervals) == 1 and d.open_ends == [(False, False)]
        k_lo, k_hi = d.intervals[0]
        below, above = d.outside[0]
        # each closed-form boundary lies between the verified feasible end and its infeasible neighbour,
        # which differ by at most the stated resolution
        assert below < lo <= k_lo and k_hi <= hi < above
        assert k_lo / below <= 1 + d.resolution and above / k_hi <= 1 + d.resolution
        assert d.binding == [(["rise_time"], ["force"])]
        o = d.optimum
        assert o is not None and o.violation <= 0          # the chosen point is verified feasible
        if prio == "speed":                                # the stiffest feasible
            assert o.stiffness <= hi and o.stiffness == pytest.approx(hi, rel=1e-2)
        else:                                              # the softest feasible
            assert o.stiffness >= lo and o.stiffness == pytest.approx(lo, rel=1e-2)


def test_synthetic_forms_agree_callable_pair_and_curves() -> None:
    rmax, fmax = 0.025, 4000.0
    grid = stiffness_grid(1e3, 1e7, 20)
    a = design_compliance((rise_fn, force_fn), rmax, fmax, "speed", grid)
    b = design_compliance(lambda k: (rise_fn(k), force_fn(k)), rmax, fmax, "speed", grid)
    fine = np.logspace(3, 7, 4001)
    c = design_compliance((fine, [rise_fn(k) for k in fine], [force_fn(k) for k in fine]), rmax, fmax, "speed", grid)
    assert a.intervals == b.intervals
    np.testing.assert_allclose(np.array(c.intervals), np.array(a.intervals), rtol=2 * a.resolution)


def test_synthetic_range_open_at_the_grid_edge() -> None:
    d = design_compliance((rise_fn, force_fn), 0.05, 4000.0, "compliance", stiffness_grid(1e4, 1e7, 20))
    # rise(1e4) = 23 ms < 50 ms: the speed limit is met on the whole soft end of the grid
    assert d.feasible and d.open_ends[0] == (True, False)
    assert d.optimum is not None and d.optimum.stiffness == pytest.approx(1e4)


def test_synthetic_infeasible_reports_the_closest_design() -> None:
    rmax, fmax = 0.021, 1000.0               # needs k >= 30000 and k <= 10000: impossible
    d = design_compliance((rise_fn, force_fn), rmax, fmax, "speed", stiffness_grid(1e3, 1e7, 25))
    assert not d.feasible and d.optimum is None and d.intervals == []
    # the smallest max(rise/rmax - 1, force/fmax - 1) is where both normalised curves are equal
    k_star = math.exp(brentq(lambda lk: rise_fn(math.exp(lk)) / rmax - force_fn(math.exp(lk)) / fmax,
                             math.log(1e3), math.log(1e7)))
    v_star = force_fn(k_star) / fmax - 1
    assert d.closest.stiffness == pytest.approx(k_star, rel=1e-2)
    assert d.closest.violation == pytest.approx(v_star, rel=1e-2)
    assert d.message().startswith("no design meets every constraint; closest:")
    assert d.to_dict()["feasible"] is False


def test_design_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError):
        design_compliance((rise_fn, force_fn), -1.0, 100.0)
    with pytest.raises(ValueError):
        design_compliance((rise_fn, force_fn), 0.03, 100.0, priority="fast")
    with pytest.raises(TypeError):
        design_compliance("not a source", 0.03, 100.0)


# ----------------------------------------------------------------------------- real design vs brute force

def test_refined_boundaries_match_a_fine_grid_of_simulations() -> None:
    # unlimited accumulator travel (the paper's model): one feasible interval to find
    act = Actuator().with_values(**{"accumulators.travel_min": None, "accumulators.travel_max": None})
    rmax, fmax = 0.030, 9000.0
    fine = stiffness_grid(1e4, 1e7, 241)                       # 0.0125 decade spacing
    r, f, extra = evaluate_stiffnesses(act, fine)
    # a design must also settle and be stable at rest (friction-free linear model), as design_compliance asks
    ok = (r <= rmax) & (f <= fmax) & extra["settled"]
    assert ok.any() and not ok[0] and not ok[-1]
    idx = np.nonzero(ok)[0]
    assert np.all(np.diff(idx) == 1)                           # one feasible interval
    step = math.log10(fine[1] / fine[0])
    # true boundaries lie between the last infeasible and first feasible fine points
    fine_lo = math.sqrt(fine[idx[0] - 1] * fine[idx[0]])
    fine_hi = math.sqrt(fine[idx[-1]] * fine[idx[-1] + 1])
    # the two limits of the brute force only (no pressure limit, cavitation allowed)
    d = design_compliance(act, rmax, fmax, "speed", stiffness_grid(1e4, 1e7, 12), max_pressure=math.inf,
                          cavitation_in=(), perturbation=0.0)
    assert d.feasible and len(d.intervals) == 1
    lo, hi = d.intervals[0]
    assert abs(math.log10(lo / fine_lo)) <= step
    assert abs(math.log10(hi / fine_hi)) <= step
    assert d.optimum is not None and d.optimum.max_disturbance_force <= fmax and d.optimum.rise_time <= rmax


def test_shared_simulations_give_each_design_its_own_answer_and_simulate_shared_points_once() -> None:
    from dataclasses import asdict

    from hydroact.studies.design import StiffnessSimulations

    act = Actuator()
    grid = stiffness_grid(1e4, 1e8, 6)
    cases = [(0.030, 9000.0, "speed"), (0.030, 9000.0, "compliance"), (0.0275, 9000.0, "speed")]
    sims = StiffnessSimulations(act)
    simulated, used = [], []
    for rmax, fmax, prio in cases:
        alone = design_compliance(act, rmax, fmax, prio, grid)      # simulates everything itself
        shared = design_compliance(sims, rmax, fmax, prio, grid)
        a, b = asdict(alone), asdict(shared)
        for key in a:
            np.testing.assert_equal(b[key], a[key], err_msg=key)
        simulated.append(sims.simulated)
        used.append(alone.evaluations)
    # the same limits refine the same brackets: the second design simulates at most the robustness check of
    # its own optimum (the other end of the same interval: none when the first design's runs cover it); the
    # third only its own refinements (the scanned grid and the rigid limit are shared)
    scanned = alone.grid.size
    assert simulated[0] == used[0]
    assert simulated[0] <= simulated[1] <= simulated[0] + 2
    assert simulated[1] < simulated[2] <= sum(used) - 2 * (scanned + 1)
    with pytest.raises(ValueError, match="StiffnessSimulations"):
        design_compliance(sims, 0.03, 9000.0, "speed", grid, rtol=1e-5)


# ----------------------------------------------------------------------------- Pareto

def _dominated_brute(p: np.ndarray) -> np.ndarray:
    n = len(p)
    dom = np.zeros(n, dtype=bool)
    for i in range(n):
        for j in range(n):
            if i != j and all(p[j] <= p[i]) and any(p[j] < p[i]):
                dom[i] = True
                break
    return ~dom


def test_pareto_front_matches_brute_force_dominance() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.integers(0, 8, size=(40, 2)).astype(float)     # many ties and duplicates
        np.testing.assert_array_equal(pareto_front(p), _dominated_brute(p))
    p3 = rng.random((60, 3))
    np.testing.assert_array_equal(pareto_front(p3), _dominated_brute(p3))
    assert not pareto_front(np.array([[np.nan, 1.0], [2.0, 2.0]]))[0]


def test_pareto_study_front_is_non_dominated() -> None:
    df = pareto_study(Actuator(), {"stiffness": stiffness_grid(1e4, 1e7, 5), "accumulators.area": [1e-4, 2e-4]})
    assert len(df) == 10 and (df.error == "").all()
    # the front is taken over the designs that settle and are stable at rest (friction-free linear model)
    ok = df.settled.to_numpy()
    pts = df[["rise_time", "max_disturbance_force"]].to_numpy()
    expected = np.zeros(len(df), dtype=bool)
    expected[ok] = _dominated_brute(pts[ok])
    np.testing.assert_array_equal(df.pareto.to_numpy(), expected)


# ----------------------------------------------------------------------------- Figs. 4-5 trend

def test_compliance_trade_off_direction_on_the_default_preset() -> None:
    ks = stiffness_grid(3e4, 1e8, 16)
    ideal = Actuator().with_values(**{"accumulators.travel_min": None, "accumulators.travel_max": None})
    df = compliance_study(ideal, ks)
    assert (df.error == "").all()
    g = df[~df.rigid]
    rise, force = g.rise_time.to_numpy(), g.max_disturbance_force.to_numpy()
    assert np.all(np.diff(rise) < 0), rise                  # stiffer -> faster
    assert np.all(np.diff(force) > 0), force                # stiffer -> larger disturbance force
    rigid = df[df.rigid].iloc[0]                            # no accumulator: the stiff limit
    assert rigid.rise_time <= rise[-1] and rigid.max_disturbance_force >= force[-1]


# ----------------------------------------------------------------------------- control comparison

@pytest.fixture(scope="module")
def comparison():  # type: ignore[no-untyped-def]
    return control_comparison(Actuator())


def test_control_table_columns(comparison) -> None:  # type: ignore[no-untyped-def]
    t, imp = comparison.table, comparison.improvements
    for col in ("condition", "controller", "rise_time", "max_disturbance_force", "energy_supply", "error"):
        assert col in t.columns
    for col in ("condition", "law", "rise_time_improvement_pct", "force_improvement_pct", "energy_improvement_pct",
                "rise_time_fixed", "rise_time_independent", "force_fixed", "force_independent"):
        assert col in imp.columns
    assert set(imp.law) == {"pressure_compensated", "flow_matched", "proportional"}
    assert len(imp) == 3 * len(comparison.conditions)
    assert (t.error == "").all()


def test_improvement_signs_follow_the_responses(comparison) -> None:  # type: ignore[no-untyped-def]
    res = comparison.results
    for _, row in comparison.improvements.iterrows():
        fs, fd = res[(row.condition, "fixed_area")]
        is_, id_ = res[(row.condition, row.law)]
        rf, ri = step_info(fs).rise_time, step_info(is_).rise_time
        if math.isfinite(rf) and math.isfinite(ri):
            assert np.sign(row.rise_time_improvement_pct) == np.sign(rf - ri)
        ff, fi = max_disturbance_force(fd), max_disturbance_force(id_)
        assert np.sign(row.force_improvement_pct) == np.sign(ff - fi)
        assert row.rise_time_improvement_pct == pytest.approx(100 * (rf - ri) / rf, nan_ok=True)


def test_pressure_compensation_gains_more_the_larger_the_opposing_load(comparison) -> None:  # type: ignore[no-untyped-def]
    imp = comparison.improvements
    pc = imp[imp.law == "pressure_compensated"]
    order = ["F = 0", "F = -0.15 F_stall", "F = -0.30 F_stall"]
    gains = [float(pc[pc.condition == c].rise_time_improvement_pct.iloc[0]) for c in order]
    assert gains[0] > 0 and np.all(np.diff(gains) > 0), gains


# ----------------------------------------------------------------------------- command line

def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "hydroact", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, check=False)


def test_paper_quick_writes_a_self_contained_report(tmp_path: Path) -> None:
    proc = _run(["paper", "--out", "tmp", "--quick"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = tmp_path / "tmp" / "report.html"
    assert f"report: {Path('tmp') / 'report.html'}" in proc.stdout
    text = report.read_text(encoding="utf-8")
    assert text.count('<img src="data:image/png;base64,') >= 6
    assert text.count("<table") >= 6
    assert re.search(r"hydroact version</td><td>\d", text)
    for name in ("compliance.csv", "control_improvements.csv", "control_responses_table.csv", "design_example.csv",
                 "pareto.csv", "fig4_5_compliance.png", "fig6_9_control_responses.png", "hardware_accumulators.csv",
                 "hardware_amplitude.csv", "hardware_supply.csv", "fig_hardware_accumulators.png",
                 "fig_hardware_amplitude.png", "fig_hardware_supply.png"):
        assert (tmp_path / "tmp" / name).is_file(), name
    assert "Real hardware: gas vs spring accumulators of equal stiffness" in text
    claims = json.loads((tmp_path / "tmp" / "claims.json").read_text(encoding="utf-8"))
    shown = {c["key"] for c in claims if c["rendered"]}
    assert {"hardware.rise_compare", "hardware.force_compare", "hardware.supply_worst"} <= shown
    assert 'src="fig' not in text                      # no links to outside files


def test_design_infeasible_says_so_and_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["design", "--max-rise-time", "25 ms", "--max-force", "5 kN", "--points", "8"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "no design meets every constraint; closest:" in out
    assert main(args + ["--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["feasible"] is False and doc["closest"]["stiffness"] > 0 and doc["optimum"] is None


def test_design_feasible_json_and_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "--max-rise-time", "0.03 s", "--max-force", "9000 N", "--priority", "compliance",
                 "--points", "12", "--out", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    lo, hi = doc["intervals"][0]["low"], doc["intervals"][-1]["high"]
    assert doc["feasible_span"] == [lo, hi]
    assert doc["feasible"] is True and lo < hi
    assert doc["optimum"]["stiffness"] == pytest.approx(lo, rel=0.02)
    for name in ("design.json", "design_curves.csv", "design.png"):
        assert (tmp_path / name).is_file()


@pytest.mark.parametrize("args", [
    ["design", "--max-rise-time", "30 kg", "--max-force", "9 kN"],
    ["design", "--max-rise-time=-30 ms", "--max-force", "9 kN"],
    ["design", "--max-force", "9 kN"],
    ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--points", "1"],
    ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--k-min", "1e8 N/m", "--k-max", "1e4 N/m"],
    ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--preset", "nope"],
    ["design", "--max-rise-time", "30 ms", "--max-force", "nan kN"],
    ["design", "--max-rise-time", "30 ms", "--max-force", "9 kN", "--set", "piston.mas=3"],
    ["design", "missing.toml", "--max-rise-time", "30 ms", "--max-force", "9 kN"],
    ["paper", "--preset", "nope"],
    ["paper", "--bogus"],
])
def test_bad_input_exits_2_with_one_line(args: list[str], tmp_path: Path) -> None:
    proc = _run(args, tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr


# ----------------------------------------------------------------------------- hardware study

def test_equal_stiffness_pair_has_the_stiffness_asked_for_and_the_same_linearisation() -> None:
    from hydroact.studies.hardware import REFERENCE_AREA, equal_stiffness_pair

    act, k, p, n, ratio = Actuator(), 3e13, (8.1e6, 7.9e6), 1.4, 0.7
    spring, gas = equal_stiffness_pair(act, k, p, ratio, n, inlet_resistance=2e10, inlet_inertance=1e6)
    pa = act.fluid.ambient_pressure
    for i, pi in ((1, p[0]), (2, p[1])):
        g, s = getattr(gas, f"accumulator_{i}"), getattr(spring, f"accumulator_{i}")
        vg = g.gas_volume * (g.precharge_pressure / pi) ** (1 / n)  # isentropic charge curve, written out
        assert g.precharge_pressure == pytest.approx(ratio * pi)
        assert n * pi / vg == pytest.approx(k, rel=1e-12)
        a2 = REFERENCE_AREA ** 2
        assert (s.stiffness, s.mass, s.damping) == (pytest.approx(a2 * k), pytest.approx(a2 * 1e6),
                                                    pytest.approx(a2 * 2e10))
        # the same fluid volume at rest: the spring's static displacement times its area
        x_rest = ((pi - pa) * s.area - s.preload) / s.stiffness
        assert s.area * x_rest == pytest.approx(g.gas_volume - vg, rel=1e-9)


def test_spring_and_gas_twins_agree_for_small_disturbances_and_part_for_large_ones() -> None:
    from hydroact.experiments import Disturbance
    from hydroact.studies.hardware import amplitude_sweep

    df = amplitude_sweep(Actuator(), 2e13, [3e-4, 3e-3, 0.3], disturbance=Disturbance())
    assert (df.error.fillna("") == "").all()
    ratio = df.gas_max_disturbance_force / df.spring_max_disturbance_force
    assert abs(ratio[0] - 1) < 1e-3                       # identical linearisation: equal small-signal response
    assert abs(ratio[0] - 1) < abs(ratio[1] - 1)          # and the difference grows with the amplitude
    assert ratio[2] > 1.05 and df.gas_min_fluid_share[2] <= 0  # large: the gas stiffens, a poppet seats
    p_rest = 8.15e6  # the default actuator's rest pressure (symmetric valve, 16 / 0.3 MPa)
    assert df.gas_stiffening[2] == pytest.approx((df.gas_peak_pressure[2] / p_rest) ** (1 + 1 / 1.4), rel=1e-3)


def test_supply_sizing_approaches_the_ideal_supply_with_flow_and_accumulator() -> None:
    from hydroact.studies.hardware import supply_sizing

    lpm = 1e-3 / 60
    df = supply_sizing(Actuator(), [3 * lpm, 48 * lpm], [0.0, 1e-3])
    assert (df.error.fillna("") == "").all() and df.settled.all()
    small = df[(df.pump_flow == 3 * lpm) & (df.supply_gas_volume == 0)].iloc[0]
    big = df[(df.pump_flow == 48 * lpm) & (df.supply_gas_volume == 1e-3)].iloc[0]
    assert small.rise_ratio > 1.5 and small.supply_sag > 5e6          # a pump far below the valve's demand
    assert big.rise_ratio == pytest.approx(1.0, abs=0.03) and big.supply_sag < 0.5e6
    # the rest supply pressure is the relief's regulated one: between its cracking and full-flow pressures
    assert ((df.rest_supply_pressure > 15.5e6) & (df.rest_supply_pressure < 16.5e6)).all()
    assert np.allclose(df.supply_sag, df.rest_supply_pressure - df.min_supply_pressure)


def test_hardware_section_says_why_it_was_not_run_without_a_rest_state(tmp_path: Path) -> None:
    from hydroact.config import read_config
    from hydroact.report import hardware
    from hydroact.report.context import PaperContext

    cfg = read_config("default", ["piston.external_force=-50 kN"])  # six times the stall force: nothing holds it
    ctx = PaperContext(config=cfg, out=tmp_path, quick=True, say=lambda s: None)
    html = hardware.build(ctx)
    assert "The hardware study was not run on this actuator" in html and "refused" in ctx.numbers["hardware"]
    assert not ctx.claims.records and not list(tmp_path.iterdir())
