"""Timer slack (decision 0217): the real-time scheduler rounds timed wake-ups up onto a grid
of slots, runs every tick due in a slot in one wake-up of the loop in deadline order, never
delays a message wake, and counts a tick the slack delays as on time.

The real-time driver runs here on an asyncio loop whose time is fake: its selector, asked
to wait, moves the time forward by the timeout instead of sleeping, and the node's clock
reads the same time. Every figure is exact; nothing waits on the machine."""

from __future__ import annotations

import asyncio
import math
import selectors
import types
from typing import Any, cast

import pytest

from eica_async import ConfigError
from eica_async._core.attention import Ticking, slot_floor, slot_index, slot_of
from eica_async._core.clock import Clock
from eica_async._core.config import ActorSpec, config_from_mapping
from eica_async._core.scheduler import RealScheduler
from eica_async.lowlevel import Handle, StepFn


def test_a_deadline_is_rounded_up_onto_the_grid() -> None:
    assert slot_of(0.0013, 0.005) == pytest.approx(0.005)
    assert slot_of(0.0051, 0.005) == pytest.approx(0.010)
    assert slot_of(0.010, 0.005) == pytest.approx(0.010)  # on a line: stays
    assert slot_of(0.1 + 0.2, 0.1) == pytest.approx(0.3)  # a float hair past a line: stays
    assert slot_index(0.0013, 0.005) == slot_index(0.0049, 0.005) == 1
    assert slot_of(0.0013, 0.0) == 0.0013  # no slack: the exact deadline
    assert slot_floor(0.0127, 0.005) == pytest.approx(0.010)
    assert slot_floor(0.0127, 0.0) == 0.0127
    for k in range(1, 2000):  # never earlier than the deadline, never a slot late
        d = k / 460.0
        assert d - 1e-9 <= slot_of(d, 0.005) < d + 0.005


def test_a_tick_the_slack_delays_is_not_an_overrun() -> None:
    a, p, g = 0.0001, 1 / 460, 0.005  # ticks at 0.1, 2.27, 4.45 | 6.62, 8.80 | 10.97 ... ms
    t = Ticking(p, 1.0, 0.0005, 60.0)
    t.anchor, t.k, t.next_deadline = a, 0, a

    def serve(ends: float) -> None:  # the driver's bookkeeping for the tick it runs
        d = t.next_deadline
        t.last_tick = d
        t.after_step(d, now=slot_floor(ends, g), due_until=slot_of(d, g))

    for _ in range(3):  # the 5 ms slot's three ticks, run at 5 ms, ending at 5.1 ms
        serve(0.0051)
    assert (t.overruns, t.skipped, t.k) == (0, 0, 3)  # the next waits for the 10 ms slot
    serve(0.0123)  # 6.62 ms, run at 10 ms, ends at 12.3 ms: 8.80 ms is still this slot's
    assert (t.overruns, t.skipped, t.k) == (0, 0, 4)
    serve(0.0160)  # 8.80 ms ends at 16 ms: the 15 ms slot (10.97, 13.14 ms) has gone by
    assert (t.overruns, t.skipped, t.missed) == (1, 2, 2)
    assert t.next_deadline == a + 7 * p  # 15.32 ms: its slot (20 ms) is still ahead
    t.last_tick = t.next_deadline
    assert t.due() == [a + 5 * p, a + 6 * p, a + 7 * p]  # the skipped ones, then its own


def test_without_slack_after_step_is_as_before() -> None:
    t = Ticking(0.01, 1.0, 0.001, 1.0)
    t.after_step(0.0, 0.025)  # a step that ran 25 ms
    assert (t.overruns, t.skipped, t.missed) == (1, 2, 2)
    assert t.next_deadline == pytest.approx(0.03)
    t.last_tick = t.next_deadline
    assert t.due() == pytest.approx([0.01, 0.02, 0.03])
    t.after_step(0.03, 0.031)
    t.last_tick = t.next_deadline
    assert t.missed == 0 and t.due() == [t.next_deadline]


def test_the_slack_is_a_checked_config_key() -> None:
    def load(slack: object) -> Any:
        return config_from_mapping({"scheduling": {"timer_slack_s": slack}}, "swarm.toml")

    assert load(0.002).scheduling.timer_slack_s == 0.002
    assert load(0).scheduling.timer_slack_s == 0
    for bad in (-0.001, 0.5, math.nan, "fast"):
        with pytest.raises(ConfigError, match=r"swarm\.toml.*scheduling\.timer_slack_s"):
            load(bad)


# --- the driver on a loop with fake time --------------------------------------------------


class _FakeTime:
    def __init__(self) -> None:
        self.t = 0.0
        self.passes = 0  # passes of the loop (each asks its selector once)


class _FakeSelector(selectors.SelectSelector):
    """Asked to wait, moves the fake time on by the timeout instead (and looks at the fds
    without waiting: the loop's self-pipe)."""

    def __init__(self, time: _FakeTime) -> None:
        super().__init__()
        self._time = time

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        self._time.passes += 1
        assert timeout is not None, "the loop would wait forever"
        self._time.t += max(timeout, 0.0)
        return super().select(0)


class _FakeClock(Clock):
    def __init__(self, time: _FakeTime) -> None:
        self._time = time

    def now(self) -> float:
        return self._time.t

    async def sleep_until(self, deadline: float) -> None:
        raise AssertionError("not used by the driver")


