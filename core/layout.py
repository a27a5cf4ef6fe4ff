"""Index layout of the kernel's flat arrays (parameters, state, output channels).

The fused kernel takes plain float64 arrays so that it holds no Python object; these
module-level integers are compile-time constants for numba. ``pack`` fills the
parameter vector from a :class:`~core.params.SimParams`.
"""

from __future__ import annotations

import math

import numpy as np

# -- parameter vector P --------------------------------------------------------------
P_T, P_NSUB, P_PD, P_ENV, P_OP, P_YSRC = 0, 1, 2, 3, 4, 5
P_Y1, P_W1, P_Y2, P_W2, P_SIG1, P_SIG2, P_SIG3 = 6, 7, 8, 9, 10, 11, 12
P_GDIS, P_GREAC, P_ALPHA, P_BETA, P_GAMMA, P_LPWC = 13, 14, 15, 16, 17, 18
# operator
P_FCONST, P_KH, P_DH, P_FHMAX, P_TAU, P_KHAM = 19, 20, 21, 22, 23, 24
P_HPER, P_HBACK, P_HSTRIKE, P_HDUR, P_HPUSH = 25, 26, 27, 28, 29
# environment
P_WALL_X, P_WALL_K, P_WALL_D, P_SPR_X, P_SPR_K = 30, 31, 32, 33, 34
P_NAIL_X, P_NAIL_K, P_NAIL_D, P_R0, P_R1, P_NAIL_LEN, P_WOOD_K = 35, 36, 37, 38, 39, 40, 41
# plant blocks: master at PM, slave at PS, field offsets below
PM, PS = 48, 72
M_MASS, M_MASS_N, M_KT, M_KT_N, M_B, M_B_N, M_FC, M_FC_N = 0, 1, 2, 3, 4, 5, 6, 7
M_GRAV, M_FMAX, M_ENC, M_GV, M_XMIN, M_XMAX, M_KSTOP, M_DSTOP = 8, 9, 10, 11, 12, 13, 14, 15
N_PARAMS = 96

