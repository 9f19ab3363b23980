"""The hardware components everywhere a user reaches for them: simulate's outputs, metrics, sweeps, fits,
given starts, design, the command line's refusals.

Expected values are computed here from the spec's definitions (energies as integrals of the run's own
pressures and flows, a gas accumulator's fluid volume limits from its fields, the gas law at a given
pressure), not taken from the code under test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
import pytest

import hydroact
from hydroact.config import read_config
from hydroact.metrics import summary
from hydroact.model.blocks import layout_of
from hydroact.simulate import STUDY_RTOL

#: Short experiments keep the runs fast.
SHORT = ("experiment.step.duration=50 ms", "experiment.disturbance.duration=80 ms")
#: Every hardware part at once: a gas accumulator and a relief valve on the chambers, a line on side 1, a
#: pump-fed supply with its relief and gas accumulator, a tank line. The relief on chamber 1 cracks below the
#: pressure the step drives chamber 1 to, so its losses are not zero.
HW = ("accumulator_1.type=gas", "line_1.length=1 m", "pump.flow=30 L/min", "supply_relief.cracking_pressure=17 MPa",
      "supply_relief.rated_flow=40 L/min", "supply_accumulator.gas_volume=0.16 L", "tank.pressure=0.2 MPa",
      "relief_1.cracking_pressure=10 MPa")
STUDY_SOLVER = hydroact.Rodas4(rtol=STUDY_RTOL)
#: The command line in-process (the ``cli`` fixture of conftest.py): ``(exit status, stdout, stderr)``.
Cli = Callable[[list[str]], tuple[int, str, str]]


def _cfg(*overrides: str) -> hydroact.Config:
    return read_config("default", list(SHORT) + list(overrides))


def _trapezoid(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@pytest.fixture(scope="module")
def hw_step() -> hydroact.Result:
    cfg = _cfg(*HW)
    return hydroact.simulate(cfg.actuator, cfg.experiments["step"])


# --------------------------------------------------------------------------- energy account

def test_energy_metrics_are_the_integrals_of_pump_work_and_relief_losses(hw_step: hydroact.Result) -> None:
    """energy_pump = int (p_pump - pa) flow dt, energy_relief_* = int (p - p_t) q_relief dt (spec sections 2, 3),
    integrated here from the run's own pressures and flows; the throttled total includes the relief losses."""
    m = hw_step.metrics()
    act = hw_step.actuator
    g = hw_step.metric_signals
    t, pa = g.t, act.fluid.ambient_pressure
    work = _trapezoid(t, (g["p_pump"] - pa) * act.pump.flow)
    assert m["energy_pump"] == pytest.approx(work, rel=1e-4)
    for key, node, flow in (("energy_relief_1", "p1", "flow_relief_1"),
                            ("energy_relief_supply", "p_pump", "flow_relief_supply")):
        loss = _trapezoid(t, (g[node] - g["p_return"]) * g[flow])  # both drain into the tank line's node
        assert loss > 1.0, key  # the reliefs do open in this run
        assert m[key] == pytest.approx(loss, rel=1e-3), key
    valves = sum(m[f"energy_throttle_{v}"] for v in ("s1", "r1", "s2", "r2"))
    assert m["energy_throttle_total"] == pytest.approx(valves + m["energy_relief_1"] + m["energy_relief_supply"],
                                                       rel=1e-12)
    assert "energy_relief_2" not in m  # no relief valve on chamber 2
    # the pump's work covers what the valves drew, the relief's loss and more (line loss, leakage, compression)
    assert m["energy_pump"] > m["energy_supply"] + m["energy_relief_supply"]


def test_a_configuration_without_the_parts_has_no_hardware_energies() -> None:
    m = summary(hydroact.simulate(hydroact.Actuator(), hydroact.Step(duration=0.02)))
    assert not {"energy_pump", "energy_relief_1", "energy_relief_2", "energy_relief_supply"} & set(m)


# --------------------------------------------------------------------------- compiled metrics, padded batches

