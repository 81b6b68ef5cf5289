"""The hand-off on its own: a foreign thread appends and wakes, the loop drains (no zenoh)."""

from __future__ import annotations

import asyncio
import os
import threading
from typing import Any

import pytest

from eica_async import QoS
from transports.zenoh import handoff
from transports.zenoh.handoff import Handoff
from transports.zenoh.settings import HandoffSizes


class _Target:
    def __init__(self, expected: int) -> None:
        self.got: list[Any] = []
        self.expected = expected
        self.done = asyncio.Event()

    def deliver(self, key: str, payload: Any) -> None:
        self.got.append(payload)
        if len(self.got) == self.expected:
            self.done.set()


def _burst(h: Handoff, target: _Target, n: int) -> None:
    """What a zenoh callback does: append, and wake only when no drain is pending."""
    items = h.inboxes[QoS.SENSOR].items
    for i in range(n):
        items.append((target, "k", i))
        if not h.pending:
            h.wake()


async def _run_burst(h: Handoff, n: int) -> _Target:
    target = _Target(n)
    h.bind(asyncio.get_running_loop())
    try:
        thread = threading.Thread(target=_burst, args=(h, target, n))
        thread.start()
        await asyncio.wait_for(target.done.wait(), 30)  # generous: a loaded machine
        thread.join(30)
    finally:
        h.unbind()
    return target


@pytest.mark.parametrize("eventfd", [True, False])
def test_a_burst_from_another_thread_is_delivered_in_order(
        eventfd: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    if not eventfd:  # the call_soon_threadsafe path (platforms without eventfd)
        monkeypatch.setattr(handoff, "_eventfd", lambda: None)
    h = Handoff(HandoffSizes(), batch=64)
    target = asyncio.run(_run_burst(h, 1000))
    assert target.got == list(range(1000))
    # Coalesced: a wake-up per drain that found work, far fewer than one per message.
    assert 1 <= h.wakeups < 1000
    assert (h._efd is not None) == (eventfd and hasattr(os, "eventfd"))


def test_after_unbind_a_late_wake_is_a_no_op_and_the_loop_no_longer_watches() -> None:
    h = Handoff(HandoffSizes(), batch=64)

    async def main() -> None:
        loop = asyncio.get_running_loop()
        h.bind(loop)
        efd = h._efd
        h.unbind()
        h.wake()  # a callback still running on zenoh's thread as the transport closed
        assert not h.pending
        if efd is not None:
            assert not loop.remove_reader(efd)  # already removed by unbind

    asyncio.run(main())
