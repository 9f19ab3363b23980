"""Component physics as pure, compiled scalar functions in SI units.

Every function here is a numba ``njit`` function: it is called from the compiled
right-hand side of the actuator model and can equally be called from Python with
plain floats. None of them keeps state.

Sign conventions: pressures are absolute [Pa]; a flow is positive in the direction
of the pressure drop it is given; the piston position ``x`` is measured from
mid-stroke and positive when chamber 1 grows.
"""

from __future__ import annotations

import math

from numba import njit

from .jitcache import ensure_consistent

# before any compiled function loads from numba's cache: a cache written from other sources goes
ensure_consistent()

__all__ = [
    "accumulator_force",
    "air_volume_ratio",
    "cavitation_factor",
    "chamber_pressure_rate",
    "dead_band",
    "effective_bulk_modulus",
    "end_stop_force",
    "friction_force",
    "gas_pressure",
    "gas_temperature_rate",
    "orifice_flow",
    "play_engagement",
    "relief_opening_rate",
    "seat_force",
    "smooth_sign",
    "spool_edge_areas",
]

# error_model "numpy": a division by zero gives inf/nan, which the integrator's
# finiteness checks turn into a reported failure, instead of a check on every division
_JIT = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}


@njit(**_JIT)
def orifice_flow(area: float, dp: float, cd: float, rho: float, p_lam: float) -> float:
    """Volumetric flow through a sharp-edged orifice, regularised near zero drop.

    Turbulent law ``q = cd a sqrt(2 |dp| / rho) sign(dp)`` written in the smooth form
    used by Hopsan and Simscape Fluids::

        q = cd * a * sqrt(2 / rho) * dp / (dp**2 + p_lam**2) ** 0.25

    For ``|dp| >> p_lam`` it is the turbulent law (relative error ~ (p_lam/dp)^2 / 4);
    for ``|dp| << p_lam`` it is laminar, ``q ~ cd a sqrt(2/rho) dp / sqrt(p_lam)``,
    so the slope at zero drop is finite.

    Parameters
    ----------
    area : float
        Open area of the orifice [m^2], >= 0.
    dp : float
        Pressure drop across the orifice, upstream minus downstream [Pa].
    cd : float
        Discharge coefficient [-], typically 0.6-0.7.
    rho : float
        Fluid density [kg/m^3].
    p_lam : float
        Laminar transition pressure [Pa], > 0 (Hopsan default 1e4 Pa).

    Returns
    -------
    float
        Flow in the direction of the drop [m^3/s].

    Examples
    --------
    Hopsan's 4/3 valve at full opening: area pi*0.01*(1.0e-3 + 0.1e-3) m^2,
    10 MPa across the edge, Cq 0.67, rho 890 kg/m^3:

    >>> q = orifice_flow(math.pi * 0.01 * 1.1e-3, 10e6, 0.67, 890.0, 1e4)
    >>> round(q * 1e3, 2)
    3.47
    """
    return cd * area * math.sqrt(2.0 / rho) * dp / math.sqrt(math.sqrt(dp * dp + p_lam * p_lam))


@njit(**_JIT)
def _edge(gradient: float, opening: float) -> float:
    return gradient * opening if opening > 0.0 else 0.0


@njit(**_JIT)
def spool_edge_areas(
    x_spool: float,
    x_max: float,
    gradient_1: float,
    gradient_2: float,
    lap_s1: float,
    lap_r1: float,
    lap_s2: float,
    lap_r2: float,
) -> tuple[float, float, float, float]:
    """Opening areas of the four metering edges of a 4-way spool valve.

    A positive spool position opens supply to chamber 1 (P->A) and chamber 2 to
    return (B->T). Each edge opens once the spool passes its lap::

        a_s1 = w1 max(0,  x - lap_s1)     a_r1 = w1 max(0, -x - lap_r1)
        a_s2 = w2 max(0, -x - lap_s2)     a_r2 = w2 max(0,  x - lap_r2)

    with the spool position first limited to ``[-x_max, x_max]``. A positive lap is
    an overlap (dead band), a negative lap an underlap (open at null, Merritt 1967).

    Parameters
    ----------
    x_spool : float
        Spool position [m].
    x_max : float
        Maximum spool stroke from null [m], > 0.
    gradient_1, gradient_2 : float
        Area gradients of the edges serving chamber 1 and chamber 2 [m^2/m]; for a
        full-annulus port on a spool of diameter d the gradient is pi d.
    lap_s1, lap_r1, lap_s2, lap_r2 : float
        Lap of each edge [m]: > 0 overlapped, 0 critical, < 0 underlapped.

    Returns
    -------
    tuple of float
        Areas ``(a_s1, a_r1, a_s2, a_r2)`` [m^2].
    """
    x = min(max(x_spool, -x_max), x_max)
    return (
        _edge(gradient_1, x - lap_s1),
        _edge(gradient_1, -x - lap_r1),
        _edge(gradient_2, -x - lap_s2),
        _edge(gradient_2, x - lap_r2),
    )


