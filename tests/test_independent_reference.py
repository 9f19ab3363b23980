"""hydroact against an independent implementation of the same documented model.

The reference (bench/reference/) reads only the public Actuator and experiment
fields, builds its own parameters, finds its own steady state (SciPy root), integrates
with SciPy (LSODA) and computes its own outputs and metrics. The sample of
configurations (bench/reference_sample.py) has asymmetric areas, unequal supplies and
returns per side, both controllers and every independent-area law, accumulators on
one side only, non-zero initial positions and external forces, second-order
servovalves.

Tolerances. Both integrators run at rtol 1e-10 with absolute tolerances rtol times
each state's typical size, so local errors are ~1e-10 of those sizes; the global error
of either is measured at 1e-8 of them or below (bench/reference_agreement.py prints the
table; hydroact's own change from rtol 1e-10 to 1e-12 is of the same order). We assert
1e-6 (relative for metrics): ten times the worst measured, ~1e5 below what any
change of the model shows. One exception is physics, not numerics: once a chamber
has cavitated (pressure at the vapour floor, where the fluid is all compliance), the
time at which the vapour cavity collapses is ill-conditioned, and pressures after it
agree to ~5e-4 MPa only; there the pressures are compared to 2e-3 MPa.
"""

from __future__ import annotations

import ast
import math
import subprocess
import sys
import textwrap
import zlib
from pathlib import Path

from dataclasses import replace

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))

from reference import ReferenceModel, simulate_reference
from reference.steady import steady_state
from reference_sample import CONFIGS, cases
import reference_hardware_sample

import hydroact as h
from hydroact.metrics import METRIC_SPACING
from hydroact.model import layout as L
from hydroact.model.assembly import assemble
from hydroact.model.rhs import rhs

RTOL = 1e-10
TOL = 1e-6
TOL_AFTER_CAVITATION = 2e-3
CAVITATION_MARGIN = 2e5  # Pa absolute: below this a chamber counts as (near) cavitating
FORBIDDEN = ("hydroact.model", "hydroact.physics", "hydroact.metrics", "hydroact.simulate", "hydroact.solver")

CASES = cases()
IDS = [c[0] for c in CASES]
#: the catalogue hardware (gas accumulators, lines, reliefs, pump-fed supplies, tank lines, valve
#: imperfections, entrained air) mixed in five configurations, a step and a disturbance each
HARDWARE = reference_hardware_sample.configs()
HW_CASES = reference_hardware_sample.cases()
HW_LABELS = {c[0] for c in HW_CASES}
# hydroact runs them at rtol 1e-9, the reference at 1e-10: the lines' node pressures ring at 1-10 kHz
# and a seated gas accumulator's port rings against its chamber (lightly damped by the default inlet
# resistance), which at 1e-10 takes hydroact past its step limit on one of them, and LSODA at 1e-9
# is 1e-5 of a line node's scale off. hydroact's own change from 1e-9 to 1e-10 is 3e-7 .. 2e-6 of a
# line node's scale, its difference from the reference at 1e-10 at most 2.6e-6 (bench/
# reference_agreement.py --hardware): states are compared to 5e-6 of their scale, metrics to 1e-5.
RTOL_HW = 1e-9
RTOL_HW_REFERENCE = 1e-10
TOL_HW = 5e-6


PARAMS = [pytest.param(*c, id=c[0]) for c in CASES + HW_CASES]


# ------------------------------------------------------------------------------ independence


def test_reference_imports_nothing_of_the_core() -> None:
    """Only the public parameter objects of hydroact are imported by the reference."""
    allowed = {"hydroact.actuator", "hydroact.controllers", "hydroact.experiments", "hydroact.components"}
    files = sorted((BENCH / "reference").glob("*.py"))
    assert len(files) >= 4
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                mods = [node.module or ""]
            else:
                continue
            for m in mods:
                if m.split(".")[0] == "hydroact":
                    assert m in allowed, f"{path.name} imports {m}"


def test_reference_runs_with_the_core_unimportable() -> None:
    """In a fresh interpreter where hydroact's model (but for its index constants), physics,
    metrics, simulate and solver cannot be imported at all, the reference still simulates
    and measures."""
    src = Path(h.__file__).resolve().parent
    code = textwrap.dedent(f"""
        import importlib.abc, sys, types
        FORBIDDEN = {FORBIDDEN!r}
        # index constants only (hydroact.experiments sizes its output rows with them)
        DATA_ONLY = ("hydroact.model", "hydroact.model.layout")
        def forbidden(name):
            return name.startswith(FORBIDDEN) and name not in DATA_ONLY
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if forbidden(name):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Block())
        pkg = types.ModuleType("hydroact")  # the package without its __init__ (which imports everything)
        pkg.__path__ = [{str(src)!r}]
        sys.modules["hydroact"] = pkg
        sys.path.insert(0, {str(BENCH)!r})
        from hydroact.actuator import Actuator
        from hydroact.controllers import IndependentAreaController
        from hydroact.experiments import Disturbance, Step
        from reference import simulate_reference
        m1 = simulate_reference(Actuator(), Step(duration=0.1)).metrics()
        m2 = simulate_reference(Actuator(controller=IndependentAreaController()), Disturbance()).metrics()
        assert not any(forbidden(k) for k in sys.modules), sorted(sys.modules)
        print(m1["rise_time"], m2["max_disturbance_force"])
    """)
    out = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rise, force = map(float, out.stdout.split())
    assert 0.02 < rise < 0.04 and 5e3 < force < 1.2e4


