"""The gaze controller's algorithmic core: perception, control logic and motor plans as pure,
typed, numpy-vectorised classes with explicit time. The actors wrap these."""

from __future__ import annotations

from typing import TYPE_CHECKING

from actors._lazy import lazy_names as _lazy_names

# Names load on first use (PEP 562): a node that only needs the message types
# (actors.gaze.messages) must not pay for every algorithm of the controller.
_WHERE = {
    "AnnotatedConfirming": "confirming",
    "NodDetector": "confirming",
    "NodParams": "confirming",
    "pitch_down": "confirming",
    "NO_CHANGE": "control",
    "BePolite": "control",
    "BePoliteParams": "control",
    "DurationTimer": "control",
    "IntentionChange": "control",
    "LookAtHuman": "control",
    "LookAtHumanParams": "control",
    "MutualAttention": "control",
    "MutualAttentionParams": "control",
    "Plan": "control",
    "angle_to": "control",
    "line_of_sight_angle": "control",
    "looking_at": "control",
    "looking_at_batch": "control",
    "reverse_proportion": "control",
    "GazeInputError": "errors",
    "InvalidParameter": "errors",
    "GazeFocus": "gazefocus",
    "GazeFocusParams": "gazefocus",
    "gaze_focus": "gazefocus",
    "gaze_focus_batch": "gazefocus",
    "Component": "gazemap",
    "GazeComponents": "gazemap",
    "GazeEvent": "gazemap",
    "GazeMap": "gazemap",
    "GazeMapParams": "gazemap",
    "HeadFitParams": "headpose",
    "FittedPose": "headpose",
    "PoseFit": "headpose",
    "PoseFits": "headpose",
    "fit_pose": "headpose",
    "fit_poses": "headpose",
    "HeadTracker": "headtracker",
    "FollowFace": "motorplans",
    "FollowFaceParams": "motorplans",
    "FollowFaceState": "motorplans",
    "FollowGaze": "motorplans",
    "FollowGazeParams": "motorplans",
    "FollowGazeState": "motorplans",
    "FollowObject": "motorplans",
    "FollowObjectParams": "motorplans",
    "FollowObjectState": "motorplans",
    "LookAround": "motorplans",
    "LookAroundParams": "motorplans",
    "LookAroundState": "motorplans",
    "PlanInputs": "motorplans",
    "PoseHistory": "posehistory",
    "PowerSpeechDetector": "speaking",
    "PowerSpeechParams": "speaking",
    "SpectralSpeechDetector": "speaking",
    "SpectralSpeechParams": "speaking",
    "SpeechDetector": "speaking",
    "SpeechSegmenter": "speaking",
}

if TYPE_CHECKING:
    from .confirming import AnnotatedConfirming as AnnotatedConfirming
    from .confirming import NodDetector as NodDetector
    from .confirming import NodParams as NodParams
    from .confirming import pitch_down as pitch_down
    from .control import NO_CHANGE as NO_CHANGE
    from .control import BePolite as BePolite
    from .control import BePoliteParams as BePoliteParams
    from .control import DurationTimer as DurationTimer
    from .control import IntentionChange as IntentionChange
    from .control import LookAtHuman as LookAtHuman
    from .control import LookAtHumanParams as LookAtHumanParams
    from .control import MutualAttention as MutualAttention
    from .control import MutualAttentionParams as MutualAttentionParams
    from .control import Plan as Plan
    from .control import angle_to as angle_to
    from .control import line_of_sight_angle as line_of_sight_angle
    from .control import looking_at as looking_at
    from .control import looking_at_batch as looking_at_batch
    from .control import reverse_proportion as reverse_proportion
    from .errors import GazeInputError as GazeInputError
    from .errors import InvalidParameter as InvalidParameter
    from .gazefocus import GazeFocus as GazeFocus
    from .gazefocus import GazeFocusParams as GazeFocusParams
    from .gazefocus import gaze_focus as gaze_focus
    from .gazefocus import gaze_focus_batch as gaze_focus_batch
    from .gazemap import Component as Component
    from .gazemap import GazeComponents as GazeComponents
    from .gazemap import GazeEvent as GazeEvent
    from .gazemap import GazeMap as GazeMap
    from .gazemap import GazeMapParams as GazeMapParams
    from .headpose import FittedPose as FittedPose
    from .headpose import HeadFitParams as HeadFitParams
    from .headpose import PoseFit as PoseFit
    from .headpose import PoseFits as PoseFits
    from .headpose import fit_pose as fit_pose
    from .headpose import fit_poses as fit_poses
    from .headtracker import HeadTracker as HeadTracker
    from .motorplans import FollowFace as FollowFace
    from .motorplans import FollowFaceParams as FollowFaceParams
    from .motorplans import FollowFaceState as FollowFaceState
    from .motorplans import FollowGaze as FollowGaze
    from .motorplans import FollowGazeParams as FollowGazeParams
    from .motorplans import FollowGazeState as FollowGazeState
    from .motorplans import FollowObject as FollowObject
    from .motorplans import FollowObjectParams as FollowObjectParams
    from .motorplans import FollowObjectState as FollowObjectState
    from .motorplans import LookAround as LookAround
    from .motorplans import LookAroundParams as LookAroundParams
    from .motorplans import LookAroundState as LookAroundState
    from .motorplans import PlanInputs as PlanInputs
    from .posehistory import PoseHistory as PoseHistory
    from .speaking import PowerSpeechDetector as PowerSpeechDetector
    from .speaking import PowerSpeechParams as PowerSpeechParams
    from .speaking import SpectralSpeechDetector as SpectralSpeechDetector
    from .speaking import SpectralSpeechParams as SpectralSpeechParams
    from .speaking import SpeechDetector as SpeechDetector
    from .speaking import SpeechSegmenter as SpeechSegmenter


__getattr__ = _lazy_names(__name__, _WHERE, globals())

__all__ = [
    "NO_CHANGE",
    "AnnotatedConfirming",
    "BePolite",
    "BePoliteParams",
    "Component",
    "DurationTimer",
    "FittedPose",
    "FollowFace",
    "FollowFaceParams",
    "FollowFaceState",
    "FollowGaze",
    "FollowGazeParams",
    "FollowGazeState",
    "FollowObject",
    "FollowObjectParams",
    "FollowObjectState",
    "GazeComponents",
    "GazeEvent",
    "GazeFocus",
    "GazeFocusParams",
    "GazeInputError",
    "GazeMap",
    "GazeMapParams",
    "HeadFitParams",
    "HeadTracker",
    "IntentionChange",
    "InvalidParameter",
    "LookAround",
    "LookAroundParams",
    "LookAroundState",
    "LookAtHuman",
    "LookAtHumanParams",
    "MutualAttention",
    "MutualAttentionParams",
    "NodDetector",
    "NodParams",
    "Plan",
    "PlanInputs",
    "PoseFit",
    "PoseFits",
    "PoseHistory",
    "PowerSpeechDetector",
    "PowerSpeechParams",
    "SpectralSpeechDetector",
    "SpectralSpeechParams",
    "SpeechDetector",
    "SpeechSegmenter",
    "angle_to",
    "fit_pose",
    "fit_poses",
    "gaze_focus",
    "gaze_focus_batch",
    "line_of_sight_angle",
    "looking_at",
    "looking_at_batch",
    "pitch_down",
    "reverse_proportion",
]