@njit(**_JIT)
def cavitation_factor(p: float, p_vapour: float, p_width: float) -> float:
    """Fraction of the fluid's bulk modulus that remains at absolute pressure ``p``.

    Near the vapour (gas release) pressure the fluid stops being a stiff liquid:
    released gas and vapour make it very compliant. We model this with a smooth
    effective-bulk-modulus factor that vanishes quadratically at the vapour pressure::

        f(p) = 1 - exp(-z^2),   z = (p - p_vapour) / p_width,   p > p_vapour

    ``f`` is 1 to machine precision six widths above the vapour pressure. Near the
    floor ``dp/dt = f beta q / V ~ z^2``, so a finite outflow drives the pressure
    onto the vapour pressure only asymptotically: it never crosses it (the flow
    drawn out is taken from a growing vapour cavity, which must be refilled before
    the pressure rises again). Below the floor, which only trial stages of an
    integrator visit, the factor is held at 1e-9 so the capacitance stays finite.

    Parameters
    ----------
    p : float
        Absolute pressure [Pa].
    p_vapour : float
        Vapour / gas-release pressure [Pa] (absolute).
    p_width : float
        Width of the transition [Pa], > 0.

    Returns
    -------
    float
        Factor in [1e-9, 1] [-].
    """
    z = (p - p_vapour) / p_width
    if z > 6.5:
        return 1.0
    if z <= 0.0:
        return 1e-9
    return max(-math.expm1(-z * z), 1e-9)


@njit(**_JIT)
def chamber_pressure_rate(net_inflow: float, capacitance: float) -> float:
    """Pressure rate of a fluid chamber, ``dp/dt = q_net / C``.

    For a volume ``V`` of fluid of effective bulk modulus ``beta`` the capacitance is
    ``C = V / beta``; the paper (Wells et al. 1990) gives ``C_F`` directly.

    Parameters
    ----------
    net_inflow : float
        Valve inflow minus outflow minus the rate of volume growth of the chamber
        (piston and accumulator motion) minus leakage [m^3/s].
    capacitance : float
        Fluid capacitance [m^3/Pa], > 0.

    Returns
    -------
    float
        Pressure rate [Pa/s].
    """
    return net_inflow / capacitance


@njit(**_JIT)
def accumulator_force(
    p: float,
    p_ambient: float,
    area: float,
    x: float,
    v: float,
    stiffness: float,
    damping: float,
    preload: float,
) -> float:
    """Net force on a spring-loaded accumulator piston, positive when it yields.

    ``F = (p - p_ambient) A - K x - B v - F_pre``: the chamber pressure pushes the
    piston against a spring of stiffness ``K`` preloaded by ``F_pre``; its back face
    is vented to ambient. Travel limits are applied by :func:`end_stop_force`.

    Parameters
    ----------
    p : float
        Chamber pressure [Pa] (absolute).
    p_ambient : float
        Pressure on the vented side [Pa] (absolute).
    area : float
        Accumulator piston area [m^2].
    x : float
        Accumulator piston displacement, positive when fluid is taken in [m].
    v : float
        Accumulator piston velocity [m/s].
    stiffness : float
        Spring stiffness [N/m].
    damping : float
        Viscous damping [N s/m].
    preload : float
        Spring force at ``x = 0`` [N].

    Returns
    -------
    float
        Net force [N].
    """
    return (p - p_ambient) * area - stiffness * x - damping * v - preload


