"""Hardware study: gas against spring accumulators, and a pump-fed supply against the ideal one.

Two questions the paper leaves open, because its accumulators are ideal springs and its
supply an ideal pressure source:

- :func:`accumulator_comparison` -- spring and gas accumulators of *equal small-signal
  stiffness* at the chambers' rest pressures (:meth:`~hydroact.components.GasAccumulator.equivalent_spring`:
  identical linearised dynamics), rise time and maximum disturbance force side by side over a
  range of stiffness; :func:`amplitude_sweep` -- the same pair under ever larger disturbances,
  where the gas law's stiffening (``k_h = n p / Vg`` grows as ``p^(1 + 1/n)``) and the poppet
  seat part the two.
- :func:`supply_sizing` -- the rise time with a fixed-displacement pump, its relief valve and a
  supply accumulator of several sizes against the ideal supply at the same rest pressure, and
  the supply sag the step causes.

Every table comes from simulations (:func:`hydroact.simulate_batch`); failed runs give NaN
and an ``error`` text. :func:`plot_accumulators`, :func:`plot_amplitudes` and
:func:`plot_supply` draw them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..actuator import Actuator
from ..components import Accumulator, GasAccumulator, Pump, ReliefValve
from ..experiments import Disturbance, Step
from ..metrics import max_disturbance_force, settling, step_info
from ..simulate import simulate_batch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "PRECHARGE_RATIO",
    "RELIEF_BAND",
    "VOLUMETRIC_EFFICIENCY",
    "HardwareStudy",
    "accumulator_comparison",
    "amplitude_sweep",
    "equal_stiffness_pair",
    "own_stiffness",
    "plot_accumulators",
    "plot_amplitudes",
    "plot_supply",
    "port_of",
    "rest_pressures",
    "run_study",
    "study_grids",
    "supply_sizing",
    "valve_flow",
    "with_pump",
]

#: Gas precharge over the chamber's rest pressure when the actuator has no gas accumulator to copy
#: (makers recommend 0.6 .. 0.9 of the working pressure for shock and pulsation duty).
PRECHARGE_RATIO = 0.75
#: Volumetric efficiency of an added pump at the nominal supply pressure (catalogues: 0.9 .. 0.95).
VOLUMETRIC_EFFICIENCY = 0.93
#: An added supply relief cracks this far below the supply pressure and is fully open this far above it [Pa].
RELIEF_BAND = 0.5e6
#: Polytropic exponent of an added gas accumulator: adiabatic, for the fast motions of a step or a pulse.
EXPONENT = 1.4
#: Piston area over which a hydraulic stiffness is also shown as a spring rate [m^2] (the default accumulator's).
REFERENCE_AREA = 1.0e-4
_L_PER_MIN = 1.0e-3 / 60.0


def rest_pressures(actuator: Actuator, step: Step) -> tuple[float, float]:
    """Absolute chamber pressures ``(p1, p2)`` of the rest state before ``step`` [Pa].

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    step : Step
        The experiment whose initial command sets the rest state.

    Returns
    -------
    tuple of float
    """
    from ..model.assembly import assemble

    y0 = assemble(actuator, step).y0
    return float(y0[2]), float(y0[3])


def port_of(actuator: Actuator) -> tuple[float, float, float, float]:
    """``(R, L, precharge_ratio, n)``: inlet resistance [Pa s/m^3] and inertance [kg/m^4] shared by both types.

    From the actuator's first accumulator: a gas one gives its port, exponent and its precharge
    over the chamber-1 rest pressure is left to the caller (returned as NaN); a spring one (or
    none: the default :class:`~hydroact.components.Accumulator`) gives ``b/A^2`` and ``m/A^2``,
    :data:`PRECHARGE_RATIO` and :data:`EXPONENT`.

    Parameters
    ----------
    actuator : Actuator
        The actuator.

    Returns
    -------
    tuple of float
    """
    acc = actuator.accumulator_1 or actuator.accumulator_2 or Accumulator()
    if isinstance(acc, GasAccumulator):
        return acc.inlet_resistance, acc.inlet_inertance, math.nan, acc.rest_exponent()
    a2 = acc.area * acc.area
    return acc.damping / a2, acc.mass / a2, PRECHARGE_RATIO, EXPONENT


def equal_stiffness_pair(actuator: Actuator, stiffness: float, pressures: tuple[float, float],
                         precharge_ratio: float, exponent: float = EXPONENT, inlet_resistance: float = 1.0e9,
                         inlet_inertance: float = 5.0e5) -> tuple[Actuator, Actuator]:
    """``actuator`` with spring and with gas accumulators of hydraulic stiffness ``stiffness`` at the rest pressures.

    Each chamber's gas accumulator is precharged to ``precharge_ratio`` times that chamber's
    rest pressure ``p`` and sized so that ``n p / Vg(p)`` equals ``stiffness``:
    ``V0 = n p / (stiffness (p0/p)^(1/n))``; its spring twin is
    :meth:`~hydroact.components.GasAccumulator.equivalent_spring` on :data:`REFERENCE_AREA`
    (stiffness ``A^2 k_h``, mass ``A^2 L``, damping ``A^2 R``, no seat or stops, the same rest
    fluid volume), so the two agree to first order about the rest state.

    Parameters
    ----------
    actuator : Actuator
        The base actuator (its other components are kept).
    stiffness : float
        Small-signal hydraulic stiffness ``k_h`` [Pa/m^3], > 0.
    pressures : (float, float)
        Absolute rest pressures of chambers 1 and 2 [Pa] (:func:`rest_pressures`).
    precharge_ratio : float
        Precharge over rest pressure [-], 0 < ratio < 1.
    exponent : float
        Polytropic exponent ``n`` of the gas [-], 1 .. 1.4.
    inlet_resistance, inlet_inertance : float
        Port of both types [Pa s/m^3], [kg/m^4].

    Returns
    -------
    spring, gas : Actuator
    """
    if not (stiffness > 0 and math.isfinite(stiffness)):
        raise ValueError(f"stiffness must be finite and > 0, got {stiffness!r}")
    if not 0.0 < precharge_ratio < 1.0:
        raise ValueError(f"precharge_ratio must lie in (0, 1), got {precharge_ratio!r}")
    pa = actuator.fluid.ambient_pressure
    springs, gases = [], []
    for p in pressures:
        v0 = exponent * p / (stiffness * precharge_ratio ** (1.0 / exponent))
        gas = GasAccumulator(precharge_pressure=precharge_ratio * p, gas_volume=v0, polytropic_exponent=exponent,
                             inlet_resistance=inlet_resistance, inlet_inertance=inlet_inertance)
        gases.append(gas)
        springs.append(gas.equivalent_spring(REFERENCE_AREA, p, pa))
    return (actuator.replace(accumulator_1=springs[0], accumulator_2=springs[1]),
            actuator.replace(accumulator_1=gases[0], accumulator_2=gases[1]))


def _pair_setup(actuator: Actuator, step: Step) -> tuple[tuple[float, float], float, float, float, float]:
    """Rest pressures and the port, precharge ratio and exponent the comparison uses for ``actuator``."""
    pressures = rest_pressures(actuator, step)
    r, ell, ratio, n = port_of(actuator)
    if math.isnan(ratio):  # a gas accumulator of its own: keep its precharge ratio on chamber 1
        acc = actuator.accumulator_1 or actuator.accumulator_2
        ratio = min(acc.precharge_pressure / pressures[0], 0.99)  # type: ignore[union-attr]
    return pressures, r, ell, ratio, n


def _gas_row(res: object, i: int, on: np.ndarray) -> dict[str, float]:
    """Seat and stop use of gas accumulator ``i`` over the samples ``on``: least and largest fluid volume over Vmax."""
    acc = getattr(res.actuator, f"accumulator_{i}")  # type: ignore[attr-defined]
    vf = np.asarray(res[f"xa{i}"])[on]  # type: ignore[index]
    return {f"min_fluid_share_{i}": float(vf.min() / acc.resolved_max_fluid_volume()),
            f"max_fluid_share_{i}": float(vf.max() / acc.resolved_max_fluid_volume())}


def _run_rows(acts: list[Actuator], exp: Step | Disturbance, kind: str) -> list[dict]:
    """One metric row per actuator under ``exp`` (NaN and the error for a failed run)."""
    batch = simulate_batch(acts, exp)
    rows = []
    for act, res, err in zip(acts, batch.results, batch.errors):
        row: dict = {"error": err or ""}
        if res is None:
            rows.append(dict(row, settled=False, rise_time=math.nan, overshoot=math.nan,
                             max_disturbance_force=math.nan, peak_pressure=math.nan))
            continue
        row["settled"] = settling(res).settled
        on = np.ones(res.t.size, dtype=bool)
        if kind == "step":
            si = step_info(res)
            row.update(rise_time=si.rise_time, overshoot=si.overshoot)
        else:  # pressures and seat while the pulse acts: the window of the disturbance force
            row["max_disturbance_force"] = max_disturbance_force(res)
            t0 = exp.start_time  # type: ignore[union-attr]
            on = (res.t >= t0) & (res.t <= t0 + exp.pulse_duration)  # type: ignore[union-attr]
        row["peak_pressure_1"], row["peak_pressure_2"] = (float(np.max(res[f"p{i}"][on])) for i in (1, 2))
        row["peak_pressure"] = max(row["peak_pressure_1"], row["peak_pressure_2"])
        if isinstance(act.accumulator_1, GasAccumulator) and isinstance(act.accumulator_2, GasAccumulator):
            row.update(_gas_row(res, 1, on))
            row.update(_gas_row(res, 2, on))
        if "p_supply" in res.names:
            p = np.asarray(res["p_supply"])
            row.update(rest_supply_pressure=float(p[0]), min_supply_pressure=float(p.min()),
                       supply_sag=float(p[0] - p.min()))
            if "relief_supply" in res.names:
                row["min_relief_opening"] = float(np.min(res["relief_supply"]))
        if "p_return" in res.names:  # the tank line: every relief drains into it
            row["rest_return_pressure"] = float(res["p_return"][0])
        rows.append(row)
    return rows


def accumulator_comparison(actuator: Actuator, stiffnesses: Sequence[float], step: Step | None = None,
                           disturbance: Disturbance | None = None) -> pd.DataFrame:
    """Spring and gas accumulators of equal small-signal stiffness: rise time and disturbance force.

    For each hydraulic stiffness the pair of :func:`equal_stiffness_pair` (port, precharge ratio
    and exponent from :func:`port_of`, the rest pressures of ``actuator``) runs the step and
    the disturbance.

    Columns: ``stiffness`` [Pa/m^3], ``spring_rate`` (``A^2 k_h`` on :data:`REFERENCE_AREA`)
    [N/m], ``gas_volume_1``, ``gas_volume_2`` [m^3], ``precharge_1``, ``precharge_2`` [Pa]; per
    type (prefix ``spring_`` / ``gas_``): ``rise_time`` [s], ``overshoot`` [%],
    ``max_disturbance_force`` [N], ``settled_step``, ``settled_disturbance``,
    ``peak_pressure_disturbance`` [Pa] (while the pulse acts); for the gas type also ``min_fluid_share_disturbance``
    (smallest fluid volume over ``Vmax`` of either accumulator while the pulse acts: <= 0 on the poppet seat);
    ``error``.

    Parameters
    ----------
    actuator : Actuator
        The base actuator.
    stiffnesses : sequence of float
        Hydraulic stiffnesses ``k_h`` [Pa/m^3], increasing.
    step, disturbance : Step, Disturbance, optional
        The experiments (defaults ``Step()``, ``Disturbance()``).

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    step = Step() if step is None else step
    disturbance = Disturbance() if disturbance is None else disturbance
    pressures, r, ell, ratio, n = _pair_setup(actuator, step)
    pairs = [equal_stiffness_pair(actuator, float(k), pressures, ratio, n, r, ell) for k in stiffnesses]
    acts = [a for pair in pairs for a in pair]
    srows, drows = _run_rows(acts, step, "step"), _run_rows(acts, disturbance, "disturbance")
    rows = []
    for j, k in enumerate(stiffnesses):
        gas = pairs[j][1]
        row = {"stiffness": float(k), "spring_rate": float(k) * REFERENCE_AREA ** 2,
               "gas_volume_1": gas.accumulator_1.gas_volume, "gas_volume_2": gas.accumulator_2.gas_volume,  # type: ignore[union-attr]
               "precharge_1": gas.accumulator_1.precharge_pressure,  # type: ignore[union-attr]
               "precharge_2": gas.accumulator_2.precharge_pressure}  # type: ignore[union-attr]
        errors = []
        for t, kind in enumerate(("spring", "gas")):
            s, d = srows[2 * j + t], drows[2 * j + t]
            row.update({f"{kind}_rise_time": s["rise_time"], f"{kind}_overshoot": s["overshoot"],
                        f"{kind}_max_disturbance_force": d["max_disturbance_force"],
                        f"{kind}_settled_step": s["settled"], f"{kind}_settled_disturbance": d["settled"],
                        f"{kind}_peak_pressure_disturbance": d["peak_pressure"]})
            if kind == "gas":
                row["gas_min_fluid_share_disturbance"] = min(d.get("min_fluid_share_1", math.nan),
                                                             d.get("min_fluid_share_2", math.nan))
            errors += [f"{kind} {e}" for e in (s["error"], d["error"]) if e]
        row["error"] = "; ".join(errors)
        rows.append(row)
    return pd.DataFrame(rows)


