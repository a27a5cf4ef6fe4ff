"""The batched kernel: B parameter sets advanced in lockstep, one control period at a time.

``advance_batch(S, P, out, start, n, event_steps, event_targets)`` is
:func:`core.physics.kernel.advance_scripted` for B independent runs at once: state record
``S[r]`` under parameters ``P[r]`` writes sample k into ``out[r, start + k]``. Each
period applies the scenario's hand-target events (shared by all lanes: they start
together at step 0), then calls :func:`core.physics.kernel.control_period` for every lane,
so the physics is the kernel's own, not a copy, and grows with it. A lane that faults
stops there (``S[r].fault``, ``S[r].fault_step``) and the others go on: lane r's
samples are bit for bit those of ``advance_scripted`` on run r alone (tested).

Lanes innermost is the layout a vectorising compiler needs, but LLVM vectorises only
innermost loops, and ``control_period`` holds the physics sub-step loop and reads its
state and parameters from records (structures, not arrays of lanes): the compiled
loop is scalar. ``yanksim bench`` measures both kernels on the same sweep and counts
the packed and scalar floating-point instructions of this one (:func:`vector_report`).
"""

from __future__ import annotations

import re
from collections import Counter

from numba import njit

from ..physics.guard import NONE
from ..physics.kernel import control_period


@njit(nogil=True, cache=True)
def advance_batch(S, P, out, start, n, event_steps, event_targets):
    """Advance every lane r of S (under P[r]) n control periods, samples into
    out[r, start:start + n]; events as :func:`core.physics.kernel.advance_scripted`. A lane whose
    fault is set is not advanced. Returns the number of lanes that have faulted."""
    B = S.shape[0]
    for i in range(n):
        for r in range(B):
            s = S[r]
            if s.fault != NONE:
                continue
            step = s.step
            for e in range(event_steps.shape[0]):
                if event_steps[e] == step:
                    s.target_cmd = event_targets[e]
            fault = control_period(s, P[r], out[r], start + i)
            if fault != NONE:
                s.fault = fault
                s.fault_step = step
    faulted = 0
    for r in range(B):
        if S[r].fault != NONE:
            faulted += 1
    return faulted


_FP_OP = re.compile(r"^\s+v?(?:add|sub|mul|div|sqrt|min|max|fmadd\w*|fmsub\w*|cmp\w*)([ps])d\s")


def vector_report(dispatcher=advance_batch) -> dict:
    """Count the packed (SIMD, ``*pd``) and scalar (``*sd``) double-precision arithmetic
    instructions in the machine code of a numba dispatcher, for every signature it has
    been called with. Code loaded from numba's cache cannot be inspected, so the same
    Python function is compiled afresh, uncached, with the same options (a few seconds
    for the kernel). All scalar means the compiler did not vectorise across lanes."""
    if not dispatcher.signatures:
        raise ValueError(f"{dispatcher.__name__}: call it once first (no compiled signature)")
    fresh = njit(**{k: v for k, v in dispatcher.targetoptions.items()
                    if k not in ("cache", "nopython")})(dispatcher.py_func)
    for sig in dispatcher.signatures:
        fresh.compile(sig)
    counts: Counter = Counter()
    for asm in fresh.inspect_asm().values():
        for line in asm.splitlines():
            m = _FP_OP.match(line)
            if m:
                counts["packed" if m.group(1) == "p" else "scalar"] += 1
    return {"packed": counts["packed"], "scalar": counts["scalar"]}
