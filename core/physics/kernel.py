"""The fused 10 kHz kernel: master, slave, observers, filters, controller, operator and
environment advanced together, N control periods per call.

``advance(S, P, out, start, n)`` mutates the one-record state array S, reads the
one-record parameter array P (both laid out in :mod:`core.records`, fields by name)
and writes sample k into ``out`` at index ``start + k``: ``out`` is either an array of
SAMPLE records (the record ``out[start + k]``) or a channels x samples float64 array
(the column ``out[:, start + k]``, rows in core.records.CHANNELS order: what core.simulate
returns, written in place, no copy). The two are the same compiled period with a
different :func:`store`. It allocates nothing and holds no Python object, so it runs
without the GIL. One control period, at t_k = k T:

1. sensors: encoder reading and pseudo-derivative velocity of each plant;
2. DOB and RFOB (eqs. 5-9) with the motor force applied over the last period;
3. yank: alpha-beta-gamma filter (eqs. 34-39) or the Euler + low-pass baseline;
4. the link (:func:`bilateral`): each side's packet through the channel
   (core.physics.channel), each side's command from its own signals and the other side's
   delayed ones (core.physics.architectures; the paper's eqs. 31-33 by default), the motor
   forces (eq. 8: m_n a_des + f_dis_hat on an acceleration-controlled side),
   saturated; the passivity observer at each motor port and its controller
   (core.physics.passivity); the operator (its hand target, or the operator robot's own loops);
5. physics: ``substeps`` semi-implicit Euler sub-steps with those forces held;
6. the divergence guard (core.physics.guard): a runaway state stops the call there.

With no delay, jitter or loss and the default architecture the link reduces, operation
for operation, to eqs. (31)-(33) on the current signals of both sides: the output is
bit-identical to the kernel before the channel existed (tests/test_channel.py).

It returns the number of periods completed; ``S[0].fault`` holds the fault code.
"""

from __future__ import annotations

import math

from numba import njit, types
from numba.extending import overload

from .architectures import (
    ACCELERATION,
    FORCE_POSITION,
    FOUR_CHANNEL,
    PLUGIN,
    acceleration_master,
    acceleration_slave,
    lag_derivative,
    position_pd,
    wave_pd_force,
)
from .channel import transfer
from .controller import desired_accelerations
from .environments import PLUGIN_ENVIRONMENT, environment_force
from .filters import EULER_LP, yank_step
from .guard import NONE, PLUGIN_OUTPUT, plant_fault
from .native import call_contact, call_law
from .observers import estimate_forces
from .operators import HAMMER, ROBOT, hammer_target, operator_force, robot_acceleration
from .passivity import TDPA, WAVE, damper, observer, port_energy, wave_master, wave_slave
from .plant import acceleration, actuate, device_force, motor_force, sense


def _rows(out, k, t, x_m, x_s, v_m, v_s, f_m, f_s, yank_m, yank_s, f_op, f_env, nail_depth,
          target, u_m, u_s, channel_energy):
    """:func:`store` into the column ``out[:, k]`` of a channels x samples float64 array (the
    row numbers are the channels' places in core.records.CHANNELS: a test compares both)."""
    out[0, k] = t
    out[1, k] = x_m
    out[2, k] = x_s
    out[3, k] = v_m
    out[4, k] = v_s
    out[5, k] = f_m
    out[6, k] = f_s
    out[7, k] = yank_m
    out[8, k] = yank_s
    out[9, k] = f_op
    out[10, k] = f_env
    out[11, k] = nail_depth
    out[12, k] = target
    out[13, k] = u_m
    out[14, k] = u_s
    out[15, k] = channel_energy