def amplitude_sweep(actuator: Actuator, stiffness: float, peak_velocities: Sequence[float],
                    step: Step | None = None, disturbance: Disturbance | None = None) -> pd.DataFrame:
    """Maximum disturbance force of the equal-stiffness spring and gas pair against the pulse's peak velocity.

    Columns: ``peak_velocity`` [m/s], ``displacement`` (the pulse's travel, ``v T/2``) [m];
    per type (``spring_`` / ``gas_``): ``max_disturbance_force`` [N], ``peak_pressure`` [Pa] (either
    chamber's, while the pulse acts), ``gas_peak_pressure_1``, ``gas_peak_pressure_2`` [Pa] and
    ``gas_peak_chamber`` (the chamber compressed furthest over its rest pressure),
    ``settled``; ``gas_min_fluid_share`` (<= 0: a poppet closed), ``gas_stiffening`` (the gas
    stiffness of that chamber at its peak pressure over that at rest, ``(p_peak/p_rest)^(1+1/n)``
    on the charge curve), ``force_ratio`` (gas over spring), ``error``.

    Parameters
    ----------
    actuator : Actuator
        The base actuator.
    stiffness : float
        Hydraulic stiffness of the pair at rest [Pa/m^3].
    peak_velocities : sequence of float
        Peak velocities of the sin^2 pulse [m/s], increasing.
    step : Step, optional
        Sets the rest state (its initial command; default ``Step()``).
    disturbance : Disturbance, optional
        The pulse's shape and timing (default ``Disturbance()``); its peak velocity is replaced.

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    step = Step() if step is None else step
    disturbance = Disturbance() if disturbance is None else disturbance
    pressures, r, ell, ratio, n = _pair_setup(actuator, step)
    spring, gas = equal_stiffness_pair(actuator, float(stiffness), pressures, ratio, n, r, ell)
    rows = []
    for v in peak_velocities:
        exp = dataclasses.replace(disturbance, peak_velocity=float(v))
        s, g = _run_rows([spring, gas], exp, "disturbance")
        # the chamber compressed furthest above its rest pressure: where the gas stiffens most
        rise = [g.get(f"peak_pressure_{i}", math.nan) / pressures[i - 1] for i in (1, 2)]
        c = 2 if rise[1] > rise[0] else 1
        rows.append({"peak_velocity": float(v), "displacement": float(v) * exp.pulse_duration / 2,
                     "spring_max_disturbance_force": s["max_disturbance_force"],
                     "gas_max_disturbance_force": g["max_disturbance_force"],
                     "spring_peak_pressure": s["peak_pressure"], "gas_peak_pressure": g["peak_pressure"],
                     "gas_peak_pressure_1": g.get("peak_pressure_1", math.nan),
                     "gas_peak_pressure_2": g.get("peak_pressure_2", math.nan), "gas_peak_chamber": c,
                     "spring_settled": s["settled"], "gas_settled": g["settled"],
                     "gas_min_fluid_share": min(g.get("min_fluid_share_1", math.nan),
                                                g.get("min_fluid_share_2", math.nan)),
                     "gas_stiffening": rise[c - 1] ** (1.0 + 1.0 / n),
                     "force_ratio": g["max_disturbance_force"] / s["max_disturbance_force"],
                     "error": "; ".join(e for e in (s["error"], g["error"]) if e)})
    return pd.DataFrame(rows)


def with_pump(actuator: Actuator, flow: float, supply_gas_volume: float) -> Actuator:
    """``actuator`` fed by a pump of ``flow``, its relief, and a supply accumulator of ``supply_gas_volume``.

    An actuator with a [pump] keeps its pump, relief and supply accumulator, with the pump's
    flow and leakage scaled to ``flow`` (the same volumetric efficiency) and the relief's rated
    flow scaled alike (the same opening at rest, so the same rest pressure); the supply
    accumulator gets ``supply_gas_volume`` (0: none). An actuator with an ideal supply gets a
    :class:`~hydroact.components.Pump` of :data:`VOLUMETRIC_EFFICIENCY` at its highest supply
    pressure ``Ps``, a relief cracking :data:`RELIEF_BAND` below ``Ps`` and fully open as far above it
    with the pump's flow, and a supply accumulator precharged to ``0.7 Ps`` (adiabatic).

    Parameters
    ----------
    actuator : Actuator
        The base actuator.
    flow : float
        Theoretical pump flow [m^3/s], > 0.
    supply_gas_volume : float
        Gas volume of the supply accumulator [m^3], >= 0 (0: none).

    Returns
    -------
    Actuator
    """
    if not (flow > 0 and math.isfinite(flow)):
        raise ValueError(f"flow must be finite and > 0, got {flow!r}")
    if not supply_gas_volume >= 0:
        raise ValueError(f"supply_gas_volume must be >= 0, got {supply_gas_volume!r}")
    s, pa = actuator.supply, actuator.fluid.ambient_pressure
    ps = max(s.supply_pressure_1, s.supply_pressure_2)
    if actuator.pump is not None:
        pump, scale = actuator.pump, flow / actuator.pump.flow
        pump = dataclasses.replace(pump, flow=flow, leakage_coefficient=pump.leakage_coefficient * scale)
        relief = actuator.supply_relief
        if relief is not None:
            relief = dataclasses.replace(relief, rated_flow=relief.rated_flow * scale)
        acc = actuator.supply_accumulator or GasAccumulator(precharge_pressure=0.7 * ps, polytropic_exponent=EXPONENT)
    else:
        pump = Pump(flow=flow, leakage_coefficient=(1.0 - VOLUMETRIC_EFFICIENCY) * flow / (ps - pa))
        relief = ReliefValve(cracking_pressure=ps - RELIEF_BAND, full_flow_pressure=ps + RELIEF_BAND, rated_flow=flow)
        acc = GasAccumulator(precharge_pressure=0.7 * ps, polytropic_exponent=EXPONENT)
    acc = None if supply_gas_volume == 0 else dataclasses.replace(acc, gas_volume=float(supply_gas_volume),
                                                                    max_fluid_volume=None)
    return actuator.replace(pump=pump, supply_relief=relief, supply_accumulator=acc)


def _ideal(actuator: Actuator, pressure: float) -> Actuator:
    """``actuator`` with an ideal supply at ``pressure`` on the side(s) its pump fed."""
    sides = actuator.pump.fed_sides() if actuator.pump is not None else (1, 2)
    supply = dataclasses.replace(actuator.supply, **{f"supply_pressure_{i}": pressure for i in sides})
    return actuator.replace(pump=None, supply_relief=None, supply_accumulator=None, supply=supply)


def supply_sizing(actuator: Actuator, flows: Sequence[float], supply_gas_volumes: Sequence[float],
                  step: Step | None = None) -> pd.DataFrame:
    """Rise time with a pump-fed supply (:func:`with_pump`) against the ideal supply at the same rest pressure.

    One row per pump flow and supply accumulator size. The ideal reference of each flow is the
    actuator with an ideal supply at that configuration's rest supply pressure (the supply
    accumulator does not change it).

    Columns: ``pump_flow`` [m^3/s], ``supply_gas_volume`` [m^3] (0: no supply accumulator),
    ``rise_time``, ``overshoot``, ``settled``, ``rest_supply_pressure``, ``min_supply_pressure``,
    ``supply_sag`` (rest minus lowest supply-node pressure in the step) [Pa],
    ``min_relief_opening`` [-] (0: the supply relief closed), ``rest_return_pressure`` [Pa] (the
    tank line's node at rest, NaN without a [tank]: the supply relief's flow at rest drains into it
    and raises it), ``ideal_rise_time`` [s],
    ``ideal_settled``, ``rise_ratio`` (``rise_time / ideal_rise_time``), ``error``.

    Parameters
    ----------
    actuator : Actuator
        The base actuator (with or without a pump).
    flows : sequence of float
        Theoretical pump flows [m^3/s].
    supply_gas_volumes : sequence of float
        Supply accumulator gas volumes [m^3] (0: none).
    step : Step, optional
        The step (default ``Step()``).

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    step = Step() if step is None else step
    cases = [(float(q), float(v)) for q in flows for v in supply_gas_volumes]
    acts = [with_pump(actuator, q, v) for q, v in cases]
    rows = _run_rows(acts, step, "step")
    rest: dict[float, float] = {}
    for (q, _), row in zip(cases, rows):
        if math.isfinite(row.get("rest_supply_pressure", math.nan)):
            rest.setdefault(q, row["rest_supply_pressure"])
    ideal_q = sorted(rest)
    ideal_rows = dict(zip(ideal_q, _run_rows([_ideal(with_pump(actuator, q, 0.0), rest[q]) for q in ideal_q],
                                             step, "step")))
    out = []
    for (q, v), row in zip(cases, rows):
        ideal = ideal_rows.get(q, {"rise_time": math.nan, "settled": False, "error": "no rest state with the pump"})
        out.append({"pump_flow": q, "supply_gas_volume": v, "rise_time": row["rise_time"],
                    "overshoot": row["overshoot"], "settled": row["settled"],
                    "rest_supply_pressure": row.get("rest_supply_pressure", math.nan),
                    "min_supply_pressure": row.get("min_supply_pressure", math.nan),
                    "supply_sag": row.get("supply_sag", math.nan),
                    "min_relief_opening": row.get("min_relief_opening", math.nan),
                    "rest_return_pressure": row.get("rest_return_pressure", math.nan),
                    "ideal_rise_time": ideal["rise_time"], "ideal_settled": ideal["settled"],
                    "rise_ratio": row["rise_time"] / ideal["rise_time"],
                    "error": "; ".join(e for e in (row["error"], ideal["error"] and f"ideal: {ideal['error']}") if e)})
    return pd.DataFrame(out)


