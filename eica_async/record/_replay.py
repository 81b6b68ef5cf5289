"""Replay: recorded inputs into a fresh swarm, and what changed in its outputs.

The actors marked ``replay_source`` (sensor sources) are replaced by a replay
actor with the same name, group and rate, so in virtual time it steps at the
very instants, and in the very order among the other actors, as the source it
stands in for; at each step it publishes the recorded inputs that are due.
With the same config the outputs are then identical, byte for byte; with a
changed one ``diff`` says per topic where they part.
"""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from typing import TYPE_CHECKING, Any, ClassVar

from .._core.codec import Codec
from .._core.config import ActorSpec, SwarmConfig
from .._core.kinds import Process
from .._core.messages import Message
from .._core.topics import intersects
from ._closeness import difference

if TYPE_CHECKING:
    import numpy as np

    from .._core.registry import ComponentRegistry
    from ._recording import Entry  # only named in annotations: a node loads no MCAP code

REPLAY_KIND = "eica.replay"


@dataclasses.dataclass(frozen=True, slots=True)
class ReplayParams:
    #: (t_ns, key, message) in publish order
    messages: Any = ()


class ReplaySource(Process):
    Params: ClassVar[type[Any]] = ReplayParams

    async def on_start(self) -> None:
        messages: tuple[tuple[int, str, Message], ...] = tuple(self.params.messages)
        self._times = [t for t, _, _ in messages]
        self._queue = [(key, msg) for _, key, msg in messages]
        self._next = 0
        # looked up once: the source steps at the player's rate (460 Hz for the gaze swarm)
        self._now, self._publish = self.ctx.clock.now, self.ctx.bus.publish

    async def step(self) -> None:
        # what is due: up to the first message after now (times never decrease); a step
        # publishes one or two messages, so a walk beats a bisection of all of them
        i, times = self._next, self._times
        now_ns = round(self._now() * 1e9)
        if i == len(times) or times[i] > now_ns:
            return
        publish, queue, end = self._publish, self._queue, len(times)
        while True:
            key, msg = queue[i]
            publish(key, msg)
            i += 1
            if i == end or times[i] > now_ns:
                break
        self._next = i

    @property
    def done(self) -> bool:
        return self._next >= len(self._queue)


def input_patterns(config: SwarmConfig, categories: tuple[str, ...] = ("sensor",)) -> list[str]:
    return [f"eica/{config.swarm.robot}/{c}/**" for c in categories]


class InputKeys:
    """The keys that are replay inputs; each distinct key is matched once (a recording
    has a few dozen keys and tens of thousands of messages)."""

    def __init__(self, patterns: list[str]) -> None:
        self.patterns = tuple(patterns)
        self._seen: dict[str, bool] = {}

    def __contains__(self, key: object) -> bool:
        if not isinstance(key, str):
            return False
        hit = self._seen.get(key)
        if hit is None:
            hit = self._seen[key] = any(intersects(p, key) for p in self.patterns)
        return hit


def replay_config(config: SwarmConfig, registry: ComponentRegistry,
                  inputs: list[tuple[int, str, Message]]) -> SwarmConfig:
    """The config with every ``replay_source`` actor replaced by a replay actor."""
    actors, given = [], False
    for spec in config.actors:
        cls = registry.get(spec.kind)
        if cls is None or not getattr(cls, "replay_source", False):
            actors.append(spec)
            continue
        rate = spec.rate_hz or cls.base_rate_hz
        messages = () if given else tuple(inputs)
        given = True
        actors.append(ActorSpec(REPLAY_KIND, spec.name, spec.group, spec.attentionality,
                                spec.intentionality, rate, {"messages": messages}))
    if not given:
        raise LookupError("the config has no actor marked replay_source to replay into")
    return config.replace(actors=tuple(actors))


@dataclasses.dataclass(slots=True)
class TopicDiff:
    key: str
    recorded: int
    replayed: int
    differing: int
    first_divergence_s: float | None
    #: the largest float difference (``closeness.difference``) of the differing messages;
    #: None: they differ in more than floats (times, counts, other values)
    float_difference: float | None = 0.0
    max_angle_deg: float | None = None
    angle_series: list[tuple[float, float]] = dataclasses.field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["angle_series"] = [list(p) for p in self.angle_series[:2000]]
        return out


def diff(recorded: list[Entry], replayed: list[Entry], codec: Codec) -> list[TopicDiff]:
    by_rec, by_rep = _by_key(recorded), _by_key(replayed)
    out = []
    for key in sorted(set(by_rec) | set(by_rep)):
        a, b = by_rec.get(key, []), by_rep.get(key, [])
        pairs = list(zip(a, b, strict=False))
        differing = sum(1 for x, y in pairs if (x.t_ns, x.data) != (y.t_ns, y.data))
        differing += abs(len(a) - len(b))
        first = next(((min(x.t_ns, y.t_ns)) for x, y in pairs
                      if (x.t_ns, x.data) != (y.t_ns, y.data)), None)
        if first is None and len(a) != len(b):
            first = (a if len(a) > len(b) else b)[len(pairs)].t_ns
        d = TopicDiff(key, len(a), len(b), differing, None if first is None else first / 1e9)
        if differing:
            d.float_difference = _float_difference(a, b, pairs, codec)
            _angles(d, pairs, codec)
        out.append(d)
    return out


def _by_key(entries: list[Entry]) -> dict[str, list[Entry]]:
    out: dict[str, list[Entry]] = defaultdict(list)
    for e in entries:
        out[e.key].append(e)
    return out


def _float_difference(a: list[Entry], b: list[Entry], pairs: list[tuple[Entry, Entry]],
                      codec: Codec) -> float | None:
    if len(a) != len(b):
        return None
    worst = 0.0
    for x, y in pairs:
        if x.data == y.data and x.t_ns == y.t_ns:
            continue
        gap = difference(codec.decode(x.data), codec.decode(y.data)) \
            if x.t_ns == y.t_ns else None
        if gap is None:
            return None
        worst = max(worst, gap)
    return worst


def _angles(d: TopicDiff, pairs: list[tuple[Entry, Entry]], codec: Codec) -> None:
    """For head-like topics: the angle between recorded and replayed directions over time."""
    import numpy as np

    series = []
    for x, y in pairs:
        u, v = direction(codec.decode(x.data)), direction(codec.decode(y.data))
        if u is None or v is None:
            return
        cos = float(np.clip(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)), -1, 1))
        series.append((x.t_ns / 1e9, math.degrees(math.acos(cos))))
    if series:
        d.angle_series = series
        d.max_angle_deg = max(a for _, a in series)


def direction(msg: Message) -> np.ndarray | None:
    """A line of sight carried by a message: a ``direction`` field, or yaw/pitch in a command."""
    import numpy as np

    value = getattr(msg, "direction", None)
    if value is not None:
        arr = np.asarray(value, dtype=float)
        return arr if arr.shape == (3,) else None
    command = getattr(msg, "command", None)
    if isinstance(command, dict) and "yaw" in command and "pitch" in command:
        yaw, pitch = command["yaw"], command["pitch"]
        return np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw),
                         math.sin(pitch)])
    return None
