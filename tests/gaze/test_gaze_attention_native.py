"""`GazeInference` (native/src/attention.rs) against its plain-Python oracle
(tests/gaze/oracle_attention.py), step by step on random head motion: the same bits, the
same movements, the same learnt scale; and bad inputs refused with GazeInputError."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.gaze.attention import (
    AttentionParams,
    GazeInference,
    attended_focus,
    focus_settings,
    index_tips,
)
from actors.gaze.errors import GazeInputError
from actors.gaze.gazefocus import GazeFocusParams
from actors.gaze.messages import MarkerFrame
from eica_async import native as _native
from tests.gaze import oracle_attention as oracle

wild = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e300, -1e300, 1e-300])
noise = st.one_of(st.floats(0.0, 10.0), wild)


@st.composite
def params(draw: Any) -> AttentionParams:
    scales = draw(st.lists(st.sampled_from([0.0, 0.2, 0.5, 0.8, 1.0, 1.2, 2.0]), min_size=1,
                           max_size=7))
    return AttentionParams(
        enabled=draw(st.booleans()) or draw(st.booleans()),
        head_share=draw(st.floats(0.2, 1.0)),
        eye_only_range=draw(st.sampled_from([0.0, math.radians(5.0)])),
        eye_range=math.radians(draw(st.sampled_from([10.0, 40.0, 80.0]))),
        min_move=math.radians(draw(st.sampled_from([0.0, 1.0, 4.0]))),
        settle_angle=math.radians(draw(st.sampled_from([0.5, 1.5, 5.0]))),
        settle_s=draw(st.sampled_from([0.02, 0.1, 0.25])),
        noise_exponent=draw(st.sampled_from([0.0, 0.5, 1.0])),
        confirm=draw(st.booleans()),
        adapt=draw(st.booleans()),
        scales=tuple(scales),
        prior_scale=draw(st.sampled_from(scales)),
        evidence_cap=math.radians(draw(st.sampled_from([5.0, 20.0]))),
        evidence_half_life_s=draw(st.sampled_from([0.5, 60.0])))


@st.composite
def motion(draw: Any) -> list[tuple[float, Any, float, Any]]:
    """(dt s, head direction, noise ratio, seen or None) per step: a head that rests, turns
    and jumps, with now and then a direction or a noise that is not a number."""
    out = []
    yaw = pitch = 0.0
    for _ in range(draw(st.integers(0, 120))):
        kind = draw(st.sampled_from(["rest", "rest", "turn", "turn", "jump", "wild"]))
        if kind == "turn":
            yaw += math.radians(draw(st.floats(-6.0, 6.0)))
            pitch += math.radians(draw(st.floats(-3.0, 3.0)))
        elif kind == "jump":
            yaw, pitch = draw(st.floats(-3.0, 3.0)), draw(st.floats(-1.5, 1.5))
        length = draw(st.sampled_from([1.0, 1.0, 2.5, 1e-3]))
        d: Any = (length * math.cos(pitch) * math.cos(yaw),
                  length * math.cos(pitch) * math.sin(yaw), length * math.sin(pitch))
        if kind == "wild":
            d = tuple(draw(st.one_of(wild, st.floats(-1.0, 1.0))) for _ in range(3))
        if draw(st.booleans()):
            with np.errstate(over="ignore"):  # 1e300 is inf in float32
                d = np.asarray(d, dtype=draw(st.sampled_from([np.float64, np.float32])))
        seen = None
        if draw(st.integers(0, 3)) == 0:
            s = np.array([math.cos(yaw + 0.1), math.sin(yaw + 0.1), math.sin(pitch)])
            seen = s / np.linalg.norm(s) if draw(st.booleans()) else np.array(
                [draw(wild), 0.0, 1.0])
        dt = draw(st.sampled_from([0.0, 0.02, 0.02, 0.05, 0.3]))
        out.append((dt, d, draw(noise), seen))
    return out


def _same(a: Any, b: Any) -> bool:
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return x.shape == y.shape == (3,) and bool(np.all((x == y) | (np.isnan(x) & np.isnan(y))))


@settings(max_examples=300, deadline=None)
@given(params(), motion())
def test_native_inference_is_the_oracles_bit_for_bit(p: AttentionParams,
                                                     steps: list[Any]) -> None:
    got, want = GazeInference(p), oracle.GazeInference(p)
    now = 0.0
    for dt, d, ratio, seen in steps:
        now += dt
        with np.errstate(all="ignore"):
            w = want.step(now, d, ratio)
        g = got.step(now, d, ratio)
        assert _same(g, w), (now, d, ratio, g, w)
        if seen is not None:
            with np.errstate(all="ignore"):
                want.evidence(now, d, seen)
            got.evidence(now, d, seen)
        assert (got.movements, got.undone, got.scale, got.resting) == (
            want.movements, want.undone, want.scale, want.resting)
        probe = np.array([0.0, 0.6, 0.8])
        assert _same(got.estimate(probe), want.estimate(probe))


def test_a_turn_then_rest_is_one_movement_with_the_models_offset() -> None:
    p = AttentionParams(head_share=0.6, adapt=False)
    inf = GazeInference(p)
    t = 0.0
    for deg in [0.0] * 20 + [12.0] * 30:  # the head jumps 12 deg and rests
        est = inf.step(t, (math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0))
        t += 0.02
    assert inf.movements == 1 and inf.resting and inf.undone == 0
    assert math.degrees(math.atan2(est[1], est[0])) == pytest.approx(20.0)  # 12 / 0.6


def test_disabled_or_degenerate_directions_pass_through() -> None:
    off = GazeInference(dataclasses.replace(AttentionParams(), enabled=False))
    assert np.array_equal(off.step(0.0, (0.0, 0.0, 2.0)), [0.0, 0.0, 1.0])
    on = GazeInference()
    for bad in [(0.0, 0.0, 0.0), (math.nan, 0.0, 1.0), (math.inf, 1.0, 0.0)]:
        assert not np.isfinite(on.step(0.0, bad)).all()  # returned as it is: no estimate
    assert on.movements == 0 and on.resting


@pytest.mark.parametrize("bad", [(1.0, 0.0), [1.0, 0.0, 0.0, 0.0], np.zeros((3, 1, 2)),
                                 "abc", None])
def test_a_direction_that_is_not_3_numbers_is_a_gaze_input_error(bad: Any) -> None:
    inf = GazeInference()
    with pytest.raises(GazeInputError, match="direction: expected 3 numbers"):
        inf.step(0.0, bad)
    with pytest.raises(GazeInputError, match="seen: expected 3 numbers"):
        inf.evidence(0.0, (1.0, 0.0, 0.0), bad)


def test_frames_too_short_or_misshapen_are_gaze_input_errors() -> None:
    ok = MarkerFrame(0.0, np.zeros((28, 3), dtype=np.float32), np.ones(28, dtype=bool))
    short = MarkerFrame(0.0, np.zeros((8, 3), dtype=np.float32), np.ones(8, dtype=bool))
    with pytest.raises(GazeInputError, match=r"frames\[1\]\.positions: expected shape"):
        index_tips([ok, short])
    flat = MarkerFrame(0.0, np.zeros(84, dtype=np.float32), np.ones(28, dtype=bool))
    with pytest.raises(GazeInputError, match=r"frames\[0\]\.positions"):
        index_tips([flat])
    few_flags = MarkerFrame(0.0, np.zeros((28, 3)), np.ones(20, dtype=bool))
    with pytest.raises(GazeInputError, match=r"frames\[0\]\.valid: expected shape \(28,\)"):
        index_tips([few_flags])
    assert index_tips([ok, ok]) == [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)]


coord = st.one_of(st.floats(-3.0, 3.0), wild)
point = st.tuples(coord, coord, coord)
near_point = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


@st.composite
def arcs(draw: Any) -> tuple[Any, Any, Any, list[Any], float]:
    """A head at a position, its line of sight and an estimate (now and then parallel, of
    length 0 or not numbers), and scene points (now and then at the head or not numbers)."""
    pos = draw(st.one_of(near_point, near_point, point))
    head = draw(st.one_of(near_point, near_point, point))
    est = draw(st.one_of(near_point, near_point, point, st.just(head),
                         st.just(tuple(2.0 * v for v in head))))
    targets = draw(st.lists(st.one_of(near_point, near_point, point, st.just(pos)),
                            max_size=9))
    return pos, head, est, targets, draw(st.floats(0.01, 3.1))


@settings(max_examples=500, deadline=None)
@given(arcs())
def test_native_arc_search_is_the_oracles_bit_for_bit(
        arc: tuple[Any, Any, Any, list[Any], float]) -> None:
    pos, head, est, targets, tol = arc
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        want = oracle.arc_focus(pos, head, est, targets, tol)
    got = _native.arc_focus(pos, head, est, targets, tol)
    assert got[0] == want[0]
    assert got[1] == want[1] or (math.isnan(got[1]) and math.isnan(want[1]))


def test_the_arc_search_picks_a_point_beside_the_arc_over_nothing() -> None:
    head, est = (1.0, 0.0, 0.0), (math.cos(0.6), math.sin(0.6), 0.0)
    beside = (math.cos(0.03) * math.cos(0.3), math.cos(0.03) * math.sin(0.3), math.sin(0.03))
    k, d = _native.arc_focus((0.0, 0.0, 0.0), head, est, [(0.0, -1.0, 0.0), beside], 0.1)
    assert k == 1 and math.isclose(d, 0.03, rel_tol=1e-9)
    assert _native.arc_focus((0.0, 0.0, 0.0), head, head, [beside], 0.1)[0] == -1


# --- the pointed part and the attended focus (docs/decisions/0219) ----------------------

hand_point = st.one_of(near_point, near_point, point)


@settings(max_examples=500, deadline=None)
@given(st.lists(hand_point, max_size=3), st.lists(hand_point, max_size=9),
       st.one_of(st.floats(0.0, 2.0), st.sampled_from([math.inf, math.nan, -1.0, 0.0])))
def test_native_pointed_part_is_the_oracles(tips: list[Any], parts: list[Any],
                                           radius: float) -> None:
    with np.errstate(invalid="ignore", over="ignore"):
        assert _native.pointed_part(tips, parts, radius) == oracle.pointed_part(
            tips, parts, radius)


@st.composite
def foci(draw: Any) -> tuple[Any, ...]:
    """An estimate from a head among scene points (the last one the robot's head, now and
    then), a part pointed at (or none, or out of range) and the hands' parameters."""
    pos, head, est, targets, tol = draw(arcs())
    n_parts = draw(st.integers(0, len(targets)))
    pointed = draw(st.one_of(st.integers(-1, len(targets) + 1), st.just(n_parts - 1)))
    params = AttentionParams(
        arc_search=draw(st.booleans()), snap=draw(st.booleans()),
        hand_tolerance=draw(st.sampled_from([0.0, 0.1, math.radians(25.0), 3.0])))
    focus = GazeFocusParams(angular_tolerance=tol,
                            fallback_distance=draw(st.sampled_from([0.5, 1.0, 1e300])),
                            min_depth=draw(st.sampled_from([0.0, 0.1, 5.0])))
    with_head = draw(st.booleans()) or draw(st.booleans())
    return pos, est, targets, n_parts, pointed, params, focus, head if with_head else None


