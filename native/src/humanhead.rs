//! Human-Head's step around the marker fit: the mean of the frames received since the last
//! step, the fit with the last pose held through frames that give none, the fit residual's
//! running average, and the two-stage low-pass of the position and line of sight.
//!
//! The arithmetic follows the Python it replaced element by element (the same operations in
//! the same order), so a replay's poses agree with the old ones to the last bits or so.

use std::cmp::Ordering;

use nalgebra::{Matrix3, Vector3};

use crate::head::{polar_rotation, Fit, HeadModel, Pose};

/// How the fitted poses are smoothed (`HumanHeadParams`' smoothing keys).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothParams {
    /// s: the low-pass time constant with a clean fit; 0 = no low-pass.
    pub smoothing_s: f64,
    /// m: the averaged fit residual up to which `smoothing_s` holds; 0 = always it.
    pub noise_ref_m: f64,
    /// s: the longest time constant the noise may ask for.
    pub max_smoothing_s: f64,
    /// s: the time constant of the fit residual's running average.
    pub noise_window_s: f64,
    /// Low-pass the fit's cross-covariance, then the line of sight of its rotation.
    pub smooth_cross: bool,
}

impl Default for SmoothParams {
    fn default() -> Self {
        SmoothParams {
            smoothing_s: 0.3,
            noise_ref_m: 0.0,
            max_smoothing_s: 1.0,
            noise_window_s: 1.0,
            smooth_cross: true,
        }
    }
}

/// The low-pass state: the last output (position, line of sight, time), the low-passed
/// cross-covariance and the fit residual's running average (value, time).
#[derive(Clone, Debug)]
pub struct Smoother {
    params: SmoothParams,
    filtered: Option<(Vector3<f64>, Vector3<f64>, f64)>,
    cross: Option<Matrix3<f64>>,
    residual: Option<(f64, f64)>,
}

fn gain(dt: f64, tau: f64) -> f64 {
    // f64::max returns the other operand for NaN, as Python's max(0.0, nan) does
    1.0 - (-dt.max(0.0) / tau).exp()
}

impl Smoother {
    pub fn new(params: SmoothParams) -> Self {
        Smoother {
            params,
            filtered: None,
            cross: None,
            residual: None,
        }
    }

    pub fn params(&self) -> &SmoothParams {
        &self.params
    }

    /// Start the low-pass afresh with the next pose (after a dropout).
    pub fn restart(&mut self) {
        self.filtered = None;
    }

    /// Fold a fit's RMS residual (m) at `now` into the running average; non-finite ones
    /// are left out.
    pub fn track_residual(&mut self, rms: f64, now: f64) {
        if !rms.is_finite() {
            return;
        }
        let window = self.params.noise_window_s;
        self.residual = match self.residual {
            Some((avg, t0)) if window > 0.0 => {
                Some((avg + gain(now - t0, window) * (rms - avg), now))
            }
            _ => Some((rms, now)),
        };
    }

    /// The averaged residual over `noise_ref_m` when above it, else 1 (a clean fit).
    pub fn noise_ratio(&self) -> f64 {
        let reference = self.params.noise_ref_m;
        match self.residual {
            Some((avg, _)) if reference > 0.0 && avg > reference => avg / reference,
            _ => 1.0,
        }
    }

    /// m: the averaged residual, 0 before the first fit.
    pub fn residual_m(&self) -> f64 {
        self.residual.map_or(0.0, |(avg, _)| avg)
    }

    /// s: the time constant the measured noise asks for.
    pub fn time_constant(&self) -> f64 {
        let p = &self.params;
        let tau = p.smoothing_s * self.noise_ratio();
        if tau < p.max_smoothing_s {
            tau
        } else {
            p.max_smoothing_s
        }
    }

    /// The low-passed position and line of sight after a pose at `now`; with a `cross`
    /// covariance (and one kept from before) the line of sight's low-pass is in two stages
    /// of half the time constant: the covariance, then the line of sight of its rotation.
    pub fn smooth(
        &mut self,
        position: Vector3<f64>,
        direction: Vector3<f64>,
        cross: Option<&Matrix3<f64>>,
        now: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let tau = self.time_constant();
        let Some((old_p, old_d, t0)) = self.filtered.filter(|_| tau > 0.0) else {
            self.cross = cross.copied();
            let d = cross.map_or(direction, line_of_sight);
            self.filtered = Some((position, d, now));
            return (position, d);
        };
        let a = gain(now - t0, tau);
        let pos = Vector3::from_fn(|i, _| old_p[i] + a * (position[i] - old_p[i]));
        let d = match (cross, self.cross.as_mut()) {
            (Some(c), Some(kept)) => {
                let half = gain(now - t0, 0.5 * tau);
                for (k, v) in kept.iter_mut().zip(c.iter()) {
                    *k += half * (v - *k);
                }
                let los = line_of_sight(kept);
                blend_direction(&old_d, &los, half)
            }
            _ => blend_direction(&old_d, &direction, a),
        };
        self.filtered = Some((pos, d, now));
        (pos, d)
    }
}