def test_batches_of_different_layouts_equal_single_runs_and_their_metrics(hw_step: hydroact.Result) -> None:
    """Lines of 1..8 segments, every part, and no part in one batch (state vectors of different lengths,
    padded): each run equals its single run, and the compiled metrics equal the Python ones bit for bit."""
    cfg = _cfg(*HW)
    base = cfg.actuator
    acts = [base.with_values(**{"line_1.segments": n}) for n in (1, 3, 8)] + [hydroact.Actuator(), base]
    exp = cfg.experiments["step"]
    both = hydroact.simulate_batch(acts, exp, output="both")
    assert len({r.states.shape[1] for r in both.results}) == 5  # five state-vector lengths
    for i, act in enumerate(acts):
        single = hydroact.simulate(act, exp)
        assert both.results[i].names == single.names
        np.testing.assert_allclose(both.results[i].states, single.states, rtol=1e-12, atol=0.0)
        ref = summary(single)
        for k in both.metrics:
            got = both.metrics[k][i]
            if k in ref:
                assert got == ref[k] or (math.isnan(got) and math.isnan(ref[k])), (i, k, got, ref[k])
            else:  # a hardware energy of a part this run lacks
                assert k.startswith("energy_") and math.isnan(got), (i, k)
    assert both.metrics["energy_pump"][4] == pytest.approx(hw_step.metrics()["energy_pump"], rel=1e-12)


def test_gas_accumulator_travel_is_its_fluid_volume_in_both_metric_paths() -> None:
    """Travel of a gas accumulator: its fluid volume from the seat (0) against max_fluid_volume; time 'on the
    stop' is the time above that volume. A small accumulator (12.7 cm^3 at rest) exceeds 13.5 cm^3 in the step;
    accumulator 2 (default gas accumulator) is measured against 0.75 of its gas volume."""
    cfg = _cfg("accumulator_1.type=gas", "accumulator_1.gas_volume=0.02 L", "accumulator_1.precharge_pressure=2 MPa",
               "accumulator_1.max_fluid_volume=13.5 cm^3", "accumulator_2.type=gas")
    act, exp = cfg.actuator, cfg.experiments["step"]
    res = hydroact.simulate(act, exp)
    m = res.metrics()
    vmax = 13.5e-6
    xa2 = res.metric_signals["xa2"]
    assert m["accumulator_travel_fraction_2"] == pytest.approx(float(xa2.max()) / (0.75 * 75e-6), rel=1e-12)
    xa = res.metric_signals["xa1"]
    t = res.metric_signals.t
    assert m["accumulator_travel_1"] == pytest.approx(float(xa.max()), rel=1e-12)
    assert m["accumulator_travel_fraction_1"] == pytest.approx(float(xa.max()) / vmax, rel=1e-12)
    above = 0.0  # time above vmax, the crossings interpolated linearly
    for a, b, dt in zip(xa[:-1] - vmax, xa[1:] - vmax, np.diff(t), strict=True):
        above += dt if a > 0 and b > 0 else dt * a / (a - b) if a > 0 else dt * b / (b - a) if b > 0 else 0.0
    assert above > 1e-3  # it does reach its largest fluid volume
    assert m["accumulator_stop_time_1"] == pytest.approx(above, rel=1e-9)
    from hydroact.limits import run_warnings

    [stop] = [w for w in run_warnings(m, act) if w["kind"] == "stop"]
    assert stop["message"].startswith("accumulator 1 is at its largest fluid volume for")
    compiled = hydroact.simulate_batch([act], exp, output="metrics").metrics
    for k in ("accumulator_travel_1", "accumulator_travel_fraction_1", "accumulator_stop_time_1",
              "accumulator_travel_fraction_2", "accumulator_stop_time_2"):
        assert compiled[k][0] == m[k], k


# --------------------------------------------------------------------------- simulate's files and summary

