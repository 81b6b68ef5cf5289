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


def _handle(name: str, period: float, first: float, per_slot: bool = False) -> Handle:
    ticking = Ticking(period, 1.0, 0.0005, 60.0, next_deadline=first)
    actor = types.SimpleNamespace(ticks=0, one_step_per_slot=per_slot)
    return Handle(ActorSpec("k", name), cast(Any, object), None, cast(Any, None),
                  cast(Any, actor), ticking)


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


# --- one step a slot (decision 0223) ------------------------------------------------------


def test_take_slot_takes_the_slots_ticks_and_counts_them_served() -> None:
    a, p, g = 0.0001, 1 / 460, 0.005  # ticks at 0.1, 2.27, 4.45 | 6.62, 8.80 | 10.97 ... ms
    t = Ticking(p, 1.0, 0.0005, 60.0, next_deadline=a)
    assert t.take_slot(g) == pytest.approx([a, a + p, a + 2 * p])  # the 5 ms slot's three
    assert (t.next_deadline, t.k, t.ticks, t.taken) == (a + 2 * p, 2, 2, 2)
    t.last_tick = t.next_deadline  # the driver's bookkeeping for the step it runs
    assert t.due() == [a, a + p, a + 2 * p]
    assert t.after_step(t.last_tick, slot_floor(0.0051, g), slot_of(t.last_tick, g)) == (
        a + 3 * p)
    assert (t.ticks, t.taken, t.overruns, t.skipped) == (3, 0, 0, 0)
    assert t.take_slot(g) == [a + 3 * p, a + 4 * p]  # the 10 ms slot's two
    t.last_tick = t.next_deadline
    # the step ends at 16 ms: the 15 ms slot (10.97, 13.14 ms) has gone by, skipped
    t.after_step(t.last_tick, slot_floor(0.016, g), slot_of(t.last_tick, g))
    assert (t.ticks, t.overruns, t.skipped, t.missed) == (5, 1, 2, 2)
    assert t.take_slot(g) == [a + k * p for k in (7, 8, 9)]  # 15.32 .. 19.67 ms: 20 ms's
    t.last_tick = t.next_deadline
    assert t.due() == [a + k * p for k in range(5, 10)]  # skipped, taken, then its own
    assert t.ticks == 7  # the step's own tick is counted when it ends


def test_take_slot_on_a_slower_actor_takes_only_its_own_tick() -> None:
    t = Ticking(0.01, 1.0, 0.0005, 60.0, next_deadline=0.003)
    assert t.take_slot(0.005) == [0.003]
    assert (t.next_deadline, t.taken, t.ticks) == (0.003, 0, 0)


class _Steps:
    """Each step: (name, the deadlines it serves, the time it ran, the loop pass)."""

    def __init__(self, time: _FakeTime, clock: Clock) -> None:
        self.time, self.clock = time, clock
        self.ran: list[tuple[str, list[float], float, int]] = []
        self.woken: set[str] = set()
        #: name -> seconds of fake time its steps take (a late loop for the others)
        self.cost: dict[str, float] = {}

    async def __call__(self, h: Handle) -> None:
        name = h.spec.name
        due = [] if name in self.woken else h.ticking.due()
        self.woken.discard(name)
        self.ran.append((name, due, self.clock.now(), self.time.passes))
        self.time.t += self.cost.get(name, 0.0)

    def of(self, name: str) -> list[tuple[list[float], float]]:
        return [(due, at) for n, due, at, _ in self.ran if n == name]


def _drive(slack: float, actors: list[tuple[str, float, float, bool]], until: float,
           events: list[tuple[float, str, str]] = (), cost: dict[str, float] | None = None,
           ) -> tuple[_Steps, dict[str, Handle]]:
    """Drive ``actors`` (name, period, first deadline, one_step_per_slot) to ``until`` on
    fake time, with ``events`` (time, name, "wake" or "attention=X") on the way."""
    time = _FakeTime()
    loop = asyncio.SelectorEventLoop(_FakeSelector(time))
    loop.time = lambda: time.t  # type: ignore[method-assign]
    clock = _FakeClock(time)
    steps = _Steps(time, clock)
    steps.cost = cost or {}
    handles = {name: _handle(name, p, first, per) for name, p, first, per in actors}

    async def main() -> None:
        sched = _scheduler(clock, steps, slack)

        def fire(name: str, what: str) -> None:
            h = handles[name]
            if what == "wake":
                steps.woken.add(name)
                sched.wake(h)
            else:
                h.ticking.set_attentionality(float(what.split("=")[1]), clock.now())
                sched.reschedule(h)

        for at, name, what in events:
            loop.call_at(at, fire, name, what)
        for h in handles.values():
            h.lateness = []
        tasks = [asyncio.ensure_future(sched.drive(h)) for h in handles.values()]
        await asyncio.sleep(until)
        for h in handles.values():
            h.drop()
        await asyncio.wait_for(asyncio.gather(*tasks), 1.0)

    try:
        loop.run_until_complete(main())
    finally:
        loop.close()
    return steps, handles


