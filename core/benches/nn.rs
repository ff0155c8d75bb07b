//! One full forward pass of the hand-landmark net (`models/hand_landmark_lite.hrcnn`, made by
//! `scripts/fetch-model.sh`) on a fixed 224×224 pattern.
//!
//! `cargo bench -p hrc-core --bench nn` prints the time per run and the throughput in
//! multiply-adds (criterion's "elements/s" is MAC/s). Skipped with a notice without the model.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use hrc_core::nn::{Model, Workspace};
use std::time::{Duration, Instant};

fn forward(c: &mut Criterion) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/hand_landmark_lite.hrcnn");
    let Ok(bytes) = std::fs::read(&path) else {
        println!(
            "NOTICE: {} not found; run scripts/fetch-model.sh",
            path.display()
        );
        return;
    };
    let model = Model::from_bytes(&bytes).expect("model parses");
    let mut ws = Workspace::new(&model);
    let [h, w, ch] = model.input_shape();
    let input: Vec<f32> = (0..h * w * ch)
        .map(|i| ((i * 37 % 251) as f32) / 250.0)
        .collect();

    // A plain-timer figure next to criterion's, in the units the design docs use.
    let runs = 20;
    let t = Instant::now();
    for _ in 0..runs {
        model.run(black_box(&input), &mut ws).expect("run");
    }
    let per_run = t.elapsed().as_secs_f64() / f64::from(runs);
    println!(
        "nn: {:.2} ms per run, {:.0} MMAC/s ({:.1} M multiply-adds per run)",
        per_run * 1e3,
        model.macs() as f64 / per_run / 1e6,
        model.macs() as f64 / 1e6
    );

    let mut group = c.benchmark_group("nn_hand_landmark_lite");
    group.throughput(Throughput::Elements(model.macs()));
    group.measurement_time(Duration::from_secs(5));
    group.sample_size(30);
    group.bench_function("run", |b| {
        b.iter(|| model.run(black_box(&input), &mut ws).expect("run"))
    });
    group.finish();
}

criterion_group!(benches, forward);
criterion_main!(benches);
