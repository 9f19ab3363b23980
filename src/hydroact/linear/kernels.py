"""Compiled kernels of the linear analysis: corner-aware partials and the batched stability scan.

:func:`corner_partials` is the one implementation of how the linear model treats
corners of the valve characteristics (see :mod:`hydroact.linear.statespace`), and
:func:`small_signal_params` / :func:`regularisation_bands` the one implementation of how
it treats the model's regularisations (smoothed friction sign, laminar orifice region,
cavitation floor, end-stop contact); both the single-point models and the batched scan
(:func:`stability_batch`) call them.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..model.control_laws import KIND_FIXED_AREA
from ..model.hardware import node_pressures
from ..model.jacobian import _stop_partials, linear_partials
from ..model.layout import (
    A_BSTOP,
    A_GAS,
    A_IX,
    A_KSTOP,
    A_MAX,
    A_MIN,
    A_PRESENT,
    A_THETA,
    A_V0,
    K_ACC1,
    K_ACC2,
    K_ACCS,
    K_ALEAK,
    K_AMAX0,
    K_BSTOP,
    K_CD,
    K_CTRL,
    K_CTRL_KIND,
    K_DEAD_BAND,
    K_EXT,
    K_FC,
    K_FS,
    K_KSTOP,
    K_LAP0,
    K_N_PRESS,
    K_PCAVW,
    K_PLAM,
    K_PLAY_STATE,
    K_PLAY_W0,
    K_PRESS_STATES,
    K_PUMP,
    K_PVAP,
    K_QMAX,
    K_RELIEF1,
    K_RELIEF2,
    K_RELIEFS,
    K_RHO,
    K_STROKE,
    K_VFRIC,
    K_W1,
    K_W2,
    K_XSMAX,
    N_OUTPUTS_MAX,
    O_U,
    P1,
    P2,
    PU_STATE,
    R_HYS,
    R_PC,
    R_PF,
    R_STATE,
    U0,
    V,
    X,
    Z,
)
from ..model.rhs import evaluate, valve_areas
from ..model.steady import CONVERGED, solve_rest
from ..physics import orifice_flow, play_engagement

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: A valve is at its null when its metering opening is within this many leakage areas of closed.
NULL_BAND_LEAKS = 10.0
# beyond the Jacobian's own 1e-7 difference of the area law, so each side stays on its branch
DU_SIDE = 2e-7
CORNER_NONE = 0
CORNER_SPOOL = 1
CORNER_INDEPENDENT = 2
# stability_batch status codes
OK = 0
NEWTON_FAILED = 1
BELOW_VAPOUR = 2
UNDETERMINED = 3  # the point lies in a regularisation band (see regularisation_bands)

# how the linear model treats dry (Coulomb, Stribeck) friction
FRICTION_EXCLUDE = 0      # no slope from the smoothed sign: the nonsmooth law's small-signal slope (default)
FRICTION_REGULARISED = 1  # the smoothed sign's slope, Fc / friction_velocity at rest: what the model does below it

# regularisation bands (bit flags of regularisation_bands); all but BAND_FRICTION make a verdict undetermined
BAND_PISTON_STOP = 1      # the piston on (or within STOP_BAND of) an end stop
BAND_LAMINAR = 2          # an open orifice (valve or relief) with |dp| < LAMINAR_BAND laminar pressures
BAND_CAVITATION = 4       # a fluid node within CAVITATION_BAND widths of the vapour pressure
BAND_FRICTION = 8         # 0 < |v| < FRICTION_BAND friction velocities (a note: dry friction excluded there)
BAND_RELIEF = 16          # a relief valve at a corner of its opening law or inside its hysteresis band
BAND_PLAY = 32            # a valve's play (hysteresis) not engaged: small motions of the servovalve move no area
BAND_DEAD = 64            # the valve command inside (or on the edge of) the dead band
BAND_CLIPPED = 128        # a valve flow at or beyond max_flow (clipped)
BAND_SEAT = 256           # a gas accumulator exactly at its seat or stop (at the precharge): one-sided contact
BANDS_UNDETERMINED = (BAND_PISTON_STOP | BAND_LAMINAR | BAND_CAVITATION | BAND_RELIEF | BAND_PLAY | BAND_DEAD
                      | BAND_CLIPPED | BAND_SEAT)
#: Widths of the bands, in multiples of each regularisation's own width.
LAMINAR_BAND = 10.0       # the smooth law's slope is within 1 % of the turbulent one beyond it
CAVITATION_BAND = 2.0     # 1 - exp(-4): the smooth factor is within 2 % of the liquid's beyond it
FRICTION_BAND = 5.0       # 1 - tanh(5)^2 = 2e-4: the smoothed sign is flat beyond it
STOP_BAND = 1e-6          # of the stroke
#: Corners of piecewise-linear laws (relief opening, dead band): a point this close (relative to the
#: law's span) is at the corner, where the small-signal slope is one-sided.
CORNER_BAND = 1e-9
#: A gas accumulator's fluid volume this close to a stop (relative to its gas volume) is at the contact.
SEAT_BAND = 1e-9
#: The relief blocks: parameter slot and the core state of their node (-1: the pump node).
RELIEF_SLOTS = ((K_RELIEF1, P1), (K_RELIEF2, P2), (K_RELIEFS, -1))


@njit(**_JIT)
def small_signal_params(y, p, friction):
    """Parameters for the small-signal model at state ``y``: regularisations at their physical limits.

    Dry friction (``friction`` = :data:`FRICTION_EXCLUDE`): within :data:`FRICTION_BAND`
    friction velocities of rest its sign is undetermined (stiction) and its force has no
    small-signal slope, so Coulomb and Stribeck forces are removed; beyond the band the
    smoothed sign is replaced by the exact one (the regularisation velocity shrunk to
    nothing), so the slope is viscous plus the physical Stribeck slope. The cavitation
    width shrinks to nothing when both chambers lie beyond :data:`CAVITATION_BAND` widths
    of the vapour pressure (the liquid's capacitance, exactly). Returns a copy.
    """
    q = p.copy()
    if friction == FRICTION_EXCLUDE:
        v = y[V]
        if abs(v) < FRICTION_BAND * p[K_VFRIC]:
            q[K_FC] = 0.0
            q[K_FS] = 0.0
        else:
            q[K_VFRIC] = 1e-30 * abs(v)  # tanh(v / v_s) is exactly +-1 and its slope exactly 0
    w = p[K_PCAVW]
    if lowest_pressure(y, p) - p[K_PVAP] >= CAVITATION_BAND * w:
        q[K_PCAVW] = 1e-30 * w
    return q


@njit(**_JIT)
def lowest_pressure(y, p):
    """The lowest pressure of the fluid nodes: the chambers and the hardware's nodes (lines, pump, tank) [Pa]."""
    low = min(y[P1], y[P2])
    k = int(p[K_PRESS_STATES])
    if k >= 0:
        for j in range(int(p[K_N_PRESS])):
            low = min(low, y[int(p[k + j])])
    return low


@njit(**_JIT)
def relief_node(p, node):
    """State index of the pressure a relief valve sits on (``node``: a chamber's, or -1 for the pump node)."""
    return node if node >= 0 else int(p[int(p[K_PUMP]) + PU_STATE])


@njit(**_JIT)
def relief_band(y, p, k, node):
    """True when relief block ``k`` lies where its small-signal opening is not defined: at the cracking or
    the full-flow pressure (a corner of its opening law), or with hysteresis between where it closes and
    where it is fully open (any opening between its falling and rising characteristic is a rest, and a
    small motion meets the play)."""
    pres = y[relief_node(p, node)]
    pc = p[k + R_PC]
    pf = p[k + R_PF]
    h = p[k + R_HYS]
    tol = CORNER_BAND * (pf - pc)
    if abs(pres - pc) <= tol or abs(pres - pf) <= tol:
        return True
    return h > 0.0 and pc - h - tol < pres < pf


@njit(**_JIT)
def accumulator_locked(y, p, which):
    """True when accumulator ``which`` (1, 2, or 0 for the supply's) is present and pressed against its
    seat or stop."""
    k = accumulator_slot(p, which)
    if k < 0 or p[k + A_PRESENT] < 0.5:
        return False
    ix = int(p[k + A_IX])
    sx, _ = _stop_partials(y[ix], y[ix + 1], p[k + A_MIN], p[k + A_MAX], p[k + A_KSTOP], p[k + A_BSTOP])
    return sx != 0.0


@njit(**_JIT)
def accumulator_slot(p, which):
    """Where accumulator ``which`` (1, 2, or 0: the supply's) starts in ``p``; -1 when absent."""
    if which == 1:
        return K_ACC1
    if which == 2:
        return K_ACC2
    return int(p[K_ACCS])


@njit(**_JIT)
def at_seat(y, p, which):
    """True when gas accumulator ``which`` (1, 2, 0) sits exactly at its seat or its upper stop, not pressed
    into it: a rise moves gas and a fall meets the contact (or the reverse), no linear law between."""
    k = accumulator_slot(p, which)
    if k < 0 or p[k + A_PRESENT] < 0.5 or p[k + A_GAS] < 0.5 or accumulator_locked(y, p, which):
        return False
    vf = y[int(p[k + A_IX])]
    tol = SEAT_BAND * p[k + A_V0]
    return abs(vf - p[k + A_MIN]) <= tol or abs(vf - p[k + A_MAX]) <= tol


@njit(**_JIT)
def dropped_states(y, p, keep):
    """Clear ``keep[j]`` for the states of every accumulator pressed against a stop (a rigid wall, the
    limit of a stiff contact): its fluid volume / displacement, its flow / velocity, its gas temperature."""
    for which in (1, 2, 0):
        if accumulator_locked(y, p, which):
            k = accumulator_slot(p, which)
            ix = int(p[k + A_IX])
            keep[ix] = False
            keep[ix + 1] = False
            it = int(p[k + A_THETA])
            if it >= 0:
                keep[it] = False


@njit(**_JIT)
def valve_drops(y, p):
    """Pressure drops across the valves s1, r1, s2, r2 between the nodes they join (supply, port, return) [Pa]."""
    ps1, ps2, pr1, pr2, pv1, pv2 = node_pressures(y, p)
    return ps1 - pv1, pv1 - pr1, ps2 - pv2, pv2 - pr2


@njit(**_JIT)
def relief_drain(p, node):
    """Index into :func:`node_pressures` of the pressure a relief drains to: return 1 (2 for relief 2)."""
    return 3 if node == P2 else 2


@njit(**_JIT)
def regularisation_bands(t, y, p, tab, t_seg):
    """Bit flags (:data:`BAND_PISTON_STOP`, ...) of the regularisation bands the state ``y`` lies in
    (``t``, ``tab``, ``t_seg``: the commands there, for the valve command and the servovalve's rates)."""
    flags = 0
    half = 0.5 * p[K_STROKE]
    sx, _ = _stop_partials(y[X], y[V], -half, half, p[K_KSTOP], p[K_BSTOP])
    if sx != 0.0 or abs(y[X]) >= half - STOP_BAND * p[K_STROKE]:
        flags |= BAND_PISTON_STOP
    leak = p[K_ALEAK]
    areas = valve_areas(y, p)
    drops = valve_drops(y, p)
    for i in range(4):
        if areas[i] > NULL_BAND_LEAKS * leak and abs(drops[i]) < LAMINAR_BAND * p[K_PLAM]:
            flags |= BAND_LAMINAR
    w = p[K_PCAVW]
    if lowest_pressure(y, p) - p[K_PVAP] < CAVITATION_BAND * w:
        flags |= BAND_CAVITATION
    if (p[K_FC] > 0.0 or p[K_FS] > 0.0) and 0.0 < abs(y[V]) < FRICTION_BAND * p[K_VFRIC]:
        flags |= BAND_FRICTION
    if p[K_EXT] < 0.5:
        return flags
    return flags | hardware_bands(t, y, p, tab, t_seg, areas, drops)


@njit(**_JIT)
def hardware_bands(t, y, p, tab, t_seg, areas, drops):
    """The bands of the optional hardware (:func:`regularisation_bands`): relief corners and hysteresis, valve
    play, dead band, clipped flows, gas accumulators at a stop."""
    flags = 0
    nodes = node_pressures(y, p)
    for slot, node in RELIEF_SLOTS:
        k = int(p[slot])
        if k < 0:
            continue
        if relief_band(y, p, k, node):
            flags |= BAND_RELIEF
        dp = y[relief_node(p, node)] - nodes[relief_drain(p, node)]
        if y[int(p[k + R_STATE])] > 0.0 and abs(dp) < LAMINAR_BAND * p[K_PLAM]:
            flags |= BAND_LAMINAR
    dy = np.empty(y.size)
    out = np.empty(N_OUTPUTS_MAX)
    evaluate(t, y, p, tab, t_seg, dy, out, True)
    kp = int(p[K_PLAY_STATE])
    if kp >= 0:
        nch = 1 if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA else 4
        for i in range(nch):
            if play_engagement(y[U0 + i] - y[kp + i], dy[U0 + i], p[K_PLAY_W0 + i]) < 1.0 - CORNER_BAND:
                flags |= BAND_PLAY
    d = p[K_DEAD_BAND]
    if d > 0.0 and abs(out[O_U]) <= 0.5 * d * (1.0 + CORNER_BAND):
        flags |= BAND_DEAD
    qm = p[K_QMAX]
    if qm < 1e300:
        for i in range(4):
            if abs(orifice_flow(areas[i], drops[i], p[K_CD], p[K_RHO], p[K_PLAM])) >= qm * (1.0 - CORNER_BAND):
                flags |= BAND_CLIPPED
    for which in (1, 2, 0):
        if at_seat(y, p, which):
            flags |= BAND_SEAT
    return flags


@njit(**_JIT)
def _one_side(t, y, p, tab, t_seg, jac, bu, kfb, dfl, darea):
    n = y.size
    work = np.zeros(32)
    dy = np.empty(n)
    dfe = linear_partials(t, y, p, tab, t_seg, jac, work, dy, bu, kfb, dfl)
    for k in range(4):
        darea[k] = work[k]
    return dfe, -jac[Z, X]


@njit(**_JIT)
def corner_partials(t, y, p, tab, t_seg, jac, bu, kfb, dfl, darea):
    """Partials of :func:`hydroact.model.jacobian.linear_partials`, averaged across a valve corner.

    Fills ``jac``, ``bu``, ``kfb``, ``dfl`` (of the state's length) and ``darea`` (4).
    Returns ``(dF_load/dF_ext, dz/dx_command, corner code)``.
    """
    leak = p[K_ALEAK]
    n = y.size
    ys = y.copy()
    tab2 = tab.copy()
    code = CORNER_NONE
    d = 0.0
    if int(p[K_CTRL_KIND]) == KIND_FIXED_AREA:
        w = min(p[K_W1], p[K_W2])
        band = max(NULL_BAND_LEAKS * leak / w, 1e-12 * p[K_XSMAX])
        xs = y[U0]
        for k in (p[K_LAP0], -p[K_LAP0 + 1], -p[K_LAP0 + 2], p[K_LAP0 + 3]):
            if abs(xs - k) <= band:
                code = CORNER_SPOOL
                d = 1e-6 * band
                ys[U0] = k + d
                break
    else:
        dyv = np.empty(n)
        out = np.empty(N_OUTPUTS_MAX)
        evaluate(t, y, p, tab, t_seg, dyv, out, True)
        u0 = out[O_U]
        amax = max(p[K_AMAX0], p[K_AMAX0 + 1], p[K_AMAX0 + 2], p[K_AMAX0 + 3])
        band = max(NULL_BAND_LEAKS * leak / amax, 1e-9)
        kp = p[K_CTRL]
        kf = p[K_CTRL + 3]
        # a closed independent valve (channel state exactly 0) is open-able: its state is a
        # lag of a non-negative command and never goes below closed, so the slope that counts
        # is the upward one (the analytic Jacobian's one-sided derivative there is the clipped 0)
        for i in range(4):
            ys[U0 + i] = max(ys[U0 + i], 1e-300)
        if abs(u0) <= band and (kp > 0.0 or kf > 0.0):
            code = CORNER_INDEPENDENT
            d = DU_SIDE - u0
            if kp > 0.0:
                for j in range(tab.shape[1]):
                    tab2[1, j] = tab[1, j] + d / kp
            else:
                for j in range(tab.shape[1]):
                    tab2[2, j] = tab[2, j] + d / kf
    dfe, dz = _one_side(t, ys, p, tab2, t_seg, jac, bu, kfb, dfl, darea)
    if code == CORNER_NONE:
        return dfe, dz, code
    # the other side of the corner
    jac2 = np.empty_like(jac)
    bu2 = np.empty(n)
    kfb2 = np.empty(n)
    dfl2 = np.empty(n)
    da2 = np.empty(4)
    if code == CORNER_SPOOL:
        ys[U0] = ys[U0] - 2.0 * d
    else:
        shift = (-DU_SIDE - DU_SIDE)
        kp = p[K_CTRL]
        row = 1 if kp > 0.0 else 2
        gain = kp if kp > 0.0 else p[K_CTRL + 3]
        for j in range(tab.shape[1]):
            tab2[row, j] = tab2[row, j] + shift / gain
    dfe2, dz2 = _one_side(t, ys, p, tab2, t_seg, jac2, bu2, kfb2, dfl2, da2)
    for i in range(n):
        for j in range(n):
            jac[i, j] = 0.5 * (jac[i, j] + jac2[i, j])
        bu[i] = 0.5 * (bu[i] + bu2[i])
        kfb[i] = 0.5 * (kfb[i] + kfb2[i])
        dfl[i] = 0.5 * (dfl[i] + dfl2[i])
    for k in range(4):
        darea[k] = 0.5 * (darea[k] + da2[k])
    return 0.5 * (dfe + dfe2), 0.5 * (dz + dz2), code


@njit(**_JIT)
def _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, friction, status,
                   states, max_real, min_zeta, corner, bands):
    """Row ``r`` of :func:`stability_batch`."""
    nst = guesses.shape[1]
    p = params[r]
    tab = np.zeros((3, 1))
    tab[1, 0] = x0s[r]
    free = frees[r, :n_free[r]].copy()
    scale = scales[r]
    nf = n_free[r]
    st, y, _, _ = solve_rest(p, tab, guesses[r], free, rows[r, :nf].copy(), scale, los[r, :nf].copy(),
                             his[r, :nf].copy(), 1e-12)
    if st != CONVERGED:
        status[r] = NEWTON_FAILED
        return
    if y[P1] < p[K_PVAP] or y[P2] < p[K_PVAP]:
        status[r] = BELOW_VAPOUR
        return
    for i in range(nst):
        states[r, i] = y[i]
    bands[r] = regularisation_bands(-1.0, y, p, tab, -1.0)
    if bands[r] & BANDS_UNDETERMINED:
        status[r] = UNDETERMINED
        return
    jac = np.zeros((nst, nst))
    bu = np.empty(nst)
    kfb = np.empty(nst)
    dfl = np.empty(nst)
    darea = np.empty(4)
    q = small_signal_params(y, p, friction)
    _, _, code = corner_partials(-1.0, y, q, tab, -1.0, jac, bu, kfb, dfl, darea)
    corner[r] = code
    # an accumulator pressed against a stop is the rigid wall it becomes as the contact stiffens
    mask = np.ones(nst, dtype=np.bool_)
    dropped_states(y, p, mask)
    keep = np.empty(n_idx[r], dtype=np.int64)
    k = 0
    for i in range(n_idx[r]):
        j = idxs[r, i]
        if mask[j]:
            keep[k] = j
            k += 1
    a = np.empty((k, k), dtype=np.complex128)  # numba's real eigvals refuses complex eigenvalues
    for i in range(k):
        for j in range(k):
            a[i, j] = jac[keep[i], keep[j]]
    ev = np.linalg.eigvals(a)
    mr = -np.inf
    mz = np.inf
    for e in ev:
        mr = max(mr, e.real)
        mag = abs(e)
        if mag > 1e-12:
            mz = min(mz, -e.real / mag)
    max_real[r] = mr
    min_zeta[r] = mz
    status[r] = OK


