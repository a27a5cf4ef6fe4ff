"""P against PD force control on experiment 1's steel wall, in three lines per mode: run
it, find the first contact, and time how long the slave's contact force takes to settle."""

import os

import core

DURATION = 0.6 if os.environ.get("YANKSIM_EXAMPLE_QUICK") else 2.0  # the tests shorten it

for mode in ("P", "PD"):
    r = core.simulate("wall", force_control=mode, duration=DURATION)
    t0 = core.metrics.contact_onsets(r.f_env, r.t)[0]
    settle = core.metrics.settling_time(r.t, r.f_s, band=0.05, t0=t0)
    print(f"{mode:>2}: first contact {t0:.3f} s, f_s within 5 % after {settle:.3f} s, "
          f"peak wall force {r.f_env.max():.1f} N")
