//! `hrc-station assembly`: synthetic table scenes (the test instrument of the parts
//! detector), synthetic assembly demonstration videos (`render --demo`) and, later, the
//! understanding of assembly demonstrations.

use crate::video::y4m::Y4mWriter;
use anyhow::{bail, Context, Result};
use hrc_core::assembly::demo::{DemoSpec, DemoTruth, Demonstration};
use hrc_core::parts::scene::{PartMeshes, PartTruth, TableFrame, TableScene};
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
    /// Render synthetic table scenes of the three parts with their ground truth, or with
    /// --demo a synthetic video of a person assembling them.
    Render(RenderArgs),
    /// Classify point tracks (one per row, columns x0,y0,x1,y1,…): screw, insert, other.
    Motion(super::assembly_tracks::MotionArgs),
    /// Fit the likelihoods from labelled tracks and demonstrations; write the parameter file.
    Fit(super::assembly_fit::FitArgs),
    /// Classify a demonstration video frame by frame (Screw / Insert / Other) into task
    /// segments with the parts' poses.
    Understand(super::assembly_understand::UnderstandArgs),
    /// Understand a demonstration live from a V4L2 camera (Ctrl-C ends the take).
    Live(super::assembly_live::LiveArgs),
}

/// Arguments of `assembly render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// First seed; frame k uses seed + k. With --demo: the demonstration's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of frames (default 10). With --demo: only the first N frames of the
    /// demonstration (default all; its script sets its length).
    #[arg(long)]
    frames: Option<u64>,
    /// Output directory (created): frame_NNNN.png, truth.jsonl, camera.json; with --demo
    /// video.y4m, truth.jsonl, camera.json.
    #[arg(long)]
    out: PathBuf,
    /// Also write depth_NNNN.png (16-bit, millimetres along the optical axis); with --demo
    /// into DIR/depth/.
    #[arg(long)]
    depth: bool,
    /// Render a demonstration of the assembly (30 fps y4m video and per-frame truth:
    /// class, part poses, the working hand's 21 joints) instead of separate scenes.
    #[arg(long)]
    demo: bool,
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
        Command::Live(a) => super::assembly_live::live(a),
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
    let frames = args.frames.unwrap_or(10);
    if frames == 0 || frames > 100_000 {
        bail!("--frames {frames}: give 1–100000 frames");
    }
    if args.demo {
        return render_demo(&args, w, h);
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
    for k in 0..frames {
        let scene = TableScene::sample(args.seed.wrapping_add(k), w, h);
        camera.get_or_insert(scene.camera);
        let frame = scene.render(&meshes);
        let name = format!("frame_{k:04}.png");
        write_frame(&args.out, &name, &frame)?;
        if args.depth {
            let path = args.out.join(format!("depth_{k:04}.png"));
            write_depth(&path, frame.width, frame.height, &frame.depth_mm)?;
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
        "wrote {frames} frames, {} and camera.json to {}",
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

fn write_depth(path: &Path, width: u32, height: u32, depth_mm: &[u16]) -> Result<()> {
    let img: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(width, height, depth_mm.to_vec())
            .context("depth buffer size")?;
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

/// `assembly render --demo`: DIR/video.y4m, DIR/truth.jsonl and DIR/camera.json (and
/// DIR/depth/depth_NNNN.png). Video and truth are written under temporary names and
/// renamed when every frame is in, so a failure leaves no half-written truth.
fn render_demo(args: &RenderArgs, w: u32, h: u32) -> Result<ExitCode> {
    let fps = 30;
    let out = &args.out;
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output directory {}", out.display()))?;
    let depth_dir = out.join("depth");
    if args.depth {
        std::fs::create_dir_all(&depth_dir)
            .with_context(|| format!("creating {}", depth_dir.display()))?;
    }
    let meshes = PartMeshes::built_in().context("building the built-in part meshes")?;
    let spec = DemoSpec {
        width: w,
        height: h,
        fps,
    };
    let demo = Demonstration::sample(args.seed, &spec);
    let (video_path, truth_path) = (out.join("video.y4m"), out.join("truth.jsonl"));
    let (video_tmp, truth_tmp) = (out.join("video.y4m.tmp"), out.join("truth.jsonl.tmp"));
    let create = |path: &Path| {
        std::fs::File::create(path)
            .map(std::io::BufWriter::new)
            .with_context(|| format!("creating {}", path.display()))
    };
    let mut video = Y4mWriter::new(create(&video_tmp)?, w, h, fps)?;
    let mut truth = create(&truth_tmp)?;
    // A prefix of the script when --frames asks for fewer (a shorter test video).
    let n = args
        .frames
        .map_or(demo.frames(), |k| demo.frames().min(k as usize));
    let started = std::time::Instant::now();
    for i in 0..n {
        let frame = demo.render_frame(i, &meshes);
        video
            .write_frame(&frame.rgb)
            .with_context(|| format!("writing {}", video_tmp.display()))?;
        if args.depth {
            let path = depth_dir.join(format!("depth_{i:04}.png"));
            write_depth(&path, frame.width, frame.height, &frame.depth_mm)?;
        }
        writeln!(truth, "{}", demo_truth_line(&frame.truth))
            .with_context(|| format!("writing {}", truth_tmp.display()))?;
        if i % 15 == 0 || i + 1 == n {
            eprint!("\rdemo seed {}: frame {}/{n}", args.seed, i + 1);
        }
    }
    eprintln!();
    let video = video.finish()?;
    for (file, path) in [(video, &video_tmp), (truth, &truth_tmp)] {
        file.into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let camera = serde_json::to_string_pretty(demo.camera())? + "\n";
    crate::write_replacing(&out.join("camera.json"), camera.as_bytes())
        .with_context(|| format!("writing {}", out.join("camera.json").display()))?;
    std::fs::rename(&video_tmp, &video_path)
        .with_context(|| format!("renaming {} to video.y4m", video_tmp.display()))?;
    std::fs::rename(&truth_tmp, &truth_path)
        .with_context(|| format!("renaming {} to truth.jsonl", truth_tmp.display()))?;
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "wrote {n} frames ({:.1} s of video at {fps} fps) in {secs:.1} s ({:.1} ms a frame): {}, {} and camera.json in {}",
        n as f64 / f64::from(fps),
        1000.0 * secs / n.max(1) as f64,
        video_path.display(),
        truth_path.display(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// One line of a demonstration's truth.jsonl: frame, class, parts (as [`truth_line`]'s,
/// with the pose of held parts too, plus `z_mm`), the working hand's 21 joints (millimetres, table frame, 0.01 mm).
pub(crate) fn demo_truth_line(t: &DemoTruth) -> serde_json::Value {
    let parts: Vec<serde_json::Value> = t
        .parts
        .iter()
        .map(|p| {
            // Every part of a demonstration is somewhere in the scene: lying, held or
            // assembled; its pose is given whether or not it is `present` (on the table).
            let mut v = part_json(&p.truth, true);
            v["z_mm"] = json!(round(p.z_mm, 2));
            v
        })
        .collect();
    let joints: Vec<[f64; 3]> = t.joints.iter().map(|j| j.map(|v| round(v, 2))).collect();
    json!({ "frame": t.frame, "class": t.class.name(), "parts": parts, "joints": joints })
}

/// One line of truth.jsonl; pose fields only for parts on the table.
pub(crate) fn truth_line(name: &str, frame: &TableFrame) -> serde_json::Value {
    let parts: Vec<serde_json::Value> = frame
        .truth
        .iter()
        .map(|t| part_json(t, t.present))
        .collect();
    json!({ "frame": name, "parts": parts })
}

/// A part's truth as JSON, with its pose fields when `pose`.
fn part_json(t: &PartTruth, pose: bool) -> serde_json::Value {
    let mut v = json!({
        "part": t.part.name(),
        "visible": t.visible,
        "present": t.present,
        "visible_fraction": round(t.visible_fraction, 3),
    });
    if pose {
        v["x_mm"] = json!(round(t.x_mm, 2));
        v["y_mm"] = json!(round(t.y_mm, 2));
        v["yaw_deg"] = json!(round(t.yaw_deg, 2));
        v["box"] = json!(t.box_px);
    }
    v
}

fn round(v: f32, digits: i32) -> f64 {
    let s = 10f64.powi(digits);
    (f64::from(v) * s).round() / s
}
