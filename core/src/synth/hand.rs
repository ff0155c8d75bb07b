//! The hand model: palm, fingers, knuckles, thumb and forearm as analytic shapes in a hand
//! frame (unit = hand length, y from the wrist towards the fingertips, x towards the thumb of
//! a right hand), placed in the image, drawn with shading, and summarised as ground truth.

use alloc::vec::Vec;

use super::raster::{coverage, pixel_range, soft_exp_neg, Canvas};
use super::scene::ValueNoise;
use super::sdf::{
    box_contains, box_grow, box_union, circle_box, v2, Bbox, RoundPoly, Taper, EMPTY_BOX, V2,
};
use super::{Finger, GroundTruth, HandParams, Rgb, SceneSpec};
use crate::pose::{FingerSet, Pose};

/// Inner palm polygon in the hand frame (before rounding by [`PALM_ROUND`]); convex, wider
/// on the thumb side (thenar) and sloping down towards the little finger.
const PALM: [(f32, f32); 7] = [
    (0.10, 0.06),
    (0.16, 0.22),
    (0.155, 0.49),
    (-0.05, 0.50),
    (-0.155, 0.44),
    (-0.155, 0.16),
    (-0.10, 0.06),
];
const PALM_ROUND: f32 = 0.06;

/// Per finger: base (inside the palm), length from base to tip, base and tip radius.
/// Neighbouring bases are one finger width apart, so parallel fingers just touch at the
/// knuckles and part towards the tips, as real ones do.
struct FingerDim {
    base: (f32, f32),
    len: f32,
    r0: f32,
    r1: f32,
}

const FINGERS: [FingerDim; 5] = [
    FingerDim {
        base: (0.12, 0.23),
        len: 0.42,
        r0: 0.06,
        r1: 0.05,
    },
    FingerDim {
        base: (0.135, 0.5),
        len: 0.43,
        r0: 0.049,
        r1: 0.042,
    },
    FingerDim {
        base: (0.045, 0.52),
        len: 0.48,
        r0: 0.051,
        r1: 0.043,
    },
    FingerDim {
        base: (-0.045, 0.505),
        len: 0.44,
        r0: 0.048,
        r1: 0.041,
    },
    FingerDim {
        base: (-0.13, 0.465),
        len: 0.35,
        r0: 0.042,
        r1: 0.035,
    },
];

/// Wrist half-width and the forearm's radius growth towards the elbow.
const WRIST_R: f32 = 0.145;
const ELBOW_R: f32 = 0.20;
const FOREARM_LEN: f32 = 1.3;
/// The wrist line: where the palm's heel starts (its lowest straight edge).
const WRIST_Y: f32 = 0.06;

/// One hand to place: the operator's or someone else's.
#[derive(Clone, Copy)]
pub(crate) struct Placement<'a> {
    pub(crate) fingers: FingerSet,
    pub(crate) pose: Option<Pose>,
    pub(crate) left: bool,
    pub(crate) len_px: f32,
    pub(crate) centre: (f32, f32),
    pub(crate) tilt_deg: f32,
    pub(crate) params: &'a HandParams,
}

/// A placed hand, all shapes in image pixels.
pub(crate) struct HandModel {
    palm: RoundPoly,
    /// Extended fingers.
    fingers: Vec<(Finger, Taper)>,
    /// Folded fingers: the knuckle bump and the curled finger lying on the palm.
    folded: Vec<Taper>,
    thumb_fold: Option<Taper>,
    /// Palm creases (heart, head and life lines) as thin segments.
    palm_lines: Vec<Taper>,
    forearm: [Taper; 2],
    sleeve: Option<Taper>,
    centre: V2,
    radius: f32,
    wrist: [V2; 2],
    tips: Vec<(Finger, V2)>,
    hand_box: Bbox,
    /// The hand's up direction in the image (unit).
    up: V2,
    len: f32,
}

