"""Each node publishes its transport counters (``NodeStatus``); ``eica status`` shows them."""

from __future__ import annotations

import itertools

import anyio
import pytest

from eica_async import (
    ActorSpec,
    ActorStatus,
    Codec,
    ComponentRegistry,
    CreateComponent,
    Message,
    Node,
    RealClock,
    SwarmConfig,
    VirtualClock,
    run,
)
from eica_async._cli.status import census, render
from eica_async._core.config import SchedulingSpec, SwarmSpec
from eica_async._core.messages import NodeStatus
from tests.core.helpers import KINDS
from transports.inproc import InProcTransport

PERIOD_S = 0.05


def swarm() -> SwarmConfig:
    return SwarmConfig(swarm=SwarmSpec(robot="t", name="solo"),
                       scheduling=SchedulingSpec(status_period_s=PERIOD_S),
                       actors=(ActorSpec("t.ticker", "tick", group="main"),))


def statuses(bus: InProcTransport) -> list[Message]:
    seen: list[Message] = []
    bus.subscribe("eica/t/status/*", lambda _k, m: seen.append(m))
    return seen


def test_a_real_time_node_publishes_its_counters_and_eica_status_shows_them(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # rich's console width: no cell cut short
    # Round trip: every message is encoded and decoded, as between processes.
    bus = InProcTransport(Codec(), roundtrip=True)
    node = Node(swarm(), ComponentRegistry(KINDS), bus, RealClock())
    seen = statuses(bus)

    async def main() -> list[dict[str, object]]:
        with anyio.fail_after(20):
            return await observe()

    async def observe() -> list[dict[str, object]]:
        async with anyio.create_task_group() as tg:
            await tg.start(node.run, 1.0)
            # A malformed payload and a refused create show up in the counters.
            bus.publish_bytes("eica/t/sensor/x", b"\xc1 not msgpack")
            bus.publish("eica/t/control/x", CreateComponent("no.such", "x", "main", {}, 1.0, 0.0,
                                                            0.0, "test"))
            found = await census(bus, "t", 8 * PERIOD_S)
            tg.cancel_scope.cancel()
        return found.rows()

    rows = run(main)
    nodes = [m for m in seen if isinstance(m, NodeStatus)]
    assert len(nodes) >= 3
    last = nodes[-1]
    assert last.node == "solo" and last.group == "" and last.transport == "inproc"
    assert last.actors == 2  # the ticker and the reporter
    assert last.published > 0 and last.delivered > 0
    assert last.rejected == 1 and last.rejected_control == 1
    assert last.counters["published"] == last.published
    # Counters only grow between reports.
    assert all(a.published <= b.published for a, b in itertools.pairwise(nodes))

    by_actor = {r["actor"]: r for r in rows}
    assert set(by_actor) == {"tick", "solo.status"}
    transport = by_actor["solo.status"]["transport"]
    assert isinstance(transport, dict)
    assert transport["node"] == "solo" and transport["rejected"] == 1
    assert transport["published"] > 0 and transport["gaps"] == 0
    assert "transport" not in by_actor["tick"]

    render(rows)
    out = capsys.readouterr().out
    table = out[out.index("transport per node"):]
    assert "inproc" in table and "overflow" in table and "re-sent" in table


def test_virtual_time_runs_publish_no_node_status() -> None:
    """Their counters depend on who listens: a recording would differ from its replay."""
    bus = InProcTransport()
    node = Node(swarm(), ComponentRegistry(KINDS), bus, VirtualClock())
    seen = statuses(bus)
    run(node.run, 1.0)
    assert sum(isinstance(m, ActorStatus) for m in seen) >= 20
    assert not any(isinstance(m, NodeStatus) for m in seen)
