//! Simulated servos on one half-duplex bus: what they do with the bytes that reach them.
//!
//! `Bus::receive(data, t)` first steps the servos, in whole cycles of `cycle_s`, up to `t`
//! (every packet sees the state of the last step), then executes each complete packet and
//! returns the status packets to send with the time each servo starts sending (its Return
//! Delay Time after `t`). A packet that fails its CRC is dropped, except that a unicast one
//! to a servo here gets a CRC error status.

use std::borrow::Cow;
use std::sync::Arc;

use smallvec::{smallvec, SmallVec};

use super::protocol::{self as p, inst, status_error as se, PacketError, PacketView, StreamParser};
use super::servo::{Data, Servo, ServoSpec};
use super::table::{addr, Layout, XM430_W350, XM540_W270};

/// A servo drops a half-received packet when the line stays idle this long (the firmware's
/// receive time-out; a modelling choice shorter than the idle gap between bus cycles).
pub const RX_IDLE_TIMEOUT_S: f64 = 0.001;

#[derive(Clone, Debug, PartialEq)]
pub struct Reply {
    /// Earliest time the servo starts sending.
    pub start: f64,
    pub data: Vec<u8>,
    pub servo_id: u8,
    /// > 1: `packets` equal-sized status packets of consecutive servos, back to back.
    pub packets: u32,
    /// A timed-out answer (fault injection): it arrives after the master gave up.
    pub late: bool,
}

#[derive(Clone, Debug)]
pub struct Bus {
    pub servos: Vec<Servo>,
    parser: StreamParser,
    rx_end: f64,
    pub cycle_s: f64,
    pub steps: u64,
    pub next_step_t: f64,
    pub packets_in: u64,
    pub bad_packets_in: u64,
    gains: Vec<f64>,
    gains_dt: f64,
    /// The answers to the instruction being executed, kept from one packet to the next.
    answers: Answers,
}

/// One status packet to send: servo index, error number, parameters.
type Answer = (usize, u8, Data);
/// The answers to one instruction (a `Vec`, not inline: they are moved from the servos to
/// the framing, and an inline block would be copied at each move).
type Answers = Vec<Answer>;
/// The servos an instruction addresses: (index, answers).
type Targets = SmallVec<[(usize, bool); 16]>;

impl Bus {
    pub fn new(specs: &[ServoSpec], cycle_s: f64) -> Self {
        let l430 = Arc::new(Layout::new(XM430_W350));
        let l540 = Arc::new(Layout::new(XM540_W270));
        let servos = specs
            .iter()
            .map(|s| {
                let layout = match s.model_number {
                    XM430_W350 => l430.clone(),
                    XM540_W270 => l540.clone(),
                    other => Arc::new(Layout::new(other)),
                };
                Servo::new(s, layout)
            })
            .collect();
        Bus {
            servos,
            parser: StreamParser::new(),
            rx_end: 0.0,
            cycle_s,
            steps: 0,
            next_step_t: 0.0,
            packets_in: 0,
            bad_packets_in: 0,
            gains: Vec::new(),
            gains_dt: f64::NAN,
            answers: Answers::new(),
        }
    }

    // -- time -------------------------------------------------------------------------------

    /// One bus step (at `next_step_t`); returns its time.
    #[link_section = ".text.eica_servo"]
    pub fn step_once(&mut self) -> f64 {
        let t = self.next_step_t;
        let dt = self.cycle_s;
        if self.gains_dt != dt || self.gains.len() != self.servos.len() {
            self.gains = self.servos.iter().map(|s| s.gain(dt)).collect();
            self.gains_dt = dt;
        }
        for (s, &k) in self.servos.iter_mut().zip(&self.gains) {
            s.watch(t);
            s.step(dt, k);
            s.set_tick(t);
        }
        self.steps += 1;
        self.next_step_t = self.steps as f64 * self.cycle_s;
        t
    }

    /// `n` steps of `dt` seconds outside the bus clock (a test or a tool moving the servos
    /// by hand; the Realtime Tick and the watchdog are left alone).
    pub fn step_by(&mut self, dt: f64, n: u64) {
        for s in self.servos.iter_mut() {
            let k = s.gain(dt);
            for _ in 0..n {
                s.step(dt, k);
            }
        }
    }

