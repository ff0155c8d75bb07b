//! Fuzz the simulated bus: arbitrary instruction bytes at advancing times; every reply
//! must decode as a valid status packet.
#![no_main]

use hrc_core::servo::sim::{SimBus, SimConfig};
use hrc_core::servo::Decoder;
use hrc_core::time::Millis;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut bus = SimBus::new(SimConfig::default());
    let mut tx = Vec::new();
    for (k, piece) in data.chunks(24).enumerate() {
        bus.handle(Millis(k as u64 * 13), piece, &mut tx);
    }
    let mut d = Decoder::new(8192);
    for piece in tx.chunks(1024) {
        d.push(piece);
        while let Some(r) = d.poll_packet() {
            assert!(r.is_ok(), "{r:?}");
        }
    }
});
