//! Scene sampling (a seed and a difficulty → a [`SceneSpec`]) and the clutter behind the
//! operator's hand: walls, door frames, furniture, people with faces and necks, other arms
//! and other hands.

use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use super::hand::{relative_hand_box, HandModel, Placement};
use super::raster::{coverage, soft_exp_neg, Canvas};
use super::rng::SplitMix64;
use super::sdf::{box_grow, sd_rect, v2, Bbox, Ellipse, Taper, V2};
use super::{Difficulty, HandParams, Lighting, Rgb, SceneSpec, Sleeve};
use crate::pose::{FingerSet, Pose};

/// The room's walls: two walls meeting in a vertical corner, each with a vertical gradient.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Left wall colour at the top of the frame.
    pub left_top: Rgb,
    /// Left wall colour at the bottom of the frame.
    pub left_bottom: Rgb,
    /// Right wall colour at the top.
    pub right_top: Rgb,
    /// Right wall colour at the bottom.
    pub right_bottom: Rgb,
    /// The corner's x position in pixels (beyond the frame = one wall).
    pub corner_x: f32,
    /// Brickwork on the left wall (the whole wall without a corner), if any.
    pub brick: Option<Brick>,
}

/// A brick pattern: running bond, each brick's brightness varied, mortar lines between.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Brick {
    /// Brick width in pixels.
    pub width_px: f32,
    /// Brick height (course) in pixels.
    pub height_px: f32,
    /// Mortar line thickness in pixels.
    pub mortar_px: f32,
    /// Mortar colour.
    pub mortar: Rgb,
    /// Relative brightness spread between bricks.
    pub variation: f32,
    /// Seed of the per-brick variation.
    pub seed: u64,
}

/// A value in [0, 1) from two lattice coordinates and a seed (integer mixing only).
pub(crate) fn hash2(a: i64, b: i64, seed: u64) -> f32 {
    let mut z = seed
        ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 40) as u32) as f32 * (1.0 / 16_777_216.0)
}

/// ⌊x⌋ as an integer, exact for |x| < 2²³ (NaN gives 0); cheaper than `libm::floorf` in
/// per-pixel loops.
pub(crate) fn floor_i(x: f32) -> i64 {
    let i = x as i64;
    if (i as f32) > x {
        i - 1
    } else {
        i
    }
}

/// Smooth value noise in about [−0.5, 0.5] with unit lattice spacing: a 64 × 64 periodic
/// lattice of [`hash2`] values, interpolated bilinearly with a smoothstep.
pub(crate) struct ValueNoise {
    lattice: Vec<f32>,
}

impl ValueNoise {
    const N: i64 = 64;

    pub(crate) fn new(seed: u64) -> ValueNoise {
        let mut lattice = Vec::with_capacity((Self::N * Self::N) as usize);
        for j in 0..Self::N {
            for i in 0..Self::N {
                lattice.push(hash2(i, j, seed) - 0.5);
            }
        }
        ValueNoise { lattice }
    }

    fn at_lattice(&self, i: i64, j: i64) -> f32 {
        let idx = ((j & (Self::N - 1)) * Self::N + (i & (Self::N - 1))) as usize;
        self.lattice.get(idx).copied().unwrap_or(0.0)
    }

    pub(crate) fn at(&self, x: f32, y: f32) -> f32 {
        let (ix, iy) = (floor_i(x), floor_i(y));
        let (tx, ty) = (x - ix as f32, y - iy as f32);
        let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
        let a = self.at_lattice(ix, iy);
        let b = self.at_lattice(ix + 1, iy);
        let c = self.at_lattice(ix, iy + 1);
        let d = self.at_lattice(ix + 1, iy + 1);
        let top = a + (b - a) * sx;
        let bottom = c + (d - c) * sx;
        top + (bottom - top) * sy
    }
}

/// Brick shading at `(x, y)`: (mortar coverage, brick brightness factor).
fn brick_at(b: &Brick, x: f32, y: f32) -> (f32, f32) {
    let bh = b.height_px.max(2.0);
    let bw = b.width_px.max(2.0);
    let row = floor_i(y / bh);
    // Running bond: every other course is shifted by half a brick.
    let shift = if row & 1 == 1 { bw * 0.5 } else { 0.0 };
    let col = floor_i((x + shift) / bw);
    let ly = y - row as f32 * bh;
    let lx = x + shift - col as f32 * bw;
    let half = b.mortar_px.max(0.0) * 0.5;
    let edge = ly.min(bh - ly).min(lx.min(bw - lx));
    let mortar = coverage(edge - half);
    let v = hash2(row, col, b.seed) - 0.5;
    (mortar, 1.0 + b.variation.clamp(0.0, 1.0) * v)
}

/// A rectangular thing in the room: a door, a door frame, a window, a shelf, a desk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Block {
    /// `[xmin, ymin, xmax, ymax]` in pixels.
    pub rect: [f32; 4],
    /// Colour at the top.
    pub colour: Rgb,
    /// Relative brightness change from top to bottom.
    pub shade: f32,
    /// 0 for a solid block, else only a frame of this thickness in pixels (a door frame).
    pub frame_px: f32,
    /// Corner rounding in pixels.
    pub round: f32,
}

/// A person behind the operator's hand (usually the operator): face with hair, eyes, mouth,
/// ears, neck and shirt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Person {
    /// Face centre, pixels.
    pub face_centre: (f32, f32),
    /// Face half-width, pixels.
    pub face_rx: f32,
    /// Face half-height, pixels.
    pub face_ry: f32,
    /// Skin tone.
    pub skin: Rgb,
    /// Hair colour.
    pub hair: Rgb,
    /// Shirt colour.
    pub shirt: Rgb,
    /// Wears glasses.
    pub glasses: bool,
    /// Beard density, 0 = none, 1 = full.
    pub beard: f32,
    /// Strength of a check (plaid) pattern on the shirt, 0 = plain.
    #[serde(default)]
    pub plaid: f32,
}

/// Another person's arm reaching into the frame from an edge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Arm {
    /// Where it starts (usually outside the frame), pixels.
    pub from: (f32, f32),
    /// Where the fist is, pixels.
    pub to: (f32, f32),
    /// Forearm radius, pixels.
    pub radius: f32,
    /// Skin tone.
    pub skin: Rgb,
    /// Sleeve colour over the half near `from`, if any.
    pub sleeve: Option<Rgb>,
}