def own_stiffness(actuator: Actuator, step: Step) -> float:
    """Small-signal hydraulic stiffness of the actuator's own chamber-1 accumulator at rest [Pa/m^3].

    A gas accumulator: :meth:`~hydroact.components.GasAccumulator.hydraulic_stiffness` at the
    rest pressure (above the precharge; on its seat the default spring's is used); a spring
    one: ``k / A^2``; none: the default :class:`~hydroact.components.Accumulator`'s.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    step : Step
        Sets the rest state.

    Returns
    -------
    float
    """
    acc = actuator.accumulator_1 or actuator.accumulator_2 or Accumulator()
    if isinstance(acc, GasAccumulator):
        p = rest_pressures(actuator, step)[0 if actuator.accumulator_1 is not None else 1]
        if p > acc.precharge_pressure:
            return acc.hydraulic_stiffness(p)
        acc = Accumulator()
    return acc.stiffness / acc.area ** 2


def valve_flow(actuator: Actuator) -> float:
    """Full-open flow of the supply->1 valve at half the supply-to-return drop [m^3/s] (the step's demand scale)."""
    from ..controllers import IndependentAreaController

    s, f, v = actuator.supply, actuator.fluid, actuator.valves
    a = (actuator.independent_valves.resolved(actuator.spool)[0]
         if isinstance(actuator.controller, IndependentAreaController) else actuator.spool.max_areas()[0])
    dp = 0.5 * (s.supply_pressure_1 - s.return_pressure_1)
    return v.discharge_coefficient * a * math.sqrt(2.0 * dp / f.density)


