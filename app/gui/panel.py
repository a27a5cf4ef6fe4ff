"""The control panel (viser GUI): the live P/PD toggle, guided experiments, operator,
scenario and run controls, gains and filter, the environment, CSV export, and the
charts (the impact view and the live charts, app.gui.impact and app.gui.charts).

Numbers are text fields parsed on the server (app.gui.inputs): what is applied is what is
shown. User changes go to the runner's one command path; a refused value raises a
notification to that user naming the field, the value and the rule, and the control
returns to the applied value. Changes made elsewhere (the HTTP API, another tab) are
pulled into the controls by :meth:`Panel.sync`, as programmatic updates
(``event.client is None``), which the callbacks ignore.

Folders added by other modules hook in with one call each at the end of
``Panel.__init__`` (``add_channel_folder(self)``), which registers the section
(:meth:`Panel.add_section`, app.gui.frame.Section): the panel calls its ``on_frame``
once a frame and its ``sync`` with its own. Nothing is patched. The Environment folder's
contact fields (Hunt-Crossley's, a contact plugin's: app.gui.sections.environment) are
such a section, added inside that folder; the wall's stiffness is the panel's own field,
shown in every scenario.
"""

from __future__ import annotations

import dataclasses
import datetime
import logging
import math
from collections.abc import Callable

import numpy as np
import viser

import core
from core.analysis.strikes import SETTLING_DEF
from core.simulation import CSV_READ_HINT, csv_units, samples_csv

from ..live.runner import COPY_PIECE, SPEED_RANGE, Runner
from ..web.viser_guard import guard_of
from ..web.viser_port import EXPORT_PATH  # served on the viewer's own port
from .callbacks import user_action
from .charts import LiveCharts
from .experiments import PRESETS, apply_preset, load_results, verdict_text, wall_hint
from .frame import Frame, Section
from .impact import ImpactView
from .inputs import FieldSpec, NumberField, filter_rule, format_number, parse_number
from .scene import fit_camera
from .sections.channel import add_channel_folder
from .sections.environment import add_environment_fields
from .sections.replay import add_replay_folder
from .sections.transparency import add_transparency_tab

log = logging.getLogger("yanksim.panel")
CHART_PANEL_PX = 360
CSV_TINY = 1e-15  # |x| below this is written as 0 (far below every channel's resolution in SI)

