"""yanksim: a 10 kHz bilateral-teleoperation simulator (PD force control with yank).

"yanksim" alone starts the live web simulator; the other commands run headless.
"yanksim params" lists every parameter name with its default and rule (the unit is
the name's suffix: _m, _N, _Npm, _radps, ...)."""

from __future__ import annotations

import argparse
import math
import sys

from .options import add_plugin_option, check_out_path, load_plugins, parse_sets

MAX_LOG_BYTES = 64 << 20  # an input log file read by `yanksim replay` (a live one is 1-3 MB)


def summary(r) -> dict:
    """Short figures of a run: peaks, settling, final state, nail depth."""
    from core import metrics

    T = float(r.t[1] - r.t[0]) if len(r.t) > 1 else 0.0
    s = {"scenario": r.scenario, "architecture": r.architecture, "force_control": r.force_control}
    if r.plugin_values:
        s["plugin_values"] = r.plugin_values
    s |= {"duration_s": len(r.t) * T,
         "peak_f_env_N": float(r.f_env.max()), "peak_f_s_N": float(r.f_s.max()),
         "peak_abs_f_m_N": float(abs(r.f_m).max()), "final_x_m_mm": float(r.x_m[-1] * 1e3),
         "final_x_s_mm": float(r.x_s[-1] * 1e3), "nail_depth_mm": float(r.nail_depth[-1] * 1e3),
         "fault": r.fault}
    onsets = metrics.contact_onsets(r.f_env, r.t)
    if len(onsets):
        s["first_contact_s"] = float(onsets[0])
        s["contacts"] = len(onsets)
        s["force_settling_s"] = metrics.settling_time(r.t, r.f_s, band=0.05, t0=onsets[0])
    return s


def _write_and_summarise(r, out: str | None) -> int:
    """Write a Result to --out (.csv or .npz) if given, print its summary; exit code."""
    if out and not out.endswith((".csv", ".npz")):
        raise ValueError(f"--out {out!r}: must end in .csv or .npz")
    s = summary(r)
    if out:
        (r.to_csv if out.endswith(".csv") else r.to_npz)(out)
        s["out"] = out
    for k, v in s.items():
        if isinstance(v, float):
            v = "nan" if math.isnan(v) else f"{v:.4g}"
        print(f"{k:>18}: {v}")
    return 1 if r.fault else 0


def cmd_run(a) -> int:
    """`yanksim run`: one headless simulation."""
    import core

    if a.out:
        if not a.out.endswith((".csv", ".npz")):
            raise ValueError(f"--out {a.out!r}: must end in .csv or .npz")
        check_out_path("--out", a.out)
    changes = parse_sets(a.set)
    if a.architecture:
        changes["architecture"] = a.architecture
    r = core.simulate(a.scenario, a.force_control, a.duration, **changes)
    return _write_and_summarise(r, a.out)


def cmd_replay(a) -> int:
    """`yanksim replay FILE`: an input log (GET /api/input-log) run headless, unchanged
    (bit for bit the live run) or with pinned changes (another mode, filter, gains)."""
    import json
    import os

    import core

    if a.out:
        if not a.out.endswith((".csv", ".npz")):
            raise ValueError(f"--out {a.out!r}: must end in .csv or .npz")
        check_out_path("--out", a.out)
    try:
        size = os.path.getsize(a.file)
        if size > MAX_LOG_BYTES:
            raise ValueError(f"{a.file!r}: {size / 2**20:.0f} MB; an input log is at most "
                             f"{MAX_LOG_BYTES >> 20} MB")
        with open(a.file, encoding="utf-8") as f:
            log = json.load(f)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{a.file!r}: cannot read an input log ({e})") from None
    except RecursionError:
        raise ValueError(f"{a.file!r}: nests arrays or objects too deeply to be an input log") from None
    changes = parse_sets(a.set)
    if a.force_control:
        changes["force_control"] = a.force_control
    log = core.InputLog.from_json(log)  # every check of the log before any work
    return _write_and_summarise(core.replay(log, **changes), a.out)


