//! Dynamixel Protocol 2.0 packets (ROBOTIS e-Manual, "Protocol 2.0"):
//!
//! ```text
//! FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM... | CRC_L CRC_H
//!                                 \-- LEN bytes (stuffed INST+PARAM, then CRC) --/
//! ```
//!
//! A status packet has INST = 0x55 and an ERROR byte first (bit 7: hardware alert, bits 0-6
//! an error number). Byte stuffing: inside INST+PARAM every `FF FF FD` is sent as
//! `FF FF FD FD`; LEN counts the stuffed bytes and the CRC covers the stuffed packet.
//! Nothing here panics on any input: every slice index is checked first.

use std::borrow::Cow;

use crate::crc16;

pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
pub const BROADCAST_ID: u8 = 0xFE;
pub const MAX_ID: u8 = 0xFC;
/// The SDK's RXPACKET_MAX_LEN: a longer LEN field is a framing error.
pub const MAX_LENGTH: usize = 1024;
pub const STATUS: u8 = 0x55;
pub const ALERT_BIT: u8 = 0x80;
const STUFF_FROM: [u8; 3] = [0xFF, 0xFF, 0xFD];

/// Instruction codes of Protocol 2.0.
pub mod inst {
    pub const PING: u8 = 0x01;
    pub const READ: u8 = 0x02;
    pub const WRITE: u8 = 0x03;
    pub const REG_WRITE: u8 = 0x04;
    pub const ACTION: u8 = 0x05;
    pub const FACTORY_RESET: u8 = 0x06;
    pub const REBOOT: u8 = 0x08;
    pub const CLEAR: u8 = 0x10;
    pub const CONTROL_TABLE_BACKUP: u8 = 0x20;
    pub const STATUS: u8 = 0x55;
    pub const SYNC_READ: u8 = 0x82;
    pub const SYNC_WRITE: u8 = 0x83;
    pub const FAST_SYNC_READ: u8 = 0x8A;
    pub const BULK_READ: u8 = 0x92;
    pub const BULK_WRITE: u8 = 0x93;
    pub const FAST_BULK_READ: u8 = 0x9A;
}

/// Error numbers of a status packet's ERROR byte (bits 0-6).
pub mod status_error {
    pub const RESULT_FAIL: u8 = 1;
    pub const INSTRUCTION: u8 = 2;
    pub const CRC: u8 = 3;
    pub const DATA_RANGE: u8 = 4;
    pub const DATA_LENGTH: u8 = 5;
    pub const DATA_LIMIT: u8 = 6;
    pub const ACCESS: u8 = 7;
}

/// A decoded packet, stuffing removed. `error` is the status ERROR byte (0 otherwise).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Packet {
    pub servo_id: u8,
    pub instruction: u8,
    pub params: Vec<u8>,
    pub error: u8,
}

/// A decoded packet whose parameters are borrowed from the bytes it was decoded from
/// unless they held stuffing: the servos execute an instruction without copying it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PacketView<'a> {
    pub servo_id: u8,
    pub instruction: u8,
    pub params: Cow<'a, [u8]>,
    pub error: u8,
}

impl PacketView<'_> {
    pub fn into_owned(self) -> Packet {
        Packet {
            servo_id: self.servo_id,
            instruction: self.instruction,
            params: self.params.into_owned(),
            error: self.error,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The CRC does not match.
    Crc,
    /// Bad header, length or stuffing, or a truncated packet.
    Framing,
    /// A packet that cannot be encoded (bad ID, too long).
    Invalid,
}

/// Why bytes are not a valid packet; `servo_id` as the (possibly corrupt) packet claims.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PacketError {
    pub kind: ErrorKind,
    pub message: String,
    pub servo_id: Option<u8>,
}

impl PacketError {
    fn framing(message: impl Into<String>, servo_id: Option<u8>) -> Self {
        PacketError {
            kind: ErrorKind::Framing,
            message: message.into(),
            servo_id,
        }
    }
}

