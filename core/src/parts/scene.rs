//! Synthetic table scenes with ground truth: the parts on a table seen by the table camera,
//! some absent or half hidden (by each other, by an arm and hand reaching in), clutter on
//! the table, varied lighting and sensor noise, and an optional depth frame. The test
//! instrument of the parts detector: a seed fixes the scene and its bytes on every target.

use alloc::vec::Vec;
use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::builtin::PartKind;
use super::camera::{CameraCalibration, Intrinsics, Pose};
use super::mesh::{Mesh, MeshBuilder};
use super::render::{Framebuffer, Lighting, SrgbTable, NO_ID};
use crate::synth::rng::SplitMix64;

/// The region of the table parts are placed in (table frame, millimetres): seen at most
/// about 22° from the zenith by the default camera, where the default templates apply.
pub const PLACEMENT_X_MM: (f32, f32) = (-130.0, 130.0);
/// See [`PLACEMENT_X_MM`].
pub const PLACEMENT_Y_MM: (f32, f32) = (-110.0, 90.0);

/// A part is visible when at least this fraction of its unoccluded pixels is seen.
pub const VISIBLE_FRACTION: f32 = 0.5;

const TABLE_ID: u8 = 10;
const CLUTTER_ID: u8 = 20;
const ARM_ID: u8 = 30;

/// Margin of the truth's part-alone canvas around the frame, pixels: the largest part
/// fits in it, so its pixels outside the frame are counted as hidden.
const PAD: usize = 256;

/// Render supersampling: edges anti-aliased like a real lens and sensor.
const SUPERSAMPLE: usize = 2;

/// The built-in parts' meshes, built once and reused for every frame.
#[derive(Debug, Clone)]
pub struct PartMeshes {
    meshes: [Mesh; 3],
}

impl PartMeshes {
    /// Builds the three built-in meshes; `None` only if a built-in mesh were invalid.
    #[must_use]
    pub fn built_in() -> Option<PartMeshes> {
        Some(PartMeshes {
            meshes: [
                PartKind::Gear.mesh().ok()?,
                PartKind::Shaft.mesh().ok()?,
                PartKind::Base.mesh().ok()?,
            ],
        })
    }

    /// The mesh of `part`.
    #[must_use]
    pub fn get(&self, part: PartKind) -> &Mesh {
        &self.meshes[part_index(part)]
    }
}

fn part_index(part: PartKind) -> usize {
    match part {
        PartKind::Gear => 0,
        PartKind::Shaft => 1,
        PartKind::Base => 2,
    }
}

fn part_id(part: PartKind) -> u8 {
    part_index(part) as u8 + 1
}

/// A part placed on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    /// Which part.
    pub part: PartKind,
    /// Position on the table, millimetres.
    pub x_mm: f32,
    /// Position on the table, millimetres.
    pub y_mm: f32,
    /// Rotation about the table normal, degrees.
    pub yaw_deg: f32,
}

/// A box or cylinder standing on the table, or an arm reaching over it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Prop {
    /// A box: centre, half sizes, yaw, colour.
    Block {
        centre: Vec2,
        half: Vec3,
        yaw_deg: f32,
        colour: [f32; 3],
    },
    /// A cylinder (a cup, a roll of tape).
    Can {
        centre: Vec2,
        radius: f32,
        height: f32,
        colour: [f32; 3],
    },
    /// A forearm from `from` to the hand at `to` (table frame, above the table).
    Arm {
        from: Vec3,
        to: Vec3,
        radius: f32,
        colour: [f32; 3],
    },
}

/// Everything one table frame shows.
#[derive(Debug, Clone, PartialEq)]
pub struct TableScene {
    /// The camera.
    pub camera: CameraCalibration,
    /// The parts on the table (absent parts are not listed).
    pub placements: Vec<Placement>,
    backdrop: Backdrop,
    seed: u64,
}

/// How a scene looks apart from its parts: clutter (and arms) on the table, the lights,
/// the table's colour and the sensor's noise.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Backdrop {
    /// Boxes, cans and arms.
    props: Vec<Prop>,
    lighting: Lighting,
    table_colour: [f32; 3],
    /// Per-pixel noise, 8-bit levels (standard deviation).
    noise: f32,
}

impl Backdrop {
    /// Clutter away from `footprints` (each a centre and radius on the table; the clutter's
    /// own are added), then the look: lights, table colour, noise.
    pub(crate) fn sample(rng: &mut SplitMix64, footprints: &mut Vec<(Vec2, f32)>) -> Backdrop {
        let props = sample_clutter(rng, footprints);
        Backdrop::with_props(rng, props)
    }

