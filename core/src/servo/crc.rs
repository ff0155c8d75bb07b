//! CRC-16 of Protocol 2.0: polynomial 0x8005, initial value 0, no reflection, no final XOR
//! (CRC-16/BUYPASS). Table driven; the table is built at compile time from the bitwise form.

const TABLE: [u16; 256] = make_table();

const fn make_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// Continue a CRC over `data` (start with 0). Used for the running CRC of Fast Sync Read.
#[must_use]
pub fn update(crc: u16, data: &[u8]) -> u16 {
    data.iter().fold(crc, |crc, &byte| {
        // The index is masked to 0..=255, the table's size.
        let index = usize::from(((crc >> 8) ^ u16::from(byte)) & 0xFF);
        (crc << 8) ^ TABLE[index]
    })
}

/// CRC-16 of `data` from the initial value 0.
#[must_use]
pub fn crc16(data: &[u8]) -> u16 {
    update(0, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn bitwise(data: &[u8]) -> u16 {
        let mut crc: u32 = 0;
        for &b in data {
            crc ^= u32::from(b) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 {
                    (crc << 1) ^ 0x8005
                } else {
                    crc << 1
                };
                crc &= 0xFFFF;
            }
        }
        crc as u16
    }

    #[test]
    fn check_value() {
        assert_eq!(crc16(b"123456789"), 0xFEE8);
    }

    #[test]
    fn manual_ping() {
        // FF FF FD 00 01 03 00 01 | 19 4E
        assert_eq!(
            crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]),
            0x4E19
        );
    }

    proptest! {
        #[test]
        fn table_matches_bitwise(data in proptest::collection::vec(any::<u8>(), 0..300)) {
            prop_assert_eq!(crc16(&data), bitwise(&data));
        }

        #[test]
        fn update_is_incremental(a in proptest::collection::vec(any::<u8>(), 0..64),
                                 b in proptest::collection::vec(any::<u8>(), 0..64)) {
            let mut all = a.clone();
            all.extend_from_slice(&b);
            prop_assert_eq!(update(crc16(&a), &b), crc16(&all));
        }
    }
}
