//! The three parts of the demonstration gear unit, built procedurally.
//!
//! Sizes (millimetres; each part's frame: z up from the face it rests on, origin there):
//!
//! | part | shape | size |
//! |---|---|---|
//! | base plate | plate with three through holes, placed asymmetrically | 160 × 100 × 8 plate, holes Ø12 at (−50, −20) and (30, 20), Ø8 at (50, −20); a 40 × 40 × 6 pad at (−50, 30) |
//! | shaft | stud standing on its threaded end: thread, collar, plain shank | thread Ø11–12 × 16, collar Ø22 × 4, shank Ø12 to 60 high |
//! | gear | spur gear, 18 teeth, module 3, a bore and a raised hub | tip Ø60, root Ø46.5, 10 thick (hub Ø22 to 12), bore Ø12.4 |
//!
//! The gear's teeth repeat every 20°, so its yaw is defined modulo 20°; the shaft is round,
//! so it has no yaw; the base plate's holes fix its yaw over the full turn.

use alloc::vec::Vec;
use core::f32::consts::TAU;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::mesh::{Mesh, MeshBuilder, MeshError};

/// One of the built-in parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PartKind {
    /// The spur gear, inserted onto the shaft.
    Gear,
    /// The threaded shaft, screwed into the base plate.
    Shaft,
    /// The base plate with its fitting holes.
    Base,
}

/// Teeth of the built-in gear.
pub const GEAR_TEETH: u32 = 18;

/// Where the shaft is screwed in: the centre of the base plate's first Ø12 hole, in the
/// plate's frame (millimetres).
pub const BASE_SCREW_HOLE: [f32; 2] = [-50.0, -20.0];

/// Through holes of the base plate: centre x, y and radius (millimetres).
const BASE_HOLES: [(f32, f32, f32); 3] =
    [(-50.0, -20.0, 6.0), (30.0, 20.0, 6.0), (50.0, -20.0, 4.0)];
/// A raised pad on the plate (x0, y0, x1, y1, height over the plate): one more feature that
/// fixes the plate's turn.
const BASE_PAD: (f32, f32, f32, f32, f32) = (-70.0, 10.0, -30.0, 50.0, 6.0);
const BASE_SIZE: (f32, f32, f32) = (160.0, 100.0, 8.0);
/// The plate's top is tiled in cells this size; a hole sits at the centre of its cell.
const BASE_CELL: f32 = 20.0;

impl PartKind {
    /// All built-in parts, in the order the outputs list them.
    pub const ALL: [PartKind; 3] = [PartKind::Gear, PartKind::Shaft, PartKind::Base];

    /// The name used on the command line and in files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            PartKind::Gear => "gear",
            PartKind::Shaft => "shaft",
            PartKind::Base => "base",
        }
    }

    /// The part for a name ("gear", "shaft", "base").
    #[must_use]
    pub fn from_name(name: &str) -> Option<PartKind> {
        PartKind::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The yaw period of the part's shape in degrees: 20 for the gear's teeth, 360 for the
    /// plate; `None` for the round shaft, whose yaw is not defined.
    #[must_use]
    pub fn yaw_period_deg(self) -> Option<f32> {
        match self {
            PartKind::Gear => Some(360.0 / GEAR_TEETH as f32),
            PartKind::Shaft => None,
            PartKind::Base => Some(360.0),
        }
    }

    /// Similarity to visibility for this part: b chosen on the tuning seeds 1000–1099 of
    /// the synthetic table scenes, where the similarities of seen and of hidden or absent
    /// parts separate (docs/measurements.md).
    #[must_use]
    pub fn visibility(self) -> crate::parts::detect::Visibility {
        let threshold = match self {
            PartKind::Gear => 60.0,
            PartKind::Shaft => 80.0,
            PartKind::Base => 60.0,
        };
        crate::parts::detect::Visibility {
            gain: 0.5,
            threshold,
        }
    }

    /// Name, yaw period and visibility, as a part library keeps them.
    #[must_use]
    pub fn info(self) -> crate::parts::detect::PartInfo<'static> {
        crate::parts::detect::PartInfo {
            name: self.name(),
            yaw_period_deg: self.yaw_period_deg(),
            visibility: self.visibility(),
        }
    }

    /// The surface colour (linear RGB, 0–1) the renderer paints it with.
    #[must_use]
    pub fn colour(self) -> [f32; 3] {
        match self {
            PartKind::Gear => [0.78, 0.60, 0.22],
            PartKind::Shaft => [0.70, 0.72, 0.76],
            PartKind::Base => [0.38, 0.50, 0.66],
        }
    }

    /// The part's mesh.
    ///
    /// # Errors
    /// Never for the built-in parts (the result is checked like any user mesh).
    pub fn mesh(self) -> Result<Mesh, MeshError> {
        let mut b = MeshBuilder::default();
        match self {
            PartKind::Gear => gear(&mut b),
            PartKind::Shaft => shaft(&mut b),
            PartKind::Base => base(&mut b),
        }
        b.build()
    }
}

