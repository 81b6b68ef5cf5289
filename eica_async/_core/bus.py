"""Two delivery styles over any transport: streams and latest-value slots.

EICA processes "check their inputs" at their attentionality rate, so most
inputs are *slots*: the newest value, read when the actor steps. Where every
message matters (actions into the integrator, reflexes into the executer) a
*stream* keeps them in a bounded queue with an explicit, counted overflow policy.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from enum import Enum
from typing import Generic, TypeVar

from .messages import Message
from .topics import Category, QoS, key, qos_of
from .transport import Subscription, Transport

M = TypeVar("M", bound=Message)


class Overflow(Enum):
    DROP_OLDEST = "drop_oldest"  # keep the newest (sensor-like streams)
    DROP_NEWEST = "drop_newest"  # keep what is queued (command-like streams)


@dataclasses.dataclass(slots=True)
class StreamStats:
    received: int = 0
    dropped: int = 0
    wrong_type: int = 0


class Stream(Generic[M]):
    """A bounded queue of messages of one type; overflow is counted, never silent."""

    __slots__ = ("_keep_queued", "_queue", "maxsize", "msg_type", "on_push", "overflow",
                 "stats", "subscription")

    def __init__(self, msg_type: type[M], maxsize: int,
                 overflow: Overflow = Overflow.DROP_OLDEST,
                 on_push: Callable[[], None] | None = None) -> None:
        if maxsize < 1:
            raise ValueError("maxsize must be at least 1")
        self.msg_type, self.maxsize, self.overflow = msg_type, maxsize, overflow
        self._keep_queued = overflow is Overflow.DROP_NEWEST
        # DROP_OLDEST: a full deque with a maxlen lets its oldest go as the newest comes
        self._queue: deque[M] = deque(maxlen=None if self._keep_queued else maxsize)
        self.stats = StreamStats()
        self.on_push = on_push
        self.subscription: Subscription | None = None

    def push(self, _key: str, msg: Message) -> None:
        if not isinstance(msg, self.msg_type):
            self.stats.wrong_type += 1
            return
        self.stats.received += 1
        if len(self._queue) >= self.maxsize:
            self.stats.dropped += 1
            if self._keep_queued:
                return
        self._queue.append(msg)
        if self.on_push is not None:
            self.on_push()

    def receive_nowait(self) -> M | None:
        return self._queue.popleft() if self._queue else None

    def drain(self) -> list[M]:
        items = list(self._queue)
        self._queue.clear()
        return items

    def __len__(self) -> int:
        return len(self._queue)


class Slot(Generic[M]):
    """The latest message of one type on a key expression, and when it came."""

    __slots__ = ("count", "key", "msg_type", "subscription", "value", "wrong_type")

    def __init__(self, msg_type: type[M]) -> None:
        self.msg_type = msg_type
        self.value: M | None = None
        self.key = ""
        self.count = 0
        self.wrong_type = 0
        self.subscription: Subscription | None = None

    def push(self, key_str: str, msg: Message) -> None:
        if not isinstance(msg, self.msg_type):
            self.wrong_type += 1
            return
        self.value, self.key = msg, key_str
        self.count += 1


class _QoSByKey(dict[str, QoS]):
    """Each key's QoS, parsed from the key the first time it is asked for."""

    def __missing__(self, key_str: str) -> QoS:
        qos = self[key_str] = qos_of(key_str)
        return qos


class Bus:
    """A node's view of the transport, bound to one robot's key space."""

    #: ``publish(key, msg)``: the transport's own where delivery takes no QoS (a transport
    #: whose class says ``ignores_qos``, the in-process one), else with the key's QoS
    publish: Callable[[str, Message], None]

    def __init__(self, transport: Transport, robot: str) -> None:
        self.transport, self.robot = transport, robot
        self._qos = _QoSByKey()
        if transport.ignores_qos:
            self.publish = transport.publish
        else:
            self.publish = self._publish_with_qos
        self._keys: dict[tuple[str, str], str] = {}  # (category, name) -> key, built once

    def key(self, category: Category | str, name: str) -> str:
        k = self._keys.get((category, name))
        if k is None:
            k = self._keys[(category, name)] = key(self.robot, category, name)
        return k

    def _publish_with_qos(self, key_str: str, msg: Message) -> None:
        self.transport.publish(key_str, msg, self._qos[key_str])

    def stream(self, keyexpr: str, msg_type: type[M], maxsize: int = 256,
               overflow: Overflow = Overflow.DROP_OLDEST,
               on_push: Callable[[], None] | None = None) -> Stream[M]:
        stream = Stream(msg_type, maxsize, overflow, on_push)
        stream.subscription = self.transport.subscribe(keyexpr, stream.push)
        return stream

    def slot(self, keyexpr: str, msg_type: type[M]) -> Slot[M]:
        slot = Slot(msg_type)
        slot.subscription = self.transport.subscribe(keyexpr, slot.push)
        return slot
