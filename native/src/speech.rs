//! Speaking's spectral voice-activity detector: the short-time spectrum's energy in the
//! speech band against a tracked noise floor and against the frame's total energy
//! (`actors/gaze/speaking.py`'s `SpectralSpeechDetector` holds the meaning of each
//! parameter; it computes the window, the band and the constants and hands them here, so
//! both sides use the same numbers). The FFT is `realfft`'s (rustfft).

use std::fmt;
use std::sync::Arc;

use crate::pyfloat::{py_max, py_min};
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

/// The detector's constants, as `SpectralSpeechDetector` derives them.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralParams {
    /// Hz: the audio's sample rate.
    pub sample_rate: f64,
    /// The analysis window (its length is the frame's).
    pub window: Vec<f64>,
    /// Per FFT bin (frame / 2 + 1), whether it lies in the speech band.
    pub band: Vec<bool>,
    /// 1 / (frame * sum window^2): energies per sample of the frame.
    pub scale: f64,
    /// Factor the noise floor may rise by per frame.
    pub rise: f64,
    /// Band energy over the floor that counts as loud (a ratio, not dB).
    pub snr: f64,
    /// Band energy per sample under which a frame is silence.
    pub min_energy: f64,
    /// Fraction of the frame's energy that must lie in the band.
    pub min_band_ratio: f64,
    /// Consecutive voiced frames before a frame counts as voiced.
    pub onset_frames: u64,
}

/// Parameters that do not fit together.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamsError(pub String);

impl fmt::Display for ParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The detector's state: samples not yet making a frame, the noise floor, the run of loud
/// frames.
pub struct SpectralVad {
    p: SpectralParams,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    pending: Vec<f64>,
    floor: f64,
    run: u64,
    /// Frames analysed so far.
    pub frames: u64,
}

impl SpectralVad {
    pub fn new(p: SpectralParams) -> Result<Self, ParamsError> {
        let n = p.window.len();
        if n < 2 {
            return Err(ParamsError(format!(
                "window: expected >= 2 samples, got {n}"
            )));
        }
        if p.band.len() != n / 2 + 1 {
            return Err(ParamsError(format!(
                "band: expected {} bins for a frame of {n}, got {}",
                n / 2 + 1,
                p.band.len()
            )));
        }
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        Ok(SpectralVad {
            input: fft.make_input_vec(),
            spectrum: fft.make_output_vec(),
            fft,
            p,
            pending: Vec::new(),
            floor: f64::NAN,
            run: 0,
            frames: 0,
        })
    }

    /// The tracked band energy of the background (NaN before the first frame).
    pub fn noise_floor(&self) -> f64 {
        self.floor
    }

    /// Feed the block of samples that ends at `now` (s); every complete frame is analysed.
    /// Returns per frame whether it is voiced and the time its last sample was taken.
    pub fn feed(&mut self, block: &[f64], now: f64) -> Vec<(bool, f64)> {
        let n = self.p.window.len();
        self.pending.extend_from_slice(block);
        let k = self.pending.len() / n;
        let left = self.pending.len() - k * n;
        let mut out = Vec::with_capacity(k);
        for j in 0..k {
            let (band, total) = self.energies(j * n);
            let t = now - (left + n * (k - 1 - j)) as f64 / self.p.sample_rate;
            out.push((self.voiced(band, total), t));
        }
        self.pending.drain(..k * n);
        out
    }

    /// The band and total energy of the frame starting at `start` in `pending`.
    fn energies(&mut self, start: usize) -> (f64, f64) {
        let n = self.p.window.len();
        for ((x, s), w) in self
            .input
            .iter_mut()
            .zip(&self.pending[start..start + n])
            .zip(&self.p.window)
        {
            *x = s * w;
        }
        if self
            .fft
            .process(&mut self.input, &mut self.spectrum)
            .is_err()
        {
            return (f64::NAN, f64::NAN); // lengths fixed at construction: not reached
        }
        let (mut band, mut total) = (0.0, 0.0);
        for (c, &in_band) in self.spectrum.iter().zip(&self.p.band) {
            let power = c.norm_sqr();
            total += power;
            if in_band {
                band += power;
            }
        }
        (band * self.p.scale, total * self.p.scale)
    }