def cmd_params(a) -> int:
    """`yanksim params`: every parameter name --set (and the API) accepts, with its
    default and rule, read from SimParams (the one rule book)."""
    from core.params import SimParams, constraints, resolve_name

    flat = SimParams().flat()
    rows = []
    for name, value in flat.items():
        path = resolve_name(name) if "." not in name else name
        rule = constraints(path)
        if "choices" in rule:
            text = "one of " + ", ".join(map(str, rule["choices"]))
        else:
            sign = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
            text = ", ".join(f"{sign[k]} {v:g}" for k, v in rule.items())
        rows.append((name, value, text))
    if a.grep:
        rows = [r for r in rows if a.grep.lower() in r[0].lower()]
        if not rows:
            raise ValueError(f"--grep {a.grep!r}: no parameter name contains it")
    width = max(len(r[0]) for r in rows)
    for name, value, text in rows:
        print(f"{name:<{width}}  {value!s:<14}  {text}")
    return 0


def cmd_bench(a) -> int:
    """`yanksim bench`: the kernel's speed figures."""
    from ..reports import bench

    bench.run(as_json=a.json, quick=a.quick)
    return 0


def cmd_reproduce(a) -> int:
    """`yanksim reproduce`: the paper's figures and tables beside ours (app.reports.reproduce)."""
    from ..reports import reproduce

    return reproduce.run(out=a.out, readme=a.readme)


def cmd_serve(a) -> int:
    """`yanksim serve` (the default): the live simulator, its page and API."""
    from .. import server

    return server.serve(host=a.host, port=a.port, viser_port=a.viser_port, scenario=a.scenario,
                        force_control=a.force_control, open_browser=a.open,
                        allow_hosts=tuple(a.allow_host or ()), max_connections=a.max_connections,
                        head_timeout_s=a.head_timeout, architecture=a.architecture)


def force_control(text: str) -> str:
    """A force-control mode in any case ("p", "Pd"): the canonical name."""
    from core.params import FORCE_CONTROL_MODES

    for m in FORCE_CONTROL_MODES:
        if text.strip().upper() == m.upper():
            return m
    raise argparse.ArgumentTypeError(f"{text!r}: must be one of {', '.join(FORCE_CONTROL_MODES)} "
                                     f"(any case)")


