"""How the app reads and writes numbers, and the contact map in words: one rule for the
page, the web edge and the reports (the last two read the published results,
docs/results/results.json)."""

from __future__ import annotations

import math
import re

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def parse_number(label: str, text: str) -> float:
    """The number a scientist means by ``text``: ``3000``, ``1e4``, ``2.5E-3``, ``-0.5``,
    ``.5``. ValueError naming ``label`` for anything else (``1,5``, ``abc``, ``inf``)."""
    s = str(text).strip()
    if _NUMBER.fullmatch(s):
        v = float(s)
        if math.isfinite(v):
            return v
        raise ValueError(f"{label} = {s!r}: must be a finite number (this one overflows)")
    if re.fullmatch(r"[+-]?\d*,\d+([eE][+-]?\d+)?", s):
        raise ValueError(f"{label} = {s!r}: not a number; write the decimal point as '.' "
                         f"({s.replace(',', '.')})")
    raise ValueError(f"{label} = {s!r}: not a number (write e.g. 3000, 1e4, 2.5E-3, -0.5)")


def format_number(v: float) -> str:
    """The shortest text that parses back to exactly ``v`` (``1e5``, ``0.0005``, ``2e-6``);
    powers of ten from 1e6 and below 1e-4 in scientific notation."""
    v = float(v)
    if v == int(v) and abs(v) < 1e6:
        return str(int(v))
    if abs(v) >= 1e6 or abs(v) < 1e-4:
        for digits in range(17):
            s = f"{v:.{digits}e}"
            if float(s) == v:
                break
        mant, exp = s.split("e")
        return f"{mant}e{int(exp)}"
    return repr(v)


def fmt_k(k: float) -> str:
    """A stiffness for prose: 10, 178, 1.8e3, 5.6e4, 1e6."""
    if k < 1e3:
        return f"{k:.3g}"
    m, e = f"{k:.1e}".split("e")
    m = m.rstrip("0").rstrip(".")
    return f"{m}e{int(e)}"



def scale_index(c: dict, scale: float) -> int:
    """The row of the contact map ``c`` (results.json's "contact") whose filter scale is
    nearest ``scale`` (on a log scale)."""
    return min(range(len(c["filter_scale"])), key=lambda i: abs(math.log(c["filter_scale"][i] / scale)))


def spans(R, scale: float, verdict: str) -> str:
    """The stiffness spans [N/m] of the contact map's row at ``scale`` with ``verdict``
    ("PD faster", "P faster", "PD unstable", ...), in words: "1e4-5.6e4 and 1e6"."""
    c = R["contact"]
    row = c["filter_scale"][scale_index(c, scale)]
    spans = [(r["k_lo"], r["k_hi"]) for r in c["regions"] if r["scale"] == row and r["verdict"] == verdict]
    return " and ".join(f"{fmt_k(a)}" if a == b else f"{fmt_k(a)}-{fmt_k(b)}" for a, b in spans)