    fn voiced(&mut self, band: f64, total: f64) -> bool {
        let p = &self.p;
        self.frames += 1;
        let floor = if self.floor.is_nan() {
            band
        } else {
            py_min(band, self.floor * p.rise)
        };
        self.floor = py_max(floor, p.min_energy);
        let loud = band > p.min_energy && band > p.snr * self.floor;
        let tonal = total > 0.0 && band >= p.min_band_ratio * total;
        self.run = if loud && tonal { self.run + 1 } else { 0 };
        self.run >= p.onset_frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(n: usize, rate: f64) -> SpectralParams {
        let window: Vec<f64> = (0..n)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n - 1) as f64).cos())
            .collect();
        let sum2: f64 = window.iter().map(|w| w * w).sum();
        let band = (0..=n / 2)
            .map(|k| {
                let f = k as f64 * rate / n as f64;
                (100.0..=3400.0).contains(&f)
            })
            .collect();
        SpectralParams {
            sample_rate: rate,
            window,
            band,
            scale: 1.0 / (n as f64 * sum2),
            rise: 10f64.powf(3.0 * 0.032 / 10.0),
            snr: 10f64.powf(0.6),
            min_energy: 1e-10,
            min_band_ratio: 0.5,
            onset_frames: 2,
        }
    }

    fn tone(n: usize, f: f64, rate: f64, amp: f64, from: usize) -> Vec<f64> {
        (from..from + n)
            .map(|i| amp * (2.0 * std::f64::consts::PI * f * i as f64 / rate).sin())
            .collect()
    }

    #[test]
    fn a_voice_band_tone_over_quiet_noise_is_voiced_after_the_onset() {
        let mut vad = SpectralVad::new(params(512, 16000.0)).expect("params");
        let quiet = vec![1e-4; 512];
        assert_eq!(vad.feed(&quiet, 0.032).len(), 1);
        let mut voiced = Vec::new();
        for j in 1..6 {
            voiced.extend(vad.feed(
                &tone(512, 440.0, 16000.0, 0.3, 512 * j),
                0.032 * (j + 1) as f64,
            ));
        }
        let flags: Vec<bool> = voiced.iter().map(|v| v.0).collect();
        assert_eq!(flags, vec![false, true, true, true, true]);
        assert_eq!(vad.frames, 6);
    }

    #[test]
    fn blocks_shorter_than_a_frame_wait_and_times_are_the_frames_ends() {
        let mut vad = SpectralVad::new(params(512, 16000.0)).expect("params");
        assert!(vad.feed(&[0.0; 320], 0.02).is_empty());
        let out = vad.feed(&[0.0; 320 * 3], 0.08);
        // 1280 samples: two frames, the second ending 256 samples before now
        assert_eq!(out.len(), 2);
        assert!((out[1].1 - (0.08 - 256.0 / 16000.0)).abs() < 1e-15);
        assert!((out[0].1 - (0.08 - 768.0 / 16000.0)).abs() < 1e-15);
        assert!(!out[0].0 && vad.noise_floor() == 1e-10);
    }

    #[test]
    fn non_finite_samples_are_never_voiced_and_never_panic() {
        let mut vad = SpectralVad::new(params(64, 8000.0)).expect("params");
        for v in [f64::NAN, f64::INFINITY, 1e300, -1e300] {
            assert!(vad.feed(&[v; 64], 0.0).iter().all(|(voiced, _)| !voiced));
        }
        let mut bad = params(64, 8000.0);
        bad.band.pop();
        assert!(SpectralVad::new(bad).is_err());
    }
}