# -- state vector S ------------------------------------------------------------------
S_STEP, S_DEPTH, S_TARGET_CMD, S_TARGET, S_HAM_T0, S_FAULT, S_FAULT_STEP = 0, 1, 2, 3, 4, 5, 6
# plant blocks: master at SM, slave at SS
SM, SS = 16, 40
X_X, X_V, X_ENC, X_VEST, X_DOB, X_RFOB, X_U = 0, 1, 2, 3, 4, 5, 6
X_F, X_YANK, X_Q, X_QD, X_QDD, X_LP_PREV, X_LP1, X_LP2, X_LP3, X_FDIS = (
    7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
N_STATE = 64

# -- output channels (rows of the sample array) --------------------------------------
CHANNELS = ("t", "x_m", "x_s", "v_m", "v_s", "f_m", "f_s", "yank_m", "yank_s",
            "f_op", "f_env", "nail_depth", "target", "u_m", "u_s")
(C_T, C_XM, C_XS, C_VM, C_VS, C_FM, C_FS, C_YM, C_YS, C_FOP, C_FENV, C_DEPTH,
 C_TARGET, C_UM, C_US) = range(len(CHANNELS))
N_CHANNELS = len(CHANNELS)
CHANNEL_DOC = {
    "t": "time [s]",
    "x_m": "master position, encoder [m]", "x_s": "slave position, encoder [m]",
    "v_m": "master velocity, pseudo-derivative [m/s]", "v_s": "slave velocity [m/s]",
    "f_m": "master reaction force, RFOB (eq. 9) [N]", "f_s": "slave reaction force, RFOB [N]",
    "yank_m": "master yank, filtered [N/s]", "yank_s": "slave yank, filtered [N/s]",
    "f_op": "true operator force on the master, +x [N]",
    "f_env": "true environment force on the slave, against +x [N]",
    "nail_depth": "nail depth in the wood [m]", "target": "operator hand target [m]",
    "u_m": "master motor force command after saturation [N]", "u_s": "slave motor force [N]",
}

# -- enumerations ----------------------------------------------------------------------
ENVIRONMENTS = {"free": 0, "wall": 1, "spring": 2, "nail": 3}
OPERATORS = {"none": 0, "constant": 1, "hand": 2, "hammer": 3}
YANK_SOURCE_CODES = {"abg": 0, "euler_lp": 1}

# -- faults ------------------------------------------------------------------------------
FAULTS = {0: "", 1: "non-finite state", 2: "position beyond the end stops",
          3: "velocity beyond 20 m/s", 4: "force estimate beyond 1e4 N"}


def _plant(P, base, pp):
    vals = (pp.mass_kg, pp.mass_n_kg, pp.force_constant_NpA, pp.force_constant_n_NpA,
            pp.viscous_Nspm, pp.viscous_n_Nspm, pp.coulomb_N, pp.coulomb_n_N,
            pp.gravity_mps2, pp.force_limit_N, pp.encoder_m, pp.velocity_cutoff_radps,
            pp.x_min_m, pp.x_max_m, pp.stop_stiffness_Npm, pp.stop_damping_Nspm)
    P[base:base + len(vals)] = vals


def pack(params, environment: str, operator: str, P=None) -> np.ndarray:
    """Fill (or create) the kernel's parameter vector."""
    if P is None:
        P = np.zeros(N_PARAMS)
    c, f, o, e = params.controller, params.filter, params.operator, params.environment
    s1, s2, s3 = c.sigmas
    P[P_T] = params.T_s
    P[P_NSUB] = params.substeps
    P[P_PD] = 1.0 if c.force_control == "PD" else 0.0
    P[P_ENV] = ENVIRONMENTS[environment]
    P[P_OP] = OPERATORS[operator]
    P[P_YSRC] = YANK_SOURCE_CODES[f.yank_source]
    P[P_Y1], P[P_W1], P[P_Y2], P[P_W2] = c.y1, c.w1, c.y2, c.w2
    P[P_SIG1], P[P_SIG2], P[P_SIG3] = s1, s2, s3
    P[P_GDIS], P[P_GREAC] = params.observers.g_dis_radps, params.observers.g_reac_radps
    P[P_ALPHA], P[P_BETA], P[P_GAMMA], P[P_LPWC] = f.alpha, f.beta, f.gamma, f.lp_cutoff_radps
    P[P_FCONST], P[P_KH], P[P_DH] = o.constant_force_N, o.hand_stiffness_Npm, o.hand_damping_Nspm
    P[P_FHMAX], P[P_TAU], P[P_KHAM] = o.hand_force_limit_N, o.hand_target_tau_s, o.hammer_stiffness_Npm
    P[P_HPER], P[P_HBACK], P[P_HSTRIKE] = o.hammer_period_s, o.hammer_back_m, o.hammer_strike_m
    P[P_HDUR], P[P_HPUSH] = o.hammer_duration_s, o.hammer_push_m
    P[P_WALL_X], P[P_WALL_K], P[P_WALL_D] = e.wall_m, e.wall_stiffness_Npm, e.wall_damping_Nspm
    P[P_SPR_X], P[P_SPR_K] = e.spring_m, e.spring_stiffness_Npm
    P[P_NAIL_X], P[P_NAIL_K], P[P_NAIL_D] = e.nail_m, e.nail_stiffness_Npm, e.nail_damping_Nspm
    P[P_R0], P[P_R1], P[P_NAIL_LEN], P[P_WOOD_K] = (e.nail_r0_N, e.nail_r1_Npm,
                                                   e.nail_length_m, e.wood_stiffness_Npm)
    _plant(P, PM, params.master)
    _plant(P, PS, params.slave)
    assert all(math.isfinite(v) for v in P)
    return P
