//! `hrc-station assembly understand`: a demonstration video classified frame by frame into
//! Screw / Insert / Other, then cut into task segments with the parts' poses.

use crate::assembly::load_params;
use crate::assembly::observe::{read_truth, NormalDraws, PartsObserver, TruthFrame, PART_ORDER};
use crate::assembly::plot::probability_plot;
use crate::parts::detect::read_calibration;
use crate::video::y4m::Y4mReader;
use anyhow::{bail, Context, Result};
use hrc_core::assembly::hand::{net_noise_mm, noisy_joints, HandTracker, HandTrackerConfig};
use hrc_core::assembly::observe::{hand_on_table, FrameLine};
use hrc_core::assembly::params::AssemblyParams;
use hrc_core::assembly::temporal::{segment_f1, segments, Segment};
use hrc_core::assembly::understand::{
    Features, FrameResult, Observation, TaskSegment, Understanding,
};
use hrc_core::assembly::Action;
use hrc_core::image::{ImageView, PixelFormat};
use serde_json::json;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Where the hand's joints come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum JointSource {
    /// The hand-landmark net, found in the whole frame and tracked.
    Net,
    /// The demonstration's truth.jsonl, with noise shaped like the net's measured error
    /// (for synthetic videos, whose drawn hands the net may not read).
    Truth,
}

/// Which features to use (`--features`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FeatureArg {
    /// The hand's motion only.
    Hand,
    /// The parts' state only.
    Parts,
    /// Both, fused.
    Both,
}

impl From<FeatureArg> for Features {
    fn from(f: FeatureArg) -> Features {
        match f {
            FeatureArg::Hand => Features::Hand,
            FeatureArg::Parts => Features::Parts,
            FeatureArg::Both => Features::Both,
        }
    }
}

/// Arguments of `assembly understand`.
#[derive(clap::Args, Debug)]
pub struct UnderstandArgs {
    /// One JSON line per frame, then one per segment, instead of a table.
    #[arg(long)]
    json: bool,
    /// Which features the classifier uses.
    #[arg(long, value_enum, default_value_t = FeatureArg::Both)]
    features: FeatureArg,
    /// Where the hand's joints come from.
    #[arg(long, value_enum, default_value_t = JointSource::Net)]
    joints: JointSource,
    /// Depth frames (depth_NNNN.png, 16-bit millimetres) to lift the net's joints to 3-D.
    #[arg(long)]
    depth: Option<PathBuf>,
    /// Draw the three probability curves (and the truth, when truth.jsonl is beside the
    /// video) to this SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The fitted parameter file [default: the shipped one].
    #[arg(long)]
    params: Option<PathBuf>,
    /// The table calibration [default: camera.json beside the video].
    #[arg(long)]
    camera_calibration: Option<PathBuf>,
    /// The hand landmark model (--joints net) [default: $HRC_MODEL, else
    /// models/hand_landmark_full.hrcnn].
    #[arg(long)]
    model: Option<PathBuf>,
    /// Seed of the synthetic joint noise (--joints truth).
    #[arg(long, default_value_t = 1)]
    noise_seed: u64,
    /// Also classify the same observations with the hand alone and the parts alone and
    /// print all three scores against truth.jsonl on stderr (`compare: features …`): one
    /// pass over the video instead of three. Needs the fused features (the default).
    #[arg(long)]
    compare: bool,
    /// The video (.y4m), or a directory holding video.y4m.
    video: PathBuf,
}

/// The files of one demonstration: the video and what lies beside it.
#[derive(Debug, Clone)]
pub struct DemoFiles {
    /// The y4m video.
    pub video: PathBuf,
    /// truth.jsonl beside it, when present.
    pub truth: Option<PathBuf>,
    /// camera.json beside it, when present.
    pub camera: Option<PathBuf>,
}

