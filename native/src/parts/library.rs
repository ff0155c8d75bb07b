//! Template libraries for `parts detect`: rendered in memory from the built-in parts, or read
//! from directories `parts templates` wrote.

use anyhow::{bail, Context, Result};
use hrc_core::image::plane::Plane;
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::parts::builtin::PartKind;
use hrc_core::parts::detect::{PartInfo, PartLibrary};
use hrc_core::parts::linemod::LinemodConfig;
use hrc_core::parts::templates::RenderedTemplate;
use hrc_core::parts::templates::{TemplatePose, TemplateSpec};
use std::io::Write;
use std::path::Path;

/// The library of built-in `parts`, each rendered with [`TemplateSpec::for_mesh`]
/// ([`PartLibrary::built_in`], the code the wasm module runs too).
pub fn built_in(parts: &[PartKind], config: &LinemodConfig) -> Result<PartLibrary> {
    Ok(PartLibrary::built_in(
        parts,
        |_, mesh| TemplateSpec::for_mesh(mesh),
        config,
    )?)
}

/// One line of `templates.jsonl`.
#[derive(serde::Deserialize)]
struct Line {
    file: String,
    mask: String,
    part: String,
    #[serde(flatten)]
    pose: TemplatePose,
}

/// Adds the templates of `dir` (its `templates.jsonl`, PNG images and masks) to `library`.
pub fn add_directory(
    library: &mut PartLibrary,
    dir: &Path,
    config: &LinemodConfig,
) -> Result<usize> {
    let list = dir.join("templates.jsonl");
    let text = std::fs::read_to_string(&list).with_context(|| {
        format!(
            "reading {}; give a directory `hrc-station parts templates` wrote",
            list.display()
        )
    })?;
    let mut added = 0;
    for (n, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let where_ = || format!("{} line {}", list.display(), n + 1);
        let l: Line = serde_json::from_str(line)
            .with_context(|| format!("{}: not a template line", where_()))?;
        let rgb = image::open(dir.join(&l.file))
            .with_context(|| format!("{}: reading the image {}", where_(), l.file))?
            .to_rgb8();
        let mask = image::open(dir.join(&l.mask))
            .with_context(|| format!("{}: reading the mask {}", where_(), l.mask))?
            .to_luma8();
        if rgb.dimensions() != mask.dimensions() {
            bail!(
                "{}: image {} and mask {} differ in size",
                where_(),
                l.file,
                l.mask
            );
        }
        let (w, h) = rgb.dimensions();
        let view = ImageView::packed(rgb.as_raw(), w, h, PixelFormat::Rgb8)
            .with_context(|| format!("{}: image {}", where_(), l.file))?;
        let mask = Plane {
            width: w as usize,
            height: h as usize,
            data: mask.into_raw(),
        };
        let kind = PartKind::from_name(&l.part);
        let info = PartInfo {
            name: &l.part,
            yaw_period_deg: kind.and_then(PartKind::yaw_period_deg),
            visibility: kind.map(PartKind::visibility).unwrap_or_default(),
        };
        match library.add(info, view, &mask, l.pose, config) {
            Ok(()) => added += 1,
            Err(e) => eprintln!("{}: template skipped: {e}", where_()),
        }
    }
    if added == 0 {
        bail!("{}: no usable template", list.display());
    }
    // Templates of a built-in part get its model, for the render-and-compare refinement.
    for kind in PartKind::ALL {
        if library.names().iter().any(|n| n == kind.name()) {
            library.set_model(
                kind.name(),
                kind.mesh().context("building a built-in part")?,
                kind.colour(),
            );
        }
    }
    Ok(added)
}

/// Writes one template as `NNNN.png`, `NNNN_mask.png` and its `templates.jsonl` line: the
/// files [`add_directory`] reads.
pub fn write_template(
    dir: &Path,
    index: usize,
    part: &str,
    t: &RenderedTemplate,
    jsonl: &mut impl Write,
) -> Result<()> {
    let file = format!("{index:04}.png");
    let mask = format!("{index:04}_mask.png");
    let save = |name: &str, data: &[u8], colour| {
        let path = dir.join(name);
        image::save_buffer(&path, data, t.width, t.height, colour)
            .with_context(|| format!("writing {}", path.display()))
    };
    save(&file, &t.rgb, image::ExtendedColorType::Rgb8)?;
    save(&mask, &t.mask, image::ExtendedColorType::L8)?;
    let mut line = serde_json::json!({ "file": file, "mask": mask, "part": part, "width": t.width, "height": t.height });
    if let (Some(obj), serde_json::Value::Object(pose)) =
        (line.as_object_mut(), serde_json::to_value(t.pose)?)
    {
        obj.extend(pose);
    }
    writeln!(jsonl, "{line}")?;
    Ok(())
}
