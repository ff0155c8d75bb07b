//! Track files on disk: reading, the held-out split, classifying and fitting.

use super::read_text;
use anyhow::{bail, Context, Result};
use glam::Vec3;
use hrc_core::assembly::motion::image_track;
use hrc_core::assembly::tracks::{parse_tracks, TrackRow};
use std::path::Path;

/// Which rows of a track file to use: the split that keeps fitting and judging apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum Rows {
    /// Every row.
    #[default]
    All,
    /// Rows whose `row` id (or, without one, data-row number) is even: the fitting half.
    Even,
    /// Rows whose id is odd: the judging half.
    Odd,
}

impl Rows {
    /// Whether a track of this id is selected.
    #[must_use]
    pub fn keeps(self, id: &str) -> bool {
        let parity = id.trim().parse::<u64>().ok().map(|n| n % 2);
        match self {
            Rows::All => true,
            Rows::Even => parity == Some(0),
            Rows::Odd => parity == Some(1),
        }
    }
}

/// Reads a track file and keeps the selected rows.
///
/// # Errors
/// The file cannot be read or is refused (the message names the line), or no row is left.
pub fn read_tracks(path: &Path, rows: Rows) -> Result<Vec<TrackRow>> {
    let text = read_text(path)?;
    let all =
        parse_tracks(&text).with_context(|| format!("reading tracks from {}", path.display()))?;
    let kept: Vec<TrackRow> = all.into_iter().filter(|r| rows.keeps(&r.id)).collect();
    if kept.is_empty() {
        bail!("{}: no track is left after --rows {rows:?}", path.display());
    }
    Ok(kept)
}

/// A track as image points in pixels of a `frame` = (width, height) frame.
#[must_use]
pub fn track_points(row: &TrackRow, frame: (u32, u32)) -> Vec<Vec3> {
    image_track(&row.pixels(frame.0 as f32, frame.1 as f32))
}