def _record(out, k, t, x_m, x_s, v_m, v_s, f_m, f_s, yank_m, yank_s, f_op, f_env, nail_depth,
            target, u_m, u_s, channel_energy):
    """:func:`store` into the record ``out[k]`` of a SAMPLE array."""
    o = out[k]
    o.t = t
    o.x_m, o.x_s = x_m, x_s
    o.v_m, o.v_s = v_m, v_s
    o.f_m, o.f_s = f_m, f_s
    o.yank_m, o.yank_s = yank_m, yank_s
    o.f_op, o.f_env = f_op, f_env
    o.nail_depth = nail_depth
    o.target = target
    o.u_m, o.u_s = u_m, u_s
    o.channel_energy = channel_energy


def store(out, k, t, x_m, x_s, v_m, v_s, f_m, f_s, yank_m, yank_s, f_op, f_env, nail_depth,
          target, u_m, u_s, channel_energy):
    """Write one sample (its channels in core.records.CHANNELS order) at index k of
    ``out``: the record ``out[k]`` of a SAMPLE array, or the column ``out[:, k]`` of a
    channels x samples float64 array. The kernel's one output statement; compiled per
    type of ``out`` (the overload below), plain Python with NUMBA_DISABLE_JIT."""
    write = _rows if out.ndim == 2 and out.dtype.names is None else _record
    write(out, k, t, x_m, x_s, v_m, v_s, f_m, f_s, yank_m, yank_s, f_op, f_env, nail_depth,
          target, u_m, u_s, channel_energy)


@overload(store)
def _store(out, k, t, x_m, x_s, v_m, v_s, f_m, f_s, yank_m, yank_s, f_op, f_env, nail_depth,
           target, u_m, u_s, channel_energy):
    if isinstance(out, types.Array) and out.ndim == 2 and isinstance(out.dtype, types.Float):
        return _rows
    return _record


@njit(cache=True, inline="always")
def _estimate(ps, pp, p, a_v, inv_T):
    """Steps 1-2 for one plant: sensors, then its DOB and RFOB."""
    d = p.derived
    sense(ps, pp, inv_T, a_v)
    estimate_forces(ps, pp, p.observers.g_dis_radps, p.observers.g_reac_radps, d.a_dis, d.a_reac)


@njit(cache=True)
def plugin_laws(lk, pl, m, sl, T, x_s, v_s, f_s, y_s, x_m, v_m, f_m, y_m, mn_m, mn_s):
    """A controller plugin's two laws (core.plugins), each on its own side's signals and
    what that side holds of the other's: the commands (c_m, c_s) [N], m_n a on an
    acceleration side (the law gives a). A non-finite command is replaced by 0 and flags
    ``plugin_fault``, which the guard reports (core.physics.guard.PLUGIN_OUTPUT)."""
    c_m, lk.law_m0, lk.law_m1, lk.law_m2, lk.law_m3 = call_law(pl.law_m, (
        m.x_enc, m.v_est, m.f, m.yank, m.f_dis, x_s, v_s, f_s, y_s, T,
        lk.law_m0, lk.law_m1, lk.law_m2, lk.law_m3,
        pl.l0, pl.l1, pl.l2, pl.l3, pl.l4, pl.l5, pl.l6, pl.l7))
    c_s, lk.law_s0, lk.law_s1, lk.law_s2, lk.law_s3 = call_law(pl.law_s, (
        sl.x_enc, sl.v_est, sl.f, sl.yank, sl.f_dis, x_m, v_m, f_m, y_m, T,
        lk.law_s0, lk.law_s1, lk.law_s2, lk.law_s3,
        pl.l0, pl.l1, pl.l2, pl.l3, pl.l4, pl.l5, pl.l6, pl.l7))
    if pl.accel_m != 0:
        c_m = mn_m * c_m
    if pl.accel_s != 0:
        c_s = mn_s * c_s
    if not (math.isfinite(c_m) and math.isfinite(c_s)):
        lk.plugin_fault = 1
        return 0.0, 0.0
    return c_m, c_s


