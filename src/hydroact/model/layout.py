"""Index layout of the state, output and parameter vectors of the actuator model.

Integer constants here are module globals so that numba folds them into the
compiled code. Names (``STATE_NAMES``, ``OUTPUT_NAMES``) are what users see in a
:class:`~hydroact.result.Result`.
"""

from __future__ import annotations

# --- states -------------------------------------------------------------------
X = 0          # piston / load position from mid-stroke [m]
V = 1          # velocity [m/s]
P1 = 2         # chamber 1 pressure [Pa]
P2 = 3         # chamber 2 pressure [Pa]
XA1 = 4        # accumulator 1 displacement [m]
VA1 = 5
XA2 = 6
VA2 = 7
U0 = 8         # valve channel openings: spool position [m] or areas [m^2], 4 channels
UD0 = 12       # valve channel rates (second-order servovalve), 4 channels
Z = 16         # controller integrator state [m s]
VOL_IN1 = 17   # integral of valve inflow to chamber 1 [m^3]
VOL_IN2 = 18
VOL_LEAK = 19  # integral of cross-piston leakage 1 -> 2 [m^3]
E_SUPPLY = 20  # energy drawn from the supplies (gauge pressure x flow) [J]
E_THR0 = 21    # energy throttled in valves s1, r1, s2, r2 [J]
N_STATES = 25
N_DYNAMIC = 17  # states 0..16 may be implicit; the rest are quadratures

STATE_NAMES = (
    "x", "v", "p1", "p2", "xa1", "va1", "xa2", "va2",
    "valve_s1", "valve_r1", "valve_s2", "valve_r2",
    "valve_rate_s1", "valve_rate_r1", "valve_rate_s2", "valve_rate_r2",
    "integral_error", "volume_in_1", "volume_in_2", "volume_leak",
    "energy_supply", "energy_throttle_s1", "energy_throttle_r1",
    "energy_throttle_s2", "energy_throttle_r2",
)
STATE_UNITS = (
    "m", "m/s", "Pa", "Pa", "m", "m/s", "m", "m/s",
    "m|m^2", "m|m^2", "m|m^2", "m|m^2", "m/s|m^2/s", "m/s|m^2/s", "m/s|m^2/s", "m/s|m^2/s",
    "m*s", "m^3", "m^3", "m^3", "J", "J", "J", "J", "J",
)

# --- outputs ------------------------------------------------------------------
O_XD = 0
O_FD = 1
O_U = 2
O_A0 = 3       # areas s1, r1, s2, r2
O_Q0 = 7       # flows s1 (supply->1), r1 (1->return), s2, r2
O_QLEAK = 11
O_FHYD = 12
O_FLOAD = 13
O_FFRIC = 14
O_ACC = 15
O_PLOAD = 16
O_POWER = 17
N_OUTPUTS = 18
OUTPUT_NAMES = (
    "x_command", "force_command", "valve_command",
    "area_s1", "area_r1", "area_s2", "area_r2",
    "flow_s1", "flow_r1", "flow_s2", "flow_r2", "flow_leak",
    "force_actuator", "force_load", "force_friction", "acceleration",
    "load_pressure", "power_supply",
)
OUTPUT_UNITS = (
    "m", "N", "-", "m^2", "m^2", "m^2", "m^2",
    "m^3/s", "m^3/s", "m^3/s", "m^3/s", "m^3/s", "N", "N", "N", "m/s^2", "Pa", "W",
)

# --- parameters -----------------------------------------------------------------
K_PROBLEM = 0          # which problem the generic integrator solves (0 = actuator)
K_RHO = 1
K_BETA = 2
K_PAMB = 3
K_PVAP = 4
K_PCAVW = 5
K_PS1 = 6
K_PS2 = 7
K_PR1 = 8
K_PR2 = 9
K_A1 = 10
K_A2 = 11
K_STROKE = 12
K_MP = 13
K_BVISC = 14
K_FC = 15
K_FS = 16
K_VS = 17
K_VFRIC = 18
K_CLEAK = 19
K_KSTOP = 20
K_BSTOP = 21
K_FEXT = 22
K_V01 = 23
K_V02 = 24
K_CF1 = 25             # <= 0: physical form V / beta
K_CF2 = 26
K_ACC1 = 27            # 10 entries: present, area, mass, damping, stiffness, preload, min, max, kstop, bstop
K_ACC2 = 37
K_CD = 47
K_PLAM = 48
K_ALEAK = 49
K_W1 = 50
K_W2 = 51
K_XSMAX = 52
K_LAP0 = 53            # laps s1, r1, s2, r2
K_AMAX0 = 57           # independent maximum areas s1, r1, s2, r2
K_SVORDER = 61
K_SVTAU = 62
K_SVWN = 63
K_SVZETA = 64
K_ML = 65
K_BL = 66
K_KL = 67
K_CTRL_KIND = 68
K_CTRL = 69            # 16 controller parameters
K_CMD_MODE = 85        # 0 = hold between table nodes, 1 = linear
K_PRESCRIBED = 86      # 1: the load motion is prescribed (disturbance experiment)
K_DIST_T0 = 87
K_DIST_T = 88
K_DIST_V = 89
N_PARAMS = 90

# accumulator block offsets
A_PRESENT = 0
A_AREA = 1
A_MASS = 2
A_DAMP = 3
A_STIFF = 4
A_PRE = 5
A_MIN = 6
A_MAX = 7
A_KSTOP = 8
A_BSTOP = 9
