//! The control table of the Dynamixel XM430-W350 (model 1020) and XM540-W270 (model 1120),
//! Protocol 2.0 firmware, as the ROBOTIS e-Manual lists it: every register with its address,
//! size, access, initial value and range. Registers below 64 are EEPROM (writable only with
//! torque off); 64 and up are RAM (back to their initial values at a reboot).

/// Size of the simulated table: the last register is Indirect Data 56 at 661.
pub const TABLE_SIZE: usize = 662;
/// Indirect Data bytes in each of the two banks (Indirect Data 1-28 and 29-56).
const INDIRECT_BANK: u16 = 28;
pub const EEPROM_END: u16 = 64;

pub const XM430_W350: u16 = 1020;
pub const XM540_W270: u16 = 1120;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    R,
    RW,
}

/// How a register's value is bounded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// Any value of its size (read-only registers).
    Any,
    /// `min..=max`, else Data Range.
    Span(i64, i64),
    /// One of these values, else Data Range.
    OneOf(&'static [i64]),
    /// ± the value of the (unsigned) register at this address, else Data Limit.
    PlusMinus(u16),
    /// Goal Position: the position limits in Position Control Mode, ±1,048,575 in the
    /// multi-turn modes (Data Limit past the limits, Data Range past the multi-turn span).
    GoalPosition,
    /// Bus Watchdog: 0..=127 (255 is what the servo itself writes when it trips).
    Watchdog,
}

#[derive(Clone, Copy, Debug)]
pub struct Reg {
    pub addr: u16,
    pub size: u8,
    pub name: &'static str,
    pub access: Access,
    pub signed: bool,
    /// Factory value (RAM: the value after power-on or reboot).
    pub init: i64,
    pub range: Range,
}

const fn reg(
    addr: u16,
    size: u8,
    name: &'static str,
    access: Access,
    init: i64,
    range: Range,
) -> Reg {
    Reg {
        addr,
        size,
        name,
        access,
        signed: false,
        init,
        range,
    }
}

/// `r`, signed (two's complement).
const fn signed(r: Reg) -> Reg {
    Reg { signed: true, ..r }
}

use Access::{R, RW};
use Range::{Any, OneOf, PlusMinus, Span};

pub mod addr {
    pub const MODEL_NUMBER: u16 = 0;
    pub const MODEL_INFORMATION: u16 = 2;
    pub const FIRMWARE_VERSION: u16 = 6;
    pub const ID: u16 = 7;
    pub const BAUD_RATE: u16 = 8;
    pub const RETURN_DELAY_TIME: u16 = 9;
    pub const DRIVE_MODE: u16 = 10;
    pub const OPERATING_MODE: u16 = 11;
    pub const SECONDARY_ID: u16 = 12;
    pub const PROTOCOL_TYPE: u16 = 13;
    pub const HOMING_OFFSET: u16 = 20;
    pub const MOVING_THRESHOLD: u16 = 24;
    pub const TEMPERATURE_LIMIT: u16 = 31;
    pub const MAX_VOLTAGE_LIMIT: u16 = 32;
    pub const MIN_VOLTAGE_LIMIT: u16 = 34;
    pub const PWM_LIMIT: u16 = 36;
    pub const CURRENT_LIMIT: u16 = 38;
    pub const VELOCITY_LIMIT: u16 = 44;
    pub const MAX_POSITION_LIMIT: u16 = 48;
    pub const MIN_POSITION_LIMIT: u16 = 52;
    pub const STARTUP_CONFIGURATION: u16 = 60;
    pub const SHUTDOWN: u16 = 63;
    pub const TORQUE_ENABLE: u16 = 64;
    pub const LED: u16 = 65;
    pub const STATUS_RETURN_LEVEL: u16 = 68;
    pub const REGISTERED_INSTRUCTION: u16 = 69;
    pub const HARDWARE_ERROR_STATUS: u16 = 70;
    pub const BUS_WATCHDOG: u16 = 98;
    pub const GOAL_PWM: u16 = 100;
    pub const GOAL_CURRENT: u16 = 102;
    pub const GOAL_VELOCITY: u16 = 104;
    pub const PROFILE_ACCELERATION: u16 = 108;
    pub const PROFILE_VELOCITY: u16 = 112;
    pub const GOAL_POSITION: u16 = 116;
    pub const REALTIME_TICK: u16 = 120;
    pub const MOVING: u16 = 122;
    pub const MOVING_STATUS: u16 = 123;
    pub const PRESENT_PWM: u16 = 124;
    pub const PRESENT_CURRENT: u16 = 126;
    pub const PRESENT_VELOCITY: u16 = 128;
    pub const PRESENT_POSITION: u16 = 132;
    pub const VELOCITY_TRAJECTORY: u16 = 136;
    pub const POSITION_TRAJECTORY: u16 = 140;
    pub const PRESENT_INPUT_VOLTAGE: u16 = 144;
    pub const PRESENT_TEMPERATURE: u16 = 146;
    pub const BACKUP_READY: u16 = 147;
    pub const INDIRECT_ADDRESS_1: u16 = 168;
    pub const INDIRECT_DATA_1: u16 = 224;
    pub const INDIRECT_ADDRESS_29: u16 = 578;
    pub const INDIRECT_DATA_29: u16 = 634;
}