def study_grids(actuator: Actuator, disturbance: Disturbance, quick: bool = False) -> dict[str, np.ndarray]:
    """The grids of :func:`run_study`: stiffnesses, pulse peak velocities, pump flows, supply accumulator sizes.

    Stiffnesses ``k_h`` 1e11 .. 1e15 Pa/m^3 (0.15 L down to 0.015 cm^3 of gas at 8 MPa: the
    catalogue sizes at the soft end); peak velocities 0.03 .. 3 times the disturbance's; pump
    flows 0.2 .. 1.6 times :func:`valve_flow`; supply accumulators none, 0.075 L, 0.32 L (and
    1 L), catalogue sizes. ``quick``: fewer points.

    Parameters
    ----------
    actuator : Actuator
        The actuator (sets the pump flows).
    disturbance : Disturbance
        Its peak velocity scales the amplitude grid.
    quick : bool
        Coarser grids.

    Returns
    -------
    dict
        ``stiffnesses`` [Pa/m^3], ``peak_velocities`` [m/s], ``flows`` [m^3/s], ``volumes`` [m^3].
    """
    v, q = abs(disturbance.peak_velocity), valve_flow(actuator)
    return {"stiffnesses": np.logspace(12, 15, 4) if quick else np.logspace(11, 15, 5),
            "peak_velocities": v * np.array([0.03, 0.3, 1.0, 3.0] if quick else [0.03, 0.1, 0.3, 1.0, 3.0]),
            "flows": q * np.array([0.2, 0.4, 0.8, 1.6] if quick else [0.2, 0.4, 0.8, 1.6, 3.2]),
            "volumes": np.array([0.0, 0.075e-3, 0.32e-3] if quick else [0.0, 0.075e-3, 0.32e-3, 1.0e-3])}