/// The palm centre (largest inscribed circle) of the palm shape, in the hand frame: a
/// coarse grid then refinements, all deterministic. This places the hand; the ground
/// truth then refines it on the whole drawn hand ([`HandModel::inscribed_centre`]).
fn palm_centre(palm: &RoundPoly) -> (V2, f32) {
    let b = palm.bbox();
    let mut best = v2((b[0] + b[2]) * 0.5, (b[1] + b[3]) * 0.5);
    let mut best_d = palm.sd(best);
    let mut step = (b[2] - b[0]).max(b[3] - b[1]) / 8.0;
    let mut c = best;
    for _ in 0..6 {
        for j in -4i32..=4 {
            for i in -4i32..=4 {
                let p = v2(c.x + i as f32 * step, c.y + j as f32 * step);
                let d = palm.sd(p);
                if d < best_d {
                    best_d = d;
                    best = p;
                }
            }
        }
        c = best;
        step *= 0.3;
    }
    (best, -best_d)
}

fn dir(deg: f32) -> (f32, f32) {
    let r = deg.to_radians();
    (libm::sinf(r), libm::cosf(r))
}

impl HandModel {
    pub(crate) fn operator(spec: &SceneSpec) -> HandModel {
        let fingers = match spec.pose {
            Some(p) => p.fingers(),
            None => FingerSet(0),
        };
        HandModel::new(&Placement {
            fingers,
            pose: spec.pose,
            left: spec.left_hand,
            len_px: spec.hand_len_px,
            centre: spec.centre,
            tilt_deg: spec.tilt_deg,
            params: &spec.hand,
        })
    }

    pub(crate) fn new(pl: &Placement<'_>) -> HandModel {
        HandModel::build(pl, true)
    }

