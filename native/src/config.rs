//! `station.toml`: the station's configuration, parsed with serde and validated once at
//! start-up, so that a bad entry stops the station with a message naming it
//! (`layout.place.RB: unreachable: 412 mm from the base, reach is 380 mm`) instead of
//! surfacing mid-cycle.
//!
//! The `[recognizer]` table is the core's `RecognizerConfig`; `[protocol]` belongs to the
//! core's two-pose protocol and is carried through unparsed until its type lands.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use hrc_core::pose::{Pose, PoseKind};
use hrc_core::recognizer::RecognizerConfig;
use serde::{Deserialize, Serialize};

use crate::camera::{CameraRequest, FormatChoice};

/// The arm's reach from the shoulder axis, mm: upper arm 130.23 + forearm 124 + wrist to
/// tool point 126 (robot.md §3.2; the specification's "reach 380 mm").
pub const REACH_MM: f64 = 380.0;
/// The shoulder axis in the base frame, mm (robot.md §3.2, noetic/humble frame).
pub const SHOULDER_MM: [f64; 3] = [12.0, 0.0, 76.5];
/// Baud rates the XM430-W350 can be set to (Baud Rate(8), robot.md §2).
pub const XM430_BAUDS: [u32; 8] = [
    9_600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000,
];

/// The whole `station.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationConfig {
    /// `[camera]`.
    #[serde(default)]
    pub camera: CameraConfig,
    /// `[bus]`.
    #[serde(default)]
    pub bus: BusConfig,
    /// `[timings]`.
    #[serde(default)]
    pub timings: Timings,
    /// `[recognizer]`: the core's recogniser settings (missing keys take its defaults).
    #[serde(default)]
    pub recognizer: RecognizerConfig,
    /// `[protocol]`, passed to the core's two-pose protocol config (unparsed for now).
    #[serde(default = "empty_table")]
    pub protocol: toml::Value,
    /// `[layout]`: where things are on the table.
    pub layout: LayoutConfig,
}

fn empty_table() -> toml::Value {
    toml::Value::Table(toml::map::Map::new())
}

/// `[camera]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// The V4L2 device, e.g. `/dev/video0`.
    pub device: PathBuf,
    /// Preferred width (the nearest supported size is used).
    pub width: u32,
    /// Preferred height.
    pub height: u32,
    /// `auto`, `yuyv` or `mjpeg`.
    pub format: FormatChoice,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            device: PathBuf::from("/dev/video0"),
            width: 640,
            height: 480,
            format: FormatChoice::Auto,
        }
    }
}

/// Where the servo bus is: a serial device, or `auto` to find the U2D2 by its USB id.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "String", into = "String")]
pub enum BusPath {
    /// Find the U2D2 (FTDI 0403:6014) among the serial devices.
    Auto,
    /// This device.
    Path(PathBuf),
}

impl From<String> for BusPath {
    fn from(s: String) -> Self {
        if s == "auto" {
            BusPath::Auto
        } else {
            BusPath::Path(PathBuf::from(s))
        }
    }
}

impl From<BusPath> for String {
    fn from(b: BusPath) -> Self {
        match b {
            BusPath::Auto => "auto".to_owned(),
            BusPath::Path(p) => p.display().to_string(),
        }
    }
}

/// `[bus]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusConfig {
    /// `auto` or a device path.
    pub path: BusPath,
    /// Bits per second; one the servos support.
    pub baud: u32,
    /// IDs of joints 1–4 (base yaw, shoulder, elbow, wrist).
    pub joint_ids: [u8; 4],
    /// ID of the gripper servo.
    pub gripper_id: u8,
}

impl Default for BusConfig {
    fn default() -> Self {
        // robot.md §3.4: what ROBOTIS software uses.
        BusConfig {
            path: BusPath::Auto,
            baud: 1_000_000,
            joint_ids: [11, 12, 13, 14],
            gripper_id: 15,
        }
    }
}

/// `[timings]`: shell-side time limits, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timings {
    /// Longest wait for a camera frame before the camera counts as failed.
    pub frame_timeout_ms: u64,
    /// Longest wait for a servo status packet.
    pub servo_timeout_ms: u64,
    /// Period of the servo status poll.
    pub servo_poll_ms: u64,
}

impl Default for Timings {
    fn default() -> Self {
        Timings {
            frame_timeout_ms: 2000,
            servo_timeout_ms: 50,
            servo_poll_ms: 20,
        }
    }
}

/// A point on the table in the arm's base frame, millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointMm {
    /// Forward.
    pub x: f64,
    /// Left.
    pub y: f64,
    /// Up.
    pub z: f64,
}

impl PointMm {
    /// Distance from the shoulder axis, mm.
    #[must_use]
    pub fn distance_from_shoulder(self) -> f64 {
        let [sx, sy, sz] = SHOULDER_MM;
        ((self.x - sx).powi(2) + (self.y - sy).powi(2) + (self.z - sz).powi(2)).sqrt()
    }
}

