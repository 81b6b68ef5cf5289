"""Where the explainer looks when his head covers only part of each gaze shift.

A real explainer turns the head only part of the way toward what he looks at; the eyes do
the rest (docs/decisions/0100). Human-Head measures the head, so its line of sight falls
short of the attended object, by ~10-20 deg for the shifts of an explanation, and the
nearest object along it is often a neighbour of the right one (docs/decisions/0110).

`GazeInference` inverts the eye-head relation on what the sensors give. It cuts the head's
motion into movements (the head leaves where it rested by more than `min_move`; the
movement ends when the head has turned less than `settle_angle` over `settle_s`). The gaze
shift that drove a movement of theta is larger than theta: by the eye-head model the head
turns `head_share` of the shift beyond an eye-only range, so the shift is
theta / head_share + eye_only_range, and the eyes sit the difference farther along the same
great circle, at most `eye_range` in the head. The estimate is the head's line of sight
turned by that offset about the movement's axis; the offset holds while the head rests
(shifts the eyes make alone are invisible to a head tracker). A hand whose index tip is at
a part, and that part not far off the estimate, settles which part it is (gestures come
with the gaze, before or after it).

When the estimate is on no scene point, the one nearest the arc from the head's line of
sight to the estimate is taken (`arc_search`: the eyes went part of the model's way, as a
head-pointing explainer's do); the index tips are averaged over the frames between steps
(`average_tips`: noisy markers). The segmentation thresholds may grow with Human-Head's
measured noise (`noise_exponent`); calibration left them fixed (docs/decisions/0111). A
focus on a scene point is that point itself (`snap`), so the map's fixations do not break
on the estimate's scatter (docs/decisions/0112).

`AttentionMapProcess` is Gaze-Map (Algorithm 4) with this estimate as its line-of-sight
source (`GazeMapProcess.focus`); everything downstream (Mutual-Attention, followObject,
followGaze) is unchanged. It reads the head pose, the marker frames' index tips, the part
markers and the robot's head: never the scenario's truth.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from eica_async import Topic
from eica_async import native as _native

from .errors import GazeInputError, require
from .gazefocus import GazeFocus, _rows3
from .gazefocus import _vec3 as _point3
from .messages import HeadPose, MarkerFrame, Vec3
from .perception import GazeMapProcess, GazeMapProcessParams
from .topics import GAZE_MAP, HUMAN_GAZE, MARKERS

L_INDEX, R_INDEX = 20, 21  # the index tips on the marker axis (actors/scenario/model.py order)
Vec = tuple[float, float, float]


@dataclasses.dataclass(frozen=True, slots=True)
class AttentionParams:
    """The inverse eye-head model and the hands' say (docs/decisions/0110)."""

    enabled: bool = True
    """False: the head's line of sight is the gaze (the paper's assumption)."""
    head_share: float = 1.0
    """the head's share of a gaze shift beyond the eye-only range (1: the head does it all)"""
    eye_only_range: float = 0.0
    """rad: a gaze shift of this size moves the eyes only, so a head movement is the tail of a
    shift this much larger [0: none]"""
    eye_range: float = math.radians(40.0)
    """rad: the eyes never sit farther than this in the head (Guitton & Volle 1987)"""
    min_move: float = math.radians(4.0)
    """rad: the head leaving its rest by more than this is a gaze shift (less is sway, nods,
    a fit's noise)"""
    settle_angle: float = math.radians(1.5)
    """rad: a head that turned less than this over `settle_s` has ended its movement"""
    settle_s: float = 0.25
    """s: the window of the settle test"""
    noise_exponent: float = 0.0
    """`min_move` and `settle_angle` grow as Human-Head's measured noise ratio (its fit
    residual over the clean one, ``percept/human_head_noise``) to this power [0: fixed]"""
    arc_search: bool = False
    """when no scene point is near the estimate, the one nearest the arc from the head's line
    of sight to the estimate (within the focus's tolerance) is the one looked at: the eyes
    went part of the model's way (an explainer who turns the head farther than the model)"""
    snap: bool = False
    """a focus on a scene point is that point itself, not the ray's point nearest it: the
    gaze map then sees where the explainer looks, not the scatter of the estimate around it
    (docs/decisions/0112)"""
    confirm: bool = False
    """a movement that ends less than the (scaled) `min_move` from where it started was the
    fit's noise, not a gaze shift: its offset is undone"""
    hand_radius: float = 0.08
    """m: an index tip this close to a part points at it"""
    average_tips: bool = False
    """the index tips are the mean of every marker frame since the last step, not the newest
    frame's (noisy markers put a single frame's tip centimetres off)"""
    hand_tolerance: float = math.radians(25.0)
    """rad: a pointed-at part this close to the estimate is the one looked at"""
    adapt: bool = True
    """learn from the hands how much of the model's offset this explainer's eyes make: while
    an index tip is at a part and the head rests, each candidate scale of the offset (0: the
    head points at what he looks at, 1: the model's share) is scored by its angle to that
    part; the best-scored scale is used"""
    scales: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
    """the candidate scales of the offset"""
    prior_scale: float = 1.0
    """the scale used before the hands have said anything (one of `scales`)"""
    evidence_cap: float = math.radians(20.0)
    """rad: one sample's angle counts at most this much (a hand that lags the eyes is an
    outlier, not a verdict)"""
    evidence_half_life_s: float = 60.0
    """s: older evidence weighs half after this (an explainer does not change fast)"""

    def __post_init__(self) -> None:
        n = "AttentionParams"
        require(0.0 < self.head_share <= 1.0, n, "head_share", "in (0, 1]", self.head_share)
        for key in ("eye_only_range", "min_move", "settle_angle", "hand_radius",
                    "noise_exponent"):
            require(getattr(self, key) >= 0.0, n, key, ">= 0", getattr(self, key))
        require(0.0 < self.eye_range < math.pi / 2, n, "eye_range", "in (0, pi/2)",
                self.eye_range)
        require(self.settle_s > 0.0, n, "settle_s", "> 0", self.settle_s)
        require(0.0 <= self.hand_tolerance < math.pi, n, "hand_tolerance", "in [0, pi)",
                self.hand_tolerance)
        require(len(self.scales) >= 1 and all(0.0 <= x <= 2.0 for x in self.scales), n,
                "scales", "one or more numbers in [0, 2]", self.scales)
        require(self.prior_scale in self.scales, n, "prior_scale", "one of `scales`",
                self.prior_scale)
        require(self.evidence_cap > 0.0, n, "evidence_cap", "> 0", self.evidence_cap)
        require(self.evidence_half_life_s > 0.0, n, "evidence_half_life_s", "> 0",
                self.evidence_half_life_s)

    def shift_for(self, head_turn: float) -> float:
        """The gaze shift (rad) that makes the head turn `head_turn` (rad)."""
        return head_turn / self.head_share + self.eye_only_range


