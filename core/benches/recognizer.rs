//! Recogniser cost, single thread: the whole pipeline at 640×480 and 1920×1080 on synthetic
//! scenes with clutter, and its stages on their own. Inputs are built outside `iter`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hrc_core::image::components::{Components, Connectivity};
use hrc_core::image::distance::{deepest_point, distance_transform_into, DistanceScratch};
use hrc_core::image::skin::{ChromaGaussian, SkinTable};
use hrc_core::image::{ImageView, PixelFormat, Plane};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{CloserLookConfig, Recognizer, RecognizerConfig};
use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};

fn frame(w: u32, h: u32, seed: u64) -> Vec<u8> {
    let mut buf = Vec::new();
    render(
        &SceneSpec::sample(seed, Some(Pose::M5), w, h, Difficulty::Typical),
        &mut buf,
    );
    buf
}

/// Benchmarks `rec.process` over four Typical frames of `w × h`, in turn.
fn bench_process(c: &mut Criterion, name: &str, mut rec: Recognizer, (w, h): (u32, u32)) {
    let frames: Vec<Vec<u8>> = (0..4).map(|s| frame(w, h, s)).collect();
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            let f = &frames[i % frames.len()];
            i += 1;
            let v = ImageView::packed(f, w, h, PixelFormat::Rgb8).unwrap();
            black_box(rec.process(&v).pose)
        })
    });
}

fn pipeline(c: &mut Criterion) {
    for (w, h) in [(640u32, 480u32), (1920, 1080)] {
        let name = format!("recognizer/process {w}x{h}");
        bench_process(c, &name, Recognizer::default(), (w, h));
    }
}

/// A hand 60 px long in 640×480 and 160 px in 1080p, read with the closer look at small hands
/// and without, side by side: the closer look's cost on the frames that need it.
fn small_hands(c: &mut Criterion) {
    for ((w, h), len) in [((640u32, 480u32), 60.0f32), ((1920, 1080), 160.0)] {
        let frames: Vec<Vec<u8>> = (0..4)
            .map(|s| {
                let mut spec = SceneSpec::sample(s, Some(Pose::M5), w, h, Difficulty::Typical);
                spec.hand_len_px = len;
                let mut buf = Vec::new();
                render(&spec, &mut buf);
                buf
            })
            .collect();
        let off = RecognizerConfig {
            closer_look: CloserLookConfig {
                max_palm_px: 0.0,
                ..CloserLookConfig::default()
            },
            ..RecognizerConfig::default()
        };
        for (label, config) in [
            ("closer look", RecognizerConfig::default()),
            ("without", off),
        ] {
            let mut rec = Recognizer::new(config).unwrap();
            let mut i = 0;
            c.bench_function(&format!("small hand/{w}x{h} {len} px {label}"), |b| {
                b.iter(|| {
                    let f = &frames[i % frames.len()];
                    i += 1;
                    let v = ImageView::packed(f, w, h, PixelFormat::Rgb8).unwrap();
                    black_box(rec.process(&v).pose)
                })
            });
        }
    }
}

/// Against a reference of the empty room: four poses in one Typical room, read plainly and
/// against the room, side by side (the comparison with the reference is one more pass over
/// the working frame).
fn against_the_room(c: &mut Criterion) {
    let (w, h) = (640u32, 480u32);
    let room = SceneSpec::sample(0, Some(Pose::M5), w, h, Difficulty::Typical);
    let frames: Vec<Vec<u8>> = [Pose::M5, Pose::RB, Pose::M2, Pose::RE]
        .iter()
        .enumerate()
        .map(|(k, &p)| {
            let mut buf = Vec::new();
            render(&room.with_pose(Some(p), k as u64), &mut buf);
            buf
        })
        .collect();
    let mut empty = Vec::new();
    render_background(&room, &mut empty);
    for with_reference in [false, true] {
        let mut rec = Recognizer::default();
        if with_reference {
            rec.set_background(&ImageView::packed(&empty, w, h, PixelFormat::Rgb8).unwrap());
        }
        let name = format!(
            "recognizer/one room {w}x{h} {}",
            if with_reference {
                "against the empty room"
            } else {
                "plain"
            }
        );
        let mut i = 0;
        c.bench_function(&name, |b| {
            b.iter(|| {
                let f = &frames[i % frames.len()];
                i += 1;
                let v = ImageView::packed(f, w, h, PixelFormat::Rgb8).unwrap();
                black_box(rec.process(&v).pose)
            })
        });
    }
}

