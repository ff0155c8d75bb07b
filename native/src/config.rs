//! `station.toml`: the station's configuration, parsed with serde and validated once at
//! start-up, so that a bad entry stops the station with a message naming it
//! (`layout.rank_place.RB + material 7: unreachable: wrist 412 mm from the shoulder, reach is
//! 254 mm`) instead of surfacing mid-cycle.
//!
//! The core's own config types are embedded as they are: `[recognizer]` is
//! `RecognizerConfig`, `[protocol]` is `ProtocolConfig`, `[planner]` the rest of
//! `PlannerConfig` and `[layout]` is `StationLayout`, validated by its own `validate`
//! against the planner's joint limits; `[recognizer]` by `RecognizerConfig::problems`
//! (`recognizer.background.min_difference: 0 is out of range 1..=765`). Missing keys take the core's defaults. `[skin]` is
//! the shell's own: where the operator's skin calibration (`hrc-station calibrate`) is;
//! so is `[camera] background`, the reference frame of the empty scene
//! (`hrc-station background`).

use crate::camera::{CameraRequest, FormatChoice};
use hrc_core::arm::IkError;
use hrc_core::planner::{GripperSetting, LayoutError, PlannerConfig, StationLayout, Target};
use hrc_core::pose::{Pose, PoseKind};
use hrc_core::protocol::ProtocolConfig;
use hrc_core::recognizer::{ConfigError as RecognizerConfigError, RecognizerConfig};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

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
    /// `[recognizer]`: the core's recogniser settings.
    #[serde(default)]
    pub recognizer: RecognizerConfig,
    /// `[skin]`: the operator's skin calibration.
    #[serde(default)]
    pub skin: SkinConfig,
    /// `[protocol]`: the two-pose protocol (hold, gap, cancel and timeout times).
    #[serde(default)]
    pub protocol: ProtocolConfig,
    /// `[planner]`: limits, speeds and time-outs of the cycle (its `protocol` is replaced by
    /// the `[protocol]` table).
    #[serde(default)]
    pub planner: PlannerConfig,
    /// `[layout]`: where things are in the cell.
    #[serde(default)]
    pub layout: StationLayout,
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
    /// The reference frame of the empty scene `hrc-station background` wrote (a PNG of the
    /// camera's frame size); relative paths are taken from the config file's directory.
    /// `None`: frames are read without one.
    pub background: Option<PathBuf>,
}

impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            device: PathBuf::from("/dev/video0"),
            width: 640,
            height: 480,
            format: FormatChoice::Auto,
            background: None,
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

/// `[timings]`: shell-side time limits, milliseconds. (Servo reply timeouts are not a
/// setting: the driver derives them from the packet sizes, the baud rate and the adapter's
/// latency timer.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Timings {
    /// Longest wait for a camera frame before the camera counts as failed.
    pub frame_timeout_ms: u64,
    /// Period of the servo status poll.
    pub servo_poll_ms: u64,
}

impl Default for Timings {
    fn default() -> Self {
        Timings {
            frame_timeout_ms: 2000,
            servo_poll_ms: 20,
        }
    }
}

