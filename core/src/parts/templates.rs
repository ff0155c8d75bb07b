//! Templates rendered from a part's mesh: viewpoints on a recursively subdivided icosahedron
//! (the upper hemisphere, as parts lie on a table), several in-plane rotations and distances.
//! Each template keeps its colour image, its mask and the pose it was rendered from.

use alloc::collections::BTreeMap;
use alloc::vec::Vec;
use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::camera::{Intrinsics, Pose};
use super::mesh::Mesh;
use super::render::{Framebuffer, Lighting};

/// Length of the part's x axis whose image the pose keeps, millimetres.
pub const AXIS_MM: f32 = 40.0;

/// Unit vertices of a recursively subdivided icosahedron, one of them at +z: 12, 42, 162, 642, … for 0, 1, 2,
/// 3, … subdivisions. Capped at 6 subdivisions (40 962 vertices).
#[must_use]
pub fn icosphere(subdivisions: u32) -> Vec<Vec3> {
    let t = (1.0 + libm::sqrtf(5.0)) * 0.5;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    // Turned about x so that vertex 5 is the zenith: the top-down view is always one.
    .map(|&(x, y, z)| Mat3::from_rotation_x(-libm::atanf(1.0 / t)) * Vec3::new(x, y, z).normalize())
    .collect();
    let mut faces: Vec<[u32; 3]> = alloc::vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions.min(6) {
        let mut midpoints: BTreeMap<(u32, u32), u32> = BTreeMap::new();
        let mut next = Vec::with_capacity(faces.len() * 4);
        for f in &faces {
            let mut mid = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                mid[k] = *midpoints.entry(key).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    (v.len() - 1) as u32
                });
            }
            next.push([f[0], mid[0], mid[2]]);
            next.push([f[1], mid[1], mid[0]]);
            next.push([f[2], mid[2], mid[1]]);
            next.push(mid);
        }
        faces = next;
    }
    v
}

/// Which templates to render.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TemplateSpec {
    /// Icosahedron subdivisions for the viewpoints.
    pub subdivisions: u32,
    /// Viewpoints at most this far from the zenith, degrees.
    pub max_tilt_deg: f32,
    /// In-plane rotation step over the full turn, degrees.
    pub inplane_step_deg: f32,
    /// Camera distances from the part, millimetres.
    pub distances_mm: Vec<f32>,
    /// The focal length the templates are rendered with, pixels: the camera that will look
    /// at the parts (scale is distance / focal).
    pub focal_px: f32,
}

impl Default for TemplateSpec {
    /// For the default table camera (600 px focal, 500 mm above the table, parts seen 0–30°
    /// from the zenith): 6 viewpoints (the zenith and a ring 15° from it) × 60 rotations ×
    /// 1 distance = 360 templates per part.
    fn default() -> TemplateSpec {
        TemplateSpec {
            subdivisions: 2,
            max_tilt_deg: 24.0,
            inplane_step_deg: 6.0,
            distances_mm: alloc::vec![510.0],
            focal_px: 600.0,
        }
    }
}

impl TemplateSpec {
    /// The default spec with the in-plane step fitted to the part's size: at level 0 a
    /// feature may move at most about one spread cell (4 px) between neighbouring
    /// rotations, else a large part falls between its templates. 6° for the gear and
    /// shaft, 4° for the base plate at the default distance.
    #[must_use]
    pub fn for_mesh(mesh: &Mesh) -> TemplateSpec {
        let spec = TemplateSpec::default();
        let (lo, hi) = mesh.bounds();
        let radius_mm = libm::hypotf(hi.x - lo.x, hi.y - lo.y) * 0.5;
        let distance = spec
            .distances_mm
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min);
        let radius_px = spec.focal_px * radius_mm / distance.max(1.0);
        let fitted = (7.2 / radius_px.max(1.0)).to_degrees();
        // A whole number of steps per turn.
        let steps = libm::ceilf(360.0 / fitted.min(spec.inplane_step_deg)).clamp(1.0, 360.0);
        TemplateSpec {
            inplane_step_deg: 360.0 / steps,
            ..spec
        }
    }
}

/// One template's viewpoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TemplateView {
    /// Index of the viewpoint among the spec's.
    pub view: u32,
    /// Angle from the zenith, degrees.
    pub tilt_deg: f32,
    /// Direction of the viewpoint about the part's z axis, degrees from its x axis.
    pub azimuth_deg: f32,
    /// In-plane rotation (camera roll), degrees.
    pub roll_deg: f32,
    /// Camera distance from the part's centre, millimetres.
    pub distance_mm: f32,
}