    /// Run every bus step due at or before `t`.
    pub fn advance_to(&mut self, t: f64) {
        while self.next_step_t <= t {
            self.step_once();
        }
    }

    /// Bus time of the last step.
    fn now(&self) -> f64 {
        self.steps.saturating_sub(1) as f64 * self.cycle_s
    }

    // -- packets ----------------------------------------------------------------------------

    /// Bytes that arrived from `t_first` to `t`; the replies to send. With `merge`, the equal
    /// sized answers to one instruction come as one `Reply`.
    pub fn receive(
        &mut self,
        data: &[u8],
        t: f64,
        t_first: Option<f64>,
        merge: bool,
    ) -> Vec<Reply> {
        let mut replies = Vec::new();
        self.receive_into(data, t, t_first, merge, &mut replies, &mut Vec::new());
        replies
    }

    /// `receive`, the replies appended to `replies`; the first reply's bytes are framed into
    /// `spare` (a buffer the link hands back once read, so a healthy cycle allocates none).
    #[link_section = ".text.eica_servo"]
    pub fn receive_into(
        &mut self,
        data: &[u8],
        t: f64,
        t_first: Option<f64>,
        merge: bool,
        replies: &mut Vec<Reply>,
        spare: &mut Vec<u8>,
    ) {
        if self.next_step_t <= t {
            self.advance_to(t);
        }
        if self.parser.pending() > 0 && t_first.unwrap_or(t) - self.rx_end > RX_IDLE_TIMEOUT_S {
            self.parser.flush(); // the half packet times out
            self.bad_packets_in += 1;
        }
        self.rx_end = t;
        // One whole valid packet and nothing buffered (every packet of a healthy line): what
        // the parser would make of it, read in place.
        if self.parser.pending() == 0 {
            if let Ok(pkt) = p::decode_view(data) {
                self.take(&pkt, t, merge, replies, spare);
                return;
            }
        }
        self.receive_parsed(data, t, merge, replies, spare);
    }

    /// `receive` through the resynchronising parser: a packet split or bad, or bytes
    /// buffered (faults; out of the healthy cycle's code).
    #[cold]
    #[inline(never)]
    fn receive_parsed(
        &mut self,
        data: &[u8],
        t: f64,
        merge: bool,
        replies: &mut Vec<Reply>,
        spare: &mut Vec<u8>,
    ) {
        for item in self.parser.feed(data) {
            match item {
                Err(e) => {
                    self.bad_packets_in += 1;
                    self.crc_reply(&e, t, replies);
                }
                Ok(pkt) => {
                    let view = PacketView {
                        servo_id: pkt.servo_id,
                        instruction: pkt.instruction,
                        params: Cow::Borrowed(&pkt.params),
                        error: pkt.error,
                    };
                    self.take(&view, t, merge, replies, spare);
                }
            }
        }
    }

    /// A packet that reached the servos whole and valid: executed, its answers framed.
    #[link_section = ".text.eica_servo"]
    fn take(
        &mut self,
        pkt: &PacketView<'_>,
        t: f64,
        merge: bool,
        replies: &mut Vec<Reply>,
        spare: &mut Vec<u8>,
    ) {
        self.packets_in += 1;
        if pkt.instruction == p::STATUS {
            return; // another device's answer: servos ignore it
        }
        if matches!(pkt.instruction, inst::FAST_SYNC_READ | inst::FAST_BULK_READ)
            && pkt.servo_id == p::BROADCAST_ID
        {
            replies.extend(self.fast_read(pkt, t));
            return;
        }
        let mut answers = std::mem::take(&mut self.answers);
        self.execute(pkt, t, &mut answers);
        self.frame(&mut answers, t, merge, replies, spare);
        self.answers = answers;
    }

    fn error_byte(&self, i: usize, number: u8) -> u8 {
        number
            | if self.servos[i].hw_error() != 0 {
                p::ALERT_BIT
            } else {
                0
            }
    }

