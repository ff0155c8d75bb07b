//! `hrc-station assembly fit`: the likelihoods fitted from labelled tracks and
//! demonstrations, written as the parameter file the other commands load.

use super::assembly_tracks::fit_tracks;
use crate::assembly::load_params;
use crate::assembly::tracks::Rows;
use anyhow::{bail, Context, Result};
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
    /// Labelled track files (.csv with a `class` column).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// `assembly fit`.
pub fn fit(args: FitArgs) -> Result<ExitCode> {
    let frame = super::assembly::parse_size(&args.frame)?;
    let mut params = load_params(args.params.as_deref())?;
    let (mut tracks, mut others) = (Vec::new(), Vec::new());
    for input in &args.inputs {
        if input
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            tracks.push(input.clone());
        } else {
            others.push(input.clone());
        }
    }
    if let Some(o) = others.first() {
        bail!(
            "{}: give labelled track files (.csv); fitting from demonstration videos is not built yet",
            o.display()
        );
    }
    let mut notes = Vec::new();
    if !tracks.is_empty() {
        notes.push(fit_tracks(&mut params, &tracks, args.rows, frame)?);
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