def _focus(*args: Any) -> tuple[Any, int, float]:
    f = attended_focus(*args)
    return tuple(f.point.tolist()), f.target, f.angle


def _same_focus(got: tuple[Any, int, float], want: tuple[Any, int, float]) -> None:
    (gp, gt, ga), (wp, wt, wa) = got, want
    assert gt == wt
    assert all(g == w or (math.isnan(g) and math.isnan(w)) for g, w in zip(gp, wp, strict=True))
    assert ga == wa or (math.isnan(ga) and math.isnan(wa))


@settings(max_examples=800, deadline=None)
@given(foci())
def test_native_attended_focus_is_the_oracles_bit_for_bit(case: tuple[Any, ...]) -> None:
    pos, est, targets, n_parts, pointed, params, focus, head = case
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        want = oracle.attended_focus(pos, est, targets, n_parts, pointed, params, focus, head)
    got = _focus(pos, est, targets, n_parts, pointed, params, focus, head)
    _same_focus(got, want)


@settings(max_examples=300, deadline=None)
@given(foci(), st.lists(st.tuples(st.integers(0, 2), st.sampled_from([0.0, 0.05, 0.3])),
                        max_size=4))
def test_the_one_call_focus_is_its_parts(case: tuple[Any, ...],
                                         tips_at: list[tuple[int, float]]) -> None:
    """`attention_focus` is `index_tips`, `pointed_part` and `attended_focus` in turn."""
    pos, est, targets, n_parts, _, params, focus, head = case
    frames = []
    for k, off in tips_at:  # index tips at (or near) a scene point, now and then unseen
        positions = np.full((28, 3), np.nan, dtype=np.float32)
        valid = np.zeros(28, dtype=bool)
        if targets:
            x, y, z = targets[k % len(targets)]
            with np.errstate(invalid="ignore", over="ignore"):
                positions[20] = (x + off, y, z)
            valid[20] = k != 2
        frames.append(MarkerFrame(0.0, positions, valid))
    tips = index_tips(frames)
    pointed = _native.pointed_part(tips, targets[:n_parts], 0.08)
    want = _focus(pos, est, targets, n_parts, pointed, params, focus, head)
    got = _native.attention_focus(
        frames, 20, 21, targets, n_parts, pos, est, head if params.arc_search else None,
        0.08, focus_settings(params, focus))
    assert got[0] == pointed
    _same_focus(got[1:], want)


def test_the_one_call_focus_refuses_what_index_tips_refuses() -> None:
    rule = _native.FocusSettings(hand_tolerance=0.4, arc_search=True, snap=True,
                                 angular_tolerance=0.2, fallback_distance=1.0,
                                 min_depth=0.1)
    flat = MarkerFrame(0.0, np.zeros(84, dtype=np.float32), np.ones(28, dtype=bool))
    with pytest.raises(ValueError, match=r"frames\[0\]\.positions"):
        _native.attention_focus([flat], 20, 21, [], 0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0),
                                None, 0.08, rule)
    with pytest.raises(ValueError, match="n_parts"):
        _native.attention_focus([], 20, 21, [], 1, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0),
                                None, 0.08, rule)
