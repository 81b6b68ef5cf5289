"""Behaviour figures of a recorded or replayed run: what the robot did against the human.

The robot's side is its head pose as Robot-Head published it
(``percept/robot_head``); the human's side is the scenario's truth, named by the
config's scenario player, as the evaluation takes it (``actors.evaluation.truth``:
the generator's head pose, an annotated gaze target, or the clean recording's own
head pose; never the noisy markers, never the controller's estimate).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from actors.evaluation.measure import head_figures
from actors.gaze.player import PlayerParams, load_source
from actors.scenario import Scenario, Tolerances
from actors.scenario import load_config as load_scenario_config
from eica_async import SwarmConfig, build

from .errors import ViewerError
from .outputs import HeadSeries

PLAYER_KIND = "gaze.scenario_player"
SCENARIO_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "scenario.toml"


def scenario_of(config: SwarmConfig) -> Scenario:
    """The scenario the config's player plays (its ``scenario`` object or ``source``)."""
    for i, spec in enumerate(config.actors):
        if spec.kind == PLAYER_KIND:
            # built as the node builds it, so a relative source is the config's
            params = build(PlayerParams, spec.params, config.file, f"actors[{i}].params")
            return params.scenario if params.scenario is not None else load_source(params.source)
    raise ViewerError(f"{config.file}: no {PLAYER_KIND} actor, so no scenario to compare with")


def default_tolerances(path: str | Path = SCENARIO_CONFIG) -> Tolerances:
    """The metric tolerances of ``configs/scenario.toml`` (the evaluation's)."""
    return Tolerances.from_config(load_scenario_config(path).metrics)


def behaviour_figures(head: HeadSeries, scenario: Scenario, tolerances: Tolerances,
                      end_s: float, rate_hz: float = 50.0) -> dict[str, float]:
    """Percent of time in each behaviour from the first head pose to ``end_s``.

    The pose is resampled on a uniform grid (zero-order hold), so the figures are
    shares of time whatever the executer's rate (as ``actors.evaluation`` does).
    """
    if len(head) == 0:
        raise ViewerError("the run has no valid robot head pose")
    return head_figures(np.asarray(head.t, dtype=np.float64), head.position, head.direction,
                        end_s, scenario, tolerances, rate_hz)[0]
