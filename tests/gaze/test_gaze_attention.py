"""Attention inferred from a head that undershoots (actors/gaze/attention.py, decision 0110)."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from actors.gaze import attention
from actors.gaze.attention import AttentionParams, GazeInference, attended_focus, pointed_part
from actors.gaze.gazefocus import GazeFocusParams
from actors.scenario.generator import FORWARD, LEFT, head_keys
from actors.scenario.motion import direction_from, min_jerk, yaw_pitch
from eica_async import InvalidParameter
from tests.gaze import oracle_attention

HEAD = np.array([1.0, 0.0, 1.6])
PARTS = [(0.62, 0.30, 0.83), (0.62, 0.45, 0.83), (0.62, 0.60, 0.83), (0.45, 0.40, 0.85),
         (0.38, 0.58, 1.00), (0.415, 0.49, 0.925)]
FACE = (0.0, 0.0, 1.1)
TARGETS = [*PARTS, FACE]
ROBOT = len(PARTS)
EOR, SLOPE = math.radians(15.0), 0.75
MODEL = AttentionParams(head_share=SLOPE, eye_only_range=EOR)
FOCUS = GazeFocusParams(angular_tolerance=math.radians(15.0))


def _angles(point: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(yaw_pitch(np.asarray(point) - HEAD, FORWARD, LEFT)[0])


def _look_sequence(points: list[tuple[float, float, float]], dwell_s: float = 1.5,
                   rate_hz: float = 50.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, head directions and the index of the looked-at point, for an explainer of the
    modelled eye-head relation looking at `points` in turn (the first: where he starts)."""
    gaze = np.stack([_angles(p) for p in points])
    heads = head_keys(gaze, EOR, SLOPE, math.radians(40.0))
    times, dirs, looked = [], [], []
    n = round(dwell_s * rate_hz)
    for k in range(1, len(points)):
        for i in range(n):
            s = float(min_jerk(np.array([i / (0.3 * rate_hz)]))[0])  # a 0.3 s head movement
            yp = heads[k - 1] + s * (heads[k] - heads[k - 1])
            times.append((k - 1) * dwell_s + i / rate_hz)
            dirs.append(direction_from(yp[None], FORWARD, LEFT)[0])
            looked.append(k)
    return np.array(times), np.array(dirs), np.array(looked)


def _resolved(params: AttentionParams, points: list[tuple[float, float, float]],
              pointed: int = -1) -> list[int]:
    """The target each look ends resolved to, after its dwell."""
    inference = GazeInference(params)
    times, dirs, looked = _look_sequence(points)
    out: dict[int, int] = {}
    for t, d, k in zip(times, dirs, looked, strict=True):
        est = inference.step(float(t), d)
        out[int(k)] = attended_focus(HEAD, est, TARGETS, ROBOT, pointed, params, FOCUS).target
    return [out[k] for k in sorted(out)]


def test_a_head_that_undershoots_is_resolved_to_the_right_object() -> None:
    # The listener, then button_3 (far right: the head stops well short of it), back.
    seq = [FACE, PARTS[2], FACE, PARTS[4], FACE]
    want = [2, ROBOT, 4, ROBOT]
    assert _resolved(MODEL, seq) == want
    raw = _resolved(AttentionParams(enabled=False), seq)
    assert raw != want  # the head's own line of sight gets some of these wrong
    assert raw[0] != 2


def test_with_the_model_off_the_estimate_is_the_head() -> None:
    inference = GazeInference(AttentionParams(enabled=False))
    d = np.array([-0.8, 0.3, -0.5]) / np.linalg.norm([-0.8, 0.3, -0.5])
    assert np.allclose(inference.step(0.0, d), d)
    assert np.allclose(inference.step(0.1, -d), -d)


def test_small_head_motion_is_not_a_gaze_shift() -> None:
    inference = GazeInference(MODEL)
    base = direction_from(_angles(FACE)[None], FORWARD, LEFT)[0]
    for i in range(200):
        wobble = np.radians(1.0) * math.sin(i / 7.0)
        d = direction_from((_angles(FACE) + wobble)[None], FORWARD, LEFT)[0]
        est = inference.step(i * 0.02, d)
    assert inference.movements == 0
    assert math.degrees(math.acos(min(1.0, float(est @ base)))) < 1.5


