"""Behaviour figures of one run, from what the robot did against what the human did.

The robot's side is its head pose as the executer published it during the run (`GazeRun`);
the human's side is the scenario's truth (`truth.py`: the generator's head pose, an imported
recording's annotated gaze target, or the clean recording's own head pose; never the noisy
markers, never the controller's estimate). Nothing from the controller's internals enters.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from actors.evaluation.errors import EvaluationError
from actors.evaluation.truth import HumanTruth, human_truth_at
from actors.gaze.run import GazeRun
from actors.scenario import Scenario, Tolerances, behaviour_series


def run_metrics(run: GazeRun, scenario: Scenario, tolerances: Tolerances,
                rate_hz: float) -> dict[str, float]:
    """Percent of time in each behaviour over the run (and the human's looking at the robot)."""
    return run_figures(run, scenario, tolerances, rate_hz)[0]


def run_figures(run: GazeRun, scenario: Scenario, tolerances: Tolerances,
                rate_hz: float) -> tuple[dict[str, float], HumanTruth]:
    """The run's figures and the truth they were measured against.

    The head pose is resampled on a uniform grid (zero-order hold) from its first sample to
    the end of the run, so that the percentages are of time, whatever the executer's rate.
    """
    times = np.asarray(run.times, dtype=np.float64)
    if times.size == 0:
        raise EvaluationError(f"run of {run.scenario!r} at noise {run.noise_level} "
                              "produced no head pose")
    if np.any(np.diff(times) < 0):
        raise EvaluationError(f"run of {run.scenario!r}: head pose times go backwards")
    return head_figures(times, run.robot_pos, run.robot_dir, float(run.robot_s), scenario,
                        tolerances, rate_hz)


def head_figures(times: npt.NDArray[np.float64], position: npt.ArrayLike,
                 direction: npt.ArrayLike, end_s: float, scenario: Scenario,
                 tolerances: Tolerances, rate_hz: float) -> tuple[dict[str, float], HumanTruth]:
    """Percent of time in each behaviour of a robot head pose series (``times`` ascending,
    ``position``/``direction`` (T, 3)) from its first sample to ``end_s``, against the
    scenario's truth; the pose is held (zero-order) on a uniform grid, so the figures are
    shares of time whatever the publisher's rate. The one measurement the evaluation and
    ``eica view`` share."""
    grid = np.arange(times[0], max(end_s, float(times[-1])), 1.0 / rate_hz)
    i = np.clip(np.searchsorted(times, grid, side="right") - 1, 0, times.size - 1)
    pos, dirs = np.asarray(position)[i], np.asarray(direction)[i]
    truth = human_truth_at(scenario, grid, pos)
    _, objects = scenario.scene.objects()
    series = behaviour_series(pos, dirs, truth.position, truth.direction, objects, tolerances)
    return series.percentages(), truth