    /// The status packets of `answers`, framed into one buffer; with `merge`, equal sized
    /// packets that start together stay one `Reply` (a sync read's answers), else each is
    /// its own.
    #[link_section = ".text.eica_servo"]
    fn frame(
        &self,
        answers: &mut Answers,
        t: f64,
        merge: bool,
        out: &mut Vec<Reply>,
        spare: &mut Vec<u8>,
    ) {
        if answers.is_empty() {
            return;
        }
        let size: usize = answers.iter().map(|a| 11 + a.2.len() + a.2.len() / 3).sum();
        let mut data = std::mem::take(spare);
        data.clear();
        data.reserve(size);
        // per packet framed: (end in `data`, start time, servo id)
        let mut packets: SmallVec<[(usize, f64, u8); 16]> = SmallVec::new();
        for (i, number, params) in answers.drain(..) {
            let s = &self.servos[i];
            let err = self.error_byte(i, number);
            if p::encode_status_into(&mut data, s.id(), err, &params).is_ok() {
                packets.push((data.len(), t + s.return_delay_s(), s.id()));
            }
        }
        let Some(&(first_len, start, servo_id)) = packets.first() else {
            *spare = data;
            return;
        };
        let same = packets
            .windows(2)
            .all(|w| w[1].0 - w[0].0 == first_len && w[0].1 == w[1].1);
        if packets.len() == 1 || (merge && same) {
            out.push(Reply {
                start,
                data,
                servo_id,
                packets: packets.len() as u32,
                late: false,
            });
            return;
        }
        let mut from = 0;
        for (end, start, servo_id) in packets {
            out.push(Reply {
                start,
                data: data[from..end].to_vec(),
                servo_id,
                packets: 1,
                late: false,
            });
            from = end;
        }
        *spare = data;
    }

    #[cold]
    fn crc_reply(&self, e: &PacketError, t: f64, out: &mut Vec<Reply>) {
        if e.kind != p::ErrorKind::Crc {
            return;
        }
        let Some(sid) = e.servo_id else { return };
        let mut answers: Answers = self
            .unicast(sid)
            .into_iter()
            .map(|i| (i, se::CRC, Data::new()))
            .collect();
        self.frame(&mut answers, t, false, out, &mut Vec::new());
    }

    /// Servos that take a packet to `sid` as theirs (by ID; Secondary ID too: those execute
    /// but never answer), each with whether it answers.
    #[link_section = ".text.eica_servo"]
    fn addressed(&self, sid: u8) -> Targets {
        self.servos
            .iter()
            .enumerate()
            .filter(|(_, s)| s.speaks_protocol_2())
            .filter_map(|(i, s)| {
                if sid == p::BROADCAST_ID || s.id() == sid {
                    Some((i, true))
                } else if s.reg(addr::SECONDARY_ID) == i64::from(sid) && sid <= p::MAX_ID {
                    Some((i, false))
                } else {
                    None
                }
            })
            .collect()
    }

    fn unicast(&self, sid: u8) -> Vec<usize> {
        if sid == p::BROADCAST_ID {
            return Vec::new();
        }
        self.addressed(sid)
            .into_iter()
            .filter(|a| a.1)
            .map(|a| a.0)
            .collect()
    }

    /// Whether servo `i` sends a status for `instruction` (Status Return Level: 0 = Ping
    /// only, 1 = Ping and reads, 2 = all).
    fn returns(&self, i: usize, instruction: u8) -> bool {
        let level = self.servos[i].status_return_level();
        match instruction {
            inst::PING => true,
            inst::READ
            | inst::SYNC_READ
            | inst::BULK_READ
            | inst::FAST_SYNC_READ
            | inst::FAST_BULK_READ => level >= 1,
            _ => level >= 2,
        }
    }

    fn by_id(&self, sid: u8) -> Option<usize> {
        if sid > p::MAX_ID {
            return None;
        }
        self.servos
            .iter()
            .position(|s| s.id() == sid && s.speaks_protocol_2())
    }

    /// `by_id` of every ID at once, in one pass over the servos (for an instruction that
    /// names many servos).
    fn ids(&self) -> ById {
        let mut index = ById([u16::MAX; p::MAX_ID as usize + 1]);
        // backwards, so that the first of two servos with one ID is the one kept
        for (i, s) in self.servos.iter().enumerate().rev() {
            if s.id() <= p::MAX_ID && s.speaks_protocol_2() {
                index.0[usize::from(s.id())] = i as u16;
            }
        }
        index
    }

