"""Explanation scenarios: the format, a synthetic explainer, importers, noise and metrics."""

from __future__ import annotations

from actors.scenario.errors import MappingError as MappingError
from actors.scenario.errors import ScenarioError as ScenarioError
from actors.scenario.errors import ScenarioFileError as ScenarioFileError
from actors.scenario.format import read_scenario as read_scenario
from actors.scenario.format import write_scenario as write_scenario
from actors.scenario.generator import builtin_scenario as builtin_scenario
from actors.scenario.generator import builtin_scenarios as builtin_scenarios
from actors.scenario.generator import generate as generate
from actors.scenario.generator import generate_from_seeds as generate_from_seeds
from actors.scenario.generator import make_scene as make_scene
from actors.scenario.metrics import BehaviourSeries as BehaviourSeries
from actors.scenario.metrics import Tolerances as Tolerances
from actors.scenario.metrics import behaviour_series as behaviour_series
from actors.scenario.metrics import human_pose_at as human_pose_at
from actors.scenario.model import MARKER_NAMES as MARKER_NAMES
from actors.scenario.model import OBJECT_NAMES as OBJECT_NAMES
from actors.scenario.model import GazeTruth as GazeTruth
from actors.scenario.model import HeadTrack as HeadTrack
from actors.scenario.model import HeadTruth as HeadTruth
from actors.scenario.model import Scenario as Scenario
from actors.scenario.model import Scene as Scene
from actors.scenario.model import Sound as Sound
from actors.scenario.model import interval_mask as interval_mask
from actors.scenario.noise import NOISE_LEVELS as NOISE_LEVELS
from actors.scenario.noise import error_level as error_level
from actors.scenario.noise import noisy_copies as noisy_copies
from actors.scenario.noise import noisy_copy as noisy_copy
from actors.scenario.params import ScenarioConfig as ScenarioConfig
from actors.scenario.params import load_config as load_config

__all__ = [
    "MARKER_NAMES",
    "NOISE_LEVELS",
    "OBJECT_NAMES",
    "BehaviourSeries",
    "GazeTruth",
    "HeadTrack",
    "HeadTruth",
    "MappingError",
    "Scenario",
    "ScenarioConfig",
    "ScenarioError",
    "ScenarioFileError",
    "Scene",
    "Sound",
    "Tolerances",
    "behaviour_series",
    "builtin_scenario",
    "builtin_scenarios",
    "error_level",
    "generate",
    "generate_from_seeds",
    "human_pose_at",
    "interval_mask",
    "load_config",
    "make_scene",
    "noisy_copies",
    "noisy_copy",
    "read_scenario",
    "write_scenario",
]
