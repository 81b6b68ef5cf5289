"""A node's clock pairs the wall and monotonic clocks at one instant (decision 0162)."""

from __future__ import annotations

import time

import pytest

from eica_async._core import clock as clock_module
from eica_async._core.clock import RealClock, wall_and_monotonic


def test_the_tightest_bracket_gives_the_pair(monkeypatch: pytest.MonkeyPatch) -> None:
    # try 1: preempted 3 ms between the reads; try 2: 1 us apart; try 3: 10 us
    monos = iter([10.0, 10.003, 20.0, 20.000001, 30.0, 30.00001])
    walls = iter([1000.0015, 2000.0000005, 3000.000005])
    monkeypatch.setattr(clock_module.time, "monotonic", lambda: next(monos))
    monkeypatch.setattr(clock_module.time, "time", lambda: next(walls))
    wall, mono = wall_and_monotonic(tries=3)
    assert wall == 2000.0000005
    assert mono == pytest.approx(20.0000005, abs=1e-9)


def test_a_clock_with_an_origin_counts_from_it() -> None:
    origin = time.time() - 5.0
    now = RealClock(origin).now()
    assert 5.0 <= now < 5.0 + 60.0  # bounded generously: a loaded machine may stall here
    assert RealClock().now() < 60.0  # without an origin, from 0
