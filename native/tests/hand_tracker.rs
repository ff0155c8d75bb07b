//! `hrc_core::assembly::hand::HandTracker` with the real landmark model on the real webcam
//! photos of ../shared/data: the hand found by the whole-frame search lies in its labelled
//! box on most photos, and a frame shown again and again is tracked, not searched, and its
//! landmarks settle. Skipped with a NOTICE when the model (scripts/fetch-model.sh) or the
//! data is absent. `cargo test --release -p hrc-station --test hand_tracker -- --nocapture`
//! prints the figures.

use hrc_core::assembly::hand::{HandTracker, HandTrackerConfig, TrackedHand};
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::recognizer::landmarks::palm_length;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A landmark moving less than this (palm lengths) between two readings of one frame is
/// still.
const SETTLED: f32 = 0.05;

fn inputs() -> Option<(HandTracker, PathBuf)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("../models/hand_landmark_full.hrcnn");
    let data = root.join("../../shared/data/webcam-scenes");
    if !model.is_file() {
        println!(
            "NOTICE: skipped: {} is absent; run scripts/fetch-model.sh",
            model.display()
        );
        return None;
    }
    if !data.is_dir() {
        println!("NOTICE: skipped: {} is absent", data.display());
        return None;
    }
    let net = hrc_station::model::load(&model).expect("the model loads");
    Some((HandTracker::new(net, HandTrackerConfig::default()), data))
}

/// `(image, hand box)` per labelled photo of one half (0: even rows, 1: odd rows).
fn photos(dir: &Path, half: usize) -> Vec<(image::RgbImage, [f32; 4])> {
    let text = std::fs::read_to_string(dir.join("labels.csv")).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .filter(|(i, _)| i % 2 == half)
        .map(|(_, l)| {
            let f: Vec<&str> = l.split(',').collect();
            let img = image::open(dir.join(f[0])).unwrap().to_rgb8();
            let b = [f[2], f[3], f[4], f[5]].map(|v| v.trim().parse::<f32>().unwrap());
            (img, b)
        })
        .collect()
}

fn view(img: &image::RgbImage) -> ImageView<'_> {
    ImageView::packed(img.as_raw(), img.width(), img.height(), PixelFormat::Rgb8).unwrap()
}

/// Fraction of the landmarks inside `b` grown by 15 % of its longer side.
fn inside(hand: &TrackedHand, b: [f32; 4]) -> f32 {
    let m = 0.15 * (b[2] - b[0]).max(b[3] - b[1]);
    let n = hand
        .points_px
        .iter()
        .filter(|p| p[0] >= b[0] - m && p[0] <= b[2] + m && p[1] >= b[1] - m && p[1] <= b[3] + m)
        .count();
    n as f32 / hand.points_px.len() as f32
}

/// What one half of the photos showed.
#[derive(Default)]
struct Tally {
    photos: usize,
    found: usize,
    on_hand: usize,
    stable_checked: usize,
    kept: usize,
    /// Per kept still frame: the largest landmark move between its last two readings.
    settles: Vec<f32>,
    search_time: Duration,
    track_time: Duration,
    tracked_frames: u32,
}

#[test]
fn the_search_finds_the_labelled_hand_and_tracking_a_still_frame_is_stable() {
    if inputs().is_none() {
        return;
    }
    // Two halves of the photos (even and odd rows of labels.csv), one thread each, so the
    // test takes both cores; the floors are on the whole set.
    let halves: Vec<Tally> = std::thread::scope(|scope| {
        let runs: Vec<_> = (0..2)
            .map(|half| scope.spawn(move || search_and_track(half)))
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    let mut t = Tally::default();
    for h in halves {
        t.photos += h.photos;
        t.found += h.found;
        t.on_hand += h.on_hand;
        t.stable_checked += h.stable_checked;
        t.kept += h.kept;
        t.settles.extend(h.settles);
        t.search_time += h.search_time;
        t.track_time += h.track_time;
        t.tracked_frames += h.tracked_frames;
    }
    let Tally {
        photos: n,
        found,
        on_hand,
        stable_checked,
        kept,
        ..
    } = t;
    t.settles.sort_by(f32::total_cmp);
    let settled = t.settles.iter().filter(|&&m| m < SETTLED).count();
    let median = t.settles.get(t.settles.len() / 2).copied().unwrap_or(0.0);
    println!(
        "webcam-scenes: hand found by the search on {found}/{n} photos ({:.1} %), \
         ≥ 80 % of its landmarks in the labelled box (+15 %) on {on_hand}/{n} ({:.1} %)",
        100.0 * found as f32 / n as f32,
        100.0 * on_hand as f32 / n as f32
    );
    println!(
        "a still frame tracked 10 times: {kept}/{stable_checked} kept throughout; of those \
         {settled} settled (no landmark moving {SETTLED} palm lengths between the last two \
         readings), median largest move {median:.4}"
    );
    println!(
        "time: {:.1} ms per search frame, {:.1} ms per tracked frame",
        t.search_time.as_secs_f64() * 1e3 / n.max(1) as f64,
        t.track_time.as_secs_f64() * 1e3 / f64::from(t.tracked_frames.max(1))
    );
    // Floors a little below the figures measured (87.9 %; 96 of 100 kept, 86 settled).
    assert!(on_hand as f32 >= 0.85 * n as f32, "{on_hand}/{n}");
    assert!(
        kept as f32 >= 0.9 * stable_checked as f32,
        "{kept}/{stable_checked}"
    );
    assert!(settled as f32 >= 0.8 * kept as f32, "{settled}/{kept}");
}

/// Searches every photo of one half from scratch, and tracks every third hand found in
/// its box over the same frame shown 10 more times.
fn search_and_track(half: usize) -> Tally {
    let (mut tracker, dir) = inputs().expect("checked by the caller");
    let photos = photos(&dir, half);
    let mut t = Tally {
        photos: photos.len(),
        ..Tally::default()
    };
    for (img, b) in &photos {
        tracker.reset();
        let start = Instant::now();
        let first = tracker.track(view(img));
        t.search_time += start.elapsed();
        let Some(first) = first else {
            continue;
        };
        assert!(first.reacquired);
        t.found += 1;
        let ok = inside(&first, *b) >= 0.8;
        t.on_hand += usize::from(ok);
        // The same frame 10 more times, on every third hand found in its box.
        if !ok || t.found % 3 != 1 {
            continue;
        }
        t.stable_checked += 1;
        let palm = palm_length(&first.points_px);
        let mut readings = Vec::new();
        for _ in 0..10 {
            let start = Instant::now();
            let got = tracker.track(view(img));
            t.track_time += start.elapsed();
            t.tracked_frames += 1;
            match got {
                Some(h) if !h.reacquired => readings.push(h.points_px),
                _ => break,
            }
        }
        if readings.len() < 10 {
            continue;
        }
        t.kept += 1;
        let moved = |a: &[[f32; 3]; 21], b: &[[f32; 3]; 21]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
                .fold(0.0f32, f32::max)
                / palm
        };
        t.settles.push(moved(&readings[8], &readings[9]));
    }
    t
}
