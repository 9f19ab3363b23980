"""Independent plain-Python/NumPy reference implementation of the hydroact actuator model.

This module re-implements the model equations of Wells et al. (1990) as used by
hydroact (orifice law, spool edges, cavitation factor, friction, end stops,
accumulators, chambers, fixed-area and independent-area control, 1st/2nd order
servovalve, quadrature states) WITHOUT importing ``hydroact.model.rhs`` or
``hydroact.physics``. The only hydroact pieces used are the *interface*:

- :func:`hydroact.model.assembly.assemble` for the packed parameter vector, the
  command table, the breakpoints (``bounds``), the output grid, the state scales
  and the steady initial state ``y0``;
- :mod:`hydroact.model.layout` for the index constants of those vectors.

Integration is SciPy's ``solve_ivp(method="LSODA")`` segment by segment between
``asm.bounds``, at the same tolerances as hydroact's default Rodas4
(``rtol = 1e-6``, ``atol = rtol * 1e-2 * asm.scale``).

All scalar arithmetic is done on Python floats (``math``), which is much faster
than NumPy scalar arithmetic for a 25-state model.

One difference in *form* (not in the mathematics): the chamber pressure rate is
written ``dp/dt = q_net * f(p) / C`` instead of ``q_net / (C / f(p))``; identical
for ``f > 0`` (hydroact floors ``f`` at 1e-9, mirrored here as
:data:`CAVITATION_FLOOR`; with ``floor=0`` the product form still stays finite).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from hydroact.model import layout as L
from hydroact.model.assembly import Assembled, assemble

__all__ = [
    "ReferenceModel",
    "ReferenceRun",
    "cavitation",
    "end_stop",
    "friction",
    "integrate_reference",
    "orifice",
    "reference_rhs",
    "simulate_reference",
    "spool_areas",
]

RTOL = 1e-6
ATOL_FACTOR = 1.0  # same as hydroact.Rodas4's default
#: lower bound of the cavitation factor, as documented by hydroact.physics.cavitation_factor
#: since bee3160 ("Factor in [1e-9, 1]"); it acts only below p_vap - 20.7 * width (about
#: -0.2 MPa absolute with the default fluid), a region only trial stages visit.
CAVITATION_FLOOR = 1e-9


# --------------------------------------------------------------------------------------
# component laws (plain Python floats)
# --------------------------------------------------------------------------------------
def orifice(area: float, dp: float, cd: float, rho: float, p_lam: float) -> float:
    """Sharp-edged orifice, turbulent law with a laminar region below ``p_lam``.

    q = cd a sqrt(2/rho) dp / (dp^2 + p_lam^2)^(1/4)
    """
    return cd * area * math.sqrt(2.0 / rho) * dp / math.sqrt(math.sqrt(dp * dp + p_lam * p_lam))


def spool_areas(xs: float, xmax: float, w1: float, w2: float,
                lap_s1: float, lap_r1: float, lap_s2: float, lap_r2: float) -> tuple[float, float, float, float]:
    """Four metering edges of a 4-way spool (stroke-limited): (s1, r1, s2, r2)."""
    if xs > xmax:
        xs = xmax
    elif xs < -xmax:
        xs = -xmax
    return (
        w1 * max(xs - lap_s1, 0.0),
        w1 * max(-xs - lap_r1, 0.0),
        w2 * max(-xs - lap_s2, 0.0),
        w2 * max(xs - lap_r2, 0.0),
    )


def cavitation(p: float, p_vap: float, width: float, floor: float = CAVITATION_FLOOR) -> float:
    """Remaining bulk-modulus fraction f(p) = 1 - exp(-z^2), z = (p - p_vap)/width > 0, floored."""
    z = (p - p_vap) / width
    if z > 6.5:
        return 1.0
    if z <= 0.0:
        return floor
    return max(-math.expm1(-z * z), floor)


def friction(v: float, b: float, fc: float, fs: float, vs: float, vreg: float) -> float:
    """Viscous + Coulomb (+ Stribeck) friction, tanh-regularised sign."""
    dry = fc
    if fs > fc:
        dry = fc + (fs - fc) * math.exp(-(v / vs) ** 2)
    return b * v + dry * math.tanh(v / vreg)


def end_stop(x: float, v: float, lo: float, hi: float, k: float, b: float) -> float:
    """Unilateral spring-damper end stops (push only)."""
    if x > hi:
        f = k * (x - hi) + b * v
        return -f if f > 0.0 else 0.0
    if x < lo:
        f = k * (lo - x) - b * v
        return max(0.0, f)
    return 0.0


def _sat(u: float, lo: float, hi: float) -> float:
    return lo if u < lo else (min(u, hi))


def _modulation(num: float, den: float, limit: float) -> float:
    """min(sqrt(q), limit) of the drop ratio q = num / max(den, num+/limit^2, 1)."""
    den_eff = max(den, max(num, 0.0) / (limit * limit), 1.0)
    q = num / den_eff
    if not q > 0.0:
        return 0.0
    return min(math.sqrt(q), limit)


# --------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------
class ReferenceModel:
    """Right-hand side of the actuator model from an :class:`Assembled` problem.

    Parameters are copied once into Python floats; :meth:`rhs` takes
    ``(t, y, t_seg)``: ``t_seg`` (a time inside the current integration segment)
    is where piecewise-constant ("hold") commands are read.
    """

    def __init__(self, asm: Assembled) -> None:
        p = [float(v) for v in asm.params]
        self.asm = asm
        self.p = p
        g = lambda k: p[k]
        self.rho, self.beta, self.pamb = g(L.K_RHO), g(L.K_BETA), g(L.K_PAMB)
        self.pvap, self.pcw = g(L.K_PVAP), g(L.K_PCAVW)
        self.ps1, self.ps2, self.pr1, self.pr2 = g(L.K_PS1), g(L.K_PS2), g(L.K_PR1), g(L.K_PR2)
        self.a1, self.a2, self.half, self.mp = g(L.K_A1), g(L.K_A2), 0.5 * g(L.K_STROKE), g(L.K_MP)
        self.bvisc, self.fc, self.fs, self.vs, self.vreg = (
            g(L.K_BVISC), g(L.K_FC), g(L.K_FS), g(L.K_VS), g(L.K_VFRIC))
        self.cleak, self.kstop, self.bstop, self.fext = g(L.K_CLEAK), g(L.K_KSTOP), g(L.K_BSTOP), g(L.K_FEXT)
        self.v01, self.v02, self.cf1, self.cf2 = g(L.K_V01), g(L.K_V02), g(L.K_CF1), g(L.K_CF2)
        self.acc = []
        for k in (L.K_ACC1, L.K_ACC2):
            present = p[k + L.A_PRESENT] > 0.5
            self.acc.append((present, p[k + L.A_AREA] if present else 0.0, p[k + L.A_MASS], p[k + L.A_DAMP],
                             p[k + L.A_STIFF], p[k + L.A_PRE], p[k + L.A_MIN], p[k + L.A_MAX],
                             p[k + L.A_KSTOP], p[k + L.A_BSTOP]))
        self.cd, self.plam, self.aleak = g(L.K_CD), g(L.K_PLAM), g(L.K_ALEAK)
        self.w1, self.w2, self.xsmax = g(L.K_W1), g(L.K_W2), g(L.K_XSMAX)
        self.laps = tuple(p[L.K_LAP0:L.K_LAP0 + 4])
        self.amax = tuple(p[L.K_AMAX0:L.K_AMAX0 + 4])
        self.sv_order2 = p[L.K_SVORDER] > 1.5
        self.sv_tau, self.sv_wn, self.sv_zeta = g(L.K_SVTAU), g(L.K_SVWN), g(L.K_SVZETA)
        self.ml, self.bl, self.kl = g(L.K_ML), g(L.K_BL), g(L.K_KL)
        self.kind = int(p[L.K_CTRL_KIND])
        if self.kind not in (0, 1):
            raise ValueError(f"unknown controller kind {self.kind}")
        c = p[L.K_CTRL:L.K_CTRL + 16]
        self.kp, self.ki, self.kd, self.kf, self.kpres, self.zlim = c[:6]
        self.law, self.ratio_limit, self.drop_frac = int(c[6]), c[7], c[8]
        self.linear_cmd = p[L.K_CMD_MODE] > 0.5
        self.prescribed = p[L.K_PRESCRIBED] > 0.5
        self.dist_t0, self.dist_T, self.dist_V = g(L.K_DIST_T0), g(L.K_DIST_T), g(L.K_DIST_V)
        tab = asm.table
        self.tab_t = [float(v) for v in tab[0]]
        self.tab_x = [float(v) for v in tab[1]]
        self.tab_f = [float(v) for v in tab[2]]
        self.sq2rho = math.sqrt(2.0 / self.rho)

    # --- inputs ---------------------------------------------------------------
    def commands(self, t: float, t_seg: float) -> tuple[float, float]:
        """Position and force command: hold (read at ``t_seg``) or linear (read at ``t``)."""
        tt, xx, ff = self.tab_t, self.tab_x, self.tab_f
        n = len(tt)
        if n == 0:
            return 0.0, 0.0
        tq = t if self.linear_cmd else t_seg
        if tq <= tt[0]:
            return xx[0], ff[0]
        if tq >= tt[-1]:
            return xx[-1], ff[-1]
        i = int(np.searchsorted(tt, tq, side="right")) - 1  # tt[i] <= tq < tt[i+1]
        if not self.linear_cmd:
            return xx[i], ff[i]
        w = (tq - tt[i]) / (tt[i + 1] - tt[i])
        return xx[i] + w * (xx[i + 1] - xx[i]), ff[i] + w * (ff[i + 1] - ff[i])

    def prescribed_acc(self, t: float) -> float:
        """d/dt of v = V sin^2(pi (t - t0)/T) on [t0, t0 + T], zero outside."""
        t0, T = self.dist_t0, self.dist_T
        if t <= t0 or t >= t0 + T:
            return 0.0
        return self.dist_V * math.pi / T * math.sin(2.0 * math.pi * (t - t0) / T)

    # --- control ----------------------------------------------------------------
    def _valve_commands(self, u: float, p1: float, p2: float) -> tuple[float, float, float, float]:
        if self.kind == 0:
            xs = u * self.xsmax
            return xs, xs, xs, xs
        # independent metering: u >= 0 opens s1 and r2, u < 0 opens s2 and r1
        lim, mag = self.ratio_limit, abs(u)
        if u >= 0.0:
            dps, dpr = self.ps1 - p1, p2 - self.pr2
            r = self.a2 / self.a1
            dp0 = self.drop_frac * (self.ps1 - self.pr2)
            amax_s, amax_r = self.amax[0], self.amax[3]
        else:
            dps, dpr = self.ps2 - p2, p1 - self.pr1
            r = self.a1 / self.a2
            dp0 = self.drop_frac * (self.ps2 - self.pr1)
            amax_s, amax_r = self.amax[2], self.amax[1]
        if self.law == 0:
            a_s = mag * amax_s * _modulation(dp0, dps, lim)
            a_r = mag * amax_s * r * _modulation(dp0, dpr, lim)
        elif self.law == 1:
            a_s = mag * amax_s
            a_r = a_s * r * _modulation(dps, dpr, lim)
        else:
            a_s = mag * amax_s
            a_r = mag * amax_r
        a_s = min(a_s, amax_s)
        a_r = min(a_r, amax_r)
        if u >= 0.0:
            return a_s, 0.0, 0.0, a_r
        return 0.0, a_r, a_s, 0.0

    # --- right-hand side ----------------------------------------------------------
    def rhs(self, t: float, yv, t_seg: float) -> list[float]:
        y = yv.tolist() if isinstance(yv, np.ndarray) else list(yv)
        x, v, p1, p2 = y[0], y[1], y[2], y[3]
        acc1, acc2 = self.acc
        xa1, va1 = (y[4], y[5]) if acc1[0] else (0.0, 0.0)
        xa2, va2 = (y[6], y[7]) if acc2[0] else (0.0, 0.0)
        aa1, aa2 = acc1[1], acc2[1]
        pamb, a1, a2 = self.pamb, self.a1, self.a2

        # valve areas (+ leakage area)
        lk = self.aleak
        if self.kind == 0:
            s1, r1, s2, r2 = spool_areas(y[8], self.xsmax, self.w1, self.w2, *self.laps)
        else:
            m = self.amax
            s1, r1, s2, r2 = (_sat(y[8], 0.0, m[0]), _sat(y[9], 0.0, m[1]),
                              _sat(y[10], 0.0, m[2]), _sat(y[11], 0.0, m[3]))
        s1 += lk
        r1 += lk
        s2 += lk
        r2 += lk
        dps1, dpr1, dps2, dpr2 = self.ps1 - p1, p1 - self.pr1, self.ps2 - p2, p2 - self.pr2
        cd, rho, pl = self.cd, self.rho, self.plam
        qs1 = orifice(s1, dps1, cd, rho, pl)
        qr1 = orifice(r1, dpr1, cd, rho, pl)
        qs2 = orifice(s2, dps2, cd, rho, pl)
        qr2 = orifice(r2, dpr2, cd, rho, pl)
        qleak = self.cleak * (p1 - p2)

        # piston + load
        fhyd = (p1 - pamb) * a1 - (p2 - pamb) * a2
        ffric = friction(v, self.bvisc, self.fc, self.fs, self.vs, self.vreg)
        fstop = end_stop(x, v, -self.half, self.half, self.kstop, self.bstop)
        if self.prescribed:
            acc = self.prescribed_acc(t)
        else:
            acc = (fhyd - ffric + fstop - self.bl * v - self.kl * x + self.fext) / (self.mp + self.ml)
        fload = fhyd - ffric + fstop - self.mp * acc

        # chambers: dp/dt = q_net f(p) / C
        c1 = self.cf1 if self.cf1 > 0.0 else (self.v01 + a1 * (self.half + x) + aa1 * xa1) / self.beta
        c2 = self.cf2 if self.cf2 > 0.0 else (self.v02 + a2 * (self.half - x) + aa2 * xa2) / self.beta
        f1 = cavitation(p1, self.pvap, self.pcw)
        f2 = cavitation(p2, self.pvap, self.pcw)
        dp1 = (qs1 - qr1 - qleak - a1 * v - aa1 * va1) * f1 / c1
        dp2 = (qs2 - qr2 + qleak + a2 * v - aa2 * va2) * f2 / c2

        dy = [0.0] * L.N_STATES
        dy[L.X] = v
        dy[L.V] = acc
        dy[L.P1] = dp1
        dy[L.P2] = dp2
        for present, area, mass, damp, stiff, pre, lo, hi, ks, bs, pres, xa, va, ix, iv in (
            (*acc1, p1, xa1, va1, L.XA1, L.VA1), (*acc2, p2, xa2, va2, L.XA2, L.VA2)
        ):
            if present:
                f = (pres - pamb) * area - stiff * xa - damp * va - pre + end_stop(xa, va, lo, hi, ks, bs)
                dy[ix] = va
                dy[iv] = f / mass

        # controller: shared feedback law with conditional-integration anti-windup
        xd, fd = self.commands(t, t_seg)
        e = xd - x
        z = y[L.Z]
        u_raw = self.kp * e + self.ki * z - self.kd * v + self.kf * (fd - fload) - self.kpres * (fhyd / a1)
        u = _sat(u_raw, -1.0, 1.0)
        dz = e
        if (u_raw >= 1.0 and e > 0.0) or (u_raw <= -1.0 and e < 0.0):
            dz = 0.0
        if (z >= self.zlim and e > 0.0) or (z <= -self.zlim and e < 0.0):
            dz = 0.0
        dy[L.Z] = dz

        # servovalve channels (1 for the spool, 4 for independent valves)
        cmds = self._valve_commands(u, p1, p2)
        nch = 1 if self.kind == 0 else 4
        for i in range(nch):
            if self.sv_order2:
                wn = self.sv_wn
                dy[L.U0 + i] = y[L.UD0 + i]
                dy[L.UD0 + i] = wn * wn * (cmds[i] - y[L.U0 + i]) - 2.0 * self.sv_zeta * wn * y[L.UD0 + i]
            else:
                dy[L.U0 + i] = (cmds[i] - y[L.U0 + i]) / self.sv_tau

        # quadratures
        dy[L.VOL_IN1] = qs1 - qr1
        dy[L.VOL_IN2] = qs2 - qr2
        dy[L.VOL_LEAK] = qleak
        dy[L.E_SUPPLY] = (self.ps1 - pamb) * qs1 + (self.ps2 - pamb) * qs2
        dy[L.E_THR0] = dps1 * qs1
        dy[L.E_THR0 + 1] = dpr1 * qr1
        dy[L.E_THR0 + 2] = dps2 * qs2
        dy[L.E_THR0 + 3] = dpr2 * qr2
        return dy

    def segment_rhs(self, t_seg: float):
        """f(t, y) -> ndarray for the integration segment containing ``t_seg``."""
        rhs = self.rhs

        def f(t: float, y: np.ndarray) -> np.ndarray:
            return np.array(rhs(t, y, t_seg))

        return f

    def f(self, t: float, y) -> np.ndarray:
        """f(t, y) over the whole run: the segment is the one with ``bounds[s] <= t < bounds[s+1]``."""
        b = self.asm.bounds
        s = min(max(int(np.searchsorted(b, t, side="right")) - 1, 0), b.size - 2)
        return np.array(self.rhs(t, y, 0.5 * (b[s] + b[s + 1])))

    def force_actuator(self, states: np.ndarray) -> np.ndarray:
        """Hydraulic force on the piston from the states (independent output check)."""
        return (states[:, L.P1] - self.pamb) * self.a1 - (states[:, L.P2] - self.pamb) * self.a2


def reference_rhs(actuator, experiment) -> tuple[ReferenceModel, Assembled]:
    """The reference model of ``actuator`` under ``experiment``; ``model.f(t, y)`` is the RHS."""
    asm = assemble(actuator, experiment)
    return ReferenceModel(asm), asm


@dataclass
class ReferenceRun:
    """States on ``asm.times`` plus integrator statistics."""

    asm: Assembled
    states: np.ndarray
    nfev: int
    njev: int
    wall_time: float


def integrate_reference(asm: Assembled, rtol: float = RTOL, atol_factor: float = ATOL_FACTOR,
                        method: str = "LSODA", model: ReferenceModel | None = None) -> ReferenceRun:
    """Integrate the reference model segment by segment between ``asm.bounds``."""
    model = ReferenceModel(asm) if model is None else model
    atol = rtol * atol_factor * asm.scale
    times, bounds = asm.times, asm.bounds
    states = np.full((times.size, L.N_STATES), np.nan)
    y = asm.y0.copy()
    nfev = njev = 0
    t0 = time.perf_counter()
    last = bounds[-1]
    for a, b in itertools.pairwise(bounds):
        if b <= a:
            continue
        sel = np.nonzero((times >= a) & ((times < b) | (b == last)))[0]
        t_eval = times[sel]
        need_end = t_eval.size == 0 or t_eval[-1] != b
        if need_end:
            t_eval = np.append(t_eval, b)
        sol = solve_ivp(model.segment_rhs(0.5 * (a + b)), (a, b), y, method=method, rtol=rtol, atol=atol,
                        t_eval=t_eval)
        if sol.status != 0:
            raise RuntimeError(f"reference LSODA failed on [{a}, {b}]: {sol.message}")
        ys = sol.y.T
        states[sel] = ys[:-1] if need_end else ys
        y = ys[-1].copy()
        nfev += sol.nfev
        njev += sol.njev
    return ReferenceRun(asm, states, nfev, njev, time.perf_counter() - t0)


def simulate_reference(actuator, experiment, rtol: float = RTOL, atol_factor: float = ATOL_FACTOR):
    """Reference simulation returned as a :class:`hydroact.result.Result`.

    Outputs (needed by the metric functions) are computed from the independent
    states with :func:`hydroact.simulate.outputs_of`.
    """
    from hydroact.result import Result, SolverStats
    from hydroact.simulate import outputs_of

    asm = assemble(actuator, experiment)
    run = integrate_reference(asm, rtol, atol_factor)
    stats = SolverStats(-1, -1, run.nfev, run.njev, "reference LSODA: reached the end time", run.wall_time)
    return Result(t=asm.times.copy(), states=run.states, outputs=outputs_of(asm, run.states), stats=stats,
                  actuator=actuator, experiment=experiment, meta={"reference": "bench/reference_numpy.py"})
