"""Number inputs that mean what they show.

viser's number boxes parse what is typed on the client (``1e4`` becomes 14, ``1,5``
becomes 15) and clamp what they show but not what they send. The panel's numbers are
therefore text inputs parsed here, on the server, the way a scientist types them, and
committed with Enter (each field is its own viser form). A value is either applied
exactly as typed, and then shown as :func:`format_number` of the applied value, or
refused with a message that names the field, the value and the rule, and the field
returns to the applied value. Log sliders (beta, gamma, the wall's stiffness) snap to
three significant digits, so what they apply is exactly what their label shows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import core
from core import plugin_table
from core.physics.filters import gain_bounds

from ..prose import format_number, parse_number


def format_sci(v: float, unit: str = "") -> str:
    """A value for a label, two significant digits in powers of ten: ``1.0e5 N/m``."""
    if v == 0 or not math.isfinite(v):
        return f"{v:g} {unit}".strip()
    e = math.floor(math.log10(abs(v)))
    m = v / 10.0 ** e
    if round(m, 1) >= 10.0:
        m, e = m / 10.0, e + 1
    return f"{m:.1f}e{e} {unit}".strip()


def snap3(v: float) -> float:
    """``v`` rounded to three significant digits (what a log slider applies)."""
    return float(f"{v:.3g}")


def filter_rule(name: str, value: float, f: core.FilterParams) -> None:
    """Refuse ``value`` for the one filter gain the user changed, naming *that* gain's
    bound with the other two as they are (core.physics.filters.gain_bounds, eqs. 40-42)."""
    bounds = gain_bounds(name, f.alpha, f.beta, f.gamma)
    if bounds is not None and not bounds[0] < value < bounds[1]:
        raise ValueError(f"{name} = {format_number(value)} refused: {bounds[2]}")


@dataclass(frozen=True)
class FieldSpec:
    """A number the panel edits: its parameter name (for ``SimParams.replace``), label,
    unit, how to read it from the parameters, and an optional log slider's range
    (log10 of the value) beside the text field."""

    name: str
    label: str
    unit: str
    get: Callable[[core.SimParams], float]
    hint: str = ""
    log_range: tuple[float, float] | None = None
    bounds: tuple[float, float] | None = None  # the panel's range (the API takes what core does)

    def check(self, v: float) -> None:
        """ValueError naming the value if it is outside :attr:`bounds`."""
        if self.bounds is not None and not self.bounds[0] <= v <= self.bounds[1]:
            lo, hi = self.bounds
            raise ValueError(f"{self.name} = {format_number(v)}: outside the panel's range "
                             f"[{format_number(lo)}, {format_number(hi)}] {self.unit}".rstrip())

    @property
    def title(self) -> str:
        """The text field's label: name and unit."""
        return f"{self.label} [{self.unit}]" if self.unit else self.label


def plugin_spec(owner: str, q: plugin_table.Param) -> FieldSpec:
    """The field of plugin ``owner``'s parameter ``q``, set by dotted name ("pd_law.kp"):
    label its name and unit, hint its doc and rule (the plugin's own, which core applies),
    read from the parameters' plugin values (its default until set)."""
    path = f"{owner}.{q.name}"
    return FieldSpec(path, q.name, q.unit, lambda p: dict(p.plugin_values).get(path, q.default),
                     hint=f"{owner}: {q.doc + '; ' if q.doc else ''}{q.rule()}")


def rule_words(name: str) -> str:
    """The single-field rule core.params declares for parameter ``name`` (short or
    dotted), in the words a plugin parameter's rule is put in ("finite, >= 1 and <= 3"):
    read from core.params.constraints, never restated here."""
    path = core.params.resolve_name(name)
    default = core.SimParams().flat()[path]
    return plugin_table.Param(path.split(".")[-1], default, **core.params.constraints(path)).rule()


class NumberField:
    """A text input in its own form (Enter commits) and, for log quantities, a slider;
    ``apply(value)`` sends a value and raises ValueError to refuse it."""

    def __init__(self, gui, spec: FieldSpec, value: float, apply: Callable[[float], None],
                 refuse: Callable[[object, Exception], None]):
        self.spec, self._apply, self._refuse = spec, apply, refuse
        self.applied = float(value)
        self.slider = None
        if spec.log_range is not None:
            lo, hi = spec.log_range
            self.slider = gui.add_slider(self._slider_label(value), lo, hi, 0.05,
                                         self._slider_pos(value),
                                         hint="log10 slider; type exact values below")
            self.slider.on_update(self._on_slider)
        with gui.add_form(None) as form:
            self.text = gui.add_text(spec.title, format_number(value),
                                     hint=(spec.hint + "; " if spec.hint else "") + "Enter applies")
        form.on_submit(self._on_submit)
        self.form = form

    @property
    def visible(self) -> bool:
        """Whether the field (its form, text box and slider) is shown."""
        return self.text.visible

    @visible.setter
    def visible(self, on: bool) -> None:
        for h in (self.form, self.text, self.slider):
            if h is not None and h.visible != on:
                h.visible = on

    def _slider_label(self, v: float) -> str:
        return f"{self.spec.label} = {format_sci(v, self.spec.unit)}"

    def _slider_pos(self, v: float) -> float:
        lo, hi = self.spec.log_range
        return float(min(hi, max(lo, round(math.log10(v) / 0.05) * 0.05))) if v > 0 else lo

    def _commit(self, client, value: float) -> None:
        try:
            self.spec.check(value)
            self._apply(value)
        except ValueError as e:
            self._refuse(client, e)
            self.show(self.applied, force=True)
            return
        self.show(value, force=True)

    async def _on_submit(self, event) -> None:
        try:
            v = parse_number(self.spec.name, self.text.value)
        except ValueError as e:
            self._refuse(event.client, e)
            self.show(self.applied, force=True)
            return
        self._commit(event.client, v)

    async def _on_slider(self, event) -> None:
        if event.client is None:
            return
        lo, hi = self.spec.log_range
        x = self.slider.value
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (lo <= x <= hi):
            self._refuse(event.client, ValueError(
                f"{self.spec.name}: log10 = {x!r} is outside the slider's range [{lo:g}, {hi:g}]; "
                f"type the value in the field below"))
            self.show(self.applied, force=True)
            return
        self._commit(event.client, snap3(10.0 ** x))

    def show(self, value: float, force: bool = False) -> None:
        """Show the applied ``value`` (programmatic updates: the callbacks ignore them)."""
        value = float(value)
        if not force and value == self.applied:
            return
        self.applied = value
        text = format_number(value)
        if force or self.text.value != text:  # forced: the box may show what the server never heard
            self.text.value = text
        if self.slider is not None:
            pos, label = self._slider_pos(value), self._slider_label(value)
            if self.slider.value != pos:
                self.slider.value = pos
            if self.slider.label != label:
                self.slider.label = label
