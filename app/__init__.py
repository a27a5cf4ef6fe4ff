"""yanksim app: the live web simulator, the command line and the benchmarks.

Depends on :mod:`core`; core never imports from here.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("yanksim")  # the one version string: pyproject.toml's
except PackageNotFoundError:  # running from a tree that was never installed
    __version__ = "0+unknown"
