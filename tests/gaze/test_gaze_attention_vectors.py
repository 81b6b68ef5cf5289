"""The plain-float 3-vector helpers the arc search's oracle uses (``oracle_attention``, the
product's until the arc search moved into the native core) and the native index-tip mean,
against the NumPy they replaced, on random input: the tips are the same bits; the vectors
agree to rounding (numpy's dot fuses multiply-adds, plain Python cannot), and NaN, inf,
zero-length and huge vectors give what the oracle gives."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.gaze import attention
from actors.gaze.messages import MarkerFrame
from tests.gaze import oracle_attention as oracle

finite = st.floats(-10.0, 10.0, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)
wild = st.one_of(finite, anything, st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300]))
vec_finite = st.tuples(finite, finite, finite).map(lambda t: np.array(t, dtype=np.float64))
vec_wild = st.tuples(wild, wild, wild).map(lambda t: np.array(t, dtype=np.float64))
vec = st.one_of(vec_finite, vec_wild, st.just(np.zeros(3)))


def _close(a: Any, b: Any, tol: float = 1e-12) -> bool:
    """Equal, or both NaN, or within tol relative to the magnitude, element by element."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        return False
    with np.errstate(invalid="ignore", over="ignore"):
        same_nan = np.isnan(x) == np.isnan(y)
        ok = np.isnan(x) | (x == y) | (np.abs(x - y) <= tol * np.maximum(1.0, np.abs(y)))
    return bool(same_nan.all() and ok.all())


@settings(max_examples=400, deadline=None)
@given(vec)
def test_unit_and_norm_are_numpys(v: np.ndarray) -> None:
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        want_u, want_n = oracle.unit(v), oracle.norm(v)
    got_u, got_n = oracle._unit(v), oracle._norm(v)
    assert got_u.shape == (3,) and got_u.dtype == np.float64
    assert _close(got_u, want_u) and _close(got_n, want_n)


@settings(max_examples=400, deadline=None)
@given(vec, vec)
def test_angle_and_cross_are_numpys(a: np.ndarray, b: np.ndarray) -> None:
    with np.errstate(invalid="ignore", over="ignore"):
        want_c, want_a = oracle.cross(a, b), oracle.angle(a, b)
        mag = float(np.abs(a) @ np.abs(b))
    got_c = oracle._cross(a, b)
    assert got_c.dtype == np.float64 and _close(got_c, want_c, 0.0)  # no sums: same bits
    if np.isfinite(a).all() and np.isfinite(b).all() and mag < 1e200:
        # the arc search's plain-float dot against numpy's (which may fuse multiply-adds)
        assert math.isclose(oracle._dot(a, b), float(np.dot(a, b)), rel_tol=1e-9,
                            abs_tol=1e-12 * (1.0 + mag))
        # acos is steep near +-1: compare the cosines, not the angles
        assert math.isclose(math.cos(oracle._angle(a, b)), math.cos(want_a),
                            rel_tol=1e-9, abs_tol=1e-12 * (1.0 + mag))
    else:
        assert math.isnan(oracle._angle(a, b)) == math.isnan(want_a)


@settings(max_examples=400, deadline=None)
@given(vec, vec_finite, st.one_of(finite, wild))
def test_rotate_is_rodrigues_as_numpy_did_it(v: np.ndarray, axis: np.ndarray, ang: float
                                             ) -> None:
    with np.errstate(invalid="ignore", over="ignore"):
        k = oracle.unit(axis)
        if math.isinf(ang):  # math.cos(inf) raises in both; the callers pass finite angles
            for rot in (oracle.rotate, oracle.rotate_floats):
                with pytest.raises(ValueError, match="math domain error"):
                    rot(v, k, ang)
            return
        want = oracle.rotate(v, k, ang)
        got = oracle.rotate_floats(v, k, ang)
    scale = 1.0 + float(np.abs(v).max()) if np.isfinite(v).all() else 1.0
    assert got.shape == (3,) and _close(got / scale, want / scale)


def test_rotate_turns_a_vector_about_an_axis() -> None:
    got = oracle.rotate_floats(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), math.pi / 2)
    assert np.allclose(got, [0.0, 1.0, 0.0], atol=1e-15)
    zero = oracle._unit(np.zeros(3))
    assert np.isnan(zero).all()


positions = st.lists(st.one_of(finite, anything), min_size=6, max_size=6)


@st.composite
def frames(draw: Any) -> list[MarkerFrame]:
    out = []
    for k in range(draw(st.integers(0, 30))):
        full = np.zeros((28, 3), dtype=np.float32)
        with np.errstate(over="ignore"):  # a huge float64 is inf in float32, as in a frame
            tips = np.asarray(draw(positions), dtype=np.float32).reshape(2, 3)
        full[attention.L_INDEX:attention.R_INDEX + 1] = tips
        valid = np.zeros(28, dtype=bool)
        valid[attention.L_INDEX] = draw(st.booleans())
        valid[attention.R_INDEX] = draw(st.booleans())
        out.append(MarkerFrame(float(k), full, valid))
    return out


@settings(max_examples=300, deadline=None)
@given(frames())
def test_index_tips_are_the_same_bits_as_numpys_mean(fs: list[MarkerFrame]) -> None:
    with np.errstate(invalid="ignore", over="ignore"):
        want = oracle.index_tips(fs)
    got = attention.index_tips(fs)
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert _close(g, w, 0.0)


def test_index_tips_of_no_frames_is_none_seen() -> None:
    assert attention.index_tips([]) == []
