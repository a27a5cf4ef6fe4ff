"""The API's data: the pydantic models of what comes in and goes out, and how a refused
request is answered (a 422 whose detail names the field, the value and the rule).

Numbers must be JSON numbers (not strings, booleans or null), finite, each field named
once; the parameter model is built from core.params, the one rule book. The models
whose fields or choices depend on the plugins registered (core.plugins: the parameter
patch, the scenario, the architectures) are built again for the plugins in the table
when an app is made (:func:`params_patch`, :func:`scenario_in`): ``yanksim serve
--plugin`` loads them before that. The API only chooses and sets registered plugins; no
route takes code.
"""

from __future__ import annotations

import difflib
import math
import re
from typing import Literal

from fastapi import HTTPException
from pydantic import BaseModel, ConfigDict, Field, create_model

import core
from core import plugin_table
from core.params import FORCE_CONTROL_MODES, parameter_names

from ..live.pair import OPERATOR_KINDS
from ..live.runner import SPEED_RANGE

_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Health(BaseModel):
    """Is the server up, and is the runner thread alive?"""

    ok: bool = Field(description="always true when the server answers")
    runner_alive: bool = Field(description="the real-time runner thread is running")
    viser_port: int | None = Field(description="port of the 3D viewer (viser)")
    version: str = Field(description="yanksim's version")


_STATUS_FIELDS = {
    "force_control": (Literal[FORCE_CONTROL_MODES], Field(description="the main run's force control mode")),
    "scenario": (str, Field(description="scenario name (see core.SCENARIOS)")),
    "architecture": (str, Field(description="the main run's bilateral architecture: a built-in "
                                            "(core.ARCHITECTURES) or a controller plugin's name")),
    "operator": (str, Field(description=f"who acts on the master: one of {list(OPERATOR_KINDS)}")),
    "paused": (bool, Field(description="the run is paused")),
    "speed": (float, Field(description="simulated seconds per wall second")),
    "rt_factor": (float | None, Field(description="simulated seconds run per wall second, last 2 s")),
    "drift_s": (float | None, Field(description="simulated minus owed time [s]")),
    "dropped_s": (float | None, Field(description="wall time given up after stalls too long to "
                                                  "catch up [s]")),
    "late_chunks": (int, Field(description="runner wake-ups more than 50 ms after the previous")),
    "max_gap_s": (float | None, Field(description="longest gap between runner wake-ups [s]")),
    "max_gap_60s_s": (float | None, Field(description="longest gap between wake-ups, last 60 s [s]")),
    "errors": (int, Field(description="exceptions caught (runner, GUI, API); each is logged and the "
                                      "state restored")),
    "faults": (int, Field(description="times the divergence guard fired since start")),
    "compare": (bool, Field(description="a twin runs on the same hand input (see twin)")),
    "twin": (str, Field(description="what the twin runs, e.g. 'P, acceleration'; '' without one")),
    "fault": (str, Field(description="the divergence guard's last report; cleared by a reset or after "
                                     "5 s of running without a fault")),
}

# The channels are core's (core.CHANNEL_DOC), one list; a number is null only if it was
# not finite (the divergence guard makes that a bug, never a state served).
State = create_model(
    "State", __doc__="The latest sample (every channel of core.CHANNELS) and the run status.",
    **{c: (float | None, Field(description=doc)) for c, doc in core.CHANNEL_DOC.items()},
    **_STATUS_FIELDS)


class ParamsOut(BaseModel):
    """Every parameter by dotted name, and the derived controller constants."""

    params: dict[str, float | int | str] = Field(description="SimParams().flat(): dotted name -> value")
    derived: dict[str, float] = Field(description="eta = k_es/k_em and sigma1..3 of eqs. (32)-(33)")


_JSON_BOUND = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}
ETA_SPLITS = ("controller.k_es_n_Npm", "controller.k_em_n_Npm")


def _param_model() -> type[BaseModel]:
    """A PATCH body with every parameter name optional (dotted or short), extra forbidden,
    each typed strictly with the single-field rule core.params declares (cross-field
    rules, such as eqs. 41-42 or the sub-step resolution, are checked by SimParams and
    answered with a 422). A field given as null is refused, not ignored."""
    flat = core.SimParams().flat()
    fields = {}
    for name in parameter_names():
        path = "controller.eta" if name == "eta" else core.params.resolve_name(name)
        default = 0.5 if name == "eta" else flat[path]
        rule = {"gt": 0.0} if name == "eta" else core.params.constraints(path)
        if "choices" in rule:
            typ, rule = Literal[rule["choices"]], {}  # type: ignore[valid-type]
        elif isinstance(default, int) and not isinstance(default, bool):
            typ = int
        elif isinstance(default, str):
            typ = str
        else:
            typ = float
        # published, not enforced here: SimParams answers with the rule and its equation
        schema = {_JSON_BOUND[k]: v for k, v in rule.items()}
        desc = f"{path} (Table I / default: {default!r})" if name != path else f"default {default!r}"
        plug = plugin_table.param(path)
        if plug is not None:  # a plugin's parameter: its doc, unit and rule
            unit = f" [{plug.unit}]" if plug.unit else ""
            desc = (f"plugin {path.split('.')[0]!r}: {plug.doc or plug.name}{unit}; {plug.rule()}; "
                    f"default {default!r}")
        # no None in the type: an explicit null is a 422; absent stays None (not validated)
        fields[name.replace(".", "__")] = (typ, Field(default=None, alias=name, description=desc,
                                                     json_schema_extra=schema or None))
    return create_model("ParamsPatch", __config__=ConfigDict(**_STRICT, populate_by_name=False),
                        __doc__="Parameters to change, by dotted or unique short name; absent ones "
                                "keep their value.", **fields)


