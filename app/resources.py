"""Where the page's files and the published results are, in a source tree or installed.

A checkout (or an editable install) reads them from the tree; a wheel installs them under
``sys.prefix/share/yanksim`` (pyproject's data-files), which is looked at second.
"""

from __future__ import annotations

import sys
from pathlib import Path

TREE = Path(__file__).resolve().parent.parent


def _first(*candidates: Path) -> Path:
    for c in candidates:
        if c.exists():
            return c
    return candidates[0]  # the tree's path: the error that follows names it


STATIC = _first(TREE / "static", Path(sys.prefix) / "share" / "yanksim" / "static")
"""The folder of the app's own page files (index.html, feel.js, ...)."""

RESULTS_JSON = _first(TREE / "docs" / "results" / "results.json",
                      Path(sys.prefix) / "share" / "yanksim" / "results" / "results.json")
"""``yanksim reproduce``'s results.json as published (the guided experiments cite it)."""
