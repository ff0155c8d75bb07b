//! The recogniser's overlay for the page's live view: skin mask, chosen hand contour, palm
//! and separation circles, wrist line, finger segments with the thumb highlighted, the
//! learned stage's 21-landmark skeleton with the extended fingertips marked, and the
//! numbers (pose, confidence, segments, θmax against its threshold, landmark presence and
//! fingers, the reference of the empty scene and how much changed since it, frame time,
//! fps).
//!
//! What to draw is computed here on every target (so `cargo test -p hrc-wasm` checks it);
//! the drawing itself (`canvas`, wasm32 only) puts it on a `CanvasRenderingContext2d`
//! through web-sys, so native builds and the C ABI never touch a page.

use hrc_core::image::Plane;
use hrc_core::pose::finger;
use hrc_core::recognizer::landmarks::extended_tips;
use hrc_core::recognizer::{BackgroundUse, Landmarks, Observation};
use serde::{Deserialize, Serialize};

/// Which layers to draw; JSON with every field optional (missing = drawn).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct OverlayOptions {
    /// The final skin mask, tinted.
    pub mask: bool,
    /// The chosen hand's contour.
    pub contour: bool,
    /// The palm circle and the finger separation circle.
    pub palm: bool,
    /// The wrist line.
    pub wrist: bool,
    /// Finger segments, the thumb highlighted.
    pub fingers: bool,
    /// The learned stage's landmark skeleton and extended fingertips (when it ran).
    pub landmarks: bool,
    /// The numbers box.
    pub stats: bool,
}

impl Default for OverlayOptions {
    fn default() -> Self {
        OverlayOptions {
            mask: true,
            contour: true,
            palm: true,
            wrist: true,
            fingers: true,
            landmarks: true,
            stats: true,
        }
    }
}

/// The overlay's colours (CSS).
pub mod colors {
    /// Skin mask tint, RGBA bytes (alpha 110 of 255).
    pub const MASK: [u8; 4] = [255, 0, 200, 110];
    /// Hand contour.
    pub const CONTOUR: &str = "#ffd400";
    /// Palm circle and centre.
    pub const PALM: &str = "#00e5ff";
    /// Finger separation circle.
    pub const CIRCLE: &str = "rgba(0,229,255,0.55)";
    /// Wrist line.
    pub const WRIST: &str = "#ff6d00";
    /// The crop of the closer look at a small hand.
    pub const CLOSER_LOOK: &str = "rgba(0,160,255,0.8)";
    /// Finger segments.
    pub const FINGER: &str = "#76ff03";
    /// The thumb's segment.
    pub const THUMB: &str = "#ff1744";
    /// The landmark skeleton's bones and joints.
    pub const SKELETON: &str = "rgba(255,255,255,0.85)";
    /// An extended fingertip found by the landmark rules.
    pub const TIP: &str = "#e040fb";
}

/// The bones of MediaPipe's 21-landmark hand: wrist 0; thumb 1–4; index, middle, ring and
/// little finger 5–8, 9–12, 13–16, 17–20 (knuckle to tip); the palm's edges.
pub const HAND_BONES: [(usize, usize); 21] = [
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 4),
    (0, 5),
    (5, 6),
    (6, 7),
    (7, 8),
    (5, 9),
    (9, 10),
    (10, 11),
    (11, 12),
    (9, 13),
    (13, 14),
    (14, 15),
    (15, 16),
    (13, 17),
    (17, 18),
    (18, 19),
    (19, 20),
    (0, 17),
];

/// One-letter names of the fingers, thumb first (as in the page's chips).
const FINGER_LETTERS: [(u8, &str); 5] = [
    (finger::THUMB, "T"),
    (finger::INDEX, "I"),
    (finger::MIDDLE, "M"),
    (finger::RING, "R"),
    (finger::LITTLE, "L"),
];

