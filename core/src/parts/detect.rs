//! Parts found in a frame: LINEMOD matches turned into each part's visibility, image box and,
//! with a camera calibration, its pose on the table.
//!
//! * **Visibility** of a part is x = 1 / (1 + exp(−a(ε − b))), ε the best template's
//!   similarity in percent (the design prints the exponent's sign wrong). [`Visibility`]
//!   holds a and b; the part is reported visible when x ≥ ½, i.e. ε ≥ b.
//! * **Position**: the best template's image of the part's origin, placed where the template
//!   matched, is cast onto the table plane through the calibration.
//! * **Yaw**: the image of the part's x axis likewise gives a direction on the table; the
//!   templates one in-plane step either side are scored at the same place, and a parabola
//!   through the three similarities places the yaw between the steps.

use alloc::string::String;
use alloc::vec::Vec;
use core::ops::Range;
use glam::Vec2;

use super::builtin::PartKind;
use super::camera::CameraCalibration;
use super::linemod::{
    bounding_box, extract_template, LinemodConfig, LinemodError, Match, Matcher, Template,
};
use super::mesh::{Mesh, MeshError};
use super::templates::{render_template, template_views, TemplatePose, TemplateSpec};
use super::verify::Verifier;
use crate::image::plane::Plane;
use crate::image::{ImageView, PixelFormat};

/// The logistic that turns a similarity into a visibility.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Visibility {
    /// Gain a, per similarity percentage point.
    pub gain: f32,
    /// Threshold b, similarity percent at which x = ½.
    pub threshold: f32,
}

impl Default for Visibility {
    /// b chosen on tuning seeds of the synthetic table scenes (docs/measurements.md);
    /// a makes x within 0.05 of 0 or 1 six points from b.
    fn default() -> Visibility {
        Visibility {
            gain: 0.5,
            threshold: 72.0,
        }
    }
}

impl Visibility {
    /// x = 1 / (1 + exp(−a(ε − b))).
    #[must_use]
    pub fn of(&self, similarity: f32) -> f32 {
        1.0 / (1.0 + libm::expf(-self.gain * (similarity - self.threshold)))
    }
}

/// One template of the library: its LINEMOD features and the pose it shows.
#[derive(Debug, Clone)]
struct Entry {
    template: Template,
    pose: TemplatePose,
    /// The mask's top-left in the template image (the LINEMOD template's origin).
    offset: Vec2,
    /// Mean chromaticity (r, g) / (r + g + b) of the part's pixels.
    chroma: Vec2,
    /// Points of the mask on a 3-pixel grid, from the mask's top-left: where the colour
    /// check reads the frame.
    samples: Vec<(u16, u16)>,
}

/// Chromaticity (r, g) / (r + g + b) of a mean colour; grey is (⅓, ⅓).
fn chromaticity(sum: [u32; 3]) -> Vec2 {
    let total = (sum[0] + sum[1] + sum[2]).max(1) as f32;
    Vec2::new(sum[0] as f32 / total, sum[1] as f32 / total)
}

/// The template's mean chromaticity and its sample points.
fn colour_samples(image: ImageView<'_>, mask: &Plane<u8>, origin: Vec2) -> (Vec2, Vec<(u16, u16)>) {
    let mut sum = [0u32; 3];
    let mut samples = Vec::new();
    let (ox, oy) = (origin.x as usize, origin.y as usize);
    for y in (oy..mask.height).step_by(3) {
        for x in (ox..mask.width).step_by(3) {
            if mask.data.get(y * mask.width + x).is_some_and(|&m| m != 0) {
                let c = image.rgb(x as u32, y as u32);
                for k in 0..3 {
                    sum[k] += u32::from(c[k]);
                }
                samples.push(((x - ox) as u16, (y - oy) as u16));
            }
        }
    }
    (chromaticity(sum), samples)
}