def test_simulate_writes_the_hardware_states_and_outputs_with_their_units(tmp_path: Path,
                                                                         cli: Cli) -> None:
    out = tmp_path / "run"
    sets = [a for s in (*SHORT, *HW) for a in ("--set", s)]
    code, text, err = cli(["simulate", *sets, "--out", str(out)])
    assert code == 0, err
    df = pd.read_csv(out / "timeseries.csv")
    names = layout_of(_cfg(*HW).actuator)
    for col in ("line_1_p0", "line_1_q3", "p_pump", "p_supply", "relief_supply", "volume_supply_accumulator",
                "flow_supply_accumulator", "relief_1", "p_return", "energy_relief_1", "energy_relief_supply",
                "energy_pump", "gas_pressure_1", "gas_pressure_supply", "flow_relief_1", "flow_relief_supply",
                "flow_pump", "flow_line_1", "pressure_port_1"):
        assert col in df.columns, col
    assert list(df.columns[1:]) == list(names.state_names + names.output_names)
    side = (out / "timeseries.csv.toml").read_text()
    for col, unit in (("xa1", "m^3"), ("va1", "m^3/s"), ("xa2", "m"), ("p_supply", "Pa"), ("line_1_q0", "m^3/s"),
                      ("energy_pump", "J"), ("flow_pump", "m^3/s"), ("gas_pressure_1", "Pa"),
                      ("relief_supply", "dimensionless")):
        assert f'{col} = "ignore"  # {unit}\n' in side, col
    report = json.loads((out / "metrics.json").read_text())
    assert report["units"]["accumulator_travel_1"] == "m^3" and report["units"]["accumulator_travel_2"] == "m"
    assert report["units"]["energy_pump"] == "J"
    sag = df["p_supply"].iloc[0] - df["p_supply"].min()
    assert sag > 0.1e6  # the pump-fed supply sags under the step's demand
    assert report["hardware"]["supply_sag"] == pytest.approx(sag, rel=1e-9)
    assert report["hardware"]["relief_1_peak_flow"] == pytest.approx(df["flow_relief_1"].max(), rel=1e-9)
    # the summary says what the parts did, in readable units
    assert f"(sag {sag * 1e-6:.3g} MPa)" in text
    assert "relief valve 1: open for" in text and "supply relief: open for" in text
    vol = next(line for line in text.splitlines() if line.startswith("accumulator 1 fluid volume taken in"))
    assert vol.split()[-1] == "cm^3"
    assert float(vol.split()[-2]) == pytest.approx(report["metrics"]["accumulator_travel_1"] * 1e6, rel=1e-3)
    assert next(line for line in text.splitlines() if line.startswith("accumulator 2 travel used")).endswith("mm")
    assert (out / "figure.png").stat().st_size > 10_000


def test_plot_shows_the_hardware_node_pressures(hw_step: hydroact.Result) -> None:
    import matplotlib.pyplot as plt

    fig = hw_step.plot()
    labels = [line.get_label() for line in fig.axes[1].get_lines()]
    plt.close(fig)
    assert {"supply node (pump-fed)", "pump node", "return node (tank line)",
            "valve port 1 (line 1's valve end)"} <= set(labels)
    assert any(lab.startswith("nominal supply") for lab in labels)


def test_notes_about_a_turbulent_line_and_an_undersized_supply_relief() -> None:
    from hydroact.hardware_summary import hardware_notes

    act = _cfg("line_1.inner_diameter=3 mm", "pump.flow=20 L/min", "supply_relief.cracking_pressure=16 MPa").actuator
    notes = {n["kind"]: n for n in hardware_notes(act)}
    # Re = 4 q / (pi d nu) at the valve's full-open flow: Cd A sqrt(2 dp / rho), dp supply minus return
    q = 0.67 * act.spool.max_areas()[0] * math.sqrt(2 * (16e6 - 0.3e6) / act.fluid.density)
    assert notes["reynolds"]["reynolds"] == pytest.approx(4 * q / (math.pi * 3e-3 * 32e-6), rel=1e-9)
    # relief fully open: rated sqrt((p - pt) / (pf - pt)) = flow - leakage (p - pa), pf = pc + 0.1 (pc - pa)
    p = notes["relief_capacity"]["pressure"]
    pf, pt = 16e6 + 0.1 * (16e6 - 101325.0), 0.3e6
    assert 2e-4 * math.sqrt((p - pt) / (pf - pt)) == pytest.approx(20 / 6e4 - 6.25e-13 * (p - 101325.0), rel=1e-9)
    assert hardware_notes(_cfg("line_1.inner_diameter=20 mm", "pump.flow=10 L/min").actuator) == []


