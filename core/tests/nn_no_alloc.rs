//! Once its `Workspace` exists, `Model::run` allocates nothing: a counting global allocator
//! checks it on the real hand-landmark net. Skipped, with a notice, when `models/` has not
//! been generated (scripts/fetch-model.sh).

use hrc_core::nn::{Model, Workspace};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwards the caller's layout unchanged to the system allocator.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` came from `System.alloc` with this layout.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: as above; `p` was allocated by `System` with layout `l`.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut sum = 0.0f32;
    for input in &inputs {
        model.run(input, &mut ws).expect("run");
        sum += ws.output(landmarks).iter().sum::<f32>();
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(sum.is_finite() && sum != 0.0, "the runs produced landmarks");
    assert_eq!(after - before, 0, "allocations during two runs");
}
