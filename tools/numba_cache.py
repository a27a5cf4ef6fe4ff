"""A numba cache that stays valid: one folder per content of core/'s sources.

numba checks a cached kernel against its own file's time stamp only, not against the
helpers it inlined from other files, so after an edit elsewhere in core/ a cached kernel
can be stale. Keyed by a hash of every source file under core/ (and numba's and Python's
versions), a cache is reused exactly while nothing it could depend on changed: a run
after an edit to app/ or tests/ compiles nothing. The test suite (tests/conftest.py)
sets it before numba is imported; the newest KEEP folders are kept.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
KEEP = 3


def key(root: Path = ROOT) -> str:
    """16 hex digits of the hash of core/'s sources, numba's version and Python's."""
    h = hashlib.sha256()
    try:
        h.update(version("numba").encode())
    except PackageNotFoundError:
        pass
    h.update(sys.version.encode())
    for p in sorted((root / "core").rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def use(root: Path = ROOT) -> Path:
    """Point NUMBA_CACHE_DIR at ``.numba_cache/<key>`` under ``root`` (unless it is set
    already) and remove all but the newest KEEP such folders; returns the folder. Call
    before numba is imported (numba reads the variable once)."""
    base = root / ".numba_cache"
    here = base / key(root)
    here.mkdir(parents=True, exist_ok=True)
    os.utime(here)
    os.environ.setdefault("NUMBA_CACHE_DIR", str(here))
    old = sorted((d for d in base.iterdir() if d.is_dir() and d != here), key=lambda d: d.stat().st_mtime)
    for d in old[:max(0, len(old) - (KEEP - 1))]:
        shutil.rmtree(d, ignore_errors=True)
    return here
