//! A simulated half-duplex serial link between the bus master and the servos, in virtual
//! time (`actors/robovie/link.py` is its Python face).
//!
//! A packet takes `bytes × 10 / baud` on the wire (8N1) and one packet is on the wire at a
//! time, so answers queue behind each other. Times are arguments: the link reads no clock.
//! The servos' side and the fault injector are closures, so the same link runs over the
//! native bus (no Python at all) or, when faults are configured, over Python hooks.

use std::borrow::Cow;

use std::convert::Infallible;

use super::bus::{Bus, Reply};
use super::master::Link;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkStats {
    pub bytes_to_bus: u64,
    pub bytes_to_host: u64,
    pub packets_to_bus: u64,
    pub packets_to_host: u64,
    pub dropped: u64,
    pub corrupted: u64,
    pub flushed_bytes: u64,
    /// Total time the wire carried data, s.
    pub busy_s: f64,
}

/// What the servos do with bytes that reached them: `(data, t, t_first, replies, spare)`,
/// the replies appended to `replies`; `spare` is a buffer to frame the first of them into.
pub type Servos<'a, E> =
    dyn FnMut(&[u8], f64, f64, &mut Vec<Reply>, &mut Vec<u8>) -> Result<(), E> + 'a;
/// A fault injector: `(data, t, to_bus)` → the bytes delivered (`None`: dropped).
pub type Impair<'a, E> = dyn FnMut(&[u8], f64, bool) -> Result<Option<Vec<u8>>, E> + 'a;

#[derive(Clone, Debug)]
pub struct SimLink {
    pub baud: u32,
    pub free_at: f64,
    pub stats: LinkStats,
    byte_s: f64,
    /// (first byte arrives, last byte arrives, bytes), sorted by arrival.
    rx: Vec<(f64, f64, Vec<u8>)>,
    /// The servos' replies to one packet, and a read answer's buffer handed back to the
    /// servos: a healthy cycle allocates nothing.
    replies: Vec<Reply>,
    spare: Vec<u8>,
}

impl SimLink {
    /// `baud` > 0 (the caller checks).
    pub fn new(baud: u32) -> Self {
        SimLink {
            baud,
            free_at: 0.0,
            stats: LinkStats::default(),
            byte_s: 10.0 / f64::from(baud),
            rx: Vec::new(),
            replies: Vec::new(),
            spare: Vec::new(),
        }
    }

    pub fn transfer_time(&self, nbytes: usize) -> f64 {
        nbytes as f64 * self.byte_s
    }

    /// Transmit `data` from the master from `t` (or when the wire is free); the time its
    /// last byte left. The servos' answers are queued for `read_until`.
    #[link_section = ".text.eica_servo"]
    pub fn send<E>(
        &mut self,
        data: &[u8],
        t: f64,
        servos: &mut Servos<'_, E>,
        mut impair: Option<&mut Impair<'_, E>>,
    ) -> Result<f64, E> {
        let start = if t > self.free_at { t } else { self.free_at };
        let n = data.len();
        let end = start + n as f64 * self.byte_s;
        self.free_at = end;
        self.stats.bytes_to_bus += n as u64;
        self.stats.packets_to_bus += 1;
        self.stats.busy_s += end - start;
        let delivered = match impair.as_deref_mut() {
            Some(f) => self.impaired(f, data, end, true)?.map(Cow::Owned),
            None => Some(Cow::Borrowed(data)),
        };
        if let Some(d) = delivered {
            let mut replies = std::mem::take(&mut self.replies);
            replies.clear();
            servos(&d, end, start, &mut replies, &mut self.spare)?;
            if !replies.is_empty() {
                self.schedule(&mut replies, impair)?;
            }
            self.replies = replies;
        }
        Ok(end)
    }

    fn impaired<E>(
        &mut self,
        f: &mut Impair<'_, E>,
        data: &[u8],
        t: f64,
        to_bus: bool,
    ) -> Result<Option<Vec<u8>>, E> {
        let got = f(data, t, to_bus)?;
        match &got {
            None => self.stats.dropped += 1,
            Some(d) if d.as_slice() != data => self.stats.corrupted += 1,
            Some(_) => {}
        }
        Ok(got)
    }

    #[link_section = ".text.eica_servo"]
    fn schedule<E>(
        &mut self,
        replies: &mut Vec<Reply>,
        mut impair: Option<&mut Impair<'_, E>>,
    ) -> Result<(), E> {
        let byte_s = self.byte_s;
        let mut resort = false;
        for r in replies.drain(..) {
            if r.packets > 1 && impair.is_some() {
                // Each packet of a block can be dropped or corrupted on its own.
                let size = r.data.len() / r.packets as usize;
                let mut parts = (0..r.packets as usize)
                    .map(|i| Reply {
                        start: r.start,
                        data: r.data[i * size..(i + 1) * size].to_vec(),
                        servo_id: 0,
                        packets: 1,
                        late: false,
                    })
                    .collect();
                self.schedule(&mut parts, impair.as_deref_mut())?;
                continue;
            }
            if r.late {
                // Sent after the master's time-out; its next flush discards it, so it is not
                // modelled as holding the wire.
                let t1 = r.start + r.data.len() as f64 * byte_s;
                self.rx.push((r.start, t1, r.data));
                resort = true;
                continue;
            }
            let start = if r.start > self.free_at {
                r.start
            } else {
                self.free_at
            };
            let nbytes = r.data.len();
            let end = start + nbytes as f64 * byte_s;
            self.free_at = end;
            self.stats.bytes_to_host += nbytes as u64;
            self.stats.packets_to_host += u64::from(r.packets);
            self.stats.busy_s += end - start;
            let got = match impair.as_deref_mut() {
                Some(f) => self.impaired(f, &r.data, end, false)?,
                None => Some(r.data),
            };
            if let Some(got) = got {
                resort = resort || self.rx.last().is_some_and(|c| c.1 > end);
                self.rx.push((start, end, got));
            }
        }
        if resort {
            self.rx.sort_by(|a, b| a.1.total_cmp(&b.1)); // stable, as Python's sort
        }
        Ok(())
    }