@njit(**_JIT)
def smooth_sign(v: float, v_scale: float) -> float:
    """``tanh(v / v_scale)``: a sign function with a finite slope at zero.

    Parameters
    ----------
    v : float
        Velocity [m/s].
    v_scale : float
        Regularisation velocity [m/s], > 0.

    Returns
    -------
    float
        Value in (-1, 1) [-].
    """
    return math.tanh(v / v_scale)


@njit(**_JIT)
def friction_force(
    v: float,
    viscous: float,
    coulomb: float,
    stribeck_peak: float,
    stribeck_velocity: float,
    v_scale: float,
) -> float:
    """Piston seal friction opposing motion: viscous, Coulomb and Stribeck terms.

    ``F = B v + tanh(v/v_s) [F_c + (F_s - F_c) exp(-(v/v_st)^2)]``, the smooth
    regularisation used by Simscape's Translational Friction block. With
    ``stribeck_peak <= coulomb`` the Stribeck term is off.

    Parameters
    ----------
    v : float
        Piston velocity [m/s].
    viscous : float
        Viscous friction coefficient [N s/m].
    coulomb : float
        Coulomb (sliding) friction force [N].
    stribeck_peak : float
        Breakaway friction force [N]; set equal to ``coulomb`` for none.
    stribeck_velocity : float
        Stribeck velocity [m/s], > 0.
    v_scale : float
        Regularisation velocity of the sign function [m/s], > 0.

    Returns
    -------
    float
        Friction force acting against positive velocity [N].
    """
    dry = coulomb
    if stribeck_peak > coulomb:
        r = v / stribeck_velocity
        dry = coulomb + (stribeck_peak - coulomb) * math.exp(-r * r)
    return viscous * v + dry * math.tanh(v / v_scale)


@njit(**_JIT)
def end_stop_force(
    x: float, v: float, x_min: float, x_max: float, stiffness: float, damping: float
) -> float:
    """Contact force of stiff, damped end stops that only ever push.

    Beyond a limit the stop acts as a spring-damper, ``K pen + B v_pen``, limited to
    push the body back (never pull it onto the stop). Inside the travel it is zero.

    Parameters
    ----------
    x : float
        Position [m].
    v : float
        Velocity [m/s].
    x_min, x_max : float
        Travel limits [m]; use +-inf for none.
    stiffness : float
        Contact stiffness [N/m].
    damping : float
        Contact damping [N s/m].

    Returns
    -------
    float
        Force on the body, positive in +x [N].
    """
    if x > x_max:
        return -max(stiffness * (x - x_max) + damping * v, 0.0)
    if x < x_min:
        return max(stiffness * (x_min - x) - damping * v, 0.0)
    return 0.0


# --------------------------------------------------------------------------- real hardware
# (docs/components.md: the gas accumulator, relief valves, lines, valve imperfections and the
# effective bulk modulus of oil with entrained air)


@njit(**_JIT)
def air_volume_ratio(p: float, air_fraction: float, n: float, p_ambient: float) -> float:
    """Free-air volume over liquid volume at pressure ``p``: ``x/(1-x) (p_a/p)^(1/n)``.

    Parameters
    ----------
    p : float
        Absolute pressure [Pa], > 0.
    air_fraction : float
        Volume fraction ``x`` of free air at ``p_ambient`` [-], 0 <= x < 1.
    n : float
        Polytropic exponent of the air [-], 1 (isothermal) .. 1.4 (adiabatic).
    p_ambient : float
        Pressure at which ``air_fraction`` is given [Pa].

    Returns
    -------
    float
        Volume ratio [-].
    """
    return air_fraction / (1.0 - air_fraction) * (p_ambient / p) ** (1.0 / n)


