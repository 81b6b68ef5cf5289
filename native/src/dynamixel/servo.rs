//! One simulated X-series servo: its control table (see `table`), the checks the firmware
//! makes on every access, and its motion.
//!
//! Motion, per step of `dt` (float64, in this order, so that the trajectories do not depend
//! on how the steps are batched):
//! 1. the profile generator moves the Position Trajectory toward the goal (clamped to the
//!    position limits in Position Control Mode) at most at Profile Velocity and with at
//!    most Profile Acceleration (0 = unbounded: the trajectory steps to the goal);
//! 2. the position loop, a first-order lag of time constant `tau` discretised exactly,
//!    drives the motor toward the trajectory, its speed clamped to the Velocity Limit;
//! 3. the present registers are written from the motor state.
//!
//! With torque off the joint does not move (no gravity model). A hardware error whose bit
//! is set in Shutdown turns torque off and stays latched until a reboot.

use std::sync::Arc;

use smallvec::{smallvec, SmallVec};

use super::protocol::status_error as se;
use super::table::{self, addr, get, put, Access, Layout, Range, EEPROM_END, TABLE_SIZE};

pub const COUNTS_PER_REV: f64 = 4096.0;
/// Counts/s of one unit (0.229 rpm) of the velocity registers.
/// (Written as the ratio of the two radian units, so it rounds as the Python model's.)
pub const COUNTS_S_PER_VELOCITY_UNIT: f64 = RAD_S_PER_VELOCITY_UNIT / RAD_PER_COUNT;
/// Velocity register units per counts/s.
pub const VELOCITY_UNITS_PER_COUNT_S: f64 = RAD_PER_COUNT / RAD_S_PER_VELOCITY_UNIT;
pub const RAD_PER_COUNT: f64 = 2.0 * std::f64::consts::PI / COUNTS_PER_REV;
pub const RAD_S_PER_VELOCITY_UNIT: f64 = 0.229 * 2.0 * std::f64::consts::PI / 60.0;
/// Counts/s^2 of one unit (214.577 rev/min^2) of Profile Acceleration.
pub const COUNTS_S2_PER_ACCEL_UNIT: f64 = 214.577 * COUNTS_PER_REV / 3600.0;
pub const AMBIENT_C: u8 = 35;
pub const OVERHEAT_C: u8 = 85;
/// Present Input Voltage of the simulated supply, 0.1 V units (12.0 V).
pub const SUPPLY_DECIVOLT: i64 = 120;
pub const HW_OVERHEATING: u8 = 0x04;
/// Fixed parameters of Clear (0x01, then 'D' 'X' 'L' '"') and of Control Table Backup
/// (0x01 store / 0x02 restore, then 'C' 'T' 'R' 'L').
const CLEAR_KEY: [u8; 4] = *b"DXL\"";
const CTRL: [u8; 4] = *b"CTRL";
/// |goal - present| within this many counts sets Moving Status' In-Position bit.
const IN_POSITION_COUNTS: f64 = 1.0;

/// A write's bytes as they land in the table: (table address, value), in the order written
/// (a goal write's 4 bytes, or any write of up to 8, without a heap allocation).
pub type Writes = SmallVec<[(u16, u8); 8]>;
/// Bytes read: inline up to 24 (a sync read of the 20-byte state).
pub type Data = SmallVec<[u8; 24]>;
/// The registers a write lands in: indices into the layout's `regs`.
type Touched = SmallVec<[u16; 8]>;

/// What a servo is built with: its EEPROM as configured for the robot, and its motor.
#[derive(Clone, Debug)]
pub struct ServoSpec {
    pub servo_id: u8,
    pub model_number: u16,
    pub tau_s: f64,
    /// Velocity Limit register (0.229 rpm units).
    pub velocity_limit: i64,
    pub min_raw: i64,
    pub max_raw: i64,
    pub initial_raw: i64,
    /// Return Delay Time register (2 us units).
    pub return_delay: u8,
}

