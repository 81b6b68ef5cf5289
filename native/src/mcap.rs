//! Reading a whole MCAP file's data section in one pass, every CRC checked: what a replay
//! reads before it publishes anything (`eica_async/record/_mcap_scan.py` is its Python seam).
//!
//! The scan walks the records (the MCAP specification's binary format, little-endian),
//! unpacks each chunk through the caller's `decompress` (the Python side keeps the
//! `zstandard`/`lz4` packages: no C library is built here), checks the chunk's CRC and the
//! data section's, and collects the message records as positions into their buffers; the
//! header, channel and metadata records are handed back whole for the caller to parse.
//! Message indexes are skipped: the data section's CRC covers them.

use std::collections::HashMap;
use std::fmt;

/// zlib's CRC-32 (MCAP's), with the CPU's carry-less multiply where it has one (`crc32fast`):
/// a replay checks ~12 MB of chunks and file.
fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

pub const MAGIC: &[u8] = b"\x89MCAP0\r\n";
pub const HEADER: u8 = 0x01;
pub const CHANNEL: u8 = 0x04;
pub const MESSAGE: u8 = 0x05;
pub const CHUNK: u8 = 0x06;
pub const METADATA: u8 = 0x0C;
pub const DATA_END: u8 = 0x0F;
const RECORD: usize = 9; // opcode, body length
const MESSAGE_FIXED: usize = 22; // channel id, sequence, log time, publish time

/// What is wrong with the file, or the caller's error from `decompress`.
#[derive(Debug, PartialEq)]
pub enum Failure<E> {
    Scan(String),
    Decompress(E),
}

impl<E: fmt::Display> fmt::Display for Failure<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Scan(what) => f.write_str(what),
            Failure::Decompress(e) => e.fmt(f),
        }
    }
}

fn fail<T, E>(what: String) -> Result<T, Failure<E>> {
    Err(Failure::Scan(what))
}

/// Where a record's body is: in the file (`buffer` None) or in the `buffer`-th chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    pub buffer: Option<usize>,
    pub start: usize,
    pub end: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MessageAt {
    pub channel: u16,
    pub sequence: u32,
    pub log_time: u64,
    /// the payload (the record's bytes after its fixed fields)
    pub data: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub message_encoding: String,
}

/// The data section: the other records to parse (opcode, body) in file order, the channels,
/// the messages in file order, and the chunks' uncompressed bytes the spans point into.
pub struct Found<B> {
    pub records: Vec<(u8, Span)>,
    pub channels: Vec<ChannelInfo>,
    pub messages: Vec<MessageAt>,
    pub chunks: Vec<B>,
}

impl<B: AsRef<[u8]>> Found<B> {
    pub fn bytes<'a>(&'a self, file: &'a [u8], span: Span) -> &'a [u8] {
        let buffer = match span.buffer {
            None => file,
            Some(i) => self.chunks[i].as_ref(),
        };
        &buffer[span.start..span.end]
    }

    /// The messages on channels of `encoding`, in (log time, sequence) order (stable: file
    /// order among equals); a message on a channel no record defines is an error.
    pub fn in_order(&self, encoding: &str) -> Result<Vec<(&ChannelInfo, &MessageAt)>, String> {
        let by_id: HashMap<u16, &ChannelInfo> = self.channels.iter().map(|c| (c.id, c)).collect();
        let mut out = Vec::with_capacity(self.messages.len());
        for m in &self.messages {
            match by_id.get(&m.channel) {
                Some(c) if c.message_encoding == encoding => out.push((*c, m)),
                Some(_) => {}
                None => return Err(format!("message on unknown channel {}", m.channel)),
            }
        }
        out.sort_by_key(|(_, m)| (m.log_time, m.sequence));
        Ok(out)
    }
}

