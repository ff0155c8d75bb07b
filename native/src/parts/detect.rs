//! `parts detect`: the parts found in image files, as a table or one JSON object per image.

use super::library;
use anyhow::{bail, Context, Result};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::parts::builtin::PartKind;
use hrc_core::parts::camera::CameraCalibration;
use hrc_core::parts::detect::{Detection, DetectorConfig, PartDetector, PartLibrary};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// What `parts detect` was asked.
#[derive(Debug, Clone)]
pub struct DetectOptions {
    /// JSON lines instead of a table.
    pub json: bool,
    /// Built-in part names.
    pub parts: Vec<String>,
    /// Template directories.
    pub templates: Vec<PathBuf>,
    /// camera.json.
    pub camera_calibration: Option<PathBuf>,
    /// Images or directories.
    pub images: Vec<PathBuf>,
}

/// Reads and checks a camera calibration file.
pub fn read_calibration(path: &Path) -> Result<CameraCalibration> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the camera calibration {}", path.display()))?;
    let c: CameraCalibration = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a camera calibration (intrinsics, rotation, translation_mm as in the camera.json `assembly render` writes)",
            path.display()
        )
    })?;
    c.validate()
        .with_context(|| format!("{}", path.display()))?;
    Ok(c)
}

/// The library the options name: template directories, or the built-in parts.
pub fn library_for(options: &DetectOptions, config: &DetectorConfig) -> Result<PartLibrary> {
    if !options.templates.is_empty() {
        let mut lib = PartLibrary::default();
        for dir in &options.templates {
            library::add_directory(&mut lib, dir, &config.linemod)?;
        }
        return Ok(lib);
    }
    let mut kinds = Vec::new();
    for name in &options.parts {
        match PartKind::from_name(name.trim()) {
            Some(k) => kinds.push(k),
            None => bail!("--parts: unknown part {name:?}; the built-in parts are gear, shaft, base (use --templates DIR for others)"),
        }
    }
    if kinds.is_empty() {
        kinds = PartKind::ALL.to_vec();
    }
    library::built_in(&kinds, &config.linemod)
}

/// Image files named directly or found in the given directories, as `classify` finds them,
/// without the depth images `assembly render --depth` writes beside the frames.
pub fn image_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let found = crate::classify::expand(std::slice::from_ref(p))?;
            out.extend(found.into_iter().filter(|f| {
                !f.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("depth_"))
            }));
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Runs the command.
pub fn run(options: &DetectOptions) -> Result<ExitCode> {
    let config = DetectorConfig::default();
    let calibration = options
        .camera_calibration
        .as_deref()
        .map(read_calibration)
        .transpose()?;
    let library = library_for(options, &config)?;
    let mut detector = PartDetector::new(config);
    let files = image_files(&options.images)?;
    let mut found = Vec::new();
    let mut failures = 0;
    if !options.json {
        println!(
            "{:<28} {:<8} {:>7} {:>6} {:>9} {:>9} {:>8}",
            "file", "part", "visible", "sim %", "x mm", "y mm", "yaw °"
        );
    }
    for file in &files {
        let rgb = match image::open(file) {
            Ok(i) => i.to_rgb8(),
            Err(e) => {
                eprintln!(
                    "{}: cannot read the image ({e}); give PNG or JPEG files",
                    file.display()
                );
                failures += 1;
                continue;
            }
        };
        let (w, h) = rgb.dimensions();
        let view = match ImageView::packed(rgb.as_raw(), w, h, PixelFormat::Rgb8) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("{}: {e}", file.display());
                failures += 1;
                continue;
            }
        };
        let start = Instant::now();
        detector.detect(view, &library, calibration.as_ref(), &mut found);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if options.json {
            println!("{}", json_line(file, &library, &found, ms));
        } else {
            print_rows(file, &library, &found);
        }
    }
    if failures > 0 {
        eprintln!("{failures} of {} images could not be read", files.len());
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

fn json_line(
    file: &Path,
    library: &PartLibrary,
    found: &[Detection],
    ms: f64,
) -> serde_json::Value {
    let parts: Vec<serde_json::Value> = found
        .iter()
        .map(|d| {
            let mut v = serde_json::json!({
                "part": library.name_of(d.part),
                "visible": d.visible,
                "similarity": round(d.similarity),
                "visibility": (f64::from(d.visibility) * 1e4).round() / 1e4,
                "box": d.box_px,
            });
            if let Some(p) = d.pose {
                v["x_mm"] = serde_json::json!(round(p.x_mm));
                v["y_mm"] = serde_json::json!(round(p.y_mm));
                v["yaw_deg"] = serde_json::json!(round(p.yaw_deg));
            } else if d.template.is_some() {
                // No table pose: where and how turned the part is in the image.
                v["centre_px"] = serde_json::json!([round(d.centre_px.x), round(d.centre_px.y)]);
                v["rotation_deg"] = serde_json::json!(round(d.rotation_deg));
            }
            v
        })
        .collect();
    serde_json::json!({ "file": file.display().to_string(), "parts": parts, "ms": (ms * 100.0).round() / 100.0 })
}

fn print_rows(file: &Path, library: &PartLibrary, found: &[Detection]) {
    let name = file
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    for d in found {
        let part = library.name_of(d.part);
        let (x, y, yaw) = match d.pose {
            Some(p) => (
                format!("{:.1}", p.x_mm),
                format!("{:.1}", p.y_mm),
                format!("{:.1}", p.yaw_deg),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let vis = if d.visible { "yes" } else { "no" };
        println!(
            "{name:<28} {part:<8} {vis:>7} {:>6.1} {x:>9} {y:>9} {yaw:>8}",
            d.similarity
        );
    }
}

fn round(v: f32) -> f64 {
    (f64::from(v) * 100.0).round() / 100.0
}
