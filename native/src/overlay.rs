//! Draws an observation over its frame (for `classify --overlay` and debugging).

use hrc_core::image::Plane;
use hrc_core::recognizer::{Observation, Verdict};

struct Canvas<'a> {
    px: &'a mut [u8],
    w: i64,
    h: i64,
}

impl Canvas<'_> {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < self.w && y < self.h {
            let i = ((y * self.w + x) * 3) as usize;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, a: [f32; 2], b: [f32; 2], c: [u8; 3]) {
        let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()) as i64).max(1);
        for i in 0..=n {
            let t = i as f32 / n as f32;
            let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            self.put(x as i64, y as i64, c);
            self.put(x as i64 + 1, y as i64, c);
        }
    }
    fn rect(&mut self, b: [u32; 4], c: [u8; 3]) {
        let (x0, y0, x1, y1) = (b[0] as f32, b[1] as f32, b[2] as f32, b[3] as f32);
        self.line([x0, y0], [x1, y0], c);
        self.line([x1, y0], [x1, y1], c);
        self.line([x1, y1], [x0, y1], c);
        self.line([x0, y1], [x0, y0], c);
    }
    fn circle(&mut self, centre: [f32; 2], r: f32, c: [u8; 3]) {
        let n = (r * 7.0).max(16.0) as i64;
        for i in 0..n {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            self.put(
                (centre[0] + r * a.cos()) as i64,
                (centre[1] + r * a.sin()) as i64,
                c,
            );
        }
    }
}

/// Tints skin pixels and draws candidates, the closer look's crop, contour, palm, wrist and
/// segments into `rgb`.
pub fn draw(
    rgb: &mut [u8],
    w: u32,
    h: u32,
    obs: &Observation,
    mask: (&Plane<u8>, u32),
    truth_box: Option<[u32; 4]>,
) {
    let (m, s) = mask;
    for y in 0..h as usize {
        for x in 0..w as usize {
            let (mx, my) = (x / s as usize, y / s as usize);
            if mx < m.width && my < m.height && m.data[my * m.width + mx] != 0 {
                let i = (y * w as usize + x) * 3;
                rgb[i] = rgb[i] / 2 + 100;
                rgb[i + 1] /= 2;
                rgb[i + 2] = rgb[i + 2] / 2 + 60;
            }
        }
    }
    let mut c = Canvas {
        px: rgb,
        w: i64::from(w),
        h: i64::from(h),
    };
    for cand in &obs.candidates {
        let col = match cand.verdict {
            Verdict::Chosen => [0, 255, 0],
            Verdict::FaceLike => [255, 128, 0],
            _ => [128, 128, 128],
        };
        c.rect(cand.bbox, col);
    }
    if let Some(b) = truth_box {
        c.rect(b, [255, 255, 255]);
    }
    // The crop of the closer look at a small hand (its candidates are the ones drawn; the
    // tinted mask is the whole frame's, coarser).
    if let Some(look) = obs.closer_look {
        c.rect(look.crop, [0, 160, 255]);
    }
    if let Some(hand) = &obs.hand {
        for p in hand.contour.windows(2) {
            c.line(p[0], p[1], [255, 255, 0]);
        }
        c.circle(hand.palm_centre, hand.palm_radius, [0, 128, 255]);
        c.circle(hand.palm_centre, hand.circle_radius, [0, 255, 255]);
        c.line(hand.wrist[0], hand.wrist[1], [255, 0, 255]);
        for seg in &hand.segments {
            c.line(
                hand.palm_centre,
                seg.tip,
                if seg.thumb { [255, 0, 0] } else { [0, 255, 0] },
            );
        }
    }
}
