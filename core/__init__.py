"""yanksim core: a 10 kHz bilateral (master-slave) teleoperation simulator.

Pure numerics (numpy, numba), no threads, no web, no UI. Three lines to an experiment:

>>> import core
>>> r = core.simulate("wall", force_control="P", duration=2.0)
>>> core.metrics.settling_time(r.t, r.f_s, band=0.05)
"""

from . import (
    architectures,
    channel,
    controller,
    environments,
    filters,
    guard,
    metrics,
    observers,
    operators,
    passivity,
    plant,
    records,
)
from .architectures import ARCHITECTURES
from .controller import FORCE_CONTROL_MODES
from .environments import ENVIRONMENTS
from .operators import OPERATORS
from .params import (
    ChannelParams,
    ControllerParams,
    EnvironmentParams,
    FilterParams,
    ObserverParams,
    OperatorParams,
    PlantParams,
    SimParams,
)
from .passivity import PASSIVITY_MODES
from .records import CHANNEL_DOC, CHANNELS
from .replay import InputLog, InputRecorder, replay
from .scenarios import SCENARIOS, Scenario, get_scenario
from .simulation import Result, Simulation, simulate
from .sweep import StudyInterrupted, study, sweep  # (imports core.designs and core.batch too)
from .transparency import Transparency, transparency  # core.transparency is the function, as core.sweep

__all__ = [
    "ARCHITECTURES", "CHANNELS", "CHANNEL_DOC", "ENVIRONMENTS", "FORCE_CONTROL_MODES", "OPERATORS",
    "PASSIVITY_MODES", "ChannelParams", "ControllerParams", "EnvironmentParams", "FilterParams",
    "ObserverParams", "OperatorParams", "PlantParams", "SimParams", "SCENARIOS", "Scenario", "get_scenario",
    "InputLog", "InputRecorder", "replay", "Result", "Simulation", "simulate",
    "StudyInterrupted", "study", "sweep", "Transparency", "transparency",
    "architectures", "batch", "channel", "controller", "designs", "environments", "filters", "guard",
    "metrics", "observers", "operators", "passivity", "plant", "records",
]
