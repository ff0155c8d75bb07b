//! The wasm-bindgen API the training page uses: a recogniser and a protocol object that
//! speak JSON strings, errors as `JsError`. The same [`crate::session`] code runs behind
//! the C ABI, so what the page sees is what the parity tests checked.

use crate::assembly::AssemblySession;
use crate::overlay::{self, canvas, OverlayOptions};
use crate::session::{
    decision_table, export_calibration, load_calibration, pose_of, process_frame, protocol_step,
    score_rows, set_background_frame, CallError, ProtocolInput, FORMAT_RGB8, FORMAT_RGBA8,
};
use hrc_core::assembly::demo::{DemoSpec, Demonstration};
use hrc_core::image::ImageView;
use hrc_core::image::PixelFormat;
use hrc_core::parts::scene::PartMeshes;
use hrc_core::pose::POSES;
use hrc_core::protocol::{ProtocolConfig, Reading, TwoPose};
use hrc_core::recognizer::{LandmarkNet, Recognizer, RecognizerConfig};
use hrc_core::time::Millis;
use hrc_core::training::TrainingSession;
use wasm_bindgen::prelude::*;
use web_sys::CanvasRenderingContext2d;

fn js(e: impl core::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// A JavaScript exception from a canvas call, as a `JsError` with its message.
fn js_value(e: JsValue) -> JsError {
    let msg = e
        .as_string()
        .or_else(|| {
            e.dyn_ref::<js_sys::Error>()
                .map(|e| String::from(e.message()))
        })
        .unwrap_or_else(|| String::from("canvas call failed"));
    JsError::new(&msg)
}

/// The recogniser for the page's camera frames.
#[wasm_bindgen]
pub struct WasmRecognizer {
    inner: Recognizer,
    processed: bool,
    scratch: canvas::Scratch,
    /// A copy of the loaded landmark net, so the learned stage can be switched back on
    /// after [`WasmRecognizer::set_learned_stage`] took it out of the recogniser.
    net: Option<LandmarkNet>,
    learned: bool,
}

#[wasm_bindgen]
impl WasmRecognizer {
    /// A recogniser with the default configuration, or with `config_json` (a
    /// `RecognizerConfig`; missing fields take their defaults). Throws for JSON that is not
    /// such a config, or a field out of its range (the message names it and the range).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: Option<String>) -> Result<WasmRecognizer, JsError> {
        console_error_panic_hook::set_once();
        let config = match config_json {
            Some(s) => serde_json::from_str::<RecognizerConfig>(&s).map_err(js)?,
            None => RecognizerConfig::default(),
        };
        Ok(WasmRecognizer {
            learned: config.landmarks.enabled,
            inner: Recognizer::new(config).map_err(js)?,
            processed: false,
            scratch: canvas::Scratch::default(),
            net: None,
        })
    }

    /// Installs the learned second stage from the bytes of a `hand_landmark_*.hrcnn` file
    /// (e.g. fetched from `pkg/`). Throws a message naming the problem for bytes that are
    /// not such a model, and keeps the model it had. Tracking starts afresh.
    pub fn load_landmark_model(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        let net = LandmarkNet::from_bytes(bytes).map_err(|e| js(CallError::Model(e)))?;
        if self.learned {
            self.inner.set_landmark_net(Some(net.clone()));
        }
        self.net = Some(net);
        Ok(())
    }

    /// Removes the landmark model: the recogniser is the classical pipeline alone.
    pub fn unload_landmark_model(&mut self) {
        self.net = None;
        self.inner.set_landmark_net(None);
    }

    /// Whether a landmark model is loaded (used or not).
    pub fn has_landmark_model(&self) -> bool {
        self.net.is_some()
    }

    /// Switches the learned second stage on or off (it needs a loaded model to run). Off,
    /// frames go through the classical pipeline alone — right for the synthetic frames,
    /// on which the net is poor. Tracking starts afresh.
    pub fn set_learned_stage(&mut self, on: bool) {
        self.learned = on;
        // The core's config has no setter; installing or removing the net is the same switch
        // (`uses_landmarks` = net installed and `config.landmarks.enabled`).
        self.inner
            .set_landmark_net(if on { self.net.clone() } else { None });
    }

    /// Whether frames go through the learned second stage (a model is loaded and it is on).
    pub fn uses_landmarks(&self) -> bool {
        self.inner.uses_landmarks()
    }

    /// Forgets the tracked hand: the next frame is searched from scratch. Call it when the
    /// camera or source changes.
    pub fn reset_tracking(&mut self) {
        self.inner.reset_tracking();
    }

    /// Recognises an RGBA frame (a canvas `ImageData`): the `Observation` as JSON.
    pub fn process_rgba(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
    ) -> Result<String, JsError> {
        self.process(data, width, height, FORMAT_RGBA8)
    }

    /// Recognises an RGB frame: the `Observation` as JSON.
    pub fn process_rgb(&mut self, data: &[u8], width: u32, height: u32) -> Result<String, JsError> {
        self.process(data, width, height, FORMAT_RGB8)
    }

    fn process(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        format: u32,
    ) -> Result<String, JsError> {
        let obs = process_frame(&mut self.inner, data, width, height, format).map_err(js)?;
        self.processed = true;
        serde_json::to_string(obs).map_err(js)
    }

    /// Takes an RGBA frame (a canvas `ImageData` of the empty scene, e.g. the mean of a few
    /// camera frames) as the reference: from the next frame on, only what changed since it
    /// may be skin. Each observation's `mask.background` then says `"used"`, `"stale"` (most
    /// of the scene changed: take a new one) or `"other_size"`, and `mask.changed_fraction`
    /// how much changed. Throws (keeping the reference as it was) for a buffer that does not
    /// fit the size.
    pub fn set_background_rgba(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(), JsError> {
        set_background_frame(&mut self.inner, data, width, height, FORMAT_RGBA8).map_err(js)
    }

    /// [`WasmRecognizer::set_background_rgba`] for an RGB frame.
    pub fn set_background_rgb(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
    ) -> Result<(), JsError> {
        set_background_frame(&mut self.inner, data, width, height, FORMAT_RGB8).map_err(js)
    }

    /// Forgets the reference of the empty scene.
    pub fn clear_background(&mut self) {
        self.inner.clear_background();
    }

    /// Whether a reference of the empty scene is set.
    pub fn has_background(&self) -> bool {
        self.inner.has_background()
    }

    /// Learns the operator's skin colour from the skin-like pixels of the box
    /// `[x0, y0, x1, y1]` (inclusive) of an RGBA frame: the model as JSON, or `null` when
    /// the box holds too few skin-like pixels (calibration unchanged).
    #[allow(clippy::too_many_arguments)] // a flat signature is what JavaScript passes best
    pub fn calibrate_rgba(
        &mut self,
        data: &[u8],
        width: u32,
        height: u32,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
    ) -> Result<String, JsError> {
        let view = ImageView::packed(data, width, height, PixelFormat::Rgba8)
            .map_err(|e| js(CallError::View(e)))?;
        let model = self.inner.calibrate(&view, [x0, y0, x1, y1]);
        serde_json::to_string(&model).map_err(js)
    }

    /// Forgets the calibration.
    pub fn clear_calibration(&mut self) {
        self.inner.clear_calibration();
    }

    /// The calibration as `{"version": 1, "model": {...}}` JSON for the page to store, or
    /// `undefined` when not calibrated.
    pub fn export_calibration(&self) -> Option<String> {
        export_calibration(&self.inner)
    }

    /// Restores a calibration from [`WasmRecognizer::export_calibration`]. Throws (and keeps
    /// the current calibration) when the data is not JSON, of another version, or holds an
    /// unusable model.
    pub fn load_calibration(&mut self, json: &str) -> Result<(), JsError> {
        load_calibration(&mut self.inner, json.as_bytes()).map_err(js)
    }

    /// The configuration in use, as `RecognizerConfig` JSON (every field, defaults filled
    /// in): what the page's own arithmetic must agree with, e.g. `background.min_difference`
    /// for its stillness check of the empty-scene picture.
    pub fn config_json(&self) -> String {
        // A config of plain numbers and flags always serialises; "{}" is unreachable.
        serde_json::to_string(self.inner.config()).unwrap_or_else(|_| String::from("{}"))
    }

    /// The decision table of this recogniser's configuration, as JSON: `{"thresholds":
    /// {...}, "rows": [{"segments", "thumb", "threshold_deg", "above", "at_or_below"}]}`.
    pub fn decision_json(&self) -> String {
        serde_json::to_string(&decision_table(&self.inner.config().decision))
            .unwrap_or_else(|_| String::from("{}"))
    }

    /// Draws the last frame's overlay on `ctx` (frame pixel coordinates). `options_json`
    /// is an `OverlayOptions` (`{"mask": false, ...}`, missing layers drawn); `frame_ms`
    /// and `fps` are shown when `frame_ms` > 0. Draws nothing before the first frame.
    pub fn draw_overlay(
        &mut self,
        ctx: &CanvasRenderingContext2d,
        options_json: &str,
        frame_ms: f64,
        fps: f64,
    ) -> Result<(), JsError> {
        let opts: OverlayOptions = serde_json::from_str(options_json).map_err(js)?;
        if !self.processed {
            return Ok(());
        }
        canvas::draw(
            ctx,
            self.inner.observation(),
            self.inner.mask(),
            &opts,
            frame_ms,
            fps,
            &mut self.scratch,
        )
        .map_err(js_value)
    }

    /// The last frame's final skin mask at working resolution, one byte per pixel (1 = skin).
    pub fn mask(&self) -> Vec<u8> {
        self.inner.mask().0.data.clone()
    }

    /// Width of [`WasmRecognizer::mask`].
    pub fn mask_width(&self) -> u32 {
        u32::try_from(self.inner.mask().0.width).unwrap_or(0)
    }

    /// Height of [`WasmRecognizer::mask`].
    pub fn mask_height(&self) -> u32 {
        u32::try_from(self.inner.mask().0.height).unwrap_or(0)
    }

    /// Frame pixels per mask pixel.
    pub fn mask_scale(&self) -> u32 {
        self.inner.mask().1
    }
}

/// The two-pose protocol for practice drills.
#[wasm_bindgen]
pub struct WasmProtocol {
    inner: TwoPose,
}

#[wasm_bindgen]
impl WasmProtocol {
    /// A protocol with the default timings, or `config_json` (a `ProtocolConfig`).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: Option<String>) -> Result<WasmProtocol, JsError> {
        console_error_panic_hook::set_once();
        let config = match config_json {
            Some(s) => serde_json::from_str::<ProtocolConfig>(&s).map_err(js)?,
            None => ProtocolConfig::default(),
        };
        Ok(WasmProtocol {
            inner: TwoPose::new(config),
        })
    }

    /// Applies one JSON protocol input (an `observed` input counts as no hand here: use
    /// [`WasmProtocol::step_observed`]). Returns the `ProtocolOutput` as JSON.
    pub fn step(&mut self, input_json: &str) -> Result<String, JsError> {
        let input: ProtocolInput = serde_json::from_str(input_json).map_err(js)?;
        let out = protocol_step(&mut self.inner, input, None);
        serde_json::to_string(&out).map_err(js)
    }

    /// Feeds the reading of `recognizer`'s last frame at `now_ms` (e.g. `performance.now()`).
    /// Returns the `ProtocolOutput` as JSON.
    pub fn step_observed(
        &mut self,
        recognizer: &WasmRecognizer,
        now_ms: f64,
    ) -> Result<String, JsError> {
        // `as` saturates and maps NaN to 0: a broken clock cannot panic here.
        let now = Millis(now_ms as u64);
        let last = recognizer.processed.then(|| recognizer.inner.observation());
        let out = protocol_step(&mut self.inner, ProtocolInput::Observed { now }, last);
        serde_json::to_string(&out).map_err(js)
    }
}

