//! `core::nn` against the reference TFLite runtime: `scripts/fetch-model.sh` converts the model
//! and records ai-edge-litert's four outputs for three inputs in
//! `models/hand_landmark_lite.golden.json`; our run must match them closely. Skipped, with a
//! notice, when `models/` has not been generated.

use hrc_core::nn::{Model, Workspace};
use serde_json::Value;
use std::path::PathBuf;

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// The lite model and its golden file.
fn load() -> Option<(Model, Value)> {
    load_variant("lite")
}

fn load_variant(v: &str) -> Option<(Model, Value)> {
    let dir = models_dir();
    let (Ok(bytes), Ok(golden)) = (
        std::fs::read(dir.join(format!("hand_landmark_{v}.hrcnn"))),
        std::fs::read_to_string(dir.join(format!("hand_landmark_{v}.golden.json"))),
    ) else {
        println!(
            "NOTICE: skipped: {} has no model; run scripts/fetch-model.sh",
            dir.display()
        );
        return None;
    };
    let model = Model::from_bytes(&bytes).expect("the converted model parses");
    let golden: Value = serde_json::from_str(&golden).expect("golden JSON");
    Some((model, golden))
}

/// The u8 RGB image of a golden case (formulas as in scripts/convert_model.py), as f32 / 255.
fn case_input(spec: &Value) -> Vec<f32> {
    let mut px = Vec::with_capacity(224 * 224 * 3);
    if let Some(hex) = spec["rgb8_hex"].as_str() {
        let b = hex.as_bytes();
        assert_eq!(b.len(), 224 * 224 * 3 * 2, "embedded crop size");
        let nib = |c: u8| (c as char).to_digit(16).expect("hex digit") as u8;
        for pair in b.chunks_exact(2) {
            px.push(nib(pair[0]) << 4 | nib(pair[1]));
        }
    } else {
        let formula = spec["formula"].as_str().expect("formula or rgb8_hex");
        for y in 0..224u32 {
            for x in 0..224u32 {
                for c in 0..3u32 {
                    let v = match formula {
                        "gradient" => {
                            [(x + y) * 255 / 446, x * 255 / 223, y * 255 / 223][c as usize]
                        }
                        "xor" => ((x ^ y) * 3 + c * 85) & 255,
                        other => panic!("unknown formula {other}"),
                    };
                    px.push(v as u8);
                }
            }
        }
    }
    px.into_iter().map(|v| f32::from(v) / 255.0).collect()
}

#[test]
fn nn_matches_reference_runtime() {
    matches_reference_runtime("lite");
}

#[test]
fn nn_full_model_matches_reference_runtime() {
    matches_reference_runtime("full");
}

fn matches_reference_runtime(variant: &str) {
    let Some((model, golden)) = load_variant(variant) else {
        return;
    };
    assert_eq!(model.input_shape(), [224, 224, 3]);
    let mut ws = Workspace::new(&model);
    let cases = golden["cases"].as_array().expect("cases");
    assert!(cases.len() >= 2, "golden file has its cases");
    // (output, allowed |ours − reference|): landmarks in input pixels, world landmarks in
    // metres, presence and handedness as probabilities.
    let limits = [
        ("Identity", 0.05),
        ("Identity_1", 1e-4),
        ("Identity_2", 1e-4),
        ("Identity_3", 1e-4),
    ];
    let mut presence = Vec::new();
    for case in cases {
        let name = case["name"].as_str().unwrap_or("?");
        let input = case_input(&case["input"]);
        model.run(&input, &mut ws).expect("run");
        for (out, limit) in limits {
            let idx = model.output_index(out).expect("output present");
            let ours = ws.output(idx);
            let reference: Vec<f32> = case["outputs"][out]
                .as_array()
                .expect("reference output")
                .iter()
                .map(|v| v.as_f64().expect("number") as f32)
                .collect();
            assert_eq!(ours.len(), reference.len(), "{name}/{out} length");
            let worst = ours
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            println!(
                "{name:>8} {out:<10} max |ours - reference| = {worst:.3e} (limit {limit:.0e})"
            );
            assert!(worst <= limit, "{name}/{out}: deviation {worst} > {limit}");
            if out == "Identity_1" {
                presence.push((name.to_string(), ours[0]));
            }
        }
    }
    // The real hand must read as a hand and the synthetic patterns must not, or the
    // comparison above could pass on a net that ignores its input.
    for (name, p) in presence {
        if name == "hand" {
            assert!(p > 0.9, "hand presence {p}");
        } else {
            assert!(p < 0.1, "{name} presence {p}");
        }
    }
}

#[test]
fn nn_runs_are_repeatable_and_workspaces_independent() {
    let Some((model, golden)) = load() else {
        return;
    };
    let cases = golden["cases"].as_array().expect("cases");
    let a = case_input(&cases[0]["input"]);
    let b = case_input(&cases[1]["input"]);
    let mut ws1 = Workspace::new(&model);
    let mut ws2 = Workspace::new(&model);
    model.run(&a, &mut ws1).expect("run");
    let first: Vec<Vec<u32>> = (0..4)
        .map(|i| ws1.output(i).iter().map(|v| v.to_bits()).collect())
        .collect();
    model.run(&b, &mut ws2).expect("run");
    model.run(&b, &mut ws1).expect("run");
    model.run(&a, &mut ws1).expect("run");
    for (i, f) in first.iter().enumerate() {
        let again: Vec<u32> = ws1.output(i).iter().map(|v| v.to_bits()).collect();
        assert_eq!(&again, f, "output {i} bit-identical on a re-run");
        assert!(!f.is_empty());
    }
    assert!(ws1.output(4).is_empty(), "out of range output is empty");
    assert!(matches!(
        model.run(&a[1..], &mut ws1),
        Err(hrc_core::nn::NnError::InputLength { .. })
    ));
}

/// Every kernel set this CPU runs gives the same bits on the real nets (the dispatch may
/// change speed, never a result).
#[test]
fn nn_kernel_sets_agree_bit_for_bit() {
    use hrc_core::nn::Kernels;
    for variant in ["lite", "full"] {
        let Some((mut model, golden)) = load_variant(variant) else {
            return;
        };
        let sets: Vec<Kernels> = Kernels::available().collect();
        println!(
            "{variant}: kernel sets {sets:?}, default {:?}",
            model.kernels()
        );
        assert_eq!(model.kernels(), Kernels::detect());
        for case in golden["cases"].as_array().expect("cases") {
            let input = case_input(&case["input"]);
            let mut outputs: Vec<Vec<u32>> = Vec::new();
            for &k in &sets {
                model.set_kernels(k).expect("an available set");
                let mut ws = Workspace::new(&model);
                model.run(&input, &mut ws).expect("run");
                let names: Vec<String> = model.output_names().map(str::to_owned).collect();
                let all: Vec<u32> = names
                    .iter()
                    .filter_map(|n| model.output_index(n))
                    .flat_map(|i| ws.output(i).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                    .collect();
                outputs.push(all);
            }
            for (k, o) in sets.iter().zip(&outputs) {
                assert_eq!(
                    o, &outputs[0],
                    "{variant}: {k:?} differs from {:?}",
                    sets[0]
                );
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[test]
fn avx2_is_detected_as_std_detects_it() {
    use hrc_core::nn::Kernels;
    assert_eq!(
        Kernels::Avx2.is_available(),
        std::arch::is_x86_feature_detected!("avx2")
    );
    assert!(Kernels::Portable.is_available());
}
