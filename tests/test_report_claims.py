"""Every checked sentence of the paper report is true of the report's own CSV tables.

The report writes each sentence that states a trend, a comparison or a cause to claims.json
(key, text, whether it is shown). For every case of ``REPORT_CASES`` (tests/conftest.py) these
tests read the CSV tables written beside the report and re-derive, with code of their own (no
import from ``hydroact.report``), what each shown sentence says: its direction, extremes, counts,
the conditions it lists and the reading of a counterfactual run. A sentence shown without a
check here fails, and so does a shown sentence missing from the page or a withheld one on it.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hydroact.config import read_config

NUM = r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)"
ON_STOP = 0.999  # share of an accumulator's travel that counts as reaching its upper stop
BEYOND = 1.0  # % beyond which a law is better / worse than the fixed valve


def near(a: float, b: float, digits: int) -> bool:
    """Whether ``a`` shown with ``digits`` significant digits reads ``b``."""
    return float(f"{a:.{digits}g}") == pytest.approx(b, rel=1e-9, abs=1e-12)


def nums(text: str) -> list[float]:
    return [float(x) for x in re.findall(NUM, text)]


class Report:
    """One rendered report: its folder, visible text, claims and configuration."""

    def __init__(self, path: Path, text: str, source: str, overrides: tuple[str, ...]) -> None:
        self.folder = path.parent
        self.text = text
        self.claims = json.loads((self.folder / "claims.json").read_text(encoding="utf-8"))
        if source.endswith(".toml"):
            source = str(Path(__file__).resolve().parent.parent / source)
        self.config = read_config(source, list(overrides))

    def csv(self, name: str) -> pd.DataFrame:
        return pd.read_csv(self.folder / name)

    def grid(self) -> pd.DataFrame:
        c = self.csv("compliance.csv")
        return c[~c.rigid.astype(bool)].reset_index(drop=True)


# ---------------------------------------------------------------- trends along the stiffness grid

def check_shape(text: str, k: np.ndarray, y: np.ndarray, scale: float) -> None:
    """The trend sentence names the shape of y over k: flat, monotone up/down, or where it turns."""
    d = np.diff(y)
    up = np.all(d >= -1e-4 * np.abs(y[:-1]))
    down = np.all(d <= 1e-4 * np.abs(y[:-1]))
    if "stays at about" in text:
        assert np.ptp(y) <= 1e-3 * np.max(np.abs(y)), text
    elif " rises from " in text or " falls from " in text:
        assert (up and y[-1] > y[0]) if " rises from " in text else (down and y[-1] < y[0]), text
        a, _, b, _ = nums(text.split(" from ", 1)[1])[:4]
        assert near(y[0] * scale, a, 4) and near(y[-1] * scale, b, 4), text
    else:
        assert "not monotonically" in text and not up and not down, text
        for word, pick in (("peaks at", np.argmax), ("dips to", np.argmin)):
            i = int(pick(y))
            if word in text:  # an extreme inside the range, named with its stiffness
                v, kv = nums(text.split(word, 1)[1])[:2]
                assert 0 < i < y.size - 1 and near(y[i] * scale, v, 4) and near(k[i], kv, 3), text
            else:
                assert i in (0, y.size - 1), text


def rows_of_trend(rep: Report, claim: dict) -> pd.DataFrame:
    """The rows a compliance trend is about, chosen from the table by its own rule (not the claim's data)."""
    g = rep.grid()
    fin = g[np.isfinite(g.rise_time) & np.isfinite(g.max_disturbance_force)]
    if not claim["key"].endswith("_judged"):
        return fin
    # the paper's trend is judged where the springs act: settled, and no accumulator on a stop in either run
    free = (fin.accumulator_travel_step.fillna(0) < ON_STOP) & (fin.accumulator_travel_disturbance.fillna(0) < ON_STOP)
    return fin[fin.settled.astype(bool) & free & ~fin.rest_on_stop.astype(bool)]


def trend_check(column: str, scale: float):
    def check(rep: Report, claim: dict) -> None:
        rows = rows_of_trend(rep, claim)
        assert np.allclose(claim["data"]["x"], rows.stiffness), "the trend is not over the rows it should be"
        check_shape(claim["text"], rows.stiffness.to_numpy(), rows[column].to_numpy(), scale)
    return check


def _levels_off_at(rep: Report, claim: dict) -> float:
    """The first stiffness from which the rise time stays within 10 % of its change of its stiffest value."""
    rows = rows_of_trend(rep, {"key": "_judged" if claim["data"]["judged"] else ""})
    k, y = rows.stiffness.to_numpy(), rows.rise_time.to_numpy()
    within = np.abs(y - y[-1]) <= 0.1 * abs(y[0] - y[-1])
    return float(k[next(i for i in range(y.size) if within[i:].all())])


def levels_off(rep: Report, claim: dict) -> None:
    assert near(_levels_off_at(rep, claim), nums(claim["text"])[0], 3), claim["text"]


def knee_cause(rep: Report, claim: dict) -> None:
    act, step = rep.config.actuator, rep.config.experiments["step"]
    dp = (act.load.stiffness * abs(step.amplitude) + abs(act.piston.external_force)) / act.piston.area_1
    k_charge = act.accumulator_1.area ** 2 * dp / (0.1 * act.piston.area_1 * abs(step.amplitude))
    assert near(k_charge, float(re.search(r"at k ≈ " + NUM, claim["text"]).group(1)), 2)
    k90 = _levels_off_at(rep, claim)
    assert 1 / 3 <= k90 / k_charge <= 3, (k90, k_charge)


def compliance_cause(rep: Report, claim: dict) -> None:
    act = rep.config.actuator
    v_mid = act.chamber_1.dead_volume + act.piston.area_1 * act.piston.stroke / 2
    k_eq = act.accumulator_1.area ** 2 * act.fluid.bulk_modulus / v_mid
    c = rep.csv("compliance.csv")
    rigid = float(c[c.rigid.astype(bool)].max_disturbance_force.iloc[0])
    g = rows_of_trend(rep, claim)
    off = np.abs(g.max_disturbance_force / rigid - 1)
    assert (off[g.stiffness >= 10 * k_eq] <= 0.1).all() and (off[g.stiffness <= k_eq / 10] > 0.1).all()
    assert (g.stiffness >= 10 * k_eq).any() and (g.stiffness <= k_eq / 10).any()


def stop_at_rest(rep: Report, claim: dict) -> None:
    k_stop = nums(claim["text"])[0]
    g = rep.grid()
    below = g.stiffness < k_stop
    assert (g.rest_on_stop.astype(bool) == below).all() and below.any()


def spans(k: np.ndarray, on: np.ndarray) -> str:
    out, i = [], 0
    while i < k.size:
        if on[i]:
            j = i
            while j + 1 < k.size and on[j + 1]:
                j += 1
            out.append(f"{k[i]:.3g}" if i == j else f"{k[i]:.3g} .. {k[j]:.3g}")
            i = j
        i += 1
    return ", ".join(out)


def on_stop(run: str):
    def check(rep: Report, claim: dict) -> None:
        g = rep.grid()
        on = g[f"accumulator_travel_{run}"].to_numpy(dtype=float) >= ON_STOP
        if on.any():
            assert f"at {on.sum()} stiffness" in claim["text"]
            assert f"(k = {spans(g.stiffness.to_numpy(), on)} N/m;" in claim["text"]
        else:
            assert claim["text"].startswith("In no ")
    return check


def supply_passed(rep: Report, claim: dict) -> None:
    s = rep.config.actuator.supply
    g = rep.grid()
    g = g[np.isfinite(g.peak_pressure_disturbance) & np.isfinite(g.max_disturbance_force)]
    above = (g.peak_pressure_disturbance > max(s.supply_pressure_1, s.supply_pressure_2)).to_numpy()
    text = claim["text"]
    if text.startswith("In every"):
        assert above.all()
    elif text.startswith("In no"):
        assert not above.any()
    else:
        k0 = nums(text.split("k ≈", 1)[1])[0]
        assert near(g.stiffness.to_numpy()[above].min(), k0, 3)
        if text.startswith("From"):
            assert (above == (g.stiffness.to_numpy() >= g.stiffness.to_numpy()[above].min())).all()
        else:
            assert not (above == (g.stiffness.to_numpy() >= g.stiffness.to_numpy()[above].min())).all()


def force_bends(rep: Report, claim: dict) -> None:
    g = rep.grid()
    g = g[np.isfinite(g.peak_pressure_disturbance) & np.isfinite(g.max_disturbance_force)]
    s = rep.config.actuator.supply
    i = int(np.argmax(g.peak_pressure_disturbance.to_numpy() > max(s.supply_pressure_1, s.supply_pressure_2)))
    lk, lf = np.log(g.stiffness.to_numpy()), np.log(g.max_disturbance_force.to_numpy())
    lo, hi = (lf[i] - lf[i - 1]) / (lk[i] - lk[i - 1]), (lf[i + 1] - lf[i]) / (lk[i + 1] - lk[i])
    a, b = nums(claim["text"].split("is", 1)[1])[:2]
    assert f"{lo:.2f}" == f"{a:.2f}" and f"{hi:.2f}" == f"{b:.2f}" and abs(hi - lo) >= 0.05


def window(rep: Report, claim: dict) -> None:
    g = rep.grid()
    g = g[np.isfinite(g.max_disturbance_force) & np.isfinite(g.max_disturbance_force_all)]
    ratio = (g.max_disturbance_force_all / g.max_disturbance_force).to_numpy()
    if "no design's force changes" in claim["text"]:
        assert ratio.max() <= 1.01
    else:
        assert ratio.max() > 1.01
        assert near(g.stiffness.to_numpy()[int(np.argmax(ratio))], nums(claim["text"].split("at k =", 1)[1])[0], 3)


def verdict(rep: Report, claim: dict) -> None:
    c = rep.csv("compliance.csv")
    rg = c[c.rigid.astype(bool)].iloc[0]
    judged = rows_of_trend(rep, {"key": "_judged"})
    r, f = judged.rise_time.to_numpy(), judged.max_disturbance_force.to_numpy()
    enough = r.size >= 3
    checks = {
        "fewer than three settled points": enough,
        "the rise time does not fall monotonically": enough and bool(np.all(np.diff(r) <= 1e-4 * r[:-1])),
        "the force does not rise monotonically": enough and bool(np.all(np.diff(f) >= -1e-4 * f[:-1])),
        "the rigid actuator is not the fastest": enough and bool(rg.rise_time <= r.min() * (1 + 1e-4)),
        "the rigid actuator does not transmit the largest force": enough and bool(
            rg.max_disturbance_force >= f.max() * (1 - 1e-4)),
    }
    text = claim["text"]
    if not enough:
        assert text.startswith(f"With {r.size} ") and "cannot be judged" in text
        return
    assert f"on the {r.size} " in text
    if all(checks.values()):
        assert "holds in our model" in text
    else:
        assert "holds only in part" in text or "does not hold" in text
        for miss, ok in checks.items():
            assert (miss in text) == (not ok), (miss, text)


# ---------------------------------------------------------------- control: lists of conditions

def condition_force(label: str) -> float:
    """External force in stall forces from a condition's label ("F = -0.30 F_stall", "F = 0")."""
    m = re.fullmatch(r"F = ([-+]?\d+(?:\.\d+)?)(?: F_stall)?", label)
    assert m, label
    return float(m.group(1))


def listed(labels: list[str]) -> str:
    return "; ".join(labels)


def better_worse(column: str):
    def check(rep: Report, claim: dict) -> None:
        law = claim["key"].split("_", 1)[1]
        imp = rep.csv("control_improvements.csv")
        sub = imp[imp.law == law]
        v = sub[column].to_numpy(float)
        up = list(sub.condition[v > BEYOND])
        down = list(sub.condition[v < -BEYOND])
        text = claim["text"]
        if not up:
            assert "in none of the" in text
        elif len(up) == len(sub):
            assert "in all " in text and near(np.nanmax(v), float(text.split("by up to ")[1].split(" %")[0]), 3)
        else:
            assert f"in {len(up)} of {len(sub)} conditions ({listed(up)}; by up to {np.nanmax(v):.1f} %)" in text
        if down:
            assert f" in {len(down)} ({listed(down)}; by up to {-np.nanmin(v):.1f} %)" in text
        else:
            assert "slower in" not in text and "harsher in" not in text
    return check


def energy_range(rep: Report, claim: dict) -> None:
    imp = rep.csv("control_improvements.csv")
    ev = imp.energy_improvement_pct.to_numpy(float)
    spread = imp.groupby("condition").energy_independent.agg(lambda e: (e.max() - e.min()) / e.mean() * 100)
    assert f"{np.nanmin(ev):+.1f} .. {np.nanmax(ev):+.1f} % below" in claim["text"]
    assert f"within {spread.max():.1f} % of each other" in claim["text"]


def energy_lap(rep: Report, claim: dict) -> None:
    e = rep.csv("energy_check.csv").set_index("case").energy_supply
    text = claim["text"]
    assert f"{e['fixed_zero_lap']:.2f} J against {e['fixed']:.2f} J" in text
    most = abs(e["fixed_zero_lap"] - e["pressure_compensated"]) <= 0.5 * abs(e["fixed"] - e["pressure_compensated"])
    assert ("accounts for most" in text) == most and ("less than half" in text) == (not most)


def paper_law(rep: Report, claim: dict) -> None:
    law = claim["key"].split("paper_", 1)[1]
    imp = rep.csv("control_improvements.csv")
    sub = imp[imp.law == law]
    both = list(sub.condition[(sub.rise_time_improvement_pct > BEYOND) & (sub.force_improvement_pct > BEYOND)])
    if both:
        assert f"in {len(both)} of {len(sub)} conditions: {listed(both)}." in claim["text"]
    else:
        assert "in none of the" in claim["text"]


def pc_gain_trend(rep: Report, claim: dict) -> None:
    imp = rep.csv("control_improvements.csv")
    pc = imp[imp.law == "pressure_compensated"].set_index("condition")
    forced = [c for c in pc.index if c.startswith("F = ")]
    forced = sorted(forced, key=condition_force)
    forced = [c for c in forced if np.isfinite(pc.loc[c, "rise_time_improvement_pct"])]
    assert claim["data"]["conditions"] == forced
    y = pc.loc[forced, "rise_time_improvement_pct"].to_numpy(float)
    check_shape(claim["text"], np.array([condition_force(c) for c in forced]), y, 1.0)


# ---------------------------------------------------------------- validation, Pareto, frequency

def validation(rep: Report, claim: dict) -> None:
    v = rep.csv("validation_responses.csv").set_index("case")
    rig, acc = v.loc["no accumulator"], v.loc["with accumulators"]
    text = claim["text"]
    if acc.departure < 0.02:
        assert "barely change the response" in text
    elif max(rig.final_motion, acc.final_motion) > 0.02 or not (rig.settled and acc.settled):
        assert "still moving" in text
    elif acc.rise_time > 1.01 * rig.rise_time:
        assert "as the paper reports" in text
        assert ("less damped, as" in text) == (acc.overshoot > rig.overshoot + 0.1)
    else:
        assert "not the paper's pattern" in text
    assert f"{acc.departure * 100:.1f} % of the step" in text


def usable(t: pd.DataFrame) -> pd.DataFrame:
    """Settled, finite designs whose accumulators stay off their upper stops in both runs."""
    off = (t.accumulator_travel_step.fillna(0) < ON_STOP) & (t.accumulator_travel_disturbance.fillna(0) < ON_STOP)
    return t[np.isfinite(t.rise_time) & np.isfinite(t.max_disturbance_force) & t.settled.astype(bool) & off]


def base_curve(rep: Report) -> tuple[pd.DataFrame, pd.DataFrame, float]:
    base = usable(rep.grid())
    area = rep.config.actuator.accumulator_1.area if rep.config.actuator.accumulator_1 is not None else 1e-4
    ok = usable(rep.csv("pareto.csv"))
    return base, ok[~np.isclose(ok["accumulators.area"], area)], area


def pareto_collapse(rep: Report, claim: dict) -> None:
    base, others, area = base_curve(rep)
    cb = np.log(area ** 2 / base.stiffness.to_numpy())
    order = np.argsort(cb)
    co = np.log(others["accumulators.area"].to_numpy() ** 2 / others.stiffness.to_numpy())
    inside = (co >= cb.min()) & (co <= cb.max())
    dev = {}
    for col in ("rise_time", "max_disturbance_force"):
        ref = np.interp(co[inside], cb[order], base[col].to_numpy()[order])
        dev[col] = np.max(np.abs(others[col].to_numpy()[inside] / ref - 1)) * 100
    assert (f"{inside.sum()} such designs of other areas" in claim["text"]
            and f"by up to {dev['rise_time']:.1f} % in rise time and {dev['max_disturbance_force']:.1f} % in force"
            in claim["text"])
    alone = max(dev.values()) < 2.0
    assert ("act through A²/k alone (within" in claim["text"]) == alone
    assert ("do not act through A²/k alone" in claim["text"]) == (not alone)


def pareto_gain(rep: Report, claim: dict) -> None:
    base, _, _ = base_curve(rep)
    p = rep.csv("pareto.csv")
    front = p[p.pareto.astype(bool)]
    b = base.sort_values("rise_time")
    inside = front[(front.rise_time >= b.rise_time.min()) & (front.rise_time <= b.rise_time.max())]
    ref = np.interp(inside.rise_time, b.rise_time, b.max_disturbance_force)
    gain = float(np.max((ref - inside.max_disturbance_force) / ref) * 100)
    assert f"by up to {gain:.1f} %" in claim["text"]
    assert ("buys little" in claim["text"]) == (gain < 5)


def twin(rep: Report, claim: dict) -> None:
    t = rep.csv("pareto_twin.csv").set_index("variant")
    travel = t.loc[["design", "twin"], ["travel_step", "travel_disturbance"]].to_numpy(float)
    text = claim["text"]
    if np.nanmax(travel) >= ON_STOP:
        assert "no cause is given" in text and "differ through" not in text
        return

    def closes(v: str) -> float:
        return min(1 - abs(t.loc[v, c] - t.loc["twin", c]) / abs(t.loc["design", c] - t.loc["twin", c])
                   for c in ("rise_time", "max_disturbance_force"))

    if closes("damper_scaled") >= 0.5:
        assert "differ through the accumulator damper" in text
    elif closes("mass_scaled") >= 0.5:
        assert "differ through the accumulator mass" in text
    else:
        assert "neither explains" in text


def impedance(rep: Report, claim: dict) -> None:
    lin = rep.csv("impedance_vs_stiffness.csv")
    g = rep.grid()
    sim = np.interp(np.log(lin.stiffness), np.log(g.stiffness), g.max_disturbance_force)
    ratio = lin.linear_force.to_numpy() / sim
    ok = np.isfinite(ratio)
    corr = np.corrcoef(np.log(lin.linear_force[ok]), np.log(sim[ok]))[0, 1]
    text = claim["text"]
    assert f"{np.nanmin(ratio):.2f} to {np.nanmax(ratio):.2f} times" in text and f"is {corr:.2f}" in text
    assert ("follows the simulated trend" in text) == (corr > 0.9)


def stable_fractions(rep: Report) -> dict[str, float]:
    m = rep.csv("stability_map.csv")
    m = m[np.isfinite(m.max_real_part)]
    return {c: float(s.stable.astype(bool).mean()) for c, s in m.groupby("controller")}


def map_grows(rep: Report, claim: dict) -> None:
    frac = stable_fractions(rep)
    best = max((c for c in frac if c != "fixed_area"), key=lambda c: frac[c])
    text = claim["text"]
    assert f"{100 * frac[best]:.0f} % of the points" in text and f"against {100 * frac['fixed_area']:.0f} %" in text
    assert text.startswith("Independent area control") == (frac[best] > frac["fixed_area"])


def map_cause(rep: Report, claim: dict) -> None:
    m = rep.csv("stability_map.csv")
    frac = stable_fractions(rep)
    best = max((c for c in frac if c != "fixed_area"), key=lambda c: frac[c])
    kps = np.sort(m["controller.kp"].unique())

    def largest_stable(controller: str) -> dict[float, float]:
        out = {}
        for k, s in m[m.controller == controller].groupby("accumulators.stiffness"):
            s = s.sort_values("controller.kp")
            bad = np.nonzero(~s.stable.astype(bool).to_numpy())[0]
            if bad.size and bad[0] > 0:
                out[k] = s["controller.kp"].to_numpy()[bad[0] - 1]
            elif not bad.size:
                out[k] = math.inf
        return out

    a, b = largest_stable("fixed_area"), largest_stable(best)
    both = [k for k in a if k in b and a[k] < kps[-1] and b[k] < kps[-1]]
    ratio = float(np.median([b[k] / a[k] for k in both]))
    kq_fixed, kq_best = nums(claim["text"].split("Kq =", 1)[1])[:2]
    assert f"is {ratio:.2f}:" in claim["text"] and f"at the {len(both)} stiffnesses" in claim["text"]
    accounts = abs(ratio / (kq_fixed / kq_best) - 1) <= 0.2
    assert ("accounts for the difference." in claim["text"]) == accounts


# ---------------------------------------------------------------- the hardware section

LPM = 1e-3 / 60  # m^3/s per L/min


def finite(df: pd.DataFrame, *cols: str) -> pd.DataFrame:
    return df[np.all([np.isfinite(df[c].to_numpy(dtype=float)) for c in cols], axis=0)].reset_index(drop=True)


def hw_rise(rep: Report, claim: dict) -> None:
    a = finite(rep.csv("hardware_accumulators.csv"), "spring_rise_time", "gas_rise_time")
    k, s, g = a.stiffness.to_numpy(), a.spring_rise_time.to_numpy(), a.gas_rise_time.to_numpy()
    diff = np.abs(g / s - 1)
    i = int(np.argmax(diff))
    k0, k1, pct_, ki, gi, si = nums(claim["text"])[:6]
    assert near(k[0], k0, 3) and near(k[-1], k1, 3) and near(diff[i] * 100, pct_, 3), claim["text"]
    assert near(k[i], ki, 3) and near(g[i] * 1e3, gi, 4) and near(s[i] * 1e3, si, 4), claim["text"]


def hw_excess(rep: Report) -> tuple[pd.DataFrame, np.ndarray]:
    a = finite(rep.csv("hardware_accumulators.csv"), "spring_max_disturbance_force", "gas_max_disturbance_force")
    return a, a.gas_max_disturbance_force.to_numpy() / a.spring_max_disturbance_force.to_numpy() - 1


def hw_force(rep: Report, claim: dict) -> None:
    a, excess = hw_excess(rep)
    more = int(np.sum(excess > 1e-3))
    if claim["text"].startswith("At no stiffness"):
        assert more == 0, excess
        return
    n, total, top, k_top = nums(claim["text"])[:4]
    i = int(np.argmax(excess))
    assert (n, total) == (more, len(a)) and more > 0, (excess, claim["text"])
    assert near(excess[i] * 100, top, 3) and near(a.stiffness[i], k_top, 3), claim["text"]


def hw_seat(rep: Report, claim: dict) -> None:
    a, excess = hw_excess(rep)
    threshold = nums(claim["text"].split("by more than", 1)[1])[0] / 100
    big = excess > threshold
    assert big.any() and np.all(a.gas_min_fluid_share_disturbance.to_numpy()[big] <= 0), (excess, claim["text"])


def own_hydraulic_stiffness(rep: Report) -> float | None:
    """k/A^2 of the report actuator's spring accumulator (the default one without accumulators); None for gas."""
    from hydroact.components import Accumulator, GasAccumulator

    acc = rep.config.actuator.accumulator_1 or rep.config.actuator.accumulator_2 or Accumulator()
    return None if isinstance(acc, GasAccumulator) else acc.stiffness / acc.area ** 2


def hw_small(rep: Report, claim: dict) -> None:
    m = finite(rep.csv("hardware_amplitude.csv"), "spring_max_disturbance_force", "gas_max_disturbance_force")
    j = int(np.argmin(m.peak_velocity.to_numpy()))
    r = m.gas_max_disturbance_force[j] / m.spring_max_disturbance_force[j]
    v, k_h, pct_ = nums(claim["text"])[:3]
    assert near(m.peak_velocity[j], v, 3) and near(abs(r - 1) * 100, pct_, 2), claim["text"]
    k_own = own_hydraulic_stiffness(rep)
    assert k_own is None or near(k_own, k_h, 3), (k_own, claim["text"])
    assert (abs(r - 1) > 0.01) == claim["text"].startswith("Even at"), (r, claim["text"])


def hw_largest(rep: Report, claim: dict) -> None:
    m = finite(rep.csv("hardware_amplitude.csv"), "spring_max_disturbance_force", "gas_max_disturbance_force",
               "gas_peak_pressure_1", "gas_peak_pressure_2")
    j = int(np.argmax(m.peak_velocity.to_numpy()))
    row = m.iloc[j]
    g, s_ = row.gas_max_disturbance_force, row.spring_max_disturbance_force
    # each chamber's rest pressure from the gas law of its sized accumulator: k_h = n p / (V0 (p0/p)^(1/n)), n = 1.4
    a = rep.csv("hardware_accumulators.csv").iloc[0]
    n = 1.4
    rest = [(a.stiffness * a[f"gas_volume_{i}"] * a[f"precharge_{i}"] ** (1 / n) / n) ** (n / (n + 1)) for i in (1, 2)]
    up = [row[f"gas_peak_pressure_{i}"] / rest[i - 1] for i in (1, 2)]
    c = 1 + int(up[1] > up[0])
    t = claim["text"]
    forces = f"({g / 1e3:.3g} against {s_ / 1e3:.3g} kN)"
    for part in (f"(v = {row.peak_velocity:.3g} m/s)", f"transmit {g / s_:.3f} times", forces,
                 f"chamber {c} reaches {row[f'gas_peak_pressure_{c}'] / 1e6:.3g} MPa",
                 f"gas is {up[c - 1] ** (1 + 1 / n):.3g} times"):
        assert part in t, (part, t)
    assert t.endswith("and a poppet closes.") == bool(row.gas_min_fluid_share <= 0), t


def supply_table(rep: Report) -> pd.DataFrame:
    s = finite(rep.csv("hardware_supply.csv"), "rise_time", "ideal_rise_time", "rest_supply_pressure",
               "min_supply_pressure")
    return s.assign(ratio=s.rise_time / s.ideal_rise_time, sag=s.rest_supply_pressure - s.min_supply_pressure)


def volume_words(v: float) -> str:
    return "without a supply accumulator" if v == 0 else f"with a {v * 1e3:g} L supply accumulator"


def hw_worst(rep: Report, claim: dict) -> None:
    s = supply_table(rep)
    w = s.iloc[int(np.argmax(s.ratio.to_numpy()))]
    t = claim["text"]
    for part in (f"configuration, {w.pump_flow / LPM:.3g} L/min {volume_words(w.supply_gas_volume)},",
                 f"rises in {w.rise_time * 1e3:.4g} ms", f"{w.ratio:.3g} times", f"{w.ideal_rise_time * 1e3:.4g} ms",
                 f"sagging by {w.sag / 1e6:.3g} MPa"):
        assert part in t, (part, t)


def hw_within(rep: Report, claim: dict) -> None:
    s = supply_table(rep)
    assert len(s) == len(rep.csv("hardware_supply.csv"))
    within = nums(claim["text"])[0] / 100
    for v, g in s.groupby("supply_gas_volume"):
        g = g.sort_values("pump_flow")
        ok = (g.ratio <= 1 + within).to_numpy()
        q = g.pump_flow.to_numpy()
        first = next((q[i] for i in range(q.size) if ok[i:].all()), None)
        words = (f"from {first / LPM:.3g} L/min on" if first is not None else "at no pump flow of the grid")
        assert f"{words} {volume_words(v)}" in claim["text"], (words, v, claim["text"])


def hw_sag(rep: Report, claim: dict) -> None:
    s = supply_table(rep)
    falls = all(np.all(np.diff(g.sort_values("supply_gas_volume").sag.to_numpy()) < 0)
                for _, g in s.groupby("pump_flow"))
    assert falls == claim["text"].startswith("At every pump flow"), claim["text"]


CHECKS = {
    "compliance.rise_trend": trend_check("rise_time", 1e3),
    "compliance.force_trend": trend_check("max_disturbance_force", 1e-3),
    "compliance.rise_trend_judged": trend_check("rise_time", 1e3),
    "compliance.force_trend_judged": trend_check("max_disturbance_force", 1e-3),
    "compliance.rise_levels_off": levels_off,
    "compliance.rise_knee_cause": knee_cause,
    "compliance.force_compliance_cause": compliance_cause,
    "compliance.stop_at_rest": stop_at_rest,
    "compliance.on_stop_step": on_stop("step"),
    "compliance.on_stop_disturbance": on_stop("disturbance"),
    "compliance.supply_passed": supply_passed,
    "compliance.force_bends": force_bends,
    "compliance.window": window,
    "compliance.verdict": verdict,
    "control.rise_pressure_compensated": better_worse("rise_time_improvement_pct"),
    "control.rise_flow_matched": better_worse("rise_time_improvement_pct"),
    "control.rise_proportional": better_worse("rise_time_improvement_pct"),
    "control.force_pressure_compensated": better_worse("force_improvement_pct"),
    "control.force_flow_matched": better_worse("force_improvement_pct"),
    "control.force_proportional": better_worse("force_improvement_pct"),
    "control.energy_range": energy_range,
    "control.energy_lap_cause": energy_lap,
    "control.paper_pressure_compensated": paper_law,
    "control.paper_flow_matched": paper_law,
    "control.pc_gain_trend": pc_gain_trend,
    "validation.compare": validation,
    "pareto.collapse": pareto_collapse,
    "pareto.gain": pareto_gain,
    "pareto.twin_cause": twin,
    "frequency.impedance": impedance,
    "frequency.map_grows": map_grows,
    "frequency.map_cause": map_cause,
    "hardware.rise_compare": hw_rise,
    "hardware.force_compare": hw_force,
    "hardware.seat_cause": hw_seat,
    "hardware.amplitude_small": hw_small,
    "hardware.amplitude_largest": hw_largest,
    "hardware.supply_worst": hw_worst,
    "hardware.supply_within": hw_within,
    "hardware.sag_trend": hw_sag,
}


@pytest.fixture
def report(report_case: str, paper_report, report_cases, page_text) -> Report:
    path = paper_report(report_case)
    return Report(path, page_text(path), *report_cases[report_case])


def test_every_shown_claim_is_true_of_the_tables(report: Report) -> None:
    shown = [c for c in report.claims if c["rendered"]]
    assert shown, "no claims recorded"
    failures = []
    for claim in shown:
        check = CHECKS.get(claim["key"])
        if check is None:
            failures.append(f"{claim['key']}: no independent check for this claim")
            continue
        try:
            check(report, claim)
        except AssertionError as exc:
            failures.append(f"{claim['key']}: {claim['text']} -- {exc}")
    assert not failures, "\n".join(failures)


def test_shown_claims_are_on_the_page_and_withheld_ones_are_not(report: Report) -> None:
    shown = {re.sub(r"\s+", " ", c["text"]) for c in report.claims if c["rendered"]}
    for text in shown:
        assert text in report.text, text
    for c in report.claims:
        text = re.sub(r"\s+", " ", c["text"])
        if not c["rendered"] and text not in shown:
            assert text not in report.text, f"withheld ({c['key']}, holds={c['holds']}) but shown: {text}"
    # one wording per sentence: a key offered several wordings shows at most one of them per offer
    assert all(c["holds"] for c in report.claims if c["rendered"])


def test_the_issue_examples_are_gone(report: Report) -> None:
    # the garbled "Monotone from ... up: rise time no, force no;" and a knee far from its explanation
    assert not re.search(r"Monotone from .* up .*: rise time (yes|no), force (yes|no)", report.text)
    assert "That knee is where" not in report.text
    assert "The time series show why" not in report.text  # a cause without a counterfactual test


# ---------------------------------------------------------------- the mechanism itself

def test_the_first_wording_that_holds_is_shown_and_every_wording_is_recorded(tmp_path: Path) -> None:
    from hydroact.report.claims import Claim, Claims

    def broken(d: dict) -> bool:
        raise KeyError("missing")

    claims = Claims()
    data = {"a": 1.0, "b": float("nan")}
    shown = claims.say(Claim("x.y", "a is larger", data, lambda d: d["a"] > 2, "a > 2"),
                       Claim("x.y", "broken", data, broken, "raises"),
                       Claim("x.y", "a is small", data, lambda d: d["a"] <= 2, "a <= 2"),
                       Claim("x.y", "also true", data, lambda d: True, "always"))
    assert shown == "a is small"
    assert [(r["text"], r["holds"], r["rendered"]) for r in claims.records] == [
        ("a is larger", False, False), ("broken", False, False), ("a is small", True, True), ("also true", True, False)]
    assert claims.say(Claim("x.z", "never", data, lambda d: False, "no")) == ""
    claims.write(tmp_path)
    back = json.loads((tmp_path / "claims.json").read_text(encoding="utf-8"))  # strict JSON: NaN as a string
    assert back[0]["data"] == {"a": 1.0, "b": "nan"} and len(back) == 5
    assert list(pd.read_csv(tmp_path / "claims.csv").rendered) == [False, False, True, False, False]


@pytest.mark.parametrize("y, words", [
    ([3.0, 2.0, 1.0], "falls from 3 ms"),
    ([1.0, 2.0, 2.0000001, 3.0], "rises from 1 ms"),
    ([2.0, 2.0005, 2.001], "stays at about 2 ms"),
    ([1.0, 3.0, 0.5], "goes from 1 ms at k = 1 N/m to 0.5 ms at k = 3 N/m, not monotonically: it peaks at 3 ms"),
    ([1.0, 3.0, 0.5, 0.8], "peaks at 3 ms at k = 2 N/m and dips to 0.5 ms at k = 3 N/m"),
    ([1.0, 0.5, 2.0, 3.0], "dips to 0.5 ms at k = 2 N/m"),
    ([1.0, 0.9, 2.0, 3.0, 2.9, 4.0], "dips to 0.9 ms at k = 2 N/m"),
])
def test_a_trend_sentence_names_the_shape_over_the_whole_range(y: list[float], words: str) -> None:
    from hydroact.report.claims import trend

    x = np.arange(1.0, len(y) + 1)
    c = trend("t", "rise time", x, np.array(y) * 1e-3, 1e3, "ms")
    assert words in c.text and c.holds(), c.text
    check_shape(c.text, x, np.array(y) * 1e-3, 1e3)  # the independent check agrees
    # the same sentence is false of the reversed data
    assert not c.predicate(dict(c.data, y=list(np.array(y[::-1]) * 1e-3)))