/// Little-endian reads within one record's body; running short is an error naming `what`.
struct Body<'a> {
    data: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> Body<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        match self.pos.checked_add(n) {
            Some(end) if end <= self.data.len() => {
                let out = &self.data[self.pos..end];
                self.pos = end;
                Ok(out)
            }
            _ => Err(format!("a {} record too short for its fields", self.what)),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    fn u16(&mut self) -> Result<u16, String> {
        self.array().map(u16::from_le_bytes)
    }

    fn u32(&mut self) -> Result<u32, String> {
        self.array().map(u32::from_le_bytes)
    }

    fn u64(&mut self) -> Result<u64, String> {
        self.array().map(u64::from_le_bytes)
    }

    fn length(&mut self, n: u64) -> Result<&'a [u8], String> {
        let n = usize::try_from(n).map_err(|_| format!("a {} record's length", self.what))?;
        self.take(n)
    }

    fn string(&mut self) -> Result<&'a str, String> {
        let n = self.u32()?;
        let raw = self.length(u64::from(n))?;
        std::str::from_utf8(raw)
            .map_err(|_| format!("a {} record's string is not UTF-8", self.what))
    }
}

/// (opcode, start of the body, end of the record) at `pos` of `data`; `place` names what
/// `data` is in the error ("the file", "a chunk").
fn record_at(data: &[u8], pos: usize, place: &str) -> Result<(u8, usize, usize), String> {
    let body = pos + RECORD;
    if body > data.len() {
        return Err(format!("{place} ends inside a record header at byte {pos}"));
    }
    let opcode = data[pos];
    let mut length = [0u8; 8];
    length.copy_from_slice(&data[pos + 1..body]);
    let length = u64::from_le_bytes(length);
    match usize::try_from(length)
        .ok()
        .and_then(|n| body.checked_add(n))
    {
        Some(end) if end <= data.len() => Ok((opcode, body, end)),
        _ => Err(format!(
            "a record at byte {pos} runs past the end of {place} ({length} bytes)"
        )),
    }
}

fn channel_of(body: &[u8]) -> Result<ChannelInfo, String> {
    let mut b = Body {
        data: body,
        pos: 0,
        what: "channel",
    };
    let id = b.u16()?;
    let _schema = b.u16()?;
    let topic = b.string()?.to_owned();
    let message_encoding = b.string()?.to_owned();
    Ok(ChannelInfo {
        id,
        topic,
        message_encoding,
    })
}

/// The records of `data` (a whole MCAP file) up to its Data End, CRCs checked.
/// `decompress(compression, compressed, uncompressed_size)` unpacks a chunk's records
/// (it is not called for uncompressed chunks, `compression` empty).
pub fn scan<B, E, D>(data: &[u8], mut decompress: D) -> Result<Found<B>, Failure<E>>
where
    B: AsRef<[u8]>,
    D: FnMut(&str, &[u8], u64) -> Result<B, E>,
{
    if !data.starts_with(MAGIC) {
        return fail("no MCAP magic at the start of the file".into());
    }
    let mut found = Found {
        records: vec![],
        channels: vec![],
        messages: vec![],
        chunks: vec![],
    };
    let mut pos = MAGIC.len();
    loop {
        let (opcode, body, end) = record_at(data, pos, "the file").map_err(Failure::Scan)?;
        let span = Span {
            buffer: None,
            start: body,
            end,
        };
        match opcode {
            DATA_END => {
                let mut b = Body {
                    data: &data[body..end],
                    pos: 0,
                    what: "data end",
                };
                let crc = b.u32().map_err(Failure::Scan)?;
                if crc != 0 && crc32(&data[..pos]) != crc {
                    return fail("the data section fails its CRC".into());
                }
                return Ok(found);
            }
            CHUNK => chunk(data, body, end, &mut decompress, &mut found)?,
            _ => plain(opcode, &data[body..end], span, &mut found).map_err(Failure::Scan)?,
        }
        pos = end;
    }
}

