//! The safety governor's per-joint state and its step (`actors/robovie/safety.py` is its
//! Python face, which keeps the checks of what a command is, the latches and the counters).
//!
//! Per joint: the commanded trajectory (`q` rad, `v` rad/s), the integrated and reflex
//! targets (NaN: none, hold), the reflex holds' ends, the faulted flags and the restarts.
//! The arithmetic is the former Python's, operation for operation and in the same order
//! (no fused multiply-add: Rust does not contract), so both give the same bits; the Python
//! one is the test oracle (`tests/robovie/oracle_safety.py`).

use std::fmt;

use crate::pyfloat::{py_max, py_min};

/// What the governor cannot take: the lengths of its per-joint inputs, or an index past its
/// joints. Nothing else fails: every float (NaN, ±inf, huge) has a defined outcome.
#[derive(Debug, Clone, PartialEq)]
pub enum GovernorError {
    /// `what` has `got` values where the governor has `expected` joints (or paired values).
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A joint index not below the number of joints.
    Index { index: usize, joints: usize },
}

impl fmt::Display for GovernorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GovernorError::Length {
                what,
                expected,
                got,
            } => write!(f, "{what}: expected {expected} values, got {got}"),
            GovernorError::Index { index, joints } => {
                write!(f, "joint index {index} out of range for {joints} joints")
            }
        }
    }
}

impl std::error::Error for GovernorError {}

/// The watchdog after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Watchdog {
    /// A fresh command within `watchdog_s`: tracking.
    Fed,
    /// Tripped before this step (or nothing commanded since the start or a reset): holding.
    Held,
    /// Tripped in this step: the targets were dropped.
    Tripped,
}

/// The per-joint limits (rad, rad/s, rad/s²), one value per joint each.
#[derive(Debug, Clone)]
pub struct Limits {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub vmax: Vec<f64>,
    pub amax: Vec<f64>,
}

/// The governor's numeric state and step.
#[derive(Debug, Clone)]
pub struct Governor {
    lim: Limits,
    /// joints whose limits make "at rest at its target" exact (see `advance`)
    rest_ok: Vec<bool>,
    pub watchdog_s: f64,
    min_dt_s: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    t: Option<f64>,
    integrated: Vec<f64>,
    reflex: Vec<f64>,
    reflex_until: Vec<f64>,
    /// some reflex target set since the last drop
    any_reflex: bool,
    last_fresh: f64,
    watchdog_tripped: bool,
    faulted: Vec<bool>,
    restarted: Vec<usize>,
    restart_q: Vec<f64>,
}

fn same_length(what: &'static str, expected: usize, got: usize) -> Result<(), GovernorError> {
    if expected == got {
        Ok(())
    } else {
        Err(GovernorError::Length {
            what,
            expected,
            got,
        })
    }
}

/// Largest speed from which a joint stops (at `a`, backward-Euler steps of `dt`) within a
/// distance `d`: the root of `v·dt + v²/2a = d`.
fn braking_speed(a: f64, dt: f64, dt2: f64, d: f64) -> f64 {
    a * ((dt2 + 2.0 * d / a).sqrt() - dt)
}

impl Governor {
    /// A governor at `q0` (rad, already within the limits), at rest, with no targets and
    /// the watchdog tripped (nothing commanded yet). Steps shorter than `min_dt_s` (s) are
    /// ignored.
    pub fn new(
        lim: Limits,
        q0: Vec<f64>,
        watchdog_s: f64,
        min_dt_s: f64,
    ) -> Result<Self, GovernorError> {
        let n = lim.lo.len();
        same_length("hi", n, lim.hi.len())?;
        same_length("vmax", n, lim.vmax.len())?;
        same_length("amax", n, lim.amax.len())?;
        same_length("q0", n, q0.len())?;
        let rest_ok = lim
            .amax
            .iter()
            .zip(&lim.vmax)
            .map(|(&a, &vm)| a.is_finite() && a > 1e-6 && vm > 0.0)
            .collect();
        Ok(Governor {
            lim,
            rest_ok,
            watchdog_s,
            min_dt_s,
            restart_q: q0.clone(),
            q: q0,
            v: vec![0.0; n],
            t: None,
            integrated: vec![f64::NAN; n],
            reflex: vec![f64::NAN; n],
            reflex_until: vec![f64::NEG_INFINITY; n],
            any_reflex: false,
            last_fresh: f64::NEG_INFINITY,
            watchdog_tripped: true,
            faulted: vec![false; n],
            restarted: Vec::new(),
        })
    }