    /// Lights, table colour and noise drawn from `rng` for these props.
    fn with_props(rng: &mut SplitMix64, props: Vec<Prop>) -> Backdrop {
        let az = rng.range(0.0, core::f32::consts::TAU);
        let el = rng.range(0.9, 1.35);
        let lighting = Lighting {
            key_direction: Vec3::new(
                libm::cosf(el) * libm::cosf(az),
                libm::cosf(el) * libm::sinf(az),
                libm::sinf(el),
            ),
            key: rng.range(0.55, 0.85),
            ambient: rng.range(0.2, 0.4),
        };
        let grey = rng.range(0.35, 0.8);
        let table_colour = [
            grey * rng.range(0.85, 1.1),
            grey * rng.range(0.85, 1.0),
            grey * rng.range(0.75, 0.95),
        ];
        Backdrop {
            props,
            lighting,
            table_colour,
            noise: rng.range(1.0, 5.0),
        }
    }
}

/// A mesh in the table frame drawn into a scene as an arm or hand: it hides parts, it is
/// not one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Extra<'a> {
    /// The surface, table frame.
    pub(crate) mesh: &'a Mesh,
    /// Linear RGB, 0–1.
    pub(crate) colour: [f32; 3],
}

/// How much of a part a rendered frame shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Coverage {
    /// See [`PartTruth::visible_fraction`].
    pub(crate) fraction: f32,
    /// See [`PartTruth::box_px`].
    pub(crate) box_px: [u32; 4],
}

/// Ground truth of one part in a rendered frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PartTruth {
    /// Which part.
    pub part: PartKind,
    /// On the table and at least [`VISIBLE_FRACTION`] of it seen.
    pub visible: bool,
    /// Whether it is on the table at all.
    pub present: bool,
    /// The seen fraction of the pixels it would cover unoccluded in an unbounded frame
    /// (0 when absent): parts partly outside the frame count as partly hidden.
    pub visible_fraction: f32,
    /// Position on the table, millimetres (0 when absent).
    pub x_mm: f32,
    /// Position on the table, millimetres.
    pub y_mm: f32,
    /// Rotation about the table normal, degrees.
    pub yaw_deg: f32,
    /// Box of its unoccluded pixels inside the frame `[x0, y0, x1, y1)`, zeros when absent.
    #[serde(rename = "box")]
    pub box_px: [u32; 4],
}

/// A rendered table frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TableFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis, millimetres; 0 where nothing is seen.
    pub depth_mm: Vec<u16>,
    /// One entry per built-in part, in [`PartKind::ALL`] order.
    pub truth: Vec<PartTruth>,
}

impl TableScene {
    /// A random scene from `seed` for a `width × height` frame of the default table camera
    /// (its intrinsics scaled to the size).
    #[must_use]
    pub fn sample(seed: u64, width: u32, height: u32) -> TableScene {
        let mut rng = SplitMix64::new(seed ^ 0x7AB1_E5CE_0000_0000);
        let camera = CameraCalibration::table_camera_for(width, height);

        let mut placements: Vec<Placement> = Vec::new();
        let mut footprints: Vec<(Vec2, f32)> = Vec::new();
        // The base first: it is the largest and the others must fit beside it.
        for part in [PartKind::Base, PartKind::Gear, PartKind::Shaft] {
            if !rng.chance(0.85) {
                continue;
            }
            let radius = match part {
                PartKind::Base => 94.0,
                PartKind::Gear => 31.0,
                PartKind::Shaft => 12.0,
            };
            for _ in 0..60 {
                let c = Vec2::new(
                    rng.range(PLACEMENT_X_MM.0, PLACEMENT_X_MM.1),
                    rng.range(PLACEMENT_Y_MM.0, PLACEMENT_Y_MM.1),
                );
                if footprints
                    .iter()
                    .all(|(o, r)| (*o - c).length() > r + radius + 4.0)
                {
                    footprints.push((c, radius));
                    placements.push(Placement {
                        part,
                        x_mm: c.x,
                        y_mm: c.y,
                        yaw_deg: rng.range(-180.0, 180.0),
                    });
                    break;
                }
            }
        }

        let mut props = sample_clutter(&mut rng, &mut footprints);
        // An arm reaching in from the operator's side (−y) or a side, over a part or not.
        if rng.chance(0.4) {
            let target = match placements.get(rng.below(placements.len() as u32 + 1) as usize) {
                Some(p) => {
                    Vec2::new(p.x_mm, p.y_mm)
                        + Vec2::new(rng.range(-40.0, 40.0), rng.range(-40.0, 40.0))
                }
                None => Vec2::new(rng.range(-150.0, 150.0), rng.range(-120.0, 100.0)),
            };
            let side = rng.below(3);
            let from = match side {
                0 => Vec2::new(target.x + rng.range(-80.0, 80.0), -420.0),
                1 => Vec2::new(-480.0, target.y + rng.range(-80.0, 80.0)),
                _ => Vec2::new(480.0, target.y + rng.range(-80.0, 80.0)),
            };
            let skin = [
                rng.range(0.55, 0.85),
                rng.range(0.35, 0.6),
                rng.range(0.25, 0.45),
            ];
            let h = rng.range(40.0, 140.0);
            props.push(Prop::Arm {
                from: from.extend(h + 60.0),
                to: target.extend(h),
                radius: rng.range(30.0, 45.0),
                colour: skin,
            });
        }

        let backdrop = Backdrop::with_props(&mut rng, props);
        TableScene {
            camera,
            placements,
            backdrop,
            seed,
        }
    }

