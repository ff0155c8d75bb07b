//! One skin region analysed as a hand: holes, shape measures, palm, forearm and wrist,
//! finger segments, thumb and θmax. Works in the region's own padded bounding box.

use super::{Candidate, Hand, RecognizerConfig, Segment, Verdict};
use crate::image::components::{ComponentStats, Components, Connectivity};
use crate::image::contour::{closed_length, trace_outer_into};
use crate::image::distance::{deepest_point, distance_transform_into, DistanceScratch};
use crate::image::hull::{convex_hull_into, polygon_area};
use crate::image::Plane;
use alloc::vec::Vec;

const RAD2DEG: f32 = 180.0 / core::f32::consts::PI;

/// Reusable buffers for [`analyse`].
#[derive(Debug, Clone, Default)]
pub(crate) struct HandScratch {
    filled: Plane<u8>,
    dt: DistanceScratch,
    contour: Vec<(i32, i32)>,
    hull_scratch: Vec<(i32, i32)>,
    hull: Vec<(i32, i32)>,
    protrusion: Plane<u8>,
    pcomp: Components,
    prot: Vec<Protrusion>,
    /// Protrusion index + 1 per pixel (0 = none; 255 = index 254 or more).
    plabel: Plane<u8>,
    /// Angles (from the protrusion's direction, degrees) where one finger ends and the
    /// next begins, on the circle that crosses the most fingers.
    cuts: Vec<f32>,
    /// Squared distance field of the filled region, when a palm rule needs it: see
    /// [`filled_field`].
    field: Plane<f32>,
    /// Whether `field` is that of the region now in `filled`.
    field_ready: bool,
    /// Per deep part of the region: its deepest pixel (index, squared depth).
    tops: Vec<(usize, f32)>,
    /// The local maxima of `field` deep enough to be another palm (index, squared depth).
    peaks: Vec<(usize, f32)>,
    /// A second reading of the region, from another palm ([`read_other_palms`]).
    other: Hand,
}

/// The working frame a region lies in.
#[derive(Clone, Copy)]
pub(crate) struct WorkFrame<'a> {
    /// Y, Cb, Cr at the working resolution (its size is the frame's).
    pub(crate) ycc: &'a Plane<[u8; 3]>,
    /// Whether the mask holds only what changed since the empty room, so the shading
    /// inside a region is the hand's (see `RecognizerConfig::finger_valley_contrast`).
    pub(crate) walls_kept_out: bool,
}

/// Summary of one part of the region outside the palm circle.
#[derive(Debug, Clone, Copy, Default)]
struct Protrusion {
    area: u32,
    tip: (f32, f32),
    tip_d2: f32,
    base_sum: (f32, f32),
    base_n: u32,
    /// Its pixels on the frame's edge …
    border_pixels: u32,
    /// … and the sum of that edge's outward normals over them.
    border_normal: (f32, f32),
}

impl Protrusion {
    fn base(&self) -> (f32, f32) {
        let n = self.base_n.max(1) as f32;
        (self.base_sum.0 / n, self.base_sum.1 / n)
    }
}

/// Signed angle from `axis` to `v`, degrees, positive clockwise on screen (y down).
fn angle_from(axis: (f32, f32), v: (f32, f32)) -> f32 {
    let cross = axis.0 * v.1 - axis.1 * v.0;
    let dot = axis.0 * v.0 + axis.1 * v.1;
    libm::atan2f(cross, dot) * RAD2DEG
}

/// `libm::roundf` (halves away from zero), exactly, without its bit twiddling: the circle
/// sampling calls it a few ten thousand times a frame. `v − trunc(v)` is exact in f32.
#[inline]
fn round_half_away(v: f32) -> f32 {
    if v.is_nan() || v.abs() >= 8_388_608.0 {
        return v; // NaN, infinities and |v| ≥ 2²³ (already integers) pass through.
    }
    let t = v as i32 as f32;
    let frac = v - t;
    // Selects, not branches: the fractions are random, a branch would mispredict half
    // the time.
    let up = f32::from(u8::from(frac >= 0.5));
    let down = f32::from(u8::from(frac <= -0.5));
    let r = t + up - down;
    // The sign of v, so −0.3 gives −0.0 as roundf does.
    f32::from_bits((r.to_bits() & 0x7fff_ffff) | (v.to_bits() & 0x8000_0000))
}

/// Where a region leaves the frame below its palm centre `c`: the middle of the longest run
/// of its pixels along one frame edge, among pixels seen from `c` within 100° of straight
/// down (an arm is wider where the frame cuts it than a fingertip that touches the edge).
/// `filled` is the region's plane, at `origin` in a `frame`-sized working frame.
fn widest_exit(
    filled: &Plane<u8>,
    origin: (f32, f32),
    frame: (u32, u32),
    c: (f32, f32),
) -> Option<(f32, f32)> {
    let (pw, ph) = (filled.width as i64, filled.height as i64);
    let (ox, oy) = (origin.0 as i64, origin.1 as i64);
    let (fw, fh) = (i64::from(frame.0), i64::from(frame.1));
    // The plane's lines that lie on a frame edge: (start, step, length).
    let edges = [
        ((-ox, 0), (0, 1), ph),
        ((fw - 1 - ox, 0), (0, 1), ph),
        ((0, -oy), (1, 0), pw),
        ((0, fh - 1 - oy), (1, 0), pw),
    ];
    let mut best: Option<(usize, (f32, f32))> = None;
    for ((x0, y0), (sx, sy), len) in edges {
        if x0 < 0 || y0 < 0 || x0 >= pw || y0 >= ph {
            continue;
        }
        let mut run: Option<(i64, usize)> = None;
        for k in 0..=len {
            let (x, y) = (x0 + sx * k, y0 + sy * k);
            let inside = k < len
                && filled.get(x as isize, y as isize).is_some_and(|v| v != 0)
                && angle_from((0.0, 1.0), (x as f32 - c.0, y as f32 - c.1)).abs() <= 100.0;
            match (inside, run) {
                (true, Some((start, n))) => run = Some((start, n + 1)),
                (true, None) => run = Some((k, 1)),
                (false, Some((start, n))) => {
                    if best.is_none_or(|(m, _)| n > m) {
                        let mid = start as f32 + (n - 1) as f32 * 0.5;
                        best = Some((
                            n,
                            (x0 as f32 + sx as f32 * mid, y0 as f32 + sy as f32 * mid),
                        ));
                    }
                    run = None;
                }
                (false, None) => {}
            }
        }
    }
    best.map(|(_, p)| p)
}

/// Fills `s.field` with the squared distance field of `s.filled`, once per region: both palm
/// rules (away from the arm, near a long protrusion's tip) may need it on the same region.
fn filled_field(s: &mut HandScratch) {
    if !s.field_ready {
        distance_transform_into(&s.filled, &mut s.field, &mut s.dt);
        s.field_ready = true;
    }
}

/// A forearm widens toward the elbow, and where the whole arm is in view its far end, at the
/// frame's edge, may be deeper than the palm. When the deepest point `deepest` lies within
/// `palm_exit_ratio` radii of where the region leaves the frame and the region reaches
/// `palm_reach_ratio` radii from there, the palm is the deepest point of the part of the
/// region at least `palm_plateau` as deep that lies farthest from there. `None`: keep
/// `deepest`.
fn palm_away_from_the_arm(
    s: &mut HandScratch,
    (ox, oy): (f32, f32),
    frame: (u32, u32),
    (deepest, depth2): (usize, f32),
    cfg: &RecognizerConfig,
) -> Option<(usize, f32)> {
    let (pw, ph) = (s.filled.width, s.filled.height);
    // Where the region leaves the frame: the mean of its pixels on the frame's edges, the
    // plane's lines that lie on them (each edge's plane line, if the plane reaches it).
    let (mut sx, mut sy, mut n) = (0.0f32, 0.0f32, 0u32);
    let line = |edge: f32, origin: f32, len: usize| {
        let at = edge - origin;
        (at >= 0.0 && (at as usize) < len).then_some(at as usize)
    };
    let (right, bottom) = (frame.0 as f32 - 1.0, frame.1 as f32 - 1.0);
    let columns = [line(0.0, ox, pw), line(right, ox, pw)]
        .into_iter()
        .flatten()
        .flat_map(|x| (0..ph).map(move |y| (x, y)));
    let rows = [line(0.0, oy, ph), line(bottom, oy, ph)]
        .into_iter()
        .flatten()
        .flat_map(|y| (0..pw).map(move |x| (x, y)));
    for (x, y) in columns.chain(rows) {
        if s.filled.data[y * pw + x] != 0 {
            (sx, sy, n) = (sx + x as f32, sy + y as f32, n + 1);
        }
    }
    if n == 0 {
        return None;
    }
    let exit = (sx / n as f32, sy / n as f32);
    let far2 = |x: f32, y: f32| (x - exit.0) * (x - exit.0) + (y - exit.1) * (y - exit.1);
    let at = |i: usize| far2((i % pw) as f32, (i / pw) as f32);
    // Only an arm reaches far from where it leaves the frame: its hand is at least
    // `palm_reach_ratio` radii away (the farthest corner of the region's box bounds it).
    let corners = [
        (0.0, 0.0),
        (pw as f32, 0.0),
        (0.0, ph as f32),
        (pw as f32, ph as f32),
    ];
    let reach = corners.iter().map(|&(x, y)| far2(x, y)).fold(0.0, f32::max);
    let ratio2 = |k: f32| k * k * depth2;
    if at(deepest) > ratio2(cfg.palm_exit_ratio) || reach < ratio2(cfg.palm_reach_ratio) {
        return None;
    }
    filled_field(s);
    let floor = ratio2(cfg.palm_plateau);
    s.protrusion.reset(pw, ph, 0);
    for (m, &d2) in s.protrusion.data.iter_mut().zip(&s.field.data) {
        *m = u8::from(d2 >= floor);
    }
    s.pcomp.label(&s.protrusion, Connectivity::Eight);
    // Each deep part's deepest pixel (one pass over the runs); then the part whose deepest
    // pixel is farthest from the exit.
    s.tops.clear();
    s.tops.resize(s.pcomp.stats.len(), (0, -1.0));
    for r in &s.pcomp.runs {
        let Some(top) = s.tops.get_mut(r.component as usize) else {
            continue;
        };
        for x in r.x0..r.x1 {
            let i = r.y as usize * pw + x as usize;
            let d2 = s.field.data[i];
            if d2 > top.1 {
                *top = (i, d2);
            }
        }
    }
    let mut best: Option<(usize, f32, f32)> = None;
    for &(i, d2) in s.tops.iter().filter(|t| t.1 >= 0.0) {
        let f = at(i);
        if best.is_none_or(|(_, _, bf)| f > bf) {
            best = Some((i, d2, f));
        }
    }
    best.map(|(i, d2, _)| (i, d2))
}

