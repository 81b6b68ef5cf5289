"""Speech the project makes itself, to measure the Speaking detectors on: espeak-ng's voices
placed at known times, mixed with noise (sox's) at known signal-to-noise ratios.

    eica bench speech      # frame agreement of both detectors, per SNR (JSON)

Frame agreement is the share of 20 ms blocks (the player's sound blocks) in which a
detector's "speaking" equals the reference: inside an utterance's known interval (from the
first to the last sample espeak-ng voiced, the pauses between its words included) or not.
The false-alarm rate is the share of the reference's silent blocks marked as speech.

Needs the Debian packages espeak-ng and sox (``.ci/debian-packages.txt``).
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import tempfile
import wave
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from actors.gaze.speaking import (
    PowerSpeechDetector,
    PowerSpeechParams,
    SpectralSpeechDetector,
    SpectralSpeechParams,
    SpeechDetector,
)
from eica_async import EicaError

RATE_HZ = 16000
BLOCK_S = 0.02
SENTENCES = (
    "Press the first button, and keep it pressed.",
    "Now turn the knob to the right until it clicks.",
    "Look at the screen. It shows the number ten.",
    "Good. Then the second button, here on the left.",
    "That is all there is to it.",
    "Do you see the light next to the knob?",
)
VOICES = ("en", "en-us", "en+f3", "en+m3")
SNRS_DB = (30.0, 20.0, 10.0, 5.0)


class SpeechCorpusError(EicaError):
    """espeak-ng or sox missing or failing (names the command)."""


@dataclass(frozen=True, slots=True, eq=False)
class Corpus:
    """A mono signal at RATE_HZ and the known utterance intervals (s)."""

    samples: np.ndarray  # float64 in [-1, 1]
    intervals: np.ndarray  # (N, 2)
    rate_hz: int = RATE_HZ

    def reference(self, block_s: float = BLOCK_S) -> np.ndarray:
        """Per block (at its end time), whether an utterance is under way."""
        ends = np.arange(1, len(self.samples) // round(block_s * self.rate_hz) + 1) * block_s
        inside = (ends[:, None] >= self.intervals[:, 0]) & (ends[:, None] < self.intervals[:, 1])
        return np.asarray(inside.any(axis=1), dtype=np.bool_)


def _run(cmd: list[str]) -> None:
    if shutil.which(cmd[0]) is None:
        raise SpeechCorpusError(f"{cmd[0]} is not installed (apt-get install {cmd[0]})")
    done = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=60)
    if done.returncode != 0:
        raise SpeechCorpusError(f"{' '.join(cmd[:2])} ... failed: {done.stderr.strip()}")


def _read_wav(path: Path) -> np.ndarray:
    with wave.open(str(path), "rb") as w:
        pcm = np.frombuffer(w.readframes(w.getnframes()), "<i2")
    return pcm.astype(np.float64) / 32768.0


def utterance(text: str, voice: str, folder: Path, rate_wpm: int = 160) -> np.ndarray:
    """One sentence spoken by espeak-ng, resampled to RATE_HZ by sox, its leading and
    trailing silence trimmed (so its known interval is exactly its length)."""
    raw, out = folder / "raw.wav", folder / "utt.wav"
    _run(["espeak-ng", "-v", voice, "-s", str(rate_wpm), "-w", str(raw), text])
    _run(["sox", str(raw), "-r", str(RATE_HZ), "-b", "16", str(out),
          "silence", "1", "0.01", "0.5%", "reverse", "silence", "1", "0.01", "0.5%", "reverse"])
    return _read_wav(out)


def noise(kind: str, seconds: float, folder: Path, seed: int) -> np.ndarray:
    """sox's noise generator ("whitenoise", "pinknoise", "brownnoise"), RATE_HZ, unit RMS."""
    out = folder / "noise.wav"
    _run(["sox", "-R", "-n", "-r", str(RATE_HZ), "-b", "16", str(out), "synth", f"{seconds}",
          kind, "vol", "0.5"])
    x = _read_wav(out)
    # sox -R repeats its own noise; roll it by the seed so corpora differ
    x = np.roll(x, int(np.random.default_rng(seed).integers(len(x))))
    return np.asarray(x / (np.sqrt(np.mean(x * x)) or 1.0), dtype=np.float64)


