"""What every section of ``yanksim reproduce`` shares: numbers for prose, results made
JSON, and running one section on its own."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np


def jsonable(x):
    """``x`` with numpy scalars made Python numbers, complex numbers [re, im], tuples
    lists and non-finite floats None: what json.dumps(allow_nan=False) accepts."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, complex):
        return [float(x.real), float(x.imag)]
    return x


def run_section_alone(section, stem: str, argv=None, description: str = "") -> int:
    """``python -m app.reports.delay --out DIR [--quick]``: one section of the reproduction on
    its own; writes ``DIR/<stem>.json`` and ``DIR/<stem>.md`` (and the section's figures)."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--out", default="docs/results")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    out = Path(a.out)
    res, md = section({"quick": a.quick}, out)
    (out / f"{stem}.json").write_text(json.dumps(jsonable(res), indent=1, allow_nan=False))
    (out / f"{stem}.md").write_text(md)
    print(f"wrote {out}/{stem}.md and {stem}.json", file=sys.stderr)
    return 0
