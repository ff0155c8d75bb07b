//! One full forward pass of the hand-landmark nets (`models/hand_landmark_{lite,full}.hrcnn`,
//! made by `scripts/fetch-model.sh`) on a fixed 224×224 pattern, with every kernel set this
//! CPU runs (`Kernels::available`), side by side.
//!
//! `cargo bench -p hrc-core --bench nn` prints the time per run and the throughput in
//! multiply-adds (criterion's "elements/s" is MAC/s). Skipped with a notice without the model.
//! `hrc-station nn-bench` and `scripts/nn-bench.sh` time the same input against the reference
//! runtime.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use hrc_core::nn::{Kernels, Model, Workspace};
use std::time::Duration;

fn forward(c: &mut Criterion) {
    for variant in ["lite", "full"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../models/hand_landmark_{variant}.hrcnn"));
        let Ok(bytes) = std::fs::read(&path) else {
            println!(
                "NOTICE: {} not found; run scripts/fetch-model.sh",
                path.display()
            );
            return;
        };
        let mut model = Model::from_bytes(&bytes).expect("model parses");
        let mut ws = Workspace::new(&model);
        let [h, w, ch] = model.input_shape();
        let input: Vec<f32> = (0..h * w * ch)
            .map(|i| ((i * 37 % 251) as f32) / 250.0)
            .collect();
        let mut group = c.benchmark_group(format!("nn_hand_landmark_{variant}"));
        group.throughput(Throughput::Elements(model.macs()));
        group.measurement_time(Duration::from_secs(5));
        group.sample_size(30);
        for kernels in Kernels::available() {
            model.set_kernels(kernels).expect("an available set");
            group.bench_function(kernels.name(), |b| {
                b.iter(|| model.run(black_box(&input), &mut ws).expect("run"))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, forward);
criterion_main!(benches);