    /// Bytes that arrived by `deadline`, and when the last of them arrived (-1: none). A
    /// packet still on the wire at the deadline is cut where the deadline fell (its rest is
    /// flushed by the next `clear_rx`).
    pub fn read_until(&mut self, deadline: f64) -> (Vec<u8>, f64) {
        let mut out = Vec::new();
        let last = self.read_into(deadline, &mut out);
        (out, last)
    }

    /// `read_until`, the bytes appended to `out`.
    #[link_section = ".text.eica_servo"]
    pub fn read_into(&mut self, deadline: f64, out: &mut Vec<u8>) -> f64 {
        let Some(first) = self.rx.first() else {
            return -1.0;
        };
        if first.1 > deadline && first.0 >= deadline {
            return -1.0;
        }
        let byte_s = self.byte_s;
        let mut last = -1.0;
        let spare = &mut self.spare;
        // in arrival order: what arrived is taken, a packet cut keeps its rest
        self.rx.retain_mut(|(t0, t1, data)| {
            if *t1 <= deadline {
                out.extend_from_slice(data);
                last = *t1;
                if data.capacity() > spare.capacity() {
                    *spare = std::mem::take(data);
                }
                false
            } else if *t0 < deadline {
                let n = (((deadline - *t0) / byte_s) as usize).min(data.len());
                out.extend_from_slice(&data[..n]);
                data.drain(..n);
                *t0 = deadline;
                last = deadline;
                true
            } else {
                true
            }
        });
        last
    }

    /// Drop whatever is waiting (late answers): the SDK's `clearPort` before each packet.
    pub fn clear_rx(&mut self) -> usize {
        let n: usize = self.rx.iter().map(|c| c.2.len()).sum();
        self.stats.flushed_bytes += n as u64;
        self.rx.clear();
        n
    }
}

/// A `SimLink` over a native `Bus`, fault-free: the master's link with no Python at all.
pub struct SimPort<'a> {
    pub link: &'a mut SimLink,
    pub bus: &'a mut Bus,
}

impl Link for SimPort<'_> {
    type Error = Infallible;

    fn send(&mut self, data: &[u8], t: f64) -> Result<f64, Infallible> {
        let bus = &mut *self.bus;
        let mut servos =
            |d: &[u8], t: f64, t_first: f64, out: &mut Vec<Reply>, spare: &mut Vec<u8>| {
                bus.receive_into(d, t, Some(t_first), true, out, spare);
                Ok(())
            };
        self.link.send(data, t, &mut servos, None)
    }

    fn read_until(&mut self, deadline: f64, out: &mut Vec<u8>) -> Result<f64, Infallible> {
        Ok(self.link.read_into(deadline, out))
    }

    fn clear_rx(&mut self) -> Result<usize, Infallible> {
        Ok(self.link.clear_rx())
    }

    fn transfer_time(&mut self, nbytes: usize) -> Result<f64, Infallible> {
        Ok(self.link.transfer_time(nbytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn echo(replies: Vec<Reply>) -> Box<Servos<'static, Infallible>> {
        Box::new(move |_, _, _, out, _| {
            out.extend(replies.iter().cloned());
            Ok(())
        })
    }

    fn reply(start: f64, data: &[u8], packets: u32, late: bool) -> Reply {
        Reply {
            start,
            data: data.to_vec(),
            servo_id: 1,
            packets,
            late,
        }
    }

    #[test]
    fn answers_queue_behind_each_other_and_are_cut_at_the_deadline() {
        let mut link = SimLink::new(1_000_000); // 10 us a byte
        let mut servos = echo(vec![
            reply(0.0, &[1; 10], 1, false),
            reply(0.0, &[2; 10], 1, false),
        ]);
        let end = link.send(&[0; 10], 0.0, &mut servos, None).unwrap();
        assert!((end - 1e-4).abs() < 1e-12);
        assert!((link.free_at - 3e-4).abs() < 1e-12);
        let (got, last) = link.read_until(2.55e-4);
        assert_eq!(got.len(), 15);
        assert!((last - 2.55e-4).abs() < 1e-12);
        assert_eq!(link.clear_rx(), 5);
        assert_eq!(link.stats.flushed_bytes, 5);
        assert_eq!(link.read_until(1.0), (Vec::new(), -1.0));
    }

    #[test]
    fn late_answers_do_not_hold_the_wire_and_blocks_split_under_faults() {
        let mut link = SimLink::new(1_000_000);
        let mut servos = echo(vec![reply(0.05, &[3; 4], 1, true)]);
        link.send(&[0; 10], 0.0, &mut servos, None).unwrap();
        assert!((link.free_at - 1e-4).abs() < 1e-12);
        let mut seen = Vec::new();
        let mut drop_first = |d: &[u8], _t: f64, to_bus: bool| -> Result<_, Infallible> {
            seen.push((d.to_vec(), to_bus));
            Ok(if d == [7, 7] { None } else { Some(d.to_vec()) })
        };
        let mut servos = echo(vec![reply(1.0, &[7, 7, 8, 8], 2, false)]);
        link.clear_rx();
        link.send(&[0; 2], 1.0, &mut servos, Some(&mut drop_first))
            .unwrap();
        assert_eq!(seen.len(), 3);
        assert_eq!(link.stats.dropped, 1);
        assert_eq!(link.read_until(2.0).0, [8, 8]);
    }
}
