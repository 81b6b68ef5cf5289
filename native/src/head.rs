//! Human-Head's numeric core: the rigid-body (Kabsch) fit of a head's markers, with the
//! leave-one-out refit that drops one outlying marker.
//!
//! The rotation is the proper rotation R minimising sum |R p_i - q_i|^2 over the valid
//! markers (p: the layout's points less their centroid, q: the observed ones less theirs).
//! It is found by Horn's quaternion method: the unit eigenvector of the greatest eigenvalue of
//! a symmetric 4x4 matrix built from the cross-covariance H = sum p_i q_i^T. That optimum is
//! Kabsch's V diag(1, 1, d) U^T (d the sign of det H), and the greatest eigenvalue is Kabsch's
//! s1 + s2 + d s3, which gives the least squared residual without fitting in full.

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3, Vector4};

/// How a head pose is fitted (Python's `HeadFitParams` less `max_rms`, which the caller
/// applies).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitParams {
    /// Fewest valid markers a fit needs.
    pub min_markers: usize,
    /// m: RMS distance the valid layout markers must keep off their best line.
    pub min_spread: f64,
    /// Refit without one marker when some marker's residual exceeds `outlier_threshold`.
    pub reject_outlier: bool,
    /// m: the residual that flags an outlier.
    pub outlier_threshold: f64,
}

impl Default for FitParams {
    fn default() -> Self {
        FitParams {
            min_markers: 3,
            min_spread: 0.005,
            reject_outlier: true,
            outlier_threshold: 0.02,
        }
    }
}

/// A fitted pose: the head's position (the layout frame's origin in the world), its rotation
/// (columns: the head's axes in the world) and the fit's cross-covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub rotation: Matrix3<f64>,
    pub cross: Matrix3<f64>,
}

/// One frame's fit: the pose (None when the frame gives none) and how good it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    pub pose: Option<Pose>,
    /// m: RMS residual over the markers used (NaN without a pose).
    pub rms: f64,
    /// How many markers the fit used.
    pub n_used: usize,
    /// The marker dropped as an outlier, if one was.
    pub rejected: Option<usize>,
}

/// A head's marker layout (N points in the head frame) and how it is fitted.
#[derive(Clone, Debug)]
pub struct HeadModel {
    layout: Vec<Vector3<f64>>,
    params: FitParams,
}

impl HeadModel {
    pub fn new(layout: Vec<Vector3<f64>>, params: FitParams) -> Self {
        HeadModel { layout, params }
    }

    /// How many markers the layout has.
    pub fn markers(&self) -> usize {
        self.layout.len()
    }

    /// Fit one frame: `observed` holds one point per layout marker; markers with a
    /// non-finite coordinate, or false in `valid`, are left out. Lengths must match the
    /// layout's (the caller checks; extra or missing rows count as missing markers).
    pub fn fit(&self, observed: &[Vector3<f64>], valid: Option<&[bool]>) -> Fit {
        let mask: Vec<bool> = (0..self.layout.len())
            .map(|i| {
                let ok = valid.is_none_or(|v| v.get(i).copied().unwrap_or(false));
                ok && observed
                    .get(i)
                    .is_some_and(|q| q.iter().all(|c| c.is_finite()))
            })
            .collect();
        let (fit, worst) = self.fit_mask(observed, &mask);
        let p = &self.params;
        let outlying = worst > p.outlier_threshold || worst.is_nan();
        if !(p.reject_outlier && fit.pose.is_some() && fit.n_used > p.min_markers && outlying) {
            return fit;
        }
        let Some(marker) = self.least_residual_drop(observed, &mask) else {
            return fit;
        };
        let mut sub = mask;
        sub[marker] = false;
        let (cand, _) = self.fit_mask(observed, &sub);
        if cand.pose.is_none() {
            return fit;
        }
        Fit {
            rejected: Some(marker),
            ..cand
        }
    }

    /// The Kabsch fit over the markers of `mask`; also the worst marker's residual.
    fn fit_mask(&self, observed: &[Vector3<f64>], mask: &[bool]) -> (Fit, f64) {
        let terms = self.terms(mask, None);
        let none = Fit {
            pose: None,
            rms: f64::NAN,
            n_used: terms.n,
            rejected: None,
        };
        if !terms.usable {
            return (none, f64::NAN);
        }
        let n = terms.n as f64;
        let q_bar = self
            .kept(mask, None)
            .map(|i| observed[i])
            .sum::<Vector3<f64>>()
            / n;
        let mut cross = Matrix3::zeros();
        for i in self.kept(mask, None) {
            cross += (self.layout[i] - terms.mean) * (observed[i] - q_bar).transpose();
        }
        if !cross.iter().all(|c| c.is_finite()) {
            return (none, f64::NAN); // observations so large that their mean overflows
        }
        let rotation = polar_rotation(&cross);
        let position = q_bar - rotation * terms.mean;
        let (mut sum, mut worst) = (0.0, 0.0f64);
        for i in self.kept(mask, None) {
            let r2 =
                (rotation * (self.layout[i] - terms.mean) - (observed[i] - q_bar)).norm_squared();
            sum += r2;
            worst = worst.max(r2);
        }
        let pose = Pose {
            position,
            rotation,
            cross,
        };
        let fit = Fit {
            pose: Some(pose),
            rms: (sum / n).sqrt(),
            n_used: terms.n,
            rejected: None,
        };
        (fit, worst.sqrt())
    }

