//! The assembly understanding's file side: the parameter file, track files, and fitting
//! the likelihoods from labelled data. The maths is in `hrc_core::assembly`.

pub mod observe;
pub mod plot;
pub mod tracks;

use anyhow::{Context, Result};
use hrc_core::assembly::params::AssemblyParams;
use std::path::Path;

/// Largest parameter or track file read, bytes: far above any real one, so a wrong path
/// (a video) fails fast instead of filling memory.
pub const MAX_TEXT_FILE: u64 = 64 << 20;

/// Reads a UTF-8 text file of at most [`MAX_TEXT_FILE`] bytes.
///
/// # Errors
/// The file cannot be read, is larger, or is not UTF-8; the message names it.
pub fn read_text(path: &Path) -> Result<String> {
    let meta = std::fs::metadata(path).with_context(|| format!("reading {}", path.display()))?;
    if meta.len() > MAX_TEXT_FILE {
        anyhow::bail!(
            "{} is {} MB: not a track or parameter file (at most {} MB)",
            path.display(),
            meta.len() >> 20,
            MAX_TEXT_FILE >> 20
        );
    }
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{} is not a UTF-8 text file", path.display()))
}

/// The parameter file at `path`, or the shipped one.
///
/// # Errors
/// The file cannot be read or is refused (the message says how to refit it).
pub fn load_params(path: Option<&Path>) -> Result<AssemblyParams> {
    match path {
        None => AssemblyParams::shipped().context("the shipped assembly parameters"),
        Some(p) => {
            let text = read_text(p)?;
            AssemblyParams::from_json(&text).with_context(|| format!("loading {}", p.display()))
        }
    }
}
