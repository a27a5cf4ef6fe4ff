"""The fused 10 kHz kernel: master, slave, observers, filters, controller, operator and
environment advanced together, N control periods per call.

``advance(S, P, out, start, n)`` mutates the state vector S, reads the parameter
vector P (layout in :mod:`core.layout`) and writes sample k into ``out[:, start + k]``.
It allocates nothing and holds no Python object, so it runs without the GIL. Per
control period, at t_k:

1. sensors: encoder reading and pseudo-derivative velocity of each plant;
2. DOB and RFOB (eqs. 5-9) with the motor force applied over the last period;
3. yank: alpha-beta-gamma filter (eqs. 34-39) or the Euler + low-pass baseline;
4. controller (eqs. 31-33) -> motor force m_n a_des + f_dis_hat, saturated;
5. physics: ``substeps`` semi-implicit Euler sub-steps with that force held;
6. the divergence guard: a non-finite or runaway state stops the call there.

It returns the number of periods completed; S[S_FAULT] holds the fault code (0: none).
"""

from __future__ import annotations

import math

from numba import njit

from .controller import desired_accelerations
from .environments import environment_force
from .filters import abg_step, euler_lp_step
from .layout import (
    C_DEPTH,
    C_FENV,
    C_FM,
    C_FOP,
    C_FS,
    C_T,
    C_TARGET,
    C_UM,
    C_US,
    C_VM,
    C_VS,
    C_XM,
    C_XS,
    C_YM,
    C_YS,
    M_B,
    M_B_N,
    M_DSTOP,
    M_ENC,
    M_FC,
    M_FC_N,
    M_FMAX,
    M_GRAV,
    M_GV,
    M_KSTOP,
    M_KT,
    M_KT_N,
    M_MASS,
    M_MASS_N,
    M_XMAX,
    M_XMIN,
    P_ALPHA,
    P_BETA,
    P_DH,
    P_ENV,
    P_FCONST,
    P_FHMAX,
    P_GAMMA,
    P_GDIS,
    P_GREAC,
    P_HBACK,
    P_HDUR,
    P_HPER,
    P_HPUSH,
    P_HSTRIKE,
    P_KH,
    P_KHAM,
    P_LPWC,
    P_NAIL_D,
    P_NAIL_K,
    P_NAIL_LEN,
    P_NAIL_X,
    P_NSUB,
    P_OP,
    P_PD,
    P_R0,
    P_R1,
    P_SIG1,
    P_SIG2,
    P_SIG3,
    P_SPR_K,
    P_SPR_X,
    P_T,
    P_TAU,
    P_W1,
    P_W2,
    P_WALL_D,
    P_WALL_K,
    P_WALL_X,
    P_WOOD_K,
    P_Y1,
    P_Y2,
    P_YSRC,
    PM,
    PS,
    S_DEPTH,
    S_FAULT,
    S_FAULT_STEP,
    S_HAM_T0,
    S_STEP,
    S_TARGET,
    S_TARGET_CMD,
    SM,
    SS,
    X_DOB,
    X_ENC,
    X_F,
    X_FDIS,
    X_LP1,
    X_LP2,
    X_LP3,
    X_LP_PREV,
    X_Q,
    X_QD,
    X_QDD,
    X_RFOB,
    X_U,
    X_V,
    X_VEST,
    X_X,
    X_YANK,
)
from .observers import observer_step
from .operators import HAMMER, hammer_target, operator_force
from .plant import acceleration, encoder, friction, pseudo_derivative

FAULT_NONFINITE, FAULT_POSITION, FAULT_VELOCITY, FAULT_FORCE = 1, 2, 3, 4
V_LIMIT = 20.0  # m/s: no 10 N motor gets here
F_LIMIT = 1e4  # N: no estimate of a sane contact gets here
X_MARGIN = 0.05  # m beyond an end stop