/// Analyses region `comp` of `comps`; fills `cand`'s measures and verdict and, when the
/// region has a palm, `hand` (working-resolution coordinates).
pub(crate) fn analyse(
    comps: &Components,
    comp: u32,
    work: WorkFrame<'_>,
    cfg: &RecognizerConfig,
    s: &mut HandScratch,
    hand: &mut Hand,
    cand: &mut Candidate,
) {
    cand.component = comp;
    let frame = (work.ycc.width as u32, work.ycc.height as u32);
    let Some(stats) = comps.stats.get(comp as usize).copied() else {
        return;
    };
    let (bw, bh) = (stats.box_width() as usize, stats.box_height() as usize);
    // Plane coordinates = working coordinates − origin; a 1-pixel background ring.
    let (ox, oy) = (stats.x_min as f32 - 1.0, stats.y_min as f32 - 1.0);
    let (pw, ph) = (bw + 2, bh + 2);
    s.filled.reset(pw, ph, 0);
    s.field_ready = false;
    for r in comps.runs.iter().filter(|r| r.component == comp) {
        let y = (r.y - stats.y_min + 1) as usize;
        let x0 = (r.x0 - stats.x_min + 1) as usize;
        let x1 = (r.x1 - stats.x_min + 1) as usize;
        if let Some(row) = s.filled.data.get_mut(y * pw + x0..y * pw + x1) {
            row.fill(1);
        }
    }

    // Holes: background not reachable from the ring. Fill them (a highlight on the palm must
    // not move the palm centre) and count them (faces have eyes). The background is
    // labelled 4-connected (the dual of the region's 8-connectivity); the ring is one
    // background component, the first run's, and every other one is a hole.
    s.protrusion.reset(pw, ph, 0);
    for (b, &v) in s.protrusion.data.iter_mut().zip(&s.filled.data) {
        *b = u8::from(v == 0);
    }
    s.pcomp.label(&s.protrusion, Connectivity::Four);
    let outside = s.pcomp.runs.first().map_or(0, |r| r.component);
    let mut holes = 0u32;
    for r in s.pcomp.runs.iter().filter(|r| r.component != outside) {
        let (y, x0, x1) = (r.y as usize, r.x0 as usize, r.x1 as usize);
        if let Some(row) = s.filled.data.get_mut(y * pw + x0..y * pw + x1) {
            row.fill(1);
            holes += r.x1 - r.x0;
        }
    }
    let area = stats.area as f32;
    let filled_area = area + holes as f32;
    cand.hole_fraction = holes as f32 / filled_area.max(1.0);

    // Shape measures of the paper.
    trace_outer_into(&s.filled, &mut s.contour, 4 * (pw + ph) * 4);
    let perimeter = closed_length(&s.contour).max(1.0);
    convex_hull_into(&s.contour, &mut s.hull_scratch, &mut s.hull);
    // Pixel-centre polygons miss half a pixel all round: add it back (Pick's theorem).
    let hull_area = polygon_area(&s.hull) + closed_length(&s.hull) * 0.5 + 1.0;
    cand.solidity = (filled_area / hull_area).min(1.0);
    cand.circularity =
        (4.0 * core::f32::consts::PI * filled_area / (perimeter * perimeter)).min(1.0);
    cand.extent = area / (bw * bh) as f32;
    let shape = &cfg.shape;
    let shape_evidence = (shape.solidity.evidence(cand.solidity)
        + shape.circularity.evidence(cand.circularity)
        + shape.extent.evidence(cand.extent))
        / 3.0;

    // Palm: the deepest point of the filled region. Ties go to the first in raster order.
    let (mut deepest, mut depth2) = deepest_point(&s.filled, &mut s.dt);
    if cfg.palm_plateau > 0.0 {
        if let Some(p) = palm_away_from_the_arm(s, (ox, oy), frame, (deepest, depth2), cfg) {
            (deepest, depth2) = p;
        }
    }
    let region = Region {
        work,
        origin: (ox, oy),
        frame,
        shape_evidence,
    };
    read_from_palm(s, region, (deepest, depth2), true, cfg, hand, cand);
    // Only against the empty room: there the region is the operator (a hand merged with
    // its own face or chest); without it, a region's other deep parts are mostly walls.
    if work.walls_kept_out && cfg.other_palms.max_tried > 0 && hand.segments.len() <= 1 {
        read_other_palms(s, region, (deepest, depth2), cfg, hand, cand);
    }
}

/// The region `analyse` reads: the working frame, where the region's plane lies in it,
/// the frame's size and the region's shape evidence (the paper's three measures).
#[derive(Clone, Copy)]
struct Region<'a> {
    work: WorkFrame<'a>,
    origin: (f32, f32),
    frame: (u32, u32),
    shape_evidence: f32,
}

/// Reads the region again from its other deep parts (see
/// [`crate::recognizer::OtherPalmsConfig`]): the local maxima of its distance field at least
/// `min_depth_ratio` as deep as the `first` palm, whose inscribed circles overlap neither
/// its circle nor a deeper one's, the deepest `max_tried` of them. A reading that shows at
/// least two fingers by the mask alone, with a forearm, replaces `hand` and `cand` (the
/// most fingers, then the deepest).
fn read_other_palms(
    s: &mut HandScratch,
    region: Region<'_>,
    first: (usize, f32),
    cfg: &RecognizerConfig,
    hand: &mut Hand,
    cand: &mut Candidate,
) {
    const MOST: usize = 16;
    let op = cfg.other_palms;
    filled_field(s);
    let (pw, ph) = (s.filled.width, s.filled.height);
    let floor = op.min_depth_ratio * op.min_depth_ratio * first.1;
    s.peaks.clear();
    let f = &s.field.data;
    // The plane has a ring of background: every region pixel has its 8 neighbours.
    for y in 1..ph.saturating_sub(1) {
        for x in 1..pw.saturating_sub(1) {
            let i = y * pw + x;
            let d = f[i];
            if d < floor || d <= 0.0 {
                continue;
            }
            let around = [
                i - pw - 1,
                i - pw,
                i - pw + 1,
                i - 1,
                i + 1,
                i + pw - 1,
                i + pw,
                i + pw + 1,
            ];
            if around.iter().all(|&j| f.get(j).is_none_or(|&e| e <= d)) {
                s.peaks.push((i, d));
            }
        }
    }
    // Deepest first; ties in raster order, so every target agrees.
    s.peaks
        .sort_unstable_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut kept = [(0usize, 0.0f32); MOST];
    kept[0] = first;
    let mut n = 1;
    let wanted = (op.max_tried as usize).min(MOST - 1) + 1;
    let at = |i: usize| ((i % pw) as f32, (i / pw) as f32);
    for &(i, d) in &s.peaks {
        if n >= wanted {
            break;
        }
        let (x, y) = at(i);
        let r = libm::sqrtf(d);
        let clear = kept[..n].iter().all(|&(j, e)| {
            let (u, v) = at(j);
            let reach = r + libm::sqrtf(e);
            (x - u) * (x - u) + (y - v) * (y - v) > reach * reach
        });
        if clear {
            kept[n] = (i, d);
            n += 1;
        }
    }
    let mut other = core::mem::take(&mut s.other);
    let mut best_seen = 1;
    for &palm in &kept[1..n] {
        let mut reading = *cand;
        let seen = read_from_palm(s, region, palm, false, cfg, &mut other, &mut reading);
        // From a wrist or a chest, the hand and the face are "fingers" many palms long.
        let max_len = cfg.finger_max_length_ratio * other.palm_radius;
        let finger_sized = max_len <= 0.0 || other.segments.iter().all(|g| g.length <= max_len);
        if seen > best_seen && reading.forearm && finger_sized {
            best_seen = seen;
            core::mem::swap(hand, &mut other);
            *cand = reading;
        }
    }
    s.other = other;
}