    /// `exact_centre`: search the inscribed circle of the whole drawn hand (the ground
    /// truth); without it the palm shape's centre stands in (enough for bounding boxes).
    fn build(pl: &Placement<'_>, exact_centre: bool) -> HandModel {
        let hp = pl.params;
        let sane = |v: f32, lo: f32, hi: f32, dflt: f32| {
            if v.is_finite() {
                v.clamp(lo, hi)
            } else {
                dflt
            }
        };
        let len = sane(pl.len_px, 0.0, 1.0e5, 0.0);
        let pw = sane(hp.palm_width, 0.7, 1.3, 1.0);
        let fl = sane(hp.finger_len, 0.7, 1.3, 1.0);
        let fw = sane(hp.finger_width, 0.6, 1.4, 1.0);
        let aw = sane(hp.forearm_width, 0.6, 1.5, 1.0);
        let tilt = sane(pl.tilt_deg, -180.0, 180.0, 0.0).to_radians();
        let (st, ct) = (libm::sinf(tilt), libm::cosf(tilt));
        let side = if pl.left { -1.0 } else { 1.0 };
        let right = v2(ct * side, st * side);
        let up = v2(st, -ct);

        // Hand-frame palm and its centre, then the map hand frame → image.
        let hpalm = RoundPoly {
            pts: PALM.iter().map(|&(x, y)| v2(x * pw, y)).collect(),
            round: PALM_ROUND,
        };
        let (hc, hr) = palm_centre(&hpalm);
        let (cx, cy) = (
            sane(pl.centre.0, -1.0e5, 1.0e5, 0.0),
            sane(pl.centre.1, -1.0e5, 1.0e5, 0.0),
        );
        let origin = v2(cx, cy)
            .sub(right.scale(hc.x * len))
            .sub(up.scale(hc.y * len));
        let map = |x: f32, y: f32| origin.add(right.scale(x * len)).add(up.scale(y * len));

        let palm = RoundPoly {
            pts: hpalm.pts.iter().map(|p| map(p.x, p.y)).collect(),
            round: PALM_ROUND * len,
        };

        let mut fingers = Vec::new();
        let mut tips = Vec::new();
        let mut folded = Vec::new();
        for f in Finger::ALL {
            let d = &FINGERS[f.index()];
            let (mut bx, mut by) = (d.base.0 * pw, d.base.1);
            if f == Finger::Thumb && pl.pose == Some(Pose::RA) {
                // Thumbs up: the thumb rises from the top of the fist's thumb side.
                (bx, by) = (0.15 * pw, 0.34);
            }
            let (r0, r1) = (d.r0 * fw, d.r1 * fw);
            if pl.fingers.has(f.bit()) {
                let (sx, sy) = dir(sane(hp.finger_dir_deg[f.index()], -120.0, 120.0, 0.0));
                let flen = d.len * fl;
                let a = map(bx, by);
                let b = map(bx + sx * (flen - r1), by + sy * (flen - r1));
                fingers.push((f, Taper::new(a, b, r0 * len, r1 * len)));
                // One pixel inside the drawn tip (never past the tip's centre).
                let inset = (1.0 / len.max(1e-3)).min(r1 * 0.5);
                tips.push((f, map(bx + sx * (flen - inset), by + sy * (flen - inset))));
            } else if f != Finger::Thumb {
                // The curled finger: its proximal phalanx seen end-on forms the knuckle bump
                // above the palm edge, the rest lies on the palm.
                let top = map(bx, by + 0.015);
                let bottom = map(bx, by - 0.15);
                folded.push(Taper::new(top, bottom, r0 * 1.05 * len, r0 * 0.95 * len));
            }
        }
        let thumb_fold = if pl.fingers.has(Finger::Thumb.bit()) {
            None
        } else {
            // The thumb tucks across the palm from the thumb-side edge (its base bulges the
            // outline a little, as the thenar does) towards the fingers it holds down.
            let target = match pl.pose {
                Some(Pose::M3) => (-0.11, 0.40),
                Some(Pose::RC) => (-0.01, 0.40),
                None => (-0.07, 0.36),
                _ => (-0.04, 0.34),
            };
            Some(Taper::new(
                map(0.165 * pw, 0.21),
                map(target.0 * pw, target.1),
                0.06 * fw * len,
                0.048 * fw * len,
            ))
        };
        // The wrist is never wider than the heel of the palm, so nothing of the forearm
        // shows beside the palm above the wrist line.
        let w0 = (WRIST_R * aw).min(0.10 * pw + 0.055);
        // The forearm stays narrower than the palm's inscribed circle, so the distance
        // transform of hand + forearm still peaks in the palm (at the ground-truth centre).
        let w1 = (ELBOW_R * aw).min(0.92 * hr);
        let w0 = w0.min(w1);
        let forearm = [
            Taper::new(map(0.0, 0.0), map(0.0, -FOREARM_LEN), w0 * len, w1 * len),
            Taper::new(
                map(0.0, -FOREARM_LEN),
                map(0.0, -6.0),
                w1 * len,
                (w1 + 0.05) * len,
            ),
        ];
        let sleeve = hp.sleeve.map(|s| {
            let from = sane(s.from_wrist, 0.05, 5.0, 0.5);
            let r = w0 + (w1 - w0) * (from / FOREARM_LEN).min(1.0) + 0.03;
            Taper::new(map(0.0, -from), map(0.0, -6.0), r * len, (w1 + 0.12) * len)
        });
        let wrist = [map(w0, WRIST_Y), map(-w0, WRIST_Y)];

        let mut hand_box = palm.bbox();
        for (_, t) in &fingers {
            hand_box = box_union(hand_box, t.bbox());
        }
        for t in &folded {
            hand_box = box_union(hand_box, t.bbox());
        }
        if let Some(t) = &thumb_fold {
            hand_box = box_union(hand_box, t.bbox());
        }
        // Heart, head and life lines as polylines in the hand frame.
        const LINES: [&[(f32, f32)]; 3] = [
            &[(-0.21, 0.43), (-0.08, 0.455), (0.03, 0.47), (0.09, 0.50)],
            &[(0.20, 0.36), (0.06, 0.37), (-0.06, 0.34), (-0.15, 0.29)],
            &[(0.17, 0.39), (0.10, 0.30), (0.075, 0.18), (0.07, 0.06)],
        ];
        let mut palm_lines = Vec::new();
        for pts in LINES {
            for seg in pts.windows(2) {
                if let [a, b] = seg {
                    palm_lines.push(Taper::new(map(a.0 * pw, a.1), map(b.0 * pw, b.1), 0.0, 0.0));
                }
            }
        }
        let mut m = HandModel {
            palm,
            fingers,
            folded,
            thumb_fold,
            palm_lines,
            forearm,
            sleeve,
            centre: v2(cx, cy),
            radius: hr * len,
            wrist,
            tips,
            hand_box,
            up,
            len,
        };
        // The ground-truth centre is the largest inscribed circle of everything drawn (what
        // a distance transform of a perfect skin mask finds); a thumb or tucked thumb beside
        // the palm moves it a little from the palm shape's own centre.
        // The search runs on the same hand at unit size, upright and unmirrored, so the
        // result moves rigidly with the hand: θmax and the radius do not depend on where
        // and how the hand is placed (the maximum can be a flat ridge, where a search in
        // image space would land on a different point for each placement).
        if exact_centre && len > 0.0 {
            let unit = HandModel::build(
                &Placement {
                    left: false,
                    len_px: 1.0,
                    centre: (0.0, 0.0),
                    tilt_deg: 0.0,
                    ..*pl
                },
                false,
            );
            let (c, r) = unit.inscribed_centre(v2(0.0, 0.0), 0.03);
            // Unit-model image coordinates → hand frame (its up is image −y) → this image.
            m.centre = v2(cx, cy)
                .add(right.scale(c.x * len))
                .add(up.scale(-c.y * len));
            m.radius = r * len;
        }
        m
    }

