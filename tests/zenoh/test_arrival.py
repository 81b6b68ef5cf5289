"""Arrival handlers (decision 0169): run on zenoh's callback thread, holding the loop's lock,
so never beside the loop's own work; bad payloads refused and counted as on the loop."""

from __future__ import annotations

import asyncio
import dataclasses
import sys
import threading
from typing import Any, ClassVar

import anyio
import pytest
from zenoh_helpers import PATIENCE_S, free_port, transport_pair

from eica_async import (
    Codec,
    ComponentRegistry,
    Message,
    MessageRegistry,
    Process,
    Sample,
    config_from_mapping,
    make_node,
)
from transports.zenoh import ZenohSettings, ZenohTransport, peer
from transports.zenoh import transport as ztransport
from transports.zenoh.gate import LoopGate

KEY = "eica/t/sensor/x"


# --- the gate on its own (no zenoh) ----------------------------------------------------

def test_the_gate_holds_a_foreign_thread_off_while_the_loop_runs() -> None:
    async def main() -> None:
        loop = asyncio.get_running_loop()
        gate = LoopGate.of(loop)
        assert gate is not None
        got: list[bool] = []
        # The loop thread is running this coroutine: a foreign thread cannot take the lock.
        t = threading.Thread(target=lambda: got.append(gate.lock.acquire(blocking=False)))
        t.start()
        t.join(PATIENCE_S)
        assert got == [False]
        # While the loop waits (for this future), it can, and the loop waits for it.
        fut: asyncio.Future[None] = loop.create_future()

        def take() -> None:
            got.append(gate.lock.acquire(timeout=PATIENCE_S))
            loop.call_soon_threadsafe(fut.set_result, None)
            gate.lock.release()

        threading.Thread(target=take).start()
        await asyncio.wait_for(fut, PATIENCE_S)
        assert got == [False, True]
        gate.release()
        selector: Any = loop._selector  # type: ignore[attr-defined]
        assert "select" not in vars(selector)  # the selector's own select again
        assert not gate.lock.locked()

    asyncio.run(main())


def test_transports_on_one_loop_share_its_gate_and_the_last_takes_it_down() -> None:
    async def main() -> None:
        loop = asyncio.get_running_loop()
        first, second = LoopGate.of(loop), LoopGate.of(loop)
        assert first is second and first is not None
        first.release()
        assert first.lock.locked()  # still held by the loop for the other user
        second.release()  # type: ignore[union-attr]
        assert not first.lock.locked()
        assert LoopGate.of(loop) is not first  # a new one: the old one is down
        LoopGate.of(loop).release()  # type: ignore[union-attr]

    asyncio.run(main())


def test_a_loop_without_a_selector_is_not_gated() -> None:
    class NoSelector:
        pass

    assert LoopGate.of(NoSelector()) is None


# --- over zenoh --------------------------------------------------------------------

def _settle(loop: asyncio.AbstractEventLoop, fut: asyncio.Future[None]) -> None:
    """From a handler on zenoh's thread: complete ``fut`` on its loop, once. Several
    arrivals can ask before the loop runs the first request, so the loop checks again."""
    if not fut.done():
        loop.call_soon_threadsafe(lambda: fut.done() or fut.set_result(None))


async def _publish_until(b: ZenohTransport, done: asyncio.Future[Any], n: int = 0) -> None:
    """Publish ``Sample``s until ``done`` (subscriptions take a moment to reach the peer)."""
    while not done.done():
        n += 1
        b.publish(KEY, Sample(stamp=float(n), values={"i": float(n)}))
        await asyncio.sleep(0.002)


@pytest.mark.zenoh
@pytest.mark.anyio
async def test_an_arrival_handler_runs_on_zenohs_thread_never_beside_the_loop() -> None:
    loop = asyncio.get_running_loop()
    done: asyncio.Future[None] = loop.create_future()
    busy = [False]
    seen: list[tuple[int, bool]] = []

    def handler(_key: str, _msg: Message) -> None:
        seen.append((threading.get_ident(), busy[0]))
        if len(seen) == 30:
            loop.call_soon_threadsafe(done.set_result, None)

    async def keep_busy() -> None:
        # Stretches of Python on the loop: the interpreter switches threads within them
        # (often, below), so a handler run without the lock would see busy set.
        while not done.done():
            busy[0] = True
            for _ in range(20_000):
                pass
            busy[0] = False
            await asyncio.sleep(0)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    try:
        with anyio.fail_after(PATIENCE_S):
            async with transport_pair() as (a, b):
                a.subscribe_inline("eica/t/**", handler)
                async with anyio.create_task_group() as tg:
                    tg.start_soon(keep_busy)
                    tg.start_soon(_publish_until, b, done)
                    await done
    finally:
        sys.setswitchinterval(interval)
    assert len(seen) >= 30
    assert all(thread != threading.get_ident() for thread, _ in seen)  # not the loop's
    assert not any(was_busy for _, was_busy in seen)
    assert a.counters()["delivered"] >= 30