    /// Leave each valid marker out in turn: the marker whose dropping leaves the least
    /// squared residual among the fits that are determined (the first of equals; NaN never
    /// wins), None if none is.
    fn least_residual_drop(&self, observed: &[Vector3<f64>], mask: &[bool]) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for drop in self.kept(mask, None) {
            let terms = self.terms(mask, Some(drop));
            if !terms.usable {
                continue;
            }
            let n = terms.n as f64;
            let q_bar = self
                .kept(mask, Some(drop))
                .map(|i| observed[i])
                .sum::<Vector3<f64>>()
                / n;
            let (mut cross, mut sq) = (Matrix3::zeros(), 0.0);
            for i in self.kept(mask, Some(drop)) {
                let (pc, qc) = (self.layout[i] - terms.mean, observed[i] - q_bar);
                cross += pc * qc.transpose();
                sq += pc.norm_squared() + qc.norm_squared();
            }
            let e = sq - 2.0 * best_rotation(&cross).1;
            if best.is_none_or(|(_, least)| e < least) {
                best = Some((drop, e));
            }
        }
        best.map(|(marker, _)| marker)
    }

    fn kept<'a>(
        &'a self,
        mask: &'a [bool],
        drop: Option<usize>,
    ) -> impl Iterator<Item = usize> + 'a {
        (0..self.layout.len()).filter(move |&i| mask[i] && Some(i) != drop)
    }

    /// What a mask fixes about the layout: its centroid and whether the fit is determined
    /// (enough markers, spread off a line).
    fn terms(&self, mask: &[bool], drop: Option<usize>) -> Terms {
        let n = self.kept(mask, drop).count();
        if n == 0 {
            return Terms {
                n,
                mean: Vector3::zeros(),
                usable: false,
            };
        }
        let mean = self
            .kept(mask, drop)
            .map(|i| self.layout[i])
            .sum::<Vector3<f64>>()
            / n as f64;
        let mut scatter = Matrix3::zeros();
        for i in self.kept(mask, drop) {
            let c = self.layout[i] - mean;
            scatter += c * c.transpose();
        }
        let usable = n >= self.params.min_markers && spread(&scatter, n) >= self.params.min_spread;
        Terms { n, mean, usable }
    }
}

struct Terms {
    n: usize,
    mean: Vector3<f64>,
    usable: bool,
}

/// RMS distance of n centred points from their best line, from their scatter matrix
/// sum c c^T: sqrt of its middle eigenvalue over n (0 when collinear, NaN when not finite).
pub fn spread(scatter: &Matrix3<f64>, n: usize) -> f64 {
    if !scatter.iter().all(|c| c.is_finite()) {
        return f64::NAN;
    }
    let Some(eig) = SymmetricEigen::try_new(*scatter, f64::EPSILON, 1000) else {
        return f64::NAN;
    };
    let mut lam = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
    lam.sort_by(f64::total_cmp);
    (lam[1].max(0.0) / n.max(1) as f64).sqrt()
}

/// The proper rotation R maximising tr(R H) for the cross-covariance `cross` = H =
/// sum p_i q_i^T, i.e. minimising sum |R p_i - q_i|^2 (Kabsch); all NaN when `cross` is not
/// finite.
pub fn polar_rotation(cross: &Matrix3<f64>) -> Matrix3<f64> {
    best_rotation(cross).0
}

/// The optimal rotation and the maximum of tr(R H) it reaches (Kabsch's s1 + s2 + d s3).
fn best_rotation(h: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
    let nan = (Matrix3::from_element(f64::NAN), f64::NAN);
    if !h.iter().all(|c| c.is_finite()) {
        return nan;
    }
    // Scaling leaves the rotation as it is and keeps the eigen-solver's squares finite.
    let scale = h.amax();
    if scale == 0.0 {
        return (Matrix3::identity(), 0.0);
    }
    let s = h / scale;
    let (sxx, sxy, sxz) = (s[(0, 0)], s[(0, 1)], s[(0, 2)]);
    let (syx, syy, syz) = (s[(1, 0)], s[(1, 1)], s[(1, 2)]);
    let (szx, szy, szz) = (s[(2, 0)], s[(2, 1)], s[(2, 2)]);
    #[rustfmt::skip]
    let n = Matrix4::new(
        sxx + syy + szz, syz - szy,        szx - sxz,        sxy - syx,
        syz - szy,       sxx - syy - szz,  sxy + syx,        szx + sxz,
        szx - sxz,       sxy + syx,        -sxx + syy - szz, syz + szy,
        sxy - syx,       szx + sxz,        syz + szy,        -sxx - syy + szz,
    );
    let Some(eig) = SymmetricEigen::try_new(n, f64::EPSILON, 1000) else {
        return nan;
    };
    let mut k = 0;
    for i in 1..4 {
        if eig.eigenvalues[i] > eig.eigenvalues[k] {
            k = i;
        }
    }
    let q: Vector4<f64> = eig.eigenvectors.column(k).normalize();
    (quaternion_rotation(&q), eig.eigenvalues[k] * scale)
}

