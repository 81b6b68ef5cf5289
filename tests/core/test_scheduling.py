"""Attentionality sets the tick rate; changes apply at once; dormancy; overruns skip."""

from __future__ import annotations

import itertools
from typing import Any, ClassVar

import pytest

from eica_async import ActorSpec, Process
from eica_async._core.attention import Ticking

from .helpers import ProbeParams, config, make, run_for


def _ticks(log: list[float], start: float, end: float) -> int:
    return sum(1 for t in log if start <= t < end)


def test_half_attentionality_halves_the_rate() -> None:
    full: list[float] = []
    half: list[float] = []
    cfg = config(ActorSpec("t.ticker", "full", rate_hz=100.0, params={"log": full}),
                 ActorSpec("t.ticker", "half", rate_hz=100.0, attentionality=0.5,
                           params={"log": half}))
    run_for(make(cfg), 10.0)
    assert _ticks(full, 0, 10) == 1000
    assert _ticks(half, 0, 10) == 500
    # absolute deadlines: no drift after 1000 ticks
    assert full[-1] == pytest.approx(9.99, abs=1e-9)


class Raiser(Process):
    """At t = at_s, sets the attentionality of ``target`` to ``value``."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 1000.0

    async def on_start(self) -> None:
        self.done = False

    async def step(self) -> None:
        if not self.done and self.now >= self.params.cost_s:
            self.set_attentionality("slow", self.params.value)
            self.done = True


def test_change_applies_at_once_not_after_the_long_sleep() -> None:
    log: list[float] = []
    # 'slow' ticks every 10 s; at t=1 it is raised to 100x: the next tick must come at
    # 1.1 s at the latest (last tick 0 + new period 0.1), not at 10 s.
    cfg = config(ActorSpec("t.ticker", "slow", rate_hz=0.1, params={"log": log}),
                 ActorSpec("t.raiser", "raiser", params={"cost_s": 1.0, "value": 100.0}))
    run_for(make(cfg, {"t.raiser": Raiser}), 3.0)
    assert log[0] == 0.0
    assert log[1] == pytest.approx(1.0, abs=1e-3)  # the new period (0.1 s) had already passed
    assert _ticks(log, 1.0, 3.0) == pytest.approx(21, abs=1)


def test_dormant_actor_does_not_step_and_wakes_when_raised() -> None:
    log: list[float] = []
    cfg = config(ActorSpec("t.ticker", "sleeper", rate_hz=10.0, attentionality=0.0,
                           params={"log": log}),
                 ActorSpec("t.raiser", "raiser", params={"cost_s": 2.0, "value": 1.0}))
    # the raiser targets "slow": rename via a local subclass target
    node = make(cfg, {"t.raiser": _raiser_for("sleeper")})
    run_for(node, 4.0)
    assert log, "woken actor must step"
    assert min(log) >= 2.0
    assert _ticks(log, 2.0, 4.0) == pytest.approx(20, abs=1)


def _raiser_for(target: str) -> type[Process]:
    class R(Raiser):
        async def step(self) -> None:
            if not self.done and self.now >= self.params.cost_s:
                self.set_attentionality(target, self.params.value)
                self.done = True

    return R


def test_overrun_skips_missed_ticks_and_counts_them() -> None:
    log: list[float] = []
    # 100 Hz grid, each step takes 25 ms of virtual time: ticks land on the grid every 30 ms
    cfg = config(ActorSpec("t.ticker", "slowpoke", rate_hz=100.0,
                           params={"log": log, "cost_s": 0.025}))
    node = run_for(make(cfg), 0.3)
    gaps = {round(b - a, 6) for a, b in itertools.pairwise(log)}
    assert gaps == {0.03}
    t = node.handles["slowpoke"].ticking
    assert t.overruns == len(log)  # every step overran its next deadline...
    assert t.skipped == 2 * t.overruns  # ...and each cost two skipped ticks, never a burst


def test_ticking_unit_rules() -> None:
    t = Ticking(0.01, 1.0, 0.001, 1.0)
    assert t.period() == 0.01
    t.set_attentionality(100.0, 0.0)
    assert t.period() == 0.001  # clamped to min
    t.set_attentionality(0.0001, 0.0)
    assert t.period() == 1.0  # clamped to max
    with pytest.raises(ValueError, match="attentionality"):
        t.set_attentionality(float("nan"), 0.0)
    t.set_attentionality(0.0, 0.0)
    assert t.period() is None


def test_reflex_attentionality_cannot_be_lowered() -> None:
    from eica_async import Reflex

    class R(Reflex):
        pass

    cfg = config(ActorSpec("t.reflex", "r"), ActorSpec("t.raiser", "raiser",
                                                       params={"cost_s": 0.1, "value": 0.1}))
    node = make(cfg, {"t.reflex": R, "t.raiser": _raiser_for("r")})
    run_for(node, 0.5)
    assert node.handles["r"].ticking.attentionality == 1.0
    assert node.rejected_control == 1
