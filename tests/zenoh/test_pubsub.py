"""Two zenoh sessions in one process: delivery, QoS, bus styles, presence, hostile input."""

from __future__ import annotations

import threading
from typing import Any

import anyio
import msgpack
import pytest
import zenoh
from zenoh_helpers import PATIENCE_S, Recorder, block_loop_until, eventually, synced, transport_pair

from eica_async import (
    Action,
    Bus,
    ClosedError,
    Codec,
    Limits,
    QoS,
    ReflexAction,
    Sample,
    TransportError,
)
from eica_async.lowlevel import Subscription
from transports.zenoh import HandoffSizes, ZenohTransport

pytestmark = [pytest.mark.zenoh, pytest.mark.anyio]


def sample(i: int) -> Sample:
    return Sample(stamp=float(i), values={"x": float(i)})


async def test_messages_flow_in_order_between_two_sessions() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        a.subscribe("eica/r/sensor/*", rec)
        await synced(a, b)
        published, delivered = b.stats.published, a.stats.delivered
        for i in range(200):
            b.publish("eica/r/sensor/s", sample(i), QoS.SENSOR)
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 200)
        assert [m.stamp for _, m in rec.items] == [float(i) for i in range(200)]
        assert {k for k, _ in rec.items} == {"eica/r/sensor/s"}
        assert b.stats.published - published == 200
        assert a.stats.delivered - delivered == 200
        assert a.counters()["dropped"] == 0


async def test_qos_classes_map_to_zenoh_priority_express_and_congestion() -> None:
    async with transport_pair() as (a, b):
        seen: dict[str, tuple[zenoh.Priority, bool, zenoh.CongestionControl]] = {}
        done = threading.Event()

        def raw(s: zenoh.Sample) -> None:  # a foreign subscriber, on zenoh's thread
            seen[str(s.key_expr)] = (s.priority, s.express, s.congestion_control)
            if len(seen) == 4:
                done.set()

        sub = a.session.declare_subscriber("eica/r/**", raw)
        bus = Bus(b, "r")
        msg = ReflexAction(channel="head", command={"pan": 0.1}, source="startle",
                           stamp=0.0, hold=0.5)
        keys = [bus.key(c, "k") for c in ("reflex", "control", "percept", "sensor")]
        await synced(a, b)
        for key in keys:
            bus.publish(key, msg)
        assert await anyio.to_thread.run_sync(done.wait, 5.0)
        sub.undeclare()
        P, CC = zenoh.Priority, zenoh.CongestionControl
        assert seen == {
            keys[0]: (P.REAL_TIME, True, CC.BLOCK),
            keys[1]: (P.INTERACTIVE_HIGH, True, CC.BLOCK),
            keys[2]: (P.DATA, False, CC.BLOCK),
            keys[3]: (P.DATA_LOW, False, CC.DROP),
        }


async def test_bus_streams_and_slots_over_zenoh() -> None:
    async with transport_pair() as (a, b):
        rx, tx = Bus(a, "r"), Bus(b, "r")
        actions = rx.stream(rx.key("action", "*"), Action, maxsize=64)
        pose = rx.slot(rx.key("sensor", "pose"), Sample)
        done = Recorder()
        a.subscribe(rx.key("sensor", "done"), done)
        await synced(a, b)
        for i in range(10):
            tx.publish(tx.key("action", "plan"), Action(
                channel="head", command={"pan": 0.1 * i}, source="plan", intentionality=0.5,
                stamp=float(i), ttl=1.0))
            tx.publish(tx.key("sensor", "pose"), sample(i))
        tx.publish(tx.key("sensor", "done"), sample(-1))
        with anyio.fail_after(PATIENCE_S):
            await done.until(lambda items: len(items) == 1)
            # Other keys may still be in flight: they travel at other priorities.
            await eventually(lambda: len(actions) == 10 and pose.count == 10)
        assert [m.stamp for m in actions.drain()] == [float(i) for i in range(10)]
        assert pose.value == sample(9)
        assert pose.key == "eica/r/sensor/pose"


async def test_presence_appears_and_vanishes() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        a.watch_presence("eica/r/actor/*", rec)
        token = b.declare_presence("eica/r/actor/gaze")
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: ("eica/r/actor/gaze", True) in items)
        assert "eica/r/actor/gaze" in a.peers("eica/r/**")
        assert a.peers("eica/other/**") == set()
        token.close()
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: ("eica/r/actor/gaze", False) in items)
        assert rec.items == [("eica/r/actor/gaze", True), ("eica/r/actor/gaze", False)]
        assert "eica/r/actor/gaze" not in a.peers("eica/**")


async def test_presence_vanishes_when_the_session_closes() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        a.watch_presence("eica/**", rec)
        b.declare_presence("eica/r/actor/x")
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: ("eica/r/actor/x", True) in items)
        await b.aclose()
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: ("eica/r/actor/x", False) in items)
        with pytest.raises(ClosedError):
            b.publish("eica/r/sensor/s", sample(0))