/// Occurrences of FF FF FD cannot overlap (FD != FF), so a left-to-right scan is exactly
/// the byte-by-byte rule of the e-Manual.
pub fn find3(hay: &[u8], from: usize) -> Option<usize> {
    let h = hay.get(from..)?;
    // `j`: where an occurrence would end. A byte that is neither FF nor FD can be none of
    // an occurrence's three, so none ends within two bytes after it (Horspool's skip).
    let mut j = 2;
    while j < h.len() {
        match h[j] {
            0xFD if h[j - 2..j] == STUFF_FROM[..2] => return Some(from + j - 2),
            0xFD | 0xFF => j += 1,
            _ => j += 3,
        }
    }
    None
}

/// `region` with every FF FF FD followed by an extra FD.
pub fn stuff(region: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(region.len() + 4);
    let mut pos = 0;
    while let Some(i) = find3(region, pos) {
        out.extend_from_slice(&region[pos..i + 3]);
        out.push(0xFD);
        pos = i + 3;
    }
    out.extend_from_slice(&region[pos..]);
    out
}

/// The inverse of [`stuff`]; a lone FF FF FD (never made by `stuff`) is a framing error.
pub fn unstuff(region: &[u8]) -> Result<Vec<u8>, PacketError> {
    let mut out = Vec::with_capacity(region.len());
    let mut pos = 0;
    while let Some(i) = find3(region, pos) {
        if region.get(i + 3) != Some(&0xFD) {
            return Err(PacketError::framing(
                "unstuffed FF FF FD inside a packet",
                None,
            ));
        }
        out.extend_from_slice(&region[pos..i + 3]);
        pos = i + 4;
    }
    out.extend_from_slice(&region[pos..]);
    Ok(out)
}

/// A packet from `servo_id` whose INST+PARAM region is `parts`, concatenated: stuffed as
/// it is written (a matcher of FF FF FD over the raw bytes: the pattern cannot overlap
/// itself, so this is the left-to-right rule of `stuff`), then LEN and the CRC.
fn frame(servo_id: u8, parts: &[&[u8]]) -> Result<Vec<u8>, PacketError> {
    let raw: usize = parts.iter().map(|p| p.len()).sum();
    let mut out = Vec::with_capacity(9 + raw + raw / 3);
    frame_into(&mut out, servo_id, parts)?;
    Ok(out)
}

/// `frame`, appended to `out` (several packets in one buffer: a sync read's answers, back
/// to back). On an error `out` is left as it was.
#[link_section = ".text.eica_servo"]
fn frame_into(out: &mut Vec<u8>, servo_id: u8, parts: &[&[u8]]) -> Result<(), PacketError> {
    let at = out.len();
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[servo_id, 0, 0]);
    let region = at + 7;
    for part in parts {
        out.extend_from_slice(part);
    }
    // Copied whole, then stuffed only if it holds FF FF FD (few packets do): stuffing is
    // defined on the concatenated region, so this is `stuff` of it.
    if find3(&out[region..], 0).is_some() {
        let stuffed = stuff(&out[region..]);
        out.truncate(region);
        out.extend_from_slice(&stuffed);
    }
    let length = out.len() - region + 2;
    if length > MAX_LENGTH {
        out.truncate(at);
        return Err(PacketError {
            kind: ErrorKind::Invalid,
            message: format!("packet of {length} bytes is longer than {MAX_LENGTH}"),
            servo_id: Some(servo_id),
        });
    }
    out[at + 5..at + 7].copy_from_slice(&(length as u16).to_le_bytes());
    let crc = crc16::checksum(&out[at..]);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(())
}

/// An instruction packet to `servo_id` (0..=0xFE).
pub fn encode(servo_id: u8, instruction: u8, params: &[u8]) -> Result<Vec<u8>, PacketError> {
    let mut out = Vec::with_capacity(10 + params.len() + params.len() / 3);
    encode_into(&mut out, servo_id, instruction, params)?;
    Ok(out)
}

/// `encode`, appended to `out`; on an error `out` is left as it was.
#[link_section = ".text.eica_servo"]
pub fn encode_into(
    out: &mut Vec<u8>,
    servo_id: u8,
    instruction: u8,
    params: &[u8],
) -> Result<(), PacketError> {
    if servo_id > BROADCAST_ID {
        return Err(PacketError {
            kind: ErrorKind::Invalid,
            message: format!("servo id {servo_id} out of range"),
            servo_id: Some(servo_id),
        });
    }
    frame_into(out, servo_id, &[&[instruction], params])
}

