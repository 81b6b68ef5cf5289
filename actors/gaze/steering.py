"""The control processes (paper Algorithms 1–3) and Setup.

They steer the four motor plans only through intentionality control messages;
the decision logic is in ``control``. Setup creates every other component of
the controller from its own parameters (the config), at start.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from eica_async import InputPort, Process, optional

from .control import (
    BePolite,
    BePoliteParams,
    IntentionChange,
    LookAtHuman,
    LookAtHumanParams,
    MutualAttention,
    MutualAttentionParams,
    Plan,
    line_of_sight_angle,
    looking_at,
)
from .messages import HeadPose
from .topics import CONFIRMING, GAZE_MAP, HUMAN_GAZE, HUMAN_HEAD, ROBOT_HEAD, SPEAKING

_GAZE_FRESH_S = 0.5  # s: an inferred gaze older than this than the head pose is not used


class _Steering(Process):
    """Reads the shared percepts; sends intentionality changes to the plans."""

    base_rate_hz: ClassVar[float] = 10.0
    # where the human looks (HUMAN_GAZE), when Gaze-Map infers it from a head that
    # undershoots (actors/gaze/attention.py); absent, the head's line of sight is taken for it
    input_ports: ClassVar[tuple[InputPort, ...]] = (
        HUMAN_HEAD, ROBOT_HEAD, GAZE_MAP, SPEAKING, CONFIRMING, optional(HUMAN_GAZE))
    #: the four motor plans, by the names the paper (and IntentionChange) gives them
    steers: ClassVar[tuple[str, ...]] = tuple(p.value for p in Plan)

    async def on_start(self) -> None:
        self._human = self.slot(HUMAN_HEAD)
        self._robot = self.slot(ROBOT_HEAD)
        self._map = self.slot(GAZE_MAP)
        self._speaking = self.slot(SPEAKING)
        self._confirming = self.slot(CONFIRMING)
        self._gaze = self.slot(HUMAN_GAZE)

    def heads(self) -> tuple[HeadPose, HeadPose] | None:
        h, r = self._human.value, self._robot.value
        # a stale human pose (valid False: Human-Head's stale_after_s) is no pose
        return None if h is None or r is None or not h.valid else (h, r)

    def angle(self, h: HeadPose, r: HeadPose) -> float:
        g = self._gaze.value
        direction = g.direction if g is not None and abs(g.stamp - h.stamp) <= _GAZE_FRESH_S \
            else h.direction
        return line_of_sight_angle(h.position, direction, r.position, r.direction)

    def speaking_for(self) -> float:
        s = self._speaking.value
        return 0.0 if s is None or not s.value else s.duration

    def confirming(self) -> bool:
        c = self._confirming.value
        return bool(c is not None and c.value)

    def send(self, change: IntentionChange) -> None:
        for plan, delta in change.as_dict().items():
            self.shift_intentionality(plan, delta)


class LookAtHumanProcess(_Steering):
    Params: ClassVar[type[Any]] = LookAtHumanParams

    async def on_start(self) -> None:
        await super().on_start()
        self.logic = LookAtHuman(self.params)

    async def step(self) -> None:
        heads, gmap = self.heads(), self._map.value
        if heads is None:
            return
        self.send(self.logic.step(self.now, max_weight=0.0 if gmap is None else gmap.max_weight,
                                  speaking_duration=self.speaking_for(),
                                  angle=self.angle(*heads), confirming=self.confirming()))


@dataclasses.dataclass(frozen=True, slots=True)
class BePoliteProcessParams:
    polite: BePoliteParams = dataclasses.field(default_factory=BePoliteParams)
    #: rad: the robot "looks at the human" when its line of sight passes this close to the face
    looking_tolerance: float = 0.2


class BePoliteProcess(_Steering):
    Params: ClassVar[type[Any]] = BePoliteProcessParams

    async def on_start(self) -> None:
        await super().on_start()
        self.logic = BePolite(self.params.polite)

    async def step(self) -> None:
        heads = self.heads()
        if heads is None:
            return
        h, r = heads
        looking = looking_at(r.position, r.direction, h.position, self.params.looking_tolerance)
        self.send(self.logic.step(self.now, robot_looking_at_human=looking,
                                  angle=self.angle(h, r), confirming=self.confirming()))


class MutualAttentionProcess(_Steering):
    Params: ClassVar[type[Any]] = MutualAttentionParams

    async def on_start(self) -> None:
        await super().on_start()
        self.logic = MutualAttention(self.params)

    async def step(self) -> None:
        gmap = self._map.value
        strongest = None if gmap is None or gmap.strongest < 0 else gmap.strongest
        recent = None if gmap is None or gmap.most_recent < 0 else gmap.most_recent
        self.send(self.logic.step(self.now, strongest=strongest, most_recent=recent,
                                  speaking_duration=self.speaking_for(),
                                  confirming=self.confirming(),
                                  strongest_weight=0.0 if gmap is None else gmap.max_weight))


@dataclasses.dataclass(frozen=True, slots=True)
class ComponentSpec:
    kind: str
    name: str
    group: str = ""          # "" = Setup's own group
    attentionality: float = 1.0
    intentionality: float = 0.0
    rate_hz: float | None = None   # ticks per second at attentionality 1 (default: the kind's)
    params: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True, slots=True)
class SetupParams:
    components: tuple[ComponentSpec, ...] = ()


class Setup(Process):
    """Creates all the other processes and motor plans at start (the paper's fourth process)."""

    Params: ClassVar[type[Any]] = SetupParams
    base_rate_hz: ClassVar[float] = 1.0

    @classmethod
    def check_params(cls, params: Any, registry: Any, file: str, path: str) -> None:
        # what Setup will create is checked when the config loads, not when it runs
        for i, c in enumerate(params.components):
            registry.params_for(c.kind, c.params, file, f"{path}.components[{i}]")

    @classmethod
    def will_create(cls, params: Any) -> tuple[ComponentSpec, ...]:
        # the graph check at load wires these in ("" group: Setup's own)
        return tuple(params.components)

    async def on_start(self) -> None:
        self.created = False

    async def step(self) -> None:
        if self.created:
            return
        for c in self.params.components:
            self.create(c.kind, c.name, c.params, attentionality=c.attentionality,
                        intentionality=c.intentionality, group=c.group or None,
                        rate_hz=c.rate_hz)
        self.created = True
        self.set_attentionality(self.name, 0.0)  # nothing more to do: go dormant