@njit(cache=True)
def plugin_contact(lk, pl, x, v, dt):
    """A contact plugin's force on the slave [N] (against +x) at (x, v) for a sub-step dt,
    its state kept in ``lk.contact*``. Non-finite: 0, and ``plugin_fault`` flagged."""
    f, c0, c1 = call_contact(pl.contact, (x, v, dt, lk.contact0, lk.contact1, pl.c0, pl.c1, pl.c2,
                                          pl.c3, pl.c4, pl.c5, pl.c6, pl.c7))
    if not math.isfinite(f):
        lk.plugin_fault = 1
        return 0.0
    lk.contact0, lk.contact1 = c0, c1
    return f


@njit(cache=True, inline="always")
def bilateral(s, p, T, inv_T):
    """Step 4 of the period: the link between the sides. Returns the motor force commands
    (u_m, u_s) before saturation and the other side's input energy as each side holds it
    (e_in_s at the master, e_in_m at the slave, in its own frame) [J]: what
    :func:`port_passivity` takes next (one call site, so it is compiled once).

    Each side computes in its own frame from its own signals and what it holds of the
    other's (``rx_*``, scaled by the derived x_/f_/e_ factors, 1 without scaling)."""
    ch, d, c = p.channel, p.derived, p.controller
    m, sl, lk = s.master, s.slave, s.link
    arch = ch.architecture
    pas = ch.passivity
    wave = pas == WAVE
    if d.direct:
        # no delay, jitter, loss or scaling: each side reads the other's signals as they
        # are (core.physics.channel.prepare_link fills the receivers when that changes)
        if arch == ACCELERATION:
            # eqs. (18)-(19), (31)-(33) on the shared errors: the kernel before the channel
            a_m, a_s = desired_accelerations(m.x_enc - sl.x_enc, m.v_est - sl.v_est, m.f + sl.f,
                                             m.yank + sl.yank, c.y1, c.w1, c.y2, d.w2,
                                             d.sigma1, d.sigma2, d.sigma3)
            return (p.master.mass_n_kg * a_m + m.f_dis, p.slave.mass_n_kg * a_s + sl.f_dis,
                    lk.e_in_s, lk.e_in_m)
        x_s, v_s, f_s, y_s = sl.x_enc, sl.v_est, sl.f, sl.yank
        x_m, v_m, f_m, y_m = m.x_enc, m.v_est, m.f, m.yank
        w_s, w_m = lk.wave_s, lk.wave_m
    else:
        # both packets through the channel
        k = s.step
        transfer(lk.m2s, lk, k, d.delay_steps, d.jitter_steps, ch.loss, d.ideal,
                 m.x_enc, m.v_est, m.f, lk.wave_m if wave else m.yank, lk.e_in_m)
        transfer(lk.s2m, lk, k, d.delay_steps, d.jitter_steps, ch.loss, d.ideal,
                 sl.x_enc, sl.v_est, sl.f, lk.wave_s if wave else sl.yank, lk.e_in_s)
        rm, rs = lk.s2m, lk.m2s  # what the master holds of the slave, and the slave of the master
        # the other side's signals in this side's frame
        x_s, v_s = d.x_s2m * rm.rx_x, d.x_s2m * rm.rx_v
        f_s, y_s = d.f_s2m * rm.rx_f, d.f_s2m * rm.rx_aux
        x_m, v_m = d.x_m2s * rs.rx_x, d.x_m2s * rs.rx_v
        f_m, y_m = d.f_m2s * rs.rx_f, d.f_m2s * rs.rx_aux
        w_s, w_m = rm.rx_aux, rs.rx_aux
    mn_m, mn_s = p.master.mass_n_kg, p.slave.mass_n_kg
    dob_m = dob_s = False
    if wave:
        b = ch.wave_impedance
        f_wm, lk.wave_m = wave_master(m.v_est, w_s, b, d.sqrt_2b)
        c_m = -f_wm
        u_w = w_m
        # position-position (core.params allows no other): the slave's servo force goes back
        kp, kd = d.pp_s * mn_s * c.y1, d.pp_s * mn_s * c.w1
        f_ws = wave_pd_force(lk.x_sd, sl.x_enc, u_w, sl.v_est, kp, kd, b, d.sqrt_2b)
        v_sd, lk.wave_s = wave_slave(u_w, f_ws, b, d.sqrt_2b)
        c_s = f_ws
        lk.x_sd += T * v_sd
        # the wave channel's own energy: power in at the master minus out at the slave
        lk.e_wave += T * (f_wm * m.v_est - f_ws * v_sd)
    elif arch == ACCELERATION:
        c_m = acceleration_master(m.x_enc - x_s, m.v_est - v_s, m.f + f_s, m.yank + y_s, c, d, mn_m)
        c_s = acceleration_slave(x_m - sl.x_enc, v_m - sl.v_est, f_m + sl.f, y_m + sl.yank, c, d, mn_s)
        dob_m = dob_s = True
    elif arch == FORCE_POSITION:
        c_m = -f_s
        c_s = position_pd(x_m - sl.x_enc, v_m - sl.v_est, c, mn_s)
        dob_s = True
    elif arch == FOUR_CHANNEL:
        lk.acc_m = lag_derivative(lk.acc_m, lk.vprev_m, v_s, inv_T, d.a_acc)
        lk.vprev_m = v_s
        lk.acc_s = lag_derivative(lk.acc_s, lk.vprev_s, v_m, inv_T, d.a_acc)
        lk.vprev_s = v_m
        c_m = (-position_pd(m.x_enc - x_s, m.v_est - v_s, c, mn_m) + mn_m * lk.acc_m
               + p.master.viscous_n_Nspm * v_s + d.pp_m * m.f - d.pp_s * f_s)
        c_s = (position_pd(x_m - sl.x_enc, v_m - sl.v_est, c, mn_s) + mn_s * lk.acc_s
               + p.slave.viscous_n_Nspm * v_m + d.pp_s * sl.f - d.pp_m * f_m)
    elif arch == PLUGIN:
        c_m, c_s = plugin_laws(lk, p.plugin, m, sl, T, x_s, v_s, f_s, y_s, x_m, v_m, f_m, y_m, mn_m, mn_s)
        dob_m = p.plugin.accel_m != 0
        dob_s = p.plugin.accel_s != 0
    else:  # position-position
        c_m = -d.pp_m * position_pd(m.x_enc - x_s, m.v_est - v_s, c, mn_m)
        c_s = d.pp_s * position_pd(x_m - sl.x_enc, v_m - sl.v_est, c, mn_s)
    u_m = c_m + m.f_dis if dob_m else c_m
    u_s = c_s + sl.f_dis if dob_s else c_s
    if d.direct:
        return u_m, u_s, lk.e_in_s, lk.e_in_m
    return u_m, u_s, d.e_s2m * lk.s2m.rx_e, d.e_m2s * lk.m2s.rx_e