@njit(cache=True, inline="always")
def _sense_and_estimate(S, P, s, p, inv_T, a_v, a_dis, a_reac, alpha, beta, gamma,
                        a_lp, T, use_lp):
    """Steps 1-3 for one plant (state block s, parameter block p)."""
    x_enc = encoder(S[s + X_X], P[p + M_ENC])
    v = pseudo_derivative(S[s + X_VEST], x_enc, S[s + X_ENC], inv_T, a_v)
    S[s + X_ENC] = x_enc
    S[s + X_VEST] = v
    u = S[s + X_U]
    mn = P[p + M_MASS_N]
    S[s + X_DOB], S[s + X_FDIS] = observer_step(S[s + X_DOB], u, v, P[P_GDIS] * mn, a_dis)
    u_r = u - friction(v, P[p + M_B_N], P[p + M_FC_N]) + mn * P[p + M_GRAV]
    S[s + X_RFOB], f = observer_step(S[s + X_RFOB], u_r, v, P[P_GREAC] * mn, a_reac)
    S[s + X_F] = f
    S[s + X_Q], S[s + X_QD], S[s + X_QDD] = abg_step(
        S[s + X_Q], S[s + X_QD], S[s + X_QDD], f, T, alpha, beta, gamma)
    S[s + X_LP_PREV], S[s + X_LP1], S[s + X_LP2], S[s + X_LP3] = euler_lp_step(
        S[s + X_LP_PREV], S[s + X_LP1], S[s + X_LP2], S[s + X_LP3], f, inv_T, a_lp)
    S[s + X_YANK] = S[s + X_LP3] if use_lp else S[s + X_QD]


@njit(cache=True, inline="always")
def _motor_force(S, P, s, p, a_des):
    """Current reference (m_n a_des + f_dis_hat)/k_n as a force, saturated."""
    u = P[p + M_MASS_N] * a_des + S[s + X_FDIS]
    f_max = P[p + M_FMAX]
    if u > f_max:
        u = f_max
    elif u < -f_max:
        u = -f_max
    S[s + X_U] = u
    return u * P[p + M_KT] / P[p + M_KT_N]  # what the true force constant makes of it