/// The pose a template was rendered from, and where the part's origin and x axis appear in it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TemplatePose {
    /// The viewpoint.
    #[serde(flatten)]
    pub view: TemplateView,
    /// Part-to-camera rotation, rows.
    pub rotation: [[f32; 3]; 3],
    /// Part-to-camera translation, millimetres.
    pub translation_mm: [f32; 3],
    /// Focal length rendered with, pixels.
    pub focal_px: f32,
    /// The part's origin in the template image, pixels.
    pub origin_px: [f32; 2],
    /// The point [`AXIS_MM`] along the part's x axis in the template image, pixels.
    pub x_axis_px: [f32; 2],
    /// The centre of the part's bounding box in the template image, pixels: the point the
    /// position is taken from (its error from a slightly wrong viewpoint is smallest
    /// there, amid the features).
    pub centre_px: [f32; 2],
    /// Height of that centre over the table, millimetres.
    pub centre_height_mm: f32,
}

/// A rendered template: RGB8 pixels, a mask (255 on the part) and its pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedTemplate {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major, no padding.
    pub rgb: Vec<u8>,
    /// One byte per pixel: 255 on the part, 0 elsewhere.
    pub mask: Vec<u8>,
    /// The pose it was rendered from.
    pub pose: TemplatePose,
}

/// The in-plane step and the number of rolls of `spec`.
fn rolls(spec: &TemplateSpec) -> (f32, u32) {
    let step = if spec.inplane_step_deg > 0.0 {
        spec.inplane_step_deg
    } else {
        360.0
    };
    (step, ((360.0 / step) as u32).clamp(1, 3600))
}

/// The viewing directions of `spec` (unsorted).
fn directions(spec: &TemplateSpec) -> Vec<Vec3> {
    let min_z = libm::cosf(spec.max_tilt_deg.clamp(0.0, 90.0).to_radians()) - 1e-4;
    icosphere(spec.subdivisions)
        .into_iter()
        .filter(|v| v.z >= min_z)
        .collect()
}

/// How many views [`template_views`] gives for `spec`, without making them.
#[must_use]
pub fn template_view_count(spec: &TemplateSpec) -> usize {
    directions(spec)
        .len()
        .saturating_mul(spec.distances_mm.len())
        .saturating_mul(rolls(spec).1 as usize)
}

/// The viewpoints of `spec`, in a fixed order: view by view, then distance, then roll.
#[must_use]
pub fn template_views(spec: &TemplateSpec) -> Vec<TemplateView> {
    let mut dirs = directions(spec);
    // Zenith first, then by tilt and azimuth: stable for any subdivision.
    dirs.sort_by(|a, b| {
        let key = |v: &Vec3| (-(v.z * 1e4) as i64, (libm::atan2f(v.y, v.x) * 1e4) as i64);
        key(a).cmp(&key(b))
    });
    let (step, rolls) = rolls(spec);
    let mut out = Vec::new();
    for (view, d) in dirs.iter().enumerate() {
        let tilt_deg = libm::acosf(d.z.clamp(-1.0, 1.0)).to_degrees();
        let azimuth_deg = libm::atan2f(d.y, d.x).to_degrees();
        for &distance_mm in &spec.distances_mm {
            for r in 0..rolls {
                out.push(TemplateView {
                    view: view as u32,
                    tilt_deg,
                    azimuth_deg,
                    roll_deg: r as f32 * step,
                    distance_mm,
                });
            }
        }
    }
    out
}

/// The part-to-camera pose of a viewpoint, the camera aimed at `centre` (part frame).
#[must_use]
pub fn view_pose(view: &TemplateView, centre: Vec3) -> Option<Pose> {
    let (t, a) = (view.tilt_deg.to_radians(), view.azimuth_deg.to_radians());
    let dir = Vec3::new(
        libm::sinf(t) * libm::cosf(a),
        libm::sinf(t) * libm::sinf(a),
        libm::cosf(t),
    );
    Pose::look_at(
        centre + dir * view.distance_mm,
        centre,
        Vec3::Y,
        view.roll_deg,
    )
}

/// Renders `mesh` from `view` in `colour` (the light as on the table), cropped to the
/// part with a 2-pixel margin, supersampled 3× for anti-aliased edges. `None` when the part
/// does not project in front of the camera or the view is degenerate.
#[must_use]
pub fn render_template(
    mesh: &Mesh,
    colour: [f32; 3],
    view: &TemplateView,
    focal_px: f32,
) -> Option<RenderedTemplate> {
    let (lo, hi) = mesh.bounds();
    let centre = (lo + hi) * 0.5;
    let pose = view_pose(view, centre)?;
    let unit = Intrinsics {
        width: 1,
        height: 1,
        fx: focal_px,
        fy: focal_px,
        cx: 0.0,
        cy: 0.0,
    };
    let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for &p in mesh.positions() {
        let uv = unit.project(pose.apply(p))?;
        min = min.min(uv);
        max = max.max(uv);
    }
    let margin = 2.0;
    let (x0, y0) = (libm::floorf(min.x) - margin, libm::floorf(min.y) - margin);
    let (w, h) = (
        libm::ceilf(max.x) + margin - x0,
        libm::ceilf(max.y) + margin - y0,
    );
    if !(w >= 1.0 && h >= 1.0 && w <= 4096.0 && h <= 4096.0) {
        return None;
    }
    let intrinsics = Intrinsics {
        width: w as u32,
        height: h as u32,
        fx: focal_px,
        fy: focal_px,
        cx: -x0,
        cy: -y0,
    };
    let ss = 3;
    let mut fb = Framebuffer::default();
    fb.reset(w as usize * ss, h as usize * ss, [0.0; 3]);
    let big = intrinsics.scaled(ss as f32);
    fb.draw_mesh(mesh, &pose, &pose, &big, colour, &Lighting::default(), 1);
    let fb = fb.downsampled(ss);
    let mut rgb = Vec::new();
    let mut mask = Vec::new();
    fb.to_rgb8(&mut rgb);
    fb.mask_of(1, &mut mask);
    let origin = intrinsics.project(pose.apply(Vec3::ZERO))?;
    let axis = intrinsics.project(pose.apply(Vec3::new(AXIS_MM, 0.0, 0.0)))?;
    let centre_px = intrinsics.project(pose.apply(centre))?;
    Some(RenderedTemplate {
        width: w as u32,
        height: h as u32,
        rgb,
        mask,
        pose: TemplatePose {
            view: *view,
            rotation: pose.rotation_rows(),
            translation_mm: pose.translation.into(),
            focal_px,
            origin_px: origin.into(),
            x_axis_px: axis.into(),
            centre_px: centre_px.into(),
            centre_height_mm: centre.z,
        },
    })
}

