//! A depth-tested triangle rasteriser: part templates and synthetic table scenes.
//!
//! Triangles are filled where a pixel centre is inside all three edges; depth is 1/z
//! interpolated linearly in screen space (exact for a pinhole projection), and the nearer
//! surface wins. Faces are flat-shaded from their own normal, turned towards the camera
//! (CAD exports do not agree on winding), with a key light and ambient light fixed in the
//! table frame, so faces meeting at an edge differ in brightness and the edge shows as a
//! gradient. Only `+ − × ÷`, comparisons and `libm` are used: the same bits on every target.

use alloc::vec::Vec;
use glam::{Vec2, Vec3};

use super::camera::{Intrinsics, Pose};
use super::mesh::Mesh;

/// No surface was drawn at this pixel.
pub const NO_ID: u8 = 0;

/// Lights fixed in the table frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Unit direction towards the key light, table frame.
    pub key_direction: Vec3,
    /// Key light strength.
    pub key: f32,
    /// Ambient strength.
    pub ambient: f32,
}

impl Default for Lighting {
    /// A lamp high above and to the left of the camera.
    fn default() -> Lighting {
        Lighting {
            key_direction: Vec3::new(-0.45, -0.30, 0.84).normalize(),
            key: 0.75,
            ambient: 0.30,
        }
    }
}

/// A colour, depth and surface-id buffer.
#[derive(Debug, Clone, Default)]
pub struct Framebuffer {
    width: usize,
    height: usize,
    /// Linear RGB, 0–1, 3 values per pixel.
    colour: Vec<f32>,
    /// 1 / depth (1/mm) of the nearest surface; 0 where none.
    inv_depth: Vec<f32>,
    /// The id of the nearest surface ([`NO_ID`] where none).
    id: Vec<u8>,
}

