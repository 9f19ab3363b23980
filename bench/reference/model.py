"""The reference model: its own parameter set, inputs, right-hand side and outputs.

Everything is read from the public fields of :class:`hydroact.Actuator` and of the
experiment objects, and every equation is written here from docs/model.md and the
documented component laws (:mod:`reference.laws`). Nothing of ``hydroact.model``,
``hydroact.physics``, ``hydroact.metrics``, ``hydroact.simulate`` or
``hydroact.solver`` is used.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from hydroact.actuator import Actuator
from hydroact.controllers import FixedAreaController, IndependentAreaController
from hydroact.experiments import CommandSeries, Disturbance, Experiment, SquareWave, Step

from .laws import cavitation, clip, end_stop, friction, modulation, orifice, spool_areas

#: the public signal names of a hydroact result (the reference's state vector uses the same names)
STATE_NAMES = (
    "x", "v", "p1", "p2", "xa1", "va1", "xa2", "va2",
    "valve_s1", "valve_r1", "valve_s2", "valve_r2",
    "valve_rate_s1", "valve_rate_r1", "valve_rate_s2", "valve_rate_r2",
    "integral_error", "volume_in_1", "volume_in_2", "volume_leak",
    "energy_supply", "energy_throttle_s1", "energy_throttle_r1", "energy_throttle_s2", "energy_throttle_r2",
)
OUTPUT_NAMES = (
    "x_command", "force_command", "valve_command", "area_s1", "area_r1", "area_s2", "area_r2",
    "flow_s1", "flow_r1", "flow_s2", "flow_r2", "flow_leak", "force_actuator", "force_load",
    "force_friction", "acceleration", "load_pressure", "power_supply",
)
IX = {n: i for i, n in enumerate(STATE_NAMES)}
QUADRATURES = STATE_NAMES[17:]
_VALVES = ("s1", "r1", "s2", "r2")


@dataclass(frozen=True)
class Side:
    """One chamber with its accumulator (area 0 = rigid wall) and its supply and return."""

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


def _side(act: Actuator, k: int) -> Side:
    acc = act.accumulator_1 if k == 1 else act.accumulator_2
    chamber = act.chamber_1 if k == 1 else act.chamber_2
    s = act.supply
    common = dict(
        supply=s.supply_pressure_1 if k == 1 else s.supply_pressure_2,
        ret=s.return_pressure_1 if k == 1 else s.return_pressure_2,
        piston_area=act.piston.area_1 if k == 1 else act.piston.area_2,
        dead_volume=chamber.dead_volume, capacitance=chamber.capacitance,
    )
    if acc is None:
        return Side(**common, acc_area=0.0, acc_mass=1.0, acc_damping=0.0, acc_stiffness=0.0, acc_preload=0.0,
                    acc_lo=-math.inf, acc_hi=math.inf, acc_kstop=0.0, acc_bstop=0.0)
    return Side(**common, acc_area=acc.area, acc_mass=acc.mass, acc_damping=acc.damping,
                acc_stiffness=acc.stiffness, acc_preload=acc.preload,
                acc_lo=-math.inf if acc.travel_min is None else acc.travel_min,
                acc_hi=math.inf if acc.travel_max is None else acc.travel_max,
                acc_kstop=acc.end_stop_stiffness, acc_bstop=acc.end_stop_damping)


def max_valve_areas(act: Actuator) -> tuple[float, float, float, float]:
    """Maximum areas (s1, r1, s2, r2) of the independent valves [m^2].

    As documented for ``IndependentValves``: an unset maximum is the fully open area of
    the matching spool edge, ``gradient * (max_stroke - lap)``, the side-2 gradient being
    ``area_gradient * side2_gradient_ratio``.
    """
    sp, iv = act.spool, act.independent_valves
    w2 = sp.area_gradient * sp.side2_gradient_ratio
    full = (sp.area_gradient * (sp.max_stroke - sp.lap_supply_1), sp.area_gradient * (sp.max_stroke - sp.lap_return_1),
            w2 * (sp.max_stroke - sp.lap_supply_2), w2 * (sp.max_stroke - sp.lap_return_2))
    own = (iv.max_area_supply_1, iv.max_area_return_1, iv.max_area_supply_2, iv.max_area_return_2)
    return tuple(f if o is None else o for o, f in zip(own, full))  # type: ignore[return-value]


class Inputs:
    """Position and force commands and the prescribed load motion of an experiment.

    ``bounds`` are the integration segments' edges: every time at which a command
    or the imposed motion switches. Inside a segment piecewise-constant commands are
    constant; an output at a switching time belongs to the segment that starts there.
    """

    def __init__(self, exp: Experiment, x0: float) -> None:
        self.exp = exp
        self.x0 = x0
        dur = exp.duration
        self.linear = isinstance(exp, CommandSeries) and exp.interpolation == "linear"
        self.prescribed = isinstance(exp, Disturbance)
        if isinstance(exp, Step):
            switches = [exp.start_time]
        elif isinstance(exp, SquareWave):
            half = 0.5 / exp.frequency
            switches = [k * half for k in range(1, int(dur / half) + 2)]
        elif isinstance(exp, Disturbance):
            switches = [exp.start_time, exp.start_time + exp.pulse_duration]
        elif isinstance(exp, CommandSeries):
            switches = list(exp.time[1:])  # kinks of a linear series too: integrate across them exactly
        elif type(exp) is Experiment:
            switches = []
        else:
            raise TypeError(f"the reference does not know the experiment {type(exp).__name__}")
        self.bounds = [0.0] + sorted({b for b in switches if 0.0 < b < dur}) + [dur]

    def initial(self) -> tuple[float, float]:
        """Commands held before t = 0 (the steady start)."""
        exp = self.exp
        if isinstance(exp, CommandSeries):
            return float(exp.position[0]), float(exp.force[0]) if exp.force is not None else 0.0
        return self.x0, 0.0

    def segment(self, t: float) -> int:
        """Index of the segment ``bounds[k] <= t < bounds[k + 1]`` (the last one includes its end)."""
        return min(max(bisect.bisect_right(self.bounds, t) - 1, 0), len(self.bounds) - 2)

    def commands(self, t: float, k: int) -> tuple[float, float]:
        """Position and force commands at ``t`` inside segment ``k`` [m, N]."""
        exp = self.exp
        tk = self.bounds[k]  # piecewise-constant commands: the value from the segment's start on
        if isinstance(exp, Step):
            return (self.x0 + exp.amplitude if tk >= exp.start_time else self.x0), 0.0
        if isinstance(exp, SquareWave):
            n = int(math.floor(tk * 2.0 * exp.frequency + 1e-9))
            return (self.x0 + exp.amplitude if n % 2 == 0 else self.x0), 0.0
        if isinstance(exp, CommandSeries):
            ts, xs = exp.time, exp.position
            fs = exp.force if exp.force is not None else (0.0,) * len(ts)
            tq = t if self.linear else tk
            if tq <= ts[0]:
                return float(xs[0]), float(fs[0])
            if tq >= ts[-1]:
                return float(xs[-1]), float(fs[-1])
            i = bisect.bisect_right(ts, tq) - 1
            if not self.linear:
                return float(xs[i]), float(fs[i])
            w = (tq - ts[i]) / (ts[i + 1] - ts[i])
            return xs[i] + w * (xs[i + 1] - xs[i]), fs[i] + w * (fs[i + 1] - fs[i])
        return self.x0, 0.0

    def acceleration(self, t: float) -> float:
        """d/dt of the imposed ``v = V sin^2(pi (t - t0)/T)`` on ``[t0, t0 + T]`` [m/s^2]."""
        exp = self.exp
        t0, dur = exp.start_time, exp.pulse_duration
        if t <= t0 or t >= t0 + dur:
            return 0.0
        return exp.peak_velocity * math.pi / dur * math.sin(2.0 * math.pi * (t - t0) / dur)


class ReferenceModel:
    """Right-hand side and outputs of the generic actuator under one experiment.

    The state vector holds every name of :data:`STATE_NAMES` (the same names as a
    hydroact result); :attr:`active` lists the states this configuration evolves.
    """

    def __init__(self, act: Actuator, exp: Experiment) -> None:
        if not isinstance(act.controller, (FixedAreaController, IndependentAreaController)):
            raise TypeError(f"the reference does not know the controller {type(act.controller).__name__}")
        self.act = act
        f, pi, c = act.fluid, act.piston, act.controller
        self.rho, self.beta, self.pa = f.density, f.bulk_modulus, f.ambient_pressure
        self.p_vap, self.cav_w = f.vapour_pressure, f.cavitation_width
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
        self.active = self._active_states()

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
        return names + list(QUADRATURES)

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

    # ----------------------------------------------------------------- the model
    def evaluate(self, t: float, y: list[float], k: int, prescribed: bool, commands: tuple[float, float] | None = None
                 ) -> tuple[list[float], dict[str, float]]:
        """State derivative (full layout) and outputs at ``t`` in segment ``k``.

        ``commands`` overrides the experiment's (the steady start uses the initial ones);
        ``prescribed`` switches the imposed load motion on.
        """
        act, s1, s2 = self.act, self.s1, self.s2
        pi, pa = act.piston, self.pa
        x, v, p1, p2 = y[0], y[1], y[2], y[3]
        xa1, va1, xa2, va2 = y[4], y[5], y[6], y[7]

        # valve openings (+ the parallel leakage path of every valve)
        if self.spool:
            sp = act.spool
            areas = spool_areas(y[8], sp.max_stroke, sp.area_gradient, sp.area_gradient * sp.side2_gradient_ratio,
                                self.laps)
        else:
            areas = tuple(clip(y[8 + i], 0.0, self.amax[i]) for i in range(4))
        leak = act.valves.leakage_area
        a_s1, a_r1, a_s2, a_r2 = (a + leak for a in areas)
        vl = act.valves
        drops = (s1.supply - p1, p1 - s1.ret, s2.supply - p2, p2 - s2.ret)
        q_s1, q_r1, q_s2, q_r2 = (orifice(a, dp, vl.discharge_coefficient, self.rho, vl.laminar_pressure)
                                  for a, dp in zip((a_s1, a_r1, a_s2, a_r2), drops))
        q_leak = pi.leakage_coefficient * (p1 - p2)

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

        # chambers: C dp/dt = net inflow, C = V/(beta f(p)) or C_F/f(p)
        dy = [0.0] * len(STATE_NAMES)
        for side, pres, xa, va, sign, q_in, q_out, q_lk, ip in (
            (s1, p1, xa1, va1, 1.0, q_s1, q_r1, -q_leak, 2),
            (s2, p2, xa2, va2, -1.0, q_s2, q_r2, q_leak, 3),
        ):
            vol = side.dead_volume + side.piston_area * (self.half + sign * x) + side.acc_area * xa
            cap = side.capacitance if side.capacitance is not None else vol / self.beta
            cap /= cavitation(pres, self.p_vap, self.cav_w)
            dy[ip] = (q_in - q_out + q_lk - sign * side.piston_area * v - side.acc_area * va) / cap
        dy[0], dy[1] = v, acc
        for side, pres, xa, va, ix in ((s1, p1, xa1, va1, 4), (s2, p2, xa2, va2, 6)):
            if side.acc_area > 0.0:
                force = ((pres - pa) * side.acc_area - side.acc_stiffness * xa - side.acc_damping * va
                         - side.acc_preload + end_stop(xa, va, side.acc_lo, side.acc_hi, side.acc_kstop,
                                                       side.acc_bstop))
                dy[ix], dy[ix + 1] = va, force / side.acc_mass

        # controller: u = kp e + ki z - kd v + kf (F_d - F_L) - kpp p_L, p_L = F_hyd / A1
        ctrl = act.controller
        x_d, f_d = self.inputs.commands(t, k) if commands is None else commands
        e, z = x_d - x, y[16]
        u_raw = (ctrl.kp * e + ctrl.ki * z - ctrl.kd * v + ctrl.force_gain * (f_d - f_load)
                 - ctrl.pressure_gain * f_hyd / s1.piston_area)
        u = clip(u_raw, -1.0, 1.0)
        held = (u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0)  # conditional integration
        held |= (z >= ctrl.integral_limit and e > 0.0) or (z <= -ctrl.integral_limit and e < 0.0)
        dy[16] = 0.0 if held else e
        cmds = (u * act.spool.max_stroke,) if self.spool else self._independent(u, p1, p2)
        sv = act.servovalve
        for i, c in enumerate(cmds):
            if self.order2:
                wn = sv.natural_frequency
                dy[8 + i] = y[12 + i]
                dy[12 + i] = wn * wn * (c - y[8 + i]) - 2.0 * sv.damping_ratio * wn * y[12 + i]
            else:
                dy[8 + i] = (c - y[8 + i]) / sv.time_constant

        # quadratures
        power = (s1.supply - pa) * q_s1 + (s2.supply - pa) * q_s2
        dy[17], dy[18], dy[19] = q_s1 - q_r1, q_s2 - q_r2, q_leak
        dy[20] = power
        dy[21], dy[22], dy[23], dy[24] = (dp * q for dp, q in zip(drops, (q_s1, q_r1, q_s2, q_r2)))

        out = {
            "x_command": x_d, "force_command": f_d, "valve_command": u,
            "area_s1": a_s1, "area_r1": a_r1, "area_s2": a_s2, "area_r2": a_r2,
            "flow_s1": q_s1, "flow_r1": q_r1, "flow_s2": q_s2, "flow_r2": q_r2, "flow_leak": q_leak,
            "force_actuator": f_hyd, "force_load": f_load, "force_friction": f_fric, "acceleration": acc,
            "load_pressure": f_hyd / s1.piston_area, "power_supply": power,
        }
        return dy, out

    def scales(self) -> dict[str, float]:
        """Typical magnitude of each state (absolute tolerances are ``rtol`` times these)."""
        act = self.act
        sc = dict.fromkeys(STATE_NAMES, 1.0)
        sc.update(x=0.01, v=0.1, p1=1e6, p2=1e6, integral_error=1e-3)
        p_top = max(self.s1.supply, self.s2.supply) - self.pa
        for k, side in ((1, self.s1), (2, self.s2)):
            if side.acc_area > 0.0:
                xs = p_top * side.acc_area / side.acc_stiffness
                sc[f"xa{k}"] = xs
                sc[f"va{k}"] = xs * math.sqrt(side.acc_stiffness / side.acc_mass)
        u = act.spool.max_stroke if self.spool else max(self.amax)
        wn = act.servovalve.natural_frequency
        for c in _VALVES:
            sc[f"valve_{c}"] = u
            sc[f"valve_rate_{c}"] = u * wn
        for n in ("volume_in_1", "volume_in_2", "volume_leak"):
            sc[n] = 1e-6
        return sc
