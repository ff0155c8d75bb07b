//! Fuzz the servo `Decoder`: arbitrary bytes in arbitrary chunks, a small capacity so
//! overflow paths run too; every packet found is parsed further (instruction requests,
//! fast-read splitting). Anything but a panic is fine.
#![no_main]

use hrc_core::servo::Decoder;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&shape, rest)) = data.split_first() else {
        return;
    };
    let capacity = 16 + usize::from(shape & 0x7F) * 4;
    let chunk = 1 + usize::from(shape >> 4);
    let mut status = Decoder::new(capacity);
    let mut instructions = Decoder::new(capacity);
    for piece in rest.chunks(chunk) {
        status.push(piece);
        while let Some(r) = status.poll_packet() {
            if let Ok(p) = r {
                assert!(p.params.len() + 11 <= capacity);
                for e in p.fast_read_entries(core::iter::repeat(usize::from(shape & 7))) {
                    let _ = e;
                }
            }
        }
        instructions.push(piece);
        while let Some(r) = instructions.poll_instruction() {
            if let Ok(p) = r {
                if let Ok(req) = p.request() {
                    let _ = format!("{req:?}");
                }
            }
        }
        assert!(status.buffered() <= status.capacity());
    }
});
