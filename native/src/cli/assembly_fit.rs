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
use hrc_core::assembly::understand::{FeatureStream, Features, FrameFeatures, Understanding};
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
const STILL_CANDIDATES_MM: [f32; 7] = [1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 16.0];

/// The temporal settings tried (hand weight, parts weight, stay).
const HAND_WEIGHTS: [f32; 4] = [0.1, 0.25, 0.5, 1.0];
const PARTS_WEIGHTS: [f32; 4] = [0.1, 0.25, 0.5, 1.0];
const STAYS: [f32; 3] = [0.9, 0.95, 0.98];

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
    };
    // Per video: the features of every frame and the frame labels.
    let mut videos: Vec<(Vec<FrameFeatures>, Vec<Action>)> = Vec::new();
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
        let mut stream = FeatureStream::new(base_motion.window);
        let mut features: Vec<FrameFeatures> = observed
            .observations
            .iter()
            .filter_map(|o| stream.push(o))
            .collect();
        features.extend(stream.flush());
        eprintln!("  {}: {} frames", d.video.display(), features.len());
        videos.push((features, labels));
    }
    let label_of = |labels: &[Action], f: &FrameFeatures| labels.get(f.frame).copied();
    let hand_samples: Vec<(Action, Vec<Vec3>)> = videos
        .iter()
        .flat_map(|(fs, labels)| {
            fs.iter()
                .filter_map(move |f| Some((label_of(labels, f)?, f.track.clone())))
        })
        .collect();
    let parts_samples: Vec<(Action, Vec<f32>)> = videos
        .iter()
        .flat_map(|(fs, labels)| {
            fs.iter()
                .filter_map(move |f| Some((label_of(labels, f)?, f.parts?.to_vec())))
        })
        .collect();
    let (hand, hand_accuracy) =
        HandModel::fit(&hand_samples, Vec3::Z, base_motion, &STILL_CANDIDATES_MM)?;
    let parts = PartsModel::fit(
        PART_ORDER.iter().map(|k| k.name().to_string()).collect(),
        &parts_samples,
    )?;
    params.version = PARAMS_VERSION;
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
                for (fs, labels) in &videos {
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
    let mut notes = vec![format!(
        "joints: {} labelled windows from {} demonstrations, still_extent {} mm, {:.1} % right on them (hand alone, per window)",
        hand_samples.len(),
        demos.len(),
        params.joints.as_ref().map_or(0.0, |j| j.motion.still_extent),
        100.0 * hand_accuracy
    )];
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
