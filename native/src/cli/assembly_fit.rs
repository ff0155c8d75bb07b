//! `hrc-station assembly fit`: the likelihoods fitted from labelled tracks and
//! demonstrations, written as the parameter file the other commands load.

use super::assembly_tracks::fit_tracks;
use super::assembly_understand::{observe_video, DemoFiles, JointSource, ObserveOptions};
use crate::assembly::load_params;
use crate::assembly::observe::PART_ORDER;
use crate::assembly::tracks::Rows;
use anyhow::{bail, Context, Result};
use glam::Vec3;
use hrc_core::assembly::motion::MotionConfig;
use hrc_core::assembly::params::{AssemblyParams, HandModel, PartsModel, PARAMS_VERSION};
use hrc_core::assembly::temporal::TemporalConfig;
use hrc_core::assembly::understand::{
    FeatureStream, Features, FrameFeatures, Observation, TrackedPoint, Understanding,
};
use hrc_core::assembly::Action;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `assembly fit`.
#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// Where to write the parameter file.
    #[arg(long)]
    out: PathBuf,
    /// Start from this parameter file (sections not refitted are kept) [default: the
    /// shipped one].
    #[arg(long)]
    params: Option<PathBuf>,
    /// Which rows of track files to fit on (by the parity of their `row` id).
    #[arg(long, value_enum, default_value_t = Rows::All)]
    rows: Rows,
    /// Size of the frame tracks were taken in, WxH.
    #[arg(long, default_value = "960x540")]
    frame: String,
    /// A note stored in the file: what it was fitted on.
    #[arg(long)]
    note: Option<String>,
    /// Seed of the synthetic joint noise on demonstrations (as `understand --noise-seed`).
    #[arg(long, default_value_t = 1)]
    noise_seed: u64,
    /// Labelled track files (.csv with a `class` column) and demonstration directories
    /// (video.y4m with truth.jsonl and camera.json, as `assembly render --demo` writes).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// `assembly fit`.
