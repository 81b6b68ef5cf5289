//! CRC-16 of Dynamixel Protocol 2.0: polynomial 0x8005, init 0, no reflection
//! (CRC-16/UMTS, also called CRC-16/BUYPASS), through the `crc` crate's table.

use crc::{Crc, Table, CRC_16_UMTS};

// A static, not a const: a const's table would be copied to each use. Slice-by-16 tables
// (8 KiB): a status packet is ~31 bytes, a sync write ~70.
static DYNAMIXEL: Crc<u16, Table<16>> = Crc::<u16, Table<16>>::new(&CRC_16_UMTS);

/// The CRC of `data`.
pub fn checksum(data: &[u8]) -> u16 {
    DYNAMIXEL.checksum(data)
}

/// The CRC of `head ++ data`, given `init = checksum(head)`: a packet whose first bytes are
/// fixed is checked from the CRC of those bytes on.
pub fn continue_from(init: u16, data: &[u8]) -> u16 {
    // CRC_16_UMTS has no reflection and no final xor, so the register is the CRC itself.
    let mut digest = DYNAMIXEL.digest_with_initial(init);
    digest.update(data);
    digest.finalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_answer_of_the_e_manual() {
        // Ping of ID 1: FF FF FD 00 01 03 00 01 | 19 4E (low byte first).
        let body = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01];
        assert_eq!(checksum(&body), 0x4E19);
    }

    #[test]
    fn continuing_equals_the_whole() {
        let (a, b) = (b"\xff\xff\xfd\x00\x05", b"\x03\x07\x00\x02\x84\x00");
        let whole = [&a[..], &b[..]].concat();
        assert_eq!(continue_from(checksum(a), b), checksum(&whole));
    }
}

#[cfg(test)]
mod timing {
    /// `cargo test --release --lib -- --ignored --nocapture crc_tables`: a figure to read.
    #[test]
    #[ignore]
    fn crc_tables() {
        use crc::{Crc, Table, CRC_16_UMTS};
        static T1: Crc<u16> = Crc::<u16>::new(&CRC_16_UMTS);
        static T16: Crc<u16, Table<16>> = Crc::<u16, Table<16>>::new(&CRC_16_UMTS);
        let data: Vec<u8> = (0..31u8).collect();
        for _ in 0..2 {
            let t0 = std::time::Instant::now();
            let mut x = 0u16;
            for _ in 0..1_000_000 {
                x ^= T1.checksum(std::hint::black_box(&data));
            }
            let a = t0.elapsed();
            let t0 = std::time::Instant::now();
            for _ in 0..1_000_000 {
                x ^= T16.checksum(std::hint::black_box(&data));
            }
            println!(
                "31 bytes: table1 {:?}, table16 {:?} per 1e6 ({x})",
                a,
                t0.elapsed()
            );
        }
    }
}