impl Framebuffer {
    /// Clears to `width × height` of `background`, no depth, no ids; keeps the allocation.
    pub fn reset(&mut self, width: usize, height: usize, background: [f32; 3]) {
        self.width = width;
        self.height = height;
        self.colour.clear();
        for _ in 0..width * height {
            self.colour.extend_from_slice(&background);
        }
        self.inv_depth.clear();
        self.inv_depth.resize(width * height, 0.0);
        self.id.clear();
        self.id.resize(width * height, NO_ID);
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Linear RGB, 3 values per pixel, row-major.
    #[must_use]
    pub fn colour(&self) -> &[f32] {
        &self.colour
    }

    /// Mutable colour, for post-processing (noise, texture).
    pub fn colour_mut(&mut self) -> &mut [f32] {
        &mut self.colour
    }

    /// The surface id per pixel.
    #[must_use]
    pub fn ids(&self) -> &[u8] {
        &self.id
    }

    /// Depth in millimetres along the optical axis at (x, y); `None` where nothing was drawn.
    #[must_use]
    pub fn depth_mm(&self, x: usize, y: usize) -> Option<f32> {
        if x >= self.width {
            return None;
        }
        let d = *self.inv_depth.get(y * self.width + x)?;
        (d > 0.0).then(|| 1.0 / d)
    }

    /// Draws every triangle of `mesh` placed by `model_to_camera`, seen through
    /// `intrinsics` (whose principal point is relative to this buffer's top-left), in
    /// `colour` lit by `lighting` (whose directions are in the frame `world_to_camera`
    /// maps from), tagging its pixels with `id`.
    #[allow(clippy::too_many_arguments)]
    pub fn draw_mesh(
        &mut self,
        mesh: &Mesh,
        model_to_camera: &Pose,
        world_to_camera: &Pose,
        intrinsics: &Intrinsics,
        colour: [f32; 3],
        lighting: &Lighting,
        id: u8,
    ) {
        let light = world_to_camera.rotation * lighting.key_direction;
        for i in 0..mesh.triangles().len() {
            let Some(corners) = mesh.corners(i) else {
                continue;
            };
            let cam = corners.map(|p| model_to_camera.apply(p));
            let mut normal = (cam[1] - cam[0]).cross(cam[2] - cam[0]);
            let len = normal.length();
            if len.is_nan() || len <= 0.0 {
                continue;
            }
            normal /= len;
            // Face the camera: the view ray to the face goes along +cam[0].
            if normal.dot(cam[0]) > 0.0 {
                normal = -normal;
            }
            let shade = lighting.ambient + lighting.key * normal.dot(light).max(0.0);
            let rgb = colour.map(|c| (c * shade).min(1.0));
            self.fill_triangle(cam, intrinsics, rgb, id);
        }
    }

    /// Fills one camera-frame triangle; triangles reaching behind z = 1 mm are skipped
    /// (parts are far in front of the camera).
    fn fill_triangle(&mut self, cam: [Vec3; 3], intrinsics: &Intrinsics, rgb: [f32; 3], id: u8) {
        self.fill_triangle_rows(cam, intrinsics, rgb, id, true);
    }

    /// [`Framebuffer::fill_triangle`], testing only each row's [`row_span`] if `clip`, else
    /// the whole bounding box (the reference the clipped rows must equal, bit for bit).
    fn fill_triangle_rows(
        &mut self,
        cam: [Vec3; 3],
        intrinsics: &Intrinsics,
        rgb: [f32; 3],
        id: u8,
        clip: bool,
    ) {
        let mut uv = [Vec2::ZERO; 3];
        for k in 0..3 {
            match intrinsics.project(cam[k]) {
                Some(p) if cam[k].z >= 1.0 => uv[k] = p,
                _ => return,
            }
        }
        let inv_z = cam.map(|p| 1.0 / p.z);
        let area = edge(uv[0], uv[1], uv[2]);
        if area.is_nan() || area.abs() <= 1e-9 {
            return;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let lo = uv[0].min(uv[1]).min(uv[2]);
        let hi = uv[0].max(uv[1]).max(uv[2]);
        if !(hi.x >= 0.0 && hi.y >= 0.0 && lo.x < w && lo.y < h) {
            return;
        }
        // Pixel centres x + 0.5 in [lo, hi]; the casts are of values clamped to [0, w].
        let x0 = libm::floorf(lo.x.max(0.0)) as usize;
        let y0 = libm::floorf(lo.y.max(0.0)) as usize;
        let x1 = (libm::ceilf(hi.x.min(w)) as usize).min(self.width);
        let y1 = (libm::ceilf(hi.y.min(h)) as usize).min(self.height);
        let inv_area = 1.0 / area;
        for y in y0..y1 {
            let py = y as f32 + 0.5;
            let (xa, xb) = if clip {
                row_span(&uv, area, py, x0, x1)
            } else {
                (x0, x1)
            };
            for x in xa..xb {
                let p = Vec2::new(x as f32 + 0.5, py);
                let b0 = edge(uv[1], uv[2], p) * inv_area;
                let b1 = edge(uv[2], uv[0], p) * inv_area;
                let b2 = edge(uv[0], uv[1], p) * inv_area;
                if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                    continue;
                }
                let d = b0 * inv_z[0] + b1 * inv_z[1] + b2 * inv_z[2];
                let i = y * self.width + x;
                if let Some(depth) = self.inv_depth.get_mut(i) {
                    if d > *depth {
                        *depth = d;
                        if let Some(slot) = self.id.get_mut(i) {
                            *slot = id;
                        }
                        if let Some(c) = self.colour.get_mut(3 * i..3 * i + 3) {
                            c.copy_from_slice(&rgb);
                        }
                    }
                }
            }
        }
    }

    /// Averages `factor × factor` blocks (supersampled rendering to anti-aliased pixels;
    /// factors above 8 count only the first 64 ids of a block):
    /// colour is averaged, the id is the block's most common one, depth the nearest.
    #[must_use]
    pub fn downsampled(&self, factor: usize) -> Framebuffer {
        let f = factor.max(1);
        let (w, h) = (self.width / f, self.height / f);
        let mut out = Framebuffer::default();
        out.reset(w, h, [0.0; 3]);
        let norm = 1.0 / (f * f) as f32;
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f32; 3];
                let mut depth = 0.0f32;
                let mut ids = [0u8; 64];
                let mut n = 0;
                for dy in 0..f {
                    for dx in 0..f {
                        let i = (y * f + dy) * self.width + x * f + dx;
                        for (s, c) in sum.iter_mut().zip(&self.colour[3 * i..3 * i + 3]) {
                            *s += c;
                        }
                        depth = depth.max(self.inv_depth[i]);
                        if n < ids.len() {
                            ids[n] = self.id[i];
                            n += 1;
                        }
                    }
                }
                let o = y * w + x;
                for (k, s) in sum.iter().enumerate() {
                    out.colour[3 * o + k] = s * norm;
                }
                out.inv_depth[o] = depth;
                // The most common id; ties go to the lower id, so NO_ID wins a half-covered
                // pixel's tie. Most blocks are all one surface: no sort needed.
                let block = &mut ids[..n];
                if block.iter().all(|&v| v == block[0]) {
                    out.id[o] = block.first().copied().unwrap_or(NO_ID);
                    continue;
                }
                block.sort_unstable();
                let (mut best, mut best_count, mut run) = (NO_ID, 0, 0);
                for (k, &v) in block.iter().enumerate() {
                    run = if k > 0 && block[k - 1] == v {
                        run + 1
                    } else {
                        1
                    };
                    if run > best_count {
                        best = v;
                        best_count = run;
                    }
                }
                out.id[o] = best;
            }
        }
        out
    }

    /// Gamma-encodes the colour to RGB8 into `out` (resized).
    pub fn to_rgb8(&self, out: &mut Vec<u8>) {
        out.clear();
        // Flat-shaded faces repeat a channel's value pixel after pixel: encode each new value
        // once (a `powf` costs more than the rest of the rendering of a template).
        let mut last = [(f32::NAN, 0u8); 3];
        out.extend(self.colour.iter().enumerate().map(|(i, &c)| {
            let memo = &mut last[i % 3];
            if c.to_bits() != memo.0.to_bits() {
                *memo = (c, encode_srgb(c));
            }
            memo.1
        }));
    }

    /// 255 where `id` was drawn, 0 elsewhere.
    pub fn mask_of(&self, id: u8, out: &mut Vec<u8>) {
        out.clear();
        out.extend(self.id.iter().map(|&v| if v == id { 255 } else { 0 }));
    }
}

