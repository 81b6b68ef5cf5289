//! The bus master (`actors/robovie/master.py` is its Python face): Protocol 2.0
//! transactions over a link, and fault detection every cycle.
//!
//! One `cycle` is a sync write of the goal positions, then a sync read of 20 bytes from
//! address 116 (goal, tick, moving, moving status, PWM, current, velocity, position) from
//! every servo. Faults are detected inside that cycle and reported as events:
//! no valid status by the deadline (no response), a status failing its CRC or framing, a
//! status with an error number, a goal read back that differs from the one written this
//! cycle (the only trace of a lost broadcast sync write), and the alert bit, on which the
//! master reads Hardware Error Status and Present Temperature at once and blocks the
//! servo's goal writes until a reboot succeeds.

use smallvec::SmallVec;

use super::protocol::{self as p, inst, ErrorKind, Packet, PacketError, StreamParser, STATUS};
use super::table::addr;

/// Per servo outcome of a read window.
pub mod outcome {
    pub const OK: u8 = 0;
    pub const NO_RESPONSE: u8 = 1;
    pub const CRC_ERROR: u8 = 2;
    pub const FRAMING_ERROR: u8 = 3;
    /// A status with an error number (detail: the number).
    pub const STATUS_ERROR: u8 = 4;
    /// A valid status with the wrong number of data bytes (detail: how many).
    pub const WRONG_LENGTH: u8 = 5;
}

/// The status packets in `rx` (one read window) from servos `ids`, `length` data bytes
/// each: per servo its outcome and a detail (OK: the ERROR byte), and the data of those
/// that answered (`ids.len() * length` bytes, zeros for the others). The first valid
/// status of a servo counts; bad packets are blamed on the ID they claim.
pub fn sort_status_block(rx: &[u8], ids: &[u8], length: usize) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let mut s = Sorted::default();
    s.sort(rx, ids, length);
    (s.outcome, s.detail, s.data)
}

/// `sort_status_block`'s outcome, in buffers kept from one cycle to the next.
#[derive(Clone, Debug, Default)]
pub struct Sorted {
    pub outcome: Vec<u8>,
    pub detail: Vec<u8>,
    pub data: Vec<u8>,
}

impl Sorted {
    /// `sort_status_block(rx, ids, length)` into these buffers.
    #[link_section = ".text.eica_servo"]
    pub fn sort(&mut self, rx: &[u8], ids: &[u8], length: usize) {
        let n = ids.len();
        self.outcome.clear();
        self.outcome.resize(n, outcome::NO_RESPONSE);
        self.detail.clear();
        self.detail.resize(n, 0);
        self.data.clear();
        self.data.resize(n * length, 0);
        // (a window that is not whole was not written to: the parser starts afresh)
        if !self.sort_whole_block(rx, ids, length) {
            sort_parsed(rx, ids, length, self);
        }
    }

    /// A window that is only whole, valid, unstuffed status packets of `length` data
    /// bytes, back to back (every cycle of a healthy line), each checked in place as the
    /// parser would take it. False for anything else (the parser's turn).
    fn sort_whole_block(&mut self, rx: &[u8], ids: &[u8], length: usize) -> bool {
        let size = STATUS_OVERHEAD + length;
        if rx.is_empty() || rx.len() % size != 0 || length + 4 > p::MAX_LENGTH {
            return false;
        }
        let len_field = ((length + 4) as u16).to_le_bytes();
        let whole = rx.chunks_exact(size).all(|pkt| {
            let crc = u16::from_le_bytes([pkt[size - 2], pkt[size - 1]]);
            pkt[..4] == p::HEADER
                && pkt[5..7] == len_field
                && pkt[7] == STATUS
                && p::find3(&pkt[7..size - 2], 0).is_none()
                && crate::crc16::checksum(&pkt[..size - 2]) == crc
        });
        if !whole {
            return false;
        }
        for pkt in rx.chunks_exact(size) {
            let Some(i) = ids.iter().position(|&s| s == pkt[4]) else {
                continue;
            };
            if self.outcome[i] != outcome::NO_RESPONSE {
                continue; // decided by an earlier status of this servo
            }
            let error = pkt[8];
            if error & 0x7F != 0 {
                self.outcome[i] = outcome::STATUS_ERROR;
                self.detail[i] = error & 0x7F;
            } else {
                self.outcome[i] = outcome::OK;
                self.detail[i] = error;
                self.data[i * length..(i + 1) * length].copy_from_slice(&pkt[9..9 + length]);
            }
        }
        true
    }
}