@njit(**_JIT)
def effective_bulk_modulus(p: float, beta: float, air_fraction: float, n: float, p_ambient: float,
                           p_floor: float) -> float:
    """Bulk modulus of oil with entrained free air (Merritt 1967, sec. 2.5).

    A liquid volume ``V_l`` of modulus ``beta`` with free air ``V_a`` compressed
    polytropically, ``V_a ~ p^(-1/n)``, has ``-V dp/dV = (V_l + V_a) / (V_l/beta + V_a/(n p))``::

        r = x/(1-x) (p_a/p)^(1/n),     beta_e = beta (1 + r) / (1 + r beta / (n p))

    It equals ``beta`` without air and falls steeply at low pressure (1 % of air at
    ambient pressure, n = 1.4, in a 1.2 GPa oil: 0.45 GPa at 1 MPa, 1.18 GPa at 16 MPa).

    Parameters
    ----------
    p : float
        Absolute pressure [Pa]; read as at least ``p_floor``.
    beta : float
        Bulk modulus of the air-free liquid [Pa].
    air_fraction : float
        Volume fraction of free air at ``p_ambient`` [-], 0 <= x < 1.
    n : float
        Polytropic exponent of the air [-].
    p_ambient : float
        Reference pressure of ``air_fraction`` [Pa].
    p_floor : float
        Lowest pressure the law is evaluated at [Pa] (the vapour pressure), > 0.

    Returns
    -------
    float
        Effective bulk modulus [Pa].

    Examples
    --------
    >>> round(effective_bulk_modulus(16e6, 1.2e9, 0.01, 1.4, 101325.0, 3e3) / 1e9, 2)
    1.18
    """
    if air_fraction <= 0.0:
        return beta
    pe = max(p, p_floor)
    r = air_volume_ratio(pe, air_fraction, n, p_ambient)
    return beta * (1.0 + r) / (1.0 + r * beta / (n * pe))


@njit(**_JIT)
def gas_pressure(fluid_volume: float, gas_volume: float, precharge: float, n: float, theta: float,
                 thermal: bool) -> float:
    """Gas pressure of a gas-charged accumulator holding ``fluid_volume`` of liquid.

    Polytropic: ``p0 (V0 / (V0 - Vf))^n``; with the thermal model (a gas temperature
    state ``theta = T / T_wall``): the ideal gas law ``p0 (V0 / (V0 - Vf)) theta``.

    Parameters
    ----------
    fluid_volume : float
        Liquid in the accumulator [m^3] (0 at precharge).
    gas_volume : float
        Gas volume at precharge ``V0`` [m^3].
    precharge : float
        Precharge pressure ``p0`` [Pa] (absolute).
    n : float
        Polytropic exponent [-] (unused with the thermal model).
    theta : float
        Gas temperature over the wall temperature [-] (thermal model only).
    thermal : bool
        Whether the thermal model is used.

    Returns
    -------
    float
        Gas pressure [Pa] (absolute).
    """
    ratio = gas_volume / (gas_volume - fluid_volume)
    if thermal:
        return precharge * ratio * theta
    return precharge * ratio ** n


@njit(**_JIT)
def gas_temperature_rate(theta: float, inflow: float, gas_volume_now: float, gamma: float, tau: float) -> float:
    """Rate of the gas temperature ratio ``theta`` of the thermal-time-constant model.

    Energy balance of an ideal gas exchanging heat with a wall at ``T_wall``
    (Pourmovahed & Otis 1990): ``dtheta/dt = (1 - theta)/tau - (gamma - 1) theta (dVg/dt)/Vg``,
    with ``dVg/dt = -inflow``. Fast motions are adiabatic, slow ones isothermal.

    Parameters
    ----------
    theta : float
        T / T_wall [-].
    inflow : float
        Liquid inflow into the accumulator [m^3/s] (compresses the gas).
    gas_volume_now : float
        Present gas volume [m^3], > 0.
    gamma : float
        Heat capacity ratio of the gas [-] (1.4 for nitrogen).
    tau : float
        Thermal time constant [s], > 0.

    Returns
    -------
    float
        d theta / dt [1/s].
    """
    return (1.0 - theta) / tau + (gamma - 1.0) * theta * inflow / gas_volume_now


