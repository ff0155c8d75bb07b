//! The fuzz targets' seed corpora (`core/fuzz/seeds/<target>/`) reach past the decoders' first
//! checks: a seed that stopped parsing would leave the fuzzer starting from nothing, so every
//! structured seed must still load.

use hrc_core::nn::{Model, Workspace};
use hrc_core::protocol::ProtocolConfig;
use hrc_core::recognizer::decode_calibration;
use hrc_core::servo::Decoder;
use hrc_core::training::TrainingSession;
use std::path::PathBuf;

fn seeds(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/seeds")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{} holds no seeds", dir.display());
    files
        .into_iter()
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).expect("a readable seed"))
        })
        .collect()
}

#[test]
fn model_seeds_parse_and_run() {
    for (name, bytes) in seeds("nn_model") {
        let model = Model::from_bytes(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let [h, w, c] = model.input_shape();
        let mut ws = Workspace::new(&model);
        model
            .run(&vec![0.5; h * w * c], &mut ws)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!ws.output(0).is_empty(), "{name}");
    }
}

#[test]
fn saved_state_seeds_load() {
    let config = ProtocolConfig::default();
    for (name, bytes) in seeds("saved_state") {
        let calibration = decode_calibration(&bytes).is_ok();
        let training = TrainingSession::load_json(&config, &bytes).is_ok();
        assert!(calibration || training, "{name} loads as neither");
    }
}

#[test]
fn decoder_seeds_hold_whole_packets() {
    for (name, bytes) in seeds("decoder") {
        // The first byte is the target's shape byte; the rest are packets.
        let mut d = Decoder::new(1024);
        d.push(&bytes[1..]);
        let mut n = 0;
        while let Some(r) = d.poll_packet() {
            if r.is_ok() {
                n += 1;
            }
        }
        let mut d = Decoder::new(1024);
        d.push(&bytes[1..]);
        while let Some(r) = d.poll_instruction() {
            if r.is_ok() {
                n += 1;
            }
        }
        assert!(n > 0, "{name} holds no valid packet");
    }
}

#[test]
fn sim_bus_seeds_are_instructions() {
    for (name, bytes) in seeds("sim_bus") {
        let mut d = Decoder::new(1024);
        d.push(&bytes);
        assert!(
            matches!(d.poll_instruction(), Some(Ok(_))),
            "{name} is not an instruction packet"
        );
    }
}
