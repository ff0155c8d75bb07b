//! Fuzz the files the station reads at start-up: station.toml, the inspection log (JSON
//! lines, perhaps torn by a power cut), the skin calibration and the reference frame of the
//! empty scene (a PNG, decoded by the `image` crate within the station's size limits). Any
//! bytes give the contents or a typed error with the file's name, never a panic.
#![no_main]

use std::path::Path;

use hrc_station::setup::reference_file::{decode_png, encode_png};
use hrc_station::setup::palm_file::from_json;
use hrc_station::config::StationConfig;
use hrc_station::log::parse_log;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzzed");
    if let Ok(log) = parse_log(path, data) {
        let _ = log.warnings(path);
    }
    if let Ok(reference) = decode_png(path, data) {
        // A decoded reference is whole, and encodes again.
        assert_eq!(
            reference.rgb.len(),
            reference.width as usize * reference.height as usize * 3
        );
        let _ = encode_png(path, &reference);
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = StationConfig::from_toml(path, text);
        let _ = from_json(path, text);
    }
});