@njit(**_JIT)
def relief_opening_rate(p: float, s: float, cracking: float, full_flow: float, hysteresis: float,
                        tau: float) -> float:
    """Opening rate of a relief valve: a first-order lag with a play of ``hysteresis``.

    The valve opens along ``s_up = clip((p - p_c)/(p_f - p_c), 0, 1)`` as pressure rises
    and closes along ``s_dn`` (the same line ``hysteresis`` lower) as it falls; between
    the two the poppet stays put::

        ds/dt = (max(s_up - s, 0) + min(s_dn - s, 0)) / tau

    The rate is continuous in ``p`` and ``s`` (no chattering at the cracking pressure).

    Parameters
    ----------
    p : float
        Pressure at the valve inlet [Pa].
    s : float
        Opening [-], 0 closed .. 1 at full flow.
    cracking : float
        Cracking pressure ``p_c`` [Pa].
    full_flow : float
        Pressure of full opening ``p_f`` [Pa], > ``p_c``.
    hysteresis : float
        Pressure band between opening and closing [Pa], >= 0.
    tau : float
        Time constant of the opening [s], > 0.

    Returns
    -------
    float
        ds/dt [1/s].
    """
    span = full_flow - cracking
    s_up = min(max((p - cracking) / span, 0.0), 1.0)
    s_dn = min(max((p - cracking + hysteresis) / span, 0.0), 1.0)
    return (max(s_up - s, 0.0) + min(s_dn - s, 0.0)) / tau


@njit(**_JIT)
def dead_band(u: float, width: float) -> float:
    """Valve command after a dead band of full ``width`` (fractions of the full command).

    Zero for ``|u| <= width/2``; beyond it the command is shifted and rescaled so
    that a full command still opens fully: ``sign(u) (|u| - w/2) / (1 - w/2)``.

    Parameters
    ----------
    u : float
        Normalised command [-], -1 .. 1.
    width : float
        Full width of the dead band [-], 0 <= width < 1.

    Returns
    -------
    float
        Command after the dead band [-].
    """
    half = 0.5 * width
    if u > half:
        return (u - half) / (1.0 - half)
    if u < -half:
        return (u + half) / (1.0 - half)
    return 0.0


@njit(**_JIT)
def play_engagement(gap: float, rate: float, width: float) -> float:
    """How far a play operator of full ``width`` is engaged: 0 (free) .. 1 (dragging its output).

    A play (backlash) element's output ``y`` follows its input ``u`` only once ``u``
    has moved ``width/2`` away from it, in the direction of motion. As an ODE,
    ``dy/dt = engagement * du/dt``; the engagement ramps over the last 1 % of the
    half-band (``eps = width/100``) so that the rate is continuous (no chattering) and
    the loop it draws is ``width`` wide to within ``eps``.

    Parameters
    ----------
    gap : float
        ``u - y`` [any unit].
    rate : float
        ``du/dt`` [unit/s].
    width : float
        Full width of the play [same unit], > 0.

    Returns
    -------
    float
        Engagement in [0, 1] [-].
    """
    eps = 0.01 * width
    edge = 0.5 * width - eps
    if rate > 0.0:
        return min(max((gap - edge) / eps, 0.0), 1.0)
    if rate < 0.0:
        return min(max((-gap - edge) / eps, 0.0), 1.0)
    return 0.0


@njit(**_JIT)
def seat_force(x: float, v: float, x_min: float, x_max: float, stiffness: float, alpha: float) -> float:
    """Contact force of a seat without a force jump at contact (Hunt & Crossley 1975), pushing only.

    Beyond a limit by ``pen``: ``k pen (1 + alpha v_pen)``, with ``v_pen`` the rate of
    penetration, limited to push back. Unlike the Kelvin-Voigt stop of
    :func:`end_stop_force` (``k pen + b v_pen``, which jumps by ``b v`` at the instant of
    contact), its damping grows with the penetration from zero, so the force is continuous
    at contact: an error-controlled integrator steps onto the seat at any tolerance (with the
    jump, a gas accumulator closing at 1e-4 m^3/s needed steps below 1e-15 s at rtol 1e-10).

    Parameters
    ----------
    x, v : float
        Position and rate [any unit, unit/s] (a gas accumulator: fluid volume and inflow).
    x_min, x_max : float
        Limits (``-inf``/``inf`` for none).
    stiffness : float
        Contact stiffness [force unit per unit].
    alpha : float
        Hunt-Crossley damping factor [s per unit], >= 0.

    Returns
    -------
    float
        Force on the body, positive in +x.
    """
    if x > x_max:
        return -max(stiffness * (x - x_max) * (1.0 + alpha * v), 0.0)
    if x < x_min:
        return max(stiffness * (x_min - x) * (1.0 - alpha * v), 0.0)
    return 0.0
