"""yanksim app: the live web simulator, the command line and the benchmarks.

Depends on :mod:`core`; core never imports from here.
"""
