"""Behaviour metrics computed from what the robot did, against what the human did.

Inputs are pose time series only: the robot's head (position + line of sight, e.g. from its
recorded joint states and kinematics) and the human's (the scenario's ground truth, or the
Human-Head fit), sampled at the same times. Nothing from the controller's internals.

    gaze toward instructor   the robot's line of sight is within `face` of the human's face
    mutual gaze              that, and the human's line of sight within `face` of the robot's
    mutual attention         some object is within `object` of both lines of sight

"Within" is the angle between a line of sight and the direction from the eye to the point.
A face is the other's head position (the eyes' midpoint for the human).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from actors.scenario.errors import ScenarioError
from actors.scenario.model import F64, Bools, Scenario
from actors.scenario.params import MetricTolerances

BEHAVIOURS = ("mutual_gaze", "gaze_toward_instructor", "mutual_attention")


@dataclass(frozen=True, slots=True)
class Tolerances:
    """Angular tolerances in radians (the config holds degrees)."""

    face: float
    object: float

    @staticmethod
    def from_config(t: MetricTolerances) -> Tolerances:
        return Tolerances(np.radians(t.face_deg), np.radians(t.object_deg))


@dataclass(frozen=True, slots=True, eq=False)
class BehaviourSeries:
    """Per-sample booleans (for plots) and the object both attend to (-1: none)."""

    gaze_toward_instructor: Bools
    human_looks_at_robot: Bools
    mutual_gaze: Bools
    mutual_attention: Bools
    shared_object: npt.NDArray[np.intp]
    human_looks_at_object: Bools

    def percentages(self) -> dict[str, float]:
        """Percent of samples in each behaviour (0..100).

        Mutual attention is the share of the time the human looks at one of the objects
        during which the robot looks at the same one [choice]: the paper's 77.87% toward
        the instructor and 53.12% mutual attention cannot both be shares of the whole
        time (the robot cannot look at the face and at an object at once), so its figure
        must be conditional; ``mutual_attention_of_time`` is the share of the whole time.
        """
        looking = int(self.human_looks_at_object.sum())
        shared = int((self.mutual_attention & self.human_looks_at_object).sum())
        return {
            "mutual_gaze": _percent(self.mutual_gaze),
            "gaze_toward_instructor": _percent(self.gaze_toward_instructor),
            "mutual_attention": 100.0 * shared / looking if looking else 0.0,
            "mutual_attention_of_time": _percent(self.mutual_attention),
            "human_looks_at_robot": _percent(self.human_looks_at_robot),
            "human_looks_at_objects": _percent(self.human_looks_at_object),
        }


def behaviour_series(
    robot_pos: npt.ArrayLike,
    robot_dir: npt.ArrayLike,
    human_pos: npt.ArrayLike,
    human_dir: npt.ArrayLike,
    objects: npt.ArrayLike | Mapping[str, npt.ArrayLike],
    tolerances: Tolerances,
) -> BehaviourSeries:
    """The behaviours sample by sample; positions and directions are (T, 3) (or (3,))."""
    rp, rd, hp, hd = _series(robot_pos, robot_dir, human_pos, human_dir)
    objs = _objects(objects)
    robot_at_face = _within(rp, rd, hp, tolerances.face)
    human_at_robot = _within(hp, hd, rp, tolerances.face)
    human_at = _within(hp[:, None], hd[:, None], objs[None], tolerances.object)
    both = _within(rp[:, None], rd[:, None], objs[None], tolerances.object) & human_at
    shared = np.where(both.any(axis=1), np.argmax(both, axis=1), -1) if objs.size else (
        np.full(len(rp), -1)
    )
    return BehaviourSeries(
        gaze_toward_instructor=robot_at_face,
        human_looks_at_robot=human_at_robot,
        mutual_gaze=robot_at_face & human_at_robot,
        mutual_attention=shared >= 0,
        shared_object=np.asarray(shared, dtype=np.intp),
        human_looks_at_object=np.asarray(
            human_at.any(axis=1) if objs.size else np.zeros(len(rp)), dtype=np.bool_),
    )


def human_pose_at(scenario: Scenario, times: npt.ArrayLike) -> tuple[F64, F64]:
    """The scenario's true head position and the eyes' line of sight at `times` (nearest
    frame): where the explainer looks, which is not where his head points when the eyes
    make part of the gaze shift."""
    if scenario.truth is None:
        raise ScenarioError(f"scenario {scenario.name!r} has no ground-truth head pose")
    i = np.clip(np.rint(np.asarray(times) * scenario.rate_hz).astype(np.int64), 0,
                scenario.n_frames - 1)
    pos = scenario.truth.position[i].astype(np.float64)
    return pos, scenario.truth.line_of_sight[i].astype(np.float64)


def angle_to(origin: F64, direction: F64, point: F64) -> F64:
    """Angle (rad) between `direction` and the ray from `origin` to `point` (broadcasting)."""
    to = point - origin
    cos = (direction * to).sum(axis=-1) / (
        np.linalg.norm(direction, axis=-1) * np.linalg.norm(to, axis=-1)
    )
    with np.errstate(invalid="ignore"):
        return np.asarray(np.arccos(np.clip(cos, -1.0, 1.0)), dtype=np.float64)


def _within(origin: F64, direction: F64, point: F64, tolerance: float) -> Bools:
    with np.errstate(invalid="ignore", divide="ignore"):
        a = angle_to(origin, direction, point)
    return np.asarray(np.nan_to_num(a, nan=np.inf) <= tolerance, dtype=np.bool_)


def _series(*arrays: npt.ArrayLike) -> list[F64]:
    out = [np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in arrays]
    n = max(len(a) for a in out)
    for a in out:
        if a.shape[-1] != 3 or len(a) not in (1, n):
            raise ScenarioError(f"pose series must be (T, 3) or (3,), got {a.shape} (T = {n})")
    return [np.broadcast_to(a, (n, 3)) for a in out]


def _objects(objects: npt.ArrayLike | Mapping[str, npt.ArrayLike]) -> F64:
    if isinstance(objects, Mapping):
        values = list(objects.values())
        arr = np.asarray(values, dtype=np.float64) if values else np.zeros((0, 3))
    else:
        arr = np.asarray(objects, dtype=np.float64)
    arr = arr.reshape(-1, 3) if arr.size else np.zeros((0, 3))
    return arr


def _percent(b: Bools) -> float:
    return 100.0 * float(b.mean()) if b.size else 0.0
