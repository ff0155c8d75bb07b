//! LINEMOD template matching on colour gradients (Hinterstoisser et al., "Gradient Response
//! Maps for Real-Time Detection of Texture-Less Objects", PAMI 2012), after OpenCV's
//! `linemod` with a final one-pixel refinement.
//!
//! * **Orientations** (`gradient.rs`): the colour image is smoothed (5×5 binomial, as
//!   OpenCV smooths with a 7×7 Gaussian); integer 3×3 Sobel on R, G and B; the channel with
//!   the largest magnitude² decides; the direction, sign ignored, falls in one of 8 bins of
//!   22.5° (fixed-point tangent comparisons, no `atan2`); a pixel keeps an orientation only
//!   if its magnitude exceeds [`LinemodConfig::weak_threshold`] and that orientation holds
//!   5 of the 9 votes of its 3×3 neighbourhood. A pixel's orientation is the bitmask
//!   `1 << bin`.
//! * **Spread**: the OR of the bitmasks over the T×T block starting at each pixel.
//! * **Responses** (`response.rs`): for each of the 8 template orientations, the best
//!   similarity (OpenCV's `SIMILARITY_LUT`: 4 same bin, 3 neighbouring bin, 0 else) of the
//!   orientations in the spread byte, by two 16-entry tables on its nibbles, the larger of
//!   the two (the paper's trick; at level 1 computed by equivalent bit tests, which SSE2
//!   can vectorise without `pshufb` — tested equal for all 256 bytes × 8 orientations).
//! * **Linear memories**: at the coarse level the responses are rearranged into T² rows per
//!   orientation, so that one feature adds one contiguous slice to the scores of all grid
//!   positions (step T) at once, in `u8` lanes the compiler vectorises.
//! * **Coarse to fine**: every template is scored over the whole half-size frame
//!   (level 1, T = 8 by default); the best grid positions of each group are refined on the
//!   full-size frame (level 0, T = 4; responses looked up from the spread image) by
//!   scoring at steps of T around twice the coarse position, then at every pixel around the
//!   best. The spread score has a plateau T pixels wide, so the pixel chosen is the one with
//!   the largest sum of the spread and the unspread orientations' scores: exact to a pixel
//!   on clean views. The similarity reported is the spread score there.
//!
//! Everything is integer arithmetic up to the final percentage, so results are identical on
//! every target.

mod gradient;
mod response;
mod template;

use alloc::vec::Vec;
use core::cmp::Reverse;
use core::ops::Range;

use serde::{Deserialize, Serialize};

use crate::image::plane::Plane;
use crate::image::ImageView;
use gradient::{pyramid, quantised_orientations, spread, GradientScratch, Rgb, SmoothScratch};
use response::{score_grid, LinearMemories, RESPONSE};

pub(crate) use template::bounding_box;
pub use template::extract_template;

/// Matching parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinemodConfig {
    /// A pixel has an orientation only if its unnormalised Sobel magnitude (of the
    /// strongest colour channel; a step of 1 grey level gives 4) exceeds this.
    pub weak_threshold: u32,
    /// Template features need a magnitude above this.
    pub strong_threshold: u32,
    /// Smooth the colour image (5×5 binomial) before taking gradients, as OpenCV does
    /// (with a 7×7 Gaussian): fewer noise orientations.
    pub smooth: bool,
    /// Most features per template at level 0 (full size).
    pub num_features: usize,
    /// Most features per template at level 1 (half size); the coarse search's cost grows
    /// with it.
    pub num_features_coarse: usize,
    /// [`extract_template`] fails with fewer features than this at either level.
    pub min_features: usize,
    /// Spread cell size T per level (level 0, level 1), 1..=16.
    pub spread: [usize; 2],
    /// Coarse candidates need at least this similarity (percent) at level 1.
    pub coarse_threshold: f32,
    /// Matches need at least this similarity (percent) at level 0.
    pub fine_threshold: f32,
    /// Best coarse positions kept per template.
    pub candidates_per_template: usize,
    /// Coarse candidates refined per group (at least `per_group`).
    pub refine_per_group: usize,
    /// Of those, at most this many at about the same place (boxes overlapping by
    /// [`LinemodConfig::overlap_percent`]), so that other places get refined too.
    pub refine_per_place: usize,
    /// Boxes whose intersection over union is at least this percentage are the same place.
    pub overlap_percent: u32,
}

