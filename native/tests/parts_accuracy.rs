//! The parts detector on synthetic table scenes from seeds never used for tuning: visible
//! parts found within 5 mm and 5°, hidden or absent parts not reported visible.
//!
//! Tuning used seeds 1000–1099 (`PARTS_SEEDS=1000..1100 cargo test --release -p
//! hrc-station --test parts_accuracy -- --nocapture` prints the figures for any range);
//! the floors below sit a little under the figures measured on the judged seeds 5000–5119.

use hrc_core::image::{ImageView, PixelFormat};
use hrc_core::parts::builtin::PartKind;
use hrc_core::parts::detect::{DetectorConfig, PartDetector};
use hrc_core::parts::evaluate::{errors, PartsScore};
use hrc_core::parts::scene::{PartMeshes, TableScene};
use hrc_station::parts::library;

fn seeds() -> std::ops::Range<u64> {
    std::env::var("PARTS_SEEDS")
        .ok()
        .and_then(|s| {
            let (a, b) = s.split_once("..")?;
            Some(a.parse().ok()?..b.parse().ok()?)
        })
        .unwrap_or(5000..5120)
}

#[test]
fn parts_are_found_and_placed_on_judged_seeds() {
    let config = DetectorConfig::default();
    let lib = library::built_in(&PartKind::ALL, &config.linemod).unwrap();
    let meshes = PartMeshes::built_in().unwrap();
    let mut detector = PartDetector::new(config);
    let mut score = PartsScore::default();
    let mut found = Vec::new();
    let verbose = std::env::var("PARTS_VERBOSE").is_ok();
    for seed in seeds() {
        let scene = TableScene::sample(seed, 640, 480);
        let frame = scene.render(&meshes);
        let view = ImageView::packed(&frame.rgb, 640, 480, PixelFormat::Rgb8).unwrap();
        detector.detect(view, &lib, Some(&scene.camera), &mut found);
        score.add(&frame.truth, &found, lib.names());
        if verbose {
            for (t, d) in frame.truth.iter().zip(&found) {
                let e = errors(t, d);
                println!(
                    "seed {seed} {:<5} truth visible {} ({:.2}) found {} sim {:.1} err {e:?}",
                    t.part.name(),
                    t.visible,
                    t.visible_fraction,
                    d.visible,
                    d.similarity
                );
            }
        }
    }
    println!(
        "seeds {:?}: {score:?}\n  found within 5 mm / 5°: {:.1} % of {} visible; placed within 5 mm: {:.1} %; \
         reported visible while absent or hidden: {:.1} % of {}",
        seeds(),
        100.0 * score.found_rate(),
        score.visible,
        100.0 * score.placed as f32 / score.visible.max(1) as f32,
        100.0 * score.false_visible_rate(),
        score.not_visible
    );
    assert!(
        score.visible >= 200,
        "too few visible parts to judge: {score:?}"
    );
    // Judged 95.7 % found and 1.9 % false visible (seeds 5000–5119; docs/measurements.md).
    assert!(score.found_rate() >= 0.93, "{score:?}");
    assert!(score.false_visible_rate() <= 0.035, "{score:?}");
}