/// The classical stage at the working size it uses under the learned check (160×120).
fn proposal(c: &mut Criterion) {
    let mut cfg = hrc_core::recognizer::RecognizerConfig::default();
    cfg.work_width = cfg.landmarks.work_width;
    cfg.work_height = cfg.landmarks.work_height;
    let name = "recognizer/process 640x480 at 160x120";
    bench_process(c, name, Recognizer::new(cfg).unwrap(), (640, 480));
}

fn stages(c: &mut Criterion) {
    let mut table = SkinTable::default();
    let models = [
        ChromaGaussian::PRIOR,
        ChromaGaussian {
            mean_cb: 112.0,
            ..ChromaGaussian::PRIOR
        },
    ];
    let mut k = 0;
    c.bench_function("stage/skin table build", |b| {
        b.iter(|| {
            k += 1;
            table.build(&models[k % 2], 9.0);
        })
    });
    // A 320×240 mask with a hand-sized blob and speckle, as the working resolution sees it.
    let mut mask = Plane::default();
    mask.reset(320, 240, 0u8);
    for y in 0..240 {
        for x in 0..320 {
            let (dx, dy) = (x as f32 - 160.0, y as f32 - 130.0);
            let blob = dx * dx + dy * dy < 60.0 * 60.0
                || (dy < 0.0 && (dx as i32).rem_euclid(24) < 9 && dx.abs() < 55.0 && dy > -110.0);
            let speckle = (x * 7 + y * 13) % 97 == 0;
            mask.set(x, y, u8::from(blob || speckle));
        }
    }
    let mut comps = Components::default();
    c.bench_function("stage/label 320x240", |b| {
        b.iter(|| comps.label(black_box(&mask), Connectivity::Eight))
    });
    let mut dist = Plane::default();
    let mut s = DistanceScratch::default();
    c.bench_function("stage/distance transform 320x240", |b| {
        b.iter(|| distance_transform_into(black_box(&mask), &mut dist, &mut s))
    });
    // What the palm search uses: the deepest pixel alone, by the pruned exact search.
    c.bench_function("stage/deepest point 320x240", |b| {
        b.iter(|| deepest_point(black_box(&mask), &mut s))
    });
}

/// The learned second stage on top of the classical pipeline, per model variant found in
/// models/: a full search (unrelated stills, tracking off) and tracking (video: the same
/// scene frame after frame). Skipped with a notice when models/ has not been generated.
fn learned(c: &mut Criterion) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let (w, h) = (640u32, 480u32);
    let frames: Vec<Vec<u8>> = (0..4).map(|s| frame(w, h, s)).collect();
    for variant in ["lite", "full"] {
        let Ok(bytes) = std::fs::read(dir.join(format!("hand_landmark_{variant}.hrcnn"))) else {
            println!("NOTICE: no models/hand_landmark_{variant}.hrcnn; run scripts/fetch-model.sh");
            continue;
        };
        for track in [false, true] {
            let mut cfg = hrc_core::recognizer::RecognizerConfig::default();
            cfg.landmarks.track = track;
            let mut rec = Recognizer::new(cfg).unwrap();
            rec.set_landmark_net(Some(
                hrc_core::recognizer::LandmarkNet::from_bytes(&bytes).unwrap(),
            ));
            let mode = if track { "tracking" } else { "search" };
            let mut i = 0;
            let mut runs = 0u64;
            let mut n = 0u64;
            c.bench_function(&format!("learned/{variant} {mode} {w}x{h}"), |b| {
                b.iter(|| {
                    // Tracking sees one scene throughout; search sees the four in turn.
                    let f = &frames[if track { 0 } else { i % frames.len() }];
                    i += 1;
                    let v = ImageView::packed(f, w, h, PixelFormat::Rgb8).unwrap();
                    let obs = rec.process(&v);
                    if let Some(l) = obs.landmarks {
                        runs += u64::from(l.runs);
                        n += 1;
                    }
                    black_box(obs.pose)
                })
            });
            println!(
                "learned/{variant} {mode}: {n} frames with a hand found, {:.2} net runs each",
                runs as f64 / n.max(1) as f64
            );
        }
    }
}

criterion_group!(
    benches,
    pipeline,
    small_hands,
    against_the_room,
    proposal,
    stages,
    learned
);
criterion_main!(benches);
