"""Guided experiments: presets that set up the live app where the paper's claim shows
(or fails to), each with what to look for and the verdict of ``yanksim reproduce``.

A preset is data: scenario, operator, parameter changes from Table I, the force-control
mode, the compare twin and the speed. Its verdict is formatted at start-up from
``docs/results/results.json`` (never copied by hand); a number the file does not hold is
"run `yanksim reproduce`". :func:`apply_preset` sets it all through the runner's
command path.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import core
from core.analysis.strikes import SETTLING_NAME
from core.paper import experiment1

from ..prose import spans
from ..resources import RESULTS_JSON

RESULTS = RESULTS_JSON
MISSING = "run `yanksim reproduce`"


@dataclass(frozen=True)
class Preset:
    """One guided experiment (see the module docstring). ``params``: changes from Table I
    by ``SimParams.replace`` name; ``verdict(results) -> str`` may raise KeyError,
    IndexError or TypeError when results.json lacks a number."""

    title: str
    scenario: str
    operator: str
    force_control: str
    compare: bool
    speed: float
    look_for: str
    verdict: Callable[[dict], str]
    params: dict = field(default_factory=dict)


def _med(d: dict, mode: str, key: str) -> float:
    v = d["exp1"]["operators"]["robot"][mode][key]["median"]
    if v is None:
        raise TypeError(key)
    return float(v)


def _exp1(r: dict) -> str:
    p, pd = _med(r, "P", "settling_5pct_s"), _med(r, "PD", "settling_5pct_s")
    op, opd = _med(r, "P", "overshoot_x_m_pct"), _med(r, "PD", "overshoot_x_m_pct")
    paper = {row["quantity"]: row["paper"] for row in r["main_table"]}
    pp = paper["force settling time P, median over wall shifts [s]"]
    ppd = paper["force settling time PD, median over wall shifts [s]"]
    return (f"Ours: {SETTLING_NAME} P {p:.3g} s, PD {pd:.3g} s; master overshoot P {op:.3g} %, "
            f"PD {opd:.3g} %. The paper: P {pp:g} s, PD {ppd:g} s. "
            + ("The claim does not reproduce here: PD settles slower with Table I's filter."
               if pd > p else "PD settles faster, as the paper claims."))


def _window(r: dict) -> str:
    e = r["exp1"]
    c = e["operators"][WINDOW_MODEL]
    sl = e["soft_link"]
    p, pd = (c[m]["settling_5pct_s"]["median"] for m in ("P", "PD"))
    op, opd = (c[m]["overshoot_x_m_pct"]["median"] for m in ("P", "PD"))
    if None in (p, pd, op, opd):
        raise TypeError(WINDOW_MODEL)
    paper = {row["quantity"]: row["paper"] for row in r["main_table"]}
    pp = paper["force settling time P, median over wall shifts [s]"]
    ppd = paper["force settling time PD, median over wall shifts [s]"]
    return (f"Ours: {SETTLING_NAME} P {p:.3g} s, PD {pd:.3g} s (t_P / t_PD = {p / pd:.2f}; the paper "
            f"{pp / ppd:.1f}); the robot's held-master limit here is K_f = {sl['gain_limit']:.3g}. "
            + ("PD settles faster, as the paper claims" if pd < p else "P settles faster, unlike the paper")
            + f"; master overshoot P {op:.3g} %, PD {opd:.3g} %: "
            + ("PD overshoots less, as in the paper." if opd < op
               else "PD overshoots more, unlike the paper."))


def _region(r: dict, scale: float, k: float) -> dict:
    for reg in r["contact"]["regions"]:
        if reg["scale"] == scale and reg["k_lo"] * (1 - 1e-9) <= k <= reg["k_hi"] * (1 + 1e-9):
            return reg
    raise KeyError(f"no region at scale {scale}, k {k}")


def _region_text(r: dict, scale: float, k: float) -> str:
    reg = _region(r, scale, k)
    span = f"{reg['k_lo']:.3g}-{reg['k_hi']:.3g} N/m"
    if reg["ratio_min"] is None:
        return f"Linearised (contact_modes), filter x{scale:g}: {reg['verdict']} on {span}."
    return (f"Linearised (contact_modes), filter x{scale:g}: {reg['verdict']} on {span}, "
            f"small-step settling PD/P = {reg['ratio_min']:.2f}-{reg['ratio_max']:.2f}.")


def _nail(r: dict) -> str:
    e = r["exp2"]
    return (f"Ours (experiment 2, scripted hammer): P drives the nail {e['P']['nail_depth_mm']:.2f} mm "
            f"in {e['P']['contacts']} contacts, PD {e['PD']['nail_depth_mm']:.2f} mm in "
            f"{e['PD']['contacts']}; peak force error at impact P {e['P']['impact']['force'][0]:.0f} %, "
            f"PD {e['PD']['impact']['force'][0]:.0f} % (of the peak master force). PD strikes softer: "
            f"transparency at impact improves, the nail goes in more slowly.")


def _by_hand(r: dict) -> str:
    p = core.SimParams()
    e, o = p.environment, p.operator
    return (f"The hand is a firm arm ({o.hand_stiffness_Npm:g} N/m, {o.hand_damping_Nspm:g} N s/m, up "
            f"to {o.hand_force_limit_N:g} N: the Operator folder's defaults). The nail needs R0 = "
            f"{e.nail_r0_N:g} N of contact force to start and R0 + R1 L = "
            f"{e.nail_r0_N + e.nail_r1_Npm * e.nail_length_m:g} N at its full {1e3 * e.nail_length_m:g} mm; "
            "with the scripted hammer (experiment 2): " + _nail(r).split(": ", 1)[1])


# experiment 1's window (core.paper.experiment1.window_map): the soft link at K_f = 2.3
_WK, _WD = experiment1.SOFT_LINK
_WG = 2.3
WINDOW_MODEL = f"robot_soft_{_WG:g}"  # its row of the operator table (SOFT_LINK_GAINS)
_WLIM = experiment1.robot_gain_limit(core.SimParams().replace(robot_link_stiffness_Npm=_WK,
                                                              robot_link_damping_Nspm=_WD))

PRESETS: tuple[Preset, ...] = (
    Preset("Experiment 1: operator robot on steel", "wall", "robot", "PD", True, 0.1,
           "The force-controlled operator robot pushes 5.8 N; the slave strikes the steel block. "
           "Watch the impact view: PD (solid) against the P twin (dashed), their peak force and "
           "settling time in the scoreboard.", _exp1),
    Preset("Experiment 1's window: soft link, robot gain near its limit", "wall", "robot", "PD", True, 0.1,
           f"The operator robot on a soft, lightly damped link ({_WK:g} N/m, {_WD:g} N s/m) with its force "
           f"gain pushed to K_f = {_WG:g}, past where its own loop against a held master grows "
           f"(K_f = {_WLIM:.3g}): the master yields, so the coupled loop still settles, but slowly. "
           "Watch the force chart after the impact: the P twin (dashed) keeps ringing while PD (solid) "
           "damps the ringing in fewer swings; the scoreboard's settling times show "
           "PD faster, as the paper claims. The master's overshoot does not follow the paper: PD's is "
           "not smaller.", _window,
           {"robot_link_stiffness_Npm": _WK, "robot_link_damping_Nspm": _WD, "robot_force_gain": _WG}),
    Preset("PD settles faster: soft contact, filter x3", "wall", "constant", "PD", True, 0.25,
           "A 1e3 N/m contact with the yank filter 3x Table I's bandwidth, pushed by a 5.8 N force "
           "source: the yank damps the contact oscillation, so PD settles in fewer swings than P.",
           lambda r: _region_text(r, 3.0, 1000.0),
           {"wall_stiffness_Npm": 1000.0, "beta": 0.0005 * 3, "gamma": 2e-6 * 9}),
    Preset("PD unstable: a fast filter (x10) on steel", "wall", "constant", "P", True, 0.25,
           "The same force source on a 3.16e4 N/m wall with the filter 10x Table I's bandwidth: the "
           "P run settles while the PD twin's loop is unstable: its ringing grows until the slave's motor "
           f"sits at its {core.SimParams().slave.force_limit_N:g} N limit, then goes on as a sustained "
           "oscillation of steady size (the motor's limit caps it, so the divergence guard never trips "
           "and nothing is reset). A faster yank is not always better.",
           lambda r: _region_text(r, 10.0, 31622.776601683792),
           {"wall_stiffness_Npm": 31622.776601683792, "beta": 0.0005 * 10, "gamma": 2e-6 * 100}),
    Preset("Hammer the nail yourself (mouse)", "nail", "hand", "PD", True, 1.0,
           "Drag the orange handle back and forth along the rail, about 80 mm, one swing every second "
           "or faster: each strike must reach the force the panel's Operator folder names "
           "(R0 + R1 depth). The scoreboard shows the depth each strike gains in PD and in the P twin.",
           _by_hand),
    Preset("Hammering the nail: P against PD", "nail", "hammer", "PD", True, 0.25,
           "The scripted hammering hand (experiment 2) strikes the nail 6 times. The impact view "
           "freezes each strike; the scoreboard counts the depth each strike gained, per mode.", _nail),
)


def load_results(path: Path = RESULTS) -> dict:
    """results.json, or {} if it is missing or unreadable (every verdict then says so)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def verdict_text(preset: Preset, results: dict) -> str:
    """The preset's verdict from ``results``, or MISSING if a number is not there."""
    try:
        return preset.verdict(results)
    except (KeyError, IndexError, TypeError, ValueError):
        return f"Verdict: {MISSING} (docs/results/results.json lacks it)."