/// Firmware version the simulated servos report.
pub const FIRMWARE_VERSION: i64 = 48;
/// Operating modes: current, velocity, position, extended position, current-based
/// position, PWM.
pub const MODES: &[i64] = &[0, 1, 3, 4, 5, 16];

/// The registers common to both models (in address order), with XM430-W350 values; see
/// [`registers`] for the per-model ones.
const COMMON: &[Reg] = &[
    reg(0, 2, "Model Number", R, 1020, Any),
    reg(2, 4, "Model Information", R, 0, Any),
    reg(6, 1, "Firmware Version", R, FIRMWARE_VERSION, Any),
    reg(7, 1, "ID", RW, 1, Span(0, 252)),
    reg(8, 1, "Baud Rate", RW, 1, OneOf(&[0, 1, 2, 3, 4, 5, 6, 7])),
    reg(9, 1, "Return Delay Time", RW, 250, Span(0, 254)),
    reg(
        10,
        1,
        "Drive Mode",
        RW,
        0,
        OneOf(&[0, 1, 4, 5, 8, 9, 12, 13]),
    ),
    reg(11, 1, "Operating Mode", RW, 3, OneOf(MODES)),
    reg(12, 1, "Secondary(Shadow) ID", RW, 255, Span(0, 255)),
    reg(13, 1, "Protocol Type", RW, 2, OneOf(&[1, 2])),
    signed(reg(
        20,
        4,
        "Homing Offset",
        RW,
        0,
        Span(-1_044_479, 1_044_479),
    )),
    reg(24, 4, "Moving Threshold", RW, 10, Span(0, 1023)),
    reg(31, 1, "Temperature Limit", RW, 80, Span(0, 100)),
    reg(32, 2, "Max Voltage Limit", RW, 160, Span(95, 160)),
    reg(34, 2, "Min Voltage Limit", RW, 95, Span(95, 160)),
    reg(36, 2, "PWM Limit", RW, 885, Span(0, 885)),
    reg(38, 2, "Current Limit", RW, 1193, Span(0, 1193)),
    reg(44, 4, "Velocity Limit", RW, 200, Span(0, 1023)),
    reg(48, 4, "Max Position Limit", RW, 4095, Span(0, 4095)),
    reg(52, 4, "Min Position Limit", RW, 0, Span(0, 4095)),
    reg(60, 1, "Startup Configuration", RW, 0, Span(0, 3)),
    reg(63, 1, "Shutdown", RW, 52, Span(0, 255)),
    reg(64, 1, "Torque Enable", RW, 0, Span(0, 1)),
    reg(65, 1, "LED", RW, 0, Span(0, 1)),
    reg(68, 1, "Status Return Level", RW, 2, Span(0, 2)),
    reg(69, 1, "Registered Instruction", R, 0, Any),
    reg(70, 1, "Hardware Error Status", R, 0, Any),
    reg(76, 2, "Velocity I Gain", RW, 1920, Span(0, 16383)),
    reg(78, 2, "Velocity P Gain", RW, 100, Span(0, 16383)),
    reg(80, 2, "Position D Gain", RW, 0, Span(0, 16383)),
    reg(82, 2, "Position I Gain", RW, 0, Span(0, 16383)),
    reg(84, 2, "Position P Gain", RW, 800, Span(0, 16383)),
    reg(88, 2, "Feedforward 2nd Gain", RW, 0, Span(0, 16383)),
    reg(90, 2, "Feedforward 1st Gain", RW, 0, Span(0, 16383)),
    reg(98, 1, "Bus Watchdog", RW, 0, Range::Watchdog),
    signed(reg(100, 2, "Goal PWM", RW, 0, PlusMinus(36))),
    signed(reg(102, 2, "Goal Current", RW, 0, PlusMinus(38))),
    signed(reg(104, 4, "Goal Velocity", RW, 0, PlusMinus(44))),
    reg(108, 4, "Profile Acceleration", RW, 0, Span(0, 32767)),
    reg(112, 4, "Profile Velocity", RW, 0, Span(0, 32767)),
    signed(reg(116, 4, "Goal Position", RW, 0, Range::GoalPosition)),
    reg(120, 2, "Realtime Tick", R, 0, Any),
    reg(122, 1, "Moving", R, 0, Any),
    reg(123, 1, "Moving Status", R, 0, Any),
    signed(reg(124, 2, "Present PWM", R, 0, Any)),
    signed(reg(126, 2, "Present Current", R, 0, Any)),
    signed(reg(128, 4, "Present Velocity", R, 0, Any)),
    signed(reg(132, 4, "Present Position", R, 0, Any)),
    signed(reg(136, 4, "Velocity Trajectory", R, 0, Any)),
    signed(reg(140, 4, "Position Trajectory", R, 0, Any)),
    reg(144, 2, "Present Input Voltage", R, 0, Any),
    reg(146, 1, "Present Temperature", R, 0, Any),
    reg(147, 1, "Backup Ready", R, 0, Any),
];

