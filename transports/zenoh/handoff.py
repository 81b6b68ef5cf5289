"""Hand-off from zenoh's callback threads to the node's event loop.

Zenoh calls back on its own threads. Those callbacks only append to a bounded
queue and, when no wake-up is pending yet, schedule ONE drain on the loop: a
burst of a thousand samples costs one ``call_soon_threadsafe`` (a per-message
one caps near 86,000 msg/s here). The drain runs on the loop thread, where all
decoding and every handler call happen, in priority order (reflex first).
"""

from __future__ import annotations

import asyncio
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

import structlog

from eica_async.topics import QoS

from .settings import HandoffSizes

log = structlog.get_logger(__name__)

# Drained first to last: presence changes, then traffic by priority.
DRAIN_ORDER = (QoS.REFLEX, QoS.CONTROL, QoS.DEFAULT, QoS.SENSOR)


class Target(Protocol):
    def deliver(self, key: str, payload: Any) -> None: ...


Item = tuple[Target, str, Any]


class Inbox:
    """One bounded queue; ``put`` is the only method foreign threads call."""

    __slots__ = ("capacity", "handoff", "items", "qos")

    def __init__(self, handoff: Handoff, qos: QoS | None, capacity: int) -> None:
        self.handoff, self.qos, self.capacity = handoff, qos, capacity
        self.items: deque[Item] = deque()


class Handoff:
    """Inboxes per QoS class plus the coalesced wake-up of the loop."""

    def __init__(self, sizes: HandoffSizes, batch: int) -> None:
        self.presence = Inbox(self, None, max(sizes.control, 1024))
        self.inboxes = {q: Inbox(self, q, sizes.of(q)) for q in DRAIN_ORDER}
        self._order = (self.presence, *(self.inboxes[q] for q in DRAIN_ORDER))
        self._queues = tuple(inbox.items for inbox in self._order)
        self.batch = batch
        # Read and written under the GIL by both sides; a lost race costs at
        # most one spare drain, never a missed one (the drain clears it first).
        self.pending = False
        self.dirty = False  # a callback moved a counter; the drain publishes the totals
        self.on_counts: Callable[[], None] = _nothing
        self.wakeups = 0
        self.handler_errors = 0
        self._loop: asyncio.AbstractEventLoop | None = None

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    def unbind(self) -> None:
        self._loop = None
        for inbox in self._order:
            inbox.items.clear()

    def wake(self) -> None:
        """Called by a foreign thread after an append found no drain pending."""
        loop = self._loop
        if loop is None:
            return
        self.pending = True
        try:
            loop.call_soon_threadsafe(self.drain)
        except RuntimeError:  # the loop closed under us: nothing left to deliver to
            self.pending = False

    def drain(self) -> None:
        """Deliver up to ``batch`` queued items, on the loop thread."""
        self.pending = False
        self.wakeups += 1
        budget = self.batch
        for items in self._queues:
            if not items:  # most drains find one queue non-empty: skip the rest cheaply
                continue
            popleft = items.popleft
            while items and budget:
                target, key, payload = popleft()
                budget -= 1
                try:
                    target.deliver(key, payload)
                except Exception:  # a handler's bug must not stall the transport
                    self.handler_errors += 1
                    log.exception("handler failed", key=key)
        if self.dirty:
            self.dirty = False
            self.on_counts()
        if budget == 0 and self._loop is not None and any(self._queues):
            # More than a batch queued: yield to other loop work, then go on.
            self.pending = True
            self._loop.call_soon(self.drain)


def _nothing() -> None:
    pass