/// A status packet from `servo_id` with ERROR byte `error`.
pub fn encode_status(servo_id: u8, error: u8, params: &[u8]) -> Result<Vec<u8>, PacketError> {
    frame(servo_id, &[&[STATUS, error], params])
}

/// `encode_status`, appended to `out`; on an error `out` is left as it was.
#[link_section = ".text.eica_servo"]
pub fn encode_status_into(
    out: &mut Vec<u8>,
    servo_id: u8,
    error: u8,
    params: &[u8],
) -> Result<(), PacketError> {
    frame_into(out, servo_id, &[&[STATUS, error], params])
}

/// Decode exactly one whole packet.
pub fn decode(packet: &[u8]) -> Result<Packet, PacketError> {
    decode_view(packet).map(PacketView::into_owned)
}

/// `decode`, the parameters borrowed from `packet` where they hold no stuffing.
#[link_section = ".text.eica_servo"]
pub fn decode_view(packet: &[u8]) -> Result<PacketView<'_>, PacketError> {
    if packet.len() < 10 || !packet.starts_with(&HEADER) {
        return Err(PacketError::framing("no Protocol 2.0 header", None));
    }
    let sid = packet[4];
    let length = usize::from(packet[5]) | usize::from(packet[6]) << 8;
    if !(3..=MAX_LENGTH).contains(&length) {
        return Err(PacketError::framing(
            format!("length field {length} out of range"),
            Some(sid),
        ));
    }
    if packet.len() != 7 + length {
        return Err(PacketError::framing(
            format!(
                "packet is {} bytes, length field says {}",
                packet.len(),
                7 + length
            ),
            Some(sid),
        ));
    }
    decode_framed(packet, sid, length)
}

/// Decode one packet whose header and length field were checked
/// (`3 <= length <= MAX_LENGTH`, `packet.len() == 7 + length`).
#[link_section = ".text.eica_servo"]
fn decode_framed(packet: &[u8], sid: u8, length: usize) -> Result<PacketView<'_>, PacketError> {
    let end = 5 + length;
    let (Some(body), Some(&lo), Some(&hi)) =
        (packet.get(..end), packet.get(end), packet.get(end + 1))
    else {
        return Err(PacketError::framing("truncated packet", Some(sid)));
    };
    if crc16::checksum(body) != u16::from(lo) | u16::from(hi) << 8 {
        return Err(PacketError {
            kind: ErrorKind::Crc,
            message: "CRC mismatch".into(),
            servo_id: Some(sid),
        });
    }
    // most packets hold no FF FF FD: their region is read in place
    let region: Cow<'_, [u8]> = if find3(&body[7..], 0).is_none() {
        Cow::Borrowed(&body[7..])
    } else {
        Cow::Owned(unstuff(&body[7..]).map_err(|mut e| {
            e.servo_id = Some(sid);
            e
        })?)
    };
    let (instruction, error, from) = match region.first() {
        None => {
            return Err(PacketError::framing(
                "packet without an instruction",
                Some(sid),
            ))
        }
        Some(&STATUS) => match region.get(1) {
            Some(&error) => (STATUS, error, 2),
            None => {
                return Err(PacketError::framing(
                    "status packet without an error byte",
                    Some(sid),
                ))
            }
        },
        Some(&instruction) => (instruction, 0, 1),
    };
    let params = match region {
        Cow::Borrowed(r) => Cow::Borrowed(&r[from..]),
        Cow::Owned(mut r) => {
            r.drain(..from);
            Cow::Owned(r)
        }
    };
    Ok(PacketView {
        servo_id: sid,
        instruction,
        params,
        error,
    })
}

/// One item of a byte stream: a packet, or why some bytes were not one.
pub type Item = Result<Packet, PacketError>;

/// Turns a byte stream into packets, resynchronising after garbage and bad packets: after
/// a bad packet the search resumes one byte past its header, so a corrupted length field
/// cannot swallow the good packets behind it.
#[derive(Clone, Debug, Default)]
pub struct StreamParser {
    buf: Vec<u8>,
    pub garbage_bytes: u64,
    pub crc_errors: u64,
    pub framing_errors: u64,
}

