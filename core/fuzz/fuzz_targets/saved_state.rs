//! Fuzz what the page and the station read back from storage: a saved skin calibration and
//! a saved training session. Any bytes give the value or a typed error, never a panic; what
//! loads saves and loads back to the same.
#![no_main]

use hrc_core::protocol::ProtocolConfig;
use hrc_core::recognizer::{decode_calibration, Recognizer, SavedCalibration};
use hrc_core::training::TrainingSession;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(model) = decode_calibration(data) {
        let json = serde_json::to_vec(&SavedCalibration::new(model)).expect("a model serialises");
        assert_eq!(decode_calibration(&json), Ok(model));
        let mut rec = Recognizer::default();
        rec.load_calibration(model)
            .expect("a decoded model is valid");
    }
    let config = ProtocolConfig::default();
    if let Ok(session) = TrainingSession::load_json(&config, data) {
        let again = TrainingSession::load_json(&config, session.save_json().as_bytes())
            .expect("a saved session loads");
        assert_eq!(again.state(), session.state());
    }
});
