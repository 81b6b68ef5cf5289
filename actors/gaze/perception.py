"""The five perception processes (paper §III): Human-Head, Robot-Head, Gaze-Map,
Speaking and Confirming, each a Process that checks its inputs at its
attentionality rate and publishes a percept."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from actors.robovie.kinematics import HeadKinematics
from actors.robovie.model import DEFAULT_MODEL, RobovieModel
from actors.robovie.topics import JOINTS
from eica_async import ConfigPath, InputPort, Process, Sample, Topic, optional
from eica_async import native as _native

from ._arrays import as_float
from .confirming import NodDetector, NodParams
from .errors import GazeInputError, require
from .gazefocus import GazeFocusParams, gaze_focus
from .gazemap import GazeMap, GazeMapParams
from .headpose import HeadFitParams
from .messages import (
    Flag,
    GazeMapState,
    HeadPose,
    MarkerFrame,
    Utterance,
    Vec3,
)
from .posehistory import PoseHistory
from .speaking import (
    PowerSpeechDetector,
    PowerSpeechParams,
    SpectralSpeechDetector,
    SpectralSpeechParams,
)
from .topics import (
    CONFIRMING,
    CONFIRMING_NOTE,
    GAZE_MAP,
    HEAD_LAYOUT,
    HUMAN_HEAD,
    HUMAN_HEAD_NOISE,
    MARKERS,
    ROBOT_HEAD,
    SOUND,
    SPEAKING,
    TRACKED_HEAD,
    UTTERANCE,
)

HEAD = slice(0, 8)        # the 8 head markers lead the marker axis
PARTS = slice(22, 28)     # the 6 scene markers close it (buttons, knob, LCD, LCD-knob)
ROBOT_PLACE = -2          # GazeMapState.most_recent when the human's last fixation is the robot


@dataclasses.dataclass(frozen=True, slots=True)
class HumanHeadParams:
    fit: HeadFitParams = dataclasses.field(default_factory=HeadFitParams)
    history_s: float = 30.0   # the paper: the last 30 s ...
    history_hz: float = 50.0  # ... sampled 50 times per second
    #: fit the mean of every frame received since the last step, not only the newest one
    #: [choice: the markers come at 460 Hz and the process checks them at 50 Hz; averaging
    #: the ~9 frames in between divides independent marker noise by ~3 at no cost in lag
    #: worth speaking of (10 ms)]
    average_frames: bool = True
    #: s: time constant of a low-pass on the fitted position and line of sight; 0 = none
    #: [choice: a head turns in a few hundred ms; on the calibration seeds 0.1 s kept the gaze
    #: map working up to 5% marker noise, 0.3 s up to 15%]
    smoothing_s: float = 0.3
    #: m: fit residual (RMS over the markers, ``noise_window_s`` average) up to which
    #: ``smoothing_s`` is enough; above it the time constant grows in proportion to the
    #: residual, up to ``max_smoothing_s`` [choice: a Kalman filter's steady-state gain on a
    #: slowly moving state falls as the measurement noise grows, so its time constant grows
    #: with the noise's standard deviation, which the residual measures; 0 = always
    #: ``smoothing_s``]
    noise_ref_m: float = 0.0
    #: s: the longest time constant the noise may ask for (the lag a listener's gaze still
    #: follows a turn of the speaker's head with)
    max_smoothing_s: float = 1.0
    #: s: the fit residual is averaged over this before it sets the time constant
    noise_window_s: float = 1.0
    #: the line of sight's low-pass in two stages of half the time constant each: the fits'
    #: cross-covariance, then the line of sight of its rotation, rather than one stage on the
    #: fitted lines of sight [choice: the covariance is linear in the markers, so the first
    #: stage averages their noise before the fit's nonlinearity; the second smooths what the
    #: rotation of a noisy covariance still jitters; two stages of tau/2 delay as one of tau]
    smooth_cross: bool = True
    #: s: a pose older than this (the head markers gave no fit since, or the tracker found
    #: no face) is published with ``valid = False``, and every consumer treats it as no pose
    #: [choice: a listener who loses sight of the speaker's face for half a second no longer
    #: knows where it points; without it Human-Head held its last fit through a 3.2 s
    #: dropout and published 150 poses marked valid (issue 15)]
    stale_after_s: float = 0.5
    #: where the pose comes from: "auto" (a head-pose tracker's ``sensor/head_pose`` once it
    #: has sent one, the head markers' fit until then), "markers" or "tracker"
    pose_source: str = "auto"

    def __post_init__(self) -> None:
        if self.pose_source not in ("auto", "markers", "tracker"):
            raise ValueError(f"pose_source must be 'auto', 'markers' or 'tracker', "
                             f"got {self.pose_source!r}")
        if not self.stale_after_s > 0.0:
            raise ValueError(f"stale_after_s must be > 0, got {self.stale_after_s!r}")
        for key in ("smoothing_s", "max_smoothing_s", "noise_window_s"):
            if not getattr(self, key) >= 0.0:
                raise ValueError(f"{key} must be >= 0, got {getattr(self, key)!r}")
        if not self.noise_ref_m >= 0.0:
            raise ValueError(f"noise_ref_m must be >= 0, got {self.noise_ref_m!r}")
        if self.max_smoothing_s < self.smoothing_s:
            raise ValueError("max_smoothing_s must be >= smoothing_s")


class HumanHead(Process):
    """The explainer's head pose from the 8 head markers (rigid-body fit), or from a head-pose
    tracker's poses; a pose older than ``stale_after_s`` goes out marked not valid.

    The numeric work of a step (the frames' mean, the fit, the residual's average, the
    low-pass) is the native core's ``HeadStream``; this shell drains the inputs, decides
    where the pose comes from and publishes."""

    Params: ClassVar[type[Any]] = HumanHeadParams
    base_rate_hz: ClassVar[float] = 50.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (MARKERS, HEAD_LAYOUT, optional(TRACKED_HEAD))
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HUMAN_HEAD, HUMAN_HEAD_NOISE)

    async def on_start(self) -> None:
        p: HumanHeadParams = self.params
        self._frames = self.stream(MARKERS, maxsize=64)
        self._layout = self.slot(HEAD_LAYOUT)
        self._core: _native.HeadStream | None = None
        # a tracker's poses before any layout came are smoothed by a core with no layout
        self._no_layout: _native.HeadStream | None = None
        self.history = PoseHistory(p.history_s, p.history_hz)
        self._key = self.key(HUMAN_HEAD)
        self._noise_key = self.key(HUMAN_HEAD_NOISE)
        self._noise_sent = 1.0  # the last noise ratio published (1: clean, never sent)
        self._tracked = self.stream(TRACKED_HEAD, maxsize=64)
        self._use_tracker = self.params.pose_source == "tracker"
        self._last: tuple[float, Vec3, Vec3] | None = None  # last fresh pose: time, pos, dir
        self.stale_published = 0

    async def step(self) -> None:
        p: HumanHeadParams = self.params
        if p.pose_source != "markers":
            tracked = self._tracked.drain()
            if tracked:
                self._use_tracker = True
            if self._use_tracker:
                self._frames.drain()
                self._step_tracker(tracked)
                return
        frames, layout = self._frames.drain(), self._layout.value
        now = self.ctx.clock.now()
        if not frames or layout is None:
            self._publish_if_stale(now)
            return
        core = self._core
        if core is None:
            core = self._core = self._make_core(layout.data)
        if not p.average_frames:
            frames = frames[-1:]
        try:
            out = core.step(frames, now)
        except (ValueError, TypeError) as exc:  # a frame of the wrong shape or dtype
            raise GazeInputError(f"HumanHead: {exc}") from None
        if out is None:
            return
        measured, pose = out
        if pose is None:
            self._publish_if_stale(now)
            return
        self._fresh(now, measured, pose[0], pose[1])
        self._publish_noise(now, core)

    def _make_core(self, layout: Any) -> _native.HeadStream:
        p: HumanHeadParams = self.params
        f = p.fit
        lay = as_float(layout, (None, 3), "layout")
        require(lay.shape[0] >= 3, "HumanHead", "layout", ">= 3 markers", lay.shape)
        return _native.HeadStream(
            lay, min_markers=f.min_markers, min_spread=f.min_spread,
            reject_outlier=f.reject_outlier, outlier_threshold=f.outlier_threshold,
            max_rms=f.max_rms, stale_after_s=p.stale_after_s, smoothing_s=p.smoothing_s,
            noise_ref_m=p.noise_ref_m, max_smoothing_s=p.max_smoothing_s,
            noise_window_s=p.noise_window_s, smooth_cross=p.smooth_cross)

    def _fresh(self, now: float, measured: float, position: Vec3, direction: Vec3) -> None:
        self._last = (measured, position, direction)
        self.history.offer(now, position, direction)
        self.ctx.bus.publish(self._key, HeadPose(now, position, direction, True))

    def _publish_if_stale(self, now: float) -> None:
        """The last pose again, marked not valid, once it is older than ``stale_after_s``."""
        last = self._last
        if last is None or now - last[0] <= self.params.stale_after_s:
            return
        self.stale_published += 1
        self.ctx.bus.publish(self._key, HeadPose(now, last[1], last[2], False))

    def _step_tracker(self, poses: list[HeadPose]) -> None:
        """A tracker's poses used as they are (smoothed as the fits are); no face is no pose."""
        now = self.ctx.clock.now()
        fresh = [h for h in poses if h.valid and _finite(h.position) and _finite(h.direction)]
        if not fresh:
            self._publish_if_stale(now)
            return
        h = fresh[-1]
        core = self._core or self._no_layout
        if core is None:
            # a face tracker's recording has no head layout: a core whose fit is never used
            core = self._no_layout = self._make_core(_TRIANGLE)
        if self._last is not None and now - self._last[0] > self.params.stale_after_s:
            core.restart()  # back after a dropout: start the low-pass afresh
        position, direction = core.smooth(_vec3(h.position), _vec3(h.direction), now)
        self._fresh(now, h.stamp, position, direction)

    def _publish_noise(self, now: float, core: _native.HeadStream) -> None:
        # Only on a change of 2% or more, and never while clean: a clean run's messages are
        # exactly what they were before this percept existed.
        ratio, sent = core.noise_ratio, self._noise_sent
        if ratio == sent or (ratio != 1.0 and abs(ratio - sent) < 0.02 * sent):
            return
        self._noise_sent = ratio
        self.ctx.bus.publish(self._noise_key, Sample(now, {"ratio": ratio,
                                                           "residual_m": core.residual_m}))