/// `sort_status_block` through the resynchronising parser: any bytes at all, into `out`
/// (sized, and holding no answer yet).
fn sort_parsed(rx: &[u8], ids: &[u8], length: usize, out: &mut Sorted) {
    let n = ids.len();
    let Sorted {
        outcome,
        detail,
        data,
    } = out;
    let mut decided = vec![false; n];
    let mut blamed: Vec<Option<u8>> = vec![None; n];
    let mut parser = StreamParser::new();
    let mut items = parser.feed(rx);
    items.extend(parser.flush());
    for item in items {
        match item {
            Err(e) => {
                let Some(sid) = e.servo_id else { continue };
                if let Some(i) = ids.iter().position(|&s| s == sid) {
                    if blamed[i].is_none() {
                        blamed[i] = Some(if e.kind == ErrorKind::Crc {
                            outcome::CRC_ERROR
                        } else {
                            outcome::FRAMING_ERROR
                        });
                    }
                }
            }
            Ok(pkt) => {
                let Some(i) = ids.iter().position(|&s| s == pkt.servo_id) else {
                    continue;
                };
                if decided[i] || pkt.instruction != STATUS {
                    continue;
                }
                decided[i] = true;
                if pkt.error & 0x7F != 0 {
                    outcome[i] = outcome::STATUS_ERROR;
                    detail[i] = pkt.error & 0x7F;
                } else if pkt.params.len() != length {
                    outcome[i] = outcome::WRONG_LENGTH;
                    detail[i] = pkt.params.len().min(255) as u8;
                } else {
                    outcome[i] = outcome::OK;
                    detail[i] = pkt.error;
                    data[i * length..(i + 1) * length].copy_from_slice(&pkt.params);
                }
            }
        }
    }
    for i in 0..n {
        if !decided[i] {
            if let Some(kind) = blamed[i] {
                outcome[i] = kind;
            }
        }
    }
}

/// The 20 bytes read every cycle start at Goal Position.
pub const STATE_ADDR: u16 = addr::GOAL_POSITION;
pub const STATE_LEN: usize = 20;
/// A status packet's bytes besides its parameters.
const STATUS_OVERHEAD: usize = 11;
/// Bits of Hardware Error Status, as `servo.HwError` names them.
const HW_BITS: [(u8, &str); 5] = [
    (0x01, "input_voltage"),
    (0x04, "overheating"),
    (0x08, "encoder"),
    (0x10, "electrical_shock"),
    (0x20, "overload"),
];

/// What the master talks to: the simulated link, or a real port behind Python.
pub trait Link {
    type Error;
    /// Transmit from `t`; the time the last byte left.
    fn send(&mut self, data: &[u8], t: f64) -> Result<f64, Self::Error>;
    /// Append to `out` the bytes arrived by `deadline`; when the last arrived (-1: none).
    fn read_until(&mut self, deadline: f64, out: &mut Vec<u8>) -> Result<f64, Self::Error>;
    fn clear_rx(&mut self) -> Result<usize, Self::Error>;
    fn transfer_time(&mut self, nbytes: usize) -> Result<f64, Self::Error>;
}

/// A detected fault's kind (the values of `master.Detected`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detected {
    NoResponse = 0,
    CrcError = 1,
    FramingError = 2,
    StatusError = 3,
    GoalMismatch = 4,
    HardwareError = 5,
}

impl Detected {
    pub const ALL: [Detected; 6] = [
        Detected::NoResponse,
        Detected::CrcError,
        Detected::FramingError,
        Detected::StatusError,
        Detected::GoalMismatch,
        Detected::HardwareError,
    ];

    pub fn value(self) -> &'static str {
        match self {
            Detected::NoResponse => "no_response",
            Detected::CrcError => "crc_error",
            Detected::FramingError => "framing_error",
            Detected::StatusError => "status_error",
            Detected::GoalMismatch => "goal_mismatch",
            Detected::HardwareError => "hardware_error",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub t: f64,
    pub servo_id: u8,
    pub kind: Detected,
    pub detail: String,
}

/// One cycle's outcome; the state is the last known (for servos not read this cycle too).
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub t_start: f64,
    pub t_end: f64,
    pub overrun: bool,
    pub fresh: Row<bool>,
    pub goal: Row<i32>,
    pub present: Row<i32>,
    pub velocity: Row<i32>,
    pub events: Vec<Event>,
}

/// A report's per-servo row: inline up to 16 servos (a line has 11), so a cycle's report
/// allocates nothing.
pub type Row<T> = SmallVec<[T; 16]>;

/// A caller's mistake (not a bus fault: those are events).
#[derive(Clone, Debug, PartialEq)]
pub enum MasterError<E> {
    Link(E),
    Packet(PacketError),
    /// Argument errors: a message.
    Value(String),
    /// A servo that is not on this master (after its reboot succeeded).
    UnknownServo(u8),
}

