//! The landmark net's error on real photos, for `hrc_core::assembly::hand::NET_NOISE_PALM`:
//! how far its landmarks move when the crop moves as much as tracking moves it.
//!
//! Each photo of `webcam-scenes` (from its labelled hand box) and `asl-digits` (the whole
//! 100 × 100 image) is read and framed on its own landmarks twice, as tracking converges
//! (`HandTrackerConfig::default().track_scale`); that tracking crop is read once (the reference), then from `--draws` crops shifted by up
//! to ±5 % of its side on each axis, scaled by up to ±8 % and turned by up to ±8° (uniform,
//! seeded). Photos whose reference presence is below 0.5 are left out, and so are draws
//! below it. Printed, in units of the reference's palm length (wrist to middle knuckle):
//!
//! * **jitter**: per landmark and pooled, the RMS over photos and the x and y axes of the
//!   landmark's standard deviation across the draws (the frame-to-frame part: each tracked
//!   frame's crop differs from the last by such a perturbation); also z (the net's relative
//!   depth, same pixel scale);
//! * **offset**: the RMS of (mean over the draws − the reference), the part a still hand
//!   would keep frame after frame if its crops wandered this way (a shift of the reading
//!   with the framing; the bias against the true joints needs labelled joints, which these
//!   photos do not have).
//!
//! `cargo run --release -p hrc-station --example net_noise -- [--data DIR] [--model PATH]
//! [--draws N] [--seed S] [--every K]` (`scripts/measure-net-noise.sh`).

use anyhow::{bail, Context, Result};
use hrc_core::assembly::hand::HandTrackerConfig;
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::recognizer::landmarks::{palm_length, Roi, LANDMARKS};
use hrc_core::recognizer::LandmarkNet;
use hrc_core::synth::rng::SplitMix64;
use std::path::{Path, PathBuf};

const MIN_PRESENCE: f32 = 0.5;

struct Args {
    data: PathBuf,
    model: PathBuf,
    draws: usize,
    seed: u64,
    every: usize,
}

fn args() -> Result<Args> {
    let mut a = Args {
        data: Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"),
        model: hrc_station::model::default_model_paths()
            .into_iter()
            .find(|p| p.is_file())
            .unwrap_or_else(|| PathBuf::from("models/hand_landmark_full.hrcnn")),
        draws: 8,
        seed: 1,
        every: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().with_context(|| format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--data" => a.data = value.into(),
            "--model" => a.model = value.into(),
            "--draws" => a.draws = value.parse()?,
            "--seed" => a.seed = value.parse()?,
            "--every" => a.every = value.parse::<usize>()?.max(1),
            _ => bail!("unknown argument {flag}"),
        }
    }
    Ok(a)
}