@dataclasses.dataclass(frozen=True)
class HardwareStudy:
    """The three tables of :func:`run_study` and the stiffness of its amplitude sweep.

    Parameters
    ----------
    accumulators : pandas.DataFrame
        :func:`accumulator_comparison`.
    amplitudes : pandas.DataFrame
        :func:`amplitude_sweep`.
    supply : pandas.DataFrame
        :func:`supply_sizing`.
    amplitude_stiffness : float
        The hydraulic stiffness of the amplitude sweep [Pa/m^3] (:func:`own_stiffness`).
    rest_pressures : (float, float)
        The chambers' absolute rest pressures [Pa] (:func:`rest_pressures`).
    """

    accumulators: pd.DataFrame
    amplitudes: pd.DataFrame
    supply: pd.DataFrame
    amplitude_stiffness: float
    rest_pressures: tuple[float, float]

    def write(self, out: str | Path, title: str = "") -> list[Path]:
        """Write the tables as CSV and the figures as PNG into ``out`` (created); returns the files.

        Parameters
        ----------
        out : str or Path
            Output folder.
        title : str
            Prefix of the figure titles.
        """
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        files = []
        for name, df, plot, what in (
                ("hardware_accumulators", self.accumulators, plot_accumulators, "spring vs gas, equal stiffness"),
                ("hardware_amplitude", self.amplitudes, plot_amplitudes, "disturbance amplitude"),
                ("hardware_supply", self.supply, plot_supply, "pump-fed supply vs ideal")):
            df.to_csv(out / f"{name}.csv", index=False)
            plot(df, out / f"{name}.png", f"{title}: {what}" if title else what)
            files += [out / f"{name}.csv", out / f"{name}.png"]
        return files