    pub fn len(&self) -> usize {
        self.q.len()
    }

    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// The commanded positions (rad), within the limits.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// The commanded velocities (rad/s).
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    pub fn watchdog_tripped(&self) -> bool {
        self.watchdog_tripped
    }

    /// `values` clamped into the limits of the joints `indices`, and how many were clamped
    /// (Python's `min(max(x, lo), hi)`: a NaN stays NaN and counts as clamped).
    fn clamped(
        &self,
        indices: &[usize],
        values: &[f64],
    ) -> Result<(Vec<(usize, f64)>, usize), GovernorError> {
        same_length("values", indices.len(), values.len())?;
        let n = self.len();
        let mut out = Vec::with_capacity(indices.len());
        let mut count = 0;
        for (&i, &x) in indices.iter().zip(values) {
            if i >= n {
                return Err(GovernorError::Index {
                    index: i,
                    joints: n,
                });
            }
            let c = py_min(py_max(x, self.lim.lo[i]), self.lim.hi[i]);
            #[allow(clippy::float_cmp)] // exactly Python's `c != x`
            if c != x {
                count += 1;
            }
            out.push((i, c));
        }
        Ok((out, count))
    }

    /// Integrated targets for joints `indices` (rad), clamped; feeds the watchdog. Returns
    /// how many values were clamped.
    pub fn command(
        &mut self,
        now: f64,
        indices: &[usize],
        values: &[f64],
    ) -> Result<usize, GovernorError> {
        let (vals, count) = self.clamped(indices, values)?;
        for (i, c) in vals {
            self.integrated[i] = c;
        }
        self.fresh(now);
        Ok(count)
    }

    /// Reflex targets for joints `indices` (rad), clamped, each held until `now + hold_s`;
    /// feeds the watchdog. Returns how many values were clamped.
    pub fn reflex(
        &mut self,
        now: f64,
        indices: &[usize],
        values: &[f64],
        hold_s: f64,
    ) -> Result<usize, GovernorError> {
        let (vals, count) = self.clamped(indices, values)?;
        for (i, c) in vals {
            self.reflex[i] = c;
            self.reflex_until[i] = now + hold_s;
            self.any_reflex = true;
        }
        self.fresh(now);
        Ok(count)
    }

    fn fresh(&mut self, now: f64) {
        self.last_fresh = py_max(self.last_fresh, now);
        self.watchdog_tripped = false;
    }

    /// No targets on either path: every joint brakes to a stop.
    pub fn drop_targets(&mut self) {
        self.integrated.fill(f64::NAN);
        self.reflex.fill(f64::NAN);
        self.reflex_until.fill(f64::NEG_INFINITY);
        self.any_reflex = false;
    }

    /// Restart every joint at `current` (rad; a non-finite value keeps that joint's
    /// commanded position) with zero velocity and no targets; the watchdog holds until a
    /// fresh command.
    pub fn reset(&mut self, now: f64, current: Option<&[f64]>) -> Result<(), GovernorError> {
        if let Some(c) = current {
            same_length("current", self.len(), c.len())?;
            for (i, &x) in c.iter().enumerate() {
                if x.is_finite() {
                    self.q[i] = py_min(py_max(x, self.lim.lo[i]), self.lim.hi[i]);
                }
            }
        }
        self.drop_targets();
        self.v.fill(0.0);
        self.restart_q.clone_from(&self.q);
        self.restarted = (0..self.len()).collect();
        self.watchdog_tripped = true;
        self.t = Some(now);
        Ok(())
    }

    /// The servos' hardware errors (`error[i]`: joint i reports one) and measured
    /// positions (rad): a joint whose error cleared restarts where it is (no motion); a
    /// faulted joint holds.
    pub fn track_faults(&mut self, error: &[bool], positions: &[f64]) -> Result<(), GovernorError> {
        same_length("hardware_error", self.len(), error.len())?;
        same_length("positions", self.len(), positions.len())?;
        for i in 0..self.len() {
            if self.faulted[i] && !error[i] {
                let p = positions[i];
                if p.is_finite() {
                    self.q[i] = py_min(py_max(p, self.lim.lo[i]), self.lim.hi[i]);
                }
                self.v[i] = 0.0;
                self.restart_q[i] = self.q[i];
                self.integrated[i] = f64::NAN;
                self.reflex[i] = f64::NAN;
                self.restarted.push(i);
            }
        }
        self.faulted.copy_from_slice(error);
        Ok(())
    }