_TRIANGLE = np.eye(3)


def _finite(v: Sequence[float]) -> bool:
    return all(math.isfinite(x) for x in v)


def _vec3(v: Sequence[float]) -> Vec3:
    x, y, z = v
    return (float(x), float(y), float(z))


@dataclasses.dataclass(frozen=True, slots=True)
class RobotHeadParams:
    model: ConfigPath = DEFAULT_MODEL


class RobotHead(Process):
    """The robot's head pose from the joint states and the head kinematics."""

    Params: ClassVar[type[Any]] = RobotHeadParams
    base_rate_hz: ClassVar[float] = 50.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (JOINTS,)
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (ROBOT_HEAD,)

    async def on_start(self) -> None:
        model = RobovieModel.load(self.params.model)
        self._kin = HeadKinematics(model)
        self._neck = [model.index(n) for n in ("neck_yaw", "neck_pitch", "neck_roll")]
        self._joints = self.slot(JOINTS)
        self._key = self.key(ROBOT_HEAD)

    async def step(self) -> None:
        js = self._joints.value
        if js is None:
            return
        q, (iy, ip, ir) = js.positions, self._neck
        position, direction = self._kin.pose_of(q[iy], q[ip], q[ir])
        self.ctx.bus.publish(self._key, HeadPose(self.now, position, direction, True))