/// The line of sight (first column) of the rotation of a cross-covariance.
pub fn line_of_sight(cross: &Matrix3<f64>) -> Vector3<f64> {
    polar_rotation(cross).column(0).into_owned()
}

/// `old` moved by `a` toward `new`, renormalised (a zero vector stays zero).
pub fn blend_direction(old: &Vector3<f64>, new: &Vector3<f64>, a: f64) -> Vector3<f64> {
    let d = Vector3::from_fn(|i, _| old[i] + a * (new[i] - old[i]));
    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    d / if norm == 0.0 { 1.0 } else { norm }
}

/// Per marker (the first `rows` of each frame), the sum and count of its valid samples over
/// the frames added so far: their mean is what Human-Head fits.
#[derive(Clone, Debug)]
pub struct MarkerSums {
    total: Vec<Vector3<f64>>,
    count: Vec<u32>,
}

impl MarkerSums {
    pub fn new(rows: usize) -> Self {
        MarkerSums {
            total: vec![Vector3::zeros(); rows],
            count: vec![0; rows],
        }
    }

    /// One frame: its marker-major coordinates (3 per marker) and validity, each at least
    /// `rows` markers long (the rows after them are not read).
    pub fn add<T: Copy + Into<f64>>(&mut self, pos: &[T], ok: &[bool]) {
        for (m, (total, count)) in self.total.iter_mut().zip(&mut self.count).enumerate() {
            if ok[m] {
                *count += 1;
                for (k, c) in total.iter_mut().enumerate() {
                    *c += pos[3 * m + k].into();
                }
            }
        }
    }

    /// Per marker the mean of its valid samples, and whether it has one.
    pub fn mean(&self) -> (Vec<Vector3<f64>>, Vec<bool>) {
        let mean = self
            .total
            .iter()
            .zip(&self.count)
            .map(|(t, &c)| t / f64::from(c)) // 0 / 0: NaN, a missing marker
            .collect();
        (mean, self.count.iter().map(|&c| c > 0).collect())
    }
}

/// Counts of what a stream of frames gave.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub frames: u64,
    pub fitted: u64,
    pub no_pose: u64,
    pub outliers: u64,
}

/// What one Human-Head step gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// No frame has given a pose yet.
    NoPose,
    /// The held pose, measured at the time given, is older than `stale_after_s`.
    Stale(f64),
    /// The pose measured at `measured`, low-passed: position and line of sight.
    Fresh {
        measured: f64,
        position: Vector3<f64>,
        direction: Vector3<f64>,
    },
}

/// A head's stream of frames: the fit (with `max_rms`), the pose held through frames that
/// give none, and the low-pass.
#[derive(Clone, Debug)]
pub struct HeadStream {
    model: HeadModel,
    max_rms: f64,
    stale_after_s: f64,
    held: Option<(f64, Pose)>,
    pub smoother: Smoother,
    pub counts: Counts,
}

impl HeadStream {
    pub fn new(model: HeadModel, max_rms: f64, stale_after_s: f64, smooth: SmoothParams) -> Self {
        HeadStream {
            model,
            max_rms,
            stale_after_s,
            held: None,
            smoother: Smoother::new(smooth),
            counts: Counts::default(),
        }
    }

    pub fn markers(&self) -> usize {
        self.model.markers()
    }

    /// The held pose and the time it was measured.
    pub fn held(&self) -> Option<&(f64, Pose)> {
        self.held.as_ref()
    }

    /// Fit one frame at `now`; a pose whose RMS residual exceeds `max_rms` counts as none.
    /// A pose found replaces the held one. Returns the fit (pose None when it gave none).
    pub fn fit(&mut self, observed: &[Vector3<f64>], valid: Option<&[bool]>, now: f64) -> Fit {
        self.counts.frames += 1;
        let mut fit = self.model.fit(observed, valid);
        // Python's `rms > max_rms`: a NaN residual is no misfit
        let misfit = fit.rms.partial_cmp(&self.max_rms) == Some(Ordering::Greater);
        match fit.pose {
            Some(pose) if !misfit => {
                self.held = Some((now, pose));
                self.counts.fitted += 1;
                self.counts.outliers += u64::from(fit.rejected.is_some());
            }
            _ => {
                fit.pose = None;
                self.counts.no_pose += 1;
            }
        }
        fit
    }