/// A bone: a line segment between two landmarks, frame pixels.
pub type Bone = [[f32; 2]; 2];
/// An extended fingertip: its finger's letter and where it is, frame pixels.
pub type Tip = (&'static str, [f32; 2]);

/// The skeleton to draw: the bones as frame-pixel line segments and the extended
/// fingertips with their finger's letter.
#[must_use]
pub fn skeleton(lm: &Landmarks) -> (Vec<Bone>, Vec<Tip>) {
    let xy = |i: usize| lm.points.get(i).map(|p| [p[0], p[1]]);
    let bones = HAND_BONES
        .iter()
        .filter_map(|&(a, b)| Some([xy(a)?, xy(b)?]))
        .collect();
    let tips = extended_tips(&lm.points, lm.fingers)
        .map(|(bit, p)| {
            let letter = FINGER_LETTERS
                .iter()
                .find(|(b, _)| *b == bit)
                .map_or("?", |(_, l)| *l);
            (letter, p)
        })
        .collect();
    (bones, tips)
}

/// Writes `mask` (1 = skin) as RGBA pixels, tinted where set and transparent elsewhere.
pub fn mask_rgba(mask: &Plane<u8>, out: &mut Vec<u8>) {
    out.clear();
    out.reserve(mask.data.len() * 4);
    for &m in &mask.data {
        out.extend_from_slice(&if m != 0 { colors::MASK } else { [0; 4] });
    }
}

/// The numbers box: pose and confidence; segments, thumb, θmax and its threshold (or why
/// there is no hand); frame time and rate when the host measured them (`frame_ms` > 0).
#[must_use]
pub fn stats_lines(obs: &Observation, frame_ms: f64, fps: f64) -> Vec<String> {
    let mut lines = Vec::with_capacity(3);
    let pose = obs.pose.map_or("–", |p| p.label());
    lines.push(format!("pose {pose}  conf {:.2}", obs.confidence));
    if let Some(h) = &obs.hand {
        let th = obs
            .threshold_deg
            .map_or_else(String::new, |t| format!(" vs {}°", t.round()));
        lines.push(format!(
            "{} seg{}  θmax {}°{th}",
            h.segments.len(),
            if h.thumb { " +thumb" } else { "" },
            h.theta_max_deg.round()
        ));
    } else if let Some(n) = obs.no_pose {
        lines.push(format!("{n:?}"));
    }
    if let Some(lm) = &obs.landmarks {
        let fingers: String = FINGER_LETTERS
            .iter()
            .filter(|(bit, _)| lm.fingers.has(*bit))
            .map(|(_, l)| *l)
            .collect();
        lines.push(format!(
            "landmarks p {:.2}  {}{}",
            lm.presence,
            if fingers.is_empty() { "fist" } else { &fingers },
            if lm.tracked { "  tracked" } else { "" }
        ));
    }
    if let Some(line) = background_line(obs) {
        lines.push(line);
    }
    if frame_ms > 0.0 {
        lines.push(format!("{frame_ms:.1} ms/frame  {fps:.1} fps"));
    }
    lines
}

/// The numbers box's line on the reference of the empty scene, when one is set: whether
/// this frame used it and how much of the scene changed since it.
#[must_use]
pub fn background_line(obs: &Observation) -> Option<String> {
    let pct = (obs.mask.changed_fraction * 100.0).round();
    match obs.mask.background {
        BackgroundUse::None => None,
        BackgroundUse::Used => Some(format!("reference used  {pct}% changed")),
        BackgroundUse::Stale => Some(format!("reference out of date  {pct}% changed")),
        BackgroundUse::OtherSize => Some(String::from("reference of another size")),
        // A state added to the core later: say it is not used, in its own words.
        other => Some(format!("reference not used ({other:?})")),
    }
}

/// The calibration box `[x0, y0, x1, y1]` (inclusive) for a `width × height` frame: the
/// middle 22 % × 30 %, where the operator holds the open palm.
#[must_use]
pub fn calibration_box(width: u32, height: u32) -> [u32; 4] {
    let (w, h) = (f64::from(width), f64::from(height));
    // Rounded like the page's pixels; all values lie within the frame.
    let (bw, bh) = ((w * 0.22).round().max(1.0), (h * 0.3).round().max(1.0));
    let (x0, y0) = (((w - bw) / 2.0).round(), ((h - bh) / 2.0).round());
    [x0, y0, x0 + bw - 1.0, y0 + bh - 1.0].map(|v| v.max(0.0) as u32)
}

/// Line width for a frame `width` pixels wide (thin lines vanish on big frames).
#[must_use]
pub fn line_width(width: u32) -> f64 {
    (f64::from(width) / 320.0).max(2.0)
}

/// Drawing on a canvas through web-sys (the page only).
#[cfg(target_arch = "wasm32")]
pub mod canvas {
    use super::{colors, line_width, mask_rgba, skeleton, stats_lines, OverlayOptions};
    use core::f64::consts::TAU;
    use hrc_core::image::Plane;
    use hrc_core::recognizer::Observation;
    use wasm_bindgen::{Clamped, JsCast, JsValue};
    use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement, ImageData};

    /// Buffers reused from frame to frame: the mask's pixels and a canvas to scale it from.
    #[derive(Default)]
    pub struct Scratch {
        rgba: Vec<u8>,
        canvas: Option<(HtmlCanvasElement, CanvasRenderingContext2d)>,
    }

    fn dash(ctx: &CanvasRenderingContext2d, pattern: &[f64]) -> Result<(), JsValue> {
        let a = js_sys::Array::new();
        for &v in pattern {
            a.push(&JsValue::from_f64(v));
        }
        ctx.set_line_dash(&a)
    }

    fn dot(ctx: &CanvasRenderingContext2d, x: f64, y: f64, r: f64) -> Result<(), JsValue> {
        ctx.begin_path();
        ctx.arc(x, y, r, 0.0, TAU)?;
        ctx.fill();
        Ok(())
    }

    impl Scratch {
        /// A 2-D context on a canvas of `w × h` owned by this scratch space.
        fn mask_canvas(
            &mut self,
            w: u32,
            h: u32,
        ) -> Result<&(HtmlCanvasElement, CanvasRenderingContext2d), JsValue> {
            if self.canvas.is_none() {
                let doc = web_sys::window()
                    .and_then(|w| w.document())
                    .ok_or_else(|| JsValue::from_str("no document to draw the mask in"))?;
                let c: HtmlCanvasElement = doc.create_element("canvas")?.dyn_into()?;
                let ctx: CanvasRenderingContext2d = c
                    .get_context("2d")?
                    .ok_or_else(|| JsValue::from_str("no 2d context for the mask"))?
                    .dyn_into()?;
                self.canvas = Some((c, ctx));
            }
            let pair = self
                .canvas
                .as_ref()
                .ok_or_else(|| JsValue::from_str("mask canvas missing"))?;
            if pair.0.width() != w || pair.0.height() != h {
                pair.0.set_width(w);
                pair.0.set_height(h);
            }
            Ok(pair)
        }
    }

    fn draw_mask(
        ctx: &CanvasRenderingContext2d,
        mask: &Plane<u8>,
        scale: u32,
        scratch: &mut Scratch,
    ) -> Result<(), JsValue> {
        let (Ok(w), Ok(h)) = (u32::try_from(mask.width), u32::try_from(mask.height)) else {
            return Ok(());
        };
        if w == 0 || h == 0 {
            return Ok(());
        }
        mask_rgba(mask, &mut scratch.rgba);
        let img = ImageData::new_with_u8_clamped_array_and_sh(Clamped(&scratch.rgba), w, h)?;
        let (c, mctx) = scratch.mask_canvas(w, h)?;
        mctx.put_image_data(&img, 0.0, 0.0)?;
        ctx.save();
        ctx.set_image_smoothing_enabled(false);
        let s = f64::from(scale.max(1));
        let r = ctx.draw_image_with_html_canvas_element_and_dw_and_dh(
            c,
            0.0,
            0.0,
            f64::from(w) * s,
            f64::from(h) * s,
        );
        ctx.restore();
        r
    }

    /// Draws the overlay of `obs` (frame pixel coordinates) on `ctx`; `mask` and `scale`
    /// are the recogniser's final mask and its factor to frame pixels.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        ctx: &CanvasRenderingContext2d,
        obs: &Observation,
        mask: (&Plane<u8>, u32),
        opts: &OverlayOptions,
        frame_ms: f64,
        fps: f64,
        scratch: &mut Scratch,
    ) -> Result<(), JsValue> {
        if opts.mask {
            draw_mask(ctx, mask.0, mask.1, scratch)?;
        }
        let lw = line_width(obs.width);
        ctx.set_line_width(lw);
        // A small hand was read on a crop at a finer reduction than the mask shown.
        if let (Some(look), true) = (obs.closer_look, opts.contour) {
            let [x0, y0, x1, y1] = look.crop.map(f64::from);
            dash(ctx, &[4.0, 4.0])?;
            ctx.set_stroke_style_str(colors::CLOSER_LOOK);
            ctx.stroke_rect(x0, y0, x1 - x0 + 1.0, y1 - y0 + 1.0);
            dash(ctx, &[])?;
        }
        if let Some(h) = &obs.hand {
            if opts.contour && h.contour.len() > 2 {
                ctx.set_stroke_style_str(colors::CONTOUR);
                ctx.begin_path();
                for (i, p) in h.contour.iter().enumerate() {
                    let (x, y) = (f64::from(p[0]), f64::from(p[1]));
                    if i == 0 {
                        ctx.move_to(x, y);
                    } else {
                        ctx.line_to(x, y);
                    }
                }
                ctx.close_path();
                ctx.stroke();
            }
            let [cx, cy] = h.palm_centre.map(f64::from);
            if opts.palm {
                ctx.set_stroke_style_str(colors::PALM);
                ctx.begin_path();
                ctx.arc(cx, cy, f64::from(h.palm_radius).max(0.0), 0.0, TAU)?;
                ctx.stroke();
                dash(ctx, &[6.0, 4.0])?;
                ctx.set_stroke_style_str(colors::CIRCLE);
                ctx.begin_path();
                ctx.arc(cx, cy, f64::from(h.circle_radius).max(0.0), 0.0, TAU)?;
                ctx.stroke();
                dash(ctx, &[])?;
                ctx.set_fill_style_str(colors::PALM);
                dot(ctx, cx, cy, lw * 1.5)?;
            }
            if opts.wrist {
                let [[x0, y0], [x1, y1]] = h.wrist;
                ctx.set_stroke_style_str(colors::WRIST);
                ctx.set_line_width(lw * 1.5);
                ctx.begin_path();
                ctx.move_to(f64::from(x0), f64::from(y0));
                ctx.line_to(f64::from(x1), f64::from(y1));
                ctx.stroke();
                ctx.set_line_width(lw);
            }
            if opts.fingers {
                ctx.set_font(&format!(
                    "bold {}px system-ui, sans-serif",
                    (12.0 * lw / 2.0 + 6.0).round()
                ));
                for s in &h.segments {
                    let color = if s.thumb {
                        colors::THUMB
                    } else {
                        colors::FINGER
                    };
                    let [bx, by] = s.base.map(f64::from);
                    let [tx, ty] = s.tip.map(f64::from);
                    ctx.set_stroke_style_str(color);
                    ctx.set_fill_style_str(color);
                    ctx.set_line_width(if s.thumb { lw * 2.5 } else { lw * 1.5 });
                    ctx.begin_path();
                    ctx.move_to(bx, by);
                    ctx.line_to(tx, ty);
                    ctx.stroke();
                    dot(ctx, tx, ty, lw * 2.0)?;
                    if s.thumb {
                        ctx.fill_text("T", tx + 6.0, ty - 6.0)?;
                    }
                }
                ctx.set_line_width(lw);
            }
        }
        if let (true, Some(lm)) = (opts.landmarks, &obs.landmarks) {
            let (bones, tips) = skeleton(lm);
            ctx.set_stroke_style_str(colors::SKELETON);
            ctx.set_fill_style_str(colors::SKELETON);
            ctx.set_line_width(lw);
            ctx.begin_path();
            for [a, b] in &bones {
                ctx.move_to(f64::from(a[0]), f64::from(a[1]));
                ctx.line_to(f64::from(b[0]), f64::from(b[1]));
            }
            ctx.stroke();
            for p in &lm.points {
                dot(ctx, f64::from(p[0]), f64::from(p[1]), lw)?;
            }
            ctx.set_font(&format!(
                "bold {}px system-ui, sans-serif",
                (12.0 * lw / 2.0 + 6.0).round()
            ));
            ctx.set_fill_style_str(colors::TIP);
            for (letter, p) in &tips {
                let (x, y) = (f64::from(p[0]), f64::from(p[1]));
                dot(ctx, x, y, lw * 2.5)?;
                ctx.fill_text(letter, x + 7.0, y - 7.0)?;
            }
        }
        if opts.stats {
            let lines = stats_lines(obs, frame_ms, fps);
            let fs = (f64::from(obs.width) / 40.0).round().max(12.0);
            ctx.set_font(&format!("{fs}px ui-monospace, monospace"));
            let mut w: f64 = 0.0;
            for l in &lines {
                w = w.max(ctx.measure_text(l)?.width());
            }
            ctx.set_fill_style_str("rgba(0,0,0,0.6)");
            ctx.fill_rect(4.0, 4.0, w + 12.0, lines.len() as f64 * (fs + 4.0) + 8.0);
            ctx.set_fill_style_str("#fff");
            for (i, l) in lines.iter().enumerate() {
                ctx.fill_text(l, 10.0, 4.0 + (i as f64 + 1.0) * (fs + 4.0))?;
            }
        }
        Ok(())
    }

    /// The dashed calibration box with a caption under it.
    pub fn draw_box(
        ctx: &CanvasRenderingContext2d,
        b: [u32; 4],
        text: &str,
    ) -> Result<(), JsValue> {
        let [x0, y0, x1, y1] = b.map(f64::from);
        ctx.save();
        ctx.set_stroke_style_str("#fff");
        ctx.set_line_width(3.0);
        dash(ctx, &[8.0, 6.0])?;
        ctx.stroke_rect(x0, y0, x1 - x0 + 1.0, y1 - y0 + 1.0);
        dash(ctx, &[])?;
        ctx.set_font("16px system-ui, sans-serif");
        let tw = ctx.measure_text(text)?.width();
        ctx.set_fill_style_str("rgba(0,0,0,0.6)");
        ctx.fill_rect(x0, y1 + 6.0, tw + 12.0, 24.0);
        ctx.set_fill_style_str("#fff");
        ctx.fill_text(text, x0 + 6.0, y1 + 24.0)?;
        ctx.restore();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::image::{ImageView, PixelFormat};
    use hrc_core::pose::Pose;
    use hrc_core::recognizer::Recognizer;
    use hrc_core::synth::{render, Difficulty, SceneSpec};

    #[test]
    fn options_default_to_everything_and_parse_partially() {
        let o: OverlayOptions = serde_json::from_str(r#"{"mask":false}"#).unwrap();
        assert_eq!(
            o,
            OverlayOptions {
                mask: false,
                ..OverlayOptions::default()
            }
        );
        assert!(OverlayOptions::default().stats);
    }

    #[test]
    fn mask_pixels_are_tinted_where_set() {
        let m = Plane {
            width: 2,
            height: 1,
            data: vec![0, 1],
        };
        let mut out = vec![9; 3];
        mask_rgba(&m, &mut out);
        assert_eq!(out, [0, 0, 0, 0, 255, 0, 200, 110]);
    }

    #[test]
    fn stats_name_the_reading_and_its_threshold() {
        let spec = SceneSpec::sample(1, Some(Pose::RB), 320, 240, Difficulty::Clean);
        let mut rgb = Vec::new();
        render(&spec, &mut rgb);
        let (w, h) = spec.effective_size();
        let mut r = Recognizer::default();
        let obs = r
            .process(&ImageView::packed(&rgb, w, h, PixelFormat::Rgb8).unwrap())
            .clone();
        let lines = stats_lines(&obs, 12.34, 29.0);
        assert_eq!(lines.len(), 3, "{lines:?}");
        let pose = obs.pose.map_or("–", Pose::label);
        assert!(
            lines[0].starts_with(&format!("pose {pose}  conf ")),
            "{lines:?}"
        );
        let hand = obs.hand.as_ref().expect("a clean hand is found");
        assert!(
            lines[1].starts_with(&format!("{} seg", hand.segments.len())),
            "{lines:?}"
        );
        if let Some(t) = obs.threshold_deg {
            assert!(
                lines[1].ends_with(&format!("vs {}°", t.round())),
                "{lines:?}"
            );
        }
        assert_eq!(lines[2], "12.3 ms/frame  29.0 fps");
        let empty = Observation::default();
        assert_eq!(stats_lines(&empty, 0.0, 0.0), ["pose –  conf 0.00"]);
    }

    #[test]
    fn stats_say_whether_the_reference_was_used() {
        let spec = SceneSpec::sample(1, Some(Pose::RB), 320, 240, Difficulty::Typical);
        let (mut rgb, mut room) = (Vec::new(), Vec::new());
        render(&spec, &mut rgb);
        hrc_core::synth::render_background(&spec, &mut room);
        let (w, h) = spec.effective_size();
        let frame = ImageView::packed(&rgb, w, h, PixelFormat::Rgb8).unwrap();
        let mut r = Recognizer::default();
        let plain = r.process(&frame).clone();
        assert_eq!(background_line(&plain), None);
        r.set_background(&ImageView::packed(&room, w, h, PixelFormat::Rgb8).unwrap());
        let obs = r.process(&frame).clone();
        let line = background_line(&obs).unwrap();
        // The hand and noise changed; the room did not.
        let pct = obs.mask.changed_fraction * 100.0;
        assert!(pct > 1.0 && pct < 60.0, "{pct}");
        assert_eq!(line, format!("reference used  {}% changed", pct.round()));
        assert!(stats_lines(&obs, 0.0, 0.0).contains(&line));
        // The reference taken at another size is not used, and says so.
        let small: Vec<u8> = room[..160 * 120 * 3].to_vec();
        r.set_background(&ImageView::packed(&small, 160, 120, PixelFormat::Rgb8).unwrap());
        let obs = r.process(&frame).clone();
        assert_eq!(
            background_line(&obs).as_deref(),
            Some("reference of another size")
        );
        // A scene that changed everywhere (the light went down): out of date.
        let dark: Vec<u8> = room.iter().map(|&v| v / 3).collect();
        r.set_background(&ImageView::packed(&dark, w, h, PixelFormat::Rgb8).unwrap());
        let obs = r.process(&frame).clone();
        assert!(
            background_line(&obs)
                .unwrap()
                .starts_with("reference out of date  "),
            "{obs:?}"
        );
    }

    #[test]
    fn skeleton_joins_the_21_landmarks_and_names_the_extended_tips() {
        use hrc_core::pose::FingerSet;
        use hrc_core::recognizer::landmarks::Roi;
        let mut points = [[0.0f32; 3]; 21];
        for (i, p) in points.iter_mut().enumerate() {
            *p = [i as f32, 100.0 + i as f32, 0.0];
        }
        let lm = Landmarks {
            points,
            presence: 0.93,
            handedness: 0.8,
            roi: Roi {
                centre: [10.0, 110.0],
                size: 50.0,
                rotation: 0.0,
            },
            fingers: FingerSet(finger::THUMB | finger::LITTLE),
            candidate: Some(0),
            tracked: true,
            runs: 1,
        };
        let (bones, tips) = skeleton(&lm);
        assert_eq!(bones.len(), 21);
        // Every landmark is on some bone.
        for i in 0..21 {
            assert!(HAND_BONES.iter().any(|&(a, b)| a == i || b == i), "{i}");
        }
        assert_eq!(bones[3], [[3.0, 103.0], [4.0, 104.0]]);
        assert_eq!(tips, [("T", [4.0, 104.0]), ("L", [20.0, 120.0])]);
        let obs = Observation {
            landmarks: Some(lm),
            ..Observation::default()
        };
        let lines = stats_lines(&obs, 0.0, 0.0);
        assert_eq!(lines.last().unwrap(), "landmarks p 0.93  TL  tracked");
    }

    #[test]
    fn calibration_box_is_centred_inside_the_frame() {
        assert_eq!(calibration_box(640, 480), [250, 168, 390, 311]);
        for (w, h) in [(1, 1), (2, 3), (641, 479), (8192, 8192)] {
            let [x0, y0, x1, y1] = calibration_box(w, h);
            assert!(x0 <= x1 && x1 < w && y0 <= y1 && y1 < h, "{w}×{h}");
        }
    }
}
