"""The real-time engine: the runner thread and its parts.

Rule: threads and clocks, no viser, no HTTP. Every change reaches the simulation through
one command path (:mod:`.commands`); every sample leaves through one tap (:mod:`.tap`).

- :mod:`.runner`: the thread that paces the simulation pair at the wall clock.
- :mod:`.pair`: the simulation the user drives and its optional twin.
- :mod:`.pacer`, :mod:`.commands`, :mod:`.ring`, :mod:`.stats`: steps owed, the command
  path, the sample ring, the runner's own timing.
"""
