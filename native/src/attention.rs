//! The inverse eye-head model of `actors/gaze/attention.py` (docs/decisions/0110, 0212):
//! the explainer's line of sight estimated from his head's, step by step, and the index
//! tips of the marker frames between two steps.
//!
//! The arithmetic is the Python's, operation for operation and in the same order (Python's
//! `min`/`max` with NaN, numpy's first-of-equals `argmin`, `pow` for `**`), so a replay
//! gives the same bits as the plain-Python version kept as the test oracle
//! (`tests/gaze/oracle_attention.py`).

use crate::gazemap::{gaze_focus, Focus, FocusParams};
use crate::pyfloat::{py_max, py_min};
use std::collections::VecDeque;

pub type V3 = [f64; 3];

const NAN3: V3 = [f64::NAN; 3];

fn finite(v: &V3) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// `v` over its length; all NaN when the length is 0 or not a number.
pub fn unit(v: &V3) -> V3 {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        NAN3
    }
}

fn norm(v: &V3) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The angle (rad) between unit vectors `a` and `b`, the dot product clipped to [-1, 1].
pub fn angle(a: &V3, b: &V3) -> f64 {
    py_min(1.0, py_max(-1.0, a[0] * b[0] + a[1] * b[1] + a[2] * b[2])).acos()
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Rodrigues: `v` turned by `angle` (rad) about unit `k`, in numpy's order of operations.
pub fn rotate(v: &V3, k: &V3, angle: f64) -> V3 {
    let (c, s) = (angle.cos(), angle.sin());
    let d = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    let q = 1.0 - c;
    [
        v[0] * c + (k[1] * v[2] - k[2] * v[1]) * s + k[0] * d * q,
        v[1] * c + (k[2] * v[0] - k[0] * v[2]) * s + k[1] * d * q,
        v[2] * c + (k[0] * v[1] - k[1] * v[0]) * s + k[2] * d * q,
    ]
}

/// `AttentionParams`' numbers (angles in rad, times in s); checked by the Python class.
#[derive(Clone, Debug)]
pub struct InferenceParams {
    pub enabled: bool,
    pub head_share: f64,
    pub eye_only_range: f64,
    pub eye_range: f64,
    pub min_move: f64,
    pub settle_angle: f64,
    pub settle_s: f64,
    pub noise_exponent: f64,
    pub confirm: bool,
    pub adapt: bool,
    pub scales: Vec<f64>,
    pub prior_scale: f64,
    pub evidence_cap: f64,
    pub evidence_half_life_s: f64,
}

impl InferenceParams {
    /// The gaze shift (rad) that makes the head turn `head_turn` (rad).
    fn shift_for(&self, head_turn: f64) -> f64 {
        head_turn / self.head_share + self.eye_only_range
    }
}

/// `GazeInference`'s state: the movement segmentation, the eyes' offset, the hands' scores.
#[derive(Clone, Debug)]
pub struct Inference {
    pub params: InferenceParams,
    rest: Option<V3>,
    moving: bool,
    history: VecDeque<(f64, V3)>,
    axis: V3,
    offset: f64,
    before: (V3, f64),
    scores: Vec<f64>,
    scores_t: f64,
    pub scale: f64,
    pub movements: i64,
    pub undone: i64,
}

impl Inference {
    pub fn new(params: InferenceParams) -> Self {
        let n = params.scales.len();
        let scale = params.prior_scale;
        Inference {
            params,
            rest: None,
            moving: false,
            history: VecDeque::new(),
            axis: [0.0; 3],
            offset: 0.0,
            before: ([0.0; 3], 0.0),
            scores: vec![0.0; n],
            scores_t: f64::NAN,
            scale,
            movements: 0,
            undone: 0,
        }
    }

    pub fn resting(&self) -> bool {
        !self.moving
    }

    /// The estimated unit line of sight for the head's `direction` at `now` (s); `noise` is
    /// Human-Head's noise ratio (1: a clean fit). A direction that is not finite (or of
    /// length 0) gives all NaN and changes nothing.
    pub fn step(&mut self, now: f64, direction: &V3, noise: f64) -> V3 {
        let h = unit(direction);
        if !finite(&h) || !self.params.enabled {
            return h;
        }
        let p = &self.params;
        let ratio = py_max(1.0, if noise.is_finite() { noise } else { 1.0 });
        let scale = ratio.powf(p.noise_exponent);
        let (min_move, settle) = (p.min_move * scale, p.settle_angle * scale);
        let confirm = p.confirm;
        self.remember(now, h);
        let rest = *self.rest.get_or_insert(h);
        let moved = angle(&rest, &h);
        if !self.moving && moved > min_move {
            self.moving = true;
            self.movements += 1;
            self.before = (self.axis, self.offset);
        }
        if self.moving {
            self.set_offset(&rest, &h);
            if self.settled(settle) {
                self.moving = false;
                if confirm && moved <= min_move {
                    // noise, not a gaze shift
                    (self.axis, self.offset) = self.before;
                    self.movements -= 1;
                    self.undone += 1;
                }
                self.rest = Some(h);
            }
        } else if self.settled(settle) {
            self.rest = Some(h); // resting: follow the head's slow drift
        }
        self.estimate(&h)
    }

    /// The head's line of sight `h` (unit) turned by the current eye offset times `scale`.
    pub fn estimate(&self, h: &V3) -> V3 {
        if self.offset == 0.0 || self.scale == 0.0 {
            return *h;
        }
        rotate(h, &self.axis, self.offset * self.scale)
    }

    /// A hand points at a part seen along unit `seen` from the head while the head's line of
    /// sight is `direction`: each scale of the offset is scored by its angle to the part.
    pub fn evidence(&mut self, now: f64, direction: &V3, seen: &V3) {
        let p = &self.params;
        if !(p.enabled && p.adapt) || self.moving {
            return;
        }
        let h = unit(direction);
        if !(finite(&h) && finite(seen)) {
            return;
        }
        if !self.scores_t.is_nan() {
            let decay = 0.5f64.powf(py_max(0.0, now - self.scores_t) / p.evidence_half_life_s);
            for s in self.scores.iter_mut() {
                *s *= decay;
            }
        }
        self.scores_t = now;
        for (k, &x) in p.scales.iter().enumerate() {
            let d = if self.offset == 0.0 || x == 0.0 {
                h
            } else {
                rotate(&h, &self.axis, self.offset * x)
            };
            self.scores[k] += py_min(angle(&d, seen), p.evidence_cap);
        }
        if let Some(best) = argmin(&self.scores) {
            self.scale = p.scales[best];
        }
    }

    fn set_offset(&mut self, start: &V3, h: &V3) {
        let turn = angle(start, h);
        let axis = cross(start, h);
        let n = norm(&axis);
        if n < 1e-9 {
            return;
        }
        self.axis = [axis[0] / n, axis[1] / n, axis[2] / n];
        self.offset = py_min(self.params.shift_for(turn) - turn, self.params.eye_range);
    }

    fn remember(&mut self, now: f64, h: V3) {
        let settle_s = self.params.settle_s;
        let hist = &mut self.history;
        hist.push_back((now, h));
        while hist.len() > 2 && now - hist[1].0 >= settle_s {
            hist.pop_front();
        }
    }

    fn settled(&self, settle_angle: f64) -> bool {
        let (first, last) = match (self.history.front(), self.history.back()) {
            (Some(a), Some(b)) => (a, b),
            _ => return false,
        };
        if last.0 - first.0 < self.params.settle_s {
            return false;
        }
        angle(&first.1, &last.1) < settle_angle
    }
}

/// The arc search of `attended_focus`: the target nearest in angle (rad) to the great-circle
/// arc from the head's line of sight `head` to the estimate `est` (both seen from
/// `position`, any length), if within `tolerance`: `(index, angle)`, the first of equals
/// that is not farther than the last kept. None for a degenerate arc (a direction not
/// finite or of length 0, `head` and `est` parallel) or no target near enough; a target
/// at `position` or not finite is skipped.
pub fn arc_focus(
    position: &V3,
    head: &V3,
    est: &V3,
    targets: &[V3],
    tolerance: f64,
) -> Option<(usize, f64)> {
    let (a, b) = (unit(head), unit(est));
    let span = angle(&a, &b);
    let mut n = cross(&a, &b);
    let nn = norm(&n);
    // `!(nn >= 1e-9)` would also refuse NaN; the Python tests `nn < 1e-9` after finiteness
    if !(finite(&a) && finite(&b)) || nn < 1e-9 {
        return None;
    }
    n = [n[0] / nn, n[1] / nn, n[2] / nn];
    let mut best: Option<usize> = None;
    let mut best_d = tolerance;
    for (k, t) in targets.iter().enumerate() {
        let u = unit(&[t[0] - position[0], t[1] - position[1], t[2] - position[2]]);
        if !finite(&u) {
            continue;
        }
        let off = u[0] * n[0] + u[1] * n[1] + u[2] * n[2];
        let proj = unit(&[u[0] - off * n[0], u[1] - off * n[1], u[2] - off * n[2]]);
        let d = if (angle(&a, &proj) + angle(&proj, &b) - span).abs() < 1e-6 {
            py_min(1.0, off.abs()).asin() // beside the arc
        } else {
            py_min(angle(&u, &a), angle(&u, &b)) // past one of its ends
        };
        if d <= best_d {
            best = Some(k);
            best_d = d;
        }
    }
    best.map(|k| (k, best_d))
}

/// The part (index into `parts`) an index tip of `tips` is within `radius` m of: the
/// nearest, the last of equals; None for none (a NaN distance is never near).
pub fn pointed_part(tips: &[V3], parts: &[V3], radius: f64) -> Option<usize> {
    let (mut best, mut best_d) = (None, radius);
    for t in tips {
        for (k, p) in parts.iter().enumerate() {
            let (dx, dy, dz) = (t[0] - p[0], t[1] - p[1], t[2] - p[2]);
            let d = (dx * dx + dy * dy + dz * dz).sqrt();
            if d <= best_d {
                (best, best_d) = (Some(k), d);
            }
        }
    }
    best
}

/// How the hands and the arc settle the attended focus (`AttentionParams`'s say).
pub struct HandParams {
    /// rad: a pointed-at part this close to the estimate is the one looked at
    pub hand_tolerance: f64,
    /// a focus on nothing becomes the target nearest the arc from `head` to the estimate
    pub arc_search: bool,
    /// a focus on a target is that target itself
    pub snap: bool,
}

/// The gaze focus along the estimate `est` (any length) from `position` among `targets`:
/// with `arc_search` and the head's line of sight `head`, a focus on nothing becomes the
/// target nearest the arc; then the part `pointed` at by a hand (an index into `targets`
/// among the machine's parts, not the robot's head), within `hand_tolerance` of the
/// estimate, wins; with `snap` a focus on a target is the target itself.
pub fn attended_focus(
    position: &V3,
    est: &V3,
    targets: &[V3],
    pointed: Option<usize>,
    head: Option<&V3>,
    hand: &HandParams,
    focus: &FocusParams,
) -> Focus {
    let mut f = gaze_focus(*position, *est, targets, focus);
    if f.target.is_none() && hand.arc_search && !targets.is_empty() {
        if let Some((k, d)) =
            head.and_then(|h| arc_focus(position, h, est, targets, focus.angular_tolerance))
        {
            f = Focus {
                point: targets[k],
                target: Some(k),
                angle: d,
            };
        }
    }
    let snapped = |f: Focus| match f.target {
        Some(k) if hand.snap => Focus {
            point: targets[k],
            ..f
        },
        _ => f,
    };
    let k = match pointed {
        Some(k) if f.target != Some(k) => k,
        _ => return snapped(f),
    };
    let t = targets[k];
    let (rx, ry, rz) = (t[0] - position[0], t[1] - position[1], t[2] - position[2]);
    let r = (rx * rx + ry * ry + rz * rz).sqrt();
    let depth = rx * est[0] + ry * est[1] + rz * est[2];
    if r == 0.0 || depth <= 0.0 {
        return f; // no angle to the part: the focus as found, not snapped
    }
    let ang = py_min(1.0, depth / r).acos();
    if ang > hand.hand_tolerance {
        return snapped(f);
    }
    Focus {
        point: t,
        target: Some(k),
        angle: ang,
    }
}

/// numpy's `argmin`: the first least value, or the first NaN; None when empty.
fn argmin(values: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (k, &v) in values.iter().enumerate() {
        if v.is_nan() {
            return Some(k);
        }
        match best {
            Some(b) if values[b] <= v => {}
            _ => best = Some(k),
        }
    }
    best
}

/// Running sums of the index tips over frames: `add` each frame's two rows (left, right)
/// with their validity, then `means`.
#[derive(Default)]
pub struct TipSums {
    sums: [V3; 2],
    counts: [u32; 2],
}

impl TipSums {
    pub fn add(&mut self, k: usize, row: V3) {
        let acc = &mut self.sums[k];
        if self.counts[k] == 0 {
            *acc = row;
        } else {
            acc[0] += row[0];
            acc[1] += row[1];
            acc[2] += row[2];
        }
        self.counts[k] += 1;
    }

    /// The mean of each tip seen at least once, left then right.
    pub fn means(&self) -> Vec<V3> {
        (0..2)
            .filter(|&k| self.counts[k] > 0)
            .map(|k| {
                let n = f64::from(self.counts[k]);
                let s = self.sums[k];
                [s[0] / n, s[1] / n, s[2] / n]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> InferenceParams {
        InferenceParams {
            enabled: true,
            head_share: 0.6,
            eye_only_range: 0.0,
            eye_range: 40f64.to_radians(),
            min_move: 4f64.to_radians(),
            settle_angle: 1.5f64.to_radians(),
            settle_s: 0.25,
            noise_exponent: 0.0,
            confirm: false,
            adapt: true,
            scales: vec![0.0, 0.5, 1.0],
            prior_scale: 1.0,
            evidence_cap: 20f64.to_radians(),
            evidence_half_life_s: 60.0,
        }
    }

    fn dir(yaw_deg: f64) -> V3 {
        let y = yaw_deg.to_radians();
        [y.cos(), y.sin(), 0.0]
    }

    #[test]
    fn a_head_turn_is_the_tail_of_a_larger_gaze_shift() {
        let mut inf = Inference::new(params());
        let mut t = 0.0;
        for _ in 0..20 {
            inf.step(t, &dir(0.0), 1.0);
            t += 0.02;
        }
        // the head jumps 12 deg and rests
        let mut est = [0.0; 3];
        for _ in 0..30 {
            est = inf.step(t, &dir(12.0), 1.0);
            t += 0.02;
        }
        assert_eq!(inf.movements, 1);
        assert!(inf.resting());
        // 12 / 0.6 = 20 deg of gaze shift: the eyes 8 deg farther along
        let yaw = est[1].atan2(est[0]).to_degrees();
        assert!((yaw - 20.0).abs() < 1e-6, "{yaw}");
    }

    #[test]
    fn bad_directions_give_nan_and_change_nothing() {
        let mut inf = Inference::new(params());
        for v in [[0.0; 3], [f64::NAN, 0.0, 1.0], [f64::INFINITY, 1.0, 0.0]] {
            // returned as it is: (inf, 1, 0) over its length is (NaN, 0, 0)
            assert!(!finite(&inf.step(0.0, &v, 1.0)));
        }
        assert!(inf.history.is_empty() && inf.rest.is_none());
        // a NaN or infinite noise ratio is a clean fit's
        let e = inf.step(0.0, &[0.0, 0.0, 2.0], f64::NAN);
        assert_eq!(e, [0.0, 0.0, 1.0]);
        inf.step(0.1, &[0.0, 0.0, 1.0], f64::INFINITY);
    }

    #[test]
    fn evidence_picks_the_scale_whose_estimate_is_on_the_part() {
        let mut inf = Inference::new(params());
        let mut t = 0.0;
        for k in [0; 20].into_iter().chain([12; 30]) {
            inf.step(t, &dir(f64::from(k)), 1.0);
            t += 0.02;
        }
        // the part is where the head points: scale 0 is right
        for _ in 0..5 {
            inf.evidence(t, &dir(12.0), &dir(12.0));
            t += 0.02;
        }
        assert_eq!(inf.scale, 0.0);
        // non-finite evidence is ignored
        inf.evidence(t, &dir(12.0), &[f64::NAN, 0.0, 0.0]);
        assert_eq!(inf.scale, 0.0);
    }

    #[test]
    fn the_arc_search_finds_a_target_beside_or_past_the_arc() {
        let pos = [0.0, 0.0, 0.0];
        let (head, est) = (dir(0.0), dir(40.0));
        // beside the arc's middle, 2 degrees above it; past its far end by 5 degrees
        let (up, side) = (2f64.to_radians(), 20f64.to_radians());
        let beside = [up.cos() * side.cos(), up.cos() * side.sin(), up.sin()];
        let targets = [dir(45.0), beside];
        let (k, d) = arc_focus(&pos, &head, &est, &targets, 10f64.to_radians()).unwrap();
        assert_eq!(k, 1);
        assert!((d - 2f64.to_radians()).abs() < 1e-9);
        let (k, d) = arc_focus(&pos, &head, &est, &targets[..1], 10f64.to_radians()).unwrap();
        assert_eq!(k, 0);
        assert!((d - 5f64.to_radians()).abs() < 1e-9);
        assert!(arc_focus(&pos, &head, &est, &targets[..1], 1f64.to_radians()).is_none());
    }

    #[test]
    fn a_degenerate_arc_or_target_finds_nothing() {
        let pos = [0.0, 0.0, 0.0];
        let t = [dir(10.0)];
        let tol = 1.0;
        assert!(arc_focus(&pos, &dir(0.0), &dir(0.0), &t, tol).is_none()); // parallel
        assert!(arc_focus(&pos, &[0.0; 3], &dir(20.0), &t, tol).is_none()); // zero length
        assert!(arc_focus(&pos, &[f64::NAN, 0.0, 0.0], &dir(20.0), &t, tol).is_none());
        assert!(arc_focus(&pos, &dir(0.0), &[f64::INFINITY, 1.0, 0.0], &t, tol).is_none());
        let skipped = [pos, [f64::NAN; 3], [1e300, 0.0, 0.0]];
        assert!(arc_focus(&pos, &dir(0.0), &dir(20.0), &skipped, tol).is_none());
        assert!(arc_focus(&pos, &dir(0.0), &dir(20.0), &[], tol).is_none());
    }

    #[test]
    fn argmin_is_numpys() {
        assert_eq!(argmin(&[]), None);
        assert_eq!(argmin(&[2.0, 1.0, 1.0]), Some(1));
        assert_eq!(argmin(&[2.0, f64::NAN, 0.0]), Some(1));
    }

    #[test]
    fn tip_sums_average_what_was_seen() {
        let mut s = TipSums::default();
        assert!(s.means().is_empty());
        s.add(1, [1.0, 2.0, 3.0]);
        s.add(1, [3.0, 2.0, 1.0]);
        assert_eq!(s.means(), vec![[2.0, 2.0, 2.0]]);
    }

    #[test]
    fn the_nearest_part_within_reach_is_pointed_at_and_nan_never() {
        let parts = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [f64::NAN, 0.0, 0.0]];
        assert_eq!(pointed_part(&[[0.07, 0.0, 0.0]], &parts, 0.08), Some(1));
        assert_eq!(pointed_part(&[[0.05, 0.0, 0.0]], &parts, 0.08), Some(1)); // ties: last
        assert_eq!(pointed_part(&[[0.5, 0.0, 0.0]], &parts, 0.08), None);
        assert_eq!(pointed_part(&[], &parts, 0.08), None);
    }

    #[test]
    fn a_pointed_part_near_the_estimate_wins_and_a_far_one_does_not() {
        let (pos, est) = ([0.0; 3], dir(0.0));
        let targets = [[1.0, 0.0, 0.0], [1.0, 0.2, 0.0]];
        let focus = FocusParams::default();
        let hand = HandParams {
            hand_tolerance: 25f64.to_radians(),
            arc_search: false,
            snap: true,
        };
        let plain = attended_focus(&pos, &est, &targets, None, None, &hand, &focus);
        assert_eq!((plain.target, plain.point), (Some(0), targets[0]));
        let won = attended_focus(&pos, &est, &targets, Some(1), None, &hand, &focus);
        assert_eq!((won.target, won.point), (Some(1), targets[1]));
        assert!((won.angle - 0.2f64.atan()).abs() < 1e-12);
        let strict = HandParams {
            hand_tolerance: 0.1,
            ..hand
        };
        let lost = attended_focus(&pos, &est, &targets, Some(1), None, &strict, &focus);
        assert_eq!(lost.target, Some(0));
    }
}