impl DemoFiles {
    /// The files for `path`: a .y4m file or a directory with video.y4m.
    ///
    /// # Errors
    /// Neither exists.
    pub fn find(path: &Path) -> Result<DemoFiles> {
        let video = if path.is_dir() {
            path.join("video.y4m")
        } else {
            path.to_path_buf()
        };
        if !video.is_file() {
            bail!(
                "{}: no video here; give a .y4m file or a directory with video.y4m (as `assembly render --demo` writes)",
                video.display()
            );
        }
        let dir = video.parent().unwrap_or(Path::new("."));
        let beside = |name: &str| Some(dir.join(name)).filter(|p| p.is_file());
        Ok(DemoFiles {
            truth: beside("truth.jsonl"),
            camera: beside("camera.json"),
            video,
        })
    }
}

/// Where frames come from: a y4m file or a V4L2 camera.
pub trait Frames {
    /// The next RGB8 frame (`rgb`, width, height) into `buf`; `None` at the end.
    ///
    /// # Errors
    /// A read error that ends the stream.
    fn next_into(&mut self, buf: &mut Vec<u8>) -> Result<Option<(u32, u32)>>;
}

impl<R: std::io::Read> Frames for Y4mReader<R> {
    fn next_into(&mut self, buf: &mut Vec<u8>) -> Result<Option<(u32, u32)>> {
        Ok(self.next_frame()?.map(|f| {
            *buf = f.rgb;
            (f.width, f.height)
        }))
    }
}

impl Frames for crate::camera::Camera {
    fn next_into(&mut self, buf: &mut Vec<u8>) -> Result<Option<(u32, u32)>> {
        loop {
            match self.next_frame() {
                Ok(f) => {
                    buf.clear();
                    buf.extend_from_slice(f.data);
                    return Ok(Some((f.width, f.height)));
                }
                // One bad frame: skip it, as the station does.
                Err(e) if e.is_transient() => continue,
                Err(e) => return Err(e.into()),
            }
        }
    }
}

/// Everything `understand` and `fit` need per frame, read in one pass over the video.
pub struct ObservedVideo {
    /// One observation per frame.
    pub observations: Vec<Observation>,
    /// The truth, when known (as many frames as the video).
    pub truth: Option<Vec<TruthFrame>>,
    /// Frames per second.
    pub fps: f32,
    /// Milliseconds of observation work (parts + hand) per frame, mean.
    pub ms_per_frame: f64,
    /// Frames in which the hand's joints were known.
    pub hand_frames: usize,
}

/// Options of [`observe_video`].
#[derive(Debug, Clone)]
pub struct ObserveOptions {
    /// Run the parts detector.
    pub parts: bool,
    /// Take joints at all, and from where.
    pub joints: Option<JointSource>,
    /// Calibration override.
    pub camera_calibration: Option<PathBuf>,
    /// Noise seed for truth joints.
    pub noise_seed: u64,
    /// Show a progress line on stderr.
    pub progress: bool,
    /// Depth frames directory (net joints).
    pub depth: Option<PathBuf>,
    /// The landmark model (net joints) [default: found as the station finds it].
    pub model: Option<PathBuf>,
}

/// Reads the video and observes every frame, calling `each` as frames are observed.
///
/// # Errors
/// The video, truth or calibration cannot be read, or they disagree in length.
pub fn observe_video(
    files: &DemoFiles,
    options: &ObserveOptions,
    each: impl FnMut(usize, &Observation) -> Result<()>,
) -> Result<ObservedVideo> {
    let mut reader = Y4mReader::open(&files.video)
        .with_context(|| format!("opening {}", files.video.display()))?;
    let (num, den) = reader.fps();
    let fps = if den > 0 {
        num as f32 / den as f32
    } else {
        30.0
    };
    let truth = files.truth.as_deref().map(read_truth).transpose()?;
    let calibration = options
        .camera_calibration
        .clone()
        .or_else(|| files.camera.clone());
    if options.joints == Some(JointSource::Truth) && truth.is_none() {
        bail!(
            "--joints truth needs truth.jsonl beside {} (synthetic demonstrations have one)",
            files.video.display()
        );
    }
    let name = files.video.display().to_string();
    let mut observed = observe_frames(
        &mut reader,
        &name,
        calibration.as_deref(),
        options,
        truth.as_deref(),
        None,
        each,
    )?;
    if let Some(t) = &truth {
        if t.len() != observed.observations.len() {
            bail!(
                "truth.jsonl has {} lines but the video {} frames; they must be one line per frame",
                t.len(),
                observed.observations.len()
            );
        }
    }
    observed.truth = truth;
    observed.fps = fps;
    Ok(observed)
}