def preset_params_of(changes: dict) -> core.SimParams:
    """Table I with ``changes`` (validated by core)."""
    return core.SimParams().replace(**changes)


def preset_params(preset: Preset) -> core.SimParams:
    """Table I with the preset's changes (validated by core)."""
    return preset_params_of(preset.params)


def apply_preset(runner, preset: Preset) -> None:
    """Scenario, parameters, operator, mode, twin and speed, through the command path."""
    runner.set_compare(False)
    runner.set_scenario(preset.scenario)
    p = preset_params(preset).replace(force_control=preset.force_control)
    now = runner.view.params.flat()
    changes = {k: v for k, v in p.flat().items() if now.get(k) != v}
    if changes:
        runner.set_params(**changes)
    runner.reset()
    runner.set_operator(preset.operator)
    runner.set_compare(preset.compare)
    runner.set_run(paused=False, speed=preset.speed)


def wall_hint(R) -> str:
    """The hint of the GUI's wall-stiffness slider, from the contact map: where PD
    settles a small force step faster or slower than P with Table I's filter, and where
    a 10x faster filter is unstable."""
    faster, slower = spans(R, 1.0, "PD faster"), spans(R, 1.0, "P faster")
    unstable = spans(R, 10.0, "PD unstable")
    out = "small force steps, Table I filter: PD settles"
    out += f" faster on {faster} N/m" if faster else " no faster anywhere"
    out += f", slower on {slower} N/m" if slower else ""
    out += f"; a 10x filter is unstable on {unstable} N/m" if unstable else ""
    return out + " (yanksim reproduce)"
