//! LINEMOD end to end on synthetic scenes: a template cut from one scene is found in
//! another at the right place, and not in a scene without the part.
#![allow(clippy::single_range_in_vec_init)] // one group of templates is a normal call

mod linemod_draw;

use hrc_core::parts::linemod::{extract_template, LinemodConfig, Match, Matcher, Template};
use linemod_draw::{mask_origin, part, rendered, Canvas};

/// Scene `seed` with part `kind` at (cx, cy), rotated `deg`, with noise `noise`.
fn scene(seed: u64, parts: &[(usize, f32, f32, f32)], noise: i32) -> Canvas {
    let mut c = Canvas::textured(640, 480, seed);
    for &(kind, cx, cy, deg) in parts {
        part(&mut c, kind, cx, cy, deg);
    }
    if noise > 0 {
        c.noise(noise, seed + 1);
    }
    c
}

/// Matches with every threshold at 0, so the best place is always reported.
fn best(matcher: &mut Matcher, templates: &[Template], frame: &Canvas) -> Vec<Match> {
    matcher.prepare(frame.view());
    let mut out = Vec::new();
    matcher.match_groups(templates, &[0..templates.len()], 1, &mut out);
    out
}

fn lenient() -> LinemodConfig {
    LinemodConfig {
        coarse_threshold: 0.0,
        fine_threshold: 0.0,
        ..LinemodConfig::default()
    }
}

#[test]
fn a_cut_template_is_found_where_the_part_was_moved() {
    let source = scene(1, &[(0, 200.0, 150.0, 0.0)], 0);
    let template =
        extract_template(source.view(), &source.mask, &LinemodConfig::default()).unwrap();
    assert_eq!(template.levels[0].len(), 63);
    let (x0, y0) = mask_origin(&source.mask);

    let mut matcher = Matcher::new(LinemodConfig::default());
    matcher.prepare(source.view());
    assert_eq!(
        matcher.similarity_at(&template, x0, y0),
        100.0,
        "own place in own image"
    );

    let (dx, dy) = (237, 171);
    let moved = scene(2, &[(0, 200.0 + dx as f32, 150.0 + dy as f32, 0.0)], 4);
    let found = best(&mut matcher, std::slice::from_ref(&template), &moved);
    assert_eq!(found.len(), 1, "{found:?}");
    let m = found[0];
    assert!(
        (m.x - (x0 + dx)).abs() <= 1 && (m.y - (y0 + dy)).abs() <= 1,
        "found at ({}, {}), expected ({}, {})",
        m.x,
        m.y,
        x0 + dx,
        y0 + dy
    );
    assert!(m.similarity > 90.0, "similarity {}", m.similarity);
    assert_eq!(matcher.similarity_at(&template, m.x, m.y), m.similarity);

    let empty = scene(3, &[], 4);
    let mut lenient = Matcher::new(lenient());
    let nothing = best(&mut lenient, std::slice::from_ref(&template), &empty);
    let top = nothing.first().map_or(0.0, |m| m.similarity);
    assert!(
        top < m.similarity - 25.0,
        "best without the part {top} vs {}",
        m.similarity
    );
    // With the default thresholds nothing is reported there.
    let none = best(&mut matcher, std::slice::from_ref(&template), &empty);
    assert!(none.is_empty(), "{none:?}");
}

#[test]
fn rendered_views_pick_the_right_part_and_rotation_in_each_group() {
    let cfg = LinemodConfig::default();
    let mut templates = Vec::new();
    let mut origins = Vec::new();
    let angles = [0.0f32, 10.0, 20.0, 30.0, 40.0];
    for kind in 0..3 {
        for &deg in &angles {
            let r = rendered(kind, deg, 120);
            templates.push(extract_template(r.view(), &r.mask, &cfg).unwrap());
            // Where the part's centre is relative to the template's top-left.
            let (ox, oy) = mask_origin(&r.mask);
            origins.push((60 - ox, 60 - oy));
        }
    }
    let groups: Vec<_> = (0..3)
        .map(|k| k * angles.len()..(k + 1) * angles.len())
        .collect();
    let placed = [
        (0, 150.0, 120.0, 20.0),
        (1, 420.0, 330.0, 40.0),
        (2, 500.0, 120.0, 0.0),
    ];
    let frame = scene(7, &placed, 3);
    let mut matcher = Matcher::new(cfg);
    matcher.prepare(frame.view());
    let mut out = Vec::new();
    matcher.match_groups(&templates, &groups, 2, &mut out);
    for (kind, cx, cy, deg) in placed {
        let m = out
            .iter()
            .find(|m| m.group == kind)
            .unwrap_or_else(|| panic!("group {kind} found nothing: {out:?}"));
        let want = kind * angles.len() + angles.iter().position(|&a| a == deg).unwrap();
        assert_eq!(m.template, want, "{m:?}");
        let (ox, oy) = origins[m.template];
        assert!(
            (m.x + ox - cx as i32).abs() <= 1 && (m.y + oy - cy as i32).abs() <= 1,
            "{m:?}"
        );
        assert!(m.similarity > 90.0, "{m:?}");
    }
    for g in 0..3 {
        let mine: Vec<_> = out.iter().filter(|m| m.group == g).collect();
        assert!(mine.len() <= 2);
        assert!(mine.windows(2).all(|w| w[0].similarity >= w[1].similarity));
    }
}

