"""Hand-off from zenoh's callback threads to the node's event loop.

Zenoh calls back on its own threads. Those callbacks only append to a bounded
queue and, when no wake-up is pending yet, schedule ONE drain on the loop: a
burst of a thousand samples costs one ``call_soon_threadsafe`` (a per-message
one caps near 86,000 msg/s here). The drain runs on the loop thread, where all
decoding and every handler call happen, in priority order (reflex first).

On Linux the wake-up is an eventfd the loop watches rather than
``call_soon_threadsafe``: one ``write`` from the callback thread and one ``read`` on
the loop instead of a handle, a socket ``send`` and the loop's two ``recv`` of its
self-pipe; at 460 Hz, where each sample is its own burst, that is measured CPU
(see ``bench``).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol

from eica_async import QoS, get_logger

from .settings import HandoffSizes

log = get_logger(__name__)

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
        self._efd: int | None = None

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        efd = _eventfd()
        if efd is None:
            return
        try:
            loop.add_reader(efd, self._on_wake)
        except NotImplementedError:  # a loop without readers: call_soon_threadsafe it is
            os.close(efd)
            return
        self._efd = efd
        # Closed only with this object: a callback still running on zenoh's thread
        # holds it (through its inbox), so it never writes to a closed, reused fd.
        weakref.finalize(self, os.close, efd)

    def unbind(self) -> None:
        loop, self._loop = self._loop, None
        if loop is not None and self._efd is not None and not loop.is_closed():
            loop.remove_reader(self._efd)
        for inbox in self._order:
            inbox.items.clear()

    def wake(self) -> None:
        """Called by a foreign thread after an append found no drain pending."""
        loop = self._loop
        if loop is None:
            return
        self.pending = True
        efd = self._efd
        try:
            if efd is not None:
                os.eventfd_write(efd, 1)
            else:
                loop.call_soon_threadsafe(self.drain)
        except (RuntimeError, OSError):  # the loop closed under us: nothing to deliver to
            self.pending = False

    def _on_wake(self) -> None:
        if self._efd is not None:
            with contextlib.suppress(BlockingIOError):  # already read by an earlier wake
                os.eventfd_read(self._efd)
        self.drain()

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


def _eventfd() -> int | None:
    """A non-blocking eventfd, or None where the platform has none."""
    make = getattr(os, "eventfd", None)
    if make is None:
        return None
    try:
        fd: int = make(0, os.EFD_NONBLOCK | os.EFD_CLOEXEC)
    except OSError:
        return None
    return fd
