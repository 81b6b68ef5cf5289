"""The NumPy spectral voice-activity detector that the native core
(``eica_async._native.SpectralVad``) replaced (main's ``actors/gaze/speaking.py`` at
c4659aa), kept as the test oracle; its parameters and segmenter are the product's own."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from actors.gaze._arrays import FloatArray, as_float
from actors.gaze.speaking import SpectralSpeechParams, SpeechSegmenter


class SpectralSpeechDetector:
    """Short-time FFT energy in the speech band against a tracked noise floor, with hangover."""

    def __init__(self, params: SpectralSpeechParams | None = None) -> None:
        self.params = p = params or SpectralSpeechParams()
        self._len = round(p.frame_s * p.sample_rate)
        self._window = np.hanning(self._len)
        freqs = np.fft.rfftfreq(self._len, 1.0 / p.sample_rate)
        self._band = (freqs >= p.band_hz[0]) & (freqs <= p.band_hz[1])
        self._rise = 10.0 ** (p.floor_rise_db_per_s * p.frame_s / 10.0)
        self._snr = 10.0 ** (p.snr_db / 10.0)
        self._pending: FloatArray = np.zeros(0)
        self._floor = math.nan
        self._run = 0
        self._segments = SpeechSegmenter(p.hangover_s)
        self.frames = 0
        """frames analysed so far."""

    def update(self, samples: Any, now: float) -> bool:
        """Feed the block of samples (1-D) that ends at `now`; analyses every complete frame."""
        block = as_float(samples, (None,), "samples")
        buf = np.concatenate((self._pending, block)) if self._pending.size else block
        k = buf.size // self._len
        self._pending = buf[k * self._len :].copy()
        if k:
            frames = buf[: k * self._len].reshape(k, self._len)
            band, total = self._energies(frames)
            rate = self.params.sample_rate
            ends = now - (self._pending.size + self._len * np.arange(k - 1, -1, -1)) / rate
            for e_band, e_total, t in zip(
                band.tolist(), total.tolist(), ends.tolist(), strict=True
            ):
                self._segments.observe(self._voiced(e_band, e_total), t)
        return self._segments.speaking(now)

    def _energies(self, frames: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per frame: band energy and total energy, per sample of the frame."""
        power = np.abs(np.fft.rfft(frames * self._window, axis=1)) ** 2
        scale = 1.0 / (self._len * float(np.dot(self._window, self._window)))
        return power[:, self._band].sum(axis=1) * scale, power.sum(axis=1) * scale

    def _voiced(self, e_band: float, e_total: float) -> bool:
        p = self.params
        self.frames += 1
        floor = e_band if math.isnan(self._floor) else min(e_band, self._floor * self._rise)
        self._floor = max(floor, p.min_energy)
        loud = e_band > p.min_energy and e_band > self._snr * self._floor
        tonal = e_total > 0.0 and e_band >= p.min_band_ratio * e_total
        self._run = self._run + 1 if (loud and tonal) else 0
        return self._run >= p.onset_frames

    @property
    def noise_floor(self) -> float:
        """The tracked band energy of the background (NaN before the first frame)."""
        return self._floor

    def speaking_duration(self, now: float) -> float:
        """Seconds since the current utterance began; 0 when silent."""
        return self._segments.speaking_duration(now)