/// Reads the region in `s.filled` as a hand whose palm is centred on plane pixel `deepest`
/// (squared depth `depth2`): fingers, thumb, θmax, box and score into `hand` and `cand`.
/// Returns how many of its fingers the mask alone shows (not those the shading split).
/// With `look_again`, a "finger" too long to be one moves the palm to its tip first.
fn read_from_palm(
    s: &mut HandScratch,
    region: Region<'_>,
    (mut deepest, mut depth2): (usize, f32),
    look_again: bool,
    cfg: &RecognizerConfig,
    hand: &mut Hand,
    cand: &mut Candidate,
) -> usize {
    let Region {
        work,
        origin: (ox, oy),
        frame,
        shape_evidence,
    } = region;
    let (pw, ph) = (s.filled.width, s.filled.height);
    // A finger is a few palm radii long at most: a "finger" far longer is the hand at the
    // end of an arm whose far part (an upper arm, wider than the wrist) was deeper than the
    // palm. The palm is then sought once more, near that protrusion's tip.
    let mut second_look = look_again && cfg.finger_max_length_ratio > 0.0;
    let (r, cx, cy, rho, forearm) = loop {
        let r = libm::sqrtf(depth2);
        if r < 2.0 {
            cand.verdict = Verdict::NoPalm;
            return 0;
        }
        let (cx, cy) = ((deepest % pw) as f32, (deepest / pw) as f32);
        let rho = cfg.palm_circle_ratio * r;
        let rho2 = rho * rho;

        // Protrusions: the region outside the palm circle.
        s.protrusion.reset(pw, ph, 0);
        let (fw, fh) = (frame.0 as f32, frame.1 as f32);
        // The outward normal of the frame's edge at a pixel on it (the sum of two at a
        // corner), or `None` inside.
        let outward = |v: f32, last: f32| f32::from(i8::from(v >= last) - i8::from(v <= 0.0));
        let on_border = |x: f32, y: f32| {
            let (nx, ny) = (outward(x + ox, fw - 1.0), outward(y + oy, fh - 1.0));
            (nx != 0.0 || ny != 0.0).then_some((nx, ny))
        };
        for y in 0..ph {
            for x in 0..pw {
                let i = y * pw + x;
                let (dx, dy) = (x as f32 - cx, y as f32 - cy);
                if s.filled.data[i] != 0 && dx * dx + dy * dy > rho2 {
                    s.protrusion.data[i] = 1;
                }
            }
        }
        s.pcomp.label(&s.protrusion, Connectivity::Eight);
        s.plabel.reset(pw, ph, 0);
        for run in &s.pcomp.runs {
            let v = (run.component + 1).min(255) as u8;
            let y = run.y as usize;
            if let Some(row) = s
                .plabel
                .data
                .get_mut(y * pw + run.x0 as usize..y * pw + run.x1 as usize)
            {
                row.fill(v);
            }
        }
        s.prot.clear();
        s.prot.resize(s.pcomp.stats.len(), Protrusion::default());
        let band2 = (rho + 1.5) * (rho + 1.5);
        for run in &s.pcomp.runs {
            let Some(p) = s.prot.get_mut(run.component as usize) else {
                continue;
            };
            let y = run.y as f32;
            for x in run.x0..run.x1 {
                let xf = x as f32;
                let (dx, dy) = (xf - cx, y - cy);
                let d2 = dx * dx + dy * dy;
                p.area += 1;
                if d2 > p.tip_d2 {
                    p.tip_d2 = d2;
                    p.tip = (xf, y);
                }
                if d2 <= band2 {
                    p.base_sum.0 += xf;
                    p.base_sum.1 += y;
                    p.base_n += 1;
                }
                if let Some((nx, ny)) = on_border(xf, y) {
                    p.border_pixels += 1;
                    p.border_normal.0 += nx;
                    p.border_normal.1 += ny;
                }
            }
        }

        // Forearm: a wide protrusion pointing down-ish that is long or leaves the frame; failing
        // that, a wide stub below the palm (a sleeve hides the rest of the arm). A stub is
        // judged by where it leaves the palm circle: only a crescent of it lies outside, so
        // its area over its length says little. `base_n` counts the pixels of a band 1.5 px
        // wide there.
        let wide_and_down = |p: &Protrusion, stub: bool| {
            let len = libm::sqrtf(p.tip_d2) - rho;
            let width = p.area as f32 / len.max(1.0);
            let b = p.base();
            let tilt = angle_from((0.0, 1.0), (b.0 - cx, b.1 - cy)).abs();
            let chord = p.base_n as f32 / 1.5;
            let wide = width >= cfg.forearm_min_width_ratio * r
                || (stub
                    && chord >= cfg.forearm_stub_min_base_ratio * r
                    && tilt <= cfg.forearm_stub_max_tilt_deg);
            (wide && tilt <= 100.0).then_some(len)
        };
        let largest = |long_only: bool| {
            let mut best: Option<usize> = None;
            for (i, p) in s.prot.iter().enumerate() {
                let Some(len) = wide_and_down(p, !long_only) else {
                    continue;
                };
                if long_only && !(p.border_pixels > 0 || len >= r) {
                    continue;
                }
                if best
                    .and_then(|j| s.prot.get(j))
                    .is_none_or(|q| p.area > q.area)
                {
                    best = Some(i);
                }
            }
            best
        };
        let forearm = largest(true).or_else(|| largest(false));
        if core::mem::take(&mut second_look) {
            if let Some(p) = palm_near_a_long_finger(s, forearm, (cx, cy), (rho, r), cfg) {
                (deepest, depth2) = p;
                continue;
            }
        }
        break (r, cx, cy, rho, forearm);
    };
    // A thumb spread low beside the palm can join the forearm outside the palm circle (the
    // palm's corner links them): split it off, so it is a finger and not a bend of the arm.
    let lobe = forearm.and_then(|i| finger_off_the_arm(s, i, (cx, cy), (rho, r), cfg));
    // The hand's up direction: from the forearm's base to the palm centre; without one,
    // from where the region leaves the frame below the palm (the arm cut by the frame
    // inside the palm circle); else image up.
    let arm_end = match (forearm.and_then(|i| s.prot.get(i)), &lobe) {
        (Some(_), Some(l)) => Some(l.arm_base),
        (Some(p), None) => Some(p.base()),
        (None, _) => widest_exit(&s.filled, (ox, oy), frame, (cx, cy)),
    };
    let axis = arm_end
        .and_then(|(bx, by)| {
            let (vx, vy) = (cx - bx, cy - by);
            let n = libm::sqrtf(vx * vx + vy * vy);
            (n > 1e-3).then(|| (vx / n, vy / n))
        })
        .unwrap_or((0.0, -1.0));
    let perp = (-axis.1, axis.0);

    // Fingers.
    // Fingers that only the shading told apart: not evidence that this is a hand (a
    // textured wall's patches would be fingers), though they are read as fingers.
    let mut told_by_shading = 0usize;
    // The longest protrusion too short to be a finger that could be a foreshortened thumb.
    let mut short_thumb: Option<Segment> = None;
    // The shading splits touching fingers only of a hand that the mask alone already shows
    // two fingers of: a face or an arm read as one finger stays one (a phantom RA stays a
    // rank, which the material phase refuses, rather than a material, which it accepts).
    let can_shade = work.walls_kept_out && cfg.finger_valley_contrast > 0.0;
    for shading in [false, true] {
        if shading && !(can_shade && hand.segments.len() >= 2) {
            break;
        }
        hand.segments.clear();
        told_by_shading = 0;
        short_thumb = None;
        for (i, p) in s.prot.iter().enumerate() {
            if Some(i) == forearm {
                continue;
            }
            let len = libm::sqrtf(p.tip_d2) - rho;
            let (tx, ty) = (p.tip.0 - cx, p.tip.1 - cy);
            let b = p.base();
            let width = p.area as f32 / len.max(1.0);
            if len < cfg.finger_min_length_ratio * r {
                let st = &cfg.short_thumb;
                let angle = angle_from(axis, (tx, ty));
                let base_along = ((b.0 - cx) * axis.0 + (b.1 - cy) * axis.1) / r;
                let stub = len >= st.min_length_ratio * r
                    && st.min_length_ratio > 0.0
                    && (st.min_angle_deg..=st.max_angle_deg).contains(&angle.abs())
                    && (st.min_base_ratio..=cfg.thumb_max_base_ratio).contains(&base_along)
                    && width <= st.max_width_ratio * r;
                if stub && short_thumb.is_none_or(|t: Segment| len > t.length) {
                    short_thumb = Some(Segment {
                        tip: [p.tip.0, p.tip.1],
                        base: [b.0, b.1],
                        angle_deg: angle,
                        length: len,
                        width,
                        thumb: false,
                        group: 1,
                    });
                }
                continue;
            }
            // Below the wrist line: part of the arm, not a finger, unless a spread thumb.
            if tx * axis.0 + ty * axis.1 < -cfg.finger_min_tip_ratio * r {
                let st = &cfg.spread_thumb;
                let base_along = (b.0 - cx) * axis.0 + (b.1 - cy) * axis.1;
                let thumb_like = base_along >= -st.max_base_drop_ratio * r
                    && width <= st.max_width_ratio * r
                    && len >= st.min_length_ratio * r
                    && angle_from(axis, (tx, ty)).abs() <= st.max_angle_deg;
                if !thumb_like {
                    continue;
                }
            }
            let tip_d = libm::sqrtf(p.tip_d2);
            let dir = (tx / tip_d.max(1e-3), ty / tip_d.max(1e-3));
            let label = (i + 1).min(255) as u8;
            let sweep = s
                .pcomp
                .stats
                .get(i)
                .map_or(FULL_SWEEP, |st| angular_extent(st, (cx, cy), dir));
            let target = Target {
                plabel: &s.plabel,
                label,
                shade: shading.then_some(Shade {
                    ycc: work.ycc,
                    origin: (ox as isize, oy as isize),
                    min_contrast: cfg.finger_valley_contrast,
                }),
            };
            let Crossings {
                fingers: count,
                radius: at,
                by_shading,
            } = finger_crossings(
                target,
                (cx, cy),
                Bearing { dir, sweep },
                (rho, tip_d),
                RunWidths {
                    finger: cfg.finger_width_ratio * r,
                    crack_span: cfg.finger_crack_max_span_ratio * r,
                    min_pair: cfg.finger_pair_min_run_ratio * r,
                    max_pair: cfg.finger_pair_max_run_ratio * r,
                },
                &mut s.cuts,
            );
            told_by_shading += usize::from(by_shading);
            // Far thinner than a finger, on the whole (its area over its length) or all
            // along its length (no run on the counting circles): the mask leaking along an
            // edge (a sleeve's, a shirt's, a door's) beside the hand.
            if count == 0 || (count <= 1 && width < cfg.finger_min_width_ratio * r) {
                continue;
            }
            // Lying along an edge of the frame ahead of the palm: the region goes on beyond
            // the frame there, so this is the part of it beside the palm that the frame cut
            // off, not a finger. Along the edge behind the palm, where the arm leaves the
            // frame, it is a thumb spread beside the wrist.
            let max_border = cfg.finger_max_border_ratio;
            let ahead = p.border_normal.0 * axis.0 + p.border_normal.1 * axis.1 > 0.0;
            if count <= 1
                && max_border > 0.0
                && ahead
                && p.border_pixels as f32 > max_border * width
            {
                continue;
            }
            if count <= 1 {
                hand.segments.push(Segment {
                    tip: [p.tip.0, p.tip.1],
                    base: [b.0, b.1],
                    angle_deg: angle_from(axis, (tx, ty)),
                    length: len,
                    width,
                    thumb: false,
                    group: 1,
                });
                continue;
            }
            // Several fingers in one protrusion (joined below the circle, or touching): the
            // cuts split it into angular sectors; each sector's farthest pixel beyond the
            // counting circle is a fingertip.
            let group = count;
            let inner2 = at * at;
            let first = hand.segments.len();
            for _ in 0..group {
                hand.segments.push(Segment {
                    base: [b.0, b.1],
                    width: width / f32::from(group),
                    group,
                    ..Segment::default()
                });
            }
            let mut far = [0.0f32; 5];
            for run in s.pcomp.runs.iter().filter(|q| q.component as usize == i) {
                for x in run.x0..run.x1 {
                    let (dx, dy) = (x as f32 - cx, run.y as f32 - cy);
                    let d2 = dx * dx + dy * dy;
                    if d2 < inner2 {
                        continue;
                    }
                    let a = angle_from(dir, (dx, dy));
                    let k = s.cuts.iter().filter(|&&c| a > c).count();
                    if let (Some(f), Some(seg)) = (far.get_mut(k), hand.segments.get_mut(first + k))
                    {
                        if d2 > *f {
                            *f = d2;
                            seg.tip = [x as f32, run.y as f32];
                            seg.angle_deg = angle_from(axis, (dx, dy));
                            seg.length = libm::sqrtf(d2) - rho;
                        }
                    }
                }
            }
            // A sector that found no pixel (cannot normally happen) is dropped.
            let mut k = first;
            while k < hand.segments.len() {
                if hand.segments[k].length <= 0.0 {
                    hand.segments.remove(k);
                } else {
                    k += 1;
                }
            }
        }
    }
    if let Some(l) = &lobe {
        let (tx, ty) = (l.tip.0 - cx, l.tip.1 - cy);
        if tx * axis.0 + ty * axis.1 >= -cfg.finger_min_tip_ratio * r {
            hand.segments.push(Segment {
                tip: [l.tip.0, l.tip.1],
                base: [l.base.0, l.base.1],
                angle_deg: angle_from(axis, (tx, ty)),
                length: l.length,
                width: l.width,
                thumb: false,
                group: 1,
            });
        }
    }
    hand.segments
        .sort_unstable_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
    hand.segments.truncate(6);

    mark_thumb(hand, (cx, cy), axis, r, cfg);
    // Four segments and none the thumb: 4 (I M R L) or 9 (T I M R) with its thumb held up.
    if !hand.thumb && hand.segments.len() == 4 {
        mark_apart_thumb(hand, cfg);
    }
    // A thumb too short to be counted as a finger, spread at the side of a hand that shows
    // three or four fingers and no thumb: the thumb of 9 or 5 foreshortened.
    if let (Some(stub), false, 3..=4) = (short_thumb, hand.thumb, hand.segments.len()) {
        let (lo, hi) = match (hand.segments.first(), hand.segments.last()) {
            (Some(a), Some(b)) => (a.angle_deg, b.angle_deg),
            _ => (0.0, 0.0),
        };
        let gap = cfg.thumb_min_gap_deg;
        // Beyond either end of the fingers, so it goes first or last in angle order.
        let at = if stub.angle_deg <= lo - gap {
            Some(0)
        } else {
            (stub.angle_deg >= hi + gap).then_some(hand.segments.len())
        };
        if let Some(at) = at {
            hand.segments.insert(at, stub);
            mark_thumb(hand, (cx, cy), axis, r, cfg);
            if !hand.thumb {
                // Not a thumb after all: drop it again.
                hand.segments.remove(at);
                mark_thumb(hand, (cx, cy), axis, r, cfg);
            }
        }
    }

    // Hand box without the forearm, wrist line, contour for the overlay.
    let mut bx = (usize::MAX, usize::MAX, 0usize, 0usize);
    if let Some(fi) = forearm {
        for run in s.pcomp.runs.iter().filter(|q| q.component as usize == fi) {
            let y = run.y as usize;
            for x in run.x0 as usize..run.x1 as usize {
                if lobe.is_none_or(|l| !l.holds((cx, cy), (x as f32, y as f32))) {
                    s.protrusion.data[y * pw + x] = 2;
                }
            }
        }
    }
    for y in 0..ph {
        for x in 0..pw {
            let i = y * pw + x;
            if s.filled.data[i] != 0 && s.protrusion.data[i] != 2 {
                bx = (bx.0.min(x), bx.1.min(y), bx.2.max(x), bx.3.max(y));
            }
        }
    }
    let to_work = |x: f32, y: f32| [x + ox, y + oy];
    let clampu = |v: f32| v.max(0.0) as u32;
    hand.bbox = [
        clampu(bx.0 as f32 + ox),
        clampu(bx.1 as f32 + oy),
        clampu(bx.2 as f32 + ox),
        clampu(bx.3 as f32 + oy),
    ];
    hand.palm_centre = to_work(cx, cy);
    hand.palm_radius = r;
    hand.circle_radius = rho;
    hand.axis_deg = angle_from((0.0, -1.0), axis);
    hand.forearm = forearm.is_some();
    let (wx, wy) = (cx - axis.0 * r, cy - axis.1 * r);
    hand.wrist = [
        to_work(wx - perp.0 * r, wy - perp.1 * r),
        to_work(wx + perp.0 * r, wy + perp.1 * r),
    ];
    for seg in hand.segments.iter_mut() {
        seg.tip = to_work(seg.tip[0], seg.tip[1]);
        seg.base = to_work(seg.base[0], seg.base[1]);
    }
    hand.contour.clear();
    let step = s.contour.len().div_ceil(256).max(1);
    for &(x, y) in s.contour.iter().step_by(step) {
        hand.contour.push(to_work(x as f32, y as f32));
    }

    // Evidence of being the operator's hand.
    let n = hand.segments.len();
    cand.fingers = n as u8;
    cand.forearm = forearm.is_some();
    let fist_evidence = 0.35;
    let seen = n.saturating_sub(told_by_shading).max(n.min(1));
    let finger_evidence = match seen {
        // Extended fingers leave deep valleys between them and the palm: on a nearly convex
        // region (a box, a wall patch, a face) the "fingers" are corners.
        1..=5 if cand.solidity >= cfg.convex_solidity => fist_evidence,
        1..=5 => 1.0,
        0 => fist_evidence,
        _ => 0.0,
    };
    let hole_penalty = 3.0 * (cand.hole_fraction - 0.01).max(0.0);
    cand.score =
        finger_evidence + cfg.shape_weight * shape_evidence + if cand.forearm { 0.3 } else { 0.0 }
            - hole_penalty;
    if n == 0 && cand.solidity > 0.85 && cand.hole_fraction > 0.015 {
        cand.verdict = Verdict::FaceLike;
        cand.score -= 1.0;
    } else {
        cand.verdict = Verdict::Dropped;
    }
    seen
}