fn chunk<B, E, D>(
    file: &[u8],
    body_start: usize,
    body_end: usize,
    decompress: &mut D,
    found: &mut Found<B>,
) -> Result<(), Failure<E>>
where
    B: AsRef<[u8]>,
    D: FnMut(&str, &[u8], u64) -> Result<B, E>,
{
    let mut b = Body {
        data: &file[body_start..body_end],
        pos: 0,
        what: "chunk",
    };
    let parsed = (|| {
        let _start_time = b.u64()?;
        let _end_time = b.u64()?;
        let size = b.u64()?;
        let crc = b.u32()?;
        let compression = b.string()?;
        let n = b.u64()?;
        let records = b.length(n)?;
        Ok::<_, String>((size, crc, compression, records))
    })();
    let (size, crc, compression, records) = parsed.map_err(Failure::Scan)?;
    // An uncompressed chunk is read where it is: its spans point into the file.
    let unpacked = if compression.is_empty() {
        None
    } else {
        Some(decompress(compression, records, size).map_err(Failure::Decompress)?)
    };
    let (bytes, buffer, base) = match &unpacked {
        None => (records, None, body_start + b.pos - records.len()),
        Some(out) => (out.as_ref(), Some(found.chunks.len()), 0),
    };
    if u64::try_from(bytes.len()).ok() != Some(size) {
        return fail(format!(
            "a chunk unpacks to {} bytes, its record says {size}",
            bytes.len()
        ));
    }
    if crc != 0 && crc32(bytes) != crc {
        return fail("a chunk fails its CRC".into());
    }
    let mut pos = 0;
    while pos < bytes.len() {
        let (opcode, start, end) = record_at(bytes, pos, "a chunk").map_err(Failure::Scan)?;
        if opcode == CHUNK {
            return fail("a chunk inside a chunk".into());
        }
        let span = Span {
            buffer,
            start: base + start,
            end: base + end,
        };
        plain(opcode, &bytes[start..end], span, found).map_err(Failure::Scan)?;
        pos = end;
    }
    if let Some(out) = unpacked {
        found.chunks.push(out);
    }
    Ok(())
}

