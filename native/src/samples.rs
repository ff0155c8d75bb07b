//! `hrc-station samples`: writes synthetic frames of all 14 poses (the renderer of
//! `hrc_core::synth`) as PNG files with a labels CSV, for `classify --labels` and demos.

use anyhow::Result;
use hrc_core::synth::Difficulty;

pub fn difficulty(name: &str) -> Result<Difficulty> {
    Ok(match name {
        "clean" => Difficulty::Clean,
        "typical" => Difficulty::Typical,
        "hard" => Difficulty::Hard,
        other => anyhow::bail!("unknown difficulty {other:?}: use clean, typical or hard"),
    })
}
