"""Modal analysis: eigenvalues, natural frequencies, damping ratios, labelled by the states they move."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .statespace import LinearModel

#: Least participation of the piston (x, v) in a mode called the hydraulic resonance.
PISTON_SHARE_MIN = 0.25

__all__ = ["PISTON_SHARE_MIN", "STATE_GROUPS", "Mode", "hydraulic_mode", "modes", "state_group"]

#: Which physical part each model state belongs to (mode labels).
STATE_GROUPS = {
    "x": "piston", "v": "piston", "p1": "fluid", "p2": "fluid",
    "xa1": "accumulator 1", "va1": "accumulator 1", "xa2": "accumulator 2", "va2": "accumulator 2",
    "valve_s1": "servovalve", "valve_r1": "servovalve", "valve_s2": "servovalve", "valve_r2": "servovalve",
    "valve_rate_s1": "servovalve", "valve_rate_r1": "servovalve", "valve_rate_s2": "servovalve",
    "valve_rate_r2": "servovalve", "integral_error": "controller",
    "theta_accumulator_1": "accumulator 1", "theta_accumulator_2": "accumulator 2",
    "relief_1": "relief 1", "relief_2": "relief 2", "p_pump": "supply", "p_supply": "supply",
    "relief_supply": "supply", "volume_supply_accumulator": "supply", "flow_supply_accumulator": "supply",
    "theta_supply_accumulator": "supply", "p_return": "tank line",
}


def state_group(name: str) -> str:
    """The physical part a state belongs to (:data:`STATE_GROUPS`; a line's nodes and flows: ``line 1``/``line 2``,
    a valve play's output: ``servovalve``)."""
    if name in STATE_GROUPS:
        return STATE_GROUPS[name]
    if name.startswith("line_"):
        return f"line {name[5]}"
    if name.startswith("valve_play_"):
        return "servovalve"
    raise KeyError(f"no part known for state {name!r}")


@dataclass(frozen=True)
class Mode:
    """One eigenvalue (of a complex pair, the one with positive imaginary part).

    Attributes
    ----------
    eigenvalue : complex
        [1/s].
    natural_frequency : float
        ``|lambda|`` [rad/s].
    damping_ratio : float
        ``-Re(lambda) / |lambda|`` (1 for a real stable pole, negative if unstable).
    label : str
        The moving part with the largest participation (``piston``, ``accumulator 1``,
        ``accumulator 2``, ``servovalve``, ``controller``, ``line 1``, ``line 2``, ``relief 1``,
        ``relief 2``, ``supply``, ``tank line``; two names joined by ``+``
        when the second takes at least half the share of the first), with ``/fluid``
        appended when the chamber pressures take part (> 20 %): the fluid is the spring
        of most modes, so it qualifies a label rather than making one.
    participation : dict
        Participation of each part (those above and ``fluid``: p1, p2), summing to 1
        (Perez-Arriaga participation factors).
    oscillatory : bool
        True for a complex pair.
    """

    eigenvalue: complex
    natural_frequency: float
    damping_ratio: float
    label: str
    participation: dict[str, float]
    oscillatory: bool


def _participation(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lam, vr = np.linalg.eig(a)
    try:
        wl = np.linalg.inv(vr)
    except np.linalg.LinAlgError:
        wl = np.linalg.pinv(vr)
    pf = np.abs(vr * wl.T)  # p[k, i] = |v_ki w_ik|
    pf /= np.maximum(pf.sum(axis=0, keepdims=True), 1e-300)
    return lam, pf


def _label(share: dict[str, float]) -> str:
    moving = sorted(((v, g) for g, v in share.items() if g != "fluid"), reverse=True)
    if not moving:
        return "fluid"
    label = moving[0][1]
    if len(moving) > 1 and moving[1][0] >= 0.5 * moving[0][0]:
        label += " + " + moving[1][1]
    if share.get("fluid", 0.0) > 0.2:
        label += "/fluid"
    return label


def modes(model: LinearModel, loop: str = "closed") -> list[Mode]:
    """The modes of the linear model, slowest first.

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    loop : {"closed", "plant"}
        Closed loop or the plant alone (valve command held).

    Returns
    -------
    list of Mode
        One entry per real eigenvalue and per complex pair.
    """
    a = model.matrices(loop)[0]
    lam, pf = _participation(a)
    groups = sorted({state_group(s) for s in model.state_names})
    out = []
    for i, ev in enumerate(lam):
        if ev.imag < -1e-9 * max(abs(ev), 1.0):
            continue
        share = {g: 0.0 for g in groups}
        for k, s in enumerate(model.state_names):
            share[state_group(s)] += float(pf[k, i])
        wn = float(abs(ev))
        zeta = float(-ev.real / wn) if wn > 0 else 1.0
        out.append(Mode(complex(ev), wn, zeta, _label(share), share,
                        bool(abs(ev.imag) > 1e-9 * max(wn, 1.0))))
    return sorted(out, key=lambda m: m.natural_frequency)


def hydraulic_mode(model: LinearModel, loop: str = "plant") -> Mode | None:
    """The hydraulic resonance: the oscillatory mode in which the piston takes the largest part.

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    loop : {"plant", "closed"}
        Default the plant (valve command held): the classical hydraulic natural
        frequency ``omega_h`` and damping ratio ``zeta_h``.

    Returns
    -------
    Mode or None
        ``None`` when no oscillatory mode has at least :data:`PISTON_SHARE_MIN` piston
        participation (an overdamped piston, e.g. behind soft accumulators).
    """
    cands = [m for m in modes(model, loop) if m.oscillatory]
    if not cands:
        return None
    best = max(cands, key=lambda m: m.participation.get("piston", 0.0))
    # an accumulator resonance the piston barely joins is not the hydraulic resonance: with soft
    # accumulators the piston's own modes are overdamped (real) and there is none
    return best if best.participation.get("piston", 0.0) >= PISTON_SHARE_MIN else None
