"""What a plugin is, and the table of those registered in this process.

A **controller plugin** is a pair of laws, one a side, each a function

    law(own, held, T, par, state) -> command

- ``own``: the side's own signals, float64[5]: position x [m] (encoder), velocity v
  [m/s], RFOB reaction force f [N] (eq. 9, + against +x), yank [N/s] (the filtered
  force derivative, eqs. 34-39) and the DOB's disturbance estimate f_dis [N] (eq. 6);
  indices :data:`X`, :data:`V`, :data:`F`, :data:`YANK`, :data:`F_DIS`.
- ``held``: what the side holds of the other side's x, v, f, yank (float64[4], same
  indices), as the channel delivered them (delayed, jittered, lost: core.physics.channel)
  and scaled into this side's frame (core.physics.architectures).
- ``T``: the control period [s]; ``par``: the plugin's parameters, float64[n] in the
  order of its :class:`Param` spec; ``state``: float64[n_state] the law keeps from one
  period to the next (zero at a reset), written in place.
- The command: a desired acceleration [m/s^2] on an ``"acceleration"`` side, to which
  the kernel adds the DOB (u = m_n a + f_dis, eq. 8), or a motor force [N] on a
  ``"force"`` side (u = command). Either is then saturated, and TDPA applies to it.

Each law sees only its own side and what the channel brought it, so a plugin is as
causal as the built-ins, and the delay analyses hold for it.

A **contact plugin** (an environment) is one function

    force(x, v, dt, par, state) -> f

of the slave's true position x [m] and velocity v [m/s] at every physics sub-step of
dt [s], returning the load force f [N] on the slave, + against +x (the eq. 9 sign of
core.physics.environments); ``state`` float64[n_state] is kept between sub-steps.

Each is compiled on its own into a C-callable function whose address the kernel calls
(core.physics.native). This module holds the specs and the compiled functions; core.plugins
registers them after checking them by simulation.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field

from numba import carray, cfunc, njit, types
from numba.core.errors import NumbaError

from .physics.architectures import ARCHITECTURES
from .physics.environments import ENVIRONMENTS
from .physics.native import CONTACT_PARAMS, CONTACT_STATE, LAW_PARAMS, LAW_STATE

SIDES = ("acceleration", "force")
X, V, F, YANK, F_DIS = range(5)  # indices of ``own``; ``held`` has the first four
_N_OWN, _N_HELD = 5, 4
_LAW_IN = _N_OWN + _N_HELD + 1 + LAW_STATE + LAW_PARAMS  # core.physics.kernel.plugin_laws' tuple
_CONTACT_IN = 3 + CONTACT_STATE + CONTACT_PARAMS  # core.physics.kernel.plugin_contact's tuple
LAW_SIGNATURE = "law(own, held, T, par, state) -> float"
CONTACT_SIGNATURE = "force(x, v, dt, par, state) -> float"
_RULES = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


@dataclass(frozen=True)
class Param:
    """One parameter of a plugin: its name, default, unit and doc, and bounds (each
    optional): gt/ge (> / >=) and lt/le (< / <=). Every value must be finite."""

    name: str
    default: float
    unit: str = ""
    doc: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name.isidentifier()):
            raise ValueError(f"Param name={self.name!r}: must be a Python identifier")
        self.check(self.default, f"{self.name} (its default)")

    def bounds(self) -> dict:
        """The rule as JSON-schema-like bounds ({"gt": 0.0}; {} if none)."""
        return {k: float(getattr(self, k)) for k in _RULES if getattr(self, k) is not None}

    def rule(self) -> str:
        """The rule in words ("finite, > 0 and <= 1")."""
        parts = [f"{_RULES[k]} {v:g}" for k, v in self.bounds().items()]
        return "finite" + (", " + " and ".join(parts) if parts else "")

    def check(self, value, name: str = "") -> float:
        """``value`` as a float, or ValueError naming the parameter (``name``, dotted, or
        its own), the value and the rule."""
        name = name or self.name
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name}={value!r}: must be a real number ({self.rule()})")
        v = float(value)
        ok = math.isfinite(v)
        for k, b in self.bounds().items():
            ok = ok and {"gt": v > b, "ge": v >= b, "lt": v < b, "le": v <= b}[k]
        if not ok:
            raise ValueError(f"{name}={value!r}: must be {self.rule()}")
        return v


def _params(owner: str, params, limit: int) -> tuple[Param, ...]:
    out = tuple(params)
    if not all(isinstance(p, Param) for p in out):
        raise ValueError(f"{owner}: params must be core.plugins.Param instances")
    if len(out) > limit:
        raise ValueError(f"{owner}: {len(out)} parameters, at most {limit}")
    names = [p.name for p in out]
    if len(set(names)) != len(names):
        raise ValueError(f"{owner}: parameter names repeat: {names}")
    return out


def _arity(owner: str, fn, signature: str) -> None:
    py = getattr(fn, "py_func", fn)
    if not callable(py):
        raise ValueError(f"{owner}: {py!r} is not a function; expected {signature}")
    try:
        n = len(inspect.signature(py).parameters)
    except (TypeError, ValueError):
        return
    if n != 5:
        raise ValueError(f"{owner}: {getattr(py, '__name__', py)} takes {n} arguments; the signature "
                         f"is {signature}")


def _jit(fn):
    # inlined into its wrapper, so the kernel pays one call a law, not two
    return fn if hasattr(fn, "py_func") else njit(cache=False, inline="always")(fn)


_ARR = types.float64[::1]


def _typed(owner: str, fn, args, signature: str):
    """``fn`` compiled for ``args``; ValueError unless it compiles and returns one number."""
    jf = _jit(fn)
    try:
        jf.compile(args)
    except NumbaError as e:
        _refuse(owner, e, signature)
    ret = jf.overloads[args].signature.return_type
    if not isinstance(ret, (types.Float, types.Integer)) or isinstance(ret, types.Boolean):
        raise ValueError(f"{owner}: returns {ret}, not one number; the signature is {signature}")
    return jf


def _refuse(owner: str, e: Exception, signature: str):
    # numba's message opens with the pipeline stage; the cause is the first line after
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    why = next((ln for ln in lines if not ln.startswith(("Failed in", "During:", "File ", "^", ">"))),
               lines[0] if lines else "")[:300]
    raise ValueError(f"{owner}: does not compile as {signature} with float64 arrays and numbers "
                     f"(numba: {why})") from None


def _compile_law(owner: str, law, n_par: int, n_state: int):
    """A cfunc ``void(double *in, double *out)`` around ``law``: in is
    core.physics.kernel.plugin_laws' tuple, out the command and the state."""
    jl = _typed(owner, law, (_ARR, _ARR, types.float64, _ARR, _ARR), LAW_SIGNATURE)
    s0, p0 = _N_OWN + _N_HELD + 1, _N_OWN + _N_HELD + 1 + LAW_STATE

    def wrapper(ins, out):
        v = carray(ins, (_LAW_IN,))
        c = jl(v[0:_N_OWN], v[_N_OWN:_N_OWN + _N_HELD], v[_N_OWN + _N_HELD], v[p0:p0 + n_par],
               v[s0:s0 + n_state])  # len(state) is n_state, len(par) the spec's
        o = carray(out, (1 + LAW_STATE,))
        o[0] = c
        for i in range(LAW_STATE):
            o[1 + i] = v[s0 + i]

    return _cfunc(owner, wrapper, LAW_SIGNATURE), jl