/// Observes frames from `frames` until it ends or `stop` is set.
///
/// # Errors
/// A frame cannot be read, the calibration cannot be read, or the truth is shorter.
pub fn observe_frames(
    frames: &mut dyn Frames,
    name: &str,
    calibration: Option<&Path>,
    options: &ObserveOptions,
    truth: Option<&[TruthFrame]>,
    stop: Option<&std::sync::atomic::AtomicBool>,
    mut each: impl FnMut(usize, &Observation) -> Result<()>,
) -> Result<ObservedVideo> {
    let calibration = calibration.map(read_calibration).transpose()?;
    if options.parts && calibration.is_none() {
        eprintln!(
            "NOTICE: no camera calibration (camera.json beside the video or --camera-calibration): parts are found but not posed, so segments carry no poses"
        );
    }
    let mut parts = if options.parts {
        Some(PartsObserver::built_in(calibration)?)
    } else {
        None
    };
    let mut net_hand = match options.joints {
        Some(JointSource::Net) => {
            let Some(calibration) = calibration else {
                bail!("--joints net needs the table calibration (camera.json beside the video or --camera-calibration) to place the hand on the table");
            };
            let net = match &options.model {
                Some(p) => crate::model::load(p)?,
                None => {
                    let paths = crate::model::default_model_paths();
                    let Some(p) = paths.iter().find(|p| p.is_file()) else {
                        bail!("--joints net needs the hand landmark model (run scripts/fetch-model.sh, or give --model); on synthetic demonstrations use --joints truth");
                    };
                    crate::model::load(p)?
                }
            };
            Some((
                HandTracker::new(net, HandTrackerConfig::default()),
                calibration,
            ))
        }
        _ => None,
    };
    let truth_joints = options.joints == Some(JointSource::Truth);
    let mut noise = NormalDraws::new(options.noise_seed);
    let mut observations = Vec::new();
    let mut work = 0.0f64;
    let started = Instant::now();
    let mut rgb = Vec::new();
    loop {
        if stop.is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst)) {
            break;
        }
        let i = observations.len();
        let Some((width, height)) = frames
            .next_into(&mut rgb)
            .with_context(|| format!("reading frame {i} of {name}"))?
        else {
            break;
        };
        let t0 = Instant::now();
        let mut obs = Observation::default();
        if let Some(p) = &mut parts {
            obs.parts = Some(p.observe(&rgb, width, height)?);
        }
        if let Some((tracker, calibration)) = &mut net_hand {
            let view = ImageView::packed(&rgb, width, height, PixelFormat::Rgb8)
                .map_err(|e| anyhow::anyhow!("frame {i} of {name}: {e}"))?;
            let depth = match &options.depth {
                Some(dir) => read_depth(dir, i, width, height)?,
                None => None,
            };
            obs.joints = tracker.track(view).and_then(|hand| {
                hand_on_table(
                    &hand.points_px,
                    calibration,
                    depth.as_deref().map(|d| (d, width)),
                )
            });
        }
        if truth_joints {
            let t = truth.and_then(|t| t.get(i)).with_context(|| {
                format!("truth.jsonl has fewer lines than the video has frames ({i})")
            })?;
            obs.joints = t
                .joints
                .map(|j| noisy_joints(&j, &mut || noise.next_normal(), net_noise_mm(&j)));
        }
        work += t0.elapsed().as_secs_f64();
        each(i, &obs)?;
        observations.push(obs);
        if options.progress {
            let elapsed = started.elapsed().as_secs_f32().max(1e-3);
            eprint!(
                "\r  frame {:>5}  {:>5.1} frames/s  {:>5.1} s",
                i + 1,
                (i + 1) as f32 / elapsed,
                elapsed
            );
        }
    }
    if options.progress {
        eprintln!();
    }
    Ok(ObservedVideo {
        ms_per_frame: 1e3 * work / observations.len().max(1) as f64,
        hand_frames: observations.iter().filter(|o| o.joints.is_some()).count(),
        observations,
        truth: None,
        fps: 30.0,
    })
}

