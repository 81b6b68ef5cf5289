//! Joint angles ⇄ servo counts for the executer's backend (`actors/robovie/hal.py`):
//! each joint's zero offset (counts), direction (±1) and raw position limits (counts).
//!
//! A goal becomes `rint(zero + direction · q / rad_per_count)` (ties to even, as NumPy's
//! `rint`), clamped into the joint's raw limits: a servo is never sent a goal past them,
//! whatever the angle (±1e300 gives the limit). A non-finite angle is refused: that joint
//! gets no goal this cycle, and is counted.
//!
//! `Drive` is the backend's step over a `Master`: the goals written (torque switched as the
//! governor says), then the state read, in one call from Python.

use super::master::{Link, Master, MasterError, Report};
use super::table::addr;

/// The conversion of every joint of one servo line, in joint order.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMap {
    zero: Vec<f64>,
    dir: Vec<f64>,
    /// `dir · rad_per_count`, rad per count (the present position's scale).
    dir_rad: Vec<f64>,
    /// `rad_s_per_unit · dir`, rad/s per Present Velocity unit.
    vel_scale: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    rad_per_count: f64,
}

impl JointMap {
    /// Per joint: `zero` counts, `dir` ±1, raw limits `lo <= hi` counts; `rad_per_count`
    /// rad per position count, `rad_s_per_unit` rad/s per velocity unit.
    pub fn new(
        zero: &[i64],
        dir: &[i64],
        lo: &[i64],
        hi: &[i64],
        rad_per_count: f64,
        rad_s_per_unit: f64,
    ) -> Result<Self, String> {
        let n = zero.len();
        if dir.len() != n || lo.len() != n || hi.len() != n {
            return Err(format!(
                "zero, direction and raw limits must have one entry per joint ({n})"
            ));
        }
        if !(rad_per_count.is_finite() && rad_per_count > 0.0 && rad_s_per_unit.is_finite()) {
            return Err(format!(
                "rad_per_count must be finite and > 0 and rad_s_per_unit finite, got \
                 {rad_per_count} and {rad_s_per_unit}"
            ));
        }
        for i in 0..n {
            if dir[i] != 1 && dir[i] != -1 {
                return Err(format!(
                    "joint {i}: direction must be 1 or -1, got {}",
                    dir[i]
                ));
            }
            let in_i32 = |x: i64| i32::try_from(x).is_ok();
            if lo[i] > hi[i] || !in_i32(lo[i]) || !in_i32(hi[i]) {
                return Err(format!(
                    "joint {i}: raw limits [{}, {}] must be ordered int32 counts",
                    lo[i], hi[i]
                ));
            }
        }
        let f = |v: &[i64]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
        let d = f(dir);
        Ok(JointMap {
            zero: f(zero),
            dir_rad: d.iter().map(|&x| x * rad_per_count).collect(),
            vel_scale: d.iter().map(|&x| rad_s_per_unit * x).collect(),
            dir: d,
            lo: f(lo),
            hi: f(hi),
            rad_per_count,
        })
    }

    pub fn len(&self) -> usize {
        self.zero.len()
    }

    pub fn is_empty(&self) -> bool {
        self.zero.is_empty()
    }

    /// Goals in counts for angles `q` (rad, one per joint): into `raw`, and `ok[i]` false
    /// where `q[i]` is not finite (its `raw[i]` is left as it was). The number refused.
    pub fn to_raw(&self, q: &[f64], raw: &mut [i32], ok: &mut [bool]) -> usize {
        let mut refused = 0;
        for i in 0..self.len() {
            let x = q[i];
            if !x.is_finite() {
                ok[i] = false;
                refused += 1;
                continue;
            }
            let r = (self.zero[i] + self.dir[i] * (x / self.rad_per_count)).round_ties_even();
            // `max` then `min`: inf (a huge angle) lands on the limit; the limits are int32
            let c = r.max(self.lo[i]).min(self.hi[i]);
            raw[i] = c as i32;
            ok[i] = true;
        }
        refused
    }

    /// Angles (rad) of positions `raw` (counts).
    pub fn positions(&self, raw: &[i32]) -> Vec<f64> {
        raw.iter()
            .zip(self.zero.iter().zip(&self.dir_rad))
            .map(|(&r, (&z, &d))| (f64::from(r) - z) * d)
            .collect()
    }