    /// Grid search with refinement for the maximum of −(union distance) near `start`.
    fn inscribed_centre(&self, start: V2, step0: f32) -> (V2, f32) {
        let mut best = start;
        let mut best_d = self.union_sd(best);
        let mut step = step0;
        for _ in 0..5 {
            let c = best;
            for j in -4i32..=4 {
                for i in -4i32..=4 {
                    let p = v2(c.x + i as f32 * step, c.y + j as f32 * step);
                    let d = self.union_sd(p);
                    if d < best_d {
                        best_d = d;
                        best = p;
                    }
                }
            }
            step *= 0.3;
        }
        (best, -best_d)
    }

    /// The exact distance to the union of all skin shapes (hand and forearm).
    fn union_sd(&self, p: V2) -> f32 {
        let mut d = self.palm.sd(p);
        for (_, t) in &self.fingers {
            d = d.min(t.sd(p));
        }
        for t in &self.folded {
            d = d.min(t.sd(p));
        }
        if let Some(t) = &self.thumb_fold {
            d = d.min(t.sd(p));
        }
        for t in &self.forearm {
            d = d.min(t.sd(p));
        }
        d
    }

    /// Bounding box of the hand without the forearm, pixels (not clipped).
    pub(crate) fn hand_bbox(&self) -> Bbox {
        self.hand_box
    }

    pub(crate) fn ground_truth(&self, spec: &SceneSpec) -> GroundTruth {
        let (w, h) = spec.effective_size();
        let clip = |v: f32, n: u32| -> u32 {
            let hi = n.saturating_sub(1) as f32;
            // Clamped to [0, hi] before the cast.
            if v.is_nan() {
                0
            } else {
                v.clamp(0.0, hi) as u32
            }
        };
        let b = self.hand_box;
        GroundTruth {
            pose: spec.pose,
            hand_box: [
                clip(libm::floorf(b[0]), w),
                clip(libm::floorf(b[1]), h),
                clip(libm::ceilf(b[2]) - 1.0, w),
                clip(libm::ceilf(b[3]) - 1.0, h),
            ],
            palm_centre: (self.centre.x, self.centre.y),
            palm_radius: self.radius,
            wrist: [
                (self.wrist[0].x, self.wrist[0].y),
                (self.wrist[1].x, self.wrist[1].y),
            ],
            fingertips: self.tips.iter().map(|(f, p)| (*f, p.x, p.y)).collect(),
            left_hand: spec.left_hand,
        }
    }

