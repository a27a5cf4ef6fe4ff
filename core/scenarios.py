"""Named set-ups: which environment the slave meets, who acts on the master, where both
start, and (for headless runs) a script of operator-target steps.

=============  =============  ========  =============================================
name           environment    operator  what it is
=============  =============  ========  =============================================
free           free           hand      free motion (eq. 27's regime)
wall           wall           robot     experiment 1: force-controlled operator robot
                                        pushing 5.8 N through a stiff link, steel at
                                        0.03 m
spring         spring         hand      pure spring (eq. 11); the hand presses it at
                                        0.1 s
nail           nail           hammer    experiment 2: hammering hand, nail at 0.05 m
drag           free           hand      a quick mouse drag: target +20 mm at 0.1 s
hunt_crossley  hunt_crossley  robot     experiment 1 on a Hunt-Crossley contact at
                                        0.03 m instead of the spring-damper wall
=============  =============  ========  =============================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import plugin_table
from .physics.operators import OPERATORS


@dataclass(frozen=True)
class Scenario:
    """environment, operator: names from core.ENVIRONMENTS / core.OPERATORS.
    x_m0, x_s0: initial positions [m]. events: (time [s], hand target [m]) steps that
    every Simulation.step applies at their control step after a reset (one event driver,
    core.physics.kernel.advance_scripted, for core.simulate, core.sweep and the live app; the
    mouse sets the same target through Simulation.set_operator_target)."""

    name: str
    environment: str
    operator: str
    x_m0: float = 0.0
    x_s0: float = 0.0
    events: tuple[tuple[float, float], ...] = ()
    description: str = ""

    def __post_init__(self):
        if self.environment not in plugin_table.environments():
            raise ValueError(f"environment={self.environment!r}: must be one of "
                             f"{list(plugin_table.environments())} (a contact plugin must be registered "
                             f"first: core.plugins)")
        if self.operator not in OPERATORS:
            raise ValueError(f"operator={self.operator!r}: must be one of {list(OPERATORS)}")
        for name in ("x_m0", "x_s0"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}={getattr(self, name)!r}: must be finite")
        for t, x in self.events:
            if not (math.isfinite(t) and t >= 0 and math.isfinite(x)):
                raise ValueError(f"event ({t!r}, {x!r}): time must be finite and >= 0, target finite")


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("free", "free", "hand", description="free motion, the hand holds the master"),
        Scenario("wall", "wall", "robot",
                 description="experiment 1: the operator robot holds 5.8 N on the master, "
                             "steel wall at 0.03 m"),
        Scenario("spring", "spring", "hand", events=((0.1, 0.05),),
                 description="pure spring at 0.03 m (eq. 11); the hand pushes to 0.05 m at 0.1 s"),
        Scenario("nail", "nail", "hammer",
                 description="experiment 2: scripted hammering hand, nail in wood at 0.05 m"),
        Scenario("drag", "free", "hand", events=((0.1, 0.02),),
                 description="quick mouse drag: hand target +20 mm at 0.1 s"),
        Scenario("hunt_crossley", "hunt_crossley", "robot",
                 description="experiment 1 on a Hunt-Crossley contact: the operator robot holds "
                             "5.8 N on the master, steel-like contact at 0.03 m"),
    )
}


def get_scenario(name: str | Scenario) -> Scenario:
    """The scenario of that name (a Scenario passes through); ValueError if unknown."""
    if isinstance(name, Scenario):
        return name
    try:
        return SCENARIOS[name]
    except (KeyError, TypeError):
        raise ValueError(f"scenario={name!r}: must be one of {list(SCENARIOS)}") from None
