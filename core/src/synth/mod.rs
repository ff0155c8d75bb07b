//! Deterministic synthetic hand scenes: a test instrument for the recogniser, the station
//! simulator and the browser test video.
//!
//! A [`SceneSpec`] fully describes one frame: the operator's hand (pose, side, size, place,
//! tilt, skin tone, finger spread, an optional sleeve over the forearm), the lighting, blur,
//! sensor noise and the clutter behind the hand (walls, door frames, furniture, faces with
//! necks, other people's arms and hands). [`SceneSpec::sample`] draws a plausible spec from a
//! seed at a [`Difficulty`]; [`render`] turns a spec into RGB8 bytes and returns the
//! [`GroundTruth`] (pose, hand box, palm centre and radius, wrist line, fingertips).
//!
//! Everything is analytic 2-D shapes (tapered capsules, rounded polygons, ellipses) painted
//! with anti-aliased coverage from signed distances, inside each shape's bounding box. The
//! only randomness is [`rng::SplitMix64`] seeded from the spec, and the only float operations
//! are `+ - * /`, comparisons and `libm`, so a spec gives the same bytes on every target.
//!
//! Frames are capped at [`MAX_DIM`] × [`MAX_DIM`]: larger sizes are clamped (the returned
//! ground truth and the buffer use the clamped size, see [`SceneSpec::effective_size`]).
//! Rendering works in an f32 RGB canvas, so a frame needs about 12 bytes per pixel of
//! scratch memory (200 MB at the cap; 0.9 MB at 320 × 240).
//!
//! What a sampled scene guarantees (tested in `core/tests/synth_*.rs`):
//! * the operator's hand, fingers included, is inside the frame, with exactly the pose's
//!   fingers extended ([`crate::pose::Pose::fingers`]);
//! * θmax, the largest angle between two fingertips seen from the ground-truth palm centre,
//!   is on the pose's side of its decision-table threshold (docs/poses.md) by more than 10°;
//! * the forearm enters from the bottom or a lower side and is narrower than the palm, so the
//!   distance transform of a perfect hand mask peaks at the ground-truth palm centre;
//! * skin-coloured clutter (faces, necks, arms, other hands) keeps a gap from the operator's
//!   hand: 0.3 hand lengths in Clean, 0.12 in Typical, 3 px in Hard (skin-coloured walls and
//!   wood are behind it in Hard); in Hard, 40 % of hands hold adjacent fingers together.
//!
//! The hand is seen palm-on; a right hand has its thumb on the image's right when upright,
//! a left hand is its mirror image.

mod hand;
mod raster;
pub mod rng;
mod scene;
mod sdf;

use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use crate::pose::{finger, Pose};

pub use scene::{Arm, Block, Brick, Clutter, OtherHand, Person, Wall};

/// The largest width or height [`render`] produces; larger requests are clamped to it.
pub const MAX_DIM: u32 = 4096;

/// An 8-bit sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rgb {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
}

impl Rgb {
    /// A colour from its components.
    #[must_use]
    pub const fn new(r: u8, g: u8, b: u8) -> Rgb {
        Rgb { r, g, b }
    }

    pub(crate) fn f(self) -> [f32; 3] {
        [f32::from(self.r), f32::from(self.g), f32::from(self.b)]
    }

    pub(crate) fn from_f(c: [f32; 3]) -> Rgb {
        // Clamped to 0..=255 first, so the casts cannot wrap.
        let q = |v: f32| (v + 0.5).clamp(0.0, 255.0) as u8;
        Rgb::new(q(c[0]), q(c[1]), q(c[2]))
    }
}