class GazeInference:
    """The estimate of the explainer's line of sight from his head's, step by step (the
    model of the module doc; its state and arithmetic are the native core's,
    native/src/attention.rs)."""

    def __init__(self, params: AttentionParams | None = None) -> None:
        self.params = p = params or AttentionParams()
        self._native = _native.GazeInference(
            enabled=p.enabled, head_share=p.head_share, eye_only_range=p.eye_only_range,
            eye_range=p.eye_range, min_move=p.min_move, settle_angle=p.settle_angle,
            settle_s=p.settle_s, noise_exponent=p.noise_exponent, confirm=p.confirm,
            adapt=p.adapt, scales=[float(x) for x in p.scales], prior_scale=p.prior_scale,
            evidence_cap=p.evidence_cap, evidence_half_life_s=p.evidence_half_life_s)

    def step(self, now: float, direction: Any, noise: float = 1.0) -> np.ndarray:
        """The estimated unit line of sight (3,) for the head's `direction` (3 numbers, any
        length) at `now` s; `noise` is Human-Head's noise ratio (1: a clean fit). All NaN
        for a direction that is not finite or of length 0 (the state is left as it was)."""
        return np.array(self.step_floats(now, direction, noise))

    def step_floats(self, now: float, direction: Any, noise: float = 1.0) -> Vec:
        """`step`'s estimate as 3 plain floats (what messages carry)."""
        return self._native.step(now, _vec3(direction, "direction"), noise)

    def estimate(self, h: Any) -> np.ndarray:
        """The unit line of sight `h` (3,) turned by the current eye offset (times `scale`)."""
        return np.array(self._native.estimate(_vec3(h, "h")))

    @property
    def resting(self) -> bool:
        """Whether the head is between movements (its offset is settled)."""
        return self._native.resting

    @property
    def movements(self) -> int:
        """How many head movements were taken as gaze shifts."""
        return self._native.movements

    @property
    def undone(self) -> int:
        """How many movements `confirm` undid (they ended where they began)."""
        return self._native.undone

    @property
    def scale(self) -> float:
        """The scale of the offset in use (learnt from the hands when `adapt`)."""
        return self._native.scale

    def evidence(self, now: float, direction: Any, seen: Any) -> None:
        """A hand points at a part seen along unit `seen` (3,) from the head while the head's
        line of sight is `direction` (3,): score each scale of the offset by its angle to the
        part (ignored while the head moves, or for inputs that are not finite)."""
        self._native.evidence(now, _vec3(direction, "direction"), _vec3(seen, "seen"))


def _vec3(v: Any, what: str) -> Vec:
    """`v` as 3 floats; GazeInputError for anything else."""
    if type(v) is tuple and len(v) == 3:
        return v  # type: ignore[return-value]
    if type(v) is np.ndarray and v.shape == (3,) and v.dtype.kind == "f":
        x, y, z = v.tolist()
        return (x, y, z)
    try:
        x, y, z = np.asarray(v, dtype=np.float64).reshape(3).tolist()
    except (TypeError, ValueError):
        raise GazeInputError(f"{what}: expected 3 numbers, got {v!r}") from None
    return (x, y, z)


