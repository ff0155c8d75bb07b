//! The hand-pose recogniser: frame → [`Observation`].
//!
//! Pipeline (docs/poses.md, made to survive real rooms):
//! 1. reduce the frame to a working resolution and estimate a white balance from its bright
//!    pixels (illumination normalisation);
//! 2. score every pixel's chroma against a Gaussian skin model (population prior, or the
//!    operator's calibration) and gate out near-neutral pixels (walls, ceilings); with a
//!    reference frame of the empty scene, only pixels that changed since it may be skin;
//! 3. label skin regions; measure solidity, circularity, extent and holes for each, and
//!    analyse each as a hand (palm, forearm, fingers);
//! 4. pick the operator's hand by evidence (fingers found, shape, forearm, size, no eye
//!    holes) rather than by hard gates, then adapt the skin model to that hand's own colour
//!    and analyse it once more;
//! 5. palm centre = distance-transform maximum; forearm = the wide protrusion, which gives
//!    the wrist line and the hand's own up direction (where the frame cuts the arm short,
//!    the place the region leaves the frame gives it); fingers = narrow protrusions beyond a
//!    circle around the palm, merged fingers split by width; thumb by its angle and the gap
//!    to its neighbour; θmax between segment tips at the palm centre;
//! 6. the decision table of [`crate::pose`].
//!
//! [`Recognizer::process`] cannot fail and allocates nothing once its buffers have grown to
//! the frame size: the returned observation borrows the recogniser's own storage.

mod background;
mod calibration;
mod config;
mod hand;
pub mod landmarks;
mod observation;
pub mod verifier;

pub use background::{BackgroundConfig, BackgroundUse};
pub use calibration::{
    decode_calibration, CalibrationFileError, SavedCalibration, CALIBRATION_VERSION,
};
pub use config::{
    work_scale, ApartThumbConfig, CloserLookConfig, ConfigError, OtherPalmsConfig,
    RecognizerConfig, ShapeRanges, ShortThumbConfig, SpreadThumbConfig,
};
pub use observation::{
    Candidate, CloserLook, Hand, Landmarks, MaskStats, NoPose, Observation, Segment, Verdict,
};
pub use verifier::{LandmarkNet, LandmarkNetError, VerifierConfig};

use crate::image::components::{Components, Connectivity};
use crate::image::skin::{
    white_balance_gains, ycc_from_sums, ChromaGaussian, ChromaMoments, SkinGates, SkinTable,
    YCC_WEIGHTS,
};
use crate::image::{ImageView, PixelFormat, Plane};
use background::Background;
use hand::HandScratch;
use landmarks::{extended_fingers, extended_tips, palm_centre, palm_length, theta_max_deg, Roi};
use verifier::NetRun;

/// The recogniser with its scratch buffers. Create one per camera and reuse it.
#[derive(Debug, Clone)]
pub struct Recognizer {
    config: RecognizerConfig,
    calibration: Option<ChromaGaussian>,
    scale: u32,
    /// Working-resolution luma, Cb, Cr.
    ycc: Plane<[u8; 3]>,
    mask: Plane<u8>,
    raw: Plane<u8>,
    colsum: alloc::vec::Vec<u8>,
    table: SkinTable,
    adapted_table: SkinTable,
    components: Components,
    hand: HandScratch,
    order: alloc::vec::Vec<(u32, u32)>,
    obs: Observation,
    spare: Hand,
    /// One hand per analysed region of the current mask, so the chosen one need not be
    /// read again once the colour evidence of all of them is known.
    readings: alloc::vec::Vec<Hand>,
    /// A hand taken out of the observation, kept so its buffers are reused.
    parked: Hand,
    /// The learned second stage, when a model is loaded.
    net: Option<LandmarkNet>,
    /// This frame's net runs.
    runs: alloc::vec::Vec<NetRun>,
    /// (score, candidate index) scratch for ordering candidates.
    ranked: alloc::vec::Vec<(f32, usize)>,
    /// Per analysed region (in `order`), its colour's distance from the calibration.
    colour_d2: alloc::vec::Vec<f32>,
    /// Where the last frame's hand was, for tracking.
    track: Option<Roi>,
    /// The reference frame of the empty scene, if one was set.
    background: Option<Background>,
    /// This frame against the reference: 1 = changed (may be skin).
    changed: Plane<u8>,
    /// Scratch of the smoothed comparison with the reference.
    diff_scratch: background::SmoothScratch,
    /// How this frame used the reference.
    background_use: BackgroundUse,
    /// Working pixels that changed since the reference, this frame.
    changed_pixels: u32,
    /// The recogniser of the closer look at small hands (its own buffers, so this one's
    /// mask and regions stay those of the whole frame); `None` inside it.
    closer: Option<alloc::boxed::Box<Recognizer>>,
}

impl Default for Recognizer {
    /// A recogniser with the default configuration (valid: a unit test checks it).
    fn default() -> Self {
        Recognizer::with_valid(RecognizerConfig::default())
    }
}