@dataclasses.dataclass(frozen=True, slots=True)
class GazeMapProcessParams:
    map: GazeMapParams = dataclasses.field(default_factory=GazeMapParams)
    focus: GazeFocusParams = dataclasses.field(default_factory=GazeFocusParams)
    #: s: time constant over which the scene markers' positions are averaged [choice: the
    #: machine's parts do not move; averaging their markers keeps marker noise out of the
    #: gaze focus, which is measured against them]
    scene_smoothing_s: float = 1.0
    #: new components start wider in proportion to Human-Head's measured marker noise (its
    #: ``noise_ratio``, the fit residual over ``noise_ref_m``), up to ``map.sigma_max``
    #: [choice: a fixation's place is the object convolved with the focus's error; with noisy
    #: markers the focus lands ~10 cm off the object it is on, farther than ``sigma0``, and
    #: each look would start a component of its own; clean fits leave the spread as it is]
    spread_with_noise: bool = True


class GazeMapProcess(Process):
    """Algorithm 4: where the human's gaze dwells, in space and in time."""

    Params: ClassVar[type[Any]] = GazeMapProcessParams
    base_rate_hz: ClassVar[float] = 20.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (
        HUMAN_HEAD, MARKERS, optional(ROBOT_HEAD), optional(HUMAN_HEAD_NOISE))
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (GAZE_MAP,)

    async def on_start(self) -> None:
        p: GazeMapProcessParams = self.params
        self.map = GazeMap(p.map)
        self._human = self.slot(HUMAN_HEAD)
        self._robot = self.slot(ROBOT_HEAD)
        self._frames = self.slot(MARKERS)
        self._noise = self.slot(HUMAN_HEAD_NOISE)
        self._key = self.key(GAZE_MAP)
        self._at_robot_steps = 0
        self._scene = _native.ScenePoints(PARTS.start, PARTS.stop - PARTS.start,
                                          p.scene_smoothing_s)

    async def step(self) -> None:
        human, frame = self._human.value, self._frames.value
        if human is None or frame is None:
            return
        now = self.ctx.clock.now()
        if not human.valid:
            # a stale pose is no pose: no focus this step (the weights decay as on any step
            # without a fixation), and nothing is known to be looked at
            self.map.step(None, now)
            self._at_robot_steps = 0
            self.ctx.bus.publish(self._key, self._state(None, False, -1))
            return
        parts = self._parts(frame, now)
        robot = self._robot.value
        robot_index = len(parts)
        # the robot's own head is a place the human looks at, too
        targets = [*parts, robot.position] if robot is not None else parts
        point, target, _ = self.focus(now, human, frame, parts, targets)
        noise = self._noise.value
        if noise is not None and self.params.spread_with_noise:
            ratio = noise.values.get("ratio", 1.0)
            self.map.spread_scale = ratio if math.isfinite(ratio) else 1.0
        # [choice] looks at the robot are eye contact, not attention to a place: they do not
        # enter the map (else Look-At-Human's "all modes weak" would never hold).
        at_robot = robot is not None and target == robot_index
        self.map.step(None if at_robot else point, now)
        self._at_robot_steps = self._at_robot_steps + 1 if at_robot else 0
        self.ctx.bus.publish(self._key, self._state(point, at_robot, target))

    def focus(self, now: float, human: HeadPose, frame: MarkerFrame, parts: list[Vec3],
              targets: list[Vec3]) -> tuple[Vec3, int, float]:
        """Where the human looks this step, as (point, target or -1, angle): the
        line-of-sight source. Here the head's own line of sight (the paper's assumption); a
        subclass supplies another (an inferred one, actors/gaze/attention.py). ``targets``
        are ``parts`` then the robot's head."""
        f = gaze_focus(human.position, human.direction, targets, self.params.focus)
        x, y, z = f.point.tolist()
        return (x, y, z), f.target, f.angle

    def _parts(self, frame: MarkerFrame, now: float) -> list[Vec3]:
        """The scene markers seen so far, averaged over ``scene_smoothing_s``; rows never seen
        (or gone NaN) are left out (native/src/scene.rs)."""
        try:
            return self._scene.update(frame.positions, frame.valid, now)
        except (TypeError, ValueError) as exc:
            raise GazeInputError(f"{self.name}: {exc}") from None

    def _state(self, f: Vec3 | None, at_robot: bool, target: int) -> GazeMapState:
        ids, w, mu, sigma, w_r, strongest, recent_id, max_weight = self.map.snapshot()
        label = "robot" if at_robot else ("none" if target < 0 else "scene")
        if self._at_robot_steps >= self.params.map.nu:
            # [choice] a fixation on the robot makes the robot the most recent place (the
            # paper's map would hold it as a component): Mutual-Attention then stops
            # following an object the human is no longer attending to
            recent_id = ROBOT_PLACE
        return GazeMapState(self.now, ids, mu, sigma, w, w_r, strongest, recent_id,
                            max_weight, f, label)  # type: ignore[arg-type]


