"""The speed guard: this tree's kernel against the first release (73cd22d), through what
both releases have, measured in one run, interleaved.

    python tools/speed_guard.py [--base 73cd22d] [--rounds 5] [--min-ratio 1.3] [--json]

Each case is ``core.simulate(scenario, mode, duration=10)``: 1e5 control periods of
10 physics sub-steps, timed around the call (parameter packing and the result's arrays
included, as a user meets them). Cases: the wall with the 5.8 N force source (the first
release's experiment 1: its ``wall`` scenario; here ``operator="constant"``), free
motion and the nail, in P and PD. The base's ``core`` is extracted with ``git archive``;
every round runs one child process of each release (the order alternates between
rounds), each child compiles or loads its kernels outside the clock and times every
case once; the figure of a case is its best round. Both see the same machine load:
read the ratio (and the load average printed with it), not the absolute rates.

Exits 1 if a ratio is below ``--min-ratio``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from app.reports.bench import FIRST_RELEASE, first_release_table, versus_first_release  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default=FIRST_RELEASE)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--min-ratio", type=float, default=1.3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = versus_first_release(a.base, a.rounds)
    print(json.dumps(res, indent=2) if a.json else first_release_table(res))
    low = {c: r for c, r in res["ratio"].items() if r < a.min_ratio}
    if low:
        print(f"below {a.min_ratio}x: " + ", ".join(f"{c} {r:.2f}x" for c, r in low.items()), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
