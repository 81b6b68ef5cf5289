"""Components created at run time in another node survive that node's restart.

Two nodes share one in-process bus, each through an ``Attachment`` (closing it is that
node's process dying: its subscriptions go, its presences vanish, the bus goes on), each
on its own virtual clock. The creator's node re-announces what its actors created when
the other node comes back; repeated creates are no-ops, conflicting ones are refused.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import anyio
import anyio.lowlevel

from eica_async import (
    ActorSpec,
    ComponentRegistry,
    CreateComponent,
    DropComponent,
    Message,
    Node,
    Process,
    QoS,
    SwarmConfig,
    Transport,
    TransportStats,
    VirtualClock,
    run,
)
from eica_async._core.config import SchedulingSpec, SwarmSpec
from eica_async.lowlevel import Handler, PresenceHandler, Subscription
from tests.core.helpers import KINDS, ProbeParams
from transports.inproc import InProcTransport

CREATED = "made"


class Attachment(Transport):
    """One node's view of a shared in-process bus."""

    def __init__(self, bus: InProcTransport, blind: bool = False) -> None:
        self.bus, self.blind = bus, blind  # blind: liveliness changes never reach this node
        self.stats = TransportStats()
        self._open: list[Subscription] = []

    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        self.stats.published += 1
        self.bus.publish(key, msg, qos)

    def subscribe(self, keyexpr: str, handler: Handler) -> Subscription:
        return self._keep(self.bus.subscribe(keyexpr, handler))

    def declare_presence(self, name: str) -> Subscription:
        return self._keep(self.bus.declare_presence(name))

    def watch_presence(self, keyexpr: str, handler: PresenceHandler) -> Subscription:
        if self.blind:
            return _Once(None)
        return self._keep(self.bus.watch_presence(keyexpr, handler))

    def peers(self, keyexpr: str) -> set[str]:
        return self.bus.peers(keyexpr)

    def _keep(self, sub: Subscription) -> Subscription:
        once = _Once(sub)
        self._open.append(once)
        return once

    async def aclose(self) -> None:
        for sub in self._open:
            sub.close()
        self._open.clear()


class _Once:
    """Closes once: a presence closed twice would take someone else's away."""

    def __init__(self, sub: Subscription | None) -> None:
        self._sub: Subscription | None = sub

    def close(self) -> None:
        sub, self._sub = self._sub, None
        if sub is not None:
            sub.close()


class Pacer(Process):
    """Yields to the event loop at every step, so two virtual-time nodes take turns."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0

    async def step(self) -> None:
        await anyio.lowlevel.checkpoint()


class Creator(Process):
    """Creates one component in the ``perception`` group at its first step, then sleeps."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 10.0
    creates = ("t.ticker",)

    async def step(self) -> None:
        self.create("t.ticker", CREATED, {"value": self.params.value}, group="perception",
                    intentionality=0.3)
        self.set_attentionality(self.name, 0.0)


KINDS_HERE = {**KINDS, "t.pacer": Pacer, "t.creator": Creator}


def swarm(value: float = 2.5) -> SwarmConfig:
    return SwarmConfig(swarm=SwarmSpec(robot="t", groups=("perception",)),
                       scheduling=SchedulingSpec(status_period_s=0.5), actors=(
        ActorSpec("t.creator", "creator", group="control", params={"value": value}),
        ActorSpec("t.pacer", "pace_control", group="control"),
        ActorSpec("t.pacer", "pace_perception", group="perception"),
    ))


def node(bus: InProcTransport, group: str, blind: bool = False) -> Node:
    return Node(swarm(), ComponentRegistry(KINDS_HERE), Attachment(bus, blind), VirtualClock(),
                group=group)


def controls(bus: InProcTransport) -> list[Message]:
    seen: list[Message] = []
    bus.subscribe("eica/t/control/*", lambda _k, m: seen.append(m))
    return seen


def lives(bus: InProcTransport, *nodes: Node, between: Callable[[Node], None] = lambda _n: None,
          blind: bool = False) -> Node:
    """The control node runs 10 s throughout; the perception nodes live 2 s each, one
    after the other. Returns the control node."""
    control = node(bus, "control", blind)

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            tg.start_soon(control.run, 10.0)
            for perception in nodes:
                await perception.run(2.0)
                between(perception)

    run(main)
    return control