/// `[layout]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutConfig {
    /// Where uninspected objects are picked up.
    pub pick: PointMm,
    /// Where the arm holds an object in front of the operator.
    pub present: PointMm,
    /// `[layout.place]`: where an object of each rank goes, keyed RA … RE.
    pub place: BTreeMap<String, PointMm>,
}

/// One invalid entry: which key, and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invalid {
    /// Dotted path of the entry, e.g. `layout.place.RB`.
    pub entry: String,
    /// What is wrong, with the actual and allowed values.
    pub reason: String,
}

impl fmt::Display for Invalid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.entry, self.reason)
    }
}

/// Why the configuration could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("config {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this schema (the message names the key and line).
    #[error("config {}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// toml's message, with line and column.
        message: String,
    },
    /// Entries are out of range.
    #[error("config {}: {}", path.display(), list(problems))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every invalid entry.
        problems: Vec<Invalid>,
    },
}

fn list(problems: &[Invalid]) -> String {
    let parts: Vec<String> = problems.iter().map(ToString::to_string).collect();
    parts.join("; ")
}

fn check_point(entry: &str, p: PointMm, out: &mut Vec<Invalid>) {
    let mut bad = |reason: String| {
        out.push(Invalid {
            entry: entry.to_owned(),
            reason,
        });
    };
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        bad(format!(
            "coordinates must be finite, got ({}, {}, {})",
            p.x, p.y, p.z
        ));
        return;
    }
    if p.z < 0.0 {
        bad(format!("below the table: z = {} mm, must be ≥ 0", p.z));
    }
    let d = p.distance_from_shoulder();
    if d > REACH_MM {
        bad(format!(
            "unreachable: {d:.0} mm from the base, reach is {REACH_MM:.0} mm"
        ));
    }
}

