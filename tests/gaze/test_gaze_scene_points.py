"""Gaze-Map's scene points (native/src/scene.rs) against the plain-Python oracle: the same
bits on random frames (NaN, inf, huge values, markers missing, time going back), and
frames of the wrong shape refused."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eica_async import native
from tests.gaze.oracle_scene import ScenePoints

coord = st.one_of(st.floats(-5.0, 5.0),
                  st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0]))


@st.composite
def frames(draw: Any) -> list[tuple[float, np.ndarray, np.ndarray]]:
    out, now = [], 0.0
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    for _ in range(draw(st.integers(0, 25))):
        now += draw(st.sampled_from([0.0, 0.05, 0.05, 1.0, -0.1]))
        pos = np.zeros((28, 3), dtype=dtype)
        with np.errstate(over="ignore"):  # 1e300 is inf in float32, as in a frame
            pos[22:] = np.asarray(draw(st.lists(coord, min_size=18, max_size=18)),
                                  dtype=dtype).reshape(6, 3)
        valid = np.zeros(28, dtype=bool)
        valid[22:] = draw(st.lists(st.booleans(), min_size=6, max_size=6))
        out.append((now, pos, valid))
    return out


def _same(a: list[Any], b: list[Any]) -> bool:
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return x.shape == y.shape and bool(np.all((x == y) | (np.isnan(x) & np.isnan(y))))


@settings(max_examples=200, deadline=None)
@given(frames(), st.sampled_from([0.0, -1.0, 0.2, 1.0]))
def test_scene_points_are_the_oracles_bit_for_bit(fs: list[Any], tau: float) -> None:
    got, want = native.ScenePoints(22, 6, tau), ScenePoints(22, 6, tau)
    for now, pos, valid in fs:
        with np.errstate(all="ignore"):
            w = want.update(pos, valid, now)
        g = got.update(pos, valid, now)
        assert len(g) == len(w) and _same(g, w), (now, g, w)


def test_frames_of_the_wrong_shape_are_refused() -> None:
    pts = native.ScenePoints(22, 6, 1.0)
    with pytest.raises(ValueError, match=r"frame\.positions: expected shape \(M > 22, 3\)"):
        pts.update(np.zeros((20, 3)), np.ones(20, dtype=bool), 0.0)
    with pytest.raises(ValueError, match=r"frame\.valid: expected shape \(28,\)"):
        pts.update(np.zeros((28, 3)), np.ones(23, dtype=bool), 0.0)
    with pytest.raises(TypeError):
        pts.update(np.zeros((28, 3), dtype=np.int64), np.ones(28, dtype=bool), 0.0)
    assert pts.update(np.ones((28, 3)), np.ones(28, dtype=bool), 0.0) == [(1.0, 1.0, 1.0)] * 6