/// The rotation of the unit quaternion (w, x, y, z).
fn quaternion_rotation(q: &Vector4<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    #[rustfmt::skip]
    let r = Matrix3::new(
        w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z),         2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),         w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),         2.0 * (y * z + w * x),         w * w - x * x - y * y + z * z,
    );
    r
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};

    /// The eight head markers of the tests (metres, head frame).
    pub(crate) fn layout() -> Vec<Vector3<f64>> {
        [
            [0.08, 0.0, 0.05],
            [0.07, 0.06, 0.02],
            [0.07, -0.06, 0.02],
            [0.0, 0.08, 0.0],
            [0.0, -0.08, 0.0],
            [-0.06, 0.05, 0.06],
            [-0.06, -0.05, 0.06],
            [0.0, 0.0, 0.11],
        ]
        .iter()
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect()
    }

    fn moved(rot: &Matrix3<f64>, t: &Vector3<f64>) -> Vec<Vector3<f64>> {
        layout().iter().map(|p| rot * p + t).collect()
    }

    fn turn() -> Matrix3<f64> {
        let axis = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        *Rotation3::from_axis_angle(&axis, 1.1).matrix()
    }

    #[test]
    fn recovers_an_exact_pose() {
        let model = HeadModel::new(layout(), FitParams::default());
        let t = Vector3::new(1.0, -2.0, 1.5);
        let fit = model.fit(&moved(&turn(), &t), None);
        let pose = fit.pose.expect("a pose");
        assert!((pose.rotation - turn()).amax() < 1e-12);
        assert!((pose.position - t).amax() < 1e-12);
        assert!(fit.rms < 1e-12);
        assert_eq!((fit.n_used, fit.rejected), (8, None));
    }

    #[test]
    fn drops_the_one_outlier() {
        let model = HeadModel::new(layout(), FitParams::default());
        let t = Vector3::new(0.2, 0.1, 1.2);
        let mut obs = moved(&turn(), &t);
        obs[5] += Vector3::new(0.0, 0.1, 0.0);
        let fit = model.fit(&obs, None);
        assert_eq!((fit.rejected, fit.n_used), (Some(5), 7));
        assert!((fit.pose.expect("a pose").position - t).amax() < 1e-12);
    }

    #[test]
    fn missing_and_non_finite_markers_are_left_out() {
        let model = HeadModel::new(layout(), FitParams::default());
        let mut obs = moved(&Matrix3::identity(), &Vector3::zeros());
        obs[0].x = f64::NAN;
        obs[1].y = f64::INFINITY;
        let valid = [true, true, false, true, true, true, true, true];
        let fit = model.fit(&obs, Some(&valid));
        assert_eq!(fit.n_used, 5);
        assert!((fit.pose.expect("a pose").rotation - Matrix3::identity()).amax() < 1e-12);
    }

    #[test]
    fn collinear_or_too_few_markers_give_no_pose() {
        let line: Vec<_> = (0..4)
            .map(|i| Vector3::new(0.01 * i as f64, 0.0, 0.0))
            .collect();
        let model = HeadModel::new(line.clone(), FitParams::default());
        let fit = model.fit(&line, None);
        assert!(fit.pose.is_none() && fit.rms.is_nan());
        let model = HeadModel::new(layout(), FitParams::default());
        let few = [true, true, false, false, false, false, false, false];
        assert!(model.fit(&layout(), Some(&few)).pose.is_none());
    }

    #[test]
    fn a_reflection_gives_the_nearest_proper_rotation() {
        let flip = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let r = polar_rotation(&flip);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!((r * r.transpose() - Matrix3::identity()).amax() < 1e-12);
    }

    #[test]
    fn non_finite_or_huge_cross_covariances_never_panic() {
        assert!(polar_rotation(&Matrix3::from_element(f64::NAN))[(0, 0)].is_nan());
        assert_eq!(polar_rotation(&Matrix3::zeros()), Matrix3::identity());
        // H = R (p_i = e_i, q_i = R^T e_i): the fit rotates by R^T
        let r = polar_rotation(&(turn() * 1e300));
        assert!((r - turn().transpose()).amax() < 1e-12);
        let model = HeadModel::new(layout(), FitParams::default());
        let far = moved(&turn(), &Vector3::new(1e308, 1e308, 0.0));
        // their sum overflows: the cross-covariance is not finite, and the frame gives no pose
        let fit = model.fit(&far, None);
        assert!(fit.pose.is_none() && fit.rms.is_nan() && fit.n_used == 8);
    }
}