/// The scene's illumination, applied to every painted colour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lighting {
    /// Overall brightness factor (1 = as painted).
    pub level: f32,
    /// White balance: per-channel gains (warm light has r > 1 > b, cool light the reverse).
    pub cast: [f32; 3],
    /// Relative brightness change from the frame's centre to its far side along
    /// `gradient_dir_deg` (0 = flat).
    pub gradient: f32,
    /// Direction of increasing brightness, degrees from image +x towards image +y.
    pub gradient_dir_deg: f32,
    /// Darkening at the corners (0 = none, 0.3 = strong).
    pub vignette: f32,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            level: 1.0,
            cast: [1.0; 3],
            gradient: 0.0,
            gradient_dir_deg: 0.0,
            vignette: 0.0,
        }
    }
}

/// How hard a sampled scene is for the recogniser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Difficulty {
    /// Plain non-skin background, even light, little blur and noise, upright hand.
    Clean,
    /// A room: walls, a door, furniture, usually the operator's face and body, sometimes
    /// another arm or hand; moderate tilt, light, blur and noise.
    Typical,
    /// Skin-coloured walls and wood, the face close to the hand, other people's arms and
    /// hands, sleeves, touching fingers, strong colour casts, low light, more blur and noise.
    Hard,
}

impl Difficulty {
    /// All three, easiest first.
    pub const ALL: [Difficulty; 3] = [Difficulty::Clean, Difficulty::Typical, Difficulty::Hard];
}

/// The five fingers, in the order of [`crate::pose::finger`] bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Finger {
    /// Thumb.
    Thumb,
    /// Index finger.
    Index,
    /// Middle finger.
    Middle,
    /// Ring finger.
    Ring,
    /// Little finger.
    Little,
}

impl Finger {
    /// All five, thumb first.
    pub const ALL: [Finger; 5] = [
        Finger::Thumb,
        Finger::Index,
        Finger::Middle,
        Finger::Ring,
        Finger::Little,
    ];

    /// The [`crate::pose::finger`] bit of this finger.
    #[must_use]
    pub fn bit(self) -> u8 {
        match self {
            Finger::Thumb => finger::THUMB,
            Finger::Index => finger::INDEX,
            Finger::Middle => finger::MIDDLE,
            Finger::Ring => finger::RING,
            Finger::Little => finger::LITTLE,
        }
    }

    /// Position in [`Finger::ALL`] (and in per-finger arrays).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A shirt sleeve pulled over part of a forearm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sleeve {
    /// Fabric colour.
    pub colour: Rgb,
    /// Where the cuff is, measured from the wrist towards the elbow, in hand lengths.
    pub from_wrist: f32,
}

/// The shape of one hand beyond its pose: finger directions and proportions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandParams {
    /// Direction of each extended finger relative to the hand axis, degrees, positive
    /// towards the thumb side, indexed by [`Finger::index`]. Folded fingers ignore theirs.
    pub finger_dir_deg: [f32; 5],
    /// Palm width factor (1 = average proportions).
    pub palm_width: f32,
    /// Finger length factor.
    pub finger_len: f32,
    /// Finger thickness factor.
    pub finger_width: f32,
    /// Forearm thickness factor.
    pub forearm_width: f32,
    /// Strength of the dark crease where fingers touch (0 = none: touching fingers merge in
    /// colour, 1 = clearly drawn).
    pub crease: f32,
    /// Adjacent extended fingers are held together (they touch and may merge); otherwise
    /// they fan out. Kept when the pose changes ([`SceneSpec::with_pose`]).
    #[serde(default)]
    pub touching: bool,
    /// A sleeve over the forearm, if any.
    pub sleeve: Option<Sleeve>,
}

impl Default for HandParams {
    fn default() -> Self {
        HandParams {
            finger_dir_deg: [45.0, 8.0, 0.0, -8.0, -16.0],
            palm_width: 1.0,
            finger_len: 1.0,
            finger_width: 1.0,
            forearm_width: 1.0,
            crease: 0.6,
            touching: false,
            sleeve: None,
        }
    }
}

