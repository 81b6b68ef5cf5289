"""The scenario player publishes one marker frame per tick it serves, stamped with the tick's
own time (decision 0217): several of its ticks in one wake-up of a real-time loop (timer
slack), or ticks a late loop skipped, lose no frame and repeat none."""

from __future__ import annotations

import dataclasses
import random
from typing import Any, cast

import anyio
import numpy as np
import pytest

from actors.gaze.messages import Annotation, MarkerFrame
from actors.gaze.player import PlayerParams, ScenarioPlayer
from actors.scenario import Scenario, generate, load_config
from actors.scenario.model import intervals_array
from eica_async._core.actor import ActorContext
from eica_async._core.attention import Ticking, slot_floor, slot_of
from eica_async._core.clock import VirtualClock


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return generate(17, 1.0, ("press button_1",), load_config().generator, "tiny")


class _Bus:
    def __init__(self) -> None:
        self.sent: list[tuple[str, Any]] = []

    def key(self, category: object, name: str) -> str:
        return f"{category}/{name}"

    def publish(self, key: str, msg: Any) -> None:
        self.sent.append((key, msg))


def _player(scenario: Scenario, ticking: Ticking | None) -> tuple[ScenarioPlayer, _Bus,
                                                                   VirtualClock]:
    bus, clock = _Bus(), VirtualClock()
    ctx = ActorContext("scenario", "n", "main", clock, cast(Any, bus), cast(Any, None),
                       lambda: None)
    if ticking is not None:
        ctx.due_ticks = ticking.due
    player = ScenarioPlayer(ctx, PlayerParams(scenario=scenario))
    anyio.run(player.on_start)
    return player, bus, clock


def _step(player: ScenarioPlayer) -> None:
    """One step, run to its end: the player's step never suspends."""
    coro = player.step()
    with pytest.raises(StopIteration):
        coro.send(None)


def _frames(bus: _Bus) -> list[MarkerFrame]:
    return [m for _k, m in bus.sent if isinstance(m, MarkerFrame)]


def test_late_and_coalesced_ticks_lose_and_repeat_no_frame(scenario: Scenario) -> None:
    rate, slack = scenario.rate_hz, 0.005
    ticking = Ticking(1.0 / rate, 1.0, 0.0005, 60.0)
    ticking.anchor, ticking.k, ticking.next_deadline = 0.0, 0, 0.0
    player, bus, clock = _player(scenario, ticking)
    rng = random.Random(3)
    end = (len(scenario.positions) - 1) / rate
    while ticking.next_deadline <= end:
        d = ticking.next_deadline
        # a loop that wakes at the slot, or late by up to three slots now and then
        late = rng.choice([0.0, 0.0, 0.0, 0.0004, rng.uniform(0.0, 3 * slack)])
        clock._now = max(clock._now, slot_of(d, slack) + late)
        ticking.last_tick = d
        _step(player)
        ticking.after_step(d, slot_floor(clock._now, slack), slot_of(d, slack))
    assert ticking.skipped > 20  # the late loop did skip ticks...
    frames = _frames(bus)
    index = [round(f.stamp * rate) for f in frames]
    assert index == list(range(len(scenario.positions)))  # ...and no frame was lost or repeated
    for f, i in zip(frames, index, strict=True):
        assert f.stamp == pytest.approx(i / rate, abs=1e-9)  # stamped with its own time
        assert np.array_equal(f.positions, scenario.positions[i], equal_nan=True)


def _sent(bus: _Bus) -> list[tuple[str, str, float]]:
    return [(k, type(m).__name__, m.stamp) for k, m in bus.sent]