/// Points of a circle of radius `r` about (cx, cy) at height z, `n` samples from angle 0.
fn circle(cx: f32, cy: f32, r: f32, z: f32, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|k| {
            let a = TAU * k as f32 / n as f32;
            Vec3::new(cx + r * libm::cosf(a), cy + r * libm::sinf(a), z)
        })
        .collect()
}

/// The boundary of the square cell of half-width `h` about (cx, cy), sampled at the same
/// angles as [`circle`] so the two form a ring.
fn square(cx: f32, cy: f32, h: f32, z: f32, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|k| {
            let a = TAU * k as f32 / n as f32;
            let (c, s) = (libm::cosf(a), libm::sinf(a));
            let r = h / c.abs().max(s.abs());
            Vec3::new(cx + r * c, cy + r * s, z)
        })
        .collect()
}

fn base(b: &mut MeshBuilder) {
    let (w, d, t) = BASE_SIZE;
    let (nx, ny) = ((w / BASE_CELL) as i32, (d / BASE_CELL) as i32);
    let h = BASE_CELL * 0.5;
    // Samples around a hole: a multiple of 8 keeps the square's corners on samples.
    let n = 32;
    for iy in 0..ny {
        for ix in 0..nx {
            let cx = -w * 0.5 + h + BASE_CELL * ix as f32;
            let cy = -d * 0.5 + h + BASE_CELL * iy as f32;
            let hole = BASE_HOLES
                .iter()
                .find(|(hx, hy, _)| (hx - cx).abs() < 1e-3 && (hy - cy).abs() < 1e-3);
            for (z, up) in [(t, true), (0.0, false)] {
                match hole {
                    Some(&(_, _, r)) => {
                        b.ring(&square(cx, cy, h, z, n), &circle(cx, cy, r, z, n), up);
                    }
                    None => {
                        let c = |x: f32, y: f32| Vec3::new(cx + x, cy + y, z);
                        if up {
                            b.quad(c(-h, -h), c(h, -h), c(h, h), c(-h, h));
                        } else {
                            b.quad(c(-h, -h), c(-h, h), c(h, h), c(h, -h));
                        }
                    }
                }
            }
            if let Some(&(_, _, r)) = hole {
                b.wall(&circle(cx, cy, r, 0.0, n), 0.0, t, false);
            }
        }
    }
    let corners = [
        Vec3::new(-w * 0.5, -d * 0.5, 0.0),
        Vec3::new(w * 0.5, -d * 0.5, 0.0),
        Vec3::new(w * 0.5, d * 0.5, 0.0),
        Vec3::new(-w * 0.5, d * 0.5, 0.0),
    ];
    b.wall(&corners, 0.0, t, true);
    let (x0, y0, x1, y1, ph) = BASE_PAD;
    let pad = [
        Vec3::new(x0, y0, t),
        Vec3::new(x1, y0, t),
        Vec3::new(x1, y1, t),
        Vec3::new(x0, y1, t),
    ];
    b.wall(&pad, t, t + ph, true);
    let top = pad.map(|p| p.with_z(t + ph));
    b.quad(top[0], top[1], top[2], top[3]);
}

