"""Mouse-like drags: what a user of the live app does, measured.

- *free drag* (scenario ``drag``): the hand target jumps +20 mm at 0.1 s in free space;
  the hand (a spring-damper) pulls the master, the slave follows.
- *drag into the wall* (:data:`DRAG_INTO_WALL`): the same hand, target 50 mm at 0.1 s,
  the slave meeting experiment 1's steel wall at 0.03 m.

>>> from core.analysis import drags
>>> drags.free_drag_metrics(core.simulate("drag", "PD", duration=1.5))
"""

from __future__ import annotations

import numpy as np

from .. import metrics as M
from ..scenarios import Scenario, get_scenario

DRAG_INTO_WALL = Scenario("drag_into_wall", "wall", "hand", events=((0.1, 0.05),),
                          description="hand target 50 mm at 0.1 s, steel wall at 0.03 m")


def drag_start(scenario=None) -> float:
    """When the drag's target moves [s] (its first event)."""
    sc = get_scenario(scenario or "drag")
    return float(min(t for t, _ in sc.events))


def free_drag_metrics(r, t_drag: float | None = None) -> dict:
    """Free drag: the master's position overshoot (from 0) and settling (5 % band of the
    travel, clock from the drag), the largest *true* hand force |f_op| and when the hand
    force settles back to within 5 % of that peak around 0."""
    t0 = drag_start() if t_drag is None else t_drag
    sel = r.t >= t0
    peak = float(np.max(np.abs(r.f_op[sel])))
    return {"position_overshoot_pct": M.overshoot_pct(r.x_m, start=0.0),
            "position_settling_5pct_s": M.settling_time(r.t, r.x_m, band=0.05, t0=t0),
            "peak_hand_force_true_N": peak,
            "hand_force_settling_5pct_of_peak_s": M.settling_time(r.t, r.f_op, band=0.05, final=0.0,
                                                                  scale=peak, t0=t0)}


def wall_drag_metrics(r) -> dict:
    """Drag into the wall: overshoot and settling (5 %, clock from the first contact) of
    the slave's RFOB force estimate f_s, its final value, the peaks of f_s and of the
    *true* wall force f_env, and the number of contacts."""
    on = M.contact_onsets(r.f_env, r.t)
    t0 = float(on[0]) if len(on) else float("nan")
    return {"force_overshoot_rfob_pct": M.overshoot_pct(r.f_s, start=0.0),
            "force_settling_rfob_5pct_s": M.settling_time(r.t, r.f_s, band=0.05, t0=t0),
            "final_f_s_rfob_N": float(np.mean(r.f_s[-max(1, len(r) // 10):])),
            "peak_f_s_rfob_N": float(np.max(r.f_s)), "peak_f_env_true_N": float(np.max(r.f_env)),
            "contacts": int(len(on))}
