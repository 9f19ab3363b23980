"""Frequency responses of the linear model: bandwidth, loop gain and margins, output impedance.

Responses are evaluated from the modal form ``G(jw) = C V diag(1/(jw - lambda)) V^-1 B + D``
(one eigendecomposition for all frequencies), with a batched linear solve instead
when the eigenvectors are ill-conditioned (a nearly defective matrix). Crossings
(bandwidths, margins) are located on the grid and refined by Brent's method on the
exact response, so they do not depend on the grid spacing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

from .modes import hydraulic_mode
from .statespace import LinearModel

__all__ = ["FrequencyAnalysis", "Response", "default_frequencies", "frequency_analysis", "frequency_response",
           "output_impedance"]

_COND_LIMIT = 1e8


class Response:
    """Evaluator of one SISO channel ``y_j / u_i`` of a state-space model at any frequency.

    Parameters
    ----------
    a, b, c : ndarray
        State matrix (n, n), input column (n,), output row (n,).
    d : float
        Feedthrough.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> None:
        self.a, self.b, self.c, self.d = a, b, c, float(d)
        # states in Pa beside states in m: balance first so that the eigenvector
        # condition number measures the problem, not the units
        ab, (t, _) = linalg.matrix_balance(a, permute=False, separate=True)
        b, c = b / t, c * t
        self._ab, self._b, self._c = ab, b, c
        lam, vr = np.linalg.eig(ab)
        self._modal = bool(np.linalg.cond(vr) < _COND_LIMIT)
        if self._modal:
            self.lam = lam
            self._cv = c @ vr
            self._wb = np.linalg.solve(vr, b.astype(complex))

    def __call__(self, omega: np.ndarray | float) -> np.ndarray:
        """Complex response at angular frequencies ``omega`` [rad/s]."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        s = 1j * w
        if self._modal:
            g = (self._cv * self._wb)[None, :] / (s[:, None] - self.lam[None, :])
            return g.sum(axis=1) + self.d
        n = self.a.shape[0]
        m = s[:, None, None] * np.eye(n)[None] - self._ab[None]
        x = np.linalg.solve(m, np.broadcast_to(self._b.astype(complex), (w.size, n))[..., None])[..., 0]
        return x @ self._c + self.d

    def dc_gain(self) -> float:
        """Response at zero frequency (``inf`` for an integrating channel)."""
        try:
            g = self.d - float(self.c @ np.linalg.solve(self.a, self.b))
        except np.linalg.LinAlgError:
            return math.inf
        return g if np.isfinite(g) and abs(g) < 1e300 else math.inf


def frequency_response(model: LinearModel, input: str, output: str, omega: np.ndarray,
                       loop: str = "closed", load: str = "free") -> np.ndarray:
    """Complex frequency response ``output / input`` of the linear model.

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    input, output : str
        Channel names (see :meth:`LinearModel.system`).
    omega : ndarray
        Angular frequencies [rad/s].
    loop : {"closed", "plant"}
        Which loop.
    load : {"free", "imposed"}
        Free or imposed load motion.

    Returns
    -------
    ndarray of complex
        One value per frequency, SI units (output unit per input unit).
    """
    return _channel(model, input, output, loop, load)(omega)


def _channel(model: LinearModel, input: str, output: str, loop: str, load: str) -> Response:
    a, b, c, d, ins, outs = model.matrices(loop, load)
    if input not in ins:
        raise ValueError(f"unknown input {input!r} for the {loop} loop; known: {', '.join(ins)}")
    if output not in outs:
        raise ValueError(f"unknown output {output!r}; known: {', '.join(outs)}")
    i, j = ins.index(input), outs.index(output)
    return Response(a, b[:, i], c[j], d[j, i])


def output_impedance(model: LinearModel, omega: np.ndarray) -> np.ndarray:
    """Output impedance ``F_load / v`` of the closed loop with the load's motion imposed [N s/m].

    Computed with the load velocity as the input (the imposed model without its ``v``
    state, so that no double integrator makes the modal form defective):
    ``Z(s) = C (sI - A)^-1 (b_v + s b_a) + d_v + s d_a``, where the ``s`` terms carry the
    imposed acceleration (the piston's inertia ``-m_p``, and a force feedback's sensing of it).

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    omega : ndarray
        Angular frequencies [rad/s].

    Returns
    -------
    ndarray of complex
        One value per frequency.
    """
    a, b, c, d, ins, outs = model.matrices("closed", "imposed")
    iv = model.state_names.index("v")
    keep = [k for k in range(a.shape[0]) if k != iv]
    j, ia = outs.index("force_load"), ins.index("load_acceleration")
    ar = a[np.ix_(keep, keep)]
    w = np.asarray(omega, dtype=float)
    zv = Response(ar, a[keep, iv], c[j, keep], c[j, iv])(w)
    za = Response(ar, b[keep, ia], c[j, keep], d[j, ia])(w)
    return zv + 1j * w * za


def default_frequencies(model: LinearModel, n: int = 500) -> np.ndarray:
    """``n`` log-spaced frequencies spanning the model's modes [rad/s].

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    n : int
        Number of frequencies.

    Returns
    -------
    ndarray
        From a tenth of the slowest non-zero closed-loop mode (at least 0.1 rad/s)
        to ten times the fastest.
    """
    lam = np.abs(np.linalg.eigvals(model.matrices("closed")[0]))
    lam = lam[lam > 1e-9]
    lo = max(0.1 * lam.min(), 0.1) if lam.size else 0.1
    hi = 10.0 * lam.max() if lam.size else 1e4
    return np.geomspace(lo, max(hi, 100 * lo), n)


def _first_crossing(f, w: np.ndarray, vals: np.ndarray, level: float) -> float:
    """First frequency where ``vals`` (sampled on ``w``) falls through ``level``, refined on ``f``."""
    below = np.nonzero(vals < level)[0]
    if below.size == 0:
        return math.nan
    k = int(below[0])
    if k == 0:
        return math.nan
    return float(optimize.brentq(lambda x: f(x) - level, w[k - 1], w[k], xtol=1e-12 * w[k], rtol=1e-12))


def _phase(resp: Response, w: np.ndarray) -> np.ndarray:
    return np.degrees(np.unwrap(np.angle(resp(w))))


@dataclass(frozen=True)
class FrequencyAnalysis:
    """Frequency-domain summary of a linear model.

    Attributes
    ----------
    omega : ndarray
        Frequencies [rad/s].
    closed_loop : ndarray of complex
        Position command -> position ``x / x_command`` [m/m].
    plant : ndarray of complex
        Valve command -> position ``x / u`` of the plant [m].
    loop_gain : ndarray of complex
        Loop gain ``L = -K (sI - A_plant)^-1 b_u`` broken at the valve command (negative
        feedback convention: the loop closes as ``1 + L``).
    impedance : ndarray of complex
        Output impedance ``F_load / v`` with the load's motion imposed [N s/m].
    stiffness : ndarray
        Dynamic stiffness ``|F_load / x| = omega |Z|`` [N/m].
    static_stiffness : float
        ``F_load / x`` at zero frequency [N/m] (``inf`` with integral action).
    bandwidth_3db, bandwidth_90deg : float
        First frequency where ``|x / x_command|`` falls 3 dB below its zero-frequency
        value, and where its phase reaches -90 deg [rad/s] (``nan`` if not reached).
    gain_margin, phase_margin : float
        Of the loop gain: gain margin as a factor (``inf`` if the phase never reaches
        -180 deg), phase margin [deg] (``nan`` if ``|L|`` never crosses 1).
    gain_crossover, phase_crossover : float
        Frequencies of ``|L| = 1`` and ``arg L = -180 deg`` [rad/s].
    omega_h, zeta_h : float
        Hydraulic natural frequency [rad/s] and damping ratio of the plant (``nan`` if
        the plant has no oscillatory piston mode).
    dc_gain : float
        ``x / x_command`` at zero frequency.
    """

    omega: np.ndarray
    closed_loop: np.ndarray
    plant: np.ndarray
    loop_gain: np.ndarray
    impedance: np.ndarray
    stiffness: np.ndarray
    static_stiffness: float
    bandwidth_3db: float
    bandwidth_90deg: float
    gain_margin: float
    phase_margin: float
    gain_crossover: float
    phase_crossover: float
    omega_h: float
    zeta_h: float
    dc_gain: float

    def summary(self) -> dict[str, float]:
        """The scalar results, SI units (rad/s, deg, N/m)."""
        keys = ("omega_h", "zeta_h", "bandwidth_3db", "bandwidth_90deg", "gain_margin", "phase_margin",
                "gain_crossover", "phase_crossover", "static_stiffness", "dc_gain")
        return {k: float(getattr(self, k)) for k in keys}


def _loop_gain(model: LinearModel) -> Response:
    a, b, _c, _, ins, _outs = model.matrices("plant")
    kfb = model.matrices("closed")[2][-1]
    return Response(a, b[:, ins.index("valve_command")], -kfb, 0.0)


def _margins(lg: Response, w: np.ndarray) -> tuple[float, float, float, float]:
    g = lg(w)
    mag = np.abs(g)
    ph = np.degrees(np.unwrap(np.angle(g)))
    # gain crossover: the last |L| = 1 from above (the one that sets the phase margin)
    wc, pm = math.nan, math.nan
    idx = np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]
    if idx.size:
        k = int(idx[-1])
        wc = float(optimize.brentq(lambda x: abs(lg(x)[0]) - 1.0, w[k], w[k + 1], xtol=1e-12 * w[k + 1]))
        phc = float(np.interp(np.log(wc), np.log(w), ph))
        # the exact phase at wc, on the unwrapped branch
        exact = math.degrees(np.angle(lg(wc)[0]))
        phc = exact + 360.0 * round((phc - exact) / 360.0)
        pm = 180.0 + phc
    # phase crossover: first arg L = -180 deg (mod 360) with |L| decreasing through it
    wp, gm = math.nan, math.inf
    k180 = np.nonzero(np.diff(np.floor((ph + 180.0) / 360.0)) != 0)[0]
    for k in k180:
        k = int(k)
        target = 360.0 * math.floor((max(ph[k], ph[k + 1]) + 180.0) / 360.0) - 180.0

        def dph(x: float, target: float = target) -> float:
            val = math.degrees(np.angle(lg(x)[0]))
            return val + 360.0 * round((target - val) / 360.0) - target

        try:
            wp = float(optimize.brentq(dph, w[k], w[k + 1], xtol=1e-12 * w[k + 1]))
        except ValueError:
            continue
        gm = 1.0 / abs(lg(wp)[0])
        break
    return gm, pm, wc, wp


def _static_stiffness(model: LinearModel) -> float:
    """``F_load / x`` at zero frequency, the load's position imposed."""
    a, _b, c, _d, _ins, outs = model.matrices("closed", "imposed")
    names = model.state_names
    ix, iv = names.index("x"), names.index("v")
    rest = [k for k in range(len(names)) if k not in (ix, iv)]
    row = c[outs.index("force_load")]
    ar = a[np.ix_(rest, rest)]
    try:
        k = row[ix] - row[rest] @ np.linalg.solve(ar, a[rest, ix])
    except np.linalg.LinAlgError:
        return math.inf
    if not np.isfinite(k):
        return math.inf
    return float(-k)


