//! `hrc-station assembly motion` (classify point tracks) and the track half of
//! `assembly fit`.

use crate::assembly::load_params;
use crate::assembly::tracks::{read_tracks, track_points, Rows};
use anyhow::{Context, Result};
use glam::Vec3;
use hrc_core::assembly::motion::MotionConfig;
use hrc_core::assembly::params::{AssemblyParams, HandModel, PARAMS_VERSION};
use hrc_core::assembly::Action;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `assembly motion`.
#[derive(clap::Args, Debug)]
pub struct MotionArgs {
    /// One JSON line per track instead of a table.
    #[arg(long)]
    json: bool,
    /// The fitted parameter file [default: the shipped one].
    #[arg(long)]
    params: Option<PathBuf>,
    /// Size of the frame the tracks were taken in, WxH: coordinates are fractions of it.
    #[arg(long, default_value = "960x540")]
    frame: String,
    /// Which rows to classify (by the parity of their `row` id).
    #[arg(long, value_enum, default_value_t = Rows::All)]
    rows: Rows,
    /// The track file (columns x0,y0,x1,y1,…; with a header, `row` and `class` are used
    /// and other columns ignored).
    tracks: PathBuf,
}

/// `assembly motion`: classifies every track; with labels, prints the accuracy too.
pub fn motion(args: MotionArgs) -> Result<ExitCode> {
    let frame = super::assembly::parse_size(&args.frame)?;
    let params = load_params(args.params.as_deref())?;
    let Some(model) = params.tracks.as_ref() else {
        anyhow::bail!("the parameter file has no `tracks` model; fit one with `hrc-station assembly fit --out FILE TRACKS.csv`");
    };
    let rows = read_tracks(&args.tracks, args.rows)?;
    let mut out = std::io::stdout().lock();
    let (mut right, mut labelled) = (0usize, 0usize);
    if !args.json {
        writeln!(
            out,
            "{:>8}  {:<7} {:>6} {:>6} {:>6}  truth",
            "row", "class", "screw", "insert", "other"
        )?;
    }
    for row in &rows {
        let track = track_points(row, frame);
        let (p, class) = model
            .classify(&track, Vec3::Z)
            .with_context(|| format!("track {}", row.id))?;
        if let Some(l) = row.label {
            labelled += 1;
            right += usize::from(l == class);
        }
        if args.json {
            let mut v = json!({
                "row": row.id,
                "class": class.name(),
                "p": {"screw": round3(p[0]), "insert": round3(p[1]), "other": round3(p[2])},
            });
            if let Some(l) = row.label {
                v["truth"] = json!(l.name());
            }
            writeln!(out, "{v}")?;
        } else {
            writeln!(
                out,
                "{:>8}  {:<7} {:>6.3} {:>6.3} {:>6.3}  {}",
                row.id,
                class.name(),
                p[0],
                p[1],
                p[2],
                row.label.map_or("", Action::name)
            )?;
        }
    }
    if labelled > 0 {
        eprintln!(
            "{right}/{labelled} labelled tracks right ({:.1} %)",
            100.0 * right as f64 / labelled as f64
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn round3(v: f32) -> f64 {
    (f64::from(v) * 1000.0).round() / 1000.0
}

/// The still-extent candidates the fit chooses among (pixels).
const STILL_CANDIDATES_PX: [f32; 9] = [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0];

/// Fits the `tracks` hand model of `params` from labelled track files.
///
/// # Errors
/// A file cannot be read, a track has no label, or a class has no track.
pub fn fit_tracks(
    params: &mut AssemblyParams,
    files: &[PathBuf],
    rows: Rows,
    frame: (u32, u32),
) -> Result<String> {
    let mut labelled: Vec<(Action, Vec<Vec3>)> = Vec::new();
    for f in files {
        for row in read_tracks(f, rows)? {
            let Some(label) = row.label else {
                anyhow::bail!(
                    "{}: track {} has no class; fitting needs a `class` column (screw, insert, other)",
                    f.display(),
                    row.id
                );
            };
            labelled.push((label, track_points(&row, frame)));
        }
    }
    let (model, accuracy) = HandModel::fit(
        &labelled,
        Vec3::Z,
        params
            .tracks
            .as_ref()
            .map_or(MotionConfig::default(), |m| m.motion),
        &STILL_CANDIDATES_PX,
    )?;
    let summary = format!(
        "tracks: {} labelled tracks (rows {rows:?}), still_extent {} px, {:.1} % right on them",
        labelled.len(),
        model.motion.still_extent,
        100.0 * accuracy
    );
    params.version = PARAMS_VERSION;
    params.tracks = Some(model);
    Ok(summary)
}