/// `[skin]`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkinConfig {
    /// The skin calibration file `hrc-station calibrate` wrote; relative paths are taken
    /// from the config file's directory. `None`: the population skin prior.
    pub calibration: Option<PathBuf>,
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
pub enum StationConfigError {
    /// The file could not be read.
    #[error("config {}: {reason}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        reason: std::io::Error,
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

fn target_entry(t: Target) -> String {
    let rank_index = |r: Pose| Pose::ALL.iter().position(|p| *p == r).unwrap_or(0);
    let material_index = |m: Pose| {
        Pose::ALL
            .iter()
            .filter(|p| p.kind() == PoseKind::Material)
            .position(|p| *p == m)
            .unwrap_or(0)
    };
    match t {
        Target::Home => "layout.home".to_owned(),
        Target::PickApproach => "layout.pick (its approach, approach_height_mm above)".to_owned(),
        Target::Pick => "layout.pick".to_owned(),
        Target::Present => "layout.present".to_owned(),
        Target::PlaceApproach { rank, material } => format!(
            "layout.rank_place[{}] ({}) + material_offset_mm[{}] (material {}), its approach",
            rank_index(rank),
            rank.label(),
            material_index(material),
            material.label()
        ),
        Target::Place { rank, material } => format!(
            "layout.rank_place[{}] ({}) + material_offset_mm[{}] (material {})",
            rank_index(rank),
            rank.label(),
            material_index(material),
            material.label()
        ),
        Target::UnresolvedApproach => {
            "layout.unresolved (its approach, approach_height_mm above)".to_owned()
        }
        Target::Unresolved => "layout.unresolved".to_owned(),
        other => format!("layout ({other:?})"),
    }
}

fn ik_reason(e: &IkError) -> String {
    match *e {
        IkError::Unreachable {
            distance_mm,
            reach_mm,
        } => format!(
            "unreachable: wrist {distance_mm:.0} mm from the shoulder, reach is {reach_mm:.0} mm"
        ),
        IkError::TooClose {
            distance_mm,
            min_mm,
        } => format!(
            "unreachable: wrist {distance_mm:.0} mm from the shoulder, closest is {min_mm:.0} mm"
        ),
        IkError::BelowFloor { z_mm, min_z_mm } => {
            format!("below the floor: z = {z_mm:.0} mm, floor is {min_z_mm:.0} mm")
        }
        ref other => format!("unreachable: {other}"),
    }
}

/// The layout error as an entry of the config file.
fn layout_invalid(e: &LayoutError) -> Invalid {
    match e {
        LayoutError::Unreachable { entry, error } => Invalid {
            entry: target_entry(*entry),
            reason: ik_reason(error),
        },
        LayoutError::Path { from, to, error } => Invalid {
            entry: target_entry(*to),
            reason: format!(
                "the move from {} cannot be planned: {error}",
                target_entry(*from)
            ),
        },
        LayoutError::Gripper { setting, .. } => Invalid {
            entry: match setting {
                GripperSetting::Open => "layout.gripper_open_mm".to_owned(),
                _ => "layout.gripper_grip_mm".to_owned(),
            },
            reason: e.to_string(),
        },
        LayoutError::ApproachHeight { .. } => Invalid {
            entry: "layout.approach_height_mm".to_owned(),
            reason: e.to_string(),
        },
        other => Invalid {
            entry: "layout".to_owned(),
            reason: other.to_string(),
        },
    }
}

/// A recogniser setting out of range as an entry of the config file.
fn recognizer_invalid(e: &RecognizerConfigError) -> Invalid {
    let reason = match *e {
        RecognizerConfigError::NotFinite {
            value, min, max, ..
        } => format!("{value} is not a finite number in {min}..={max}"),
        RecognizerConfigError::OutOfRange {
            value, min, max, ..
        } => format!("{value} is out of range {min}..={max}"),
        RecognizerConfigError::IntegerOutOfRange {
            value, min, max, ..
        } => format!("{value} is out of range {min}..={max}"),
        RecognizerConfigError::Reversed {
            low,
            high_field,
            high,
            ..
        } => format!("{low} is above recognizer.{high_field} ({high})"),
        RecognizerConfigError::SkinPrior { error } => error.to_string(),
        ref other => other.to_string(),
    };
    Invalid {
        entry: format!("recognizer.{}", e.field()),
        reason,
    }
}

impl StationConfig {
    /// Parses TOML text. `path` only names the file in errors.
    ///
    /// # Errors
    /// [`StationConfigError::Parse`] or [`StationConfigError::Invalid`].
    pub fn from_toml(path: &Path, text: &str) -> Result<StationConfig, StationConfigError> {
        let cfg: StationConfig = toml::from_str(text).map_err(|e| StationConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let problems = cfg.problems();
        if problems.is_empty() {
            Ok(cfg)
        } else {
            Err(StationConfigError::Invalid {
                path: path.to_path_buf(),
                problems,
            })
        }
    }

    /// Reads and validates a file. A relative `skin.calibration` or `camera.background` is
    /// made relative to the file's directory, so the station finds it from any working
    /// directory.
    ///
    /// # Errors
    /// [`StationConfigError`].
    pub fn load(path: &Path) -> Result<StationConfig, StationConfigError> {
        let text = std::fs::read_to_string(path).map_err(|reason| StationConfigError::Read {
            path: path.to_path_buf(),
            reason,
        })?;
        let mut cfg = StationConfig::from_toml(path, &text)?;
        if let Some(dir) = path.parent() {
            for file in [
                cfg.skin.calibration.as_mut(),
                cfg.camera.background.as_mut(),
            ]
            .into_iter()
            .flatten()
            {
                *file = dir.join(&*file);
            }
        }
        Ok(cfg)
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
            ("timings.servo_poll_ms", t.servo_poll_ms),
        ] {
            if v == 0 || v > 60_000 {
                bad(name, format!("{v} ms is out of range 1..=60000"));
            }
        }
        for (name, file, without) in [
            (
                "skin.calibration",
                &self.skin.calibration,
                "to use the built-in skin model",
            ),
            (
                "camera.background",
                &c.background,
                "to read frames without a reference",
            ),
        ] {
            if file.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
                bad(name, format!("empty path (remove the key {without})"));
            }
        }
        out.extend(self.recognizer.problems().iter().map(recognizer_invalid));
        if let Err(e) = self.layout.validate(&self.planner.limits) {
            out.push(layout_invalid(&e));
        }
        out
    }