    /// Execute one instruction packet; the status packets it calls for.
    #[link_section = ".text.eica_servo"]
    fn execute(&mut self, pkt: &PacketView<'_>, t: f64, out: &mut Answers) {
        // A line's every cycle: a broadcast Sync Write and Sync Read, dispatched here so that
        // the code they run stays small and together (a 200 Hz cycle runs it with cold
        // caches); every other instruction in `execute_any`.
        if pkt.servo_id == p::BROADCAST_ID {
            if let inst::SYNC_WRITE | inst::SYNC_READ = pkt.instruction {
                for (i, _) in self.addressed(p::BROADCAST_ID) {
                    self.servos[i].last_instruction_t = t;
                }
                if pkt.instruction == inst::SYNC_READ {
                    self.sync_read(&pkt.params, out);
                } else {
                    self.sync_write(&pkt.params);
                }
                return;
            }
        }
        out.append(&mut self.execute_any(pkt, t));
    }

    #[cold]
    #[inline(never)]
    fn execute_any(&mut self, pkt: &PacketView<'_>, t: f64) -> Answers {
        let sid = pkt.servo_id;
        let broadcast = sid == p::BROADCAST_ID;
        let targets = self.addressed(sid);
        for &(i, _) in &targets {
            self.servos[i].last_instruction_t = t;
        }
        let params: &[u8] = &pkt.params;
        let mut out = Answers::new();
        // Unicast instructions: one status from each addressed servo (never for broadcasts
        // but Ping's).
        let each = |bus: &mut Bus, f: &mut dyn FnMut(&mut Servo) -> (u8, Data)| {
            let mut out = Answers::new();
            for &(i, answers) in &targets {
                let (number, data) = f(&mut bus.servos[i]);
                if answers && !broadcast && bus.returns(i, pkt.instruction) {
                    out.push((i, number, data));
                }
            }
            out
        };
        match pkt.instruction {
            inst::PING => {
                for &(i, answers) in &targets {
                    if answers {
                        let s = &self.servos[i];
                        let m = s.reg(addr::MODEL_NUMBER) as u16;
                        out.push((
                            i,
                            0,
                            smallvec![m as u8, (m >> 8) as u8, s.reg(addr::FIRMWARE_VERSION) as u8],
                        ));
                    }
                }
            }
            inst::READ => {
                if broadcast {
                    return out; // Read takes no broadcast
                }
                out = each(self, &mut |s| match addr_len(params) {
                    Some((a, n)) => match s.read(a, n) {
                        Ok(d) => (0, Data::from_vec(d)),
                        Err(e) => (e, Data::new()),
                    },
                    None => (se::DATA_LENGTH, Data::new()),
                });
            }
            inst::WRITE | inst::REG_WRITE => {
                let reg = pkt.instruction == inst::REG_WRITE;
                out = each(self, &mut |s| {
                    if params.len() < 3 {
                        return (se::DATA_LENGTH, Data::new());
                    }
                    let a = u16::from_le_bytes([params[0], params[1]]);
                    let e = if reg {
                        s.reg_write(a, &params[2..])
                    } else {
                        s.write(a, &params[2..])
                    };
                    (e, Data::new())
                });
            }
            inst::ACTION => {
                out = each(self, &mut |s| {
                    (
                        if params.is_empty() {
                            s.action()
                        } else {
                            se::DATA_LENGTH
                        },
                        Data::new(),
                    )
                });
            }
            inst::FACTORY_RESET => {
                let option = params.first().copied();
                if broadcast && option == Some(0xFF) {
                    return out; // not performed for a broadcast Reset All
                }
                // the status goes out (from the old ID) before the reset
                let answers: Answers = targets
                    .iter()
                    .filter(|&&(i, a)| a && !broadcast && self.returns(i, inst::FACTORY_RESET))
                    .map(|&(i, _)| {
                        let number = match option {
                            _ if params.len() != 1 => se::DATA_LENGTH,
                            Some(0xFF | 0x01 | 0x02) => 0,
                            _ => se::DATA_RANGE,
                        };
                        (i, number, Data::new())
                    })
                    .collect();
                let framed = answers;
                if params.len() == 1 && matches!(option, Some(0xFF | 0x01 | 0x02)) {
                    let statuses = framed.clone();
                    for &(i, _) in &targets {
                        self.servos[i].factory_reset(params[0]);
                    }
                    return statuses;
                }
                return framed;
            }
            inst::REBOOT => {
                let answers: Answers = targets
                    .iter()
                    .filter(|&&(i, a)| a && !broadcast && self.returns(i, inst::REBOOT))
                    .map(|&(i, _)| {
                        (
                            i,
                            if params.is_empty() {
                                0
                            } else {
                                se::DATA_LENGTH
                            },
                            Data::new(),
                        )
                    })
                    .collect();
                if params.is_empty() {
                    // the alert bit of the status is the one before the reboot
                    let errs: Vec<u8> = answers.iter().map(|a| self.error_byte(a.0, a.1)).collect();
                    for &(i, _) in &targets {
                        self.servos[i].reboot();
                    }
                    return answers
                        .into_iter()
                        .zip(errs)
                        .map(|(a, e)| (a.0, e, a.2))
                        .collect();
                }
                return answers;
            }
            inst::CLEAR => out = each(self, &mut |s| (s.clear(params), Data::new())),
            inst::CONTROL_TABLE_BACKUP => {
                out = each(self, &mut |s| (s.backup(params), Data::new()))
            }
            inst::SYNC_READ
            | inst::SYNC_WRITE
            | inst::BULK_READ
            | inst::BULK_WRITE
            | inst::FAST_SYNC_READ
            | inst::FAST_BULK_READ => {
                if !broadcast {
                    return self.instruction_error(&targets, pkt.instruction);
                }
                return match pkt.instruction {
                    inst::SYNC_READ => self.sync_read_new(params),
                    inst::SYNC_WRITE => {
                        self.sync_write(params);
                        Answers::new()
                    }
                    inst::BULK_READ => self.bulk_read(params),
                    inst::BULK_WRITE => {
                        self.bulk_write(params);
                        Answers::new()
                    }
                    _ => Answers::new(), // fast reads: framed by `fast_read` in `receive_fast`
                };
            }
            _ => return self.instruction_error(&targets, pkt.instruction),
        }
        out
    }

