"""The compiled right-hand side of the generic actuator model.

One function, :func:`evaluate`, computes the state derivative and (optionally)
the named outputs from ``(t, y, p, tab, t_seg)``:

- ``y``: state vector (:mod:`hydroact.model.layout`),
- ``p``: packed parameters (:func:`hydroact.model.assembly.pack`),
- ``tab``: command table, rows (time, position command, force command),
- ``t_seg``: mid-time of the current integration segment; piecewise-constant
  commands are read there so that a step taken up to a switching time never sees
  the value after the switch.

Equations (x from mid-stroke, pressures absolute, p_a ambient)::

    F_hyd = (p1 - p_a) A1 - (p2 - p_a) A2
    (M_p + M_L) dv/dt = F_hyd - F_fric(v) + F_stop(x, v) - B_L v - K_L x + F_ext
    C1 dp1/dt = q_s1 - q_r1 - q_leak - A1 v - A_acc1 v_acc1,   C1 = V1/(beta f(p1)) or C_F1/f(p1)
    C2 dp2/dt = q_s2 - q_r2 + q_leak + A2 v - A_acc2 v_acc2
    M_acc dv_acc/dt = (p - p_a) A_acc - K_acc x_acc - B_acc v_acc - F_pre + F_stop,acc
    servovalve: du/dt = (c - u)/tau, or d2u/dt2 = wn^2 (c - u) - 2 zeta wn du/dt

with the valve flows from :func:`hydroact.physics.orifice_flow` and f(p) the
cavitation factor (:func:`hydroact.physics.cavitation_factor`). Under a prescribed
load motion (the disturbance experiment) dv/dt is the prescribed acceleration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics import (
    cavitation_factor,
    chamber_pressure_rate,
    end_stop_force,
    friction_force,
    orifice_flow,
    spool_edge_areas,
)
from .accumulator import accumulator_rate
from .control_laws import KIND_FIXED_AREA, control_law
from .hardware import (
    chamber_extras,
    fluid_modulus,
    hardware_outputs,
    hardware_rates,
    node_pressures,
    play_openings,
    port_inflows,
    saturated,
)
from .layout import (
    A_AREA,
    A_PRESENT,
    E_SUPPLY,
    E_THR0,
    K_A1,
    K_A2,
    K_ACC1,
    K_ACC2,
    K_ALEAK,
    K_AMAX0,
    K_BETA,
    K_BL,
    K_BSTOP,
    K_BVISC,
    K_CD,
    K_CF1,
    K_CF2,
    K_CLEAK,
    K_CMD_MODE,
    K_CTRL_KIND,
    K_DIST_T,
    K_DIST_T0,
    K_DIST_V,
    K_EXT,
    K_FC,
    K_FEXT,
    K_FS,
    K_KL,
    K_KSTOP,
    K_LAP0,
    K_ML,
    K_MP,
    K_PAMB,
    K_PCAVW,
    K_PLAM,
    K_PR1,
    K_PR2,
    K_PRESCRIBED,
    K_PS1,
    K_PS2,
    K_PVAP,
    K_RHO,
    K_STROKE,
    K_SVORDER,
    K_SVTAU,
    K_SVWN,
    K_SVZETA,
    K_V01,
    K_V02,
    K_VFRIC,
    K_VS,
    K_W1,
    K_W2,
    K_XSMAX,
    O_A0,
    O_ACC,
    O_FD,
    O_FFRIC,
    O_FHYD,
    O_FLOAD,
    O_PLOAD,
    O_POWER,
    O_Q0,
    O_QLEAK,
    O_U,
    O_XD,
    P1,
    P2,
    U0,
    UD0,
    VA1,
    VA2,
    VOL_IN1,
    VOL_IN2,
    VOL_LEAK,
    XA1,
    XA2,
    V,
    X,
    Z,
)

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(inline="always", **_JIT)
def commands(t, t_seg, p, tab):
    """Position and force commands at time ``t`` from the command table."""
    n = tab.shape[1]
    if n == 0:
        return 0.0, 0.0
    hold = p[K_CMD_MODE] < 0.5
    tq = t_seg if hold else t
    if tq <= tab[0, 0]:
        return tab[1, 0], tab[2, 0]
    if tq >= tab[0, n - 1]:
        return tab[1, n - 1], tab[2, n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[0, mid] <= tq:
            lo = mid
        else:
            hi = mid
    if hold:
        return tab[1, lo], tab[2, lo]
    w = (tq - tab[0, lo]) / (tab[0, hi] - tab[0, lo])
    return tab[1, lo] + w * (tab[1, hi] - tab[1, lo]), tab[2, lo] + w * (tab[2, hi] - tab[2, lo])


@njit(inline="always", **_JIT)
def prescribed_acceleration(t, p):
    """Acceleration of the sin^2 velocity pulse ``v = V sin^2(pi (t - t0) / T)``."""
    t0 = p[K_DIST_T0]
    dur = p[K_DIST_T]
    if t <= t0 or t >= t0 + dur:
        return 0.0
    return p[K_DIST_V] * (math.pi / dur) * math.sin(2.0 * math.pi * (t - t0) / dur)


@njit(inline="always", **_JIT)
def valve_areas(y, p):
    """Open areas (s1, r1, s2, r2) from the valve channel states, leakage included.

    With valve hysteresis the areas follow the play outputs instead of the servovalve
    outputs (:func:`hydroact.model.hardware.play_openings`).
    """
    return areas_of(y, p, p[K_EXT] > 0.5)


@njit(inline="always", **_JIT)
def areas_of(y, p, ext):
    """:func:`valve_areas`; ``ext`` (a constant where it is inlined) says whether optional hardware may be present."""
    leak = p[K_ALEAK]
    u0, u1, u2, u3 = y[U0], y[U0 + 1], y[U0 + 2], y[U0 + 3]
    if ext:
        u0, u1, u2, u3 = play_openings(y, p, u0, u1, u2, u3)
    if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA:
        a1, a2, a3, a4 = spool_edge_areas(
            u0, p[K_XSMAX], p[K_W1], p[K_W2],
            p[K_LAP0], p[K_LAP0 + 1], p[K_LAP0 + 2], p[K_LAP0 + 3],
        )
        return a1 + leak, a2 + leak, a3 + leak, a4 + leak
    return (
        min(max(u0, 0.0), p[K_AMAX0]) + leak,
        min(max(u1, 0.0), p[K_AMAX0 + 1]) + leak,
        min(max(u2, 0.0), p[K_AMAX0 + 2]) + leak,
        min(max(u3, 0.0), p[K_AMAX0 + 3]) + leak,
    )


@njit(inline="always", **_JIT)
def accumulator_states(y, p):
    """``(xa1, va1, xa2, va2, area1, area2)``: zeros for an absent accumulator (rigid wall)."""
    has1 = p[K_ACC1 + A_PRESENT] > 0.5
    has2 = p[K_ACC2 + A_PRESENT] > 0.5
    return (
        y[XA1] if has1 else 0.0,
        y[VA1] if has1 else 0.0,
        y[XA2] if has2 else 0.0,
        y[VA2] if has2 else 0.0,
        p[K_ACC1 + A_AREA] if has1 else 0.0,
        p[K_ACC2 + A_AREA] if has2 else 0.0,
    )


@njit(inline="always", **_JIT)
def mechanics(t, x, v, p1, p2, p):
    """Piston and load forces: ``(f_hyd, f_fric, f_stop, acceleration, f_load)``.

    ``f_load`` is the force the rod exerts on the load. Under a prescribed load
    motion the acceleration is the prescribed one.
    """
    pamb = p[K_PAMB]
    half = 0.5 * p[K_STROKE]
    f_hyd = (p1 - pamb) * p[K_A1] - (p2 - pamb) * p[K_A2]
    f_fric = friction_force(v, p[K_BVISC], p[K_FC], p[K_FS], p[K_VS], p[K_VFRIC])
    f_stop = end_stop_force(x, v, -half, half, p[K_KSTOP], p[K_BSTOP])
    if p[K_PRESCRIBED] > 0.5:
        acc = prescribed_acceleration(t, p)
    else:
        f_net = f_hyd - f_fric + f_stop - p[K_BL] * v - p[K_KL] * x + p[K_FEXT]
        acc = f_net / (p[K_MP] + p[K_ML])
    return f_hyd, f_fric, f_stop, acc, f_hyd - f_fric + f_stop - p[K_MP] * acc


@njit(inline="always", **_JIT)
def capacitances(x, p1, p2, xa1, xa2, aa1, aa2, p):
    """Fluid capacitances ``(c1, c2)`` of the two chambers, cavitation included [m^3/Pa] (:func:`capacitances_of`)."""
    return capacitances_of(x, p1, p2, xa1, xa2, aa1, aa2, p, p[K_EXT] > 0.5)


@njit(inline="always", **_JIT)
def capacitances_of(x, p1, p2, xa1, xa2, aa1, aa2, p, ext):
    """Fluid capacitances ``(c1, c2)`` of the two chambers, cavitation included [m^3/Pa].

    With a line on a side the chamber also holds the line's last half segment.
    """
    half = 0.5 * p[K_STROKE]
    vol1 = p[K_V01] + p[K_A1] * (half + x) + aa1 * xa1
    vol2 = p[K_V02] + p[K_A2] * (half - x) + aa2 * xa2
    b1 = fluid_modulus(p1, p) if ext else p[K_BETA]
    b2 = fluid_modulus(p2, p) if ext else p[K_BETA]
    c1 = p[K_CF1] if p[K_CF1] > 0.0 else vol1 / b1
    c2 = p[K_CF2] if p[K_CF2] > 0.0 else vol2 / b2
    if ext:
        e1, e2 = chamber_extras(p1, p2, p)
        c1 += e1
        c2 += e2
    c1 /= cavitation_factor(p1, p[K_PVAP], p[K_PCAVW])
    c2 /= cavitation_factor(p2, p[K_PVAP], p[K_PCAVW])
    return c1, c2


@njit(inline="always", **_JIT)
def net_inflows(qin1, qin2, q_leak, v, va1, va2, aa1, aa2, p):
    """Net inflow of each chamber: what its port delivers, leakage and volume growth [m^3/s].

    ``qin`` is the valves' net flow into the side, or with a line what the line's last
    segment delivers, less any relief flow (:func:`hydroact.model.hardware.port_inflows`).
    """
    n1 = qin1 - q_leak - p[K_A1] * v - aa1 * va1
    n2 = qin2 + q_leak + p[K_A2] * v - aa2 * va2
    return n1, n2


@njit(inline="always", **_JIT)
def write_rates(t, y, p, tab, t_seg, acc, n1, n2, c1, c2, f_hyd, f_load,
                q_s1, q_r1, q_s2, q_r2, q_leak, dp_s1, dp_r1, dp_s2, dp_r2, ps1, ps2, pv1, pv2, dy, ext):
    """Every state derivative into ``dy`` from the model's intermediate quantities.

    Shared by :func:`evaluate` and the analytic Jacobian (which computes the same
    quantities on its way), so each equation is written once. Returns
    ``(x_d, f_d, u, power)`` for the outputs.
    """
    v = y[V]
    p1 = y[P1]
    p2 = y[P2]
    xa1, va1, xa2, va2, _, _ = accumulator_states(y, p)
    dy[X] = v
    dy[V] = acc
    dy[P1] = chamber_pressure_rate(n1, c1)
    dy[P2] = chamber_pressure_rate(n2, c2)
    if p[K_ACC1 + A_PRESENT] > 0.5:
        dy[XA1] = va1
        dy[VA1] = accumulator_rate(K_ACC1, p1, xa1, va1, y, p, ext)
    else:
        dy[XA1] = 0.0
        dy[VA1] = 0.0
    if p[K_ACC2 + A_PRESENT] > 0.5:
        dy[XA2] = va2
        dy[VA2] = accumulator_rate(K_ACC2, p2, xa2, va2, y, p, ext)
    else:
        dy[XA2] = 0.0
        dy[VA2] = 0.0

    # controller and servovalves
    x_d, f_d = commands(t, t_seg, p, tab)
    kind = int(p[K_CTRL_KIND])
    # the independent-area law meters on the drops the valves see: at their ports (a line's first node)
    u, dz, c0, c1, c2, c3 = control_law(kind, x_d, f_d, y[X], v, pv1, pv2, f_load, f_hyd, y[Z], p, ext)
    dy[Z] = dz
    nch = 1 if kind == KIND_FIXED_AREA else 4
    order2 = p[K_SVORDER] > 1.5
    for i in range(4):
        ci = c0 if i == 0 else (c1 if i == 1 else (c2 if i == 2 else c3))
        if i >= nch:
            dy[U0 + i] = 0.0
            dy[UD0 + i] = 0.0
        elif order2:
            wn = p[K_SVWN]
            dy[U0 + i] = y[UD0 + i]
            dy[UD0 + i] = wn * wn * (ci - y[U0 + i]) - 2.0 * p[K_SVZETA] * wn * y[UD0 + i]
        else:
            dy[U0 + i] = (ci - y[U0 + i]) / p[K_SVTAU]
            dy[UD0 + i] = 0.0

    # quadratures
    pamb = p[K_PAMB]
    dy[VOL_IN1] = q_s1 - q_r1
    dy[VOL_IN2] = q_s2 - q_r2
    dy[VOL_LEAK] = q_leak
    power = (ps1 - pamb) * q_s1 + (ps2 - pamb) * q_s2
    dy[E_SUPPLY] = power
    dy[E_THR0] = dp_s1 * q_s1
    dy[E_THR0 + 1] = dp_r1 * q_r1
    dy[E_THR0 + 2] = dp_s2 * q_s2
    dy[E_THR0 + 3] = dp_r2 * q_r2
    return x_d, f_d, u, power


@njit(inline="always", **_JIT)
def evaluate(t, y, p, tab, t_seg, dy, out, want_out):
    """State derivative ``dy`` and, if ``want_out``, the outputs ``out``, at ``(t, y)``.

    Two compiled specialisations of one body (:func:`_evaluate`): the core alone, and the core
    with the optional hardware of :mod:`hydroact.model.hardware`; a configuration without any
    takes the first, which contains none of the hardware's code (even behind an untaken branch it
    cost 25-120 ns of a 140 ns evaluation: LLVM speculates loads and power functions across it
    and the calls keep arrays alive). Inlined where it is called, so that the choice costs no
    call of its own (a call passing five arrays: about 45 ns).
    """
    if p[K_EXT] > 0.5:
        _evaluate_hardware(t, y, p, tab, t_seg, dy, out, want_out)
    else:
        _evaluate_core(t, y, p, tab, t_seg, dy, out, want_out)


@njit(**_JIT)
def _evaluate_core(t, y, p, tab, t_seg, dy, out, want_out):
    _evaluate(t, y, p, tab, t_seg, dy, out, want_out, False)


@njit(**_JIT)
def _evaluate_hardware(t, y, p, tab, t_seg, dy, out, want_out):
    _evaluate(t, y, p, tab, t_seg, dy, out, want_out, True)


@njit(inline="always", **_JIT)
def _evaluate(t, y, p, tab, t_seg, dy, out, want_out, ext):
    """The body of :func:`evaluate`; ``ext`` is a constant in each specialisation."""
    x = y[X]
    v = y[V]
    p1 = y[P1]
    p2 = y[P2]
    rho = p[K_RHO]
    cd = p[K_CD]
    plam = p[K_PLAM]
    xa1, va1, xa2, va2, aa1, aa2 = accumulator_states(y, p)

    # valves, between the supply, the valve port of each side and the return
    ar_s1, ar_r1, ar_s2, ar_r2 = areas_of(y, p, ext)
    if ext:
        ps1, ps2, pr1, pr2, pv1, pv2 = node_pressures(y, p)
    else:
        ps1, ps2, pr1, pr2, pv1, pv2 = p[K_PS1], p[K_PS2], p[K_PR1], p[K_PR2], p1, p2
    dp_s1 = ps1 - pv1
    dp_r1 = pv1 - pr1
    dp_s2 = ps2 - pv2
    dp_r2 = pv2 - pr2
    q_s1 = orifice_flow(ar_s1, dp_s1, cd, rho, plam)
    q_r1 = orifice_flow(ar_r1, dp_r1, cd, rho, plam)
    q_s2 = orifice_flow(ar_s2, dp_s2, cd, rho, plam)
    q_r2 = orifice_flow(ar_r2, dp_r2, cd, rho, plam)
    qin1 = q_s1 - q_r1
    qin2 = q_s2 - q_r2
    if ext:
        q_s1, q_r1, q_s2, q_r2 = saturated(q_s1, q_r1, q_s2, q_r2, p)
        qin1, qin2 = port_inflows(q_s1, q_r1, q_s2, q_r2, pr1, pr2, y, p)
    q_leak = p[K_CLEAK] * (p1 - p2)

    f_hyd, f_fric, _, acc, f_load = mechanics(t, x, v, p1, p2, p)
    c1, c2 = capacitances_of(x, p1, p2, xa1, xa2, aa1, aa2, p, ext)
    n1, n2 = net_inflows(qin1, qin2, q_leak, v, va1, va2, aa1, aa2, p)
    x_d, f_d, u, power = write_rates(t, y, p, tab, t_seg, acc, n1, n2, c1, c2, f_hyd, f_load,
                                     q_s1, q_r1, q_s2, q_r2, q_leak, dp_s1, dp_r1, dp_s2, dp_r2, ps1, ps2, pv1, pv2,
                                     dy, ext)
    if ext:
        hardware_rates(y, p, dy, q_s1, q_r1, q_s2, q_r2, ps1, ps2, pr1, pr2)

    if want_out:
        out[O_XD] = x_d
        out[O_FD] = f_d
        out[O_U] = u
        out[O_A0] = ar_s1
        out[O_A0 + 1] = ar_r1
        out[O_A0 + 2] = ar_s2
        out[O_A0 + 3] = ar_r2
        out[O_Q0] = q_s1
        out[O_Q0 + 1] = q_r1
        out[O_Q0 + 2] = q_s2
        out[O_Q0 + 3] = q_r2
        out[O_QLEAK] = q_leak
        out[O_FHYD] = f_hyd
        out[O_FLOAD] = f_load
        out[O_FFRIC] = f_fric
        out[O_ACC] = acc
        out[O_PLOAD] = f_hyd / p[K_A1]
        out[O_POWER] = power
        if ext:
            hardware_outputs(y, p, out, pr1, pr2)


@njit(**_JIT)
def chamber_capacitances(y, p):
    """``(c1, c2)`` at state ``y`` [m^3/Pa] (a called, not inlined, entry for other modules)."""
    xa1, _, xa2, _, aa1, aa2 = accumulator_states(y, p)
    return capacitances(y[X], y[P1], y[P2], xa1, xa2, aa1, aa2, p)


@njit(**_JIT)
def rhs(t, y, p, tab, t_seg, dy):
    """State derivative only (the integrator's entry point)."""
    evaluate(t, y, p, tab, t_seg, dy, dy, False)


@njit(**_JIT)
def evaluate_outputs(times, states, p, tab, mids, out):
    """Outputs at every row of ``states`` (compiled loop over :func:`evaluate`)."""
    dy = np.empty(states.shape[1])
    for i in range(states.shape[0]):
        evaluate(times[i], states[i], p, tab, mids[i], dy, out[i], True)


@njit(**_JIT)
def evaluate_light(times, states, p, tab, mids, out):
    """Columns x_command, force_command, force_actuator, force_load at every row.

    The same expressions as :func:`evaluate`, so the values are identical; used by
    the metrics so that the full outputs are computed only when asked for.
    """
    for i in range(states.shape[0]):
        t = times[i]
        x_d, f_d = commands(t, mids[i], p, tab)
        f_hyd, _, _, _, f_load = mechanics(t, states[i, X], states[i, V], states[i, P1], states[i, P2], p)
        out[i, 0] = x_d
        out[i, 1] = f_d
        out[i, 2] = f_hyd
        out[i, 3] = f_load