impl Recognizer {
    /// A recogniser with `config`, once [`RecognizerConfig::validate`] accepted it.
    ///
    /// # Errors
    /// The first field of `config` out of its range.
    pub fn new(config: RecognizerConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Recognizer::with_valid(config))
    }

    /// A recogniser with a `config` already validated.
    fn with_valid(config: RecognizerConfig) -> Self {
        let mut top = Recognizer::pass(config);
        top.closer = Some(alloc::boxed::Box::new(Recognizer::pass(config)));
        top
    }

    /// A recogniser without a closer look of its own.
    fn pass(config: RecognizerConfig) -> Self {
        Recognizer {
            config,
            calibration: None,
            scale: 1,
            ycc: Plane::default(),
            mask: Plane::default(),
            raw: Plane::default(),
            colsum: alloc::vec::Vec::new(),
            table: SkinTable::default(),
            adapted_table: SkinTable::default(),
            components: Components::default(),
            hand: HandScratch::default(),
            order: alloc::vec::Vec::new(),
            obs: Observation::default(),
            spare: Hand::default(),
            readings: alloc::vec::Vec::new(),
            parked: Hand::default(),
            net: None,
            runs: alloc::vec::Vec::new(),
            ranked: alloc::vec::Vec::new(),
            colour_d2: alloc::vec::Vec::new(),
            track: None,
            background: None,
            changed: Plane::default(),
            diff_scratch: background::SmoothScratch::default(),
            background_use: BackgroundUse::None,
            changed_pixels: 0,
            closer: None,
        }
    }

    /// Takes `frame` as the reference of the empty scene (no hand in it, the camera where
    /// it will be when the operator answers): from now on only what changed since it may
    /// be skin. Frames of another size, or a frame in which most of the scene changed, are
    /// read without it (see [`MaskStats::background`]).
    pub fn set_background(&mut self, frame: &ImageView<'_>) {
        let mut bg = self.background.take().unwrap_or_default();
        let c = &self.config;
        let sizes = [
            (c.work_width, c.work_height),
            (c.landmarks.work_width, c.landmarks.work_height),
        ];
        for (plane, (ww, wh)) in [&mut bg.classical, &mut bg.learned].into_iter().zip(sizes) {
            self.reduce_frame(frame, (ww, wh));
            plane.reset(self.ycc.width, self.ycc.height, [0; 3]);
            plane.data.copy_from_slice(&self.ycc.data);
        }
        bg.frame = (frame.width(), frame.height());
        self.background = Some(bg);
    }

    /// Forgets the reference frame.
    pub fn clear_background(&mut self) {
        self.background = None;
    }

    /// Whether a reference frame of the empty scene is set.
    #[must_use]
    pub fn has_background(&self) -> bool {
        self.background.is_some()
    }

    /// Installs (or with `None` removes) the learned second stage.
    pub fn set_landmark_net(&mut self, net: Option<LandmarkNet>) {
        self.net = net;
        self.track = None;
    }

    /// Whether a landmark net is installed and enabled.
    #[must_use]
    pub fn uses_landmarks(&self) -> bool {
        self.net.is_some() && self.config.landmarks.enabled
    }

    /// Forgets the tracked hand: the next frame is searched from scratch. Call it between
    /// unrelated images.
    pub fn reset_tracking(&mut self) {
        self.track = None;
    }

    /// The configuration in use.
    #[must_use]
    pub fn config(&self) -> &RecognizerConfig {
        &self.config
    }

    /// Turns the white balance of each frame on or off, keeping the reference frame (it is
    /// compared before white balance) and the calibration. For a second look while searching
    /// for a palm to calibrate on: in a room of one warm colour, balancing the frame to grey
    /// turns a pale hand cyan, and unbalanced it is still skin.
    pub fn set_white_balance(&mut self, on: bool) {
        self.config.white_balance = on;
    }

    /// The skin model in use before adaptation: the calibration if one was taken, else
    /// the prior of the configuration.
    #[must_use]
    pub fn base_skin_model(&self) -> ChromaGaussian {
        self.calibration.unwrap_or(self.config.skin_prior)
    }

    /// Learns the operator's skin colour from the pixels of `region` (`[xmin, ymin, xmax,
    /// ymax]`, frame pixels, inclusive) that look roughly like skin, or, with a reference
    /// frame of the empty scene in use, that changed since it. Returns the model, or `None`
    /// (calibration unchanged) when the region holds too few such pixels.
    pub fn calibrate(&mut self, frame: &ImageView<'_>, region: [u32; 4]) -> Option<ChromaGaussian> {
        self.prepare(frame);
        let s = self.scale.max(1);
        let (x0, y0) = ((region[0] / s) as usize, (region[1] / s) as usize);
        let (x1, y1) = ((region[2] / s) as usize, (region[3] / s) as usize);
        let mut m = ChromaMoments::default();
        let loose = self.config.skin_max_d2 * 3.0;
        // What is not the room is the palm, whatever its colour after white balance (a pale
        // palm in an orange room comes out cyan); without a reference, pixels roughly like
        // skin, with half the Cr gate: a pale palm under cool light is nearly neutral, a
        // grey wall is not warmer than neutral at all.
        let foreground_known = self.background_use == BackgroundUse::Used;
        let cr_gate = 128u8.saturating_add(self.config.min_cr_excess.div_ceil(2));
        let width = self.ycc.width;
        for y in y0..=y1.min(self.ycc.height.saturating_sub(1)) {
            for x in x0..=x1.min(width.saturating_sub(1)) {
                let [l, cb, cr] = self.ycc.data[y * width + x];
                let lit = (self.config.luma_min..=self.config.luma_max).contains(&l);
                let palm = if foreground_known {
                    self.changed.data.get(y * width + x) == Some(&1)
                } else {
                    cr >= cr_gate
                        && self
                            .config
                            .skin_prior
                            .mahalanobis2(f32::from(cb), f32::from(cr))
                            < loose
                };
                if lit && palm {
                    m.add(cb, cr);
                }
            }
        }
        let g = ChromaGaussian::from_moments(&m, 50)?.regularised(self.config.adapt_min_var);
        self.calibration = Some(g);
        Some(g)
    }

    /// The observation of the last processed frame.
    #[must_use]
    pub fn observation(&self) -> &Observation {
        &self.obs
    }

    /// The final skin mask at working resolution (1 = skin), and the factor that maps its
    /// pixels to frame pixels. For overlays; valid until the next `process`.
    #[must_use]
    pub fn mask(&self) -> (&Plane<u8>, u32) {
        (&self.mask, self.scale)
    }

    /// The operator's calibrated skin model, if one was taken or loaded; for saving it.
    #[must_use]
    pub fn calibration(&self) -> Option<ChromaGaussian> {
        self.calibration
    }

    /// Uses `model` (e.g. one saved from [`Recognizer::calibration`]) as the calibration,
    /// after checking it ([`ChromaGaussian::validate`]); a bad model leaves the calibration
    /// unchanged.
    pub fn load_calibration(
        &mut self,
        model: ChromaGaussian,
    ) -> Result<(), crate::image::skin::SkinModelError> {
        model.validate()?;
        self.calibration = Some(model);
        Ok(())
    }

    /// Forgets the calibration (back to the population prior).
    pub fn clear_calibration(&mut self) {
        self.calibration = None;
    }

    /// Downscales into `ycc` with white balance, and compares with the reference frame if
    /// one is set; returns the gains.
    fn prepare(&mut self, frame: &ImageView<'_>) -> [f32; 3] {
        // With the learned check the classical stage only proposes where to look: a coarser
        // mask is enough (and merges less with the background), and 4× cheaper.
        let work = if self.uses_landmarks() {
            let l = &self.config.landmarks;
            (l.work_width, l.work_height)
        } else {
            (self.config.work_width, self.config.work_height)
        };
        let [hr, hg, hb] = self.reduce_frame(frame, work);
        self.compare_with_background((frame.width(), frame.height()));
        let c = &self.config;
        let gains = if c.white_balance {
            white_balance_gains(&hr, &hg, &hb, c.wb_top_fraction, c.wb_max_gain)
        } else {
            [1.0; 3]
        };
        GainedYcc::new(gains).apply_all(&mut self.ycc.data);
        gains
    }

    /// Marks the working pixels that changed since the reference frame (while `ycc` still
    /// holds RGB), and decides whether the reference is used for this frame.
    fn compare_with_background(&mut self, frame: (u32, u32)) {
        self.changed_pixels = 0;
        let work = (self.ycc.width, self.ycc.height);
        self.background_use = match self.background.as_ref().map(|bg| bg.at(frame, work)) {
            None => BackgroundUse::None,
            Some(None) => BackgroundUse::OtherSize,
            Some(Some(reference)) => {
                let cfg = self.config.background;
                self.changed.reset(work.0, work.1, 0);
                self.changed_pixels = if cfg.smoothed {
                    background::changed_smoothed_into(
                        reference,
                        &self.ycc,
                        cfg.min_difference,
                        &mut self.diff_scratch,
                        &mut self.changed.data,
                    )
                } else {
                    background::changed_into(
                        &reference.data,
                        &self.ycc.data,
                        cfg.min_difference,
                        &mut self.changed.data,
                    )
                };
                let area = self.ycc.data.len().max(1) as f32;
                if self.changed_pixels as f32 > cfg.max_changed_fraction * area {
                    BackgroundUse::Stale
                } else {
                    BackgroundUse::Used
                }
            }
        };
    }

    /// Reduces `frame` into `ycc` as RGB (no white balance yet) at the scale that brings it
    /// nearest to `(work_w, work_h)`; returns the R, G, B histograms.
    fn reduce_frame(
        &mut self,
        frame: &ImageView<'_>,
        (work_w, work_h): (u32, u32),
    ) -> [[u32; 256]; 3] {
        let (w, h) = (frame.width(), frame.height());
        let s = config::work_scale(w, h, work_w, work_h);
        self.scale = s;
        let (ww, wh) = ((w / s).max(1) as usize, (h / s).max(1) as usize);
        // Each working pixel averages the 2×2 block at the centre of its s×s cell: cheap
        // enough for 1080p and still smooths sensor noise.
        let off = if s >= 2 { s / 2 - 1 } else { 0 };
        let taps = if s >= 2 { 2 } else { 1 };
        self.ycc.reset(ww, wh, [0; 3]);
        let (hr, hg, hb) = ([0u32; 256], [0u32; 256], [0u32; 256]);
        // First pass: store averaged RGB in the ycc plane temporarily, build histograms.
        // One specialised loop per pixel format keeps the format match out of the pixel loop.
        let geometry = Reduce {
            s,
            off,
            w,
            h,
            ww,
            wh,
        };
        let hist = &mut [hr, hg, hb];
        match frame.format() {
            PixelFormat::Rgb8 => reduce::<3, 0, 2>(frame, geometry, &mut self.ycc, hist),
            PixelFormat::Rgba8 => reduce::<4, 0, 2>(frame, geometry, &mut self.ycc, hist),
            PixelFormat::Bgra8 => reduce::<4, 2, 0>(frame, geometry, &mut self.ycc, hist),
            _ => {}
        }
        // YUYV (and any later format) goes through the checked per-pixel path.
        if !matches!(
            frame.format(),
            PixelFormat::Rgb8 | PixelFormat::Rgba8 | PixelFormat::Bgra8
        ) {
            *hist = [[0u32; 256]; 3];
            for y in 0..wh {
                for x in 0..ww {
                    let (fx, fy) = (x as u32 * s + off, y as u32 * s + off);
                    let mut acc = [0u32; 3];
                    for dy in 0..taps {
                        for dx in 0..taps {
                            let p = frame.rgb((fx + dx).min(w - 1), (fy + dy).min(h - 1));
                            for c in 0..3 {
                                acc[c] += u32::from(p[c]);
                            }
                        }
                    }
                    let n = taps * taps;
                    let rgb = acc.map(|a| (a / n) as u8);
                    for c in 0..3 {
                        hist[c][usize::from(rgb[c])] += 1;
                    }
                    self.ycc.data[y * ww + x] = rgb;
                }
            }
        }
        *hist
    }

    fn threshold(&mut self, adapted: bool) -> u32 {
        let table = if adapted {
            &self.adapted_table
        } else {
            &self.table
        };
        let (cr_min, cr_minus_cb_min) = self.cr_gates();
        let gates = SkinGates {
            luma_min: self.config.luma_min,
            luma_max: self.config.luma_max,
            cr_min,
            cr_minus_cb_min,
            score_min: self.config.skin_min_score,
        };
        self.raw.reset(self.ycc.width, self.ycc.height, 0);
        gates.mask_into(table, &self.ycc.data, &mut self.raw.data);
        if self.background_use == BackgroundUse::Used {
            for (m, &c) in self.raw.data.iter_mut().zip(&self.changed.data) {
                *m &= c;
            }
        }
        majority_filter(
            &self.raw,
            &mut self.mask,
            &mut self.colsum,
            self.config.majority,
        )
    }

    /// The lowest Cr and Cr − Cb skin may have: the configured gates, which keep neutral
    /// walls out. With a calibration and a reference frame in use (which keeps the walls
    /// out instead), no higher than the operator's own skin reaches: its mean less
    /// `calibrated_gate_sd` standard deviations, even below neutral, so a pale operator
    /// under cool light or in a warm room (white balance turns the hand cyan) keeps their
    /// hand.
    fn cr_gates(&self) -> (u8, i16) {
        let c = &self.config;
        let (cr, diff) = (128u8.saturating_add(c.min_cr_excess), c.min_cr_minus_cb);
        let k = c.calibrated_gate_sd;
        let walls_kept_out = self.background_use == BackgroundUse::Used;
        match self.calibration {
            Some(g) if k > 0.0 && walls_kept_out => {
                let sd_cr = libm::sqrtf(g.var_cr.max(0.0));
                let own_cr = (g.mean_cr - k * sd_cr).clamp(0.0, 255.0) as u8;
                let sd_diff = libm::sqrtf((g.var_cr + g.var_cb - 2.0 * g.cov).max(0.0));
                let own_diff = (g.mean_cr - g.mean_cb - k * sd_diff).clamp(-255.0, 255.0) as i16;
                (cr.min(own_cr), diff.min(own_diff))
            }
            _ => (cr, diff),
        }
    }

    fn park_hand(&mut self) {
        if let Some(h) = self.obs.hand.take() {
            self.parked = h;
        }
    }

    /// Analyses the largest regions of the current mask; returns the index in
    /// `obs.candidates` of the chosen one, with its hand analysis in `obs.hand`.
    fn choose(&mut self) -> Option<usize> {
        self.components.label(&self.mask, Connectivity::Eight);
        let work_area = (self.mask.width * self.mask.height) as f32;
        let scale2 = (self.scale * self.scale).max(1) as f32;
        let min_area = (self.config.min_region_fraction * work_area)
            .max(self.config.min_hand_area_px as f32 / scale2)
            .max(12.0) as u32;
        self.order.clear();
        for (i, s) in self.components.stats.iter().enumerate() {
            self.order.push((s.area, i as u32));
        }
        // Largest first; ties broken by index so the order is the same on every target.
        self.order
            .sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        self.obs.candidates.clear();
        let largest = self.order.first().map_or(1, |o| o.0.max(1));
        let analysed = self.order.len().min(self.config.max_candidates);
        // With a calibration, how far each analysed region's colour is from the operator's
        // skin (its palm's or its mean, see `calibrated_colour_of_palm`). The nearest sets
        // the zero, so a light that drifted since the calibration moves every region alike
        // and loses none of them.
        let own = self
            .calibration
            .filter(|_| self.config.calibrated_colour_weight > 0.0);
        self.colour_d2.clear();
        self.park_hand();
        if self.readings.len() < analysed {
            self.readings.resize_with(analysed, Hand::default);
        }
        for k in 0..analysed {
            let (area, comp) = self.order[k];
            let stats = self.components.stats[comp as usize];
            let mut cand = Candidate::from_stats(&stats, self.scale);
            if area < min_area {
                cand.verdict = Verdict::TooSmall;
                self.obs.candidates.push(cand);
                self.colour_d2.push(f32::MAX);
                continue;
            }
            hand::analyse(
                &self.components,
                comp,
                hand::WorkFrame {
                    ycc: &self.ycc,
                    walls_kept_out: self.background_use == BackgroundUse::Used,
                },
                &self.config,
                &mut self.hand,
                &mut self.readings[k],
                &mut cand,
            );
            cand.score += self.config.size_weight * (area as f32 / largest as f32);
            let mut d2 = f32::MAX;
            if let Some(own) = own {
                let of_palm = self.config.calibrated_colour_of_palm;
                let palm = (of_palm && cand.verdict != Verdict::NoPalm)
                    .then(|| palm_colour(&self.ycc, &self.mask, &self.readings[k]))
                    .flatten();
                if let Some((cb, cr)) = palm.or_else(|| self.mean_colour(comp)) {
                    d2 = own.mahalanobis2(cb, cr);
                }
            }
            self.colour_d2.push(d2);
            self.obs.candidates.push(cand);
        }
        let nearest_colour = self.colour_d2.iter().copied().fold(f32::MAX, f32::min);
        let mut best: Option<(usize, f32)> = None;
        for (i, cand) in self.obs.candidates.iter_mut().enumerate() {
            let weighed = own.is_some() && cand.verdict != Verdict::TooSmall;
            if let (Some(&d2), true) = (self.colour_d2.get(i), weighed) {
                cand.colour_d2 = Some(d2);
                let excess = (d2 - nearest_colour).min(self.config.calibrated_colour_max_d2);
                cand.score -= self.config.calibrated_colour_weight * excess;
            }
            if cand.verdict == Verdict::Dropped && best.is_none_or(|(_, s)| cand.score > s) {
                best = Some((i, cand.score));
            }
        }
        // The chosen region's hand into the observation; its place keeps the old one's
        // buffers.
        if let Some(reading) = best.and_then(|(i, _)| self.readings.get_mut(i)) {
            reading.scale_to_frame(self.scale);
            let old = core::mem::take(&mut self.parked);
            self.obs.hand = Some(core::mem::replace(reading, old));
        }
        let (i, score) = best?;
        if score < self.config.min_hand_score {
            self.park_hand();
            return None;
        }
        if let Some(c) = self.obs.candidates.get_mut(i) {
            c.verdict = Verdict::Chosen;
        }
        Some(i)
    }

    /// Recognises the pose in `frame`. Never fails: a frame with no hand gives an
    /// observation with `pose: None` and the reason.
    pub fn process(&mut self, frame: &ImageView<'_>) -> &Observation {
        let gains = self.prepare(frame);
        let base = self.base_skin_model();
        self.table.build(&base, self.config.skin_max_d2);
        let skin = self.threshold(false);
        let work_area = (self.ycc.width * self.ycc.height).max(1) as f32;
        self.park_hand();
        self.obs.reset(frame.width(), frame.height(), self.scale);
        self.obs.mask = MaskStats {
            skin_pixels: frame_pixels(skin, self.scale),
            skin_fraction: skin as f32 / work_area,
            gains,
            model: base,
            adapted: false,
            background: self.background_use,
            changed_fraction: self.changed_pixels as f32 / work_area,
        };
        let mut chosen = self.choose_adapting(work_area);
        if let (Some(i), false) = (chosen, self.uses_landmarks()) {
            if self.closer_look(frame, i, gains) {
                chosen = self
                    .obs
                    .candidates
                    .iter()
                    .position(|c| c.verdict == Verdict::Chosen);
            }
        }
        if chosen.is_none() {
            self.park_hand();
        }
        if self.uses_landmarks() {
            self.verify(frame, skin, chosen);
        } else {
            self.obs.decide(chosen.is_some(), skin, &self.config);
        }
        &self.obs
    }

    /// Chooses the hand on the current mask, then again on a mask of the chosen hand's own
    /// colour when that keeps a hand (`adapt`).
    fn choose_adapting(&mut self, work_area: f32) -> Option<usize> {
        let mut chosen = self.choose();
        if let (Some(i), true) = (chosen, self.config.adapt) {
            if let Some(model) = self.adapted_model(i) {
                self.adapted_table.build(&model, self.config.adapt_max_d2);
                let skin = self.threshold(true);
                let again = self.choose();
                if again.is_some() {
                    chosen = again;
                    self.obs.mask.adapted = true;
                    self.obs.mask.model = model;
                    self.obs.mask.skin_pixels = frame_pixels(skin, self.scale);
                    self.obs.mask.skin_fraction = skin as f32 / work_area;
                } else {
                    // The adapted model lost the hand: go back to the first reading.
                    self.threshold(false);
                    chosen = self.choose();
                }
            }
        }
        chosen
    }

    /// When the chosen hand (`obs.candidates[chosen]`) is too small to read at the working
    /// resolution, looks again at a crop of `frame` around it, reduced less; on a hand
    /// there, that reading replaces the candidates and the hand. Returns whether it did.
    fn closer_look(&mut self, frame: &ImageView<'_>, chosen: usize, gains: [f32; 3]) -> bool {
        let cfg = self.config.closer_look;
        let (Some(hand), Some(cand)) = (self.obs.hand.as_ref(), self.obs.candidates.get(chosen))
        else {
            return false;
        };
        let scale = self.scale as f32;
        let palm_work = hand.palm_radius / scale;
        if self.scale < 2 || cfg.max_palm_px <= 0.0 || palm_work >= cfg.max_palm_px {
            return false;
        }
        let margin = (cfg.margin_ratio * hand.palm_radius) as u32;
        let [x0, y0, x1, y1] = cand.bbox;
        let rect = [
            x0.saturating_sub(margin),
            y0.saturating_sub(margin),
            x1.saturating_add(margin),
            y1.saturating_add(margin),
        ];
        let Some(crop) = frame.crop(rect) else {
            return false;
        };
        // Fine enough to make the palm `palm_px` working pixels, no finer; and no more
        // working pixels than the frame's own pass had.
        let (cw, ch) = (crop.width(), crop.height());
        let budget = (self.ycc.width * self.ycc.height).max(1) as f32;
        let by_palm = libm::floorf(scale * palm_work / cfg.palm_px).max(1.0);
        let by_budget = libm::ceilf(libm::sqrtf((cw * ch) as f32 / budget)).max(1.0);
        let fine = by_palm.max(by_budget) as u32;
        if fine >= self.scale {
            return false;
        }
        let origin = (crop_left(frame, rect[0]), rect[1]);
        let Some(sub) = self.closer.as_mut() else {
            return false;
        };
        sub.calibration = self.calibration;
        let gate =
            (self.background_use == BackgroundUse::Used).then_some((&self.changed, self.scale));
        if !sub.read_crop(&crop, fine, gains, origin, gate) {
            return false;
        }
        // Take the closer look's candidates and hand, in whole-frame pixels; copied into
        // this pass's buffers (each pass keeps its own, grown to their largest once warm).
        // The frame's pass chose a hand and the closer look found one: both are there.
        let (Some(mine), Some(theirs)) = (self.obs.hand.as_mut(), sub.obs.hand.as_ref()) else {
            return false;
        };
        mine.copy_from(theirs);
        mine.translate(origin);
        self.obs.candidates.clone_from(&sub.obs.candidates);
        for c in self.obs.candidates.iter_mut() {
            c.bbox = observation::translate_box(c.bbox, origin);
        }
        self.obs.closer_look = Some(CloserLook {
            crop: [origin.0, origin.1, origin.0 + cw - 1, origin.1 + ch - 1],
            scale: sub.scale,
        });
        true
    }

    /// The closer look's pass (on the recogniser inside [`Recognizer::closer_look`]): reads
    /// `crop` (at `origin` in the frame) at reduction `scale`, white-balanced with the
    /// frame's `gains`, and, when the frame is compared with a reference, only where the
    /// frame's pass (`gate`: its changed plane and reduction) saw a change. Returns whether
    /// it found a hand.
    fn read_crop(
        &mut self,
        crop: &ImageView<'_>,
        scale: u32,
        gains: [f32; 3],
        origin: (u32, u32),
        gate: Option<(&Plane<u8>, u32)>,
    ) -> bool {
        let work = (
            (crop.width() / scale).max(1),
            (crop.height() / scale).max(1),
        );
        self.reduce_frame(crop, work);
        GainedYcc::new(gains).apply_all(&mut self.ycc.data);
        let (ww, wh) = (self.ycc.width, self.ycc.height);
        self.background_use = BackgroundUse::None;
        if let Some((changed, frame_scale)) = gate {
            let s = self.scale;
            let fs = frame_scale.max(1);
            self.changed.reset(ww, wh, 0);
            // The frame's working grid may stop short of its right and bottom edges (640 by
            // 3 is 213): pixels there take the last cell's verdict.
            let (last_x, last_y) = (changed.width.max(1) - 1, changed.height.max(1) - 1);
            for y in 0..wh {
                let fy = (((origin.1 + y as u32 * s + s / 2) / fs) as usize).min(last_y);
                for x in 0..ww {
                    let fx = (((origin.0 + x as u32 * s + s / 2) / fs) as usize).min(last_x);
                    let c = changed.data.get(fy * changed.width + fx).copied();
                    self.changed.data[y * ww + x] = c.unwrap_or(0);
                }
            }
            self.background_use = BackgroundUse::Used;
        }
        let base = self.base_skin_model();
        self.table.build(&base, self.config.skin_max_d2);
        self.threshold(false);
        self.park_hand();
        self.obs.reset(crop.width(), crop.height(), self.scale);
        let work_area = (ww * wh).max(1) as f32;
        self.choose_adapting(work_area).is_some()
    }

    /// The learned second stage: find the candidate the net calls a hand and read it.
    fn verify(&mut self, frame: &ImageView<'_>, skin: u32, classical: Option<usize>) {
        let cfg = self.config.landmarks;
        let Some(net) = self.net.as_mut() else {
            return;
        };
        self.runs.clear();
        let mut tracked = false;
        if let (true, Some(roi)) = (cfg.track, self.track.take()) {
            if let Some(run) = net.run(frame, roi, None) {
                tracked = run.presence >= cfg.min_presence;
                self.runs.push(run);
            }
        }
        if !tracked {
            // The best-scored candidates first; ties by index so every target agrees.
            self.ranked.clear();
            for (i, c) in self.obs.candidates.iter().enumerate() {
                if c.verdict != Verdict::TooSmall {
                    self.ranked.push((c.score, i));
                }
            }
            rank_best_first(&mut self.ranked);
            for &(_, i) in self.ranked.iter().take(cfg.max_candidates) {
                let Some(c) = self.obs.candidates.get_mut(i) else {
                    continue;
                };
                let roi = Roi::around_box(c.bbox, cfg.box_margin);
                if let Some(run) = net.run(frame, roi, Some(i)) {
                    c.presence = Some(run.presence);
                    self.runs.push(run);
                }
                if cfg.extra_margin > 0.0 {
                    let roi = Roi::around_box(c.bbox, cfg.extra_margin);
                    if let Some(run) = net.run(frame, roi, Some(i)) {
                        c.presence = c.presence.map(|p| p.max(run.presence));
                        self.runs.push(run);
                    }
                }
                if c.presence.is_some_and(|p| p >= cfg.stop_presence) {
                    break;
                }
            }
            let first = self.runs.len();
            self.ranked.clear();
            for (k, r) in self.runs.iter().enumerate() {
                self.ranked.push((r.presence, k));
            }
            rank_best_first(&mut self.ranked);
            for j in 0..cfg.refine.min(first) {
                let Some(&(_, k)) = self.ranked.get(j) else {
                    break;
                };
                let Some(&prev) = self.runs.get(k) else {
                    break;
                };
                let roi = refined_roi(&prev.points, &cfg);
                if let Some(run) = net.run(frame, roi, prev.candidate) {
                    self.runs.push(run);
                }
            }
            let found = |runs: &[NetRun]| runs.iter().any(|r| r.presence >= cfg.min_presence);
            if !found(&self.runs) && cfg.whole_frame_fallback {
                let (w, h) = (frame.width() as f32, frame.height() as f32);
                let roi = Roi {
                    centre: [w * 0.5, h * 0.5],
                    size: w.max(h),
                    rotation: 0.0,
                };
                if let Some(run) = net.run(frame, roi, None) {
                    self.runs.push(run);
                }
            }
            if !found(&self.runs) && cfg.fallback_grid > 0 {
                // The proposals missed (a hand merged with a skin-coloured background
                // makes one huge region): look through a coarse grid of windows, then once
                // more at the most hand-like window, framed on its landmarks.
                let (w, h) = (frame.width() as f32, frame.height() as f32);
                let side = w.min(h) * cfg.fallback_window;
                let cols = cfg.fallback_grid;
                let rows = ((cols as f32 * h / w.max(1.0)) + 0.5).max(1.0) as usize;
                // Window `i` of `n` along a side of length `len`: evenly from edge to edge.
                let at = |i: usize, n: usize, len: f32| {
                    if n > 1 {
                        side * 0.5 + i as f32 * (len - side) / (n - 1) as f32
                    } else {
                        len * 0.5
                    }
                };
                let first = self.runs.len();
                for r in 0..rows {
                    for c in 0..cols {
                        let roi = Roi {
                            centre: [at(c, cols, w), at(r, rows, h)],
                            size: side,
                            rotation: 0.0,
                        };
                        if let Some(run) = net.run(frame, roi, None) {
                            self.runs.push(run);
                        }
                    }
                }
                if let Some(t) = most_present(self.runs.get(first..).unwrap_or(&[])) {
                    if let Some(run) = net.run(frame, refined_roi(&t.points, &cfg), None) {
                        self.runs.push(run);
                    }
                }
            }
        }
        // The most present crop wins; the first of equals, so the order above decides ties.
        let mut best = most_present(&self.runs);
        if let (false, Some(mut b)) = (tracked, best) {
            for _ in 0..cfg.polish {
                if b.presence < cfg.min_presence {
                    break;
                }
                let roi = refined_roi(&b.points, &cfg);
                match net.run(frame, roi, b.candidate) {
                    Some(run) if run.presence >= cfg.min_presence => {
                        self.runs.push(run);
                        b = run;
                    }
                    Some(run) => {
                        self.runs.push(run);
                        break;
                    }
                    None => break,
                }
            }
            best = Some(b);
        }
        let runs = self.runs.len() as u32;
        for c in self.obs.candidates.iter_mut() {
            if c.verdict == Verdict::Chosen {
                c.verdict = Verdict::Dropped;
            }
        }
        let Some(best) = best.filter(|b| b.presence >= cfg.min_presence) else {
            self.track = None;
            self.park_hand();
            self.obs.decide(false, skin, &self.config);
            return;
        };
        let fingers = extended_fingers(&best.points, &cfg.rules);
        self.track = cfg.track.then(|| refined_roi(&best.points, &cfg));
        let centre = palm_centre(&best.points);
        // The region the hand is in: where the crop came from, else the one around the
        // palm centre.
        let candidate = best.candidate.or_else(|| {
            self.obs.candidates.iter().position(|c| {
                c.verdict != Verdict::TooSmall
                    && centre[0] >= c.bbox[0] as f32
                    && centre[0] <= c.bbox[2] as f32
                    && centre[1] >= c.bbox[1] as f32
                    && centre[1] <= c.bbox[3] as f32
            })
        });
        self.contour_for(candidate, classical);
        if let Some(c) = candidate.and_then(|i| self.obs.candidates.get_mut(i)) {
            c.verdict = Verdict::Chosen;
        }
        let (w, h) = (frame.width(), frame.height());
        if let Some(hand) = self.obs.hand.as_mut() {
            fill_from_landmarks(hand, &best.points, fingers, (w, h), &self.config);
        }
        self.obs.landmarks = Some(Landmarks {
            points: best.points,
            presence: best.presence,
            handedness: best.handedness,
            roi: best.roi,
            fingers,
            candidate: candidate.map(|i| i as u32),
            tracked,
            runs,
        });
        self.obs
            .decide_landmarks(fingers, best.presence, &self.config);
    }

    /// Puts a hand into the observation whose contour is candidate `cand`'s: the classical
    /// analysis already there when `cand` is the classical choice, else `cand` analysed
    /// again; no contour without a candidate.
    fn contour_for(&mut self, cand: Option<usize>, classical: Option<usize>) {
        let Some(c) = cand.and_then(|i| self.obs.candidates.get(i)).copied() else {
            let mut hand = match self.obs.hand.take() {
                Some(h) => h,
                None => core::mem::take(&mut self.parked),
            };
            hand.contour.clear();
            self.obs.hand = Some(hand);
            return;
        };
        if cand == classical && self.obs.hand.is_some() {
            return;
        }
        let mut scratch = c;
        hand::analyse(
            &self.components,
            c.component,
            hand::WorkFrame {
                ycc: &self.ycc,
                walls_kept_out: self.background_use == BackgroundUse::Used,
            },
            &self.config,
            &mut self.hand,
            &mut self.spare,
            &mut scratch,
        );
        self.spare.scale_to_frame(self.scale);
        let old = match self.obs.hand.take() {
            Some(h) => h,
            None => core::mem::take(&mut self.parked),
        };
        self.obs.hand = Some(core::mem::replace(&mut self.spare, old));
    }

    /// The chroma sums of labelled region `comp`'s pixels.
    fn region_moments(&self, comp: u32) -> ChromaMoments {
        let mut m = ChromaMoments::default();
        let w = self.ycc.width;
        for r in self.components.runs.iter().filter(|r| r.component == comp) {
            for x in r.x0..r.x1 {
                if let Some(&[_, cb, cr]) = self.ycc.data.get(r.y as usize * w + x as usize) {
                    m.add(cb, cr);
                }
            }
        }
        m
    }

    /// The mean (Cb, Cr) of labelled region `comp`, or `None` for an empty one.
    fn mean_colour(&self, comp: u32) -> Option<(f32, f32)> {
        let m = self.region_moments(comp);
        let n = m.n as f32;
        (m.n > 0).then(|| (m.sum_cb as f32 / n, m.sum_cr as f32 / n))
    }

    /// The chroma model of the chosen candidate's own pixels, blended toward the base.
    fn adapted_model(&self, cand: usize) -> Option<ChromaGaussian> {
        let c = self.obs.candidates.get(cand)?;
        let m = self.region_moments(c.component);
        Some(ChromaGaussian::from_moments(&m, 30)?.regularised(self.config.adapt_min_var))
    }
}

