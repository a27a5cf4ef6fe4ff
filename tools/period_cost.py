"""What one control period costs, part by part, on this tree and on older commits.

    python tools/period_cost.py [--commits 73cd22d 76b6df3] [--rounds 3]
        [--out docs/performance/period_cost.md]

Two measurements per release, each in its own child process (its ``core`` extracted
with ``git archive``; this tree as it is), rounds alternating between releases, best of
the rounds:

- **parts**: each part of the period called alone in a numba loop of N iterations on
  the state of a running wall (5.8 N force source, PD) simulation, master and slave
  (one call of a part = both sides): sensors, observers (DOB + RFOB), yank filter, the
  link (energies and passivity observer; the architecture's law; the channel, delayed
  50 ms, where the release has one), the operator (target lag), the physics sub-steps
  (10, motor forces held), the sample written, the guard. A part alone runs without
  the others' work in flight, so the sum is not the whole: the whole is measured too.
- **whole**: ns per period of the release's kernel over 2e5 periods, wall (5.8 N) P and
  PD, free, nail, with 10 and with 1 sub-step: t(10) - t(1) = 9 sub-steps in context,
  hence the physics' share and the rest of the period.

Timing on a shared machine is noisy: read the columns against each other (same run,
interleaved) and the load average printed with them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# The part loops for a release with records (core.records; the kernel since the channel).
# A part the release's kernel does not name as a function is a copy of its lines.
CHILD_RECORDS = r"""
import json, sys, time
import numpy as np
from numba import njit
import core
from core import kernel as K
from core.physics.plant import sense, actuate, acceleration
from core.physics.observers import estimate_forces
from core.physics.filters import yank_step, EULER_LP
from core.physics.controller import desired_accelerations
from core.physics.environments import environment_force
from core.physics.operators import operator_force, HAMMER
from core.physics.guard import plant_fault, NONE
from core.physics.channel import transfer
from core.records import new_samples

N = int(sys.argv[1])

@njit(nogil=True)
def p_sensors(S, P, n):
    s, p = S[0], P[0]
    inv_T = 1.0 / p.T_s
    for i in range(n):
        sense(s.master, p.master, inv_T, p.derived.a_v_master)
        sense(s.slave, p.slave, inv_T, p.derived.a_v_slave)

@njit(nogil=True)
def p_observers(S, P, n):
    s, p = S[0], P[0]
    o, d = p.observers, p.derived
    for i in range(n):
        estimate_forces(s.master, p.master, o.g_dis_radps, o.g_reac_radps, d.a_dis, d.a_reac)
        estimate_forces(s.slave, p.slave, o.g_dis_radps, o.g_reac_radps, d.a_dis, d.a_reac)

@njit(nogil=True)
def p_yank(S, P, n):
    s, p = S[0], P[0]
    f, d = p.filter, p.derived
    T = p.T_s
    inv_T = 1.0 / T
    use_lp = f.yank_source == EULER_LP
    for i in range(n):
        yank_step(s.master, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)
        yank_step(s.slave, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)

@njit(nogil=True)
def p_architecture(S, P, n):
    s, p = S[0], P[0]
    c, d = p.controller, p.derived
    m, sl = s.master, s.slave
    acc = 0.0
    for i in range(n):
        a_m, a_s = desired_accelerations(m.x_enc - sl.x_enc, m.v_est - sl.v_est, m.f + sl.f,
                                         m.yank + sl.yank + acc * 1e-300, c.y1, c.w1, c.y2, d.w2,
                                         d.sigma1, d.sigma2, d.sigma3)
        u_m = actuate(m, p.master, p.master.mass_n_kg * a_m + m.f_dis)
        u_s = actuate(sl, p.slave, p.slave.mass_n_kg * a_s + sl.f_dis)
        acc += u_m + u_s
    return acc

@njit(nogil=True)
def p_passivity(S, P, n):
    s, p = S[0], P[0]
    T = p.T_s
    acc = 0.0
    for i in range(n):
        u_m, u_s = K.port_passivity(s, p, T, s.master.u, s.slave.u, s.link.e_in_s, s.link.e_in_m)
        acc += u_m + u_s
    return acc