    /// Velocities (rad/s) of Present Velocity values `raw` (0.229 rpm units).
    pub fn velocities(&self, raw: &[i32]) -> Vec<f64> {
        raw.iter()
            .zip(&self.vel_scale)
            .map(|(&r, &s)| f64::from(r) * s)
            .collect()
    }
}

/// The executer backend's state over one master: the joint map, whether torque is on,
/// and its counters.
#[derive(Clone, Debug)]
pub struct Drive {
    pub map: JointMap,
    pub torque: bool,
    /// State reads, and those whose traffic took longer than one bus cycle.
    pub cycles: u64,
    pub overruns: u64,
    /// Goals refused (not finite) since the start.
    pub refused: u64,
    raw: Vec<i32>,
    ok: Vec<bool>,
}

type Res<T, E> = Result<T, MasterError<E>>;

impl Drive {
    pub fn new(map: JointMap) -> Self {
        let n = map.len();
        Drive {
            map,
            torque: false,
            cycles: 0,
            overruns: 0,
            refused: 0,
            raw: vec![0; n],
            ok: vec![true; n],
        }
    }

    pub fn check<E>(&self, m: &Master, q: &[f64], mask: Option<&[bool]>) -> Res<(), E> {
        let n = self.map.len();
        if m.ids.len() != n || q.len() != n || mask.is_some_and(|k| k.len() != n) {
            return Err(MasterError::Value(format!(
                "positions and mask must have one entry per joint ({n}), the master {} \
                 servos; got {} positions",
                m.ids.len(),
                q.len()
            )));
        }
        Ok(())
    }

    /// Sync write the goals for angles `q` (rad) where `mask` and finite, from `now` (s).
    pub fn write_positions<L: Link + ?Sized>(
        &mut self,
        m: &mut Master,
        link: &mut L,
        q: &[f64],
        mask: Option<&[bool]>,
        now: f64,
    ) -> Res<(), L::Error> {
        self.check(m, q, mask)?;
        self.refused += self.map.to_raw(q, &mut self.raw, &mut self.ok) as u64;
        if let Some(k) = mask {
            self.ok.iter_mut().zip(k).for_each(|(o, &k)| *o = *o && k);
        }
        m.write_goals(link, &self.raw, Some(&self.ok), now)
    }

    /// Torque on (every servo not blocked) or off (all), by one sync write, from `now`.
    pub fn torque_all<L: Link + ?Sized>(
        &mut self,
        m: &mut Master,
        link: &mut L,
        on: bool,
        now: f64,
    ) -> Res<(), L::Error> {
        let items: Vec<(u8, Vec<u8>)> = m
            .ids
            .iter()
            .zip(&m.blocked)
            .filter(|&(_, &b)| !(on && b))
            .map(|(&s, _)| (s, vec![u8::from(on)]))
            .collect();
        m.sync_write(link, addr::TORQUE_ENABLE, 1, &items, now)?;
        self.torque = on;
        Ok(())
    }

    /// The governor's output: `torque_on` false switches torque off (once) and writes no
    /// goal; else the goals for `q` where `mask`, then torque on if it was off.
    pub fn apply<L: Link + ?Sized>(
        &mut self,
        m: &mut Master,
        link: &mut L,
        q: &[f64],
        mask: Option<&[bool]>,
        torque_on: bool,
        now: f64,
    ) -> Res<(), L::Error> {
        if !torque_on {
            self.check(m, q, mask)?;
            if self.torque {
                self.torque_all(m, link, false, now)?;
            }
            return Ok(());
        }
        self.write_positions(m, link, q, mask, now)?;
        if !self.torque {
            let t = m.t;
            self.torque_all(m, link, true, t)?;
        }
        Ok(())
    }

