//! `hrc-station classify`: batch recognition of image files, with accuracy and a confusion
//! matrix when labels are given.

use anyhow::{bail, Context, Result};
use hrc_core::pose::Pose;
use hrc_core::recognizer::Observation;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One line of `--json` output: the contract of the classify command.
#[derive(Serialize)]
pub struct Line<'a> {
    pub(crate) file: &'a str,
    pub(crate) pose: Option<&'static str>,
    pub(crate) fingers: usize,
    pub(crate) thumb: bool,
    pub(crate) hand_box: Option<[u32; 4]>,
    pub(crate) theta_max_deg: Option<f32>,
    pub(crate) confidence: f32,
    pub(crate) no_pose: Option<hrc_core::recognizer::NoPose>,
    pub(crate) ms: f64,
}

impl<'a> Line<'a> {
    pub fn new(file: &'a str, obs: &Observation, ms: f64) -> Line<'a> {
        let hand = obs.hand.as_ref();
        Line {
            file,
            pose: obs.pose.map(Pose::label),
            fingers: hand.map_or(0, |h| h.finger_count()),
            thumb: hand.is_some_and(|h| h.thumb),
            hand_box: hand.map(|h| h.bbox),
            theta_max_deg: hand.map(|h| h.theta_max_deg),
            confidence: obs.confidence,
            no_pose: obs.no_pose,
            ms,
        }
    }
}

pub(crate) fn is_image(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}

/// Expands directories (sorted, non-recursive into hidden entries) into image files.
pub fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut entries: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading directory {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .collect();
            entries.sort();
            for e in entries {
                if e.is_dir() {
                    out.extend(expand(&[e])?);
                } else if is_image(&e) {
                    out.push(e);
                }
            }
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

/// Decodes an image file to RGB8.
pub fn load_rgb(path: &Path) -> Result<(Vec<u8>, u32, u32)> {
    let img = image::ImageReader::open(path)
        .with_context(|| format!("cannot open {}", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("cannot read {}", path.display()))?
        .decode()
        .with_context(|| format!("{} is not a readable PNG or JPEG", path.display()))?
        .to_rgb8();
    let (w, h) = img.dimensions();
    Ok((img.into_raw(), w, h))
}

/// Ground truth for one file, from either labels format.
#[derive(Debug, Clone, Default)]
pub(crate) struct Truth {
    pub(crate) fingers: Option<usize>,
    pub(crate) thumb: Option<bool>,
    pub(crate) pose: Option<Option<Pose>>,
    pub(crate) hand_box: Option<[u32; 4]>,
}

pub(crate) fn read_labels(path: &Path) -> Result<BTreeMap<PathBuf, Truth>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading labels {}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let Some(file_col) = col("file") else {
        bail!("{}: no 'file' column", path.display())
    };
    let mut out = BTreeMap::new();
    for (n, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: Option<usize>| c.and_then(|i| f.get(i)).copied();
        let num = |c: Option<usize>| get(c).and_then(|v| v.parse::<u32>().ok());
        let Some(file) = get(Some(file_col)) else {
            bail!("{}:{}: no file", path.display(), n + 2)
        };
        let mut t = Truth {
            fingers: num(col("extended_fingers"))
                .or(num(col("open_fingers")))
                .map(|v| v as usize),
            thumb: num(col("thumb_extended")).map(|v| v != 0),
            ..Truth::default()
        };
        if let Some(i) = col("pose") {
            let v = f.get(i).copied().unwrap_or("");
            t.pose = Some(Pose::from_label(v));
        }
        if let (Some(a), Some(b), Some(c), Some(d)) = (
            num(col("xmin")),
            num(col("ymin")),
            num(col("xmax")),
            num(col("ymax")),
        ) {
            t.hand_box = Some([a, b, c, d]);
        }
        out.insert(normalise(&dir.join(file)), t);
    }
    Ok(out)
}

pub(crate) fn normalise(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Intersection over union of two inclusive boxes.
pub fn iou(a: [u32; 4], b: [u32; 4]) -> f64 {
    let ix = (a[2].min(b[2]) as i64 - a[0].max(b[0]) as i64 + 1).max(0);
    let iy = (a[3].min(b[3]) as i64 - a[1].max(b[1]) as i64 + 1).max(0);
    let inter = (ix * iy) as f64;
    let area =
        |r: [u32; 4]| ((r[2] as i64 - r[0] as i64 + 1) * (r[3] as i64 - r[1] as i64 + 1)) as f64;
    inter / (area(a) + area(b) - inter).max(1.0)
}

#[derive(Default)]
pub(crate) struct Score {
    pub(crate) n: usize,
    pub(crate) ok: usize,
}
impl Score {
    pub(crate) fn add(&mut self, ok: bool) {
        self.n += 1;
        self.ok += usize::from(ok);
    }
    pub(crate) fn pct(&self) -> String {
        if self.n == 0 {
            "-".into()
        } else {
            format!(
                "{:.1} % ({}/{})",
                100.0 * self.ok as f64 / self.n as f64,
                self.ok,
                self.n
            )
        }
    }
}