async def test_a_plain_zenoh_subscriber_reads_our_payloads_with_msgpack() -> None:
    async with transport_pair() as (a, b):
        got: list[tuple[object, bytes | None]] = []
        done = threading.Event()

        def plain(s: zenoh.Sample) -> None:
            att = s.attachment
            got.append((msgpack.unpackb(s.payload.to_bytes()),
                        att.to_bytes() if att is not None else None))
            done.set()

        a.session.declare_subscriber("eica/r/action/plan", plain)
        await synced(a, b)
        b.publish("eica/r/action/plan", Action(
            channel="head", command={"pan": 0.25}, source="plan", intentionality=0.75,
            stamp=2.0, ttl=0.1))
        assert await anyio.to_thread.run_sync(done.wait, 5.0)
        payload, att = got[0]
        assert payload == {"_t": "eica.Action", "_v": 1, "channel": "head",
                           "command": {"pan": 0.25}, "source": "plan",
                           "intentionality": 0.75, "stamp": 2.0, "ttl": 0.1}
        assert att is not None and len(att) == 16 and int.from_bytes(att[8:], "little") == 1


async def test_foreign_garbage_is_rejected_and_counted_good_messages_still_arrive() -> None:
    codec = Codec(limits=Limits(max_bytes=4096))
    async with transport_pair(codec_a=codec) as (a, b):
        bus = Bus(a, "r")
        stream = bus.stream(bus.key("sensor", "*"), Sample, maxsize=1000)
        foreign = b.session.declare_publisher("eica/r/sensor/s")
        good = [Codec().encode(sample(i)) for i in range(5)]
        bad = [
            b"\xc1garbage",                                   # never-used msgpack byte
            b"\xdd\xff\xff\xff\xff",                          # array header claiming 2^32 items
            b"\x91" * 2000 + b"\xc0",                         # 2,000-deep nesting
            msgpack.packb([1, 2, 3]),                         # not a map
            msgpack.packb({"_t": "eica.Nope", "_v": 1}),      # unknown type
            msgpack.packb({"_t": "eica.Sample", "_v": 1, "stamp": "noon", "values": {}}),
            msgpack.packb({"_t": "eica.Sample", "_v": 1, "stamp": 1.0, "values": {"x": "y"}}),
            msgpack.packb({"_t": "eica.Sample", "_v": 9, "stamp": 1.0, "values": {}}),
            msgpack.packb({"_t": "eica.Sample", "_v": 1, "stamp": 1.0}),
            msgpack.packb({"_t": "eica.Sample", "_v": 1, "stamp": 1.0, "values": {},
                           "extra": 1}),
            Codec().encode(Sample(stamp=1.0, values={f"k{i}": 1.0 for i in range(600)})),  # big
            b"",
        ]
        assert len(bad[-2]) > 4096
        await synced(a, b)
        for i, payload in enumerate(bad):
            foreign.put(payload)
            foreign.put(good[i % len(good)])
        foreign.put(msgpack.packb({"_t": "eica.Sample", "_v": 1, "stamp": 99.0, "values": {}}))
        with anyio.fail_after(PATIENCE_S):
            await eventually(lambda: len(stream) == len(bad) + 1)
        received = stream.drain()
        assert [m.stamp for m in received][-1] == 99.0
        assert [m.stamp for m in received[:-1]] == [float(i % 5) for i in range(len(bad))]
        assert a.stats.rejected == len(bad)
        assert a.counters()["handler_errors"] == 0


async def test_a_failing_handler_is_counted_and_does_not_stall_delivery() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()

        def flaky(key: str, msg: Sample) -> None:
            if msg.stamp == 0.0:
                raise RuntimeError("handler bug")
            rec(key, msg)

        a.subscribe("eica/r/percept/p", flaky)  # type: ignore[arg-type]
        await synced(a, b)
        for i in range(3):
            b.publish("eica/r/percept/p", sample(i))
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 2)
        assert a.counters()["handler_errors"] == 1


async def _foreign_sensor(a: ZenohTransport, b: ZenohTransport, rec: Recorder,
                          **qos: Any) -> zenoh.Publisher:
    """``rec`` subscribed on ``a`` to ``eica/r/sensor/s``, and a raw zenoh publisher of ``b``
    on that key (``qos``: its options), once the subscription is routed to ``b``."""
    a.subscribe("eica/r/sensor/s", rec)
    foreign = b.session.declare_publisher("eica/r/sensor/s", **qos)
    await synced(a, b)
    return foreign


