from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from actors.scenario import (
    Scenario,
    ScenarioConfig,
    ScenarioError,
    Tolerances,
    behaviour_series,
    human_pose_at,
)

ROBOT = np.array([0.0, 0.0, 1.1])
HUMAN = np.array([1.0, 0.0, 1.6])
KNOB = np.array([0.45, 0.40, 0.85])
LCD = np.array([0.38, 0.58, 1.00])
OBJECTS = {"knob": KNOB, "lcd": LCD}
TOL = Tolerances(face=np.radians(12.0), object=np.radians(10.0))


def _metrics(*args: Any) -> dict[str, float]:
    return behaviour_series(*args).percentages()


def _toward(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    d = dst - src
    return np.asarray(d / np.linalg.norm(d))


def _rotated(d: np.ndarray, deg: float) -> np.ndarray:
    """d turned by deg about the vertical... or a horizontal axis if d is vertical-ish."""
    axis = np.cross(d, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    a = np.radians(deg)
    return np.asarray(d * np.cos(a) + np.cross(axis, d) * np.sin(a))


def test_both_looking_at_each_other_is_mutual_gaze() -> None:
    m = _metrics(ROBOT, _toward(ROBOT, HUMAN), HUMAN, _toward(HUMAN, ROBOT), OBJECTS, TOL)
    assert m["gaze_toward_instructor"] == 100.0
    assert m["mutual_gaze"] == 100.0
    assert m["mutual_attention"] == 0.0


def test_robot_at_face_while_human_looks_at_the_machine() -> None:
    m = _metrics(ROBOT, _toward(ROBOT, HUMAN), HUMAN, _toward(HUMAN, KNOB), OBJECTS, TOL)
    assert m["gaze_toward_instructor"] == 100.0
    assert m["mutual_gaze"] == 0.0


def test_both_at_the_same_object_is_mutual_attention() -> None:
    same = _metrics(ROBOT, _toward(ROBOT, KNOB), HUMAN, _toward(HUMAN, KNOB), OBJECTS,
                             TOL)
    assert same["mutual_attention"] == 100.0 and same["gaze_toward_instructor"] == 0.0
    other = _metrics(ROBOT, _toward(ROBOT, KNOB), HUMAN, _toward(HUMAN, LCD), OBJECTS,
                              TOL)
    assert other["mutual_attention"] == 0.0


def test_tolerance_boundary() -> None:
    d = _toward(ROBOT, HUMAN)
    human = _toward(HUMAN, ROBOT)
    inside = _metrics(ROBOT, _rotated(d, 11.5), HUMAN, human, OBJECTS, TOL)
    outside = _metrics(ROBOT, _rotated(d, 12.5), HUMAN, human, OBJECTS, TOL)
    assert inside["gaze_toward_instructor"] == 100.0
    assert outside["gaze_toward_instructor"] == 0.0


def test_series_over_time_and_percentages() -> None:
    t = 200
    robot_dir = np.tile(_toward(ROBOT, HUMAN), (t, 1))
    robot_dir[:50] = _toward(ROBOT, KNOB)  # first quarter at the knob
    human_dir = np.tile(_toward(HUMAN, ROBOT), (t, 1))
    human_dir[:100] = _toward(HUMAN, KNOB)  # first half at the knob
    s = behaviour_series(ROBOT, robot_dir, HUMAN, human_dir, OBJECTS, TOL)
    assert s.gaze_toward_instructor.shape == (t,)
    assert s.percentages() == {
        "mutual_gaze": 50.0,
        "gaze_toward_instructor": 75.0,
        "mutual_attention": 50.0,  # of the human's 100 samples at the knob, the robot shares 50
        "mutual_attention_of_time": 25.0,
        "human_looks_at_robot": 50.0,
        "human_looks_at_objects": 50.0,
    }
    assert set(s.shared_object[:50]) == {0} and set(s.shared_object[50:]) == {-1}


def test_zero_direction_is_not_looking_and_bad_shapes_are_rejected() -> None:
    m = _metrics(ROBOT, np.zeros(3), HUMAN, _toward(HUMAN, ROBOT), OBJECTS, TOL)
    assert m["gaze_toward_instructor"] == 0.0
    with pytest.raises(ScenarioError):
        _metrics(np.zeros((5, 3)), np.ones((4, 3)), HUMAN, HUMAN, OBJECTS, TOL)


def test_metrics_from_the_scenario_truth(short: Scenario, config: ScenarioConfig) -> None:
    """A robot staring at the face all the time: gaze toward instructor 100%, mutual gaze
    equal to the time the explainer looks at the robot."""
    times = np.arange(0, short.duration_s, 0.02)
    hp, hd = human_pose_at(short, times)
    tol = Tolerances.from_config(config.metrics)
    robot_dir = hp - ROBOT
    names, objects = short.scene.objects()
    m = _metrics(short.scene.robot_face, robot_dir, hp, hd, objects, tol)
    assert m["gaze_toward_instructor"] == 100.0
    assert m["mutual_gaze"] == pytest.approx(m["human_looks_at_robot"])
    assert 20.0 < m["mutual_gaze"] < 70.0
    assert len(names) == 5