def frequency_analysis(model: LinearModel, omega: np.ndarray | None = None) -> FrequencyAnalysis:
    """Bode data, bandwidths, margins and output impedance of a linear model.

    Parameters
    ----------
    model : LinearModel
        From :func:`hydroact.linear.linear_model`.
    omega : ndarray, optional
        Frequencies [rad/s]; default :func:`default_frequencies` (500 points).

    Returns
    -------
    FrequencyAnalysis
        Margins and bandwidths are those of the linear model as it stands; for an
        unstable closed loop they describe no usable response (``hydroact linearize``
        prints the unstable poles instead).

    Raises
    ------
    hydroact.linear.UndeterminedError
        When the model gives no verdict at its point (:attr:`LinearModel.undetermined`).
    """
    model.require_verdict()
    w = default_frequencies(model) if omega is None else np.asarray(omega, dtype=float)
    cl = _channel(model, "x_command", "x", "closed", "free")
    g_cl = cl(w)
    dc = cl.dc_gain()
    ref = abs(dc) if np.isfinite(dc) and dc != 0.0 else abs(g_cl[0])
    level = ref * 10.0 ** (-3.0 / 20.0)
    bw3 = _first_crossing(lambda x: abs(cl(x)[0]), w, np.abs(g_cl), level)
    ph = np.degrees(np.unwrap(np.angle(g_cl)))
    bw90 = math.nan
    if ph.size and ph[0] > -90.0:
        k = np.nonzero(ph <= -90.0)[0]
        if k.size and k[0] > 0:
            k0 = int(k[0])
            bw90 = float(optimize.brentq(lambda x: math.degrees(np.angle(cl(x)[0])) + 90.0, w[k0 - 1], w[k0],
                                         xtol=1e-12 * w[k0]))
    g_plant = frequency_response(model, "valve_command", "x", w, "plant")
    lg = _loop_gain(model)
    gm, pm, wc, wp = _margins(lg, w)
    z = output_impedance(model, w)
    hm = hydraulic_mode(model)
    return FrequencyAnalysis(
        omega=w, closed_loop=g_cl, plant=g_plant, loop_gain=lg(w), impedance=z, stiffness=np.abs(z) * w,
        static_stiffness=_static_stiffness(model), bandwidth_3db=bw3, bandwidth_90deg=bw90,
        gain_margin=gm, phase_margin=pm, gain_crossover=wc, phase_crossover=wp,
        omega_h=hm.natural_frequency if hm else math.nan, zeta_h=hm.damping_ratio if hm else math.nan,
        dc_gain=dc)