# ------------------------------------------------------------------------------ pointwise


def _scaled_rhs_difference(act: h.Actuator, exp, states: np.ndarray, times: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """Largest difference of the two right-hand sides, relative to the larger of the two or
    to the state's scale per millisecond / 1e6 (whichever is larger)."""
    asm = assemble(act, exp)
    model = ReferenceModel(act, exp)
    mids = 0.5 * (asm.bounds[1:] + asm.bounds[:-1])
    floor = asm.scale / 1e-3 * 1e-6
    worst = 0.0
    d_hy = np.empty(asm.y0.size)
    for t, y in zip(times, states):
        k = model.inputs.segment(float(t))  # the reference also splits a linear series at its kinks
        k_hy = min(max(int(np.searchsorted(asm.bounds, t, side="right")) - 1, 0), mids.size - 1)
        rhs(float(t), y, asm.params, asm.table, mids[k_hy], d_hy)
        d_rf = np.array(model.evaluate(float(t), list(y), k, exp.prescribed_motion)[0])
        worst = max(worst, float(np.max(np.abs(d_hy - d_rf) / np.maximum(np.maximum(abs(d_hy), abs(d_rf)), floor))))
    return worst


@pytest.mark.parametrize("name", list(CONFIGS) + list(HARDWARE))
def test_rhs_agrees_pointwise_at_random_states(name: str) -> None:
    """Both right-hand sides at random states around the initial one (every branch: end
    stops, saturated and reversed valves, both signs of the command), to rounding."""
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    act = CONFIGS[name] if name in CONFIGS else HARDWARE[name]
    x0 = act.piston.initial_position
    series = h.CommandSeries(time=(0.0, 0.0123, 0.0257, 0.0401), position=tuple(x0 + d for d in (0.0, 4e-3, -3e-3, 6e-3)),
                             force=(0.0, 1500.0, -800.0, 2400.0), duration=0.05)  # linear: read at t, not t_seg
    for exp in (h.Step(start_time=0.01), h.Disturbance(), series):
        asm = assemble(act, exp)
        n = 150
        ys = asm.y0 + rng.normal(size=(n, asm.y0.size)) * asm.scale * rng.choice([0.1, 1.0, 5.0], size=(n, 1))
        ys[::4, L.X] = rng.choice([-1.0, 1.0], size=ys[::4].shape[0]) * 0.0502  # on an end stop
        press = [L.P1, L.P2] + [i for i, u in enumerate(asm.layout.state_units) if u == "Pa" and i >= L.N_STATES]
        ys[:, press] = np.abs(ys[:, press])
        names = asm.layout.state_names
        thetas = [i for i, name in enumerate(names) if name.startswith("theta_")]
        ys[:, thetas] = np.abs(ys[:, thetas])  # a temperature ratio is positive
        # a gas accumulator's fluid volume (scale: its largest) stays short of its whole gas volume
        gas = [i for i, name in enumerate(names) if name == "volume_supply_accumulator"] + [
            k for k, acc in ((L.XA1, act.accumulator_1), (L.XA2, act.accumulator_2))
            if acc is not None and hasattr(acc, "precharge_pressure")]
        ys[:, gas] = np.clip(ys[:, gas], -0.1 * asm.scale[gas], 1.2 * asm.scale[gas])
        # a relief valve's opening never leaves [0, 1] (a lag towards a clipped target; the models
        # differ below 0, where one takes the area as zero and the other as it is written)
        reliefs = [i for i, name in enumerate(names) if name.startswith("relief_")]
        ys[:, reliefs] = np.clip(ys[:, reliefs], 0.0, 1.0)
        times = rng.uniform(0.0, exp.duration, n)
        assert _scaled_rhs_difference(act, exp, ys, times) < 1e-9


def test_same_state_names() -> None:
    from reference import OUTPUT_NAMES, STATE_NAMES

    assert STATE_NAMES == L.STATE_NAMES and OUTPUT_NAMES == L.OUTPUT_NAMES


@pytest.mark.parametrize("name", list(CONFIGS) + list(HARDWARE))
def test_steady_states_agree(name: str) -> None:
    act = CONFIGS[name] if name in CONFIGS else HARDWARE[name]
    exp = h.Step()
    asm = assemble(act, exp)
    y_ref = np.array(steady_state(ReferenceModel(act, exp)))
    used = np.concatenate([asm.implicit, [L.Z]])
    err = np.max(np.abs(asm.y0[used] - y_ref[used]) / asm.scale[used])
    assert err < TOL, f"steady states differ by {err:.3g} scales"


# ------------------------------------------------------------------------------ whole runs


@pytest.fixture(scope="module")
def runs() -> dict:  # type: ignore[type-arg]
    return {}


def _pair(runs: dict, label: str, act: h.Actuator, exp):  # type: ignore[no-untyped-def, type-arg]
    # sampled as finely as hydroact's metric grid, so that both read their metrics at the same resolution
    exp = replace(exp, sample_time=min(exp.sample_time, METRIC_SPACING))
    if label not in runs:
        hw = label in HW_LABELS
        runs[label] = (h.simulate(act, exp, h.Rodas4(rtol=RTOL_HW if hw else RTOL)),
                       simulate_reference(act, exp, rtol=RTOL_HW_REFERENCE if hw else RTOL))
    return runs[label]


@pytest.mark.parametrize("label, act, exp", PARAMS)
def test_metrics_agree(runs: dict, label: str, act: h.Actuator, exp) -> None:  # type: ignore[no-untyped-def, type-arg]
    hy, rf = _pair(runs, label, act, exp)
    a, b = hy.metrics(), rf.metrics()
    assert a.keys() == b.keys()
    tol = TOL_HW * 2 if label in HW_LABELS else TOL
    for k, va in a.items():
        vb = b[k]
        if k == "peak_time" and a["overshoot"] == 0.0:  # no overshoot, no peak (the reference times its plateau)
            assert math.isnan(va), k
            continue
        assert math.isfinite(vb) == math.isfinite(va), k
        if not math.isfinite(va):
            continue
        if k == "settling_time":  # first sample after the last one outside the band: grid-quantised
            assert abs(va - vb) <= 1.0001 * exp.sample_time, k
        elif k == "peak_time":  # the argmax of a flat top is ill-conditioned: only with a real overshoot
            if a["overshoot"] > 0.5:
                assert abs(va - vb) <= 1.0001 * exp.sample_time, k
        elif k == "overshoot":
            assert va == pytest.approx(vb, rel=tol, abs=1e-4), k  # percent
        elif k == "steady_state_error":
            assert va == pytest.approx(vb, rel=tol, abs=1e-9), k  # m
        elif k in ("cavitation_time", "piston_stop_time") or k.startswith("accumulator_stop_time"):
            # a crossing of a level the signal approaches slowly (a pressure flattening towards the cavitation
            # floor) moves by a small share of an output interval between two accurate solutions
            assert abs(va - vb) <= 0.02 * exp.sample_time, k
        elif k.startswith("energy"):
            assert va == pytest.approx(vb, rel=1e-5, abs=1e-4), k  # J; throttle energies are small
        else:
            assert va == pytest.approx(vb, rel=tol), f"{k}: hydroact {va!r}, reference {vb!r}"
    if isinstance(exp, h.Step):
        assert 1e-3 < a["rise_time"] < 0.2
    else:
        assert a["max_disturbance_force"] > 100.0


@pytest.mark.parametrize("label, act, exp", PARAMS)
def test_trajectories_agree(runs: dict, label: str, act: h.Actuator, exp) -> None:  # type: ignore[no-untyped-def, type-arg]
    hy, rf = _pair(runs, label, act, exp)
    tol = TOL_HW if label in HW_LABELS else TOL
    scale = ReferenceModel(act, exp).scales()
    near_cav = np.minimum(rf["p1"], rf["p2"]) < CAVITATION_MARGIN
    before = np.arange(hy.t.size) < (int(np.argmax(near_cav)) if near_cav.any() else hy.t.size)
    for n in rf.active:
        d = np.abs(hy[n] - rf[n]) / scale[n]
        assert d[before].max() < tol, f"{n}: {d[before].max():.3g} scales before any cavitation"
        if n in ("x", "v", "integral_error"):  # the rest (valves too, under pressure-modulated laws) see p
            assert d.max() < tol, f"{n}: {d.max():.3g} scales"
        else:
            assert d.max() < TOL_AFTER_CAVITATION, f"{n}: {d.max():.3g} scales"
    # every output; the first ones read come from the light path (the metrics' cheap outputs). Sizes per
    # family: a closed edge's leak-sized area (1e-11 m^2) is compared to the open ones, not to itself
    light = ("x_command", "force_command", "force_actuator", "force_load")
    for n in (*light, *(n for n in L.OUTPUT_NAMES if n not in light)):
        ref_out = rf[n][before]
        family = [m for m in L.OUTPUT_NAMES if m.split("_")[0] == n.split("_")[0]] if "_" in n else [n]
        size = max(max(float(np.max(np.abs(rf[m][before]))) for m in family), 1e-300)
        assert np.max(np.abs(hy[n][before] - ref_out)) <= tol * size, n