    /// The state read (`Master::read_state` from `now`), counted.
    pub fn read<L: Link + ?Sized>(
        &mut self,
        m: &mut Master,
        link: &mut L,
        now: f64,
    ) -> Res<Report, L::Error> {
        let r = m.read_state(link, now, None)?;
        self.cycles += 1;
        self.overruns += u64::from(r.overrun);
        Ok(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RPC: f64 = 2.0 * std::f64::consts::PI / 4096.0;

    fn map() -> JointMap {
        JointMap::new(
            &[2048, 1000],
            &[1, -1],
            &[1024, 500],
            &[3072, 1500],
            RPC,
            0.024,
        )
        .unwrap()
    }

    #[test]
    fn goals_are_rounded_and_never_past_the_limits() {
        let m = map();
        let (mut raw, mut ok) = ([0; 2], [false; 2]);
        assert_eq!(m.to_raw(&[0.0, 0.0], &mut raw, &mut ok), 0);
        assert_eq!((raw, ok), ([2048, 1000], [true, true]));
        m.to_raw(&[1e300, -1e300], &mut raw, &mut ok);
        assert_eq!(raw, [3072, 1500]);
        m.to_raw(&[-1e300, 1e300], &mut raw, &mut ok);
        assert_eq!(raw, [1024, 500]);
        m.to_raw(&[0.5 * RPC, 1.5 * RPC], &mut raw, &mut ok); // ties to even
        assert_eq!(raw, [2048, 998]);
    }

    #[test]
    fn non_finite_angles_are_refused_and_leave_the_goal() {
        let m = map();
        let (mut raw, mut ok) = ([7; 2], [true; 2]);
        assert_eq!(m.to_raw(&[f64::NAN, f64::INFINITY], &mut raw, &mut ok), 2);
        assert_eq!((raw, ok), ([7, 7], [false, false]));
    }

    #[test]
    fn counts_back_to_angles() {
        let m = map();
        assert_eq!(
            m.positions(&[2048 + 4096 / 4, 1000]),
            vec![std::f64::consts::FRAC_PI_2, 0.0]
        );
        assert_eq!(m.velocities(&[10, 10]), vec![10.0 * 0.024, -(10.0 * 0.024)]);
    }

    #[test]
    fn a_drive_step_writes_only_finite_goals_and_switches_torque() {
        use crate::dynamixel::bus::Bus;
        use crate::dynamixel::link::{SimLink, SimPort};
        use crate::dynamixel::servo::ServoSpec;
        let specs: Vec<ServoSpec> = (1..=2).map(|i| ServoSpec::test(i, 1024, 3072)).collect();
        let mut bus = Bus::new(&specs, 0.005);
        let mut link = SimLink::new(1_000_000);
        let mut port = SimPort {
            link: &mut link,
            bus: &mut bus,
        };
        let mut m = Master::new(&mut port, &[1, 2], 0.005, 0.0005, 0.0).unwrap();
        let map = JointMap::new(
            &[2048, 2048],
            &[1, 1],
            &[1024, 1024],
            &[3072, 3072],
            RPC,
            0.024,
        );
        let mut d = Drive::new(map.unwrap());
        d.apply(&mut m, &mut port, &[0.1, f64::NAN], None, true, 0.0)
            .unwrap();
        assert!(d.torque);
        assert_eq!(d.refused, 1);
        let r = d.read(&mut m, &mut port, 0.0).unwrap();
        assert_eq!(r.goal[0], (2048.0 + 0.1 / RPC).round() as i32);
        assert_eq!(r.goal[1], 2048, "the refused joint keeps its goal");
        assert_eq!((d.cycles, d.overruns), (1, 0));
        d.apply(&mut m, &mut port, &[0.0, 0.0], None, false, 0.005)
            .unwrap();
        assert!(!d.torque);
        assert!(d
            .apply(&mut m, &mut port, &[0.0], None, true, 0.01)
            .is_err());
    }

    #[test]
    fn bad_maps_are_refused() {
        assert!(JointMap::new(&[0], &[2], &[0], &[1], RPC, 1.0).is_err());
        assert!(JointMap::new(&[0], &[1], &[2], &[1], RPC, 1.0).is_err());
        assert!(JointMap::new(&[0], &[1, 1], &[0], &[1], RPC, 1.0).is_err());
        assert!(JointMap::new(&[0], &[1], &[0], &[1], 0.0, 1.0).is_err());
        assert!(JointMap::new(&[0], &[1], &[0], &[1 << 40], RPC, 1.0).is_err());
    }
}