/// The assembly understanding of the page's camera: the same [`AssemblySession`] as
/// `hrc_assembly_*`, its outputs as JSON strings, its errors thrown with the message of
/// the C ABI's error object.
#[wasm_bindgen]
pub struct WasmAssembly {
    inner: AssemblySession,
}

#[wasm_bindgen]
impl WasmAssembly {
    /// A session with `params_json` (an assembly parameter file; empty: the shipped one),
    /// `features` (`hand`, `parts` or `both`) and `camera_json` (a camera calibration;
    /// empty: the default table camera scaled to the frame). Renders the parts'
    /// templates, which takes a few seconds.
    #[wasm_bindgen(constructor)]
    pub fn new(
        params_json: &str,
        features: &str,
        camera_json: &str,
    ) -> Result<WasmAssembly, JsError> {
        console_error_panic_hook::set_once();
        let inner = AssemblySession::new(params_json.as_bytes(), features, camera_json.as_bytes())
            .map_err(js)?;
        Ok(WasmAssembly { inner })
    }

    /// `{"features", "delay", "parts"}` as JSON.
    pub fn info_json(&self) -> String {
        serde_json::to_string(&self.inner.info()).unwrap_or_else(|_| String::from("{}"))
    }

    /// Installs the hand landmark model (a `hand_landmark_*.hrcnn` file's bytes).
    pub fn load_landmark_model(&mut self, bytes: &[u8]) -> Result<(), JsError> {
        self.inner.load_landmark_model(bytes).map_err(js)
    }