@pytest.mark.zenoh
@pytest.mark.anyio
async def test_bad_payloads_and_handler_errors_are_refused_and_counted_as_on_the_loop(
        ) -> None:
    loop = asyncio.get_running_loop()
    first: asyncio.Future[None] = loop.create_future()
    done: asyncio.Future[None] = loop.create_future()
    got: list[float] = []

    def handler(_key: str, msg: Message) -> None:
        assert isinstance(msg, Sample)
        _settle(loop, first)
        if msg.values.get("boom"):
            raise RuntimeError("a handler's bug")
        got.append(msg.stamp)
        if msg.values.get("last"):
            _settle(loop, done)

    with anyio.fail_after(PATIENCE_S):
        async with transport_pair() as (a, b):
            a.subscribe_inline(KEY, handler)
            await _publish_until(b, first)
            b.publish_bytes(KEY, b"\xc1 not msgpack")
            b.publish(KEY, Sample(stamp=-1.0, values={"boom": 1.0}))
            b.publish(KEY, Sample(stamp=-2.0, values={"last": 1.0}))
            await done
            counters = a.counters()
    assert counters["rejected"] == 1
    assert counters["handler_errors"] == 1
    assert got[-1] == -2.0 and -1.0 not in got


@pytest.mark.zenoh
@pytest.mark.anyio
async def test_a_loop_that_cannot_be_gated_gets_the_handler_on_the_loop(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ztransport.LoopGate, "of", classmethod(lambda cls, loop: None))
    loop = asyncio.get_running_loop()
    done: asyncio.Future[int] = loop.create_future()

    def handler(_key: str, _msg: Message) -> None:
        if not done.done():
            done.set_result(threading.get_ident())

    with anyio.fail_after(PATIENCE_S):
        async with transport_pair() as (a, b):
            a.subscribe_inline(KEY, handler)
            await _publish_until(b, done)
    assert done.result() == threading.get_ident()


@pytest.mark.zenoh
@pytest.mark.anyio
async def test_closing_under_a_flood_of_arrivals_ends_and_delivers_nothing_after() -> None:
    loop = asyncio.get_running_loop()
    first: asyncio.Future[None] = loop.create_future()
    after_close: list[Message] = []
    closed = [False]

    def handler(_key: str, msg: Message) -> None:
        if closed[0]:
            after_close.append(msg)
        _settle(loop, first)

    with anyio.fail_after(PATIENCE_S):
        async with transport_pair() as (a, b):
            a.subscribe_inline(KEY, handler)
            async with anyio.create_task_group() as tg:
                tg.start_soon(_publish_until, b, loop.create_future())
                await first
                # the loop busy (lock held) while samples keep coming, then the close
                for _ in range(200_000):
                    pass
                await a.aclose()
                closed[0] = True
                await asyncio.sleep(0.05)
                tg.cancel_scope.cancel()
    assert after_close == []


# --- in a node ---------------------------------------------------------------------

@dataclasses.dataclass(frozen=True, slots=True)
class _WakerParams:
    wakes: int = 3


class _Waker(Process):
    """Wakes its own step from its arrival handler; ends the run after ``wakes`` steps."""

    Params: ClassVar[type[Any]] = _WakerParams
    base_rate_hz: ClassVar[float] = 0.01  # steps only when woken
    input_ports = (peer.PEER_PING,)

    async def on_start(self) -> None:
        self.on_arrival(peer.PEER_PING, self._arrived)
        self.woken = 0
        self.threads: set[int] = set()

    def _arrived(self, _ping: peer.PeerPing) -> None:
        self.threads.add(threading.get_ident())
        self.ctx.wake()

    async def step(self) -> None:
        self.woken += 1
        if self.woken > self.params.wakes:  # the first step is the start's
            self.end_run({"threads": len(self.threads)})


def _zenoh_node(actors: list[dict[str, Any]], registry: ComponentRegistry) -> Any:
    config = config_from_mapping({
        "swarm": {"robot": "t", "name": "t"}, "clock": {"mode": "real"},
        "scheduling": {"min_period_s": 0.0005}, "actors": actors}, registry=registry)
    transport = ZenohTransport(
        ZenohSettings(listen=(f"tcp/127.0.0.1:{free_port()}",), multicast_scouting=False),
        Codec(MessageRegistry.with_plugins()))
    return make_node(config, virtual=False, registry=registry, transport=transport)


@pytest.mark.zenoh
def test_a_node_actor_notes_arrivals_off_the_loop_and_ends_the_run_from_there() -> None:
    registry = ComponentRegistry(peer.COMPONENTS)
    node = _zenoh_node([
        {"kind": "bench.peer_sender", "name": "sender"},
        {"kind": "bench.peer_receiver", "name": "receiver",
         "params": {"messages": 20, "warmup": 5}},
    ], registry)
    anyio.run(node.run, PATIENCE_S)
    assert node.ended_by == "receiver"
    assert node.result["seqs"] == list(range(6, 26))
    assert all(x >= 0 for x in node.result["latencies_us"])


@pytest.mark.zenoh
def test_an_arrival_handler_wakes_its_actors_step() -> None:
    registry = ComponentRegistry({**peer.COMPONENTS, "t.waker": _Waker})
    node = _zenoh_node([
        {"kind": "bench.peer_sender", "name": "sender", "params": {"receiver": "waker"}},
        {"kind": "t.waker", "name": "waker"},
    ], registry)
    anyio.run(node.run, PATIENCE_S)
    assert node.ended_by == "waker"
    assert node.result == {"threads": 1}  # every arrival on zenoh's one callback thread