def make_corpus(folder: Path, seed: int = 0, n: int = 8,
                sentences: Sequence[str] = SENTENCES, voices: Sequence[str] = VOICES) -> Corpus:
    """`n` utterances (sentences and voices in turn) separated by silent pauses of 0.6-2.5 s
    drawn from `seed`, with 1 s of silence before the first and after the last."""
    rng = np.random.default_rng(seed)
    parts, intervals, t = [np.zeros(RATE_HZ)], [], 1.0
    for i in range(n):
        u = utterance(sentences[(seed + i) % len(sentences)], voices[(seed + i) % len(voices)],
                      folder)
        intervals.append((t, t + len(u) / RATE_HZ))
        t += len(u) / RATE_HZ
        pause = round(float(rng.uniform(0.6, 2.5)) * RATE_HZ) if i < n - 1 else RATE_HZ
        parts += [u, np.zeros(pause)]
        t += pause / RATE_HZ
    return Corpus(np.concatenate(parts), np.asarray(intervals, dtype=np.float64))


def mixed(corpus: Corpus, background: np.ndarray, snr_db: float) -> Corpus:
    """The corpus with `background` (unit RMS, at least as long) added at `snr_db`: the
    speech's mean power over its utterances against the noise's."""
    ref = corpus.reference(1.0 / corpus.rate_hz)
    speech_power = float(np.mean(corpus.samples[: len(ref)][ref] ** 2))
    scale = np.sqrt(speech_power / 10.0 ** (snr_db / 10.0))
    x = corpus.samples + scale * background[: len(corpus.samples)]
    return dataclasses.replace(corpus, samples=np.clip(x, -1.0, 1.0))


def agreement(make: Callable[[], SpeechDetector], corpus: Corpus,
              block_s: float = BLOCK_S) -> dict[str, float]:
    """Frame agreement and false-alarm rate of a detector fed the corpus in blocks."""
    k = round(block_s * corpus.rate_hz)
    ref = corpus.reference(block_s)
    det = make()
    said = np.array([det.update(corpus.samples[i * k:(i + 1) * k], (i + 1) * block_s)
                     for i in range(len(ref))], dtype=np.bool_)
    silent = ~ref
    return {"agreement": float(np.mean(said == ref)),
            "false_alarm": float(np.mean(said[silent])) if silent.any() else 0.0,
            "missed": float(np.mean(~said[ref])) if ref.any() else 0.0}


DETECTORS: dict[str, Callable[[], SpeechDetector]] = {
    "power": lambda: PowerSpeechDetector(PowerSpeechParams(sample_rate=RATE_HZ)),
    "spectral": lambda: SpectralSpeechDetector(SpectralSpeechParams(sample_rate=RATE_HZ)),
}


def measure(seeds: Sequence[int] = (10, 11, 12), snrs_db: Sequence[float] = SNRS_DB,
            noise_kind: str = "pinknoise") -> dict[str, dict[str, float]]:
    """Per detector and condition ("clean", "snr_<dB>"): the mean over corpora of `seeds`."""
    sums: dict[str, dict[str, list[float]]] = {}
    with tempfile.TemporaryDirectory(prefix="eica-speech-") as tmp:
        folder = Path(tmp)
        for seed in seeds:
            corpus = make_corpus(folder, seed)
            bg = noise(noise_kind, len(corpus.samples) / RATE_HZ + 1.0, folder, seed)
            conditions = {"clean": corpus, **{f"snr_{s:g}": mixed(corpus, bg, s)
                                              for s in snrs_db}}
            for cond, c in conditions.items():
                for name, make in DETECTORS.items():
                    for key, v in agreement(make, c).items():
                        sums.setdefault(f"{name}.{cond}", {}).setdefault(key, []).append(v)
    return {k: {m: float(np.mean(v)) for m, v in d.items()} for k, d in sums.items()}


def bench_speech() -> dict[str, float]:
    """`eica bench speech`: both detectors' frame agreement and false alarms per condition,
    on three espeak-ng corpora in pink noise (means over the corpora; seeds 10-12, not the
    corpora 0 and 1 the spectral detector's band was chosen on)."""
    out: dict[str, float] = {}
    for key, d in measure().items():
        for m, v in d.items():
            out[f"{key}.{m}"] = round(v, 4)
    return out
