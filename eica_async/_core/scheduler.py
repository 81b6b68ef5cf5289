"""Two drivers for the same actors: virtual time and real time.

Virtual time is a discrete-event scheduler: one driver task pops the earliest
deadline from a heap, moves the clock there and awaits that actor's step. A
step that does not suspend costs a function call, so virtual runs go as fast
as the CPU allows (millions of steps per second, against about 130,000 for an
asyncio loop with a virtual clock measured here), and because one driver runs
steps in (deadline, insertion) order the same inputs give the same outputs.

Real time gives every actor its own anyio task that sleeps until its absolute
deadline or until something wakes it (an attentionality change, a message on a
waking stream), so an actor blocked in I/O holds up no one else. Under a timer
slack (``[scheduling] timer_slack_s``, decision 0217) the timed wake-ups are
rounded up onto a grid of slots, and one timer per slot wakes every actor due in
it, in deadline order: one loop wake-up for many actors' ticks. Wakes stay
immediate. An actor marked ``one_step_per_slot`` is stepped once a slot, at its last
tick in the slot, and serves the earlier ones in that step (``ctx.due_ticks``).
"""

from __future__ import annotations

import asyncio
import functools
import math
from abc import ABC, abstractmethod
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING

import anyio
import anyio.lowlevel

from .._native import DeadlineQueue
from .attention import slot_floor, slot_index, slot_of
from .clock import Clock, VirtualClock

if TYPE_CHECKING:
    from .supervision import Handle

#: one actor's step (``wrap_step`` wraps it: benchmarks time actors with it); its errors go
#: to the node's supervisor
StepFn = Callable[["Handle"], Awaitable[None]]
FailureFn = Callable[["Handle", Exception], Awaitable[None]]
_WAKE = -1
_YIELD_EVERY = 2048


def actor_step(h: Handle) -> Awaitable[None]:
    """The actor's own step: its coroutine, awaited by the driver itself (no frame between)."""
    return h.actor.step()


class Scheduler(ABC):
    def __init__(self, clock: Clock, failed: FailureFn) -> None:
        self.clock, self._failed = clock, failed
        self._step: StepFn = actor_step

    def wrap_step(self, wrapper: Callable[[StepFn], StepFn]) -> None:
        """Wrap the step function, before the node runs (benchmarks time actors with it)."""
        self._step = wrapper(self._step)

    async def _supervised(self, h: Handle) -> None:
        """One step; an error goes to the supervisor (restart, or escalation raised here)."""
        actor = h.actor
        try:
            await self._step(h)
        except Exception as exc:
            await self._failed(h, exc)
        else:
            actor.ticks += 1

    @abstractmethod
    def reschedule(self, h: Handle) -> None:
        """The handle's attentionality changed: serve its new deadline."""

    @abstractmethod
    def wake(self, h: Handle) -> None:
        """Step ``h`` as soon as possible, off its grid."""

    @abstractmethod
    async def drive(self, h: Handle) -> None:
        """Run in the actor's own task until the actor is dropped or the node stops."""

    async def _periodic(self, h: Handle, deadline: float, slack: float = 0.0) -> None:
        t = h.ticking
        generation = t.generation
        t.last_tick = deadline
        await self._supervised(h)
        if t.generation == generation:  # a change during the step already rescheduled
            if slack:  # late only past a slot that has gone by; this slot's ticks are due
                t.after_step(deadline, slot_floor(self.clock.now(), slack),
                             slot_of(deadline, slack))
            else:
                t.after_step(deadline, self.clock.now())
        else:
            t.ticks += 1


class VirtualScheduler(Scheduler):
    """Steps in (deadline, insertion) order, from a native queue of ``(deadline, generation
    or _WAKE, handle)`` (``_native.DeadlineQueue``): its pop and push are one call each where
    a heap of deadlines, a dict of buckets and their float hashes took a dozen steps."""

    def __init__(self, clock: VirtualClock, failed: FailureFn) -> None:
        super().__init__(clock, failed)
        self.vclock = clock
        self._queue = DeadlineQueue()
        self.steps = 0
        #: work queued by control messages (runtime creation) that must start before the next step
        self.pending: list[object] = []
        self.start_pending: Callable[[], Awaitable[None]] | None = None
        #: set by the node when an actor ended the run: ``run`` returns after the step
        self.stopped = False

    def reschedule(self, h: Handle) -> None:
        if h.ticking.period() is not None:
            self._queue.push(h.ticking.next_deadline, h.ticking.generation, h)

    def wake(self, h: Handle) -> None:
        if not h.wake_pending:
            h.wake_pending = True
            self._queue.push(self.vclock._now, _WAKE, h)

    async def drive(self, h: Handle) -> None:
        self.reschedule(h)
        await h.dropped.wait()

    async def run(self, until: float = math.inf) -> None:
        """Serve deadlines before ``until`` (virtual seconds); returns when none is left."""
        queue, clock = self._queue, self.vclock
        pop, push = queue.pop, queue.push
        step = self._step
        steps = self.steps
        try:
            while queue and not self.stopped:
                if self.pending and self.start_pending is not None:
                    await self.start_pending()
                when, gen, h = pop()
                t = h.ticking
                periodic = gen != _WAKE
                if h.is_dropped or (periodic and gen != t.generation):
                    continue
                if when >= until:  # [start, until): a run of S seconds serves S * rate ticks
                    queue.push_first(when, gen, h)  # first again at its deadline
                    break
                clock._now = when
                if periodic or h.wake_pending:  # a periodic step serves a pending wake too
                    h.wake_pending = False
                    if periodic:
                        t.last_tick = when
                    # the supervised step, inline: one coroutine frame per step, the actor's
                    actor = h.actor
                    try:
                        await step(h)
                    except Exception as exc:
                        await self._failed(h, exc)
                    else:
                        actor.ticks += 1
                    if periodic:
                        if t.generation != gen:  # a change in the step rescheduled it
                            t.ticks += 1
                        elif (nxt := t.after_step(when, clock._now)) is not None:
                            push(nxt, gen, h)
                steps += 1
                if not steps & (_YIELD_EVERY - 1):
                    self.steps = steps
                    await anyio.lowlevel.checkpoint()  # let signal handlers and hand-offs run
        finally:
            self.steps = steps
        if not self.stopped:
            clock.advance_to(until if math.isfinite(until) else clock.now())


