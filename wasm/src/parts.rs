//! The assembly-parts path of the C ABI: a library of the built-in parts rendered from a
//! small template spec ([`PartsLoadInput`], built by the core's
//! [`PartLibrary::built_in`], as the native `parts detect` builds its own), the parts found
//! in a frame ([`PartsOutput`]), and the synthetic table scenes ([`scene_bytes`]) the parts
//! are tested on. Plain Rust, so the parity tests build the same bytes natively.
//!
//! Every float of an output is written so that equal bytes mean equal bits: a finite value
//! as the shortest decimal that reads back to the same `f32` (what `serde_json` writes), a
//! NaN or infinity as its bits in hex (`"0x7fc00000"`).

use crate::session::{packed_view, CallError};
use hrc_core::parts::builtin::PartKind;
use hrc_core::parts::camera::CameraCalibration;
use hrc_core::parts::detect::{Detection, PartDetector, PartLibrary};
use hrc_core::parts::linemod::LinemodConfig;
use hrc_core::parts::mesh::Mesh;
use hrc_core::parts::scene::{PartMeshes, PartTruth, Placement, TableScene};
use hrc_core::parts::templates::{template_view_count, TemplateSpec};
use serde::{Deserialize, Serialize, Serializer};

/// Most icosahedron subdivisions a spec may ask for.
pub const MAX_SUBDIVISIONS: u32 = 4;
/// Most templates rendered per part.
pub const MAX_TEMPLATES_PER_PART: usize = 2000;
/// Most camera distances per spec.
pub const MAX_DISTANCES: usize = 8;
/// Largest width or height of a synthetic table scene.
pub const MAX_SCENE_SIDE: u32 = 2048;
/// Most pixels of a synthetic table scene (1920 × 1080).
pub const MAX_SCENE_PIXELS: u32 = 1920 * 1080;

/// Input of `hrc_parts_load`, as JSON: `{"parts": ["gear", "shaft", "base"],
/// "subdivisions": 2, "max_tilt_deg": 24, "inplane_step_deg": 30}`. `parts` empty or
/// missing means all three; each missing spec field is that of
/// [`TemplateSpec::for_mesh`] (what the native `parts detect` renders), and
/// `distances_mm` and `focal_px` may be given too. Refused (kind `bad_spec`): more than
/// [`MAX_SUBDIVISIONS`], a tilt outside 0 … 90°, a step outside 1 … 360°, 1 … 8
/// distances outside 100 … 2000 mm, a focal length outside 100 … 2000 px or over 3× a
/// distance, more than [`MAX_TEMPLATES_PER_PART`] views, a part named twice.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartsLoadInput {
    /// Built-in part names, in the order detections are listed.
    #[serde(default)]
    pub parts: Vec<String>,
    /// See [`TemplateSpec::subdivisions`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subdivisions: Option<u32>,
    /// See [`TemplateSpec::max_tilt_deg`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_tilt_deg: Option<f32>,
    /// See [`TemplateSpec::inplane_step_deg`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inplane_step_deg: Option<f32>,
    /// See [`TemplateSpec::distances_mm`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distances_mm: Option<Vec<f32>>,
    /// See [`TemplateSpec::focal_px`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_px: Option<f32>,
}

impl PartsLoadInput {
    /// The parts named (all three when none is), refusing unknown and repeated names.
    ///
    /// # Errors
    /// [`CallError::UnknownPart`], [`CallError::BadSpec`].
    pub fn kinds(&self) -> Result<Vec<PartKind>, CallError> {
        if self.parts.is_empty() {
            return Ok(PartKind::ALL.to_vec());
        }
        let mut kinds = Vec::with_capacity(self.parts.len());
        for name in &self.parts {
            let k = PartKind::from_name(name.trim())
                .ok_or_else(|| CallError::UnknownPart(name.clone()))?;
            if kinds.contains(&k) {
                return Err(CallError::BadSpec(format!("part {name:?} is listed twice")));
            }
            kinds.push(k);
        }
        Ok(kinds)
    }

    /// The template spec of a part with `mesh`: [`TemplateSpec::for_mesh`] with the fields
    /// this input gives replaced.
    #[must_use]
    pub fn spec_for(&self, mesh: &Mesh) -> TemplateSpec {
        let base = TemplateSpec::for_mesh(mesh);
        TemplateSpec {
            subdivisions: self.subdivisions.unwrap_or(base.subdivisions),
            max_tilt_deg: self.max_tilt_deg.unwrap_or(base.max_tilt_deg),
            inplane_step_deg: self.inplane_step_deg.unwrap_or(base.inplane_step_deg),
            distances_mm: self.distances_mm.clone().unwrap_or(base.distances_mm),
            focal_px: self.focal_px.unwrap_or(base.focal_px),
        }
    }

