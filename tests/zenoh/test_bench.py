"""The zenoh benchmark's segment bookkeeping (no zenoh: marks and reports only)."""

from __future__ import annotations

import json
import queue
from typing import Any

from eica_async import Codec
from transports.zenoh import bench


def test_a_repeated_old_mark_neither_ends_nor_resets_a_later_segment() -> None:
    lines: list[str] = []
    counter = bench._Counter(lines.append)
    for _ in range(3):
        counter.hit()
    counter.mark(1)
    counter.mark(1)  # the driver's repeat, still in flight: ignored
    for _ in range(5):
        counter.hit()
    counter.mark(1)  # a late copy inside segment 2: must not cut it short
    for _ in range(2):
        counter.hit()
    counter.mark(2)
    reports = [json.loads(line) for line in lines]
    assert [(r["seg"], r["count"]) for r in reports] == [(1, 3), (2, 7)]


class _FakePeer(bench._Peer):
    def __init__(self) -> None:  # no process: only the report queue
        self.reports: queue.Queue[dict[str, Any]] = queue.Queue()


def test_the_driver_takes_the_report_of_its_own_segment() -> None:
    peer = _FakePeer()
    for seg, count in ((1, 10), (1, 0), (2, 20)):
        peer.reports.put({"seg": seg, "count": count, "wall": 1.0, "cpu": 0.0})
    assert peer.try_report(0.1, 2) == {"seg": 2, "count": 20, "wall": 1.0, "cpu": 0.0}
    assert peer.try_report(0.01, 3) is None


def test_every_segment_has_a_distinct_mark() -> None:
    marks = {Codec().encode(bench._mark(seg)) for seg in range(bench.MAX_SEGMENTS)}
    assert len(marks) == bench.MAX_SEGMENTS
    assert all(Codec().encode(bench._message(i)) not in marks for i in range(64))