/// θmax of `hand`'s segments (sorted by angle) and its thumb: the end segment that leaves
/// the palm (centre `c`, radius `r`, `axis` up the hand) low and at the side, apart from
/// the others; a lone short or leaning one (a thumbs-up); or one of five.
fn mark_thumb(
    hand: &mut Hand,
    (cx, cy): (f32, f32),
    axis: (f32, f32),
    r: f32,
    cfg: &RecognizerConfig,
) {
    for seg in hand.segments.iter_mut() {
        seg.thumb = false;
    }
    let n = hand.segments.len();
    hand.theta_max_deg = match (hand.segments.first(), hand.segments.last()) {
        (Some(a), Some(b)) if n >= 2 => {
            (b.angle_deg - a.angle_deg).min(360.0 - (b.angle_deg - a.angle_deg))
        }
        _ => 0.0,
    };
    hand.thumb = false;
    if n >= 1 {
        let gap = |i: usize, j: usize| -> f32 {
            match (hand.segments.get(i), hand.segments.get(j)) {
                (Some(a), Some(b)) => (a.angle_deg - b.angle_deg).abs(),
                _ => 0.0,
            }
        };
        let ends = [
            (0usize, gap(0, 1)),
            (n - 1, if n >= 2 { gap(n - 1, n - 2) } else { 0.0 }),
        ];
        let mut best: Option<(usize, f32)> = None;
        for &(i, g) in ends.iter().take(if n == 1 { 1 } else { 2 }) {
            let seg = &hand.segments[i];
            let a = seg.angle_deg.abs();
            // The thumb leaves the palm low, beside the palm centre; fingers leave above it.
            let base = ((seg.base[0] - cx) * axis.0 + (seg.base[1] - cy) * axis.1) / r;
            let low = base <= cfg.thumb_max_base_ratio;
            let lateral = a >= cfg.thumb_min_angle_deg;
            let separated = n == 1 || g >= cfg.thumb_min_gap_deg;
            // A thumbs-up has its thumb on top of the fist: short and leaning, unlike a
            // raised index, which is long and nearly along the axis.
            let tip = ((seg.tip[0] - cx) * axis.0 + (seg.tip[1] - cy) * axis.1) / r;
            let thumbs_up = n == 1
                && ((seg.length <= cfg.single_thumb_max_length_ratio * r
                    && a >= cfg.single_thumb_min_angle_deg)
                    || tip <= cfg.single_thumb_max_tip_ratio);
            let score = (a - cfg.thumb_min_angle_deg)
                + (g - cfg.thumb_min_gap_deg)
                + 40.0 * (cfg.thumb_max_base_ratio - base);
            let thumb = (lateral && separated && low) || thumbs_up || n == 5;
            if thumb && best.is_none_or(|(_, s)| score > s) {
                best = Some((i, score));
            }
        }
        if let Some((i, _)) = best {
            hand.segments[i].thumb = true;
            hand.thumb = true;
        }
    }
}

/// Marks as the thumb an end segment of `hand` (segments sorted by angle) that is short
/// beside the others and set well apart from them ([`crate::recognizer::ApartThumbConfig`]).
fn mark_apart_thumb(hand: &mut Hand, cfg: &RecognizerConfig) {
    let at = &cfg.apart_thumb;
    let n = hand.segments.len();
    if n < 3 || at.max_length_ratio <= 0.0 {
        return;
    }
    // (end, its gap to its neighbour, the widest gap between the other segments, the
    // longest other segment)
    let mut ends = [(0usize, 0.0f32, 0.0f32, 0.0f32); 2];
    {
        let segs = &hand.segments;
        let gap = |i: usize| match (segs.get(i), segs.get(i + 1)) {
            (Some(a), Some(b)) => b.angle_deg - a.angle_deg,
            _ => 0.0,
        };
        let longest_but = |end: usize| {
            segs.iter()
                .enumerate()
                .filter(|&(i, _)| i != end)
                .map(|(_, s)| s.length)
                .fold(0.0f32, f32::max)
        };
        let widest = |r: core::ops::Range<usize>| r.map(gap).fold(0.0f32, f32::max);
        ends[0] = (0, gap(0), widest(1..n - 1), longest_but(0));
        ends[1] = (n - 1, gap(n - 2), widest(0..n - 2), longest_but(n - 1));
    }
    for (end, apart, widest, longest) in ends {
        let Some(seg) = hand.segments.get_mut(end) else {
            continue;
        };
        if seg.length <= at.max_length_ratio * longest
            && apart >= cfg.thumb_min_gap_deg
            && apart >= at.min_gap_ratio * widest
        {
            seg.thumb = true;
            hand.thumb = true;
            return;
        }
    }
}

