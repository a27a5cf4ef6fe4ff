"""Driving core.Simulation step by step, as the live app does: advance in 50 ms chunks,
move the hand target, switch from PD to P force control mid-run (no jump in the state),
change a gain live, and read the state record by name."""

import os

import core

CHUNKS = 12 if os.environ.get("YANKSIM_EXAMPLE_QUICK") else 30
# the hand presses a pure spring at 0.03 m (eq. 11); the scenario's script moves its
# target to 0.05 m at 0.1 s
sim = core.Simulation(core.SimParams(), "spring")
for k in range(CHUNKS):
    if k == 8:
        sim.set_operator_target(0.06)           # push further into the spring
    if k == CHUNKS // 2:
        sim.set_force_control("P")              # live: only w2's use changes
        sim.set_params(y2=60.0)                 # a gain, also live
    r = sim.step(500)                           # 500 control periods = 50 ms
    s = sim.record                              # the kernel's state record, by name
    print(f"t={sim.t:5.2f} s  {sim.force_control:>2}  x_s={1e3 * s.slave.x:6.2f} mm  "
          f"f_s={r.f_s[-1]:6.2f} N  f_env={r.f_env[-1]:6.2f} N  fault={sim.fault or 'none'}")