/// Why a template was not added.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LibraryError {
    /// LINEMOD could not use the image and mask.
    #[error(transparent)]
    Linemod(#[from] LinemodError),
    /// Too many parts in one library.
    #[error("a library holds at most {max} parts")]
    TooManyParts {
        /// The limit.
        max: usize,
    },
}

/// Most parts in one library.
pub const MAX_PARTS: usize = 64;

/// Why [`PartLibrary::built_in`] made no library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BuiltInError {
    /// A built-in part's mesh failed its checks (never for the parts as shipped).
    #[error("building the built-in {part} mesh: {error}")]
    Mesh {
        /// The part's name.
        part: &'static str,
        /// What was wrong.
        error: MeshError,
    },
    /// No rendered template had enough features.
    #[error("no template of the built-in parts had enough features; check the template spec")]
    NoTemplates,
}

/// The templates of all parts to look for, grouped by part.
#[derive(Debug, Clone, Default)]
pub struct PartLibrary {
    names: Vec<String>,
    yaw_periods: Vec<Option<f32>>,
    visibility: Vec<Visibility>,
    /// The mesh and colour of each part, when known: the render-and-compare refinement.
    models: Vec<Option<(Mesh, [f32; 3])>>,
    groups: Vec<Range<usize>>,
    entries: Vec<Entry>,
    templates: Vec<Template>,
}

/// What a library keeps of a part besides its templates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartInfo<'a> {
    /// The part's name.
    pub name: &'a str,
    /// Its shape's yaw period in degrees (`None`: no yaw, a round part).
    pub yaw_period_deg: Option<f32>,
    /// Similarity to visibility.
    pub visibility: Visibility,
}

impl PartLibrary {
    /// Adds a template of `part` (a new group when the name is new; templates of one
    /// part must be added one after another) from its image and mask, with its pose.
    ///
    /// # Errors
    /// [`LibraryError`] when LINEMOD finds too few features or the sizes disagree.
    pub fn add(
        &mut self,
        part: PartInfo<'_>,
        image: ImageView<'_>,
        mask: &Plane<u8>,
        pose: TemplatePose,
        config: &LinemodConfig,
    ) -> Result<(), LibraryError> {
        let PartInfo {
            name,
            yaw_period_deg,
            visibility,
        } = part;
        // Features on the outline and the rims of holes only, as OpenCV's LINEMOD takes
        // them: the shading edges inside a part change with the lighting.
        let template = extract_template(image, &border_of(mask), config)?;
        // The LINEMOD template's origin; extraction above proved the mask is not empty.
        let offset = bounding_box(mask).map_or(Vec2::ZERO, |b| Vec2::new(b[0] as f32, b[1] as f32));
        let (chroma, samples) = colour_samples(image, mask, offset);
        if self.names.last().map(String::as_str) != Some(name) {
            if self.names.len() >= MAX_PARTS {
                return Err(LibraryError::TooManyParts { max: MAX_PARTS });
            }
            self.names.push(String::from(name));
            self.yaw_periods.push(yaw_period_deg);
            self.visibility.push(visibility);
            self.models.push(None);
            self.groups.push(self.entries.len()..self.entries.len());
        }
        self.templates.push(template.clone());
        self.entries.push(Entry {
            template,
            pose,
            offset,
            chroma,
            samples,
        });
        if let Some(g) = self.groups.last_mut() {
            g.end = self.entries.len();
        }
        Ok(())
    }

    /// Gives part `name` its mesh and colour, so that a found pose is refined by rendering
    /// it there (the render-and-compare refinement); false when no part has that name.
    pub fn set_model(&mut self, name: &str, mesh: Mesh, colour: [f32; 3]) -> bool {
        match self.names.iter().position(|n| n == name) {
            Some(i) => {
                if let Some(slot) = self.models.get_mut(i) {
                    *slot = Some((mesh, colour));
                }
                true
            }
            None => false,
        }
    }

