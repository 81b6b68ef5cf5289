"""The native Human-Head step, Gaze-Map step and gaze focus against the plain Python they
replaced (``oracle_humanhead``, ``oracle_gazemap``, ``oracle_gazefocus``), on random input:
generic values agree with the oracle to rounding, and anything at all (NaN, inf, empty,
degenerate, huge) gives what the oracle gives or a refusal, never a crash."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.gaze import GazeInputError, HeadFitParams
from actors.gaze.gazefocus import GazeFocusParams, gaze_focus
from actors.gaze.gazemap import GazeMap, GazeMapParams
from actors.gaze.messages import MarkerFrame
from eica_async import native as _native
from tests.gaze import oracle_gazefocus, oracle_gazemap
from tests.gaze.oracle_humanhead import OracleHumanHead
from tests.gaze.test_gaze_headpose import LAYOUT, rotation

finite = st.floats(-10.0, 10.0, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)
wild = st.one_of(finite, anything, st.sampled_from([0.0, 1e300, -1e300, 1e-300]))


def _close(a: Any, b: Any, tol: float = 1e-9) -> bool:
    """Equal, or both NaN, or within tol (relative to the magnitude), element by element."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        return False
    same_nan = np.isnan(x) == np.isnan(y)
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf, huge - -huge: (x == y) decides
        ok = np.isnan(x) | (x == y) | (np.abs(x - y) <= tol * np.maximum(1.0, np.abs(y)))
    return bool(same_nan.all() and ok.all())


# --- Human-Head's step ------------------------------------------------------------------

def _stream(params: HeadFitParams, **smooth: Any) -> _native.HeadStream:
    kw = {"stale_after_s": 0.5, "smoothing_s": 0.3, "noise_ref_m": 0.0, "max_smoothing_s": 1.0,
          "noise_window_s": 1.0, "smooth_cross": True, **smooth}
    return _native.HeadStream(
        LAYOUT, min_markers=params.min_markers, min_spread=params.min_spread,
        reject_outlier=params.reject_outlier, outlier_threshold=params.outlier_threshold,
        max_rms=params.max_rms, **kw)


def _frames(rng: np.random.Generator, n_frames: int, t: float, noise: float, drop: float
            ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Frames of 28 markers (float32), the head's 8 first, turning slowly with time."""
    rot = rotation(np.array([1.0, 0.1 * math.sin(t), 0.2 * math.cos(t), 0.05 * t]))
    head = LAYOUT @ rot.T + np.array([1.0, 0.2 * t, 1.2])
    positions, valid = [], []
    for _ in range(n_frames):
        full = np.vstack([head, rng.normal(size=(20, 3))]) + rng.normal(scale=noise,
                                                                        size=(28, 3))
        ok = rng.random(28) >= drop
        full[~ok] = np.nan
        positions.append(full.astype(np.float32))
        valid.append(ok)
    return positions, valid


def _as_frames(positions: list[np.ndarray], valid: list[np.ndarray]) -> list[MarkerFrame]:
    return [MarkerFrame(0.0, p, v) for p, v in zip(positions, valid, strict=True)]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), noise=st.sampled_from([0.0, 1e-3, 5e-3, 2e-2]),
       drop=st.sampled_from([0.0, 0.2, 0.6, 0.95]),
       smoothing=st.sampled_from([0.0, 0.1, 0.3]), noise_ref=st.sampled_from([0.0, 0.002]),
       smooth_cross=st.booleans(), max_rms=st.sampled_from([math.inf, 0.01]))
def test_native_human_head_step_equals_the_oracle(seed: int, noise: float, drop: float,
                                                  smoothing: float, noise_ref: float,
                                                  smooth_cross: bool, max_rms: float) -> None:
    rng = np.random.default_rng(seed)
    fit = HeadFitParams(max_rms=max_rms)
    smooth = {"smoothing_s": smoothing, "noise_ref_m": noise_ref, "smooth_cross": smooth_cross}
    native, oracle = _stream(fit, **smooth), OracleHumanHead(LAYOUT, fit, **smooth)
    now = 0.0
    for _ in range(40):
        now += float(rng.choice([0.02, 0.02, 0.02, 0.3, 0.7]))  # gaps make held and stale poses
        positions, valid = _frames(rng, int(rng.integers(1, 12)), now, noise, drop)
        got = native.step(_as_frames(positions, valid), now)
        want = oracle.step(positions, valid, now)
        assert (got is None) == (want is None)
        if got is None or want is None:
            continue
        assert got[0] == want[0]
        assert (got[1] is None) == (want[1] is None)
        if got[1] is not None and want[1] is not None:
            assert _close(got[1][0], want[1][0]) and _close(got[1][1], want[1][1]), (got, want)
    assert native.noise_ratio == pytest.approx(oracle.noise_ratio(), rel=1e-9)
    # the frames a stream fitted and the fits it got: the tracker's (oracle's) own counts
    frames, fitted, no_pose, outliers = native.counts()
    stats = oracle.tracker.stats()
    assert (frames, fitted, no_pose, outliers) == (stats["frames"], stats["fitted"],
                                                   stats["no_pose"], stats["outliers"])


