"""Speaking: whether the human is speaking, and for how long.

Two detectors with one face (`update(samples, now) -> bool`, `speaking_duration(now)`):

- `PowerSpeechDetector`, the paper's simulation: speech whenever the sound's power over a
  short window is above a threshold (the paper: "whenever the sound signal is not zero").
- `SpectralSpeechDetector`, for real audio and the default: the short-time spectrum's
  energy in the speech band against a tracked noise floor and against the total energy.
  On espeak-ng speech mixed with pink noise it holds its agreement with the known
  intervals down to 0 dB SNR, where the power detector hears speech all the time as soon as
  there is any background (``speechcorpus.py``, docs/decisions/0150).

Both hand their per-window decisions to a `SpeechSegmenter`, which bridges short pauses:
[choice] an utterance lasts until no voiced window has been seen for `hangover_s`, so the
gaps between words and short breaths do not restart the "speaking for > 4 s" clocks of
Look-At-Human and Mutual-Attention.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from actors.gaze._arrays import FloatArray, as_float
from actors.gaze.errors import require
from eica_async import native as _native


class SpeechDetector(Protocol):
    """What the Speaking process needs of a detector."""

    def update(self, samples: Any, now: float) -> bool:
        """Feed the block of samples that ends at `now`; True while speech is present."""
        ...

    def speaking_duration(self, now: float) -> float:
        """Seconds since the current utterance began; 0 when silent."""
        ...


class SpeechSegmenter:
    """Turns voiced/unvoiced decisions into utterances, bridging pauses under `hangover_s`."""

    def __init__(self, hangover_s: float) -> None:
        require(hangover_s >= 0.0, "SpeechSegmenter", "hangover_s", ">= 0", hangover_s)
        self.hangover_s = hangover_s
        self._start = math.nan
        self._last_voice = -math.inf

    def observe(self, voiced: bool, t: float) -> bool:
        """One decision at time t; returns whether an utterance is in progress."""
        if voiced:
            if not self.speaking(t):
                self._start = t
            self._last_voice = t
        return self.speaking(t)

    def speaking(self, now: float) -> bool:
        """Whether an utterance is in progress at `now` (its hangover not yet run out)."""
        return now - self._last_voice <= self.hangover_s

    def speaking_duration(self, now: float) -> float:
        """Seconds since the current utterance began; 0 when silent."""
        return max(0.0, now - self._start) if self.speaking(now) else 0.0


@dataclass(frozen=True, slots=True)
class PowerSpeechParams:
    """The paper's simulated Speaking: power over a short window above a threshold."""

    sample_rate: float = 16000.0
    """Hz: rate of the sound channel."""
    window_s: float = 0.02
    """s: the short window the power (mean square) is taken over."""
    threshold: float = 1e-6
    """mean square (full scale 1.0) above which there is sound [choice: -60 dBFS, the paper's
    'not zero' with a margin for quantisation noise]."""
    hangover_s: float = 0.5
    """s: pauses shorter than this do not end an utterance (see module doc)."""

    def __post_init__(self) -> None:
        n = "PowerSpeechParams"
        require(self.sample_rate > 0.0, n, "sample_rate", "> 0", self.sample_rate)
        require(self.window_s > 0.0, n, "window_s", "> 0", self.window_s)
        require(self.threshold >= 0.0, n, "threshold", ">= 0", self.threshold)
        require(self.hangover_s >= 0.0, n, "hangover_s", ">= 0", self.hangover_s)


class PowerSpeechDetector:
    """Speech present while the mean square of the last `window_s` of sound exceeds a threshold."""

    def __init__(self, params: PowerSpeechParams | None = None) -> None:
        self.params = p = params or PowerSpeechParams()
        self._n = max(1, round(p.window_s * p.sample_rate))
        self._tail: FloatArray = np.zeros(0)
        self._segments = SpeechSegmenter(p.hangover_s)
        self.power = 0.0
        """mean square over the last window."""

    def update(self, samples: Any, now: float) -> bool:
        """Feed the block of samples (1-D) that ends at `now`."""
        block = as_float(samples, (None,), "samples")
        if block.size:
            if block.size >= self._n:  # the block fills the window alone (20 ms blocks do)
                tail = block[-self._n :]
                self._tail = tail.copy() if block is samples else tail
            else:
                self._tail = np.concatenate((self._tail, block))[-self._n :]
            self.power = float(np.dot(self._tail, self._tail)) / self._tail.size
        return self._segments.observe(self.power > self.params.threshold, now)

    def speaking_duration(self, now: float) -> float:
        """Seconds since the current utterance began; 0 when silent."""
        return self._segments.speaking_duration(now)


