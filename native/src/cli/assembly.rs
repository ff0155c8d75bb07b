//! `hrc-station assembly`: synthetic table scenes (the test instrument of the parts
//! detector) and, later, the understanding of assembly demonstrations.

use anyhow::{bail, Context, Result};
use hrc_core::parts::scene::{PartMeshes, TableFrame, TableScene};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `assembly`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand, Debug)]
enum Command {
    /// Render synthetic table scenes of the three parts with their ground truth.
    Render(RenderArgs),
    /// Classify point tracks (one per row, columns x0,y0,x1,y1,…): screw, insert, other.
    Motion(super::assembly_tracks::MotionArgs),
    /// Fit the likelihoods from labelled tracks and demonstrations; write the parameter file.
    Fit(super::assembly_fit::FitArgs),
    /// Classify a demonstration video frame by frame (Screw / Insert / Other) into task
    /// segments with the parts' poses.
    Understand(super::assembly_understand::UnderstandArgs),
}

/// Arguments of `assembly render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// First seed; frame k uses seed + k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of frames.
    #[arg(long, default_value_t = 10)]
    frames: u64,
    /// Output directory (created): frame_NNNN.png, truth.jsonl, camera.json.
    #[arg(long)]
    out: PathBuf,
    /// Also write depth_NNNN.png (16-bit, millimetres along the optical axis).
    #[arg(long)]
    depth: bool,
    /// Frame size WxH.
    #[arg(long, default_value = "640x480")]
    size: String,
}

pub fn run(args: Args) -> Result<ExitCode> {
    match args.command {
        Command::Render(a) => render(a),
        Command::Motion(a) => super::assembly_tracks::motion(a),
        Command::Fit(a) => super::assembly_fit::fit(a),
        Command::Understand(a) => super::assembly_understand::understand(a),
    }
}

/// `WxH` → (w, h), each 16..=4096.
pub(crate) fn parse_size(s: &str) -> Result<(u32, u32)> {
    let parsed = s
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (16..=4096).contains(&w) && (16..=4096).contains(&h) => Ok((w, h)),
        _ => bail!("--size {s:?}: give the frame size as WxH, each 16–4096 pixels, e.g. 640x480"),
    }
}

fn render(args: RenderArgs) -> Result<ExitCode> {
    let (w, h) = parse_size(&args.size)?;
    if args.frames == 0 || args.frames > 100_000 {
        bail!("--frames {}: give 1–100000 frames", args.frames);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let meshes = PartMeshes::built_in().context("building the built-in part meshes")?;
    let truth_path = args.out.join("truth.jsonl");
    let mut truth = std::io::BufWriter::new(
        std::fs::File::create(&truth_path)
            .with_context(|| format!("creating {}", truth_path.display()))?,
    );
    let mut camera = None;
    for k in 0..args.frames {
        let scene = TableScene::sample(args.seed.wrapping_add(k), w, h);
        camera.get_or_insert(scene.camera);
        let frame = scene.render(&meshes);
        let name = format!("frame_{k:04}.png");
        write_frame(&args.out, &name, &frame)?;
        if args.depth {
            write_depth(&args.out.join(format!("depth_{k:04}.png")), &frame)?;
        }
        writeln!(truth, "{}", truth_line(&name, &frame))?;
    }
    truth.flush()?;
    if let Some(c) = camera {
        let path = args.out.join("camera.json");
        std::fs::write(&path, serde_json::to_string_pretty(&c)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
    }
    eprintln!(
        "wrote {} frames, {} and camera.json to {}",
        args.frames,
        truth_path.display(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn write_frame(dir: &Path, name: &str, frame: &TableFrame) -> Result<()> {
    image::save_buffer(
        dir.join(name),
        &frame.rgb,
        frame.width,
        frame.height,
        image::ExtendedColorType::Rgb8,
    )
    .with_context(|| format!("writing {}", dir.join(name).display()))
}

fn write_depth(path: &Path, frame: &TableFrame) -> Result<()> {
    let img: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(frame.width, frame.height, frame.depth_mm.clone())
            .context("depth buffer size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// One line of truth.jsonl; pose fields only for parts on the table.
pub(crate) fn truth_line(name: &str, frame: &TableFrame) -> serde_json::Value {
    let parts: Vec<serde_json::Value> = frame
        .truth
        .iter()
        .map(|t| {
            let mut v = json!({
                "part": t.part.name(),
                "visible": t.visible,
                "present": t.present,
                "visible_fraction": round(t.visible_fraction, 3),
            });
            if t.present {
                v["x_mm"] = json!(round(t.x_mm, 2));
                v["y_mm"] = json!(round(t.y_mm, 2));
                v["yaw_deg"] = json!(round(t.yaw_deg, 2));
                v["box"] = json!(t.box_px);
            }
            v
        })
        .collect();
    json!({ "frame": name, "parts": parts })
}

fn round(v: f32, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (f64::from(v) * s).round() / s
}