# --------------------------------------------------------------------------- config show, given start

def test_config_show_writes_every_hardware_table_with_units_and_reloads(tmp_path: Path,
                                                                       cli: Cli) -> None:
    sets = [a for s in (*HW, "relief_1.hysteresis=0.5 MPa", "accumulator_2.type=gas",
                        "accumulator_2.thermal_time_constant=1 s", "line_2.wall_bulk_modulus=0.5 GPa")
            for a in ("--set", s)]
    code, text, err = cli(["config", "show", *sets])
    assert code == 0, err
    for table, line in (("[pump]", 'flow = "30 L/min"'), ("[supply_relief]", 'cracking_pressure = "17 MPa"'),
                        ("[supply_accumulator]", 'gas_volume = "0.16 L"'), ("[tank]", 'pressure = "0.2 MPa"'),
                        ("[relief_1]", 'hysteresis = "0.5 MPa"'), ("[line_1]", 'length = "1 m"'),
                        ("[accumulator_2]", 'thermal_time_constant = "1 s"'),
                        ("[line_2]", 'wall_bulk_modulus = "0.5 GPa"')):
        block = text.split(table + "\n", 1)[1].split("\n\n", 1)[0]
        assert block.startswith("# ") and "``" not in block.splitlines()[0], table  # its doc line, plain text
        assert any(row.startswith(line + "  # ") for row in block.splitlines()), (table, line)
    assert "in segments lumped segments" not in text
    (tmp_path / "shown.toml").write_text(text)
    assert read_config(str(tmp_path / "shown.toml")).actuator == read_config("default", [
        s for s in sets if s != "--set"]).actuator


def test_a_given_start_puts_gas_accumulators_on_the_gas_law_and_reliefs_closed(
        cli: Cli) -> None:
    from hydroact.model.equilibrium import given_state

    sets = ("initial.mode=given", "initial.p1=10 MPa", "initial.p2=3 MPa", "accumulator_1.type=gas",
            "accumulator_2.type=gas", "accumulator_2.thermal_time_constant=0.5 s", "relief_1.cracking_pressure=18 MPa")
    act = _cfg(*sets).actuator
    y = given_state(act)
    names = layout_of(act).state_names
    a1 = act.accumulator_1
    # the polytropic charge curve p V^n = p0 V0^n at 10 MPa: Vf = V0 (1 - (p0/p)^(1/n))
    assert y[names.index("xa1")] == pytest.approx(a1.gas_volume * (1 - (a1.precharge_pressure / 10e6) ** (1 / 1.4)),
                                                  rel=1e-12)
    # 3 MPa is below the 4 MPa precharge: on the seat, pressed in by (p - p0) / k_s, k_s = 1000 n p0 / V0 (spec 1;
    # the thermal model's n is gamma)
    assert y[names.index("xa2")] == pytest.approx((3e6 - 4e6) / (1000 * 1.4 * 4e6 / 75e-6), rel=1e-12)
    assert y[names.index("theta_accumulator_2")] == 1.0 and y[names.index("relief_1")] == 0.0
    assert y[names.index("va1")] == 0.0 and y[names.index("va2")] == 0.0
    code, out, err = cli(["simulate", "--json", *[a for s in sets for a in ("--set", s)], "--set",
                           "experiment.step.duration=20 ms"])
    assert code == 0, err
    # what a given start does not cover is refused in one line
    code, out, err = cli(["simulate", "--set", "initial.mode=given", "--set", "line_1.length=1 m"])
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: ") and "initial.mode" in err


# --------------------------------------------------------------------------- sweeps