@njit(nogil=True, cache=True)
def advance(S, P, out, start, n):
    T = P[P_T]
    inv_T = 1.0 / T
    nsub = int(P[P_NSUB])
    dt = T / nsub
    env = int(P[P_ENV])
    op = int(P[P_OP])
    use_lp = P[P_YSRC] == 1.0
    w2 = P[P_W2] * P[P_PD]  # P force control is w2 = 0: one code path
    y1, w1, y2 = P[P_Y1], P[P_W1], P[P_Y2]
    sig1, sig2, sig3 = P[P_SIG1], P[P_SIG2], P[P_SIG3]
    alpha, beta, gamma = P[P_ALPHA], P[P_BETA], P[P_GAMMA]
    a_vm = math.exp(-P[PM + M_GV] * T)
    a_vs = math.exp(-P[PS + M_GV] * T)
    a_dis = 1.0 - math.exp(-P[P_GDIS] * T)
    a_reac = 1.0 - math.exp(-P[P_GREAC] * T)
    a_lp = math.exp(-P[P_LPWC] * T)
    a_tgt = 1.0 - math.exp(-T / P[P_TAU])
    f_const, k_hand, k_ham, d_hand, f_hmax = (P[P_FCONST], P[P_KH], P[P_KHAM], P[P_DH],
                                              P[P_FHMAX])
    m_m, b_m, fc_m, g_m = P[PM + M_MASS], P[PM + M_B], P[PM + M_FC], P[PM + M_GRAV]
    m_s, b_s, fc_s, g_s = P[PS + M_MASS], P[PS + M_B], P[PS + M_FC], P[PS + M_GRAV]
    lo_m, hi_m, ks_m, ds_m = P[PM + M_XMIN], P[PM + M_XMAX], P[PM + M_KSTOP], P[PM + M_DSTOP]
    lo_s, hi_s, ks_s, ds_s = P[PS + M_XMIN], P[PS + M_XMAX], P[PS + M_KSTOP], P[PS + M_DSTOP]
    x_w, k_w, d_w, x_e, k_e = P[P_WALL_X], P[P_WALL_K], P[P_WALL_D], P[P_SPR_X], P[P_SPR_K]
    x_n, k_n, d_n = P[P_NAIL_X], P[P_NAIL_K], P[P_NAIL_D]
    r0, r1, length, k_wood = P[P_R0], P[P_R1], P[P_NAIL_LEN], P[P_WOOD_K]

    for i in range(n):
        step = S[S_STEP]
        t = step * T
        # 1-3: sensors, observers, yank
        _sense_and_estimate(S, P, SM, PM, inv_T, a_vm, a_dis, a_reac, alpha, beta, gamma,
                            a_lp, T, use_lp)
        _sense_and_estimate(S, P, SS, PS, inv_T, a_vs, a_dis, a_reac, alpha, beta, gamma,
                            a_lp, T, use_lp)
        # 4: controller, eqs. (31)-(33)
        e_p = S[SM + X_ENC] - S[SS + X_ENC]
        e_v = S[SM + X_VEST] - S[SS + X_VEST]
        e_f = S[SM + X_F] + S[SS + X_F]
        e_y = S[SM + X_YANK] + S[SS + X_YANK]
        a_m, a_s = desired_accelerations(e_p, e_v, e_f, e_y, y1, w1, y2, w2, sig1, sig2, sig3)
        u_m = _motor_force(S, P, SM, PM, a_m)
        u_s = _motor_force(S, P, SS, PS, a_s)
        # operator target: scripted or commanded, then smoothed
        if op == HAMMER:
            S[S_TARGET_CMD] = hammer_target(t, S[S_HAM_T0], P[P_HPER], P[P_HBACK],
                                            P[P_HSTRIKE], P[P_HDUR], P[P_HPUSH])
        S[S_TARGET] += a_tgt * (S[S_TARGET_CMD] - S[S_TARGET])
        x_t = S[S_TARGET]
        # 5: physics sub-steps, motor forces held
        xm, vm, xs, vs, depth = S[SM + X_X], S[SM + X_V], S[SS + X_X], S[SS + X_V], S[S_DEPTH]
        f_op0 = 0.0
        f_env0 = 0.0
        for j in range(nsub):
            f_op = operator_force(op, x_t, xm, vm, f_const, k_hand, k_ham, d_hand, f_hmax)
            f_env, depth = environment_force(env, xs, vs, depth, x_w, k_w, d_w, x_e, k_e,
                                             x_n, k_n, d_n, r0, r1, length, k_wood)
            if j == 0:
                f_op0 = f_op
                f_env0 = f_env
            vm += dt * acceleration(xm, vm, u_m, -f_op, m_m, b_m, fc_m, g_m,
                                    lo_m, hi_m, ks_m, ds_m)
            vs += dt * acceleration(xs, vs, u_s, f_env, m_s, b_s, fc_s, g_s,
                                    lo_s, hi_s, ks_s, ds_s)
            xm += dt * vm
            xs += dt * vs
        S[SM + X_X], S[SM + X_V], S[SS + X_X], S[SS + X_V], S[S_DEPTH] = xm, vm, xs, vs, depth
        S[S_STEP] = step + 1.0
        # sample k (what the controller saw at t_k, the true forces at t_k)
        c = start + i
        out[C_T, c] = t
        out[C_XM, c] = S[SM + X_ENC]
        out[C_XS, c] = S[SS + X_ENC]
        out[C_VM, c] = S[SM + X_VEST]
        out[C_VS, c] = S[SS + X_VEST]
        out[C_FM, c] = S[SM + X_F]
        out[C_FS, c] = S[SS + X_F]
        out[C_YM, c] = S[SM + X_YANK]
        out[C_YS, c] = S[SS + X_YANK]
        out[C_FOP, c] = f_op0
        out[C_FENV, c] = f_env0
        out[C_DEPTH, c] = depth
        out[C_TARGET, c] = x_t
        out[C_UM, c] = u_m
        out[C_US, c] = u_s
        # 6: divergence guard
        fault = 0
        if not (math.isfinite(xm) and math.isfinite(xs) and math.isfinite(vm)
                and math.isfinite(vs) and math.isfinite(S[SM + X_F] + S[SS + X_F]
                                                        + S[SM + X_YANK] + S[SS + X_YANK])):
            fault = FAULT_NONFINITE
        elif (xm < lo_m - X_MARGIN or xm > hi_m + X_MARGIN or xs < lo_s - X_MARGIN
              or xs > hi_s + X_MARGIN):
            fault = FAULT_POSITION
        elif abs(vm) > V_LIMIT or abs(vs) > V_LIMIT:
            fault = FAULT_VELOCITY
        elif abs(S[SM + X_F]) > F_LIMIT or abs(S[SS + X_F]) > F_LIMIT:
            fault = FAULT_FORCE
        if fault != 0:
            S[S_FAULT] = fault
            S[S_FAULT_STEP] = step
            return i + 1
    return n