/// XM540 only: External Port Mode 1-3 (EEPROM) and External Port Data 1-3 (RAM).
const XM540_EXTRA: &[Reg] = &[
    reg(56, 1, "External Port Mode 1", RW, 3, Span(0, 3)),
    reg(57, 1, "External Port Mode 2", RW, 3, Span(0, 3)),
    reg(58, 1, "External Port Mode 3", RW, 3, Span(0, 3)),
    reg(152, 2, "External Port Data 1", RW, 0, Span(0, 4095)),
    reg(154, 2, "External Port Data 2", RW, 0, Span(0, 4095)),
    reg(156, 2, "External Port Data 3", RW, 0, Span(0, 4095)),
];

/// Indirect Address k (1..=56): where Indirect Data k reads and writes.
pub fn indirect_address_at(k: u16) -> u16 {
    if k <= 28 {
        addr::INDIRECT_ADDRESS_1 + 2 * (k - 1)
    } else {
        addr::INDIRECT_ADDRESS_29 + 2 * (k - 29)
    }
}

/// Indirect Data k (1..=56).
pub fn indirect_data_at(k: u16) -> u16 {
    if k <= 28 {
        addr::INDIRECT_DATA_1 + (k - 1)
    } else {
        addr::INDIRECT_DATA_29 + (k - 29)
    }
}

/// The registers of `model_number`'s table, sorted by address. An unknown model number gets
/// the XM430-W350 table with that number in Model Number.
pub fn registers(model_number: u16) -> Vec<Reg> {
    let mut regs: Vec<Reg> = COMMON.to_vec();
    regs[0].init = i64::from(model_number);
    if model_number == XM540_W270 {
        regs.extend_from_slice(XM540_EXTRA);
        for r in regs.iter_mut() {
            match r.addr {
                addr::CURRENT_LIMIT => {
                    r.init = 2047;
                    r.range = Span(0, 2047);
                }
                addr::VELOCITY_LIMIT => r.init = 128,
                _ => {}
            }
        }
    }
    for k in 1..=56u16 {
        regs.push(reg(
            indirect_address_at(k),
            2,
            "Indirect Address",
            RW,
            i64::from(indirect_data_at(k)),
            Span(64, TABLE_SIZE as i64 - 1),
        ));
        regs.push(reg(indirect_data_at(k), 1, "Indirect Data", RW, 0, Any));
    }
    regs.sort_by_key(|r| r.addr);
    regs
}

/// A model's table layout: its registers and, per byte, the register that holds it.
#[derive(Clone, Debug)]
pub struct Layout {
    pub model_number: u16,
    pub regs: Vec<Reg>,
    /// Per table byte, the index into `regs` of its register (`u16::MAX`: undefined byte).
    pub owner: Vec<u16>,
}

impl Layout {
    pub fn new(model_number: u16) -> Self {
        let regs = registers(model_number);
        let mut owner = vec![u16::MAX; TABLE_SIZE];
        for (i, r) in regs.iter().enumerate() {
            for b in r.addr..r.addr + u16::from(r.size) {
                owner[usize::from(b)] = i as u16;
            }
        }
        Layout {
            model_number,
            regs,
            owner,
        }
    }

    /// The register at exactly `addr`.
    pub fn reg_at(&self, addr: u16) -> Option<&Reg> {
        let i = *self.owner.get(usize::from(addr))?;
        self.regs.get(usize::from(i)).filter(|r| r.addr == addr)
    }

    /// Whether byte `b` is an Indirect Data byte, and if so its number k.
    pub fn indirect_data(b: u16) -> Option<u16> {
        let (first, second) = (addr::INDIRECT_DATA_1, addr::INDIRECT_DATA_29);
        if (first..first + INDIRECT_BANK).contains(&b) {
            Some(b - first + 1)
        } else if (second..second + INDIRECT_BANK).contains(&b) {
            Some(b - second + 29)
        } else {
            None
        }
    }