/// How far from the palm centre a palm's colour is sampled, × its radius: within the square
/// that `hrc-station calibrate` samples (1.2 palm radii wide), off the fingers' gaps.
const PALM_COLOUR_RATIO: f32 = 0.6;

/// The mean (Cb, Cr) of the mask's pixels within [`PALM_COLOUR_RATIO`] palm radii of
/// `hand`'s palm centre (working coordinates), or `None` when there are none.
fn palm_colour(ycc: &Plane<[u8; 3]>, mask: &Plane<u8>, hand: &Hand) -> Option<(f32, f32)> {
    let r = PALM_COLOUR_RATIO * hand.palm_radius;
    let [cx, cy] = hand.palm_centre;
    let (w, h) = (ycc.width as i64, ycc.height as i64);
    let (x0, x1) = (((cx - r) as i64).max(0), ((cx + r) as i64 + 1).min(w));
    let (y0, y1) = (((cy - r) as i64).max(0), ((cy + r) as i64 + 1).min(h));
    let (mut n, mut scb, mut scr) = (0u32, 0u64, 0u64);
    for y in y0..y1 {
        for x in x0..x1 {
            let (dx, dy) = (x as f32 - cx, y as f32 - cy);
            if dx * dx + dy * dy > r * r {
                continue;
            }
            let i = (y * w + x) as usize;
            if mask.data.get(i).is_some_and(|&m| m != 0) {
                if let Some(&[_, cb, cr]) = ycc.data.get(i) {
                    n += 1;
                    scb += u64::from(cb);
                    scr += u64::from(cr);
                }
            }
        }
    }
    (n > 0).then(|| (scb as f32 / n as f32, scr as f32 / n as f32))
}