impl StreamParser {
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes buffered: the start of a packet not yet complete.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// The items completed by `data`, in stream order.
    pub fn feed(&mut self, data: &[u8]) -> Vec<Item> {
        let mut out = Vec::new();
        if self.buf.is_empty() {
            let keep = self.parse(data, &mut out, false);
            self.buf = data[keep..].to_vec();
        } else {
            let mut buf = std::mem::take(&mut self.buf);
            buf.extend_from_slice(data);
            let keep = self.parse(&buf, &mut out, false);
            buf.drain(..keep);
            self.buf = buf;
        }
        out
    }

    /// End of a read window: an unfinished packet is reported truncated, and the bytes after
    /// its header are searched again (they may hold whole packets).
    pub fn flush(&mut self) -> Vec<Item> {
        let mut out = Vec::new();
        let rest = std::mem::take(&mut self.buf);
        self.parse(&rest, &mut out, true);
        out
    }

    /// Parse `buf`; returns where the unconsumed tail starts.
    fn parse(&mut self, buf: &[u8], out: &mut Vec<Item>, last: bool) -> usize {
        let n = buf.len();
        let mut pos = 0;
        loop {
            let Some(i) = find_header(buf, pos) else {
                // Keep a possible header straddling this and the next chunk.
                let keep = if last {
                    n
                } else {
                    pos.max(n.saturating_sub(3))
                };
                self.garbage_bytes += (keep - pos) as u64;
                return keep;
            };
            self.garbage_bytes += (i - pos) as u64;
            pos = i;
            let avail = n - i;
            let sid = if avail > 4 { Some(buf[i + 4]) } else { None };
            let length = if avail >= 7 {
                usize::from(buf[i + 5]) | usize::from(buf[i + 6]) << 8
            } else {
                0
            };
            if avail >= 7 && !(3..=MAX_LENGTH).contains(&length) {
                self.framing_errors += 1;
                out.push(Err(PacketError::framing(
                    format!("length field {length} out of range"),
                    sid,
                )));
                pos = i + 1;
                continue;
            }
            if avail < 7 + length {
                if !last {
                    return pos;
                }
                self.framing_errors += 1;
                out.push(Err(PacketError::framing("truncated packet", sid)));
                pos = i + 1;
                continue;
            }
            match decode_framed(&buf[i..i + 7 + length], buf[i + 4], length) {
                Ok(p) => {
                    out.push(Ok(p.into_owned()));
                    pos = i + 7 + length;
                }
                Err(e) => {
                    if e.kind == ErrorKind::Crc {
                        self.crc_errors += 1;
                    } else {
                        self.framing_errors += 1;
                    }
                    out.push(Err(e));
                    pos = i + 1;
                }
            }
        }
    }
}