SPEECH_INPUTS = ("scenario", "sound", "annotation")


@dataclasses.dataclass(frozen=True, slots=True)
class SpeakingParams:
    #: "spectral": a voice-activity detector on the speech band (the default: on speech
    #: made with espeak-ng and mixed with noise it agrees with the known intervals better,
    #: see docs/decisions/0150); "power": speech when the sound's power exceeds a threshold
    #: (the paper's simulation)
    detector: str = "spectral"
    #: what the percept follows: "scenario" (what the scenario says: its utterance
    #: annotations, ``sensor/utterance``, when it declares them its speech source, else the
    #: sound), "sound" (the detector only) or "annotation" (the annotations only)
    source: str = "scenario"
    power: PowerSpeechParams = dataclasses.field(default_factory=PowerSpeechParams)
    spectral: SpectralSpeechParams = dataclasses.field(default_factory=SpectralSpeechParams)

    def __post_init__(self) -> None:
        if self.detector not in ("power", "spectral"):
            raise ValueError(f"detector must be 'power' or 'spectral', got {self.detector!r}")
        if self.source not in SPEECH_INPUTS:
            raise ValueError(f"source must be one of {SPEECH_INPUTS}, got {self.source!r}")


class Speaking(Process):
    """Whether the human is speaking, and for how long."""

    Params: ClassVar[type[Any]] = SpeakingParams
    base_rate_hz: ClassVar[float] = 50.0
    # the sound, or the speech annotation of a recording that has no sound (``source``)
    input_ports: ClassVar[tuple[InputPort, ...]] = (optional(SOUND), optional(UTTERANCE))
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (SPEAKING,)

    async def on_start(self) -> None:
        self._blocks = self.stream(SOUND, maxsize=64)
        self._notes = self.stream(UTTERANCE, maxsize=64)
        self._detector: PowerSpeechDetector | SpectralSpeechDetector | None = None
        self._key = self.key(SPEAKING)
        self._since: float | None = None  # start of the annotated utterance in progress

    async def step(self) -> None:
        source: str = self.params.source
        notes = self._notes.drain() if source != "sound" else []
        if notes or source == "annotation":
            self._blocks.drain()
            self._annotated(notes)
            return
        blocks = self._blocks.drain()
        if not blocks:
            return
        det = self._detector or self._make(blocks[0].rate_hz)
        speaking = False
        for b in blocks:
            speaking = det.update(b.samples, b.stamp)
        self.ctx.bus.publish(self._key, Flag(self.now, speaking, det.speaking_duration(self.now)))

    def _annotated(self, notes: list[Utterance]) -> None:
        if not notes:
            return
        for n in notes:
            if n.speaking and self._since is None:
                self._since = n.stamp
            elif not n.speaking:
                self._since = None
        held = 0.0 if self._since is None else self.now - self._since
        self.ctx.bus.publish(self._key, Flag(self.now, self._since is not None, held))

    def _make(self, rate_hz: float) -> PowerSpeechDetector | SpectralSpeechDetector:
        p: SpeakingParams = self.params
        if p.detector == "power":
            self._detector = PowerSpeechDetector(dataclasses.replace(p.power, sample_rate=rate_hz))
        else:
            self._detector = SpectralSpeechDetector(
                dataclasses.replace(p.spectral, sample_rate=rate_hz))
        return self._detector