/// The left edge of a crop of `frame` asked to start at `x0`: YUYV crops start on a pixel
/// pair ([`ImageView::crop`]).
fn crop_left(frame: &ImageView<'_>, x0: u32) -> u32 {
    if frame.format() == PixelFormat::Yuyv {
        x0 & !1
    } else {
        x0
    }
}

/// `n` working pixels as frame pixels at `scale`; saturating, so a frame of more than 2³²
/// pixels (or a tiny working size on a huge frame) cannot overflow.
fn frame_pixels(n: u32, scale: u32) -> u32 {
    n.saturating_mul(scale.saturating_mul(scale))
}

/// Where the working pixels come from in the frame.
#[derive(Clone, Copy)]
struct Reduce {
    s: u32,
    off: u32,
    w: u32,
    h: u32,
    ww: usize,
    wh: usize,
}

/// White-balance gains and RGB → YCbCr in one step: each channel's table holds its gained
/// value (8.8 fixed point) already multiplied by its `YCC_WEIGHTS` (those of
/// [`crate::image::skin::ycbcr`]), so a pixel costs three lookups and adds, with the same
/// integers as `ycbcr` of the gained pixel.
struct GainedYcc {
    lut: [[[i32; 3]; 256]; 3],
    /// The gains in 8.8 fixed point, when each fits the wasm SIMD lanes (u16).
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    fixed: Option<[u16; 3]>,
}