def test_a_slot_served_in_one_step_publishes_what_each_tick_would(scenario: Scenario) -> None:
    # every message, in order, with the stamp one step per tick gives it: the frames and
    # also the sound blocks and notes that fall due at a tick inside the slot (decision 0223)
    assert ScenarioPlayer.one_step_per_slot
    rate, slack = scenario.rate_hz, 0.005
    end = len(scenario.positions) / rate + 0.05  # past the last frame: all are served
    ticking = Ticking(1.0 / rate, 1.0, 0.0005, 60.0)
    one, bus_one, clock_one = _player(scenario, ticking)
    while ticking.next_deadline <= end:
        d = clock_one._now = ticking.last_tick = ticking.next_deadline
        _step(one)
        ticking.after_step(d, d)
    slotted = Ticking(1.0 / rate, 1.0, 0.0005, 60.0)
    player, bus, clock = _player(scenario, slotted)
    rng = random.Random(5)
    while slotted.next_deadline <= end:
        first = slotted.next_deadline
        clock._now = max(clock._now, slot_of(first, slack) + rng.choice([0.0, 0.0, 0.011]))
        d = slotted.last_tick = slotted.take_slot(slack)[-1]
        _step(player)
        slotted.after_step(d, slot_floor(clock._now, slack), slot_of(d, slack))
    assert slotted.skipped > 5  # late now and then
    assert _sent(bus) == _sent(bus_one)  # the same ticks' times, bit for bit
    sounds = [m for _k, m in bus.sent if type(m).__name__ == "SoundBlock"]
    sounds_one = [m for _k, m in bus_one.sent if type(m).__name__ == "SoundBlock"]
    assert len(sounds) > 10
    assert all(np.array_equal(a.samples, b.samples) for a, b in zip(sounds, sounds_one,
                                                                    strict=True))


def test_one_tick_is_the_frame_at_its_time_as_before(scenario: Scenario) -> None:
    ticking = Ticking(1.0 / 92.0, 1.0, 0.0005, 60.0)  # the golden replay's decimating rate
    ticking.anchor, ticking.k, ticking.next_deadline = 0.0, 0, 0.0
    player, bus, clock = _player(scenario, ticking)
    for _ in range(20):
        d = ticking.next_deadline
        clock._now = d
        ticking.last_tick = d
        _step(player)
        ticking.after_step(d, d)
    stamps = [f.stamp for f in _frames(bus)]
    assert stamps == [k * (1.0 / 92.0) for k in range(20)]  # the tick's time, bit for bit
    _step(player)  # a step off the grid (a wake) sees the last tick again: no repeat
    assert len(_frames(bus)) == 20
    # outside a node (no ticks) the frame is the one at the clock's time
    alone, bus2, clock2 = _player(scenario, None)
    clock2._now = 0.25
    _step(alone)
    assert [f.stamp for f in _frames(bus2)] == [0.25]


def test_the_confirming_note_is_the_scenarios_annotation(scenario: Scenario) -> None:
    # overlapping and touching intervals, edges on tick times: each note must be what
    # ``Scenario.confirming_at`` (``interval_mask``) says at its stamp
    p = 1.0 / scenario.rate_hz
    edges = [(3 * p, 40 * p), (20 * p, 60 * p), (60 * p, 61 * p), (100 * p, 100 * p),
             (150 * p, 400 * p), (200 * p, 210 * p)]
    scene = dataclasses.replace(scenario, confirming=intervals_array(edges))
    ticking = Ticking(p, 1.0, 0.0005, 60.0)
    ticking.anchor, ticking.k, ticking.next_deadline = 0.0, 0, 0.0
    bus, clock = _Bus(), VirtualClock()
    ctx = ActorContext("scenario", "n", "main", clock, cast(Any, bus), cast(Any, None),
                       lambda: None)
    ctx.due_ticks = ticking.due
    player = ScenarioPlayer(ctx, PlayerParams(scenario=scene, annotation_period_s=p / 2))
    anyio.run(player.on_start)
    for _ in range(420):
        d = ticking.next_deadline
        clock._now = ticking.last_tick = d
        _step(player)
        ticking.after_step(d, d)
    notes = [m for _k, m in bus.sent if isinstance(m, Annotation)]
    assert len(notes) == 420
    got = [n.confirming for n in notes]
    assert got == scene.confirming_at(np.array([n.stamp for n in notes])).tolist()
    assert 0 < sum(got) < len(got)