@dataclasses.dataclass(frozen=True, slots=True)
class ConfirmingParams:
    #: "oracle": the scenario's annotation (the paper); "nod": a nod detector on head pitch
    detector: str = "oracle"
    nod: NodParams = dataclasses.field(default_factory=NodParams)

    def __post_init__(self) -> None:
        if self.detector not in ("oracle", "nod"):
            raise ValueError(f"detector must be 'oracle' or 'nod', got {self.detector!r}")


class Confirming(Process):
    """Whether the human is making a confirming action."""

    Params: ClassVar[type[Any]] = ConfirmingParams
    base_rate_hz: ClassVar[float] = 25.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (CONFIRMING_NOTE, HUMAN_HEAD)
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (CONFIRMING,)

    @classmethod
    def ports(cls, params: Any) -> tuple[tuple[InputPort, ...], tuple[Topic[Any], ...]]:
        # the annotation (the oracle) or the head's pitch (nods): the other may be missing
        nod = params is not None and params.detector == "nod"
        return ((optional(CONFIRMING_NOTE), HUMAN_HEAD) if nod else
                (CONFIRMING_NOTE, optional(HUMAN_HEAD))), cls.output_ports

    async def on_start(self) -> None:
        p: ConfirmingParams = self.params
        self._note = self.slot(CONFIRMING_NOTE)
        self._head = self.slot(HUMAN_HEAD)
        self._nod = NodDetector(p.nod) if p.detector == "nod" else None
        self._since: float | None = None
        self._key = self.key(CONFIRMING)

    async def step(self) -> None:
        value = self._nodding() if self._nod is not None else self._annotated()
        if value and self._since is None:
            self._since = self.now
        elif not value:
            self._since = None
        held = 0.0 if self._since is None else self.now - self._since
        self.ctx.bus.publish(self._key, Flag(self.now, value, held))

    def _annotated(self) -> bool:
        note = self._note.value
        return bool(note is not None and note.confirming)

    def _nodding(self) -> bool:
        head = self._head.value
        assert self._nod is not None
        if head is None or not head.valid:
            return False
        # the pitch below the horizontal, as confirming.pitch_down defines it
        pitch = -math.asin(max(-1.0, min(1.0, head.direction[2])))
        return self._nod.update(pitch, self.now)