impl GainedYcc {
    fn new(gains: [f32; 3]) -> GainedYcc {
        let g = gains.map(|v| (v * 256.0) as u32);
        let mut lut = [[[0i32; 3]; 256]; 3];
        for (c, table) in lut.iter_mut().enumerate() {
            for (v, out) in table.iter_mut().enumerate() {
                let gained = ((v as u32 * g[c]) >> 8).min(255) as i32;
                *out = YCC_WEIGHTS[c].map(|k| k * gained);
            }
        }
        GainedYcc {
            lut,
            #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
            fixed: match g.map(u16::try_from) {
                [Ok(r), Ok(g), Ok(b)] => Some([r, g, b]),
                _ => None,
            },
        }
    }

    /// [`GainedYcc::apply`] to every pixel; with wasm SIMD 16 pixels at a time.
    fn apply_all(&self, px: &mut [[u8; 3]]) {
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        let px = match self.fixed {
            Some(g) => crate::image::skin::wasm::gained_ycc(px, g),
            None => px,
        };
        for p in px.iter_mut() {
            *p = self.apply(*p);
        }
    }

    #[inline(always)]
    fn apply(&self, p: [u8; 3]) -> [u8; 3] {
        let [lr, lg, lb] = &self.lut;
        let (r, g, b) = (
            lr[usize::from(p[0])],
            lg[usize::from(p[1])],
            lb[usize::from(p[2])],
        );
        ycc_from_sums([r[0] + g[0] + b[0], r[1] + g[1] + b[1], r[2] + g[2] + b[2]])
    }
}