@njit(nogil=True)
def p_link(S, P, n):
    s, p = S[0], P[0]
    T = p.T_s
    inv_T = 1.0 / T
    acc = 0.0
    for i in range(n):
        r = K.bilateral(s, p, T, inv_T)  # (u_m, u_s) at 76b6df3, then the received energies too
        acc += r[0] + r[1]
    return acc

@njit(nogil=True)
def p_channel(S, P, n):
    s, p = S[0], P[0]
    d, lk, ch = p.derived, s.link, p.channel
    m, sl = s.master, s.slave
    for i in range(n):
        k = s.step + i
        transfer(lk.m2s, lk, k, d.delay_steps, d.jitter_steps, ch.loss, d.ideal,
                 m.x_enc, m.v_est, m.f, m.yank, lk.e_in_m)
        transfer(lk.s2m, lk, k, d.delay_steps, d.jitter_steps, ch.loss, d.ideal,
                 sl.x_enc, sl.v_est, sl.f, sl.yank, lk.e_in_s)

@njit(nogil=True)
def p_operator(S, P, n):
    s, p = S[0], P[0]
    d, po = p.derived, p.operator
    T = p.T_s
    for i in range(n):
        if d.operator == HAMMER:
            s.target_cmd = K.hammer_target(i * T, s.hammer_t0, po.hammer_period_s, po.hammer_back_m,
                                           po.hammer_strike_m, po.hammer_duration_s, po.hammer_push_m)
        s.target += d.a_target * (s.target_cmd - s.target)

HAS_PHYSICS = hasattr(K, "physics")
if HAS_PHYSICS:
    @njit(nogil=True)
    def p_substeps(S, P, n):
        s, p = S[0], P[0]
        acc = 0.0
        for i in range(n):
            f_op0, f_env0 = K.physics(s, p, s.master.u, s.slave.u, 0.0, s.target)
            acc += f_op0 + f_env0
        return acc
else:
    @njit(nogil=True)
    def p_substeps(S, P, n):  # the sub-step loop of control_period at 76b6df3, as it was
        s, p = S[0], P[0]
        d = p.derived
        op = d.operator
        m, sl, rb = s.master, s.slave, s.robot
        po = p.operator
        acc = 0.0
        for i in range(n):
            u_m, u_s, u_r, x_t = m.u, sl.u, 0.0, s.target
            dt = d.dt
            env = d.environment
            xm, vm, xs, vs, xr, vr = m.x, m.v, sl.x, sl.v, rb.x, rb.v
            depth = s.nail_depth
            f_op0 = 0.0
            f_env0 = 0.0
            for j in range(p.substeps):
                f_op = operator_force(op, x_t, xm, vm, xr, vr, po)
                f_env, depth = environment_force(env, xs, vs, depth, p.environment)
                if j == 0:
                    f_op0 = f_op
                    f_env0 = f_env
                vm += dt * acceleration(xm, vm, u_m, -f_op, p.master)
                vs += dt * acceleration(xs, vs, u_s, f_env, p.slave)
                if op == 4:
                    vr += dt * acceleration(xr, vr, u_r, f_op, p.robot)
                    xr += dt * vr
                xm += dt * vm
                xs += dt * vs
            m.x, m.v, sl.x, sl.v, rb.x, rb.v = xm, vm, xs, vs, xr, vr
            s.nail_depth = depth
            acc += f_op0 + f_env0
        return acc

@njit(nogil=True)
def p_sample(S, P, out, n):
    s = S[0]
    m, sl, lk = s.master, s.slave, s.link
    T = P[0].T_s
    for i in range(n):
        o = out[i & 1023]
        o.t = i * T
        o.x_m, o.x_s = m.x_enc, sl.x_enc
        o.v_m, o.v_s = m.v_est, sl.v_est
        o.f_m, o.f_s = m.f, sl.f
        o.yank_m, o.yank_s = m.yank, sl.yank
        o.f_op, o.f_env = m.x, sl.x
        o.nail_depth = s.nail_depth
        o.target = s.target
        o.u_m, o.u_s = m.u, sl.u
        o.channel_energy = lk.po_m if lk.po_m < lk.po_s else lk.po_s

@njit(nogil=True)
def p_guard(S, P, n):
    s, p = S[0], P[0]
    bad = 0
    for i in range(n):
        f = plant_fault(s.master, p.master)
        if f == NONE:
            f = plant_fault(s.slave, p.slave)
        bad += f
    return bad