    /// Pushes one RGBA frame (a canvas's `ImageData.data`): `{"result", "parts",
    /// "landmarks"}` as JSON (see `hrc_assembly_push`).
    pub fn push_frame(&mut self, rgba: &[u8], width: u32, height: u32) -> Result<String, JsError> {
        let out = self
            .inner
            .push(rgba, width, height, FORMAT_RGBA8)
            .map_err(js)?;
        serde_json::to_string(&out).map_err(js)
    }

    /// The segments so far (`[{"segment": …}]`) as JSON; the last may still grow.
    pub fn segments_json(&self) -> String {
        serde_json::to_string(&self.inner.segments()).unwrap_or_else(|_| String::from("[]"))
    }

    /// Ends the take: `{"results", "segments"}` as JSON; the next frame starts a new one.
    pub fn finish(&mut self) -> Result<String, JsError> {
        serde_json::to_string(&self.inner.finish()).map_err(js)
    }
}

/// A synthetic assembly demonstration ([`Demonstration`]) rendered by the module, frame by
/// frame: the Assembly view's source when the page has no camera.
#[wasm_bindgen]
pub struct WasmDemonstration {
    demo: Demonstration,
    meshes: PartMeshes,
}

#[wasm_bindgen]
impl WasmDemonstration {
    /// The demonstration of `seed` at 640 × 480 (as `hrc-station assembly render --demo`).
    #[wasm_bindgen(constructor)]
    pub fn new(seed: u32) -> Result<WasmDemonstration, JsError> {
        console_error_panic_hook::set_once();
        let meshes = PartMeshes::built_in()
            .ok_or_else(|| JsError::new("the built-in part meshes could not be made"))?;
        let demo = Demonstration::sample(u64::from(seed), &DemoSpec::default());
        Ok(WasmDemonstration { demo, meshes })
    }

