"""Valve coefficients Kq, Kc, Kp (Merritt 1967) of the actuator's metering valves."""

from __future__ import annotations

from dataclasses import dataclass

from ..actuator import Actuator
from ..model import assembly
from ..model import layout as L
from ..model.control_laws import KIND_FIXED_AREA, independent_areas
from ..physics import orifice_flow, spool_edge_areas

__all__ = ["ValveCoefficients", "load_flow", "valve_coefficients"]


@dataclass(frozen=True)
class ValveCoefficients:
    """Linearised valve at one point: ``q_L = Kq x_v - Kc p_L`` (Merritt 1967, Sec. 5.2).

    Attributes
    ----------
    kq : float
        Flow gain ``d q_L / d x_v`` [m^2/s]; ``x_v`` is the spool position, or under
        independent area control the equivalent spool position ``u * spool.max_stroke``.
    kc : float
        Flow-pressure coefficient ``-d q_L / d p_L`` [m^3/(s Pa)], ``p_L = p1 - p2``
        changed symmetrically (p1 up and p2 down by half each).
    kp : float
        Pressure sensitivity ``Kq / Kc`` [Pa/m].
    load_flow : float
        ``q_L = (q_1 + q_2) / 2``, the mean of the flow into chamber 1 and out of chamber 2 [m^3/s].
    """

    kq: float
    kc: float
    kp: float
    load_flow: float


def load_flow(actuator: Actuator, command: float, p1: float, p2: float) -> float:
    """Quasi-static load flow of the valves at a valve command and chamber pressures.

    Parameters
    ----------
    actuator : Actuator
        The actuator (valves, spool or independent valves, controller type and law).
    command : float
        Normalised valve command ``u`` in [-1, 1] (the valves at the openings it commands).
    p1, p2 : float
        Absolute chamber pressures [Pa].

    Returns
    -------
    float
        ``(q_1 + q_2) / 2`` with ``q_1 = q_s1 - q_r1`` into chamber 1 and
        ``q_2 = q_r2 - q_s2`` out of chamber 2 [m^3/s].
    """
    p = assembly.pack(actuator)
    return _load_flow(p, command, p1, p2)


def _load_flow(p, u: float, p1: float, p2: float, nodes: tuple[float, ...] | None = None) -> float:
    if int(p[L.K_CTRL_KIND]) == KIND_FIXED_AREA:
        areas = spool_edge_areas(u * p[L.K_XSMAX], p[L.K_XSMAX], p[L.K_W1], p[L.K_W2], p[L.K_LAP0],
                                 p[L.K_LAP0 + 1], p[L.K_LAP0 + 2], p[L.K_LAP0 + 3])
    else:
        c = independent_areas(u, p1, p2, p)
        areas = [min(max(c[i], 0.0), p[L.K_AMAX0 + i]) for i in range(4)]
    cd, rho, plam, leak = p[L.K_CD], p[L.K_RHO], p[L.K_PLAM], p[L.K_ALEAK]
    ps1, ps2, pr1, pr2 = (p[L.K_PS1], p[L.K_PS2], p[L.K_PR1], p[L.K_PR2]) if nodes is None else nodes
    drops = (ps1 - p1, p1 - pr1, ps2 - p2, p2 - pr2)
    q = [orifice_flow(areas[i] + leak, drops[i], cd, rho, plam) for i in range(4)]
    return 0.5 * ((q[0] - q[1]) + (q[3] - q[2]))


def valve_coefficients(actuator: Actuator, command: float, p1: float, p2: float, *,
                       nodes: tuple[float, float, float, float] | None = None) -> ValveCoefficients:
    """Kq, Kc and Kp of the valves at a valve command and chamber pressures.

    Central differences of the compiled flow function (steps 1e-6 of the full command
    and of the supply-return span). At a corner of the characteristic (a critically
    lapped edge at null, the independent-area law at ``u = 0``) this is the mean of
    the one-sided slopes, as in the linear model.

    Parameters
    ----------
    actuator : Actuator
        The actuator.
    command : float
        Normalised valve command ``u`` in [-1, 1].
    p1, p2 : float
        Absolute pressures at the valve ports [Pa]: the chambers' (a line's first node where
        the actuator has lines).
    nodes : tuple of float, optional
        The supply and return pressures the valves work between ``(ps1, ps2, pr1, pr2)`` [Pa]
        (a pump-fed supply node, a tank line's node); default the actuator's ``supply``.

    Returns
    -------
    ValveCoefficients
        ``kq`` [m^2/s], ``kc`` [m^3/(s Pa)], ``kp`` [Pa/m], ``load_flow`` [m^3/s].

    Examples
    --------
    >>> import hydroact as h
    >>> act = h.Actuator()
    >>> vc = valve_coefficients(act, 0.0, 8.15e6, 8.15e6)  # null, unloaded
    >>> round(vc.kq, 3)  # underlapped: both edges meter, 2 Cd w sqrt(2 (Ps - p) / rho)
    0.972
    """
    p = assembly.pack(actuator)
    xm = p[L.K_XSMAX]
    hu = 1e-6 if abs(command) < 1.0 - 1e-6 else -1e-6
    hp = 1e-6 * (max(p[L.K_PS1], p[L.K_PS2]) - min(p[L.K_PR1], p[L.K_PR2]))

    def flow(u: float, a: float, b: float) -> float:
        return _load_flow(p, u, a, b, nodes)

    q0 = flow(command, p1, p2)
    if hu > 0:
        kq = (flow(command + hu, p1, p2) - flow(command - hu, p1, p2)) / (2 * hu * xm)
    else:
        kq = (q0 - flow(command + hu, p1, p2)) / (-hu * xm)
    # p_L = p1 - p2 moves by +-hp: p1 and p2 by half of it each, in opposite directions
    kc = -(flow(command, p1 + 0.5 * hp, p2 - 0.5 * hp) - flow(command, p1 - 0.5 * hp, p2 + 0.5 * hp)) / (2.0 * hp)
    return ValveCoefficients(kq=float(kq), kc=float(kc), kp=float(kq / kc) if kc != 0.0 else float("inf"),
                             load_flow=float(q0))