def fresh(mode="PD", **kw):
    sim = core.Simulation(core.SimParams().replace(force_control=mode, **kw), "wall", buffer=4000,
                          operator="constant")
    sim.step(3000)  # a running state: in contact, forces settled
    return sim

def timed(fn, *args):
    fn(*args[:-1], 10)  # compile
    best = 1e9
    for _ in range(3):
        t = time.perf_counter(); fn(*args); best = min(best, time.perf_counter() - t)
    return best / args[-1] * 1e9

res = {"parts": {}, "whole": {}}
out = new_samples(1024)
parts = [("sensors", p_sensors, {}), ("observers", p_observers, {}), ("yank filter", p_yank, {}),
         ("link: energies + passivity observer", p_passivity, {}),
         ("link: architecture (eqs. 31-33) + saturation", p_architecture, {}),
         ("link: whole, no delay", p_link, {}),
         ("link: channel, 50 ms delay", p_channel, {"delay_s": 0.05}),
         ("link: whole, 50 ms delay", p_link, {"delay_s": 0.05}),
         ("operator (hand target)", p_operator, {}),
         ("physics: 10 sub-steps", p_substeps, {}),
         ("sample", None, {}), ("guard", p_guard, {})]
for name, fn, kw in parts:
    sim = fresh(**kw)
    if fn is None:
        res["parts"][name] = timed(p_sample, sim.S, sim.P, out, N)
    else:
        res["parts"][name] = timed(fn, sim.S, sim.P, N)
for sc, op in (("wall", "constant"), ("free", None), ("nail", None)):
    for mode in ("P", "PD"):
        for sub in (10, 1):
            best = 1e9
            for _ in range(3):
                sim = core.Simulation(core.SimParams().replace(force_control=mode, substeps=sub), sc,
                                      buffer=1, operator=op)
                o = new_samples(N)
                K.advance(sim.S, sim.P, o, 0, 10)
                t = time.perf_counter(); K.advance(sim.S, sim.P, o, 0, N)
                best = min(best, (time.perf_counter() - t) / N * 1e9)
            res["whole"][f"{'wall-5.8N' if sc == 'wall' else sc}/{mode}/{sub}"] = best
print(json.dumps(res))
"""

# The same parts for the first release (flat state and parameter vectors, core.layout):
# its kernel is one function, so every part is a copy of its lines on its own helpers.
CHILD_FLAT = r"""
import json, math, sys, time
import numpy as np
from numba import njit
import core
from core import kernel as K
from core.layout import *
from core.physics.plant import encoder, pseudo_derivative, friction, acceleration
from core.physics.observers import observer_step
from core.physics.filters import abg_step, euler_lp_step
from core.physics.controller import desired_accelerations
from core.physics.environments import environment_force
from core.physics.operators import operator_force, hammer_target, HAMMER

N = int(sys.argv[1])

@njit(nogil=True)
def p_sensors(S, P, n):
    T = P[P_T]; inv_T = 1.0 / T
    a_vm = math.exp(-P[PM + M_GV] * T); a_vs = math.exp(-P[PS + M_GV] * T)
    for i in range(n):
        for s, p, a_v in ((SM, PM, a_vm), (SS, PS, a_vs)):
            x_enc = encoder(S[s + X_X], P[p + M_ENC])
            v = pseudo_derivative(S[s + X_VEST], x_enc, S[s + X_ENC], inv_T, a_v)
            S[s + X_ENC] = x_enc
            S[s + X_VEST] = v

@njit(nogil=True)
def p_observers(S, P, n):
    T = P[P_T]
    a_dis = 1.0 - math.exp(-P[P_GDIS] * T); a_reac = 1.0 - math.exp(-P[P_GREAC] * T)
    for i in range(n):
        for s, p in ((SM, PM), (SS, PS)):
            v = S[s + X_VEST]
            u = S[s + X_U]
            mn = P[p + M_MASS_N]
            S[s + X_DOB], S[s + X_FDIS] = observer_step(S[s + X_DOB], u, v, P[P_GDIS] * mn, a_dis)
            u_r = u - friction(v, P[p + M_B_N], P[p + M_FC_N]) + mn * P[p + M_GRAV]
            S[s + X_RFOB], f = observer_step(S[s + X_RFOB], u_r, v, P[P_GREAC] * mn, a_reac)
            S[s + X_F] = f