def test_a_restarted_node_gets_back_what_another_node_created_in_it() -> None:
    bus = InProcTransport()
    seen = controls(bus)
    first, second = node(bus, "perception"), node(bus, "perception")
    alive_between: list[set[str]] = []
    creates_by_then: list[int] = []

    def died(n: Node) -> None:
        alive_between.append(bus.peers("eica/t/alive/*"))
        creates_by_then.append(sum(isinstance(m, CreateComponent) for m in seen))

    control = lives(bus, first, second, between=died)

    made = [m for m in seen if isinstance(m, CreateComponent)]
    assert CREATED in first.handles
    assert CREATED not in {k.rsplit("/", 1)[-1] for k in alive_between[0]}  # gone with it
    # The fresh node came up with its configured actors only, and got the creation back
    # as soon as its presence appeared (it ticked at 100 Hz for nearly all its 2 s).
    assert CREATED in second.handles
    h = second.handles[CREATED]
    assert h.spec.kind == "t.ticker" and h.spec.params == {"value": 2.5}
    assert h.spec.intentionality == 0.3
    assert h.actor.ticks >= 190
    # The actor's create, then its copy when the component vanished (no one hosted it
    # then); the copy when the new node's presence appeared, and one more when it
    # vanished again with the second node. No sweep was needed while it lived.
    assert creates_by_then == [2, 4]
    assert second.repeated_creates == 0
    # After that, the control node (10 s) sweeps: nothing hosts `perception` any more.
    assert len(made) > 4 and all(m == made[0] for m in made)
    assert made[0].sender == "creator"
    assert control.creations.reannounced == len(made) - 1
    assert second.rejected_control == 0 and first.rejected_control == 0
    # The control node never hosted it, and the creator did not run again.
    assert CREATED not in control.handles
    assert control.handles["creator"].actor.ticks == 1


def test_without_liveliness_the_periodic_sweep_still_brings_it_back() -> None:
    """A missed liveliness change (a lagging view across hosts) only delays the copy."""
    bus = InProcTransport()
    first, second = node(bus, "perception"), node(bus, "perception")
    control = lives(bus, first, second, blind=True)
    assert control.creations.alive == set()
    assert CREATED in first.handles and CREATED in second.handles
    # Re-sent every status period (0.5 s) after the first: the running node ignores them.
    assert first.repeated_creates >= 2 and first.rejected_control == 0
    assert second.handles[CREATED].actor.ticks >= 200 - 50 - 1  # within one period


def test_a_repeated_create_is_a_no_op_and_a_conflicting_one_is_refused() -> None:
    bus = InProcTransport()
    perception = node(bus, "perception")
    same = CreateComponent("t.ticker", CREATED, "perception", {"value": 2.5}, 0.5, 0.0, 0.0,
                           "someone")
    other = CreateComponent("t.ticker", CREATED, "perception", {"value": 9.0}, 1.0, 0.0, 0.0,
                            "someone")

    async def main() -> None:
        async with anyio.create_task_group() as tg:
            await tg.start(perception.run, 1.0)
            bus.publish(f"eica/t/control/{CREATED}", same)
            # Same kind, group, params, rate: only the starting attentionality differs.
            bus.publish(f"eica/t/control/{CREATED}", CreateComponent(
                "t.ticker", CREATED, "perception", {"value": 2.5}, 1.0, 0.2, 0.0, "someone"))
            bus.publish(f"eica/t/control/{CREATED}", other)

    run(main)
    h = perception.handles[CREATED]
    assert h.spec.params == {"value": 2.5}
    assert perception.repeated_creates == 1
    assert perception.rejected_control == 1


def test_a_dropped_component_is_not_re_created_and_a_drop_frees_its_name() -> None:
    bus = InProcTransport()
    seen = controls(bus)
    first, second = node(bus, "perception"), node(bus, "perception")

    def drop(n: Node) -> None:
        bus.publish(f"eica/t/control/{CREATED}", DropComponent(CREATED, "someone"))

    # The drop reaches the control node while the first perception node is gone.
    control = lives(bus, first, second, between=drop)
    assert CREATED in first.handles and CREATED not in second.handles
    assert control.creations.kept == {}
    # Only the re-send at the vanishing (before the drop) went out.
    assert sum(isinstance(m, CreateComponent) for m in seen) == 2


def test_creations_in_a_group_the_node_hosts_are_not_kept() -> None:
    """A node hosting every group (one process) keeps nothing: its runs are unchanged."""
    bus = InProcTransport()
    seen = controls(bus)
    whole = Node(swarm(), ComponentRegistry(KINDS_HERE), bus, VirtualClock())
    run(whole.run, 2.0)
    assert CREATED in whole.handles
    assert whole.creations.kept == {} and whole.creations.reannounced == 0
    assert sum(isinstance(m, CreateComponent) for m in seen) == 1
