"""The runner-level checks of tests/test_runner.py, written against the OLD runner API
(b721248), to show what the old code did. Run from an export of that commit:

    git archive b721248 | tar -x -C /tmp/base9
    cd /tmp/base9 && PYTHONPATH=/tmp/base9 /path/to/.venv/bin/python /path/to/this/file
"""

import io
import logging
import sys
import threading

import numpy as np

from app.live.runner import Runner


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


def make(**kw):
    c = Clock()
    r = Runner(clock=c, sleep=c.sleep, **kw)
    r._rebase()
    return r, c


def run(r, c, seconds, dt=0.005):
    for _ in range(int(round(seconds / dt))):
        c.t += dt
        r.tick()


def gravity(value):
    return lambda r: r.sim.set_params(r.sim.params.replace(**{"slave.gravity_mps2": value}))


def main():
    out = {}
    logging.basicConfig(level=logging.WARNING, stream=io.StringIO())
    r, c = make(scenario="free")  # item 5
    run(r, c, 3.0)
    r.reset()
    lows = []
    for _ in range(50):
        c.t += 0.005
        r.tick()
        lows.append(r.stats.rt_factor)
    out["5 rt_factor lowest after reset"] = round(min(lows), 2)

    r, c = make(scenario="free")  # item 3
    run(r, c, 2.0)
    r.set_params(T_s=1e-3)
    t0 = r.sim.t
    run(r, c, 1.0)
    out["3 sim t advanced in 1 s after T_s=1e-3"] = round(r.sim.t - t0, 3)

    r, c = make(scenario="free")  # item 4
    run(r, c, 1.5)
    r.command(gravity(1e5))
    run(r, c, 3.0)
    out["4 fault loop: t after 3 s / faults"] = (round(float(r.sim.t), 4), r.stats.faults)
    r.command(gravity(0.0))
    r.reset()
    run(r, c, 6.0)
    out["4 fault field 6 s after revert + reset"] = r.fault[:50]

    r, c = make(scenario="free")  # item 6
    for k in range(150):
        r.set_params(force_control="P" if k % 2 == 0 else "PD")
    out["6 mode_switches after 150 set_params toggles"] = len(r.mode_switches)

    r, c = make(scenario="wall")  # the exception path and the twin
    r.set_compare(True)
    run(r, c, 0.1)
    tw0, m0 = r.twin.snapshot(), r.sim.snapshot()
    r.twin_ring.append = lambda b: (_ for _ in ()).throw(RuntimeError("boom"))
    c.t += 0.01
    r.tick()
    out["exception: main restored / twin restored"] = (bool(np.array_equal(r.sim.S, m0)),
                                                       bool(np.array_equal(r.twin.S, tw0)))

    r, c = make(scenario="free")  # a fault-shortened chunk
    r.command(gravity(1e5))
    c.t += 0.004
    r.tick()
    out["fault-shortened chunk: steps counted (it ran < 10)"] = r.stats.steps

    buf = io.StringIO()  # late-chunk warnings
    h = logging.StreamHandler(buf)
    logging.getLogger("yanksim.runner").addHandler(h)
    r, c = make(scenario="free")
    r.tick()
    for _ in range(100):
        c.t += 0.06
        r.tick()
    out["late-chunk warning lines for 100 late chunks"] = buf.getvalue().count("late chunk")
    logging.getLogger("yanksim.runner").removeHandler(h)

    r, c = make(scenario="free")  # single step while running
    run(r, c, 0.1)
    t0 = r.sim.t
    r.single_step(10)
    run(r, c, 0.5)
    out["single step while running: paused / t beyond the clock [s]"] = (
        r.paused, round(r.sim.t - t0 - 0.5, 4))

    clock = {"t": 100.0}  # item 2: snapshot_state against the gap log

    def jumpy():
        clock["t"] += 0.02
        return clock["t"]

    r = Runner(scenario="free", clock=jumpy, period_s=0.0002)
    r.start()
    sys.setswitchinterval(1e-5)
    errs = []

    def reader():
        for _ in range(2000):
            try:
                r.snapshot_state()
            except RuntimeError as e:
                errs.append(str(e))

    ts = [threading.Thread(target=reader) for _ in range(4)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    r.stop()
    out["2 snapshot_state RuntimeErrors in 8000 reads"] = (len(errs), errs[0] if errs else "")
    for k, v in out.items():
        print(f"{k}: {v}")


if __name__ == "__main__":
    main()