@njit(nogil=True)
def p_yank(S, P, n):
    T = P[P_T]; inv_T = 1.0 / T
    alpha, beta, gamma = P[P_ALPHA], P[P_BETA], P[P_GAMMA]
    a_lp = math.exp(-P[P_LPWC] * T)
    use_lp = P[P_YSRC] == 1.0
    for i in range(n):
        for s in (SM, SS):
            f = S[s + X_F]
            S[s + X_Q], S[s + X_QD], S[s + X_QDD] = abg_step(
                S[s + X_Q], S[s + X_QD], S[s + X_QDD], f, T, alpha, beta, gamma)
            S[s + X_LP_PREV], S[s + X_LP1], S[s + X_LP2], S[s + X_LP3] = euler_lp_step(
                S[s + X_LP_PREV], S[s + X_LP1], S[s + X_LP2], S[s + X_LP3], f, inv_T, a_lp)
            S[s + X_YANK] = S[s + X_LP3] if use_lp else S[s + X_QD]

@njit(nogil=True)
def p_architecture(S, P, n):
    w2 = P[P_W2] * P[P_PD]
    y1, w1, y2 = P[P_Y1], P[P_W1], P[P_Y2]
    sig1, sig2, sig3 = P[P_SIG1], P[P_SIG2], P[P_SIG3]
    acc = 0.0
    for i in range(n):
        e_p = S[SM + X_ENC] - S[SS + X_ENC]
        e_v = S[SM + X_VEST] - S[SS + X_VEST]
        e_f = S[SM + X_F] + S[SS + X_F]
        e_y = S[SM + X_YANK] + S[SS + X_YANK] + acc * 1e-300
        a_m, a_s = desired_accelerations(e_p, e_v, e_f, e_y, y1, w1, y2, w2, sig1, sig2, sig3)
        u_m = K._motor_force(S, P, SM, PM, a_m)
        u_s = K._motor_force(S, P, SS, PS, a_s)
        acc += u_m + u_s
    return acc

@njit(nogil=True)
def p_operator(S, P, n):
    T = P[P_T]
    a_tgt = 1.0 - math.exp(-T / P[P_TAU])
    op = int(P[P_OP])
    for i in range(n):
        if op == HAMMER:
            S[S_TARGET_CMD] = hammer_target(i * T, S[S_HAM_T0], P[P_HPER], P[P_HBACK],
                                            P[P_HSTRIKE], P[P_HDUR], P[P_HPUSH])
        S[S_TARGET] += a_tgt * (S[S_TARGET_CMD] - S[S_TARGET])

@njit(nogil=True)
def p_substeps(S, P, n):
    T = P[P_T]
    nsub = int(P[P_NSUB])
    dt = T / nsub
    env = int(P[P_ENV])
    op = int(P[P_OP])
    f_const, k_hand, k_ham, d_hand, f_hmax = (P[P_FCONST], P[P_KH], P[P_KHAM], P[P_DH], P[P_FHMAX])
    m_m, b_m, fc_m, g_m = P[PM + M_MASS], P[PM + M_B], P[PM + M_FC], P[PM + M_GRAV]
    m_s, b_s, fc_s, g_s = P[PS + M_MASS], P[PS + M_B], P[PS + M_FC], P[PS + M_GRAV]
    lo_m, hi_m, ks_m, ds_m = P[PM + M_XMIN], P[PM + M_XMAX], P[PM + M_KSTOP], P[PM + M_DSTOP]
    lo_s, hi_s, ks_s, ds_s = P[PS + M_XMIN], P[PS + M_XMAX], P[PS + M_KSTOP], P[PS + M_DSTOP]
    x_w, k_w, d_w, x_e, k_e = P[P_WALL_X], P[P_WALL_K], P[P_WALL_D], P[P_SPR_X], P[P_SPR_K]
    x_n, k_n, d_n = P[P_NAIL_X], P[P_NAIL_K], P[P_NAIL_D]
    r0, r1, length, k_wood = P[P_R0], P[P_R1], P[P_NAIL_LEN], P[P_WOOD_K]
    acc = 0.0
    for i in range(n):
        u_m, u_s = S[SM + X_U], S[SS + X_U]
        x_t = S[S_TARGET]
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
            vm += dt * acceleration(xm, vm, u_m, -f_op, m_m, b_m, fc_m, g_m, lo_m, hi_m, ks_m, ds_m)
            vs += dt * acceleration(xs, vs, u_s, f_env, m_s, b_s, fc_s, g_s, lo_s, hi_s, ks_s, ds_s)
            xm += dt * vm
            xs += dt * vs
        S[SM + X_X], S[SM + X_V], S[SS + X_X], S[SS + X_V], S[S_DEPTH] = xm, vm, xs, vs, depth
        acc += f_op0 + f_env0
    return acc