    /// The library of the built-in `parts` (in that order), each rendered from the views
    /// of `spec_of(part, mesh)` (e.g. [`TemplateSpec::for_mesh`]) and added with `config`.
    /// A view that cannot be rendered or has too few features (a thin edge-on silhouette)
    /// is skipped. The native `parts detect` and the wasm module both build their
    /// libraries of built-in parts here, so the two run the very same code.
    ///
    /// # Errors
    /// [`BuiltInError`] when a mesh fails its checks or no template was usable.
    pub fn built_in(
        parts: &[PartKind],
        spec_of: impl Fn(PartKind, &Mesh) -> TemplateSpec,
        config: &LinemodConfig,
    ) -> Result<PartLibrary, BuiltInError> {
        let mut library = PartLibrary::default();
        for &part in parts {
            let mesh = part.mesh().map_err(|error| BuiltInError::Mesh {
                part: part.name(),
                error,
            })?;
            let spec = spec_of(part, &mesh);
            for view in &template_views(&spec) {
                let Some(t) = render_template(&mesh, part.colour(), view, spec.focal_px) else {
                    continue;
                };
                let Ok(image) = ImageView::packed(&t.rgb, t.width, t.height, PixelFormat::Rgb8)
                else {
                    continue;
                };
                let mask = Plane {
                    width: t.width as usize,
                    height: t.height as usize,
                    data: t.mask,
                };
                // Too few features: skipped, as `parts templates` users would expect of a
                // view that cannot be matched.
                let _ = library.add(part.info(), image, &mask, t.pose, config);
            }
            library.set_model(part.name(), mesh, part.colour());
        }
        if library.is_empty() {
            return Err(BuiltInError::NoTemplates);
        }
        Ok(library)
    }

    /// Templates of part `part` (an index into [`PartLibrary::names`]); 0 if there is none.
    #[must_use]
    pub fn templates_of(&self, part: usize) -> usize {
        self.groups.get(part).map_or(0, |g| g.len())
    }

    /// The part names, in group order.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The name of part `part` (an index into [`PartLibrary::names`]), or `"?"` for an index
    /// this library does not have, so a report never fails on a stale detection.
    #[must_use]
    pub fn name_of(&self, part: usize) -> &str {
        self.names.get(part).map_or("?", String::as_str)
    }

    /// Templates in the library.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when no template was added.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// The mask's border: its pixels with a 4-neighbour outside it (the outline and the rims of
/// holes), where a part's edges do not depend on the lighting.
pub(crate) fn border_of(mask: &Plane<u8>) -> Plane<u8> {
    let (w, h) = (mask.width, mask.height);
    let at = |x: isize, y: isize| mask.get(x, y).unwrap_or(0) != 0;
    let mut out = Plane::default();
    out.reset(w, h, 0);
    for y in 0..h as isize {
        for x in 0..w as isize {
            if at(x, y) && !(at(x - 1, y) && at(x + 1, y) && at(x, y - 1) && at(x, y + 1)) {
                out.set(x as usize, y as usize, 255);
            }
        }
    }
    out
}

/// A part's pose on the table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TablePose {
    /// Position on the table, millimetres.
    pub x_mm: f32,
    /// Position on the table, millimetres.
    pub y_mm: f32,
    /// Rotation about the table normal, degrees in (−180, 180] (modulo the part's period).
    pub yaw_deg: f32,
}

/// What was found of one part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Index into [`PartLibrary::names`].
    pub part: usize,
    /// Best template similarity ε, percent (0 when nothing matched).
    pub similarity: f32,
    /// x = sigmoid(a(ε − b)).
    pub visibility: f32,
    /// x ≥ ½.
    pub visible: bool,
    /// The best template's box in the frame `[x0, y0, x1, y1)` (zeros when nothing matched).
    pub box_px: [i32; 4],
    /// Where the part's origin appears, pixels.
    pub origin_px: Vec2,
    /// Where the best template's part centre appears, pixels (zeros when nothing matched).
    pub centre_px: Vec2,
    /// Image-space rotation of the best template, degrees in (−180, 180]: the direction of
    /// its origin → x-axis image (y down, so positive turns clockwise on screen). For
    /// templates taught from a photo, the photo's turn.
    pub rotation_deg: f32,
    /// The pose on the table, when a calibration was given and a template matched.
    pub pose: Option<TablePose>,
    /// Index of the best template in the library.
    pub template: Option<usize>,
}