def test_the_hands_teach_that_the_head_points_at_the_target() -> None:
    # An explainer whose head points at what he looks at (the old one) and who points at it.
    inference = GazeInference(MODEL)
    for k, part in enumerate([PARTS[0], PARTS[2], PARTS[4]] * 3):
        for p, hold in ((FACE, 1.0), (part, 1.5)):
            seen = np.asarray(p) - HEAD
            seen /= np.linalg.norm(seen)
            for i in range(round(hold * 50)):
                t = k * 2.5 + (0.0 if p is FACE else 1.0) + i / 50
                inference.step(t, seen)
                if p is not FACE:
                    inference.evidence(t, seen, seen)
    assert inference.scale == 0.0  # the model's offset is learnt away


def test_a_pointing_hand_settles_which_part() -> None:
    tips = [(0.62, 0.45, 0.87)]  # 4 cm above button_2
    assert pointed_part(tips, PARTS, 0.08) == 1
    assert pointed_part([(0.0, 0.0, 0.0)], PARTS, 0.08) == -1
    toward_b1 = np.asarray(PARTS[0]) - HEAD
    toward_b1 /= np.linalg.norm(toward_b1)
    focus = attended_focus(HEAD, toward_b1, TARGETS, ROBOT, 1, MODEL, FOCUS)
    assert focus.target == 1  # ~9 deg off: within the hands' tolerance
    far = attended_focus(HEAD, np.array([-1.0, 0.0, 0.0]), TARGETS, ROBOT, 1, MODEL, FOCUS)
    assert far.target != 1  # the hand does not override a gaze far from it


def test_the_model_is_deterministic() -> None:
    seq = [FACE, PARTS[2], FACE, PARTS[4], FACE]
    assert _resolved(MODEL, seq) == _resolved(MODEL, seq)


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(InvalidParameter, match="head_share"):
        AttentionParams(head_share=0.0)
    with pytest.raises(InvalidParameter, match="prior_scale"):
        AttentionParams(prior_scale=0.3)


def test_the_inference_never_reads_the_scenario() -> None:
    tree = ast.parse(Path(attention.__file__).read_text(encoding="utf-8"))
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | {
        a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m and m.startswith("actors.scenario") for m in imported)
    assert "truth" not in {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}


def _wander(inference: GazeInference, amplitude_deg: float, noise: float,
            seconds: float = 8.0) -> None:
    """A head resting on the listener whose fitted line of sight wanders slowly, as a noisy
    fit's low-pass does: out by `amplitude_deg` and back, every second."""
    for i in range(round(seconds * 50)):
        yaw = math.radians(amplitude_deg) * math.sin(math.pi * (i / 50)) ** 2
        d = direction_from((_angles(FACE) + np.array([yaw, 0.0]))[None], FORWARD, LEFT)[0]
        inference.step(i * 0.02, d, noise)


def test_thresholds_grow_with_the_measured_noise() -> None:
    # A 6 deg wander is a gaze shift to a clean fit's thresholds; at a noise ratio of 2.5
    # (Human-Head's residual 2.5 times the clean one) the thresholds are 2.5x as large.
    fixed = GazeInference(MODEL)
    _wander(fixed, 6.0, noise=2.5)
    assert fixed.movements > 0
    scaled = GazeInference(dataclasses.replace(MODEL, noise_exponent=1.0))
    _wander(scaled, 6.0, noise=2.5)
    assert scaled.movements == 0
    clean = GazeInference(dataclasses.replace(MODEL, noise_exponent=1.0))
    _wander(clean, 6.0, noise=1.0)
    assert clean.movements > 0  # a clean fit's thresholds are the configured ones


def test_a_real_shift_survives_the_noise_scaling() -> None:
    # The head turns 30, 12, 6 and 8 deg for these looks; at a noise ratio of 2 the
    # thresholds double (min_move 8 deg): the two large turns are still gaze shifts, with
    # their offsets kept; the two under 8 deg are now taken for noise (the price).
    params = dataclasses.replace(MODEL, noise_exponent=1.0, confirm=True)
    inference = GazeInference(params)
    times, dirs, _looked = _look_sequence([FACE, PARTS[2], FACE, PARTS[4], FACE])
    for t, d in zip(times, dirs, strict=True):
        inference.step(float(t), d, 2.0)
    assert inference.movements == 2
    assert inference.undone == 0
    assert _resolved(params, [FACE, PARTS[2], FACE])[0] == 2


