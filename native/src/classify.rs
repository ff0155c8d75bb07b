//! `hrc-station classify`: batch recognition of image files, with accuracy and a confusion
//! matrix when labels are given.

use anyhow::{bail, Context, Result};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{Observation, Recognizer, RecognizerConfig};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `classify`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// One JSON object per image per line on stdout.
    #[arg(long)]
    json: bool,
    /// A labels CSV (the formats of ../shared/data): prints accuracy and a confusion matrix.
    #[arg(long)]
    labels: Option<PathBuf>,
    /// Recogniser configuration (JSON); defaults are used for missing fields.
    #[arg(long)]
    config: Option<PathBuf>,
    /// With --json: add the recogniser's whole observation (candidates, contour, segments).
    #[arg(long)]
    explain: bool,
    /// Write each image with the recogniser's overlay as PNG into this directory.
    #[arg(long)]
    overlay: Option<PathBuf>,
    #[command(flatten)]
    model: crate::model::ModelArgs,
    /// Images (PNG/JPEG) or directories of them.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
}

/// One line of `--json` output: the contract of the classify command.
#[derive(Serialize)]
pub struct Line<'a> {
    file: &'a str,
    pose: Option<&'static str>,
    fingers: usize,
    thumb: bool,
    hand_box: Option<[u32; 4]>,
    theta_max_deg: Option<f32>,
    confidence: f32,
    no_pose: Option<hrc_core::recognizer::NoPose>,
    ms: f64,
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

