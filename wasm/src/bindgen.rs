//! The wasm-bindgen API the training page uses: a recogniser and a protocol object that
//! speak JSON strings, errors as `JsError`. The same [`crate::session`] code runs behind
//! the C ABI, so what the page sees is what the parity tests checked.

use crate::session::{
    process_frame, protocol_step, CallError, ProtocolInput, FORMAT_RGB8, FORMAT_RGBA8,
};
use hrc_core::image::ImageView;
use hrc_core::image::PixelFormat;
use hrc_core::pose::POSES;
use hrc_core::protocol::{ProtocolConfig, TwoPose};
use hrc_core::recognizer::{Recognizer, RecognizerConfig};
use hrc_core::time::Millis;
use wasm_bindgen::prelude::*;

fn js(e: impl core::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// The recogniser for the page's camera frames.
#[wasm_bindgen]
pub struct WasmRecognizer {
    inner: Recognizer,
    processed: bool,
}

#[wasm_bindgen]
impl WasmRecognizer {
    /// A recogniser with the default configuration, or with `config_json` (a
    /// `RecognizerConfig`; missing fields take their defaults).
    #[wasm_bindgen(constructor)]
    pub fn new(config_json: Option<String>) -> Result<WasmRecognizer, JsError> {
        console_error_panic_hook::set_once();
        let config = match config_json {
            Some(s) => serde_json::from_str::<RecognizerConfig>(&s).map_err(js)?,
            None => RecognizerConfig::default(),
        };
        Ok(WasmRecognizer {
            inner: Recognizer::new(config),
            processed: false,
        })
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

/// The 14 poses of docs/poses.md (label, kind, fingers, twin, how to show it) as JSON.
#[wasm_bindgen]
pub fn poses_json() -> String {
    serde_json::to_string(&POSES).unwrap_or_else(|_| String::from("[]"))
}
