//! Fuzz the assembly files read from outside: track files (`parse_tracks`, then every track
//! through the shipped hand model) and parameter files (`AssemblyParams::from_json`). The
//! first byte picks which. Anything but a panic is fine.
#![no_main]

use glam::Vec3;
use hrc_core::assembly::motion::image_track;
use hrc_core::assembly::params::AssemblyParams;
use hrc_core::assembly::tracks::parse_tracks;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = core::str::from_utf8(rest) else {
        return;
    };
    if which & 1 == 0 {
        let Ok(rows) = parse_tracks(text) else {
            return;
        };
        let Ok(params) = AssemblyParams::shipped() else {
            return;
        };
        if let Some(model) = &params.tracks {
            for r in rows {
                let _ = model.classify(&image_track(&r.pixels(960.0, 540.0)), Vec3::Z);
            }
        }
    } else if let Ok(p) = AssemblyParams::from_json(text) {
        let _ = p.to_json();
    }
});