@njit(cache=True, inline="always")
def port_passivity(s, p, T, u_m, u_s, e_in_s_rx, e_in_m_rx):
    """The end of step 4: the motor commands (u_m, u_s) [N] saturated, the passivity
    observer at each motor port (core.physics.passivity: every mode, for the chart) and, with
    TDPA, its controller. ``e_in_s_rx``, ``e_in_m_rx``: the other side's input energy
    as this side holds it [J] (in this side's frame)."""
    m, sl, lk = s.master, s.slave, s.link
    lim_m, lim_s = p.master.force_limit_N, p.slave.force_limit_N
    u_m = min(max(u_m, -lim_m), lim_m)
    u_s = min(max(u_s, -lim_s), lim_s)
    dE_m = -T * (u_m - device_force(m.v_est, p.master)) * m.v_est
    dE_s = -T * (u_s - device_force(sl.v_est, p.slave)) * sl.v_est
    lk.e_in_m, lk.e_out_m, lk.e_pend_m = port_energy(lk.e_in_m, lk.e_out_m, lk.e_pend_m, dE_m)
    lk.e_in_s, lk.e_out_s, lk.e_pend_s = port_energy(lk.e_in_s, lk.e_out_s, lk.e_pend_s, dE_s)
    lk.po_m = observer(e_in_s_rx, lk.e_out_m, lk.e_pend_m, lk.e_pc_m)
    lk.po_s = observer(e_in_m_rx, lk.e_out_s, lk.e_pend_s, lk.e_pc_s)
    if p.channel.passivity == TDPA:
        u_m, e = damper(u_m, m.v_est, lk.po_m, T, lim_m)
        lk.e_pc_m += e
        lk.po_m += e
        u_s, e = damper(u_s, sl.v_est, lk.po_s, T, lim_s)
        lk.e_pc_s += e
        lk.po_s += e
    return u_m, u_s