GAINS = (
    FieldSpec("y1", "y1, position P", "1/s^2", lambda p: p.controller.y1,
              "eq. 27: e_p'' + w1 e_p' + y1 e_p = 0",
              bounds=(100, 20000)),
    FieldSpec("w1", "w1, position D", "1/s", lambda p: p.controller.w1,
              bounds=(10, 1000)),
    FieldSpec("y2", "y2, force P", "1/s^2", lambda p: p.controller.y2,
              "eq. 28: e_f'' + w2 e_f' + y2 e_f = 0",
              bounds=(1, 500)),
    FieldSpec("w2", "w2, force D (yank)", "1/s", lambda p: p.controller.w2, "used in PD only; P is w2 = 0",
              bounds=(0, 50)),
    FieldSpec("eta", "eta = k_es/k_em", "", lambda p: p.controller.eta,
              "sigma1 = eta/(eta+1), sigma2 = 1/(eta+1); sigma3 kept",
              bounds=(0.1, 10)),
    FieldSpec("alpha", "alpha", "", lambda p: p.filter.alpha, "eq. 40: 0 < alpha < 2",
              bounds=(0.01, 1.99)),
    FieldSpec("beta", "beta", "", lambda p: p.filter.beta, "eq. 41: 0 < beta < 4 - 2 alpha",
              log_range=(-6.0, 0.5),
              bounds=(1e-06, 3.16)),
    FieldSpec("gamma", "gamma", "", lambda p: p.filter.gamma,
              "eq. 42: 0 < gamma < 4 alpha beta / (2 - alpha)",
              log_range=(-8.0, 0.0),
              bounds=(1e-08, 1.0)),
    FieldSpec("g_dis_radps", "DOB cut-off g_dis", "rad/s", lambda p: p.observers.g_dis_radps,
              bounds=(100, 5000)),
    FieldSpec("g_reac_radps", "RFOB cut-off g_reac", "rad/s", lambda p: p.observers.g_reac_radps,
              bounds=(100, 5000)),
)
HAND = (
    FieldSpec("hand_stiffness_Npm", "hand stiffness", "N/m", lambda p: p.operator.hand_stiffness_Npm,
              bounds=(20, 5000)),
    FieldSpec("hand_damping_Nspm", "hand damping", "N s/m", lambda p: p.operator.hand_damping_Nspm,
              bounds=(0, 200)),
    FieldSpec("hand_force_limit_N", "hand force limit", "N", lambda p: p.operator.hand_force_limit_N,
              bounds=(1, 500)),
)
GLOSSARY = "  \n".join((
    "**yank**: the time derivative of force [N/s], here from the alpha-beta-gamma filter on each "
    "RFOB estimate; PD force control feeds the yank error back (w2), P does not (w2 = 0).",
    "**RFOB**: reaction force observer; it estimates the outside force on a motor from its current "
    "and motion (f_m on the master, f_s on the slave; + when the outside pushes against +x). "
    "**DOB**: disturbance observer, which makes each motor an acceleration-controlled plant.",
    "**f_env**: the true contact force of the environment (the impact view's curves).",
    "**PD on** (the grey dashed line in the live charts): high while PD ran, low while P ran.",
    "**e_p, e_f**: position error x_m - x_s and force error f_m + f_s (0: action = reaction).",
    "**Z_t**: the impedance the operator feels through the teleoperator (force over velocity at "
    "the hand); **Z_e**: the environment's, which the slave meets. Z_t = Z_e: perfect transparency.",
    "**Llewellyn**: the criterion for a two-port to be absolutely stable (stable with every "
    "passive operator and environment); the Transparency tab counts the frequencies where it holds.",
    "**critical delay / Z-width**: the one-way delay above which the linear loop becomes unstable "
    "on a wall of that stiffness (passivity control left out).",
    "**TDPA**: time-domain passivity approach: an observer of the energy the link creates and a "
    "damper that takes it out. **wave**: wave variables (position-position only).",
    f"**{SETTLING_DEF}**.",
    "**strike**: a contact onset after at least 50 ms without contact; its peak is the largest f_env.",
    "**runner woke late Nx**: the simulation thread woke more than 50 ms after the previous time "
    "(a loaded machine); it then ran the steps it owed, so the simulated run is unchanged.",
))


def saturation_note(state, params) -> str:
    """A status line when a motor's command sits at its force limit (the hand can push
    harder than the 10 N motors can answer: the slave then stops pressing harder and the
    master runs ahead of it), else ""."""
    at = [f"{side} {p.force_limit_N:g} N" for side, u, p in (("master", state["u_m"], params.master),
                                                               ("slave", state["u_s"], params.slave))
          if abs(u) >= p.force_limit_N * (1.0 - 1e-9)]
    return f"  \n**motor at its force limit:** {', '.join(at)}" if at else ""


def _wall_hint() -> str:
    """Where PD settles faster or slower on the wall, from docs/results/results.json."""
    try:
        return wall_hint(load_results())
    except (KeyError, IndexError, TypeError, ValueError):
        return "where PD helps on the wall: run `yanksim reproduce` (docs/results/results.json)"


WALL = (
    FieldSpec("wall_stiffness_Npm", "wall stiffness", "N/m", lambda p: p.environment.wall_stiffness_Npm,
              _wall_hint(),  # from the committed results (app.gui.experiments.wall_hint), never copied
              log_range=(1.0, 6.0),
              bounds=(10, 1000000.0)),
)
SLIDERS = (*GAINS, *HAND, *WALL)  # every number the panel edits (name, hint, ...)

# Yank-filter bandwidth presets: Table I's beta, gamma scaled by s and s^2 (the filter's
# poles scale by s). The bandwidth shown is |s| of the filter's slow pole pair, exact.
TABLE_I_FILTER = core.FilterParams()


def _filter_bandwidth_hz(k: float) -> float:
    from core.analysis.linearize import abg_poles

    f = TABLE_I_FILTER
    s = abg_poles(f.alpha, f.beta * k, f.gamma * k * k, core.SimParams().T_s)[1]
    return float(abs(s[np.argmax(s.imag)]) / (2 * math.pi))