@settings(max_examples=100, deadline=None)
@given(values=st.lists(wild, min_size=3 * 28, max_size=3 * 28),
       flags=st.lists(st.booleans(), min_size=28, max_size=28), frames=st.integers(1, 4))
def test_any_frame_gives_a_unit_line_of_sight_or_none_never_a_crash(
        values: list[float], flags: list[bool], frames: int) -> None:
    stream = _stream(HeadFitParams())
    with np.errstate(over="ignore", invalid="ignore"):
        pos = np.array(values).reshape(28, 3).astype(np.float32)
    out = stream.step(_as_frames([pos] * frames, [np.array(flags)] * frames), 1.0)
    if out is not None and out[1] is not None:
        position, direction = out[1]
        assert all(math.isfinite(c) for c in direction)
        assert math.hypot(*direction) == pytest.approx(1.0, abs=1e-9)
        assert all(math.isfinite(c) for c in position)


def test_bad_frames_are_refused_with_their_shape() -> None:
    stream = _stream(HeadFitParams())
    good, ok = np.zeros((28, 3), np.float32), np.ones(28, bool)
    with pytest.raises(ValueError, match=r"frames\[1\].positions: expected shape \(M >= 8, 3\)"):
        stream.step(_as_frames([good, np.zeros((5, 3), np.float32)], [ok, ok]), 0.0)
    with pytest.raises(ValueError, match=r"frames\[0\].valid: expected shape \(28,\)"):
        stream.step(_as_frames([good], [np.ones(27, bool)]), 0.0)
    with pytest.raises(TypeError, match=r"frames\[0\].positions: expected a float32 or float64"):
        stream.step(_as_frames([np.zeros((28, 3), np.int64)], [ok]), 0.0)
    with pytest.raises(TypeError, match=r"frames\[1\].valid: expected a bool array"):
        stream.step(_as_frames([good, good], [ok, ok.astype(np.int8)]), 0.0)
    with pytest.raises(AttributeError):
        stream.step([good], 0.0)  # arrays, not frames
    assert stream.counts() == (0, 0, 0, 0)  # nothing refused was counted as a frame
    assert stream.step([], 0.0) is None  # no frame: no pose (nothing fitted)


def test_a_frame_that_is_not_contiguous_reads_as_its_copy() -> None:
    rng = np.random.default_rng(3)
    positions, valid = _frames(rng, 3, 0.5, 1e-3, 0.2)
    wide = [np.repeat(p, 2, axis=0)[::2] for p in positions]  # the same rows, strided
    assert not wide[0].flags.c_contiguous
    a, b = _stream(HeadFitParams()), _stream(HeadFitParams())
    assert a.step(_as_frames(wide, valid), 0.5) == b.step(_as_frames(positions, valid), 0.5)


# --- Gaze-Map's step ----------------------------------------------------------------------

focus = st.one_of(st.none(), st.tuples(finite, finite, finite),
                  st.tuples(wild, wild, wild))


@st.composite
def _foci(draw: st.DrawFn) -> list[tuple[float, float, float] | None]:
    """Dwells near a few places, glances, gaps and wild values."""
    places = draw(st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=4))
    out: list[tuple[float, float, float] | None] = []
    for _ in range(draw(st.integers(1, 12))):
        kind = draw(st.sampled_from(["dwell", "dwell", "gap", "any"]))
        if kind == "dwell":
            x, y, z = draw(st.sampled_from(places))
            jitter = draw(st.floats(0.0, 0.05))
            out += [(x + jitter * math.sin(k), y, z - jitter * math.cos(k))
                    for k in range(draw(st.integers(1, 30)))]
        elif kind == "gap":
            out += [None] * draw(st.integers(1, 40))
        else:
            out.append(draw(focus))
    return out