fn find_header(hay: &[u8], from: usize) -> Option<usize> {
    hay.get(from..)?
        .windows(4)
        .position(|w| w == HEADER)
        .map(|i| i + from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ping_of_the_e_manual() {
        let ping = encode(1, inst::PING, &[]).unwrap();
        assert_eq!(
            ping,
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
        let p = decode(&ping).unwrap();
        assert_eq!(
            (p.servo_id, p.instruction, p.params.len()),
            (1, inst::PING, 0)
        );
    }

    #[test]
    fn stuffing_example() {
        assert_eq!(
            stuff(&[1, 0xFF, 0xFF, 0xFD, 2]),
            [1, 0xFF, 0xFF, 0xFD, 0xFD, 2]
        );
        assert!(unstuff(&[0xFF, 0xFF, 0xFD, 2]).is_err());
        let pkt = encode(3, inst::WRITE, &[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]).unwrap();
        assert_eq!(
            decode(&pkt).unwrap().params,
            [0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]
        );
    }

    #[test]
    fn status_without_error_byte_is_framing() {
        let mut pkt = HEADER.to_vec();
        pkt.extend_from_slice(&[1, 3, 0, STATUS]);
        let crc = crc16::checksum(&pkt);
        pkt.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(decode(&pkt).unwrap_err().kind, ErrorKind::Framing);
    }

    #[test]
    fn bad_crc_then_good_packet_resynchronises() {
        let mut bad = encode(2, inst::PING, &[]).unwrap();
        bad[9] ^= 1;
        let good = encode_status(4, 0, &[1, 2, 3]).unwrap();
        let mut p = StreamParser::new();
        let items = p.feed(&[&[0u8, 1, 2][..], &bad, &good].concat());
        assert_eq!(items.len(), 2);
        assert_eq!(items[0].as_ref().unwrap_err().kind, ErrorKind::Crc);
        assert_eq!(items[1].as_ref().unwrap().params, [1, 2, 3]);
        // the 3 leading bytes, and the bad packet's 9 after its header (searched again)
        assert_eq!((p.garbage_bytes, p.crc_errors), (12, 1));
    }

    #[test]
    fn truncated_packet_reported_at_flush() {
        let good = encode(1, inst::PING, &[]).unwrap();
        let mut p = StreamParser::new();
        assert!(p.feed(&good[..8]).is_empty());
        assert_eq!(p.pending(), 8);
        let items = p.flush();
        assert_eq!(items.len(), 1);
        assert_eq!(items[0].as_ref().unwrap_err().message, "truncated packet");
    }

    proptest! {
        #[test]
        fn encode_decode_round_trip(id in 0u8..=0xFE, ins in any::<u8>(), params in proptest::collection::vec(any::<u8>(), 0..300)) {
            prop_assume!(ins != STATUS);
            let pkt = encode(id, ins, &params).unwrap();
            let back = decode(&pkt).unwrap();
            prop_assert_eq!(back, Packet { servo_id: id, instruction: ins, params, error: 0 });
        }

        #[test]
        fn a_packet_is_its_stuffed_region_framed(id in 0u8..=0xFE, ins in any::<u8>(), params in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFD), any::<u8>()], 0..300)) {
            // the e-Manual's construction, step by step: stuff INST+PARAM, then LEN, then CRC
            let region = stuff(&[&[ins][..], &params].concat());
            let mut want = HEADER.to_vec();
            want.push(id);
            want.extend_from_slice(&((region.len() + 2) as u16).to_le_bytes());
            want.extend_from_slice(&region);
            let crc = crc16::checksum(&want);
            want.extend_from_slice(&crc.to_le_bytes());
            prop_assert_eq!(encode(id, ins, &params).unwrap(), want);
        }

        #[test]
        fn find3_finds_the_first_occurrence_a_window_scan_finds(hay in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFD), any::<u8>()], 0..80), from in 0usize..90) {
            let want = hay.get(from..).and_then(|h| h.windows(3).position(|w| w == STUFF_FROM)).map(|i| i + from);
            prop_assert_eq!(find3(&hay, from), want);
        }

        #[test]
        fn stuff_unstuff_round_trip(region in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFD), any::<u8>()], 0..200)) {
            prop_assert_eq!(unstuff(&stuff(&region)).unwrap(), region);
        }

        #[test]
        fn any_bytes_never_panic(data in proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFD), Just(0), any::<u8>()], 0..400), cut in 0usize..400) {
            let _ = decode(&data);
            let mut p = StreamParser::new();
            let cut = cut.min(data.len());
            let _ = p.feed(&data[..cut]);
            let _ = p.feed(&data[cut..]);
            let _ = p.flush();
            prop_assert_eq!(p.pending(), 0);
        }

        #[test]
        fn chunking_does_not_change_the_packets(params in proptest::collection::vec(any::<u8>(), 0..60), cuts in proptest::collection::vec(0usize..200, 0..6)) {
            let stream = [encode_status(1, 0, &params).unwrap(), vec![0x00, 0xFF], encode(7, inst::READ, &params).unwrap()].concat();
            let whole: Vec<Item> = { let mut p = StreamParser::new(); let mut v = p.feed(&stream); v.extend(p.flush()); v };
            let mut p = StreamParser::new();
            let mut got = Vec::new();
            let mut at = 0;
            let mut cuts = cuts.into_iter().map(|c| c % (stream.len() + 1)).collect::<Vec<_>>();
            cuts.sort_unstable();
            for c in cuts { got.extend(p.feed(&stream[at..c.max(at)])); at = c.max(at); }
            got.extend(p.feed(&stream[at..]));
            got.extend(p.flush());
            prop_assert_eq!(got, whole);
        }
    }
}
