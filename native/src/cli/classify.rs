//! `hrc-station classify`: recognise the hand pose in image files, as JSON lines or a table,
//! with accuracy and confusion matrices against a labels CSV.

use crate::classify::{expand, iou, load_rgb, normalise, read_labels, Line, Score};
use anyhow::{Context, Result};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{Recognizer, RecognizerConfig};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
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
    /// Worker threads, each with its own recogniser (default: one per core). The output is
    /// the same for any number: results are printed in file order.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Images (PNG/JPEG) or directories of them.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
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
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, files.len().max(1));
    let wall = Instant::now();
    let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<Outcome>)>();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = Work {
        files: &files,
        labels: labels.as_ref(),
        args: &args,
    };
    std::thread::scope(|scope| -> Result<()> {
        // Each worker has its own recogniser (the core is single-threaded); the images are
        // unrelated, so which worker reads which image changes nothing in the output.
        for _ in 0..jobs {
            let (tx, next, work, mut rec) = (tx.clone(), &next, &work, rec.clone());
            scope.spawn(move || loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(file) = work.files.get(i) else {
                    break;
                };
                if tx.send((i, work.classify(&mut rec, file))).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        // Results are printed and scored in file order, whatever order they finish in.
        let mut pending = std::collections::BTreeMap::new();
        let mut emitted = 0;
        for (i, outcome) in rx {
            pending.insert(i, outcome);
            while let Some(outcome) = pending.remove(&emitted) {
                emitted += 1;
                if progress {
                    let done = emitted * 30 / files.len();
                    eprint!(
                        "\r[{}{}] {}/{}",
                        "#".repeat(done),
                        " ".repeat(30 - done),
                        emitted,
                        files.len()
                    );
                }
                let done = match outcome {
                    Ok(Outcome::Unreadable(text)) => {
                        errors += 1;
                        writeln!(out, "{text}")?;
                        continue;
                    }
                    Ok(Outcome::Done(done)) => done,
                    Err(e) => {
                        // Stop the workers: nothing more is printed after a fatal error.
                        next.store(files.len(), std::sync::atomic::Ordering::Relaxed);
                        return Err(e);
                    }
                };
                writeln!(out, "{}", done.text)?;
                total_ms += done.ms;
                let Some(t) = done.truth else {
                    continue;
                };
                if let Some(f) = t.fingers {
                    fingers.add(f == done.fingers);
                    confusion[f.min(6)][done.fingers.min(6)] += 1;
                }
                if let Some(th) = t.thumb {
                    thumb.add(th == done.thumb);
                }
                if let Some(Some(p)) = t.pose {
                    pose.add(done.pose == Some(p));
                    any_pose_label = true;
                    pose_confusion[p.index()][done.pose.map_or(14, Pose::index)] += 1;
                }
                if let Some(b) = t.hand_box {
                    located.add(done.hand_box.is_some_and(|h| iou(h, b) >= 0.3));
                }
            }
        }
        Ok(())
    })?;
    let wall_s = wall.elapsed().as_secs_f64();
    if progress {
        eprintln!();
    }
    let done = files.len() - errors;
    let summary = std::io::stderr();
    let mut s = summary.lock();
    if done > 0 {
        writeln!(
            s,
            "{done} images, mean {:.3} ms per image; {:.1} s on {jobs} thread(s), {:.1} images/s",
            total_ms / done as f64,
            wall_s,
            done as f64 / wall_s.max(1e-9)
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

/// What every worker reads.
struct Work<'a> {
    files: &'a [PathBuf],
    labels: Option<&'a std::collections::BTreeMap<PathBuf, crate::classify::Truth>>,
    args: &'a Args,
}

/// One image's result, ready to print and score.
enum Outcome {
    /// The file could not be read: the line that says so.
    Unreadable(String),
    Done(Done),
}

struct Done {
    /// The output line (JSON or a table row).
    text: String,
    ms: f64,
    fingers: usize,
    thumb: bool,
    hand_box: Option<[u32; 4]>,
    pose: Option<Pose>,
    truth: Option<crate::classify::Truth>,
}

impl Work<'_> {
    /// Reads and recognises one image; writes its overlay. An `Err` stops the command.
    fn classify(&self, rec: &mut Recognizer, file: &std::path::Path) -> Result<Outcome> {
        let args = self.args;
        let name = file.to_string_lossy();
        let (data, w, h) = match load_rgb(file) {
            Ok(v) => v,
            Err(e) => {
                let msg = format!("{e:#}");
                return Ok(Outcome::Unreadable(if args.json {
                    serde_json::json!({ "file": name, "error": msg }).to_string()
                } else {
                    format!("{name:<48} error: {msg}")
                }));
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
        let line = Line::new(&name, obs, ms);
        let truth = self.labels.and_then(|l| l.get(&normalise(file))).cloned();
        if let Some(dir) = &args.overlay {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let mut rgb = data.clone();
            crate::overlay::draw(
                &mut rgb,
                w,
                h,
                obs,
                rec.mask(),
                truth.as_ref().and_then(|t| t.hand_box),
            );
            let stem = file
                .file_stem()
                .map_or("frame".into(), |s| s.to_string_lossy().into_owned());
            let out_path = dir.join(format!("{stem}.png"));
            image::save_buffer(&out_path, &rgb, w, h, image::ExtendedColorType::Rgb8)
                .with_context(|| format!("writing {}", out_path.display()))?;
        }
        let text = if args.json && args.explain {
            let mut v = serde_json::to_value(&line)?;
            v["observation"] = serde_json::to_value(obs)?;
            v.to_string()
        } else if args.json {
            serde_json::to_string(&line)?
        } else {
            format!(
                "{:<48} {:>5} {:>7} {:>5} {:>7} {:>6.2}",
                name,
                line.pose.unwrap_or("-"),
                line.fingers,
                if line.thumb { "yes" } else { "no" },
                line.theta_max_deg
                    .map_or("-".into(), |t| format!("{t:.0}°")),
                ms
            )
        };
        Ok(Outcome::Done(Done {
            text,
            ms,
            fingers: line.fingers,
            thumb: line.thumb,
            hand_box: line.hand_box,
            pose: obs.pose,
            truth,
        }))
    }
}