    /// Renders the scene and its ground truth.
    #[must_use]
    pub fn render(&self, meshes: &PartMeshes) -> TableFrame {
        let posed: Vec<(PartKind, Pose)> = self
            .placements
            .iter()
            .map(|p| (p.part, Pose::on_table(p.x_mm, p.y_mm, p.yaw_deg)))
            .collect();
        let noise_seed = self.seed ^ 0x0015_E000_0000_0001;
        let (mut frame, coverage) = render_scene(
            &self.camera,
            &self.backdrop,
            &posed,
            &[],
            meshes,
            noise_seed,
            TruthCanvas::Padded,
        );
        frame.truth = PartKind::ALL
            .iter()
            .map(|&part| {
                let found = self
                    .placements
                    .iter()
                    .zip(&coverage)
                    .find(|(p, _)| p.part == part);
                match found {
                    Some((p, c)) => PartTruth {
                        part,
                        visible: c.fraction >= VISIBLE_FRACTION,
                        present: true,
                        visible_fraction: c.fraction,
                        x_mm: p.x_mm,
                        y_mm: p.y_mm,
                        yaw_deg: p.yaw_deg,
                        box_px: c.box_px,
                    },
                    None => PartTruth {
                        part,
                        visible: false,
                        present: false,
                        visible_fraction: 0.0,
                        x_mm: 0.0,
                        y_mm: 0.0,
                        yaw_deg: 0.0,
                        box_px: [0; 4],
                    },
                }
            })
            .collect();
        frame
    }
}