fn shaft(b: &mut MeshBuilder) {
    // Thread: a zigzag profile, pitch 2 mm, crest Ø12, root Ø11, 16 mm long; a chamfer at
    // the tip it stands on; collar; shank.
    let mut profile: Vec<(f32, f32)> = Vec::new();
    profile.push((5.0, 0.0));
    let mut z = 0.5;
    while z < 16.0 {
        profile.push((6.0, z));
        profile.push((5.5, z + 1.0));
        z += 2.0;
    }
    profile.extend_from_slice(&[(5.5, 16.0), (11.0, 16.0), (11.0, 20.0), (6.0, 20.0)]);
    profile.extend_from_slice(&[(6.0, 59.0), (5.0, 60.0)]);
    b.revolve(&profile, 32);
}

/// The gear outline's radius at angle `a`: trapezoidal teeth between root and tip.
fn gear_radius(a: f32) -> f32 {
    let (root, tip) = (23.25, 30.0);
    let pitch = TAU / GEAR_TEETH as f32;
    let u = super::rem_euclid(a / pitch, 1.0); // 0..1 within one tooth period
                                               // Root land 0–0.3, rising flank 0.3–0.4, top land 0.4–0.6, falling flank 0.6–0.7.
    let f = if u < 0.3 {
        0.0
    } else if u < 0.4 {
        (u - 0.3) / 0.1
    } else if u < 0.6 {
        1.0
    } else if u < 0.7 {
        (0.7 - u) / 0.1
    } else {
        0.0
    };
    root + (tip - root) * f
}

fn gear(b: &mut MeshBuilder) {
    let t = 10.0;
    let n = GEAR_TEETH as usize * 10;
    let outline = |z: f32| -> Vec<Vec3> {
        (0..n)
            .map(|k| {
                let a = TAU * k as f32 / n as f32;
                let r = gear_radius(a);
                Vec3::new(r * libm::cosf(a), r * libm::sinf(a), z)
            })
            .collect()
    };
    let bore = 6.2;
    b.ring(&outline(t), &circle(0.0, 0.0, bore, t, n), true);
    b.ring(&outline(0.0), &circle(0.0, 0.0, bore, 0.0, n), false);
    b.wall(&outline(0.0), 0.0, t, true);
    b.wall(&circle(0.0, 0.0, bore, 0.0, n), 0.0, t, false);
    // A raised hub ring on top, so the face has an inner feature the gradients can hold on to.
    let hub = [(11.0, t), (11.0, t + 2.0), (bore, t + 2.0)];
    revolve_open(b, &hub, 36);
}

/// A surface of revolution without caps (the hub's outer wall and top annulus).
fn revolve_open(b: &mut MeshBuilder, profile: &[(f32, f32)], segments: usize) {
    let at = |r: f32, z: f32, k: usize| {
        let a = TAU * k as f32 / segments as f32;
        Vec3::new(r * libm::cosf(a), r * libm::sinf(a), z)
    };
    for w in profile.windows(2) {
        let ((r0, z0), (r1, z1)) = (w[0], w[1]);
        for k in 0..segments {
            b.quad(
                at(r0, z0, k),
                at(r0, z0, k + 1),
                at(r1, z1, k + 1),
                at(r1, z1, k),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_parts_are_valid_meshes_of_the_documented_size() {
        let size = |p: PartKind| {
            let (lo, hi) = p.mesh().unwrap().bounds();
            (hi - lo, lo)
        };
        let (s, lo) = size(PartKind::Base);
        assert!((s - Vec3::new(160.0, 100.0, 14.0)).abs().max_element() < 1e-3);
        assert_eq!(lo.z, 0.0);
        let (s, _) = size(PartKind::Shaft);
        assert!((s.x - 22.0).abs() < 0.1 && (s.z - 60.0).abs() < 1e-3, "{s}");
        let (s, _) = size(PartKind::Gear);
        assert!((s.x - 60.0).abs() < 1.0 && (s.z - 12.0).abs() < 1e-3, "{s}");
    }

    #[test]
    fn gear_teeth_repeat_every_period() {
        let p = TAU / GEAR_TEETH as f32;
        for k in 0..50 {
            let a = k as f32 * 0.037;
            assert!((gear_radius(a) - gear_radius(a + p)).abs() < 1e-3);
        }
        assert_eq!(PartKind::Gear.yaw_period_deg(), Some(20.0));
    }

    #[test]
    fn names_round_trip() {
        for p in PartKind::ALL {
            assert_eq!(PartKind::from_name(p.name()), Some(p));
        }
        assert_eq!(PartKind::from_name("bolt"), None);
    }
}
