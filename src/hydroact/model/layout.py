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
N_STATES = 25   # the core states; the optional hardware appends its own (model.blocks)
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
N_OUTPUTS_MAX = N_OUTPUTS + 16  # with the optional hardware's outputs (model.blocks): scratch buffers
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
# Declared by name and size; the offsets below are generated from this table (in order), so
# adding a parameter is one line here and one in the packing, never a renumbering. The core
# vector is followed, per configuration, by the blocks of the optional components it uses
# (:mod:`hydroact.model.blocks`); their offsets are written into the slots ``K_*_BLOCK``.
ACC_BLOCK = 17   # accumulator block: see the A_* offsets below
PARAMS = (
    ("problem", 1),        # which problem the generic integrator solves (0 = actuator)
    ("rho", 1), ("beta", 1), ("pamb", 1), ("pvap", 1), ("pcavw", 1),
    ("ps1", 1), ("ps2", 1), ("pr1", 1), ("pr2", 1),
    ("a1", 1), ("a2", 1), ("stroke", 1), ("mp", 1), ("bvisc", 1), ("fc", 1), ("fs", 1), ("vs", 1),
    ("vfric", 1), ("cleak", 1), ("kstop", 1), ("bstop", 1), ("fext", 1),
    ("v01", 1), ("v02", 1),
    ("cf1", 1), ("cf2", 1),   # <= 0: physical form V / beta
    ("acc1", ACC_BLOCK), ("acc2", ACC_BLOCK),
    ("cd", 1), ("plam", 1), ("aleak", 1), ("w1", 1), ("w2", 1), ("xsmax", 1),
    ("lap0", 4),           # laps s1, r1, s2, r2
    ("amax0", 4),          # independent maximum areas s1, r1, s2, r2
    ("svorder", 1), ("svtau", 1), ("svwn", 1), ("svzeta", 1),
    ("ml", 1), ("bl", 1), ("kl", 1),
    ("ctrl_kind", 1), ("ctrl", 16),   # 16 controller parameters
    ("cmd_mode", 1),       # 0 = hold between table nodes, 1 = linear
    ("prescribed", 1),     # 1: the load motion is prescribed (disturbance experiment)
    ("dist_t0", 1), ("dist_t", 1), ("dist_v", 1),
    # the optional hardware (issue-free defaults: all absent). ext: 1 if any is present, so that
    # a configuration without them takes none of their branches
    ("ext", 1),
    ("air_x", 1), ("air_n", 1),        # entrained air: volume fraction at ambient, polytropic exponent
    ("dead_band", 1),                  # valve command dead band (full width, fraction of full command)
    ("play_state", 1), ("play_w0", 4), # first hysteresis state (-1: none); play widths per channel
    ("qmax", 1),                       # valve flow saturation (inf: none)
    ("relief1_block", 1), ("relief2_block", 1), ("reliefs_block", 1),  # -1: absent
    ("line1_block", 1), ("line2_block", 1),
    ("pump_block", 1), ("accs_block", 1), ("tank_block", 1),
    ("press_states", 1), ("n_press", 1),  # first of the extra pressure states and their count (domain)
)


#: problem codes (``p[K_PROBLEM]``) of the actuator for the compiled integrator: the core alone, or with
#: optional hardware (whose node pressures the domain check then also guards)
PROBLEM_ACTUATOR = 0
PROBLEM_ACTUATOR_HARDWARE = 4


def _offsets(table: tuple[tuple[str, int], ...]) -> tuple[dict[str, int], int]:
    out, k = {}, 0
    for name, size in table:
        out[name] = k
        k += size
    return out, k