/// R, G, B of the mean of four pixels, each a slice starting at the pixel (R at byte `R`,
/// G at 1, B at `B`), rounded down.
#[inline(always)]
fn mean_of_four<const R: usize, const B: usize>(px: [&[u8]; 4]) -> [u8; 3] {
    let avg = |o: usize| {
        let sum: u32 = px.iter().map(|p| u32::from(p[o])).sum();
        (sum >> 2) as u8
    };
    [avg(R), avg(1), avg(B)]
}

/// Averages the `taps × taps` block at offset `off` of every `s × s` cell into `out`,
/// counting channel histograms. Frame pixels are `BPP` bytes with R at byte `R`, G at 1
/// and B at `B` (constants, so the channel reads need no bounds checks). At scale 1 (one
/// tap) the pixels are copied ([`copy_whole`]), from 2 up the 2×2 taps are averaged
/// ([`reduce_cells`]).
#[inline(always)]
fn reduce<const BPP: usize, const R: usize, const B: usize>(
    frame: &ImageView<'_>,
    g: Reduce,
    out: &mut Plane<[u8; 3]>,
    hist: &mut [[u32; 256]; 3],
) {
    if g.s == 1 {
        copy_whole::<BPP, R, B>(frame, g, out, hist);
    } else {
        reduce_cells::<BPP, R, B>(frame, g, out, hist);
    }
}