/// The depth frame of frame `i` (`DIR/depth_NNNN.png`, 16-bit millimetres), or `None` when
/// that file is absent (the hand is then lifted at the assumed height).
///
/// # Errors
/// The file exists but is not a 16-bit grey PNG of the frame's size.
fn read_depth(dir: &Path, i: usize, width: u32, height: u32) -> Result<Option<Vec<u16>>> {
    let path = dir.join(format!("depth_{i:04}.png"));
    if !path.is_file() {
        return Ok(None);
    }
    let img = image::open(&path)
        .with_context(|| format!("reading the depth frame {}", path.display()))?;
    let img = match img {
        image::DynamicImage::ImageLuma16(g) => g,
        _ => bail!(
            "{}: a depth frame must be a 16-bit grey PNG (millimetres)",
            path.display()
        ),
    };
    if img.dimensions() != (width, height) {
        bail!(
            "{}: {}×{} where the video is {width}×{height}",
            path.display(),
            img.width(),
            img.height()
        );
    }
    Ok(Some(img.into_raw()))
}

/// How well a run matches the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Fraction of frames classified right.
    pub frame_accuracy: f32,
    /// Segment F1 at IoU ≥ 0.5.
    pub segment_f1: f32,
}

/// Scores predicted per-frame classes and segments against the truth's classes.
#[must_use]
pub fn score(predicted: &[Action], segs: &[Segment], truth: &[Action]) -> Score {
    let right = predicted.iter().zip(truth).filter(|(a, b)| a == b).count();
    let truth_segments = segments(truth, 0);
    Score {
        frame_accuracy: right as f32 / truth.len().max(1) as f32,
        segment_f1: segment_f1(segs, &truth_segments),
    }
}

