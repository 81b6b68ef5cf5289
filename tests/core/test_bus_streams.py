"""A stream's overflow policies keep what they say and count every drop and refusal."""

from __future__ import annotations

from eica_async._core.bus import Overflow, Slot, Stream
from eica_async._core.messages import SafeStop, Sample


def _s(i: int) -> Sample:
    return Sample(stamp=float(i), values={})


def test_drop_oldest_keeps_the_newest_and_counts_the_drops() -> None:
    woken: list[int] = []
    stream = Stream(Sample, 3, Overflow.DROP_OLDEST, on_push=lambda: woken.append(1))
    for i in range(7):
        stream.push("k", _s(i))
    stream.push("k", SafeStop(reason="x", stamp=0.0))  # the wrong type: refused, counted
    assert [m.stamp for m in stream.drain()] == [4.0, 5.0, 6.0]
    assert (stream.stats.received, stream.stats.dropped, stream.stats.wrong_type) == (7, 4, 1)
    assert len(woken) == 7 and len(stream) == 0
    stream.push("k", _s(9))
    assert stream.receive_nowait() == _s(9) and stream.receive_nowait() is None


def test_drop_newest_keeps_what_is_queued() -> None:
    stream = Stream(Sample, 3, Overflow.DROP_NEWEST)
    for i in range(7):
        stream.push("k", _s(i))
    assert [m.stamp for m in stream.drain()] == [0.0, 1.0, 2.0]
    assert (stream.stats.received, stream.stats.dropped) == (7, 4)


def test_a_slot_keeps_the_latest_and_its_key() -> None:
    slot = Slot(Sample)
    slot.push("a/1", _s(1))
    slot.push("a/2", _s(2))
    slot.push("a/3", SafeStop(reason="x", stamp=0.0))
    assert (slot.value, slot.key, slot.count, slot.wrong_type) == (_s(2), "a/2", 2, 1)