/// [`reduce`] from scale 2 up: the 2×2 taps of each cell averaged (the last column's
/// pixel stands in for its missing right neighbour, the last row for the one below).
#[inline(always)]
fn reduce_cells<const BPP: usize, const R: usize, const B: usize>(
    frame: &ImageView<'_>,
    g: Reduce,
    out: &mut Plane<[u8; 3]>,
    hist: &mut [[u32; 256]; 3],
) {
    let last = g.w.saturating_sub(1) as usize;
    for y in 0..g.wh {
        let fy = y as u32 * g.s + g.off;
        let r0 = frame.row(fy.min(g.h - 1));
        let r1 = frame.row((fy + 1).min(g.h - 1));
        let dst = &mut out.data[y * g.ww..(y + 1) * g.ww];
        for (x, d) in dst.iter_mut().enumerate() {
            let fx = (x as u32 * g.s + g.off) as usize;
            let a = fx * BPP;
            // The usual case first: two neighbouring pixels in each row, one slice per row
            // with constant offsets (no per-channel bounds checks).
            let pairs = if fx < last {
                r0.get(a..a + BPP + 3).zip(r1.get(a..a + BPP + 3))
            } else {
                None
            };
            let rgb = if let Some((p, q)) = pairs {
                mean_of_four::<R, B>([p, &p[BPP..], q, &q[BPP..]])
            } else {
                // The last column: the same pixel stands in for its neighbour.
                let b = fx.min(last) * BPP;
                match (
                    r0.get(a..a + 3),
                    r0.get(b..b + 3),
                    r1.get(a..a + 3),
                    r1.get(b..b + 3),
                ) {
                    (Some(p), Some(q), Some(u), Some(v)) => mean_of_four::<R, B>([p, q, u, v]),
                    _ => [0; 3],
                }
            };
            hist[0][usize::from(rgb[0])] += 1;
            hist[1][usize::from(rgb[1])] += 1;
            hist[2][usize::from(rgb[2])] += 1;
            *d = rgb;
        }
    }
}

/// [`reduce`] at scale 1 (one tap, no offset): every working pixel is its frame pixel, so
/// the channels are copied (the mean of four equal values is the value) and counted.
#[inline(always)]
fn copy_whole<const BPP: usize, const R: usize, const B: usize>(
    frame: &ImageView<'_>,
    g: Reduce,
    out: &mut Plane<[u8; 3]>,
    hist: &mut [[u32; 256]; 3],
) {
    for (y, dst) in out
        .data
        .chunks_exact_mut(g.ww.max(1))
        .take(g.wh)
        .enumerate()
    {
        let mut px = frame.row((y as u32).min(g.h - 1)).chunks_exact(BPP);
        for d in dst.iter_mut() {
            // A frame row always holds the whole working row; black otherwise, as reduce.
            let rgb = px.next().map_or([0; 3], |p| [p[R], p[1], p[B]]);
            hist[0][usize::from(rgb[0])] += 1;
            hist[1][usize::from(rgb[1])] += 1;
            hist[2][usize::from(rgb[2])] += 1;
            *d = rgb;
        }
    }
}

#[cfg(test)]
mod reduce_tests {
    use super::*;
    use proptest::prelude::*;