def index_tips(frames: list[MarkerFrame]) -> list[Vec]:
    """The index tips seen in `frames`, each the mean of its valid samples (m), in frame
    order; GazeInputError for a frame whose arrays are too short or misshapen."""
    try:
        return _native.index_tips(frames, L_INDEX, R_INDEX)
    except ValueError as exc:
        raise GazeInputError(str(exc)) from None


def pointed_part(tips: list[Vec], parts: list[Vec], radius: float) -> int:
    """The index of the part an index tip is within `radius` of (the nearest), -1 for none
    (native/src/attention.rs)."""
    return _native.pointed_part(tips, parts, radius)


def focus_settings(params: AttentionParams, focus_params: Any) -> _native.FocusSettings:
    """The native record of how the hands, the arc and the line of sight settle the focus,
    built once from an `AttentionParams` and a `GazeFocusParams`."""
    return _native.FocusSettings(
        hand_tolerance=params.hand_tolerance, arc_search=params.arc_search, snap=params.snap,
        angular_tolerance=focus_params.angular_tolerance,
        fallback_distance=focus_params.fallback_distance, min_depth=focus_params.min_depth)


def attended_focus(position: Any, direction: Any, targets: Any, n_parts: int,
                   pointed: int, params: AttentionParams, focus_params: Any,
                   head: Any = None) -> GazeFocus:
    """The gaze focus along the estimated line of sight; a pointed-at part (index < n_parts)
    within `hand_tolerance` of it wins over the nearest scene point. With `arc_search` and
    the head's line of sight `head`, a focus on nothing becomes the scene point nearest the
    arc from the head to the estimate, if within the focus's tolerance (the native core's,
    native/src/attention.rs)."""
    est = (float(direction[0]), float(direction[1]), float(direction[2]))
    rows = _rows3(targets)
    point, target, angle = _native.attended_focus(
        _point3(position, "position"), est, rows, min(max(n_parts, 0), len(rows)), pointed,
        _vec3(head, "head") if params.arc_search and head is not None else None,
        focus_settings(params, focus_params))
    return GazeFocus(np.array(point), target, angle)


@dataclasses.dataclass(frozen=True, slots=True)
class AttentionMapParams(GazeMapProcessParams):
    attention: AttentionParams = dataclasses.field(default_factory=AttentionParams)


class AttentionMapProcess(GazeMapProcess):
    """Gaze-Map on the inferred line of sight (module doc); publishes the estimate too, as
    ``percept/human_gaze`` (a HeadPose at the head's position)."""

    Params: ClassVar[type[Any]] = AttentionMapParams
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (GAZE_MAP, HUMAN_GAZE)

    async def on_start(self) -> None:
        await super().on_start()
        p: AttentionMapParams = self.params
        self.inference = GazeInference(p.attention)
        self._gaze_key = self.key(HUMAN_GAZE)
        self._tips = self.stream(MARKERS, maxsize=64) if p.attention.average_tips else None
        self._settings = focus_settings(p.attention, p.focus)

    def focus(self, now: float, human: HeadPose, frame: MarkerFrame, parts: list[Vec3],
              targets: list[Vec3]) -> tuple[Vec, int, float]:
        """The focus along the inferred line of sight (a pointed-at part may settle it); the
        estimate goes out as ``percept/human_gaze``. The index tips, the part they point
        at and the focus are one native call (``_native.attention_focus``)."""
        p: AttentionMapParams = self.params
        a = p.attention
        noise = self._noise.value
        ratio = noise.values.get("ratio", 1.0) if noise is not None else 1.0
        est = self.inference.step_floats(now, human.direction, ratio)
        frames: list[MarkerFrame] = []
        if a.enabled:
            frames = (self._tips.drain() if self._tips is not None else []) or [frame]
        try:
            pointed, point, target, angle = _native.attention_focus(
                frames, L_INDEX, R_INDEX, targets, len(parts), human.position, est,
                human.direction, a.hand_radius, self._settings)
        except (TypeError, ValueError) as exc:  # a frame's arrays, a pose not 3 floats
            raise GazeInputError(str(exc)) from None
        if pointed >= 0:
            (x, y, z), (hx, hy, hz) = parts[pointed], human.position
            self.inference.evidence(now, human.direction, _unit3(x - hx, y - hy, z - hz))
        x, y, z = est
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            self.ctx.bus.publish(self._gaze_key, HeadPose(self.now, human.position, est, True))
        return point, target, angle


def _unit3(x: float, y: float, z: float) -> Vec:
    """(x, y, z) over its length; all NaN for length 0 (as the native `unit`)."""
    n = math.sqrt(x * x + y * y + z * z)
    return (x / n, y / n, z / n) if n > 0.0 else (math.nan, math.nan, math.nan)
