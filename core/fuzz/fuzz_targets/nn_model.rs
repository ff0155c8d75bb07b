//! Fuzz `nn::Model::from_bytes`: arbitrary bytes must give a model or an error, never a panic
//! or an unbounded allocation. Models that parse and are small enough are run once, which
//! must succeed and fill every output. Anything but a panic (or a failed check) is fine.
#![no_main]

use hrc_core::nn::{Model, Workspace};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(model) = Model::from_bytes(data) else {
        return;
    };
    if model.workspace_len() > 1 << 20 || model.macs() > 1 << 22 {
        return;
    }
    let [h, w, c] = model.input_shape();
    let input: Vec<f32> = (0..h * w * c).map(|i| (i % 17) as f32 / 8.0 - 1.0).collect();
    let mut ws = Workspace::new(&model);
    model.run(&input, &mut ws).expect("a parsed model runs");
    for i in 0..model.output_names().count() {
        assert!(!ws.output(i).is_empty());
    }
    assert!(ws.output(usize::MAX).is_empty());
});