/// Settings of the detector.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorConfig {
    /// LINEMOD settings (thresholds well below the visibility threshold, so that the
    /// similarity of a half-hidden part is still measured).
    pub linemod: LinemodConfig,
    /// Largest chromaticity distance between a template and the frame under it for the
    /// match to count: LINEMOD sees shapes only, and a can on the table has the shaft's
    /// outline but not its colour.
    pub max_chroma_distance: f32,
    /// Refine each found pose by rendering the part there (parts with a model only).
    pub refine: bool,
    /// Matches per part LINEMOD returns, of which the best one that passes the colour
    /// check is the part.
    pub candidates: usize,
}

impl Default for DetectorConfig {
    fn default() -> DetectorConfig {
        DetectorConfig {
            linemod: LinemodConfig {
                coarse_threshold: 55.0,
                fine_threshold: 50.0,
                weak_threshold: 15,
                strong_threshold: 45,
                ..LinemodConfig::default()
            },
            max_chroma_distance: 0.05,
            refine: true,
            candidates: 4,
        }
    }
}

/// Finds the library's parts in frames; scratch is reused, nothing allocated per frame
/// once warm.
#[derive(Debug, Clone)]
pub struct PartDetector {
    config: DetectorConfig,
    matcher: Matcher,
    matches: Vec<Match>,
    /// (yaw, similarity) of the templates compared when the yaw is refined.
    yaw_scores: Vec<(f32, f32)>,
    verifier: Verifier,
}