@settings(max_examples=150, deadline=None)
@given(foci=_foci(), spread=st.sampled_from([1.0, 0.5, 2.0, math.nan]),
       cap=st.sampled_from([1, 2, 32]), beta=st.sampled_from([0.0, 0.02, 0.5]))
def test_native_gaze_map_equals_the_oracle(foci: list[tuple[float, float, float] | None],
                                           spread: float, cap: int, beta: float) -> None:
    params = GazeMapParams(max_components=cap, beta=beta)
    native, oracle = GazeMap(params), oracle_gazemap.GazeMap(params)
    native.spread_scale = oracle.spread_scale = spread
    for i, g in enumerate(foci):
        now = 0.05 * i
        assert native.step(g, now) == oracle.step(g, now)
        assert len(native) == len(oracle)
        assert native.last_component == oracle.last_component
    a, b = native.components(), oracle.components()
    np.testing.assert_array_equal(a.ids, b.ids)
    for name in ("w", "mu", "sigma", "w_r", "t"):
        assert _close(getattr(a, name), getattr(b, name)), name
    assert native.rejected_inputs == oracle.rejected_inputs
    assert native.strongest_id() == oracle.strongest_id()
    assert native.most_recent_id() == oracle.most_recent_id()
    assert _close(native.max_weight(), oracle.max_weight())
    assert _close(native.total_weight(), oracle.total_weight())
    q = np.array([[0.0, 0.0, 0.0], *[g for g in foci if g is not None][:3]], dtype=np.float64)
    with np.errstate(all="ignore"):
        assert _close(native.density(q), oracle.density(q))
    for mine, theirs in ((native.strongest(), oracle.strongest()),
                         (native.most_recent(), oracle.most_recent())):
        assert (mine is None) == (theirs is None)
        if mine is not None and theirs is not None:
            assert mine.id == theirs.id and _close(mine.mu, theirs.mu)


def test_a_gaze_map_takes_arrays_lists_and_refuses_the_rest() -> None:
    gm = GazeMap()
    for g in (np.array([1.0, 0.0, 0.5]), [1.0, 0.0, 0.5], "abc", [1.0, 2.0], np.zeros(4),
              [math.nan, 0.0, 0.0], (math.inf, 0.0, 0.0)):
        gm.step(g, 0.0)
    assert gm.rejected_inputs == 5
    with pytest.raises(ValueError, match="focus: not finite"):
        _native.GazeMap(**{f: getattr(GazeMapParams(), f) for f in GazeMapParams.__slots__}
                        ).step((math.nan, 0.0, 0.0), 0.0)
    with pytest.raises(GazeInputError, match=r"points: expected shape \(N, 3\)"):
        gm.density(np.zeros((2, 2)))
    assert gm.density(np.zeros((0, 3))).shape == (0,)


# --- the gaze focus -----------------------------------------------------------------------

vec = st.tuples(wild, wild, wild)
scene = st.one_of(st.none(), st.lists(st.tuples(finite, finite, finite), max_size=8),
                  st.lists(vec, max_size=8))


@settings(max_examples=300, deadline=None)
@given(position=st.one_of(st.tuples(finite, finite, finite), vec),
       direction=st.one_of(st.tuples(finite, finite, finite), vec,
                           st.just((0.0, 0.0, 0.0))),
       targets=scene, tol=st.sampled_from([0.01, math.radians(15.0), 3.0]),
       as_array=st.booleans())
def test_native_gaze_focus_equals_the_oracle(position: tuple[float, float, float],
                                             direction: tuple[float, float, float],
                                             targets: list[tuple[float, float, float]] | None,
                                             tol: float, as_array: bool) -> None:
    p = GazeFocusParams(angular_tolerance=tol)
    scene_in: Any = targets
    if as_array and targets is not None:
        scene_in = np.array(targets, dtype=np.float64).reshape(-1, 3)
    with np.errstate(all="ignore"):
        got = gaze_focus(position, direction, scene_in, p)
        want = oracle_gazefocus.gaze_focus(position, direction,
                                           None if targets == [] else scene_in, p)
    assert got.target == want.target
    assert _close(got.point, want.point) and _close(got.angle, want.angle)


