"""The control steps' and motor plans' plain-float geometry against NumPy on random input:
`sight_angle` (one point) against `angle_to` (stacks), and the plans' places in weight order
against a stable argsort (the NumPy the plan shell used before), including NaN, inf,
zero-length, empty and huge values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.gaze import GazeInputError, PlanInputs
from actors.gaze.control import angle_to, line_of_sight_angle, looking_at, sight_angle
from actors.gaze.messages import GazeMapState
from actors.gaze.motorplans import FollowFace, FollowGaze, FollowObject, LookAround
from actors.gaze.plans import places_by_weight

finite = st.floats(-10.0, 10.0, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)
wild = st.one_of(finite, anything, st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300, 1e-170]))
vec_finite = st.tuples(finite, finite, finite)
vec_wild = st.tuples(wild, wild, wild)
vec = st.one_of(vec_finite, vec_wild, st.just((0.0, 0.0, 0.0)))


def _numpy_angle(a: tuple[float, ...], d: tuple[float, ...], b: tuple[float, ...]) -> float:
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        return float(angle_to(np.array(a), np.array(d), np.array(b)))


@settings(max_examples=500, deadline=None)
@given(vec, vec, vec)
def test_sight_angle_is_angle_to_for_one_point(a: tuple[float, ...], d: tuple[float, ...],
                                               b: tuple[float, ...]) -> None:
    want = _numpy_angle(a, d, b)
    got = sight_angle(a, d, b)
    assert type(got) is float
    assert math.isnan(got) == math.isnan(want)
    if math.isnan(want):
        return
    mag = max(abs(x) for x in (*a, *d, *b))
    if mag < 1e150:
        # acos is steep near +-1: compare the cosines, not the angles
        assert math.isclose(math.cos(got), math.cos(want), rel_tol=1e-9, abs_tol=1e-12)
    else:  # products overflow or underflow the same way; the angle lands where numpy's does
        assert got == pytest.approx(want, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(vec_finite, vec_finite, vec_finite, vec_finite, st.floats(0.0, 3.2))
def test_looking_and_line_of_sight_follow_the_angle(h: tuple[float, ...], hd: tuple[float, ...],
                                                    r: tuple[float, ...], rd: tuple[float, ...],
                                                    tol: float) -> None:
    both = _numpy_angle(h, hd, r) + _numpy_angle(r, rd, h)
    got = line_of_sight_angle(h, hd, r, rd)
    assert math.isnan(got) == math.isnan(both)
    if not math.isnan(both):
        assert math.isclose(got, both, rel_tol=1e-6, abs_tol=1e-6)
    a = sight_angle(r, rd, h)
    assert looking_at(r, rd, h, tol) is (a <= tol)


def test_sight_angle_takes_any_three_numbers_and_refuses_the_rest() -> None:
    assert sight_angle([0, 0, 0], np.array([1.0, 0.0, 0.0]), (2.0, 0.0, 0.0)) == 0.0
    assert not looking_at((0.0, 0.0, 0.0), (math.nan, 0.0, 0.0), (1.0, 0.0, 0.0), 3.2)
    for bad in ((1.0, 2.0), "abc", None, (1.0, 2.0, 3.0, 4.0), ("x", 0.0, 0.0)):
        with pytest.raises(GazeInputError, match="pos_a"):
            sight_angle(bad, (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # type: ignore[arg-type]


def _map(weights: list[float]) -> GazeMapState:
    k = len(weights)
    means = np.arange(3 * k, dtype=np.float64).reshape(k, 3)
    return GazeMapState(0.0, np.arange(k, dtype=np.int64), means, np.ones(k),
                        np.array(weights, dtype=np.float64), np.zeros(k), -1, -1, 0.0, None,
                        "none")


weight = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, 1.0, 2.0, 1e300, -1e300]))


@settings(max_examples=400, deadline=None)
@given(st.lists(weight, max_size=12))
def test_places_by_weight_is_a_stable_argsort(weights: list[float]) -> None:
    gmap = _map(weights)
    order = (-gmap.weights).argsort(kind="stable")  # NaN last, ties in the map's order
    assert places_by_weight(gmap) == gmap.means[order].tolist()


def test_plans_read_points_as_floats_and_refuse_what_is_not_a_point() -> None:
    face = np.array([1.0, 0.0, 1.4])
    follow = FollowFace()
    target = follow.step(0.0, PlanInputs(human_face=face))
    assert target == (1.0, 0.0, 1.4) and all(type(x) is float for x in target)
    face[0] = 9.0  # the plan holds its own copy, not the caller's array
    assert follow.step(0.1, PlanInputs()) == (1.0, 0.0, 1.4)
    visit = LookAround().step(0.0, PlanInputs(places=[[0.5, 0.5, 0.8]]))
    assert visit == (0.5, 0.5, 0.8)
    assert FollowObject().step(0.0, PlanInputs(strongest_id=3, strongest_mu=[1, 2, 3])) == (
        1.0, 2.0, 3.0)
    # a focus with a NaN is no focus
    assert FollowGaze().step(0.0, PlanInputs(gaze_focus=(math.nan, 0.0, 0.0))) is None
    with pytest.raises(GazeInputError, match="human_face"):
        FollowFace().step(0.0, PlanInputs(human_face=(1.0, 2.0)))
    with pytest.raises(GazeInputError, match="gaze_focus"):
        FollowGaze().step(0.0, PlanInputs(gaze_focus="abc"))