/// `assembly understand`.
pub fn understand(args: UnderstandArgs) -> Result<ExitCode> {
    let params = load_params(args.params.as_deref())?;
    let features: Features = args.features.into();
    let mut classifier = Understanding::new(&params, features)?;
    let files = DemoFiles::find(&args.video)?;
    if args.compare && features != Features::Both {
        bail!("--compare classifies with each half and with both; leave out --features");
    }
    if args.compare && files.truth.is_none() {
        bail!(
            "--compare scores against truth.jsonl beside {}, and there is none",
            files.video.display()
        );
    }
    if args.depth.is_some() && args.joints == JointSource::Truth {
        eprintln!("NOTICE: --depth is used to lift the net's joints; with --joints truth it is not needed");
    }
    let options = ObserveOptions {
        parts: features != Features::Hand,
        joints: (features != Features::Parts).then_some(args.joints),
        camera_calibration: args.camera_calibration.clone(),
        noise_seed: args.noise_seed,
        progress: !args.json && std::io::stderr().is_terminal(),
        depth: args.depth.clone(),
        model: args.model.clone(),
    };
    let mut results: Vec<FrameResult> = Vec::new();
    let mut out = std::io::stdout().lock();
    let json = args.json;
    let print = |r: &FrameResult, out: &mut dyn Write| -> Result<()> {
        if json {
            writeln!(out, "{}", frame_line(r))?;
        }
        Ok(())
    };
    let observed = observe_video(&files, &options, |_, obs| {
        if let Some(r) = classifier.push(obs) {
            print(&r, &mut out)?;
            results.push(r);
        }
        Ok(())
    })?;
    for r in classifier.flush() {
        print(&r, &mut out)?;
        results.push(r);
    }
    let names: Vec<&str> = PART_ORDER.iter().map(|k| k.name()).collect();
    let tasks = classifier.segments(&names);
    print_segments(&mut out, &tasks, json, observed.fps)?;
    let predicted: Vec<Action> = results.iter().map(|r| r.class).collect();
    let truth: Option<Vec<Action>> = observed
        .truth
        .as_ref()
        .map(|t| t.iter().map(|f| f.class).collect());
    eprintln!(
        "{} frames, {:.1} ms per frame observing (parts + hand), features {:?}, joints {:?}, hand in {} frames",
        results.len(),
        observed.ms_per_frame,
        args.features,
        args.joints,
        observed.hand_frames
    );
    if let Some(t) = &truth {
        let segs = spans(&tasks);
        let s = score(&predicted, &segs, t);
        eprintln!(
            "against truth.jsonl: frame accuracy {:.1} %, segment F1 {:.3}",
            100.0 * s.frame_accuracy,
            s.segment_f1
        );
        if args.compare {
            for (name, alone) in [("hand", Features::Hand), ("parts", Features::Parts)] {
                let s = score_alone(&params, alone, &observed.observations, t)?;
                eprintln!(
                    "compare: features {name}: frame accuracy {:.1} %, segment F1 {:.3}",
                    100.0 * s.frame_accuracy,
                    s.segment_f1
                );
            }
            eprintln!(
                "compare: features both: frame accuracy {:.1} %, segment F1 {:.3}",
                100.0 * s.frame_accuracy,
                s.segment_f1
            );
        }
    }
    if let Some(path) = &args.plot {
        let p: Vec<[f32; 3]> = results.iter().map(|r| r.p).collect();
        let title = format!("{} — features {:?}", files.video.display(), args.features);
        let svg = probability_plot(&p, &predicted, truth.as_deref(), observed.fps, &title);
        crate::write_replacing(path, svg.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Classifies `observations` with one half's features, as `--features hand|parts` would:
/// the other half's observations are dropped first (the hand alone does not see the plate,
/// so its joints stay in the table frame).
fn score_alone(
    params: &AssemblyParams,
    features: Features,
    observations: &[Observation],
    truth: &[Action],
) -> Result<Score> {
    let mut classifier = Understanding::new(params, features)?;
    let mut predicted = Vec::with_capacity(observations.len());
    for obs in observations {
        let alone = match features {
            Features::Hand => Observation {
                parts: None,
                ..obs.clone()
            },
            Features::Parts => Observation {
                joints: None,
                ..obs.clone()
            },
            Features::Both => obs.clone(),
        };
        predicted.extend(classifier.push(&alone).map(|r| r.class));
    }
    predicted.extend(classifier.flush().iter().map(|r| r.class));
    let names: Vec<&str> = PART_ORDER.iter().map(|k| k.name()).collect();
    Ok(score(
        &predicted,
        &spans(&classifier.segments(&names)),
        truth,
    ))
}

/// The task segments' frame spans, for scoring.
fn spans(tasks: &[TaskSegment]) -> Vec<Segment> {
    tasks
        .iter()
        .map(|t| Segment {
            class: t.class,
            start: t.start,
            end: t.end,
        })
        .collect()
}

pub(crate) fn frame_line(r: &FrameResult) -> serde_json::Value {
    serde_json::to_value(FrameLine::of(r)).unwrap_or_default()
}

/// The take's task segments: one `{"segment": …}` line each with `json`, else a table.
pub(crate) fn print_segments(
    out: &mut dyn Write,
    tasks: &[TaskSegment],
    json: bool,
    fps: f32,
) -> Result<()> {
    if json {
        for t in tasks {
            writeln!(out, "{}", json!({ "segment": t }))?;
        }
        Ok(())
    } else {
        print_table(out, tasks, fps)
    }
}

fn print_table(out: &mut dyn Write, tasks: &[TaskSegment], fps: f32) -> Result<()> {
    writeln!(
        out,
        "{:<7} {:>6} {:>6} {:>8}  parts          after (base frame: x, y mm, yaw °)",
        "class", "start", "end", "seconds"
    )?;
    for t in tasks {
        let after: Vec<String> = t
            .after
            .iter()
            .map(|p| {
                format!(
                    "{} ({}) {:.0}, {:.0}, {:.0}°",
                    p.part, p.frame, p.pose.x_mm, p.pose.y_mm, p.pose.yaw_deg
                )
            })
            .collect();
        writeln!(
            out,
            "{:<7} {:>6} {:>6} {:>8.2}  {:<14} {}",
            t.class.name(),
            t.start,
            t.end,
            (t.end + 1 - t.start) as f32 / fps.max(1.0),
            t.parts.join("+"),
            after.join("; ")
        )?;
    }
    Ok(())
}
