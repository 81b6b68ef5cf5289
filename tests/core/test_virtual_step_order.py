"""The virtual scheduler's step order against its oracle: the heap of (deadline, insertion,
generation, handle) tuples it replaced (main at 044f035, docs/decisions/0219). Actors whose
deadlines coincide, an overrun, wakes from a waking stream in the middle of a deadline's
steps and an attentionality change give the same steps in the same order."""

from __future__ import annotations

import heapq
import math
from typing import Any, ClassVar

import anyio.lowlevel
import pytest

import eica_async._core.node as node_module
from eica_async import ActorSpec, Category, Process, Sample, Topic
from eica_async._core.clock import VirtualClock
from eica_async._core.scheduler import _WAKE, _YIELD_EVERY, FailureFn, Scheduler
from eica_async._core.supervision import Handle

from .helpers import ProbeParams, config, make, run_for

PING = Topic(Category.SENSOR, "ping", Sample)


class HeapScheduler(Scheduler):
    """The oracle: main's virtual driver as it was, but for its docstrings."""

    def __init__(self, clock: VirtualClock, failed: FailureFn) -> None:
        super().__init__(clock, failed)
        self.vclock = clock
        self._heap: list[tuple[float, int, int, Handle]] = []
        self._seq = 0
        self.steps = 0
        self.pending: list[object] = []
        self.start_pending: Any = None
        self.stopped = False

    def _push(self, when: float, gen: int, h: Handle) -> None:
        self._seq += 1
        heapq.heappush(self._heap, (when, self._seq, gen, h))

    def reschedule(self, h: Handle) -> None:
        if h.ticking.period() is not None:
            self._push(h.ticking.next_deadline, h.ticking.generation, h)

    def wake(self, h: Handle) -> None:
        if not h.wake_pending:
            h.wake_pending = True
            self._seq += 1
            heapq.heappush(self._heap, (self.vclock._now, self._seq, _WAKE, h))

    async def drive(self, h: Handle) -> None:
        self.reschedule(h)
        await h.dropped.wait()

    async def run(self, until: float = math.inf) -> None:
        heap, pop, push, clock = self._heap, heapq.heappop, heapq.heappush, self.vclock
        step = self._step
        while heap and not self.stopped:
            if self.pending and self.start_pending is not None:
                await self.start_pending()
            when, _, gen, h = pop(heap)
            t = h.ticking
            if h.is_dropped or (gen != _WAKE and gen != t.generation):
                continue
            if when >= until:
                push(heap, (when, 0, gen, h))
                break
            clock._now = when
            periodic = gen != _WAKE
            if periodic or h.wake_pending:
                h.wake_pending = False
                if periodic:
                    t.last_tick = when
                actor = h.actor
                try:
                    await step(h)
                except Exception as exc:
                    await self._failed(h, exc)
                else:
                    actor.ticks += 1
                if periodic and t.generation == gen:
                    t.after_step(when, clock._now)
                    if t.period_s is not None:
                        self._seq += 1
                        push(heap, (t.next_deadline, self._seq, gen, h))
                elif periodic:
                    t.ticks += 1
            self.steps += 1
            if not self.steps & (_YIELD_EVERY - 1):
                await anyio.lowlevel.checkpoint()
        if not self.stopped:
            clock.advance_to(until if math.isfinite(until) else clock.now())


class Logger(Process):
    """Logs (time, name) of every step; may take virtual time; pings every step."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (PING,)

    async def step(self) -> None:
        p: ProbeParams = self.params
        p.log.append((self.now, self.name))
        if p.cost_s:
            clock = self.ctx.clock
            assert isinstance(clock, VirtualClock)
            clock.advance_to(clock.now() + p.cost_s)
        if p.value:
            self.publish(PING, Sample(self.now, {}))
        if p.value < 0 and self.now >= 1.0:
            self.set_attentionality(self.name, 0.5)


class Listener(Process):
    """Steps on each ping (a waking stream) as well as on its slow grid."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 0.5

    async def on_start(self) -> None:
        self._pings = self.stream(PING, wake=True)

    async def step(self) -> None:
        self._pings.drain()
        self.params.log.append((self.now, self.name))


def _order(monkeypatch: pytest.MonkeyPatch, scheduler: type[Scheduler] | None
           ) -> list[tuple[float, str]]:
    if scheduler is not None:
        monkeypatch.setattr(node_module, "VirtualScheduler", scheduler)
    log: list[tuple[float, str]] = []
    spec = [("a", 100.0, 0.0, 0.0), ("b", 50.0, 0.0, 0.0), ("c", 50.0, 0.0, 1.0),
            ("d", 25.0, 0.013, 0.0), ("e", 100.0, 0.0, -1.0), ("f", 30.0, 0.0, 1.0)]
    actors = [ActorSpec("t.logger", name, rate_hz=rate,
                        params={"log": log, "cost_s": cost, "value": value})
              for name, rate, cost, value in spec]
    cfg = config(*actors, ActorSpec("t.listener", "listener", params={"log": log}))
    run_for(make(cfg, {"t.logger": Logger, "t.listener": Listener}), 3.0)
    monkeypatch.undo()
    return log


def test_the_buckets_step_in_the_heaps_order(monkeypatch: pytest.MonkeyPatch) -> None:
    want = _order(monkeypatch, HeapScheduler)
    got = _order(monkeypatch, None)
    assert len(got) > 1000 and any(name == "listener" for _, name in got)
    assert got == want