/// Everything that determines one synthetic frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSpec {
    /// Frame width in pixels (clamped to [`MAX_DIM`]).
    pub width: u32,
    /// Frame height in pixels (clamped to [`MAX_DIM`]).
    pub height: u32,
    /// The operator's pose; `None` draws a closed fist.
    pub pose: Option<Pose>,
    /// A left hand (the right hand mirrored).
    pub left_hand: bool,
    /// Hand length in pixels: wrist to the tip of the middle finger when extended.
    pub hand_len_px: f32,
    /// Where the centre of the palm shape is placed, in pixels. The ground truth's
    /// [`GroundTruth::palm_centre`] is the inscribed-circle centre of the whole drawn hand,
    /// which a thumb beside the palm moves by a few pixels from here.
    pub centre: (f32, f32),
    /// Hand axis against image up, degrees, positive leaning right (clockwise).
    pub tilt_deg: f32,
    /// Base skin tone (the back of the hand and the forearm; the palm is a little lighter).
    pub skin: Rgb,
    /// Illumination.
    pub light: Lighting,
    /// Optical blur, standard deviation in pixels.
    pub blur_px: f32,
    /// Sensor noise, standard deviation in 8-bit levels.
    pub noise_sigma: f32,
    /// Camera-style YUYV 4:2:2: the colour (not the brightness) of each horizontal pixel
    /// pair is averaged, which smears skin-colour edges as real webcams do.
    pub chroma_subsample: bool,
    /// What is behind the hand.
    pub clutter: Clutter,
    /// Seed of the sensor-noise stream and the skin texture.
    pub seed: u64,
    /// Finger directions and proportions.
    pub hand: HandParams,
}

/// What the renderer knows about the operator's hand in the frame it drew.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// The pose shown (`None` = closed fist).
    pub pose: Option<Pose>,
    /// `[xmin, ymin, xmax, ymax]`, inclusive pixel coordinates, of the hand with its fingers
    /// and without the forearm below the wrist, clipped to the frame.
    pub hand_box: [u32; 4],
    /// Centre of the largest circle inside the drawn hand and forearm (the maximum of the
    /// distance transform of a perfect mask; it lies in the palm), pixels.
    pub palm_centre: (f32, f32),
    /// Radius of that circle (the palm's inscribed radius), pixels.
    pub palm_radius: f32,
    /// The wrist line's ends, thumb side first, pixels.
    pub wrist: [(f32, f32); 2],
    /// The tip of each extended finger (one pixel inside the drawn edge), in [`Finger`] order.
    pub fingertips: Vec<(Finger, f32, f32)>,
    /// Whether it is a left hand.
    pub left_hand: bool,
}

impl GroundTruth {
    /// The largest angle, in degrees, between any two fingertips seen from the palm centre
    /// (the θmax of docs/poses.md measured on the ground truth); 0 with fewer than two.
    #[must_use]
    pub fn theta_max_deg(&self) -> f32 {
        let (cx, cy) = self.palm_centre;
        let mut best = 0.0f32;
        for (i, a) in self.fingertips.iter().enumerate() {
            for b in self.fingertips.iter().skip(i + 1) {
                let (ax, ay) = (a.1 - cx, a.2 - cy);
                let (bx, by) = (b.1 - cx, b.2 - cy);
                let ang = libm::atan2f((ax * by - ay * bx).abs(), ax * bx + ay * by);
                best = best.max(ang.to_degrees());
            }
        }
        best
    }

    /// The tip of `f`, if it is extended.
    #[must_use]
    pub fn tip(&self, f: Finger) -> Option<(f32, f32)> {
        self.fingertips
            .iter()
            .find(|t| t.0 == f)
            .map(|t| (t.1, t.2))
    }
}

impl SceneSpec {
    /// A plausible scene for `pose` at `difficulty`, fully determined by `seed`.
    #[must_use]
    pub fn sample(
        seed: u64,
        pose: Option<Pose>,
        width: u32,
        height: u32,
        difficulty: Difficulty,
    ) -> SceneSpec {
        scene::sample(seed, pose, width, height, difficulty)
    }