    fn instruction_error(&self, targets: &[(usize, bool)], instruction: u8) -> Answers {
        targets
            .iter()
            .filter(|&&(i, a)| a && self.returns(i, instruction))
            .map(|&(i, _)| (i, se::INSTRUCTION, Data::new()))
            .collect()
    }

    #[link_section = ".text.eica_servo"]
    fn read_answer(&self, i: usize, a: u16, n: u16) -> Answer {
        let mut d = Data::new();
        match self.servos[i].read_into(a, n, &mut d) {
            Ok(()) => (i, 0, d),
            Err(e) => (i, e, Data::new()),
        }
    }

    fn sync_read_new(&self, params: &[u8]) -> Answers {
        let mut out = Answers::new();
        self.sync_read(params, &mut out);
        out
    }

    #[link_section = ".text.eica_servo"]
    fn sync_read(&self, params: &[u8], out: &mut Answers) {
        let Some((a, n)) = params.get(..4).and_then(addr_len) else {
            return;
        };
        let ids = self.ids();
        out.extend(
            params[4..]
                .iter()
                .filter_map(|&sid| ids.get(sid))
                .filter(|&i| self.returns(i, inst::SYNC_READ))
                .map(|i| self.read_answer(i, a, n)),
        );
    }

    #[link_section = ".text.eica_servo"]
    fn sync_write(&mut self, params: &[u8]) {
        let Some((a, n)) = params.get(..4).and_then(addr_len) else {
            return;
        };
        let size = usize::from(n) + 1;
        if n == 0 || (params.len() - 4) % size != 0 {
            return; // malformed: no status for a broadcast to report it in
        }
        let ids = self.ids();
        for rec in params[4..].chunks_exact(size) {
            if let Some(i) = ids.get(rec[0]) {
                self.servos[i].write(a, &rec[1..]);
            }
        }
    }

