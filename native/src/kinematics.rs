//! Robovie II head kinematics: neck angles ↔ head pose and line of sight in the world frame
//! (`actors/robovie/kinematics.py` is the Python face; the conventions are documented there).
//!
//! Head rotation `R = Rz(yaw) · Ry(−pitch) · Rx(roll)`, columns the head's x (line of sight),
//! y (left) and z (up) axes; the head position is the eye point `neck_base + R · eye_offset`.
//! The inverse is closed-form because the eye point lies on the head's sagittal plane: yaw
//! aims that plane at the target, then pitch solves `ρ·sin(pitch − φ) = −eye_z`. Results are
//! clamped to the joint limits; NaN goes through as NaN (as Python's `min`/`max` and NumPy's
//! `clip` let it), never as a limit.

pub type Vec3 = [f64; 3];
/// Row-major 3×3.
pub type Mat3 = [[f64; 3]; 3];

/// `v` within [lo, hi], NaN kept (`min(max(v, lo), hi)` as Python evaluates it).
pub fn clamp(v: f64, lo: f64, hi: f64) -> f64 {
    let v = if lo > v { lo } else { v };
    if hi < v {
        hi
    } else {
        v
    }
}

/// `Rz(yaw) · Ry(−pitch) · Rx(roll)`, multiplied out.
pub fn rotation(yaw: f64, pitch: f64, roll: f64) -> Mat3 {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    [
        [cy * cp, -sy * cr + cy * -sp * sr, sy * sr + cy * -sp * cr],
        [sy * cp, cy * cr + sy * -sp * sr, -cy * sr + sy * -sp * cr],
        [sp, cp * sr, cp * cr],
    ]
}

#[derive(Clone, Debug, PartialEq)]
pub struct Head {
    /// Where the neck's yaw, pitch and roll axes meet, world frame, m.
    pub neck_base: Vec3,
    /// The eye point in the head frame, m (y must be 0 for the closed-form inverse).
    pub eye_offset: Vec3,
    /// [yaw, pitch, roll] joint limits, rad.
    pub lo: Vec3,
    pub hi: Vec3,
}

impl Head {
    /// (head position, rotation) for neck angles [yaw, pitch, roll].
    pub fn pose(&self, neck: Vec3) -> (Vec3, Mat3) {
        let r = rotation(neck[0], neck[1], neck[2]);
        let (b, e) = (self.neck_base, self.eye_offset);
        let p = [0, 1, 2].map(|i| b[i] + (r[i][0] * e[0] + r[i][1] * e[1] + r[i][2] * e[2]));
        (p, r)
    }

    /// Neck angles [yaw, pitch, roll] that look at world point `p`, clamped, roll 0.
    pub fn look_at(&self, p: Vec3) -> Vec3 {
        let b = self.neck_base;
        let (dx, dy, dz) = (p[0] - b[0], p[1] - b[1], p[2] - b[2]);
        let yaw = clamp(dy.atan2(dx), self.lo[0], self.hi[0]);
        // Distance along the (possibly clamped) heading: the plane the pitch works in.
        let h = dx * yaw.cos() + dy * yaw.sin();
        let rho = h.hypot(dz);
        let phi = dz.atan2(h);
        // A target inside the head sphere has no exact solution: aim at it from the neck.
        let ratio = if rho > 0.0 {
            self.eye_offset[2] / rho
        } else {
            0.0
        };
        let pitch = clamp(phi - clamp(ratio, -1.0, 1.0).asin(), self.lo[1], self.hi[1]);
        let roll = clamp(0.0, self.lo[2], self.hi[2]);
        [yaw, pitch, roll]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn head() -> Head {
        Head {
            neck_base: [0.0, 0.0, 1.0],
            eye_offset: [0.08, 0.0, 0.07],
            lo: [-1.6, -0.3, -0.3],
            hi: [1.6, 0.6, 0.3],
        }
    }

    #[test]
    fn zero_pose_looks_forward_from_the_eyes() {
        let (p, r) = head().pose([0.0; 3]);
        assert_eq!(r, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(p, [0.08, 0.0, 1.07]);
    }

    #[test]
    fn nan_stays_nan_and_limits_hold() {
        let h = head();
        assert!(h.look_at([f64::NAN, 0.0, 1.0])[0].is_nan());
        let back = h.look_at([-5.0, 0.1, 1.0]);
        assert_eq!(back[0], 1.6);
        assert_eq!(clamp(f64::INFINITY, -1.0, 1.0), 1.0);
    }

    proptest! {
        #[test]
        fn ik_of_a_point_on_the_line_of_sight_gives_the_angles_back(
            yaw in -1.5f64..1.5, pitch in -0.25f64..0.55, dist in 0.3f64..4.0) {
            let h = head();
            let (p, r) = h.pose([yaw, pitch, 0.0]);
            let target = [0, 1, 2].map(|i| p[i] + dist * r[i][0]);
            let back = h.look_at(target);
            prop_assert!((back[0] - yaw).abs() < 1e-9 && (back[1] - pitch).abs() < 1e-9);
        }

        #[test]
        fn rotations_are_orthonormal(y in -4.0f64..4.0, p in -4.0f64..4.0, r in -4.0f64..4.0) {
            let m = rotation(y, p, r);
            for i in 0..3 {
                for j in 0..3 {
                    let dot: f64 = (0..3).map(|k| m[i][k] * m[j][k]).sum();
                    prop_assert!((dot - f64::from(u8::from(i == j))).abs() < 1e-12);
                }
            }
        }
    }
}
