"""Gaze-Map (Algorithm 4) on hand-made gaze foci at 20 steps a second."""

from __future__ import annotations

import math

import numpy as np
import pytest

from actors.gaze import GazeEvent, GazeMap, GazeMapParams

DT = 0.05
A = np.array([0.6, 0.3, 0.8])
B = np.array([0.6, -0.3, 0.8])
C = np.array([0.5, 0.0, 0.6])


class Feed:
    """Feeds a map in virtual time with jittered fixations."""

    def __init__(self, gm: GazeMap, seed: int = 0) -> None:
        self.gm, self.t, self.rng = gm, 0.0, np.random.default_rng(seed)
        self.events: list[GazeEvent] = []

    def fixate(self, place: np.ndarray | None, seconds: float, jitter: float = 0.01) -> None:
        for _ in range(round(seconds / DT)):
            point = None if place is None else place + self.rng.normal(scale=jitter, size=3)
            self.events.append(self.gm.step(point, self.t))
            self.t += DT


def nearest(gm: GazeMap, place: np.ndarray) -> float:
    return float(np.linalg.norm(gm.components().mu - place, axis=1).min())


def test_one_component_per_fixated_object() -> None:
    gm = GazeMap()
    feed = Feed(gm)
    for place in (A, B, C):
        feed.fixate(place, 1.5)
    comps = gm.components()
    assert len(gm) == 3
    for place in (A, B, C):
        assert nearest(gm, place) < 0.02
    assert feed.events.count(GazeEvent.CREATED) == 3
    most_recent = gm.most_recent()
    assert most_recent is not None
    assert np.linalg.norm(most_recent.mu - C) < 0.02
    assert np.all(comps.w > 0)


def test_repeated_fixations_merge_into_their_component() -> None:
    gm = GazeMap()
    feed = Feed(gm, seed=1)
    for place in (A, B, A, B, A):
        feed.fixate(place, 1.0)
    assert len(gm) == 2
    assert feed.events.count(GazeEvent.CREATED) == 2
    strongest, recent = gm.strongest(), gm.most_recent()
    assert strongest is not None
    assert recent is not None
    assert np.linalg.norm(recent.mu - A) < 0.02
    # Each visit makes its component the most recent: w_r = max w_r + 0.5 per update.
    assert recent.w_r > 0.5 * 50
    assert recent.t == pytest.approx(feed.t - DT)


def test_unvisited_components_decay_and_are_dropped() -> None:
    p = GazeMapParams()
    gm = GazeMap(p)
    feed = Feed(gm, seed=2)
    feed.fixate(A, 1.0)
    w_a = gm.max_weight()
    feed.fixate(B, 2.0)
    comps = gm.components()
    a = int(np.argmin(np.linalg.norm(comps.mu - A, axis=1)))
    assert comps.w[a] == pytest.approx(w_a * (1 - p.beta) ** 40, rel=1e-9)
    strongest = gm.strongest()
    assert strongest is not None
    assert np.linalg.norm(strongest.mu - B) < 0.02
    feed.fixate(None, 60.0)  # nobody looks anywhere for a minute
    assert len(gm) == 0
    assert gm.max_weight() == 0.0


def test_saccades_and_short_glances_make_no_component() -> None:
    gm = GazeMap()
    feed = Feed(gm, seed=3)
    rng = np.random.default_rng(4)
    for _ in range(200):  # the focus jumps 20-40 cm every step
        jump = rng.normal(size=3)
        gm.step(A + 0.3 * jump / np.linalg.norm(jump), feed.t)
        feed.t += DT
    assert len(gm) == 0
    nu = gm.params.nu
    feed.fixate(B, (nu - 1) * DT)  # a glance one step short of a fixation
    feed.fixate(None, DT)
    assert len(gm) == 0
    feed.fixate(B, (nu + 1) * DT)
    assert len(gm) == 1


def test_density_uses_the_3d_gaussian_normaliser() -> None:
    gm = GazeMap()
    Feed(gm).fixate(A, 0.5, jitter=0.0)
    c = gm.strongest()
    assert c is not None
    peak = c.w / ((2 * math.pi) ** 1.5 * c.sigma**3)
    at = gm.density(np.stack([c.mu, c.mu + np.array([c.sigma, 0.0, 0.0])]))
    assert at[0] == pytest.approx(peak)
    assert at[1] == pytest.approx(peak * math.exp(-0.5))


def test_new_place_threshold_delta0() -> None:
    p = GazeMapParams()
    near_r = p.sigma0 * 2.5  # density ratio above delta0: the same place
    far_r = p.sigma0 * 3.5  # below: a new one
    for offset, expected in ((near_r, 1), (far_r, 2)):
        gm = GazeMap(p)
        feed = Feed(gm)
        feed.fixate(A, 0.5, jitter=0.0)
        feed.fixate(None, DT)
        feed.fixate(A + np.array([0.0, offset, 0.0]), (p.nu + 1) * DT, jitter=0.0)
        assert len(gm) == expected


def test_near_fixations_widen_far_ones_move_the_mean() -> None:
    p = GazeMapParams()
    gm = GazeMap(p)
    feed = Feed(gm)
    feed.fixate(A, 0.5, jitter=0.0)
    c0 = gm.strongest()
    assert c0 is not None
    feed.fixate(None, DT)
    feed.fixate(A + np.array([0.0, 0.5 * p.d0, 0.0]), 0.5, jitter=0.0)
    c1 = gm.strongest()
    assert c1 is not None
    assert c1.sigma > c0.sigma
    np.testing.assert_allclose(c1.mu, c0.mu)
    feed.fixate(None, DT)
    feed.fixate(A + np.array([0.0, 2.0 * p.d0, 0.0]), 0.5, jitter=0.0)
    c2 = gm.strongest()
    assert c2 is not None
    assert c2.id == c0.id
    assert c2.mu[1] > c0.mu[1]
    assert c2.sigma == c1.sigma


def test_capacity_replaces_the_weakest() -> None:
    gm = GazeMap(GazeMapParams(max_components=2))
    feed = Feed(gm)
    feed.fixate(A, 2.0)
    feed.fixate(B, 0.5)
    feed.fixate(C, 1.0)
    assert len(gm) == 2
    assert nearest(gm, A) < 0.02
    assert nearest(gm, C) < 0.02
    assert nearest(gm, B) > 0.1


def test_non_finite_focus_is_counted_and_ends_the_run() -> None:
    gm = GazeMap()
    assert gm.step(np.array([np.nan, 0.0, 0.0]), 0.0) is GazeEvent.NONE
    assert gm.step([1.0, 2.0], 0.0) is GazeEvent.NONE
    assert gm.rejected_inputs == 2


def test_the_snapshot_is_the_queries_it_stands_for() -> None:
    gm = GazeMap()
    empty = gm.snapshot()
    assert empty[0].size == 0 and empty[5:] == (-1, -1, 0.0)
    for i in range(60):  # two places, the second looked at last
        gm.step([1.0, 0.0, 0.5] if i < 30 else [0.0, 1.0, 0.5], 0.05 * i)
    ids, w, mu, sigma, w_r, strongest, recent, max_weight = gm.snapshot()
    c = gm.components()
    for got, want in ((ids, c.ids), (w, c.w), (mu, c.mu), (sigma, c.sigma), (w_r, c.w_r)):
        np.testing.assert_array_equal(got, want)
    assert len(ids) == 2
    assert (strongest, recent, max_weight) == (gm.strongest_id(), gm.most_recent_id(),
                                               gm.max_weight())
