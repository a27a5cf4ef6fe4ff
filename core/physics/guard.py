"""The divergence guard: the kernel stops a run at the first state no sane rig reaches.

With validated parameters the actuators' saturation keeps the loop bounded, so this is
a safety net: a non-finite number, a plant more than ``X_MARGIN_M`` beyond its end
stops, faster than ``V_LIMIT_MPS``, or a force estimate beyond ``F_LIMIT_N``. The limits
are stated here once; :data:`FAULTS` describes each code from them.
"""

from __future__ import annotations

import math

from numba import njit

X_MARGIN_M = 0.05  # beyond an end stop
V_LIMIT_MPS = 20.0  # no 10 N motor gets here
F_LIMIT_N = 1e4  # no estimate of a sane contact gets here

NONE, NONFINITE, POSITION, VELOCITY, FORCE, PLUGIN_OUTPUT = 0, 1, 2, 3, 4, 5
FAULTS = {
    NONE: "",
    NONFINITE: "non-finite state",
    POSITION: f"position more than {100 * X_MARGIN_M:g} cm beyond an end stop",
    VELOCITY: f"velocity beyond {V_LIMIT_MPS:g} m/s",
    FORCE: f"force estimate beyond {F_LIMIT_N:g} N",
    PLUGIN_OUTPUT: "a plugin (core.plugins) returned a non-finite command or force",
}


@njit(cache=True)
def plant_fault(ps, pp):
    """Fault code of one plant's state record ``ps`` against its parameters ``pp``."""
    if not (math.isfinite(ps.x) and math.isfinite(ps.v) and math.isfinite(ps.f)
            and math.isfinite(ps.yank)):
        return NONFINITE
    if ps.x < pp.x_min_m - X_MARGIN_M or ps.x > pp.x_max_m + X_MARGIN_M:
        return POSITION
    if abs(ps.v) > V_LIMIT_MPS:
        return VELOCITY
    if abs(ps.f) > F_LIMIT_N:
        return FORCE
    return NONE