@njit(cache=True, inline="always")
def _substeps(s, p, u_m, u_s, u_r, x_t, contact):
    """:func:`physics`'s loop, the slave's environment force from ``contact`` (one of the
    two below; numba compiles the loop once for each, so the built-ins' copy holds no
    plugin call)."""
    d = p.derived
    op = d.operator
    po = p.operator
    m, sl, rb = s.master, s.slave, s.robot
    dt = d.dt
    env = d.environment
    xm, vm, xs, vs, xr, vr = m.x, m.v, sl.x, sl.v, rb.x, rb.v
    depth = s.nail_depth
    f_op0 = 0.0
    f_env0 = 0.0
    for j in range(p.substeps):
        f_op = operator_force(op, x_t, xm, vm, xr, vr, po)
        f_env, depth = contact(s, p, env, xs, vs, depth, dt)
        if j == 0:
            f_op0 = f_op
            f_env0 = f_env
        vm += dt * acceleration(xm, vm, u_m, -f_op, p.master)
        vs += dt * acceleration(xs, vs, u_s, f_env, p.slave)
        if op == ROBOT:
            vr += dt * acceleration(xr, vr, u_r, f_op, p.robot)  # the link pulls it back
            xr += dt * vr
        xm += dt * vm
        xs += dt * vs
    m.x, m.v, sl.x, sl.v, rb.x, rb.v = xm, vm, xs, vs, xr, vr
    s.nail_depth = depth
    return f_op0, f_env0


@njit(cache=True, inline="always")
def _built_in_contact(s, p, env, x, v, depth, dt):
    return environment_force(env, x, v, depth, p.environment)


@njit(cache=True)
def _plugin_contact(s, p, env, x, v, depth, dt):
    return plugin_contact(s.link, p.plugin, x, v, dt), depth


@njit(cache=True)
def _plugin_substeps(s, p, u_m, u_s, u_r, x_t):
    """The loop with a contact plugin's call: a function of its own, called rather than
    inlined, so it is compiled once for every kernel that reaches it, not in each."""
    return _substeps(s, p, u_m, u_s, u_r, x_t, _plugin_contact)


@njit(cache=True, inline="always")
def physics(s, p, u_m, u_s, u_r, x_t):
    """Step 5: ``substeps`` semi-implicit Euler sub-steps of the plants (eq. 1) with the
    true motor forces (u_m, u_s, u_r) [N] held and the hand target x_t [m]. Returns the
    operator's and the environment's force at the first sub-step (the sample's). A
    contact plugin's loop is a copy of its own: the built-ins' loop has no plugin branch."""
    if p.derived.environment == PLUGIN_ENVIRONMENT:
        return _plugin_substeps(s, p, u_m, u_s, u_r, x_t)
    return _substeps(s, p, u_m, u_s, u_r, x_t, _built_in_contact)