/// Renders `parts` (each at its part-to-table pose) and `extras` over `backdrop` through
/// `camera`: the frame (its `truth` left empty) and each part's [`Coverage`], in the order
/// of `parts`. `noise_seed` fixes the sensor noise.
pub(crate) fn render_scene(
    camera: &CameraCalibration,
    backdrop: &Backdrop,
    parts: &[(PartKind, Pose)],
    extras: &[Extra<'_>],
    meshes: &PartMeshes,
    noise_seed: u64,
    canvas: TruthCanvas,
) -> (TableFrame, Vec<Coverage>) {
    let intr = camera.intrinsics;
    let (w, h) = (intr.width as usize, intr.height as usize);
    let big = intr.scaled(SUPERSAMPLE as f32);
    let table_to_camera = camera.table_to_camera();
    let mut fb = Framebuffer::default();
    fb.reset(w * SUPERSAMPLE, h * SUPERSAMPLE, [0.0; 3]);
    let light = &backdrop.lighting;
    if let Some(table) = table_mesh() {
        fb.draw_mesh(
            &table,
            &table_to_camera,
            &table_to_camera,
            &big,
            backdrop.table_colour,
            light,
            TABLE_ID,
        );
    }
    for prop in &backdrop.props {
        if let Some((mesh, colour, id)) = prop_mesh(prop) {
            fb.draw_mesh(
                &mesh,
                &table_to_camera,
                &table_to_camera,
                &big,
                colour,
                light,
                id,
            );
        }
    }
    for e in extras {
        fb.draw_mesh(
            e.mesh,
            &table_to_camera,
            &table_to_camera,
            &big,
            e.colour,
            light,
            ARM_ID,
        );
    }
    for (part, pose) in parts {
        let to_cam = table_to_camera.then_after(pose);
        fb.draw_mesh(
            meshes.get(*part),
            &to_cam,
            &table_to_camera,
            &big,
            part.colour(),
            light,
            part_id(*part),
        );
    }

    // Truth: each part alone on a canvas larger than the frame by PAD on every side, to
    // count the pixels it would cover unoccluded (outside the frame counts as hidden).
    let pad = PAD * SUPERSAMPLE;
    let (bw, bh) = (w * SUPERSAMPLE, h * SUPERSAMPLE);
    let mut padded = big;
    padded.cx += pad as f32;
    padded.cy += pad as f32;
    let mut coverage = Vec::with_capacity(parts.len());
    let mut alone = Framebuffer::default();
    let (pw, ph) = (bw + 2 * pad, bh + 2 * pad);
    for (part, pose) in parts {
        let to_cam = table_to_camera.then_after(pose);
        let mesh = meshes.get(*part);
        // The canvas: the whole padded one, or the part's box in it.
        let (ox, oy, cw, ch) = match canvas {
            TruthCanvas::Padded => None,
            TruthCanvas::Cropped => projected_box(mesh, &to_cam, &padded, pw, ph),
        }
        .unwrap_or((0, 0, pw, ph));
        let mut crop = padded;
        if (ox, oy) != (0, 0) {
            crop.cx -= ox as f32;
            crop.cy -= oy as f32;
        }
        alone.reset(cw, ch, [0.0; 3]);
        alone.draw_mesh(mesh, &to_cam, &table_to_camera, &crop, [1.0; 3], light, 1);
        let id = part_id(*part);
        let (mut total, mut seen) = (0u32, 0u32);
        let mut bx = [u32::MAX, u32::MAX, 0, 0];
        for (i, &a) in alone.ids().iter().enumerate() {
            if a != 1 {
                continue;
            }
            total += 1;
            let (x, y) = (i % cw + ox, i / cw + oy);
            if x < pad || y < pad || x >= pad + bw || y >= pad + bh {
                continue;
            }
            let (x, y) = (x - pad, y - pad);
            seen += u32::from(fb.ids().get(y * bw + x) == Some(&id));
            let (x, y) = (x as u32, y as u32);
            bx = [
                bx[0].min(x),
                bx[1].min(y),
                bx[2].max(x + 1),
                bx[3].max(y + 1),
            ];
        }
        let fraction = if total > 0 {
            seen as f32 / total as f32
        } else {
            0.0
        };
        let ss = SUPERSAMPLE as u32;
        let box_px = if bx[0] != u32::MAX {
            [
                bx[0] / ss,
                bx[1] / ss,
                bx[2].div_ceil(ss),
                bx[3].div_ceil(ss),
            ]
        } else {
            [0; 4]
        };
        coverage.push(Coverage { fraction, box_px });
    }

    let fb = fb.downsampled(SUPERSAMPLE);
    let srgb = SrgbTable::new();
    let cam_to_table = camera.table_to_camera().inverse();
    let mut rgb = Vec::with_capacity(w * h * 3);
    let mut rng = SplitMix64::new(noise_seed);
    let mut depth_mm = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut c = [
                fb.colour()[3 * i],
                fb.colour()[3 * i + 1],
                fb.colour()[3 * i + 2],
            ];
            if fb.ids()[i] == TABLE_ID {
                // Wood-like grain along the table's x axis, in table coordinates.
                let uv = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                if let Some(p) = table_point(&cam_to_table, &intr, uv) {
                    let g = 1.0 + 0.06 * libm::sinf(p.y * 0.21 + 2.0 * libm::sinf(p.x * 0.013));
                    c = c.map(|v| v * g);
                }
            }
            for v in &mut c {
                let n = (rng.unit() + rng.unit() + rng.unit() - 1.5) * 2.0 * backdrop.noise;
                *v = (srgb.encode(*v) as f32 + n).clamp(0.0, 255.0);
            }
            rgb.extend(c.iter().map(|&v| (v + 0.5) as u8));
            let d = fb.depth_mm(x, y).unwrap_or(0.0);
            depth_mm.push(if fb.ids()[i] == NO_ID {
                0
            } else {
                (d + 0.5).min(65535.0) as u16
            });
        }
    }
    let frame = TableFrame {
        width: w as u32,
        height: h as u32,
        rgb,
        depth_mm,
        truth: Vec::new(),
    };
    (frame, coverage)
}