#[test]
fn small_frames_borders_and_big_templates_do_not_panic() {
    let r = rendered(1, 0.0, 120);
    let template = extract_template(r.view(), &r.mask, &LinemodConfig::default()).unwrap();
    let mut matcher = Matcher::new(lenient());
    for (w, h) in [
        (1, 1),
        (2, 3),
        (7, 5),
        (50, 200),
        (119, 121),
        (121, 119),
        (133, 97),
    ] {
        let c = Canvas::textured(w, h, 5);
        let mut out = Vec::new();
        matcher.prepare(c.view());
        matcher.match_groups(
            std::slice::from_ref(&template),
            &[0..1, 0..5, std::ops::Range { start: 3, end: 1 }],
            3,
            &mut out,
        );
        assert!(out
            .iter()
            .all(|m| m.x >= 0 && m.y >= 0 && m.similarity <= 100.0));
        for (x, y) in [(-5, 0), (0, -1), (w as i32, 0), (i32::MAX, i32::MIN)] {
            assert_eq!(matcher.similarity_at(&template, x, y), 0.0);
        }
    }
    // A part cut by the frame's border is found where it still fits.
    let frame = scene(9, &[(1, 45.0, 44.0, 0.0)], 0);
    let found = best(&mut matcher, std::slice::from_ref(&template), &frame);
    assert!(found.iter().all(|m| m.x >= 0 && m.y >= 0));
}

#[test]
fn pixel_formats_give_the_same_matches() {
    let frame = scene(11, &[(2, 300.0, 200.0, 0.0)], 2);
    let r = rendered(2, 0.0, 120);
    let template = extract_template(r.view(), &r.mask, &LinemodConfig::default()).unwrap();
    let mut matcher = Matcher::new(LinemodConfig::default());
    let rgb = best(&mut matcher, std::slice::from_ref(&template), &frame);
    assert_eq!(rgb.len(), 1);
    let bgra: Vec<u8> = frame
        .px
        .chunks(3)
        .flat_map(|p| [p[2], p[1], p[0], 255])
        .collect();
    let view =
        hrc_core::image::ImageView::packed(&bgra, 640, 480, hrc_core::image::PixelFormat::Bgra8)
            .unwrap();
    matcher.prepare(view);
    let mut out = Vec::new();
    matcher.match_groups(std::slice::from_ref(&template), &[0..1], 1, &mut out);
    assert_eq!(out, rgb);
}

#[test]
fn templates_round_trip_through_json() {
    let r = rendered(0, 15.0, 120);
    let template = extract_template(r.view(), &r.mask, &LinemodConfig::default()).unwrap();
    let json = serde_json::to_string(&template).unwrap();
    let back: Template = serde_json::from_str(&json).unwrap();
    assert_eq!(back, template);
}

#[test]
fn a_matcher_reused_across_frame_sizes_equals_a_fresh_one() {
    let r = rendered(0, 0.0, 120);
    let template = extract_template(r.view(), &r.mask, &LinemodConfig::default()).unwrap();
    let big = scene(12, &[(0, 300.0, 200.0, 0.0)], 2);
    let mut small = Canvas::textured(203, 157, 13);
    part(&mut small, 0, 90.0, 70.0, 0.0);
    let mut reused = Matcher::new(lenient());
    let first = best(&mut reused, std::slice::from_ref(&template), &big);
    let small_reused = best(&mut reused, std::slice::from_ref(&template), &small);
    let again = best(&mut reused, std::slice::from_ref(&template), &big);
    assert_eq!(first, again);
    assert_eq!(first.len(), 1);
    let small_fresh = best(
        &mut Matcher::new(lenient()),
        std::slice::from_ref(&template),
        &small,
    );
    assert_eq!(small_reused, small_fresh);
    assert!(small_fresh[0].similarity > 90.0, "{small_fresh:?}");
}

#[test]
fn every_offset_within_a_coarse_cell_is_found_to_the_pixel() {
    let cfg = LinemodConfig::default();
    let r = rendered(2, 10.0, 120);
    let template = extract_template(r.view(), &r.mask, &cfg).unwrap();
    let (ox, oy) = mask_origin(&r.mask);
    let mut matcher = Matcher::new(cfg);
    // Level-1 cells are 16 level-0 pixels wide: try every offset within one, both axes.
    for k in 0..16 {
        let (cx, cy) = (240 + k, 180 + (k * 7) % 16);
        let frame = scene(20 + k as u64, &[(2, cx as f32, cy as f32, 10.0)], 3);
        let found = best(&mut matcher, std::slice::from_ref(&template), &frame);
        let want = (cx - 60 + ox, cy - 60 + oy);
        assert_eq!(found.len(), 1, "offset {k}");
        let m = found[0];
        assert!(
            (m.x - want.0).abs() <= 1 && (m.y - want.1).abs() <= 1,
            "offset {k}: found ({}, {}), expected {want:?}",
            m.x,
            m.y
        );
        assert!(m.similarity > 90.0, "offset {k}: {m:?}");
    }
}

#[test]
fn two_copies_of_a_part_are_two_matches_of_its_group() {
    let cfg = LinemodConfig::default();
    let templates: Vec<_> = [0.0f32, 20.0, 40.0]
        .iter()
        .map(|&deg| {
            let r = rendered(1, deg, 120);
            extract_template(r.view(), &r.mask, &cfg).unwrap()
        })
        .collect();
    let frame = scene(30, &[(1, 160.0, 150.0, 0.0), (1, 470.0, 320.0, 40.0)], 3);
    let mut matcher = Matcher::new(cfg);
    matcher.prepare(frame.view());
    let mut out = Vec::new();
    matcher.match_groups(&templates, &[0..3], 2, &mut out);
    assert_eq!(out.len(), 2, "{out:?}");
    let mut templates_found: Vec<_> = out.iter().map(|m| m.template).collect();
    templates_found.sort_unstable();
    assert_eq!(templates_found, [0, 2], "{out:?}");
    assert!(
        out.iter().all(|m| m.similarity > 90.0 && m.group == 0),
        "{out:?}"
    );
    assert!(out[0].similarity >= out[1].similarity);
}