/// Twice the signed area of (a, b, p).
fn edge(a: Vec2, b: Vec2, p: Vec2) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

/// The pixels `xa..xb` of `x0..x1` on the row of centre `py` that can be inside the triangle
/// `uv` (of signed double area `area`): a superset, so the exact per-pixel test still decides
/// each pixel and the result is the same bits as testing the whole bounding box. Each edge
/// bounds x on one side where it is not nearly horizontal; the bound is widened by a pixel
/// plus far more than the rounding of [`edge`], and dropped where that margin is not small.
fn row_span(uv: &[Vec2; 3], area: f32, py: f32, x0: usize, x1: usize) -> (usize, usize) {
    let (mut lo, mut hi) = (x0 as f32, x1 as f32);
    for (a, b) in [(uv[1], uv[2]), (uv[2], uv[0]), (uv[0], uv[1])] {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        if !(dx.is_finite() && dy.is_finite() && a.x.is_finite() && a.y.is_finite()) {
            return (x0, x1);
        }
        if dy.abs() < 1e-3 {
            continue;
        }
        // edge(a, b, p) = dx·(py − a.y) − dy·(px − a.x): zero at px = root.
        let root = a.x + dx * (py - a.y) / dy;
        let margin =
            1.0 + 1e-5 * (libm::fabsf(dx * (py - a.y) / dy) + libm::fabsf(a.x) + x1 as f32);
        if !(root.is_finite() && margin < 64.0) {
            continue;
        }
        // Inside is edge · sign(area) ≥ 0: px ≤ root when dy · area > 0, else px ≥ root.
        if (dy > 0.0) == (area > 0.0) {
            hi = hi.min(root + margin);
        } else {
            lo = lo.max(root - margin);
        }
    }
    // Pixel x has its centre at x + 0.5; the casts are of values clamped to [x0, x1].
    let xa = libm::floorf(lo - 0.5).clamp(x0 as f32, x1 as f32) as usize;
    let xb = libm::ceilf(hi + 0.5).clamp(x0 as f32, x1 as f32) as usize;
    if xa >= xb {
        return (x0, x0);
    }
    (xa.max(x0), xb.min(x1))
}