impl StationConfig {
    /// Parses TOML text. `path` only names the file in errors.
    ///
    /// # Errors
    /// [`ConfigError::Parse`] or [`ConfigError::Invalid`].
    pub fn from_toml(path: &Path, text: &str) -> Result<StationConfig, ConfigError> {
        let cfg: StationConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let problems = cfg.problems();
        if problems.is_empty() {
            Ok(cfg)
        } else {
            Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                problems,
            })
        }
    }

    /// Reads and validates a file.
    ///
    /// # Errors
    /// [`ConfigError`].
    pub fn load(path: &Path) -> Result<StationConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        StationConfig::from_toml(path, &text)
    }

    /// Every invalid entry (empty when the configuration is usable).
    #[must_use]
    pub fn problems(&self) -> Vec<Invalid> {
        let mut out = Vec::new();
        let mut bad = |entry: &str, reason: String| {
            out.push(Invalid {
                entry: entry.to_owned(),
                reason,
            });
        };
        let c = &self.camera;
        if c.device.as_os_str().is_empty() {
            bad("camera.device", "empty path".to_owned());
        }
        for (name, v, max) in [
            ("camera.width", c.width, 4096),
            ("camera.height", c.height, 4096),
        ] {
            if v == 0 || v > max {
                bad(name, format!("{v} is out of range 1..={max}"));
            }
        }
        let b = &self.bus;
        if !XM430_BAUDS.contains(&b.baud) {
            bad(
                "bus.baud",
                format!(
                    "{} is not a rate the XM430 supports ({XM430_BAUDS:?})",
                    b.baud
                ),
            );
        }
        if let BusPath::Path(p) = &b.path {
            if p.as_os_str().is_empty() {
                bad(
                    "bus.path",
                    "empty path (use \"auto\" to find the U2D2)".to_owned(),
                );
            }
        }
        let mut ids: Vec<(String, u8)> = b
            .joint_ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (format!("bus.joint_ids[{i}]"), id))
            .collect();
        ids.push(("bus.gripper_id".to_owned(), b.gripper_id));
        for (i, (name, id)) in ids.iter().enumerate() {
            if *id > 252 {
                bad(name, format!("ID {id} is out of range 0..=252"));
            }
            if let Some((other, _)) = ids.iter().take(i).find(|(_, o)| o == id) {
                bad(name, format!("ID {id} is already used by {other}"));
            }
        }
        let t = &self.timings;
        for (name, v) in [
            ("timings.frame_timeout_ms", t.frame_timeout_ms),
            ("timings.servo_timeout_ms", t.servo_timeout_ms),
            ("timings.servo_poll_ms", t.servo_poll_ms),
        ] {
            if v == 0 || v > 60_000 {
                bad(name, format!("{v} ms is out of range 1..=60000"));
            }
        }
        if !self.protocol.is_table() {
            bad(
                "protocol",
                format!("must be a table, got {}", self.protocol.type_str()),
            );
        }
        let l = &self.layout;
        check_point("layout.pick", l.pick, &mut out);
        check_point("layout.present", l.present, &mut out);
        for (key, p) in &l.place {
            let entry = format!("layout.place.{key}");
            match Pose::from_label(key) {
                Some(pose) if pose.kind() == PoseKind::Rank => check_point(&entry, *p, &mut out),
                _ => out.push(Invalid {
                    entry,
                    reason: "not a rank; places are keyed RA, RB, RC, RD, RE".to_owned(),
                }),
            }
        }
        for rank in Pose::ALL.iter().filter(|p| p.kind() == PoseKind::Rank) {
            if !l.place.contains_key(rank.label()) {
                out.push(Invalid {
                    entry: "layout.place".to_owned(),
                    reason: format!("no place for rank {}", rank.label()),
                });
            }
        }
        out
    }

    /// What to ask of the camera.
    #[must_use]
    pub fn camera_request(&self) -> CameraRequest {
        CameraRequest {
            width: self.camera.width,
            height: self.camera.height,
            format: self.camera.format,
            timeout: std::time::Duration::from_millis(self.timings.frame_timeout_ms),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
        [layout]
        pick = { x = 150, y = -150, z = 20 }
        present = { x = 200, y = 0, z = 220 }
        [layout.place]
        RA = { x = 150, y = 150, z = 20 }
        RB = { x = 100, y = 200, z = 20 }
        RC = { x = 50, y = 220, z = 20 }
        RD = { x = 0, y = 230, z = 20 }
        RE = { x = -50, y = 220, z = 20 }
    "#;

    fn parse(text: &str) -> Result<StationConfig, ConfigError> {
        StationConfig::from_toml(Path::new("station.toml"), text)
    }

    #[test]
    fn defaults_fill_everything_but_the_layout() {
        let cfg = parse(MINIMAL).unwrap();
        assert_eq!(cfg.camera, CameraConfig::default());
        assert_eq!(cfg.bus, BusConfig::default());
        assert_eq!(cfg.bus.path, BusPath::Auto);
        assert_eq!(cfg.recognizer, RecognizerConfig::default());
        assert!(parse("").is_err(), "a config without a layout is refused");
    }

    #[test]
    fn unreachable_place_is_named_with_distance_and_reach() {
        let text = MINIMAL.replace(
            "RB = { x = 100, y = 200, z = 20 }",
            "RB = { x = 300, y = 280, z = 20 }",
        );
        let err = parse(&text).unwrap_err();
        let msg = err.to_string();
        // (300-12, 280, 20-76.5) from the shoulder is 405.6 mm.
        assert!(
            msg.contains("layout.place.RB: unreachable: 406 mm from the base, reach is 380 mm"),
            "{msg}"
        );
    }

    #[test]
    fn every_bad_entry_is_reported() {
        let text = format!(
            "[camera]\nwidth = 0\n[bus]\nbaud = 12345\njoint_ids = [11, 12, 12, 14]\ngripper_id = 253\n{}",
            MINIMAL.replace("RE = { x = -50, y = 220, z = 20 }", "RX = { x = 0, y = 100, z = -5 }")
        );
        let Err(ConfigError::Invalid { problems, .. }) = parse(&text) else {
            panic!("expected Invalid");
        };
        let entries: Vec<&str> = problems.iter().map(|p| p.entry.as_str()).collect();
        for e in [
            "camera.width",
            "bus.baud",
            "bus.joint_ids[2]",
            "bus.gripper_id",
            "layout.place.RX",
            "layout.place",
        ] {
            assert!(entries.contains(&e), "{e} missing from {entries:?}");
        }
        let dup = problems
            .iter()
            .find(|p| p.entry == "bus.joint_ids[2]")
            .unwrap();
        assert!(dup.reason.contains("bus.joint_ids[1]"), "{}", dup.reason);
        let missing = problems.iter().find(|p| p.entry == "layout.place").unwrap();
        assert!(missing.reason.contains("RE"), "{}", missing.reason);
    }

    #[test]
    fn typos_are_named_by_the_parser() {
        let text = format!("[camera]\ndevise = \"/dev/video0\"\n{MINIMAL}");
        let msg = parse(&text).unwrap_err().to_string();
        assert!(msg.contains("devise"), "{msg}");
        let text = format!("[camera]\nformat = \"h264\"\n{MINIMAL}");
        let msg = parse(&text).unwrap_err().to_string();
        assert!(msg.contains("h264") || msg.contains("format"), "{msg}");
    }

    #[test]
    fn bus_path_accepts_auto_or_a_device() {
        let text = format!("[bus]\npath = \"/dev/ttyUSB1\"\n{MINIMAL}");
        assert_eq!(
            parse(&text).unwrap().bus.path,
            BusPath::Path(PathBuf::from("/dev/ttyUSB1"))
        );
    }

    #[test]
    fn passthrough_tables_are_kept() {
        let text =
            format!("[protocol]\nhold_ms = 600\n[recognizer]\nmax_work_width = 200\n{MINIMAL}");
        let cfg = parse(&text).unwrap();
        assert_eq!(
            cfg.protocol
                .get("hold_ms")
                .and_then(toml::Value::as_integer),
            Some(600)
        );
        assert_eq!(cfg.recognizer.max_work_width, 200);
        assert_eq!(
            cfg.recognizer.max_work_height,
            RecognizerConfig::default().max_work_height
        );
    }
}