impl<E> From<PacketError> for MasterError<E> {
    fn from(e: PacketError) -> Self {
        MasterError::Packet(e)
    }
}

type Res<T, E> = Result<T, MasterError<E>>;

/// The (address, length) parameters of a read.
fn addr_len(address: u16, length: u16) -> [u8; 4] {
    let [a0, a1] = address.to_le_bytes();
    let [l0, l1] = length.to_le_bytes();
    [a0, a1, l0, l1]
}

fn at_i32(b: &[u8], at: usize) -> i32 {
    let mut w = [0u8; 4];
    w.copy_from_slice(&b[at..at + 4]);
    i32::from_le_bytes(w)
}

/// Master for servos `ids` (in joint order) on one link.
#[derive(Clone, Debug)]
pub struct Master {
    pub ids: Vec<u8>,
    pub cycle_s: f64,
    pub margin_s: f64,
    pub return_delay_s: f64,
    /// The time the last transaction ended, s.
    pub t: f64,
    pub goal: Vec<i32>,
    pub present: Vec<i32>,
    pub velocity: Vec<i32>,
    /// Per servo: the goal written and not yet read back.
    pending: Vec<Option<i32>>,
    pub blocked: Vec<bool>,
    /// Latched Hardware Error Status (-1: alert seen, bits unreadable).
    pub hw: Vec<i64>,
    /// Bumped whenever `hw` changes (so a caller may keep a copy until then).
    pub hw_version: u64,
    pub temperature: Vec<Option<i64>>,
    pub responding: Vec<bool>,
    pub missed: Vec<u64>,
    /// Per servo, count per `Detected` (in `Detected::ALL` order).
    pub faults: Vec<[u64; 6]>,
    pub last: Vec<Option<Event>>,
    events: Vec<Event>,
    pub reads: u64,
    sync_read_all: Vec<u8>,
    read_wait: f64,
    /// Buffers kept from one cycle to the next (a cycle allocates only its report):
    /// the goals' sync write, its parameters, the read window and its sorting.
    tx: Vec<u8>,
    params: Vec<u8>,
    rx: Vec<u8>,
    sorted: Sorted,
}

impl Master {
    pub fn new<L: Link + ?Sized>(
        link: &mut L,
        ids: &[u8],
        cycle_s: f64,
        margin_s: f64,
        return_delay_s: f64,
    ) -> Res<Self, L::Error> {
        if let Some(&bad) = ids.iter().find(|&&s| s > p::MAX_ID) {
            return Err(MasterError::Value(format!(
                "servo id {bad} is not a unicast id (0..={})",
                p::MAX_ID
            )));
        }
        let n = ids.len();
        let mut params = addr_len(STATE_ADDR, STATE_LEN as u16).to_vec();
        params.extend_from_slice(ids);
        let sync_read_all = p::encode(p::BROADCAST_ID, inst::SYNC_READ, &params)?;
        let mut m = Master {
            ids: ids.to_vec(),
            cycle_s,
            margin_s,
            return_delay_s,
            t: 0.0,
            goal: vec![0; n],
            present: vec![0; n],
            velocity: vec![0; n],
            pending: vec![None; n],
            blocked: vec![false; n],
            hw: vec![0; n],
            hw_version: 0,
            temperature: vec![None; n],
            responding: vec![false; n],
            missed: vec![0; n],
            faults: vec![[0; 6]; n],
            last: vec![None; n],
            events: Vec::new(),
            reads: 0,
            sync_read_all,
            read_wait: 0.0,
            tx: Vec::new(),
            params: Vec::new(),
            rx: Vec::new(),
            sorted: Sorted::default(),
        };
        m.read_wait = m.wait(link, n * (STATUS_OVERHEAD + STATE_LEN), n)?;
        Ok(m)
    }

    fn wait<L: Link + ?Sized>(
        &self,
        link: &mut L,
        nbytes: usize,
        npackets: usize,
    ) -> Res<f64, L::Error> {
        let tt = link.transfer_time(nbytes).map_err(MasterError::Link)?;
        Ok(self.return_delay_s * npackets as f64 + tt + self.margin_s)
    }

    fn position(&self, sid: u8) -> Option<usize> {
        self.ids.iter().position(|&s| s == sid)
    }

    // -- the cycle ------------------------------------------------------------------------