impl Default for LinemodConfig {
    fn default() -> Self {
        LinemodConfig {
            weak_threshold: 30,
            strong_threshold: 60,
            smooth: true,
            num_features: 63,
            num_features_coarse: 63,
            min_features: 8,
            spread: [4, 8],
            coarse_threshold: 80.0,
            fine_threshold: 80.0,
            candidates_per_template: 2,
            refine_per_group: 24,
            refine_per_place: 4,
            overlap_percent: 50,
        }
    }
}

/// One template feature: a strong gradient at (x, y) from the template's top-left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Feature {
    /// Column from the template's left edge (at the feature's pyramid level).
    pub x: u16,
    /// Row from the template's top edge.
    pub y: u16,
    /// Orientation bin 0..8 (22.5° each, sign ignored).
    pub label: u8,
}

/// A template: one view of a part.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Template {
    /// Width of the mask's bounding box at level 0.
    pub width: u16,
    /// Height of the mask's bounding box at level 0.
    pub height: u16,
    /// Features at level 0 (full size) and level 1 (half size, from (⌊x0/2⌋, ⌊y0/2⌋)).
    pub levels: [Vec<Feature>; 2],
}

/// Why a template cannot be extracted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LinemodError {
    /// The mask has no set pixel.
    #[error("the template mask is empty; set the part's pixels to non-zero in the mask")]
    EmptyMask,
    /// Mask and image differ in size.
    #[error(
        "the mask is {mask_width}×{mask_height} but the image is {image_width}×{image_height}; \
         render the mask at the image's size"
    )]
    MaskSizeMismatch {
        /// Mask width.
        mask_width: usize,
        /// Mask height.
        mask_height: usize,
        /// Image width.
        image_width: usize,
        /// Image height.
        image_height: usize,
    },
    /// Too few strong gradients inside the mask.
    #[error(
        "only {found} strong-gradient features at pyramid level {level}, {needed} needed; \
         render the part larger or with more contrast, or lower strong_threshold or min_features"
    )]
    TooFewFeatures {
        /// Pyramid level (0 full size, 1 half size).
        level: usize,
        /// Features found.
        found: usize,
        /// Features needed ([`LinemodConfig::min_features`]).
        needed: usize,
    },
}

/// A found template.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Index of the group in the `groups` given to [`Matcher::match_groups`].
    pub group: usize,
    /// Index of the template in `templates`.
    pub template: usize,
    /// Column of the template's top-left at level 0.
    pub x: i32,
    /// Row of the template's top-left at level 0.
    pub y: i32,
    /// Level-0 similarity, percent: 100 · Σ responses / (4 · features).
    pub similarity: f32,
}

/// A coarse candidate: a template at a level-1 grid position.
#[derive(Debug, Clone, Copy)]
struct Coarse {
    /// Similarity in 1/65 536ths.
    score: u32,
    template: usize,
    /// Top-left at level 1.
    x: i32,
    y: i32,
}

/// A refined candidate.
#[derive(Debug, Clone, Copy)]
struct Refined {
    /// Level-0 spread score in 1/65 536ths.
    score: u32,
    /// Sum of the unspread orientations' responses (the tie-break).
    exact: u32,
    sum: u32,
    template: usize,
    x: i32,
    y: i32,
}

/// The matcher with all its scratch space: after the first frame of a size (and the first
/// [`Matcher::match_groups`] of a template set), nothing is allocated per frame.
#[derive(Debug, Clone, Default)]
pub struct Matcher {
    config: LinemodConfig,
    /// The frame at levels 0 and 1.
    rgb: [Rgb; 2],
    grad: GradientScratch,
    smoothing: SmoothScratch,
    /// Filtered orientations per level.
    ori: [Plane<u8>; 2],
    /// Spread orientations per level.
    spread: [Plane<u8>; 2],
    tmp: Plane<u8>,
    /// Level-1 linear memories.
    memories: LinearMemories,
    acc: Vec<u16>,
    top: Vec<Coarse>,
    candidates: Vec<Coarse>,
    chosen: Vec<Coarse>,
    refined: Vec<Refined>,
    prepared: bool,
}