/// [`CameraCalibration::table_point`] at height 0 with the camera-to-table transform
/// computed once: the same operations, the same bits.
fn table_point(cam_to_table: &Pose, intrinsics: &Intrinsics, uv: Vec2) -> Option<Vec3> {
    let origin = cam_to_table.translation;
    let dir = cam_to_table.rotation * intrinsics.ray(uv);
    if dir.z.abs() < 1e-6 {
        return None;
    }
    let s = (0.0 - origin.z) / dir.z;
    (s > 0.0).then(|| origin + dir * s)
}

/// Where [`render_scene`] renders each part alone to count the pixels it would cover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TruthCanvas {
    /// The frame padded by [`PAD`] on every side: the table scenes' truth, bit for bit.
    Padded,
    /// Only the part's projected box within that padded frame: the same count up to the
    /// rounding of a shifted principal point, and far less to clear per part.
    Cropped,
}

/// The box `(x0, y0, width, height)` of `mesh`'s projected vertices within a `pw × ph`
/// canvas, a pixel of margin around; `None` when a vertex is behind the camera or nothing
/// falls in the canvas (the caller then uses the whole canvas).
fn projected_box(
    mesh: &Mesh,
    to_cam: &Pose,
    intrinsics: &Intrinsics,
    pw: usize,
    ph: usize,
) -> Option<(usize, usize, usize, usize)> {
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for p in mesh.positions() {
        let c = to_cam.apply(*p);
        if c.z < 1.0 {
            return None;
        }
        let uv = intrinsics.project(c)?;
        lo = lo.min(uv);
        hi = hi.max(uv);
    }
    let x0 = libm::floorf(lo.x - 1.0).max(0.0);
    let y0 = libm::floorf(lo.y - 1.0).max(0.0);
    let x1 = libm::ceilf(hi.x + 1.0).min(pw as f32);
    let y1 = libm::ceilf(hi.y + 1.0).min(ph as f32);
    if !(x1 > x0 && y1 > y0) {
        return None;
    }
    // All four are in [0, pw] × [0, ph]: the casts are in range.
    let (x0, y0) = (x0 as usize, y0 as usize);
    Some((x0, y0, x1 as usize - x0, y1 as usize - y0))
}

/// Up to four boxes and cans on the table away from `footprints` (theirs are added).
fn sample_clutter(rng: &mut SplitMix64, footprints: &mut Vec<(Vec2, f32)>) -> Vec<Prop> {
    let mut props = Vec::new();
    for _ in 0..rng.below(5) {
        let c = Vec2::new(rng.range(-260.0, 260.0), rng.range(-200.0, 190.0));
        let colour = [
            rng.range(0.1, 0.9),
            rng.range(0.1, 0.9),
            rng.range(0.1, 0.9),
        ];
        let radius = rng.range(12.0, 35.0);
        if footprints
            .iter()
            .any(|(o, r)| (*o - c).length() < r + radius + 4.0)
        {
            continue;
        }
        footprints.push((c, radius));
        if rng.chance(0.5) {
            let half = Vec3::new(
                radius * 0.7,
                radius * rng.range(0.3, 0.7),
                rng.range(2.0, 20.0),
            );
            props.push(Prop::Block {
                centre: c,
                half,
                yaw_deg: rng.range(0.0, 180.0),
                colour,
            });
        } else {
            props.push(Prop::Can {
                centre: c,
                radius,
                height: rng.range(10.0, 80.0),
                colour,
            });
        }
    }
    props
}

/// The table top: a large flat square at z = 0.
fn table_mesh() -> Option<Mesh> {
    let mut b = MeshBuilder::default();
    let s = 2000.0;
    b.quad(
        Vec3::new(-s, -s, 0.0),
        Vec3::new(s, -s, 0.0),
        Vec3::new(s, s, 0.0),
        Vec3::new(-s, s, 0.0),
    );
    b.build().ok()
}

