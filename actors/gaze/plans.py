"""The four motor plans as actors: each state machine's gaze target becomes a head action.

An action on the ``head`` channel is a 3-D gaze target point ``{x, y, z}`` in the
world frame, weighted by the plan's intentionality; the executer turns the
integrated target into neck angles.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from actors.robovie.topics import HEAD
from eica_async import InputPort, MotorPlan, Topic

from .messages import GazeMapState, HeadPose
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
    """A machine behind a plan's shell: each step fades the plan's intentionality, reads the
    percepts its machine needs (``plan_inputs``) and bids the machine's target on ``head``."""

    base_rate_hz: ClassVar[float] = 25.0
    machine_cls: ClassVar[type[Any]]
    input_ports: ClassVar[tuple[InputPort, ...]] = (HUMAN_HEAD, GAZE_MAP)
    #: the channel it acts on: gaze targets for the head
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def on_start(self) -> None:
        self.machine: Machine = self.machine_cls(self.params.plan)
        self._human = self.slot(HUMAN_HEAD)
        self._map = self.slot(GAZE_MAP)
        self._last: float | None = None
        self._decay: float = self.params.decay_per_s

    async def step(self) -> None:
        now = self.now
        last = self._last
        if last is not None and self._decay:
            fade = max(0.0, 1.0 - self._decay * (now - last))
            self.set_own_intentionality(self.intentionality * fade)
        self._last = now
        target = self.machine.step(now, self.plan_inputs(self._human.value, self._map.value))
        if target is not None:
            x, y, z = target
            self.act(HEAD, {"x": x, "y": y, "z": z})

    def plan_inputs(self, human: HeadPose | None, gmap: GazeMapState | None) -> PlanInputs:
        """What this plan's machine reads of the percepts (the rest left unset)."""
        raise NotImplementedError


class LookAroundPlan(_GazePlan):
    Params: ClassVar[type[Any]] = LookAroundPlanParams
    machine_cls = LookAround

    _inputs: tuple[GazeMapState | None, PlanInputs] = (None, PlanInputs())

    def plan_inputs(self, human: HeadPose | None, gmap: GazeMapState | None) -> PlanInputs:
        seen, inputs = self._inputs
        if gmap is seen:  # the map runs slower than the plan: the same message, same order
            return inputs
        inputs = PlanInputs() if gmap is None else PlanInputs(places=places_by_weight(gmap))
        self._inputs = (gmap, inputs)
        return inputs


class FollowFacePlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowFacePlanParams
    machine_cls = FollowFace

    def plan_inputs(self, human: HeadPose | None, gmap: GazeMapState | None) -> PlanInputs:
        # a stale pose (valid False) is no face
        return PlanInputs(human_face=human.position if human is not None and human.valid
                          else None)


class FollowObjectPlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowObjectPlanParams
    machine_cls = FollowObject

    _inputs: tuple[GazeMapState | None, PlanInputs] = (None, PlanInputs())

    def plan_inputs(self, human: HeadPose | None, gmap: GazeMapState | None) -> PlanInputs:
        seen, inputs = self._inputs
        if gmap is seen:  # as lookAround's: the same message gives the same inputs
            return inputs
        if gmap is None or gmap.strongest < 0:
            inputs = PlanInputs()
        else:
            inputs = PlanInputs(
                strongest_id=gmap.strongest,
                strongest_mu=gmap.means[_first_index(gmap.ids, gmap.strongest)].tolist())
        self._inputs = (gmap, inputs)
        return inputs


class FollowGazePlan(_GazePlan):
    Params: ClassVar[type[Any]] = FollowGazePlanParams
    machine_cls = FollowGaze

    def plan_inputs(self, human: HeadPose | None, gmap: GazeMapState | None) -> PlanInputs:
        if gmap is None or gmap.focus is None or gmap.focus_target == "robot":
            return PlanInputs()
        return PlanInputs(gaze_focus=gmap.focus)


def places_by_weight(gmap: GazeMapState) -> list[list[float]]:
    """The map's means, strongest first (equal weights keep the map's order, NaN last)."""
    weights, means = gmap.weights.tolist(), gmap.means.tolist()

    def strength(i: int) -> float:
        w: float = weights[i]
        return -w if w == w else math.inf

    return [means[i] for i in sorted(range(len(weights)), key=strength)]


def _first_index(ids: np.ndarray, wanted: int) -> int:
    """Where ``wanted`` first occurs in ``ids``; IndexError when it does not."""
    try:
        return ids.tolist().index(wanted)  # type: ignore[no-any-return]
    except ValueError:
        raise IndexError(f"id {wanted} is not in the map") from None
