"""Every executer refuses and counts a command that is not finite or out of range: a
stranger's ``ChannelCommand`` (yaw NaN, pitch 1e308) reaches neither the executer's
state nor its hooks, and the executer goes on with the good ones."""

from __future__ import annotations

import math
from typing import Any

import anyio

from actors.example import COMPONENTS, LoggingExecuter
from eica_async import (
    Category,
    ChannelCommand,
    ComponentRegistry,
    Executer,
    Process,
    ReflexAction,
    Topic,
    channel,
    config_from_mapping,
    make_node,
)

BAD = [{"yaw": math.nan, "pitch": 0.0}, {"yaw": 0.1, "pitch": 1e308},
       {"yaw": math.inf}, {"yaw": 2.0}]  # the last: beyond the example head's 1.5 rad


class Recorder(Executer):
    """The base class alone, with a hook that notes what it was given."""

    async def on_start(self) -> None:
        await super().on_start()
        self.seen: list[dict[str, float]] = []

    def on_command(self, cmd: ChannelCommand) -> None:
        self.seen.append(dict(cmd.command))


class Stranger(Process):
    """Publishes straight on the executer's keys, as a foreign zenoh client could."""

    base_rate_hz = 1.0
    # declared, so the graph check at load sees a producer of the executer's commands
    output_ports = (channel("head"), Topic(Category.REFLEX, "stranger", ReflexAction))

    async def step(self) -> None:
        if self.ticks:
            return
        bus = self.ctx.bus
        for i, command in enumerate([*BAD, {"yaw": 0.25, "pitch": -0.1}]):
            bus.publish(bus.key(Category.COMMAND, "head"),
                        ChannelCommand("head", command, 0.01 * i, ("stranger",)))
        bus.publish(bus.key(Category.REFLEX, "stranger"),
                    ReflexAction("head", {"yaw": math.nan}, "stranger", 0.0, 0.5))


def run(kind: str, name: str, registry: ComponentRegistry) -> Any:
    registry.add("t.stranger", Stranger)
    config = config_from_mapping({
        "swarm": {"robot": "t", "name": "t"}, "transport": {"kind": "inproc"},
        "actors": [{"kind": "t.stranger", "name": "stranger"},
                   {"kind": kind, "name": name}]}, registry=registry)
    node = make_node(config, virtual=True, registry=registry)
    anyio.run(node.run, 0.5)
    return node.handles[name].actor


def test_the_base_executer_refuses_non_finite_and_huge_values_and_counts_them() -> None:
    actor = run("t.recorder", "executer", ComponentRegistry({"t.recorder": Recorder}))
    # 1e308 is beyond the base class's widest range; 2.0 is within it
    assert actor.seen == [{"yaw": 2.0}, {"yaw": 0.25, "pitch": -0.1}]
    assert actor.rejected == 4  # NaN, 1e308, inf, and the reflex's NaN
    assert actor.holds == {}


def test_the_example_executer_never_applies_a_refused_command() -> None:
    actor = run("example.logging_executer", "executer", ComponentRegistry(COMPONENTS))
    assert isinstance(actor, LoggingExecuter)
    assert actor.rejected == 5  # the four bad commands and the bad reflex
    assert actor.position == {"yaw": 0.25, "pitch": -0.1}
    assert all(math.isfinite(v) and abs(v) <= 1.5 for _, pos in actor.applied
               for v in pos.values())
