//! The shipped sample `station.toml` must load and validate.

use std::path::Path;

use hrc_station::config::{BusPath, StationConfig, StationConfigError};

fn sample() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("station.toml")
}

#[test]
fn the_sample_config_is_valid() {
    let cfg = StationConfig::load(&sample()).unwrap();
    assert_eq!(cfg.bus.path, BusPath::Auto);
    assert_eq!(cfg.bus.joint_ids, [11, 12, 13, 14]);
    assert_eq!(cfg.layout.rank_place.len(), 5);
    assert_eq!(cfg.planner_config().protocol.hold_ms, 800);
    assert_eq!(cfg.camera_request().width, 640);
}

#[test]
fn a_missing_file_names_itself() {
    let err = StationConfig::load(Path::new("/nonexistent/station.toml")).unwrap_err();
    assert!(matches!(err, StationConfigError::Read { .. }));
    assert!(err.to_string().contains("/nonexistent/station.toml"));
}

#[test]
fn a_broken_file_gives_line_and_key() {
    let text = std::fs::read_to_string(sample())
        .unwrap()
        .replace("baud = 1000000", "baud = \"fast\"");
    let err = StationConfig::from_toml(Path::new("station.toml"), &text).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, StationConfigError::Parse { .. }), "{msg}");
    assert!(msg.contains("baud"), "{msg}");
}
