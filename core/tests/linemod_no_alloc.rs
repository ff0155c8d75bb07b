//! Once warm, `Matcher::prepare` + `Matcher::match_groups` allocate nothing: a counting
//! global allocator checks it.

mod counting_alloc;
mod linemod_draw;

use hrc_core::parts::linemod::{extract_template, LinemodConfig, Matcher};
use linemod_draw::{part, rendered, Canvas};

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

#[test]
fn prepare_and_match_allocate_nothing_once_warm() {
    // Low thresholds so that every stage (candidates, refinement, output) runs.
    let cfg = LinemodConfig {
        coarse_threshold: 30.0,
        fine_threshold: 30.0,
        ..LinemodConfig::default()
    };
    let templates: Vec<_> = (0..3)
        .flat_map(|kind| (0..4).map(move |k| (kind, k as f32 * 15.0)))
        .map(|(kind, deg)| {
            let r = rendered(kind, deg, 120);
            extract_template(r.view(), &r.mask, &cfg).unwrap()
        })
        .collect();
    let groups = [0..4, 4..8, 8..12];
    let frames: Vec<Canvas> = (0..2)
        .map(|k| {
            let mut c = Canvas::textured(640, 480, k);
            part(&mut c, 0, 150.0 + 40.0 * k as f32, 200.0, 15.0);
            part(&mut c, 2, 450.0, 300.0 - 30.0 * k as f32, 30.0);
            c.noise(3, k + 9);
            c
        })
        .collect();
    let mut matcher = Matcher::new(cfg);
    let mut out = Vec::with_capacity(64);
    let run = |matcher: &mut Matcher, out: &mut Vec<_>| {
        for f in &frames {
            out.clear();
            matcher.prepare(f.view());
            matcher.match_groups(&templates, &groups, 3, out);
        }
    };
    for _ in 0..2 {
        run(&mut matcher, &mut out);
    }
    let before = counting_alloc::allocations();
    run(&mut matcher, &mut out);
    let allocations = counting_alloc::allocations() - before;
    assert!(
        !out.is_empty(),
        "the frames must exercise refinement and output"
    );
    assert_eq!(allocations, 0, "allocations in warm frames");
}
