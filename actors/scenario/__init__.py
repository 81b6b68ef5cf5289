"""Explanation scenarios: the format, a synthetic explainer, importers, noise and metrics."""

from __future__ import annotations

from actors.scenario.errors import MappingError, ScenarioError, ScenarioFileError
from actors.scenario.format import read_scenario, write_scenario
from actors.scenario.generator import (
    builtin_scenario,
    builtin_scenarios,
    generate,
    generate_from_seeds,
    make_scene,
)
from actors.scenario.metrics import (
    BehaviourSeries,
    Tolerances,
    behaviour_series,
    human_pose_at,
)
from actors.scenario.model import (
    MARKER_NAMES,
    OBJECT_NAMES,
    GazeTruth,
    HeadTrack,
    HeadTruth,
    Scenario,
    Scene,
    Sound,
    interval_mask,
)
from actors.scenario.noise import NOISE_LEVELS, error_level, noisy_copies, noisy_copy
from actors.scenario.params import ScenarioConfig, load_config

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