def run_study(actuator: Actuator, step: Step | None = None, disturbance: Disturbance | None = None,
              quick: bool = False) -> HardwareStudy:
    """The whole hardware study on ``actuator`` over :func:`study_grids`.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    step, disturbance : Step, Disturbance, optional
        The experiments (defaults ``Step()``, ``Disturbance()``).
    quick : bool
        Coarser grids.

    Returns
    -------
    HardwareStudy
    """
    step = Step() if step is None else step
    disturbance = Disturbance() if disturbance is None else disturbance
    g = study_grids(actuator, disturbance, quick)
    k_own = own_stiffness(actuator, step)
    return HardwareStudy(accumulator_comparison(actuator, g["stiffnesses"], step, disturbance),
                         amplitude_sweep(actuator, k_own, g["peak_velocities"], step, disturbance),
                         supply_sizing(actuator, g["flows"], g["volumes"], step), k_own,
                         rest_pressures(actuator, step))


def _figure(ncols: int, width: float) -> tuple[Figure, np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 4.4), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, np.atleast_1d(fig.subplots(1, ncols))


def _ticks(ax: object, values: np.ndarray, fmt: str, axis: str = "x") -> None:
    """Label a log axis at the grid's own values (a narrow log range gets no unreadable minor labels)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    a = getattr(ax, f"{axis}axis")
    a.set_major_locator(FixedLocator(list(values)))
    a.set_major_formatter(lambda v, _pos: format(v, fmt))
    a.set_minor_locator(NullLocator())
    a.set_minor_formatter(NullFormatter())


def _save(fig: Figure, path: str | Path | None, title: str) -> Figure:
    if title:
        fig.suptitle(title, fontsize=11, fontweight="bold")
    if path is not None:
        fig.savefig(str(path), dpi=110, format="png")
    return fig


def plot_accumulators(df: pd.DataFrame, path: str | Path | None = None, title: str = "") -> Figure:
    """Rise time and disturbance force against the hydraulic stiffness, spring and gas side by side, and the
    trade-off curve (force against rise time, one point per stiffness) of both types.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`accumulator_comparison`.
    path : str or Path, optional
        Where to save the PNG (default: not saved).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(3, 14.5)
    k = df.stiffness.to_numpy()
    for ax, col, fac, label in ((axes[0], "rise_time", 1e3, "rise time 10-90 % [ms]"),
                                (axes[1], "max_disturbance_force", 1e-3, "max disturbance force [kN]")):
        for kind, style in (("spring", "o-"), ("gas", "s--")):
            ax.semilogx(k, df[f"{kind}_{col}"].to_numpy(dtype=float) * fac, style, ms=4,
                        label=f"{kind} accumulators")
        ax.set_xlabel("small-signal hydraulic stiffness at rest k_h [Pa/m³]")
        ax.set_ylabel(label)
    for kind, style in (("spring", "o-"), ("gas", "s--")):
        axes[2].plot(df[f"{kind}_rise_time"].to_numpy(dtype=float) * 1e3,
                     df[f"{kind}_max_disturbance_force"].to_numpy(dtype=float) * 1e-3, style, ms=4,
                     label=f"{kind} accumulators (one point per k_h)")
    axes[2].set_xlabel("rise time 10-90 % [ms]")
    axes[2].set_ylabel("max disturbance force [kN]")
    axes[2].set_title("trade-off: lower left is better", fontsize=9)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path, title)


