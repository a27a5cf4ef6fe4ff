"""Write tests/data/golden_ffebf5b.npz: the kernel's output at commit ffebf5b, before the
communication channel existed, so tests/test_channel.py can check that delay 0 with the
paper's architecture is bit-identical to it.

The old ``core`` is extracted with ``git archive`` into a temporary directory and run in
a child process; for every case it stores the SHA-256 of the full channels x samples
float64 array (the exact check) and every 200th sample (to show where a mismatch
starts). Run from the repository: ``python tools/golden_trace.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

COMMIT = "ffebf5b"
ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / f"golden_{COMMIT}.npz"

# (name, scenario, force_control, duration [s], operator, overrides)
CASES = [
    *[(f"{sc}/{fc}", sc, fc, d, None, {})
      for sc, d in (("free", 0.2), ("wall", 0.6), ("spring", 0.5), ("nail", 0.8), ("drag", 0.5))
      for fc in ("P", "PD")],
    ("wall-constant/PD", "wall", "PD", 0.6, "constant", {}),
    ("nail-euler_lp/PD", "nail", "PD", 0.8, None, {"yank_source": "euler_lp"}),
]

CHILD = """
import hashlib, json, sys
import numpy as np
import core
cases = json.loads(sys.argv[1])
out = {}
for name, sc, fc, dur, op, kw in cases:
    r = core.simulate(sc, fc, duration=dur, operator=op, **kw)
    a = np.ascontiguousarray(r.array(), dtype=np.float64)
    out[name + ":sha256"] = np.array(hashlib.sha256(a.tobytes()).hexdigest())
    out[name + ":every200"] = a[:, ::200]
    out[name + ":channels"] = np.array(",".join(core.CHANNELS))
np.savez_compressed(sys.argv[2], **out)
"""


def main() -> None:
    import json

    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "archive", COMMIT, "core"], cwd=ROOT, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        env = dict(os.environ, PYTHONPATH=tmp, NUMBA_CACHE_DIR=os.path.join(tmp, "cache"))
        subprocess.run([sys.executable, "-c", CHILD, json.dumps(CASES), str(OUT)], cwd=tmp, env=env,
                       check=True)
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
