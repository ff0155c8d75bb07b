//! LINEMOD on a 640×480 frame: `prepare` (pyramid, orientations, spread, response maps,
//! linear memories) and `match_groups` with 900 templates (3 parts × 300 rotations).
//!
//! `cargo bench -p hrc-core --bench linemod` prints plain-timer figures, then criterion's.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hrc_core::parts::linemod::{extract_template, LinemodConfig, Matcher, Template};
use std::time::{Duration, Instant};

#[path = "../tests/linemod_draw/mod.rs"]
mod linemod_draw;
use linemod_draw::{part, rendered, Canvas};

fn templates(cfg: &LinemodConfig) -> Vec<Template> {
    (0..3)
        .flat_map(|kind| (0..300).map(move |k| (kind, k as f32 * 1.2)))
        .map(|(kind, deg)| {
            let r = rendered(kind, deg, 120);
            extract_template(r.view(), &r.mask, cfg).expect("template")
        })
        .collect()
}

fn linemod(c: &mut Criterion) {
    let cfg = LinemodConfig::default();
    let templates = templates(&cfg);
    let groups = [0..300, 300..600, 600..900];
    let mut frame = Canvas::textured(640, 480, 3);
    part(&mut frame, 0, 150.0, 140.0, 37.0);
    part(&mut frame, 1, 430.0, 320.0, 200.0);
    part(&mut frame, 2, 520.0, 120.0, 101.0);
    frame.noise(3, 4);
    let mut matcher = Matcher::new(cfg);
    let mut out = Vec::new();

    // Plain timers: the median and the fastest of 40 runs (the machine may be shared; the
    // fastest is the least disturbed).
    let (mut prep, mut mat) = (Vec::new(), Vec::new());
    for _ in 0..40 {
        let t = Instant::now();
        matcher.prepare(black_box(frame.view()));
        prep.push(t.elapsed().as_secs_f64() * 1e3);
        out.clear();
        let t = Instant::now();
        matcher.match_groups(&templates, &groups, 1, &mut out);
        mat.push(t.elapsed().as_secs_f64() * 1e3);
    }
    for v in [&mut prep, &mut mat] {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "linemod 640×480: prepare {:.2} ms (fastest {:.2}), match 900 templates {:.2} ms \
         (fastest {:.2}); found {:?}",
        prep[20], prep[0], mat[20], mat[0], out
    );

    let mut group = c.benchmark_group("linemod_640x480");
    group.measurement_time(Duration::from_secs(5));
    group.sample_size(20);
    group.bench_function("prepare", |b| {
        b.iter(|| matcher.prepare(black_box(frame.view())))
    });
    group.bench_function("match_groups_900", |b| {
        b.iter(|| {
            out.clear();
            matcher.match_groups(black_box(&templates), &groups, 1, &mut out);
        })
    });
    group.finish();
}

criterion_group!(benches, linemod);
criterion_main!(benches);
