//! Browser bindings of hrc-core (see issue "Operator training page").
//!
//! One module, two faces over the same [`session`] code:
//! * a plain C ABI ([`abi`]: `hrc_alloc`, `hrc_free`, `hrc_load_model`, `hrc_reset_tracking`,
//!   `hrc_set_background`, `hrc_clear_background`, `hrc_process`, `hrc_protocol_step`, `hrc_training_step`, `hrc_arm_packets`, `hrc_parts_load`, `hrc_parts_detect`, `hrc_parts_scene`, `hrc_assembly_new`, `hrc_assembly_load_model`, `hrc_assembly_push`, `hrc_assembly_finish`, `hrc_output_ptr`) that exchanges JSON through the module's memory and never calls into
//!   JavaScript, so wasmtime can run the very `.wasm` file the browser loads in the parity
//!   tests (its wasm-bindgen imports defined as traps);
//! * on wasm32, a wasm-bindgen API (`WasmRecognizer` with its calibration, learned second
//!   stage (landmark model, on/off, tracking), reference of the empty scene, decision table and canvas overlay, `WasmProtocol`, `WasmTraining`, `WasmAssembly` (the assembly understanding), `poses_json`, `calibration_box`,
//!   `draw_calibration_box`) for the training page, drawing through web-sys
//!   ([`overlay`]), with `console_error_panic_hook` installed so any bug is visible.
//!
//! Built natively, the crate is an rlib whose [`session`] types the parity tests use to
//! build the same JSON with the native core.

pub mod abi;
pub mod assembly;
#[cfg(target_arch = "wasm32")]
mod bindgen;
pub mod overlay;
pub mod parts;
pub mod session;

#[cfg(target_arch = "wasm32")]
pub use bindgen::{
    calibration_box, draw_calibration_box, poses_json, WasmAssembly, WasmProtocol, WasmRecognizer,
    WasmTraining,
};
pub use session::{
    arm_packets, decision_table, export_calibration, format_from_code, load_calibration,
    load_landmark_model, protocol_step, score_rows, set_background_frame, training_step, ArmInput,
    ArmOutput, ArmPackets, CallError, DecisionRow, DecisionTable, ErrorBody, ErrorReport, Practice,
    ProtocolInput, ProtocolOutput, SavedCalibration, ScoreRow, Session, TrainingInput,
    TrainingOutput, CALIBRATION_VERSION, FORMAT_BGRA8, FORMAT_RGB8, FORMAT_RGBA8, FORMAT_YUYV,
};