def _served(steps: list[tuple[list[float], float]]) -> list[float]:
    return [d for due, _ in steps for d in due]


def test_an_actor_serving_its_slot_in_one_step_is_stepped_once_a_slot() -> None:
    steps, hs = _drive(0.005, [("player", 1 / 460, 0.0, True)], until=0.1)
    player = steps.of("player")
    assert _served(player) == pytest.approx([k / 460 for k in range(44)])  # none lost
    assert [at for _, at in player] == pytest.approx([0.005 * n for n in range(20)])
    for due, at in player:  # each step: every tick of its slot, all due by then
        assert due and all(at - 0.005 - 1e-9 <= d <= at + 1e-9 for d in due)
    t = hs["player"].ticking
    assert (t.ticks, t.overruns, t.skipped) == (44, 0, 0)  # served ticks, counted as ticks
    assert hs["player"].actor.ticks == 20  # steps
    lateness = hs["player"].lateness
    assert lateness is not None and len(lateness) == 44  # one figure per tick, as before
    assert all(0.0 <= x < 0.005 for x in lateness)


def test_an_actor_without_the_mark_still_steps_every_tick() -> None:
    steps, hs = _drive(0.005, [("user", 1 / 500, 0.0, False), ("player", 1 / 460, 0.0, True)],
                       until=0.1)
    user = steps.of("user")
    assert [due for due, _ in user] == [[pytest.approx(k / 500)] for k in range(48)]
    assert hs["user"].actor.ticks == hs["user"].ticking.ticks == 48  # to the 95 ms slot
    assert hs["player"].actor.ticks == 20 and hs["player"].ticking.ticks == 44


def test_without_slack_the_mark_changes_nothing() -> None:
    steps, hs = _drive(0.0, [("player", 1 / 460, 0.0, True)], until=0.1)
    player = steps.of("player")
    assert [due for due, _ in player] == [[pytest.approx(k / 460)] for k in range(46)]
    assert [at for _, at in player] == pytest.approx([k / 460 for k in range(46)])  # on time
    assert hs["player"].actor.ticks == 46


def test_a_wake_in_a_slot_runs_at_once_and_the_slot_is_still_one_step() -> None:
    steps, hs = _drive(0.005, [("player", 1 / 460, 0.0, True)], until=0.03,
                       events=[(0.0062, "player", "wake")])
    player = steps.of("player")
    woken = [at for due, at in player if not due]
    assert woken == pytest.approx([0.0062])  # at once, not at the 10 ms slot
    periodic = [(due, at) for due, at in player if due]
    assert _served(periodic) == pytest.approx([k / 460 for k in range(12)])
    assert [at for _, at in periodic] == pytest.approx([0.005 * n for n in range(6)])
    assert hs["player"].ticking.overruns == 0


def test_an_attentionality_change_in_a_slot_takes_the_new_grid_from_there() -> None:
    # 460 Hz until 6.2 ms (its last tick 4.35 ms), then twice the rate from 6.2 ms on: the
    # 10 ms slot takes 6.2 .. 9.46 ms in one step
    p = 1 / 460
    steps, hs = _drive(0.005, [("player", p, 0.0, True)], until=0.03,
                       events=[(0.0062, "player", "attention=2")])
    new = [0.0062 + p / 2 * j for j in range(30)]
    served = _served(steps.of("player"))
    assert served == pytest.approx([0.0, p, 2 * p] + [d for d in new if d <= 0.025 + 1e-9])
    due, at = steps.of("player")[2]  # the 10 ms slot's step
    assert at == pytest.approx(0.010)
    assert due == pytest.approx([d for d in new if d <= 0.010])
    t = hs["player"].ticking
    assert (t.overruns, t.skipped) == (0, 0) and t.ticks == len(served)


def test_a_late_loop_skips_slots_that_went_by_and_the_next_step_serves_them() -> None:
    # the other actor's 11 ms step at 10 ms makes the loop late: the player's 15 ms slot
    # runs at 21 ms, by when the 20 ms slot has gone by; its three ticks are skipped and
    # served with the 25 ms slot's two
    p = 1 / 460
    steps, hs = _drive(0.005, [("slow", 1.0, 0.0094, False), ("player", p, 0.0, True)],
                       until=0.05, cost={"slow": 0.011})
    player = steps.of("player")
    assert [at for _, at in player[3:5]] == pytest.approx([0.021, 0.025])
    assert player[4][0] == pytest.approx([k * p for k in range(7, 12)])
    assert _served(player) == pytest.approx([k * p for k in range(21)])  # none lost or repeated
    t = hs["player"].ticking
    assert (t.overruns, t.skipped, t.ticks) == (1, 3, 18)  # the skipped are not in ticks
