"""The scenario player: a recorded (or synthetic) explanation, played into the bus.

It stands where the motion-capture system, the microphone and the annotator
stand in a live setup: markers at the scenario's own rate (460 Hz), the sound
channel in 20 ms blocks, the confirming annotation, and the head's marker
layout (the rigid-body definition a mocap system is calibrated with). It is a
replay source: ``eica replay`` stands in for it with the recorded inputs.

Two inputs depend on what the scenario holds (an imported recording says which):

- speech: a scenario whose ``speech_source`` is "annotation" (a recording without usable
  sound) sends its utterance intervals as ``sensor/utterance`` every sound block instead of
  the sound channel; Speaking then reports them (``perception.Speaking``). Never silence
  in place of a sound that is not there.
- a head-pose track (a face tracker's export) is sent as ``sensor/head_pose`` at the
  tracker's own times; Human-Head then uses it instead of fitting the head markers.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math
from typing import Any, ClassVar

import numpy as np

from actors.scenario import Scenario, builtin_scenario, noisy_copy, read_scenario
from actors.scenario.generator import generate_for_seed
from eica_async import ArraySample, ConfigError, FileOrName, Process, Topic

from .messages import Annotation, HeadPose, MarkerFrame, SoundBlock, Utterance
from .topics import CONFIRMING_NOTE, HEAD_LAYOUT, MARKERS, SOUND, TRACKED_HEAD, UTTERANCE

DEFAULT_SOURCE = FileOrName("builtin:1")


@dataclasses.dataclass(frozen=True, slots=True)
class PlayerParams:
    #: "builtin:K" (1..6), "seed:N" (a synthetic explainer from seed N), or an MCAP file
    #: (a relative path is read from the config's folder)
    source: FileOrName = DEFAULT_SOURCE
    #: error level of added marker noise (0 = the scenario as it is), and its seed
    noise_level: float = 0.0
    noise_seed: int = 0
    sound_block_s: float = 0.02
    annotation_period_s: float = 0.1
    layout_period_s: float = 1.0
    #: a Scenario object handed in directly (evaluation, tests); overrides ``source``
    scenario: Any = None


@functools.lru_cache(maxsize=8)
def load_source(source: str) -> Scenario:
    """The scenario a ``source`` string names (cached: a worker plays it many times)."""
    kind, _, arg = source.partition(":")
    if kind == "builtin":
        return builtin_scenario(int(arg) - 1)
    if kind == "seed":
        return generate_for_seed(int(arg))
    return read_scenario(source)


class ScenarioPlayer(Process):
    Params: ClassVar[type[Any]] = PlayerParams
    base_rate_hz: ClassVar[float] = 460.0
    replay_source: ClassVar[bool] = True
    #: its step publishes a frame for each tick ``due_ticks`` lists (decision 0223)
    one_step_per_slot: ClassVar[bool] = True
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (
        MARKERS, SOUND, CONFIRMING_NOTE, HEAD_LAYOUT, UTTERANCE, TRACKED_HEAD)

    @classmethod
    def check_params(cls, params: Any, registry: Any, file: str, path: str) -> None:
        if params.source.startswith("/"):  # a file, found and made absolute at load
            return
        kind, colon, arg = params.source.partition(":")
        if colon and (kind not in ("builtin", "seed") or not arg.isdigit()):
            raise ConfigError(file, f"{path}.source", "builtin:K, seed:N or a scenario file",
                              params.source)

    async def on_start(self) -> None:
        p: PlayerParams = self.params
        s = p.scenario if p.scenario is not None else load_source(p.source)
        if p.noise_level > 0:
            s = noisy_copy(s, p.noise_level, p.noise_seed)
        self.scenario: Scenario = s
        self._keys = {t.name: self.key(t) for t in self.output_ports}
        self._by_annotation = s.speech_source == "annotation"
        self._track = s.head_track
        self._track_next = 0
        self._sound_next = 0.0
        self._note_next = 0.0
        self._layout_next = 0.0
        self.frames = len(s.positions)
        self._markers_key = self._keys["markers"]
        self._rate, self._positions, self._valid = s.rate_hz, s.positions, s.valid
        self._last_tick = -math.inf
        # the confirming intervals' starts and ends, each sorted: at a time, confirming is
        # more starts than ends at or before it (``interval_mask``, looked up per sample)
        self._confirm_starts = sorted(s.confirming[:, 0].tolist())
        self._confirm_ends = sorted(s.confirming[:, 1].tolist())

    async def step(self) -> None:
        # Each tick served publishes what falls due at it, stamped with the tick's own time:
        # a late loop's skipped ticks (decision 0217) and the ticks of one timer slot served
        # by one step (0223) lose nothing. In virtual time the one tick is ``now``.
        due = self.ctx.due_ticks() or [self.ctx.clock.now()]
        publish = self.ctx.bus.publish
        rate, positions, valid, key = self._rate, self._positions, self._valid, self._markers_key
        for now in due:
            if now <= self._last_tick:  # served already (a step off the grid repeats it)
                continue
            i = math.floor(now * rate + 1e-9)
            if i >= self.frames:
                return
            publish(key, MarkerFrame(now, positions[i], valid[i]))
            self._last_tick = now
            if self._track is not None:
                self._publish_track(now)
            if now >= self._sound_next or now >= self._note_next or now >= self._layout_next:
                self._publish_blocks(now)

    def _publish_blocks(self, now: float) -> None:
        """The sound block, the annotation and the head layout whose time has come."""
        p: PlayerParams = self.params
        publish = self.ctx.bus.publish
        if now >= self._sound_next:
            self._publish_sound(now, p.sound_block_s)
        if now >= self._note_next:
            self._note_next += p.annotation_period_s
            confirming = (bisect.bisect_right(self._confirm_starts, now)
                          > bisect.bisect_right(self._confirm_ends, now))
            publish(self._keys["confirming"], Annotation(now, confirming))
        if now >= self._layout_next:
            self._layout_next += p.layout_period_s
            publish(self._keys["head_layout"],
                    ArraySample(now, self.scenario.scene.head_layout))

    def _publish_track(self, now: float) -> None:
        track, k = self._track, self._track_next
        assert track is not None
        n = len(track.times)
        while k < n and track.times[k] <= now + 1e-9:
            x, y, z = track.position[k].astype(np.float64).tolist()
            u, v, w = track.direction[k].astype(np.float64).tolist()
            self.ctx.bus.publish(self._keys["head_pose"],
                                 HeadPose(float(track.times[k]), (x, y, z), (u, v, w),
                                          bool(track.valid[k])))
            k += 1
        self._track_next = k

    def _publish_sound(self, now: float, block_s: float) -> None:
        if self._by_annotation:
            self._sound_next += block_s
            speaking = bool(self.scenario.speaking(np.array([now]))[0])
            self.ctx.bus.publish(self._keys["utterance"], Utterance(now, speaking))
            return
        sound = self.scenario.sound
        a = round(self._sound_next * sound.rate_hz)
        self._sound_next += block_s
        b = round(self._sound_next * sound.rate_hz)
        self.ctx.bus.publish(self._keys["sound"],
                             SoundBlock(now, sound.rate_hz, sound.samples[a:b]))
