"""The generator's memory-lean steps give the bits of the plain expressions they replaced.

A scenario build drops its large arrays as soon as they are used and draws the markers'
noise a block of frames at a time (docs/decisions/0177). The plain versions below are the
oracles: the sound, its quantisation and the marker noise must come out bit for bit the
same, so a scenario (and every figure measured on it) is unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from actors.scenario import load_config
from actors.scenario.generator import NOISE_BLOCK, _add_marker_noise
from actors.scenario.model import Sound
from actors.scenario.params import SoundParams
from actors.scenario.speech import PCM_SCALE, _harmonics, quantise, synthesise


def _quantise_oracle(samples: np.ndarray) -> np.ndarray:
    out = (np.round(np.clip(samples, -1.0, 1.0) * PCM_SCALE) / PCM_SCALE).astype(np.float32)
    return np.asarray(out)


def _synthesise_oracle(utterances: np.ndarray, duration_s: float, params: SoundParams,
                       rng: np.random.Generator) -> Sound:
    n = round(duration_s * params.rate_hz)
    t = np.arange(n, dtype=np.float64) / params.rate_hz
    out = np.zeros(n)
    if len(utterances) == 0:
        return Sound(params.rate_hz, out.astype(np.float32))
    starts, ends = utterances[:, 0], utterances[:, 1]
    k = np.searchsorted(starts, t, side="right") - 1
    inside = (k >= 0) & (t < ends[np.maximum(k, 0)])
    ti, ki = t[inside], k[inside]
    rel, left = ti - starts[ki], ends[ki] - ti
    phase0 = rng.uniform(0, np.pi, size=len(utterances))[ki]
    envelope = params.envelope_floor + (1 - params.envelope_floor) * np.abs(
        np.sin(np.pi * params.syllable_rate_hz * rel + phase0)
    )
    ramp = np.clip(np.minimum(rel, left) / params.ramp_s, 1e-3, 1.0)
    f0 = params.f0_hz * (1 + params.f0_jitter * np.sin(2 * np.pi * 0.3 * ti + phase0))
    phase = 2 * np.pi * np.cumsum(f0) / params.rate_hz
    voiced = sum(np.sin(h * phase) / h for h in range(1, params.harmonics + 1))
    voiced = voiced / np.max(np.abs(voiced))
    noise = params.noise_fraction * rng.standard_normal(len(ti))
    out[inside] = params.amplitude * envelope * ramp * (voiced + noise)
    samples = _quantise_oracle(out)
    idx = np.flatnonzero(inside)
    zero = idx[samples[idx] == 0]
    samples[zero] = np.float32(1.0 / PCM_SCALE)
    return Sound(params.rate_hz, samples)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


_floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float64, st.integers(0, 300),
                  elements=st.one_of(_floats, st.floats(-2.0, 2.0))))
def test_quantise_equals_the_plain_expression(samples: np.ndarray) -> None:
    with np.errstate(all="ignore"):
        assert _same_bits(quantise(samples), _quantise_oracle(samples))


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float64, st.integers(1, 300),
                  elements=st.one_of(_floats, st.floats(-1e6, 1e6))),
       st.integers(1, 9))
def test_harmonics_equal_the_sum_of_terms(phase: np.ndarray, harmonics: int) -> None:
    with np.errstate(all="ignore"):  # inf and NaN go through both alike
        terms = sum(np.sin(h * phase) / h for h in range(1, harmonics + 1))
        expected = terms / np.max(np.abs(terms))
        got = _harmonics(phase, harmonics)
    assert _same_bits(got, np.asarray(expected))


@st.composite
def _utterances(draw: st.DrawFn) -> tuple[np.ndarray, float]:
    duration = draw(st.floats(0.01, 6.0))
    cuts = sorted(draw(st.lists(st.floats(0.0, duration), max_size=12, unique=True)))
    pairs = [(a, b) for a, b in zip(cuts[::2], cuts[1::2], strict=False) if b > a]
    return np.asarray(pairs, dtype=np.float64).reshape(-1, 2), duration


@settings(max_examples=60, deadline=None)
@given(_utterances(), st.integers(0, 2**32 - 1))
def test_synthesise_equals_the_plain_synthesis(case: tuple[np.ndarray, float],
                                               seed: int) -> None:
    utterances, duration = case
    params = load_config().generator.sound
    try:
        want = _synthesise_oracle(utterances, duration, params, np.random.default_rng(seed))
    except ValueError:  # utterances between two samples: no voiced sample to scale
        with pytest.raises(ValueError, match="zero-size"):
            synthesise(utterances, duration, params, np.random.default_rng(seed))
        return
    got = synthesise(utterances, duration, params, np.random.default_rng(seed))
    assert got.rate_hz == want.rate_hz
    assert _same_bits(got.samples, want.samples)


def test_utterances_between_two_samples_fail_as_before() -> None:
    params = load_config().generator.sound
    utterances = np.array([[1.00001, 1.00002]])
    with pytest.raises(ValueError, match="zero-size"):
        _synthesise_oracle(utterances, 2.0, params, np.random.default_rng(0))
    with pytest.raises(ValueError, match="zero-size"):
        synthesise(utterances, 2.0, params, np.random.default_rng(0))


def test_synthesise_of_a_long_scenario_equals_the_plain_synthesis() -> None:
    params = load_config().generator.sound
    utterances = np.array([[0.5, 4.0], [5.0, 11.5], [12.0, 12.001], [13.0, 30.0]])
    got = synthesise(utterances, 30.0, params, np.random.default_rng(3))
    want = _synthesise_oracle(utterances, 30.0, params, np.random.default_rng(3))
    assert _same_bits(got.samples, want.samples)


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 3 * NOISE_BLOCK + 5), st.integers(1, 4),
       st.one_of(st.just(0.0), st.floats(1e-6, 1.0), st.just(1e30), st.just(np.inf)),
       st.integers(0, 2**32 - 1))
def test_marker_noise_in_blocks_equals_one_draw(frames: int, markers: int, sd: float,
                                                seed: int) -> None:
    start = np.random.default_rng(seed + 1).normal(size=(frames, markers, 3))
    want = start.copy()
    rng = np.random.default_rng(seed)
    with np.errstate(invalid="ignore", over="ignore"):
        want += sd * rng.standard_normal(want.shape, dtype=np.float32)
        after_want = rng.random()
        got = start.copy()
        rng = np.random.default_rng(seed)
        _add_marker_noise(got, sd, rng)
    assert _same_bits(got, want)
    assert rng.random() == after_want  # the stream goes on where one draw leaves it