async def test_handoff_overflow_is_counted_per_qos() -> None:
    async with transport_pair(handoff=HandoffSizes(sensor=8)) as (a, b):
        rec = Recorder()
        # Block, not zenoh's default Drop: on a loaded machine the sender's own queue could
        # drop some of the burst, and the count would never reach 492.
        foreign = await _foreign_sensor(a, b, rec,
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        for i in range(500):
            foreign.put(Codec().encode(sample(i)))
        # Hold the loop thread (no drain can run) until zenoh's thread has handed
        # over all 500: 8 fit in the hand-off queue, the rest must be counted.
        block_loop_until(lambda: a.counters()["handoff_overflow"] == 492, timeout=PATIENCE_S,
                         state=lambda: {"counters": a.counters(),
                                        "queued": len(a._handoff.inboxes[QoS.SENSOR].items)})
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 8)
        assert [m.stamp for _, m in rec.items] == [float(i) for i in range(8)]
        counters = a.counters()
        assert counters["handoff_overflow"] == counters["handoff_overflow_sensor"] == 492
        assert a.stats.handoff_overflow == 492


async def test_sequence_gaps_are_counted_as_dropped() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        foreign = await _foreign_sensor(a, b, rec)
        sender = b"\x01" * 8
        for seq in (1, 2, 5, 6, 10):  # 3, 4 and 7..9 never sent: 5 lost
            foreign.put(Codec().encode(sample(seq)), attachment=sender + seq.to_bytes(8, "little"))
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 5)
        counters = a.counters()
        assert counters["dropped"] == 5
        assert counters["dropped_sensor"] == 5
        assert a.stats.dropped == 5


async def test_sequence_tracking_survives_restarts_and_ignores_foreign_attachments() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        foreign = await _foreign_sensor(a, b, rec)
        sender = b"\x02" * 8
        # 1..3, the sender restarts at 1, then skips 3: one lost; a 15-byte attachment
        # is not ours and counts for nothing.
        for i, seq in enumerate((1, 2, 3, 1, 2, 4)):
            foreign.put(Codec().encode(sample(i)), attachment=sender + seq.to_bytes(8, "little"))
        foreign.put(Codec().encode(sample(6)), attachment=b"\x03" * 15)
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 7)
        assert a.counters()["dropped"] == 1
        (entry,) = a.accounting()["subscriptions"]["eica/r/sensor/s"]
        assert entry["senders"] == {sender.hex(): [1, 4, 6]}
        assert entry["delivered"] == 7


async def test_closing_a_subscription_during_a_flood_neither_deadlocks_nor_delivers_after() -> None:
    async with transport_pair() as (a, b):
        rec = Recorder()
        sub = a.subscribe("eica/r/sensor/s", rec)
        await synced(a, b)
        payload = Codec().encode(sample(1))
        foreign = b.session.declare_publisher("eica/r/sensor/s")
        stop = threading.Event()

        def flood() -> None:
            while not stop.is_set():
                foreign.put(payload)

        with anyio.fail_after(PATIENCE_S):
            async with anyio.create_task_group() as tg:
                tg.start_soon(anyio.to_thread.run_sync, flood)
                await rec.until(lambda items: len(items) >= 100)
                sub.close()
                seen = len(rec.items)
                await anyio.sleep(0.1)
                stop.set()
        assert len(rec.items) == seen


async def test_use_before_start_and_after_close_raises() -> None:
    async with transport_pair() as (a, _b):
        fresh = ZenohTransport(a.settings, Codec())
        with pytest.raises(TransportError, match="not started"):
            fresh.subscribe("eica/**", Recorder())
        with pytest.raises(TransportError, match="cannot subscribe"):
            a.subscribe("eica//bad", Recorder())
        await a.aclose()
        with pytest.raises(ClosedError):
            a.declare_presence("eica/r/actor/x")


_INTEGRATOR = "eica/r/alive/integrator"


async def _watching(a: ZenohTransport, b: ZenohTransport) -> tuple[Recorder, Subscription]:
    """``a`` watches the presence of an integrator ``b`` declares, once it is seen."""
    rec = Recorder()
    a.watch_presence("eica/r/alive/*", rec)
    token = b.declare_presence(_INTEGRATOR)
    with anyio.fail_after(PATIENCE_S):
        await rec.until(lambda items: (_INTEGRATOR, True) in items)
    return rec, token


async def test_a_late_gone_for_a_token_still_alive_is_taken_back() -> None:
    # Across a cut link zenoh has delivered the old token's "gone" after the new token's
    # "alive" (same key): the transport asks zenoh again a little later.
    async with transport_pair() as (a, b):
        rec, _ = await _watching(a, b)
        tracker = a._tracker
        assert tracker is not None
        tracker.deliver(_INTEGRATOR, False)  # the late "gone", as zenoh's thread hands it over
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 3)
        assert rec.items == [(_INTEGRATOR, True), (_INTEGRATOR, False), (_INTEGRATOR, True)]
        assert _INTEGRATOR in a.peers("eica/**")


async def test_a_real_gone_stays_gone_after_the_recheck() -> None:
    async with transport_pair() as (a, b):
        rec, token = await _watching(a, b)
        token.close()
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: (_INTEGRATOR, False) in items)
            await eventually(lambda: a.counters()["presence_rechecks"] == 1)
        assert rec.items == [(_INTEGRATOR, True), (_INTEGRATOR, False)]
        assert _INTEGRATOR not in a.peers("eica/**")
