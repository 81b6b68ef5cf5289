"""The in-process transport: synchronous delivery on the loop thread.

Delivery is a function call, so a swarm in one process is deterministic and
fast. With ``roundtrip=True`` every message is encoded and decoded on the way,
exactly as it would be between processes (tests run whole swarms like that).
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from typing import Any, ClassVar

from eica_async import (
    ClosedError,
    Codec,
    CodecError,
    Message,
    QoS,
    Transport,
    TransportStats,
    get_logger,
)
from eica_async.lowlevel import Handler, PresenceHandler, intersects

log = get_logger("eica.transport.inproc")


class _Sub:
    __slots__ = ("_owner", "handler", "keyexpr")

    def __init__(self, owner: InProcTransport, keyexpr: str, handler: Handler) -> None:
        self._owner, self.keyexpr, self.handler = owner, keyexpr, handler

    def close(self) -> None:
        self._owner._remove(self)


class _Presence:
    def __init__(self, owner: InProcTransport, name: str) -> None:
        self._owner, self.name = owner, name

    def close(self) -> None:
        self._owner._vanish(self.name)


class _Watch:
    def __init__(self, owner: InProcTransport, keyexpr: str, handler: PresenceHandler) -> None:
        self._owner, self.keyexpr, self.handler = owner, keyexpr, handler

    def close(self) -> None:
        if self in self._owner._watches:
            self._owner._watches.remove(self)


@dataclasses.dataclass(frozen=True, slots=True)
class InProcSettings:
    """One process: delivery is a function call on the loop thread."""

    #: encode and decode every message, as between processes
    roundtrip: bool = False


class InProcTransport(Transport):
    # the transport of a config that names none (and of a virtual run of a multi-group one)
    default: ClassVar[bool] = True
    Settings: ClassVar[type | None] = InProcSettings
    # delivery takes no QoS, so a Bus calls publish with none (``Bus.publish``)
    ignores_qos: ClassVar[bool] = True

    @classmethod
    def from_settings(cls, settings: Any, codec: Codec) -> InProcTransport:
        return cls(codec, roundtrip=settings.roundtrip)

    @classmethod
    def stand_in_settings(cls) -> InProcSettings:
        # standing in for a transport between processes: encode as it would
        return InProcSettings(roundtrip=True)

    def __init__(self, codec: Codec | None = None, roundtrip: bool = False) -> None:
        self.codec = codec or Codec()
        self.roundtrip = roundtrip
        self.stats = TransportStats()
        self._subs: list[_Sub] = []
        # key -> the matching subscriptions' handlers, cached (cleared when they change)
        self._routes: dict[str, tuple[Handler, ...]] = {}
        self._alive: defaultdict[str, int] = defaultdict(int)
        self._watches: list[_Watch] = []
        self._closed = False

    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        try:
            route = self._routes[key]
        except KeyError:
            route = self._route(key)
        stats = self.stats
        stats.published += 1
        if self.roundtrip and route:  # nobody listening: nothing to encode
            decoded = self._roundtrip(msg)
            if decoded is None:
                return
            msg = decoded
        for handler in route:
            handler(key, msg)
        stats.delivered += len(route)

    def _route(self, key: str) -> tuple[Handler, ...]:
        """The handlers of the subscriptions matching ``key``, kept until they change."""
        if self._closed:  # closing clears the routes, so a closed transport comes here
            raise ClosedError("transport closed")
        route = self._routes[key] = tuple(
            s.handler for s in self._subs if intersects(s.keyexpr, key))
        return route

    def publish_bytes(self, key: str, payload: bytes) -> None:
        """Deliver a raw payload as a foreign publisher would (tests, recorders)."""
        try:
            msg = self.codec.decode(payload)
        except CodecError as exc:
            self.stats.rejected += 1
            log.warning("rejected payload", key=key, error=str(exc))
            return
        self.publish(key, msg)

    def _roundtrip(self, msg: Message) -> Message | None:
        try:
            return self.codec.decode(self.codec.encode(msg))
        except CodecError as exc:
            self.stats.rejected += 1
            log.warning("rejected message", type=type(msg).__name__, error=str(exc))
            return None

    def subscribe(self, keyexpr: str, handler: Handler) -> _Sub:
        if self._closed:
            raise ClosedError("transport closed")
        sub = _Sub(self, keyexpr, handler)
        self._subs.append(sub)
        self._routes.clear()
        return sub

    def _remove(self, sub: _Sub) -> None:
        if sub in self._subs:
            self._subs.remove(sub)
            self._routes.clear()

    def declare_presence(self, name: str) -> _Presence:
        self._alive[name] += 1
        if self._alive[name] == 1:
            self._notify(name, True)
        return _Presence(self, name)

    def _vanish(self, name: str) -> None:
        if self._alive.get(name, 0) <= 0:
            return
        self._alive[name] -= 1
        if self._alive[name] == 0:
            del self._alive[name]
            self._notify(name, False)

    def _notify(self, name: str, alive: bool) -> None:
        for w in list(self._watches):
            if intersects(w.keyexpr, name):
                try:
                    w.handler(name, alive)
                except Exception as exc:  # one watcher's bug must not break the announcer
                    self.stats.rejected += 1
                    log.error("presence handler failed", name=name, error=repr(exc))

    def watch_presence(self, keyexpr: str, handler: PresenceHandler) -> _Watch:
        watch = _Watch(self, keyexpr, handler)
        self._watches.append(watch)
        for name in self.peers(keyexpr):
            handler(name, True)
        return watch

    def peers(self, keyexpr: str) -> set[str]:
        return {n for n in self._alive if intersects(keyexpr, n)}

    async def aclose(self) -> None:
        self._closed = True
        self._subs.clear()
        self._routes.clear()
        self._watches.clear()