    /// The same scene with the operator showing `pose` instead (for sequences: a rank pose,
    /// then a material pose, in one room). Finger directions are drawn anew from `seed` with
    /// the same θmax margins as [`SceneSpec::sample`]; proportions, skin, sleeve, light and
    /// clutter are kept; the hand is shifted (or, if it no longer fits, shrunk) to stay in
    /// the frame. The clutter is not moved, so a larger pose may come closer to it.
    #[must_use]
    pub fn with_pose(&self, pose: Option<Pose>, seed: u64) -> SceneSpec {
        scene::repose(self, pose, seed)
    }

    /// The frame size actually rendered: the requested size clamped to [`MAX_DIM`].
    #[must_use]
    pub fn effective_size(&self) -> (u32, u32) {
        (self.width.min(MAX_DIM), self.height.min(MAX_DIM))
    }
}

/// The operator hand's ground truth for `spec` without drawing anything.
#[must_use]
pub fn ground_truth(spec: &SceneSpec) -> GroundTruth {
    hand::HandModel::operator(spec).ground_truth(spec)
}

/// Draw `spec` into `out` (RGB8, row-major, stride = width × 3; resized to width × height × 3
/// of the [clamped](SceneSpec::effective_size) size) and return the ground truth.
pub fn render(spec: &SceneSpec, out: &mut Vec<u8>) -> GroundTruth {
    render_inner(spec, out, None)
}

/// As [`render`], and also write the operator's visible hand and forearm as a coverage mask
/// (one byte per pixel, 0 = none, 255 = fully covered; a sleeve hides what it covers).
pub fn render_with_mask(spec: &SceneSpec, out: &mut Vec<u8>, mask: &mut Vec<u8>) -> GroundTruth {
    render_inner(spec, out, Some(mask))
}

/// Draw the room of `spec` as the station sees it before anyone answers: the walls and
/// furniture under the same light, blur and camera, but no operator's hand and no people
/// (faces, arms and other hands move, so a reference frame cannot hold them). The sensor
/// noise is drawn anew (another exposure). Same buffer contract as [`render`].
pub fn render_background(spec: &SceneSpec, out: &mut Vec<u8>) {
    let (w, h) = spec.effective_size();
    let mut canvas = raster::Canvas::new(w as usize, h as usize);
    let room = Clutter {
        other_hands: Vec::new(),
        arms: Vec::new(),
        people: Vec::new(),
        ..spec.clutter.clone()
    };
    scene::draw_clutter(&mut canvas, &room);
    canvas.blur(spec.blur_px);
    if spec.chroma_subsample {
        canvas.chroma_422();
    }
    let mut rng = rng::SplitMix64::new(spec.seed ^ 0xBAC4_6E0D_0E4F_A11E);
    canvas.finish(&spec.light, spec.noise_sigma, &mut rng, out);
}

fn render_inner(spec: &SceneSpec, out: &mut Vec<u8>, mask: Option<&mut Vec<u8>>) -> GroundTruth {
    let (w, h) = spec.effective_size();
    let (w, h) = (w as usize, h as usize);
    let model = hand::HandModel::operator(spec);
    let gt = model.ground_truth(spec);
    let mut canvas = raster::Canvas::new(w, h);
    scene::draw_clutter(&mut canvas, &spec.clutter);
    let mut mask_f = mask.as_ref().map(|_| alloc::vec![0.0f32; w * h]);
    model.draw(
        &mut canvas,
        spec.skin,
        &spec.hand,
        spec.light.gradient_dir_deg,
        spec.seed,
        mask_f.as_deref_mut(),
    );
    canvas.blur(spec.blur_px);
    if spec.chroma_subsample {
        canvas.chroma_422();
    }
    let mut rng = rng::SplitMix64::new(spec.seed ^ 0x6E01_5E00_D15E_A5E5);
    canvas.finish(&spec.light, spec.noise_sigma, &mut rng, out);
    if let (Some(m), Some(mf)) = (mask, mask_f) {
        m.clear();
        m.extend(
            mf.iter()
                .map(|&c| (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8),
        );
    }
    gt
}