    /// One cycle at `now` (s): the watchdog, the trajectory's step (unless shorter than
    /// `min_dt_s`), then the restarted joints shown exactly where they restarted, at rest.
    /// Returns the watchdog's state and the restarted joints (in order, as restarted).
    pub fn step(&mut self, now: f64) -> (Watchdog, Vec<usize>) {
        let watchdog = if self.watchdog_tripped {
            Watchdog::Held
        } else if now - self.last_fresh > self.watchdog_s {
            self.watchdog_tripped = true;
            self.drop_targets();
            Watchdog::Tripped
        } else {
            Watchdog::Fed
        };
        match self.t {
            None => self.t = Some(now),
            Some(t) => {
                if now - t >= self.min_dt_s {
                    self.advance(now, now - t);
                    self.t = Some(now);
                }
            }
        }
        let restarted = std::mem::take(&mut self.restarted);
        for &i in &restarted {
            self.q[i] = self.restart_q[i];
            self.v[i] = 0.0;
        }
        (watchdog, restarted)
    }

    /// The target of joint `i` at `now` (NaN: hold): the reflex while its hold lasts, else
    /// the integrated one.
    fn target(&self, i: usize, now: f64) -> f64 {
        if self.any_reflex && self.reflex_until[i] > now {
            self.reflex[i]
        } else {
            self.integrated[i]
        }
    }