/// A record that may stand inside a chunk or outside one (`span` locates `body`).
fn plain<B>(opcode: u8, body: &[u8], span: Span, found: &mut Found<B>) -> Result<(), String> {
    match opcode {
        MESSAGE => {
            if body.len() < MESSAGE_FIXED {
                return Err(format!("a message record of {} bytes", body.len()));
            }
            let mut b = Body {
                data: body,
                pos: 0,
                what: "message",
            };
            let channel = b.u16()?;
            let sequence = b.u32()?;
            let log_time = b.u64()?;
            let data = Span {
                start: span.start + MESSAGE_FIXED,
                ..span
            };
            found.messages.push(MessageAt {
                channel,
                sequence,
                log_time,
                data,
            });
        }
        CHANNEL => {
            found.channels.push(channel_of(body)?);
            found.records.push((opcode, span));
        }
        HEADER | METADATA => found.records.push((opcode, span)),
        _ => {} // schemas, message indexes, attachments...: not what a replay reads
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut out = vec![opcode];
        out.extend((body.len() as u64).to_le_bytes());
        out.extend(body);
        out
    }

    fn string(s: &str) -> Vec<u8> {
        let mut out = (s.len() as u32).to_le_bytes().to_vec();
        out.extend(s.as_bytes());
        out
    }

    fn channel(id: u16, topic: &str, encoding: &str) -> Vec<u8> {
        let mut body = id.to_le_bytes().to_vec();
        body.extend(0u16.to_le_bytes());
        body.extend(string(topic));
        body.extend(string(encoding));
        body.extend(0u32.to_le_bytes()); // empty metadata map
        record(CHANNEL, &body)
    }

    fn message(channel: u16, seq: u32, t: u64, data: &[u8]) -> Vec<u8> {
        let mut body = channel.to_le_bytes().to_vec();
        body.extend(seq.to_le_bytes());
        body.extend(t.to_le_bytes());
        body.extend(t.to_le_bytes());
        body.extend(data);
        record(MESSAGE, &body)
    }

    /// A chunk holding `records`, "compressed" as `compression` (the tests' decompress
    /// reverses the bytes for "rev").
    fn chunk_of(records: &[u8], compression: &str) -> Vec<u8> {
        let mut body = vec![0u8; 16];
        body.extend((records.len() as u64).to_le_bytes());
        body.extend(crc32(records).to_le_bytes());
        body.extend(string(compression));
        let packed: Vec<u8> = if compression.is_empty() {
            records.to_vec()
        } else {
            records.iter().rev().copied().collect()
        };
        body.extend((packed.len() as u64).to_le_bytes());
        body.extend(packed);
        record(CHUNK, &body)
    }

    fn file(compression: &str) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend(record(HEADER, &[string("eica"), string("test")].concat()));
        let mut inner = channel(1, "eica/r/sensor/a", "msgpack");
        inner.extend(message(1, 2, 50, b"second"));
        inner.extend(message(1, 1, 50, b"first"));
        inner.extend(channel(2, "json/eica/r/sensor/a", "json"));
        inner.extend(message(2, 3, 10, b"{}"));
        out.extend(chunk_of(&inner, compression));
        out.extend(message(1, 4, 5, b"")); // outside any chunk, earliest
        out.extend(record(0x07, &[0; 12])); // a message index: skipped
        let crc = crc32(&out);
        out.extend(record(DATA_END, &crc.to_le_bytes()));
        out
    }

    fn unreverse(_: &str, packed: &[u8], _: u64) -> Result<Vec<u8>, String> {
        Ok(packed.iter().rev().copied().collect())
    }

    fn topics_and_payloads(data: &[u8]) -> Vec<(String, u64, u32, Vec<u8>)> {
        let found = scan(data, unreverse).unwrap();
        let ordered = found.in_order("msgpack").unwrap();
        ordered
            .iter()
            .map(|(c, m)| {
                (
                    c.topic.clone(),
                    m.log_time,
                    m.sequence,
                    found.bytes(data, m.data).to_vec(),
                )
            })
            .collect()
    }

    #[test]
    fn crc32_is_zlibs() {
        // the CRC-32 catalogue's check value, and the empty input
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let long: Vec<u8> = (0..100_000u32).map(|i| (i * 7 % 251) as u8).collect();
        let slow = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);
        assert_eq!(crc32(&long), slow.checksum(&long));
    }

    #[test]
    fn messages_in_time_then_sequence_order_of_their_encoding() {
        for compression in ["", "rev"] {
            let data = file(compression);
            let topic = "eica/r/sensor/a".to_string();
            assert_eq!(
                topics_and_payloads(&data),
                vec![
                    (topic.clone(), 5, 4, vec![]),
                    (topic.clone(), 50, 1, b"first".to_vec()),
                    (topic, 50, 2, b"second".to_vec()),
                ]
            );
            let found = scan(&data, unreverse).unwrap();
            let opcodes: Vec<u8> = found.records.iter().map(|(op, _)| *op).collect();
            assert_eq!(opcodes, vec![HEADER, CHANNEL, CHANNEL]);
            assert_eq!(found.channels[1].message_encoding, "json");
        }
    }

    #[test]
    fn any_flipped_byte_or_cut_is_an_error_never_a_panic() {
        for compression in ["", "rev"] {
            let data = file(compression);
            for at in 0..data.len() {
                let mut bad = data.clone();
                bad[at] ^= 0x01;
                // the flip lands in a length, a CRC, a payload...: refused somewhere
                let refused = match scan(&bad, unreverse) {
                    Err(_) => true,
                    Ok(found) => found.in_order("msgpack").is_err(),
                };
                assert!(refused, "flip at {at} ({compression:?}) was accepted");
            }
            for cut in 0..data.len() {
                assert!(scan(&data[..cut], unreverse).is_err(), "cut at {cut}");
            }
        }
    }

    #[test]
    fn a_message_on_no_channel_and_a_short_message_are_named() {
        let mut data = MAGIC.to_vec();
        data.extend(message(9, 0, 0, b"x"));
        data.extend(record(DATA_END, &0u32.to_le_bytes()));
        let found = scan(&data, unreverse).unwrap();
        assert_eq!(
            found.in_order("msgpack").unwrap_err(),
            "message on unknown channel 9"
        );
        let mut short = MAGIC.to_vec();
        short.extend(record(MESSAGE, &[0; 21]));
        assert_eq!(
            scan(&short, unreverse).err(),
            Some(Failure::Scan("a message record of 21 bytes".into()))
        );
    }

    #[test]
    fn the_decompressor_s_error_comes_back_as_it_was() {
        let data = file("rev");
        let got = scan(&data, |_: &str, _: &[u8], _: u64| {
            Err::<Vec<u8>, _>("no lz4")
        })
        .err();
        assert_eq!(got, Some(Failure::Decompress("no lz4")));
    }
}
