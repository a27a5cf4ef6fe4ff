"""Parameter studies: which runs to make, and many runs of the kernel at once.

Rule: the study engine runs the same kernel as :func:`core.simulate`, bit for bit; it
adds designs, batching and Dask, never physics.

- :mod:`.designs`: which runs a study makes (grids, Latin hypercubes, lists).
- :mod:`.batch`: the batched kernel, B parameter sets in lockstep.
- :mod:`.sweep`: the study itself (:func:`core.study`, :func:`core.sweep`), here or on a
  Dask cluster, and its files.
"""

from . import batch, designs, sweep

__all__ = ["batch", "designs", "sweep"]