/// Linear 0–1 to an 8-bit value with a 1/2.2 gamma.
#[must_use]
pub fn encode_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let v = libm::powf(c, 1.0 / 2.2) * 255.0 + 0.5;
    // v is in [0.5, 255.5]: the truncating cast is in range.
    (v as u32).min(255) as u8
}

/// [`encode_srgb`] by table: the smallest input of each of the 255 steps up, found once by
/// bisecting on the bits of `f32`, so every input gives exactly `encode_srgb`'s value (the
/// mapping is monotone) at a few comparisons instead of a `powf`.
#[derive(Debug, Clone)]
pub(crate) struct SrgbTable {
    /// `steps[k]`: the smallest input encoded as `k + 1` or more.
    steps: [f32; 255],
}

impl SrgbTable {
    pub(crate) fn new() -> SrgbTable {
        let mut steps = [1.0f32; 255];
        for (k, step) in steps.iter_mut().enumerate() {
            let target = k as u32 + 1;
            // Non-negative floats order as their bits; 0.0 encodes as 0, 1.0 as 255.
            let (mut lo, mut hi) = (0.0f32.to_bits(), 1.0f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if u32::from(encode_srgb(f32::from_bits(mid))) >= target {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *step = f32::from_bits(lo);
        }
        SrgbTable { steps }
    }

    /// The same as [`encode_srgb`]`(c)`.
    pub(crate) fn encode(&self, c: f32) -> u8 {
        let c = c.clamp(0.0, 1.0);
        // At most 255 steps: the count fits a u8.
        self.steps.partition_point(|&t| t <= c) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parts::builtin::PartKind;
    use alloc::vec;

    fn camera() -> Intrinsics {
        Intrinsics {
            width: 64,
            height: 48,
            fx: 60.0,
            fy: 60.0,
            cx: 32.0,
            cy: 24.0,
        }
    }

    fn square(z: f32, half: f32) -> Mesh {
        let p = vec![
            Vec3::new(-half, -half, z),
            Vec3::new(half, -half, z),
            Vec3::new(half, half, z),
            Vec3::new(-half, half, z),
        ];
        Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
    }

    #[test]
    fn the_nearer_surface_wins_whatever_the_drawing_order() {
        let (near, far) = (square(100.0, 10.0), square(200.0, 120.0));
        for order in [[&near, &far], [&far, &near]] {
            let mut fb = Framebuffer::default();
            fb.reset(64, 48, [0.0; 3]);
            for m in order {
                let id = if core::ptr::eq(m, &near) { 1 } else { 2 };
                let light = Lighting::default();
                fb.draw_mesh(
                    m,
                    &Pose::IDENTITY,
                    &Pose::IDENTITY,
                    &camera(),
                    [1.0; 3],
                    &light,
                    id,
                );
            }
            assert_eq!(fb.ids()[24 * 64 + 32], 1, "centre is the near square");
            assert_eq!(fb.ids()[24 * 64 + 2], 2, "edge is the far square");
            assert!((fb.depth_mm(32, 24).unwrap() - 100.0).abs() < 1e-2);
            assert!((fb.depth_mm(2, 24).unwrap() - 200.0).abs() < 1e-1);
        }
    }

    #[test]
    fn a_square_covers_the_pixels_its_projection_covers() {
        let mut fb = Framebuffer::default();
        fb.reset(64, 48, [0.0; 3]);
        // Half-size 10 at 100 mm with f = 60: ±6 px about the centre, 12 × 12 pixels.
        let light = Lighting::default();
        fb.draw_mesh(
            &square(100.0, 10.0),
            &Pose::IDENTITY,
            &Pose::IDENTITY,
            &camera(),
            [1.0; 3],
            &light,
            7,
        );
        let n = fb.ids().iter().filter(|&&v| v == 7).count();
        assert_eq!(n, 144);
    }

    #[test]
    fn triangles_behind_the_camera_and_outside_the_frame_draw_nothing() {
        let mut fb = Framebuffer::default();
        fb.reset(64, 48, [0.0; 3]);
        let light = Lighting::default();
        fb.draw_mesh(
            &square(-100.0, 10.0),
            &Pose::IDENTITY,
            &Pose::IDENTITY,
            &camera(),
            [1.0; 3],
            &light,
            1,
        );
        let shifted = Pose {
            rotation: glam::Mat3::IDENTITY,
            translation: Vec3::new(1e4, 0.0, 0.0),
        };
        fb.draw_mesh(
            &square(100.0, 10.0),
            &shifted,
            &Pose::IDENTITY,
            &camera(),
            [1.0; 3],
            &light,
            1,
        );
        assert!(fb.ids().iter().all(|&v| v == NO_ID));
    }

    #[test]
    fn faces_meeting_at_an_edge_are_shaded_apart() {
        let gear = PartKind::Gear.mesh().unwrap();
        let cam = Pose::look_at(Vec3::new(0.0, -60.0, 300.0), Vec3::ZERO, Vec3::Y, 0.0).unwrap();
        let i = Intrinsics {
            width: 160,
            height: 160,
            fx: 400.0,
            fy: 400.0,
            cx: 80.0,
            cy: 80.0,
        };
        let mut fb = Framebuffer::default();
        fb.reset(160, 160, [0.0; 3]);
        fb.draw_mesh(&gear, &cam, &cam, &i, [1.0; 3], &Lighting::default(), 3);
        let mut shades: Vec<u32> = fb
            .colour()
            .chunks(3)
            .zip(fb.ids())
            .filter(|(_, &id)| id == 3)
            .map(|(c, _)| (c[0] * 1000.0) as u32)
            .collect();
        shades.sort_unstable();
        shades.dedup();
        assert!(
            shades.len() >= 3,
            "top, walls and hub get different shades: {shades:?}"
        );
    }

    #[test]
    fn the_srgb_table_encodes_exactly_as_powf() {
        let table = SrgbTable::new();
        let near_steps = table.steps.iter().flat_map(|t| {
            let b = t.to_bits();
            (b.saturating_sub(3000)..b + 3000).map(f32::from_bits)
        });
        let sweep = (0..=200_000).map(|k| k as f32 / 200_000.0);
        let odd = [
            -1.0,
            -0.0,
            0.0,
            1.0,
            1.5,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for c in near_steps.chain(sweep).chain(odd) {
            assert_eq!(table.encode(c), encode_srgb(c), "{c:e}");
        }
    }

    #[test]
    fn downsampling_averages_and_keeps_the_majority_id() {
        let mut fb = Framebuffer::default();
        fb.reset(64, 48, [0.0; 3]);
        let light = Lighting::default();
        fb.draw_mesh(
            &square(100.0, 10.0),
            &Pose::IDENTITY,
            &Pose::IDENTITY,
            &camera(),
            [1.0; 3],
            &light,
            5,
        );
        let small = fb.downsampled(2);
        assert_eq!((small.width(), small.height()), (32, 24));
        assert_eq!(small.ids().iter().filter(|&&v| v == 5).count(), 36);
    }

    use proptest::prelude::*;

    proptest! {
        /// Clipping each row to its span changes no pixel: thin, huge, tilted, edge-on and
        /// off-frame triangles drawn both ways give the same colour, depth and ids, bit for bit.
        #[test]
        fn row_spans_draw_exactly_what_the_whole_box_draws(
            corners in proptest::array::uniform3((-80.0f32..80.0, -80.0f32..80.0, 20.0f32..400.0)),
            thin in 0.0f32..1.0,
        ) {
            let mut cam = corners.map(|(x, y, z)| Vec3::new(x, y, z));
            // Squash some triangles towards a line, where the spans are narrowest.
            cam[2] = cam[0].lerp(cam[2], thin * thin);
            let mut clipped = Framebuffer::default();
            clipped.reset(64, 48, [0.1; 3]);
            let mut whole = clipped.clone();
            clipped.fill_triangle_rows(cam, &camera(), [0.5, 0.6, 0.7], 3, true);
            whole.fill_triangle_rows(cam, &camera(), [0.5, 0.6, 0.7], 3, false);
            prop_assert_eq!(clipped.ids(), whole.ids());
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&clipped.inv_depth), bits(&whole.inv_depth));
            prop_assert_eq!(bits(clipped.colour()), bits(whole.colour()));
        }
    }
}