    /// A reduce kernel: frame, geometry, output plane, histograms.
    type Kernel = fn(&ImageView<'_>, Reduce, &mut Plane<[u8; 3]>, &mut [[u32; 256]; 3]);

    fn run(f: Kernel, frame: &ImageView<'_>) -> (Plane<[u8; 3]>, [[u32; 256]; 3]) {
        let (w, h) = (frame.width(), frame.height());
        let g = Reduce {
            s: 1,
            off: 0,
            w,
            h,
            ww: w as usize,
            wh: h as usize,
        };
        let mut out = Plane::default();
        out.reset(w as usize, h as usize, [9; 3]);
        let mut hist = [[0u32; 256]; 3];
        f(frame, g, &mut out, &mut hist);
        (out, hist)
    }

    proptest! {
        /// At scale 1 the copy is the frame read pixel by pixel through the checked
        /// `ImageView::rgb`, in every format, histograms included.
        #[test]
        fn copy_whole_is_the_frame_pixel_by_pixel(
            w in 1u32..40,
            h in 1u32..12,
            bytes in proptest::collection::vec(any::<u8>(), 40 * 12 * 4),
        ) {
            for (format, bpp) in [(PixelFormat::Rgb8, 3), (PixelFormat::Rgba8, 4), (PixelFormat::Bgra8, 4)] {
                let data = &bytes[..(w * h * bpp) as usize];
                let frame = ImageView::packed(data, w, h, format).unwrap();
                let (plane, hist) = match format {
                    PixelFormat::Rgb8 => run(copy_whole::<3, 0, 2>, &frame),
                    PixelFormat::Rgba8 => run(copy_whole::<4, 0, 2>, &frame),
                    _ => run(copy_whole::<4, 2, 0>, &frame),
                };
                let mut want_hist = [[0u32; 256]; 3];
                for y in 0..h {
                    for x in 0..w {
                        let p = frame.rgb(x, y);
                        prop_assert_eq!(plane.data[(y * w + x) as usize], p);
                        for c in 0..3 {
                            want_hist[c][usize::from(p[c])] += 1;
                        }
                    }
                }
                prop_assert_eq!(hist, want_hist);
            }
        }
    }
}

/// `dst` = pixels of `src` with at least `need` set pixels in their 3×3 neighbourhood
/// (outside counts as unset). Returns the number of set pixels. Separable: vertical
/// 3-sums per column, then a horizontal sliding sum.
fn majority_filter(
    src: &Plane<u8>,
    dst: &mut Plane<u8>,
    vsum: &mut alloc::vec::Vec<u8>,
    need: u8,
) -> u32 {
    let (w, h) = (src.width, src.height);
    dst.reset(w, h, 0);
    if need <= 1 {
        dst.data.copy_from_slice(&src.data);
        return src.data.iter().map(|&v| u32::from(v)).sum();
    }
    vsum.clear();
    vsum.resize(w, 0);
    let mut n = 0;
    for y in 0..h {
        let cur = &src.data[y * w..(y + 1) * w];
        vsum.copy_from_slice(cur);
        if y > 0 {
            for (v, &a) in vsum.iter_mut().zip(&src.data[(y - 1) * w..y * w]) {
                *v += a;
            }
        }
        if y + 1 < h {
            for (v, &b) in vsum.iter_mut().zip(&src.data[(y + 1) * w..(y + 2) * w]) {
                *v += b;
            }
        }
        let row = &mut dst.data[y * w..(y + 1) * w];
        // Branch-free over zipped windows (it vectorises); the two edge pixels apart.
        let keep = |c: u8, s: u8| u8::from(c != 0) & u8::from(s >= need);
        if w >= 3 {
            // With wasm SIMD the first blocks of 16 are done vectorised.
            #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
            let start = crate::image::plane::wasm::majority_inner(cur, vsum, row, need);
            #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
            let start = 1;
            for ((o, &c), win) in row[start..w - 1]
                .iter_mut()
                .zip(&cur[start..w - 1])
                .zip(vsum[start - 1..].windows(3))
            {
                *o = keep(c, win[0] + win[1] + win[2]);
            }
        }
        if w >= 2 {
            row[0] = keep(cur[0], vsum[0] + vsum[1]);
            row[w - 1] = keep(cur[w - 1], vsum[w - 2] + vsum[w - 1]);
        } else if w == 1 {
            row[0] = keep(cur[0], vsum[0]);
        }
        n += row.iter().map(|&v| u32::from(v)).sum::<u32>();
    }
    n
}

#[cfg(test)]
mod tests;

/// Sorts `(score, index)` pairs best score first, ties by index, so every target agrees.
fn rank_best_first(ranked: &mut [(f32, usize)]) {
    ranked.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
}

/// The run with the highest presence; the first of equals.
fn most_present(runs: &[NetRun]) -> Option<NetRun> {
    let mut best: Option<NetRun> = None;
    for r in runs {
        if best.is_none_or(|b| r.presence > b.presence) {
            best = Some(*r);
        }
    }
    best
}

/// The crop to look at again for a hand with these landmarks.
fn refined_roi(points: &[[f32; 3]; landmarks::LANDMARKS], cfg: &VerifierConfig) -> Roi {
    if cfg.refine_upright {
        Roi::around_points(points, cfg.refine_scale)
    } else {
        Roi::from_landmarks(points, cfg.refine_scale)
    }
}

/// Rewrites `hand`'s geometry from the landmarks: box, palm, axis, wrist line, one segment
/// per extended finger (tip and knuckle), thumb flag and θmax. The contour stays.
fn fill_from_landmarks(
    hand: &mut Hand,
    points: &[[f32; 3]; landmarks::LANDMARKS],
    fingers: crate::pose::FingerSet,
    (w, h): (u32, u32),
    config: &RecognizerConfig,
) {
    let (lo, hi) = landmarks::bounds(points);
    let clamp = |v: f32, max: u32| -> u32 { v.max(0.0).min(max.saturating_sub(1) as f32) as u32 };
    hand.bbox = [
        clamp(lo[0], w),
        clamp(lo[1], h),
        clamp(hi[0], w),
        clamp(hi[1], h),
    ];
    let centre = palm_centre(points);
    let palm = palm_length(points);
    let wrist = points[landmarks::WRIST];
    let knuckle = points[landmarks::FINGER_MCP[1]];
    let axis = [knuckle[0] - wrist[0], knuckle[1] - wrist[1]];
    hand.palm_centre = centre;
    hand.palm_radius = 0.45 * palm;
    hand.circle_radius = hand.palm_radius * config.palm_circle_ratio;
    // Degrees clockwise from image up.
    hand.axis_deg = libm::atan2f(axis[0], -axis[1]) * (180.0 / core::f32::consts::PI);
    hand.forearm = false;
    let across = [-axis[1] / palm, axis[0] / palm];
    let half = hand.palm_radius;
    hand.wrist = [
        [wrist[0] - across[0] * half, wrist[1] - across[1] * half],
        [wrist[0] + across[0] * half, wrist[1] + across[1] * half],
    ];
    hand.segments.clear();
    for (bit, tip) in extended_tips(points, fingers) {
        let base_index = match bit {
            crate::pose::finger::THUMB => 2,
            crate::pose::finger::INDEX => 5,
            crate::pose::finger::MIDDLE => 9,
            crate::pose::finger::RING => 13,
            _ => 17,
        };
        let base = [points[base_index][0], points[base_index][1]];
        let v = [tip[0] - centre[0], tip[1] - centre[1]];
        // Signed angle from the axis to the tip, clockwise positive on screen.
        let cross = axis[0] * v[1] - axis[1] * v[0];
        let dot = axis[0] * v[0] + axis[1] * v[1];
        let (dx, dy) = (tip[0] - base[0], tip[1] - base[1]);
        hand.segments.push(Segment {
            tip,
            base,
            angle_deg: libm::atan2f(cross, dot) * (180.0 / core::f32::consts::PI),
            length: libm::sqrtf(dx * dx + dy * dy),
            width: 0.0,
            thumb: bit == crate::pose::finger::THUMB,
            group: 1,
        });
    }
    hand.segments
        .sort_unstable_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
    hand.thumb = fingers.has(crate::pose::finger::THUMB);
    hand.theta_max_deg = theta_max_deg(points, fingers);
}
