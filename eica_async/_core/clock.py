"""One clock per node, injected into every actor.

Actors ask the clock for the time and the scheduler for their next tick; they
never read ``time.time()`` or ``time.monotonic()`` themselves, so the same code
runs in real time and in virtual time.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod

import anyio


class Clock(ABC):
    virtual: bool = False
    #: ``now()`` is a session's own time line, from 0 (virtual time, replay time): taps keep
    #: its times as they are instead of counting from their own start
    zero_based: bool = False

    @abstractmethod
    def now(self) -> float:
        """Seconds on this node's time line (monotonic, arbitrary origin)."""

    @abstractmethod
    async def sleep_until(self, deadline: float) -> None:
        """Return once ``now() >= deadline``."""

    def to_real(self, dt: float) -> float:
        """How many real seconds ``dt`` of this clock's time last."""
        return dt


class RealClock(Clock):
    """Seconds since ``origin`` (a wall-clock instant), never stepping backwards.

    Precise sleeps need the node's loop (``runner``). ``now()`` is the wall clock read
    once at start, less the origin, plus the monotonic time since: with one origin
    (``eica launch`` hands its own start to every node) processes, and with NTP
    machines, agree on the time to within clock sync, as action stamps and time-to-live
    checks across processes need, while a wall-clock step (NTP slew, a manual change)
    never makes a running node's time jump. Without an origin, time starts at 0.
    """

    def __init__(self, origin: float | None = None) -> None:
        wall0, self._mono0 = wall_and_monotonic()
        self._start = 0.0 if origin is None else wall0 - origin

    def now(self) -> float:
        return self._start + (time.monotonic() - self._mono0)

    async def sleep_until(self, deadline: float) -> None:
        delay = deadline - self.now()
        if delay > 0:
            await anyio.sleep(delay)


def wall_and_monotonic(tries: int = 5) -> tuple[float, float]:
    """The wall clock and the monotonic clock read at (nearly) the same instant.

    Read one after the other, a process preempted between the two reads (a loaded
    machine: milliseconds) would carry that gap as an offset against every other node of
    its launch for its whole run; the wall reading bracketed by the tightest pair of
    monotonic ones, over a few tries, is off by well under a microsecond."""
    best: tuple[float, float, float] | None = None
    for _ in range(tries):
        before = time.monotonic()
        wall = time.time()
        after = time.monotonic()
        if best is None or after - before < best[0]:
            best = (after - before, wall, (before + after) / 2)
    assert best is not None
    return best[1], best[2]


class VirtualClock(Clock):
    """Time that only moves when the virtual scheduler moves it."""

    virtual = True
    zero_based = True

    def __init__(self, start: float = 0.0) -> None:
        self._now = start

    def now(self) -> float:
        return self._now

    def advance_to(self, t: float) -> None:
        if t > self._now:
            self._now = t

    async def sleep_until(self, deadline: float) -> None:
        # Outside the scheduler nothing moves virtual time, so waiting here
        # would wait forever; actors get their ticks from the scheduler instead.
        if deadline > self._now:
            raise RuntimeError("sleep_until on a virtual clock: use the scheduler's ticks")


class FollowedClock(Clock):
    """Real-time pacing of an external time line (replay over zenoh, like ROS 2's /clock).

    ``now()`` is the last published replay time plus the real time elapsed since
    it arrived, times the speed factor; sleeps are real sleeps scaled by 1/speed.
    """

    zero_based = True

    def __init__(self, speed: float = 1.0) -> None:
        if speed <= 0:
            raise ValueError("speed must be positive")
        self.speed = speed
        self._base = 0.0
        self._at = time.monotonic()

    def to_real(self, dt: float) -> float:
        return dt / self.speed

    def follow(self, replay_time: float) -> None:
        self._base, self._at = replay_time, time.monotonic()

    def now(self) -> float:
        return self._base + (time.monotonic() - self._at) * self.speed

    async def sleep_until(self, deadline: float) -> None:
        delay = (deadline - self.now()) / self.speed
        if delay > 0:
            await anyio.sleep(delay)
