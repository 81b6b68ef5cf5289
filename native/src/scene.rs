//! Gaze-Map's scene points (`actors/gaze/perception.py`, `GazeMapProcess`): the part markers
//! of each frame averaged over time, so that marker noise stays out of the gaze focus that
//! is measured against them (docs/decisions/0212).
//!
//! The arithmetic is the Python's, in the same order: a row never seen (or gone NaN) takes
//! the first sample as it is; a row not valid in this frame keeps its average.

pub type V3 = [f64; 3];

const NAN3: V3 = [f64::NAN; 3];

/// The running average of a fixed set of marker rows.
#[derive(Clone, Debug)]
pub struct SceneSmoother {
    /// s: the time constant (0 or less: no averaging, the newest sample)
    pub smoothing_s: f64,
    scene: Option<Vec<V3>>,
    t: f64,
}

impl SceneSmoother {
    pub fn new(smoothing_s: f64) -> Self {
        SceneSmoother {
            smoothing_s,
            scene: None,
            t: 0.0,
        }
    }

    /// One frame's rows (position m, valid) at `now` s; returns the averaged rows seen so
    /// far (those whose x is a number), in row order.
    pub fn update(&mut self, rows: &[(V3, bool)], now: f64) -> Vec<V3> {
        let scene: Vec<V3> = match &self.scene {
            Some(old) if old.len() == rows.len() => {
                let tau = self.smoothing_s;
                let a = if tau <= 0.0 {
                    1.0
                } else {
                    let dt = now - self.t;
                    1.0 - (-(if dt > 0.0 { dt } else { 0.0 }) / tau).exp()
                };
                rows.iter()
                    .zip(old)
                    .map(|(&(p, v), s)| {
                        if !v {
                            *s
                        } else if s[0].is_nan() {
                            p
                        } else {
                            [
                                s[0] + a * (p[0] - s[0]),
                                s[1] + a * (p[1] - s[1]),
                                s[2] + a * (p[2] - s[2]),
                            ]
                        }
                    })
                    .collect()
            }
            _ => rows
                .iter()
                .map(|&(p, v)| if v { p } else { NAN3 })
                .collect(),
        };
        let seen = scene.iter().filter(|r| !r[0].is_nan()).copied().collect();
        self.scene = Some(scene);
        self.t = now;
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_averaged_once_seen_and_kept_when_not() {
        let mut s = SceneSmoother::new(1.0);
        let a = [1.0, 2.0, 3.0];
        assert_eq!(s.update(&[(a, true), (a, false)], 0.0), vec![a]);
        // one time constant later: 1 - 1/e of the way to the new sample
        let got = s.update(&[([2.0, 2.0, 3.0], true), ([5.0, 5.0, 5.0], true)], 1.0);
        let k = 1.0 - (-1.0f64).exp();
        assert_eq!(got, vec![[1.0 + k, 2.0, 3.0], [5.0, 5.0, 5.0]]);
        // an invalid row keeps its average; time going back counts as no time
        let got = s.update(&[([9.0, 9.0, 9.0], false), ([0.0, 0.0, 0.0], true)], 0.5);
        assert_eq!(got, vec![[1.0 + k, 2.0, 3.0], [5.0, 5.0, 5.0]]);
    }

    #[test]
    fn no_smoothing_takes_the_newest_and_nan_rows_restart() {
        let mut s = SceneSmoother::new(0.0);
        s.update(&[([1.0, 1.0, 1.0], true)], 0.0);
        assert_eq!(s.update(&[([2.0, 2.0, 2.0], true)], 0.1), vec![[2.0; 3]]);
        assert!(s.update(&[([f64::NAN, 0.0, 0.0], true)], 0.2).is_empty());
        assert_eq!(s.update(&[([3.0, 3.0, 3.0], true)], 0.3), vec![[3.0; 3]]);
    }
}
