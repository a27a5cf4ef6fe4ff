"""Offline outputs: ``yanksim reproduce`` and its sections, the figures, the benchmarks.

Rule: reads :mod:`core` results and writes files; nothing live imports from here.

- :mod:`.reproduce`: the paper's figures and tables regenerated, section by section.
- :mod:`.markdown`, :mod:`.delay`, :mod:`.transparency`: the markdown of results.md.
- :mod:`.figures`: matplotlib figures (presentation only).
- :mod:`.bench`: ``yanksim bench``.
"""
