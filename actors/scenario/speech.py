"""Synthetic speech sound: voiced, syllabically modulated noise-and-harmonics in utterances.

Outside utterances the signal is exactly zero (the paper's simulated detector: speech
whenever the sound is not zero); inside, the envelope never reaches zero and the spectrum
has a fundamental and harmonics in the voice band, so a spectral voice-activity detector has
something real to work on. Samples are quantised to the int16 grid so that storing them as
16-bit PCM is lossless.
"""

from __future__ import annotations

import numpy as np

from actors.scenario.model import F32, F64, Sound
from actors.scenario.params import SoundParams

PCM_SCALE = 32767.0


def quantise(samples: F64) -> F32:
    """Samples in [-1, 1] rounded onto the 16-bit PCM grid."""
    grid = np.clip(samples, -1.0, 1.0)
    grid *= PCM_SCALE
    np.round(grid, out=grid)
    grid /= PCM_SCALE
    return grid.astype(np.float32)


def _harmonics(phase: F64, harmonics: int) -> F64:
    """sum over h = 1..harmonics of sin(h * phase) / h, scaled to a peak of 1; computed in
    place, one harmonic at a time (the same operations, in the same order, as the sum of
    the terms: the same bits)."""
    voiced = np.zeros_like(phase)
    term = np.empty_like(phase)
    for h in range(1, harmonics + 1):
        np.multiply(h, phase, out=term)
        np.sin(term, out=term)
        term /= h
        voiced += term
    voiced /= np.max(np.abs(voiced))
    return voiced


def _voice(ti: F64, ki: np.ndarray, utterances: F64, params: SoundParams,
           rng: np.random.Generator) -> F64:
    """The samples at times `ti`, each inside utterance `ki`: syllabic envelope, ramps at
    the utterance's ends, a jittered fundamental with its harmonics, and noise."""
    starts, ends = utterances[:, 0], utterances[:, 1]
    phase0 = rng.uniform(0, np.pi, size=len(utterances))[ki]
    rel = ti - starts[ki]
    envelope = params.envelope_floor + (1 - params.envelope_floor) * np.abs(
        np.sin(np.pi * params.syllable_rate_hz * rel + phase0)
    )
    ramp = np.clip(np.minimum(rel, ends[ki] - ti) / params.ramp_s, 1e-3, 1.0)
    # each array goes once it is used: the sound's arrays are a build's memory peak
    level: F64 = np.asarray(params.amplitude * envelope * ramp, dtype=np.float64)
    del rel, envelope, ramp
    f0 = params.f0_hz * (1 + params.f0_jitter * np.sin(2 * np.pi * 0.3 * ti + phase0))
    del phase0
    phase = 2 * np.pi * np.cumsum(f0) / params.rate_hz
    del f0
    voiced = _harmonics(phase, params.harmonics)
    del phase
    voiced += params.noise_fraction * rng.standard_normal(len(ti))
    level *= voiced
    return level


def synthesise(
    utterances: F64, duration_s: float, params: SoundParams, rng: np.random.Generator
) -> Sound:
    """The sound channel for the given (N, 2) utterance intervals."""
    n = round(duration_s * params.rate_hz)
    t = np.arange(n, dtype=np.float64) / params.rate_hz
    out = np.zeros(n)
    if len(utterances) == 0:
        return Sound(params.rate_hz, out.astype(np.float32))
    starts, ends = utterances[:, 0], utterances[:, 1]
    k = np.searchsorted(starts, t, side="right") - 1
    inside = (k >= 0) & (t < ends[np.maximum(k, 0)])
    ti, ki = t[inside], k[inside]
    del t, k  # the voiced samples' arrays (`_voice`) are what a build's memory peaks on
    out[inside] = _voice(ti, ki, utterances, params, rng)
    samples = quantise(out)
    # Quantisation may round a quiet sample to zero; keep every utterance sample non-zero so
    # that "not zero" means "speaking" sample by sample.
    idx = np.flatnonzero(inside)
    zero = idx[samples[idx] == 0]
    samples[zero] = np.float32(1.0 / PCM_SCALE)
    return Sound(params.rate_hz, samples)
