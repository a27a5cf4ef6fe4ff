"""Analyses of the 10 kHz loop: linearisation, delay, transparency, Z-width, contact.

Rule: reads the loop through :mod:`core.physics`, :mod:`core.simulation` and
:mod:`core.params`; every closed form here is checked in the tests against the
nonlinear simulation. No module here is needed to run a simulation.

- :mod:`.linearize`: the sampled closed loop as a matrix; fits of measured modes.
- :mod:`.force_loop`: eq. (28) with the yank filter in the loop.
- :mod:`.delay_analysis`: what a constant delay does; the three-outcome verdicts.
- :mod:`.transparency`, :mod:`.impedance_measurement`: the impedance the operator feels,
  in closed form and measured on the nonlinear run.
- :mod:`.zwidth`: the range of environments the loop holds stably.
- :mod:`.contact_modes`: the slave resting on a wall.
- :mod:`.strikes`, :mod:`.drags`, :mod:`.envelope`: what a run did, strike by strike; mouse
  drags measured; min/max decimation for drawing.
"""

from . import (
    contact_modes,
    delay_analysis,
    drags,
    envelope,
    force_loop,
    impedance_measurement,
    linearize,
    strikes,
    transparency,
    zwidth,
)

__all__ = ["contact_modes", "delay_analysis", "drags", "envelope", "force_loop", "impedance_measurement",
           "linearize", "strikes", "transparency", "zwidth"]