    /// Paint the hand and forearm (and sleeve) onto `canvas`; accumulate the visible skin's
    /// coverage into `mask` when given. `light_deg` orients the soft shading across the hand.
    pub(crate) fn draw(
        &self,
        canvas: &mut Canvas,
        skin: Rgb,
        hp: &HandParams,
        light_deg: f32,
        texture_seed: u64,
        mut mask: Option<&mut [f32]>,
    ) {
        if self.len.is_nan() || self.len <= 0.5 {
            return;
        }
        let len = self.len;
        let base = skin.f();
        // Palms are lighter and pinker than the back of the hand, markedly so for dark skin.
        let lum = (base[0] * 0.3 + base[1] * 0.59 + base[2] * 0.11) / 255.0;
        let k = 0.08 + 0.25 * (1.0 - lum);
        let pink = [238.0, 180.0, 160.0];
        let palm_c = [
            base[0] + (pink[0] - base[0]) * k,
            base[1] + (pink[1] - base[1]) * k * 0.8,
            base[2] + (pink[2] - base[2]) * k * 0.8,
        ];
        let arm_c = [
            base[0] + (palm_c[0] - base[0]) * 0.4,
            base[1] + (palm_c[1] - base[1]) * 0.4,
            base[2] + (palm_c[2] - base[2]) * 0.4,
        ];
        let ld = light_deg.to_radians();
        let light = v2(libm::cosf(ld), libm::sinf(ld));
        let crease = if hp.crease.is_finite() {
            hp.crease.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let edge_w = 0.04 * len;
        let crease_w = 0.7 + 0.006 * len;
        let shadow_off = 0.03 * len;
        let noise = ValueNoise::new(texture_seed);
        let inv_cell = 1.0 / (0.08 * len);

        let mut bbox = box_union(self.hand_box, self.forearm[0].bbox());
        bbox = box_union(bbox, self.forearm[1].bbox());
        let palm_box = box_grow(self.palm.bbox(), 1.0);
        let f_boxes: Vec<Bbox> = self
            .fingers
            .iter()
            .map(|(_, t)| box_grow(t.bbox(), crease_w * 3.0))
            .collect();
        // Folded parts also shade the palm up to `shadow_off` beyond themselves.
        let fold_boxes: Vec<Bbox> = self
            .folded
            .iter()
            .map(|t| box_grow(t.bbox(), crease_w * 3.0 + shadow_off))
            .collect();
        let line_boxes: Vec<Bbox> = self
            .palm_lines
            .iter()
            .map(|t| box_grow(t.bbox(), crease_w * 3.0))
            .collect();
        let thumb_box = self.thumb_fold.as_ref().map_or(EMPTY_BOX, |t| {
            box_grow(t.bbox(), crease_w * 3.0 + shadow_off)
        });
        let arm_boxes = [
            box_grow(self.forearm[0].bbox(), 1.0),
            box_grow(self.forearm[1].bbox(), 1.0),
        ];
        let (x0, x1, y0, y1) = pixel_range(&bbox, canvas.w, canvas.h);
        let mut fsd: Vec<f32> = alloc::vec![f32::MAX; self.fingers.len()];
        let cw = canvas.w;
        // Tiles of TILE × TILE pixels whose centre is farther from the (exact, 1-Lipschitz)
        // union distance than the tile's half-diagonal cannot be touched: skip them whole.
        const TILE: usize = 8;
        let reach = TILE as f32 * 0.7072 + 1.0;
        let mut ty = y0;
        while ty < y1 {
            let ty1 = (ty + TILE).min(y1);
            let mut tx = x0;
            while tx < x1 {
                let tx1 = (tx + TILE).min(x1);
                let c = v2((tx + tx1) as f32 * 0.5, (ty + ty1) as f32 * 0.5);
                if self.union_sd(c) > reach {
                    tx = tx1;
                    continue;
                }
                for y in ty..ty1 {
                    for x in tx..tx1 {
                        let p = v2(x as f32 + 0.5, y as f32 + 0.5);
                        let mut d = f32::MAX;
                        let mut on_arm = false;
                        if box_contains(&palm_box, p) {
                            d = self.palm.sd(p);
                        }
                        for (i, (_, t)) in self.fingers.iter().enumerate() {
                            fsd[i] = if box_contains(&f_boxes[i], p) {
                                t.sd(p)
                            } else {
                                f32::MAX
                            };
                            d = d.min(fsd[i]);
                        }
                        let mut fold_line = 0.0f32;
                        // Folded fingers and the tucked thumb lie on the palm: a thin edge line
                        // and a soft shadow on the palm on their wrist side.
                        let ps = p.add(self.up.scale(shadow_off));
                        let mut on_fold = false;
                        for (i, t) in self.folded.iter().enumerate() {
                            if box_contains(&fold_boxes[i], p) {
                                let s = t.sd(p);
                                d = d.min(s);
                                on_fold |= s < 0.0;
                                fold_line = fold_line.max(fold_shadow(s, t.sd(ps), crease_w) * 0.4);
                            }
                        }
                        if let Some(t) = self
                            .thumb_fold
                            .as_ref()
                            .filter(|_| box_contains(&thumb_box, p))
                        {
                            let s = t.sd(p);
                            d = d.min(s);
                            on_fold |= s < 0.0;
                            fold_line = fold_line.max(fold_shadow(s, t.sd(ps), crease_w) * 0.6);
                        }
                        // The palm's own creases where nothing lies over it.
                        if !on_fold && d < -crease_w && box_contains(&palm_box, p) {
                            for (l, lb) in self.palm_lines.iter().zip(&line_boxes) {
                                if box_contains(lb, p) {
                                    fold_line = fold_line.max(line(l.sd(p), crease_w) * 0.16);
                                }
                            }
                        }
                        let mut da = f32::MAX;
                        for (i, t) in self.forearm.iter().enumerate() {
                            if box_contains(&arm_boxes[i], p) {
                                da = da.min(t.sd(p));
                            }
                        }
                        if da < d {
                            // The forearm only shows below the palm; where both cover a pixel the
                            // hand's shading wins.
                            on_arm = d > 0.0;
                            d = d.min(da);
                        }
                        let a = coverage(d);
                        if a <= 0.0 {
                            continue;
                        }
                        // Shading: darker towards the silhouette, a soft gradient along the light,
                        // dark creases between touching fingers and around folded ones.
                        let depth = -d;
                        let mut shade = 1.0 - 0.24 * soft_exp_neg(depth / edge_w);
                        let rel = p.sub(self.centre);
                        shade *= 1.0 + 0.12 * (rel.dot(light) / len).clamp(-1.0, 1.0);
                        // Skin is not flat: faint mottling at two scales.
                        shade *= 1.0
                            + 0.07 * noise.at(p.x * inv_cell, p.y * inv_cell)
                            + 0.04
                                * noise.at(p.x * inv_cell * 3.7 + 17.0, p.y * inv_cell * 3.7 + 5.0);
                        let mut cr = fold_line;
                        // Joint creases across the extended fingers.
                        for (i, (f, t)) in self.fingers.iter().enumerate() {
                            if fsd[i] < -0.5 {
                                let u = t.along(p) * t.axis_len();
                                let joints: &[f32] = if *f == Finger::Thumb {
                                    &[0.55]
                                } else {
                                    &[0.45, 0.72]
                                };
                                for &j in joints {
                                    cr = cr.max(
                                        line(u - j * t.axis_len(), crease_w)
                                            * 0.3
                                            * crease.max(0.4),
                                    );
                                }
                            }
                        }
                        for i in 0..fsd.len() {
                            for j in (i + 1)..fsd.len() {
                                let m = fsd[i].max(fsd[j]);
                                if m < crease_w * 3.0 {
                                    cr = cr.max(line(m, crease_w) * crease);
                                }
                            }
                        }
                        shade *= 1.0 - 0.35 * cr;
                        let c = if on_arm { arm_c } else { palm_c };
                        let i3 = (y * cw + x) * 3;
                        if let Some(dst) = canvas.px.get_mut(i3..i3 + 3) {
                            for k in 0..3 {
                                dst[k] += (c[k] * shade - dst[k]) * a;
                            }
                        }
                        if let Some(m) = mask.as_deref_mut() {
                            if let Some(v) = m.get_mut(y * cw + x) {
                                *v = *v + (1.0 - *v) * a;
                            }
                        }
                    }
                }
                tx = tx1;
            }
            ty = ty1;
        }
        if let (Some(s), Some(sl)) = (&self.sleeve, hp.sleeve) {
            let col = sl.colour.f();
            let sb = s.bbox();
            let (x0, x1, y0, y1) = pixel_range(&sb, canvas.w, canvas.h);
            let fold_period = 0.09 * len;
            for y in y0..y1 {
                for x in x0..x1 {
                    let p = v2(x as f32 + 0.5, y as f32 + 0.5);
                    let d = s.sd(p);
                    let a = coverage(d);
                    if a <= 0.0 {
                        continue;
                    }
                    // Cloth: darker edges and soft folds across the sleeve.
                    let t = s.along(p) * libm::sqrtf(s.a.sub(s.b).dot(s.a.sub(s.b)));
                    let folds = 1.0 - 0.08 * (0.5 + 0.5 * libm::sinf(t / fold_period));
                    let shade = (1.0 - 0.3 * soft_exp_neg(-d / (edge_w * 1.5))) * folds;
                    let i3 = (y * cw + x) * 3;
                    if let Some(dst) = canvas.px.get_mut(i3..i3 + 3) {
                        for k in 0..3 {
                            dst[k] += (col[k] * shade - dst[k]) * a;
                        }
                    }
                    if let Some(m) = mask.as_deref_mut() {
                        if let Some(v) = m.get_mut(y * cw + x) {
                            *v *= 1.0 - a;
                        }
                    }
                }
            }
        }
    }
}

/// The shading a folded finger or the tucked thumb adds: a faint line along its edge (`s`
/// is its distance) and a cast shadow where its copy shifted towards the wrist (distance
/// `s_shifted`) covers the palm.
fn fold_shadow(s: f32, s_shifted: f32, w: f32) -> f32 {
    let edge = line(s, 0.5 * w) * 0.35;
    // Outside the shape but inside its copy shifted towards the wrist: the cast shadow.
    let cast = (s + 0.5).clamp(0.0, 1.0) * (0.5 - s_shifted / (2.0 * w)).clamp(0.0, 1.0);
    edge.max(cast * 0.8)
}

/// A dark line of half-width `w` along the zero set of a distance `s`.
fn line(s: f32, w: f32) -> f32 {
    let t = s / w;
    soft_exp_neg(t * t)
}

/// Bounding box of the hand (without forearm) of `pl`, relative to its palm centre.
pub(crate) fn relative_hand_box(pl: &Placement<'_>) -> Bbox {
    let m = HandModel::build(pl, false);
    let b = m.hand_bbox();
    let c = m.centre;
    if b == EMPTY_BOX {
        return circle_box(v2(0.0, 0.0), 0.0);
    }
    [b[0] - c.x, b[1] - c.y, b[2] - c.x, b[3] - c.y]
}