class RealScheduler(Scheduler):
    def __init__(self, clock: Clock, failed: FailureFn, slack: float = 0.0) -> None:
        super().__init__(clock, failed)
        #: timer slack (s): timed wake-ups are rounded up onto this grid (0: exact)
        self.slack = slack
        #: slot index -> the waits it ends, one per actor (a poked wait's next replaces it,
        #: so an actor woken often leaves no trail): (deadline, insertion, future)
        self._slots: dict[int, dict[Handle, tuple[float, int, asyncio.Future[None]]]] = {}
        self._seq = 0
        #: slot timers that fired (a figure for ``eica bench``)
        self.slot_wakeups = 0

    def reschedule(self, h: Handle) -> None:
        h.poke()

    def wake(self, h: Handle) -> None:
        h.wake_pending = True
        h.poke()

    async def drive(self, h: Handle) -> None:
        """Step ``h`` at its deadlines and on wakes until it is dropped. The wait between
        is asyncio's own future and timer: an anyio ``Event`` and ``move_on_after`` each
        tick cost several times the wait itself (a 500 Hz actor doing nothing took 12% of
        a core on a loaded machine); anyio's are kept for another backend (trio)."""
        slack = self.slack
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            wait: Callable[[float | None, float], Awaitable[bool]] = functools.partial(
                _wait_anyio, h)
        else:
            wait = (functools.partial(self._wait_slot, h, loop) if slack
                    else functools.partial(_wait, h, loop))
        clock = self.clock
        ticking = h.ticking
        per_slot = bool(slack) and h.actor.one_step_per_slot
        while not h.is_dropped:
            h.poked = False
            if h.wake_pending:
                h.wake_pending = False
                await self._supervised(h)
                continue
            period = ticking.period()
            if period is None:
                await wait(None, 0.0)
                continue
            deadline = ticking.next_deadline
            due = slot_of(deadline, slack)
            delay = due - clock.now()
            if delay > 0 and await wait(clock.to_real(delay), deadline):
                continue  # poked: attentionality, a wake or a drop changed the plan
            if per_slot:  # its slot's later ticks too, in this one step
                ticks = ticking.take_slot(slack)
                deadline = ticks[-1]
            else:
                ticks = None
            if h.lateness is not None:
                now = clock.now()
                h.lateness.extend(now - d for d in ticks or (deadline,))
            await self._periodic(h, deadline, slack)

    async def _wait_slot(self, h: Handle, loop: asyncio.AbstractEventLoop,
                         after_s: float | None, deadline: float) -> bool:
        """``_wait`` on the slot's shared timer: ``after_s`` ends at the slot's start."""
        if h.poked:
            return True
        fut: asyncio.Future[None] = loop.create_future()
        h.waiter = fut
        if after_s is not None:
            n = slot_index(deadline, self.slack)
            waits = self._slots.get(n)
            if waits is None:
                waits = self._slots[n] = {}
                loop.call_later(after_s, self._fire, n)
            self._seq += 1
            waits[h] = (deadline, self._seq, fut)
        try:
            await fut
        finally:
            h.waiter = None
        return h.poked

    def _fire(self, n: int) -> None:
        """Slot ``n`` has come: end its waits in deadline order (their tasks run in the
        order their futures complete, all in the loop's next pass)."""
        self.slot_wakeups += 1
        waits = self._slots.pop(n, None)
        if waits is None:
            return
        for _, _, fut in sorted(waits.values(), key=_deadline_order):
            if not fut.done():  # else poked or cancelled since
                fut.set_result(None)


def _deadline_order(wait: tuple[float, int, object]) -> tuple[float, int]:
    return wait[0], wait[1]


async def _wait(h: Handle, loop: asyncio.AbstractEventLoop, after_s: float | None,
                _deadline: float = 0.0) -> bool:
    """Until ``after_s`` real seconds pass or ``h`` is poked; whether it was poked."""
    if h.poked:
        return True
    fut: asyncio.Future[None] = loop.create_future()
    h.waiter = fut
    timer = None if after_s is None else loop.call_later(after_s, _expire, fut)
    try:
        await fut
    finally:
        h.waiter = None
        if timer is not None:
            timer.cancel()
    return h.poked


async def _wait_anyio(h: Handle, after_s: float | None, _deadline: float = 0.0) -> bool:
    """``_wait`` on anyio's primitives, for a backend other than asyncio."""
    if h.poked:
        return True
    h.changed = anyio.Event()
    with anyio.move_on_after(math.inf if after_s is None else after_s):
        await h.changed.wait()
    return h.poked


def _expire(fut: asyncio.Future[None]) -> None:
    if not fut.done():
        fut.set_result(None)
