//! `hrc-station samples`: its arguments and its call.

use crate::samples::difficulty;
use anyhow::{Context, Result};
use hrc_core::pose::Pose;
use hrc_core::synth::{render, SceneSpec};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `samples`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory (created).
    #[arg(long)]
    out: PathBuf,
    /// Frames per pose.
    #[arg(long, default_value_t = 5)]
    per_pose: u64,
    /// clean, typical or hard.
    #[arg(long, default_value = "typical")]
    difficulty: String,
    /// Frame width.
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Frame height.
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// First seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let d = difficulty(&args.difficulty)?;
    let dir = args.out.join("images");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let csv_path = args.out.join("labels.csv");
    let mut csv = std::fs::File::create(&csv_path)
        .with_context(|| format!("creating {}", csv_path.display()))?;
    writeln!(
        csv,
        "file,pose,extended_fingers,thumb_extended,xmin,ymin,xmax,ymax"
    )?;
    let mut buf = Vec::new();
    for pose in Pose::ALL {
        for k in 0..args.per_pose {
            let seed = args
                .seed
                .wrapping_add(k)
                .wrapping_add(1_000_003 * pose.index() as u64);
            let spec = SceneSpec::sample(seed, Some(pose), args.width, args.height, d);
            let truth = render(&spec, &mut buf);
            let (w, h) = spec.effective_size();
            let name = format!("{}_{seed}.png", pose.label());
            image::save_buffer(dir.join(&name), &buf, w, h, image::ExtendedColorType::Rgb8)
                .with_context(|| format!("writing {name}"))?;
            let f = pose.fingers();
            let b = truth.hand_box;
            writeln!(
                csv,
                "images/{name},{},{},{},{},{},{},{}",
                pose.label(),
                f.count(),
                u8::from(f.has(hrc_core::pose::finger::THUMB)),
                b[0],
                b[1],
                b[2],
                b[3]
            )?;
        }
    }
    eprintln!(
        "wrote {} frames and {}",
        14 * args.per_pose,
        csv_path.display()
    );
    Ok(ExitCode::SUCCESS)
}
