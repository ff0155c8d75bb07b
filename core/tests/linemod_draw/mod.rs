//! Synthetic scenes for the LINEMOD tests and bench: a textured background and "parts" made
//! of filled polygons and ellipses of different colours, at any place and rotation.
#![allow(dead_code)]

use hrc_core::image::{ImageView, PixelFormat, Plane};

/// An RGB8 image with a mask of what was drawn as a part.
pub(crate) struct Canvas {
    pub(crate) w: usize,
    pub(crate) h: usize,
    pub(crate) px: Vec<u8>,
    pub(crate) mask: Plane<u8>,
}

/// A small deterministic hash (for textures and noise).
fn hash(mut v: u64) -> u64 {
    v ^= v >> 33;
    v = v.wrapping_mul(0xff51_afd7_ed55_8ccd);
    v ^= v >> 33;
    v = v.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    v ^ (v >> 33)
}

impl Canvas {
    /// A black canvas.
    pub(crate) fn black(w: usize, h: usize) -> Canvas {
        let mut mask = Plane::default();
        mask.reset(w, h, 0);
        Canvas {
            w,
            h,
            px: vec![0; w * h * 3],
            mask,
        }
    }

    /// A textured background: soft diagonal bands plus fine grain, different per `seed`.
    pub(crate) fn textured(w: usize, h: usize, seed: u64) -> Canvas {
        let mut c = Canvas::black(w, h);
        let phase = (seed % 97) as f32;
        for y in 0..h {
            for x in 0..w {
                let band = 20.0 * (((x + 2 * y) as f32 + phase) / 37.0).sin();
                let grain = (hash(seed ^ ((y * w + x) as u64) << 8) % 24) as f32 - 12.0;
                let v = 110.0 + band + grain;
                let i = (y * w + x) * 3;
                c.px[i] = v as u8;
                c.px[i + 1] = (v * 0.9) as u8;
                c.px[i + 2] = (v * 0.8 + 10.0) as u8;
            }
        }
        c
    }

    /// The image as a view.
    pub(crate) fn view(&self) -> ImageView<'_> {
        ImageView::packed(&self.px, self.w as u32, self.h as u32, PixelFormat::Rgb8).unwrap()
    }

    fn put(&mut self, x: usize, y: usize, rgb: [u8; 3]) {
        let i = (y * self.w + x) * 3;
        self.px[i..i + 3].copy_from_slice(&rgb);
        self.mask.data[y * self.w + x] = 255;
    }

    /// Fills the polygon `pts` (pixel centres inside by the even-odd rule).
    pub(crate) fn polygon(&mut self, pts: &[(f32, f32)], rgb: [u8; 3]) {
        let (x0, x1) = pts
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        for y in (y0.floor().max(0.0) as usize)..=(y1.ceil().max(0.0) as usize).min(self.h - 1) {
            for x in (x0.floor().max(0.0) as usize)..=(x1.ceil().max(0.0) as usize).min(self.w - 1)
            {
                let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
                let mut inside = false;
                let mut j = pts.len() - 1;
                for i in 0..pts.len() {
                    let (a, b) = (pts[i], pts[j]);
                    if (a.1 > py) != (b.1 > py) && px < (b.0 - a.0) * (py - a.1) / (b.1 - a.1) + a.0
                    {
                        inside = !inside;
                    }
                    j = i;
                }
                if inside {
                    self.put(x, y, rgb);
                }
            }
        }
    }

    /// Adds uniform noise of ±`amp` to every channel.
    pub(crate) fn noise(&mut self, amp: i32, seed: u64) {
        for (i, v) in self.px.iter_mut().enumerate() {
            let n = (hash(seed.wrapping_mul(31) ^ i as u64) % (2 * amp as u64 + 1)) as i32 - amp;
            *v = (i32::from(*v) + n).clamp(0, 255) as u8;
        }
    }

    /// Clears the mask (to draw a part on a scene without keeping its mask).
    pub(crate) fn clear_mask(&mut self) {
        self.mask.data.iter_mut().for_each(|m| *m = 0);
    }
}

/// Points of an ellipse with radii (rx, ry), as a polygon of 48 sides.
fn ellipse(rx: f32, ry: f32, cx: f32, cy: f32) -> Vec<(f32, f32)> {
    (0..48)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / 48.0;
            (cx + rx * a.cos(), cy + ry * a.sin())
        })
        .collect()
}

/// Draws part `kind` (0, 1, 2: different shapes and colours) centred at (cx, cy), rotated by
/// `deg` degrees, about 80 px across.
pub(crate) fn part(c: &mut Canvas, kind: usize, cx: f32, cy: f32, deg: f32) {
    let (s, co) = deg.to_radians().sin_cos();
    let tf = |pts: Vec<(f32, f32)>| -> Vec<(f32, f32)> {
        pts.into_iter()
            .map(|(x, y)| (cx + x * co - y * s, cy + x * s + y * co))
            .collect()
    };
    match kind % 3 {
        0 => {
            // An L-shaped bracket with a round boss and a slot.
            c.polygon(
                &tf(vec![
                    (-40.0, -30.0),
                    (10.0, -30.0),
                    (10.0, 0.0),
                    (40.0, 0.0),
                    (40.0, 30.0),
                    (-40.0, 30.0),
                ]),
                [200, 60, 50],
            );
            c.polygon(&tf(ellipse(12.0, 12.0, -20.0, 5.0)), [240, 220, 60]);
            c.polygon(
                &tf(vec![(15.0, 8.0), (35.0, 8.0), (35.0, 20.0), (15.0, 20.0)]),
                [40, 40, 160],
            );
        }
        1 => {
            // A triangle with an elliptical window.
            c.polygon(
                &tf(vec![(-40.0, 32.0), (0.0, -40.0), (40.0, 32.0)]),
                [50, 170, 70],
            );
            c.polygon(&tf(ellipse(14.0, 8.0, 0.0, 12.0)), [230, 230, 230]);
        }
        _ => {
            // A pentagon plate with two holes.
            let pent: Vec<_> = (0..5)
                .map(|i| {
                    let a = (i as f32 * 72.0 - 90.0).to_radians();
                    (38.0 * a.cos(), 38.0 * a.sin())
                })
                .collect();
            c.polygon(&tf(pent), [60, 120, 210]);
            c.polygon(&tf(ellipse(7.0, 7.0, -12.0, 4.0)), [20, 20, 20]);
            c.polygon(&tf(ellipse(7.0, 7.0, 12.0, 4.0)), [250, 160, 40]);
        }
    }
}

/// The inclusive bounding box's top-left of the mask.
pub(crate) fn mask_origin(m: &Plane<u8>) -> (i32, i32) {
    let mut o = (i32::MAX, i32::MAX);
    for y in 0..m.height {
        for x in 0..m.width {
            if m.data[y * m.width + x] != 0 {
                o = (o.0.min(x as i32), o.1.min(y as i32));
            }
        }
    }
    o
}

/// A part rendered alone on black, at the centre of a `size`² image (a rendered template).
pub(crate) fn rendered(kind: usize, deg: f32, size: usize) -> Canvas {
    let mut c = Canvas::black(size, size);
    part(&mut c, kind, size as f32 / 2.0, size as f32 / 2.0, deg);
    c
}
