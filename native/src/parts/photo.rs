//! `parts templates --image PHOTO --mask MASK.png`: templates taught from a photo of the
//! part, written as the CAD path writes them.

use anyhow::{bail, Context, Result};
use hrc_core::image::plane::Plane;
use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::parts::photo::{photo_templates, PhotoError, PhotoSpec};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// Reads the photo and its mask, makes the templates of `spec` and writes them to `out`
/// (`NNNN.png`, `NNNN_mask.png`, `templates.jsonl`), named `part` or the photo's file stem.
pub fn write_templates(
    image: &Path,
    mask: &Path,
    part: Option<&str>,
    spec: &PhotoSpec,
    out: &Path,
) -> Result<ExitCode> {
    let rgb = image::open(image)
        .with_context(|| {
            format!(
                "reading the photo {}; give a PNG or JPEG file",
                image.display()
            )
        })?
        .to_rgb8();
    let grey = image::open(mask)
        .with_context(|| {
            format!(
                "reading the mask {}; give a PNG the photo's size, non-zero on the part",
                mask.display()
            )
        })?
        .to_luma8();
    let (w, h) = rgb.dimensions();
    let view = ImageView::packed(rgb.as_raw(), w, h, PixelFormat::Rgb8)
        .with_context(|| format!("the photo {}", image.display()))?;
    let (mw, mh) = grey.dimensions();
    let plane = Plane {
        width: mw as usize,
        height: mh as usize,
        data: grey.into_raw(),
    };
    let templates = match photo_templates(view, &plane, spec) {
        Ok(t) => t,
        Err(PhotoError::MaskSizeMismatch { .. }) => bail!(
            "the mask {} is {mw}×{mh} pixels but the photo {} is {w}×{h}; give a mask of the photo's size",
            mask.display(),
            image.display()
        ),
        Err(PhotoError::EmptyMask) => bail!(
            "the mask {} is empty: no pixel is non-zero, so no part is marked in {}",
            mask.display(),
            image.display()
        ),
        Err(e) => {
            return Err(e).with_context(|| {
                format!(
                    "teaching templates from {} with {} (check --scales and --rotation-step)",
                    image.display(),
                    mask.display()
                )
            })
        }
    };
    let name = match part {
        Some(p) if !p.trim().is_empty() => p.trim().to_string(),
        _ => image
            .file_stem()
            .map_or_else(|| "part".to_string(), |s| s.to_string_lossy().into_owned()),
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output directory {}", out.display()))?;
    let list = out.join("templates.jsonl");
    let mut jsonl = std::io::BufWriter::new(
        std::fs::File::create(&list).with_context(|| format!("creating {}", list.display()))?,
    );
    for (i, t) in templates.iter().enumerate() {
        super::library::write_template(out, i, &name, t, &mut jsonl)?;
    }
    jsonl.flush()?;
    eprintln!(
        "wrote {} templates of {name} from {} and {} to {}",
        templates.len(),
        image.display(),
        list.display(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