/// T clamped to 1..=16.
fn cell(t: usize) -> usize {
    t.clamp(1, 16)
}

/// The smallest response sum of `n` features that reaches `percent`.
fn raw_threshold(percent: f32, n: usize) -> u32 {
    let full = (4 * n) as f32;
    libm::ceilf(percent.clamp(0.0, 100.0) * full / 100.0) as u32
}

/// `sum` of `n` features in 1/65 536ths of the full score.
fn normalised(sum: u32, n: usize) -> u32 {
    ((u64::from(sum) << 16) / (4 * n as u64).max(1)) as u32
}

/// The largest feature coordinates (x, y).
fn extent(features: &[Feature]) -> (usize, usize) {
    features.iter().fold((0, 0), |(x, y), f| {
        (x.max(usize::from(f.x)), y.max(usize::from(f.y)))
    })
}

/// Whether boxes (x, y, w, h) overlap by at least `percent` of their union.
fn same_place(a: (i32, i32, i32, i32), b: (i32, i32, i32, i32), percent: u32) -> bool {
    let iw = (a.0 + a.2).min(b.0 + b.2) - a.0.max(b.0);
    let ih = (a.1 + a.3).min(b.1 + b.3) - a.1.max(b.1);
    if iw <= 0 || ih <= 0 {
        return false;
    }
    let inter = i64::from(iw) * i64::from(ih);
    let union = i64::from(a.2) * i64::from(a.3) + i64::from(b.2) * i64::from(b.3) - inter;
    inter * 100 >= i64::from(percent) * union
}

/// The level-0 box of a template at (x, y).
fn bounds(t: &Template, x: i32, y: i32) -> (i32, i32, i32, i32) {
    (x, y, i32::from(t.width), i32::from(t.height))
}

/// Σ responses of `features` at top-left (x, y) of `plane` (spread or unspread
/// orientations), or `None` when a feature falls outside.
fn sum_at(plane: &Plane<u8>, features: &[Feature], x: i32, y: i32) -> Option<u32> {
    sum_within(plane, features, extent(features), x, y)
}

/// [`sum_at`] given the features' [`extent`].
fn sum_within(
    plane: &Plane<u8>,
    features: &[Feature],
    (mx, my): (usize, usize),
    x: i32,
    y: i32,
) -> Option<u32> {
    let (w, h) = (plane.width as i64, plane.height as i64);
    if x < 0 || y < 0 || i64::from(x) + mx as i64 >= w || i64::from(y) + my as i64 >= h {
        return None;
    }
    let base = y as usize * plane.width + x as usize;
    Some(
        features
            .iter()
            .map(|f| {
                let i = base + usize::from(f.y) * plane.width + usize::from(f.x);
                let v = plane.data.get(i).copied().unwrap_or(0);
                u32::from(RESPONSE[usize::from(f.label & 7)][usize::from(v)])
            })
            .sum(),
    )
}

