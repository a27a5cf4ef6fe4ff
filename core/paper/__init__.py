"""The paper's experiments: the data of its figures and tables, from the simulation.

Rule: one module per experiment of the paper, named by its section; each returns data
(numbers and arrays), never a figure (figures are drawn in :mod:`app.reports`).

- :mod:`.motion_control`: Fig. 2's motion-control system and the yank SNR (eq. 43).
- :mod:`.experiment1`: section 5.1, Fig. 5.
- :mod:`.experiment2`: section 5.2, Fig. 6 and Table II.
"""

from . import experiment1, experiment2, motion_control

__all__ = ["experiment1", "experiment2", "motion_control"]