@dataclass(frozen=True, slots=True)
class SpectralSpeechParams:
    """A spectral voice-activity detector for real audio."""

    sample_rate: float = 16000.0
    """Hz: rate of the audio."""
    frame_s: float = 0.032
    """s: FFT frame (512 samples at 16 kHz); frames do not overlap [choice: half the cost of
    50% overlap, and the hangover smooths the decisions anyway]."""
    band_hz: tuple[float, float] = (100.0, 3400.0)
    """Hz: the speech band: the telephone band's top, and low enough to hold a voice's
    fundamental [choice: on espeak-ng speech in pink noise (``eica bench speech``) 100 Hz
    agreed 1.5-2.7 points better than 300 Hz at every SNR from clean to 0 dB, and a voice
    whose energy lies mostly in its fundamental (a low male voice, the generator's) is heard
    at all; docs/decisions/0150]."""
    snr_db: float = 6.0
    """dB: band energy over the noise floor that counts as voiced."""
    min_band_ratio: float = 0.5
    """fraction of the frame's energy that must lie in the band (rejects hum and hiss)."""
    floor_rise_db_per_s: float = 3.0
    """dB/s: how fast the noise floor may rise; it falls at once to any quieter frame
    [choice: minimum tracking; speech has pauses, so the floor finds the noise between them]."""
    min_energy: float = 1e-10
    """absolute band energy per sample (full scale 1.0) under which a frame is silence."""
    onset_frames: int = 2
    """consecutive voiced frames before an utterance starts (rejects clicks)."""
    hangover_s: float = 0.5
    """s: pauses shorter than this do not end an utterance (see module doc)."""

    def __post_init__(self) -> None:
        n = "SpectralSpeechParams"
        lo, hi = self.band_hz
        require(self.sample_rate > 0.0, n, "sample_rate", "> 0", self.sample_rate)
        require(self.frame_s * self.sample_rate >= 16, n, "frame_s", ">= 16 samples", self.frame_s)
        require(
            0.0 <= lo < hi <= self.sample_rate / 2,
            n,
            "band_hz",
            "0 <= lo < hi <= fs/2",
            self.band_hz,
        )
        require(
            0.0 <= self.min_band_ratio <= 1.0, n, "min_band_ratio", "in [0, 1]", self.min_band_ratio
        )
        require(
            self.floor_rise_db_per_s >= 0.0,
            n,
            "floor_rise_db_per_s",
            ">= 0",
            self.floor_rise_db_per_s,
        )
        require(self.onset_frames >= 1, n, "onset_frames", ">= 1", self.onset_frames)
        require(self.hangover_s >= 0.0, n, "hangover_s", ">= 0", self.hangover_s)


class SpectralSpeechDetector:
    """Short-time FFT energy in the speech band against a tracked noise floor, with hangover.
    The window, the band and the constants are made here; the frames' spectra and the
    floor's tracking are the native core's (``eica_async._native.SpectralVad``)."""

    def __init__(self, params: SpectralSpeechParams | None = None) -> None:
        self.params = p = params or SpectralSpeechParams()
        n = round(p.frame_s * p.sample_rate)
        window = np.hanning(n)
        freqs = np.fft.rfftfreq(n, 1.0 / p.sample_rate)
        self._core = _native.SpectralVad(
            window, (freqs >= p.band_hz[0]) & (freqs <= p.band_hz[1]),
            sample_rate=p.sample_rate, scale=1.0 / (n * float(np.dot(window, window))),
            rise=10.0 ** (p.floor_rise_db_per_s * p.frame_s / 10.0),
            snr=10.0 ** (p.snr_db / 10.0), min_energy=p.min_energy,
            min_band_ratio=p.min_band_ratio, onset_frames=p.onset_frames)
        self._segments = SpeechSegmenter(p.hangover_s)

    @property
    def frames(self) -> int:
        """frames analysed so far."""
        return self._core.frames

    def update(self, samples: Any, now: float) -> bool:
        """Feed the block of samples (1-D) that ends at `now`; analyses every complete frame."""
        for voiced, t in self._core.feed(_samples(samples), now):
            self._segments.observe(voiced, t)
        return self._segments.speaking(now)

    @property
    def noise_floor(self) -> float:
        """The tracked band energy of the background (NaN before the first frame)."""
        return self._core.noise_floor

    def speaking_duration(self, now: float) -> float:
        """Seconds since the current utterance began; 0 when silent."""
        return self._segments.speaking_duration(now)


_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def _samples(value: Any) -> Any:
    """A 1-D float32 or float64 array as it is (the native core reads both, float32 being
    what the sound channel carries); anything else checked and converted to float64."""
    if type(value) is np.ndarray and value.ndim == 1 and value.dtype in _FLOATS:
        return value
    return as_float(value, (None,), "samples")
