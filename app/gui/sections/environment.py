"""The Environment folder's contact fields: the built-in Hunt-Crossley contact's
parameters and each contact plugin's, each shown only while the scenario's environment
is that contact (``hunt_crossley``, or the plugin's name: a contact plugin brings a
scenario of its own name, core.scenarios), hidden otherwise.

They are the panel's typed number fields (app.gui.inputs: Enter applies, a refusal is a
"Refused" notice naming the rule and the field shows what is in force again), built the
way the Channel folder builds a controller plugin's (app.gui.sections.channel): a plugin
parameter is set by dotted name ("soft_contact.k") and its hint is its doc and rule; a
Hunt-Crossley one by its name, its hint the rule core.params declares for it. Every
value goes through ``Runner.set_params``, the one command path, which refuses what core
refuses and changes nothing then.

:func:`add_environment_fields` is called inside the panel's Environment folder (after
the wall's stiffness, which the panel shows in every scenario) and registers the fields
as a section (app.gui.frame), synced with the panel.
"""

from __future__ import annotations

from core import plugin_table

from ..frame import Section
from ..inputs import FieldSpec, NumberField, plugin_spec, rule_words

HUNT_CROSSLEY = "hunt_crossley"  # the built-in environment (core.physics.environments)
_HC = (  # (name, label, unit, what it is); the rules are core.params'
    ("hc_m", "contact at", "m", "where the contact starts"),
    ("hc_stiffness_Npmn", "contact stiffness k", "N/m^n", "f = k d^n (1 + lambda v), d the penetration"),
    ("hc_exponent", "contact exponent n", "", "1 a linear spring, 1.5 Hertz's sphere"),
    ("hc_damping_spm", "contact damping lambda", "s/m", "the damper k lambda d^n grows with d"),
)


def _hc_spec(name: str, label: str, unit: str, doc: str) -> FieldSpec:
    return FieldSpec(name, label, unit, lambda p: getattr(p.environment, name),
                     hint=f"Hunt-Crossley: {doc}; {rule_words(name)}")


class EnvironmentFields(Section):
    """The contact fields; see the module docstring. ``fields``: [(environment, name
    applied, NumberField)], the order shown."""

    def __init__(self, panel):
        self.runner = panel.runner
        gui = panel.server.gui
        p = self.runner.view.params
        specs = [(HUNT_CROSSLEY, _hc_spec(*row)) for row in _HC]
        specs += [(name, plugin_spec(name, q)) for name, pl in plugin_table.contacts().items()
                  for q in pl.params]
        self.fields = []
        for env, spec in specs:
            field = NumberField(gui, spec, spec.get(p),
                                lambda v, n=spec.name: self.runner.set_params(**{n: v}), self._refuse)
            self.fields.append((env, spec.name, field))
        self._seen = -1
        self.sync(force=True)

    def _refuse(self, client, err: Exception) -> None:
        if client is not None:
            client.add_notification("Refused", str(err), color="red", auto_close_seconds=8.0)
        self.sync(force=True)

    def sync(self, force: bool = False) -> None:
        """Show the values in force, and only the current environment's fields."""
        v = self.runner.view
        if not force and v.version == self._seen:
            return
        self._seen = v.version
        env = v.scenario.environment
        for name, _, field in self.fields:
            field.show(field.spec.get(v.params), force=force)
            field.visible = name == env


def add_environment_fields(panel) -> EnvironmentFields:
    """Add the contact fields where the panel's GUI is (its Environment folder) and
    register them as one of its sections."""
    return panel.add_section(EnvironmentFields(panel))
