//! Fuzz the files the station reads at start-up: station.toml, the inspection log (JSON
//! lines, perhaps torn by a power cut) and the skin calibration. Any bytes give the
//! contents or a typed error with the file's name, never a panic.
#![no_main]

use std::path::Path;

use hrc_station::calibrate::from_json;
use hrc_station::config::StationConfig;
use hrc_station::inspection_log::parse_log;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzzed");
    if let Ok(log) = parse_log(path, data) {
        let _ = log.warnings(path);
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = StationConfig::from_toml(path, text);
        let _ = from_json(path, text);
    }
});