@njit(nogil=True)
def p_sample(S, out, n):
    for i in range(n):
        c = i & 1023
        out[C_T, c] = i * 1e-4
        out[C_XM, c] = S[SM + X_ENC]
        out[C_XS, c] = S[SS + X_ENC]
        out[C_VM, c] = S[SM + X_VEST]
        out[C_VS, c] = S[SS + X_VEST]
        out[C_FM, c] = S[SM + X_F]
        out[C_FS, c] = S[SS + X_F]
        out[C_YM, c] = S[SM + X_YANK]
        out[C_YS, c] = S[SS + X_YANK]
        out[C_FOP, c] = S[SM + X_X]
        out[C_FENV, c] = S[SS + X_X]
        out[C_DEPTH, c] = S[S_DEPTH]
        out[C_TARGET, c] = S[S_TARGET]
        out[C_UM, c] = S[SM + X_U]
        out[C_US, c] = S[SS + X_U]

@njit(nogil=True)
def p_guard(S, P, n):
    lo_m, hi_m, lo_s, hi_s = P[PM + M_XMIN], P[PM + M_XMAX], P[PS + M_XMIN], P[PS + M_XMAX]
    bad = 0
    X_MARGIN, V_LIMIT, F_LIMIT = 0.05, 20.0, 1e4
    for i in range(n):
        xm, vm, xs, vs = S[SM + X_X], S[SM + X_V], S[SS + X_X], S[SS + X_V]
        fault = 0
        if not (math.isfinite(xm) and math.isfinite(xs) and math.isfinite(vm)
                and math.isfinite(vs) and math.isfinite(S[SM + X_F] + S[SS + X_F]
                                                        + S[SM + X_YANK] + S[SS + X_YANK])):
            fault = 1
        elif (xm < lo_m - X_MARGIN or xm > hi_m + X_MARGIN or xs < lo_s - X_MARGIN
              or xs > hi_s + X_MARGIN):
            fault = 2
        elif abs(vm) > V_LIMIT or abs(vs) > V_LIMIT:
            fault = 3
        elif abs(S[SM + X_F]) > F_LIMIT or abs(S[SS + X_F]) > F_LIMIT:
            fault = 4
        bad += fault
        S[S_STEP] += 0.0
    return bad

def fresh(mode="PD", substeps=10):
    sim = core.Simulation(core.SimParams().replace(force_control=mode, substeps=substeps), "wall", buffer=1)
    out = np.zeros((N_CHANNELS, 3000))
    K.advance(sim.S, sim.P, out, 0, 3000)
    return sim

def timed(fn, *args):
    fn(*args[:-1], 10)
    best = 1e9
    for _ in range(3):
        t = time.perf_counter(); fn(*args); best = min(best, time.perf_counter() - t)
    return best / args[-1] * 1e9

res = {"parts": {}, "whole": {}}
out = np.zeros((N_CHANNELS, 1024))
for name, fn in (("sensors", p_sensors), ("observers", p_observers), ("yank filter", p_yank),
                 ("link: architecture (eqs. 31-33) + saturation", p_architecture),
                 ("operator (hand target)", p_operator), ("physics: 10 sub-steps", p_substeps),
                 ("sample", None), ("guard", p_guard)):
    sim = fresh()
    res["parts"][name] = timed(p_sample, sim.S, out, N) if fn is None else timed(fn, sim.S, sim.P, N)
