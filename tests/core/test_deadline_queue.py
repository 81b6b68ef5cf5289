"""The virtual scheduler's native queue (``_native.DeadlineQueue``, decision 0166) against
the queue it replaced, kept here as the oracle: a heap of distinct deadlines (plain floats)
with a FIFO bucket each. Any mix of pushes, front pushes and pops gives the same entries in
the same order; deadlines include -0.0, infinities and huge values."""

from __future__ import annotations

import gc
import heapq
import weakref
from collections import deque
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from eica_async._native import DeadlineQueue


class BucketQueue:
    """The oracle: 0219's deadline heap and buckets (``VirtualScheduler`` at fc08d6e)."""

    def __init__(self) -> None:
        self._deadlines: list[float] = []
        self._buckets: dict[float, deque[tuple[int, Any]]] = {}

    def _bucket(self, when: float) -> deque[tuple[int, Any]]:
        bucket = self._buckets.get(when)
        if bucket is None:
            bucket = self._buckets[when] = deque()
            heapq.heappush(self._deadlines, when)
        return bucket

    def push(self, when: float, gen: int, h: Any) -> None:
        self._bucket(when).append((gen, h))

    def push_first(self, when: float, gen: int, h: Any) -> None:
        self._bucket(when).appendleft((gen, h))

    def pop(self) -> tuple[float, int, Any]:
        when = self._deadlines[0]
        bucket = self._buckets[when]
        gen, h = bucket.popleft()
        if not bucket:
            heapq.heappop(self._deadlines)
            del self._buckets[when]
        return when, gen, h

    def __len__(self) -> int:
        return sum(len(b) for b in self._buckets.values())


#: few distinct deadlines, so that many entries share one
_WHEN = st.sampled_from([0.0, -0.0, 0.01, 0.02, 1e300, -1e300, float("inf"),
                         float("-inf"), 5e-324]) | st.floats(allow_nan=False)
_OPS = st.lists(st.one_of(
    st.tuples(st.just("push"), _WHEN, st.integers(-1, 2**62)),
    st.tuples(st.just("first"), _WHEN, st.integers(-1, 2**62)),
    st.tuples(st.just("pop"), st.just(0.0), st.just(0)),
), max_size=200)


@given(_OPS)
def test_the_native_queue_serves_as_the_buckets_do(ops: list[tuple[str, float, int]]) -> None:
    native, oracle = DeadlineQueue(), BucketQueue()
    for i, (op, when, gen) in enumerate(ops):
        if op == "pop":
            if not oracle:
                assert not native
                with pytest.raises(IndexError):
                    native.pop()
                continue
            w, g, h = native.pop()
            ow, og, oh = oracle.pop()
            assert (w, g, h) == (ow, og, oh)
        elif op == "push":
            native.push(when, gen, i)
            oracle.push(when, gen, i)
        else:
            native.push_first(when, gen, i)
            oracle.push_first(when, gen, i)
        assert len(native) == len(oracle)
    while oracle:
        assert native.pop() == oracle.pop()
    assert len(native) == 0


def test_an_empty_queue_is_false_and_pops_an_index_error() -> None:
    q = DeadlineQueue()
    assert not q and len(q) == 0
    with pytest.raises(IndexError, match="empty"):
        q.pop()
    q.push(1.0, 0, "a")
    assert q and q.pop() == (1.0, 0, "a")


def test_nan_goes_after_every_deadline() -> None:
    q = DeadlineQueue()
    q.push(float("nan"), 0, "nan")
    q.push(float("inf"), 0, "inf")
    q.push(0.0, 0, "zero")
    assert [q.pop()[2] for _ in range(3)] == ["zero", "inf", "nan"]


def test_bad_arguments_are_type_errors() -> None:
    q = DeadlineQueue()
    with pytest.raises(TypeError):
        q.push("soon", 0, None)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        q.push(1.0, 0.5, None)  # type: ignore[arg-type]
    assert len(q) == 0


class _Holder:
    """An object that holds the queue that holds it (a handle, its actor, the scheduler)."""

    def __init__(self) -> None:
        self.queue = DeadlineQueue()
        self.queue.push(0.0, 0, self)


def test_a_cycle_through_the_queue_is_collected() -> None:
    holder = _Holder()
    ref = weakref.ref(holder)
    del holder
    gc.collect()
    assert ref() is None
