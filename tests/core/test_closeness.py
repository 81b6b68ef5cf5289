"""Messages equal but for their floats' last bits (another CPU) are told from changed ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from eica_async import Action
from eica_async.record import Entry, Replayed, equivalent
from eica_async.record._closeness import difference
from eica_async.record._replay import diff
from eica_async.record._sessions import _codec


def _action(value: float, channel: str = "head") -> Action:
    return Action(channel, {"yaw": value, "pitch": 0.25}, "plan", 0.5, 1.0, 0.2)


@given(st.floats(-1e6, 1e6, allow_nan=False))
def test_one_ulp_apart_is_a_tiny_difference(x: float) -> None:
    gap = difference(_action(x), _action(math.nextafter(x, math.inf)))
    assert gap is not None and gap <= 2.3e-16


def test_what_is_not_a_float_must_be_equal() -> None:
    assert difference(_action(1.0), _action(1.0)) == 0.0
    assert difference(_action(1.0), _action(1.0, channel="eyes")) is None
    assert difference({"n": 1}, {"n": 2}) is None
    assert difference({"a": 1.0}, {"b": 1.0}) is None
    assert difference([1.0], [1.0, 2.0]) is None
    assert difference(1.0, 1) is None  # a type change is a change


def test_arrays_compare_by_shape_nan_pattern_and_values() -> None:
    a = np.array([[0.0, 1.0], [np.nan, 1e9]])
    assert difference(a, a.copy()) == 0.0
    b = a.copy()
    b[1, 1] = 1e9 + 1.0
    assert difference(a, b) == pytest.approx(1e-9)  # relative for large values
    b = a.copy()
    b[0, 0] = 1e-12
    assert difference(a, b) == pytest.approx(1e-12)  # absolute near zero
    b = a.copy()
    b[1, 0] = 0.0
    assert difference(a, b) is None  # a NaN that is no longer one
    assert difference(a, a[:1]) is None
    assert difference(np.array([1, 2]), np.array([1, 3])) is None


def _run(values: list[float], replayed: list[float], t_shift: int = 0) -> Replayed:
    codec = _codec()

    def entries(vals: list[float], shift: int) -> list[Entry]:
        return [Entry("eica/r/action/p", i * 10_000_000 + shift, i, codec.encode(_action(v)))
                for i, v in enumerate(vals)]

    return Replayed(entries(values, 0), entries(replayed, t_shift), 0, 1.0, {})


def test_a_replay_equal_but_for_last_bits_is_equivalent() -> None:
    base = [0.1 * i for i in range(10)]
    nudged = [math.nextafter(v, math.inf) for v in base]
    assert equivalent(_run(base, base), 0.0)
    assert equivalent(_run(base, nudged), 1e-9)
    assert not equivalent(_run(base, nudged), 1e-18)
    assert not equivalent(_run(base, [v + 1e-3 for v in base]), 1e-9)
    assert not equivalent(_run(base, base, t_shift=1), 1e-9)  # a time that moved
    assert not equivalent(_run(base, base[:-1]), 1e-9)  # a message that went missing
    [topic] = diff(_run(base, nudged).recorded_outputs, _run(base, nudged).outputs, _codec())
    assert topic.differing and topic.float_difference is not None
    assert topic.float_difference <= 2.3e-16
