"""The fused 10 kHz kernel: master, slave, observers, filters, controller, operator and
environment advanced together, N control periods per call.

``advance(S, P, out, start, n)`` mutates the one-record state array S, reads the
one-record parameter array P (both laid out in :mod:`core.records`, fields by name)
and writes sample k into the record ``out[start + k]``. It allocates nothing and holds
no Python object, so it runs without the GIL. One control period, at t_k = k T:

1. sensors: encoder reading and pseudo-derivative velocity of each plant;
2. DOB and RFOB (eqs. 5-9) with the motor force applied over the last period;
3. yank: alpha-beta-gamma filter (eqs. 34-39) or the Euler + low-pass baseline;
4. controller (eqs. 31-33) -> motor force m_n a_des + f_dis_hat, saturated (eq. 8);
   the operator (its hand target, or the operator robot's own loops);
5. physics: ``substeps`` semi-implicit Euler sub-steps with those forces held;
6. the divergence guard (core.guard): a runaway state stops the call there.

It returns the number of periods completed; ``S[0].fault`` holds the fault code.
"""

from __future__ import annotations

from numba import njit

from .controller import desired_accelerations
from .environments import environment_force
from .filters import EULER_LP, yank_step
from .guard import NONE, plant_fault
from .observers import estimate_forces
from .operators import HAMMER, ROBOT, hammer_target, operator_force, robot_acceleration
from .plant import acceleration, motor_force, sense


@njit(cache=True, inline="always")
def _estimate(ps, pp, p, a_v, inv_T):
    """Steps 1-2 for one plant: sensors, then its DOB and RFOB."""
    d = p.derived
    sense(ps, pp, inv_T, a_v)
    estimate_forces(ps, pp, p.observers.g_dis_radps, p.observers.g_reac_radps, d.a_dis, d.a_reac)


@njit(cache=True, inline="always")
def control_period(s, p, o):
    """Advance state record s one control period under parameters p; write the sample
    (what the controller saw at t_k, the true forces at t_k) into record o. Returns the
    guard's fault code (0: none)."""
    T = p.T_s
    inv_T = 1.0 / T
    d, f, c = p.derived, p.filter, p.controller
    op = d.operator
    m, sl, rb = s.master, s.slave, s.robot
    use_lp = f.yank_source == EULER_LP
    t = s.step * T
    # 1-3: sensors, observers, yank
    _estimate(m, p.master, p, d.a_v_master, inv_T)
    _estimate(sl, p.slave, p, d.a_v_slave, inv_T)
    yank_step(m, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)
    yank_step(sl, T, inv_T, f.alpha, f.beta, f.gamma, d.a_lp, use_lp)
    # 4: controller, eqs. (18)-(19), (31)-(33)
    e_p = m.x_enc - sl.x_enc
    e_v = m.v_est - sl.v_est
    e_f = m.f + sl.f
    e_y = m.yank + sl.yank
    a_m, a_s = desired_accelerations(e_p, e_v, e_f, e_y, c.y1, c.w1, c.y2, d.w2,
                                     d.sigma1, d.sigma2, d.sigma3)
    u_m = motor_force(m, p.master, a_m)
    u_s = motor_force(sl, p.slave, a_s)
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
        if op == ROBOT:
            vr += dt * acceleration(xr, vr, u_r, f_op, p.robot)  # the link pulls it back
            xr += dt * vr
        xm += dt * vm
        xs += dt * vs
    m.x, m.v, sl.x, sl.v, rb.x, rb.v = xm, vm, xs, vs, xr, vr
    s.nail_depth = depth
    s.step += 1
    # the sample
    o.t = t
    o.x_m, o.x_s = m.x_enc, sl.x_enc
    o.v_m, o.v_s = m.v_est, sl.v_est
    o.f_m, o.f_s = m.f, sl.f
    o.yank_m, o.yank_s = m.yank, sl.yank
    o.f_op, o.f_env = f_op0, f_env0
    o.nail_depth = depth
    o.target = x_t
    o.u_m, o.u_s = m.u, sl.u
    # 6: divergence guard
    fault = plant_fault(m, p.master)
    if fault == NONE:
        fault = plant_fault(sl, p.slave)
    if fault == NONE and op == ROBOT:
        fault = plant_fault(rb, p.robot)
    return fault


@njit(nogil=True, cache=True)
def advance(S, P, out, start, n):
    """Run n control periods from state S[0] under P[0], samples into out[start:]; stops
    at a fault (recorded in S[0].fault, S[0].fault_step). Returns the periods run."""
    s = S[0]
    p = P[0]
    for i in range(n):
        step = s.step
        fault = control_period(s, p, out[start + i])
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