@pytest.mark.parametrize(("param", "sets"), [
    ("line_1.segments=[1, 3, 8]", ()),
    ("line_1.length=[0.2 m, 2 m]", ()),
    ("pump.flow=[15 L/min, 40 L/min]", ("pump.present=true", "supply_relief.cracking_pressure=17 MPa",
                                         "supply_relief.rated_flow=60 L/min")),
    ("accumulator_1.precharge_pressure=[3 MPa, 8 MPa]", ("accumulator_1.type=gas",)),
])
def test_sweeps_of_hardware_parameters_equal_single_runs(param: str, sets: tuple[str, ...], tmp_path: Path) -> None:
    """A swept part absent from the base configuration is added with its defaults (as --set adds it)."""
    from hydroact.studies import plan_sweep, run_sweep

    plan = plan_sweep("default", [param], overrides=list(SHORT + sets), experiments="step")
    table = run_sweep(plan, tmp_path / "out").table
    key = param.split("=")[0]
    assert (table["status"] == "ok").all()
    cfg = _cfg(*sets)
    for _, row in table.iterrows():
        value = int(row[key]) if key.endswith("segments") else float(row[key])
        act = read_config("default", list(SHORT + sets) + [f"{key}={value}"]).actuator
        ref = hydroact.simulate(act, cfg.experiments["step"], STUDY_SOLVER).metrics()
        for k, v in ref.items():
            got = row[f"step.{k}"]
            assert (math.isnan(v) and math.isnan(got)) or got == pytest.approx(v, rel=1e-12, abs=1e-300), (k, value)
    assert len(table.filter(like="step.").drop_duplicates()) == len(table)  # the swept value does change the run


def test_sweeping_a_field_of_an_absent_accumulator_is_refused_in_one_line(cli: Cli,
                                                                          tmp_path: Path) -> None:
    code, _, err = cli(["sweep", "--set", "accumulator_1.present=false", "--param",
                         "accumulator_1.stiffness=[1e5, 1e6]", "--out", str(tmp_path / "o")])
    assert code == 2 and len(err.splitlines()) == 1 and "accumulator_1" in err and "present=true" in err


# --------------------------------------------------------------------------- design

def test_design_refuses_a_gas_accumulator_and_names_what_to_sweep(cli: Cli,
                                                                  tmp_path: Path) -> None:
    from hydroact.components import ParameterError
    from hydroact.studies.compliance import with_stiffness

    code, out, err = cli(["design", "--set", "accumulator_2.type=gas", "--max-rise-time", "30 ms", "--max-force",
                           "9 kN", "--out", str(tmp_path / "d")])
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: accumulator_2.type:")
    assert "accumulator_2.gas_volume" in err and not (tmp_path / "d").exists()
    with pytest.raises(ParameterError, match="accumulator_1.type"):
        with_stiffness(_cfg("accumulator_1.type=gas").actuator, 1e5)


# --------------------------------------------------------------------------- fitting

def test_fit_recovers_line_length_precharge_and_pump_leakage() -> None:
    """Data simulated with known values (white noise added); the fit starts 25-40 % off and recovers them."""
    from hydroact.fit import FitSet, MeasuredData, fit, parse_free

    truth = read_config("default", ["line_1.length=1.2 m", "accumulator_1.type=gas",
                                    "accumulator_1.precharge_pressure=6 MPa", "pump.leakage_coefficient=2e-12",
                                    "pump.flow=20 L/min", "supply_relief.cracking_pressure=16 MPa",
                                    "supply_relief.rated_flow=40 L/min"]).actuator
    exp = hydroact.Step(amplitude=2e-3, start_time=0.005, duration=0.04, sample_time=2e-4)
    r = hydroact.simulate(truth, exp, hydroact.Rodas4(rtol=1e-9))
    rng = np.random.default_rng(3)
    sigma = {"x": 2e-6, "p1": 1e4, "p2": 1e4}
    data = MeasuredData("synthetic", r.t.copy(), {"x_command": r["x_command"].copy()}
                        | {c: r[c] + rng.normal(0.0, s, r.t.size) for c, s in sigma.items()})
    known = {"line_1.length": 1.2, "accumulator_1.precharge_pressure": 6e6, "pump.leakage_coefficient": 2e-12}
    start = truth.with_values(**{"line_1.length": 0.8, "accumulator_1.precharge_pressure": 4.5e6,
                                 "pump.leakage_coefficient": 1.2e-12})
    specs = ["line_1.length=0.3 m:0.8 m:3 m:log", "accumulator_1.precharge_pressure=2 MPa:4.5 MPa:8 MPa:log",
             "pump.leakage_coefficient=1e-13:1.2e-12:1e-11:log"]
    res = fit([FitSet(data, start)], [parse_free(s, start) for s in specs])
    for key, true in known.items():
        p = res.parameter(key)
        assert p.ci_low <= true <= p.ci_high, (key, p.value, p.ci_low, p.ci_high)
        assert p.value == pytest.approx(true, rel=0.05), key
    assert 0.5 < res.residual_variance < 1.5