    /// Sync write `goals` (where `mask`) then sync read the state, from `now`.
    #[link_section = ".text.eica_servo"]
    pub fn cycle<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        now: f64,
        goals: Option<&[i32]>,
        mask: Option<&[bool]>,
    ) -> Res<Report, L::Error> {
        let t0 = if now > self.t { now } else { self.t };
        if let Some(g) = goals {
            self.write_goals(link, g, mask, t0)?;
        }
        self.read_state(link, self.t, Some(t0))
    }

    /// Sync write Goal Position to the masked servos that are not blocked.
    #[link_section = ".text.eica_servo"]
    pub fn write_goals<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        goals: &[i32],
        mask: Option<&[bool]>,
        now: f64,
    ) -> Res<(), L::Error> {
        let n = self.ids.len();
        if goals.len() != n || mask.is_some_and(|m| m.len() != n) {
            return Err(MasterError::Value(format!(
                "goals and mask must have one entry per servo ({n})"
            )));
        }
        let ok = |i: usize| mask.is_none_or(|m| m[i]) && !self.blocked[i];
        if !(0..n).any(ok) {
            return Ok(());
        }
        let t0 = if now > self.t { now } else { self.t };
        link.clear_rx().map_err(MasterError::Link)?;
        let params = &mut self.params;
        params.clear();
        params.extend_from_slice(&addr_len(STATE_ADDR, 4));
        for i in (0..n).filter(|&i| mask.is_none_or(|m| m[i]) && !self.blocked[i]) {
            params.push(self.ids[i]);
            params.extend_from_slice(&goals[i].to_le_bytes());
            self.pending[i] = Some(goals[i]);
        }
        self.tx.clear();
        p::encode_into(&mut self.tx, p::BROADCAST_ID, inst::SYNC_WRITE, params)?;
        self.t = link.send(&self.tx, t0).map_err(MasterError::Link)?;
        Ok(())
    }

    /// Sync read every servo's state; detect and report faults (same cycle).
    #[link_section = ".text.eica_servo"]
    pub fn read_state<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        now: f64,
        t_start: Option<f64>,
    ) -> Res<Report, L::Error> {
        let t0 = if now > self.t { now } else { self.t };
        link.clear_rx().map_err(MasterError::Link)?;
        let t_tx = link
            .send(&self.sync_read_all, t0)
            .map_err(MasterError::Link)?;
        let deadline = t_tx + self.read_wait;
        self.rx.clear();
        let t_last = link
            .read_until(deadline, &mut self.rx)
            .map_err(MasterError::Link)?;
        self.sorted.sort(&self.rx, &self.ids, STATE_LEN);
        self.reads += 1;
        let fresh: Row<bool> = self
            .sorted
            .outcome
            .iter()
            .map(|&o| o == outcome::OK)
            .collect();
        let all_ok = fresh.iter().all(|&f| f);
        self.t = if all_ok { t_last } else { deadline };
        for (i, &f) in fresh.iter().enumerate() {
            if f {
                let r = &self.sorted.data[i * STATE_LEN..(i + 1) * STATE_LEN];
                self.goal[i] = at_i32(r, 0);
                self.velocity[i] = at_i32(r, 12);
                self.present[i] = at_i32(r, 16);
            } else {
                self.missed[i] += 1;
            }
        }
        // (the sorting lent out while events are recorded, then kept for the next cycle)
        let sorted = std::mem::take(&mut self.sorted);
        if !all_ok {
            self.report(&sorted.outcome, &sorted.detail, t_tx);
        }
        self.check_goals(&sorted.data, &fresh);
        self.sorted = sorted;
        // an alert bit is only seen in a valid status; the servos blocked already told us
        for (i, &f) in fresh.iter().enumerate() {
            if f && self.sorted.detail[i] & p::ALERT_BIT != 0 && !self.blocked[i] {
                self.hardware_error(link, i)?;
            }
        }
        self.responding.copy_from_slice(&fresh);
        let start = t_start.unwrap_or(t0);
        Ok(Report {
            t_start: start,
            t_end: self.t,
            overrun: self.t - start > self.cycle_s,
            fresh,
            goal: Row::from_slice(&self.goal),
            present: Row::from_slice(&self.present),
            velocity: Row::from_slice(&self.velocity),
            events: std::mem::take(&mut self.events),
        })
    }

    /// Events for the servos that did not answer validly.
    #[cold]
    fn report(&mut self, outcomes: &[u8], details: &[u8], t: f64) {
        for (i, (&o, &d)) in outcomes.iter().zip(details).enumerate() {
            let (kind, detail) = match o {
                outcome::NO_RESPONSE => (Detected::NoResponse, String::new()),
                outcome::CRC_ERROR => (Detected::CrcError, String::new()),
                outcome::FRAMING_ERROR => (Detected::FramingError, String::new()),
                outcome::STATUS_ERROR => (Detected::StatusError, format!("error {d}")),
                outcome::WRONG_LENGTH => (Detected::FramingError, format!("{d} data bytes")),
                _ => continue,
            };
            self.event(i, t, kind, detail);
        }
    }

    /// GOAL_MISMATCH for each servo read whose goal differs from the one written; those read
    /// are checked off, the others stay pending.
    #[link_section = ".text.eica_servo"]
    fn check_goals(&mut self, data: &[u8], fresh: &[bool]) {
        let n = self.ids.len();
        let read = |i: usize| at_i32(data, i * STATE_LEN);
        // every goal pending and read back as written (a silent servo's goal reads as 0)
        if (0..n).all(|i| self.pending[i] == Some(read(i))) {
            self.pending.iter_mut().for_each(|w| *w = None);
            return;
        }
        for (i, &f) in fresh.iter().enumerate().take(n) {
            let Some(w) = self.pending[i] else { continue };
            if !f {
                continue;
            }
            let g = read(i);
            if g != w {
                self.event(
                    i,
                    self.t,
                    Detected::GoalMismatch,
                    format!("wrote {w}, read {g}"),
                );
            }
            self.pending[i] = None;
        }
    }

    #[cold]
    fn hardware_error<L: Link + ?Sized>(&mut self, link: &mut L, i: usize) -> Res<(), L::Error> {
        let sid = self.ids[i];
        let bits = self.read(link, sid, addr::HARDWARE_ERROR_STATUS, 1, self.t)?;
        let temp = self.read(link, sid, addr::PRESENT_TEMPERATURE, 1, self.t)?;
        self.blocked[i] = true;
        self.hw[i] = bits.as_ref().map_or(-1, |b| i64::from(b[0]));
        self.hw_version += 1;
        self.temperature[i] = temp.map(|b| i64::from(b[0]));
        let names: Vec<&str> = HW_BITS
            .iter()
            .filter(|(bit, _)| bits.as_ref().is_some_and(|b| b[0] & bit != 0))
            .map(|&(_, name)| name)
            .collect();
        let names = if names.is_empty() {
            "unknown".to_string()
        } else {
            names.join("|")
        };
        let temp = self.temperature[i].map_or("None".to_string(), |t| t.to_string());
        self.event(
            i,
            self.t,
            Detected::HardwareError,
            format!("{names}, {temp} °C"),
        );
        Ok(())
    }

    #[cold]
    fn event(&mut self, i: usize, t: f64, kind: Detected, detail: String) {
        let ev = Event {
            t,
            servo_id: self.ids[i],
            kind,
            detail,
        };
        self.faults[i][kind as usize] += 1;
        self.last[i] = Some(ev.clone());
        self.events.push(ev);
    }

    /// Events detected outside a cycle's report (single transactions), handed out once.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    // -- single transactions ----------------------------------------------------------------

    /// Send `tx` to one servo and wait for its status (with `nparams` data bytes).
    fn transact<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        tx: &[u8],
        sid: u8,
        nparams: usize,
        now: f64,
    ) -> Res<Option<Packet>, L::Error> {
        let t0 = if self.t > now { self.t } else { now };
        link.clear_rx().map_err(MasterError::Link)?;
        let t_tx = link.send(tx, t0).map_err(MasterError::Link)?;
        let deadline = t_tx + self.wait(link, STATUS_OVERHEAD + nparams, 1)?;
        let mut rx = Vec::new();
        let t_last = link
            .read_until(deadline, &mut rx)
            .map_err(MasterError::Link)?;
        let mut parser = StreamParser::new();
        let mut items = parser.feed(&rx);
        items.extend(parser.flush());
        let i = self.position(sid);
        for item in items {
            match item {
                Ok(pkt) if pkt.instruction == STATUS && pkt.servo_id == sid => {
                    self.t = t_last;
                    let number = pkt.error & 0x7F;
                    if let (true, Some(i)) = (number != 0, i) {
                        self.event(i, t_last, Detected::StatusError, format!("error {number}"));
                    }
                    return Ok(Some(pkt));
                }
                Ok(_) => {}
                Err(e) => {
                    if let Some(i) = i {
                        let kind = if e.kind == ErrorKind::Crc {
                            Detected::CrcError
                        } else {
                            Detected::FramingError
                        };
                        self.event(i, t_tx, kind, e.message);
                    }
                }
            }
        }
        self.t = deadline;
        if let Some(i) = i {
            self.event(i, deadline, Detected::NoResponse, String::new());
        }
        Ok(None)
    }

    /// Model number of servo `sid`, or None if it did not answer.
    pub fn ping<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        sid: u8,
        now: f64,
    ) -> Res<Option<u16>, L::Error> {
        let tx = p::encode(sid, inst::PING, &[])?;
        Ok(self
            .transact(link, &tx, sid, 3, now)?
            .filter(|st| st.params.len() >= 3)
            .map(|st| u16::from_le_bytes([st.params[0], st.params[1]])))
    }

    pub fn read<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        sid: u8,
        address: u16,
        length: u16,
        now: f64,
    ) -> Res<Option<Vec<u8>>, L::Error> {
        let tx = p::encode(sid, inst::READ, &addr_len(address, length))?;
        let st = self.transact(link, &tx, sid, usize::from(length), now)?;
        Ok(st
            .filter(|st| st.error & 0x7F == 0 && st.params.len() == usize::from(length))
            .map(|st| st.params))
    }

    pub fn write<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        sid: u8,
        address: u16,
        data: &[u8],
        now: f64,
    ) -> Res<bool, L::Error> {
        let mut params = address.to_le_bytes().to_vec();
        params.extend_from_slice(data);
        let tx = p::encode(sid, inst::WRITE, &params)?;
        let st = self.transact(link, &tx, sid, 0, now)?;
        Ok(st.is_some_and(|st| st.error & 0x7F == 0))
    }

    /// Reboot servo `sid`; on success its hardware error is cleared and writes unblocked.
    pub fn reboot<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        sid: u8,
        now: f64,
    ) -> Res<bool, L::Error> {
        let tx = p::encode(sid, inst::REBOOT, &[])?;
        let st = self.transact(link, &tx, sid, 0, now)?;
        if st.is_none_or(|st| st.error & 0x7F != 0) {
            return Ok(false);
        }
        let i = self.position(sid).ok_or(MasterError::UnknownServo(sid))?;
        self.blocked[i] = false;
        self.hw[i] = 0;
        self.hw_version += 1;
        Ok(true)
    }

    /// `items`: (servo id, `length` bytes) per servo.
    pub fn sync_write<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        address: u16,
        length: u16,
        items: &[(u8, Vec<u8>)],
        now: f64,
    ) -> Res<(), L::Error> {
        let mut params = addr_len(address, length).to_vec();
        for (sid, data) in items {
            if data.len() != usize::from(length) {
                return Err(MasterError::Packet(PacketError {
                    kind: ErrorKind::Invalid,
                    message: format!(
                        "sync write data for id {sid} is {} bytes, not {length}",
                        data.len()
                    ),
                    servo_id: None,
                }));
            }
            params.push(*sid);
            params.extend_from_slice(data);
        }
        let tx = p::encode(p::BROADCAST_ID, inst::SYNC_WRITE, &params)?;
        link.clear_rx().map_err(MasterError::Link)?;
        let t0 = if self.t > now { self.t } else { now };
        self.t = link.send(&tx, t0).map_err(MasterError::Link)?;
        Ok(())
    }

    /// Data from each servo that answered validly (the others are reported as events), in
    /// the order of `ids`.
    pub fn sync_read<L: Link + ?Sized>(
        &mut self,
        link: &mut L,
        address: u16,
        length: u16,
        ids: &[u8],
        now: f64,
    ) -> Res<Vec<(u8, Vec<u8>)>, L::Error> {
        let mut params = addr_len(address, length).to_vec();
        params.extend_from_slice(ids);
        let tx = p::encode(p::BROADCAST_ID, inst::SYNC_READ, &params)?;
        let t0 = if self.t > now { self.t } else { now };
        link.clear_rx().map_err(MasterError::Link)?;
        let t_tx = link.send(&tx, t0).map_err(MasterError::Link)?;
        let wait = self.wait(
            link,
            ids.len() * (STATUS_OVERHEAD + usize::from(length)),
            ids.len(),
        )?;
        let deadline = t_tx + wait;
        let mut rx = Vec::new();
        link.read_until(deadline, &mut rx)
            .map_err(MasterError::Link)?;
        self.t = deadline;
        let mut out: Vec<(u8, Vec<u8>)> = Vec::new();
        let mut parser = StreamParser::new();
        let mut items = parser.feed(&rx);
        items.extend(parser.flush());
        for pkt in items.into_iter().flatten() {
            if pkt.instruction == STATUS
                && ids.contains(&pkt.servo_id)
                && pkt.error & 0x7F == 0
                && pkt.params.len() == usize::from(length)
                && !out.iter().any(|(s, _)| *s == pkt.servo_id)
            {
                out.push((pkt.servo_id, pkt.params));
            }
        }
        for &sid in ids {
            if !out.iter().any(|(s, _)| *s == sid) {
                if let Some(i) = self.position(sid) {
                    self.event(i, deadline, Detected::NoResponse, String::new());
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamixel::bus::Bus;
    use crate::dynamixel::link::{SimLink, SimPort};
    use crate::dynamixel::protocol::encode_status;
    use crate::dynamixel::servo::ServoSpec;
    use proptest::prelude::*;

    #[test]
    fn a_cycle_writes_reads_back_and_sees_a_hardware_error() {
        let specs: Vec<ServoSpec> = (1..=3).map(|i| ServoSpec::test(i, 1024, 3072)).collect();
        let mut bus = Bus::new(&specs, 0.005);
        let mut link = SimLink::new(1_000_000);
        let mut port = SimPort {
            link: &mut link,
            bus: &mut bus,
        };
        let mut m = Master::new(&mut port, &[1, 2, 3], 0.005, 0.0005, 0.0).unwrap();
        let r = m
            .cycle(&mut port, 0.0, Some(&[2000, 2100, 2200]), None)
            .unwrap();
        assert_eq!(r.fresh[..], [true; 3]);
        assert_eq!(r.goal[..], [2000, 2100, 2200]);
        assert!(r.events.is_empty() && !r.overrun);
        port.bus.servos[1].raise_hw_error(0x20);
        let r = m
            .cycle(&mut port, 0.005, Some(&[2000, 2100, 2200]), None)
            .unwrap();
        assert_eq!(r.events.len(), 1);
        assert_eq!(r.events[0].kind, Detected::HardwareError);
        assert!(r.events[0].detail.starts_with("overload, "));
        assert_eq!((m.blocked[1], m.hw[1]), (true, 0x20));
        assert!(m.reboot(&mut port, 2, 0.01).unwrap());
        assert!(!m.blocked[1]);
        assert_eq!(m.ping(&mut port, 4, 0.02).unwrap(), None);
    }

    #[test]
    fn sorts_answers_errors_and_silence() {
        let mut rx = encode_status(1, 0x80, &[1, 2]).unwrap();
        let mut bad = encode_status(2, 0, &[3, 4]).unwrap();
        bad[9] ^= 0x10;
        rx.extend(bad);
        rx.extend(encode_status(3, 7, &[]).unwrap());
        let (o, d, data) = sort_status_block(&rx, &[1, 2, 3, 4], 2);
        assert_eq!(
            o,
            [
                outcome::OK,
                outcome::CRC_ERROR,
                outcome::STATUS_ERROR,
                outcome::NO_RESPONSE
            ]
        );
        assert_eq!((d[0], d[2]), (0x80, 7));
        assert_eq!(&data[..2], &[1, 2]);
    }

    /// Status packets from `sids` (error byte, data of `length` bytes each), back to back.
    fn block(answers: &[(u8, u8, Vec<u8>)]) -> Vec<u8> {
        answers
            .iter()
            .flat_map(|(sid, err, data)| encode_status(*sid, *err, data).unwrap())
            .collect()
    }

    proptest! {
        #[test]
        fn whole_blocks_sort_as_the_parser_sorts(
            answers in proptest::collection::vec(
                (0u8..8, prop_oneof![Just(0u8), Just(0x80u8), any::<u8>()],
                 proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFDu8), any::<u8>()], 4)),
                0..10),
            ids in proptest::collection::vec(0u8..8, 0..8),
            flip in proptest::option::of((any::<usize>(), 0u8..8)),
        ) {
            let mut rx = block(&answers);
            if let Some((at, bit)) = flip {
                if !rx.is_empty() {
                    let k = at % rx.len();
                    rx[k] ^= 1 << bit;
                }
            }
            let mut parsed = Sorted {
                outcome: vec![outcome::NO_RESPONSE; ids.len()],
                detail: vec![0; ids.len()],
                data: vec![0; ids.len() * 4],
            };
            sort_parsed(&rx, &ids, 4, &mut parsed);
            prop_assert_eq!(sort_status_block(&rx, &ids, 4), (parsed.outcome, parsed.detail, parsed.data));
        }

        #[test]
        fn never_panics(rx in proptest::collection::vec(any::<u8>(), 0..300), ids in proptest::collection::vec(any::<u8>(), 0..12), n in 0usize..40) {
            let (o, d, data) = sort_status_block(&rx, &ids, n);
            prop_assert_eq!((o.len(), d.len(), data.len()), (ids.len(), ids.len(), ids.len() * n));
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;
    use crate::dynamixel::bus::Bus;
    use crate::dynamixel::link::{SimLink, SimPort};
    use crate::dynamixel::servo::ServoSpec;

    /// Runs `f` on an 11-servo master (ids 1-11, a 5 ms cycle) over the native link at
    /// 2 Mbaud: the set-up every figure below shares.
    fn with_eleven_servos(f: impl FnOnce(&mut Master, &mut SimPort<'_>)) {
        let specs: Vec<ServoSpec> = (1..=11).map(|i| ServoSpec::test(i, 0, 4095)).collect();
        let mut bus = Bus::new(&specs, 0.005);
        let mut link = SimLink::new(2_000_000);
        let mut port = SimPort {
            link: &mut link,
            bus: &mut bus,
        };
        let ids: Vec<u8> = (1..=11).collect();
        let mut m = Master::new(&mut port, &ids, 0.005, 0.0005, 0.0).unwrap();
        f(&mut m, &mut port);
    }

    /// `cargo test --release --lib -- --ignored --nocapture master_cycle_cost`: one 11-servo
    /// cycle of the master over the native link and servos, as `eica bench servo-line`'s
    /// virtual loop runs it without Python (a figure to read, not an assertion).
    #[test]
    #[ignore]
    fn master_cycle_cost() {
        with_eleven_servos(|m, port| {
            let n = 50_000;
            for round in 0..3 {
                let t0 = std::time::Instant::now();
                let mut fresh = 0;
                for k in 0..n {
                    let g: Vec<i32> = (0..11).map(|j| 1000 + (k + j) % 2000).collect();
                    let t = f64::from(round * n + k) * 0.005;
                    let r = m.cycle(port, t, Some(&g), None).unwrap();
                    fresh += r.fresh.len();
                }
                let us = t0.elapsed().as_secs_f64() / f64::from(n) * 1e6;
                println!("{us:.2} us per master cycle ({fresh})");
            }
        });
    }

    /// `cargo test --release --lib -- --ignored --nocapture master_cold_cycle`: one cycle
    /// after a 5 ms sleep (caches cold, as at 200 Hz in real time) against back to back,
    /// median µs (a figure to read, not an assertion).
    #[test]
    #[ignore]
    fn master_cold_cycle() {
        with_eleven_servos(|m, port| {
            let mut junk = vec![0u8; 8 << 20];
            let mut cycle = 0u32; // one line cycle of bus time per call, across the variants
            for (label, sleep, evict) in [
                ("hot", false, false),
                ("sleep", true, false),
                ("evict", false, true),
                ("hot", false, false),
                ("sleep", true, false),
            ] {
                let mut lat = Vec::new();
                for k in 0..400 {
                    let g: Vec<i32> = (0..11).map(|j| 1000 + (k + j) % 2000).collect();
                    cycle += 1;
                    let t = f64::from(cycle) * 0.005;
                    if sleep {
                        std::thread::sleep(std::time::Duration::from_millis(5));
                    }
                    if evict {
                        for (i, b) in junk.iter_mut().enumerate().step_by(64) {
                            *b = b.wrapping_add(i as u8);
                        }
                    }
                    let t0 = std::time::Instant::now();
                    let r = m.cycle(port, t, Some(&g), None).unwrap();
                    lat.push(t0.elapsed().as_secs_f64() * 1e6);
                    std::hint::black_box(r);
                }
                lat.sort_by(f64::total_cmp);
                println!("{label}: median {:.1} us, p25 {:.1}", lat[200], lat[100]);
            }
            std::hint::black_box(junk);
        });
    }

    /// This thread's CPU time so far, ns (the scheduler's own account of it).
    fn thread_cpu_ns() -> f64 {
        let stat = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
        stat.split_whitespace().next().unwrap().parse().unwrap()
    }

    /// `cargo test --release --lib -- --ignored --nocapture master_paced_natively`: the
    /// cycle at 200 Hz in real time with the pacing in Rust (sleep to each next deadline),
    /// and the same loop with no cycle: % of a core, the median of twelve 0.25 s windows,
    /// as `eica bench servo-line` reads its Python-paced loop (a figure for decision 0147's
    /// proposal, not an assertion).
    #[test]
    #[ignore]
    fn master_paced_natively() {
        with_eleven_servos(|m, port| {
            let mut k = 0u32;
            for with_cycle in [false, true, false, true] {
                let start = std::time::Instant::now();
                let first = k;
                let mut shares = Vec::new();
                for _ in 0..12 {
                    let (wall0, cpu0) = (std::time::Instant::now(), thread_cpu_ns());
                    for _ in 0..50 {
                        if with_cycle {
                            let g: Vec<i32> =
                                (0..11).map(|j| 1000 + (k as i32 + j) % 2000).collect();
                            let r = m.cycle(port, f64::from(k) * 0.005, Some(&g), None);
                            std::hint::black_box(r.unwrap());
                        }
                        k += 1;
                        let due = start
                            + std::time::Duration::from_secs_f64(f64::from(k - first) * 0.005);
                        let now = std::time::Instant::now();
                        if due > now {
                            std::thread::sleep(due - now);
                        }
                    }
                    let cpu = (thread_cpu_ns() - cpu0) * 1e-9;
                    shares.push(100.0 * cpu / wall0.elapsed().as_secs_f64());
                }
                shares.sort_by(f64::total_cmp);
                let median = (shares[5] + shares[6]) / 2.0;
                println!("cycle {with_cycle}: {median:.3}% of a core");
            }
        });
    }
}