@njit(parallel=True, **_JIT)
def stability_batch(params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, friction, status,
                    states, max_real, min_zeta, corner, bands):
    """Steady state, closed-loop Jacobian and eigenvalues of many actuators, in parallel.

    Row ``r``: parameters ``params[r]``, initial position ``x0s[r]``, Newton guess
    ``guesses[r]``, free states ``frees[r, :n_free[r]]``, scales ``scales[r]``, residual row
    factors and physical box ``rows``, ``los``, ``his`` (:func:`hydroact.model.equilibrium.residual_scales`), model
    states ``idxs[r, :n_idx[r]]``; dry friction treated as ``friction`` (:data:`FRICTION_EXCLUDE`
    or :data:`FRICTION_REGULARISED`). Writes ``status`` (:data:`OK`, :data:`NEWTON_FAILED`,
    :data:`BELOW_VAPOUR`, :data:`UNDETERMINED`), the steady ``states``, the largest real part of the
    eigenvalues, the smallest damping ratio, the corner code and the regularisation ``bands``.
    """
    for r in prange(params.shape[0]):
        _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, friction, status,
                       states, max_real, min_zeta, corner, bands)


@njit(**_JIT)
def stability_batch_serial(params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, friction,
                           status, states, max_real, min_zeta, corner, bands):
    """:func:`stability_batch` on one thread, row after row (no thread pool: fit for a forked process)."""
    for r in range(params.shape[0]):
        _stability_row(r, params, x0s, guesses, frees, n_free, scales, rows, los, his, idxs, n_idx, friction, status,
                       states, max_real, min_zeta, corner, bands)
