//! The codec's ndarray ext (msgpack ext type 1): its payload is the msgpack array
//! `[dtype, shape, raw bytes]` (`eica_async/_core/codec.py`). Here its header is read
//! without Python; the array is made in `py_codec`.

/// An ndarray ext's payload read: the dtype's name, the shape, the raw bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header<'a> {
    pub dtype: &'a str,
    pub shape: Vec<i64>,
    pub data: &'a [u8],
}

/// The payload `data` as a 3-array of a string, an array of integers that fit in an `i64`,
/// and bytes, nothing after it (any msgpack spelling of those: fixed or sized headers);
/// `None` for anything else (a uint64 over `i64::MAX` included), which the caller hands to
/// the general reader (msgspec) for its verdict: this reader never refuses what it
/// accepts, so the two cannot disagree on a payload it takes.
pub fn ndarray_header(data: &[u8]) -> Option<Header<'_>> {
    let mut r = Reader { data, at: 0 };
    if r.array_len()? != 3 {
        return None;
    }
    let dtype = r.str()?;
    let dims = r.array_len()?;
    // each dimension takes a byte at least: a header claiming more is cut short
    if dims > r.left() {
        return None;
    }
    let mut shape = Vec::with_capacity(dims);
    for _ in 0..dims {
        shape.push(r.int()?);
    }
    let bytes = r.bin()?;
    if r.left() != 0 {
        return None;
    }
    Some(Header {
        dtype,
        shape,
        data: bytes,
    })
}

/// The number of bytes an array of `shape` with items of `itemsize` bytes holds; `None`
/// for a negative dimension or one that overflows.
pub fn array_bytes(shape: &[i64], itemsize: usize) -> Option<usize> {
    let mut n = itemsize;
    for &d in shape {
        n = n.checked_mul(usize::try_from(d).ok()?)?;
    }
    Some(n)
}

struct Reader<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn left(&self) -> usize {
        self.data.len() - self.at
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n)?;
        let out = self.data.get(self.at..end)?;
        self.at = end;
        Some(out)
    }

    fn byte(&mut self) -> Option<u8> {
        Some(self.take(1)?[0])
    }

    fn be<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.take(N)?.try_into().ok()
    }

    fn sized(&mut self, width: u8) -> Option<usize> {
        match width {
            1 => Some(usize::from(self.byte()?)),
            2 => Some(usize::from(u16::from_be_bytes(self.be()?))),
            _ => usize::try_from(u32::from_be_bytes(self.be()?)).ok(),
        }
    }

    fn array_len(&mut self) -> Option<usize> {
        match self.byte()? {
            b @ 0x90..=0x9f => Some(usize::from(b & 0x0f)),
            0xdc => self.sized(2),
            0xdd => self.sized(4),
            _ => None,
        }
    }

    fn str(&mut self) -> Option<&'a str> {
        let n = match self.byte()? {
            b @ 0xa0..=0xbf => usize::from(b & 0x1f),
            0xd9 => self.sized(1)?,
            0xda => self.sized(2)?,
            0xdb => self.sized(4)?,
            _ => return None,
        };
        std::str::from_utf8(self.take(n)?).ok()
    }

    fn bin(&mut self) -> Option<&'a [u8]> {
        let n = match self.byte()? {
            0xc4 => self.sized(1)?,
            0xc5 => self.sized(2)?,
            0xc6 => self.sized(4)?,
            _ => return None,
        };
        self.take(n)
    }

    fn int(&mut self) -> Option<i64> {
        let b = self.byte()?;
        Some(match b {
            0x00..=0x7f => i64::from(b),
            0xe0..=0xff => i64::from(b as i8),
            0xcc => i64::from(self.byte()?),
            0xcd => i64::from(u16::from_be_bytes(self.be()?)),
            0xce => i64::from(u32::from_be_bytes(self.be()?)),
            0xcf => i64::try_from(u64::from_be_bytes(self.be()?)).ok()?,
            0xd0 => i64::from(i8::from_be_bytes(self.be()?)),
            0xd1 => i64::from(i16::from_be_bytes(self.be()?)),
            0xd2 => i64::from(i32::from_be_bytes(self.be()?)),
            0xd3 => i64::from_be_bytes(self.be()?),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(dtype: &str, shape: &[u8], data: &[u8]) -> Vec<u8> {
        let mut out = vec![0x93, 0xa0 | dtype.len() as u8];
        out.extend_from_slice(dtype.as_bytes());
        out.extend_from_slice(shape);
        out.push(0xc4);
        out.push(data.len() as u8);
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn reads_what_the_encoder_writes() {
        let raw = header("<f8", &[0x92, 0x01, 0x03], &[0u8; 24]);
        let h = ndarray_header(&raw).unwrap();
        assert_eq!(h.dtype, "<f8");
        assert_eq!(h.shape, vec![1, 3]);
        assert_eq!(h.data.len(), 24);
        assert_eq!(array_bytes(&h.shape, 8), Some(24));
    }

    #[test]
    fn reads_every_int_spelling() {
        let raw = header(
            "|u1",
            &[
                0x96, 0xff, 0xcc, 0xff, 0xd1, 0x80, 0x00, 0xce, 0, 0, 1, 0, 0xd3, 0x80, 0, 0, 0, 0,
                0, 0, 0, 0x05,
            ],
            &[],
        );
        let h = ndarray_header(&raw).unwrap();
        assert_eq!(h.shape, vec![-1, 255, -32768, 256, i64::MIN, 5]);
        assert_eq!(array_bytes(&h.shape, 1), None);
    }

    #[test]
    fn leaves_everything_else_to_the_general_reader() {
        let good = header("<f8", &[0x91, 0x01], &[0u8; 8]);
        for cut in 0..good.len() {
            assert_eq!(ndarray_header(&good[..cut]), None, "cut at {cut}");
        }
        let mut trailing = good.clone();
        trailing.push(0xc0);
        assert_eq!(ndarray_header(&trailing), None);
        // a uint64 over i64::MAX, a float dimension, a str for the bytes, bad UTF-8
        let big = header("<f8", &[0x91, 0xcf, 0xff, 0, 0, 0, 0, 0, 0, 0], &[]);
        assert_eq!(ndarray_header(&big), None);
        assert_eq!(
            ndarray_header(&header("<f8", &[0x91, 0xca, 0, 0, 0, 0], &[])),
            None
        );
        let mut as_str = header("<f8", &[0x90], &[]);
        let n = as_str.len();
        as_str[n - 2] = 0xa0;
        as_str.pop();
        assert_eq!(ndarray_header(&as_str), None);
        assert_eq!(
            ndarray_header(&header("\u{e9}", &[0x90], &[])).map(|h| h.dtype),
            Some("\u{e9}")
        );
        let mut bad_utf8 = header("ab", &[0x90], &[]);
        bad_utf8[2] = 0xff;
        assert_eq!(ndarray_header(&bad_utf8), None);
        // an array32 claiming 2^32 dimensions allocates nothing
        let huge = header("<f8", &[0xdd, 0xff, 0xff, 0xff, 0xff], &[]);
        assert_eq!(ndarray_header(&huge), None);
        assert_eq!(ndarray_header(&[0x92, 0xa0, 0x90]), None);
    }

    #[test]
    fn never_panics_on_any_byte_string() {
        let good = header("<i4", &[0x92, 0x02, 0x01], &[1, 2, 3, 4, 5, 6, 7, 8]);
        for i in 0..good.len() {
            for b in 0..=255u8 {
                let mut v = good.clone();
                v[i] = b;
                let _ = ndarray_header(&v);
            }
        }
    }
}