    fn bulk_read(&self, params: &[u8]) -> Answers {
        if params.is_empty() || params.len() % 5 != 0 {
            return Answers::new();
        }
        params
            .chunks_exact(5)
            .filter_map(|rec| {
                let i = self.by_id(rec[0])?;
                let (a, n) = addr_len(&rec[1..5])?;
                self.returns(i, inst::BULK_READ)
                    .then(|| self.read_answer(i, a, n))
            })
            .collect()
    }

    fn bulk_write(&mut self, params: &[u8]) {
        // parse the whole packet first: a malformed one is ignored as a whole
        let mut recs: Vec<(u8, u16, &[u8])> = Vec::new();
        let mut at = 0;
        while at < params.len() {
            let Some((a, n)) = params.get(at + 1..at + 5).and_then(addr_len) else {
                return;
            };
            let Some(data) = params.get(at + 5..at + 5 + usize::from(n)) else {
                return;
            };
            recs.push((params[at], a, data));
            at += 5 + usize::from(n);
        }
        for (sid, a, data) in recs {
            if let Some(i) = self.by_id(sid) {
                self.servos[i].write(a, data);
            }
        }
    }

    /// Fast Sync Read / Fast Bulk Read: one status packet (ID 0xFE) carrying, per servo,
    /// ERROR, ID, data and a CRC field; the packet's own CRC ends it.
    #[cold]
    pub fn fast_read(&self, pkt: &PacketView<'_>, t: f64) -> Option<Reply> {
        let answers: Answers = match pkt.instruction {
            inst::FAST_SYNC_READ => self.sync_read_new(&pkt.params),
            inst::FAST_BULK_READ => self.bulk_read(&pkt.params),
            _ => return None,
        };
        let first = answers.first()?;
        let size: usize = answers.iter().map(|a| 4 + a.2.len()).sum();
        let length = 1 + size; // INST, then per servo ERROR, ID, data, CRC (the last: the packet's)
        let mut data = p::HEADER.to_vec();
        data.push(p::BROADCAST_ID);
        data.extend_from_slice(&(length as u16).to_le_bytes());
        data.push(p::STATUS);
        // Not stuffed: the SDK reads fast status packets without removing stuffing.
        for (i, number, params) in &answers {
            data.push(self.error_byte(*i, *number));
            data.push(self.servos[*i].id());
            data.extend_from_slice(params);
            // each servo's CRC field: the CRC of the packet up to it (the last one is the
            // packet's own CRC)
            let crc = crate::crc16::checksum(&data);
            data.extend_from_slice(&crc.to_le_bytes());
        }
        let s = &self.servos[first.0];
        Some(Reply {
            start: t + s.return_delay_s(),
            data,
            servo_id: s.id(),
            packets: 1,
            late: false,
        })
    }

    pub fn now_s(&self) -> f64 {
        self.now()
    }
}

/// Servo index by ID (`u16::MAX`: none).
struct ById([u16; p::MAX_ID as usize + 1]);

impl ById {
    fn get(&self, sid: u8) -> Option<usize> {
        match *self.0.get(usize::from(sid))? {
            u16::MAX => None,
            i => Some(usize::from(i)),
        }
    }
}