@njit(cache=True, inline="always")
def control_period(s, p, out, k):
    """Advance state record s one control period under parameters p; write the sample
    (what the controller saw at t_k, the true forces at t_k) at index k of ``out``
    (:func:`store`). Returns the guard's fault code (0: none)."""
    T = p.T_s
    inv_T = 1.0 / T
    d, f = p.derived, p.filter
    op = d.operator
    m, sl, rb = s.master, s.slave, s.robot
    use_lp = f.yank_source == EULER_LP
    t = s.step * T
    # 1-3: sensors, observers, yank
    _estimate(m, p.master, p, d.a_v_master, inv_T)
    _estimate(sl, p.slave, p, d.a_v_slave, inv_T)
    yank_step(m, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)
    yank_step(sl, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)
    # 4: the link: channel, architecture (eqs. 18-19, 31-33 by default), passivity
    c_m, c_s, e_in_s_rx, e_in_m_rx = bilateral(s, p, T, inv_T)
    c_m, c_s = port_passivity(s, p, T, c_m, c_s, e_in_s_rx, e_in_m_rx)
    u_m = actuate(m, p.master, c_m)
    u_s = actuate(sl, p.slave, c_s)
    # the operator: a scripted or commanded hand target through the hand's lag
    po = p.operator
    if op == HAMMER:
        s.target_cmd = hammer_target(t, s.hammer_t0, po.hammer_period_s, po.hammer_back_m,
                                     po.hammer_strike_m, po.hammer_duration_s, po.hammer_push_m)
    s.target += d.a_target * (s.target_cmd - s.target)
    x_t = s.target
    u_r = 0.0
    if op == ROBOT:
        _estimate(rb, p.robot, p, d.a_v_robot, inv_T)
        u_r = motor_force(rb, p.robot, robot_acceleration(rb.f, rb.x_enc, rb.v_est, x_t,
                                                          p.robot.mass_n_kg, po))
    # 5: physics sub-steps, motor forces held
    f_op0, f_env0 = physics(s, p, u_m, u_s, u_r, x_t)
    s.step += 1
    # the sample
    lk = s.link
    store(out, k, t, m.x_enc, sl.x_enc, m.v_est, sl.v_est, m.f, sl.f, m.yank, sl.yank, f_op0, f_env0,
          s.nail_depth, x_t, m.u, sl.u, lk.po_m if lk.po_m < lk.po_s else lk.po_s)
    # 6: divergence guard
    fault = plant_fault(m, p.master)
    if fault == NONE:
        fault = plant_fault(sl, p.slave)
    if fault == NONE and op == ROBOT:
        fault = plant_fault(rb, p.robot)
    if fault == NONE and lk.plugin_fault != 0:
        fault = PLUGIN_OUTPUT
    return fault


@njit(nogil=True, cache=True)
def advance(S, P, out, start, n):
    """Run n control periods from state S[0] under P[0], samples into out at start,
    start + 1, ... (SAMPLE records or channels x samples, :func:`store`); stops
    at a fault (recorded in S[0].fault, S[0].fault_step). Returns the periods run."""
    s = S[0]
    p = P[0]
    for i in range(n):
        step = s.step
        fault = control_period(s, p, out, start + i)
        if fault != NONE:
            s.fault = fault
            s.fault_step = step
            return i + 1
    return n


@njit(nogil=True, cache=True)
def advance_scripted(S, P, out, start, n, event_steps, event_targets):
    """:func:`advance` with a script of hand-target steps: at the start of control period
    ``event_steps[i]`` the commanded target becomes ``event_targets[i]`` (steps sorted).
    The one event driver of core.simulate, core.Simulation and core.sweep."""
    s = S[0]
    done = 0
    while done < n:
        stop = n
        for i in range(event_steps.shape[0]):
            k = event_steps[i]
            if k == s.step:
                s.target_cmd = event_targets[i]
            elif k > s.step:
                stop = min(n, done + (k - s.step))
                break
        got = advance(S, P, out, start + done, stop - done)
        done += got
        if s.fault != NONE:
            break
    return done