class _Help(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every option's default in its help line (where it has one); descriptions kept as
    written."""

    def _get_help_string(self, action):
        if action.default in (None, False) or action.default is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def _architecture_option(p, what: str) -> None:
    """``--architecture NAME``: a built-in one or a controller plugin loaded by --plugin."""
    from core import plugin_table

    p.add_argument("--architecture", default=None, choices=list(plugin_table.architectures()),
                   help=f"the bilateral architecture {what} (default: the parameters' own, acceleration; "
                        f"a controller plugin's name once --plugin loaded it)")


def _serve_args(p) -> None:
    import core
    from core.params import FORCE_CONTROL_MODES

    from ..web.connections import HEAD_TIMEOUT_S, MAX_HTTP_CONNECTIONS

    p.add_argument("--host", default="127.0.0.1", help="interface for both servers (anything but the "
                   "loopback is reachable from other hosts and prints a warning)")
    p.add_argument("--port", type=int, default=8000, help="FastAPI port (the page and the API)")
    p.add_argument("--viser-port", type=int, default=8080, help="viser (3D scene) port")
    p.add_argument("--scenario", default="nail", choices=list(core.SCENARIOS), help="what the slave meets")
    p.add_argument("--force-control", default="PD", type=force_control, metavar="|".join(FORCE_CONTROL_MODES),
                   help="force control: P or PD (any case)")
    _architecture_option(p, "the live run starts with")
    add_plugin_option(p)
    p.add_argument("--open", action="store_true", help="open a browser")
    p.add_argument("--allow-host", action="append", metavar="NAME",
                   help="a host name browsers may use for this server besides the loopback names and "
                        "--host (repeatable); requests naming any other host are refused")
    p.add_argument("--max-connections", type=int, default=MAX_HTTP_CONNECTIONS,
                   help="open HTTP connections at most; beyond, the oldest idle one is closed")
    p.add_argument("--head-timeout", type=float, default=HEAD_TIMEOUT_S, metavar="SECONDS",
                   help="an HTTP connection must send each request head within this time")


def build_parser() -> argparse.ArgumentParser:
    """The `yanksim` argument parser, one subcommand per cmd_* function."""
    import core

    p = argparse.ArgumentParser(prog="yanksim", description=__doc__, formatter_class=_Help)
    sub = p.add_subparsers(dest="cmd")
    sv = sub.add_parser("serve", help="the live web simulator (the default)")
    _serve_args(sv)
    sv.set_defaults(fn=cmd_serve)
    r = sub.add_parser("run", help="one headless simulation; prints a summary")
    r.add_argument("--scenario", default="wall", choices=list(core.SCENARIOS), help="what the slave meets")
    r.add_argument("--force-control", default="PD", type=force_control,
                   metavar="|".join(core.FORCE_CONTROL_MODES), help="force control: P or PD (any case)")
    r.add_argument("--duration", type=float, default=2.0, help="seconds of simulated time")
    _architecture_option(r, "of the run")
    add_plugin_option(r)
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="parameter override, e.g. --set w2=10 --set slave.mass_kg=0.5 "
                        "--set x_m0=0.01 (the names: yanksim params)")
    r.add_argument("--out", help="write the samples to FILE.csv or FILE.npz")
    r.set_defaults(fn=cmd_run)
    b = sub.add_parser("bench", help="speed of the kernel (steps/s, JIT, sweep scaling)")
    b.add_argument("--json", action="store_true", help="print the figures as JSON")
    b.add_argument("--quick", action="store_true", help="shorter runs")
    b.set_defaults(fn=cmd_bench)
    rp = sub.add_parser("reproduce", help="regenerate the paper's figures and tables beside ours")
    rp.add_argument("--out", default="reproduction", help="directory for PNGs, results.json, results.md")
    rp.add_argument("--readme", default="auto", help="README whose Results block to rewrite ('auto': the "
                    "repository's, when --out is its docs/results; '' for none)")
    rp.set_defaults(fn=cmd_reproduce)
    rl = sub.add_parser("replay", help="run an input log of the live app (GET /api/input-log) headless")
    rl.add_argument("file", help="the input log (JSON)")
    rl.add_argument("--force-control", type=force_control, metavar="|".join(core.FORCE_CONTROL_MODES),
                    help="replay the same hand input in this mode (any case; default: the log's own)")
    rl.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="a parameter pinned for the whole replay, e.g. --set w2=10")
    rl.add_argument("--out", help="write the samples to FILE.csv or FILE.npz")
    rl.set_defaults(fn=cmd_replay)
    from . import sweep as sweep_cli  # `yanksim sweep` lives in its own module

    sweep_cli.add_parser(sub)
    from . import transparency as transparency_cli  # `yanksim transparency` (issue 13)

    transparency_cli.add_parser(sub)
    pa = sub.add_parser("params", help="list every parameter name with its default and rule")
    pa.add_argument("--grep", metavar="TEXT", help="only the names that contain TEXT")
    add_plugin_option(pa)
    pa.set_defaults(fn=cmd_params)
    for sp in sub.choices.values():
        # one help style for every subcommand: defaults shown, no markup, P/PD in any case
        sp.formatter_class = _Help
        if sp.description:
            sp.description = sp.description.replace("``", '"').replace("`", '"')
        for act in sp._actions:
            if act.dest == "force_control":
                act.type, act.choices, act.metavar = force_control, None, "|".join(core.FORCE_CONTROL_MODES)
    return p


def main(argv: list[str] | None = None) -> int:
    """The `yanksim` entry point; returns the exit status (2 for a refused argument or
    plugin). ``--plugin`` files are loaded first: the parser's choices (architectures,
    scenarios) include what they register."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        load_plugins(argv)
    except ValueError as e:  # core.plugins names the file and what went wrong
        print(f"yanksim: error: {e}", file=sys.stderr)
        return 2
    p = build_parser()
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["serve", *argv]  # `yanksim` alone is `yanksim serve`
    a, extra = p.parse_known_args(argv)
    if extra:
        # a mistyped option of a subcommand: answered with that subcommand's usage
        sp = p._subparsers._group_actions[0].choices.get(a.cmd) if a.cmd else None
        (sp or p).error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return a.fn(a)
    except ValueError as e:
        print(f"yanksim: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

