"""The reference model: its own parameter set, inputs, right-hand side and outputs.

Everything is read from the public fields of :class:`hydroact.Actuator` and of the
experiment objects, and every equation is written here from docs/model.md, the
documented component laws (:mod:`reference.laws`) and the documented equations of the
hardware components (:mod:`reference.hardware`). Nothing of ``hydroact.model``,
``hydroact.physics``, ``hydroact.metrics``, ``hydroact.simulate`` or
``hydroact.solver`` is used.

The state vector is the paper's 25 states (:data:`STATE_NAMES`) followed by those of
the hardware components present (:func:`state_names`); the outputs likewise.

Readings of the hardware equations where the written contract leaves a choice:

- a gas accumulator's fluid volume ``Vf`` counts in its chamber's volume, as a spring
  accumulator's ``A_acc x_acc`` does;
- the independent-area laws see the nominal supply and return pressures (as today) and,
  with a line, the port pressure ``p_0`` (the drop the valve itself works across);
- ``valve_command`` stays the control law's saturated command ``u`` (before the dead band);
- a relief valve's nominal drain pressure (which sizes its flow area) is its side's
  ``supply.return_pressure_i`` (side 1 for the supply relief), also with a tank;
- the half line segment at a chamber has its capacitance at the chamber's pressure;
- the supply relief drains to side 1's return (or the tank line) whichever side the pump feeds;
- a thermal gas accumulator rests at wall temperature, so on the isothermal curve
  ``Vf = V0 (1 - p0/p)``; a relief valve with hysteresis rests at the opening it reached
  opening from below (any opening inside its band would hold);
- ``valve_play_*`` states exist only with ``servovalve.hysteresis > 0``; ``pressure_port_i``
  and ``flow_line_i`` only with ``line_i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hydroact.controllers import FixedAreaController, IndependentAreaController
from hydroact.experiments import Experiment

from . import hardware as hw
from .inputs import Inputs
from .laws import (
    cavitation,
    clip,
    dead_band,
    effective_bulk_modulus,
    end_stop,
    seat,
    friction,
    gas_pressure,
    modulation,
    orifice,
    play_rate,
    relief_opening,
    relief_rate,
    spool_areas,
)

#: the paper's 25 states, the first ones of every reference state vector (hydroact's names)
STATE_NAMES = hw.CORE_STATES
#: the paper's 18 outputs, the first ones of every reference output set
OUTPUT_NAMES = hw.CORE_OUTPUTS
IX = {n: i for i, n in enumerate(STATE_NAMES)}
QUADRATURES = STATE_NAMES[17:]
_VALVES = hw.CHANNELS

__all__ = ["ReferenceModel", "Inputs", "STATE_NAMES", "OUTPUT_NAMES", "IX", "QUADRATURES", "state_names",
           "output_names", "max_valve_areas"]


def _uses_spool(act: Any) -> bool:
    return isinstance(act.controller, FixedAreaController)


def state_names(act: Any) -> tuple[str, ...]:
    """Every state of ``act``'s reference model: the 25 of the paper, then the present components' ones."""
    return STATE_NAMES + hw.extra_state_names(act, _uses_spool(act))


def output_names(act: Any) -> tuple[str, ...]:
    """Every output of ``act``'s reference model: the 18 of the paper, then the present components' ones."""
    return OUTPUT_NAMES + hw.extra_output_names(act)


@dataclass(frozen=True)
class Side:
    """One chamber with its spring accumulator (area 0 = none or gas-charged) and its supply and return."""

    supply: float
    ret: float
    piston_area: float
    dead_volume: float
    capacitance: float | None
    acc_area: float
    acc_mass: float
    acc_damping: float
    acc_stiffness: float
    acc_preload: float
    acc_lo: float
    acc_hi: float
    acc_kstop: float
    acc_bstop: float


def _side(act: Any, k: int) -> Side:
    acc = act.accumulator_1 if k == 1 else act.accumulator_2
    chamber = act.chamber_1 if k == 1 else act.chamber_2
    s = act.supply
    common = dict(
        supply=s.supply_pressure_1 if k == 1 else s.supply_pressure_2,
        ret=s.return_pressure_1 if k == 1 else s.return_pressure_2,
        piston_area=act.piston.area_1 if k == 1 else act.piston.area_2,
        dead_volume=chamber.dead_volume, capacitance=chamber.capacitance,
    )
    if acc is None or hw.is_gas(acc):
        return Side(**common, acc_area=0.0, acc_mass=1.0, acc_damping=0.0, acc_stiffness=0.0, acc_preload=0.0,
                    acc_lo=-math.inf, acc_hi=math.inf, acc_kstop=0.0, acc_bstop=0.0)
    return Side(**common, acc_area=acc.area, acc_mass=acc.mass, acc_damping=acc.damping,
                acc_stiffness=acc.stiffness, acc_preload=acc.preload,
                acc_lo=-math.inf if acc.travel_min is None else acc.travel_min,
                acc_hi=math.inf if acc.travel_max is None else acc.travel_max,
                acc_kstop=acc.end_stop_stiffness, acc_bstop=acc.end_stop_damping)


def _spool_full_areas(sp: Any) -> tuple[float, float, float, float]:
    w2 = sp.area_gradient * sp.side2_gradient_ratio
    return (sp.area_gradient * (sp.max_stroke - sp.lap_supply_1), sp.area_gradient * (sp.max_stroke - sp.lap_return_1),
            w2 * (sp.max_stroke - sp.lap_supply_2), w2 * (sp.max_stroke - sp.lap_return_2))


def max_valve_areas(act: Any) -> tuple[float, float, float, float]:
    """Maximum areas (s1, r1, s2, r2) of the independent valves [m^2].

    As documented for ``IndependentValves``: an unset maximum is the fully open area of
    the matching spool edge, ``gradient * (max_stroke - lap)``, the side-2 gradient being
    ``area_gradient * side2_gradient_ratio``.
    """
    iv = act.independent_valves
    own = (iv.max_area_supply_1, iv.max_area_return_1, iv.max_area_supply_2, iv.max_area_return_2)
    return tuple(f if o is None else o for o, f in zip(own, _spool_full_areas(act.spool)))  # type: ignore[return-value]


class ReferenceModel:
    """Right-hand side and outputs of the generic actuator and its hardware under one experiment.

    The state vector holds every name of :attr:`names` (the same names as a hydroact
    result); :attr:`active` lists the states this configuration evolves.
    """

    def __init__(self, act: Any, exp: Experiment) -> None:
        if not isinstance(act.controller, (FixedAreaController, IndependentAreaController)):
            raise TypeError(f"the reference does not know the controller {type(act.controller).__name__}")
        self.act = act
        f, pi, c = act.fluid, act.piston, act.controller
        self.rho, self.beta, self.pa = f.density, f.bulk_modulus, f.ambient_pressure
        self.p_vap, self.cav_w = f.vapour_pressure, f.cavitation_width
        self.air = getattr(f, "air_fraction", 0.0)
        self.n_air = getattr(f, "air_polytropic_exponent", 1.4)
        self.s1, self.s2 = _side(act, 1), _side(act, 2)
        self.half = 0.5 * pi.stroke
        self.m_total = pi.mass + act.load.mass
        self.inputs = Inputs(exp, pi.initial_position)
        self.spool = isinstance(c, FixedAreaController)
        self.amax = max_valve_areas(act)
        sp = act.spool
        self.laps = (sp.lap_supply_1, sp.lap_return_1, sp.lap_supply_2, sp.lap_return_2)
        self.order2 = act.servovalve.order == 2
        self.law = None if self.spool else c.law.value  # type: ignore[attr-defined]
        self._hardware(act)
        self.names = state_names(act)
        self.output_names = output_names(act)
        self.ix = {n: i for i, n in enumerate(self.names)}
        self.quadratures = QUADRATURES + tuple(n for n in self.names if n in hw.EXTRA_QUADRATURES)
        self.active = self._active_states()

    def _hardware(self, act: Any) -> None:
        """The hardware components' parameters (None where absent)."""
        vl, sv = act.valves, act.servovalve
        cd, rho, pa = vl.discharge_coefficient, self.rho, self.pa
        self.cd, self.p_lam = cd, vl.laminar_pressure
        self.dead_band = getattr(sv, "dead_band", 0.0)
        self.play = hw.hysteresis_channels(act, self.spool)
        h = getattr(sv, "hysteresis", 0.0)
        self.play_width = tuple(h * (act.spool.max_stroke if self.spool else a) for a in self.amax)
        self.max_flow = getattr(vl, "max_flow", None)
        self.gas = tuple(hw.gas(a) if hw.is_gas(a) else None for a in (act.accumulator_1, act.accumulator_2))
        # the nominal drain that sizes a relief's full-open area: the tank line's pressure, else the side's return
        tk = getattr(act, "tank", None)
        drains = (self.s1.ret, self.s2.ret) if tk is None else (tk.pressure, tk.pressure)
        self.relief = tuple(None if getattr(act, f"relief_{i}", None) is None else
                            hw.relief(getattr(act, f"relief_{i}"), drains[i - 1], pa, cd, rho)
                            for i in (1, 2))
        nu = getattr(act.fluid, "kinematic_viscosity", 32e-6)
        self.line = tuple(None if getattr(act, f"line_{i}", None) is None else hw.line(getattr(act, f"line_{i}"), rho, nu)
                          for i in (1, 2))
        pm = getattr(act, "pump", None)
        sr, sa = getattr(act, "supply_relief", None), getattr(act, "supply_accumulator", None)
        if pm is None and (sr is not None or sa is not None):
            raise ValueError("the reference needs a pump for a supply relief or a supply accumulator")
        self.pump = None if pm is None else hw.pump(pm)
        self.supply_relief = None if sr is None else hw.relief(sr, drains[0], pa, cd, rho)
        self.supply_gas = None if sa is None else hw.gas(sa)
        tk = getattr(act, "tank", None)
        self.tank = None if tk is None else hw.tank(tk)

    def _active_states(self) -> list[str]:
        names = ["x", "v", "p1", "p2"]
        for k, acc in ((1, self.act.accumulator_1), (2, self.act.accumulator_2)):
            if acc is not None:
                names += [f"xa{k}", f"va{k}"]
        channels = ("s1",) if self.spool else _VALVES
        names += [f"valve_{c}" for c in channels]
        if self.order2:
            names += [f"valve_rate_{c}" for c in channels]
        names.append("integral_error")
        names += list(QUADRATURES)
        return names + list(self.names[len(STATE_NAMES):])

    # ----------------------------------------------------------------- fluid
    def capacitance(self, volume: float, p: float) -> float:
        """``V / (beta_e(p) f(p))`` of a fluid volume at ``p`` [m^3/Pa]."""
        beta = effective_bulk_modulus(p, self.beta, self.air, self.n_air, self.pa, self.p_vap)
        return volume / (beta * cavitation(p, self.p_vap, self.cav_w))

    def _segment_capacitance(self, ln: hw.LineSegments, p: float) -> float:
        """``A ls (1/beta_e(p) + 1/E_wall) / f(p)`` of one line segment [m^3/Pa]."""
        beta = effective_bulk_modulus(p, self.beta, self.air, self.n_air, self.pa, self.p_vap)
        return ln.capacitance(beta) / cavitation(p, self.p_vap, self.cav_w)

    def _orifice(self, area: float, dp: float) -> float:
        return orifice(area, dp, self.cd, self.rho, self.p_lam)

    def _gas_rates(self, g: hw.Gas, p_node: float, vf: float, q: float, theta: float | None
                   ) -> tuple[float, float, float, float]:
        """(dVf/dt, dq/dt, dtheta/dt, p_gas) of a gas accumulator on a node at ``p_node``."""
        p_gas = gas_pressure(vf, g.p0, g.v0, g.n, theta)
        stop = seat(vf, q, 0.0, g.v_max, g.k_stop, g.alpha_stop)
        dq = (p_node - p_gas - g.resistance * q + stop) / g.inertance
        dtheta = 0.0
        if theta is not None:
            dtheta = (1.0 - theta) / g.tau + (g.gamma - 1.0) * theta * q / (g.v0 - vf)  # type: ignore[operator]
        return q, dq, dtheta, p_gas

    def _relief(self, rv: hw.Relief, s: float, p: float, p_drain: float) -> tuple[float, float]:
        """(ds/dt, flow) of a relief valve at opening ``s`` on a node at ``p`` draining to ``p_drain``."""
        return (relief_rate(s, p, rv.p_crack, rv.p_full, rv.hysteresis, rv.tau),
                self._orifice(s * rv.area, p - p_drain))

    # ----------------------------------------------------------------- control
    def _independent(self, u: float, p1: float, p2: float) -> tuple[float, float, float, float]:
        """Area commands (s1, r1, s2, r2) of the documented independent-area laws."""
        ctrl, s1, s2, amax = self.act.controller, self.s1, self.s2, self.amax
        lim = ctrl.ratio_limit  # type: ignore[attr-defined]
        if u >= 0.0:  # extend: supply 1 -> chamber 1, chamber 2 -> return 2
            dps, dpr, r = s1.supply - p1, p2 - s2.ret, s2.piston_area / s1.piston_area
            dp0 = ctrl.nominal_drop_fraction * (s1.supply - s2.ret)  # type: ignore[attr-defined]
            ms, mr = amax[0], amax[3]
        else:
            dps, dpr, r = s2.supply - p2, p1 - s1.ret, s1.piston_area / s2.piston_area
            dp0 = ctrl.nominal_drop_fraction * (s2.supply - s1.ret)  # type: ignore[attr-defined]
            ms, mr = amax[2], amax[1]
        mag = abs(u)
        if self.law == "pressure_compensated":
            a_s = mag * ms * modulation(dp0, dps, lim)
            a_r = mag * ms * r * modulation(dp0, dpr, lim)
        elif self.law == "flow_matched":
            a_s = mag * ms
            a_r = a_s * r * modulation(dps, dpr, lim)
        else:
            a_s, a_r = mag * ms, mag * mr
        a_s, a_r = min(a_s, ms), min(a_r, mr)
        return (a_s, 0.0, 0.0, a_r) if u >= 0.0 else (0.0, a_r, a_s, 0.0)

    def _controller(self, t: float, k: int, y: list[float], f_load: float, f_hyd: float, port: list[float],
                    commands: tuple[float, float] | None, dy: list[float]) -> tuple[float, float, float, tuple]:
        """Integrator rate into ``dy``; returns (x_d, F_d, u, valve commands)."""
        ctrl = self.act.controller
        x_d, f_d = self.inputs.commands(t, k) if commands is None else commands
        e, z = x_d - y[0], y[16]
        u_raw = (ctrl.kp * e + ctrl.ki * z - ctrl.kd * y[1] + ctrl.force_gain * (f_d - f_load)
                 - ctrl.pressure_gain * f_hyd / self.s1.piston_area)
        u = clip(u_raw, -1.0, 1.0)
        held = (u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0)  # conditional integration
        held |= (z >= ctrl.integral_limit and e > 0.0) or (z <= -ctrl.integral_limit and e < 0.0)
        dy[16] = 0.0 if held else e
        ud = dead_band(u, self.dead_band)
        cmds = (ud * self.act.spool.max_stroke,) if self.spool else self._independent(ud, port[0], port[1])
        return x_d, f_d, u, cmds

    def _valves(self, y: list[float], cmds: tuple, dy: list[float]) -> list[float]:
        """Servovalve and play-operator rates into ``dy``; returns the openings that set the areas."""
        sv = self.act.servovalve
        for i, c in enumerate(cmds):
            if self.order2:
                wn = sv.natural_frequency
                dy[8 + i] = y[12 + i]
                dy[12 + i] = wn * wn * (c - y[8 + i]) - 2.0 * sv.damping_ratio * wn * y[12 + i]
            else:
                dy[8 + i] = (c - y[8 + i]) / sv.time_constant
        openings = [y[8 + i] for i in range(len(cmds))]
        for ch in self.play:
            i, j = _VALVES.index(ch), self.ix[f"valve_play_{ch}"]
            dy[j] = play_rate(y[8 + i], y[j], dy[8 + i], self.play_width[i])
            openings[i] = y[j]
        return openings

    # ----------------------------------------------------------------- the model
    def evaluate(self, t: float, y: list[float], k: int, prescribed: bool, commands: tuple[float, float] | None = None
                 ) -> tuple[list[float], dict[str, float]]:
        """State derivative (full layout of :attr:`names`) and outputs at ``t`` in segment ``k``.

        ``commands`` overrides the experiment's (the steady start uses the initial ones);
        ``prescribed`` switches the imposed load motion on.
        """
        act, s1, s2, ix = self.act, self.s1, self.s2, self.ix
        pi, pa = act.piston, self.pa
        x, v, p1, p2 = y[0], y[1], y[2], y[3]
        dy = [0.0] * len(self.names)

        # the nodes the valves see: supply (pump-fed or constant), return (tank line or constant), port
        p_sup = [s1.supply, s2.supply]
        if self.pump is not None:
            for i in self.pump.fed:
                p_sup[i] = y[ix["p_supply"]]
        p_ret = [s1.ret, s2.ret] if self.tank is None else [y[ix["p_return"]]] * 2
        port = [p1 if self.line[0] is None else y[ix["line_1_p0"]], p2 if self.line[1] is None else y[ix["line_2_p0"]]]

        # piston and load
        f_hyd = (p1 - pa) * s1.piston_area - (p2 - pa) * s2.piston_area
        f_fric = friction(v, pi.viscous_friction, pi.coulomb_friction, pi.stribeck_friction, pi.stribeck_velocity,
                          pi.friction_velocity)
        f_stop = end_stop(x, v, -self.half, self.half, pi.end_stop_stiffness, pi.end_stop_damping)
        if prescribed:
            acc = self.inputs.acceleration(t)
        else:
            ld = act.load
            acc = (f_hyd - f_fric + f_stop - ld.damping * v - ld.stiffness * x + pi.external_force) / self.m_total
        f_load = f_hyd - f_fric + f_stop - pi.mass * acc
        dy[0], dy[1] = v, acc

        # controller, servovalves, play, valve openings (+ the parallel leakage path of every valve)
        x_d, f_d, u, cmds = self._controller(t, k, y, f_load, f_hyd, port, commands, dy)
        openings = self._valves(y, cmds, dy)
        if self.spool:
            sp = act.spool
            areas = spool_areas(openings[0], sp.max_stroke, sp.area_gradient,
                                sp.area_gradient * sp.side2_gradient_ratio, self.laps)
        else:
            areas = tuple(clip(openings[i], 0.0, self.amax[i]) for i in range(4))
        a_s1, a_r1, a_s2, a_r2 = (a + act.valves.leakage_area for a in areas)
        drops = (p_sup[0] - port[0], port[0] - p_ret[0], p_sup[1] - port[1], port[1] - p_ret[1])
        flows = [self._orifice(a, dp) for a, dp in zip((a_s1, a_r1, a_s2, a_r2), drops)]
        if self.max_flow is not None:
            flows = [clip(q, -self.max_flow, self.max_flow) for q in flows]
        q_s1, q_r1, q_s2, q_r2 = flows
        q_leak = pi.leakage_coefficient * (p1 - p2)
        out: dict[str, float] = {}

        # chamber relief valves
        q_rel = [0.0, 0.0]
        for i, pres in ((0, p1), (1, p2)):
            rv = self.relief[i]
            if rv is not None:
                j = ix[f"relief_{i + 1}"]
                dy[j], q_rel[i] = self._relief(rv, y[j], pres, p_ret[i])
                dy[ix[f"energy_relief_{i + 1}"]] = (pres - p_ret[i]) * q_rel[i]
                out[f"flow_relief_{i + 1}"] = q_rel[i]

        # accumulators: spring (x_acc, v_acc) or gas (Vf, q) in the slots xa_i, va_i
        acc_in, acc_vol = [0.0, 0.0], [0.0, 0.0]
        for i, side, pres in ((0, s1, p1), (1, s2, p2)):
            xa, va, ia = y[4 + 2 * i], y[5 + 2 * i], 4 + 2 * i
            g = self.gas[i]
            if g is not None:
                it = ix.get(f"theta_accumulator_{i + 1}")
                dy[ia], dy[ia + 1], dth, p_gas = self._gas_rates(g, pres, xa, va, None if it is None else y[it])
                if it is not None:
                    dy[it] = dth
                acc_in[i], acc_vol[i] = va, xa
                out[f"gas_pressure_{i + 1}"] = p_gas
            elif side.acc_area > 0.0:
                force = ((pres - pa) * side.acc_area - side.acc_stiffness * xa - side.acc_damping * va
                         - side.acc_preload + end_stop(xa, va, side.acc_lo, side.acc_hi, side.acc_kstop,
                                                       side.acc_bstop))
                dy[ia], dy[ia + 1] = va, force / side.acc_mass
                acc_in[i], acc_vol[i] = side.acc_area * va, side.acc_area * xa

        # lines: node 0 at the valve port (half a segment), node N is the chamber (the other half)
        q_valves = (q_s1 - q_r1, q_s2 - q_r2)
        q_chamber, cap_extra = list(q_valves), [0.0, 0.0]
        for i, pres in ((0, p1), (1, p2)):
            ln = self.line[i]
            if ln is None:
                continue
            b0 = ix[f"line_{i + 1}_p0"]
            bq = b0 + ln.n
            nodes = [y[b0 + j] for j in range(ln.n)] + [pres]
            for j in range(ln.n):
                cs = self._segment_capacitance(ln, nodes[j])
                inflow = q_valves[i] if j == 0 else y[bq + j - 1]
                dy[b0 + j] = (inflow - y[bq + j]) / (0.5 * cs if j == 0 else cs)
                dy[bq + j] = (nodes[j] - nodes[j + 1] - ln.resistance * y[bq + j]) / ln.inertance
            q_chamber[i] = y[bq + ln.n - 1]
            cap_extra[i] = 0.5 * self._segment_capacitance(ln, pres)
            out[f"flow_line_{i + 1}"] = q_chamber[i]

        # chambers: C dp/dt = net inflow, C = V/(beta_e(p) f(p)) or C_F/f(p), + half a line segment
        for i, side, pres, sign, q_lk in ((0, s1, p1, 1.0, -q_leak), (1, s2, p2, -1.0, q_leak)):
            if side.capacitance is not None:
                cap = side.capacitance / cavitation(pres, self.p_vap, self.cav_w)
            else:
                cap = self.capacitance(side.dead_volume + side.piston_area * (self.half + sign * x) + acc_vol[i], pres)
            dy[2 + i] = ((q_chamber[i] + q_lk - sign * side.piston_area * v - acc_in[i] - q_rel[i])
                         / (cap + cap_extra[i]))

        q_srel = 0.0 if self.pump is None else self.supply_rates(y, p_ret, (q_s1, q_s2), dy, out)
        if self.tank is not None:
            tk, pr = self.tank, y[ix["p_return"]]
            dy[ix["p_return"]] = ((q_r1 + q_r2 + q_rel[0] + q_rel[1] + q_srel - (pr - tk.pressure) / tk.resistance)
                                  / self.capacitance(tk.volume, pr))

        # quadratures
        power = (p_sup[0] - pa) * q_s1 + (p_sup[1] - pa) * q_s2
        dy[17], dy[18], dy[19] = q_valves[0], q_valves[1], q_leak
        dy[20] = power
        dy[21], dy[22], dy[23], dy[24] = (dp * q for dp, q in zip(drops, flows))

        out.update({
            "x_command": x_d, "force_command": f_d, "valve_command": u,
            "area_s1": a_s1, "area_r1": a_r1, "area_s2": a_s2, "area_r2": a_r2,
            "flow_s1": q_s1, "flow_r1": q_r1, "flow_s2": q_s2, "flow_r2": q_r2, "flow_leak": q_leak,
            "force_actuator": f_hyd, "force_load": f_load, "force_friction": f_fric, "acceleration": acc,
            "load_pressure": f_hyd / s1.piston_area, "power_supply": power,
        })
        for i in (0, 1):
            if self.line[i] is not None:
                out[f"pressure_port_{i + 1}"] = port[i]
        return dy, out

    def supply_rates(self, y: list[float], p_ret: list[float], q_supply_valves: tuple[float, float], dy: list[float],
                out: dict[str, float]) -> float:
        """Pump, supply line, supply relief and supply accumulator rates into ``dy``; returns the relief's flow.

        ``p_ret`` are the pressures the sides drain to (the supply relief drains to side 1's),
        ``q_supply_valves`` the flows (s1, s2) the supply valves draw (only the fed sides' count);
        outputs go into ``out``. Public so that the supply can be studied under a given draw.
        """
        pm = self.pump
        if pm is None:
            return 0.0
        ix, pa = self.ix, self.pa
        pp, ps = y[ix["p_pump"]], y[ix["p_supply"]]
        q_pump = pm.flow - pm.leakage * (pp - pa)
        q_line = (pp - ps) / pm.resistance
        q_srel = q_acc = 0.0
        if self.supply_relief is not None:
            j = ix["relief_supply"]
            dy[j], q_srel = self._relief(self.supply_relief, y[j], pp, p_ret[0])
            dy[ix["energy_relief_supply"]] = (pp - p_ret[0]) * q_srel
            out["flow_relief_supply"] = q_srel
        g = self.supply_gas
        if g is not None:
            iv, iq, it = ix["volume_supply_accumulator"], ix["flow_supply_accumulator"], ix.get("theta_supply_accumulator")
            dy[iv], dy[iq], dth, p_gas = self._gas_rates(g, ps, y[iv], y[iq], None if it is None else y[it])
            if it is not None:
                dy[it] = dth
            q_acc = y[iq]
            out["gas_pressure_supply"] = p_gas
        drawn = sum(q_supply_valves[i] for i in pm.fed)
        dy[ix["p_pump"]] = (q_pump - q_srel - q_line) / self.capacitance(pm.volume_pump, pp)
        dy[ix["p_supply"]] = (q_line - drawn - q_acc) / self.capacitance(pm.volume_supply, ps)
        dy[ix["energy_pump"]] = (pp - pa) * pm.flow
        out["flow_pump"] = q_pump
        return q_srel

    # ----------------------------------------------------------------- rest
    def rest_rates(self, y: list[float], commands: tuple[float, float]) -> list[float]:
        """The right-hand side whose zero is the rest state: ``evaluate``'s, with the rows of the
        states that hold anywhere inside a play band fixed at the band's documented point.

        A relief valve rests at the opening it reached opening from below (``ds/dt = (s_up - s)/tau``:
        with hysteresis any opening inside the band holds); a valve play operator rests centred on
        its valve (``y = u``, at the rate of a change over a millisecond).
        """
        dy, _ = self.evaluate(-1.0, y, 0, prescribed=False, commands=commands)
        ix = self.ix
        for name, rv, p in (("relief_1", self.relief[0], y[2]), ("relief_2", self.relief[1], y[3]),
                            ("relief_supply", self.supply_relief, y[ix["p_pump"]] if self.pump else 0.0)):
            if rv is not None:
                dy[ix[name]] = (relief_opening(p, rv.p_crack, rv.p_full) - y[ix[name]]) / rv.tau
        for ch in self.play:
            j = ix[f"valve_play_{ch}"]
            dy[j] = (y[8 + _VALVES.index(ch)] - y[j]) / 1e-3
        return dy

    # ----------------------------------------------------------------- sizes
    def flow_scale(self) -> float:
        """A valve's full-open flow at the largest supply-return drop [m^3/s] (the size of any flow state)."""
        s1, s2 = self.s1, self.s2
        dp = max(s1.supply, s2.supply) - min(s1.ret, s2.ret)
        a = max(max(self.amax), max(_spool_full_areas(self.act.spool)))
        return self.act.valves.discharge_coefficient * a * math.sqrt(2.0 * dp / self.rho)

    def scales(self) -> dict[str, float]:
        """Typical magnitude of each state (absolute tolerances are ``rtol`` times these)."""
        act = self.act
        sc = dict.fromkeys(self.names, 1.0)
        sc.update(x=0.01, v=0.1, p1=1e6, p2=1e6, integral_error=1e-3)
        p_top = max(self.s1.supply, self.s2.supply)
        q_ref = self.flow_scale()
        for k, side in ((1, self.s1), (2, self.s2)):
            if self.gas[k - 1] is not None:
                sc[f"xa{k}"], sc[f"va{k}"] = _gas_range(self.gas[k - 1], p_top), q_ref
            elif side.acc_area > 0.0:
                xs = (p_top - self.pa) * side.acc_area / side.acc_stiffness
                sc[f"xa{k}"] = xs
                sc[f"va{k}"] = xs * math.sqrt(side.acc_stiffness / side.acc_mass)
        u = act.spool.max_stroke if self.spool else max(self.amax)
        wn = act.servovalve.natural_frequency
        for c in _VALVES:
            sc[f"valve_{c}"] = sc[f"valve_play_{c}"] = u
            sc[f"valve_rate_{c}"] = u * wn
        for n in ("volume_in_1", "volume_in_2", "volume_leak"):
            sc[n] = 1e-6
        for n in self.names[len(STATE_NAMES):]:
            if n.startswith("theta_"):
                sc[n] = 0.1
            elif n.startswith("line_"):
                sc[n] = 1e6 if n.split("_")[2].startswith("p") else q_ref
            elif n in ("p_pump", "p_supply", "p_return"):
                sc[n] = 1e6
            elif n == "flow_supply_accumulator":
                sc[n] = q_ref
        if self.supply_gas is not None:
            top = p_top if self.supply_relief is None else max(p_top, self.supply_relief.p_full)
            sc["volume_supply_accumulator"] = _gas_range(self.supply_gas, top)
        return {n: sc[n] for n in self.names}


def _gas_range(g: hw.Gas, p_top: float) -> float:
    """Fluid volume a gas accumulator takes in from precharge to ``p_top`` (isothermal), at least 1 % of V0."""
    return max(g.v0 * (1.0 - g.p0 / p_top) if p_top > g.p0 else 0.0, 0.01 * g.v0)