def test_free_parameters_of_both_gas_accumulators_and_unknown_ones() -> None:
    from hydroact.fit import FitError, parse_free

    act = _cfg("accumulator_1.type=gas", "accumulator_2.type=gas").actuator
    assert parse_free("accumulators.precharge_pressure=2 MPa:4 MPa:8 MPa", act).start == 4e6
    with pytest.raises(FitError, match="stiffness"):
        parse_free("accumulators.stiffness=1e4:1e5:1e6", act)


def test_freeing_a_part_no_data_set_has_is_refused_up_front() -> None:
    from hydroact.fit import FitError, FitSet, MeasuredData, fit, parse_free

    t = np.linspace(0.0, 0.01, 11)
    data = MeasuredData("d", t, {"x_command": np.zeros_like(t), "x": np.zeros_like(t)})
    act = hydroact.Actuator()
    with pytest.raises(FitError, match=r"--free line_1.length: line_1 is absent .*line_1.present=true"):
        fit([FitSet(data, act)], [parse_free("line_1.length=0.3 m:0.8 m:3 m", act)])


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize(("sets", "key"), [
    (("accumulator_1.type=gas", "accumulator_1.precharge_pressure=30 MPa"), "accumulator_1.precharge_pressure"),
    (("relief_1.cracking_pressure=0.2 MPa",), "relief_1.cracking_pressure"),
    (("line_1.inner_diameter=0",), "line_1.inner_diameter"),
    (("accumulator_2.type=gas", "accumulator_2.gas_volume=0 L"), "accumulator_2.gas_volume"),
    (("supply_relief.cracking_pressure=16 MPa",), "supply_relief"),
    (("supply_accumulator.gas_volume=0.1 L",), "supply_accumulator"),
    (("pump.feeds=3",), "pump.feeds"),
    (("accumulator_1.type=gas", "accumulator_1.max_fluid_volume=0.1 L"), "accumulator_1.max_fluid_volume"),
    (("line_1.segments=0",), "line_1.segments"),
    (("line_2.segments=2.5",), "line_2.segments"),
    (("pump.flow=nan",), "pump.flow"),
    (("tank.pressure=-1 MPa",), "tank.pressure"),
    (("fluid.air_fraction=1",), "fluid.air_fraction"),
    (("servovalve.hysteresis=1",), "servovalve.hysteresis"),
    (("valves.max_flow=0",), "valves.max_flow"),
    (("accumulator_1.type=gas", "accumulator_1.stiffness=1e5"), "accumulator_1.stiffness"),
    (("relief_2.rated_flow=2 m",), "relief_2.rated_flow"),
])
def test_bad_hardware_values_are_one_line_with_exit_2(sets: tuple[str, ...], key: str,
                                                      cli: Cli) -> None:
    for command in (["simulate"], ["config", "show"]):
        code, _, err = cli([*command, *[a for s in sets for a in ("--set", s)]])
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (command, sets, err)
        assert key in lines[0] and "Traceback" not in err, (command, sets, err)


@pytest.mark.parametrize("param", ["line_1.segments=[0, 2]", "line_1.segments=[1.5]", "line_1.segments=1:8",
                                   "pump.flow=[-1 L/min]",
                                   "pump.feeds=[1, 2]", "line_1.length=lin:0 m:1 m:3"])