/// The palm of a hand found as one long protrusion (see `finger_max_length_ratio`): the
/// deepest pixel of the region no farther from the protrusion's tip than
/// `palm_tip_reach_ratio` × its own depth (a palm centre is about 3 of its radii from the
/// farthest fingertip; the arm's pixels, however deep, are many of their depths away), and
/// at least `palm_tip_min_depth` × the first palm's radius deep. `None` when no protrusion
/// other than the forearm is that long, no pixel qualifies, or it is the palm already.
fn palm_near_a_long_finger(
    s: &mut HandScratch,
    forearm: Option<usize>,
    c: (f32, f32),
    (rho, r): (f32, f32),
    cfg: &RecognizerConfig,
) -> Option<(usize, f32)> {
    let longest = s
        .prot
        .iter()
        .enumerate()
        .filter(|&(i, _)| Some(i) != forearm)
        .map(|(_, p)| p)
        .max_by(|a, b| a.tip_d2.total_cmp(&b.tip_d2))?;
    if libm::sqrtf(longest.tip_d2) - rho <= cfg.finger_max_length_ratio * r {
        return None;
    }
    let tip = longest.tip;
    let pw = s.filled.width;
    filled_field(s);
    let k2 = cfg.palm_tip_reach_ratio * cfg.palm_tip_reach_ratio;
    let mut best: Option<(usize, f32)> = None;
    for (i, &d2) in s.field.data.iter().enumerate() {
        if d2 <= best.map_or(0.0, |b| b.1) {
            continue;
        }
        let (dx, dy) = ((i % pw) as f32 - tip.0, (i / pw) as f32 - tip.1);
        if dx * dx + dy * dy <= k2 * d2 {
            best = Some((i, d2));
        }
    }
    let (i, d2) =
        best.filter(|b| b.1 >= cfg.palm_tip_min_depth * cfg.palm_tip_min_depth * r * r)?;
    let (x, y) = ((i % pw) as f32, (i / pw) as f32);
    // The same palm (or next to it): nothing to look at again.
    ((x - c.0) * (x - c.0) + (y - c.1) * (y - c.1) > r * r).then_some((i, d2))
}

/// A finger found joined to the forearm's protrusion, and the arm without it.
#[derive(Debug, Clone, Copy)]
struct ArmLobe {
    tip: (f32, f32),
    base: (f32, f32),
    length: f32,
    width: f32,
    /// Unit vector from the palm centre to the arm's base: the zero of `sector`.
    dir: (f32, f32),
    /// The sector it was cut from, degrees from `dir` (low, high).
    sector: (f32, f32),
    /// Where the arm without the lobe leaves the palm circle.
    arm_base: (f32, f32),
}

impl ArmLobe {
    fn holds(&self, c: (f32, f32), p: (f32, f32)) -> bool {
        let a = angle_from(self.dir, (p.0 - c.0, p.1 - c.1));
        a >= self.sector.0 && a <= self.sector.1
    }
}

/// A finger (in practice the thumb, spread low beside a folded index) joined to the
/// forearm's protrusion outside the palm circle. Circles a little beyond the palm circle
/// cross the arm once, widely; a finger joined to it is a second, narrow run there. It
/// must be seen on two neighbouring circles (one can graze a notch) and reach
/// `finger_min_length_ratio` beyond the palm circle. Its tip is the farthest pixel of the
/// protrusion in its sector within 3 palm radii of the circle.
fn finger_off_the_arm(
    s: &HandScratch,
    arm: usize,
    c: (f32, f32),
    (rho, r): (f32, f32),
    cfg: &RecognizerConfig,
) -> Option<ArmLobe> {
    let p = s.prot.get(arm)?;
    let label = u8::try_from(arm + 1).ok().filter(|&l| l < 255)?;
    let b = p.base();
    let n0 = libm::sqrtf((b.0 - c.0) * (b.0 - c.0) + (b.1 - c.1) * (b.1 - c.1));
    if n0 < 1e-3 {
        return None;
    }
    let dir = ((b.0 - c.0) / n0, (b.1 - c.1) / n0);
    let finger_w = cfg.finger_width_ratio * r;
    let min_run = (0.3 * finger_w).max(1.5);
    // A run at most this wide (arc length) may be a finger; the arm is wider.
    let max_finger = 2.0 * finger_w;
    // The narrow run seen on the previous circle: its ends and the middle of the arm's run
    // (degrees from `dir`), and the circle's radius.
    let mut prev: Option<(f32, f32, f32, f32)> = None;
    let mut found: Option<(f32, f32, f32, f32)> = None;
    for k in 0..6 {
        let radius = rho + r * (0.15 + 0.2 * k as f32);
        let mut runs = [(0.0f32, 0.0f32); 8];
        let (nruns, _) = circle_runs(
            Target {
                plabel: &s.plabel,
                label,
                shade: None,
            },
            c,
            Bearing {
                dir,
                sweep: FULL_SWEEP,
            },
            (radius, min_run),
            &mut runs,
        );
        let arc = |q: (f32, f32)| (q.1 - q.0) / RAD2DEG * radius;
        // Exactly the arm and one narrow run beside it.
        let narrow = if nruns == 2 {
            let (i, j) = if arc(runs[0]) <= arc(runs[1]) {
                (0, 1)
            } else {
                (1, 0)
            };
            (arc(runs[i]) <= max_finger && arc(runs[j]) > max_finger)
                .then(|| (runs[i].0, runs[i].1, 0.5 * (runs[j].0 + runs[j].1), radius))
        } else {
            None
        };
        match (prev, narrow) {
            (Some(a), Some(bn)) if a.0 <= bn.1 && bn.0 <= a.1 => {
                found = Some(bn);
                break;
            }
            _ => prev = narrow,
        }
    }
    let (a0, a1, arm_mid, radius) = found?;
    // The sector: the run widened by its own width either side (a finger is straight,
    // its tip within a few degrees of its crossing) — never past ±180.
    let pad = (a1 - a0).max(4.0);
    let sector = ((a0 - pad).max(-180.0), (a1 + pad).min(180.0));
    // The arm's own direction: the middle of its run on that circle. The mean of its pixels
    // at the palm circle would lean toward the finger, through the web that joins them.
    let (sa, ca) = (libm::sinf(arm_mid / RAD2DEG), libm::cosf(arm_mid / RAD2DEG));
    let arm_dir = (ca * dir.0 - sa * dir.1, sa * dir.0 + ca * dir.1);
    let mut lobe = ArmLobe {
        tip: (0.0, 0.0),
        base: (0.0, 0.0),
        length: 0.0,
        width: 0.0,
        dir,
        sector,
        arm_base: (c.0 + radius * arm_dir.0, c.1 + radius * arm_dir.1),
    };
    let reach2 = (rho + 3.0 * r) * (rho + 3.0 * r);
    let band2 = (rho + 1.5) * (rho + 1.5);
    let (mut tip_d2, mut area) = (0.0f32, 0u32);
    let (mut lobe_sum, mut lobe_n) = ((0.0f32, 0.0f32), 0u32);
    for run in s.pcomp.runs.iter().filter(|q| q.component as usize == arm) {
        let y = run.y as f32;
        for x in run.x0..run.x1 {
            let xf = x as f32;
            let (dx, dy) = (xf - c.0, y - c.1);
            let d2 = dx * dx + dy * dy;
            let inside = lobe.holds(c, (xf, y));
            if inside && d2 <= reach2 {
                area += 1;
                if d2 > tip_d2 {
                    tip_d2 = d2;
                    lobe.tip = (xf, y);
                }
            }
            if inside && d2 <= band2 {
                lobe_sum = (lobe_sum.0 + xf, lobe_sum.1 + y);
                lobe_n += 1;
            }
        }
    }
    lobe.length = libm::sqrtf(tip_d2) - rho;
    if lobe.length < cfg.finger_min_length_ratio * r || lobe_n == 0 {
        return None;
    }
    lobe.width = area as f32 / lobe.length.max(1.0);
    lobe.base = (lobe_sum.0 / lobe_n as f32, lobe_sum.1 / lobe_n as f32);
    Some(lobe)
}

/// Where a protrusion lies, seen from the palm centre.
#[derive(Debug, Clone, Copy)]
struct Bearing {
    /// Unit vector toward its tip.
    dir: (f32, f32),
    /// The angles its pixels are seen under, degrees from `dir` (low, high).
    sweep: (f32, f32),
}

/// The whole circle, in degrees from the protrusion's direction.
const FULL_SWEEP: (f32, f32) = (-180.0, 180.0);

/// The angles (degrees from `dir`) under which the pixels of a protrusion's bounding box are
/// seen from `c`, bounded by the box's corners taken half a pixel out (a circle sample rounds
/// to a pixel within half a pixel of it). A box not containing `c` subtends less than 180°
/// and contains the tip `dir` points at, so its interval holds 0 and not ±180.
fn angular_extent(b: &ComponentStats, c: (f32, f32), dir: (f32, f32)) -> (f32, f32) {
    let (x0, y0) = (b.x_min as f32 - 0.5, b.y_min as f32 - 0.5);
    let (x1, y1) = (b.x_max as f32 + 0.5, b.y_max as f32 + 0.5);
    if (x0..=x1).contains(&c.0) && (y0..=y1).contains(&c.1) {
        return FULL_SWEEP;
    }
    let (mut lo, mut hi) = (0.0f32, 0.0f32);
    for (x, y) in [(x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
        let a = angle_from(dir, (x - c.0, y - c.1));
        lo = lo.min(a);
        hi = hi.max(a);
    }
    // A degree either side: the walk's angles drift a little from j·step.
    (lo - 1.0, hi + 1.0)
}

/// The pixels of one protrusion (those of `plabel` equal to `label`), and the shading
/// that may split its runs.
#[derive(Clone, Copy)]
struct Target<'a> {
    plabel: &'a Plane<u8>,
    label: u8,
    shade: Option<Shade<'a>>,
}