    /// Every joint one step of `dt` toward its target, within its limits of position,
    /// velocity and acceleration (see `safety.py`'s module docstring for the shaping).
    #[allow(clippy::float_cmp)] // exact comparisons, as the Python's
    fn advance(&mut self, now: f64, dt: f64) {
        let dt2 = dt * dt;
        let still = dt2 * 1e-12; // times a: see "at rest at its target" below
        for i in 0..self.len() {
            let goal = self.target(i, now);
            let hold = goal.is_nan() || self.faulted[i]; // NaN: no target
            let vi = self.v[i];
            let (lo, hi) = (self.lim.lo[i], self.lim.hi[i]);
            if vi == 0.0 {
                if hold {
                    continue; // at rest and holding: the step leaves q and v as they are
                }
                let qi = self.q[i];
                if goal == qi && self.rest_ok[i] {
                    // At rest at its target, away from both limits: the step below gives
                    // v_new = 0 exactly (toward is 0; lo_v < 0 < hi_v once the distance to a
                    // limit exceeds a·dt²·1e-12), so q + 0·dt and v = 0; "+ 0.0" as there
                    // (−0.0 becomes 0.0).
                    let m = self.lim.amax[i] * still;
                    if hi - qi > m && qi - lo > m {
                        self.q[i] = qi + 0.0;
                        self.v[i] = 0.0;
                        continue;
                    }
                }
            }
            let (qi, a, vm) = (self.q[i], self.lim.amax[i], self.lim.vmax[i]);
            let toward = if hold {
                0.0
            } else {
                let err = goal - qi;
                let d = if err >= 0.0 { err } else { -err };
                let r = braking_speed(a, dt, dt2, d);
                let r = if r < vm { r } else { vm };
                if err > 0.0 {
                    r
                } else if err < 0.0 {
                    -r
                } else {
                    0.0
                }
            };
            let lo_v = vi - a * dt;
            let mut lo_v = if lo_v > -vm { lo_v } else { -vm };
            let hi_v = vi + a * dt;
            let mut hi_v = if hi_v < vm { hi_v } else { vm };
            // Never plan to go where braking could not stop before a position limit.
            let dh = hi - qi;
            let rh = braking_speed(a, dt, dt2, if dh > 0.0 { dh } else { 0.0 });
            hi_v = if hi_v < rh { hi_v } else { rh };
            hi_v = if hi_v > lo_v { hi_v } else { lo_v };
            let dl = qi - lo;
            let rl = -braking_speed(a, dt, dt2, if dl > 0.0 { dl } else { 0.0 });
            lo_v = if lo_v > rl { lo_v } else { rl };
            lo_v = if lo_v < hi_v { lo_v } else { hi_v };
            let v_new = if toward > lo_v { toward } else { lo_v };
            let v_new = if v_new < hi_v { v_new } else { hi_v };
            let q_new = qi + v_new * dt;
            let q_new = if q_new > lo { q_new } else { lo };
            let q_new = if q_new < hi { q_new } else { hi };
            self.v[i] = (q_new - qi) / dt;
            self.q[i] = q_new;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.005;

    fn governor(n: usize) -> Governor {
        let lim = Limits {
            lo: vec![-1.0; n],
            hi: vec![1.0; n],
            vmax: vec![2.0; n],
            amax: vec![20.0; n],
        };
        Governor::new(lim, vec![0.0; n], 0.2, 1e-4).unwrap()
    }

    fn within(g: &Governor, prev_q: &[f64], prev_v: &[f64], dt: f64) {
        for i in 0..g.len() {
            let (q, v) = (g.q()[i], g.v()[i]);
            assert!((-1.0..=1.0).contains(&q), "q {q}");
            assert!(v.abs() <= 2.0 * (1.0 + 1e-9), "v {v}");
            assert!((q - prev_q[i] - v * dt).abs() < 1e-12);
            assert!(((v - prev_v[i]) / dt).abs() <= 20.0 * (1.0 + 1e-6), "a");
        }
    }

    #[test]
    fn tracks_a_target_within_every_limit_and_settles() {
        let mut g = governor(2);
        g.step(0.0);
        g.command(0.0, &[0, 1], &[0.5, 9.0]).unwrap();
        for k in 1..400 {
            let (q, v) = (g.q().to_vec(), g.v().to_vec());
            if k % 20 == 0 {
                assert_eq!(g.command(k as f64 * DT, &[0, 1], &[0.5, 9.0]).unwrap(), 1);
            }
            g.step(k as f64 * DT);
            within(&g, &q, &v, DT);
        }
        assert_eq!(g.q(), &[0.5, 1.0]);
        assert_eq!(g.v(), &[0.0, 0.0]);
    }

    #[test]
    fn the_watchdog_trips_and_the_joints_brake_to_a_stop() {
        let mut g = governor(1);
        g.step(0.0);
        g.command(0.0, &[0], &[1.0]).unwrap();
        assert_eq!(g.step(0.1).0, Watchdog::Fed);
        assert_eq!(g.step(0.2 + DT).0, Watchdog::Tripped);
        let mut t = 0.2 + DT;
        for _ in 0..200 {
            t += DT;
            let (q, v) = (g.q().to_vec(), g.v().to_vec());
            assert_eq!(g.step(t).0, Watchdog::Held);
            within(&g, &q, &v, DT);
        }
        assert_eq!(g.v(), &[0.0]);
    }

    #[test]
    fn nan_and_huge_targets_never_leave_the_limits() {
        let mut g = governor(3);
        g.step(0.0);
        let n = g.command(0.0, &[0, 1, 2], &[f64::NAN, 1e300, f64::NEG_INFINITY]);
        assert_eq!(n, Ok(3));
        for k in 1..200 {
            let (q, v) = (g.q().to_vec(), g.v().to_vec());
            g.step(k as f64 * 1e-3);
            within(&g, &q, &v, 1e-3);
        }
        assert_eq!(g.q()[0], 0.0); // NaN: hold
    }

    #[test]
    fn reset_and_a_cleared_fault_restart_without_motion() {
        let mut g = governor(2);
        g.step(0.0);
        g.command(0.0, &[0, 1], &[0.8, 0.8]).unwrap();
        g.step(0.1);
        g.track_faults(&[true, false], &[0.0, 0.0]).unwrap();
        g.step(0.15);
        g.track_faults(&[false, false], &[f64::NAN, 0.0]).unwrap();
        let q0 = g.q()[0];
        let (_, restarted) = g.step(0.2);
        assert_eq!(restarted, vec![0]);
        assert_eq!((g.q()[0], g.v()[0]), (q0, 0.0));
        g.reset(0.3, Some(&[0.25, 5.0])).unwrap();
        let (w, restarted) = g.step(0.3);
        assert_eq!((w, restarted), (Watchdog::Held, vec![0, 1]));
        assert_eq!(g.q(), &[0.25, 1.0]);
    }

    #[test]
    fn bad_lengths_and_indices_are_errors() {
        let mut g = governor(2);
        assert!(g.command(0.0, &[0], &[0.1, 0.2]).is_err());
        assert_eq!(
            g.command(0.0, &[2], &[0.1]),
            Err(GovernorError::Index {
                index: 2,
                joints: 2
            })
        );
        assert!(g.reset(0.0, Some(&[0.0])).is_err());
        assert!(g.track_faults(&[false], &[0.0, 0.0]).is_err());
        let lim = Limits {
            lo: vec![0.0],
            hi: vec![],
            vmax: vec![],
            amax: vec![],
        };
        assert!(Governor::new(lim, vec![], 0.2, 1e-4).is_err());
    }
}
