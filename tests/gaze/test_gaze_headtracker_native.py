"""Human-Head's native fit against the NumPy oracle it replaced (``oracle_headtracker``), on
random frames: generic poses with noise, missing markers and an outlier (equal to the
oracle's bits up to rounding), and anything at all, NaN, inf, huge values, degenerate layouts
(which must give a proper rotation or no pose, never an exception or a crash)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from actors.gaze import GazeInputError, HeadFitParams, HeadTracker
from actors.gaze.headpose import spread
from actors.gaze.headtracker import polar_rotation
from eica_async import EicaError
from tests.gaze import oracle_headtracker as oracle
from tests.gaze.test_gaze_headpose import LAYOUT, rotation

PARAMS = HeadFitParams()
finite = st.floats(-10.0, 10.0, allow_nan=False)
unit = st.floats(-1.0, 1.0, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)


def _proper(rot: np.ndarray) -> bool:
    return bool(np.isfinite(rot).all() and np.allclose(rot @ rot.T, np.eye(3), atol=1e-9)
                and abs(np.linalg.det(rot) - 1.0) < 1e-9)


def test_no_marker_subset_sits_on_the_spread_threshold() -> None:
    # The two implementations' eigenvalues differ by rounding: a subset whose spread were
    # within it of min_spread could be usable for one and not the other.
    for k in range(3, 9):
        for sub in itertools.combinations(range(8), k):
            pts = LAYOUT[list(sub)]
            s = float(spread((pts - pts.mean(axis=0))[None], np.array([k]))[0])
            assert abs(s - PARAMS.min_spread) > 1e-6


@settings(max_examples=100, deadline=None)
@given(q=st.tuples(unit, unit, unit, unit).filter(lambda q: sum(c * c for c in q) > 1e-3),
       t=st.tuples(finite, finite, finite),
       noise=st.sampled_from([0.0, 1e-4, 1e-3, 4e-3]),
       seed=st.integers(0, 2**32 - 1),
       outlier=st.one_of(st.none(), st.tuples(st.integers(0, 7),
                                               st.floats(0.05, 0.5), st.integers(0, 2))),
       missing=st.sets(st.integers(0, 7), max_size=5),
       reject=st.booleans())
def test_native_fit_equals_the_oracle_on_generic_frames(
        q: tuple[float, ...], t: tuple[float, float, float], noise: float, seed: int,
        outlier: tuple[int, float, int] | None, missing: set[int], reject: bool) -> None:
    rng = np.random.default_rng(seed)
    obs = LAYOUT @ rotation(np.array(q)).T + np.array(t) + rng.normal(scale=noise, size=(8, 3))
    if outlier is not None:
        obs[outlier[0], outlier[2]] += outlier[1]
    valid = np.ones(8, dtype=bool)
    valid[sorted(missing)] = False
    params = HeadFitParams(reject_outlier=reject)
    tracker = HeadTracker(LAYOUT, params)
    tracker.update(obs, valid, now=2.0)
    got, want = tracker.last_fit, oracle.fit(LAYOUT, obs, valid, params)
    assert got is not None
    assert (got.n_used, got.rejected) == (want.n_used, want.rejected)
    assert (got.pose is None) == (want.position is None)
    if got.pose is None:
        assert math.isnan(got.rms)
        return
    assert got.pose.time == 2.0
    np.testing.assert_allclose(got.pose.rotation, want.rotation, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.pose.position, want.position, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(tracker.cross, want.cross, rtol=1e-12, atol=1e-12)
    assert got.rms == pytest.approx(want.rms, rel=1e-9, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(obs=hnp.arrays(np.float64, (8, 3), elements=st.one_of(
           anything, st.sampled_from([0.0, 1e300, -1e300, 1e-300, 1e154]), finite)),
       valid=hnp.arrays(np.bool_, (8,)))
def test_native_fit_of_anything_is_a_proper_rotation_or_no_pose(
        obs: np.ndarray, valid: np.ndarray) -> None:
    tracker = HeadTracker(LAYOUT)
    tracker.update(obs, valid, now=0.0)
    got = tracker.last_fit
    assert got is not None
    usable = np.isfinite(obs).all(axis=1) & valid
    assert got.n_used == int(usable.sum()) - int(got.rejected >= 0)
    try:
        with np.errstate(all="ignore"):
            want = oracle.fit(LAYOUT, obs, valid, PARAMS)
    except np.linalg.LinAlgError:  # main raised this for sums that overflow: now no pose
        assert got.pose is None
        return
    if got.pose is None:
        # the oracle's only pose the native fit refuses: a cross-covariance gone non-finite
        assert want.position is None or not np.isfinite(want.cross).all()
        return
    assert want.position is not None
    assert _proper(got.pose.rotation)
    assert tracker.cross is not None and np.isfinite(tracker.cross).all()
    assert got.rms >= 0.0 or math.isinf(got.rms)


@settings(max_examples=100, deadline=None)
@given(h=hnp.arrays(np.float64, (3, 3), elements=st.floats(-1e6, 1e6)))
def test_polar_rotation_equals_the_oracle_where_it_is_determined(h: np.ndarray) -> None:
    rot = polar_rotation(h)
    assert _proper(rot)
    s = np.linalg.svd(h, compute_uv=False)
    d = 1.0 if np.linalg.det(h) >= 0.0 else -1.0
    # the rotation is unique, and well conditioned, when s2 + d s3 is not small against s1
    assume(s[0] > 0.0 and s[1] + d * s[2] > 1e-6 * s[0])
    np.testing.assert_allclose(rot, oracle.polar_rotation(h.copy()), rtol=0, atol=1e-7)


def test_polar_rotation_of_degenerate_matrices() -> None:
    np.testing.assert_array_equal(polar_rotation(np.zeros((3, 3))), np.eye(3))
    assert np.isnan(polar_rotation(np.full((3, 3), np.nan))).all()
    assert np.isnan(polar_rotation(np.diag([1.0, np.inf, 1.0]))).all()
    r = rotation(np.array([0.3, 0.1, -0.7, 0.2]))
    np.testing.assert_allclose(polar_rotation(r.T * 1e300), r, atol=1e-12)
    np.testing.assert_allclose(polar_rotation(r.T * 1e-300), r, atol=1e-12)
    # rank one (collinear points): some proper rotation, not an error
    assert _proper(polar_rotation(np.outer([1.0, 2.0, 3.0], [0.0, 1.0, 0.0])))
    with pytest.raises(GazeInputError, match=r"cross: expected shape \(3, 3\), got \(2, 3\)"):
        polar_rotation(np.zeros((2, 3)))


def test_collinear_and_empty_layouts() -> None:
    line = np.outer(np.arange(5.0), [0.01, 0.02, 0.0])
    tracker = HeadTracker(line)
    assert tracker.update(line + 1.0, None, now=0.0) is None
    assert tracker.last_fit is not None and tracker.last_fit.n_used == 5
    with pytest.raises(EicaError, match="layout"):
        HeadTracker(np.zeros((0, 3)))
    with pytest.raises(GazeInputError, match=r"layout: expected shape \(N, 3\), got \(4,\)"):
        HeadTracker(np.zeros(4))


def test_bad_frames_raise_the_gaze_error_with_its_message_and_are_counted() -> None:
    tracker = HeadTracker(LAYOUT)
    cases = [
        (np.zeros((0, 3)), None, r"observed: expected shape \(8, 3\), got \(0, 3\)"),
        (np.zeros((8, 2)), None, r"observed: expected shape \(8, 3\), got \(8, 2\)"),
        ([["a"] * 3] * 8, None, r"observed: not numeric"),
        (np.zeros((8, 3)), np.ones(7, dtype=bool), r"valid: expected shape \(8\), got \(7,\)"),
    ]
    for obs, valid, message in cases:
        with pytest.raises(GazeInputError, match=message):
            tracker.update(obs, valid, now=0.0)
    assert tracker.stats()["bad_input"] == len(cases)
    assert tracker.stats()["frames"] == 0


def test_views_lists_and_float32_frames_fit_as_float64_arrays() -> None:
    rng = np.random.default_rng(7)
    obs = LAYOUT @ rotation(rng.normal(size=4)).T + rng.normal(size=3)
    tracker = HeadTracker(LAYOUT)
    base = tracker.update(obs, None, now=0.0)
    assert base is not None
    wide = np.zeros((8, 6))
    wide[:, ::2] = obs  # a strided view
    for frame in (wide[:, ::2], obs.tolist(), obs.astype(np.float32), obs[::-1][::-1]):
        pose = tracker.update(frame, [True] * 8, now=1.0)
        assert pose is not None
        np.testing.assert_allclose(pose.rotation, base.rotation, atol=1e-5)
        np.testing.assert_allclose(pose.position, base.position, atol=1e-5)
