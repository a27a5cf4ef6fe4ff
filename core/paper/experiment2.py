"""Experiment 2 (section 5.2, Fig. 6, Table II): the hammering hand drives a nail into wood
at 0.05 m for 5 s, then keeps pushing; P against PD force control.

>>> from core.paper import experiment2
>>> experiment2.metrics(core.simulate("nail", "PD", duration=7.0))["impact"]["force"]
"""

from __future__ import annotations

import numpy as np

from .. import metrics as M


def metrics(r, impact_window: float = 0.05) -> dict:
    """Table II's phase errors (core.metrics.phase_errors: {phase: {channel: (peak %,
    mean %)}}) and the run's nail depth [mm], number of contacts, when the largest
    |f_m| (the force rows' normaliser, an RFOB estimate) occurs and whether in contact."""
    out = M.phase_errors(r, impact_window)
    i = int(np.argmax(np.abs(r.f_m)))
    out.update({"nail_depth_mm": float(1e3 * r.nail_depth[-1]),
                "contacts": int(len(M.contact_onsets(r.f_env, r.t))), "fault": r.fault,
                "max_abs_f_m_at_s": float(r.t[i]), "max_abs_f_m_in_contact": bool(r.f_env[i] > 0)})
    return out