def _compile_contact(owner: str, force, n_par: int, n_state: int):
    """A cfunc around a contact model: in is core.physics.kernel.plugin_contact's tuple."""
    jf = _typed(owner, force, (types.float64, types.float64, types.float64, _ARR, _ARR), CONTACT_SIGNATURE)
    p0 = 3 + CONTACT_STATE

    def wrapper(ins, out):
        v = carray(ins, (_CONTACT_IN,))
        f = jf(v[0], v[1], v[2], v[p0:p0 + n_par], v[3:3 + n_state])
        o = carray(out, (1 + CONTACT_STATE,))
        o[0] = f
        for i in range(CONTACT_STATE):
            o[1 + i] = v[3 + i]

    return _cfunc(owner, wrapper, CONTACT_SIGNATURE), jf


def _cfunc(owner: str, wrapper, signature: str):
    sig = types.void(types.CPointer(types.float64), types.CPointer(types.float64))
    try:
        return cfunc(sig)(wrapper)
    except NumbaError as e:
        _refuse(owner, e, signature)


@dataclass(frozen=True)
class ControllerPlugin:
    """A registered bilateral law (see the module doc). sides: what each side's command
    is ("acceleration", DOB on, or "force"); n_state: state variables per side."""

    name: str
    master: object
    slave: object
    params: tuple[Param, ...] = ()
    sides: tuple[str, str] = ("acceleration", "acceleration")
    n_state: int = 0
    doc: str = ""
    origin: str = ""
    addresses: tuple[int, int] = (0, 0)
    compile_s: float = 0.0  # what compiling its laws took [s]
    compiled: tuple = field(default=(), repr=False, compare=False)

    def defaults(self) -> dict[str, float]:
        """{parameter: default}."""
        return {p.name: p.default for p in self.params}


@dataclass(frozen=True)
class ContactPlugin:
    """A registered contact model (an environment, see the module doc)."""

    name: str
    force: object
    params: tuple[Param, ...] = ()
    n_state: int = 0
    doc: str = ""
    origin: str = ""
    address: int = 0
    compile_s: float = 0.0
    compiled: tuple = field(default=(), repr=False, compare=False)

    def defaults(self) -> dict[str, float]:
        """{parameter: default}."""
        return {p.name: p.default for p in self.params}


_CONTROLLERS: dict[str, ControllerPlugin] = {}
_CONTACTS: dict[str, ContactPlugin] = {}
RESERVED = frozenset(ARCHITECTURES) | frozenset(ENVIRONMENTS) | {
    "same", "master", "slave", "robot", "observers", "filter", "controller", "operator", "environment",
    "channel", "T_s", "substeps", "eta", "plugin_values"}