impl ServoSpec {
    /// The servo the Rust tests use: an XM430-W350 at 2048 counts with limits `min_raw`,
    /// `max_raw`, a 20 ms lag, Velocity Limit 196, no return delay.
    #[cfg(test)]
    pub fn test(servo_id: u8, min_raw: i64, max_raw: i64) -> Self {
        ServoSpec {
            servo_id,
            model_number: crate::dynamixel::table::XM430_W350,
            tau_s: 0.02,
            velocity_limit: 196,
            min_raw,
            max_raw,
            initial_raw: 2048,
            return_delay: 0,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Servo {
    layout: Arc<Layout>,
    pub table: Vec<u8>,
    pub tau_s: f64,
    /// Motor position (counts, float; Present Position holds it rounded) and velocity.
    pub pos: f64,
    pub vel: f64,
    /// Profile generator state (counts, counts/s).
    traj_pos: f64,
    traj_vel: f64,
    /// A Reg Write waiting for Action: resolved (address, byte) pairs.
    registered: Option<Writes>,
    backup: Option<Vec<u8>>,
    /// Bus time of the last instruction addressed to this servo (Bus Watchdog).
    pub last_instruction_t: f64,
}

impl Servo {
    pub fn new(spec: &ServoSpec, layout: Arc<Layout>) -> Self {
        let mut table = layout.factory();
        // The robot's configured EEPROM (what its integrator wrote once, torque off).
        table[usize::from(addr::ID)] = spec.servo_id;
        table[usize::from(addr::RETURN_DELAY_TIME)] = spec.return_delay;
        put(&mut table, addr::VELOCITY_LIMIT, 4, spec.velocity_limit);
        put(&mut table, addr::MAX_POSITION_LIMIT, 4, spec.max_raw);
        put(&mut table, addr::MIN_POSITION_LIMIT, 4, spec.min_raw);
        let mut s = Servo {
            layout,
            table,
            tau_s: spec.tau_s,
            pos: spec.initial_raw as f64,
            vel: 0.0,
            traj_pos: spec.initial_raw as f64,
            traj_vel: 0.0,
            registered: None,
            backup: None,
            last_instruction_t: 0.0,
        };
        s.power_on();
        s
    }

    pub fn id(&self) -> u8 {
        self.table[usize::from(addr::ID)]
    }

    pub fn reg(&self, a: u16) -> i64 {
        match self.layout.reg_at(a) {
            Some(r) => get(&self.table, a, r.size, r.signed),
            None => 0,
        }
    }

    fn byte(&self, a: u16) -> u8 {
        self.table[usize::from(a)]
    }

    /// The 4-byte register at `a`, unsigned: `reg` without the layout's lookup (the motion
    /// step reads its registers every cycle; a test holds them to the layout's sizes).
    fn u32_at(&self, a: u16) -> i64 {
        get(&self.table, a, 4, false)
    }

    /// The 4-byte register at `a`, signed.
    fn i32_at(&self, a: u16) -> i64 {
        get(&self.table, a, 4, true)
    }

    pub fn torque_on(&self) -> bool {
        self.byte(addr::TORQUE_ENABLE) == 1
    }

    pub fn hw_error(&self) -> u8 {
        self.byte(addr::HARDWARE_ERROR_STATUS)
    }

    pub fn status_return_level(&self) -> u8 {
        self.byte(addr::STATUS_RETURN_LEVEL)
    }

    /// Return Delay Time in seconds.
    pub fn return_delay_s(&self) -> f64 {
        f64::from(self.byte(addr::RETURN_DELAY_TIME)) * 2e-6
    }

    pub fn speaks_protocol_2(&self) -> bool {
        self.byte(addr::PROTOCOL_TYPE) == 2
    }

    /// RAM to its initial values, the goal to the present position (so torque on is no
    /// motion), the motor at rest: power-on and reboot.
    fn power_on(&mut self) {
        let factory = self.layout.factory();
        let ram = usize::from(EEPROM_END);
        self.table[ram..].copy_from_slice(&factory[ram..]);
        self.registered = None;
        let here = self.pos.round_ties_even();
        put(&mut self.table, addr::GOAL_POSITION, 4, here as i64);
        self.vel = 0.0;
        self.traj_pos = here;
        self.traj_vel = 0.0;
        self.table[usize::from(addr::BACKUP_READY)] = u8::from(self.backup.is_some());
        self.write_present(0.0);
    }

    pub fn reboot(&mut self) {
        self.power_on();
    }

    /// Factory Reset with option 0xFF (all), 0x01 (all but ID) or 0x02 (all but ID and Baud
    /// Rate); the servo then restarts.
    pub fn factory_reset(&mut self, option: u8) {
        let keep_id = self.id();
        let keep_baud = self.byte(addr::BAUD_RATE);
        let factory = self.layout.factory();
        let eeprom = usize::from(EEPROM_END);
        self.table[..eeprom].copy_from_slice(&factory[..eeprom]);
        if option != 0xFF {
            self.table[usize::from(addr::ID)] = keep_id;
        }
        if option == 0x02 {
            self.table[usize::from(addr::BAUD_RATE)] = keep_baud;
        }
        self.power_on();
    }

    pub fn raise_hw_error(&mut self, bits: u8) {
        let i = usize::from(addr::HARDWARE_ERROR_STATUS);
        self.table[i] |= bits;
        if bits & HW_OVERHEATING != 0 {
            self.table[usize::from(addr::PRESENT_TEMPERATURE)] = OVERHEAT_C;
        }
        if self.byte(addr::SHUTDOWN) & bits != 0 {
            self.table[usize::from(addr::TORQUE_ENABLE)] = 0;
        }
    }

    // -- access -----------------------------------------------------------------------------

    /// The table byte a write to byte `b` lands on: an Indirect Data byte's is the byte at
    /// its Indirect Address.
    fn target(&self, b: u16) -> u16 {
        match Layout::indirect_data(b) {
            Some(k) => get(&self.table, table::indirect_address_at(k), 2, false) as u16,
            None => b,
        }
    }

    /// Read: Access error for a range that leaves the table. Reserved bytes inside a range
    /// read 0 (as the e-Manual's tools read whole blocks).
    pub fn read(&self, address: u16, length: u16) -> Result<Vec<u8>, u8> {
        let mut out = Data::new();
        self.read_into(address, length, &mut out)?;
        Ok(out.into_vec())
    }

    /// `read`, appended to `out` (left as it was on an error).
    #[link_section = ".text.eica_servo"]
    pub fn read_into(&self, address: u16, length: u16, out: &mut Data) -> Result<(), u8> {
        let (from, to) = (
            usize::from(address),
            usize::from(address) + usize::from(length),
        );
        if to > TABLE_SIZE {
            return Err(se::ACCESS);
        }
        out.reserve(usize::from(length));
        let mut b = from;
        while b < to {
            match Layout::indirect_data(b as u16) {
                // Indirect Data bytes read their targets as they are resolved
                Some(k) => {
                    let at = get(&self.table, table::indirect_address_at(k), 2, false);
                    out.push(self.table.get(at as usize).copied().unwrap_or(0));
                    b += 1;
                }
                // a run of plain bytes, up to the next Indirect Data byte, read as it is
                None => {
                    let end = Layout::next_indirect_data(b).min(to);
                    out.extend_from_slice(&self.table[b..end]);
                    b = end;
                }
            }
        }
        Ok(())
    }

    /// The checks of a write of `data` at `address`, without writing; the resolved bytes.
    #[link_section = ".text.eica_servo"]
    pub fn check_write(&self, address: u16, data: &[u8]) -> Result<Writes, u8> {
        if usize::from(address) + data.len() > TABLE_SIZE {
            return Err(se::ACCESS);
        }
        if data.is_empty() {
            return Err(se::DATA_LENGTH);
        }
        let writes: Writes = (address..)
            .zip(data)
            .map(|(b, &v)| (self.target(b), v))
            .collect();
        self.validate(&writes)?;
        Ok(writes)
    }

    /// Every register written must be defined, written whole, writable now and in range.
    #[link_section = ".text.eica_servo"]
    fn validate(&self, writes: &[(u16, u8)]) -> Result<(), u8> {
        let after = After::new(&self.table, writes);
        let scratch = |a: u16, size: u8, signed: bool| after.get(a, size, signed);
        let touched = self.registers_written(&after)?;
        let lay = &self.layout;
        for &i in &touched {
            let r = &lay.regs[usize::from(i)];
            if r.access == Access::R {
                return Err(se::ACCESS);
            }
            if r.addr < EEPROM_END && self.torque_on() {
                return Err(se::ACCESS);
            }
        }
        for &i in &touched {
            let r = &lay.regs[usize::from(i)];
            let v = scratch(r.addr, r.size, r.signed);
            let ok = match r.range {
                Range::Any => true,
                Range::Span(lo, hi) => (lo..=hi).contains(&v),
                Range::OneOf(values) => values.contains(&v),
                Range::Watchdog => (0..=127).contains(&v),
                Range::PlusMinus(limit_at) => {
                    let lim = scratch(limit_at, lay.reg_at(limit_at).map_or(4, |l| l.size), false);
                    if !(-lim..=lim).contains(&v) {
                        return Err(se::DATA_LIMIT);
                    }
                    true
                }
                Range::GoalPosition => {
                    if self.byte(addr::BUS_WATCHDOG) == 0xFF {
                        return Err(se::DATA_RANGE); // the watchdog tripped: goals refused
                    }
                    let mode = scratch(addr::OPERATING_MODE, 1, false);
                    if mode == 3 {
                        let lo = scratch(addr::MIN_POSITION_LIMIT, 4, false);
                        let hi = scratch(addr::MAX_POSITION_LIMIT, 4, false);
                        if !(lo..=hi).contains(&v) {
                            return Err(se::DATA_LIMIT);
                        }
                        true
                    } else {
                        (-1_048_575..=1_048_575).contains(&v)
                    }
                }
            };
            if !ok {
                return Err(se::DATA_RANGE);
            }
        }
        if touched
            .iter()
            .any(|&i| lay.regs[usize::from(i)].addr == addr::TORQUE_ENABLE)
            && scratch(addr::TORQUE_ENABLE, 1, false) == 1
            && self.hw_error() != 0
        {
            return Err(se::RESULT_FAIL); // no torque until a reboot clears the error
        }
        Ok(())
    }

    /// The registers that `writes` land in (indices into the layout's `regs`), each written
    /// whole: Access for a reserved byte, then Data Length for a register written in part.
    #[link_section = ".text.eica_servo"]
    fn registers_written(&self, after: &After<'_>) -> Result<Touched, u8> {
        let (lay, writes) = (&self.layout, after.writes);
        // One whole register, its bytes in order (every goal write): the per-byte search
        // below would find just it.
        if after.run {
            if let Some(&i) = lay.owner.get(usize::from(after.lo)) {
                let whole = lay
                    .regs
                    .get(usize::from(i))
                    .is_some_and(|r| r.addr == after.lo && usize::from(r.size) == writes.len());
                if whole {
                    return Ok(smallvec![i]);
                }
            }
        }
        let mut touched = Touched::new();
        for &(b, _) in writes {
            let owner = *lay.owner.get(usize::from(b)).ok_or(se::ACCESS)?;
            if owner == u16::MAX {
                return Err(se::ACCESS); // a reserved address
            }
            if !touched.contains(&owner) {
                touched.push(owner);
            }
        }
        for &i in &touched {
            let r = &lay.regs[usize::from(i)];
            let whole =
                (r.addr..r.addr + u16::from(r.size)).all(|b| writes.iter().any(|w| w.0 == b));
            if !whole {
                return Err(se::DATA_LENGTH);
            }
        }
        Ok(touched)
    }

    /// Apply resolved bytes (checked by `check_write`).
    pub fn apply(&mut self, writes: &[(u16, u8)]) {
        let torque_was = self.torque_on();
        for &(b, v) in writes {
            self.table[usize::from(b)] = v;
        }
        if !torque_was && self.torque_on() {
            // the profile starts from where the joint is
            self.traj_pos = self.pos;
            self.traj_vel = 0.0;
        }
    }

    /// Check and apply a write: the status error number (0: done).
    #[link_section = ".text.eica_servo"]
    pub fn write(&mut self, address: u16, data: &[u8]) -> u8 {
        match self.check_write(address, data) {
            Ok(w) => {
                self.apply(&w);
                0
            }
            Err(e) => e,
        }
    }

    pub fn reg_write(&mut self, address: u16, data: &[u8]) -> u8 {
        match self.check_write(address, data) {
            Ok(w) => {
                self.registered = Some(w);
                self.table[usize::from(addr::REGISTERED_INSTRUCTION)] = 1;
                0
            }
            Err(e) => e,
        }
    }

    /// Action: the registered write (checked again: the table may have changed since).
    pub fn action(&mut self) -> u8 {
        let Some(w) = self.registered.take() else {
            return se::INSTRUCTION;
        };
        self.table[usize::from(addr::REGISTERED_INSTRUCTION)] = 0;
        match self.validate(&w) {
            Ok(()) => {
                self.apply(&w);
                0
            }
            Err(e) => e,
        }
    }

    /// Clear (0x10) with its parameters: 0x01 'D' 'X' 'L' '"' resets a multi-turn Present
    /// Position to within one turn; only while stopped (else Result Fail).
    pub fn clear(&mut self, params: &[u8]) -> u8 {
        if params.len() != 5 {
            return se::DATA_LENGTH;
        }
        if params[0] != 0x01 || params[1..] != CLEAR_KEY {
            return se::DATA_RANGE;
        }
        if self.byte(addr::MOVING) != 0 {
            return se::RESULT_FAIL;
        }
        let turns = (self.pos / COUNTS_PER_REV).floor() * COUNTS_PER_REV;
        self.pos -= turns;
        self.traj_pos -= turns;
        let goal = self.reg(addr::GOAL_POSITION) as f64 - turns;
        put(&mut self.table, addr::GOAL_POSITION, 4, goal as i64);
        self.write_present(self.vel);
        0
    }

    /// Control Table Backup (0x20): 0x01 'CTRL' stores the EEPROM area and the RAM gains,
    /// 0x02 'CTRL' restores them; torque must be off (else Access).
    pub fn backup(&mut self, params: &[u8]) -> u8 {
        if params.len() != 5 {
            return se::DATA_LENGTH;
        }
        if params[1..] != CTRL || !(1..=2).contains(&params[0]) {
            return se::DATA_RANGE;
        }
        if self.torque_on() {
            return se::ACCESS;
        }
        if params[0] == 1 {
            self.backup = Some(self.table.clone());
            self.table[usize::from(addr::BACKUP_READY)] = 1;
            return 0;
        }
        let Some(saved) = self.backup.clone() else {
            return se::RESULT_FAIL;
        };
        let eeprom = usize::from(EEPROM_END);
        self.table[..eeprom].copy_from_slice(&saved[..eeprom]);
        let gains = 76usize..92; // Velocity I Gain .. Feedforward 1st Gain
        self.table[gains.clone()].copy_from_slice(&saved[gains]);
        0
    }

    // -- motion -----------------------------------------------------------------------------

    /// One step of `dt` seconds; `k` = the lag's gain for `dt` (see `gain`).
    #[link_section = ".text.eica_servo"]
    pub fn step(&mut self, dt: f64, k: f64) {
        let mode = self.byte(addr::OPERATING_MODE);
        if !self.torque_on() {
            self.traj_pos = self.pos;
            self.traj_vel = 0.0;
            self.vel = 0.0;
            self.write_present(0.0);
            return;
        }
        let vmax = self.u32_at(addr::VELOCITY_LIMIT) as f64 * COUNTS_S_PER_VELOCITY_UNIT;
        let pv = self.u32_at(addr::PROFILE_VELOCITY) as f64 * COUNTS_S_PER_VELOCITY_UNIT;
        let pa = self.u32_at(addr::PROFILE_ACCELERATION) as f64 * COUNTS_S2_PER_ACCEL_UNIT;
        match mode {
            3..=5 => {
                let mut g = self.i32_at(addr::GOAL_POSITION) as f64;
                if mode == 3 {
                    // max then min, as the control table's limits are applied
                    g = g.max(self.u32_at(addr::MIN_POSITION_LIMIT) as f64);
                    g = g.min(self.u32_at(addr::MAX_POSITION_LIMIT) as f64);
                }
                self.profile(g, pv, pa, dt);
                let mut v = (self.traj_pos - self.pos) * k;
                if v < -vmax {
                    v = -vmax;
                }
                if v > vmax {
                    v = vmax;
                }
                self.pos += v * dt;
                self.vel = v;
            }
            1 => {
                // velocity control: the profile's acceleration limit, then the velocity limit
                let goal = (self.i32_at(addr::GOAL_VELOCITY) as f64 * COUNTS_S_PER_VELOCITY_UNIT)
                    .clamp(-vmax, vmax);
                let dv = goal - self.traj_vel;
                let step = if pa > 0.0 {
                    dv.clamp(-pa * dt, pa * dt)
                } else {
                    dv
                };
                self.traj_vel += step;
                self.vel = self.traj_vel;
                self.pos += self.vel * dt;
                self.traj_pos = self.pos;
            }
            _ => {
                // current and PWM control: no load model, the joint holds still
                self.vel = 0.0;
                self.traj_pos = self.pos;
            }
        }
        self.write_present(self.vel);
    }

    /// The velocity-based profile: trajectory toward `g`, speed <= `pv`, acceleration
    /// <= `pa` (0: unbounded; Profile Velocity 0 is a step to the goal).
    fn profile(&mut self, g: f64, pv: f64, pa: f64, dt: f64) {
        if pv <= 0.0 {
            self.traj_pos = g;
            self.traj_vel = 0.0;
            return;
        }
        let rest = g - self.traj_pos;
        let dir = rest.signum();
        // fastest speed that can still stop at the goal
        let mut want = pv;
        if pa > 0.0 {
            want = want.min((2.0 * pa * rest.abs()).sqrt());
        }
        let want = dir * want;
        let dv = want - self.traj_vel;
        self.traj_vel += if pa > 0.0 {
            dv.clamp(-pa * dt, pa * dt)
        } else {
            dv
        };
        let next = self.traj_pos + self.traj_vel * dt;
        if (g - next) * dir <= 0.0 {
            self.traj_pos = g; // arrived (or would pass it)
            self.traj_vel = 0.0;
        } else {
            self.traj_pos = next;
        }
    }

    /// The lag's exact discretisation for `dt`: `-expm1(-dt/tau)/dt`.
    pub fn gain(&self, dt: f64) -> f64 {
        -(-dt / self.tau_s).exp_m1() / dt
    }

    #[link_section = ".text.eica_servo"]
    fn write_present(&mut self, v: f64) {
        let units = (v * VELOCITY_UNITS_PER_COUNT_S).round_ties_even();
        let present = self.pos.round_ties_even();
        let t = &mut self.table;
        put(t, addr::PRESENT_VELOCITY, 4, units as i64);
        put(t, addr::PRESENT_POSITION, 4, present as i64);
        put(
            t,
            addr::VELOCITY_TRAJECTORY,
            4,
            (self.traj_vel * VELOCITY_UNITS_PER_COUNT_S).round_ties_even() as i64,
        );
        put(
            t,
            addr::POSITION_TRAJECTORY,
            4,
            self.traj_pos.round_ties_even() as i64,
        );
        let threshold = get(t, addr::MOVING_THRESHOLD, 4, false) as f64;
        let moving = units.abs() > threshold;
        t[usize::from(addr::MOVING)] = u8::from(moving);
        let goal = get(t, addr::GOAL_POSITION, 4, true) as f64;
        let pv = get(t, addr::PROFILE_VELOCITY, 4, false);
        let pa = get(t, addr::PROFILE_ACCELERATION, 4, false);
        let ongoing = self.traj_pos != goal && t[usize::from(addr::TORQUE_ENABLE)] == 1;
        let kind: u8 = match (pv, pa) {
            (0, _) => 0b00,
            (_, 0) => 0b01,
            _ => 0b11,
        };
        let in_position = (goal - self.pos).abs() <= IN_POSITION_COUNTS;
        t[usize::from(addr::MOVING_STATUS)] =
            u8::from(in_position) | u8::from(ongoing) << 1 | kind << 4;
        let limit = get(t, addr::VELOCITY_LIMIT, 4, false) as f64;
        let pwm_limit = get(t, addr::PWM_LIMIT, 2, false) as f64;
        let pwm = if limit > 0.0 {
            (pwm_limit * units / limit).clamp(-pwm_limit, pwm_limit)
        } else {
            0.0
        };
        put(t, addr::PRESENT_PWM, 2, pwm.round_ties_even() as i64);
        put(t, addr::PRESENT_CURRENT, 2, 0);
        put(t, addr::PRESENT_INPUT_VOLTAGE, 2, SUPPLY_DECIVOLT);
        if t[usize::from(addr::HARDWARE_ERROR_STATUS)] & HW_OVERHEATING == 0 {
            t[usize::from(addr::PRESENT_TEMPERATURE)] = AMBIENT_C;
        }
    }

    /// The Realtime Tick register from the bus time (ms, modulo 32,768).
    pub fn set_tick(&mut self, t: f64) {
        let ms = (t * 1000.0).floor().max(0.0) as u64 % 32768;
        put(&mut self.table, addr::REALTIME_TICK, 2, ms as i64);
    }

    /// The Bus Watchdog (20 ms units): past it with no instruction, the servo stops where it
    /// is and refuses goals until the register is written 0.
    pub fn watch(&mut self, t: f64) {
        let wd = self.byte(addr::BUS_WATCHDOG);
        if wd == 0 || wd == 0xFF || !self.torque_on() {
            return;
        }
        if t - self.last_instruction_t > f64::from(wd) * 0.020 {
            self.table[usize::from(addr::BUS_WATCHDOG)] = 0xFF;
            let here = self.pos.round_ties_even();
            put(&mut self.table, addr::GOAL_POSITION, 4, here as i64);
            self.traj_pos = here;
            self.traj_vel = 0.0;
        }
    }

    /// Motor state as a fault injector or a test needs it.
    pub fn table_bytes(&self) -> &[u8] {
        &self.table
    }
}

/// The table `table` as it would read after `writes` (byte address, value; the last write
/// of a byte wins), register by register, without copying it.
struct After<'a> {
    table: &'a [u8],
    writes: &'a [(u16, u8)],
    /// The lowest and highest bytes written.
    lo: u16,
    hi: u16,
    /// The writes are the bytes `lo..=hi` in order, each once (a write that reaches no
    /// Indirect Data): byte `b`'s value is at `b - lo`.
    run: bool,
}

impl<'a> After<'a> {
    /// `writes` not empty.
    fn new(table: &'a [u8], writes: &'a [(u16, u8)]) -> Self {
        let (lo, hi) = writes
            .iter()
            .fold((u16::MAX, 0), |(lo, hi), w| (lo.min(w.0), hi.max(w.0)));
        let run = writes.iter().zip(lo..).all(|(w, b)| w.0 == b);
        After {
            table,
            writes,
            lo,
            hi,
            run,
        }
    }

    fn byte(&self, b: u16) -> u8 {
        if b < self.lo || b > self.hi {
            self.table[usize::from(b)]
        } else if self.run {
            self.writes[usize::from(b - self.lo)].1
        } else {
            self.writes
                .iter()
                .rev()
                .find(|w| w.0 == b)
                .map_or(self.table[usize::from(b)], |w| w.1)
        }
    }

    /// `get` of the table after the writes.
    fn get(&self, addr: u16, size: u8, signed: bool) -> i64 {
        if addr > self.hi || addr + u16::from(size) <= self.lo {
            return get(self.table, addr, size, signed); // a register outside the bytes written
        }
        let n = usize::from(size.min(8));
        if usize::from(addr) + n > self.table.len() {
            return 0;
        }
        let mut buf = [0u8; 8];
        for (k, slot) in buf.iter_mut().enumerate().take(n) {
            *slot = self.byte(addr + k as u16);
        }
        get(&buf, 0, n as u8, signed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamixel::table::{Layout, XM430_W350};

    fn servo() -> Servo {
        Servo::new(
            &ServoSpec::test(1, 1024, 3072),
            Arc::new(Layout::new(XM430_W350)),
        )
    }

    #[test]
    fn the_motion_step_reads_its_registers_as_the_layout_defines_them() {
        for model in [table::XM430_W350, table::XM540_W270] {
            let l = Layout::new(model);
            for (a, signed) in [
                (addr::VELOCITY_LIMIT, false),
                (addr::PROFILE_VELOCITY, false),
                (addr::PROFILE_ACCELERATION, false),
                (addr::GOAL_POSITION, true),
                (addr::MIN_POSITION_LIMIT, false),
                (addr::MAX_POSITION_LIMIT, false),
                (addr::GOAL_VELOCITY, true),
            ] {
                let r = l.reg_at(a).unwrap();
                assert_eq!((r.size, r.signed), (4, signed), "{}", r.name);
            }
        }
    }

    #[test]
    fn the_issue_s_refusals() {
        let mut s = servo();
        assert_eq!(s.write(addr::LED, &[7]), se::DATA_RANGE);
        assert_eq!(s.write(addr::TORQUE_ENABLE, &[2]), se::DATA_RANGE);
        assert_eq!(s.write(addr::GOAL_POSITION, &[0, 0]), se::DATA_LENGTH);
        assert_eq!(
            s.write(addr::VELOCITY_LIMIT, &5000i32.to_le_bytes()),
            se::DATA_RANGE
        );
        assert_eq!(
            s.write(addr::GOAL_POSITION, &4000i32.to_le_bytes()),
            se::DATA_LIMIT
        );
        assert_eq!(s.write(addr::PRESENT_POSITION, &[0, 0, 0, 0]), se::ACCESS);
        assert_eq!(s.write(14, &[0]), se::ACCESS);
        assert_eq!(s.write(addr::TORQUE_ENABLE, &[1]), 0);
        assert_eq!(s.write(addr::ID, &[3]), se::ACCESS); // EEPROM, torque on
    }

    #[test]
    fn moves_to_the_goal_and_reports_moving() {
        let mut s = servo();
        assert_eq!(s.write(addr::TORQUE_ENABLE, &[1]), 0);
        assert_eq!(s.write(addr::GOAL_POSITION, &2500i32.to_le_bytes()), 0);
        let k = s.gain(0.005);
        s.step(0.005, k);
        assert_eq!(s.reg(addr::MOVING), 1);
        for _ in 0..400 {
            s.step(0.005, k);
        }
        assert_eq!(s.reg(addr::PRESENT_POSITION), 2500);
        assert_eq!(s.reg(addr::MOVING), 0);
        assert_eq!(s.reg(addr::MOVING_STATUS) & 1, 1);
    }

    #[test]
    fn profile_velocity_bounds_the_trajectory() {
        let mut s = servo();
        s.write(addr::PROFILE_VELOCITY, &10i32.to_le_bytes());
        s.write(addr::TORQUE_ENABLE, &[1]);
        s.write(addr::GOAL_POSITION, &3000i32.to_le_bytes());
        let k = s.gain(0.005);
        for _ in 0..200 {
            s.step(0.005, k);
        }
        // 10 units = 156 counts/s for 1 s, behind by the lag
        let p = s.reg(addr::PRESENT_POSITION);
        assert!((2048 + 120..2048 + 160).contains(&p), "{p}");
    }

    #[test]
    fn reboot_restores_ram() {
        let mut s = servo();
        s.write(addr::LED, &[1]);
        s.write(addr::PROFILE_VELOCITY, &100i32.to_le_bytes());
        s.reboot();
        assert_eq!((s.reg(addr::LED), s.reg(addr::PROFILE_VELOCITY)), (0, 0));
        assert_eq!(s.reg(addr::VELOCITY_LIMIT), 196); // EEPROM kept
    }

    #[test]
    fn bus_watchdog_stops_and_refuses_goals() {
        let mut s = servo();
        s.write(addr::TORQUE_ENABLE, &[1]);
        assert_eq!(s.write(addr::BUS_WATCHDOG, &[5]), 0); // 100 ms
        s.last_instruction_t = 0.0;
        s.watch(0.05);
        assert_eq!(s.reg(addr::BUS_WATCHDOG), 5);
        s.watch(0.2);
        assert_eq!(s.reg(addr::BUS_WATCHDOG), 0xFF);
        assert_eq!(
            s.write(addr::GOAL_POSITION, &2100i32.to_le_bytes()),
            se::DATA_RANGE
        );
        assert_eq!(s.write(addr::BUS_WATCHDOG, &[0]), 0);
        assert_eq!(s.write(addr::GOAL_POSITION, &2100i32.to_le_bytes()), 0);
    }

    /// `read` byte by byte: an Indirect Data byte is the byte at its Indirect Address.
    fn read_oracle(s: &Servo, address: u16, length: u16) -> Result<Vec<u8>, u8> {
        let to = usize::from(address) + usize::from(length);
        if to > TABLE_SIZE {
            return Err(se::ACCESS);
        }
        Ok((usize::from(address)..to)
            .map(|b| match Layout::indirect_data(b as u16) {
                Some(k) => {
                    let at = get(&s.table, table::indirect_address_at(k), 2, false) as usize;
                    s.table.get(at).copied().unwrap_or(0)
                }
                None => s.table[b],
            })
            .collect())
    }

    proptest::proptest! {
        #[test]
        fn a_read_is_its_bytes_read_one_by_one(address in 0u16..700, length in 0u16..700, targets in proptest::collection::vec((1u16..=56, 64u16..662), 0..8)) {
            let mut s = servo();
            s.write(addr::LED, &[1]);
            for (k, at) in targets {
                proptest::prop_assert_eq!(s.write(table::indirect_address_at(k), &at.to_le_bytes()), 0);
            }
            proptest::prop_assert_eq!(s.read(address, length), read_oracle(&s, address, length));
        }

        #[test]
        fn a_register_is_checked_the_same_in_either_byte_order(
            reg in 0usize..1000,
            value in proptest::prelude::any::<i64>(),
            mode in proptest::sample::select(table::MODES),
            torque in proptest::prelude::any::<bool>(),
        ) {
            // in address order a write of one whole register takes the short path; reversed,
            // the general one
            let mut s = servo();
            proptest::prop_assert_eq!(s.write(addr::OPERATING_MODE, &[mode as u8]), 0);
            if torque {
                proptest::prop_assert_eq!(s.write(addr::TORQUE_ENABLE, &[1]), 0);
            }
            let r = s.layout.regs[reg % s.layout.regs.len()];
            let data = &value.to_le_bytes()[..usize::from(r.size)];
            let forward: Writes = (r.addr..).zip(data).map(|(b, &x)| (b, x)).collect();
            let mut back = forward.clone();
            back.reverse();
            proptest::prop_assert_eq!(s.validate(&forward), s.validate(&back), "{}", r.name);
        }
    }

    #[test]
    fn every_register_written_whole_is_checked_as_the_general_path_checks_it() {
        for model in [table::XM430_W350, table::XM540_W270] {
            let layout = Arc::new(Layout::new(model));
            for torque in [false, true] {
                let mut s = Servo::new(&ServoSpec::test(1, 1024, 3072), layout.clone());
                if torque {
                    s.write(addr::TORQUE_ENABLE, &[1]);
                }
                for r in &layout.regs {
                    for v in [
                        0i64,
                        1,
                        2,
                        7,
                        100,
                        1023,
                        2000,
                        4000,
                        5000,
                        -1,
                        -300,
                        1 << 20,
                    ] {
                        let data = &v.to_le_bytes()[..usize::from(r.size)];
                        let forward: Writes = (r.addr..).zip(data).map(|(b, &x)| (b, x)).collect();
                        let mut back = forward.clone();
                        back.reverse();
                        assert_eq!(s.validate(&forward), s.validate(&back), "{} = {v}", r.name);
                    }
                }
            }
        }
    }

    #[test]
    fn indirect_data_reads_and_writes_its_target() {
        let mut s = servo();
        assert_eq!(
            s.write(table::indirect_address_at(1), &addr::LED.to_le_bytes()),
            0
        );
        assert_eq!(s.write(addr::INDIRECT_DATA_1, &[1]), 0);
        assert_eq!(s.reg(addr::LED), 1);
        assert_eq!(s.read(addr::INDIRECT_DATA_1, 1), Ok(vec![1]));
        assert_eq!(s.write(addr::INDIRECT_DATA_1, &[9]), se::DATA_RANGE);
    }
}