fn addr_len(params: &[u8]) -> Option<(u16, u16)> {
    if params.len() != 4 {
        return None;
    }
    Some((
        u16::from_le_bytes([params[0], params[1]]),
        u16::from_le_bytes([params[2], params[3]]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bus() -> Bus {
        let specs: Vec<ServoSpec> = (1..=3).map(|i| ServoSpec::test(i, 1024, 3072)).collect();
        Bus::new(&specs, 0.005)
    }

    fn status(r: &Reply) -> p::Packet {
        p::decode(&r.data).unwrap()
    }

    #[test]
    fn ping_read_write() {
        let mut b = bus();
        let r = b.receive(&p::encode(2, inst::PING, &[]).unwrap(), 0.0, None, false);
        assert_eq!(status(&r[0]).params, [0xFC, 0x03, 48]);
        let w = p::encode(2, inst::WRITE, &[65, 0, 1]).unwrap();
        assert_eq!(status(&b.receive(&w, 0.0, None, false)[0]).error, 0);
        let rd = p::encode(2, inst::READ, &[65, 0, 1, 0]).unwrap();
        assert_eq!(status(&b.receive(&rd, 0.0, None, false)[0]).params, [1]);
        let bad = p::encode(2, inst::WRITE, &[65, 0, 7]).unwrap();
        assert_eq!(
            status(&b.receive(&bad, 0.0, None, false)[0]).error,
            se::DATA_RANGE
        );
    }

    #[test]
    fn sync_read_merges_equal_answers() {
        let mut b = bus();
        let sr = p::encode(p::BROADCAST_ID, inst::SYNC_READ, &[132, 0, 4, 0, 1, 2, 3]).unwrap();
        let r = b.receive(&sr, 0.0, None, true);
        assert_eq!((r.len(), r[0].packets), (1, 3));
    }

    #[test]
    fn a_sync_write_reaches_each_servo_by_the_id_it_had_when_the_packet_came() {
        // every servo takes its own record of the broadcast as it arrives: servo 1 becoming
        // 2 does not take servo 2's record too
        let mut b = bus();
        let sw = p::encode(p::BROADCAST_ID, inst::SYNC_WRITE, &[7, 0, 1, 0, 1, 2, 2, 3]).unwrap();
        assert!(b.receive(&sw, 0.0, None, true).is_empty());
        let ids: Vec<u8> = b.servos.iter().map(|s| s.id()).collect();
        assert_eq!(ids, [2, 3, 3]);
    }

    #[test]
    fn a_sync_read_answers_for_the_first_servo_of_a_shared_id() {
        let mut b = bus();
        b.servos[2].table[usize::from(addr::ID)] = 1;
        b.servos[2].table[usize::from(addr::LED)] = 1;
        let sr = p::encode(p::BROADCAST_ID, inst::SYNC_READ, &[65, 0, 1, 0, 1, 3]).unwrap();
        let r = b.receive(&sr, 0.0, None, true);
        assert_eq!(
            (r.len(), status(&r[0]).servo_id, status(&r[0]).params[0]),
            (1, 1, 0)
        );
    }

    #[test]
    fn action_without_reg_write_is_an_instruction_error() {
        let mut b = bus();
        let r = b.receive(&p::encode(1, inst::ACTION, &[]).unwrap(), 0.0, None, false);
        assert_eq!(status(&r[0]).error, se::INSTRUCTION);
    }

    proptest! {
        #[test]
        fn any_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..200), id in any::<u8>(), ins in any::<u8>(), params in proptest::collection::vec(any::<u8>(), 0..40)) {
            let mut b = bus();
            let _ = b.receive(&data, 0.0, None, true);
            if let Ok(pkt) = p::encode(id.min(0xFE), ins, &params) {
                let _ = b.receive(&pkt, 0.01, None, true);
            }
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;

    /// `cargo test --release -- --ignored --nocapture cycle_cost`: the servos' share of one
    /// 11-servo bus cycle (a figure to read, not an assertion).
    #[test]
    #[ignore]
    fn cycle_cost() {
        let specs: Vec<ServoSpec> = (1..=11).map(|i| ServoSpec::test(i, 0, 4095)).collect();
        let mut b = Bus::new(&specs, 0.005);
        let ids: Vec<u8> = (1..=11).collect();
        let mut sr = vec![116, 0, 20, 0];
        sr.extend(&ids);
        let sr = p::encode(p::BROADCAST_ID, inst::SYNC_READ, &sr).unwrap();
        let n: i32 = 20_000;
        let t0 = std::time::Instant::now();
        let mut total = 0;
        for k in 0..n {
            let mut sw = vec![116, 0, 4, 0];
            for &i in &ids {
                sw.push(i);
                sw.extend_from_slice(&(2000 + k % 100).to_le_bytes());
            }
            let sw = p::encode(p::BROADCAST_ID, inst::SYNC_WRITE, &sw).unwrap();
            let t = f64::from(k) * 0.005;
            b.receive(&sw, t, None, true);
            let r = b.receive(&sr, t + 0.0001, None, true);
            let (o, _, _) = crate::dynamixel::master::sort_status_block(&r[0].data, &ids, 20);
            total += o.len();
        }
        let us = t0.elapsed().as_secs_f64() / f64::from(n) * 1e6;
        println!("{us:.2} us per cycle (servos + master's sort), {total}");
    }
}