def _check_name(name: str) -> None:
    if not (isinstance(name, str) and name.replace("-", "_").isidentifier()):
        raise ValueError(f"plugin name={name!r}: must be an identifier (letters, digits, _ or -)")
    if name in RESERVED:
        raise ValueError(f"plugin name={name!r}: taken by a built-in architecture, environment or "
                         f"parameter group")
    if name in _CONTROLLERS or name in _CONTACTS:
        raise ValueError(f"plugin name={name!r}: already registered (core.plugins.unregister it first)")


def build_controller(name, master, slave, params=(), sides=("acceleration", "acceleration"), n_state=0,
                     doc="", origin="") -> ControllerPlugin:
    """Check and compile a controller plugin (not yet registered): ValueError on a bad
    name, spec or signature."""
    _check_name(name)
    owner = f"controller plugin {name!r}"
    params = _params(owner, params, LAW_PARAMS)
    sides = tuple(sides)
    if len(sides) != 2 or any(s not in SIDES for s in sides):
        raise ValueError(f"{owner}: sides={sides!r}: must be two of {SIDES} (master, slave)")
    if isinstance(n_state, bool) or not isinstance(n_state, int) or not 0 <= n_state <= LAW_STATE:
        raise ValueError(f"{owner}: n_state={n_state!r}: must be an integer in [0, {LAW_STATE}]")
    for side, fn in (("master", master), ("slave", slave)):
        _arity(f"{owner}, {side} law", fn, LAW_SIGNATURE)
    t0 = time.perf_counter()
    cm, jm = _compile_law(f"{owner}, master law", master, len(params), n_state)
    cs, js = (cm, jm) if slave is master else _compile_law(f"{owner}, slave law", slave, len(params), n_state)
    return ControllerPlugin(name, jm, js, params, sides, n_state, doc, origin, (cm.address, cs.address),
                            time.perf_counter() - t0, (cm, cs))


def build_contact(name, force, params=(), n_state=0, doc="", origin="") -> ContactPlugin:
    """Check and compile a contact plugin (not yet registered)."""
    _check_name(name)
    owner = f"contact plugin {name!r}"
    params = _params(owner, params, CONTACT_PARAMS)
    if isinstance(n_state, bool) or not isinstance(n_state, int) or not 0 <= n_state <= CONTACT_STATE:
        raise ValueError(f"{owner}: n_state={n_state!r}: must be an integer in [0, {CONTACT_STATE}]")
    _arity(owner, force, CONTACT_SIGNATURE)
    t0 = time.perf_counter()
    c, jf = _compile_contact(owner, force, len(params), n_state)
    return ContactPlugin(name, jf, params, n_state, doc, origin, c.address, time.perf_counter() - t0, (c,))


def add(plugin) -> None:
    """Enter a built plugin in the table (core.plugins does, after its checks)."""
    table = _CONTROLLERS if isinstance(plugin, ControllerPlugin) else _CONTACTS
    table[plugin.name] = plugin


def remove(name: str) -> None:
    """Take a plugin out of the table (KeyError if it is not there)."""
    if name in _CONTROLLERS:
        del _CONTROLLERS[name]
    elif name in _CONTACTS:
        del _CONTACTS[name]
    else:
        raise KeyError(name)


def controllers() -> dict[str, ControllerPlugin]:
    """The registered controller plugins by name (a copy)."""
    return dict(_CONTROLLERS)


def contacts() -> dict[str, ContactPlugin]:
    """The registered contact plugins by name (a copy)."""
    return dict(_CONTACTS)


def controller(name: str) -> ControllerPlugin:
    """The registered controller plugin ``name``; ValueError if there is none."""
    got = _CONTROLLERS.get(name)
    if got is None:
        raise ValueError(f"architecture={name!r}: must be one of {list(architectures())} (a controller "
                         f"plugin must be registered in this process first: core.plugins)")
    return got


def contact(name: str) -> ContactPlugin:
    """The registered contact plugin ``name``; ValueError if there is none."""
    got = _CONTACTS.get(name)
    if got is None:
        raise ValueError(f"environment={name!r}: must be one of {list(environments())} (a contact "
                         f"plugin must be registered in this process first: core.plugins)")
    return got


def plugin(name: str):
    """The controller or contact plugin ``name``, or None."""
    return _CONTROLLERS.get(name) or _CONTACTS.get(name)


def architectures() -> tuple[str, ...]:
    """The built-in architectures, then the registered controller plugins."""
    return ARCHITECTURES + tuple(_CONTROLLERS)


def environments() -> tuple[str, ...]:
    """The built-in environments, then the registered contact plugins."""
    return ENVIRONMENTS + tuple(_CONTACTS)


def param(path: str) -> Param | None:
    """The Param of a dotted plugin parameter ("my_law.kp"), or None if it names none."""
    if path.count(".") != 1:
        return None
    name, p = path.split(".")
    pl = plugin(name)
    if pl is None:
        return None
    return next((q for q in pl.params if q.name == p), None)


def values(plugin_obj, given: dict[str, float]) -> list[float]:
    """The plugin's parameter vector in spec order: ``given`` (by dotted name) or the defaults."""
    return [given.get(f"{plugin_obj.name}.{q.name}", q.default) for q in plugin_obj.params]