    /// The parts to render, each spec checked against the module's limits.
    ///
    /// # Errors
    /// [`CallError::UnknownPart`], [`CallError::BadSpec`], [`CallError::Library`].
    pub fn checked_kinds(&self) -> Result<Vec<PartKind>, CallError> {
        let kinds = self.kinds()?;
        for &k in &kinds {
            let mesh = k.mesh().map_err(|error| {
                CallError::Library(hrc_core::parts::detect::BuiltInError::Mesh {
                    part: k.name(),
                    error,
                })
            })?;
            check_spec(&self.spec_for(&mesh))
                .map_err(|why| CallError::BadSpec(format!("{why} (part {})", k.name())))?;
        }
        Ok(kinds)
    }
}

fn check_spec(spec: &TemplateSpec) -> Result<(), String> {
    let within = |v: f32, lo: f32, hi: f32| v.is_finite() && (lo..=hi).contains(&v);
    if spec.subdivisions > MAX_SUBDIVISIONS {
        return Err(format!(
            "subdivisions {} is over {MAX_SUBDIVISIONS}",
            spec.subdivisions
        ));
    }
    for (name, v, lo, hi) in [
        ("max_tilt_deg", spec.max_tilt_deg, 0.0, 90.0),
        ("inplane_step_deg", spec.inplane_step_deg, 1.0, 360.0),
        ("focal_px", spec.focal_px, 100.0, 2000.0),
    ] {
        if !within(v, lo, hi) {
            return Err(format!("{name} {v} is not within {lo} … {hi}"));
        }
    }
    if spec.distances_mm.is_empty() || spec.distances_mm.len() > MAX_DISTANCES {
        return Err(format!(
            "{} distances given; give 1 … {MAX_DISTANCES}",
            spec.distances_mm.len()
        ));
    }
    for &d in &spec.distances_mm {
        if !within(d, 100.0, 2000.0) || spec.focal_px > 3.0 * d {
            return Err(format!(
                "distance {d} mm is not within 100 … 2000 mm and at least a third of focal_px"
            ));
        }
    }
    let n = template_view_count(spec);
    if n > MAX_TEMPLATES_PER_PART {
        return Err(format!(
            "{n} views per part; at most {MAX_TEMPLATES_PER_PART}"
        ));
    }
    Ok(())
}

/// Builds the library of a [`PartsLoadInput`]: its checks, then the core's
/// [`PartLibrary::built_in`] with [`PartsLoadInput::spec_for`].
///
/// # Errors
/// As [`PartsLoadInput::checked_kinds`], and [`CallError::Library`] when no template is
/// usable.
pub fn load_library(
    input: &PartsLoadInput,
    config: &LinemodConfig,
) -> Result<PartLibrary, CallError> {
    let kinds = input.checked_kinds()?;
    PartLibrary::built_in(&kinds, |_, mesh| input.spec_for(mesh), config)
        .map_err(CallError::Library)
}

/// What `hrc_parts_load` returns: the templates of each part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LibrarySummary {
    /// One entry per part, in detection order.
    pub parts: Vec<PartTemplates>,
    /// Templates in all.
    pub templates: usize,
}

/// Templates of one part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartTemplates {
    /// The part's name.
    pub part: String,
    /// Its templates.
    pub templates: usize,
}

/// The summary of `library`.
#[must_use]
pub fn library_summary(library: &PartLibrary) -> LibrarySummary {
    LibrarySummary {
        parts: library
            .names()
            .iter()
            .enumerate()
            .map(|(i, n)| PartTemplates {
                part: n.clone(),
                templates: library.templates_of(i),
            })
            .collect(),
        templates: library.len(),
    }
}

/// An `f32` written so that equal JSON means equal bits: finite values as `serde_json`
/// writes them (the shortest decimal that reads back to the same value), others as their
/// bits, `"0x7fc00000"`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact(pub f32);

impl Serialize for Exact {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f32(self.0)
        } else {
            s.serialize_str(&format!("0x{:08x}", self.0.to_bits()))
        }
    }
}

/// A part's pose on the table in [`PartFound`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoundPose {
    /// Millimetres.
    pub x_mm: Exact,
    /// Millimetres.
    pub y_mm: Exact,
    /// Degrees.
    pub yaw_deg: Exact,
}

