//! How well the classical recogniser reads hands of one size in frames of one size: the 14
//! poses, 10 synthetic scenes each, with the hand's length fixed, on plain backgrounds (or,
//! with `--rooms`, in Typical rooms read against the empty room).
//!
//! `cargo run --release -p hrc-core --example hand_sizes -- WIDTH HEIGHT HAND_PX [--rooms] [CONFIG_JSON]`
//!
//! e.g. `… -- 640 480 60` and, without the closer look,
//! `… -- 640 480 60 '{"closer_look":{"max_palm_px":0}}'`. Prints the poses read right, how
//! many frames found a hand, and how many of those were read on a closer look.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::pose::Pose;
use hrc_core::recognizer::{Recognizer, RecognizerConfig};
use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: hand_sizes WIDTH HEIGHT HAND_PX [--rooms] [CONFIG_JSON]";
    let number = |i: usize| -> Result<f32, String> {
        args.get(i)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| usage.to_owned())
    };
    let (w, h, len) = (number(0)? as u32, number(1)? as u32, number(2)?);
    let rooms = args.iter().any(|a| a == "--rooms");
    let config = match args.iter().skip(3).find(|a| a.starts_with('{')) {
        Some(json) => serde_json::from_str(json).map_err(|e| format!("config: {e}"))?,
        None => RecognizerConfig::default(),
    };
    let mut rec = Recognizer::new(config).map_err(|e| e.to_string())?;
    let difficulty = if rooms {
        Difficulty::Typical
    } else {
        Difficulty::Clean
    };
    let (mut frame, mut room) = (Vec::new(), Vec::new());
    let (mut right, mut found, mut closer, mut n) = (0, 0, 0, 0);
    for (pi, pose) in Pose::ALL.iter().enumerate() {
        for k in 0..10u64 {
            let seed = 1_000_003 * pi as u64 + k;
            let mut spec = SceneSpec::sample(seed, Some(*pose), w, h, difficulty);
            spec.hand_len_px = len;
            render(&spec, &mut frame);
            if rooms {
                render_background(&spec, &mut room);
                let empty =
                    ImageView::packed(&room, w, h, PixelFormat::Rgb8).map_err(|e| e.to_string())?;
                rec.set_background(&empty);
            }
            let view =
                ImageView::packed(&frame, w, h, PixelFormat::Rgb8).map_err(|e| e.to_string())?;
            let obs = rec.process(&view);
            n += 1;
            right += u32::from(obs.pose == Some(*pose));
            found += u32::from(obs.hand.is_some());
            closer += u32::from(obs.closer_look.is_some());
        }
    }
    println!(
        "{w}×{h}, hand {len} px{}: read right {right}/{n} ({:.0} %), a hand found {found}, on a closer look {closer}",
        if rooms { ", rooms against the empty room" } else { "" },
        100.0 * f64::from(right) / f64::from(n)
    );
    Ok(())
}
