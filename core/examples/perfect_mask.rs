//! The pose logic alone: each synthetic scene's operator hand and forearm drawn from the
//! renderer's own coverage mask, in one skin colour on a plain grey wall, then read by the
//! classical recogniser. What it misreads here is the geometry's (palm, axis, fingers, thumb,
//! θmax), not segmentation's: the ceiling of the cluttered readings.
//!
//! `cargo run --release -p hrc-core --example perfect_mask -- [DIFFICULTY] [CONFIG_JSON]`
//!
//! DIFFICULTY is `clean`, `typical` (the default) or `hard`: the scenes' geometry (tilt,
//! scale, sleeves, the hand's place) comes from it. Prints the poses read right of 1400 (the
//! same scenes as the synthetic accuracy tests) and the confusions.

use std::collections::BTreeMap;

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{Recognizer, RecognizerConfig};
use hrc_core::synth::{render_with_mask, Difficulty, SceneSpec};

/// Scenes per pose, as in `core/tests/recognizer_synth.rs`.
const PER_POSE: u64 = 100;

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let difficulty = match args
        .iter()
        .find(|a| !a.starts_with('{'))
        .map(String::as_str)
    {
        None | Some("typical") => Difficulty::Typical,
        Some("clean") => Difficulty::Clean,
        Some("hard") => Difficulty::Hard,
        Some(other) => {
            return Err(format!(
                "unknown difficulty {other:?}: clean, typical or hard"
            ))
        }
    };
    let config = match args.iter().find(|a| a.starts_with('{')) {
        Some(json) => serde_json::from_str(json).map_err(|e| format!("config: {e}"))?,
        None => RecognizerConfig::default(),
    };
    let mut rec = Recognizer::new(config).map_err(|e| e.to_string())?;
    let (w, h) = (320u32, 240u32);
    let (mut frame, mut mask, mut drawn) = (Vec::new(), Vec::new(), Vec::new());
    let (mut right, mut n) = (0u32, 0u32);
    let mut confusions = BTreeMap::<(&str, &str), u32>::new();
    for (pi, pose) in Pose::ALL.iter().enumerate() {
        for k in 0..PER_POSE {
            let seed = 1_000_003 * pi as u64 + k;
            let spec = SceneSpec::sample(seed, Some(*pose), w, h, difficulty);
            render_with_mask(&spec, &mut frame, &mut mask);
            drawn.clear();
            for &m in &mask {
                // A grey wall keeps the white balance's gains near 1.
                drawn.extend_from_slice(if m >= 128 {
                    &[200, 140, 110]
                } else {
                    &[110; 3]
                });
            }
            let view =
                ImageView::packed(&drawn, w, h, PixelFormat::Rgb8).map_err(|e| e.to_string())?;
            let read = rec.process(&view).pose;
            n += 1;
            if read == Some(*pose) {
                right += 1;
            } else {
                *confusions
                    .entry((pose.label(), read.map_or("none", Pose::label)))
                    .or_default() += 1;
            }
        }
    }
    println!(
        "{difficulty:?} scenes from a perfect mask: {right}/{n} = {:.1} %",
        100.0 * f64::from(right) / f64::from(n)
    );
    for ((shown, read), count) in confusions {
        println!("  {count:3}  {shown} read as {read}");
    }
    Ok(())
}