    /// Frames in the take.
    pub fn frames(&self) -> u32 {
        u32::try_from(self.demo.frames()).unwrap_or(u32::MAX)
    }

    /// Frames per second it is scripted at.
    pub fn fps(&self) -> u32 {
        self.demo.fps()
    }

    /// Frame `i` (wrapped to the take) as RGBA, width × height × 4 bytes.
    pub fn render_rgba(&self, i: u32) -> Vec<u8> {
        let n = self.demo.frames().max(1);
        let frame = self.demo.render_frame(i as usize % n, &self.meshes);
        let mut rgba = Vec::with_capacity(frame.rgb.len() / 3 * 4);
        for px in frame.rgb.chunks_exact(3) {
            rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
        }
        rgba
    }

    /// The frames' width, pixels.
    pub fn width(&self) -> u32 {
        DemoSpec::default().width
    }

    /// The frames' height, pixels.
    pub fn height(&self) -> u32 {
        DemoSpec::default().height
    }

    /// The true class of frame `i` (wrapped): `screw`, `insert` or `other`.
    pub fn truth(&self, i: u32) -> String {
        let n = self.demo.frames().max(1);
        String::from(self.demo.class(i as usize % n).name())
    }
}

/// The 14 poses of docs/poses.md (label, kind, fingers, twin, how to show it) as JSON.
#[wasm_bindgen]
pub fn poses_json() -> String {
    serde_json::to_string(&POSES).unwrap_or_else(|_| String::from("[]"))
}

/// The calibration box `[x0, y0, x1, y1]` (inclusive) for a `width × height` frame.
#[wasm_bindgen]
pub fn calibration_box(width: u32, height: u32) -> Vec<u32> {
    overlay::calibration_box(width, height).to_vec()
}

/// Draws the dashed calibration box `[x0, y0, x1, y1]` with `text` under it.
#[wasm_bindgen]
pub fn draw_calibration_box(
    ctx: &CanvasRenderingContext2d,
    bbox: &[u32],
    text: &str,
) -> Result<(), JsError> {
    let b: [u32; 4] = bbox
        .try_into()
        .map_err(|_| JsError::new(&format!("a box has 4 numbers, got {}", bbox.len())))?;
    canvas::draw_box(ctx, b, text).map_err(js_value)
}

