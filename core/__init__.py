"""yanksim core: a 10 kHz bilateral (master-slave) teleoperation simulator.

Pure numerics (numpy, numba), no threads, no web, no UI. Three lines to an experiment:

>>> import core
>>> r = core.simulate("wall", force_control="P", duration=2.0)
>>> core.metrics.settling_time(r.t, r.f_s, band=0.05)

The floor plan (each arrow an import; none goes back):

- :mod:`core.physics`: the 10 kHz loop, the fused kernel and every block it inlines.
- :mod:`core.params` (the one rule book of every parameter), :mod:`core.records` (the
  kernel's data by name), :mod:`core.scenarios`, :mod:`core.simulation` (the Python face
  of the kernel), :mod:`core.input_log` (record and replay), :mod:`core.metrics`.
- :mod:`core.analysis`: linearisation, delay, transparency, Z-width, contact.
- :mod:`core.paper`: the paper's experiments.
- :mod:`core.studies`: parameter studies, here or on a Dask cluster.
- :mod:`core.plugins`: your own controller or contact model, registered by name and
  compiled into the kernel's call (:mod:`core.plugin_table` holds what is registered).

physics <- params, records <- simulation <- analysis, paper, studies.
"""

from . import analysis, metrics, paper, physics, plugins, records, studies
from .analysis.transparency import Transparency, transparency  # noqa: I001 (after simulation)
from .input_log import InputLog, InputRecorder, replay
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
from .physics.architectures import ARCHITECTURES
from .physics.controller import FORCE_CONTROL_MODES
from .physics.environments import ENVIRONMENTS
from .physics.operators import OPERATORS
from .physics.passivity import PASSIVITY_MODES
from .records import CHANNEL_DOC, CHANNELS
from .scenarios import SCENARIOS, Scenario, get_scenario
from .simulation import Result, Simulation, simulate
from .studies.sweep import StudyInterrupted, study, sweep

__all__ = [
    "ARCHITECTURES", "CHANNELS", "CHANNEL_DOC", "ENVIRONMENTS", "FORCE_CONTROL_MODES", "OPERATORS",
    "PASSIVITY_MODES", "ChannelParams", "ControllerParams", "EnvironmentParams", "FilterParams",
    "ObserverParams", "OperatorParams", "PlantParams", "SimParams", "SCENARIOS", "Scenario", "get_scenario",
    "InputLog", "InputRecorder", "replay", "Result", "Simulation", "simulate",
    "StudyInterrupted", "study", "sweep", "Transparency", "transparency",
    "analysis", "metrics", "paper", "physics", "plugins", "records", "studies",
]