    /// The planner's configuration with the `[protocol]` table in it.
    #[must_use]
    pub fn planner_config(&self) -> PlannerConfig {
        PlannerConfig {
            protocol: self.protocol.clone(),
            ..self.planner.clone()
        }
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

    fn parse(text: &str) -> Result<StationConfig, StationConfigError> {
        StationConfig::from_toml(Path::new("station.toml"), text)
    }

    /// The message of the error `text` gives.
    fn parse_error(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn an_empty_file_is_the_core_defaults() {
        let cfg = parse("").unwrap();
        assert_eq!(cfg.camera, CameraConfig::default());
        assert_eq!(cfg.bus, BusConfig::default());
        assert_eq!(cfg.bus.path, BusPath::Auto);
        assert_eq!(cfg.recognizer, RecognizerConfig::default());
        assert_eq!(cfg.layout, StationLayout::default());
        assert_eq!(cfg.planner_config(), PlannerConfig::default());
    }

    #[test]
    fn an_unreachable_place_is_named_with_distance_and_reach() {
        let text = "[layout]\nrank_place = [\n\
            { x_mm = 150, y_mm = -80, z_mm = 30, pitch_deg = 90 },\n\
            { x_mm = 420, y_mm = -150, z_mm = 30, pitch_deg = 90 },\n\
            { x_mm = 30, y_mm = -160, z_mm = 30, pitch_deg = 90 },\n\
            { x_mm = -60, y_mm = -140, z_mm = 30, pitch_deg = 90 },\n\
            { x_mm = -120, y_mm = -90, z_mm = 30, pitch_deg = 90 },\n]\n";
        let err = parse(text).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("layout.rank_place[1] (RB)"), "{msg}");
        assert!(msg.contains("unreachable: wrist"), "{msg}");
        assert!(msg.contains("reach is"), "{msg}");
    }

    #[test]
    fn a_bad_gripper_and_approach_are_named() {
        let msg = parse_error("[layout]\ngripper_open_mm = 200\n");
        assert!(msg.contains("layout.gripper_open_mm"), "{msg}");
        let msg = parse_error("[layout]\napproach_height_mm = -1\n");
        assert!(msg.contains("layout.approach_height_mm"), "{msg}");
    }

    #[test]
    fn every_bad_shell_entry_is_reported() {
        let text = "[camera]\nwidth = 0\n[bus]\nbaud = 12345\njoint_ids = [11, 12, 12, 14]\ngripper_id = 253\n";
        let Err(StationConfigError::Invalid { problems, .. }) = parse(text) else {
            panic!("expected Invalid");
        };
        let entries: Vec<&str> = problems.iter().map(|p| p.entry.as_str()).collect();
        for e in [
            "camera.width",
            "bus.baud",
            "bus.joint_ids[2]",
            "bus.gripper_id",
        ] {
            assert!(entries.contains(&e), "{e} missing from {entries:?}");
        }
        let dup = problems
            .iter()
            .find(|p| p.entry == "bus.joint_ids[2]")
            .unwrap();
        assert!(dup.reason.contains("bus.joint_ids[1]"), "{}", dup.reason);
    }

    #[test]
    fn typos_are_named_by_the_parser() {
        let msg = parse_error("[camera]\ndevise = \"/dev/video0\"\n");
        assert!(msg.contains("devise"), "{msg}");
        let msg = parse_error("[camera]\nformat = \"h264\"\n");
        assert!(msg.contains("h264") || msg.contains("format"), "{msg}");
    }

    #[test]
    fn bus_path_accepts_auto_or_a_device() {
        assert_eq!(
            parse("[bus]\npath = \"/dev/ttyUSB1\"\n").unwrap().bus.path,
            BusPath::Path(PathBuf::from("/dev/ttyUSB1"))
        );
    }

    #[test]
    fn the_skin_calibration_is_relative_to_the_config_file() {
        assert_eq!(parse("").unwrap().skin.calibration, None);
        let dir = std::env::temp_dir().join(format!("hrc-config-skin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("station.toml");
        std::fs::write(&file, "[skin]\ncalibration = \"palm.json\"\n").unwrap();
        let cfg = StationConfig::load(&file).unwrap();
        assert_eq!(cfg.skin.calibration, Some(dir.join("palm.json")));
        std::fs::write(&file, "[skin]\ncalibration = \"/etc/palm.json\"\n").unwrap();
        let cfg = StationConfig::load(&file).unwrap();
        assert_eq!(cfg.skin.calibration, Some(PathBuf::from("/etc/palm.json")));
        let msg = parse_error("[skin]\ncalibration = \"\"\n");
        assert!(msg.contains("skin.calibration: empty path"), "{msg}");
        let msg = parse_error("[skin]\ncalibrate = \"x\"\n");
        assert!(msg.contains("unknown field `calibrate`"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_background_is_relative_to_the_config_file() {
        assert_eq!(parse("").unwrap().camera.background, None);
        let dir = std::env::temp_dir().join(format!("hrc-config-bg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("station.toml");
        std::fs::write(&file, "[camera]\nbackground = \"empty.png\"\n").unwrap();
        let cfg = StationConfig::load(&file).unwrap();
        assert_eq!(cfg.camera.background, Some(dir.join("empty.png")));
        std::fs::write(&file, "[camera]\nbackground = \"/srv/empty.png\"\n").unwrap();
        let cfg = StationConfig::load(&file).unwrap();
        assert_eq!(cfg.camera.background, Some(PathBuf::from("/srv/empty.png")));
        let msg = parse_error("[camera]\nbackground = \"\"\n");
        assert!(msg.contains("camera.background: empty path"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn recognizer_config_out_of_range_is_named_with_its_range() {
        let text =
            "[recognizer]\nwb_max_gain = 0.5\nmajority = 10\nluma_min = 200\nluma_max = 100\n\
            [recognizer.background]\nmin_difference = 0\n\
            [recognizer.landmarks]\nfallback_grid = 1000\n";
        let Err(StationConfigError::Invalid { problems, .. }) = parse(text) else {
            panic!("expected Invalid");
        };
        let reason = |entry: &str| {
            problems
                .iter()
                .find(|p| p.entry == entry)
                .map(|p| p.reason.clone())
                .unwrap_or_else(|| panic!("{entry} missing from {problems:?}"))
        };
        assert_eq!(
            reason("recognizer.wb_max_gain"),
            "0.5 is out of range 1..=255"
        );
        assert_eq!(reason("recognizer.majority"), "10 is out of range 0..=9");
        assert_eq!(
            reason("recognizer.luma_min"),
            "200 is above recognizer.luma_max (100)"
        );
        assert_eq!(
            reason("recognizer.background.min_difference"),
            "0 is out of range 1..=765"
        );
        assert_eq!(
            reason("recognizer.landmarks.fallback_grid"),
            "1000 is out of range 0..=16"
        );
        assert_eq!(problems.len(), 5, "{problems:?}");
        // NaN and infinities (TOML spells them nan and inf) are refused too, and the skin
        // prior is checked as a calibration is.
        let msg = parse_error("[recognizer]\nskin_max_d2 = nan\ncalibrated_gate_sd = inf\n");
        assert!(
            msg.contains("recognizer.skin_max_d2: NaN is not a finite number in 0.1..=1000"),
            "{msg}"
        );
        assert!(msg.contains("recognizer.calibrated_gate_sd: inf"), "{msg}");
        let msg = parse_error("[recognizer.skin_prior]\nmean_cb = 110\nmean_cr = 150\nvar_cb = -1\nvar_cr = 60\ncov = 0\n");
        assert!(
            msg.contains("recognizer.skin_prior: skin model var_cb is -1"),
            "{msg}"
        );
    }

    #[test]
    fn core_tables_are_embedded() {
        let text = "[protocol]\nhold_ms = 600\n[recognizer]\nmax_work_width = 200\n[planner]\nlog_timeout_ms = 3000\n";
        let cfg = parse(text).unwrap();
        assert_eq!(cfg.recognizer.work_width, 200);
        assert_eq!(
            cfg.recognizer.work_height,
            RecognizerConfig::default().work_height
        );
        let planner = cfg.planner_config();
        assert_eq!(planner.protocol.hold_ms, 600);
        assert_eq!(planner.log_timeout_ms, 3000);
        assert_eq!(
            planner.status_timeout_ms,
            PlannerConfig::default().status_timeout_ms
        );
    }
}