_BUILT: dict[tuple, type[BaseModel]] = {}


def _plugins_key() -> tuple:
    return tuple(parameter_names()), tuple(core.SCENARIOS), plugin_table.architectures()


def params_patch() -> type[BaseModel]:
    """The PATCH /api/params body for the parameters known now (the built-ins and every
    registered plugin's, by dotted name); one model per set of names."""
    key = ("patch", *_plugins_key())
    if key not in _BUILT:
        _BUILT[key] = _param_model()
    return _BUILT[key]


ParamsPatch = params_patch()  # the built-ins' (what a process without plugins serves)


class ForceControl(BaseModel):
    """The force control mode: P (w2 = 0, the usual scheme) or PD (with yank, the paper's)."""

    model_config = _STRICT
    mode: Literal[FORCE_CONTROL_MODES] = Field(description="P or PD")  # type: ignore[valid-type]


def scenario_in() -> type[BaseModel]:
    """The PUT /api/scenario body: one of core.SCENARIOS now (a contact plugin adds its own)."""
    key = ("scenario", *_plugins_key())
    if key not in _BUILT:
        _BUILT[key] = create_model(
            "ScenarioIn", __config__=_STRICT,
            __doc__="A scenario to switch to (the run restarts from its start).",
            name=(Literal[tuple(core.SCENARIOS)], Field(  # type: ignore[valid-type]
                description="; ".join(f"{k}: {s.description}" for k, s in core.SCENARIOS.items()))))
    return _BUILT[key]


ScenarioIn = scenario_in()


class RunIn(BaseModel):
    """Pause/resume and the speed factor; absent fields keep their value."""

    model_config = _STRICT
    paused: bool = Field(default=None, description="true pauses, false resumes (no catch-up)")
    speed: float = Field(default=None, ge=SPEED_RANGE[0], le=SPEED_RANGE[1],
                         description="simulated seconds per wall second")


class OperatorIn(BaseModel):
    """Drive the master: a hand target (what the mouse drives), or who acts on it."""

    model_config = _STRICT
    target_m: float = Field(default=None, description="hand target [m], within the master's travel")
    kind: Literal[OPERATOR_KINDS] = Field(  # type: ignore[valid-type]
        default=None, description="who drives the master: the hand, the 5.8 N operator robot "
                                  "(constant), the scripted hammering hand (hammer), or none")


class CompareIn(BaseModel):
    """Start or stop the twin that runs on the same hand input (by default in the other
    force-control mode); optionally say how it differs (app.live.pair.TwinSpec)."""

    model_config = _STRICT
    on: bool = Field(description="true starts the twin from the current state")
    force_control: str | None = Field(None, description="'other' (default), 'same', 'P' or 'PD'")
    architecture: str | None = Field(None, description="'same' or one of core.ARCHITECTURES or a "
                                                       "registered controller plugin's name")
    passivity: str | None = Field(None, description="'same' or one of core.PASSIVITY_MODES")


class Ok(BaseModel):
    """The command was applied."""

    ok: bool = Field(default=True, description="always true: a refused command is a 4xx instead")


# -- errors -------------------------------------------------------------------------------
def _name_of(message: str) -> str:
    m = re.match(r"'?([A-Za-z_][\w.]*)'?[=:]", message)
    return m.group(1) if m else "body"


def unprocessable(e: ValueError, default_loc: str = "body") -> HTTPException:
    """A core refusal (``e``, whose message starts with the name it refuses) as a 422 whose
    detail's loc names that field (``default_loc`` if the message names none)."""
    msg = str(e)
    name = _name_of(msg)
    return HTTPException(status_code=422, detail=[{"loc": ["body", name if name != "body" else default_loc],
                                                   "msg": msg, "type": "value_error"}])


def _json_safe(v):
    """Echoed input made JSON-serialisable: a non-finite number becomes its name."""
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return repr(v)


def _show(v) -> str:
    """A value as the user typed it: NaN, Infinity, 1.5, 'text', true."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    if isinstance(v, float) and not math.isfinite(v):
        return _json_safe(v)
    return repr(v)


def validation_detail(errors) -> list[dict]:
    """pydantic's errors, each message naming the field and the value it refused."""
    out = []
    for e in errors:
        d = {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
        if d["type"] == "extra_forbidden" and d["loc"]:
            # a name this request does not take; a near parameter name is suggested
            close = difflib.get_close_matches(str(d["loc"][-1]), parameter_names(), n=1)
            d["msg"] = "unknown name, not accepted here" + (f" (did you mean {close[0]!r}?)" if close else "")
        if "input" in e:
            d["input"] = _json_safe(e["input"])
            if d["type"] != "missing" and len(d["loc"]) > 1:
                d["msg"] = f"{d['loc'][-1]}={_show(e['input'])}: {d['msg']}"
        if e.get("ctx"):
            d["ctx"] = _json_safe(e["ctx"])
        out.append(d)
    return out


def finite(d: dict) -> dict:
    """Nothing non-finite ever leaves the API."""
    return {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in d.items()}
