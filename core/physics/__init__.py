"""The 10 kHz loop: the fused kernel and every block it inlines.

Rule: numba-compiled numerics only. Nothing here imports from the rest of :mod:`core`
(parameters, records, analyses); the kernel takes arrays and returns arrays.

- :mod:`.kernel`: the fused period (master, channel, slave) and the run drivers.
- :mod:`.plant`, :mod:`.observers`, :mod:`.filters`: the motor (eqs. 1-6), the DOB and
  RFOB (eqs. 5-9), the alpha-beta-gamma yank filter (eqs. 34-42).
- :mod:`.controller`, :mod:`.architectures`: the bilateral law (eqs. 31-33) and the four
  architectures.
- :mod:`.channel`, :mod:`.passivity`: the delayed channel, TDPA and wave variables.
- :mod:`.environments`, :mod:`.operators`: what the slave meets, what acts on the master.
- :mod:`.guard`: the divergence guard.
"""

from . import (
    architectures,
    channel,
    controller,
    environments,
    filters,
    guard,
    kernel,
    observers,
    operators,
    passivity,
    plant,
)

__all__ = ["architectures", "channel", "controller", "environments", "filters", "guard", "kernel",
           "observers", "operators", "passivity", "plant"]