/// `(file, hand box)` of a `labels.csv` whose columns include `file` and, for webcam
/// scenes, `xmin, ymin, xmax, ymax`.
fn photos(dir: &Path) -> Result<Vec<(PathBuf, Option<[u32; 4]>)>> {
    let text = std::fs::read_to_string(dir.join("labels.csv"))
        .with_context(|| format!("reading {}/labels.csv", dir.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| header.iter().position(|h| h.trim() == name);
    let file = col("file").context("labels.csv has no file column")?;
    let bbox = ["xmin", "ymin", "xmax", "ymax"].map(col);
    let mut out = Vec::new();
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let b = match bbox {
            [Some(a), Some(b), Some(c), Some(d)] => Some(
                [a, b, c, d].map(|i| f.get(i).and_then(|v| v.trim().parse().ok()).unwrap_or(0)),
            ),
            _ => None,
        };
        out.push((dir.join(f.get(file).copied().unwrap_or("").trim()), b));
    }
    Ok(out)
}

/// Accumulated squares, per landmark: [x, y, z] jitter and [x, y] offset.
#[derive(Default)]
struct Sums {
    jitter: [[f64; 3]; LANDMARKS],
    offset: [[f64; 2]; LANDMARKS],
    photos: usize,
}

fn main() -> Result<()> {
    let a = args()?;
    let mut net = hrc_station::model::load(&a.model)?;
    let mut rng = SplitMix64::new(a.seed);
    let mut total = Sums::default();
    let mut report = Vec::new();
    for set in ["webcam-scenes", "asl-digits"] {
        let mut sums = Sums::default();
        let (mut skipped, mut dropped_draws) = (0, 0);
        for (path, bbox) in photos(&a.data.join(set))?.into_iter().step_by(a.every) {
            let img = image::open(&path)
                .with_context(|| format!("reading {}", path.display()))?
                .to_rgb8();
            let (w, h) = img.dimensions();
            let frame = ImageView::packed(img.as_raw(), w, h, PixelFormat::Rgb8)?;
            let start = match bbox {
                Some(b) => Roi::around_box(b, 1.5),
                None => Roi {
                    centre: [w as f32 * 0.5, h as f32 * 0.5],
                    size: w.max(h) as f32,
                    rotation: 0.0,
                },
            };
            match photo_spread(&mut net, &frame, start, a.draws, &mut rng) {
                Some((s, dropped)) => {
                    dropped_draws += dropped;
                    add(&mut sums, &s);
                }
                None => skipped += 1,
            }
        }
        report.push(format!(
            "{set}: {} photos, {skipped} without a hand left out, {dropped_draws} draws below presence {MIN_PRESENCE}",
            sums.photos
        ));
        print_sums(set, &sums);
        add(&mut total, &sums);
    }
    for r in &report {
        println!("{r}");
    }
    print_sums("pooled", &total);
    Ok(())
}

fn add(into: &mut Sums, s: &Sums) {
    for i in 0..LANDMARKS {
        for k in 0..3 {
            into.jitter[i][k] += s.jitter[i][k];
        }
        for k in 0..2 {
            into.offset[i][k] += s.offset[i][k];
        }
    }
    into.photos += s.photos;
}

/// One photo's squared spreads (palm units), and how many draws fell below the presence.
fn photo_spread(
    net: &mut LandmarkNet,
    frame: &ImageView<'_>,
    start: Roi,
    draws: usize,
    rng: &mut SplitMix64,
) -> Option<(Sums, usize)> {
    let scale = HandTrackerConfig::default().track_scale;
    let (mut pts, p) = net.landmarks(frame, start)?;
    if p < MIN_PRESENCE {
        return None;
    }
    for _ in 0..2 {
        let (next, p) = net.landmarks(frame, Roi::from_landmarks(&pts, scale))?;
        if p < MIN_PRESENCE {
            return None;
        }
        pts = next;
    }
    let base_roi = Roi::from_landmarks(&pts, scale);
    let (reference, p) = net.landmarks(frame, base_roi)?;
    if p < MIN_PRESENCE {
        return None;
    }
    let palm = f64::from(palm_length(&reference));
    let mut seen: Vec<[[f32; 3]; LANDMARKS]> = Vec::new();
    let mut dropped = 0;
    for _ in 0..draws {
        let s = base_roi.size;
        let roi = Roi {
            centre: [
                base_roi.centre[0] + rng.range(-0.05, 0.05) * s,
                base_roi.centre[1] + rng.range(-0.05, 0.05) * s,
            ],
            size: s * (1.0 + rng.range(-0.08, 0.08)),
            rotation: base_roi.rotation + rng.range(-8.0, 8.0).to_radians(),
        };
        match net.landmarks(frame, roi) {
            Some((q, p)) if p >= MIN_PRESENCE => seen.push(q),
            _ => dropped += 1,
        }
    }
    if seen.len() < 2 {
        return None;
    }
    let n = seen.len() as f64;
    let mut out = Sums {
        photos: 1,
        ..Sums::default()
    };
    for i in 0..LANDMARKS {
        for k in 0..3 {
            let mean = seen.iter().map(|q| f64::from(q[i][k])).sum::<f64>() / n;
            let var = seen
                .iter()
                .map(|q| (f64::from(q[i][k]) - mean).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            out.jitter[i][k] = var / (palm * palm);
            if k < 2 {
                out.offset[i][k] = ((mean - f64::from(reference[i][k])) / palm).powi(2);
            }
        }
    }
    Some((out, dropped))
}

fn print_sums(name: &str, s: &Sums) {
    let n = s.photos.max(1) as f64;
    println!("== {name}: {} photos (palm lengths)", s.photos);
    println!("landmark  jitter_xy  jitter_z  offset_xy  share");
    let xy = |i: usize| ((s.jitter[i][0] + s.jitter[i][1]) / (2.0 * n)).sqrt();
    let pooled = ((0..LANDMARKS).map(|i| xy(i).powi(2)).sum::<f64>() / LANDMARKS as f64).sqrt();
    let mut shares = Vec::new();
    for i in 0..LANDMARKS {
        let z = (s.jitter[i][2] / n).sqrt();
        let off = ((s.offset[i][0] + s.offset[i][1]) / (2.0 * n)).sqrt();
        let share = xy(i) / pooled.max(1e-12);
        shares.push(format!("{share:.3}"));
        println!("{i:8}  {:9.4}  {z:8.4}  {off:9.4}  {share:5.3}", xy(i));
    }
    let z = ((0..LANDMARKS).map(|i| s.jitter[i][2]).sum::<f64>() / (LANDMARKS as f64 * n)).sqrt();
    let off = ((0..LANDMARKS)
        .map(|i| s.offset[i][0] + s.offset[i][1])
        .sum::<f64>()
        / (2.0 * LANDMARKS as f64 * n))
        .sqrt();
    println!("pooled    {pooled:9.4}  {z:8.4}  {off:9.4}");
    println!("shares [{}]", shares.join(", "));
}