def _handle(name: str, period: float, first: float) -> Handle:
    ticking = Ticking(period, 1.0, 0.0005, 60.0, next_deadline=first)
    return Handle(ActorSpec("k", name), cast(Any, object), None, cast(Any, None),
                  cast(Any, types.SimpleNamespace(ticks=0)), ticking)


def _scheduler(clock: Clock, step: StepFn, slack: float) -> RealScheduler:
    """A real-time scheduler stepping ``step`` instead of the actors' own steps."""

    async def failed(_h: Handle, exc: Exception) -> None:
        raise exc

    sched = RealScheduler(clock, failed, slack)
    sched.wrap_step(lambda _own: step)
    return sched


def _run(slack: float, actors: list[tuple[str, float, float]], until: float,
         wake_at: tuple[str, float] | None = None,
         overruns: list[int] | None = None) -> list[tuple[str, float, float, int]]:
    """Drive ``actors`` (name, period, first deadline) to ``until`` on fake time; the steps
    as (name, deadline served or -1 for a wake, time it ran, loop pass)."""
    time = _FakeTime()
    loop = asyncio.SelectorEventLoop(_FakeSelector(time))
    loop.time = lambda: time.t  # type: ignore[method-assign]
    ran: list[tuple[str, float, float, int]] = []
    clock = _FakeClock(time)

    woken: set[str] = set()

    async def step(h: Handle) -> None:
        name = h.spec.name
        served = -1.0 if name in woken else h.ticking.last_tick
        woken.discard(name)
        assert served is not None
        ran.append((name, served, clock.now(), time.passes))

    async def main() -> None:
        sched = _scheduler(clock, step, slack)
        handles = {name: _handle(name, p, first) for name, p, first in actors}
        if wake_at is not None:
            target = handles[wake_at[0]]

            def wake() -> None:
                woken.add(target.spec.name)
                sched.wake(target)

            loop.call_at(wake_at[1], wake)
        tasks = [asyncio.ensure_future(sched.drive(h)) for h in handles.values()]
        await asyncio.sleep(until)
        for h in handles.values():
            h.drop()
            if overruns is not None:
                overruns.append(h.ticking.overruns + h.ticking.skipped)
        await asyncio.wait_for(asyncio.gather(*tasks), 1.0)

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    return ran


def test_ticks_due_in_one_slot_run_in_one_wake_up_in_deadline_order() -> None:
    # deadlines 3, 1 and 4 ms (all in the slot ending at 5 ms), 7 ms (the next slot)
    ran = _run(0.005, [("c", 0.1, 0.003), ("a", 0.1, 0.001), ("b", 0.1, 0.004),
                       ("d", 0.1, 0.007)], until=0.05)
    first = [r for r in ran if r[1] < 0.01]
    assert [r[0] for r in first] == ["a", "c", "b", "d"]
    assert [r[2] for r in first[:3]] == pytest.approx([0.005] * 3)  # at the slot, together
    assert len({r[3] for r in first[:3]}) == 1  # in one pass of the loop
    assert first[3][2] == pytest.approx(0.010) and first[3][3] > first[0][3]


def test_without_slack_each_deadline_wakes_the_loop_on_time() -> None:
    ran = _run(0.0, [("c", 0.1, 0.003), ("a", 0.1, 0.001), ("b", 0.1, 0.004)], until=0.05)
    assert [r[0] for r in ran] == ["a", "c", "b"]
    assert [r[2] for r in ran] == pytest.approx([0.001, 0.003, 0.004])  # each on time
    assert len({r[3] for r in ran}) == 3


def test_a_fast_actor_runs_every_tick_of_a_slot_and_none_is_an_overrun() -> None:
    overruns: list[int] = []
    time_ran = _run(0.005, [("fast", 1 / 460, 0.0)], until=0.1, overruns=overruns)
    served = [r[1] for r in time_ran]
    assert served == pytest.approx([k / 460 for k in range(len(served))])  # none lost
    assert len(served) == 44  # every tick before the 0.1 s slot: k / 460 <= 0.095
    assert overruns == [0]
    assert all(r[2] - r[1] < 0.005 + 1e-9 for r in time_ran)  # each within its slot


def test_a_message_wake_is_not_delayed_by_the_slack() -> None:
    ran = _run(0.005, [("a", 0.1, 0.001), ("b", 0.1, 0.002)], until=0.05, wake_at=("b", 0.0062))
    woken = [r for r in ran if r[1] < 0]
    assert [r[0] for r in woken] == ["b"]
    assert woken[0][2] == pytest.approx(0.0062)  # at once, not at the 10 ms slot


def test_an_actor_woken_often_keeps_one_wait_in_its_slot() -> None:
    time = _FakeTime()
    loop = asyncio.SelectorEventLoop(_FakeSelector(time))
    loop.time = lambda: time.t  # type: ignore[method-assign]
    seen: list[int] = []
    steps: list[float] = []

    async def step(h: Handle) -> None:
        steps.append(time.t)

    async def main() -> None:
        sched = _scheduler(_FakeClock(time), step, 0.005)
        h = _handle("often", 0.1, 0.0045)  # its tick waits for the 5 ms slot (index 1)
        for k in range(50):  # fifty wakes before it, each a step and a new wait
            loop.call_at(0.001 + k * 0.00005, sched.wake, h)
        loop.call_at(0.0049, lambda: seen.append(len(sched._slots[1])))
        task = asyncio.ensure_future(sched.drive(h))
        await asyncio.sleep(0.01)
        h.drop()
        await asyncio.wait_for(task, 1.0)

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    assert seen == [1]
    assert len(steps) == 51 and steps[-1] == pytest.approx(0.005)  # 50 wakes, then its tick
