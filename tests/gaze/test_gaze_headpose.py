"""Human-Head: the rigid-body fit and the pose history."""

from __future__ import annotations

import numpy as np
import pytest

from actors.gaze import (
    GazeInputError,
    HeadFitParams,
    HeadTracker,
    PoseHistory,
    fit_pose,
    fit_poses,
)
from actors.gaze.headtracker import polar_rotation

# A headband of six markers and two on the crown, in the head frame (m).
_ANGLES = np.radians([0.0, 60.0, 120.0, 180.0, 240.0, 300.0])
LAYOUT = np.vstack(
    [
        np.stack([0.09 * np.cos(_ANGLES), 0.09 * np.sin(_ANGLES), np.full(6, 0.05)], axis=1),
        [[0.03, 0.0, 0.11], [-0.04, 0.02, 0.10]],
    ]
)


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a (not necessarily unit) quaternion w, x, y, z."""
    w, x, y, z = q / np.linalg.norm(q)
    rot: np.ndarray = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return rot


def observe(rot: np.ndarray, pos: np.ndarray, rng: np.random.Generator, noise: float) -> np.ndarray:
    obs: np.ndarray = LAYOUT @ rot.T + pos + rng.normal(scale=noise, size=LAYOUT.shape)
    return obs


def angle_between(r1: np.ndarray, r2: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(r1.T @ r2) - 1.0) / 2.0, -1.0, 1.0)))


# The explainer at x = 1 facing the robot (-x), head slightly turned and tilted.
TRUE_R = rotation(np.array([0.0, 0.05, 0.1, 1.0])) @ np.diag([-1.0, -1.0, 1.0])
TRUE_P = np.array([1.0, 0.05, 1.45])


def test_recovers_known_pose_from_noisy_markers_with_some_missing() -> None:
    rng = np.random.default_rng(1)
    obs = observe(TRUE_R, TRUE_P, rng, noise=0.001)
    valid = np.ones(8, dtype=bool)
    valid[[1, 6]] = False
    obs[1] = 99.0  # a missing marker's value must not matter
    fit = fit_pose(LAYOUT, obs, valid)
    assert fit.pose is not None
    assert fit.n_used == 6
    assert angle_between(fit.pose.rotation, TRUE_R) < np.radians(1.5)
    assert np.linalg.norm(fit.pose.position - TRUE_P) < 0.003
    assert np.linalg.det(fit.pose.rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(fit.pose.direction, TRUE_R[:, 0], atol=0.03)


def test_rotation_is_proper_for_random_poses() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        rot = rotation(rng.normal(size=4))
        fit = fit_pose(LAYOUT, observe(rot, rng.normal(size=3), rng, 0.002))
        assert fit.pose is not None
        assert np.linalg.det(fit.pose.rotation) == pytest.approx(1.0)
        assert angle_between(fit.pose.rotation, rot) < np.radians(3.0)


def test_nan_markers_count_as_missing() -> None:
    rng = np.random.default_rng(3)
    obs = observe(TRUE_R, TRUE_P, rng, 0.0005)
    obs[[0, 4]] = np.nan
    fit = fit_pose(LAYOUT, obs)
    assert fit.pose is not None
    assert fit.n_used == 6


def test_too_few_or_collinear_markers_give_no_pose_and_tracker_keeps_last() -> None:
    rng = np.random.default_rng(4)
    tracker = HeadTracker(LAYOUT)
    first = tracker.update(observe(TRUE_R, TRUE_P, rng, 0.0005), None, now=1.0)
    assert first is not None
    two = np.zeros(8, dtype=bool)
    two[[0, 3]] = True
    held = tracker.update(observe(TRUE_R, TRUE_P + 0.2, rng, 0.0005), two, now=1.1)
    assert held is first  # the last pose, with its own time
    assert held.time == 1.0
    # Markers 0 and 3 and the point between them on the band are collinear in the layout.
    line_layout = LAYOUT.copy()
    line_layout[1] = 0.5 * (LAYOUT[0] + LAYOUT[3])
    line = np.zeros(8, dtype=bool)
    line[[0, 1, 3]] = True
    assert fit_pose(line_layout, line_layout, line).pose is None
    assert tracker.stats() == {
        "frames": 2,
        "fitted": 1,
        "no_pose": 1,
        "outliers": 0,
        "bad_input": 0,
    }


def test_one_outlier_marker_is_rejected_single_and_batch() -> None:
    rng = np.random.default_rng(5)
    obs = observe(TRUE_R, TRUE_P, rng, 0.001)
    obs[5] += np.array([0.0, 0.08, -0.05])  # a reflection picked up as marker 5
    plain = fit_pose(LAYOUT, obs, params=HeadFitParams(reject_outlier=False))
    robust = fit_pose(LAYOUT, obs)
    assert plain.pose is not None
    assert robust.pose is not None
    assert robust.rejected == 5
    assert angle_between(robust.pose.rotation, TRUE_R) < np.radians(1.0)
    assert angle_between(plain.pose.rotation, TRUE_R) > angle_between(robust.pose.rotation, TRUE_R)
    tracker = HeadTracker(LAYOUT)
    pose = tracker.update(obs, None, now=0.0)
    assert pose is not None
    assert tracker.last_fit is not None
    assert tracker.last_fit.rejected == 5
    assert tracker.stats()["outliers"] == 1
    # the fit's cross-covariance is over the markers it kept, and gives its rotation
    assert tracker.cross is not None
    kept = np.arange(8) != 5
    centred = LAYOUT[kept] - LAYOUT[kept].mean(axis=0)
    expected = centred.T @ (obs[kept] - obs[kept].mean(axis=0))
    np.testing.assert_allclose(tracker.cross, expected, atol=1e-12)
    np.testing.assert_allclose(polar_rotation(tracker.cross), pose.rotation, atol=1e-12)


def test_batch_fit_matches_single_fits_and_holds_last() -> None:
    rng = np.random.default_rng(6)
    frames = 200
    rots = np.stack([rotation(rng.normal(size=4)) for _ in range(frames)])
    pos = rng.normal(size=(frames, 3))
    obs = (
        np.einsum("fij,nj->fni", rots, LAYOUT)
        + pos[:, None]
        + rng.normal(scale=0.001, size=(frames, 8, 3))
    )
    valid = rng.random((frames, 8)) > 0.15
    valid[10] = False  # a frame with no markers at all
    obs[20, 2] += 0.1
    fits = fit_poses(LAYOUT, obs, valid)
    tracker = HeadTracker(LAYOUT)
    for f in range(frames):
        tracker.update(obs[f], valid[f], now=float(f))
        single = tracker.last_fit
        assert single is not None
        assert (single.pose is not None) == bool(fits.ok[f])
        if single.pose is not None:
            np.testing.assert_allclose(single.pose.rotation, fits.rotations[f], atol=1e-9)
            np.testing.assert_allclose(single.pose.position, fits.positions[f], atol=1e-9)
            assert single.rejected == fits.rejected[f]
    assert not fits.ok[10]
    assert fits.rejected[20] == 2 or not valid[20, 2]
    held = fits.held()
    assert held.ok[10]
    np.testing.assert_array_equal(held.rotations[10], fits.rotations[9])


def test_bad_input_is_rejected_and_counted() -> None:
    tracker = HeadTracker(LAYOUT)
    with pytest.raises(GazeInputError):
        tracker.update(np.zeros((7, 3)), None, now=0.0)
    with pytest.raises(GazeInputError):
        fit_poses(LAYOUT, np.zeros((4, 8, 2)))
    assert tracker.stats()["bad_input"] == 1


def test_history_keeps_30_s_at_50_hz_from_a_460_hz_stream() -> None:
    hist = PoseHistory(duration_s=30.0, rate_hz=50.0)
    times = np.arange(0.0, 40.0, 1.0 / 460.0)
    pos = np.stack([times, np.zeros_like(times), np.ones_like(times)], axis=1)
    dirs = np.tile([-1.0, 0.0, 0.0], (times.size, 1))
    stored = sum(hist.offer(float(t), p, d) for t, p, d in zip(times, pos, dirs, strict=True))
    assert stored == pytest.approx(40 * 50, abs=1)
    assert len(hist) == 1500
    t = hist.times()
    assert np.all(np.diff(t) > 0)
    assert t[-1] - t[0] == pytest.approx(30.0, abs=0.05)
    latest = hist.latest()
    assert latest is not None
    assert latest[0] == pytest.approx(times[-1], abs=0.03)
    wt, wp, _ = hist.window(35.0, 36.0)
    assert wt.size == pytest.approx(50, abs=1)
    np.testing.assert_allclose(wp[:, 0], wt)
    at_pos, _, found = hist.at([5.0, 20.0, 39.99])
    assert list(found) == [False, True, True]
    assert at_pos[1, 0] == pytest.approx(20.0, abs=0.021)
    # The vectorised extend stores the same samples as offer, one by one.
    bulk = PoseHistory(duration_s=30.0, rate_hz=50.0)
    assert bulk.extend(times, pos, dirs) == stored
    np.testing.assert_array_equal(bulk.times(), hist.times())