/// One [`Detection`] as `hrc_parts_detect` writes it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartFound {
    /// The part's name.
    pub part: String,
    /// Visibility ≥ ½.
    pub visible: bool,
    /// Best template similarity, percent.
    pub similarity: Exact,
    /// The logistic of the similarity.
    pub visibility: Exact,
    /// The best template's box `[x0, y0, x1, y1)`.
    #[serde(rename = "box")]
    pub box_px: [i32; 4],
    /// Where the part's origin appears, pixels.
    pub origin_px: [Exact; 2],
    /// The pose on the table, with a calibration.
    pub pose: Option<FoundPose>,
    /// Index of the best template in the library.
    pub template: Option<usize>,
}

/// What `hrc_parts_detect` returns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartsOutput {
    /// One per part of the library, in its order.
    pub parts: Vec<PartFound>,
}

/// `found` (of `library`'s parts) as [`PartsOutput`].
#[must_use]
pub fn parts_output(library: &PartLibrary, found: &[Detection]) -> PartsOutput {
    PartsOutput {
        parts: found
            .iter()
            .map(|d| PartFound {
                part: library.name_of(d.part).to_owned(),
                visible: d.visible,
                similarity: Exact(d.similarity),
                visibility: Exact(d.visibility),
                box_px: d.box_px,
                origin_px: [Exact(d.origin_px.x), Exact(d.origin_px.y)],
                pose: d.pose.map(|p| FoundPose {
                    x_mm: Exact(p.x_mm),
                    y_mm: Exact(p.y_mm),
                    yaw_deg: Exact(p.yaw_deg),
                }),
                template: d.template,
            })
            .collect(),
    }
}

/// The camera calibration of `hrc_parts_detect`: none for empty bytes, else
/// [`CameraCalibration`] JSON (the `camera.json` of `assembly render`), checked.
///
/// # Errors
/// [`CallError::BadJson`], [`CallError::BadCamera`].
pub fn read_camera(bytes: &[u8]) -> Result<Option<CameraCalibration>, CallError> {
    if bytes.is_empty() {
        return Ok(None);
    }
    let c: CameraCalibration =
        serde_json::from_slice(bytes).map_err(|e| CallError::BadJson(e.to_string()))?;
    c.validate().map_err(CallError::BadCamera)?;
    Ok(Some(c))
}

/// Runs `detector` with `library` on a packed frame (as `hrc_process` takes it) and the
/// camera calibration JSON `camera` (empty: no calibration, so no poses).
///
/// # Errors
/// [`CallError::NoLibrary`], a bad frame, a bad calibration.
#[allow(clippy::too_many_arguments)]
pub fn detect_parts(
    detector: &mut PartDetector,
    library: Option<&PartLibrary>,
    found: &mut Vec<Detection>,
    data: &[u8],
    width: u32,
    height: u32,
    format: u32,
    camera: &[u8],
) -> Result<PartsOutput, CallError> {
    let view = packed_view(data, width, height, format)?;
    let calibration = read_camera(camera)?;
    let library = library.ok_or(CallError::NoLibrary)?;
    detector.detect(view, library, calibration.as_ref(), found);
    Ok(parts_output(library, found))
}

/// The JSON header of [`scene_bytes`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneHeader {
    /// The scene's seed.
    pub seed: u64,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Bytes of RGB8 after the header (width × height × 3).
    pub rgb_bytes: usize,
    /// Bytes of depth after the RGB (u16 little-endian millimetres, width × height × 2).
    pub depth_bytes: usize,
    /// The camera that saw the scene (what `hrc_parts_detect` takes as `camera`).
    pub camera: CameraCalibration,
    /// The parts on the table.
    pub placements: Vec<Placement>,
    /// Ground truth of each built-in part.
    pub truth: Vec<PartTruth>,
}

/// Whether a synthetic table scene of this size is rendered.
///
/// # Errors
/// [`CallError::BadSize`].
pub fn check_scene_size(width: u32, height: u32) -> Result<(), CallError> {
    let side = 16..=MAX_SCENE_SIDE;
    if side.contains(&width)
        && side.contains(&height)
        && u64::from(width) * u64::from(height) <= u64::from(MAX_SCENE_PIXELS)
    {
        Ok(())
    } else {
        Err(CallError::BadSize { width, height })
    }
}