for sc in ("wall", "free", "nail"):
    for mode in ("P", "PD"):
        for sub in (10, 1):
            best = 1e9
            for _ in range(3):
                sim = core.Simulation(core.SimParams().replace(force_control=mode, substeps=sub), sc,
                                      buffer=1)
                o = np.zeros((N_CHANNELS, N))
                K.advance(sim.S, sim.P, o, 0, 10)
                t = time.perf_counter(); K.advance(sim.S, sim.P, o, 0, N)
                best = min(best, (time.perf_counter() - t) / N * 1e9)
            res["whole"][f"{'wall-5.8N' if sc == 'wall' else sc}/{mode}/{sub}"] = best
print(json.dumps(res))
"""


def _extract(commit: str, into: str) -> str:
    path = os.path.join(into, commit)
    os.mkdir(path)
    archive = subprocess.run(["git", "archive", commit, "core"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", path], input=archive, check=True)
    return path


def _child(path: str, cache: str, n: int) -> dict:
    flat = not os.path.exists(os.path.join(path, "core", "records.py"))
    env = dict(os.environ, PYTHONPATH=path, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", CHILD_FLAT if flat else CHILD_RECORDS, str(n)], cwd=path,
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def measure(commits: list[str], rounds: int = 3, n: int = 200_000) -> dict:
    """{release: {"parts": {part: ns}, "whole": {case/mode/substeps: ns}}} for every commit
    and this tree ("this tree"), best of ``rounds`` alternating child processes."""
    res: dict = {"load_before": [round(x, 2) for x in os.getloadavg()], "rounds": rounds, "n": n}
    best: dict = {}
    with tempfile.TemporaryDirectory(prefix="yanksim-cost-") as tmp:
        paths = {c: _extract(c, tmp) for c in commits}
        paths["this tree"] = str(ROOT)
        for r in range(rounds):
            order = list(paths) if r % 2 == 0 else list(reversed(paths))
            for k in order:
                got = _child(paths[k], os.path.join(tmp, "cache_" + k.replace(" ", "_")), n)
                b = best.setdefault(k, {"parts": {}, "whole": {}})
                for group in ("parts", "whole"):
                    for name, v in got[group].items():
                        b[group][name] = min(b[group].get(name, 1e99), v)
    res["releases"] = best
    res["load_after"] = [round(x, 2) for x in os.getloadavg()]
    return res


def markdown(res: dict, command: str) -> str:
    rel = list(res["releases"])
    head = "| part (master + slave) | " + " | ".join(rel) + " |"
    sep = "|---|" + "---|" * len(rel)
    parts = list(dict.fromkeys(p for r in rel for p in res["releases"][r]["parts"]))
    lines = ["# What one control period costs", "",
             f"Generated by `{command}` (tools/period_cost.py; its docstring says what each row is).",
             f"Load average (1, 5, 15 min): {res['load_before']} before, {res['load_after']} after; "
             f"best of {res['rounds']} alternating rounds of {res['n']:,} iterations.", "",
             "## Parts, each alone in a loop [ns per call]", "", head, sep]
    for p in parts:
        cells = [res["releases"][r]["parts"].get(p) for r in rel]
        lines.append(f"| {p} | " + " | ".join("-" if c is None else f"{c:.1f}" for c in cells) + " |")
    lines += ["", "## The whole period in context [ns per period]", "",
              "| case | " + " | ".join(rel) + " |", sep]
    cases = list(dict.fromkeys(k.rsplit("/", 1)[0] for k in res["releases"][rel[0]]["whole"]))
    for c in cases:
        cells = []
        for r in rel:
            w = res["releases"][r]["whole"]
            t10, t1 = w[c + "/10"], w[c + "/1"]
            sub = (t10 - t1) / 9
            cells.append(f"{t10:.0f} (sub-step {sub:.1f}; rest {t10 - 10 * sub:.0f})")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines += ["", "Each cell of the second table: the period with 10 sub-steps; in brackets one "
              "sub-step, (t(10) - t(1)) / 9, and the rest of the period, t(10) - 10 sub-steps."]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--commits", nargs="*", default=["73cd22d", "76b6df3"])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--out")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = measure(a.commits, a.rounds, a.n)
    cmd = "python tools/period_cost.py " + " ".join(sys.argv[1:])
    md = markdown(res, cmd.strip())
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(md)
    print(json.dumps(res, indent=2) if a.json else md)


if __name__ == "__main__":
    main()
