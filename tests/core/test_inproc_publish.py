"""The in-process publish path: each key's route, its order and counts, roundtrip mode and
closing; and a bus hands a key's QoS to a transport that takes one."""

from __future__ import annotations

import anyio
import pytest

from eica_async import ClosedError, QoS
from eica_async._core.bus import Bus
from eica_async._core.messages import Message, SafeStop, Sample
from eica_async._core.topics import Category
from transports.inproc import InProcTransport


def _s(i: int) -> Sample:
    return Sample(stamp=float(i), values={"v": float(i)})


def test_handlers_run_in_subscription_order_and_are_counted() -> None:
    t = InProcTransport()
    bus = Bus(t, "r")
    key = bus.key(Category.SENSOR, "x")
    seen: list[str] = []
    t.subscribe(key, lambda k, m: seen.append("a"))
    slot = bus.slot("eica/r/sensor/*", Sample)
    t.subscribe("eica/**", lambda k, m: seen.append("c"))
    stream = bus.stream(key, Sample, 2)
    bus.publish(key, _s(1))
    bus.publish(bus.key(Category.SENSOR, "nobody-else"), _s(2))
    assert seen == ["a", "c", "c"]
    assert (slot.count, slot.key, len(stream)) == (2, "eica/r/sensor/nobody-else", 1)
    assert (t.stats.published, t.stats.delivered) == (2, 6)
    bus.publish(bus.key(Category.PERCEPT, "none"), _s(3))  # only the "**" handler
    assert (t.stats.published, t.stats.delivered) == (3, 7)


def test_a_route_follows_subscriptions_made_and_closed() -> None:
    t = InProcTransport()
    bus = Bus(t, "r")
    key = bus.key(Category.STATE, "x")
    bus.publish(key, _s(0))  # no route yet: counted, delivered to nobody
    first = bus.slot(key, Sample)
    bus.publish(key, _s(1))
    second = bus.slot(key, Sample)
    bus.publish(key, _s(2))
    assert first.subscription is not None
    first.subscription.close()
    bus.publish(key, _s(3))
    assert (first.count, second.count) == (2, 2)
    assert (t.stats.published, t.stats.delivered) == (4, 4)


def test_roundtrip_decodes_a_copy_and_skips_encoding_for_nobody() -> None:
    t = InProcTransport(roundtrip=True)
    bus = Bus(t, "r")
    key = bus.key(Category.SENSOR, "x")
    bus.publish(key, _s(0))  # nobody listens: nothing to encode
    slot = bus.slot(key, Sample)
    msg = _s(1)
    bus.publish(key, msg)
    assert slot.value == msg and slot.value is not msg
    assert (t.stats.published, t.stats.delivered, t.stats.rejected) == (2, 1, 0)


def test_wrong_types_are_counted_by_the_inbox_not_refused_by_the_route() -> None:
    t = InProcTransport()
    bus = Bus(t, "r")
    key = bus.key(Category.SAFETY, "x")
    slot = bus.slot(key, Sample)
    bus.publish(key, SafeStop(reason="x", stamp=0.0))
    assert (slot.count, slot.wrong_type, t.stats.delivered) == (0, 1, 1)


def test_a_closed_transport_refuses_publish_and_subscribe() -> None:
    t = InProcTransport()
    bus = Bus(t, "r")
    key = bus.key(Category.SENSOR, "x")
    bus.slot(key, Sample)
    bus.publish(key, _s(0))
    anyio.run(t.aclose)
    with pytest.raises(ClosedError, match="transport closed"):
        bus.publish(key, _s(1))
    with pytest.raises(ClosedError, match="transport closed"):
        t.subscribe(key, lambda k, m: None)
    assert t.stats.published == 1


class _QoSRecorder(InProcTransport):
    ignores_qos = False

    def __init__(self) -> None:
        super().__init__()
        self.qos: list[QoS] = []

    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        self.qos.append(qos)
        super().publish(key, msg, qos)


def test_a_transport_that_takes_qos_gets_each_keys() -> None:
    t = _QoSRecorder()
    bus = Bus(t, "r")
    for category in (Category.SENSOR, Category.CONTROL, Category.PERCEPT, Category.SENSOR):
        bus.publish(bus.key(category, "x"), _s(0))
    bus.publish("not/an/eica/key", _s(0))
    assert t.qos == [QoS.SENSOR, QoS.CONTROL, QoS.DEFAULT, QoS.SENSOR, QoS.DEFAULT]
    assert t.stats.published == 5