def test_a_movement_that_ends_where_it_began_is_undone() -> None:
    # The head moves 6 deg away and back within one movement (no settle in between): noise,
    # or a glance the head barely follows. With `confirm` its offset is taken back.
    inference = GazeInference(dataclasses.replace(MODEL, confirm=True, settle_s=0.5))
    base = direction_from(_angles(FACE)[None], FORWARD, LEFT)[0]
    for i in range(150):
        s = min(i, 40) / 20.0  # 0..2 over 0.8 s, then still
        yaw = math.radians(6.0) * math.sin(math.pi * s / 2.0) ** 2 if s < 2.0 else 0.0
        d = direction_from((_angles(FACE) + np.array([yaw, 0.0]))[None], FORWARD, LEFT)[0]
        est = inference.step(i * 0.02, d)
    assert inference.undone == 1 and inference.movements == 0
    assert math.degrees(math.acos(min(1.0, float(est @ base)))) < 0.5


def _pointing(params: AttentionParams, seq: list[tuple[float, float, float]]) -> list[int]:
    """The target each look resolves to for an explainer whose head points right at it
    (the old explainer), with no hand on any part."""
    inference = GazeInference(params)
    out = []
    for k, p in enumerate(seq):
        seen = np.asarray(p) - HEAD
        seen /= np.linalg.norm(seen)
        prev = np.asarray(seq[k - 1]) - HEAD if k else seen
        prev = prev / np.linalg.norm(prev)
        for i in range(75):
            d = prev + (seen - prev) * min(1.0, i / 15)  # a 0.3 s turn, then 1.2 s still
            d /= np.linalg.norm(d)
            est = inference.step(k * 1.5 + i / 50, d)
        out.append(attended_focus(HEAD, est, TARGETS, ROBOT, -1, params, FOCUS, d).target)
    return out


def test_the_arc_search_finds_what_a_pointing_head_looks_at() -> None:
    # The model's offset carries a head that points at its target past it, often onto no
    # part at all; the arc from the head to the estimate still passes the part looked at.
    seq = [FACE, PARTS[0], FACE, PARTS[1], FACE, PARTS[2], FACE, PARTS[3], FACE, PARTS[4],
           FACE, PARTS[5]]
    want = [ROBOT, 0, ROBOT, 1, ROBOT, 2, ROBOT, 3, ROBOT, 4, ROBOT, 5]

    def right(got: list[int]) -> int:
        return sum(g == w for g, w in zip(got, want, strict=True))

    assert right(_pointing(MODEL, seq)) <= 2
    assert right(_pointing(dataclasses.replace(MODEL, arc_search=True), seq)) >= 9
    # an estimate that is on a scene point is left alone by the arc search
    assert _resolved(dataclasses.replace(MODEL, arc_search=True), [FACE, PARTS[2], FACE]) \
        == _resolved(MODEL, [FACE, PARTS[2], FACE])


def test_a_snapped_focus_is_the_part_itself() -> None:
    # a line of sight 3 deg beside button_2: the ray's nearest point is centimetres off the
    # button, the snapped focus is the button; a focus on nothing stays on the ray
    to = np.asarray(PARTS[1]) - HEAD
    to /= np.linalg.norm(to)
    axis = np.cross(to, [0.0, 0.0, 1.0])
    d = oracle_attention.rotate_floats(to, axis / np.linalg.norm(axis), math.radians(3.0))
    plain = attended_focus(HEAD, d, TARGETS, ROBOT, -1, MODEL, FOCUS)
    snapped = attended_focus(HEAD, d, TARGETS, ROBOT, -1,
                             dataclasses.replace(MODEL, snap=True), FOCUS)
    assert plain.target == snapped.target == 1
    assert np.linalg.norm(plain.point - np.asarray(PARTS[1])) > 0.03
    np.testing.assert_array_equal(snapped.point, np.asarray(PARTS[1]))
    assert snapped.angle == plain.angle
    up = np.array([0.0, 0.0, 1.0])
    nothing = attended_focus(HEAD, up, TARGETS, ROBOT, -1, dataclasses.replace(MODEL, snap=True),
                             FOCUS)
    assert nothing.target == -1
    np.testing.assert_allclose(nothing.point, HEAD + up)