impl TemplatePose {
    /// The part-to-camera transform.
    #[must_use]
    pub fn part_to_camera(&self) -> Pose {
        Pose::from_rows(self.rotation, self.translation_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parts::builtin::PartKind;

    #[test]
    fn view_count_is_that_of_the_views() {
        for (sub, tilt, step, d) in [(2, 24.0, 30.0, 1), (1, 90.0, 7.0, 2), (0, 0.0, 0.0, 3)] {
            let spec = TemplateSpec {
                subdivisions: sub,
                max_tilt_deg: tilt,
                inplane_step_deg: step,
                distances_mm: alloc::vec![500.0; d],
                ..TemplateSpec::default()
            };
            assert_eq!(template_view_count(&spec), template_views(&spec).len());
        }
    }

    #[test]
    fn icosphere_counts_and_unit_length() {
        for (s, n) in [(0, 12), (1, 42), (2, 162), (3, 642)] {
            let v = icosphere(s);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|p| (p.length() - 1.0).abs() < 1e-5));
        }
    }

    #[test]
    fn views_lie_within_the_tilt_and_the_default_gives_over_300_per_part() {
        let spec = TemplateSpec::default();
        let views = template_views(&spec);
        assert!(views.len() >= 300, "{}", views.len());
        assert!(views.iter().all(|v| v.tilt_deg <= spec.max_tilt_deg + 0.01));
        assert_eq!(views[0].tilt_deg, 0.0);
    }

    #[test]
    fn a_template_keeps_the_pose_it_was_rendered_from() {
        let mesh = PartKind::Base.mesh().unwrap();
        let spec = TemplateSpec::default();
        for view in template_views(&spec).iter().step_by(37) {
            let t = render_template(&mesh, [0.6; 3], view, spec.focal_px).unwrap();
            assert_eq!(t.rgb.len(), (t.width * t.height * 3) as usize);
            assert_eq!(t.mask.len(), (t.width * t.height) as usize);
            // The pose reprojects the part's origin where the template says.
            let p = t.pose.part_to_camera().apply(Vec3::ZERO);
            let o = Vec2::from(t.pose.origin_px);
            assert!(o.x > 0.0 && o.y > 0.0 && o.x < t.width as f32 && o.y < t.height as f32);
            assert!(
                (p.length() - view.distance_mm).abs() < 10.0,
                "origin 4 mm below the centre"
            );
            // The plate fills a 160 × 100 mm footprint: ~190 × 120 px at 510 mm.
            let area = t.mask.iter().filter(|&&m| m == 255).count() as f32;
            let expect = 160.0 * 100.0 * (600.0f32 / 505.0).powi(2);
            assert!((area / expect - 1.0).abs() < 0.25, "{area} vs {expect}");
        }
    }

    #[test]
    fn a_template_turned_by_roll_turns_the_part_axis_by_the_same_angle() {
        let mesh = PartKind::Base.mesh().unwrap();
        let base = TemplateView {
            view: 0,
            tilt_deg: 0.0,
            azimuth_deg: 0.0,
            roll_deg: 0.0,
            distance_mm: 500.0,
        };
        let turned = TemplateView {
            roll_deg: 30.0,
            ..base
        };
        let angle = |v: &TemplateView| {
            let t = render_template(&mesh, [0.6; 3], v, 600.0).unwrap();
            let d = Vec2::from(t.pose.x_axis_px) - Vec2::from(t.pose.origin_px);
            libm::atan2f(d.y, d.x).to_degrees()
        };
        let diff = (angle(&turned) - angle(&base)).rem_euclid(360.0);
        assert!(
            (diff - 30.0).abs() < 0.5 || (diff - 330.0).abs() < 0.5,
            "{diff}"
        );
    }
}