/// The working frame's luma, by which a run that holds two touching fingers is split at
/// the dark line between them (the mask, blurred, joins them; the shading does not).
#[derive(Clone, Copy)]
struct Shade<'a> {
    /// The working frame in Y, Cb, Cr.
    ycc: &'a Plane<[u8; 3]>,
    /// Where the protrusion plane's (0, 0) lies in it.
    origin: (isize, isize),
    /// See [`RecognizerConfig::finger_valley_contrast`].
    min_contrast: f32,
}

/// Samples of one run's luma, at most this many (longer runs are not split).
const MAX_RUN_SAMPLES: usize = 192;

/// Samples at each end of a run that are not a finger's bright middle: a blurred edge mixes
/// in the brighter wall behind, so a wide thumb, darker across than at its rims, looked
/// like two fingers with a seam between them.
const RUN_EDGE_SAMPLES: usize = 2;

/// The runs of the target's pixels that the circle of `radius` around `c` crosses, walking
/// clockwise from opposite `dir` (so a run around `dir` is never cut in two), sampling only
/// the bearing's sweep. With a shade, a run is split at each dark valley of its luma (see
/// [`valleys`]). Runs shorter than `min_run` (arc length, pixels) are dropped. Writes
/// each run's (start, end) angle, degrees from `dir`, ascending, and returns how many, and
/// how many of them the shading split off.
fn circle_runs(
    target: Target<'_>,
    c: (f32, f32),
    Bearing {
        dir,
        sweep: (sweep_lo, sweep_hi),
    }: Bearing,
    (radius, min_run): (f32, f32),
    runs: &mut [(f32, f32); 8],
) -> (usize, usize) {
    let n = libm::ceilf(2.0 * core::f32::consts::PI * radius).max(8.0) as usize;
    let step = 2.0 * core::f32::consts::PI / n as f32;
    let (cs, sn) = (libm::cosf(step), libm::sinf(step));
    // Start opposite the protrusion so no finger straddles the start.
    let (mut ux, mut uy) = (-dir.0, -dir.1);
    let mut nruns = 0usize;
    let mut splits = 0usize;
    let mut open: Option<usize> = None;
    let mut luma = [0u8; MAX_RUN_SAMPLES];
    let angle = |j: usize| -180.0 + j as f32 * step * RAD2DEG;
    // Each part of a split run is at least 0.75 of a typical finger's width (`min_run` is
    // 0.3 of it, see `finger_crossings`): 0.6 split more wide fingers in two, 1.05 fewer
    // touching ones.
    let min_samples = libm::ceilf(2.5 * min_run / (step * radius)).max(1.0) as usize;
    for j in 0..=n {
        // Degrees from `dir`: the walk starts at −180.
        let a = angle(j);
        // Outside the protrusion's sweep no sample can land on it: only the rotation,
        // which every later sample builds on, is kept.
        let mut at = None;
        let on = j < n && a >= sweep_lo && a <= sweep_hi && {
            let x = round_half_away(c.0 + radius * ux);
            let y = round_half_away(c.1 + radius * uy);
            at = Some((x as isize, y as isize));
            x >= 0.0 && y >= 0.0 && target.plabel.get(x as isize, y as isize) == Some(target.label)
        };
        if let (true, Some(shade), Some((x, y))) = (on, target.shade, at) {
            let k = j - open.unwrap_or(j);
            if let Some(l) = luma.get_mut(k) {
                let p = shade.ycc.get(x + shade.origin.0, y + shade.origin.1);
                *l = p.map_or(0, |p| p[0]);
            }
        }
        match (on, open) {
            (true, None) => open = Some(j),
            (false, Some(j0)) => {
                open = None;
                let mut push = |from: usize, to: usize| {
                    let arc = (to - from) as f32 * step * radius;
                    if arc >= min_run {
                        if let Some(q) = runs.get_mut(nruns) {
                            *q = (angle(from), angle(to));
                            nruns += 1;
                        }
                    }
                };
                let len = j - j0;
                let mut from = j0;
                if let (Some(shade), true) = (target.shade, len <= MAX_RUN_SAMPLES) {
                    let mut cuts = [0usize; 4];
                    let k = valleys(&luma[..len], min_samples, shade.min_contrast, &mut cuts);
                    for &v in &cuts[..k] {
                        push(from, j0 + v);
                        from = j0 + v + 1;
                    }
                    splits += k;
                }
                push(from, j);
            }
            _ => {}
        }
        let nx = ux * cs - uy * sn;
        uy = ux * sn + uy * cs;
        ux = nx;
    }
    (nruns, splits.min(nruns.saturating_sub(1)))
}

/// The dark valleys of one run's luma profile that split it into fingers: local minima
/// darker than the brightest sample on either side (within `min_len` samples, back to the
/// last valley) by at least `min_contrast` of the dimmer of those two, with at least
/// `min_len` samples on each side. Fingers are shaded as cylinders, brightest along their
/// middle, so one finger has no such valley; two touching fingers have one at their seam.
/// Writes the valleys' sample indices, ascending, into `cuts`; returns how many.
fn valleys(luma: &[u8], min_len: usize, min_contrast: f32, cuts: &mut [usize; 4]) -> usize {
    let n = luma.len();
    // A valley has a sample on each side, however short `min_len`.
    let min_len = min_len.max(1);
    let mut k = 0usize;
    let mut start = 0usize;
    let mut i = start + min_len;
    while i + min_len < n && k < cuts.len() {
        let here = luma[i];
        // The brightest samples on either side, off the run's blurred rims.
        let lo = i
            .saturating_sub(min_len)
            .max(start)
            .max(RUN_EDGE_SAMPLES)
            .min(i);
        let hi = (i + 1 + min_len)
            .min(n.saturating_sub(RUN_EDGE_SAMPLES))
            .max(i + 1);
        let left = luma[lo..i].iter().max();
        let right = luma[i + 1..hi].iter().max();
        // The deepest sample of a flat-bottomed valley: the first of its lowest run.
        let is_min = luma[i - 1] > here && luma[i + 1] >= here;
        let peak = f32::from(*left.min(right).unwrap_or(&0));
        if is_min && peak - f32::from(here) >= min_contrast * peak {
            cuts[k] = i;
            k += 1;
            start = i + 1;
            i = start + min_len;
        } else {
            i += 1;
        }
    }
    k
}

/// Counts the fingers of one protrusion (pixels of `plabel` equal to `label`) on circles
/// around the palm centre `c` between the palm circle and the protrusion's tip (`radii` =
/// (palm circle radius, tip distance)): fingers joined below the palm circle separate
/// farther out, so the circle that crosses the most runs (at least 0.3 of a finger wide) on
/// two neighbouring radii counts them (0 when no two neighbouring circles cross a run: too
/// thin for a finger all along; a protrusion too short to sample counts 1); a run as wide
/// as two fingers counts two ([`wide_run`]), and neighbouring runs that together span no
/// more than `widths.crack_span` are one finger the mask cracked along its length. Only the
/// angles of the bearing's sweep are sampled. Returns the count, that circle's radius and
/// how many the shading split, and leaves in `cuts` the angles (degrees from `dir`,
/// ascending) that separate the fingers.
fn finger_crossings(
    target: Target<'_>,
    c: (f32, f32),
    bearing: Bearing,
    (rho, tip_d): (f32, f32),
    widths: RunWidths,
    cuts: &mut Vec<f32>,
) -> Crossings {
    cuts.clear();
    let one = Crossings {
        fingers: 1,
        radius: rho,
        by_shading: 0,
    };
    let len = tip_d - rho;
    let finger_w = widths.finger;
    if len < 2.0 || finger_w <= 0.0 {
        return one;
    }
    // Runs shorter than this are contour noise, not fingers.
    let min_run = (0.3 * finger_w).max(1.5);
    let steps = 10usize;
    // (runs counted, radius, runs split off by shading) of the best circle so far.
    let mut best = (0u32, rho, 0u32);
    // (start angle, end angle) of each run on the best circle, degrees from `dir`.
    let mut runs_best = [(0.0f32, 0.0f32); 8];
    let mut prev = (0u32, rho, 0u32, [(0.0f32, 0.0f32); 8]);
    for k in 1..steps {
        let radius = rho + len * (0.1 + 0.75 * k as f32 / steps as f32);
        let mut runs = [(0.0f32, 0.0f32); 8];
        let (nruns, split) = circle_runs(target, c, bearing, (radius, min_run), &mut runs);
        let nruns = merge_cracked(&mut runs, nruns, radius, widths.crack_span);
        // A count must hold on two neighbouring circles: one circle can graze a notch.
        // The circle of the two with fewer runs defines the fingers.
        let (count, split) = (nruns as u32, split as u32);
        if count.min(prev.0) > best.0 {
            best = if count <= prev.0 {
                runs_best = runs;
                (count, radius, split)
            } else {
                runs_best = prev.3;
                (prev.0, prev.1, prev.2)
            };
        }
        prev = (count, radius, split, runs);
    }
    let (runs, radius, split) = best;
    let wide = wide_run(
        target,
        c,
        bearing,
        (radius, len * 0.75 / steps as f32),
        (min_run, widths.min_pair, widths.max_pair),
        &runs_best[..(runs as usize).min(runs_best.len())],
    );
    let fingers = runs + u32::from(wide.is_some());
    // No two neighbouring circles cross it as wide as a run: thinner than a finger all
    // along its length (a crease or an edge of the mask leaking out of the hand).
    if fingers == 0 {
        return Crossings { fingers: 0, ..one };
    }
    if fingers <= 1 {
        return one;
    }
    let count = fingers.min(5);
    // Cuts: the middle of each gap between consecutive runs, and of the wide run.
    let mut prev_end: Option<f32> = None;
    for (i, &(a0, a1)) in runs_best.iter().take(runs as usize).enumerate() {
        if let Some(e) = prev_end {
            cuts.push(0.5 * (e + a0));
        }
        if wide == Some(i) {
            cuts.push(0.5 * (a0 + a1));
        }
        prev_end = Some(a1);
    }
    cuts.truncate(count as usize - 1);
    Crossings {
        fingers: count as u8,
        radius,
        by_shading: split.min(count - 1) as u8,
    }
}