fn prop_mesh(prop: &Prop) -> Option<(Mesh, [f32; 3], u8)> {
    let mut b = MeshBuilder::default();
    let (colour, id) = match *prop {
        Prop::Block {
            centre,
            half,
            yaw_deg,
            colour,
        } => {
            let r = Mat3::from_rotation_z(yaw_deg.to_radians());
            let corner = |sx: f32, sy: f32, z: f32| {
                r * Vec3::new(sx * half.x, sy * half.y, z) + centre.extend(0.0)
            };
            let top: Vec<Vec3> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|&(x, y)| corner(x, y, 0.0))
                .collect();
            b.wall(&top, 0.0, 2.0 * half.z, true);
            let t: Vec<Vec3> = top.iter().map(|p| p.with_z(2.0 * half.z)).collect();
            b.quad(t[0], t[1], t[2], t[3]);
            (colour, CLUTTER_ID)
        }
        Prop::Can {
            centre,
            radius,
            height,
            colour,
        } => {
            let mut m = MeshBuilder::default();
            m.revolve(
                &[(radius, 0.0), (radius, height), (radius * 0.85, height)],
                28,
            );
            let mesh = m.build().ok()?;
            let moved: Vec<Vec3> = mesh
                .positions()
                .iter()
                .map(|p| *p + centre.extend(0.0))
                .collect();
            return Some((
                Mesh::new(moved, mesh.triangles().to_vec()).ok()?,
                colour,
                CLUTTER_ID,
            ));
        }
        Prop::Arm {
            from,
            to,
            radius,
            colour,
        } => {
            // A forearm cylinder ending in a flattened hand.
            let axis = to - from;
            let len = axis.length();
            let dir = axis.try_normalize()?;
            let side = dir.cross(Vec3::Z).try_normalize()?;
            let up = side.cross(dir);
            let ring = |c: Vec3, rx: f32, ry: f32| -> Vec<Vec3> {
                (0..20)
                    .map(|k| {
                        let a = core::f32::consts::TAU * k as f32 / 20.0;
                        c + side * (rx * libm::cosf(a)) + up * (ry * libm::sinf(a))
                    })
                    .collect()
            };
            let rings = [
                ring(from, radius, radius),
                ring(from + dir * (len * 0.85), radius * 0.8, radius * 0.7),
                ring(to, radius * 1.3, radius * 0.5),
                ring(to + dir * (radius * 2.2), radius * 1.1, radius * 0.4),
            ];
            for pair in rings.windows(2) {
                for k in 0..20 {
                    let j = (k + 1) % 20;
                    b.quad(pair[0][k], pair[0][j], pair[1][j], pair[1][k]);
                }
            }
            let tip = to + dir * (radius * 2.9);
            let last = &rings[3];
            for k in 0..20 {
                b.triangle(last[k], last[(k + 1) % 20], tip);
            }
            (colour, ARM_ID)
        }
    };
    Some((b.build().ok()?, colour, id))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_is_the_same_bytes_for_the_same_seed() {
        let m = PartMeshes::built_in().unwrap();
        let a = TableScene::sample(3, 160, 120).render(&m);
        let b = TableScene::sample(3, 160, 120).render(&m);
        assert_eq!(a, b);
        assert_eq!(a.rgb.len(), 160 * 120 * 3);
        assert_eq!(a.truth.len(), 3);
    }

    #[test]
    fn an_unoccluded_part_is_visible_where_the_camera_projects_it() {
        let m = PartMeshes::built_in().unwrap();
        let mut seen = 0;
        for seed in 0..12 {
            let scene = TableScene::sample(seed, 320, 240);
            let frame = scene.render(&m);
            for t in frame.truth.iter().filter(|t| t.visible) {
                let uv = scene
                    .camera
                    .project(Vec3::new(t.x_mm, t.y_mm, 0.0))
                    .unwrap();
                let b = t.box_px;
                assert!(
                    uv.x + 2.0 >= b[0] as f32 && uv.x <= b[2] as f32 + 2.0,
                    "{t:?} at {uv}"
                );
                assert!(
                    uv.y + 2.0 >= b[1] as f32 && uv.y <= b[3] as f32 + 2.0,
                    "{t:?} at {uv}"
                );
                seen += 1;
            }
        }
        assert!(seen >= 15, "{seen}");
    }

    #[test]
    fn depth_is_the_table_distance_where_only_the_table_is_seen() {
        let m = PartMeshes::built_in().unwrap();
        let scene = TableScene::sample(5, 320, 240);
        let f = scene.render(&m);
        // The corner pixel sees the table far from the parts (or clutter, which is nearer).
        let d = f.depth_mm[0] as f32;
        assert!(d > 300.0 && d < 900.0, "{d}");
    }
}