impl PartDetector {
    /// A detector with `config`.
    #[must_use]
    pub fn new(config: DetectorConfig) -> PartDetector {
        PartDetector {
            matcher: Matcher::new(config.linemod.clone()),
            config,
            matches: Vec::new(),
            yaw_scores: Vec::new(),
            verifier: Verifier::default(),
        }
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// One detection per part of `library`, in its order, into `out` (cleared).
    pub fn detect(
        &mut self,
        frame: ImageView<'_>,
        library: &PartLibrary,
        calibration: Option<&CameraCalibration>,
        out: &mut Vec<Detection>,
    ) {
        out.clear();
        self.matcher.prepare(frame);
        self.matches.clear();
        self.matcher.match_groups(
            &library.templates,
            &library.groups,
            self.config.candidates,
            &mut self.matches,
        );
        for (part, group) in library.groups.iter().enumerate() {
            let visibility_of = library.visibility.get(part).copied().unwrap_or_default();
            let best = self.matches.iter().find(|m| {
                m.group == part
                    && library.entries.get(m.template).is_some_and(|e| {
                        chroma_distance(frame, e, m.x, m.y) <= self.config.max_chroma_distance
                    })
            });
            let Some(m) = best else {
                out.push(Detection {
                    part,
                    similarity: 0.0,
                    visibility: visibility_of.of(0.0),
                    visible: false,
                    box_px: [0; 4],
                    origin_px: Vec2::ZERO,
                    centre_px: Vec2::ZERO,
                    rotation_deg: 0.0,
                    pose: None,
                    template: None,
                });
                continue;
            };
            let Some(entry) = library.entries.get(m.template) else {
                continue;
            };
            let at = Vec2::new(m.x as f32, m.y as f32) - entry.offset;
            let origin_px = at + Vec2::from(entry.pose.origin_px);
            let axis = Vec2::from(entry.pose.x_axis_px) - Vec2::from(entry.pose.origin_px);
            let rotation_deg = wrap_deg(libm::atan2f(axis.y, axis.x).to_degrees());
            let t = &entry.template;
            let box_px = [
                m.x,
                m.y,
                m.x + i32::from(t.width),
                m.y + i32::from(t.height),
            ];
            // The scratch is moved out and back so the matcher can be borrowed meanwhile.
            let mut scores = core::mem::take(&mut self.yaw_scores);
            let pose = calibration.and_then(|c| {
                self.table_pose(
                    &mut scores,
                    library,
                    group.clone(),
                    m,
                    c,
                    library.yaw_periods.get(part).copied().flatten(),
                )
            });
            self.yaw_scores = scores;
            let mut similarity = m.similarity;
            let mut pose = pose;
            let mut box_px = box_px;
            let period = library.yaw_periods.get(part).copied().flatten();
            if let (true, Some(c), Some(p), Some(Some((mesh, colour)))) = (
                self.config.refine,
                calibration,
                pose,
                library.models.get(part),
            ) {
                let cfg = &self.config.linemod;
                if let Some(r) = self
                    .verifier
                    .refine(&self.matcher, mesh, *colour, c, p, cfg)
                {
                    if r.similarity > similarity {
                        similarity = r.similarity;
                        box_px = r.box_px;
                        pose = Some(TablePose {
                            yaw_deg: reduce_yaw(r.pose.yaw_deg, period),
                            ..r.pose
                        });
                    }
                }
            }
            let visibility = visibility_of.of(similarity);
            out.push(Detection {
                part,
                similarity,
                visibility,
                visible: visibility >= 0.5,
                box_px,
                origin_px,
                centre_px: at + Vec2::from(entry.pose.centre_px),
                rotation_deg,
                pose,
                template: Some(m.template),
            });
        }
    }

    /// The table pose from the best match, the yaw refined between in-plane neighbours.
    #[allow(clippy::too_many_arguments)]
    fn table_pose(
        &self,
        scores: &mut Vec<(f32, f32)>,
        library: &PartLibrary,
        group: Range<usize>,
        m: &Match,
        calibration: &CameraCalibration,
        period: Option<f32>,
    ) -> Option<TablePose> {
        let entry = library.entries.get(m.template)?;
        let at = Vec2::new(m.x as f32, m.y as f32) - entry.offset;
        // Position from the part's centre (at its height), direction from origin and axis
        // (both on the table plane).
        let yaw_of = |e: &Entry, at: Vec2| -> Option<(Vec2, f32)> {
            let c = calibration
                .table_point(at + Vec2::from(e.pose.centre_px), e.pose.centre_height_mm)?;
            let o = calibration.table_point(at + Vec2::from(e.pose.origin_px), 0.0)?;
            let a = calibration.table_point(at + Vec2::from(e.pose.x_axis_px), 0.0)?;
            let d = a - o;
            Some((Vec2::new(c.x, c.y), libm::atan2f(d.y, d.x).to_degrees()))
        };
        let (position, _) = yaw_of(entry, at)?;
        // Every template of the same viewpoint and distance, placed so that its part centre
        // falls on the best one's and scored a pixel around: their yaws (modulo the part's
        // period) sample the similarity finer than one template's step for a symmetric
        // part, and a parabola through the best and its nearest neighbour on each side
        // places the yaw between them.
        let reduce = |y: f32| reduce_yaw(y, period);
        let span = match period {
            Some(p) if p > 0.0 && p < 360.0 => p,
            _ => 360.0,
        };
        scores.clear();
        for e in library.entries.get(group)? {
            if e.pose.view.view != entry.pose.view.view
                || e.pose.view.distance_mm != entry.pose.view.distance_mm
            {
                continue;
            }
            let base = at + Vec2::from(entry.pose.centre_px) - Vec2::from(e.pose.centre_px);
            let tl = base + e.offset;
            let mut s = 0.0f32;
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let x = libm::roundf(tl.x) as i32 + dx;
                    let y = libm::roundf(tl.y) as i32 + dy;
                    s = s.max(self.matcher.similarity_at(&e.template, x, y));
                }
            }
            if let Some((_, y)) = yaw_of(e, base) {
                scores.push((reduce(y), s));
            }
        }
        let &(yaw, s0) = scores.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        // Signed distance from the best yaw on the period's circle.
        let offset = |y: f32| {
            let d = super::rem_euclid(y - yaw, span);
            if d > span * 0.5 {
                d - span
            } else {
                d
            }
        };
        let nearest = |sign: f32| {
            scores
                .iter()
                .map(|&(y, s)| (offset(y), s))
                .filter(|(d, _)| d * sign > 1e-3)
                .min_by(|a, b| a.0.abs().total_cmp(&b.0.abs()))
        };
        let mut refined = yaw;
        if let (Some((d_minus, s_minus)), Some((d_plus, s_plus))) = (nearest(-1.0), nearest(1.0)) {
            // The vertex of the parabola through (d−, s−), (0, s0), (d+, s+).
            let num = s_minus * d_plus * d_plus - s_plus * d_minus * d_minus
                + s0 * (d_minus * d_minus - d_plus * d_plus);
            let den = 2.0 * (s_minus * d_plus - s_plus * d_minus + s0 * (d_minus - d_plus));
            if den.abs() > 1e-6 && s0 >= s_minus && s0 >= s_plus {
                refined = yaw + (num / den).clamp(d_minus * 0.5, d_plus * 0.5);
            }
        }
        let yaw_deg = reduce(refined);
        Some(TablePose {
            x_mm: position.x,
            y_mm: position.y,
            yaw_deg,
        })
    }
}