def plot_amplitudes(df: pd.DataFrame, path: str | Path | None = None, title: str = "") -> Figure:
    """Maximum disturbance force and the gas/spring force ratio against the pulse's peak velocity.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`amplitude_sweep`.
    path : str or Path, optional
        Where to save the PNG (default: not saved).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(2, 10.5)
    v = df.peak_velocity.to_numpy()
    for kind, style in (("spring", "o-"), ("gas", "s--")):
        axes[0].loglog(v, df[f"{kind}_max_disturbance_force"].to_numpy(dtype=float) * 1e-3, style, ms=4,
                       label=f"{kind} accumulators")
    axes[0].set_ylabel("max disturbance force [kN]")
    axes[1].semilogx(v, df.force_ratio.to_numpy(dtype=float), "s-", color="C2", ms=4, label="force, gas / spring")
    axes[1].semilogx(v, df.gas_stiffening.to_numpy(dtype=float), "^:", color="C4", ms=4,
                     label="gas stiffness at peak pressure / at rest")
    axes[1].axhline(1.0, color="0.4", lw=0.8)
    axes[1].set_ylabel("ratio [-]")
    for ax in axes:
        _ticks(ax, v, ".2g")
        ax.set_xlabel("peak velocity of the disturbance pulse [m/s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path, title)


def plot_supply(df: pd.DataFrame, path: str | Path | None = None, title: str = "") -> Figure:
    """Rise time (with the ideal supply's) and supply sag against the pump flow, one line per supply accumulator.

    Parameters
    ----------
    df : pandas.DataFrame
        A table from :func:`supply_sizing`.
    path : str or Path, optional
        Where to save the PNG (default: not saved).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = _figure(2, 10.5)
    for n, (v, g) in enumerate(df.groupby("supply_gas_volume", sort=True)):
        q = g.pump_flow.to_numpy() / _L_PER_MIN
        label = "no supply accumulator" if v == 0 else f"supply accumulator {v * 1e3:g} L"
        axes[0].semilogx(q, g.rise_time.to_numpy(dtype=float) * 1e3, "o-", color=f"C{n}", ms=4, label=label)
        axes[1].semilogx(q, g.supply_sag.to_numpy(dtype=float) * 1e-6, "o-", color=f"C{n}", ms=4, label=label)
    ideal = df.drop_duplicates("pump_flow")
    axes[0].semilogx(ideal.pump_flow.to_numpy() / _L_PER_MIN, ideal.ideal_rise_time.to_numpy(dtype=float) * 1e3,
                     "k:", lw=1.6, label="ideal supply at the same rest pressure")
    axes[0].set_ylabel("rise time 10-90 % [ms]")
    axes[1].set_ylabel("supply sag in the step [MPa]")
    for ax in axes:
        _ticks(ax, np.unique(df.pump_flow.to_numpy()) / _L_PER_MIN, ".3g")
        ax.set_xlabel("pump flow [L/min]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path, title)
