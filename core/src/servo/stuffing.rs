//! Byte stuffing: a body (INST … last parameter) must never contain a header, so the sender
//! inserts an extra `FD` after every `FF FF FD`, and the receiver drops it again.

use alloc::vec::Vec;

/// Tracks the last body bytes to see an `FF FF FD` run, for stuffing and unstuffing alike.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Run(u8);

impl Run {
    /// Feed one (unstuffed) body byte; true when it completed `FF FF FD`.
    pub(crate) fn step(&mut self, byte: u8) -> bool {
        self.0 = match (self.0, byte) {
            (2, 0xFD) => {
                self.0 = 0;
                return true;
            }
            (1 | 2, 0xFF) => 2,
            (_, 0xFF) => 1,
            _ => 0,
        };
        false
    }
}

/// Number of bytes `body` takes once stuffed.
#[must_use]
pub fn stuffed_len(body: &[u8]) -> usize {
    let mut run = Run::default();
    body.iter().map(|&b| if run.step(b) { 2 } else { 1 }).sum()
}

/// `body` with an `FD` inserted after every `FF FF FD`.
#[must_use]
pub fn stuff(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(body.len() + 4);
    let mut run = Run::default();
    for &b in body {
        out.push(b);
        if run.step(b) {
            out.push(0xFD);
        }
    }
    out
}

/// Remove stuffing in place; returns the new length. A raw `FF FF FD x` with `x != FD` (a
/// sender that does not stuff, like dynamixel-sdk 4.1.0 for instruction packets) is kept as
/// it is, so such bodies pass through unchanged unless they contain `FF FF FD FD` themselves,
/// which is inherently ambiguous.
pub fn unstuff_in_place(body: &mut [u8]) -> usize {
    let mut run = Run::default();
    let mut write = 0;
    let mut read = 0;
    while let Some(&b) = body.get(read) {
        read += 1;
        if let Some(slot) = body.get_mut(write) {
            *slot = b;
        }
        write += 1;
        if run.step(b) && body.get(read) == Some(&0xFD) {
            read += 1;
        }
    }
    write
}

/// `body` with stuffing removed.
#[must_use]
pub fn unstuff(body: &[u8]) -> Vec<u8> {
    let mut out = body.to_vec();
    let n = unstuff_in_place(&mut out);
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn manual_example() {
        // Write ID 1 addr 20 = 0xFFFDFFFF: body 03 14 00 FF FF FD FF.
        let body = [0x03, 0x14, 0x00, 0xFF, 0xFF, 0xFD, 0xFF];
        let stuffed = stuff(&body);
        assert_eq!(stuffed, [0x03, 0x14, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0xFF]);
        assert_eq!(stuffed_len(&body), 8);
        assert_eq!(unstuff(&stuffed), body);
    }

    #[test]
    fn runs_of_ff() {
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFF, 0xFD]),
            [0xFF, 0xFF, 0xFF, 0xFD, 0xFD]
        );
        assert_eq!(stuff(&[0xFF, 0xFD, 0xFF, 0xFF]), [0xFF, 0xFD, 0xFF, 0xFF]);
        assert_eq!(
            stuff(&[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]),
            [0xFF, 0xFF, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD]
        );
    }

    #[test]
    fn unstuffed_sender_passes_through() {
        // What dynamixel-sdk 4.1.0 actually sends for the value above.
        let raw = [0x03, 0x14, 0x00, 0xFF, 0xFF, 0xFD, 0xFF];
        assert_eq!(unstuff(&raw), raw);
    }

    fn header_free(v: &[u8]) -> bool {
        !v.windows(4).any(|w| w == [0xFF, 0xFF, 0xFD, 0x00])
    }

    proptest! {
        #[test]
        fn round_trip(body in proptest::collection::vec(
            prop_oneof![Just(0xFFu8), Just(0xFDu8), Just(0x00u8), any::<u8>()], 0..200)) {
            let s = stuff(&body);
            prop_assert_eq!(s.len(), stuffed_len(&body));
            prop_assert!(header_free(&s));
            prop_assert_eq!(unstuff(&s), body);
        }
    }
}