/// Distance between the template's mean chromaticity and the frame's under its mask with
/// the mask's top-left at (x, y); infinite when the mask leaves the frame entirely.
fn chroma_distance(frame: ImageView<'_>, e: &Entry, x: i32, y: i32) -> f32 {
    let mut sum = [0u32; 3];
    let mut n = 0;
    for &(sx, sy) in &e.samples {
        let (px, py) = (x + i32::from(sx), y + i32::from(sy));
        if px < 0 || py < 0 || px as u32 >= frame.width() || py as u32 >= frame.height() {
            continue;
        }
        let c = frame.rgb(px as u32, py as u32);
        for k in 0..3 {
            sum[k] += u32::from(c[k]);
        }
        n += 1;
    }
    if n == 0 {
        return f32::INFINITY;
    }
    (chromaticity(sum) - e.chroma).length()
}

/// A yaw modulo the part's period (in [0, period)), or wrapped to (−180, 180] without one.
fn reduce_yaw(yaw: f32, period: Option<f32>) -> f32 {
    match period {
        Some(p) if p > 0.0 && p < 360.0 => super::rem_euclid(yaw, p),
        _ => wrap_deg(yaw),
    }
}

/// a − b wrapped to (−180, 180].
#[must_use]
pub fn angle_diff(a: f32, b: f32) -> f32 {
    wrap_deg(a - b)
}

/// An angle wrapped to (−180, 180].
#[must_use]
pub fn wrap_deg(a: f32) -> f32 {
    let r = super::rem_euclid(a + 180.0, 360.0) - 180.0;
    if r == -180.0 {
        180.0
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn visibility_is_a_logistic_about_the_threshold() {
        let v = Visibility {
            gain: 0.5,
            threshold: 70.0,
        };
        assert!((v.of(70.0) - 0.5).abs() < 1e-6);
        assert!(v.of(76.0) > 0.95 && v.of(64.0) < 0.05);
        assert!(v.of(80.0) > v.of(75.0));
    }

    #[test]
    fn angles_wrap() {
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(angle_diff(10.0, 350.0), 20.0);
    }
}