/// A second person's hand, smaller and farther away than the operator's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OtherHand {
    /// Its pose (`None` = fist).
    pub pose: Option<Pose>,
    /// A left hand.
    pub left_hand: bool,
    /// Hand length, pixels.
    pub hand_len_px: f32,
    /// Palm centre, pixels.
    pub centre: (f32, f32),
    /// Tilt from image up, degrees.
    pub tilt_deg: f32,
    /// Skin tone.
    pub skin: Rgb,
    /// Finger spread and proportions.
    pub hand: HandParams,
}

/// Everything behind the operator's hand, drawn in field order: walls, blocks, other hands,
/// arms, people.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clutter {
    /// The walls.
    pub wall: Wall,
    /// Doors, frames, windows, furniture.
    pub blocks: Vec<Block>,
    /// Other people's hands (behind everything else but the room).
    pub other_hands: Vec<OtherHand>,
    /// Other people's arms.
    pub arms: Vec<Arm>,
    /// Faces with necks and shirts; the last one is nearest.
    pub people: Vec<Person>,
}

impl Clutter {
    /// A single flat wall of colour `c` and nothing else.
    #[must_use]
    pub fn plain(c: Rgb) -> Clutter {
        Clutter {
            wall: Wall {
                left_top: c,
                left_bottom: c,
                right_top: c,
                right_bottom: c,
                corner_x: f32::MAX,
                brick: None,
            },
            blocks: Vec::new(),
            other_hands: Vec::new(),
            arms: Vec::new(),
            people: Vec::new(),
        }
    }
}