pub fn fit(args: FitArgs) -> Result<ExitCode> {
    let frame = super::assembly::parse_size(&args.frame)?;
    let mut params = load_params(args.params.as_deref())?;
    let (mut tracks, mut demos) = (Vec::new(), Vec::new());
    for input in &args.inputs {
        if input
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            tracks.push(input.clone());
        } else if input.is_dir() || input.extension().is_some_and(|e| e == "y4m") {
            demos.push(DemoFiles::find(input)?);
        } else {
            bail!(
                "{}: give labelled track files (.csv) or demonstration directories (video.y4m + truth.jsonl)",
                input.display()
            );
        }
    }
    let mut notes = Vec::new();
    if !tracks.is_empty() {
        notes.push(fit_tracks(&mut params, &tracks, args.rows, frame)?);
    }
    if !demos.is_empty() {
        notes.extend(fit_demos(&mut params, &demos, args.noise_seed)?);
    }
    if let Some(n) = args.note {
        params.fitted_on = n;
    }
    params.check().context("the fitted parameters")?;
    crate::write_replacing(&args.out, (params.to_json() + "\n").as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    for n in notes {
        eprintln!("{n}");
    }
    eprintln!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The still-extent candidates for joints in the base frame (millimetres).
const STILL_CANDIDATES_MM: [f32; 9] = [1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 16.0, 24.0, 32.0];

/// The window shapes tried for joints (window, chunk, offset), frames.
const WINDOWS: [(usize, usize, usize); 4] = [(16, 5, 2), (24, 8, 3), (32, 10, 4), (48, 14, 6)];

/// The smoothing half-widths tried for joints, frames.
const SMOOTHING: [usize; 2] = [0, 2];

/// The temporal settings tried (hand weight, parts weight, stay).
const HAND_WEIGHTS: [f32; 4] = [0.1, 0.25, 0.5, 1.0];
const PARTS_WEIGHTS: [f32; 4] = [0.1, 0.25, 0.5, 1.0];
const STAYS: [f32; 4] = [0.8, 0.9, 0.95, 0.98];

/// Fits the `joints` hand model, the `parts` model and the temporal weights from labelled
/// demonstrations, through the same observation path `understand --joints truth` takes.
fn fit_demos(
    params: &mut AssemblyParams,
    demos: &[DemoFiles],
    noise_seed: u64,
) -> Result<Vec<String>> {
    let base_motion = params
        .joints
        .as_ref()
        .map_or(MotionConfig::default(), |m| m.motion);
    let options = ObserveOptions {
        parts: true,
        joints: Some(JointSource::Truth),
        camera_calibration: None,
        noise_seed,
        progress: false,
        depth: None,
        model: None,
    };
    // Per video: the observations and the frame labels, read once.
    let mut videos: Vec<(Vec<Observation>, Vec<Action>)> = Vec::new();
    for d in demos {
        if d.truth.is_none() {
            bail!(
                "{}: fitting needs truth.jsonl beside the video",
                d.video.display()
            );
        }
        let observed = observe_video(d, &options, |_, _| Ok(()))?;
        let labels: Vec<Action> = observed
            .truth
            .as_ref()
            .map(|t| t.iter().map(|f| f.class).collect())
            .unwrap_or_default();
        eprintln!("  {}: {} frames", d.video.display(), labels.len());
        videos.push((observed.observations, labels));
    }
    let features_of =
        |window: usize, point: TrackedPoint| -> Vec<(Vec<FrameFeatures>, &[Action])> {
            videos
                .iter()
                .map(|(obs, labels)| {
                    let mut stream = FeatureStream::new(window, point);
                    let mut fs: Vec<FrameFeatures> =
                        obs.iter().filter_map(|o| stream.push(o)).collect();
                    fs.extend(stream.flush());
                    (fs, labels.as_slice())
                })
                .collect()
        };
    let label_of = |labels: &[Action], f: &FrameFeatures| labels.get(f.frame).copied();

    // The hand model: the tracked point, window shape and smoothing with the best
    // per-window accuracy (each fit chooses its still extent itself).
    let mut best_hand: Option<(HandModel, f32)> = None;
    for point in TrackedPoint::ALL {
        for (window, chunk, offset) in WINDOWS {
            let feats = features_of(window, point);
            let samples: Vec<(Action, Vec<Vec3>)> = feats
                .iter()
                .flat_map(|(fs, labels)| {
                    fs.iter()
                        .filter_map(move |f| Some((label_of(labels, f)?, f.track.clone())))
                })
                .collect();
            for smooth in SMOOTHING {
                let motion = MotionConfig {
                    window,
                    chunk,
                    offset,
                    smooth,
                    ..base_motion
                };
                let (mut model, acc) =
                    HandModel::fit(&samples, Vec3::Z, motion, &STILL_CANDIDATES_MM)?;
                model.point = point;
                if best_hand.as_ref().is_none_or(|(_, a)| acc > *a) {
                    best_hand = Some((model, acc));
                }
            }
        }
    }
    let Some((hand, hand_accuracy)) = best_hand else {
        bail!("no hand model could be fitted");
    };
    let feats = features_of(hand.motion.window, hand.point);
    let hand_windows = feats.iter().map(|(fs, _)| fs.len()).sum::<usize>();
    let parts_samples: Vec<(Action, Vec<f32>)> = feats
        .iter()
        .flat_map(|(fs, labels)| {
            fs.iter()
                .filter_map(move |f| Some((label_of(labels, f)?, f.parts?.to_vec())))
        })
        .collect();
    let parts = PartsModel::fit(
        PART_ORDER.iter().map(|k| k.name().to_string()).collect(),
        &parts_samples,
    )?;
    params.version = PARAMS_VERSION;
    let hand_note = format!(
        "joints: {hand_windows} labelled windows from {} demonstrations; point {:?}, window {}, chunk {}, offset {}, smooth {}, still_extent {} mm: {:.1} % right on them (hand alone, per window)",
        demos.len(),
        hand.point,
        hand.motion.window,
        hand.motion.chunk,
        hand.motion.offset,
        hand.motion.smooth,
        hand.motion.still_extent,
        100.0 * hand_accuracy
    );
    params.joints = Some(hand);
    params.parts = Some(parts);

    // The temporal settings: the best mean frame accuracy over the videos.
    let mut best: Option<(TemporalConfig, f32)> = None;
    for &hand_weight in &HAND_WEIGHTS {
        for &parts_weight in &PARTS_WEIGHTS {
            for &stay in &STAYS {
                let temporal = TemporalConfig {
                    hand_weight,
                    parts_weight,
                    stay,
                    ..params.temporal
                };
                let trial = AssemblyParams {
                    temporal,
                    ..params.clone()
                };
                let mut right = 0usize;
                let mut total = 0usize;
                for (fs, labels) in &feats {
                    let mut u = Understanding::new(&trial, Features::Both)?;
                    for f in fs {
                        let r = u.push_features(f);
                        right += usize::from(label_of(labels, f) == Some(r.class));
                        total += 1;
                    }
                }
                let acc = right as f32 / total.max(1) as f32;
                if best.is_none_or(|(_, a)| acc > a) {
                    best = Some((temporal, acc));
                }
            }
        }
    }
    let mut notes = vec![hand_note];
    notes.push(format!("parts: {} labelled frames", parts_samples.len()));
    if let Some((t, acc)) = best {
        params.temporal = t;
        notes.push(format!(
            "temporal: hand_weight {}, parts_weight {}, stay {}: fused frame accuracy {:.1} % on the fitting demonstrations",
            t.hand_weight,
            t.parts_weight,
            t.stay,
            100.0 * acc
        ));
    }
    Ok(notes)
}