FILTER_PRESETS = {(f"Table I x{k}" if k > 1 else "Table I") + f" ({_filter_bandwidth_hz(k):.1f} Hz)": k
                  for k in (1, 3, 10, 30)}
RESET_TEXT = {"nail": "Reset (pulls the nail out)", "wall": "Reset (back off the wall)",
              "spring": "Reset (spring released)"}
SPEEDS = ("0.01", "0.05", "0.1", "0.25", "1")


def reset_label(scenario: str) -> str:
    """The reset button's text in ``scenario``."""
    return RESET_TEXT.get(scenario, "Reset to the scenario start")


def _scenario_hint() -> str:
    return "; ".join(f"{n}: {s.description}" for n, s in core.SCENARIOS.items())


def csv_text(main: np.ndarray, twin: np.ndarray | None, v) -> str:
    """The export: comment lines (how to read it, the run, the parameters and the units,
    core.CHANNEL_DOC), a header line, then one row a sample; the twin's channels
    (``twin_*``, its mode named) beside the main run's at the same steps (``twin``: as
    :func:`export_samples` copies it, its newest samples at the main run's newest) when
    compare is on, empty before the twin started. Nine significant
    digits; |x| < CSV_TINY written as 0 (no 3.5e-46 from a decaying filter)."""
    mode = v.force_control
    names = list(core.CHANNELS)
    other = "P" if mode == "PD" else "PD"
    lines = [f"yanksim export, {CSV_READ_HINT}",
             f"scenario {v.scenario.name}, force control {mode}"
             + (f", twin in {other} (columns twin_*, the same steps: twin_t = t)" if twin is not None else "")
             + f", operator {v.operator}, t_end = {v.t:.4f} s, exported "
             + datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")]
    lines.append("parameters: " + "; ".join(f"{k}={val}" for k, val in v.params.flat().items()))
    lines.append(csv_units())
    cols = names + ([f"twin_{c}" for c in names] if twin is not None else [])
    block = main
    if twin is not None:
        k = min(twin.shape[1], main.shape[1])
        tw = np.full(main.shape, np.nan)  # before the twin started: empty cells
        if k:
            tw[:, main.shape[1] - k:] = twin[:, twin.shape[1] - k:]
        block = np.vstack([main, tw])
    return samples_csv(block, "\n".join(lines), columns=cols, tiny=CSV_TINY, blank_nan=twin is not None)


def export_samples(runner: Runner, seconds: float, twin: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """(main, twin) copies of the newest ``seconds`` of every channel, the twin's (None
    without ``twin`` or a twin) at the same control steps as the main run's (its newest
    at the main's newest, shorter if it started later). Copied a piece at a time through
    the command path, both runs' piece in the same command, at step indices fixed by the
    first: the runner never stops for one big copy and never moves one run against the
    other. A restart midway ends the copy there (the newest part is returned)."""
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds >= 0):
        raise ValueError(f"seconds={seconds!r}: must be a finite number >= 0")

    def first(pair):
        epoch, end, held, T = pair.mark(False)
        n = min(held, int(round(seconds / T)))
        tw = None
        if twin and pair.twin is not None:
            _, t_end, t_held, _ = pair.mark(True)
            tw = (t_end, min(n, t_held))
        return epoch, end, n, tw

    epoch, end, n, tw = runner.command(first, changes=False)
    width = len(core.CHANNELS)
    main = np.empty((width, n))
    other = np.full((width, n), np.nan) if tw is not None else None
    lo_twin = end - tw[1] if tw is not None else end  # main step index of the twin's oldest sample

    def take(pair, s: int, m: int):
        a = pair.piece(False, epoch, s, m)
        b = None
        if a is not None and tw is not None and s + m > lo_twin:
            lo = max(s, lo_twin)
            b = (lo - s, pair.piece(True, epoch, lo - end + tw[0], s + m - lo))
        return a, b

    k = n  # main[:, k:] is filled
    while k > 0:
        m = min(COPY_PIECE, k)
        start = end - (n - k) - m
        a, b = runner.command(lambda pair, s=start, m=m: take(pair, s, m), changes=False)
        if a is None or (b is not None and b[1] is None):
            break
        main[:, k - m:k] = a
        if b is not None:
            other[:, k - m + b[0]:k] = b[1]
        k -= m
    return main[:, k:], (other[:, k:] if other is not None else None)


def csv_name(v) -> str:
    """``yanksim_<scenario>_<mode>_<UTC time>.csv``."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
    return f"yanksim_{v.scenario.name}_{v.force_control}_{stamp}.csv"


def _export_link(seconds: float) -> str:
    """The one-click export: a link the browser downloads from the viewer's own origin."""
    s = format_number(seconds)
    return (f'<a href="{EXPORT_PATH}?seconds={s}" download style="display:block;text-align:center;'
            'padding:5px;border-radius:4px;background:#1971c2;color:#fff;text-decoration:none;'
            f'font-size:14px">Export CSV (last {s} s)</a>')


class Panel:
    """The GUI controls and charts of one viser server, wired to the runner's commands."""

    def __init__(self, server: viser.ViserServer, runner: Runner):
        self.server, self.runner = server, runner
        self.queued_bytes: Callable[[], int] = lambda: 0  # the viewer tells what waits to be sent
        self.results = load_results()
        v = runner.view
        gui = server.gui
        self._seen_version = -1
        self._frame = 0
        self.sections: list[Section] = []  # called once a frame, in the order added
        self.section_errors = 0
        self._speed_shown = v.speed
        self._export_s = 10.0
        gui.configure_theme(control_layout="fixed", control_width="medium", dark_mode=True,
                            show_share_button=False)
        self.mode_md = gui.add_markdown("")
        self.pd = gui.add_checkbox("PD force control (yank)", v.force_control == "PD",
                                   hint="P: w2 = 0, the usual scheme; PD: with yank (the paper). Live: "
                                        "the state does not jump")
        self.status = gui.add_markdown("")
        self.fields: dict[str, NumberField] = {}
        with gui.add_folder("Experiments (guided)"):
            self.experiment = gui.add_dropdown("Experiment", tuple(p.title for p in PRESETS),
                                               initial_value=PRESETS[0].title)
            self.run_experiment = gui.add_button("Set it up", color="teal",
                                                 hint="scenario, operator, gains, filter, wall, "
                                                      "compare and speed in one click")
            self.experiment_md = gui.add_markdown("")
        with gui.add_folder("Scenario and run"):
            self.scenario = gui.add_dropdown("Scenario", tuple(core.SCENARIOS), initial_value=v.scenario.name,
                                             hint=_scenario_hint())
            self.scenario_md = gui.add_markdown("")
            self.reset = gui.add_button(reset_label(v.scenario.name))
            self.defaults = gui.add_button("Reset to defaults", color="gray",
                                           hint="Table I and every other parameter back to its default, PD, "
                                                "no twin, 1x, the scenario's start, the hand on the master")
            self.pause = gui.add_checkbox("Pause", v.paused)
            self.step = gui.add_button("Single step (1 ms)")
            with gui.add_form(None) as self._speed_form:
                self.speed = gui.add_text("Speed [x real time]", format_number(v.speed),
                                          hint=f"{SPEED_RANGE[0]:g} to {SPEED_RANGE[1]:g}; Enter applies")
            self.speed_buttons = gui.add_button_group("Speed preset", SPEEDS)
            self.compare = gui.add_checkbox("Compare P and PD (twin)", v.compare,
                                            hint="a twin runs the other mode on the same hand input")
            self.reset_view = gui.add_button("Reset view", hint="the camera back to its start")
        with gui.add_folder("Operator"):
            self.robot = gui.add_button("Operator robot: 5.8 N push (exp. 1)")
            self.hammer = gui.add_button("Auto-hammer (exp. 2)")
            gui.add_markdown("Grab the orange handle to take over again. The hand: a spring-damper "
                             "toward the ghost, limited in force.")
            for spec in HAND:
                self._field(spec, v.params)
            self.strike_md = gui.add_markdown("")
        with gui.add_folder("Gains and filter"):
            for spec in GAINS:
                self._field(spec, v.params)
            self.preset = gui.add_dropdown("Yank filter bandwidth", (*FILTER_PRESETS, "custom"),
                                           initial_value=self._preset_name(v.params))
            self.derived = gui.add_markdown("")
        with gui.add_folder("Environment"):
            for spec in WALL:
                self._field(spec, v.params)
            self.environment = add_environment_fields(self)  # Hunt-Crossley's, a contact plugin's
        with gui.add_folder("Record"):
            with gui.add_form(None) as self._seconds_form:
                self.rec_seconds = gui.add_text("Seconds to export [s]", "10", hint="1 to 30; Enter applies")
            self.export_link = gui.add_html(_export_link(10.0))
        self.chart_panel = gui.add_panel()
        self._impact_tab = self.chart_panel.add_tab("Impact view", viser.Icon.BOLT)
        self._chart_tab = self.chart_panel.add_tab("Live charts", viser.Icon.CHART_LINE)
        self.impact = ImpactView(gui, self._impact_tab, runner)
        with self._chart_tab:
            self.chart_note = gui.add_markdown("", order=95)
            self.reset_zoom = gui.add_button("Reset chart zoom", order=96,
                                             hint="or double-click a chart")
        self.live = LiveCharts(gui, self._chart_tab, runner, atomic=server.atomic)
        self.chart_panel.dock_left()
        self.chart_panel.set_width(CHART_PANEL_PX)
        self._wire()
        self.sync(force=True)
        self.channel = add_channel_folder(self)  # delay, architecture, passivity
        self.replay = add_replay_folder(self)  # the same hand through the other mode
        self.transparency = add_transparency_tab(self)  # Z_t and Z-width, live
        with gui.add_folder("Glossary (what the names mean)", expand_by_default=False):
            self.glossary = gui.add_markdown(GLOSSARY)

    # -- building ------------------------------------------------------------------------
    def _field(self, spec: FieldSpec, p: core.SimParams) -> NumberField:
        def apply(value: float, name=spec.name) -> None:
            if name in ("alpha", "beta", "gamma"):
                filter_rule(name, value, self.runner.view.params.filter)
            self.runner.set_params(**{name: value})

        f = NumberField(self.server.gui, spec, spec.get(p), apply, self._refuse)
        self.fields[spec.name] = f
        return f

    @property
    def charts(self) -> dict:
        """The live charts' handles by key."""
        return self.live.handles

    def add_section(self, section: Section) -> Section:
        """Register ``section`` (anything with ``on_frame(frame)`` and ``sync(force)``):
        called once a frame after the panel's own charts, and synced with the panel."""
        self.sections.append(section)
        return section

    def on_frame(self, frame: Frame) -> None:
        """One frame (the viewer's frame thread): pull changes into the controls, then
        redraw the charts and every section."""
        self.sync()
        self.update_charts(frame=frame)

    def update_charts(self, t: np.ndarray | None = None, f_env: np.ndarray | None = None,
                      frame: Frame | None = None) -> None:
        """Redraw the charts (every other frame: half the bytes), the impact view and the
        sections (``frame``, or ``t``, ``f_env``: the samples since the last frame, if
        the caller has them)."""
        self._frame += 1  # the panel numbers the frames (the live charts redraw on even ones)
        frame = (Frame(self._frame, self.runner.view, t, f_env) if frame is None
                 else dataclasses.replace(frame, index=self._frame))
        self.impact.frame(frame.t, frame.f_env)
        if self._frame % 2 == 0:
            self.live.update()
        for section in self.sections:
            try:
                section.on_frame(frame)
            except Exception:  # one section must never stop the frame
                self.section_errors += 1
                log.exception("panel section %s failed", type(section).__name__)

    # -- callbacks -----------------------------------------------------------------------
    def _refuse(self, client, err: Exception) -> None:
        if client is not None:
            client.add_notification("Refused", str(err), color="red", auto_close_seconds=8.0)
        self.sync(force=True)

    def _wire(self) -> None:
        r = self.runner

        def user(fn):
            return user_action(fn, self._refuse, self.runner.errors)

        guard = guard_of(self.server)  # booleans only as booleans: Pause "no" is refused
        for h, label in ((self.pd, "PD force control"), (self.pause, "Pause"), (self.compare, "Compare")):
            guard.boolean(h, label)
        self.pd.on_update(user(lambda e: r.set_force_control("PD" if self.pd.value else "P")))
        self.robot.on_click(user(lambda e: r.set_operator("robot")))
        self.hammer.on_click(user(lambda e: r.set_operator("hammer")))
        self.scenario.on_update(user(lambda e: r.set_scenario(self.scenario.value)))
        self.reset.on_click(user(lambda e: (r.reset(), self.impact.request_clear())))
        self.defaults.on_click(user(lambda e: self.reset_to_defaults()))
        self.pause.on_update(user(lambda e: r.set_run(paused=bool(self.pause.value))))
        self.step.on_click(user(self._single_step))
        self._speed_form.on_submit(user(lambda e: r.set_run(
            speed=parse_number("speed", self.speed.value))))
        self.speed_buttons.on_click(user(lambda e: r.set_run(speed=float(self.speed_buttons.value))))
        self.compare.on_update(user(lambda e: r.set_compare(bool(self.compare.value))))
        self.reset_view.on_click(user(self._reset_camera))
        self.reset_zoom.on_click(user(lambda e: self.live.reset_zoom()))
        self._seconds_form.on_submit(user(self._set_export_seconds))
        self.preset.on_update(user(self._apply_preset))
        self.experiment.on_update(user(lambda e: self._show_experiment()))
        self.run_experiment.on_click(user(self._run_experiment))

    def reset_to_defaults(self) -> None:
        """Every parameter back to core.SimParams()'s (Table I and the rest), PD, no twin,
        running at 1x, the scenario restarted with the hand on the master (it stays)."""
        r = self.runner
        r.set_compare(False, force_control="other", architecture="same", passivity="same")
        now = r.view.params.flat()
        changes = {k: val for k, val in core.SimParams().replace(force_control="PD").flat().items()
                   if now.get(k) != val}
        if changes:
            r.set_params(**changes)
        r.set_scenario(r.view.scenario.name)  # its start and its own operator
        r.set_run(paused=False, speed=1.0)
        self.impact.request_clear()
        self.sync(force=True)

    def _reset_camera(self, event) -> None:
        fit_camera(event.client)

    def _preset_for(self):
        return next(p for p in PRESETS if p.title == self.experiment.value)

    def _show_experiment(self) -> None:
        p = self._preset_for()
        self.experiment_md.content = (f"**What to look for.** {p.look_for}  \n"
                                      f"**Verdict (yanksim reproduce).** {verdict_text(p, self.results)}")

    def _run_experiment(self, event) -> None:
        apply_preset(self.runner, self._preset_for())
        self.impact.request_clear()
        self.sync(force=True)

    @staticmethod
    def _preset_name(p: core.SimParams) -> str:
        for name, k in FILTER_PRESETS.items():
            f = TABLE_I_FILTER
            if (math.isclose(p.filter.alpha, f.alpha)
                    and math.isclose(p.filter.beta, f.beta * k, rel_tol=1e-6)
                    and math.isclose(p.filter.gamma, f.gamma * k * k, rel_tol=1e-6)):
                return name
        return "custom"

    def _apply_preset(self, event) -> None:
        k = FILTER_PRESETS.get(self.preset.value)
        if k is not None:
            f = TABLE_I_FILTER
            self.runner.set_params(alpha=f.alpha, beta=f.beta * k, gamma=f.gamma * k * k)

    def _single_step(self, event) -> None:
        done = self.runner.single_step(10)
        if done.startswith("paused"):  # it was running: say why it stopped
            event.client.add_notification("Single step", f"{done}. Untick Pause to run again.",
                                          color="blue", auto_close_seconds=6.0)
        self.sync(force=True)

    def _set_export_seconds(self, event) -> None:
        try:
            s = parse_number("seconds to export", self.rec_seconds.value)
            if not 1.0 <= s <= 30.0:
                raise ValueError(f"seconds to export = {format_number(s)}: must be in [1, 30]")
        except ValueError:
            self.rec_seconds.value = format_number(self._export_s)
            raise
        self._export_s = s
        self.rec_seconds.value = format_number(s)
        self.export_link.content = _export_link(s)

    def export(self, seconds: float) -> tuple[str, bytes]:
        """(file name, CSV bytes) of the last ``seconds``, with the twin's when it runs
        (copies through the command path: call off viser's event loop)."""
        v = self.runner.view
        main, twin = export_samples(self.runner, seconds, v.compare)
        return csv_name(v), csv_text(main, twin, v).encode()

    # -- pull state into the controls ----------------------------------------------------
    def sync(self, force: bool = False) -> None:
        """Pull changes made elsewhere (API, other tabs) into the controls, the sections'
        and the status."""
        self._sync_controls(force)
        for section in self.sections:
            section.sync(force)

    def _sync_controls(self, force: bool) -> None:
        v = self.runner.view
        if not force and v.version == self._seen_version:
            if self._frame % 5 == 0:  # the status at 5 Hz: a markdown update is a message
                self._update_status()
            return
        self._seen_version = v.version
        p = v.params
        want = [(self.pd, v.force_control == "PD"), (self.pause, v.paused),
                (self.scenario, v.scenario.name), (self.compare, v.compare),
                (self.preset, self._preset_name(p))]
        for h, value in want:
            if h.value != value:
                h.value = value
        if force or v.speed != self._speed_shown:  # never rewrite a field being typed in
            self._speed_shown = v.speed
            if self.speed.value != format_number(v.speed):
                self.speed.value = format_number(v.speed)
        for f in self.fields.values():
            f.show(f.spec.get(p), force=force)
        label = reset_label(v.scenario.name)
        if self.reset.label != label:
            self.reset.label = label
        self.scenario_md.content = f"*{v.scenario.description}*"
        s1, s2, s3 = p.controller.sigmas
        f = p.filter
        self.derived.content = (
            f"sigma1 = {s1:.3f}, sigma2 = {s2:.3f}, sigma3 = 1/{1 / s3:.0f} m/N  \n"
            f"beta = {f.beta:.3g} (< {4 - 2 * f.alpha:.3g}), gamma = {f.gamma:.3g} "
            f"(< {4 * f.alpha * f.beta / (2 - f.alpha):.3g})")
        mode = v.force_control
        head = f"Mode: {'PD (with yank)' if mode == 'PD' else 'P (no yank)'}"
        if p.channel.architecture in core.plugin_table.controllers():  # P/PD is the paper's law's
            head = f"Law: {p.channel.architecture} (a plugin; P/PD sets the paper's law)"
        self.mode_md.content = f"## {head}"
        if not self.experiment_md.content:
            self._show_experiment()
        self.chart_note.content = (f"Last {4:g} s of wall time = {1e3 * self.live_window(v):.0f} ms "
                                   f"simulated at {v.speed:g}x. Drag to zoom; double-click resets.")
        self._update_status()

    @staticmethod
    def live_window(v) -> float:
        from .charts import window_s

        return window_s(v.speed)

    def _update_status(self) -> None:
        v = self.runner.view
        st = v.stats
        fault = f"  \n**fault:** {v.fault}" if v.fault else ""
        fault += saturation_note(v.state, v.params)
        nail = f", nail {1e3 * v.nail_depth:.2f} mm" if v.scenario.environment == "nail" else ""
        twin = ""
        if v.twin_state is not None:
            other = "P" if v.force_control == "PD" else "PD"
            tw = v.twin_state
            twin = (f"  \ntwin ({other}, magenta): x_s {1e3 * tw['x_s']:.2f} mm"
                    + (f", nail {1e3 * tw['nail_depth']:.2f} mm" if nail else f", {tw['f_env']:.1f} N"))
        s = v.state
        arch = v.params.channel.architecture
        law = "" if arch == "acceleration" else f", law {arch}"  # the paper's needs no name
        self.status.content = (
            f"t = {v.t:.2f} s, {v.operator}{nail}{law}  \n"
            f"x_m {1e3 * s['x_m']:.2f} mm, x_s {1e3 * s['x_s']:.2f} mm{twin}  \n"
            f"real time x{st.rt_factor:.2f}, drift {1e3 * st.drift_s:+.1f} ms  \n"
            f"runner woke late {st.late_chunks}x, caught up{fault}")  # short lines: no wrapping
        if v.scenario.environment == "nail":
            e = v.params.environment
            need = e.nail_r0_N + e.nail_r1_Npm * v.nail_depth
            self.strike_md.content = (
                f"A strike drives the nail only above R0 + R1 depth = {e.nail_r0_N:g} N + "
                f"{e.nail_r1_Npm:g} N/m x {1e3 * v.nail_depth:.2f} mm = **{need:.1f} N** "
                "of contact force now.")
        else:
            self.strike_md.content = ""