    /// One Human-Head step on a frame (the mean of those received): the fit, then the
    /// low-pass of the held pose unless it is older than `stale_after_s`.
    pub fn step(&mut self, observed: &[Vector3<f64>], valid: Option<&[bool]>, now: f64) -> Step {
        let fit = self.fit(observed, valid, now);
        let Some((measured, pose)) = self.held else {
            return Step::NoPose;
        };
        if now - measured > self.stale_after_s {
            return Step::Stale(measured);
        }
        if fit.pose.is_some() {
            self.smoother.track_residual(fit.rms, now);
        }
        let cross = self.smoother.params().smooth_cross.then_some(&pose.cross);
        let direction = pose.rotation.column(0).into_owned();
        let (position, direction) = self.smoother.smooth(pose.position, direction, cross, now);
        Step::Fresh {
            measured,
            position,
            direction,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::head::FitParams;

    /// The first six of the head tests' markers.
    fn layout() -> Vec<Vector3<f64>> {
        crate::head::tests::layout()[..6].to_vec()
    }

    #[test]
    fn the_mean_leaves_out_invalid_samples_and_marks_markers_never_seen() {
        let a = [1.0f32, 2.0, 3.0, 9.0, 9.0, 9.0];
        let b = [3.0f32, 4.0, 5.0, 7.0, 7.0, 7.0];
        let mut sums = MarkerSums::new(2);
        sums.add(&a, &[true, false, true]);
        sums.add(&b, &[true, false]);
        let (mean, ok) = sums.mean();
        assert_eq!(mean[0], Vector3::new(2.0, 3.0, 4.0));
        assert!(mean[1].x.is_nan());
        assert_eq!(ok, vec![true, false]);
        let (none, ok) = MarkerSums::new(1).mean();
        assert!(none[0].x.is_nan() && !ok[0]);
    }

    #[test]
    fn a_still_head_is_held_then_goes_stale() {
        let model = HeadModel::new(layout(), FitParams::default());
        let mut s = HeadStream::new(model, f64::INFINITY, 0.5, SmoothParams::default());
        assert_eq!(s.step(&[], None, 0.0), Step::NoPose);
        let first = s.step(&layout(), None, 0.1);
        let Step::Fresh {
            measured,
            position,
            direction,
        } = first
        else {
            panic!("a pose: {first:?}")
        };
        assert_eq!(measured, 0.1);
        assert!(position.amax() < 1e-12 && (direction - Vector3::x()).amax() < 1e-12);
        // nothing seen: the pose is held, then stale
        assert!(matches!(s.step(&[], None, 0.5), Step::Fresh { measured, .. } if measured == 0.1));
        assert_eq!(s.step(&[], None, 0.7), Step::Stale(0.1));
        assert_eq!(s.counts.frames, 4);
        assert_eq!((s.counts.fitted, s.counts.no_pose), (1, 3));
    }

    #[test]
    fn the_low_pass_moves_part_of_the_way_and_stays_unit() {
        let mut f = Smoother::new(SmoothParams {
            smooth_cross: false,
            ..SmoothParams::default()
        });
        f.smooth(Vector3::zeros(), Vector3::x(), None, 0.0);
        let (p, d) = f.smooth(Vector3::new(1.0, 0.0, 0.0), Vector3::y(), None, 0.3);
        let a = 1.0 - (-1.0f64).exp();
        assert!((p.x - a).abs() < 1e-15);
        assert!((d.norm() - 1.0).abs() < 1e-15 && d.y > 0.0 && d.x > 0.0);
        // a zero blend stays zero rather than NaN
        assert_eq!(
            blend_direction(&Vector3::zeros(), &Vector3::zeros(), 0.5),
            Vector3::zeros()
        );
    }

    #[test]
    fn the_noise_ratio_grows_the_time_constant_up_to_its_cap() {
        let mut f = Smoother::new(SmoothParams {
            noise_ref_m: 0.01,
            ..SmoothParams::default()
        });
        assert_eq!(f.noise_ratio(), 1.0);
        f.track_residual(f64::NAN, 0.0);
        assert_eq!(f.residual_m(), 0.0);
        f.track_residual(0.02, 0.0);
        assert!((f.noise_ratio() - 2.0).abs() < 1e-12);
        assert!((f.time_constant() - 0.6).abs() < 1e-12);
        f.track_residual(1.0, 100.0);
        assert_eq!(f.time_constant(), 1.0);
    }
}
