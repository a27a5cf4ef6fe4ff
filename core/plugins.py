"""Your own law: controller and contact plugins, registered by name, then run and
analysed like the built-ins.

>>> import core
>>> from core.plugins import Param, X, V, register_controller
>>> def master(own, held, T, par, state):      # a desired acceleration [m/s^2]
...     return -par[0] * (own[X] - held[X]) - par[1] * (own[V] - held[V])
>>> def slave(own, held, T, par, state):
...     return par[0] * (held[X] - own[X]) + par[1] * (held[V] - own[V])
>>> register_controller("pd", master, slave, params=[Param("kp", 3000.0, "1/s^2"),
...                                                    Param("kd", 200.0, "1/s")])
>>> r = core.simulate("wall", architecture="pd", duration=1.0)

The signatures, the signals and their signs are in :mod:`core.plugin_table` (and
docs/guide/plugins.md). A registered controller is an architecture: ``SimParams``,
``core.simulate``, ``core.Simulation``, ``core.study``, ``core.transparency``, the
critical-delay analyses, ``core.zwidth`` and ``core.replay`` take its name, and its
parameters by dotted name (``"pd.kp"``). A registered contact is an environment, with a
scenario of its name (the operator robot pushing 5.8 N into it, like experiment 1).

**How a plugin gets into the kernel.** Each law is compiled on its own (numba
``cfunc``, a fraction of a second) and the fused kernel calls it through its address
(core.physics.native): the kernel is not recompiled, stays cached, and holds no Python
in the loop. **What is checked** before a plugin is registered: its name, its parameter
spec (at most 8 parameters, each with a finite default inside its rule), the number of
arguments, that it compiles for float64 arrays and numbers returning a float, and then
two probe runs (:data:`PROBES`) with its defaults: a run that faults (a non-finite
command, a runaway the guard stops), that ends with a device pinned beyond its travel
(at an end stop) or that still moves faster than :data:`PROBE_SPEED_MPS` at its end is
refused, with a message that names the plugin
and what happened. Nothing is registered unless every check passed.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

from . import params as core_params
from . import plugin_table
from .plugin_table import (
    CONTACT_SIGNATURE,
    F_DIS,
    LAW_SIGNATURE,
    SIDES,
    YANK,
    ContactPlugin,
    ControllerPlugin,
    F,
    Param,
    V,
    X,
    architectures,
    contacts,
    controllers,
    environments,
)
from .scenarios import SCENARIOS, Scenario
from .simulation import simulate

# (scenario, seconds) of the probe runs: a quick 20 mm drag in free motion, then the
# operator robot's 5.8 N push on the steel wall (a controller) or on the contact
PROBES = (("drag", 1.0), ("wall", 1.0))
PROBE_SPEED_MPS = 0.5  # a device held still after 1 s moves slower than this
_LOADED: dict[str, list[str]] = {}  # what load() read: origin -> the plugins it registered
_PROBING = [True]  # False while load_all loads what another process has already checked
_OWN_SCENARIOS: set[str] = set()


def _probe(owner: str, runs) -> None:
    """Run each (scenario, duration, kwargs): ValueError naming ``owner`` on a fault or
    a device still moving fast at the end."""
    for scenario, duration, kw in runs:
        try:
            r = simulate(scenario, duration=duration, **kw)
        except ValueError as e:
            raise ValueError(f"{owner}: refused, its probe run {scenario!r} would not start: {e}") from None
        if r.fault:
            at = f"t = {r.t[-1]:.4f} s" if len(r.t) else "its first period"
            raise ValueError(f"{owner}: refused, its probe run {getattr(scenario, 'name', scenario)!r} "
                             f"({duration:g} s, the defaults) stopped at {at}: {r.fault}")
        p = kw.get("params") or core_params.SimParams()
        for side, x in (("master", r.x_m[-1]), ("slave", r.x_s[-1])):
            pp = getattr(p, side)
            if not pp.x_min_m < x < pp.x_max_m:
                raise ValueError(f"{owner}: refused as diverging: its probe run "
                                 f"{getattr(scenario, 'name', scenario)!r} ({duration:g} s, the defaults) "
                                 f"ends with the {side} at x = {x * 1e3:.1f} mm, pinned beyond its travel "
                                 f"[{pp.x_min_m * 1e3:g}, {pp.x_max_m * 1e3:g}] mm")
        tail = max(1, len(r.t) // 10)
        speed = float(max(np.max(np.abs(r.v_m[-tail:])), np.max(np.abs(r.v_s[-tail:]))))
        if not math.isfinite(speed) or speed > PROBE_SPEED_MPS:
            raise ValueError(f"{owner}: refused as diverging: in its probe run "
                             f"{getattr(scenario, 'name', scenario)!r} ({duration:g} s, "
                             f"the defaults) the devices still move at {speed:.3g} m/s in the last tenth "
                             f"(at most {PROBE_SPEED_MPS:g} m/s)")


def register_controller(name: str, master, slave=None, params=(), sides=("acceleration", "acceleration"),
                        n_state: int = 0, doc: str = "", check: bool = True) -> ControllerPlugin:
    """Register a bilateral law as the architecture ``name`` (see the module doc).

    master, slave: ``law(own, held, T, par, state) -> command`` each (``slave``
    defaults to ``master``); params: its :class:`Param` spec; sides: per side
    ``"acceleration"`` (the command is a desired acceleration and the DOB is added,
    eq. 8) or ``"force"`` (the command is the motor force); n_state: state variables
    each side's law keeps (0-4). check: run the probe runs (:data:`PROBES`) before
    registering. Returns the plugin; ValueError, and nothing registered, if refused."""
    pl = plugin_table.build_controller(name, master, master if slave is None else slave, params, sides,
                                       n_state, doc, _origin())
    plugin_table.add(pl)
    try:
        if check and _PROBING[-1]:
            _probe(f"controller plugin {name!r}", [(sc, dur, {"architecture": name}) for sc, dur in PROBES])
    except BaseException:
        plugin_table.remove(name)
        raise
    return pl


def register_contact(name: str, force, params=(), n_state: int = 0, doc: str = "",
                     scenario: bool = True, check: bool = True) -> ContactPlugin:
    """Register a contact model as the environment ``name`` (see the module doc).

    force: ``force(x, v, dt, par, state) -> f`` [N], + against +x; scenario: also add
    a scenario ``name`` to core.SCENARIOS, the operator robot pushing 5.8 N on the
    master as in experiment 1 (the probe runs it). Returns the plugin; ValueError, and
    nothing registered, if refused."""
    pl = plugin_table.build_contact(name, force, params, n_state, doc, _origin())
    plugin_table.add(pl)
    added = False
    try:
        sc = Scenario(name, name, "robot", description=doc.split("\n")[0] if doc else
                      f"the operator robot holds 5.8 N on the master; the slave meets the contact {name!r}")
        added = scenario and name not in SCENARIOS
        if added:
            SCENARIOS[name] = sc
            _OWN_SCENARIOS.add(name)
        if check and _PROBING[-1]:
            _probe(f"contact plugin {name!r}", [(sc, PROBES[1][1], {})])
    except BaseException:
        plugin_table.remove(name)
        if added:
            del SCENARIOS[name]
            _OWN_SCENARIOS.discard(name)
        raise
    return pl


def unregister(name: str) -> None:
    """Forget the plugin ``name`` (and the scenario register_contact added for it); a
    file whose plugins are all forgotten can be loaded again. ValueError if no plugin
    has that name."""
    if plugin_table.plugin(name) is None:
        what = "a built-in, not a plugin" if name in plugin_table.RESERVED else "not registered"
        raise ValueError(f"plugin name={name!r}: {what} (registered: "
                         f"{list(plugin_table.controllers()) + list(plugin_table.contacts())})")
    plugin_table.remove(name)
    for source, names in list(_LOADED.items()):
        if name in names:
            names.remove(name)
            if not names:
                del _LOADED[source]
    if name in _OWN_SCENARIOS:
        SCENARIOS.pop(name, None)
        _OWN_SCENARIOS.discard(name)


_CURRENT_ORIGIN: list[str] = []


def _origin() -> str:
    return _CURRENT_ORIGIN[-1] if _CURRENT_ORIGIN else ""


def load(source: str | Path) -> list[str]:
    """Import a plugin file (a path ending in .py) or module (a dotted name) that
    registers plugins when imported; returns their names. Loading the same source
    again returns the same names and runs nothing. A file that raises, or registers
    nothing, is a ValueError that names it."""
    key = str(Path(source).resolve()) if str(source).endswith(".py") else str(source)
    if key in _LOADED:
        return list(_LOADED[key])
    before = set(plugin_table.controllers()) | set(plugin_table.contacts())
    _CURRENT_ORIGIN.append(key)
    try:
        if key.endswith(".py"):
            if not Path(key).is_file():
                raise ValueError(f"plugin={str(source)!r}: no such file")
            mod_name = f"yanksim_plugin_{abs(hash(key)):x}"
            spec = importlib.util.spec_from_file_location(mod_name, key)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[mod_name] = mod
            try:
                spec.loader.exec_module(mod)
            except BaseException:
                sys.modules.pop(mod_name, None)
                raise
        else:
            importlib.import_module(key)
    except ValueError as e:  # a refusal from register_*, or ours above
        msg = str(e)
        raise ValueError(msg if msg.startswith("plugin=") else f"plugin={str(source)!r}: {msg}") from None
    except Exception as e:  # the file's own error, named with it
        raise ValueError(f"plugin={str(source)!r}: importing it raised {type(e).__name__}: {e}") from None
    finally:
        _CURRENT_ORIGIN.pop()
    new = [n for n in (*plugin_table.controllers(), *plugin_table.contacts()) if n not in before]
    if not new:
        raise ValueError(f"plugin={str(source)!r}: registers no plugin (call "
                         f"core.plugins.register_controller or register_contact in it)")
    _LOADED[key] = new
    return list(new)


def origins() -> list[str]:
    """The sources :func:`load` read in this process, in order: what another process
    (a worker) loads to have the same plugins."""
    return list(_LOADED)


def load_all(sources, probe: bool = False) -> None:
    """:func:`load` each source: a worker's start-up, of sources its caller loaded and
    checked already, so the probe runs are skipped unless ``probe``."""
    _PROBING.append(bool(probe))
    try:
        for s in sources:
            load(s)
    finally:
        _PROBING.pop()


__all__ = [
    "CONTACT_SIGNATURE", "F", "F_DIS", "LAW_SIGNATURE", "SIDES", "V", "X", "YANK", "ContactPlugin",
    "ControllerPlugin", "Param", "architectures", "contacts", "controllers", "environments", "load",
    "load_all", "origins", "register_contact", "register_controller", "unregister",
]