impl Matcher {
    /// A matcher with `config`.
    #[must_use]
    pub fn new(config: LinemodConfig) -> Matcher {
        Matcher {
            config,
            ..Matcher::default()
        }
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &LinemodConfig {
        &self.config
    }

    /// Computes the pyramid, quantised orientations, spread, response maps and linear
    /// memories of `frame` (level-0 responses are looked up from the spread image on use).
    pub fn prepare(&mut self, frame: ImageView<'_>) {
        let [t0, t1] = self.config.spread.map(cell);
        pyramid(
            frame,
            self.config.smooth,
            &mut self.rgb,
            &mut self.smoothing,
        );
        for (level, t) in [(0, t0), (1, t1)] {
            quantised_orientations(
                &self.rgb[level],
                self.config.weak_threshold,
                &mut self.grad,
                &mut self.ori[level],
                None,
            );
            spread(&self.ori[level], t, &mut self.tmp, &mut self.spread[level]);
        }
        self.memories.build(&self.spread[1], t1);
        self.prepared = true;
    }

    /// For each group of templates (`groups[g]` a range into `templates`, e.g. one group
    /// per part), appends to `out` the best `per_group` matches, refined at level 0,
    /// strongest first, at distinct places (boxes overlapping less than
    /// [`LinemodConfig::overlap_percent`]), of coarse candidates above
    /// [`LinemodConfig::coarse_threshold`] whose level-0 similarity reaches
    /// [`LinemodConfig::fine_threshold`]. Ranges outside `templates` are skipped.
    pub fn match_groups(
        &mut self,
        templates: &[Template],
        groups: &[Range<usize>],
        per_group: usize,
        out: &mut Vec<Match>,
    ) {
        if !self.prepared || per_group == 0 {
            return;
        }
        for (group, range) in groups.iter().enumerate() {
            let Some(members) = templates.get(range.clone()) else {
                continue;
            };
            self.candidates.clear();
            for (k, t) in members.iter().enumerate() {
                self.coarse(t, range.start + k);
            }
            self.choose(templates, per_group);
            self.refined.clear();
            for c in &self.chosen {
                let Some(t) = templates.get(c.template) else {
                    continue;
                };
                if let Some(r) = self.refine(t, c) {
                    self.refined.push(r);
                }
            }
            self.refined.sort_unstable_by_key(|r| {
                (Reverse(r.score), Reverse(r.exact), r.template, r.y, r.x)
            });
            let start = out.len();
            for r in &self.refined {
                let Some(t) = templates.get(r.template) else {
                    continue;
                };
                let n = t.levels[0].len();
                let similarity = 100.0 * r.sum as f32 / (4 * n) as f32;
                if out.len() - start >= per_group || similarity < self.config.fine_threshold {
                    break;
                }
                let here = bounds(t, r.x, r.y);
                let taken = out.iter().skip(start).any(|m| {
                    templates.get(m.template).is_some_and(|o| {
                        same_place(here, bounds(o, m.x, m.y), self.config.overlap_percent)
                    })
                });
                if !taken {
                    out.push(Match {
                        group,
                        template: r.template,
                        x: r.x,
                        y: r.y,
                        similarity,
                    });
                }
            }
        }
    }

    /// Level-0 similarity (percent) of `template` with its top-left at (x, y) in the
    /// prepared frame; 0 where a feature falls outside or before [`Matcher::prepare`].
    #[must_use]
    pub fn similarity_at(&self, template: &Template, x: i32, y: i32) -> f32 {
        let features = &template.levels[0];
        if !self.prepared || features.is_empty() {
            return 0.0;
        }
        match sum_at(&self.spread[0], features, x, y) {
            Some(sum) => 100.0 * sum as f32 / (4 * features.len()) as f32,
            None => 0.0,
        }
    }

    /// Scores `t` at every level-1 grid position and adds its best positions above the
    /// coarse threshold to `self.candidates`.
    fn coarse(&mut self, t: &Template, index: usize) {
        let features = &t.levels[1];
        let n = features.len();
        let mem = &self.memories;
        let (gw, gh, tc) = (mem.gw, mem.gh, mem.t);
        let (mx, my) = extent(features);
        if n == 0 || mx / tc >= gw || my / tc >= gh {
            return;
        }
        let (max_gx, max_gy) = (gw - 1 - mx / tc, gh - 1 - my / tc);
        let positions = max_gy * gw + max_gx + 1;
        score_grid(mem, features, positions, &mut self.acc);
        let threshold =
            raw_threshold(self.config.coarse_threshold, n).min(u32::from(u16::MAX)) as u16;
        if self.acc.iter().copied().max().unwrap_or(0) < threshold {
            return;
        }
        let keep = self.config.candidates_per_template.max(1);
        self.top.clear();
        // Blocks of 16 whose (vectorised) maximum misses the threshold are skipped whole.
        let blocks = self.acc.chunks(16).enumerate();
        let above = blocks.filter(|(_, b)| b.iter().copied().max().unwrap_or(0) >= threshold);
        let positions =
            above.flat_map(|(k, b)| b.iter().enumerate().map(move |(i, &s)| (16 * k + i, s)));
        for (j, s) in positions {
            if s < threshold || j % gw > max_gx {
                continue;
            }
            let score = normalised(u32::from(s), n);
            let at = self.top.partition_point(|c| c.score >= score);
            if at < keep {
                let (gx, gy) = ((j % gw) * tc, (j / gw) * tc);
                self.top.insert(
                    at,
                    Coarse {
                        score,
                        template: index,
                        x: gx as i32,
                        y: gy as i32,
                    },
                );
                self.top.truncate(keep);
            }
        }
        self.candidates.extend_from_slice(&self.top);
    }

    /// Picks the candidates to refine: the strongest first, at most
    /// `refine_per_place` at about one place, `refine_per_group` (≥ `per_group`) in all.
    fn choose(&mut self, templates: &[Template], per_group: usize) {
        self.candidates
            .sort_unstable_by_key(|c| (Reverse(c.score), c.template, c.y, c.x));
        self.chosen.clear();
        let most = self.config.refine_per_group.max(per_group);
        let per_place = self.config.refine_per_place.max(1);
        let box_of = |c: &Coarse| {
            templates
                .get(c.template)
                .map(|t| bounds(t, 2 * c.x, 2 * c.y))
        };
        for c in &self.candidates {
            if self.chosen.len() >= most {
                break;
            }
            let Some(here) = box_of(c) else {
                continue;
            };
            let crowd = self
                .chosen
                .iter()
                .filter(|o| {
                    box_of(o).is_some_and(|b| same_place(here, b, self.config.overlap_percent))
                })
                .count();
            if crowd < per_place {
                self.chosen.push(*c);
            }
        }
    }

    /// Refines a coarse candidate at level 0: the level-1 grid cell at (c.x, c.y) holds the
    /// true level-1 position in c.x..c.x + T₁, i.e. level-0 positions 2·c.x − 2 ..
    /// 2·c.x + 2·T₁ + 2 (with slack for odd origins); positions T₀ apart cover that since the
    /// spread score's plateau is T₀ wide; then every pixel around the best.
    fn refine(&self, t: &Template, c: &Coarse) -> Option<Refined> {
        let features = &t.levels[0];
        let n = features.len();
        let [t0, t1] = self.config.spread.map(cell);
        let (spread0, ori0) = (&self.spread[0], &self.ori[0]);
        let (mx, my) = extent(features);
        if n == 0 || mx >= spread0.width || my >= spread0.height {
            return None;
        }
        let (last_x, last_y) = (
            (spread0.width - 1 - mx) as i32,
            (spread0.height - 1 - my) as i32,
        );
        let (t0, t1) = (t0 as i32, t1 as i32);
        let steps = (2 * t1 + 4 + t0 - 1) / t0;
        let (bx, by) = (2 * c.x - 2, 2 * c.y - 2);
        let mut best: Option<(u32, i32, i32)> = None;
        for ky in 0..steps {
            for kx in 0..steps {
                let (x, y) = (
                    (bx + kx * t0).clamp(0, last_x),
                    (by + ky * t0).clamp(0, last_y),
                );
                if let Some(s) = sum_within(spread0, features, (mx, my), x, y) {
                    if best.is_none_or(|b| s > b.0) {
                        best = Some((s, x, y));
                    }
                }
            }
        }
        let (_, ax, ay) = best?;
        let mut fine: Option<(u32, u32, i32, i32)> = None;
        for y in (ay - 1).max(0)..=(ay + t0).min(last_y) {
            for x in (ax - 1).max(0)..=(ax + t0).min(last_x) {
                let Some(s) = sum_within(spread0, features, (mx, my), x, y) else {
                    continue;
                };
                let e = sum_within(ori0, features, (mx, my), x, y).unwrap_or(0);
                if fine.is_none_or(|f| (s + e, s) > (f.0 + f.1, f.0)) {
                    fine = Some((s, e, x, y));
                }
            }
        }
        let (sum, exact, x, y) = fine?;
        Some(Refined {
            score: normalised(sum, n),
            exact,
            sum,
            template: c.template,
            x,
            y,
        })
    }
}
