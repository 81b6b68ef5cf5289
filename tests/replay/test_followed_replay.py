"""A replay at a speed factor keeps the recording's time line, however long the
transport takes to come up (opening a zenoh session can take half a second)."""

from __future__ import annotations

import dataclasses

import anyio
import pytest

from eica_async import Codec, ComponentRegistry, FollowedClock, Sample, load_config, run
from eica_async.record import replay
from eica_async.record._recording import Collector
from transports.inproc import InProcTransport

from .golden import GOLDEN, ROOT

REGISTRY = ComponentRegistry.with_plugins()
SPEED = 4.0
SLOW_START_S = 0.5   # real seconds: 2 s of replay time at SPEED


def test_a_tap_on_a_followed_clock_keeps_the_replay_time() -> None:
    clock = FollowedClock(speed=1e-9)  # practically frozen
    clock.follow(5.0)
    transport = InProcTransport()
    tap = Collector(transport, clock, Codec())
    transport.publish("eica/demo/sensor/x", Sample(stamp=0.0, values={"x": 1.0}))
    tap.close()
    assert [round(e.t_ns / 1e9, 3) for e in tap.entries] == [5.0]


def test_a_slow_transport_start_does_not_shift_the_replay(
        monkeypatch: pytest.MonkeyPatch) -> None:
    started = InProcTransport.start

    async def slow_start(self: InProcTransport) -> None:
        await anyio.sleep(SLOW_START_S)  # stands for a zenoh session that is slow to open
        await started(self)

    monkeypatch.setattr(InProcTransport, "start", slow_start)
    config = load_config(ROOT / "configs" / "example.toml", REGISTRY)
    assert config.integrator is not None
    one_group = dataclasses.replace(
        config, actors=tuple(dataclasses.replace(a, group="main") for a in config.actors),
        integrator=dataclasses.replace(config.integrator, group="main"))
    out = run(lambda: replay(GOLDEN["example-6s.mcap"].path, one_group, REGISTRY,
                             virtual=False, speed=SPEED, group="main"))
    bangs = [e.t_ns / 1e9 for e in out.recorded_outputs if e.key.endswith("reflex/startle")]
    fired = [e.t_ns / 1e9 for e in out.outputs if e.key.endswith("reflex/startle")]
    # A bang is two loud samples 10 ms apart, which the reflex's slot may miss under load
    # (a quiet sample replaces them before its step): what matters here is when it fires.
    assert bangs and fired
    # the reflex answers in the step after the bang; real time at 4x allows ~0.1 s
    offsets = [min(abs(f - b) for b in bangs) for f in fired]
    assert all(o < 0.25 for o in offsets), (bangs, fired)
