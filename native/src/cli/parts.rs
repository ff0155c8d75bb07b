//! `hrc-station parts`: templates of the assembly parts, and finding the parts in images.

use crate::parts::library::write_template;
use crate::parts::mesh_file;
use anyhow::{bail, Context, Result};
use hrc_core::parts::builtin::PartKind;
use hrc_core::parts::mesh::Mesh;
use hrc_core::parts::photo::PhotoSpec;
use hrc_core::parts::templates::{render_template, template_views, TemplateSpec};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `parts`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Render a part's templates (or teach them from a photo and its mask) into a directory.
    Templates(TemplatesArgs),
    /// Find the parts in images (PNG/JPEG files or directories of them).
    Detect(DetectArgs),
}

/// Arguments of `parts detect`.
#[derive(clap::Args, Debug)]
pub struct DetectArgs {
    /// One JSON object per image instead of a table.
    #[arg(long)]
    json: bool,
    /// Built-in parts to look for, comma-separated (their templates are rendered in memory
    /// with the default template spec).
    #[arg(long, value_delimiter = ',', conflicts_with = "templates")]
    parts: Vec<String>,
    /// Template directories `parts templates` wrote (repeatable), instead of --parts.
    #[arg(long)]
    templates: Vec<PathBuf>,
    /// The camera calibration (camera.json as `assembly render` writes it): with it, each
    /// part's position and yaw on the table.
    #[arg(long)]
    camera_calibration: Option<PathBuf>,
    /// Images or directories of images.
    #[arg(required = true)]
    images: Vec<PathBuf>,
}

/// Arguments of `parts templates`.
#[derive(clap::Args, Debug)]
pub struct TemplatesArgs {
    /// gear, shaft, base, or a CAD file (binary/ASCII STL or OBJ, millimetres); with
    /// --image, the part's name [default: the photo's file stem].
    #[arg(long, required_unless_present = "image")]
    part: Option<String>,
    /// A photo of the part, for a user without CAD (with --mask): templates are the photo
    /// turned in-plane and scaled about the mask's centroid.
    #[arg(long, requires = "mask")]
    image: Option<PathBuf>,
    /// The photo's mask, the photo's size: non-zero (grey level) on the part.
    #[arg(long, requires = "image")]
    mask: Option<PathBuf>,
    /// With --image: in-plane rotation step over the full turn, degrees.
    #[arg(long, default_value_t = PhotoSpec::default().rotation_step_deg)]
    rotation_step: f32,
    /// With --image: scales of the photo, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = PhotoSpec::default().scales)]
    scales: Vec<f32>,
    /// Output directory (created): NNNN.png, NNNN_mask.png, templates.jsonl.
    #[arg(long)]
    out: PathBuf,
    /// Scale of a CAD file's units to millimetres (25.4 for inches).
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    /// Icosahedron subdivisions for the viewpoints.
    #[arg(long, default_value_t = TemplateSpec::default().subdivisions)]
    subdivisions: u32,
    /// Viewpoints at most this many degrees from the zenith.
    #[arg(long, default_value_t = TemplateSpec::default().max_tilt_deg)]
    max_tilt: f32,
    /// In-plane rotation step, degrees [default: fitted to the part's size, 6° or less].
    #[arg(long)]
    inplane_step: Option<f32>,
    /// Camera distances, millimetres, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = TemplateSpec::default().distances_mm)]
    distances: Vec<f32>,
    /// Focal length of the camera that will look at the part, pixels.
    #[arg(long, default_value_t = TemplateSpec::default().focal_px)]
    focal: f32,
}

pub fn run(args: Args) -> Result<ExitCode> {
    match args.command {
        Command::Templates(a) => templates(a),
        Command::Detect(a) => crate::parts::detect::run(&a.into()),
    }
}

/// The part a `--part` value names: a built-in name or a CAD file.
fn part_mesh(value: &str, scale: f32) -> Result<(String, Mesh, [f32; 3])> {
    if let Some(kind) = PartKind::from_name(value) {
        let mesh = kind.mesh().context("building the built-in part")?;
        return Ok((kind.name().to_string(), mesh, kind.colour()));
    }
    let path = Path::new(value);
    if !path.exists() && path.extension().is_none() {
        bail!("--part {value:?}: not a built-in part (gear, shaft, base) nor a file; give one of those or an .stl/.obj path");
    }
    let mesh = mesh_file::load_mesh(path)?;
    let mesh = if scale == 1.0 {
        mesh
    } else {
        mesh_file::scaled(&mesh, scale)?
    };
    let name = path
        .file_stem()
        .map_or_else(|| value.to_string(), |s| s.to_string_lossy().into_owned());
    // A user's part is rendered in a neutral grey: its real colour is not in the file.
    Ok((name, mesh.rested_on_table(), [0.6, 0.6, 0.62]))
}

fn templates(args: TemplatesArgs) -> Result<ExitCode> {
    if let (Some(image), Some(mask)) = (&args.image, &args.mask) {
        let spec = PhotoSpec {
            rotation_step_deg: args.rotation_step,
            scales: args.scales.clone(),
            ..PhotoSpec::default()
        };
        return crate::parts::photo::write_templates(
            image,
            mask,
            args.part.as_deref(),
            &spec,
            &args.out,
        );
    }
    let Some(part) = args.part.as_deref() else {
        bail!("give --part gear|shaft|base|FILE.stl|FILE.obj, or --image PHOTO --mask MASK.png");
    };
    let positive = |v: f32| v.is_finite() && v > 0.0;
    if !positive(args.focal) || !args.distances.iter().all(|d| positive(*d)) {
        bail!("--focal and --distances must be positive");
    }
    if args.inplane_step.is_some_and(|s| !positive(s)) {
        bail!("--inplane-step must be positive degrees, e.g. 6");
    }
    let (name, mesh, colour) = part_mesh(part, args.scale)?;
    let spec = TemplateSpec {
        subdivisions: args.subdivisions.min(5),
        max_tilt_deg: args.max_tilt,
        inplane_step_deg: args
            .inplane_step
            .unwrap_or(TemplateSpec::for_mesh(&mesh).inplane_step_deg),
        distances_mm: args.distances.clone(),
        focal_px: args.focal,
    };
    let views = template_views(&spec);
    if views.is_empty() {
        bail!(
            "no viewpoints within --max-tilt {}°; raise it or --subdivisions",
            args.max_tilt
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let list = args.out.join("templates.jsonl");
    let mut jsonl = std::io::BufWriter::new(
        std::fs::File::create(&list).with_context(|| format!("creating {}", list.display()))?,
    );
    let mut written = 0usize;
    for view in &views {
        let Some(t) = render_template(&mesh, colour, view, spec.focal_px) else {
            continue;
        };
        write_template(&args.out, written, &name, &t, &mut jsonl)?;
        written += 1;
    }
    jsonl.flush()?;
    if written == 0 {
        bail!("no template could be rendered: the part does not fit in front of the camera at --distances");
    }
    eprintln!(
        "wrote {written} templates of {name} and {} to {}",
        list.display(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

impl From<DetectArgs> for crate::parts::detect::DetectOptions {
    fn from(a: DetectArgs) -> Self {
        crate::parts::detect::DetectOptions {
            json: a.json,
            parts: a.parts,
            templates: a.templates,
            camera_calibration: a.camera_calibration,
            images: a.images,
        }
    }
}