// ---------------------------------------------------------------------------------------
// Drawing
// ---------------------------------------------------------------------------------------

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn mul3(a: [f32; 3], k: f32) -> [f32; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(crate) fn draw_clutter(c: &mut Canvas, cl: &Clutter) {
    draw_wall(c, &cl.wall);
    for b in &cl.blocks {
        draw_block(c, b);
    }
    for o in &cl.other_hands {
        let fingers = o.pose.map_or(FingerSet(0), Pose::fingers);
        let m = HandModel::new(&Placement {
            fingers,
            pose: o.pose,
            left: o.left_hand,
            len_px: o.hand_len_px,
            centre: o.centre,
            tilt_deg: o.tilt_deg,
            params: &o.hand,
        });
        m.draw(
            c,
            o.skin,
            &o.hand,
            0.0,
            o.hand_len_px.to_bits().into(),
            None,
        );
    }
    for a in &cl.arms {
        draw_arm(c, a);
    }
    for p in &cl.people {
        draw_person(c, p);
    }
}

fn draw_wall(c: &mut Canvas, w: &Wall) {
    let (lt, lb, rt, rb) = (
        w.left_top.f(),
        w.left_bottom.f(),
        w.right_top.f(),
        w.right_bottom.f(),
    );
    let hf = (c.h as f32).max(1.0);
    let mortar = w.brick.map(|b| b.mortar.f());
    if c.w == 0 {
        return;
    }
    for (y, row) in c.px.chunks_exact_mut(c.w * 3).enumerate() {
        let t = (y as f32 + 0.5) / hf;
        let l = lerp3(lt, lb, t);
        let r = lerp3(rt, rb, t);
        for (x, p) in row.chunks_exact_mut(3).enumerate() {
            // A one-pixel soft corner; the (costlier) brick only where the left wall shows.
            let a = coverage(w.corner_x - (x as f32 + 0.5));
            let col = if a <= 0.0 {
                r
            } else {
                let mut left = l;
                if let (Some(b), Some(m_c)) = (&w.brick, mortar) {
                    let (m, k) = brick_at(b, x as f32 + 0.5, y as f32 + 0.5);
                    left = lerp3(mul3(l, k), m_c, m);
                }
                if a >= 1.0 {
                    left
                } else {
                    lerp3(left, r, 1.0 - a)
                }
            };
            p.copy_from_slice(&col);
        }
    }
}

fn draw_block(c: &mut Canvas, b: &Block) {
    let col = b.colour.f();
    let r = b.rect;
    let hgt = (r[3] - r[1]).max(1.0);
    let shade = if b.shade.is_finite() {
        b.shade.clamp(-0.9, 0.9)
    } else {
        0.0
    };
    let frame = b.frame_px;
    let round = b.round.max(0.0);
    c.paint_sd(
        &r,
        1.0,
        |p| {
            let sd = sd_rect(p, &r, round);
            if frame > 0.0 {
                // A ring of thickness `frame` just inside the rectangle's edge.
                let half = frame * 0.5;
                (sd + half).abs() - half
            } else {
                sd
            }
        },
        |p, _| mul3(col, 1.0 + shade * (p.y - r[1]) / hgt),
    );
}

/// Skin-like colour painter for a shape: darker towards the edge over `edge_w` pixels.
fn skin_shade(col: [f32; 3], sd: f32, edge_w: f32) -> [f32; 3] {
    mul3(col, 1.0 - 0.22 * soft_exp_neg(-sd / edge_w.max(0.5)))
}

fn draw_arm(c: &mut Canvas, a: &Arm) {
    let from = v2(a.from.0, a.from.1);
    let to = v2(a.to.0, a.to.1);
    let r = a.radius.max(0.5);
    let t = Taper::new(from, to, r * 1.15, r);
    let col = a.skin.f();
    c.paint_sd(
        &t.bbox(),
        1.0,
        |p| t.sd(p),
        |_, sd| skin_shade(col, sd, r * 0.5),
    );
    // The fist at the end.
    let fist = Ellipse::new(to, r * 1.35, r * 1.35, 0.0);
    c.paint_sd(
        &fist.bbox(),
        1.0,
        |p| fist.sd(p),
        |_, sd| skin_shade(col, sd, r * 0.5),
    );
    if let Some(s) = a.sleeve {
        let mid = from.add(to.sub(from).scale(0.45));
        let st = Taper::new(from, mid, r * 1.45, r * 1.3);
        let sc = s.f();
        c.paint_sd(
            &st.bbox(),
            1.0,
            |p| st.sd(p),
            |_, sd| skin_shade(sc, sd, r * 0.6),
        );
    }
}

fn draw_ellipse(c: &mut Canvas, e: &Ellipse, col: [f32; 3], edge_w: f32) {
    c.paint_sd(
        &e.bbox(),
        1.0,
        |p| e.sd(p),
        |_, sd| skin_shade(col, sd, edge_w),
    );
}

fn draw_person(c: &mut Canvas, pe: &Person) {
    let fc = v2(pe.face_centre.0, pe.face_centre.1);
    let rx = pe.face_rx.max(1.0);
    let ry = pe.face_ry.max(1.0);
    let skin = pe.skin.f();
    let hair = pe.hair.f();
    let shirt = pe.shirt.f();
    let bottom = (c.h as f32) + 4.0 * ry;
    // Shirt with shoulders.
    let torso: Bbox = [fc.x - 2.8 * rx, fc.y + 1.45 * ry, fc.x + 2.8 * rx, bottom];
    let plaid = if pe.plaid.is_finite() {
        pe.plaid.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let period = 0.45 * rx;
    // A triangle wave in [0, 1] peaking once per period: the check's dark bands.
    let band = |v: f32| {
        let t = v / period;
        let tri = (2.0 * (t - floor_i(t) as f32) - 1.0).abs();
        ((tri - 0.6) * 3.0).clamp(0.0, 1.0)
    };
    c.paint_sd(
        &torso,
        1.0,
        |p| sd_rect(p, &torso, 1.1 * rx),
        |p, sd| {
            let k = 1.0 - plaid * 0.35 * (band(p.x - fc.x) + band(p.y - fc.y));
            skin_shade(mul3(shirt, k), sd, rx * 0.6)
        },
    );
    // Neck, in the shadow of the chin.
    let neck = Taper::new(
        v2(fc.x, fc.y + 0.5 * ry),
        v2(fc.x, fc.y + 1.55 * ry),
        0.52 * rx,
        0.6 * rx,
    );
    let neck_c = mul3(skin, 0.86);
    c.paint_sd(
        &neck.bbox(),
        1.0,
        |p| neck.sd(p),
        |_, sd| skin_shade(neck_c, sd, rx * 0.3),
    );
    // Collar: a shirt band across the base of the neck.
    let collar = Taper::new(
        v2(fc.x - 0.75 * rx, fc.y + 1.5 * ry),
        v2(fc.x + 0.75 * rx, fc.y + 1.5 * ry),
        0.14 * ry,
        0.14 * ry,
    );
    c.paint_sd(
        &collar.bbox(),
        1.0,
        |p| collar.sd(p),
        |_, _| mul3(shirt, 0.9),
    );
    // Hair behind the head, ears, face.
    let back = Ellipse::new(v2(fc.x, fc.y - 0.18 * ry), 1.1 * rx, 1.0 * ry, 0.0);
    draw_ellipse(c, &back, hair, rx * 0.2);
    for s in [-1.0f32, 1.0] {
        let ear = Ellipse::new(
            v2(fc.x + s * 0.98 * rx, fc.y + 0.02 * ry),
            0.17 * rx,
            0.27 * ry,
            0.0,
        );
        draw_ellipse(c, &ear, mul3(skin, 0.93), rx * 0.08);
    }
    let face = Ellipse::new(fc, rx, ry, 0.0);
    draw_ellipse(c, &face, skin, rx * 0.3);
    // Fringe: the face ellipse cut by a lower ellipse edge.
    let cap = Ellipse::new(v2(fc.x, fc.y - 0.98 * ry), 1.25 * rx, 0.6 * ry, 0.0);
    c.paint_sd(
        &face.bbox(),
        1.0,
        |p| face.sd(p).max(cap.sd(p)),
        |_, _| hair,
    );
    if pe.beard > 0.0 {
        let beard = Ellipse::new(v2(fc.x, fc.y + 0.55 * ry), 0.95 * rx, 0.6 * ry, 0.0);
        let k = pe.beard.clamp(0.0, 1.0) * 0.6;
        c.paint_sd(
            &face.bbox(),
            k,
            |p| face.sd(p).max(beard.sd(p)),
            |_, _| hair,
        );
    }
    let dark = [38.0, 30.0, 28.0];
    for s in [-1.0f32, 1.0] {
        let ex = fc.x + s * 0.38 * rx;
        let ey = fc.y - 0.1 * ry;
        let brow = Ellipse::new(v2(ex, ey - 0.17 * ry), 0.24 * rx, 0.045 * ry, 0.0);
        draw_ellipse(c, &brow, mul3(hair, 0.9), 0.5);
        let white = Ellipse::new(v2(ex, ey), 0.18 * rx, 0.07 * ry, 0.0);
        draw_ellipse(c, &white, [215.0, 210.0, 205.0], 0.5);
        let iris = Ellipse::new(v2(ex, ey), 0.08 * rx, 0.07 * ry, 0.0);
        draw_ellipse(c, &iris, dark, 0.5);
        if pe.glasses {
            let rr = 0.27 * rx;
            let th = (0.035 * rx).max(0.7);
            let g = v2(ex, ey);
            let bb = box_grow([ex - rr, ey - rr, ex + rr, ey + rr], th);
            c.paint_sd(&bb, 1.0, |p| (p.sub(g).len() - rr).abs() - th, |_, _| dark);
        }
    }
    let nose = Ellipse::new(v2(fc.x, fc.y + 0.22 * ry), 0.12 * rx, 0.07 * ry, 0.0);
    draw_ellipse(c, &nose, mul3(skin, 0.8), 1.0);
    let mouth = Ellipse::new(v2(fc.x, fc.y + 0.5 * ry), 0.3 * rx, 0.06 * ry, 0.0);
    let lips = [skin[0] * 0.75, skin[1] * 0.5, skin[2] * 0.5];
    draw_ellipse(c, &mouth, lips, 0.5);
}

// ---------------------------------------------------------------------------------------
// Sampling
// ---------------------------------------------------------------------------------------

/// Skin tones from very light to very dark (sRGB), measured-looking anchors.
const SKIN: [[f32; 3]; 8] = [
    [250.0, 224.0, 208.0],
    [238.0, 198.0, 172.0],
    [226.0, 174.0, 140.0],
    [200.0, 142.0, 106.0],
    [168.0, 112.0, 80.0],
    [128.0, 82.0, 56.0],
    [92.0, 60.0, 42.0],
    [64.0, 42.0, 32.0],
];

pub(crate) fn sample_skin(r: &mut SplitMix64) -> Rgb {
    let t = r.unit() * 7.0;
    let i = (t as usize).min(6);
    let f = t - i as f32;
    let c = lerp3(SKIN[i], SKIN[i + 1], f);
    // Individual variation: redder or yellower, a little lighter or darker.
    let red = r.range(-0.05, 0.05);
    let yel = r.range(-0.04, 0.04);
    let lum = r.range(0.94, 1.06);
    Rgb::from_f([
        c[0] * lum * (1.0 + red),
        c[1] * lum * (1.0 + yel * 0.5),
        c[2] * lum * (1.0 - yel),
    ])
}

fn pick(r: &mut SplitMix64, pal: &[[u8; 3]]) -> Rgb {
    let i = r.below(pal.len() as u32) as usize;
    let c = pal.get(i).copied().unwrap_or([128, 128, 128]);
    Rgb::new(c[0], c[1], c[2])
}

fn pick_j(r: &mut SplitMix64, pal: &[[u8; 3]], amount: f32) -> Rgb {
    let c = pick(r, pal);
    jitter(r, c, amount)
}

fn jitter(r: &mut SplitMix64, c: Rgb, amount: f32) -> Rgb {
    let f = c.f();
    let k = r.range(1.0 - amount, 1.0 + amount);
    Rgb::from_f([
        f[0] * k * r.range(1.0 - amount * 0.3, 1.0 + amount * 0.3),
        f[1] * k * r.range(1.0 - amount * 0.3, 1.0 + amount * 0.3),
        f[2] * k * r.range(1.0 - amount * 0.3, 1.0 + amount * 0.3),
    ])
}

const CLEAN_WALLS: [[u8; 3]; 6] = [
    [205, 210, 216],
    [236, 236, 233],
    [186, 198, 216],
    [198, 214, 200],
    [70, 74, 84],
    [150, 160, 172],
];
const ROOM_WALLS: [[u8; 3]; 8] = [
    [232, 230, 222],
    [215, 214, 210],
    [226, 218, 198],
    [196, 206, 214],
    [240, 238, 232],
    [180, 182, 186],
    [210, 200, 182],
    [120, 128, 136],
];
const WOOD: [[u8; 3]; 5] = [
    [150, 100, 62],
    [182, 132, 86],
    [120, 78, 48],
    [205, 165, 118],
    [96, 64, 44],
];
const BRICKS: [[u8; 3]; 5] = [
    [204, 174, 132],
    [188, 150, 108],
    [172, 112, 82],
    [214, 190, 150],
    [150, 84, 62],
];
const FURNITURE: [[u8; 3]; 6] = [
    [60, 60, 64],
    [235, 235, 235],
    [120, 120, 125],
    [40, 44, 60],
    [170, 150, 120],
    [90, 110, 130],
];
const SHIRTS: [[u8; 3]; 10] = [
    [40, 60, 120],
    [30, 30, 34],
    [200, 200, 205],
    [120, 30, 40],
    [60, 100, 60],
    [70, 110, 170],
    [140, 140, 150],
    [200, 170, 120],
    [90, 60, 110],
    [220, 120, 60],
];
const HAIR: [[u8; 3]; 6] = [
    [25, 20, 18],
    [60, 40, 28],
    [110, 75, 45],
    [180, 150, 100],
    [140, 140, 140],
    [40, 32, 30],
];

/// Per pose: each finger's direction range (degrees, + towards the thumb), by finger index.
/// Folded fingers have (0, 0). Chosen so that θmax clears the decision thresholds.
fn spread_ranges(pose: Option<Pose>, touching: bool) -> [(f32, f32); 5] {
    const Z: (f32, f32) = (0.0, 0.0);
    match pose {
        None => [Z; 5],
        Some(p) => match (p, touching) {
            (Pose::RA, _) => [(0.0, 22.0), Z, Z, Z, Z],
            (Pose::M1, _) => [Z, (-8.0, 8.0), Z, Z, Z],
            (Pose::RB, _) => [(72.0, 94.0), (0.0, 12.0), Z, Z, (-40.0, -28.0)],
            (Pose::M8, false) => [(38.0, 66.0), (2.0, 14.0), (-6.0, 4.0), Z, Z],
            (Pose::M8, true) => [(38.0, 66.0), (-1.5, 1.0), (-0.5, 1.5), Z, Z],
            (Pose::RC, _) => [Z, (20.0, 34.0), Z, Z, (-50.0, -38.0)],
            (Pose::M2, false) => [Z, (2.0, 16.0), (-16.0, -2.0), Z, Z],
            (Pose::M2, true) => [Z, (-1.5, 1.0), (-0.5, 1.5), Z, Z],
            (Pose::RD, _) => [Z, (26.0, 36.0), (-2.0, 6.0), Z, (-56.0, -42.0)],
            (Pose::M3, false) => [Z, (2.0, 14.0), (-4.0, 4.0), (-16.0, -4.0), Z],
            (Pose::M3, true) => [Z, (-1.5, 1.0), (-0.5, 0.5), (-1.0, 1.5), Z],
            (Pose::RE, _) => [(88.0, 108.0), Z, (-3.0, 5.0), (-18.0, -8.0), (-48.0, -36.0)],
            (Pose::M9, false) => [(38.0, 70.0), (4.0, 16.0), (-4.0, 4.0), (-16.0, -6.0), Z],
            (Pose::M9, true) => [(38.0, 70.0), (-1.5, 1.0), (-0.5, 0.5), (-1.0, 1.5), Z],
            (Pose::M4, false) => [Z, (4.0, 16.0), (-3.0, 3.0), (-15.0, -5.0), (-30.0, -13.0)],
            (Pose::M4, true) => [Z, (-1.5, 1.0), (-0.5, 0.5), (-1.0, 1.5), (-1.0, 3.0)],
            (Pose::M5, _) => [
                (40.0, 86.0),
                (5.0, 18.0),
                (-4.0, 4.0),
                (-16.0, -6.0),
                (-35.0, -18.0),
            ],
            (Pose::M6, _) => [(60.0, 90.0), Z, Z, Z, (-40.0, -22.0)],
            (Pose::M7, _) => [(42.0, 72.0), (0.0, 10.0), Z, Z, Z],
        },
    }
}

/// The decision-table side a pose must be on: `Some((threshold, above))`.
pub(crate) fn threshold_side(pose: Pose) -> Option<(f32, bool)> {
    let th = crate::pose::DecisionThresholds::default();
    match pose {
        Pose::RB => Some((th.three_thumb_deg, true)),
        Pose::M8 => Some((th.three_thumb_deg, false)),
        Pose::RC => Some((th.two_no_thumb_deg, true)),
        Pose::M2 => Some((th.two_no_thumb_deg, false)),
        Pose::RD => Some((th.three_no_thumb_deg, true)),
        Pose::M3 => Some((th.three_no_thumb_deg, false)),
        Pose::RE => Some((th.four_thumb_deg, true)),
        Pose::M9 => Some((th.four_thumb_deg, false)),
        Pose::M6 => Some((th.two_thumb_deg, true)),
        Pose::M7 => Some((th.two_thumb_deg, false)),
        _ => None,
    }
}

/// The margin by which sampled hands clear each θmax threshold (the contract asks for 10°;
/// one more absorbs rounding).
const SPREAD_MARGIN_DEG: f32 = 11.0;

fn theta_max(pose: Option<Pose>, hp: &HandParams) -> f32 {
    let fingers = pose.map_or(FingerSet(0), Pose::fingers);
    let m = HandModel::new(&Placement {
        fingers,
        pose,
        left: false,
        len_px: 100.0,
        centre: (0.0, 0.0),
        tilt_deg: 0.0,
        params: hp,
    });
    let spec_dummy = SceneSpec {
        width: 1,
        height: 1,
        pose,
        left_hand: false,
        hand_len_px: 100.0,
        centre: (0.0, 0.0),
        tilt_deg: 0.0,
        skin: Rgb::new(0, 0, 0),
        light: Lighting::default(),
        blur_px: 0.0,
        noise_sigma: 0.0,
        chroma_subsample: false,
        clutter: Clutter::plain(Rgb::new(0, 0, 0)),
        seed: 0,
        hand: hp.clone(),
    };
    m.ground_truth(&spec_dummy).theta_max_deg()
}

/// Finger directions for `pose` from its ranges; unless `touching`, adjacent extended
/// fingers fan out.
fn sample_dirs(r: &mut SplitMix64, pose: Option<Pose>, touching: bool) -> [f32; 5] {
    let ranges = spread_ranges(pose, touching);
    let mut dirs = [0.0f32; 5];
    for (i, (lo, hi)) in ranges.iter().enumerate() {
        dirs[i] = r.range(*lo, *hi);
    }
    if !touching {
        // Adjacent extended fingers fan out by at least 8° per finger between them, so they
        // are separated where the recogniser samples them.
        let ext = pose.map_or(0, |p| p.fingers().0);
        let mut prev: Option<(usize, f32)> = None;
        for (i, dir) in dirs.iter_mut().enumerate().skip(1) {
            if ext & (1 << i) == 0 {
                continue;
            }
            if let Some((j, pd)) = prev {
                let max_dir = pd - 8.0 * (i - j) as f32;
                if *dir > max_dir {
                    *dir = max_dir;
                }
            }
            prev = Some((i, *dir));
        }
    }
    dirs
}

/// Spread (or close) every extended finger's direction away from (towards) the hand axis
/// until θmax clears the pose's threshold by [`SPREAD_MARGIN_DEG`]; the ranges make this
/// rare and small.
fn enforce_margin(pose: Option<Pose>, hp: &mut HandParams) {
    let Some((th, above)) = pose.and_then(threshold_side) else {
        return;
    };
    for _ in 0..60 {
        let t = theta_max(pose, hp);
        let ok = if above {
            t > th + SPREAD_MARGIN_DEG
        } else {
            t <= th - SPREAD_MARGIN_DEG
        };
        if ok {
            break;
        }
        let k = if above { 1.04 } else { 0.96 };
        for v in &mut hp.finger_dir_deg {
            *v = (*v * k).clamp(-110.0, 110.0);
        }
    }
}

/// Hand parameters for `pose`: proportions, spread from the pose's ranges, then nudged until
/// θmax clears its threshold by [`SPREAD_MARGIN_DEG`].
pub(crate) fn sample_hand(
    r: &mut SplitMix64,
    pose: Option<Pose>,
    touching: bool,
    d: Difficulty,
) -> HandParams {
    let dirs = sample_dirs(r, pose, touching);
    let var = if d == Difficulty::Clean { 0.04 } else { 0.09 };
    let mut hp = HandParams {
        finger_dir_deg: dirs,
        palm_width: r.range(1.0 - var, 1.0 + var),
        finger_len: r.range(1.0 - var, 1.0 + var),
        finger_width: r.range(1.0 - var * 1.5, 1.0 + var * 1.5),
        forearm_width: r.range(0.9, 1.15),
        crease: if touching {
            r.range(0.0, 0.3)
        } else {
            r.range(0.4, 0.9)
        },
        touching,
        sleeve: None,
    };
    enforce_margin(pose, &mut hp);
    hp
}

/// The same scene with the operator showing `pose` instead: new finger directions (drawn
/// from `seed`, same proportions, sleeve and touching style), the hand moved back inside
/// the frame if the new fingers would leave it. The clutter stays where it was.
pub(crate) fn repose(spec: &SceneSpec, pose: Option<Pose>, seed: u64) -> SceneSpec {
    let mut r = SplitMix64::new(seed ^ 0x0BAD_5EED_F1A6_E125);
    let mut out = spec.clone();
    out.pose = pose;
    out.hand.finger_dir_deg = sample_dirs(&mut r, pose, spec.hand.touching);
    enforce_margin(pose, &mut out.hand);
    let (w, h) = spec.effective_size();
    let (wf, hf) = (w as f32, h as f32);
    let margin = 2.0;
    let fingers = pose.map_or(FingerSet(0), Pose::fingers);
    let mut rel = [0.0f32; 4];
    for _ in 0..16 {
        rel = relative_hand_box(&Placement {
            fingers,
            pose,
            left: out.left_hand,
            len_px: out.hand_len_px,
            centre: (0.0, 0.0),
            tilt_deg: out.tilt_deg,
            params: &out.hand,
        });
        if rel[2] - rel[0] + 2.0 * margin <= wf && rel[3] - rel[1] + 2.0 * margin <= hf {
            break;
        }
        out.hand_len_px *= 0.9;
    }
    let fit = |c: f32, lo: f32, hi: f32| {
        if hi >= lo {
            c.clamp(lo, hi)
        } else {
            (lo + hi) * 0.5
        }
    };
    if out.centre.0.is_finite() && out.centre.1.is_finite() {
        out.centre = (
            fit(out.centre.0, -rel[0] + margin, wf - rel[2] - margin),
            fit(out.centre.1, -rel[1] + margin, hf - rel[3] - margin),
        );
    }
    out
}

fn log_range(r: &mut SplitMix64, lo: f32, hi: f32) -> f32 {
    if hi <= lo {
        return hi.max(0.0);
    }
    libm::expf(r.range(libm::logf(lo), libm::logf(hi)))
}

fn boxes_overlap(a: &Bbox, b: &Bbox) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// Whether a capsule of radius `rad` from `a` to `b` comes within `gap` of box `bx`.
fn capsule_hits_box(a: V2, b: V2, rad: f32, bx: &Bbox, gap: f32) -> bool {
    for i in 0..=16 {
        let p = a.add(b.sub(a).scale(i as f32 / 16.0));
        if sd_rect(p, bx, 0.0) < rad + gap {
            return true;
        }
    }
    false
}

pub(crate) fn sample(
    seed: u64,
    pose: Option<Pose>,
    width: u32,
    height: u32,
    d: Difficulty,
) -> SceneSpec {
    let mut root = SplitMix64::new(seed ^ 0x005E_ED0F_4A4D_u64);
    let mut rh = root.fork(1);
    let mut rl = root.fork(2);
    let mut rc = root.fork(3);
    let (w, h) = (width.min(super::MAX_DIM), height.min(super::MAX_DIM));
    let (wf, hf) = (w as f32, h as f32);
    let short = wf.min(hf);

    // --- the operator's hand
    let touching = d == Difficulty::Hard && rh.chance(0.4);
    let mut hp = sample_hand(&mut rh, pose, touching, d);
    let left = rh.chance(0.3);
    let tilt_max = if d == Difficulty::Clean { 10.0 } else { 35.0 };
    let tilt = rh.range(-tilt_max, tilt_max);
    // Hand length: mostly like the webcam scenes (hand boxes of 0.33–0.69 of the frame
    // height, median 0.54), otherwise anywhere from 60 px to most of the frame.
    let (lo_f, hi_f, usual_p) = match d {
        Difficulty::Clean => (0.45, 0.75, 0.0),
        Difficulty::Typical => (0.0, 0.85, 0.7),
        Difficulty::Hard => (0.0, 0.92, 0.6),
    };
    let lo = (short * lo_f).max(60.0f32.min(short * 0.5));
    let usual = rh.chance(usual_p);
    let wide = log_range(&mut rh, lo, (short * hi_f).max(lo));
    let mut len = if usual {
        (short * rh.range(0.3, 0.72)).max(lo)
    } else {
        wide
    };
    let skin = sample_skin(&mut rh);
    let place = |len: f32, hp: &HandParams| -> Bbox {
        relative_hand_box(&Placement {
            fingers: pose.map_or(FingerSet(0), Pose::fingers),
            pose,
            left,
            len_px: len,
            centre: (0.0, 0.0),
            tilt_deg: tilt,
            params: hp,
        })
    };
    let margin = 2.0;
    let mut rel = place(len, &hp);
    for _ in 0..16 {
        let fits = rel[2] - rel[0] + 2.0 * margin <= wf && rel[3] - rel[1] + 2.0 * margin <= hf;
        if fits {
            break;
        }
        len *= 0.85;
        rel = place(len, &hp);
    }
    let cx_lo = -rel[0] + margin;
    let cx_hi = wf - rel[2] - margin;
    let cy_lo = -rel[1] + margin;
    let cy_hi = hf - rel[3] - margin;
    let pick_in = |r: &mut SplitMix64, lo: f32, hi: f32, mid: f32| {
        if hi > lo {
            r.range(lo, hi)
        } else {
            mid
        }
    };
    let centre = if d == Difficulty::Clean {
        // Roughly central, as in a studio shot.
        let cx = pick_in(&mut rh, cx_lo.max(wf * 0.3), cx_hi.min(wf * 0.7), wf * 0.5);
        let cy = pick_in(
            &mut rh,
            cy_lo.max(hf * 0.35),
            cy_hi.min(hf * 0.75),
            hf * 0.5,
        );
        (
            cx.clamp(cx_lo.min(cx_hi), cx_hi.max(cx_lo)),
            cy.clamp(cy_lo.min(cy_hi), cy_hi.max(cy_lo)),
        )
    } else {
        (
            pick_in(&mut rh, cx_lo, cx_hi, wf * 0.5),
            pick_in(&mut rh, cy_lo, cy_hi, hf * 0.5),
        )
    };
    let sleeve_p = match d {
        Difficulty::Clean => 0.1,
        Difficulty::Typical => 0.4,
        Difficulty::Hard => 0.6,
    };
    if rh.chance(sleeve_p) {
        hp.sleeve = Some(Sleeve {
            colour: pick_j(&mut rh, &SHIRTS, 0.1),
            from_wrist: rh.range(0.15, 0.9),
        });
    }
    let hand_box = [
        rel[0] + centre.0,
        rel[1] + centre.1,
        rel[2] + centre.0,
        rel[3] + centre.1,
    ];
    let tr = tilt.to_radians();
    let down = v2(-libm::sinf(tr), libm::cosf(tr));
    let wrist = v2(centre.0, centre.1).add(down.scale(0.3 * len));
    let arm_end = wrist.add(down.scale(3.0 * len));

    // --- light, blur, noise
    let (lv, cast, grad, blur, noise) = match d {
        Difficulty::Clean => ((0.95, 1.05), 0.03, 0.08, (0.0, 0.6), (0.5, 2.0)),
        Difficulty::Typical => ((0.75, 1.12), 0.08, 0.25, (0.3, 1.4), (1.5, 5.0)),
        Difficulty::Hard => ((0.45, 1.2), 0.16, 0.5, (0.6, 2.4), (3.0, 10.0)),
    };
    let warm = rl.range(-cast, cast);
    let tint = rl.range(-cast * 0.4, cast * 0.4);
    let light = Lighting {
        level: rl.range(lv.0, lv.1),
        cast: [1.0 + warm, 1.0 + tint, 1.0 - warm],
        gradient: rl.range(0.0, grad),
        gradient_dir_deg: rl.range(0.0, 360.0),
        vignette: rl.range(0.0, if d == Difficulty::Clean { 0.05 } else { 0.25 }),
    };
    // Blur and noise scale mildly with the frame so large frames are not unrealistically sharp.
    let res = (short / 240.0).clamp(0.5, 4.0);
    let blur_px = rl.range(blur.0, blur.1) * libm::sqrtf(res);
    let noise_sigma = rl.range(noise.0, noise.1);
    let chroma_subsample = match d {
        Difficulty::Clean => false,
        Difficulty::Typical => rl.chance(0.5),
        Difficulty::Hard => rl.chance(0.8),
    };

    // --- clutter
    let clutter = sample_clutter(&mut rc, d, w, h, len, &hand_box, wrist, arm_end, skin);

    SceneSpec {
        width: w,
        height: h,
        pose,
        left_hand: left,
        hand_len_px: len,
        centre,
        tilt_deg: tilt,
        skin,
        light,
        blur_px,
        noise_sigma,
        chroma_subsample,
        clutter,
        seed,
        hand: hp,
    }
}

#[allow(clippy::too_many_arguments)] // private: the operator's hand as seen by the clutter
fn sample_clutter(
    r: &mut SplitMix64,
    d: Difficulty,
    w: u32,
    h: u32,
    len: f32,
    hand_box: &Bbox,
    wrist: V2,
    arm_end: V2,
    skin: Rgb,
) -> Clutter {
    let (wf, hf) = (w as f32, h as f32);
    let arm_r = 0.2 * len;
    // Skin-coloured things keep this far from the operator's hand (Hard: nearly touching).
    let gap = match d {
        Difficulty::Clean => 0.3 * len,
        Difficulty::Typical => 0.12 * len,
        Difficulty::Hard => 3.0,
    };
    let keep_clear = |b: &Bbox| {
        !boxes_overlap(&box_grow(*b, gap), hand_box)
            && !capsule_hits_box(wrist, arm_end, arm_r, b, gap)
    };

    // Walls.
    let wall_c = |r: &mut SplitMix64| -> Rgb {
        match d {
            Difficulty::Clean => pick_j(r, &CLEAN_WALLS, 0.04),
            Difficulty::Typical => pick_j(r, &ROOM_WALLS, 0.06),
            Difficulty::Hard => {
                if r.chance(0.7) {
                    // Beige, peach or wood-like: the skin-coloured wall of the paper's scenes.
                    let s = sample_skin(r).f();
                    let k = r.range(0.8, 1.15);
                    Rgb::from_f([
                        s[0] * k,
                        s[1] * k * r.range(0.95, 1.05),
                        s[2] * k * r.range(0.9, 1.1),
                    ])
                } else {
                    pick_j(r, &ROOM_WALLS, 0.08)
                }
            }
        }
    };
    let lt = wall_c(r);
    let shade_k = if d == Difficulty::Clean { 0.05 } else { 0.18 };
    let lb = jitter(r, lt, shade_k);
    let (rt, rb, corner_x) = if d != Difficulty::Clean && r.chance(0.5) {
        let rt = jitter(r, lt, 0.15);
        (rt, jitter(r, rt, shade_k), r.range(0.0, wf))
    } else {
        (lt, lb, f32::MAX)
    };
    // Brickwork (the webcam scenes have beige brick walls): tan, buff or red bricks.
    let brick_p = match d {
        Difficulty::Clean => 0.0,
        Difficulty::Typical => 0.2,
        Difficulty::Hard => 0.35,
    };
    let (mut lt, mut lb) = (lt, lb);
    let brick = if r.chance(brick_p) {
        let c = pick_j(r, &BRICKS, 0.08);
        lt = c;
        lb = jitter(r, c, shade_k);
        let bw = r.range(0.06, 0.16) * wf.max(hf);
        Some(Brick {
            width_px: bw,
            height_px: bw * r.range(0.3, 0.4),
            mortar_px: (bw * r.range(0.03, 0.07)).max(0.6),
            mortar: jitter(r, Rgb::new(196, 188, 172), 0.08),
            variation: r.range(0.08, 0.25),
            seed: r.next_u64(),
        })
    } else {
        None
    };
    let (rt, rb) = if corner_x == f32::MAX {
        (lt, lb)
    } else {
        (rt, rb)
    };
    let mut cl = Clutter {
        wall: Wall {
            left_top: lt,
            left_bottom: lb,
            right_top: rt,
            right_bottom: rb,
            corner_x,
            brick,
        },
        blocks: Vec::new(),
        other_hands: Vec::new(),
        arms: Vec::new(),
        people: Vec::new(),
    };
    if d == Difficulty::Clean {
        return cl;
    }
    let wood_p = if d == Difficulty::Hard { 0.7 } else { 0.35 };

    // A door with its frame.
    if r.chance(0.55) {
        let dw = r.range(0.25, 0.5) * wf;
        let x0 = r.range(-0.2 * wf, wf - dw * 0.5);
        let y0 = r.range(-0.1 * hf, 0.25 * hf);
        let frame_c = if r.chance(wood_p) {
            pick_j(r, &WOOD, 0.08)
        } else {
            jitter(r, Rgb::new(238, 238, 234), 0.04)
        };
        let panel_c = if r.chance(wood_p) {
            pick_j(r, &WOOD, 0.1)
        } else {
            jitter(r, lt, 0.1)
        };
        cl.blocks.push(Block {
            rect: [x0, y0, x0 + dw, hf + 10.0],
            colour: panel_c,
            shade: r.range(-0.15, 0.1),
            frame_px: 0.0,
            round: 0.0,
        });
        cl.blocks.push(Block {
            rect: [x0, y0, x0 + dw, hf + 10.0],
            colour: frame_c,
            shade: 0.0,
            frame_px: r.range(0.02, 0.05) * wf,
            round: 0.0,
        });
        if r.chance(0.5) {
            // A handle.
            let hx = x0 + dw * 0.85;
            let hy = y0 + (hf - y0) * 0.55;
            cl.blocks.push(Block {
                rect: [hx - 0.03 * dw, hy, hx + 0.03 * dw, hy + 0.02 * hf],
                colour: Rgb::new(170, 170, 160),
                shade: 0.0,
                frame_px: 0.0,
                round: 1.0,
            });
        }
    }
    // A bright window.
    if r.chance(0.25) {
        let ww = r.range(0.2, 0.4) * wf;
        let x0 = r.range(-0.1 * wf, wf - ww * 0.5);
        let y0 = r.range(-0.1 * hf, 0.3 * hf);
        let glass = jitter(r, Rgb::new(225, 235, 245), 0.05);
        let y1 = y0 + r.range(0.3, 0.5) * hf;
        cl.blocks.push(Block {
            rect: [x0, y0, x0 + ww, y1],
            colour: glass,
            shade: -0.1,
            frame_px: 0.0,
            round: 0.0,
        });
        cl.blocks.push(Block {
            rect: [x0, y0, x0 + ww, y1],
            colour: Rgb::new(245, 245, 245),
            shade: 0.0,
            frame_px: 0.03 * ww,
            round: 0.0,
        });
    }
    // Furniture: shelves, a desk edge, boxes.
    let n_furn = r.below(if d == Difficulty::Hard { 4 } else { 3 });
    for _ in 0..n_furn {
        let fw = r.range(0.15, 0.5) * wf;
        let fh = r.range(0.08, 0.4) * hf;
        let x0 = r.range(-0.2 * wf, wf);
        let y0 = r.range(0.2 * hf, hf);
        let c = if r.chance(wood_p) {
            pick_j(r, &WOOD, 0.1)
        } else {
            pick_j(r, &FURNITURE, 0.08)
        };
        cl.blocks.push(Block {
            rect: [x0, y0, x0 + fw, y0 + fh],
            colour: c,
            shade: r.range(-0.25, 0.05),
            frame_px: 0.0,
            round: r.range(0.0, 4.0),
        });
    }

    // Someone else farther back: a smaller face, maybe a hand of theirs.
    let far_p = if d == Difficulty::Hard { 0.45 } else { 0.15 };
    if r.chance(far_p) {
        let rx = len * r.range(0.14, 0.22);
        for _ in 0..8 {
            let c = (r.range(0.0, wf), r.range(0.05 * hf, 0.6 * hf));
            let p = person(r, c, rx);
            if keep_clear(&person_box(&p)) {
                cl.people.push(p);
                break;
            }
        }
    }
    let hand_p = if d == Difficulty::Hard { 0.45 } else { 0.15 };
    if r.chance(hand_p) {
        let olen = len * r.range(0.35, 0.6);
        let opose = if r.chance(0.5) {
            Some(Pose::M5)
        } else {
            pick_pose(r)
        };
        let hp = sample_hand(r, opose, false, d);
        let ol = r.chance(0.5);
        let ot = r.range(-40.0, 40.0);
        for _ in 0..10 {
            let c = (r.range(0.0, wf), r.range(0.1 * hf, 0.9 * hf));
            let pl = Placement {
                fingers: opose.map_or(FingerSet(0), Pose::fingers),
                pose: opose,
                left: ol,
                len_px: olen,
                centre: c,
                tilt_deg: ot,
                params: &hp,
            };
            let rb = relative_hand_box(&pl);
            let bx = [rb[0] + c.0, rb[1] + c.1, rb[2] + c.0, rb[3] + c.1];
            let tr = ot.to_radians();
            let od = v2(-libm::sinf(tr), libm::cosf(tr));
            let ow = v2(c.0, c.1).add(od.scale(0.3 * olen));
            // Its forearm must not cross the operator's hand either.
            let crosses =
                capsule_hits_box(ow, ow.add(od.scale(3.0 * olen)), 0.2 * olen, hand_box, gap);
            if keep_clear(&bx) && !crosses {
                cl.other_hands.push(OtherHand {
                    pose: opose,
                    left_hand: ol,
                    hand_len_px: olen,
                    centre: c,
                    tilt_deg: ot,
                    skin: sample_skin(r),
                    hand: hp,
                });
                break;
            }
        }
    }
    // Other people's arms from the sides.
    let n_arms = if d == Difficulty::Hard {
        r.below(3)
    } else {
        u32::from(r.chance(0.2))
    };
    for _ in 0..n_arms {
        for _ in 0..8 {
            let from_left = r.chance(0.5);
            let y0 = r.range(0.3 * hf, 1.1 * hf);
            let from = (if from_left { -0.1 * wf } else { 1.1 * wf }, y0);
            let reach = r.range(0.15, 0.45) * wf;
            let to = (
                if from_left { reach } else { wf - reach },
                y0 - r.range(0.0, 0.3) * hf,
            );
            let rad = len * r.range(0.08, 0.14);
            let (a, b) = (v2(from.0, from.1), v2(to.0, to.1));
            if !capsule_hits_box(a, b, rad * 1.5, hand_box, gap) {
                let sleeve = if r.chance(0.5) {
                    Some(pick_j(r, &SHIRTS, 0.1))
                } else {
                    None
                };
                cl.arms.push(Arm {
                    from,
                    to,
                    radius: rad,
                    skin: sample_skin(r),
                    sleeve,
                });
                break;
            }
        }
    }
    // The operator's own face, neck and shirt, near the hand.
    let face_p = if d == Difficulty::Hard { 0.95 } else { 0.8 };
    if r.chance(face_p) {
        let rx = len * r.range(0.28, 0.42);
        for _ in 0..16 {
            let side = if r.chance(0.5) { -1.0 } else { 1.0 };
            let dx = (hand_box[2] - hand_box[0]) * 0.5
                + rx * 1.3
                + gap
                + r.range(0.0, if d == Difficulty::Hard { 0.3 } else { 1.0 }) * len;
            let hcx = (hand_box[0] + hand_box[2]) * 0.5;
            let c = (hcx + side * dx, hand_box[1] + r.range(-0.2, 0.6) * len);
            let p = person(r, c, rx);
            let mut p_op = p;
            p_op.skin = jitter(r, skin, 0.05);
            if keep_clear(&person_box(&p_op)) {
                cl.people.push(p_op);
                break;
            }
        }
    }
    cl
}

fn pick_pose(r: &mut SplitMix64) -> Option<Pose> {
    let i = r.below(15) as usize;
    Pose::ALL.get(i).copied()
}

fn person(r: &mut SplitMix64, c: (f32, f32), rx: f32) -> Person {
    Person {
        face_centre: c,
        face_rx: rx,
        face_ry: rx * r.range(1.25, 1.45),
        skin: sample_skin(r),
        hair: pick_j(r, &HAIR, 0.1),
        shirt: pick_j(r, &SHIRTS, 0.1),
        glasses: r.chance(0.35),
        beard: if r.chance(0.3) {
            r.range(0.3, 1.0)
        } else {
            0.0
        },
        plaid: if r.chance(0.3) {
            r.range(0.3, 1.0)
        } else {
            0.0
        },
    }
}

/// The skin-coloured part of a person (face, ears, neck), pixels.
fn person_box(p: &Person) -> Bbox {
    let (x, y) = p.face_centre;
    [
        x - 1.2 * p.face_rx,
        y - 1.2 * p.face_ry,
        x + 1.2 * p.face_rx,
        y + 1.7 * p.face_ry,
    ]
}
