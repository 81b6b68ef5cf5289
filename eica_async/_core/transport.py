"""The Transport interface that ``transports/`` implement (in-process, zenoh).

A transport moves messages between nodes. Handlers it calls always run on the
node's event-loop thread, one at a time, so the delivery styles built on top
(streams and latest-value slots, in ``bus``) need no locks; a transport whose
library calls back on foreign threads hands samples over itself.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Protocol

from .messages import Message
from .topics import QoS

Handler = Callable[[str, Message], None]
PresenceHandler = Callable[[str, bool], None]


class Subscription(Protocol):
    def close(self) -> None: ...


@dataclasses.dataclass(slots=True)
class TransportStats:
    """Counters every transport keeps; ``eica status`` shows them."""

    published: int = 0
    delivered: int = 0
    rejected: int = 0       # payloads that failed to decode
    dropped: int = 0        # sensor traffic dropped under congestion
    handoff_overflow: int = 0


class Transport(ABC):
    stats: TransportStats

    async def start(self) -> None:  # noqa: B027 (optional hook, not abstract)
        """Bind to the running event loop; called once before use."""

    @abstractmethod
    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        """Send without waiting; never blocks the event loop."""

    @abstractmethod
    def subscribe(self, keyexpr: str, handler: Handler) -> Subscription:
        """Call ``handler(key, msg)`` for every message on keys matching ``keyexpr``."""

    @abstractmethod
    def declare_presence(self, name: str) -> Subscription:
        """Announce that ``name`` (a key) is alive until the returned token is closed."""

    @abstractmethod
    def watch_presence(self, keyexpr: str, handler: PresenceHandler) -> Subscription:
        """Call ``handler(name, alive)`` when presences under ``keyexpr`` appear or vanish."""

    @abstractmethod
    def peers(self, keyexpr: str) -> set[str]:
        """The presences under ``keyexpr`` known to be alive now."""

    @abstractmethod
    async def aclose(self) -> None:
        """Release everything; further use raises ``ClosedError``."""