/// Renders `TableScene::sample(seed, width, height)` into `out` (cleared): a u32
/// little-endian length of the [`SceneHeader`] JSON, the JSON, the RGB8 pixels, the depth.
///
/// # Errors
/// [`CallError::BadSize`].
pub fn scene_bytes(
    meshes: &PartMeshes,
    seed: u64,
    width: u32,
    height: u32,
    out: &mut Vec<u8>,
) -> Result<(), CallError> {
    check_scene_size(width, height)?;
    let scene = TableScene::sample(seed, width, height);
    let frame = scene.render(meshes);
    let header = SceneHeader {
        seed,
        width: frame.width,
        height: frame.height,
        rgb_bytes: frame.rgb.len(),
        depth_bytes: frame.depth_mm.len() * 2,
        camera: scene.camera,
        placements: scene.placements.clone(),
        truth: frame.truth.clone(),
    };
    let json = serde_json::to_vec(&header).map_err(|e| CallError::BadJson(e.to_string()))?;
    out.clear();
    out.reserve(4 + json.len() + frame.rgb.len() + frame.depth_mm.len() * 2);
    out.extend_from_slice(&u32::try_from(json.len()).unwrap_or(u32::MAX).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&frame.rgb);
    for d in &frame.depth_mm {
        out.extend_from_slice(&d.to_le_bytes());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::Session;

    use crate::session::error_kind as kind;

    #[test]
    fn library_inputs_are_checked_before_rendering() {
        let mut s = Session::default();
        for (input, expected) in [
            (&br#"{"parts":["wheel"]}"#[..], "unknown_part"),
            (&br#"{"parts":["base","base"]}"#[..], "bad_spec"),
            (&br#"{"subdivisions":5}"#[..], "bad_spec"),
            (&br#"{"max_tilt_deg":91}"#[..], "bad_spec"),
            (&br#"{"inplane_step_deg":0.5}"#[..], "bad_spec"),
            (&br#"{"distances_mm":[]}"#[..], "bad_spec"),
            (
                &br#"{"focal_px":1900,"distances_mm":[500]}"#[..],
                "bad_spec",
            ),
            (
                &br#"{"subdivisions":4,"max_tilt_deg":90,"inplane_step_deg":1}"#[..],
                "bad_spec",
            ),
            (&br#"{"parts":"gear"}"#[..], "bad_json"),
        ] {
            let n = s.parts_load(input);
            assert_eq!(kind(&s, n), expected, "{}", String::from_utf8_lossy(input));
        }
        let n = s.parts_detect(&[0; 12], 2, 2, 0, b"");
        assert_eq!(kind(&s, n), "no_library");
    }

    #[test]
    fn a_small_library_finds_parts_in_a_scene() {
        let mut s = Session::default();
        let n = s.parts_load(br#"{"parts":["gear"],"inplane_step_deg":60}"#);
        let summary: LibrarySummary = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(summary.parts.len(), 1);
        assert_eq!(summary.parts[0].part, "gear");
        assert!(
            summary.templates > 0 && summary.templates <= 36,
            "{summary:?}"
        );
        let n = s.parts_scene(5, 320, 240);
        let bytes = s.output()[..n].to_vec();
        let h = u32::from_le_bytes(bytes[..4].try_into().unwrap()) as usize;
        let header: SceneHeader = serde_json::from_slice(&bytes[4..4 + h]).unwrap();
        assert_eq!((header.width, header.height), (320, 240));
        assert_eq!(header.rgb_bytes, 320 * 240 * 3);
        assert_eq!(bytes.len(), 4 + h + header.rgb_bytes + header.depth_bytes);
        let rgb = bytes[4 + h..4 + h + header.rgb_bytes].to_vec();
        let camera = serde_json::to_vec(&header.camera).unwrap();
        let n = s.parts_detect(&rgb, 320, 240, 0, &camera);
        let out: serde_json::Value = serde_json::from_slice(&s.output()[..n]).unwrap();
        assert_eq!(out["parts"][0]["part"], "gear", "{out}");
        assert!(out["parts"][0]["similarity"].is_number(), "{out}");
        let n = s.parts_scene(5, 4000, 4000);
        assert_eq!(kind(&s, n), "bad_size");
    }

    #[test]
    fn non_finite_floats_are_written_as_their_bits() {
        let v = serde_json::to_string(&[Exact(1.5), Exact(f32::NAN), Exact(-0.0)]).unwrap();
        assert_eq!(v, "[1.5,\"0x7fc00000\",-0.0]");
    }
}