fn is_image(p: &Path) -> bool {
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
struct Truth {
    fingers: Option<usize>,
    thumb: Option<bool>,
    pose: Option<Option<Pose>>,
    hand_box: Option<[u32; 4]>,
}

fn read_labels(path: &Path) -> Result<BTreeMap<PathBuf, Truth>> {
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

fn normalise(p: &Path) -> PathBuf {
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
struct Score {
    n: usize,
    ok: usize,
}
impl Score {
    fn add(&mut self, ok: bool) {
        self.n += 1;
        self.ok += usize::from(ok);
    }
    fn pct(&self) -> String {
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

pub fn run(args: Args) -> Result<ExitCode> {
    let config = match &args.config {
        Some(p) => serde_json::from_str::<RecognizerConfig>(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("{} is not a valid recogniser configuration", p.display()))?,
        None => RecognizerConfig::default(),
    };
    // Checked before any image is read: a field out of range is named with its range.
    let mut rec = Recognizer::new(config).with_context(|| match &args.config {
        Some(p) => format!("{} is not a usable recogniser configuration", p.display()),
        None => "the default recogniser configuration".to_owned(),
    })?;
    let labels = match &args.labels {
        Some(p) => Some(read_labels(p)?),
        None => None,
    };
    let files = expand(&args.paths)?;
    rec.set_landmark_net(args.model.load()?);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let progress = std::io::stderr().is_terminal() && files.len() > 20;
    let (mut fingers, mut thumb, mut pose, mut located, mut errors) = (
        Score::default(),
        Score::default(),
        Score::default(),
        Score::default(),
        0usize,
    );
    // counts[truth][predicted] over finger counts 0..=5 (6 = other).
    let mut confusion = [[0usize; 7]; 7];
    // pose_confusion[truth][read], index 14 = no pose.
    let mut pose_confusion = [[0usize; 15]; 15];
    let mut any_pose_label = false;
    let mut total_ms = 0.0;
    if !args.json {
        writeln!(
            out,
            "{:<48} {:>5} {:>7} {:>5} {:>7} {:>6}",
            "file", "pose", "fingers", "thumb", "θmax", "ms"
        )?;
    }
    for (i, file) in files.iter().enumerate() {
        if progress {
            let done = (i + 1) * 30 / files.len();
            eprint!(
                "\r[{}{}] {}/{}",
                "#".repeat(done),
                " ".repeat(30 - done),
                i + 1,
                files.len()
            );
        }
        let name = file.to_string_lossy();
        let loaded = load_rgb(file);
        let (data, w, h) = match loaded {
            Ok(v) => v,
            Err(e) => {
                errors += 1;
                let msg = format!("{e:#}");
                if args.json {
                    writeln!(out, "{}", serde_json::json!({ "file": name, "error": msg }))?;
                } else {
                    writeln!(out, "{name:<48} error: {msg}")?;
                }
                continue;
            }
        };
        let view = ImageView::packed(&data, w, h, PixelFormat::Rgb8)
            .with_context(|| format!("{}: bad dimensions", file.display()))?;
        let t0 = Instant::now();
        // The images are unrelated: no tracking from one to the next.
        rec.reset_tracking();
        rec.process(&view);
        let obs = rec.observation();
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        total_ms += ms;
        let line = Line::new(&name, obs, ms);
        let truth = labels.as_ref().and_then(|l| l.get(&normalise(file)));
        if let Some(dir) = &args.overlay {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let mut rgb = data.clone();
            crate::overlay::draw(
                &mut rgb,
                w,
                h,
                obs,
                rec.mask(),
                truth.and_then(|t| t.hand_box),
            );
            let stem = file
                .file_stem()
                .map_or("frame".into(), |s| s.to_string_lossy().into_owned());
            let out_path = dir.join(format!("{stem}.png"));
            image::save_buffer(&out_path, &rgb, w, h, image::ExtendedColorType::Rgb8)
                .with_context(|| format!("writing {}", out_path.display()))?;
        }
        if args.json && args.explain {
            let mut v = serde_json::to_value(&line)?;
            v["observation"] = serde_json::to_value(obs)?;
            serde_json::to_writer(&mut out, &v)?;
            writeln!(out)?;
        } else if args.json {
            serde_json::to_writer(&mut out, &line)?;
            writeln!(out)?;
        } else {
            writeln!(
                out,
                "{:<48} {:>5} {:>7} {:>5} {:>7} {:>6.2}",
                name,
                line.pose.unwrap_or("-"),
                line.fingers,
                if line.thumb { "yes" } else { "no" },
                line.theta_max_deg
                    .map_or("-".into(), |t| format!("{t:.0}°")),
                ms
            )?;
        }
        if let Some(t) = truth {
            if let Some(f) = t.fingers {
                fingers.add(f == line.fingers);
                confusion[f.min(6)][line.fingers.min(6)] += 1;
            }
            if let Some(th) = t.thumb {
                thumb.add(th == line.thumb);
            }
            if let Some(Some(p)) = t.pose {
                pose.add(obs.pose == Some(p));
                any_pose_label = true;
                pose_confusion[p.index()][obs.pose.map_or(14, Pose::index)] += 1;
            }
            if let Some(b) = t.hand_box {
                located.add(line.hand_box.is_some_and(|h| iou(h, b) >= 0.3));
            }
        }
    }
    if progress {
        eprintln!();
    }
    let done = files.len() - errors;
    let summary = std::io::stderr();
    let mut s = summary.lock();
    if done > 0 {
        writeln!(
            s,
            "{done} images, mean {:.3} ms per image",
            total_ms / done as f64
        )?;
    }
    if labels.is_some() {
        writeln!(s, "finger count: {}", fingers.pct())?;
        writeln!(s, "thumb flag:   {}", thumb.pct())?;
        writeln!(s, "pose:         {}", pose.pct())?;
        writeln!(s, "hand located (IoU ≥ 0.3): {}", located.pct())?;
        writeln!(
            s,
            "finger-count confusion (rows: truth, columns: read; 6 = more)"
        )?;
        writeln!(
            s,
            "      {}",
            (0..7).map(|c| format!("{c:>5}")).collect::<String>()
        )?;
        for (t, row) in confusion.iter().enumerate() {
            if row.iter().any(|&v| v > 0) {
                writeln!(
                    s,
                    "  {t:>3} {}",
                    row.iter().map(|v| format!("{v:>5}")).collect::<String>()
                )?;
            }
        }
    }
    if any_pose_label {
        writeln!(
            s,
            "pose confusion (rows: truth, columns: read; - = no pose)"
        )?;
        let name = |i: usize| Pose::ALL.get(i).map_or("-", |p| p.label());
        writeln!(
            s,
            "      {}",
            (0..15)
                .map(|c| format!("{:>4}", name(c)))
                .collect::<String>()
        )?;
        for (t, row) in pose_confusion.iter().enumerate() {
            if row.iter().any(|&v| v > 0) {
                writeln!(
                    s,
                    "  {:>3} {}",
                    name(t),
                    row.iter().map(|v| format!("{v:>4}")).collect::<String>()
                )?;
            }
        }
    }
    if errors > 0 {
        writeln!(s, "{errors} file(s) could not be read")?;
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