/// Which of a protrusion's `runs` on the counting circle (`radius`; `step` to the next one
/// out) is two touching fingers that neither the mask nor the shading told apart: the
/// widest run, between `min_pair` and `max_pair` wide (arc length, pixels; `min_pair` 0 =
/// never), at least `min_pair` wide again on the next circle out. Knuckles just beyond the
/// palm circle widen a finger's run near its base only; a run wider than `max_pair` is a
/// wall or a body joined to the hand, not fingers; and a lone run is left whole: one wide
/// finger is more common than two touching with none beside them.
fn wide_run(
    target: Target<'_>,
    c: (f32, f32),
    bearing: Bearing,
    (radius, step): (f32, f32),
    (min_run, min_pair, max_pair): (f32, f32, f32),
    runs: &[(f32, f32)],
) -> Option<usize> {
    if min_pair <= 0.0 || runs.len() < 2 || runs.len() >= 5 {
        return None;
    }
    let arc = |&(a0, a1): &(f32, f32), radius: f32| (a1 - a0) / RAD2DEG * radius;
    let (i, widest) = runs
        .iter()
        .enumerate()
        .max_by(|a, b| arc(a.1, radius).total_cmp(&arc(b.1, radius)))?;
    if !(min_pair..=max_pair).contains(&arc(widest, radius)) {
        return None;
    }
    let mid = 0.5 * (widest.0 + widest.1);
    let outer = radius + step;
    let mut out = [(0.0f32, 0.0f32); 8];
    let (n, _) = circle_runs(target, c, bearing, (outer, min_run), &mut out);
    out.iter()
        .take(n)
        .any(|q| q.0 <= mid && mid <= q.1 && arc(q, outer) >= min_pair)
        .then_some(i)
}

/// Widths (pixels) that [`finger_crossings`] judges runs by.
#[derive(Debug, Clone, Copy)]
struct RunWidths {
    /// A typical finger's: runs narrower than 0.3 of it are noise.
    finger: f32,
    /// Neighbouring runs that together span no more are one finger (0 = never joined).
    crack_span: f32,
    /// A run at least this wide (and as wide on the next circle out) is two touching
    /// fingers (0 = never split so) …
    min_pair: f32,
    /// … and at most this wide.
    max_pair: f32,
}

impl RunWidths {
    /// A typical finger's width alone: no run joined or split by width.
    #[cfg(test)]
    fn finger(finger: f32) -> Self {
        RunWidths {
            finger,
            crack_span: 0.0,
            min_pair: 0.0,
            max_pair: 0.0,
        }
    }
}

/// Joins neighbouring runs (the first `n` of `runs`, on a circle of `radius`) that together
/// span no more than `span` (arc, pixels, the gap included): one finger that the mask
/// cracked along its length (a crease, or the finger over a background of its own colour,
/// against the empty room). Two fingers side by side span more than one finger's width
/// and a half. Returns how many runs are left.
fn merge_cracked(runs: &mut [(f32, f32); 8], n: usize, radius: f32, span: f32) -> usize {
    if span <= 0.0 {
        return n;
    }
    let mut out = 0usize;
    for i in 0..n.min(runs.len()) {
        let run = runs[i];
        if out > 0 && (run.1 - runs[out - 1].0) / RAD2DEG * radius <= span {
            runs[out - 1].1 = run.1;
        } else {
            runs[out] = run;
            out += 1;
        }
    }
    out
}