def test_bad_hardware_sweeps_are_one_line_with_exit_2(param: str, cli: Cli,
                                                      tmp_path: Path) -> None:
    code, _, err = cli(["sweep", "--param", param, "--out", str(tmp_path / "o")])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and param.split("=")[0] in lines[0], err


def test_convergence_of_valve_energies_is_not_judged_against_the_pump_work(hw_step: hydroact.Result) -> None:
    """The pump's work (mostly its relief's loss) would make any throttling error look small."""
    from hydroact.simulate import metric_changes

    ref = {"energy_supply": 100.0, "energy_throttle_s1": 50.0, "energy_pump": 4000.0, "energy_relief_1": 0.0}
    got = {k: v + 1.0 for k, v in ref.items()}
    changes = metric_changes(got, ref, hw_step)
    assert changes["energy_throttle_s1"] == pytest.approx(1 / 100)
    assert changes["energy_supply"] == pytest.approx(1 / 100)
    assert changes["energy_pump"] == pytest.approx(1 / 4000) and changes["energy_relief_1"] == pytest.approx(1 / 100)


def test_hydroact_fit_frees_hardware_keys_on_simulate_s_own_files(tmp_path: Path, cli: Cli) -> None:
    """simulate --out's timeseries.csv (with its units sidecar) of known values, fitted from other starts."""
    out = tmp_path / "truth"
    truth = ["line_1.length=1.2 m", "pump.leakage_coefficient=2e-12", "experiment.step.duration=40 ms",
             "experiment.step.amplitude=2 mm", "experiment.step.start_time=5 ms"]
    code, _, err = cli(["simulate", *[a for s in truth for a in ("--set", s)], "--out", str(out)])
    assert code == 0, err
    code, text, err = cli(["fit", "--set", "line_1.length=0.8 m", "--set", "pump.leakage_coefficient=1e-12", "--data",
                           str(out / "timeseries.csv"), "--free", "line_1.length=0.3 m:0.8 m:3 m:log", "--free",
                           "pump.leakage_coefficient=1e-13:1e-12:1e-11:log", "--json"])
    assert code == 0, err
    got = {p["key"]: p for p in json.loads(text)["parameters"]}
    for key, true in (("line_1.length", 1.2), ("pump.leakage_coefficient", 2e-12)):
        assert got[key]["value"] == pytest.approx(true, rel=1e-4), key
        assert got[key]["ci_low"] <= true <= got[key]["ci_high"], key


def test_a_hardware_sweep_on_dask_gives_the_local_table(tmp_path: Path) -> None:
    """Lines of different segment counts and an added pump, on a local Dask cluster of one worker process."""
    from hydroact.studies import plan_sweep, run_sweep

    plan = plan_sweep("default", ["line_1.segments=[1, 3]", "pump.flow=[20 L/min, 40 L/min]"],
                      overrides=list(SHORT) + ["supply_relief.rated_flow=60 L/min", "pump.present=true"],
                      experiments="step", chunk_size=2)
    local = run_sweep(plan, tmp_path / "local").table
    on_dask = run_sweep(plan, tmp_path / "dask", workers=1).table
    assert (local["status"] == "ok").all() and "step.energy_pump" in local
    pd.testing.assert_frame_equal(on_dask, local, check_exact=True)


def test_the_chamber_pressure_warning_compares_with_what_a_pump_fed_supply_can_reach() -> None:
    from hydroact.limits import run_warnings

    act = _cfg("pump.present=true", "supply_relief.cracking_pressure=20 MPa").actuator
    pf = 20e6 + 0.1 * (20e6 - act.fluid.ambient_pressure)  # the default full-flow pressure: 10 % override
    assert run_warnings({"peak_pressure_1": 0.99 * pf, "peak_pressure_2": 0.5 * pf}, act) == []
    [w] = run_warnings({"peak_pressure_1": 1.01 * pf, "peak_pressure_2": 0.5 * pf}, act)
    assert w["limit"] == pytest.approx(pf, rel=1e-12) and "supply relief's full-flow pressure" in w["message"]
