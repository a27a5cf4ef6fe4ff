"""The API's reads and commands of the live run: health, state, parameters, mode,
scenario, reset, run, operator and compare.

Every write goes through the runner's one command path, the same the GUI uses, so a
change made here shows in the GUI at once and vice versa; a refused one is a 422 and
changes nothing.
"""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

import core

from .. import __version__
from ..live.runner import Runner
from .schemas import (
    ETA_SPLITS,
    CompareIn,
    ForceControl,
    Health,
    Ok,
    OperatorIn,
    ParamsOut,
    RunIn,
    State,
    finite,
    params_patch,
    scenario_in,
    unprocessable,
)


def router(runner: Runner, viser_port: int | None = None) -> APIRouter:
    """The /api routes of ``runner`` but its downloads (:mod:`app.web.recordings`). The
    parameter and scenario bodies are those of the plugins registered now (core.plugins)."""
    router = APIRouter()
    ParamsPatch, ScenarioIn = params_patch(), scenario_in()  # noqa: N806 (models)

    @router.get("/api/health", response_model=Health)
    def health():
        """Liveness: the server answers, and whether the runner thread is alive."""
        return Health(ok=True, runner_alive=runner.running, viser_port=viser_port, version=__version__)

    @router.get("/api/state", response_model=State)
    def state():
        """The latest sample of every channel (SI units, see core.CHANNEL_DOC) and the run status."""
        v = runner.view
        st = v.stats
        s = dict(v.state, force_control=v.force_control, scenario=v.scenario.name,
                 architecture=v.params.channel.architecture, operator=v.operator,
                 paused=v.paused, speed=v.speed, rt_factor=st.rt_factor, drift_s=st.drift_s,
                 dropped_s=st.dropped_s, late_chunks=st.late_chunks, max_gap_s=st.max_gap_s,
                 max_gap_60s_s=st.max_gap_60s_s, errors=runner.errors.value, faults=v.faults,
                 compare=v.compare, twin=v.twin.describe(v.params) if v.compare else "", fault=v.fault)
        return State(**finite(s))

    def params_out() -> ParamsOut:
        p = runner.view.params
        s1, s2, s3 = p.controller.sigmas
        return ParamsOut(params=p.flat(), derived={"eta": p.controller.eta, "sigma1": s1, "sigma2": s2,
                                                   "sigma3": s3})

    @router.get("/api/params", response_model=ParamsOut)
    def get_params():
        """Every parameter by dotted name (SimParams().flat()) and the derived sigmas."""
        return params_out()

    def patch_params(body):
        """Change parameters by dotted or unique short name (``y1``, ``slave.mass_kg``, ``eta``).
        All or nothing: a value outside its rule (single-field, eqs. 40-42, the sub-step
        resolution, what the live runner keeps in real time) or a set that makes the
        simulation diverge at once is a 422 naming the field and the rule. A new ``T_s``
        restarts the run (simulated time is steps x T_s). Returns the new parameters."""
        changes = {f.alias: getattr(body, n) for n, f in type(body).model_fields.items()
                   if n in body.model_fields_set}
        seen: dict[str, str] = {}
        for name in changes:
            paths = ETA_SPLITS if name == "eta" else (core.params.resolve_name(name),)
            for path in paths:
                if path in seen:
                    raise HTTPException(422, detail=[{
                        "loc": ["body", name], "type": "value_error",
                        "msg": f"{name}: sets {path}, as {seen[path]} does; name each parameter once"}])
                seen[path] = name
        try:
            runner.set_params(**changes)
        except ValueError as e:
            raise unprocessable(e) from None
        return params_out()

    # the body's model is this app's (its plugins'), given as a class: a string annotation
    # would be looked up in the module, where only the built-ins' model is
    patch_params.__annotations__["body"] = ParamsPatch
    router.patch("/api/params", response_model=ParamsOut)(patch_params)

    @router.put("/api/force-control", response_model=Ok)
    def force_control(body: ForceControl):
        """Switch P / PD live; the state does not jump (the switch is marked on the charts)."""
        runner.set_force_control(body.mode)
        return Ok()

    def scenario(body):
        """Switch scenario; the run restarts from its start and a fault report clears."""
        runner.set_scenario(body.name)
        return Ok()

    scenario.__annotations__["body"] = ScenarioIn
    router.put("/api/scenario", response_model=Ok)(scenario)

    @router.post("/api/reset", response_model=Ok)
    def reset():
        """Back to the scenario start with the hand on the master; a fault report clears."""
        runner.reset()
        return Ok()

    @router.put("/api/run", response_model=Ok)
    def run(body: RunIn):
        """Pause or resume (resuming does not catch up) and set the speed factor."""
        try:
            runner.set_run(paused=body.paused, speed=body.speed)
        except ValueError as e:
            raise unprocessable(e, "speed") from None
        return Ok()

    @router.put("/api/operator", response_model=Ok)
    def operator(body: OperatorIn):
        """Set who acts on the master (``kind``) and/or the hand's target (``target_m``,
        which takes over from the operator robot or the auto-hammer)."""
        if not body.model_fields_set:
            raise HTTPException(422, detail=[{"loc": ["body"], "msg": "give target_m or kind",
                                              "type": "value_error"}])
        try:
            if body.kind is not None:
                runner.set_operator(body.kind)
            if body.target_m is not None:
                runner.set_operator_target(body.target_m)
        except ValueError as e:
            raise unprocessable(e, "target_m") from None
        return Ok()

    @router.put("/api/compare", response_model=Ok)
    def compare(body: CompareIn):
        """Start or stop the twin that runs the other mode on the same hand input."""
        try:
            runner.set_compare(body.on, force_control=body.force_control,
                               architecture=body.architecture, passivity=body.passivity)
        except ValueError as e:
            raise unprocessable(e, "on") from None
        return Ok()

    return router
