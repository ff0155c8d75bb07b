//! `hrc-station video`: its arguments and its call.

use crate::samples::difficulty;
use crate::serve::video::{parse_pose, plan, write_y4m};
use anyhow::{bail, Context, Result};
use hrc_core::pose::Pose;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `video`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output file (.y4m).
    #[arg(long)]
    out: PathBuf,
    /// Comma-separated pose labels, e.g. `RB,3` or `RA,RA,M3` ("M3" = "3").
    #[arg(long)]
    poses: String,
    /// Frame width (even).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Frame height (even).
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Frames per second.
    #[arg(long, default_value_t = 15)]
    fps: u32,
    /// How long each pose is shown.
    #[arg(long, default_value_t = 2.0)]
    seconds_per_pose: f32,
    /// How long the hand is out of the frame before each pose (and after the last).
    #[arg(long, default_value_t = 0.6)]
    gap_seconds: f32,
    /// Scene seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// clean, typical or hard.
    #[arg(long, default_value = "clean")]
    difficulty: String,
    /// Also run the recogniser on each pose's frame (after the 4:2:0 round trip) and print
    /// what it reads; exit 1 if any pose is misread.
    #[arg(long)]
    check: bool,
}

/// Runs `video`.
pub fn run(args: Args) -> Result<ExitCode> {
    let d = difficulty(&args.difficulty)?;
    let poses = args
        .poses
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(parse_pose)
        .collect::<Result<Vec<_>>>()?;
    if poses.is_empty() {
        bail!("--poses is empty: give at least one pose label");
    }
    if !args.width.is_multiple_of(2)
        || !args.height.is_multiple_of(2)
        || args.width == 0
        || args.height == 0
    {
        bail!(
            "4:2:0 needs an even, non-zero width and height; got {} × {}",
            args.width,
            args.height
        );
    }
    if !(args.seconds_per_pose > 0.0 && args.gap_seconds >= 0.0) {
        bail!("--seconds-per-pose must be > 0 and --gap-seconds ≥ 0");
    }
    let segments = plan(
        &poses,
        args.width,
        args.height,
        args.fps,
        args.seconds_per_pose,
        args.gap_seconds,
        args.seed,
        d,
    );
    if let Some(dir) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut out = std::io::BufWriter::new(file);
    let readings = write_y4m(
        &mut out,
        &segments,
        args.width,
        args.height,
        args.fps,
        args.check,
    )
    .with_context(|| format!("writing {}", args.out.display()))?;
    let frames: u32 = segments.iter().map(|s| s.frames).sum();
    eprintln!(
        "wrote {} ({frames} frames, {} × {} at {} fps, {:.1} s)",
        args.out.display(),
        args.width,
        args.height,
        args.fps,
        frames as f32 / args.fps as f32
    );
    let mut ok = true;
    for (shown, read) in &readings {
        let r = read.map_or("none", Pose::label);
        ok &= *read == Some(*shown);
        println!("check: shown {} read {r}", shown.label());
    }
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