/// Practice sessions: the next target, hold-to-confirm with the station's hold rules, and
/// per-pose scores the page saves (see `hrc_core::training`). Times are the page's
/// `performance.now()` milliseconds.
#[wasm_bindgen]
pub struct WasmTraining {
    inner: TrainingSession,
    config: ProtocolConfig,
}

fn millis(ms: f64) -> Millis {
    // `as` saturates and maps NaN to 0: a broken clock cannot panic here.
    Millis(ms as u64)
}

fn protocol_config(config_json: Option<String>) -> Result<ProtocolConfig, JsError> {
    match config_json {
        Some(s) => serde_json::from_str::<ProtocolConfig>(&s).map_err(js),
        None => Ok(ProtocolConfig::default()),
    }
}

#[wasm_bindgen]
impl WasmTraining {
    /// An empty session with the default protocol timings, or `config_json` (a
    /// `ProtocolConfig`: `hold_ms`, `max_gap_ms`, `min_confidence` apply).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: Option<String>) -> Result<WasmTraining, JsError> {
        console_error_panic_hook::set_once();
        let config = protocol_config(config_json)?;
        Ok(WasmTraining {
            inner: TrainingSession::new(&config),
            config,
        })
    }

    /// A session with the scores saved by [`WasmTraining::save`]. Throws a message naming
    /// the problem for data that is not JSON, of another version, or inconsistent.
    pub fn load(state_json: &str, config_json: Option<String>) -> Result<WasmTraining, JsError> {
        console_error_panic_hook::set_once();
        let config = protocol_config(config_json)?;
        let inner = TrainingSession::load_json(&config, state_json.as_bytes())
            .map_err(|e| js(CallError::Training(e)))?;
        Ok(WasmTraining { inner, config })
    }

    /// The scores as versioned JSON, for localStorage.
    pub fn save(&self) -> String {
        self.inner.save_json()
    }

    /// Clears all scores.
    pub fn reset(&mut self) {
        self.inner.reset();
    }

    /// The hold time, ms (for the page's words).
    pub fn hold_ms(&self) -> f64 {
        self.config.hold_ms as f64
    }

    /// The label of the pose to practise next, weakest first; `counter` picks among equals.
    pub fn next_target(&self, counter: u32) -> String {
        String::from(self.inner.next_target(u64::from(counter)).label())
    }

    /// Starts an attempt at the pose `label` at `now_ms` (an open attempt is dropped
    /// unscored).
    pub fn begin(&mut self, label: &str, now_ms: f64) -> Result<(), JsError> {
        let pose = pose_of(label).map_err(js)?;
        self.inner.begin(pose, millis(now_ms));
        Ok(())
    }

    /// Scores the open attempt as a miss; the label it was for, or `undefined`.
    pub fn skip(&mut self) -> Option<String> {
        self.inner.skip().map(|p| String::from(p.label()))
    }

    /// The open attempt's target label, or `undefined`.
    pub fn target(&self) -> Option<String> {
        self.inner.target().map(|p| String::from(p.label()))
    }

    /// Feeds the reading of `recognizer`'s last frame at `now_ms`: the `Progress` as JSON
    /// (`"Idle"`, `{"Waiting": {...}}`, `{"Holding": {..., "progress"}}`, `{"Confirmed":
    /// {..., "time_to_correct_ms"}}`).
    pub fn observe(&mut self, recognizer: &WasmRecognizer, now_ms: f64) -> String {
        let (reading, confidence) = if recognizer.processed {
            let o = recognizer.inner.observation();
            (o.reading(), o.confidence)
        } else {
            (Reading::NoHand, 0.0)
        };
        let p = self.inner.observe(millis(now_ms), reading, confidence);
        serde_json::to_string(&p).unwrap_or_else(|_| String::from("\"Idle\""))
    }

    /// All 14 poses' scores as JSON: `[{"pose", "attempts", "correct", "best_ms",
    /// "mean_ms"}]` in table order.
    pub fn scores_json(&self) -> String {
        serde_json::to_string(&score_rows(&self.inner)).unwrap_or_else(|_| String::from("[]"))
    }
}
