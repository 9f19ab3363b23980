"""What the linear model holds of the optional hardware, and why a point inside one of its bands has no verdict.

The small-signal law of each part (see ``docs/linear.md``): a gas accumulator is its gas
spring ``k_h = n p / V_g`` behind the port's inertance and inlet resistance (a rigid wall
when pressed on its seat or stop); a relief valve is closed (no flow) below its cracking
pressure and has its characteristic's slope (through its opening lag) above it; a line is
its lumped ladder of segments; the pump, its supply and tank lines are their capacitances and
resistances; entrained air sets the fluid's effective bulk modulus at each node's pressure.
Where a part's law has a corner or a play at the point, no linear law holds for small motions
either way, and :func:`hardware_reasons` says which.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import blocks
from ..model import layout as L
from ..model.control_laws import KIND_FIXED_AREA
from ..model.hardware import node_pressures
from ..model.rhs import evaluate, valve_areas
from ..physics import effective_bulk_modulus, orifice_flow, play_engagement
from . import kernels as K

__all__ = ["hardware_contents", "hardware_reasons"]

_RELIEF_NAMES = {L.K_RELIEF1: "relief_1", L.K_RELIEF2: "relief_2", L.K_RELIEFS: "supply_relief"}
_ACC_NAMES = {1: "accumulator_1", 2: "accumulator_2", 0: "supply_accumulator"}
_CHANNELS = ("s1", "r1", "s2", "r2")


def _mpa(x: float) -> str:
    return f"{x / 1e6:.6g} MPa"


def _valve_command(t: float, y: np.ndarray, p: np.ndarray, tab: np.ndarray, t_seg: float) -> tuple[float, np.ndarray]:
    dy = np.empty(y.size)
    out = np.empty(L.N_OUTPUTS_MAX)
    evaluate(t, y, p, tab, t_seg, dy, out, True)
    return float(out[L.O_U]), dy


def hardware_reasons(t: float, y: np.ndarray, p: np.ndarray, tab: np.ndarray, t_seg: float, bands: int) -> list[str]:
    """Why a point in the hardware's bands (:func:`hydroact.linear.kernels.hardware_bands`) has no verdict.

    Parameters
    ----------
    t, t_seg : float
        Time of the point and its segment mid-time [s] (``-1`` at rest).
    y : ndarray
        Full state (SI).
    p : ndarray
        Packed parameters.
    tab : ndarray
        Command table.
    bands : int
        Band flags (:func:`hydroact.linear.kernels.regularisation_bands`).

    Returns
    -------
    list of str
        One sentence per part in a band.
    """
    out: list[str] = []
    if bands & K.BAND_RELIEF:
        for slot, node in K.RELIEF_SLOTS:
            k = int(p[slot])
            if k < 0 or not K.relief_band(y, p, k, node):
                continue
            pres = float(y[K.relief_node(p, node)])
            pc, pf, h = p[k + L.R_PC], p[k + L.R_PF], p[k + L.R_HYS]
            name = _RELIEF_NAMES[slot]
            tol = K.CORNER_BAND * (pf - pc)
            if abs(pres - pc) <= tol or abs(pres - pf) <= tol:
                where = "cracking" if abs(pres - pc) <= tol else "full-flow"
                out.append(f"{name} sits at its {where} pressure ({_mpa(pres)}): its opening's slope is one-sided "
                           "there (a rise opens it, a fall does not), so no small-signal opening is defined")
            else:
                out.append(f"{name} at {_mpa(pres)} lies inside its hysteresis band ({_mpa(pc - h)} .. {_mpa(pf)}): "
                           "any opening between its closing and opening characteristic is a rest, and a small "
                           "motion moves it one way only (its play), so no small-signal opening is defined")
    if bands & K.BAND_PLAY:
        _, dy = _valve_command(t, y, p, tab, t_seg)
        kp = int(p[L.K_PLAY_STATE])
        nch = 1 if int(p[L.K_CTRL_KIND]) == KIND_FIXED_AREA else 4
        free = [f"valve_play_{_CHANNELS[i]}" for i in range(nch)
                if play_engagement(y[L.U0 + i] - y[kp + i], dy[L.U0 + i], p[L.K_PLAY_W0 + i]) < 1.0 - K.CORNER_BAND]
        out.append(f"the valve play (servovalve.hysteresis) is not engaged ({', '.join(free)}): small motions of the "
                   "servovalve stay inside the play and move no valve area, so the loop is open for them; no "
                   "verdict on that open loop is given (motions beyond half the play width close it)")
    if bands & K.BAND_DEAD:
        u, _ = _valve_command(t, y, p, tab, t_seg)
        d = p[L.K_DEAD_BAND]
        out.append(f"the valve command u = {u:.4g} lies inside the dead band (+-{0.5 * d:.4g}, servovalve.dead_band): "
                   "small commands open no valve, so the loop is open for them; no verdict on that open loop is given")
    if bands & K.BAND_CLIPPED:
        areas = valve_areas(y, p)
        drops = K.valve_drops(y, p)
        qm = p[L.K_QMAX]
        for i, name in enumerate(("supply->1", "1->return", "supply->2", "2->return")):
            q = orifice_flow(areas[i], drops[i], p[L.K_CD], p[L.K_RHO], p[L.K_PLAM])
            if abs(q) >= qm * (1.0 - K.CORNER_BAND):
                out.append(f"the {name} valve's flow ({q * 6e4:.4g} L/min) is clipped at valves.max_flow "
                           f"({qm * 6e4:.4g} L/min): it answers no small change of opening or pressure, so the loop "
                           "has no authority over it; no verdict on that loop is given")
    if bands & K.BAND_SEAT:
        for which in (1, 2, 0):
            if K.at_seat(y, p, which):
                k = K.accumulator_slot(p, which)
                on = "seat" if abs(y[int(p[k + L.A_IX])] - p[k + L.A_MIN]) <= K.SEAT_BAND * p[k + L.A_V0] else \
                    "upper stop (max_fluid_volume)"
                out.append(f"the gas {_ACC_NAMES[which]} sits exactly on its {on}, at the precharge edge: a "
                           "pressure change one way moves gas, the other way meets the contact, so no linear law "
                           "holds")
    return out


def _relief_note(act: object, y: np.ndarray, p: np.ndarray, slot: int, node: int) -> str:
    k = int(p[slot])
    pres = float(y[K.relief_node(p, node)])
    pc, pf, tau, area = p[k + L.R_PC], p[k + L.R_PF], p[k + L.R_TAU], p[k + L.R_AREA]
    s = float(y[int(p[k + L.R_STATE])])
    name = _RELIEF_NAMES[slot]
    if pres < pc and s <= 0.0:
        return f"{name} closed ({_mpa(pres)}, below its {_mpa(pc)} cracking pressure): no flow, no slope"
    nodes = node_pressures(y, p)
    dp = pres - float(nodes[K.relief_drain(p, node)])
    q = orifice_flow(max(s, 0.0) * area, dp, p[L.K_CD], p[L.K_RHO], p[L.K_PLAM])
    full = " (fully open)" if pres >= pf else f", opening s = {s:.4g} through its {tau * 1e3:.3g} ms lag"
    slope = q / (2.0 * dp) + (q / max(s, 1e-300) / (pf - pc) if pres < pf else 0.0)
    return (f"{name} open at {_mpa(pres)}{full}: passes {q * 6e4:.4g} L/min, small-signal slope of its static "
            f"characteristic dq/dp = {slope:.4g} m^3/(s Pa)")


def hardware_contents(act: object, y: np.ndarray, p: np.ndarray, bands: int) -> list[str]:
    """What the linear model holds of each optional part present, in words (one sentence each).

    Parameters
    ----------
    act : Actuator
        The actuator.
    y : ndarray
        Full state at the point (SI).
    p : ndarray
        Packed parameters.
    bands : int
        Band flags (:func:`hydroact.linear.kernels.regularisation_bands`): a part in its band is described
        by :func:`hardware_reasons` instead.

    Returns
    -------
    list of str
    """
    if p[L.K_EXT] < 0.5:
        return []
    out: list[str] = []
    fluid = act.fluid  # type: ignore[attr-defined]
    for which, acc, node in ((1, act.accumulator_1, L.P1), (2, act.accumulator_2, L.P2),  # type: ignore[attr-defined]
                             (0, getattr(act, "supply_accumulator", None), -1)):
        if not blocks.is_gas(acc) or K.accumulator_locked(y, p, which) or K.at_seat(y, p, which):
            continue
        k = K.accumulator_slot(p, which)
        vf = float(y[int(p[k + L.A_IX])])
        vg = p[k + L.A_V0] - vf
        pres = float(y[node] if node >= 0 else y[int(p[int(p[L.K_PUMP]) + L.PU_STATE]) + 1])
        n = 1.0 if acc.thermal else acc.polytropic_exponent  # type: ignore[union-attr]
        kh = n * acc.gas_pressure(vf) / vg  # type: ignore[union-attr]
        law = (f"thermal model: isothermal k_h = p/V_g = {kh:.4g} Pa/m^3 for motions slower than its "
               f"{acc.thermal_time_constant:g} s time constant, adiabatic (x{acc.heat_capacity_ratio:g}) for faster "  # type: ignore[union-attr]
               "ones") if acc.thermal else f"k_h = n p/V_g = {kh:.4g} Pa/m^3 (C = {1.0 / kh:.4g} m^3/Pa)"  # type: ignore[union-attr]
        out.append(f"gas {_ACC_NAMES[which]} at {_mpa(pres)} off its seat (V_g = {vg * 1e6:.4g} cm^3): gas spring "
                   f"{law}, port inertance {acc.inlet_inertance:.4g} kg/m^4, inlet resistance "  # type: ignore[union-attr]
                   f"{acc.inlet_resistance:.4g} Pa s/m^3")  # type: ignore[union-attr]
    for slot, node in K.RELIEF_SLOTS:
        if int(p[slot]) >= 0 and not K.relief_band(y, p, int(p[slot]), node):
            out.append(_relief_note(act, y, p, slot, node))
    q_full = blocks.full_flow(act)  # type: ignore[arg-type]
    for i in (1, 2):
        ln = getattr(act, f"line_{i}", None)
        if ln is None:
            continue
        pm = float(np.mean([y[j] for j, nm in enumerate(blocks.layout_of(act).state_names)  # type: ignore[arg-type]
                            if nm.startswith(f"line_{i}_p")]))
        beta = _modulus(p, pm, fluid.bulk_modulus)
        f4 = ln.quarter_wave_frequency(beta, fluid.density)
        text = (f"line_{i}: {ln.segments} lumped segments of {ln.segment_length * 1e3:.4g} mm (resistance, inertance, "
                f"capacitance each); quarter-wave frequency c/(4 length) = {f4:.4g} Hz of the continuous line "
                f"(the ladder gives sin(pi/(4N))/(pi/(4N)) = {_ladder(ln.segments):.4f} of it)")
        re = ln.reynolds(q_full, fluid.kinematic_viscosity)
        if re > 2300.0:
            text += (f"; warning: Reynolds number {re:.4g} at the valve's full-open flow, above 2300: the laminar "
                     "resistance underestimates the loss (less damping than the real line)")
        out.append(text)
    pump = getattr(act, "pump", None)
    if pump is not None:
        k = int(p[L.K_PUMP])
        ipp = int(p[k + L.PU_STATE])
        out.append(f"pump-fed supply: pump node at {_mpa(y[ipp])} (delivery falls {pump.leakage_coefficient:.4g} "
                   f"m^3/(s Pa) with pressure), supply node at {_mpa(y[ipp + 1])} behind a "
                   f"{pump.line_resistance:.4g} Pa s/m^3 line; the valves of side(s) {pump.feeds} draw from it")
    tank = getattr(act, "tank", None)
    if tank is not None:
        k = int(p[L.K_TANK])
        pr = float(y[int(p[k + L.TK_STATE])])
        beta = _modulus(p, pr, fluid.bulk_modulus)
        tc = tank.line_resistance * tank.line_volume / beta
        out.append(f"tank line: return node at {_mpa(pr)}, draining through {tank.line_resistance:.4g} Pa s/m^3 "
                   f"(time constant R V/beta_e = {tc * 1e3:.4g} ms)")
    if p[L.K_AIR_X] > 0.0:
        b1, b2 = (_modulus(p, float(y[j]), fluid.bulk_modulus) for j in (L.P1, L.P2))
        out.append(f"entrained air ({p[L.K_AIR_X]:.4g} by volume at ambient): effective bulk modulus (Merritt) "
                   f"{b1 / 1e6:.5g} MPa in chamber 1, {b2 / 1e6:.5g} MPa in chamber 2 (oil alone "
                   f"{fluid.bulk_modulus / 1e6:.5g} MPa)")
    d = p[L.K_DEAD_BAND]
    if d > 0.0 and not bands & K.BAND_DEAD:
        out.append(f"valve command outside the dead band (+-{0.5 * d:.4g}): slope 1/(1 - d/2) = "
                   f"{1.0 / (1.0 - 0.5 * d):.4g} from command to valve")
    if int(p[L.K_PLAY_STATE]) >= 0 and not bands & K.BAND_PLAY:
        out.append("valve play engaged (the servovalve moving beyond half the play): the openings follow it, the "
                   "play's states (their held offset, a neutral mode) left out")
    if p[L.K_QMAX] < 1e300 and not bands & K.BAND_CLIPPED:
        out.append(f"every valve flow below valves.max_flow ({p[L.K_QMAX] * 6e4:.4g} L/min): not clipped")
    return out


def _modulus(p: np.ndarray, pres: float, beta: float) -> float:
    x = p[L.K_AIR_X]
    if x > 0.0:
        return float(effective_bulk_modulus(pres, beta, x, p[L.K_AIR_N], p[L.K_PAMB], p[L.K_PVAP]))
    return beta


def _ladder(n: int) -> float:
    z = math.pi / (4.0 * n)
    return math.sin(z) / z