_K, N_PARAMS = _offsets(PARAMS)
K_PROBLEM = _K["problem"]
K_RHO = _K["rho"]
K_BETA = _K["beta"]
K_PAMB = _K["pamb"]
K_PVAP = _K["pvap"]
K_PCAVW = _K["pcavw"]
K_PS1 = _K["ps1"]
K_PS2 = _K["ps2"]
K_PR1 = _K["pr1"]
K_PR2 = _K["pr2"]
K_A1 = _K["a1"]
K_A2 = _K["a2"]
K_STROKE = _K["stroke"]
K_MP = _K["mp"]
K_BVISC = _K["bvisc"]
K_FC = _K["fc"]
K_FS = _K["fs"]
K_VS = _K["vs"]
K_VFRIC = _K["vfric"]
K_CLEAK = _K["cleak"]
K_KSTOP = _K["kstop"]
K_BSTOP = _K["bstop"]
K_FEXT = _K["fext"]
K_V01 = _K["v01"]
K_V02 = _K["v02"]
K_CF1 = _K["cf1"]
K_CF2 = _K["cf2"]
K_ACC1 = _K["acc1"]
K_ACC2 = _K["acc2"]
K_CD = _K["cd"]
K_PLAM = _K["plam"]
K_ALEAK = _K["aleak"]
K_W1 = _K["w1"]
K_W2 = _K["w2"]
K_XSMAX = _K["xsmax"]
K_LAP0 = _K["lap0"]
K_AMAX0 = _K["amax0"]
K_SVORDER = _K["svorder"]
K_SVTAU = _K["svtau"]
K_SVWN = _K["svwn"]
K_SVZETA = _K["svzeta"]
K_ML = _K["ml"]
K_BL = _K["bl"]
K_KL = _K["kl"]
K_CTRL_KIND = _K["ctrl_kind"]
K_CTRL = _K["ctrl"]
K_CMD_MODE = _K["cmd_mode"]
K_PRESCRIBED = _K["prescribed"]
K_DIST_T0 = _K["dist_t0"]
K_DIST_T = _K["dist_t"]
K_DIST_V = _K["dist_v"]
K_EXT = _K["ext"]
K_AIR_X = _K["air_x"]
K_AIR_N = _K["air_n"]
K_DEAD_BAND = _K["dead_band"]
K_PLAY_STATE = _K["play_state"]
K_PLAY_W0 = _K["play_w0"]
K_QMAX = _K["qmax"]
K_RELIEF1 = _K["relief1_block"]
K_RELIEF2 = _K["relief2_block"]
K_RELIEFS = _K["reliefs_block"]
K_LINE1 = _K["line1_block"]
K_LINE2 = _K["line2_block"]
K_PUMP = _K["pump_block"]
K_ACCS = _K["accs_block"]
K_TANK = _K["tank_block"]
K_PRESS_STATES = _K["press_states"]
K_N_PRESS = _K["n_press"]

# accumulator block offsets. A spring accumulator: the first ten. A gas accumulator packs
# area 1, mass = port inertance, damping = inlet resistance, stiffness 0, stops in volume
# units, so its states are fluid volume and inflow and the spring law's back pressure is the gas.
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
A_GAS = 10      # 1: gas-charged
A_P0 = 11       # precharge pressure
A_V0 = 12       # gas volume at precharge
A_N = 13        # polytropic exponent (the heat capacity ratio with the thermal model)
A_TAU = 14      # thermal time constant (<= 0: polytropic)
A_THETA = 15    # index of its temperature state (-1: none)
A_IX = 16       # index of its fluid-volume state (its inflow state follows)

# relief valve block: opening state, cracking and full-flow pressures, hysteresis, time constant,
# open area at full flow, node pressure state (-1: chamber by side), drain, energy state
R_STATE = 0
R_PC = 1
R_PF = 2
R_HYS = 3
R_TAU = 4
R_AREA = 5
R_E_STATE = 6
N_RELIEF = 7

# line block: first state (pressures, then flows), segments, and per segment R, L, volume, 1/wall modulus
LN_STATE = 0
LN_N = 1
LN_R = 2
LN_L = 3
LN_VOL = 4
LN_WALL = 5
N_LINE = 6

# pump block: states p_pump, p_supply; which sides it feeds; flow, leakage, volumes, line resistance,
# its energy state
PU_STATE = 0
PU_FEED1 = 1
PU_FEED2 = 2
PU_FLOW = 3
PU_LEAK = 4
PU_VP = 5
PU_RLINE = 6
PU_VS = 7
PU_E_STATE = 8
N_PUMP = 9

# tank block: state p_return, tank pressure, line resistance and volume
TK_STATE = 0
TK_P = 1
TK_R = 2
TK_V = 3
N_TANK = 4