def test_a_gaze_focus_refuses_bad_shapes_with_the_gaze_error() -> None:
    with pytest.raises(GazeInputError, match=r"position: expected shape \(3\)"):
        gaze_focus([0.0, 0.0], (1.0, 0.0, 0.0))
    with pytest.raises(GazeInputError, match=r"targets: expected shape \(N, 3\)"):
        gaze_focus((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), np.zeros((2, 2)))
    with pytest.raises(GazeInputError, match="direction: not numeric"):
        gaze_focus((0.0, 0.0, 0.0), "ab")
    f = gaze_focus(np.zeros(3), np.array([1.0, 0.0, 0.0]), np.zeros((0, 3)))
    assert f.target == -1 and f.point.tolist() == [1.0, 0.0, 0.0] and math.isnan(f.angle)


# --- Speaking's spectral detector ---------------------------------------------------------

block = st.lists(st.one_of(st.floats(-1.0, 1.0), wild), max_size=700)


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), blocks=st.lists(st.integers(0, 900), min_size=1,
                                                       max_size=30),
       level=st.sampled_from([0.0, 1e-6, 1e-3, 0.3]), tone=st.booleans(),
       rate=st.sampled_from([8000.0, 16000.0]))
def test_native_spectral_detector_equals_the_oracle(seed: int, blocks: list[int], level: float,
                                                   tone: bool, rate: float) -> None:
    from actors.gaze.speaking import SpectralSpeechDetector, SpectralSpeechParams
    from tests.gaze.oracle_speaking import SpectralSpeechDetector as Oracle

    p = SpectralSpeechParams(sample_rate=rate)
    native, oracle = SpectralSpeechDetector(p), Oracle(p)
    rng = np.random.default_rng(seed)
    start, now = 0, 0.0
    for size in blocks:
        x = rng.normal(scale=level, size=size)
        if tone:
            x += 0.2 * np.sin(2 * np.pi * 300.0 * (start + np.arange(size)) / rate)
        start += size
        now += size / rate
        assert native.update(x, now) == oracle.update(x, now)
        assert native.speaking_duration(now) == oracle.speaking_duration(now)
    assert native.frames == oracle.frames
    assert _close(native.noise_floor, oracle.noise_floor)


@settings(max_examples=100, deadline=None)
@given(blocks=st.lists(block, min_size=1, max_size=6))
def test_any_sound_gives_what_the_oracle_gives(blocks: list[list[float]]) -> None:
    from actors.gaze.speaking import SpectralSpeechDetector, SpectralSpeechParams
    from tests.gaze.oracle_speaking import SpectralSpeechDetector as Oracle

    p = SpectralSpeechParams(sample_rate=8000.0, frame_s=0.008)  # 64-sample frames
    native, oracle = SpectralSpeechDetector(p), Oracle(p)
    for i, b in enumerate(blocks):
        with np.errstate(all="ignore"):
            assert native.update(b, 0.1 * i) == oracle.update(b, 0.1 * i)
    assert native.frames == oracle.frames


@settings(max_examples=60, deadline=None)
@given(blocks=st.lists(block, min_size=1, max_size=6),
       dtype=st.sampled_from(["<f4", ">f4", "<f8", ">f8"]), stride=st.sampled_from([1, 2]))
def test_float32_sound_is_read_as_its_exact_widening(blocks: list[list[float]], dtype: str,
                                                     stride: int) -> None:
    """The sound channel carries float32: the native core reads it (and float64) as it is,
    any other dtype or a strided view as well, with what the oracle makes of float64."""
    from actors.gaze.speaking import SpectralSpeechDetector, SpectralSpeechParams
    from tests.gaze.oracle_speaking import SpectralSpeechDetector as Oracle

    p = SpectralSpeechParams(sample_rate=8000.0, frame_s=0.008)  # 64-sample frames
    native, oracle = SpectralSpeechDetector(p), Oracle(p)
    for i, b in enumerate(blocks):
        with np.errstate(all="ignore"):
            x = np.array(b, dtype=np.float64).astype(dtype)[::stride]
            assert native.update(x, 0.1 * i) == oracle.update(x.astype(np.float64), 0.1 * i)
    assert native.frames == oracle.frames
    assert _close(native.noise_floor, oracle.noise_floor)


def test_a_detector_refuses_samples_that_are_not_one_dimensional() -> None:
    from actors.gaze.speaking import SpectralSpeechDetector

    with pytest.raises(GazeInputError, match=r"samples: expected shape \(N\)"):
        SpectralSpeechDetector().update(np.zeros((2, 2)), 0.0)
    with pytest.raises(ValueError, match="band: expected 33 bins"):
        _native.SpectralVad(np.hanning(64), np.ones(3, bool), sample_rate=8000.0, scale=1.0,
                            rise=1.0, snr=1.0, min_energy=0.0, min_band_ratio=0.5,
                            onset_frames=1)
