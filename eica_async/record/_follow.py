"""Time across processes: a replay source publishes its time line, nodes follow it.

Like ROS 2's ``/clock``: the source publishes ``ClockTick(time, speed)`` on
``eica/<robot>/clock/replay`` (control priority); a node started with
``eica node --follow-clock`` runs on a ``FollowedClock`` that jumps to each
tick and extrapolates in between at the tick's speed factor. The followed
time never runs backwards: a tick older than the extrapolation (network
jitter) only holds it, and is counted. See docs/deployment.md for what this
does and does not make deterministic.
"""

from __future__ import annotations

import math

import anyio

from .._core.bus import Bus
from .._core.clock import Clock, FollowedClock
from .._core.messages import ClockTick, Message
from .._core.topics import Category
from .._core.transport import Subscription

CLOCK_NAME = "replay"


class ClockFollower:
    """Feeds ``ClockTick`` messages into a ``FollowedClock``."""

    def __init__(self, clock: FollowedClock, bus: Bus) -> None:
        self.clock = clock
        self.ticks = 0
        self.behind = 0      # ticks older than the extrapolated time (held, not followed back)
        self.rejected = 0    # non-finite time, non-positive speed
        self.started = anyio.Event()
        self._sub: Subscription = bus.transport.subscribe(
            bus.key(Category.CLOCK, CLOCK_NAME), self._on_tick)

    def _on_tick(self, _key: str, msg: Message) -> None:
        if not isinstance(msg, ClockTick):
            return
        if not (math.isfinite(msg.time) and math.isfinite(msg.speed) and msg.speed > 0):
            self.rejected += 1
            return
        clock = self.clock
        if self.ticks and msg.time < clock.now():
            self.behind += 1
            clock.follow(clock.now())
        else:
            clock.follow(msg.time)
        clock.speed = msg.speed
        self.ticks += 1
        self.started.set()

    def close(self) -> None:
        self._sub.close()


async def publish_ticks(bus: Bus, clock: Clock, speed: float, period_s: float,
                        count: int | None = None) -> None:
    """Publish ``clock``'s time every ``period_s`` of *its* time (``count`` ticks, or forever)."""
    key = bus.key(Category.CLOCK, CLOCK_NAME)
    sent = 0
    next_t = clock.now()
    while count is None or sent < count:
        bus.publish(key, ClockTick(clock.now(), speed))
        sent += 1
        next_t += period_s
        await clock.sleep_until(next_t)
