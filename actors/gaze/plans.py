"""The four motor plans as actors: each state machine's gaze target becomes a head action.

An action on the ``head`` channel is a 3-D gaze target point ``{x, y, z}`` in the
world frame, weighted by the plan's intentionality; the executer turns the
integrated target into neck angles.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from actors.robovie.topics import HEAD
from eica_async import InputPort, MotorPlan, Topic

from .motorplans import (
    FollowFace,
    FollowFaceParams,
    FollowGaze,
    FollowGazeParams,
    FollowObject,
    FollowObjectParams,
    LookAround,
    LookAroundParams,
    PlanInputs,
)
from .topics import GAZE_MAP, HUMAN_HEAD

Machine = LookAround | FollowFace | FollowObject | FollowGaze


#: 1/s: a plan's intentionality fades at this rate unless a process keeps it up [choice: like
#: the gaze map's weights (the paper's self-decay beta), an intention nothing sustains fades;
#: without it the control processes' one-sided pushes saturate every plan at 1, and selection
#: degenerates into a tie]
DECAY_PER_S = 0.2


@dataclasses.dataclass(frozen=True, slots=True)
class LookAroundPlanParams:
    decay_per_s: float = DECAY_PER_S
    plan: LookAroundParams = dataclasses.field(default_factory=LookAroundParams)


@dataclasses.dataclass(frozen=True, slots=True)
class FollowFacePlanParams:
    decay_per_s: float = DECAY_PER_S
    plan: FollowFaceParams = dataclasses.field(default_factory=FollowFaceParams)


@dataclasses.dataclass(frozen=True, slots=True)
class FollowObjectPlanParams:
    decay_per_s: float = DECAY_PER_S
    plan: FollowObjectParams = dataclasses.field(default_factory=FollowObjectParams)


@dataclasses.dataclass(frozen=True, slots=True)
class FollowGazePlanParams:
    decay_per_s: float = DECAY_PER_S
    plan: FollowGazeParams = dataclasses.field(default_factory=FollowGazeParams)


class _GazePlan(MotorPlan):
    base_rate_hz: ClassVar[float] = 25.0
    machine_cls: ClassVar[type[Any]]
    #: the ``PlanInputs`` its machine reads; the others are left at their defaults (each plan
    #: steps 25 times a second, and the map's sort and search cost more than the machines)
    needs: ClassVar[frozenset[str]] = frozenset(
        {"human_face", "gaze_focus", "strongest", "places"})
    input_ports: ClassVar[tuple[InputPort, ...]] = (HUMAN_HEAD, GAZE_MAP)
    #: the channel it acts on: gaze targets for the head
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def on_start(self) -> None:
        self.machine: Machine = self.machine_cls(self.params.plan)
        self._human = self.slot(HUMAN_HEAD)
        self._map = self.slot(GAZE_MAP)
        self._last: float | None = None

    async def step(self) -> None:
        now = self.now
        if self._last is not None and self.params.decay_per_s:
            fade = max(0.0, 1.0 - self.params.decay_per_s * (now - self._last))
            self.set_own_intentionality(self.intentionality * fade)
        self._last = now
        target = self.machine.step(now, self._inputs())
        if target is not None:
            x, y, z = target.tolist()
            self.act(HEAD, {"x": float(x), "y": float(y), "z": float(z)})

    def _inputs(self) -> PlanInputs:
        human, gmap = self._human.value, self._map.value
        needs = self.needs
        face = None if human is None or not human.valid or "human_face" not in needs else (
            np.asarray(human.position))  # a stale pose (valid False) is no face
        if gmap is None:
            return PlanInputs(human_face=face)
        focus = None
        if "gaze_focus" in needs and gmap.focus is not None and gmap.focus_target != "robot":
            focus = np.asarray(gmap.focus)
        strongest_id, strongest_mu = None, None
        if "strongest" in needs and gmap.strongest >= 0:
            strongest_id = gmap.strongest
            strongest_mu = gmap.means[_first_index(gmap.ids, gmap.strongest)]
        if "places" not in needs:
            return PlanInputs(human_face=face, gaze_focus=focus, strongest_id=strongest_id,
                              strongest_mu=strongest_mu)
        order = (-gmap.weights).argsort(kind="stable")  # the method: np.argsort's wrapper costs
        return PlanInputs(human_face=face, gaze_focus=focus, strongest_id=strongest_id,
                          strongest_mu=strongest_mu, places=gmap.means[order])


class LookAroundPlan(_GazePlan):
    Params: ClassVar[type[Any]] = LookAroundPlanParams
    machine_cls = LookAround
    needs = frozenset({"places"})


class FollowFacePlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowFacePlanParams
    machine_cls = FollowFace
    needs = frozenset({"human_face"})


class FollowObjectPlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowObjectPlanParams
    machine_cls = FollowObject
    needs = frozenset({"strongest"})


class FollowGazePlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowGazePlanParams
    machine_cls = FollowGaze
    needs = frozenset({"gaze_focus"})


def _first_index(ids: np.ndarray, wanted: int) -> int:
    """Where ``wanted`` first occurs in ``ids`` (a handful of ids: a list search is cheaper
    than numpy's compare and flatnonzero); IndexError when it does not."""
    try:
        return ids.tolist().index(wanted)  # type: ignore[no-any-return]
    except ValueError:
        raise IndexError(f"id {wanted} is not in the map") from None
