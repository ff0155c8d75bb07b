//! `hrc-station assembly live`: the understanding of a demonstration from a V4L2 camera,
//! as it happens; Ctrl-C ends the take and prints its segments.

use super::assembly_understand::{observe_frames, FeatureArg, JointSource, ObserveOptions};
use crate::assembly::load_params;
use crate::assembly::observe::PART_ORDER;
use crate::camera::{Camera, CameraRequest};
use anyhow::{Context, Result};
use hrc_core::assembly::understand::{Features, FrameResult, Understanding};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `assembly live`.
#[derive(clap::Args, Debug)]
pub struct LiveArgs {
    /// The V4L2 capture device.
    #[arg(long, default_value = "/dev/video0")]
    camera: PathBuf,
    /// Frame size to ask the camera for, WxH.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// The table calibration (camera.json): with it, segments carry the parts' poses.
    #[arg(long)]
    camera_calibration: Option<PathBuf>,
    /// One JSON line per frame and per segment instead of a live line and a table.
    #[arg(long)]
    json: bool,
    /// Which features the classifier uses.
    #[arg(long, value_enum, default_value_t = FeatureArg::Both)]
    features: FeatureArg,
    /// The fitted parameter file [default: the shipped one].
    #[arg(long)]
    params: Option<PathBuf>,
}

/// `assembly live`.
pub fn live(args: LiveArgs) -> Result<ExitCode> {
    let (width, height) = super::assembly::parse_size(&args.size)?;
    let params = load_params(args.params.as_deref())?;
    let features: Features = args.features.into();
    let mut classifier = Understanding::new(&params, features)?;
    let mut camera = Camera::open(
        &args.camera,
        &CameraRequest {
            width,
            height,
            ..CameraRequest::default()
        },
    )
    .with_context(|| format!("opening the camera {}", args.camera.display()))?;
    let stop = crate::startup::stop_on_ctrl_c(&mut std::io::stderr());
    eprintln!(
        "understanding {} live; Ctrl-C ends the take",
        args.camera.display()
    );
    let options = ObserveOptions {
        parts: features != Features::Hand,
        joints: (features != Features::Parts).then_some(JointSource::Net),
        camera_calibration: args.camera_calibration.clone(),
        noise_seed: 0,
        progress: false,
        depth: None,
        model: None,
    };
    let json = args.json;
    let mut out = std::io::stdout().lock();
    let show = |r: &FrameResult, out: &mut dyn Write| -> Result<()> {
        if json {
            writeln!(out, "{}", super::assembly_understand::frame_line(r))?;
        } else {
            let bar = |v: f32| "#".repeat((v * 10.0).round() as usize);
            eprint!(
                "\r  frame {:>6}  screw {:<10} insert {:<10} other {:<10} {:<7}",
                r.frame,
                bar(r.p[0]),
                bar(r.p[1]),
                bar(r.p[2]),
                r.class.name()
            );
        }
        Ok(())
    };
    let name = args.camera.display().to_string();
    observe_frames(
        &mut camera,
        &name,
        args.camera_calibration.as_deref(),
        &options,
        None,
        Some(stop),
        |_, obs| {
            if let Some(r) = classifier.push(obs) {
                show(&r, &mut out)?;
            }
            Ok(())
        },
    )?;
    for r in classifier.flush() {
        show(&r, &mut out)?;
    }
    if !json {
        eprintln!();
    }
    let names: Vec<&str> = PART_ORDER.iter().map(|k| k.name()).collect();
    let tasks = classifier.segments(&names);
    // The table's seconds assume 30 fps, a UVC webcam's rate at 640×480 (the capture does
    // not negotiate a frame rate).
    super::assembly_understand::print_segments(&mut out, &tasks, json, 30.0)?;
    Ok(ExitCode::SUCCESS)
}
