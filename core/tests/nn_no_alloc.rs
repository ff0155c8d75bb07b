//! Once its `Workspace` exists, `Model::run` allocates nothing: a counting global allocator
//! checks it on the real hand-landmark net. Skipped, with a notice, when `models/` has not
//! been generated (scripts/fetch-model.sh).

use hrc_core::nn::{Model, Workspace};

mod counting_alloc;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

#[test]
fn nn_run_allocates_nothing() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/hand_landmark_lite.hrcnn");
    let Ok(bytes) = std::fs::read(&path) else {
        println!(
            "NOTICE: skipped: {} not found; run scripts/fetch-model.sh",
            path.display()
        );
        return;
    };
    let model = Model::from_bytes(&bytes).expect("model parses");
    let mut ws = Workspace::new(&model);
    let [h, w, c] = model.input_shape();
    let inputs: Vec<Vec<f32>> = (0..2)
        .map(|k| {
            (0..h * w * c)
                .map(|i| ((i * (7 + k) % 256) as f32) / 255.0)
                .collect()
        })
        .collect();
    let landmarks = model.output_index("Identity").expect("landmark output");
    let before = counting_alloc::allocations();
    let mut sum = 0.0f32;
    for input in &inputs {
        model.run(input, &mut ws).expect("run");
        sum += ws.output(landmarks).iter().sum::<f32>();
    }
    let after = counting_alloc::allocations();
    assert!(sum.is_finite() && sum != 0.0, "the runs produced landmarks");
    assert_eq!(after - before, 0, "allocations during two runs");
}
