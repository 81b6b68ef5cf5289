"""The gaze controller's component kinds, as the ``eica.components`` entry point lists them."""

from __future__ import annotations

from typing import Any

from eica_async import ActorSpec, build

from .attention import AttentionMapProcess
from .perception import Confirming, GazeMapProcess, HumanHead, RobotHead, Speaking
from .plans import FollowFacePlan, FollowGazePlan, FollowObjectPlan, LookAroundPlan
from .player import ScenarioPlayer
from .steering import BePoliteProcess, LookAtHumanProcess, MutualAttentionProcess, Setup


class CheckedSetup(Setup):
    """Setup, whose components are checked whole when the config loads: each one's spec
    (name, rate, attentionality: what the node checks at the create) as well as its
    parameters. A bad value under ``gaze.setup`` was only a "create refused" warning."""

    @classmethod
    def check_params(cls, params: Any, registry: Any, file: str, path: str) -> None:
        for i, c in enumerate(params.components):
            build(ActorSpec, {"kind": c.kind, "name": c.name, "group": c.group or "main",
                              "attentionality": c.attentionality,
                              "intentionality": c.intentionality, "rate_hz": c.rate_hz},
                  file, f"{path}.components[{i}]")
        super().check_params(params, registry, file, path)


COMPONENTS: dict[str, Any] = {
    "gaze.scenario_player": ScenarioPlayer,
    "gaze.human_head": HumanHead,
    "gaze.robot_head": RobotHead,
    "gaze.gaze_map": GazeMapProcess,
    "gaze.attention_map": AttentionMapProcess,
    "gaze.speaking": Speaking,
    "gaze.confirming": Confirming,
    "gaze.look_at_human": LookAtHumanProcess,
    "gaze.be_polite": BePoliteProcess,
    "gaze.mutual_attention": MutualAttentionProcess,
    "gaze.setup": CheckedSetup,
    "gaze.look_around": LookAroundPlan,
    "gaze.follow_face": FollowFacePlan,
    "gaze.follow_object": FollowObjectPlan,
    "gaze.follow_gaze": FollowGazePlan,
}