/// What [`finger_crossings`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Crossings {
    /// Fingers counted (0..=5).
    fingers: u8,
    /// The radius of the circle that counted them.
    radius: f32,
    /// How many of them only the shading told apart (the mask joins them).
    by_shading: u8,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_half_away_is_roundf_bit_for_bit() {
        let mut values = alloc::vec![
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999997,
            -0.49999997,
            8_388_607.5,
            8_388_608.0,
            -8_388_609.0,
            1e30,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MIN_POSITIVE,
            1e-40,
        ];
        // A dense sweep over the coordinates the circle sampling sees, and beyond.
        let mut v = -3000.0f32;
        while v < 3000.0 {
            values.push(v);
            v += 0.0371;
        }
        for v in values {
            let (a, b) = (round_half_away(v), libm::roundf(v));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{v}: {a} vs {b}"
            );
        }
    }

    /// A label plane with `fingers` bars of `label` fanned upward from (50, 60), joined in a
    /// solid base out to radius 20, each `width` wide.
    fn fan(fingers: &[f32], width: f32) -> Plane<u8> {
        let mut p = Plane::default();
        p.reset(100, 100, 0);
        for y in 0..100 {
            for x in 0..100 {
                let (dx, dy) = (x as f32 - 50.0, y as f32 - 60.0);
                let d = libm::sqrtf(dx * dx + dy * dy);
                if (14.0..20.0).contains(&d) && -dy > 0.0 && dx.abs() < 14.0 {
                    p.set(x, y, 3);
                }
            }
        }
        for &deg in fingers {
            bar(&mut p, deg, width, 45.0);
        }
        p
    }

    /// Adds to `p` a bar of label 3 from (50, 60) at `deg` from straight up, `width` wide,
    /// from 14 px out to `to`.
    fn bar(p: &mut Plane<u8>, deg: f32, width: f32, to: f32) {
        paint(p, deg, to, |across| across.abs() < width * 0.5);
    }

    /// Adds to `p` (label 3) the pixels from 14 px out to `to` along the ray from (50, 60)
    /// at `deg` from straight up whose signed distance across the ray is `inside`.
    fn paint(p: &mut Plane<u8>, deg: f32, to: f32, inside: impl Fn(f32) -> bool) {
        let a = deg * core::f32::consts::PI / 180.0;
        let (ux, uy) = (libm::sinf(a), -libm::cosf(a));
        for y in 0..100 {
            for x in 0..100 {
                let (dx, dy) = (x as f32 - 50.0, y as f32 - 60.0);
                let along = dx * ux + dy * uy;
                if (14.0..to).contains(&along) && inside(dx * uy - dy * ux) {
                    p.set(x, y, 3);
                }
            }
        }
    }

    /// `finger_crossings` of the fan's geometry: palm centre (50, 60), pointing up, palm
    /// circle 14, tips at 45, fingers 6 wide.
    fn count(p: &Plane<u8>, label: u8, cuts: &mut Vec<f32>) -> (u8, f32) {
        let c = count_shaded(p, label, None, cuts);
        (c.fingers, c.radius)
    }

    fn count_shaded(
        p: &Plane<u8>,
        label: u8,
        shade: Option<Shade<'_>>,
        cuts: &mut Vec<f32>,
    ) -> Crossings {
        finger_crossings(
            Target {
                plabel: p,
                label,
                shade,
            },
            (50.0, 60.0),
            Bearing {
                dir: (0.0, -1.0),
                sweep: FULL_SWEEP,
            },
            (14.0, 45.0),
            RunWidths::finger(6.0),
            cuts,
        )
    }

    proptest::proptest! {
        /// Sampling only the protrusion's angular extent reads the same as walking the
        /// whole circle, for any blobs and any palm centre, inside their box or not.
        #[test]
        fn the_protrusions_sweep_reads_as_the_whole_circle(
            discs in proptest::collection::vec((0.0f32..100.0, 0.0f32..100.0, 1.0f32..12.0), 1..6),
            c in (0.0f32..100.0, 0.0f32..100.0),
            rho in 3.0f32..30.0,
        ) {
            let mut p = Plane::default();
            p.reset(100, 100, 0);
            let mut b = ComponentStats { x_min: u32::MAX, y_min: u32::MAX, ..ComponentStats::default() };
            let (mut tip, mut tip_d2) = ((0.0f32, 0.0f32), 0.0f32);
            for y in 0..100usize {
                for x in 0..100usize {
                    let (xf, yf) = (x as f32, y as f32);
                    if discs.iter().any(|&(dx, dy, r)| (xf - dx) * (xf - dx) + (yf - dy) * (yf - dy) <= r * r) {
                        p.set(x, y, 7);
                        b.x_min = b.x_min.min(x as u32);
                        b.y_min = b.y_min.min(y as u32);
                        b.x_max = b.x_max.max(x as u32);
                        b.y_max = b.y_max.max(y as u32);
                        let d2 = (xf - c.0) * (xf - c.0) + (yf - c.1) * (yf - c.1);
                        if d2 > tip_d2 {
                            (tip, tip_d2) = ((xf, yf), d2);
                        }
                    }
                }
            }
            let tip_d = libm::sqrtf(tip_d2).max(1e-3);
            let dir = ((tip.0 - c.0) / tip_d, (tip.1 - c.1) / tip_d);
            let (mut full_cuts, mut swept_cuts) = (Vec::new(), Vec::new());
            let full = finger_crossings(Target { plabel: &p, label: 7, shade: None }, c, Bearing { dir, sweep: FULL_SWEEP }, (rho, tip_d), RunWidths::finger(4.0), &mut full_cuts);
            let sweep = angular_extent(&b, c, dir);
            let swept = finger_crossings(Target { plabel: &p, label: 7, shade: None }, c, Bearing { dir, sweep }, (rho, tip_d), RunWidths::finger(4.0), &mut swept_cuts);
            proptest::prop_assert_eq!(full, swept);
            proptest::prop_assert_eq!(full_cuts, swept_cuts);
            // The invariant behind it: every point that rounds to a blob pixel is in the sweep.
            for y in 0..100usize {
                for x in 0..100usize {
                    if p.get(x as isize, y as isize) != Some(7) {
                        continue;
                    }
                    for (ex, ey) in [(-0.49, -0.49), (0.49, -0.49), (-0.49, 0.49), (0.49, 0.49)] {
                        let a = angle_from(dir, (x as f32 + ex - c.0, y as f32 + ey - c.1));
                        proptest::prop_assert!(a >= sweep.0 && a <= sweep.1, "{a} outside {sweep:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn counts_fingers_joined_below_the_palm_circle() {
        let mut cuts = Vec::new();
        for fingers in [
            &[-30.0, 0.0, 30.0][..],
            &[-20.0, 20.0],
            &[0.0],
            &[-36.0, -12.0, 12.0, 36.0],
        ] {
            let (n, at) = count(&fan(fingers, 6.0), 3, &mut cuts);
            assert_eq!(usize::from(n), fingers.len(), "{fingers:?}");
            assert!((14.0..45.0).contains(&at));
            assert_eq!(cuts.len(), fingers.len().saturating_sub(1));
            // Each cut lies between two neighbouring fingers.
            for (c, pair) in cuts.iter().zip(fingers.windows(2)) {
                assert!(*c > pair[0] && *c < pair[1], "cut {c} not in {pair:?}");
            }
        }
        // Another label is not counted: no run crosses the circles (`a_thin_leak…` has
        // one too thin to).
        let (n, _) = count(&fan(&[-30.0, 0.0, 30.0], 6.0), 4, &mut cuts);
        assert_eq!(n, 0);
    }

    /// The fingers `finger_crossings` counts on the fan's geometry (label 3) with `widths`.
    fn count_by(p: &Plane<u8>, widths: RunWidths, cuts: &mut Vec<f32>) -> u8 {
        let target = Target {
            plabel: p,
            label: 3,
            shade: None,
        };
        let up = Bearing {
            dir: (0.0, -1.0),
            sweep: FULL_SWEEP,
        };
        finger_crossings(target, (50.0, 60.0), up, (14.0, 45.0), widths, cuts).fingers
    }

    /// `finger_crossings` of the fan's geometry, with runs 10 to 16 px wide (fingers are 6)
    /// split when `split`.
    fn count_wide(p: &Plane<u8>, split: bool, cuts: &mut Vec<f32>) -> u8 {
        let widths = RunWidths {
            min_pair: if split { 10.0 } else { 0.0 },
            max_pair: 16.0,
            ..RunWidths::finger(6.0)
        };
        count_by(p, widths, cuts)
    }

    #[test]
    fn a_run_as_wide_as_two_fingers_along_their_length_counts_two() {
        let mut cuts = Vec::new();
        // Two fingers touching along their whole length (one bar 13 wide at 20°) beside
        // a lone one at −30°.
        let mut touching = fan(&[-30.0], 6.0);
        bar(&mut touching, 20.0, 13.0, 45.0);
        assert_eq!(count_wide(&touching, false, &mut cuts), 2, "never split");
        assert_eq!(count_wide(&touching, true, &mut cuts), 3);
        assert!(cuts[0] > -30.0 && cuts[0] < 10.0, "{cuts:?}");
        assert!((cuts[1] - 20.0).abs() < 6.0, "{cuts:?}");
        // A finger as wide only near its base, where the knuckles lie beyond the palm
        // circle: one finger.
        let mut knuckle = fan(&[-30.0, 20.0], 6.0);
        bar(&mut knuckle, 20.0, 13.0, 26.0);
        assert_eq!(count_wide(&knuckle, true, &mut cuts), 2, "{cuts:?}");
        // Wider than three fingers: a wall joined to the hand.
        let mut wall = fan(&[-30.0], 6.0);
        bar(&mut wall, 25.0, 22.0, 45.0);
        assert_eq!(count_wide(&wall, true, &mut cuts), 2, "{cuts:?}");
        // A wide run with no finger beside it stays one finger.
        let mut lone = fan(&[], 6.0);
        bar(&mut lone, 0.0, 13.0, 45.0);
        assert_eq!(count_wide(&lone, true, &mut cuts), 1);
        // A wide run among four makes an open hand of five; among five, five is still
        // the most a hand has.
        let mut four = fan(&[-45.0, -20.0, 5.0], 6.0);
        bar(&mut four, 35.0, 13.0, 45.0);
        assert_eq!(count_wide(&four, true, &mut cuts), 5, "{cuts:?}");
        let mut five = fan(&[-60.0, -38.0, -16.0, 6.0], 6.0);
        bar(&mut five, 35.0, 13.0, 45.0);
        assert_eq!(count_wide(&five, false, &mut cuts), 5, "{cuts:?}");
        assert_eq!(count_wide(&five, true, &mut cuts), 5, "{cuts:?}");
        assert_eq!(cuts.len(), 4);
    }

    /// Adds to `p` (label 3) the pixels from 14 to 45 px out along `deg` whose signed
    /// distance across that ray lies in `across` (px).
    fn strip(p: &mut Plane<u8>, deg: f32, across: core::ops::Range<f32>) {
        paint(p, deg, 45.0, |c| across.contains(&c));
    }

    #[test]
    fn a_finger_cracked_along_its_length_counts_one_and_two_side_by_side_count_two() {
        let mut cuts = Vec::new();
        let count_joined = |p: &Plane<u8>, span: f32, cuts: &mut Vec<f32>| {
            let widths = RunWidths {
                crack_span: span,
                ..RunWidths::finger(6.0)
            };
            count_by(p, widths, cuts)
        };
        // A finger 6 px wide at 20° with a crack 1 px wide down its middle, beside a whole
        // one at −30°.
        let mut cracked = fan(&[-30.0], 6.0);
        strip(&mut cracked, 20.0, -3.0..-0.5);
        strip(&mut cracked, 20.0, 0.5..3.0);
        assert_eq!(count_joined(&cracked, 0.0, &mut cuts), 3, "never joined");
        assert_eq!(count_joined(&cracked, 7.2, &mut cuts), 2, "{cuts:?}");
        assert!(cuts[0] > -30.0 && cuts[0] < 15.0, "{cuts:?}");
        // Two fingers side by side, 1 px apart, span 13 px: still two.
        let mut side_by_side = fan(&[-30.0], 6.0);
        strip(&mut side_by_side, 20.0, -6.5..-0.5);
        strip(&mut side_by_side, 20.0, 0.5..6.5);
        assert_eq!(count_joined(&side_by_side, 7.2, &mut cuts), 3, "{cuts:?}");
    }

    /// A finger's luma across it: a cylinder lit from the front, `width` samples wide.
    fn cylinder(width: usize, peak: f32) -> impl Iterator<Item = u8> {
        (0..width).map(move |i| {
            let t = (i as f32 + 0.5) / width as f32 * 2.0 - 1.0;
            (peak * (0.7 + 0.3 * libm::sqrtf(1.0 - t * t))) as u8
        })
    }

    #[test]
    fn valleys_split_touching_fingers_and_not_one_finger() {
        let mut cuts = [0usize; 4];
        let one: Vec<u8> = cylinder(12, 180.0).collect();
        assert_eq!(valleys(&one, 4, 0.08, &mut cuts), 0, "{one:?}");
        let two: Vec<u8> = cylinder(10, 180.0).chain(cylinder(10, 170.0)).collect();
        assert_eq!(valleys(&two, 4, 0.08, &mut cuts), 1, "{two:?}");
        assert!((9..=10).contains(&cuts[0]), "cut at {}", cuts[0]);
        let three: Vec<u8> = cylinder(8, 150.0)
            .chain(cylinder(8, 160.0))
            .chain(cylinder(8, 150.0))
            .collect();
        assert_eq!(valleys(&three, 3, 0.08, &mut cuts), 2, "{three:?}");
        // A seam too faint, or a part too narrow to be a finger, splits nothing.
        assert_eq!(valleys(&two, 4, 0.3, &mut cuts), 0);
        assert_eq!(valleys(&two, 11, 0.08, &mut cuts), 0);
        // Too short a run, and a flat one.
        assert_eq!(valleys(&[], 1, 0.08, &mut cuts), 0);
        assert_eq!(valleys(&[100; 30], 2, 0.08, &mut cuts), 0);
        // A wide thumb darker across than at its rims, where the blur mixes in a brighter
        // wall: no seam (the rims are not a finger's bright middle).
        let rims = [112, 109, 100, 91, 86, 83, 84, 83, 83, 86, 105, 124];
        assert_eq!(valleys(&rims, 5, 0.08, &mut cuts), 0);
    }

    proptest::proptest! {
        #[test]
        fn valleys_cut_inside_the_run_in_order(luma in proptest::collection::vec(proptest::num::u8::ANY, 0..80), min_len in 0usize..12, contrast in 0.0f32..0.5) {
            let mut cuts = [0usize; 4];
            let k = valleys(&luma, min_len, contrast, &mut cuts);
            proptest::prop_assert!(k <= 4);
            for w in cuts[..k].windows(2) {
                proptest::prop_assert!(w[0] + min_len < w[1]);
            }
            for &c in &cuts[..k] {
                proptest::prop_assert!(c >= min_len.max(1) && c + min_len < luma.len());
            }
        }
    }

    /// Two fingers that the mask joins into one wedge, the seam between them darker: the
    /// shading tells them apart; the mask alone sees one.
    #[test]
    fn the_seam_between_touching_fingers_splits_them() {
        let mut p = Plane::default();
        p.reset(100, 100, 0);
        let mut ycc = Plane::default();
        ycc.reset(100, 100, [0u8, 128, 150]);
        for y in 0..100 {
            for x in 0..100 {
                let (dx, dy) = (x as f32 - 50.0, y as f32 - 60.0);
                let d = libm::sqrtf(dx * dx + dy * dy);
                let a = libm::atan2f(dx, -dy) * RAD2DEG;
                if (14.0..45.0).contains(&d) && a.abs() < 14.0 {
                    p.set(x, y, 3);
                    // Each finger brightest along its middle (±7°), darkest at the seam (0°).
                    let t = ((a.abs() - 7.0) / 7.0).abs();
                    let luma = 120.0 + 60.0 * libm::sqrtf((1.0 - t * t).max(0.0));
                    ycc.set(x + 5, y + 5, [luma as u8, 128, 150]);
                }
            }
        }
        let mut cuts = Vec::new();
        let plain = count_shaded(&p, 3, None, &mut cuts);
        assert_eq!((plain.fingers, plain.by_shading), (1, 0));
        let shade = Shade {
            ycc: &ycc,
            origin: (5, 5),
            min_contrast: 0.08,
        };
        let shaded = count_shaded(&p, 3, Some(shade), &mut cuts);
        assert_eq!((shaded.fingers, shaded.by_shading), (2, 1));
        assert!(cuts[0].abs() < 3.0, "cut at {}°", cuts[0]);
        // Shading looked up at the wrong place (the plane's origin ignored) is flat there.
        let off = count_shaded(
            &p,
            3,
            Some(Shade {
                origin: (0, 0),
                ..shade
            }),
            &mut cuts,
        );
        assert_eq!(off.fingers, 1);
    }
}