    /// The first Indirect Data byte at or after byte `b` (`TABLE_SIZE` if none).
    pub fn next_indirect_data(b: usize) -> usize {
        let bank = usize::from(INDIRECT_BANK);
        for first in [addr::INDIRECT_DATA_1, addr::INDIRECT_DATA_29].map(usize::from) {
            if b < first + bank {
                return b.max(first);
            }
        }
        TABLE_SIZE
    }

    /// The factory table.
    pub fn factory(&self) -> Vec<u8> {
        let mut t = vec![0u8; TABLE_SIZE];
        for r in &self.regs {
            put(&mut t, r.addr, r.size, r.init);
        }
        t
    }
}

/// Little-endian value of `size` bytes at `addr`, sign-extended when `signed`.
pub fn get(t: &[u8], addr: u16, size: u8, signed: bool) -> i64 {
    let a = usize::from(addr);
    let Some(bytes) = t.get(a..a + usize::from(size)) else {
        return 0;
    };
    let v = match *bytes {
        [b0] => u64::from(b0),
        [b0, b1] => u64::from(u16::from_le_bytes([b0, b1])),
        [b0, b1, b2, b3] => u64::from(u32::from_le_bytes([b0, b1, b2, b3])),
        _ => bytes
            .iter()
            .enumerate()
            .fold(0, |v, (i, &b)| v | u64::from(b) << (8 * i)),
    };
    let bits = 8 * u32::from(size);
    if signed && bits < 64 && v & (1 << (bits - 1)) != 0 {
        (v as i64) - (1i64 << bits)
    } else {
        v as i64
    }
}

/// Store the low `size` bytes of `value` little-endian at `addr`.
pub fn put(t: &mut [u8], addr: u16, size: u8, value: i64) {
    let a = usize::from(addr);
    if let Some(bytes) = t.get_mut(a..a + usize::from(size)) {
        for (i, b) in bytes.iter_mut().enumerate() {
            *b = (value >> (8 * i)) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registers_do_not_overlap_and_fit() {
        for model in [XM430_W350, XM540_W270] {
            let regs = registers(model);
            for w in regs.windows(2) {
                assert!(
                    w[0].addr + u16::from(w[0].size) <= w[1].addr,
                    "{} / {}",
                    w[0].name,
                    w[1].name
                );
            }
            let last = regs.last().unwrap();
            assert_eq!(usize::from(last.addr) + usize::from(last.size), TABLE_SIZE);
        }
    }

    #[test]
    fn factory_values() {
        let l = Layout::new(XM430_W350);
        let t = l.factory();
        assert_eq!(get(&t, addr::MODEL_NUMBER, 2, false), 1020);
        assert_eq!(get(&t, addr::RETURN_DELAY_TIME, 1, false), 250);
        assert_eq!(get(&t, addr::INDIRECT_ADDRESS_1, 2, false), 224);
        assert_eq!(get(&t, indirect_address_at(56), 2, false), 661);
        let l540 = Layout::new(XM540_W270);
        assert_eq!(get(&l540.factory(), addr::CURRENT_LIMIT, 2, false), 2047);
        assert_eq!(get(&[0xFF, 0xFF, 0xFF, 0xFF], 0, 4, true), -1);
    }

    #[test]
    fn indirect_data_numbers_the_two_banks() {
        let got: Vec<_> = [223, 224, 251, 252, 633, 634, 661, 662]
            .map(Layout::indirect_data)
            .to_vec();
        let want = [
            None,
            Some(1),
            Some(28),
            None,
            None,
            Some(29),
            Some(56),
            None,
        ];
        assert_eq!(got, want);
    }

    #[test]
    fn next_indirect_data_is_the_first_at_or_after() {
        for b in 0..TABLE_SIZE + 5 {
            let want = (b..TABLE_SIZE)
                .find(|&x| Layout::indirect_data(x as u16).is_some())
                .unwrap_or(TABLE_SIZE);
            assert_eq!(Layout::next_indirect_data(b), want, "{b}");
        }
    }

    #[test]
    fn get_reads_what_put_stored() {
        let mut t = vec![0u8; 16];
        for size in [1u8, 2, 3, 4, 8] {
            let bits = 8 * u32::from(size);
            for v in [
                0i64,
                1,
                -1,
                127,
                -128,
                0x1234_5678,
                -0x1234_5678,
                i64::MAX,
                i64::MIN,
            ] {
                put(&mut t, 3, size, v);
                let unsigned = if bits == 64 {
                    v
                } else {
                    v & ((1i64 << bits) - 1)
                };
                assert_eq!(get(&t, 3, size, false), unsigned, "{size} {v}");
                let signed = if bits == 64 {
                    v
                } else {
                    (v << (64 - bits)) >> (64 - bits)
                };
                assert_eq!(get(&t, 3, size, true), signed, "{size} {v}");
            }
        }
        assert_eq!(get(&t, 15, 4, false), 0); // past the end
    }
}
